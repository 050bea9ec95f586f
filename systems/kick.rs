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
pub struct Kick;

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
            friction_impulses(res, h);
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
    let tau_min = res
        .contacts
        .pairs
        .hist
        .iter()
        .chain(&res.contacts.wall_pairs.hist)
        .filter(|h| h.active && h.tau > 0.0)
        .map(|h| h.tau)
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

/// Constant-torque rolling/twisting: serial, in pair-key order then wall
/// order, so each impulse sees the spins its predecessors left (one
/// Gauss–Seidel sweep) and the result is independent of threads.
fn friction_impulses(res: &mut Resources, h: f64) {
    let mut removed = (0.0, 0.0);
    let st = &mut res.state;
    let pl = &res.contacts.pairs;
    // Pairs come in runs sharing i (the list is sorted by key), so i's spin
    // stays in a register across its run instead of going through memory on
    // every impulse: each impulse waits on the previous one, and the
    // store-to-load round trip is part of that chain. j ≠ i within a pair,
    // so no impulse of the run touches the cached spin through j.
    let mut cur = usize::MAX;
    let mut wi = glam::DVec3::ZERO;
    let mut ii = 0.0;
    for k in 0..pl.friction.len() {
        let o = &pl.friction[k];
        if o.roll_cap == 0.0 && o.twist_cap == 0.0 {
            continue;
        }
        let (i, j) = (pl.i[k] as usize, pl.j[k] as usize);
        if i != cur {
            if cur != usize::MAX {
                st.dy[cur].omega = wi;
            }
            cur = i;
            wi = st.dy[i].omega;
            ii = st.inv_inertia[i];
        }
        let ij = st.inv_inertia[j];
        let mut wj = st.dy[j].omega;
        let r = apply_impulse(o, &mut wi, Some(&mut wj), ii, ij, h);
        st.dy[j].omega = wj;
        removed.0 += r.0;
        removed.1 += r.1;
    }
    if cur != usize::MAX {
        st.dy[cur].omega = wi;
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
        Kick.run(&mut world, &mut res).unwrap();
        res.clock.priming = false;
        res.clock.h = h;
        for _ in 0..1000 {
            Drift.run(&mut world, &mut res).unwrap();
            grav.run(&mut world, &mut res).unwrap();
            Kick.run(&mut world, &mut res).unwrap();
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

    #[test]
    fn a_non_finite_force_stops_the_step_and_names_the_particle() {
        let mut world = testkit::world(&[testkit::bead(7, DVec3::ZERO, DVec3::ZERO)]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        Drift.run(&mut world, &mut res).unwrap();
        res.state.dy[0].force = DVec3::new(f64::NAN, 0.0, 0.0);
        let e = Kick.run(&mut world, &mut res).unwrap_err().to_string();
        assert!(e.contains("non-finite force on particle 7"), "{e}");
        assert_eq!(res.clock.step, 0, "the failed step is not counted");
    }
}
