//! `--shard K/N`: one task of a job array runs every N-th run of a sweep.
//!
//! Run i belongs to shard `i mod N + 1`. A modulus rather than contiguous
//! blocks: the paper's sweeps vary the impact point slowest, and slow and
//! fast runs cluster by impact point, so blocks would give one task all the
//! slow runs. The assignment depends on nothing but the run index and N, so
//! every task of an array computes the same partition without talking to
//! the others.

use std::str::FromStr;

/// Shard K of N (K in 1..=N, like Slurm's `--array=1-N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("`{0}` is not of the form K/N (whole numbers, e.g. 3/8: shard 3 of 8)")]
    Form(String),
    #[error("`{0}`: N, the number of shards, must be at least 1")]
    NoShards(String),
    #[error(
        "`{text}`: K must be between 1 and N = {n} (shards count from 1, as in Slurm's --array=1-{n})"
    )]
    OutOfRange { text: String, n: usize },
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(text: &str) -> Result<Shard, ShardError> {
        let form = || ShardError::Form(text.to_string());
        let (k, n) = text.split_once('/').ok_or_else(form)?;
        let whole = |s: &str| -> Result<usize, ShardError> {
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
                return Err(form());
            }
            s.parse().map_err(|_| form())
        };
        let (k, n) = (whole(k.trim())?, whole(n.trim())?);
        if n == 0 {
            return Err(ShardError::NoShards(text.to_string()));
        }
        if k == 0 || k > n {
            return Err(ShardError::OutOfRange {
                text: text.to_string(),
                n,
            });
        }
        Ok(Shard { k, n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Shard {
    /// Whether run `index` is this shard's.
    pub fn owns(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }

    /// This shard's results table. Shards never write `sweep.csv`: tasks of
    /// one array on different nodes may share a process id, and the atomic
    /// writer's temporary names are only unique per process on one host.
    pub fn csv_name(&self) -> String {
        format!("sweep.shard-{}-of-{}.csv", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_belongs_to_exactly_one_shard() {
        for n in 1..7 {
            let shards: Vec<Shard> = (1..=n).map(|k| Shard { k, n }).collect();
            for i in 0..50 {
                assert_eq!(shards.iter().filter(|s| s.owns(i)).count(), 1, "{i} {n}");
            }
        }
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!((0..7).filter(|&i| s.owns(i)).collect::<Vec<_>>(), [1, 4]);
    }

    #[test]
    fn bad_shards_are_refused_with_the_rule() {
        assert_eq!("1/1".parse::<Shard>(), Ok(Shard { k: 1, n: 1 }));
        assert_eq!("8/8".parse::<Shard>(), Ok(Shard { k: 8, n: 8 }));
        for (bad, says) in [
            ("0/4", "between 1 and N = 4"),
            ("5/4", "between 1 and N = 4"),
            ("1/0", "at least 1"),
            ("0/0", "at least 1"),
            ("a/4", "form K/N"),
            ("1/x", "form K/N"),
            ("3", "form K/N"),
            ("-1/4", "form K/N"),
            ("1/4/2", "form K/N"),
            ("", "form K/N"),
            ("+1/4", "form K/N"),
        ] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }
}
