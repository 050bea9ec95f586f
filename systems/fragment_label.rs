//! `fragment_label`: fragments are the connected components of particles
//! joined by intact bonds (optionally also by touching: centre distance ≤
//! L (s_i + s_j), friends-of-friends), found by union–find with no hashing.
//! Each fragment is labelled by its smallest `ParticleId`, so labels never
//! depend on order or threads. Projectiles keep their own id as label and are
//! excluded from the target statistics (mass fractions are of the target).
//!
//! With `link: Bound(..)` the bonded-or-touching clumps are then merged
//! while they are gravitationally bound to each other as two point masses
//! (`src/analysis/bound.rs`): the clumps a self-gravitating aggregate
//! reaccumulates into, or that orbit each other, count as one.
//!
//! Runs at output intervals, at log intervals when a stop rule needs it, and
//! at the end. The `FragmentsSeparated` stop rule reads its labels
//! (`stop_when`).

use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::analysis::{FragmentSummary, UnionFind, fragments_from_labels};
use crate::engine::error::SimError;
use crate::engine::resources::{FragmentState, Resources};
use crate::scene::schema::StopRule;
use crate::engine::schedule::{Stage, System};

/// `FragmentLabel()` (bonds only) or `FragmentLabel(link: BondsAndTouching(factor: 1.1))`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// What links two particles into one fragment. Default `Bonds`.
    #[serde(default)]
    pub link: Link,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Link {
    /// Intact bonds only (the paper's definition).
    #[default]
    Bonds,
    /// Intact bonds, and touching particles: centre distance ≤ factor × (s_i + s_j). `factor` default 1.1.
    BondsAndTouching {
        #[serde(default = "default_factor")]
        factor: f64,
    },
    /// Intact bonds and touching (`factor`, default 1.1), then clumps merged
    /// while their mutual two-body energy is negative. `g_const` \[m³ kg⁻¹ s⁻²\]
    /// defaults to the scene's `SelfGravity` one (one of the two is required).
    Bound {
        #[serde(default = "default_factor")]
        factor: f64,
        #[serde(default)]
        g_const: Option<f64>,
    },
}

fn default_factor() -> f64 {
    1.1
}

pub fn build(spec: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    let mut link = spec.link;
    if let Link::BondsAndTouching { factor } | Link::Bound { factor, .. } = link
        && !(factor.is_finite() && (1.0..=3.0).contains(&factor))
    {
        return Err(format!("`link.factor` must be in [1, 3], got {factor}").into());
    }
    if let Link::Bound { g_const, .. } = &mut link {
        let scene_g = ctx.scene.effects.iter().find_map(|e| match e {
            crate::systems::Effect::SelfGravity(s) => Some(s.g_const),
            _ => None,
        });
        match g_const.or(scene_g) {
            Some(g) if g.is_finite() && g > 0.0 => *g_const = Some(g),
            Some(g) => return Err(format!("`link.g_const` must be finite and > 0, got {g}").into()),
            None => {
                return Err(
                    "`link: Bound` needs G: name `SelfGravity` in `effects` or give `link.g_const`"
                        .into(),
                );
            }
        }
    }
    let dt = ctx.dt;
    let run = &ctx.scene.run;
    let every = run
        .output_interval
        .as_ref()
        .map(|s| crate::engine::sim::Cadence::new(s, dt));
    let stop = run.stop_when.clone();
    let log_every = crate::engine::sim::log_cadence(ctx.scene, dt);
    Ok(Box::new(FragmentLabel {
        link,
        every,
        log_every,
        stop,
    }))
}

pub struct FragmentLabel {
    pub link: Link,
    every: Option<crate::engine::sim::Cadence>,
    log_every: crate::engine::sim::Cadence,
    stop: Option<StopRule>,
}

