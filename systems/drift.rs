//! `drift`: the first half of the kick–drift–kick leapfrog.
//!
//! For each particle v_{n+½} = v_n + (h/2) a_n, x_{n+1} = x_n + h v_{n+½},
//! and the predicted velocity v_{n+1}^pred = v_{n+½} + (h/2) a_n that every
//! velocity-dependent force of this step uses (docs/physics.md §4: predicting with
//! h instead of h/2 biases ε_n by ~+0.5 %), but for an `Exact` onset window,
//! which solves for its pair's speed from v_{n+½}. Walls move by h × velocity.
//! Forces are zeroed for the force stage.
//!
//! The dense arrays are double-buffered: the buffers are swapped and the new
//! state is computed from the old one, which therefore survives untouched as
//! the last good state if anything later in the step fails. Entities are
//! re-read only when the particle set or their components changed from
//! outside the step (`Resources::structure_dirty` / `world_dirty`); the
//! engine writes the dense state back to them whenever the world is observed
//! (`Simulation::world`, outputs that need it, checkpoints, the end of a run).
//!
//! In the priming pass (before the first step) nothing moves and h = 0, so
//! the force stage computes a_0 without accumulating any history.

use glam::DVec3;
use rayon::prelude::*;

use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{Dyn, Resources};
use crate::engine::schedule::{Stage, System};
use crate::engine::sync::{gather, gather_walls, rebuild_state};

#[derive(Default)]
pub struct Drift;

impl System for Drift {
    fn name(&self) -> &'static str {
        "drift"
    }
    fn stage(&self) -> Stage {
        Stage::Drift
    }
    fn run(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if res.flags.structure_dirty {
            rebuild_state(world, &mut res.state);
            res.flags.structure_dirty = false;
            res.flags.world_dirty = true;
            res.flags.bonds_dirty = true;
            res.flags.rebuild_neighbours = true;
        }
        if res.flags.world_dirty {
            gather(world, &mut res.state);
            gather_walls(world, res);
            res.flags.world_dirty = false;
        }
        if res.flags.bonds_dirty {
            crate::engine::bonds::refresh(world, res);
            res.flags.bonds_dirty = false;
            res.flags.rebuild_neighbours = true;
        }
        res.energy.powers = Default::default();
        res.energy.elastic = Default::default();
        let h = res.clock.h;
        let half = 0.5 * h;
        let st = &mut res.state;
        std::mem::swap(&mut st.dy, &mut st.dy_prev);
        let step = |d: &mut Dyn, old: &Dyn, im: f64, ii: f64| {
            let vel = old.vel + old.force * (half * im);
            let omega = old.omega + old.torque * (half * ii);
            *d = Dyn {
                pos: old.pos + vel * h,
                vel,
                vel_pred: vel + old.force * (half * im),
                omega,
                omega_pred: omega + old.torque * (half * ii),
                force: DVec3::ZERO,
                torque: DVec3::ZERO,
            };
        };
        // The neighbour lists' rebuild test, measured here while the new
        // positions are in registers.
        let refs = &res.contacts.ref_pos;
        let measure = refs.len() == st.dy.len();
        let chunk = |d: &mut [Dyn], old: &[Dyn], im: &[f64], ii: &[f64], first: usize| -> f64 {
            let mut moved = 0.0;
            for k in 0..d.len() {
                step(&mut d[k], &old[k], im[k], ii[k]);
                if measure {
                    moved = max_nan(moved, (d[k].pos - refs[first + k]).length_squared());
                }
            }
            moved
        };
        let moved = if res.params.parallel {
            st.dy
                .par_chunks_mut(CHUNK)
                .zip(st.dy_prev.par_chunks(CHUNK))
                .zip(st.inv_mass.par_chunks(CHUNK))
                .zip(st.inv_inertia.par_chunks(CHUNK))
                .enumerate()
                .map(|(c, (((d, old), im), ii))| chunk(d, old, im, ii, c * CHUNK))
                .reduce(|| 0.0, max_nan)
        } else {
            let n = st.dy.len();
            chunk(
                &mut st.dy,
                &st.dy_prev[..n],
                &st.inv_mass[..n],
                &st.inv_inertia[..n],
                0,
            )
        };
        res.contacts.moved_sq = if measure { moved } else { f64::INFINITY };
        res.walls.advance(h);
        res.clock.time += h;
        Ok(())
    }
}

/// The larger of two non-negative numbers, NaN if either is: unlike
/// `f64::max` it keeps a NaN, and like it the result does not depend on the
/// order of a reduction, so threads cannot change the rebuild schedule.
fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

#[cfg(test)]
mod tests {
    use super::max_nan;

    #[test]
    fn a_nan_displacement_survives_the_reduction_in_any_order() {
        // `f64::max` would drop it, and a NaN position would then not force
        // the rebuild that reports it.
        for v in [
            [f64::NAN, 1.0, 0.0],
            [1.0, f64::NAN, 0.0],
            [0.0, 1.0, f64::NAN],
        ] {
            assert!(v.iter().copied().fold(0.0, max_nan).is_nan(), "{v:?}");
            assert!(v.iter().rev().copied().fold(0.0, max_nan).is_nan(), "{v:?}");
        }
        assert_eq!([0.5, 2.0, 1.0].into_iter().fold(0.0, max_nan), 2.0);
    }
}
