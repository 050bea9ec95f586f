//! The order particles sit in memory (`neighbour.order`).
//!
//! The pair kernels read both particles of every pair. In id order, the
//! neighbours of a particle from a file whose rows are not sorted in space
//! sit anywhere in memory, and every pair misses the caches: a jittered
//! lattice of 10⁵ beads listed in random order ran 2.9× slower than the
//! same lattice listed row by row (docs/performance.md). Sorted along a
//! space-filling curve (Morton's Z order) through the initial state, the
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
    /// Sorted along Morton's Z-order curve through the initial positions,
    /// whatever the scene's size.
    SpaceFillingCurve,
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
            ParticleOrder::SpaceFillingCurve => true,
        }
    }
}

/// Spreads the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Morton code of `p` in the box `lo`..`lo + span` on a 2²¹ grid a side.
fn morton(p: DVec3, lo: DVec3, span: DVec3) -> u64 {
    let q = |x: f64, lo: f64, span: f64| {
        // NaN maps to 0 (`as` saturates): such a particle stops the run at
        // its first neighbour search anyway, with its id named.
        let t = if span > 0.0 { (x - lo) / span } else { 0.0 };
        (t * 2_097_151.0).clamp(0.0, 2_097_151.0) as u64
    };
    spread(q(p.x, lo.x, span.x))
        | (spread(q(p.y, lo.y, span.y)) << 1)
        | (spread(q(p.z, lo.z, span.z)) << 2)
}

/// The ranks of particles (id, position): their places along the Z-order
/// curve through the box that holds them (ties by id), as (id, rank) sorted
/// by id. Ids must be distinct.
pub fn ranks(particles: impl Iterator<Item = (u64, DVec3)>) -> Vec<(u64, u64)> {
    let list: Vec<(u64, DVec3)> = particles.collect();
    let finite = || list.iter().map(|p| p.1).filter(|p| p.is_finite());
    let lo = finite().fold(DVec3::INFINITY, DVec3::min);
    let hi = finite().fold(DVec3::NEG_INFINITY, DVec3::max);
    let (lo, span) = if lo.is_finite() {
        (lo, hi - lo)
    } else {
        (DVec3::ZERO, DVec3::ZERO)
    };
    let mut coded: Vec<(u64, u64)> = list
        .iter()
        .map(|&(id, p)| (morton(p, lo, span), id))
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
    fn the_z_order_visits_a_lattice_cell_by_cell() {
        // A 4 × 4 × 4 lattice listed with x slowest: the curve visits each
        // 2 × 2 × 2 block whole before the next.
        let mut list = Vec::new();
        for x in 0..4 {
            for y in 0..4 {
                for z in 0..4 {
                    let id = (x * 16 + y * 4 + z) as u64;
                    list.push((id, DVec3::new(x as f64, y as f64, z as f64)));
                }
            }
        }
        let r = ranks(list.iter().copied());
        assert_eq!(r.len(), 64);
        let mut by_rank: Vec<(u64, u64)> = r.iter().map(|&(id, k)| (k, id)).collect();
        by_rank.sort_unstable();
        let ranks_seen: Vec<u64> = by_rank.iter().map(|p| p.0).collect();
        assert_eq!(ranks_seen, (0..64).collect::<Vec<_>>(), "ranks are 0..n");
        for block in by_rank.chunks(8) {
            let corner = |id: u64| (id / 16 / 2, id / 4 % 4 / 2, id % 4 / 2);
            let c0 = corner(block[0].1);
            assert!(block.iter().all(|p| corner(p.1) == c0), "{block:?}");
        }
        // The first cell is the one at the box's low corner.
        assert_eq!(by_rank[0].1, 0);
        assert_eq!(rank_of(&r, 0), 0);
        assert_eq!(rank_of(&r, 1000), 64 + 1000, "a later particle ranks after");
    }

    #[test]
    fn auto_sorts_from_the_threshold_on() {
        assert!(!ParticleOrder::Auto.sorts(AUTO_FROM - 1));
        assert!(ParticleOrder::Auto.sorts(AUTO_FROM));
        assert!(!ParticleOrder::Id.sorts(1 << 20));
        assert!(ParticleOrder::SpaceFillingCurve.sorts(2));
        // A non-finite position does not poison the others' codes.
        let r = ranks(
            [
                (5, DVec3::new(f64::NAN, 0.0, 0.0)),
                (6, DVec3::ZERO),
                (7, DVec3::ONE),
            ]
            .into_iter(),
        );
        assert_eq!(r.len(), 3);
        assert!(rank_of(&r, 6) < rank_of(&r, 7));
    }
}
