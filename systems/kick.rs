//! `kick`: the second half-kick v_{n+1} = v_{n+½} + (h/2) a_{n+1}, then the
//! velocity-level constant-torque rolling/twisting impulses (the clamp after
//! the kick, docs/physics.md §3), the non-finite guard, the energy-ledger update,
//! and the write-back of the new state to the entities.
//!
//! The guard runs before anything is written back, so when it fires the
//! entities still hold the last good state.

use rayon::prelude::*;

use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{Dyn, Resources};
use crate::engine::schedule::{Stage, System};
use crate::laws::rt::apply_impulse;

#[derive(Default)]
pub struct Kick {
    /// The order the constant-torque impulses are applied in, rebuilt with
    /// the pair list.
    order: ImpulseOrder,
}

impl System for Kick {
    fn name(&self) -> &'static str {
        "kick"
    }
    fn stage(&self) -> Stage {
        Stage::Kick
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let h = res.clock.h;
        // One pass: the kick, the non-finite guard and the power the driven
        // particles deliver (computed from the evaluated forces before the kick).
        let kick = !res.clock.priming;
        let half = 0.5 * h;
        let st = &mut res.state;
        let chunk = |d: &mut [Dyn], im: &[f64], ii: &[f64], first: usize| -> (Option<usize>, f64) {
            let mut bad = None;
            let mut p = 0.0;
            for k in 0..d.len() {
                let x = &mut d[k];
                // v·0 is 0 for a finite v and NaN otherwise, and a sum of
                // zeros cannot overflow: one branch-free test per particle
                // instead of fifteen short-circuited ones.
                let zero =
                    x.pos * 0.0 + x.vel * 0.0 + x.force * 0.0 + x.torque * 0.0 + x.omega * 0.0;
                if bad.is_none() && zero.element_sum() != 0.0 {
                    bad = Some(first + k);
                }
                if im[k] == 0.0 {
                    p -= x.force.dot(x.vel_pred);
                }
                if ii[k] == 0.0 {
                    p -= x.torque.dot(x.omega_pred);
                }
                if kick {
                    x.vel += x.force * (half * im[k]);
                    x.omega += x.torque * (half * ii[k]);
                }
            }
            (bad, p)
        };
        let (bad, p) = if res.params.parallel {
            let parts: Vec<(Option<usize>, f64)> = st
                .dy
                .par_chunks_mut(CHUNK)
                .zip(st.inv_mass.par_chunks(CHUNK))
                .zip(st.inv_inertia.par_chunks(CHUNK))
                .enumerate()
                .map(|(c, ((d, im), ii))| chunk(d, im, ii, c * CHUNK))
                .collect();
            parts
                .into_iter()
                .fold((None, 0.0), |(b, p), (b2, p2)| (b.or(b2), p + p2))
        } else {
            // Chunk by chunk, folded as the parallel path folds.
            let n = st.dy.len();
            let mut acc = (None, 0.0);
            for c in 0..n.div_ceil(CHUNK) {
                let r = c * CHUNK..((c + 1) * CHUNK).min(n);
                let (b2, p2) = chunk(
                    &mut st.dy[r.clone()],
                    &st.inv_mass[r.clone()],
                    &st.inv_inertia[r],
                    c * CHUNK,
                );
                acc = (acc.0.or(b2), acc.1 + p2);
            }
            acc
        };
        if let Some(k) = bad {
            return Err(non_finite(res, k));
        }
        res.energy.powers.prescribed += p;
        if kick && res.contacts.friction_orders {
            self.order.refresh(res);
            friction_impulses(res, &mut self.order, h);
        }
        update_ledger(res, h);
        if !res.clock.priming {
            res.clock.step += 1;
        }
        Ok(())
    }
}

