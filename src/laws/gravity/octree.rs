//! A Barnes–Hut octree with quadrupole moments.
//!
//! Built from scratch for every evaluation (positions change every step,
//! and a build costs a few per cent of a walk), in a canonical order: the
//! particles are sorted by (Morton key of their position in the bounding
//! cube, index), and the tree is laid out depth-first with the children of
//! a node in Morton-digit order, each node knowing where its subtree ends.
//! A walk is then a loop over that array (no stack): accept a node when the
//! target is farther from its centre of mass than side/θ + δ (δ = offset of
//! the centre of mass from the node's geometric centre, which guards
//! against the classic failure of the bare s/d < θ test when the mass sits
//! in one corner), otherwise descend; leaves are summed particle by particle.
//! The particles of one group (a node of at most [`GROUP_SIZE`] particles)
//! share one walk, tested against the group's bounding sphere, so each of
//! them meets that criterion.
//! With θ ≤ 1 a node containing the target is always opened (its
//! distance is below √3/2 · side + δ), so no particle ever sees itself in a
//! multipole.

use glam::DVec3;
use rayon::prelude::*;

use super::multipole::{Cells, Lanes, Points, Sym, m2p_run, p2p_run};
use super::{Field, GravityError, Kernel};

/// Most particles a leaf holds (below the deepest level).
pub const LEAF_SIZE: usize = 8;
/// Levels of the Morton key (21 bits per axis in a u64).
const LEVELS: u32 = 21;

#[derive(Debug, Clone, Copy, Default)]
struct Node {
    com: DVec3,
    mass: f64,
    quad: Sym,
    /// Squared acceptance distance (side/θ + δ)².
    open2: f64,
    /// Range of sorted particles.
    first: u32,
    count: u32,
    /// Index of the first node after this subtree.
    next: u32,
    leaf: bool,
}

/// The tree over one set of positions and masses.
#[derive(Debug, Clone, Default)]
pub struct Octree {
    nodes: Vec<Node>,
    /// (Morton key, index), sorted.
    keys: Vec<(u64, u32)>,
    /// Rank in the sorted order of each index.
    rank: Vec<u32>,
    /// Positions and masses in sorted order, and the same as arrays for the kernels.
    spos: Vec<DVec3>,
    smass: Vec<f64>,
    soa: Points,
    theta: f64,
}

/// Spread the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

impl Octree {
    pub fn new() -> Octree {
        Octree::default()
    }

    /// Nodes in the tree (for the cost study).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// (Re)build over `pos` and `mass` for opening angle θ ∈ (0, 1],
    /// reusing this tree's buffers.
    pub fn build(&mut self, pos: &[DVec3], mass: &[f64], theta: f64) -> Result<(), GravityError> {
        if mass.len() != pos.len() {
            return Err(GravityError::Length {
                what: "masses",
                expected: pos.len(),
                found: mass.len(),
            });
        }
        super::check_params(Some(theta), 0.0, 1.0)?;
        self.theta = theta;
        self.nodes.clear();
        let n = pos.len();
        if n == 0 {
            return Ok(());
        }
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let mut side = (hi - lo).max_element();
        if !(side.is_finite() && side > 0.0) {
            // One particle, coincident ones, or a non-finite position (which the
            // kick's guard reports right after this force stage): any cube works.
            side = 1.0;
            lo = if lo.is_finite() { lo } else { DVec3::ZERO };
        }
        // Pad so the largest coordinate maps strictly inside the last cell.
        side *= 1.0 + 1e-9;
        let cells = (1u64 << LEVELS) as f64;
        let scale = cells / side;
        let max = (1u64 << LEVELS) - 1;
        let cell = |x: f64| ((x * scale) as u64).min(max);
        self.keys.clear();
        self.keys.extend(pos.iter().enumerate().map(|(i, p)| {
            let q = *p - lo;
            (
                spread(cell(q.x)) | (spread(cell(q.y)) << 1) | (spread(cell(q.z)) << 2),
                i as u32,
            )
        }));
        // Keys are unique with the index, so the sorted order is canonical.
        self.keys.sort_unstable();
        self.rank.resize(n, 0);
        self.spos.clear();
        self.smass.clear();
        self.soa.clear();
        for (r, &(_, i)) in self.keys.iter().enumerate() {
            self.rank[i as usize] = r as u32;
            self.spos.push(pos[i as usize]);
            self.smass.push(mass[i as usize]);
            self.soa.push(pos[i as usize], mass[i as usize]);
        }
        self.subtree(0, n, 0, lo, side);
        Ok(())
    }