impl System for FragmentLabel {
    fn name(&self) -> &'static str {
        "fragment_label"
    }
    fn stage(&self) -> Stage {
        Stage::PostStep
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let step = res.clock.step;
        let at_output = res.clock.priming || self.every.is_some_and(|e| e.due(step, res.clock.time, res.clock.h));
        let at_log = self.stop.is_some() && self.log_every.due(step, res.clock.time, res.clock.h);
        if at_output || at_log {
            res.fragments = Some(label(res, self.link));
        }
        Ok(())
    }
    fn finish(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        res.fragments = Some(label(res, self.link));
        Ok(())
    }
}

/// Label the current state. (`Bound` without a `g_const` merges nothing
/// beyond touching; `build` always resolves it.)
pub fn label(res: &Resources, link: Link) -> FragmentState {
    let st = &res.state;
    // Everything below runs over particles in id order (`row`), whatever
    // order the slots are in, so that the sums come out as `sinter analyze`
    // makes them from particles.csv, bit for bit.
    let order: Vec<usize> = st.id_order().collect();
    let mut row = vec![0usize; order.len()];
    for (r, &s) in order.iter().enumerate() {
        row[s] = r;
    }
    let mut uf = UnionFind::new(order.iter().map(|&s| st.id[s]).collect());
    for k in 0..res.bonds.table.len() {
        if res.bonds.table.intact[k] {
            let (i, j) = (res.bonds.table.i[k] as usize, res.bonds.table.j[k] as usize);
            let _ = uf.union(row[i], row[j]);
        }
    }
    if let Link::BondsAndTouching { factor } | Link::Bound { factor, .. } = link {
        for k in 0..res.contacts.pairs.len() {
            let (i, j) = (res.contacts.pairs.i[k] as usize, res.contacts.pairs.j[k] as usize);
            if st.projectile[i] || st.projectile[j] {
                continue;
            }
            let cut = factor * (st.radius[i] + st.radius[j]);
            if (st.dy[j].pos - st.dy[i].pos).length_squared() <= cut * cut {
                let _ = uf.union(row[i], row[j]);
            }
        }
    }
    let include: Vec<bool> = order.iter().map(|&s| !st.projectile[s]).collect();
    let mass: Vec<f64> = order.iter().map(|&s| st.mass[s]).collect();
    if let Link::Bound {
        g_const: Some(g), ..
    } = link
    {
        let pos: Vec<glam::DVec3> = order.iter().map(|&s| st.dy[s].pos).collect();
        let vel: Vec<glam::DVec3> = order.iter().map(|&s| st.dy[s].vel).collect();
        crate::analysis::bound::merge_bound(&mut uf, &mass, &pos, &vel, &include, g);
    }
    let by_row = uf.labels();
    let pos: Vec<[f64; 3]> = order.iter().map(|&s| st.dy[s].pos.to_array()).collect();
    let vel: Vec<[f64; 3]> = order.iter().map(|&s| st.dy[s].vel.to_array()).collect();
    let list = fragments_from_labels(&by_row, &mass, &pos, &vel, &include).unwrap_or_default();
    // Labels per slot, as the outputs index them.
    let labels: Vec<u64> = row.iter().map(|&r| by_row[r]).collect();
    let summary = FragmentSummary::from_fragments(&list);
    FragmentState {
        step: res.clock.step,
        labels,
        list,
        summary,
    }
}