/// The numerical-instability error for particle slot `k`.
fn non_finite(res: &Resources, k: usize) -> SimError {
    let st = &res.state;
    let d = &st.dy[k];
    let what = if !d.force.is_finite() {
        "non-finite force"
    } else if !d.torque.is_finite() {
        "non-finite torque"
    } else if !d.vel.is_finite() {
        "non-finite velocity"
    } else if !d.pos.is_finite() {
        "non-finite position"
    } else {
        "non-finite spin"
    };
    // The shortest collision time among the contacts in play.
    let (pl, wl) = (&res.contacts.pairs, &res.contacts.wall_pairs);
    let tau_min = pl
        .hist
        .iter()
        .zip(&pl.rt)
        .chain(wl.hist.iter().zip(&wl.rt))
        .filter(|(h, r)| h.active && r.tau > 0.0)
        .map(|(_, r)| r.tau)
        .fold(f64::INFINITY, f64::min);
    let hint = if tau_min.is_finite() {
        format!(
            "The step h = {:.3e} s is {:.2} steps per shortest collision time ({:.3e} s); below ~3 the leapfrog is unstable (ω h > 2). Use `dt: Auto(steps_per_collision: 50)` or check the stiffnesses.",
            res.clock.h,
            tau_min / res.clock.h.max(1e-300),
            tau_min
        )
    } else {
        "Check the scene's stiffnesses, masses and time step.".to_string()
    };
    SimError::Numerical {
        step: res.clock.step + 1,
        time: res.clock.time,
        last_good_step: res.clock.step,
        particles: vec![st.id[k]],
        cause: format!("{what} on particle {}", st.id[k]),
        hint,
    }
}

/// The pair impulses in wavefront order: each pair's level is one more
/// than the highest level among the earlier pairs (in id order) that share
/// a particle with it, and the impulses run level by level, by key within a
/// level. Each particle therefore sees its impulses in key order, exactly
/// as a key-order sweep applies them, so the spins come out the same bits;
/// but the impulses of one level touch disjoint particles, and the core
/// overlaps their square roots and divisions instead of waiting on one
/// chain (a particle's pairs are adjacent in key order, and in a key-order
/// sweep each impulse waits on the previous one through i's spin).
#[derive(Default)]
struct ImpulseOrder {
    generation: Option<u64>,
    pairs: Vec<u32>,
    /// Each pair's removed (rolling, twisting) energy, summed in key order
    /// afterwards so that the sum's rounding does not depend on the order.
    removed: Vec<(f64, f64)>,
}

impl ImpulseOrder {
    /// Rebuilt when the pair list's generation or length changes: the slot
    /// columns `i`, `j` change only at a neighbour rebuild, which bumps the
    /// generation (bond breaks change a pair's bond and history, never its
    /// slots; a restored run builds a fresh `Kick`).
    fn refresh(&mut self, res: &Resources) {
        let pl = &res.contacts.pairs;
        // The work orders exist for every listed pair whenever they are used.
        let n = pl.friction.len();
        if self.generation == Some(pl.generation) && self.pairs.len() == n {
            return;
        }
        self.generation = Some(pl.generation);
        // The sweep runs in the order of the pairs' particle ids, also when
        // the slots are sorted by cell (`neighbour.order`): an impulse that
        // stops a relative spin depends on the spins the earlier ones left,
        // so the order changes the result at first order, and the memory
        // order must not. (Without the sort, id order is key order.)
        let st = &res.state;
        let mut seq: Vec<u32> = (0..n as u32).collect();
        if !st.in_id_order() {
            seq.sort_unstable_by_key(|&k| {
                let (a, b) = (
                    st.id[pl.i[k as usize] as usize],
                    st.id[pl.j[k as usize] as usize],
                );
                (a.min(b), a.max(b))
            });
        }
        let mut last = vec![0u32; st.len()];
        let mut level = vec![0u32; n];
        for &k in &seq {
            let (i, j) = (pl.i[k as usize] as usize, pl.j[k as usize] as usize);
            let l = last[i].max(last[j]) + 1;
            last[i] = l;
            last[j] = l;
            level[k as usize] = l;
        }
        // A stable sort by level keeps the sweep's order within a level.
        self.pairs = seq;
        self.pairs.sort_by_key(|&k| level[k as usize]);
        self.removed.clear();
        self.removed.resize(n, (0.0, 0.0));
    }
}