    /// Build the subtree over sorted particles [a, b) in the cube at
    /// `corner` of edge `side`, at `level`; returns its node index.
    fn subtree(&mut self, a: usize, b: usize, level: u32, corner: DVec3, side: f64) -> usize {
        let idx = self.nodes.len();
        self.nodes.push(Node::default());
        let (mut m, mut com, mut quad) = (0.0, DVec3::ZERO, Sym::default());
        let leaf = b - a <= LEAF_SIZE || level == LEVELS;
        if leaf {
            for q in a..b {
                m += self.smass[q];
                com += self.spos[q] * self.smass[q];
            }
            com = if m > 0.0 {
                com / m
            } else {
                corner + 0.5 * side
            };
            for q in a..b {
                quad.add(&Sym::outer(self.smass[q], self.spos[q] - com));
            }
        } else {
            let shift = 3 * (LEVELS - 1 - level);
            let half = 0.5 * side;
            let mut children = [usize::MAX; 8];
            let mut start = a;
            for (digit, slot) in children.iter_mut().enumerate() {
                // Keys share every digit above `level`, so each digit is a contiguous run.
                let end = start
                    + self.keys[start..b]
                        .partition_point(|&(k, _)| ((k >> shift) & 7) as usize <= digit);
                if end > start {
                    let off = DVec3::new(
                        (digit & 1) as f64,
                        ((digit >> 1) & 1) as f64,
                        ((digit >> 2) & 1) as f64,
                    );
                    *slot = self.subtree(start, end, level + 1, corner + off * half, half);
                }
                start = end;
            }
            for &c in children.iter().filter(|&&c| c != usize::MAX) {
                m += self.nodes[c].mass;
                com += self.nodes[c].com * self.nodes[c].mass;
            }
            com = if m > 0.0 {
                com / m
            } else {
                corner + 0.5 * side
            };
            for &c in children.iter().filter(|&&c| c != usize::MAX) {
                let ch = self.nodes[c];
                quad.add(&ch.quad);
                quad.add(&Sym::outer(ch.mass, ch.com - com));
            }
        }
        let delta = (com - (corner + DVec3::splat(0.5 * side))).length();
        let open = side / self.theta + delta;
        let next = self.nodes.len() as u32;
        self.nodes[idx] = Node {
            com,
            mass: m,
            quad,
            open2: open * open,
            first: a as u32,
            count: (b - a) as u32,
            next,
            leaf,
        };
        idx
    }

    /// The field on every particle of the group `g` (sorted ranks
    /// [first, first + count)), into `out` (one entry per member, in rank
    /// order): (acceleration, potential per unit mass).
    ///
    /// One walk serves the whole group: a node is accepted when the group's
    /// bounding sphere (centre of mass, radius b) lies wholly beyond the
    /// node's acceptance distance, d − b > side/θ + δ, so every member meets
    /// the per-particle criterion; the accepted nodes and the leaves to sum
    /// particle by particle are collected once, then every member sums the
    /// same lists in the same order. The group's own leaves always land in
    /// the particle list (d < b), where each member skips itself.
    fn group(&self, g: &Node, k: Kernel, lists: &mut Lists, out: &mut [(DVec3, f64)]) {
        self.lists(g, lists);
        lists.cells.clear();
        for &m in &lists.nodes {
            let nd = &self.nodes[m as usize];
            lists.cells.push(nd.com, nd.mass, &nd.quad);
        }
        let a = g.first as usize;
        for (t, o) in out.iter_mut().enumerate() {
            let s = a + t;
            let x = self.spos[s];
            let mut acc = Lanes::default();
            m2p_run(x, &lists.cells, k.eps2, &mut acc);
            for &(f, cnt) in &lists.leaves {
                let (f, e) = (f as usize, (f + cnt) as usize);
                // The target's own leaf: the runs on either side of it.
                if (f..e).contains(&s) {
                    p2p_run(x, &self.soa, f, s, k.eps2, &mut acc);
                    p2p_run(x, &self.soa, s + 1, e, k.eps2, &mut acc);
                } else {
                    p2p_run(x, &self.soa, f, e, k.eps2, &mut acc);
                }
            }
            let (acc, pot) = acc.total();
            *o = (acc * -k.g, pot * -k.g);
        }
    }

