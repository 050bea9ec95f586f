//! The order particles sit in memory (`neighbour.order`).
//!
//! The pair kernels read both particles of every pair. In id order, the
//! neighbours of a particle from a file whose rows are not sorted in space
//! sit anywhere in memory, and every pair misses the caches: a jittered
//! lattice of 10⁵ beads listed in random order ran 2.9× slower than the
//! same lattice listed row by row (docs/performance.md). Sorted by cell
//! through the initial state, as LAMMPS sorts its atoms by bin, the
//! particles a region holds are close in memory, and so are the pairs that
//! read them, since pair keys are built from ranks.
//!
//! The order is a function of the initial particle set alone, so a resumed
//! run recomputes the same ranks from the same scene (the checkpoint checks
//! the set's hash) and every contact keeps its pair key. Particles added to
//! a running simulation rank after the initial ones, by id.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// `neighbour.order`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum ParticleOrder {
    /// Sorted in space from [`AUTO_FROM`] particles on, else by id.
    #[default]
    Auto,
    /// By particle id, as the scene lists them.
    Id,
    /// Sorted by cell through the initial positions (cells one median
    /// diameter wide, swept x fastest, then y, then z), whatever the
    /// scene's size.
    Cells,
}

/// `Auto` sorts scenes of at least this many particles: from here on the
/// particle state (~330 B a particle that the kernels touch) outgrows the
/// 1 MiB second-level cache of this machine's cores.
pub const AUTO_FROM: usize = 4096;

impl ParticleOrder {
    /// Whether a scene of `n` particles is sorted in space.
    pub fn sorts(self, n: usize) -> bool {
        match self {
            ParticleOrder::Auto => n >= AUTO_FROM,
            ParticleOrder::Id => false,
            ParticleOrder::Cells => true,
        }
    }
}

/// Cells a side at most (21 bits per axis in a 63-bit key).
const MAX_CELLS: f64 = 2_097_151.0;

/// The ranks of particles (id, position, radius): their places in a sweep
/// of cubic cells one median diameter wide, x fastest, then y, then z (ties,
/// within a cell, by id), as (id, rank) sorted by id. Ids must be distinct.
///
/// Row by row rather than along a Z-order curve: the pairs a kernel reads
/// then come from three streams moving forward through memory (this cell
/// row, the next row, the next layer), which the hardware prefetcher
/// follows; Z order keeps each octant compact but jumps between them, and
/// on an already layered settled bed it ran 10–15 % slower than the input
/// order, where cell rows ran as fast or faster (docs/performance.md).
pub fn ranks(particles: impl Iterator<Item = (u64, DVec3, f64)>) -> Vec<(u64, u64)> {
    let list: Vec<(u64, DVec3, f64)> = particles.collect();
    let finite = || list.iter().map(|p| p.1).filter(|p| p.is_finite());
    let lo = finite().fold(DVec3::INFINITY, DVec3::min);
    let lo = if lo.is_finite() { lo } else { DVec3::ZERO };
    let mut radii: Vec<f64> = list
        .iter()
        .map(|p| p.2)
        .filter(|r| r.is_finite() && *r > 0.0)
        .collect();
    let cell = if radii.is_empty() {
        1.0
    } else {
        let mid = radii.len() / 2;
        2.0 * *radii.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    // NaN maps to cell 0 (`as` saturates): such a particle stops the run at
    // its first neighbour search anyway, with its id named.
    let c = |x: f64, lo: f64| ((x - lo) / cell).floor().clamp(0.0, MAX_CELLS) as u64;
    let mut coded: Vec<(u64, u64)> = list
        .iter()
        .map(|&(id, p, _)| {
            (
                (c(p.z, lo.z) << 42) | (c(p.y, lo.y) << 21) | c(p.x, lo.x),
                id,
            )
        })
        .collect();
    coded.sort_unstable();
    let mut out: Vec<(u64, u64)> = coded
        .iter()
        .enumerate()
        .map(|(rank, &(_, id))| (id, rank as u64))
        .collect();
    out.sort_unstable();
    out
}

/// The rank of `id` in `order` (sorted by id); a particle outside it ranks
/// after all of them, by id.
#[inline]
pub fn rank_of(order: &[(u64, u64)], id: u64) -> u64 {
    match order.binary_search_by_key(&id, |r| r.0) {
        Ok(k) => order[k].1,
        Err(_) => order.len() as u64 + id,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_swept_x_fastest_then_y_then_z() {
        // A 4 × 4 × 4 lattice of touching beads listed with x slowest and
        // ids scrambled: the ranks visit it x fastest.
        let mut list = Vec::new();
        for x in 0..4u64 {
            for y in 0..4u64 {
                for z in 0..4u64 {
                    let id = ((x * 16 + y * 4 + z) * 37) % 64;
                    let p = DVec3::new(x as f64, y as f64, z as f64) * 2e-3;
                    // Cells of 1.6 mm: the beads' cells are x, y, z, far from any cell edge.
                    list.push((id, p, 0.8e-3));
                }
            }
        }
        let r = ranks(list.iter().copied());
        assert_eq!(r.len(), 64);
        let rank = |id: u64| rank_of(&r, id);
        for &(id, p, _) in &list {
            let cell = (p / 2e-3).round();
            assert_eq!(((p / 1.6e-3).floor()), cell);
            let want = (cell.z * 16.0 + cell.y * 4.0 + cell.x) as u64;
            assert_eq!(rank(id), want, "id {id} at {p:?}");
        }
        assert_eq!(rank_of(&r, 1000), 64 + 1000, "a later particle ranks after");
    }

    #[test]
    fn auto_sorts_from_the_threshold_on() {
        assert!(!ParticleOrder::Auto.sorts(AUTO_FROM - 1));
        assert!(ParticleOrder::Auto.sorts(AUTO_FROM));
        assert!(!ParticleOrder::Id.sorts(1 << 20));
        assert!(ParticleOrder::Cells.sorts(2));
        // A non-finite position does not poison the others' codes.
        let r = ranks(
            [
                (5, DVec3::new(f64::NAN, 0.0, 0.0), 1.0),
                (6, DVec3::ONE * 3.0, 1.0),
                (7, DVec3::ZERO, 1.0),
            ]
            .into_iter(),
        );
        assert_eq!(r.len(), 3);
        // Against the ids' order: the cells, not the tie-break, decide.
        assert!(rank_of(&r, 7) < rank_of(&r, 6));
    }
}