/// Constant-torque rolling/twisting: pairs in the wavefront order of
/// [`ImpulseOrder`] (the result of one key-order Gauss–Seidel sweep), then
/// walls in wall-list order, so each impulse sees the spins its
/// predecessors left and the result is independent of threads.
fn friction_impulses(res: &mut Resources, order: &mut ImpulseOrder, h: f64) {
    let mut removed = (0.0, 0.0);
    let st = &mut res.state;
    let pl = &res.contacts.pairs;
    // A slice, not the vector: the spin stores would otherwise make the
    // compiler reload its pointer and length for every pair.
    let (dy, inv_inertia): (&mut [Dyn], &[f64]) = (&mut st.dy, &st.inv_inertia);
    for &k in &order.pairs {
        let k = k as usize;
        let o = &pl.friction[k];
        if o.roll_cap == 0.0 && o.twist_cap == 0.0 {
            continue;
        }
        let (i, j) = (pl.i[k] as usize, pl.j[k] as usize);
        let (ii, ij) = (inv_inertia[i], inv_inertia[j]);
        let mut wi = dy[i].omega;
        let mut wj = dy[j].omega;
        order.removed[k] = apply_impulse(o, &mut wi, Some(&mut wj), ii, ij, h);
        dy[i].omega = wi;
        dy[j].omega = wj;
    }
    for k in 0..pl.friction.len() {
        let o = &pl.friction[k];
        if o.roll_cap == 0.0 && o.twist_cap == 0.0 {
            continue;
        }
        removed.0 += order.removed[k].0;
        removed.1 += order.removed[k].1;
    }
    let wl = &res.contacts.wall_pairs;
    for k in 0..wl.friction.len() {
        let o = &wl.friction[k];
        if o.roll_cap == 0.0 && o.twist_cap == 0.0 {
            continue;
        }
        let s = wl.slot[k] as usize;
        let r = apply_impulse(o, &mut st.dy[s].omega, None, st.inv_inertia[s], 0.0, h);
        removed.0 += r.0;
        removed.1 += r.1;
    }
    res.energy.ledger.rolling_impulse += removed.0;
    res.energy.ledger.twisting_impulse += removed.1;
}