    /// The interaction lists of group `g`.
    fn lists(&self, g: &Node, lists: &mut Lists) {
        let (a, n) = (g.first as usize, g.count as usize);
        let c = g.com;
        let b = (a..a + n)
            .map(|q| (self.spos[q] - c).length())
            .fold(0.0, f64::max);
        lists.nodes.clear();
        lists.leaves.clear();
        let mut i = 0;
        while i < self.nodes.len() {
            let nd = &self.nodes[i];
            let d = (c - nd.com).length() - b;
            if d > 0.0 && d * d > nd.open2 {
                lists.nodes.push(i as u32);
                i = nd.next as usize;
            } else if nd.leaf {
                lists.leaves.push((nd.first, nd.count));
                i = nd.next as usize;
            } else {
                i += 1;
            }
        }
    }

    /// The walk groups: the largest nodes holding at most [`GROUP_SIZE`]
    /// particles (or leaves), in depth-first order, which partitions the
    /// sorted ranks in order.
    fn groups(&self) -> Vec<&Node> {
        let mut out = Vec::new();
        let mut i = 0;
        while i < self.nodes.len() {
            let nd = &self.nodes[i];
            if nd.leaf || nd.count as usize <= GROUP_SIZE {
                out.push(nd);
                i = nd.next as usize;
            } else {
                i += 1;
            }
        }
        out
    }

    /// Interactions one evaluation sums: (node–particle, particle–particle),
    /// a measure of cost that does not depend on the machine.
    pub fn interactions(&self) -> (u64, u64) {
        let mut lists = Lists::default();
        let (mut m, mut p) = (0u64, 0u64);
        for g in self.groups() {
            self.lists(g, &mut lists);
            let n = g.count as u64;
            m += n * lists.nodes.len() as u64;
            p += n * lists.leaves.iter().map(|l| l.1 as u64).sum::<u64>() - n;
        }
        (m, p)
    }

    /// The field on every particle, indexed like the input positions.
    /// Groups are taken in sorted order, in fixed chunks.
    pub fn field(&self, k: Kernel, parallel: bool) -> Field {
        let n = self.spos.len();
        let groups: Vec<&Node> = self.groups();
        let eval = |ls: &[&Node]| {
            let mut lists = Lists::default();
            let mut out = Vec::with_capacity(ls.len() * GROUP_SIZE);
            for g in ls {
                let at = out.len();
                out.resize(at + g.count as usize, (DVec3::ZERO, 0.0));
                self.group(g, k, &mut lists, &mut out[at..]);
            }
            out
        };
        let parts: Vec<Vec<(DVec3, f64)>> = if parallel {
            groups.par_chunks(GROUP_CHUNK).map(eval).collect()
        } else {
            groups.chunks(GROUP_CHUNK).map(eval).collect()
        };
        // Groups partition the sorted ranks in order, so the parts concatenate to rank order.
        let mut f = Field::zeros(n);
        for (r, v) in parts.into_iter().flatten().enumerate() {
            let i = self.keys[r].1 as usize;
            (f.acc[i], f.pot[i]) = v;
        }
        f
    }
}

/// Groups per parallel task (a constant: the split never depends on the pool).
const GROUP_CHUNK: usize = 8;

/// Most particles of a walk group.
pub const GROUP_SIZE: usize = 16;

/// One group's interaction lists (scratch).
#[derive(Default)]
struct Lists {
    nodes: Vec<u32>,
    leaves: Vec<(u32, u32)>,
    cells: Cells,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::gravity::direct;

