//! Gravitationally bound clumps: clumps (bonded or touching components)
//! that are bound to each other as two point masses are merged into one.
//!
//! Two clumps A and B belong together when their mutual two-body energy is
//! negative, E = ½ μ |v_A − v_B|² − G M_A M_B / |x_A − x_B| < 0 with μ the
//! reduced mass and x, v their centres of mass and velocities. Merging runs
//! in passes: clumps are ranked by (mass descending, label ascending); in
//! each pass every clump is joined to the higher-ranked clump it is most
//! bound to, if any; the pass's merges are applied and clumps recomputed;
//! passes repeat until one merges nothing. The ranking, the tie-breaks and
//! every sum (in index order) depend on the state alone, and labels stay the
//! smallest particle id of the merged set (the union–find's rule), so the
//! result is deterministic. A pass costs O(C²) for C clumps; the labeller
//! runs at output intervals only.

use glam::DVec3;

use super::fragments::UnionFind;

/// Most merge passes (each merges at least one pair, so this only bounds pathological cases).
pub const MAX_PASSES: usize = 64;

#[derive(Debug, Clone, Copy)]
struct Clump {
    label: u64,
    /// Any member index (to union through).
    member: usize,
    mass: f64,
    com: DVec3,
    vel: DVec3,
}

/// The clumps of the included particles under the current unions,
/// ranked by (mass descending, label ascending).
fn clumps(
    uf: &mut UnionFind,
    mass: &[f64],
    pos: &[DVec3],
    vel: &[DVec3],
    include: &[bool],
) -> Vec<Clump> {
    let labels = uf.labels();
    let mut idx: Vec<usize> = (0..labels.len()).filter(|&i| include[i]).collect();
    idx.sort_by_key(|&i| (labels[i], i));
    let mut out: Vec<Clump> = Vec::new();
    for i in idx {
        match out.last_mut() {
            Some(c) if c.label == labels[i] => {
                c.mass += mass[i];
                c.com += pos[i] * mass[i];
                c.vel += vel[i] * mass[i];
            }
            _ => out.push(Clump {
                label: labels[i],
                member: i,
                mass: mass[i],
                com: pos[i] * mass[i],
                vel: vel[i] * mass[i],
            }),
        }
    }
    for c in &mut out {
        c.com /= c.mass;
        c.vel /= c.mass;
    }
    out.sort_by(|a, b| b.mass.total_cmp(&a.mass).then(a.label.cmp(&b.label)));
    out
}

/// Two-body energy of a pair of clumps \[J\].
fn energy(a: &Clump, b: &Clump, g: f64) -> f64 {
    let mu = a.mass * b.mass / (a.mass + b.mass);
    let d = (a.com - b.com).length();
    0.5 * mu * (a.vel - b.vel).length_squared() - g * a.mass * b.mass / d
}

/// Merge bound clumps into `uf`. Returns the number of merges made.
/// Particles with `include[i] == false` (projectiles) take no part.
pub fn merge_bound(
    uf: &mut UnionFind,
    mass: &[f64],
    pos: &[DVec3],
    vel: &[DVec3],
    include: &[bool],
    g: f64,
) -> usize {
    let mut merges = 0;
    for _ in 0..MAX_PASSES {
        let cl = clumps(uf, mass, pos, vel, include);
        let mut joins = Vec::new();
        for b in 1..cl.len() {
            let mut best = (0.0, usize::MAX);
            for a in 0..b {
                let e = energy(&cl[a], &cl[b], g);
                if e < best.0 {
                    best = (e, a);
                }
            }
            if best.1 != usize::MAX {
                joins.push((cl[best.1].member, cl[b].member));
            }
        }
        if joins.is_empty() {
            break;
        }
        for (a, b) in joins {
            if uf.union(a, b).expect("member indices are in range") {
                merges += 1;
            }
        }
    }
    merges
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(pos: &[DVec3], vel: &[DVec3], mass: &[f64], g: f64) -> Vec<u64> {
        let mut uf = UnionFind::new((0..pos.len() as u64).map(|i| 100 + i).collect());
        let include = vec![true; pos.len()];
        merge_bound(&mut uf, mass, pos, vel, &include, g);
        uf.labels()
    }

    #[test]
    fn a_slow_pair_is_bound_and_a_fast_one_escapes() {
        let pos = [DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0)];
        let mass = [1.0, 1.0];
        // Escape speed of the relative motion: v² = 2 G (m₁ + m₂) / d = 4.
        let slow = [DVec3::ZERO, DVec3::new(0.0, 1.9, 0.0)];
        let fast = [DVec3::ZERO, DVec3::new(0.0, 2.1, 0.0)];
        assert_eq!(run(&pos, &slow, &mass, 1.0), vec![100, 100]);
        assert_eq!(run(&pos, &fast, &mass, 1.0), vec![100, 101]);
    }

    #[test]
    fn merged_clumps_bind_what_neither_binds_alone_and_projectiles_stay_out() {
        // Two unit masses at ±1 on x, at rest: bound. A third at x = 10 moving
        // at 0.72 (v² = 0.518): the escape speed from the nearer single mass
        // (d = 9) is v² = 2 G (1 + 1)/9 = 0.444, from the merged pair (mass 2,
        // d = 10) v² = 2 G (2 + 1)/10 = 0.6: free of either, bound to both.
        let pos = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, 0.0),
        ];
        let vel = [DVec3::ZERO, DVec3::ZERO, DVec3::new(0.0, 0.72, 0.0)];
        let mass = [1.0, 1.0, 1.0];
        assert_eq!(run(&pos, &vel, &mass, 1.0), vec![100, 100, 100]);
        let mut uf = UnionFind::new(vec![100, 101, 102]);
        merge_bound(&mut uf, &mass, &pos, &vel, &[true, true, false], 1.0);
        assert_eq!(uf.labels(), vec![100, 100, 102]);
    }
}
