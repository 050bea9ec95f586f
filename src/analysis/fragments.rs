//! Fragment labelling: connected components of particles joined by intact
//! bonds, and per-fragment mass, centre of mass and velocity.
//!
//! Everything here is deterministic by construction. Component labels are the
//! smallest particle id (the `u64` inside `ParticleId`) in the component (a
//! minimum does not depend on the order bonds are visited), fragments are
//! grouped by sorting rather than hashing, and every sum runs in ascending particle-index order, so two runs
//! over the same state give bit-identical fragments regardless of how the bond
//! list was produced (e.g. by a parallel contact search).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Bad arguments to the fragment routines. These are caller bugs rather than
/// bad physics, but they are reported instead of panicking so that a long
/// batch run can log them and carry on.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FragmentError {
    /// A particle index past the end of the union–find structure.
    #[error("particle index {index} is out of range (only {len} particles)")]
    IndexOutOfRange {
        /// The offending index.
        index: usize,
        /// Number of particles.
        len: usize,
    },
    /// Per-particle arrays of different lengths.
    #[error("`{what}` has {found} entries but `labels` has {expected}")]
    LengthMismatch {
        /// Name of the argument that is too short or too long.
        what: &'static str,
        /// Length of `labels`.
        expected: usize,
        /// Length of the offending argument.
        found: usize,
    },
    /// An included particle whose mass is zero, negative or not finite: it
    /// would make a mass fraction or centre of mass meaningless.
    #[error("particle index {index} has invalid mass {mass} (must be finite and > 0)")]
    InvalidMass {
        /// Index of the particle.
        index: usize,
        /// Its mass.
        mass: f64,
    },
}

/// Disjoint-set forest over dense indices `0..n` whose component label is the
/// smallest particle id (a `u64`) in the component.
///
/// The root of every tree is the member with the smallest id (ties, which only
/// arise with duplicate ids, go to the smaller index). That makes the root —
/// and so every label — a function of the component's membership alone, not
/// of the union order. Path halving keeps `find` near-constant without
/// recursion.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<usize>,
    ids: Vec<u64>,
}

impl UnionFind {
    /// One singleton set per index; `ids[i]` is the id of the particle at
    /// index `i`.
    pub fn new(ids: Vec<u64>) -> Self {
        let parent = (0..ids.len()).collect();
        Self { parent, ids }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.parent.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    fn check(&self, index: usize) -> Result<(), FragmentError> {
        if index < self.parent.len() {
            Ok(())
        } else {
            Err(FragmentError::IndexOutOfRange {
                index,
                len: self.parent.len(),
            })
        }
    }

    /// Root index of `i`'s tree; `i` must be in range.
    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            let grandparent = self.parent[self.parent[i]];
            self.parent[i] = grandparent;
            i = grandparent;
        }
        i
    }

    /// Orders roots so the smaller id wins; the index tie-break keeps the
    /// result order-independent even if ids repeat.
    fn precedes(&self, a: usize, b: usize) -> bool {
        (self.ids[a], a) < (self.ids[b], b)
    }

    /// Merges the sets containing `a` and `b`. Returns `Ok(true)` if they were
    /// separate.
    pub fn union(&mut self, a: usize, b: usize) -> Result<bool, FragmentError> {
        self.check(a)?;
        self.check(b)?;
        let ra = self.find(a);
        let rb = self.find(b);
        if ra == rb {
            return Ok(false);
        }
        if self.precedes(ra, rb) {
            self.parent[rb] = ra;
        } else {
            self.parent[ra] = rb;
        }
        Ok(true)
    }

    /// Smallest id in the component containing index `i`.
    pub fn label(&mut self, i: usize) -> Result<u64, FragmentError> {
        self.check(i)?;
        let root = self.find(i);
        Ok(self.ids[root])
    }

    /// Labels of all indices, in index order.
    pub fn labels(&mut self) -> Vec<u64> {
        (0..self.parent.len())
            .map(|i| {
                let root = self.find(i);
                self.ids[root]
            })
            .collect()
    }
}

/// Labels every particle with the smallest id in its bonded component.
/// `bonds` are pairs of dense indices into `ids`.
pub fn label_components<I>(ids: &[u64], bonds: I) -> Result<Vec<u64>, FragmentError>
where
    I: IntoIterator<Item = (usize, usize)>,
{
    let mut uf = UnionFind::new(ids.to_vec());
    for (a, b) in bonds {
        uf.union(a, b)?;
    }
    Ok(uf.labels())
}

