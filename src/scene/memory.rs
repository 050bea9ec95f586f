//! "Will this fit?" before anything big is allocated.
//!
//! Stable Rust cannot recover from a failed allocation (the process aborts),
//! so every structure that can grow with the scene is estimated first and a
//! scene that would not fit is refused with the estimate (exit 2): the
//! particle total of the whole scene, and every pair set that can grow
//! quadratically — overlapping pairs at load, bond candidates, neighbour
//! pairs at the initial state. Pair sets are bounded by a cell count: with
//! cells as wide as the pair range, no pair spans more than neighbouring
//! cells, so Σ over cells of n_c × (particles in the 27 cells around c)
//! bounds the pairs in O(N), and is tight exactly where it matters (many
//! particles in few cells, or a range as wide as the scene).
//!
//! The memory available is the smaller of `MemAvailable` and what the
//! address-space limit (`ulimit -v`, RLIMIT_AS) leaves above what the process
//! already maps.

use std::collections::HashMap;

use glam::DVec3;

/// Bytes of memory a particle costs at run time, with its share of pairs in
/// a dense packing (measured on a settled bed).
pub const BYTES_PER_PARTICLE: u64 = 2_000;
/// One entry of the load-time overlap list (two indices).
pub const BYTES_PER_OVERLAP: u64 = 16;
/// One bond: the built record, its entity, the dense bond table and the
/// pair's slot in the contact list.
pub const BYTES_PER_BOND: u64 = 400;
/// One neighbour pair: key, contact history, per-pair coefficients, CSR.
pub const BYTES_PER_NEIGHBOUR_PAIR: u64 = 160;

/// Share of the available memory a scene may plan to use.
const USABLE: f64 = 0.8;

/// Memory a scene may use, and what limits it (for messages).
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    pub bytes: u64,
    pub limited_by: &'static str,
}

fn mem_available() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Bytes the process maps now (VmSize).
fn mapped_now() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmSize:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The soft address-space limit, if one is set.
fn address_space_limit() -> Option<u64> {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit only writes the struct it is given.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut r) } == 0;
    (ok && r.rlim_cur != libc::RLIM_INFINITY).then_some(r.rlim_cur)
}

/// What the scene may use: 80 % of the tighter of free memory and the
/// address-space limit's headroom.
pub fn budget() -> Budget {
    let avail = mem_available();
    let headroom = address_space_limit().map(|l| l.saturating_sub(mapped_now().unwrap_or(0)));
    let (bytes, limited_by) = match (avail, headroom) {
        (Some(a), Some(h)) if h < a => (h, "the address-space limit (ulimit -v)"),
        (Some(a), _) => (a, "available memory"),
        (None, Some(h)) => (h, "the address-space limit (ulimit -v)"),
        (None, None) => (u64::MAX / 2, "available memory"),
    };
    Budget {
        bytes: (bytes as f64 * USABLE) as u64,
        limited_by,
    }
}

pub fn gib(b: u128) -> f64 {
    b as f64 / (1u64 << 30) as f64
}

/// A scene that would need more memory than a scene may have.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "{what} would need about {:.1} GiB; {:.1} GiB is available to a scene ({:.0} % of {limited_by})",
    gib(*.need),
    gib(*.available as u128),
    USABLE * 100.0
)]
pub struct TooLarge {
    /// What needs it, phrased to precede "would need".
    pub what: String,
    /// Bytes needed and bytes available.
    pub need: u128,
    pub available: u64,
    pub limited_by: &'static str,
}

/// Ok if `need` bytes fit the budget.
pub fn fits(need: u128, what: &str) -> Result<(), TooLarge> {
    let b = budget();
    if need <= b.bytes as u128 {
        return Ok(());
    }
    Err(TooLarge {
        what: what.to_owned(),
        need,
        available: b.bytes,
        limited_by: b.limited_by,
    })
}

/// An upper bound on the pairs (i < j) closer than r_i + r_j + gap, from a
/// count of particles per cell (no pair list is built).
pub fn pair_bound(pos: &[DVec3], radius: &[f64], gap: f64) -> u128 {
    let n = pos.len();
    if n < 2 {
        return 0;
    }
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    let cell = 2.0 * r_max + gap;
    if !(cell.is_finite() && cell > 0.0) {
        return (n as u128) * (n as u128 - 1) / 2;
    }
    let mut counts: HashMap<(i64, i64, i64), u64> = HashMap::new();
    for p in pos {
        let c = (*p / cell).floor();
        // Saturating casts: far-apart cells stay apart, which keeps the bound valid.
        *counts
            .entry((c.x as i64, c.y as i64, c.z as i64))
            .or_default() += 1;
    }
    let mut total: u128 = 0;
    for (&(x, y, z), &nc) in &counts {
        let mut around: u128 = 0;
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let k = (
                        x.saturating_add(dx),
                        y.saturating_add(dy),
                        z.saturating_add(dz),
                    );
                    around += counts.get(&k).copied().unwrap_or(0) as u128;
                }
            }
        }
        // Pairs inside the cell, plus each cross pair counted from both sides.
        total += nc as u128 * around.saturating_sub(1);
    }
    (total / 2).min((n as u128) * (n as u128 - 1) / 2)
}

/// Refuse a pair law whose range would list more neighbour pairs at the
/// initial state than fit (e.g. van der Waals with `d_max: 1e300`).
pub fn check_neighbours(built: &super::Built, range: f64) -> Result<(), TooLarge> {
    let pos: Vec<DVec3> = built.particles.iter().map(|p| p.position).collect();
    let rad: Vec<f64> = built.particles.iter().map(|p| p.radius).collect();
    let n = pair_bound(&pos, &rad, range);
    fits(
        n * BYTES_PER_NEIGHBOUR_PAIR as u128,
        &format!(
            "a pair range of {} m (the widest effect's range plus the neighbour skin) could list up to {n} neighbour pairs at the start, which",
            crate::io::num::Num(range)
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_holds_and_is_tight_where_it_matters() {
        // A jittered lattice: the bound is above the true count, and linear.
        let mut pos = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                for k in 0..20 {
                    let w = ((i * 7 + j * 13 + k * 29) % 17) as f64 * 1e-3;
                    pos.push(DVec3::new(i as f64 + w, j as f64, k as f64) * 2.0);
                }
            }
        }
        let rad = vec![1.0; pos.len()];
        let exact = crate::engine::geom::pairs_within(&pos, &rad, 0.1).len() as u128;
        let bound = pair_bound(&pos, &rad, 0.1);
        assert!(
            bound >= exact && bound < 30 * pos.len() as u128,
            "{bound} vs {exact}"
        );
        // Coincident particles: every pair, exactly.
        let same = vec![DVec3::ZERO; 1000];
        assert_eq!(pair_bound(&same, &vec![1.0; 1000], 0.0), 1000 * 999 / 2);
        // A gap wider than the scene: every pair.
        assert_eq!(pair_bound(&pos, &rad, 1e300), 8000 * 7999 / 2);
    }
}
