//! `drift`: the first half of the kick–drift–kick leapfrog.
//!
//! Gathers the particle entities into the dense arrays (rebuilding the
//! static fields when the particle set changed), then for each particle
//! v_{n+½} = v_n + (h/2) a_n, x_{n+1} = x_n + h v_{n+½}, and the predicted
//! velocity v_{n+1}^pred = v_{n+½} + (h/2) a_n that every velocity-dependent
//! force of this step uses (PHYSICS.md §4: predicting with h instead of h/2
//! biases ε_n by ~+0.5 %). Walls move by h × velocity. Forces are zeroed
//! for the force stage.
//!
//! In the priming pass (before the first step) nothing moves and h = 0, so
//! the force stage computes a_0 without accumulating any history.

use glam::DVec3;
use rayon::prelude::*;

use crate::components::*;
use crate::error::SimError;
use crate::par::CHUNK;
use crate::resources::{Dyn, ParticleState, Resources};
use crate::schedule::{Stage, System};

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
        if res.structure_dirty {
            rebuild_state(world, &mut res.state);
            res.structure_dirty = false;
            res.bonds_dirty = true;
            res.rebuild_neighbours = true;
        } else {
            gather(world, &mut res.state);
        }
        gather_walls(world, res);
        res.powers = Default::default();
        res.elastic = Default::default();
        let h = res.h;
        let half = 0.5 * h;
        let st = &mut res.state;
        let step = |d: &mut Dyn, im: f64, ii: f64| {
            d.vel += d.force * (half * im);
            d.pos += d.vel * h;
            d.vel_pred = d.vel + d.force * (half * im);
            d.omega += d.torque * (half * ii);
            d.omega_pred = d.omega + d.torque * (half * ii);
            d.force = DVec3::ZERO;
            d.torque = DVec3::ZERO;
        };
        if res.params.parallel {
            st.dy
                .par_chunks_mut(CHUNK)
                .zip(st.inv_mass.par_chunks(CHUNK))
                .zip(st.inv_inertia.par_chunks(CHUNK))
                .for_each(|((d, im), ii)| {
                    for k in 0..d.len() {
                        step(&mut d[k], im[k], ii[k]);
                    }
                });
        } else {
            for k in 0..st.dy.len() {
                step(&mut st.dy[k], st.inv_mass[k], st.inv_inertia[k]);
            }
        }
        for k in 0..res.walls.len() {
            let v = res.walls.velocity[k];
            res.walls.point[k] += v * h;
            res.walls.force[k] = DVec3::ZERO;
        }
        res.time += h;
        Ok(())
    }
}

/// Dynamic fields, entity → slot.
fn gather(world: &mut hecs::World, st: &mut ParticleState) {
    for (slot, x, v, w, f, t) in world.query_mut::<(
        &Slot,
        &Position,
        &Velocity,
        &AngularVelocity,
        &Force,
        &Torque,
    )>() {
        let d = &mut st.dy[slot.0 as usize];
        d.pos = x.0;
        d.vel = v.0;
        d.omega = w.0;
        d.force = f.0;
        d.torque = t.0;
    }
}

/// Walls are few: copy them every step so edits between steps are seen.
/// Indices follow the wall names, never spawn history.
fn gather_walls(world: &mut hecs::World, res: &mut Resources) {
    let ws = &mut res.walls;
    let count = world.query::<&Wall>().iter().count();
    if count != ws.entity.len() {
        let mut walls: Vec<(hecs::Entity, String)> = world
            .query::<(hecs::Entity, &Wall)>()
            .iter()
            .map(|(e, w)| (e, w.name.clone()))
            .collect();
        walls.sort_by(|a, b| a.1.cmp(&b.1));
        ws.entity = walls.iter().map(|w| w.0).collect();
        ws.name = walls.into_iter().map(|w| w.1).collect();
        let n = ws.entity.len();
        ws.point = vec![DVec3::ZERO; n];
        ws.normal = vec![DVec3::Z; n];
        ws.velocity = vec![DVec3::ZERO; n];
        ws.material = vec![0; n];
        ws.force = vec![DVec3::ZERO; n];
    }
    for k in 0..ws.entity.len() {
        let w = world.get::<&Wall>(ws.entity[k]).expect("wall entity");
        ws.point[k] = w.point;
        ws.normal[k] = w.normal;
        ws.velocity[k] = w.velocity;
        ws.material[k] = w.material.0;
    }
}

/// Rebuild the dense arrays from scratch in ParticleId order and rewrite every `Slot`.
pub fn rebuild_state(world: &mut hecs::World, st: &mut ParticleState) {
    let mut rows: Vec<(u64, hecs::Entity)> = world
        .query::<(hecs::Entity, &ParticleId)>()
        .iter()
        .map(|(e, id)| (id.0, e))
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    *st = ParticleState::default();
    let max_eid = rows
        .iter()
        .map(|r| r.1.id() as usize + 1)
        .max()
        .unwrap_or(0);
    st.slot_of = vec![u32::MAX; max_eid];
    for (s, &(id, e)) in rows.iter().enumerate() {
        st.slot_of[e.id() as usize] = s as u32;
        let ent = world.entity(e).expect("queried");
        let motion = *ent.get::<&Motion>().expect("particles carry Motion");
        let mass = ent.get::<&Mass>().expect("particles carry Mass").0;
        let inertia = ent.get::<&Inertia>().expect("particles carry Inertia").0;
        let vel = ent.get::<&Velocity>().expect("Velocity").0;
        let omega = ent.get::<&AngularVelocity>().expect("AngularVelocity").0;
        st.entity.push(e);
        st.id.push(id);
        st.dy.push(Dyn {
            pos: ent.get::<&Position>().expect("Position").0,
            vel,
            vel_pred: vel,
            omega,
            omega_pred: omega,
            force: ent.get::<&Force>().map(|f| f.0).unwrap_or_default(),
            torque: ent.get::<&Torque>().map(|f| f.0).unwrap_or_default(),
        });
        st.radius.push(ent.get::<&Radius>().expect("Radius").0);
        st.mass.push(mass);
        st.inertia.push(inertia);
        st.inv_mass.push(if motion.translates_freely() {
            1.0 / mass
        } else {
            0.0
        });
        st.inv_inertia.push(if motion.rotates_freely() {
            1.0 / inertia
        } else {
            0.0
        });
        st.material
            .push(ent.get::<&MaterialId>().expect("MaterialId").0);
        st.motion.push(motion);
        st.projectile.push(ent.has::<Projectile>());
        st.body
            .push(ent.get::<&BodyId>().map(|b| b.0).unwrap_or(u32::MAX));
    }
    for (s, &(_, e)) in rows.iter().enumerate() {
        world.insert_one(e, Slot(s as u32)).expect("entity exists");
    }
}