/// One fragment: a bonded component of included particles. (The per-particle
/// label component `components::Fragment` holds just the `label`.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fragment {
    /// Smallest particle id in the fragment.
    pub label: u64,
    /// Number of particles.
    pub count: usize,
    /// Total mass.
    pub mass: f64,
    /// Mass relative to the total mass of all included particles (g_i = m_i / M_t).
    pub mass_fraction: f64,
    /// Mass-weighted centre of mass.
    pub com: [f64; 3],
    /// Mass-weighted (centre-of-mass) velocity.
    pub velocity: [f64; 3],
}

/// Groups included particles by label into fragments.
///
/// `include[i] == false` drops particle `i` entirely (used for the projectile,
/// which must count neither as a fragment nor towards the target mass M_t).
/// Fragments come sorted by descending mass, then ascending label. An empty
/// selection yields no fragments.
pub fn fragments_from_labels(
    labels: &[u64],
    masses: &[f64],
    positions: &[[f64; 3]],
    velocities: &[[f64; 3]],
    include: &[bool],
) -> Result<Vec<Fragment>, FragmentError> {
    let n = labels.len();
    for (what, found) in [
        ("masses", masses.len()),
        ("positions", positions.len()),
        ("velocities", velocities.len()),
        ("include", include.len()),
    ] {
        if found != n {
            return Err(FragmentError::LengthMismatch {
                what,
                expected: n,
                found,
            });
        }
    }

    let mut members: Vec<usize> = (0..n).filter(|&i| include[i]).collect();
    for &i in &members {
        let mass = masses[i];
        if !(mass.is_finite() && mass > 0.0) {
            return Err(FragmentError::InvalidMass { index: i, mass });
        }
    }
    // `members` is already in index order, so the total is an index-order sum.
    let total_mass: f64 = members.iter().map(|&i| masses[i]).sum();

    // A stable sort keeps ascending index order inside each label group, which
    // fixes the summation order below without any hashing.
    members.sort_by_key(|&i| labels[i]);

    let mut fragments = Vec::new();
    for group in members.chunk_by(|&a, &b| labels[a] == labels[b]) {
        let mut mass = 0.0;
        let mut moment = [0.0; 3];
        let mut momentum = [0.0; 3];
        for &i in group {
            let m = masses[i];
            mass += m;
            for k in 0..3 {
                moment[k] += m * positions[i][k];
                momentum[k] += m * velocities[i][k];
            }
        }
        fragments.push(Fragment {
            label: labels[group[0]],
            count: group.len(),
            mass,
            mass_fraction: mass / total_mass,
            com: moment.map(|p| p / mass),
            velocity: momentum.map(|p| p / mass),
        });
    }
    fragments.sort_by(|a, b| b.mass.total_cmp(&a.mass).then(a.label.cmp(&b.label)));
    Ok(fragments)
}

/// Mass fractions g_i of the fragments, in the fragments' order.
pub fn mass_fractions(fragments: &[Fragment]) -> Vec<f64> {
    fragments.iter().map(|f| f.mass_fraction).collect()
}

/// Largest-remnant fraction M_lr / M_t (0 when there are no fragments).
pub fn largest_fraction(fragments: &[Fragment]) -> f64 {
    fragments
        .iter()
        .map(|f| f.mass_fraction)
        .fold(0.0, f64::max)
}

/// Number of fragments consisting of a single particle.
pub fn single_particle_count(fragments: &[Fragment]) -> usize {
    fragments.iter().filter(|f| f.count == 1).count()
}

/// Σ g_i²: the mass-weighted mean fragment fraction, 1 for an intact target
/// and → 0 for complete disintegration.
pub fn sum_squared_fractions(fractions: &[f64]) -> f64 {
    fractions.iter().map(|g| g * g).sum()
}

/// The headline numbers of a fragment distribution.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FragmentSummary {
    /// Number of fragments.
    pub fragment_count: usize,
    /// Largest-remnant fraction M_lr / M_t.
    pub largest_fraction: f64,
    /// Number of single-particle fragments.
    pub single_particle_count: usize,
    /// Σ g_i².
    pub sum_squared_fractions: f64,
}