/// Whether two different target fragments are in contact now.
pub fn fragments_touch(res: &Resources) -> bool {
    let Some(f) = &res.fragments else { return true };
    let st = &res.state;
    (0..res.contacts.pairs.len()).any(|k| {
        let (i, j) = (res.contacts.pairs.i[k] as usize, res.contacts.pairs.j[k] as usize);
        res.contacts.pairs.hist[k].active
            && !st.projectile[i]
            && !st.projectile[j]
            && f.labels[i] != f.labels[j]
    })
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::engine::resources::pair_key;
    use crate::engine::testkit;

    /// Resources over `n` beads with the given bonds (slot pairs) put in the table directly.
    fn with_bonds(n: u64, bonds: &[(u32, u32)]) -> Resources {
        let ps: Vec<_> = (0..n)
            .map(|i| testkit::bead(10 + i, DVec3::new(i as f64, 0.0, 0.0), DVec3::ZERO))
            .collect();
        let mut world = testkit::world(&ps);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.clock.h = 0.0;
        crate::systems::drift::Drift
            .run(&mut world, &mut res)
            .unwrap();
        let mut sorted = bonds.to_vec();
        sorted.sort_by_key(|&(a, b)| pair_key(10 + a as u64, 10 + b as u64));
        for &(a, b) in &sorted {
            res.bonds.table.key.push(pair_key(10 + a as u64, 10 + b as u64));
            res.bonds.table.i.push(a.min(b));
            res.bonds.table.j.push(a.max(b));
            res.bonds.table.intact.push(true);
        }
        res
    }

    #[test]
    fn labels_are_the_smallest_id_of_each_bonded_component() {
        // A chain 0-1-2, a ring 3-4-5-3, isolated 6, a pair 7-8.
        let mut res = with_bonds(9, &[(1, 2), (0, 1), (4, 5), (3, 4), (5, 3), (7, 8)]);
        let f = label(&res, Link::Bonds);
        assert_eq!(f.labels, vec![10, 10, 10, 13, 13, 13, 16, 17, 17]);
        assert_eq!(f.summary.fragment_count, 4);
        assert_eq!(f.summary.single_particle_count, 1);
        // Break the chain's middle bond mid-run: 0 | 1-2.
        let k = res
            .bonds
            .table.key
            .iter()
            .position(|&k| k == pair_key(10, 11))
            .unwrap();
        res.bonds.table.intact[k] = false;
        let f = label(&res, Link::Bonds);
        assert_eq!(f.labels, vec![10, 11, 11, 13, 13, 13, 16, 17, 17]);
        assert_eq!(f.summary.fragment_count, 5);
        assert!((f.summary.largest_fraction - 3.0 / 9.0).abs() < 1e-12);
    }

    #[test]
    fn bound_clumps_merge_and_unbound_ones_do_not() {
        // Three beads 1 m apart, never touching: with a huge G the slow ones
        // are bound; the third is shot away faster than escape speed.
        let mut res = with_bonds(3, &[]);
        res.state.dy[2].vel = DVec3::new(0.0, 50.0, 0.0);
        let m = res.state.mass[0];
        // Escape speed from the first two at d ≈ 1.5 m: v² = 2 G (3m)/1.5.
        let g = 10.0 / m;
        assert_eq!(label(&res, Link::BondsAndTouching { factor: 1.1 }).summary.fragment_count, 3);
        let f = label(&res, Link::Bound { factor: 1.1, g_const: Some(g) });
        assert_eq!(f.labels, vec![10, 10, 12]);
        res.state.dy[2].vel = DVec3::new(0.0, 1.0, 0.0);
        let f = label(&res, Link::Bound { factor: 1.1, g_const: Some(g) });
        assert_eq!(f.labels, vec![10, 10, 10]);
        assert_eq!(f.summary.fragment_count, 1);
    }

    #[test]
    fn touching_particles_join_only_with_the_friends_of_friends_link() {
        // Beads 1 m apart never touch; put two of them 4.9 mm apart (< 1.1 × 4.8 mm).
        let mut res = with_bonds(3, &[]);
        res.state.dy[1].pos = DVec3::new(4.9e-3, 0.0, 0.0);
        res.state.dy[0].pos = DVec3::ZERO;
        res.flags.rebuild_neighbours = true;
        let mut world = hecs::World::new();
        crate::systems::neighbour_search::NeighbourSearch::new(true, false)
            .run(&mut world, &mut res)
            .unwrap();
        assert_eq!(label(&res, Link::Bonds).summary.fragment_count, 3);
        let f = label(&res, Link::BondsAndTouching { factor: 1.1 });
        assert_eq!(f.labels[0], f.labels[1]);
        assert_eq!(f.summary.fragment_count, 2);
    }
}
