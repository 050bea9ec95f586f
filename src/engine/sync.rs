//! The one sync between the entities and the dense state.
//!
//! The entities (hecs) are the scene's record: what a user, a test or a
//! tool reads and edits. The step runs on the dense arrays of
//! [`ParticleState`] in rank order (`ParticleState::rank`). The direction is fixed:
//! entities → dense state only when something outside the step changed them
//! ([`rebuild_state`] when the particle set changed, [`gather`] and
//! [`gather_walls`] when components were edited — `Resources::structure_dirty`
//! / `world_dirty`, read by `drift`); dense state → entities ([`write_back`])
//! whenever the world is observed (`Simulation::world`, outputs that need it,
//! checkpoints, the end of a run). Nothing else copies between the two.

use glam::DVec3;

use crate::engine::components::*;
use crate::engine::resources::{Dyn, ParticleState, Resources};

/// Dynamic fields, entity → slot (into the current buffer, which becomes
/// the "previous" state when the step swaps).
pub fn gather(world: &mut hecs::World, st: &mut ParticleState) {
    for (slot, x, v, w, f, t) in world.query_mut::<(
        &Slot,
        &Position,
        &Velocity,
        &AngularVelocity,
        &Force,
        &Torque,
    )>() {
        // A particle spawned since the last rebuild holds the placeholder slot.
        let Some(d) = st.dy.get_mut(slot.0 as usize) else {
            continue;
        };
        d.pos = x.0;
        d.vel = v.0;
        d.omega = w.0;
        d.force = f.0;
        d.torque = t.0;
    }
}

/// Walls, indexed by name order (never spawn history). The force and
/// torque sums of the current evaluation stay when the wall set is unchanged.
pub fn gather_walls(world: &mut hecs::World, res: &mut Resources) {
    let walls: Vec<(hecs::Entity, Wall, DVec3, DVec3)> = world
        .query::<(hecs::Entity, &Wall)>()
        .iter()
        .map(|(e, w)| (e, w.clone(), DVec3::ZERO, DVec3::ZERO))
        .collect();
    let n = walls.len();
    let ws = &mut res.walls;
    let (force, torque) = (
        std::mem::take(&mut ws.force),
        std::mem::take(&mut ws.torque),
    );
    crate::engine::walls::fill(ws, walls);
    if force.len() == n && torque.len() == n {
        ws.force = force;
        ws.torque = torque;
    }
}

/// Write the dense state (current buffer) back to the entities.
pub fn write_back(world: &mut hecs::World, res: &Resources) {
    let st = &res.state;
    for (slot, x, v, w, f, t) in world.query_mut::<(
        &Slot,
        &mut Position,
        &mut Velocity,
        &mut AngularVelocity,
        &mut Force,
        &mut Torque,
    )>() {
        let Some(d) = st.dy.get(slot.0 as usize) else {
            continue;
        };
        x.0 = d.pos;
        v.0 = d.vel;
        w.0 = d.omega;
        f.0 = d.force;
        t.0 = d.torque;
    }
    for k in 0..res.walls.len() {
        let e = res.walls.entity[k];
        if let Ok(mut wall) = world.get::<&mut Wall>(e) {
            wall.point = res.walls.point[k];
            wall.angle = res.walls.angle[k];
        }
        if let Ok(mut t) = world.get::<&mut WallTorque>(e) {
            t.0 = res.walls.torque[k];
        }
        if let Ok(mut f) = world.get::<&mut WallForce>(e) {
            f.0 = res.walls.force[k];
        }
    }
}

/// Rebuild the dense arrays from scratch in rank order (ParticleId order
/// unless the scene is sorted in space) and rewrite every `Slot`.
pub fn rebuild_state(world: &mut hecs::World, st: &mut ParticleState) {
    let order = st.order.take();
    let rank = |id: u64| match &order {
        Some(o) => crate::engine::order::rank_of(o, id),
        None => id,
    };
    let mut rows: Vec<(u64, u64, hecs::Entity)> = world
        .query::<(hecs::Entity, &ParticleId)>()
        .iter()
        .map(|(e, id)| (rank(id.0), id.0, e))
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    *st = ParticleState::default();
    st.order = order;
    let max_eid = rows
        .iter()
        .map(|r| r.2.id() as usize + 1)
        .max()
        .unwrap_or(0);
    st.slot_of = vec![u32::MAX; max_eid];
    let n = rows.len();
    st.entity.reserve_exact(n);
    st.id.reserve_exact(n);
    st.dy.reserve_exact(n);
    st.radius.reserve_exact(n);
    st.mass.reserve_exact(n);
    st.inertia.reserve_exact(n);
    st.inv_mass.reserve_exact(n);
    st.inv_inertia.reserve_exact(n);
    st.material.reserve_exact(n);
    st.motion_of.reserve_exact(n);
    st.projectile.reserve_exact(n);
    st.body.reserve_exact(n);
    st.rank.reserve_exact(n);
    for (s, &(rank, id, e)) in rows.iter().enumerate() {
        st.slot_of[e.id() as usize] = s as u32;
        st.rank.push(rank);
        let ent = world.entity(e).expect("queried");
        // Only driven particles carry a Motion.
        let motion = ent.get::<&Motion>().map_or(Motion::Free, |m| *m);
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
        st.push_motion(motion);
        st.projectile.push(ent.has::<Projectile>());
        st.body
            .push(ent.get::<&BodyId>().map(|b| b.0).unwrap_or(u32::MAX));
    }
    st.dy_prev = st.dy.clone();
    if st.order.is_some() {
        let mut by_id: Vec<u32> = (0..n as u32).collect();
        by_id.sort_unstable_by_key(|&s| st.id[s as usize]);
        st.by_id = by_id;
    }
    for (s, &(_, _, e)) in rows.iter().enumerate() {
        // In place when the entity has its slot already (no archetype move).
        let placed = match world.get::<&mut Slot>(e) {
            Ok(mut slot) => {
                slot.0 = s as u32;
                true
            }
            Err(_) => false,
        };
        if !placed {
            world.insert_one(e, Slot(s as u32)).expect("entity exists");
        }
    }
}