    /// A seeded cloud: a dense clump inside a sparse halo, so the tree has deep and shallow parts.
    fn cloud(n: usize) -> (Vec<DVec3>, Vec<f64>) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pos = (0..n)
            .map(|i| {
                let s = if i % 3 == 0 { 0.1 } else { 1.0 };
                DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ) * s
            })
            .collect();
        let mass = (0..n).map(|i| 1.0 + (i % 5) as f64 * 0.25).collect();
        (pos, mass)
    }

    fn errors(n: usize, theta: f64) -> Vec<f64> {
        let (pos, mass) = cloud(n);
        let k = Kernel::new(1.0, 0.0);
        let exact = direct(&pos, &mass, k, false).unwrap();
        let mut t = Octree::new();
        t.build(&pos, &mass, theta).unwrap();
        let f = t.field(k, false);
        let mut e: Vec<f64> = (0..n)
            .map(|i| (f.acc[i] - exact.acc[i]).length() / exact.acc[i].length())
            .collect();
        e.sort_by(f64::total_cmp);
        e
    }

    #[test]
    fn the_tree_matches_the_direct_sum_and_improves_as_theta_falls() {
        let mut last_med = f64::INFINITY;
        for theta in [1.0, 0.7, 0.5, 0.3] {
            let e = errors(2000, theta);
            let (med, p99) = (e[e.len() / 2], e[e.len() * 99 / 100]);
            assert!(
                med < 2e-2 * theta.powi(3) + 1e-9,
                "θ {theta}: median {med:e}"
            );
            assert!(p99 < 0.1 * theta.powi(2), "θ {theta}: p99 {p99:e}");
            assert!(med < last_med, "θ {theta}: {med:e} after {last_med:e}");
            last_med = med;
        }
        // Tiny θ opens every node: the direct sum up to summation order.
        let e = errors(300, 0.01);
        assert!(e[e.len() - 1] < 1e-12, "{:e}", e[e.len() - 1]);
    }

    #[test]
    fn the_potential_energy_matches_and_the_walk_is_thread_independent() {
        let (pos, mass) = cloud(3000);
        let k = Kernel::new(1.0, 0.01);
        let exact = direct(&pos, &mass, k, true)
            .unwrap()
            .potential_energy(&mass);
        let mut t = Octree::new();
        t.build(&pos, &mass, 0.5).unwrap();
        let serial = t.field(k, false);
        let par = t.field(k, true);
        assert_eq!(serial, par);
        let w = serial.potential_energy(&mass);
        assert!(((w - exact) / exact).abs() < 1e-4, "{w} vs {exact}");
        // Rebuilding in place gives the same tree.
        t.build(&pos, &mass, 0.5).unwrap();
        assert_eq!(t.field(k, false), serial);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| t.field(k, true)), serial);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let mut t = Octree::new();
        t.build(&[], &[], 0.5).unwrap();
        assert_eq!(t.field(Kernel::new(1.0, 0.0), false), Field::zeros(0));
        // One particle feels nothing.
        t.build(&[DVec3::ONE], &[2.0], 0.5).unwrap();
        assert_eq!(t.field(Kernel::new(1.0, 0.0), false).acc[0], DVec3::ZERO);
        // Many coincident particles end in one deep leaf; softening keeps them finite.
        let pos = vec![DVec3::new(1.0, 2.0, 3.0); 40];
        let mass = vec![1.0; 40];
        t.build(&pos, &mass, 0.5).unwrap();
        let f = t.field(Kernel::new(1.0, 0.1), false);
        assert!(f.acc.iter().all(|a| *a == DVec3::ZERO));
        assert!((f.pot[0] + 39.0 / 0.1).abs() < 1e-9);
        // A non-finite position builds (the kick guard reports it).
        let pos = vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::ONE];
        t.build(&pos, &[1.0; 3], 0.5).unwrap();
        let _ = t.field(Kernel::new(1.0, 0.0), false);
        assert!(t.build(&pos, &[1.0; 2], 0.5).is_err());
        assert!(t.build(&pos, &[1.0; 3], 1.5).is_err());
    }
}