impl FragmentSummary {
    /// Summarises a fragment list.
    pub fn from_fragments(fragments: &[Fragment]) -> Self {
        Self {
            fragment_count: fragments.len(),
            largest_fraction: largest_fraction(fragments),
            single_particle_count: single_particle_count(fragments),
            sum_squared_fractions: sum_squared_fractions(&mass_fractions(fragments)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels_for(ids: &[u64], edges: &[(usize, usize)]) -> Vec<u64> {
        label_components(ids, edges.iter().copied()).unwrap()
    }

    /// Heap's algorithm, so the permutation test needs no extra crate.
    fn permutations<T: Clone>(items: &[T]) -> Vec<Vec<T>> {
        fn heap<T: Clone>(k: usize, a: &mut Vec<T>, out: &mut Vec<Vec<T>>) {
            if k <= 1 {
                out.push(a.clone());
                return;
            }
            for i in 0..k {
                heap(k - 1, a, out);
                let j = if k.is_multiple_of(2) { i } else { 0 };
                a.swap(j, k - 1);
            }
        }
        let mut a = items.to_vec();
        let mut out = Vec::new();
        heap(a.len(), &mut a, &mut out);
        out
    }

    #[test]
    fn labels_independent_of_union_order() {
        // Ids deliberately not monotone in index so "smallest id" differs from
        // "smallest index".
        let ids = [40, 7, 99, 3, 12, 55, 8];
        let edges = [(0, 1), (1, 2), (3, 4), (4, 0), (5, 6)];
        let expected = vec![3, 3, 3, 3, 3, 8, 8];
        let perms = permutations(&edges);
        assert_eq!(perms.len(), 120);
        for perm in perms {
            assert_eq!(labels_for(&ids, &perm), expected, "order {perm:?}");
            // Reversing each edge must not matter either.
            let flipped: Vec<_> = perm.iter().map(|&(a, b)| (b, a)).collect();
            assert_eq!(labels_for(&ids, &flipped), expected);
        }
    }

    #[test]
    fn chain_ring_and_isolated_nodes() {
        let ids: Vec<u64> = (0..10).map(|i| 100 - i).collect();
        // Chain 0-1-2-3, ring 4-5-6-4, 7, 8, 9 isolated.
        let edges = [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6), (6, 4)];
        let labels = labels_for(&ids, &edges);
        assert_eq!(labels, vec![97, 97, 97, 97, 94, 94, 94, 93, 92, 91]);

        let mut uf = UnionFind::new(ids.clone());
        for &(a, b) in &edges[..5] {
            assert!(uf.union(a, b).unwrap());
        }
        // Closing the ring joins nothing new.
        assert!(!uf.union(6, 4).unwrap());
        assert_eq!(uf.label(9).unwrap(), 91);
    }

    #[test]
    fn long_chain_both_directions() {
        let n = 1000;
        let ids: Vec<u64> = (0..n as u64).map(|i| i * 3 + 5).collect();
        let forward: Vec<_> = (0..n - 1).map(|i| (i, i + 1)).collect();
        let backward: Vec<_> = forward.iter().rev().map(|&(a, b)| (b, a)).collect();
        assert!(labels_for(&ids, &forward).iter().all(|&l| l == 5));
        assert!(labels_for(&ids, &backward).iter().all(|&l| l == 5));
    }

    #[test]
    fn removing_a_bond_splits_a_component() {
        let ids = [10, 20, 30, 40, 50, 60];
        let mut edges = vec![(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)];
        assert!(labels_for(&ids, &edges).iter().all(|&l| l == 10));
        // Breaking the middle bond, as a failing bond would, then relabelling
        // from scratch.
        edges.retain(|&e| e != (2, 3));
        assert_eq!(labels_for(&ids, &edges), vec![10, 10, 10, 40, 40, 40]);
    }

    #[test]
    fn out_of_range_is_an_error_not_a_panic() {
        let mut uf = UnionFind::new(vec![1, 2]);
        assert_eq!(
            uf.union(0, 2),
            Err(FragmentError::IndexOutOfRange { index: 2, len: 2 })
        );
        assert!(uf.label(5).is_err());
        assert!(label_components(&[1], [(0, 1)]).is_err());
        assert!(UnionFind::new(Vec::new()).is_empty());
    }

    #[test]
    fn fragment_masses_com_velocity_and_order() {
        // Two fragments: {0, 2} with label 5 and {1, 3} with label 2, plus a
        // projectile (index 4) that is excluded.
        let labels = [5, 2, 5, 2, 9];
        let masses = [1.0, 1.0, 3.0, 1.0, 100.0];
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [4.0, 0.0, 0.0],
            [3.0, 1.0, -1.0],
            [50.0, 50.0, 50.0],
        ];
        let velocities = [
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 2.0],
            [9.0, 9.0, 9.0],
        ];
        let include = [true, true, true, true, false];
        let frags =
            fragments_from_labels(&labels, &masses, &positions, &velocities, &include).unwrap();
        assert_eq!(frags.len(), 2);
        let a = &frags[0];
        assert_eq!((a.label, a.count, a.mass), (5, 2, 4.0));
        assert_eq!(a.mass_fraction, 4.0 / 6.0);
        assert_eq!(a.com, [3.0, 0.0, 0.0]);
        assert_eq!(a.velocity, [-0.5, 0.0, 0.0]);
        let b = &frags[1];
        assert_eq!((b.label, b.count, b.mass), (2, 2, 2.0));
        assert_eq!(b.mass_fraction, 2.0 / 6.0);
        assert_eq!(b.com, [2.0, 1.0, 0.0]);
        assert_eq!(b.velocity, [0.0, 1.0, 1.0]);

        let summary = FragmentSummary::from_fragments(&frags);
        assert_eq!(summary.fragment_count, 2);
        assert_eq!(summary.largest_fraction, 4.0 / 6.0);
        assert_eq!(summary.single_particle_count, 0);
        assert!((summary.sum_squared_fractions - 5.0 / 9.0).abs() < 1e-15);
    }