/// Trapezoid rule over force evaluations: ∫P dt += h/2 (P_n + P_{n+1}).
fn update_ledger(res: &mut Resources, h: f64) {
    if !res.params.energy_ledger {
        return;
    }
    let l = &mut res.energy.ledger;
    let now = res.energy.powers;
    if res.clock.priming || !l.initialised {
        l.last = now;
        l.initialised = true;
        crate::engine::ledger::initialise(res);
        return;
    }
    let half = 0.5 * h;
    let mut step = l.last;
    step.add(&now);
    macro_rules! acc {
        ($($f:ident),*) => { $( l.int.$f += half * step.$f; )* };
    }
    acc!(
        normal_damping,
        tangential_damping,
        rolling_damping,
        twisting_damping,
        bond_damping,
        other_total,
        walls,
        prescribed,
        gravity,
        external
    );
    l.int.spring_work += now.spring_work;
    l.int.rolling_spring_work += now.rolling_spring_work;
    l.int.twisting_spring_work += now.twisting_spring_work;
    l.last = now;
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::engine::testkit;
    use crate::systems::{drift::Drift, gravity};

    #[test]
    fn free_fall_is_exact_for_the_leapfrog() {
        // Constant acceleration: kick–drift–kick reproduces x = v t + g t²/2 to round-off.
        let mut world = testkit::world(&[testkit::bead(0, DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0))]);
        let h = 1e-4;
        let mut res = testkit::resources(testkit::glass(None), h);
        let g = DVec3::new(0.0, 0.0, -9.81);
        let mut grav = gravity::Gravity {
            spec: gravity::Spec { g, tilt: None },
        };
        res.clock.priming = true;
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        grav.run(&mut world, &mut res).unwrap();
        Kick::default().run(&mut world, &mut res).unwrap();
        res.clock.priming = false;
        res.clock.h = h;
        for _ in 0..1000 {
            Drift.run(&mut world, &mut res).unwrap();
            grav.run(&mut world, &mut res).unwrap();
            Kick::default().run(&mut world, &mut res).unwrap();
        }
        let t = 1000.0 * h;
        let d = res.state.dy[0];
        let want = DVec3::new(t, 0.0, 0.5 * g.z * t * t);
        assert!((d.pos - want).length() < 1e-12, "{:?} vs {want:?}", d.pos);
        assert!((d.vel - DVec3::new(1.0, 0.0, g.z * t)).length() < 1e-12);
        assert_eq!(res.clock.step, 1000);
        // The ledger books gravity's work as the kinetic energy gained.
        let l = crate::engine::ledger::report(&mut res);
        assert!(
            (l.work_gravity - (l.kinetic_translational - l.initial_total)).abs()
                < 1e-12 * l.work_gravity
        );
    }

    fn v3(rng: &mut rand_chacha::ChaCha8Rng, s: f64) -> DVec3 {
        use rand::RngExt;
        DVec3::new(
            rng.random_range(-s..s),
            rng.random_range(-s..s),
            rng.random_range(-s..s),
        )
    }

    /// `count` distinct random pairs of `n` slots as the pair list's slot
    /// and key columns (keys built from the slots).
    fn random_pairs(rng: &mut rand_chacha::ChaCha8Rng, n: u32, count: usize, res: &mut Resources) {
        use rand::RngExt;
        let mut keys = std::collections::BTreeSet::new();
        while keys.len() < count {
            let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
            if a != b {
                keys.insert((a.min(b), a.max(b)));
            }
        }
        let pl = &mut res.contacts.pairs;
        (pl.i, pl.j) = keys.iter().copied().unzip();
        pl.key = keys
            .iter()
            .map(|&(a, b)| (u64::from(a) << 32) | u64::from(b))
            .collect();
    }

    /// The wavefront order gives the same bits as a plain key-order sweep
    /// on a random contact graph (each particle in many pairs, caps that
    /// stop some spins and slide others), and it does reorder the pairs,
    /// so a level rule that lost a dependency (j's, say) would show here.
    #[test]
    fn wavefront_impulses_equal_a_key_order_sweep_bit_for_bit() {
        use crate::engine::resources::FrictionOrder;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 40;
        let beads: Vec<_> = (0..n)
            .map(|k| testkit::bead(k as u64, DVec3::new(0.01 * k as f64, 0.0, 0.0), DVec3::ZERO))
            .collect();
        let mut world = testkit::world(&beads);
        let h = 1e-6;
        let mut res = testkit::resources(testkit::glass(None), h);
        Drift.run(&mut world, &mut res).unwrap();
        random_pairs(&mut rng, n as u32, 160, &mut res);
        let pl = &mut res.contacts.pairs;
        pl.friction = (0..pl.i.len())
            .map(|k| FrictionOrder {
                n: v3(&mut rng, 1.0).normalize(),
                // Some pairs idle, the rest with caps from gentle to stopping.
                roll_cap: if k % 7 == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..2e-3)
                },
                twist_cap: if k % 5 == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..2e-3)
                },
            })
            .collect();
        pl.generation = 1;
        for d in &mut res.state.dy {
            d.omega = v3(&mut rng, 50.0);
        }
        let mut want = res.state.clone();
        let mut want_removed = (0.0, 0.0);
        for k in 0..pl.friction.len() {
            let o = &pl.friction[k];
            if o.roll_cap == 0.0 && o.twist_cap == 0.0 {
                continue;
            }
            let (i, j) = (pl.i[k] as usize, pl.j[k] as usize);
            let (ii, ij) = (want.inv_inertia[i], want.inv_inertia[j]);
            let (mut wi, mut wj) = (want.dy[i].omega, want.dy[j].omega);
            let r = apply_impulse(o, &mut wi, Some(&mut wj), ii, ij, h);
            want.dy[i].omega = wi;
            want.dy[j].omega = wj;
            want_removed.0 += r.0;
            want_removed.1 += r.1;
        }
        let mut order = ImpulseOrder::default();
        order.refresh(&res);
        assert_ne!(
            order.pairs,
            (0..160).collect::<Vec<u32>>(),
            "the test must reorder"
        );
        friction_impulses(&mut res, &mut order, h);
        for (a, b) in res.state.dy.iter().zip(&want.dy) {
            assert_eq!(
                a.omega.to_array().map(f64::to_bits),
                b.omega.to_array().map(f64::to_bits)
            );
        }
        assert_ne!(want_removed.0, 0.0);
        assert_eq!(
            res.energy.ledger.rolling_impulse.to_bits(),
            want_removed.0.to_bits()
        );
        assert_eq!(
            res.energy.ledger.twisting_impulse.to_bits(),
            want_removed.1.to_bits()
        );
    }

    /// Slots sorted by cell (`neighbour.order`) are not in id order; the
    /// impulses must still come out as one sweep in id order, bit for bit,
    /// and a sweep in slot order must differ (else this proves nothing).
    #[test]
    fn impulses_sweep_in_id_order_when_slots_are_not() {
        use crate::engine::resources::FrictionOrder;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 30u64;
        let beads: Vec<_> = (0..n)
            .map(|k| testkit::bead(k, DVec3::new(0.01 * k as f64, 0.0, 0.0), DVec3::ZERO))
            .collect();
        let mut world = testkit::world(&beads);
        let h = 1e-6;
        let mut res = testkit::resources(testkit::glass(None), h);
        Drift.run(&mut world, &mut res).unwrap();
        // Slot s holds id perm[s]: as if the slots were sorted by cell.
        let mut perm: Vec<u64> = (0..n).collect();
        for i in (1..perm.len()).rev() {
            perm.swap(i, rng.random_range(0..=i));
        }
        res.state.id = perm.clone();
        let mut by_id: Vec<u32> = (0..n as u32).collect();
        by_id.sort_unstable_by_key(|&s| perm[s as usize]);
        res.state.by_id = by_id;
        assert!(!res.state.in_id_order());
        random_pairs(&mut rng, n as u32, 120, &mut res);
        let pl = &mut res.contacts.pairs;
        // Caps large enough that most impulses stop their pair's relative
        // spin: then each depends on what the earlier ones left.
        pl.friction = (0..pl.i.len())
            .map(|_| FrictionOrder {
                n: v3(&mut rng, 1.0).normalize(),
                roll_cap: rng.random_range(0.0..5e-2),
                twist_cap: rng.random_range(0.0..5e-2),
            })
            .collect();
        pl.generation = 1;
        for d in &mut res.state.dy {
            d.omega = v3(&mut rng, 50.0);
        }
        let sweep = |res: &Resources, order: &[usize]| {
            let mut st = res.state.clone();
            let pl = &res.contacts.pairs;
            for &k in order {
                let (i, j) = (pl.i[k] as usize, pl.j[k] as usize);
                let (ii, ij) = (st.inv_inertia[i], st.inv_inertia[j]);
                let (mut wi, mut wj) = (st.dy[i].omega, st.dy[j].omega);
                apply_impulse(&pl.friction[k], &mut wi, Some(&mut wj), ii, ij, h);
                st.dy[i].omega = wi;
                st.dy[j].omega = wj;
            }
            st.dy
                .iter()
                .map(|d| d.omega.to_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        let mut by_ids: Vec<usize> = (0..res.contacts.pairs.len()).collect();
        by_ids.sort_by_key(|&k| {
            let (a, b) = (
                perm[res.contacts.pairs.i[k] as usize],
                perm[res.contacts.pairs.j[k] as usize],
            );
            (a.min(b), a.max(b))
        });
        let want = sweep(&res, &by_ids);
        let in_slot_order = sweep(&res, &(0..res.contacts.pairs.len()).collect::<Vec<_>>());
        assert_ne!(want, in_slot_order, "the test must depend on the order");
        let mut order = ImpulseOrder::default();
        order.refresh(&res);
        friction_impulses(&mut res, &mut order, h);
        let got: Vec<_> = res
            .state
            .dy
            .iter()
            .map(|d| d.omega.to_array().map(f64::to_bits))
            .collect();
        assert!(got == want, "the impulses did not sweep in id order");
    }

    #[test]
    fn a_non_finite_force_stops_the_step_and_names_the_particle() {
        let mut world = testkit::world(&[testkit::bead(7, DVec3::ZERO, DVec3::ZERO)]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        Drift.run(&mut world, &mut res).unwrap();
        res.state.dy[0].force = DVec3::new(f64::NAN, 0.0, 0.0);
        let e = Kick::default()
            .run(&mut world, &mut res)
            .unwrap_err()
            .to_string();
        assert!(e.contains("non-finite force on particle 7"), "{e}");
        assert_eq!(res.clock.step, 0, "the failed step is not counted");
    }
}
