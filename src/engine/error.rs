//! Error types. Scene errors carry the file, line:column and field path and
//! say what would be valid; simulation errors say where (step, particles) and
//! why, and the engine keeps the last good state when they happen.

use std::fmt;
use std::path::PathBuf;

/// One problem in a scene (or body, or sweep) file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneIssue {
    pub file: PathBuf,
    /// 1-based line and column, when the position is known.
    pub at: Option<(usize, usize)>,
    /// Field path such as `bodies[0].source.radius`.
    pub field: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.at {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(p) = &self.field {
            write!(f, "`{p}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

/// All problems found in a scene; loading reports every one it can.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub issues: Vec<SceneIssue>,
}

impl SceneError {
    pub fn single(issue: SceneIssue) -> SceneError {
        SceneError {
            issues: vec![issue],
        }
    }
    pub fn plain(file: impl Into<PathBuf>, message: impl Into<String>) -> SceneError {
        SceneError::single(SceneIssue {
            file: file.into(),
            at: None,
            field: None,
            message: message.into(),
        })
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, i) in self.issues.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "error: {i}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SceneError {}

/// Errors while stepping.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(
        "numerical instability at step {step} (t = {time:.6e} s): {cause}; {}. \
         The last good state (step {last_good_step}) was kept. {hint}",
        describe_ids(particles, &[])
    )]
    Numerical {
        step: u64,
        time: f64,
        last_good_step: u64,
        particles: Vec<u64>,
        cause: String,
        hint: String,
    },
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Other(String),
    #[error("interrupted by signal at step {step}")]
    Interrupted { step: u64 },
}

/// Contact kernels name a wall in an id pair as `u64::MAX - w` (w its index
/// in the run's name-ordered wall list); no particle id comes near.
pub const WALL_IDS: u64 = 1 << 16;

/// The wall index an id encodes, if it encodes one.
pub fn wall_of(id: u64) -> Option<usize> {
    (id > u64::MAX - WALL_IDS).then(|| (u64::MAX - id) as usize)
}

/// One id in words: `particle 12`, `wall "floor"` (or `wall 0` without names).
pub fn describe_id(id: u64, walls: &[String]) -> String {
    match wall_of(id) {
        Some(w) => match walls.get(w) {
            Some(name) => format!("wall \"{name}\""),
            None => format!("wall {w}"),
        },
        None => format!("particle {id}"),
    }
}

/// Ids in words: `particles 3 and 7`, `particle 3 and wall "floor"`.
pub fn describe_ids(ids: &[u64], walls: &[String]) -> String {
    if ids.iter().all(|&i| wall_of(i).is_none()) {
        let list: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
        return match list.len() {
            0 => "no particle named".to_string(),
            1 => format!("particle {}", list[0]),
            _ => format!("particles {}", join_and(&list)),
        };
    }
    let words: Vec<String> = ids.iter().map(|&i| describe_id(i, walls)).collect();
    join_and(&words)
}

fn join_and(v: &[String]) -> String {
    match v.len() {
        0 => String::new(),
        1 => v[0].clone(),
        n => format!("{} and {}", v[..n - 1].join(", "), v[n - 1]),
    }
}

impl SimError {
    /// The message, with walls called by their names.
    pub fn describe(&self, walls: &[String]) -> String {
        match self {
            SimError::Numerical {
                step,
                time,
                last_good_step,
                particles,
                cause,
                hint,
            } => format!(
                "numerical instability at step {step} (t = {time:.6e} s): {cause}; {}. \
                 The last good state (step {last_good_step}) was kept. {hint}",
                describe_ids(particles, walls)
            ),
            other => other.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walls_in_id_pairs_are_named() {
        let walls = ["floor".to_string(), "plate".to_string()];
        assert_eq!(describe_ids(&[3, 7], &walls), "particles 3 and 7");
        assert_eq!(
            describe_ids(&[3, u64::MAX - 1], &walls),
            "particle 3 and wall \"plate\""
        );
        assert_eq!(describe_ids(&[3, u64::MAX], &[]), "particle 3 and wall 0");
        assert_eq!(wall_of(18446744073709551615), Some(0));
        assert_eq!(wall_of(90), None);
    }
}