    #[test]
    fn equal_masses_sort_by_label_and_singles_are_counted() {
        let labels = [7, 3, 1, 3];
        let masses = [1.0, 0.5, 1.0, 0.5];
        let zero = [[0.0; 3]; 4];
        let frags = fragments_from_labels(&labels, &masses, &zero, &zero, &[true; 4]).unwrap();
        let order: Vec<_> = frags.iter().map(|f| (f.label, f.count)).collect();
        assert_eq!(order, vec![(1, 1), (3, 2), (7, 1)]);
        assert_eq!(single_particle_count(&frags), 2);
        let total: f64 = mass_fractions(&frags).iter().sum();
        assert!((total - 1.0).abs() < 1e-15);
    }

    #[test]
    fn fragments_are_independent_of_index_permutation_up_to_rounding() {
        // Same physical state stored in two index orders gives the same
        // fragments (sums may differ in the last bit only).
        let labels = [1, 1, 2, 1, 2];
        let masses = [0.1, 0.2, 0.3, 0.4, 0.5];
        let pos: Vec<[f64; 3]> = (0..5).map(|i| [i as f64, 0.0, 0.0]).collect();
        let f1 = fragments_from_labels(&labels, &masses, &pos, &pos, &[true; 5]).unwrap();
        let perm = [4, 2, 0, 3, 1];
        let l2: Vec<_> = perm.iter().map(|&i| labels[i]).collect();
        let m2: Vec<_> = perm.iter().map(|&i| masses[i]).collect();
        let p2: Vec<_> = perm.iter().map(|&i| pos[i]).collect();
        let f2 = fragments_from_labels(&l2, &m2, &p2, &p2, &[true; 5]).unwrap();
        assert_eq!(f1.len(), f2.len());
        for (a, b) in f1.iter().zip(&f2) {
            assert_eq!((a.label, a.count), (b.label, b.count));
            assert!((a.mass - b.mass).abs() < 1e-15);
            assert!((a.com[0] - b.com[0]).abs() < 1e-14);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let z = [[0.0; 3]; 2];
        assert!(matches!(
            fragments_from_labels(&[1, 2], &[1.0], &z, &z, &[true; 2]),
            Err(FragmentError::LengthMismatch { what: "masses", .. })
        ));
        assert!(matches!(
            fragments_from_labels(&[1, 2], &[1.0, 1.0], &z, &z, &[true]),
            Err(FragmentError::LengthMismatch {
                what: "include",
                ..
            })
        ));
        assert!(matches!(
            fragments_from_labels(&[1, 2], &[1.0, f64::NAN], &z, &z, &[true; 2]),
            Err(FragmentError::InvalidMass { index: 1, .. })
        ));
        // An excluded particle may have any mass.
        let ok = fragments_from_labels(&[1, 2], &[1.0, -1.0], &z, &z, &[true, false]).unwrap();
        assert_eq!(ok.len(), 1);
        assert_eq!(ok[0].mass_fraction, 1.0);
        // Nothing included: no fragments, no division by zero.
        let none = fragments_from_labels(&[1, 2], &[1.0, 1.0], &z, &z, &[false; 2]).unwrap();
        assert!(none.is_empty());
        assert_eq!(largest_fraction(&none), 0.0);
    }
}
