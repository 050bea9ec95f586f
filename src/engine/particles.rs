//! The dense per-particle arrays the step works on ([`ParticleState`]),
//! one entry per slot, slots in rank order (see `engine::resources`).

use glam::DVec3;

use crate::engine::components::Motion;

/// The integrator's per-particle state, kept together because drift, kick
/// and the pair kernels touch all of it for the same particle.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct Dyn {
    /// x \[m\]: x_n between steps, x_{n+1} after the drift.
    pub pos: DVec3,
    /// v \[m/s\]: synchronised between steps, v_{n+½} between drift and kick.
    pub vel: DVec3,
    /// Predicted v_{n+1} = v_{n+½} + (h/2) a_n, used by every velocity-dependent force (docs/physics.md §4).
    pub vel_pred: DVec3,
    /// ω \[rad/s\], like `vel`.
    pub omega: DVec3,
    pub omega_pred: DVec3,
    /// Accumulated force \[N\] and torque \[N m\] of the current evaluation.
    pub force: DVec3,
    pub torque: DVec3,
}

/// Dense particle arrays, one entry per slot (slots in rank order: see the module docs).
#[derive(Debug, Default, Clone)]
pub struct ParticleState {
    pub entity: Vec<hecs::Entity>,
    pub id: Vec<u64>,
    /// What slots are ordered by and pair keys built from: the id, or the
    /// particle's place in [`ParticleState::order`].
    pub rank: Vec<u64>,
    /// Slots in id order when ranks are not ids (empty when they are): what
    /// the outputs iterate, so files list particles by id either way.
    pub by_id: Vec<u32>,
    /// The ranks of the initial particles, as (id, rank) sorted by id, when
    /// the scene is sorted in space; None: every rank is the id. Fixed for
    /// the run (a resumed run recomputes the same from the same scene), so
    /// pair keys never change under a contact's history.
    pub order: Option<std::sync::Arc<Vec<(u64, u64)>>>,
    /// The current state. Between steps it is the state after the last step.
    pub dy: Vec<Dyn>,
    /// The state before the current step: `drift` swaps the buffers and
    /// computes `dy` from it, so when a step fails this still holds the last
    /// good state (nothing is copied to get that guarantee).
    pub dy_prev: Vec<Dyn>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// 1/m for free particles, 0 for fixed or prescribed ones (so kicks leave them alone).
    pub inv_mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// 1/I when the spin is free, 0 when held or prescribed.
    pub inv_inertia: Vec<f64>,
    pub material: Vec<u16>,
    /// Each slot's motion: [`FREE`], or an index into `driven`. Most
    /// particles are free, and a [`Motion`] is 56 bytes a slot where this
    /// is 4 (read them with [`ParticleState::motion`]).
    pub motion_of: Vec<u32>,
    /// The motions of the slots that are not free, in slot order.
    pub driven: Vec<Motion>,
    pub projectile: Vec<bool>,
    pub body: Vec<u32>,
    /// slot of an entity, indexed by `Entity::id()`; u32::MAX if not a particle.
    pub slot_of: Vec<u32>,
}

/// [`ParticleState::motion_of`] of a free particle.
pub const FREE: u32 = u32::MAX;

impl ParticleState {
    /// How slot `s` moves.
    #[inline]
    pub fn motion(&self, s: usize) -> Motion {
        match self.motion_of[s] {
            FREE => Motion::Free,
            k => self.driven[k as usize],
        }
    }

    /// Append slot `len()`'s motion (while the state is built).
    pub fn push_motion(&mut self, m: Motion) {
        if m == Motion::Free {
            self.motion_of.push(FREE);
        } else {
            self.motion_of.push(self.driven.len() as u32);
            self.driven.push(m);
        }
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    pub fn slot(&self, e: hecs::Entity) -> Option<usize> {
        self.slot_of
            .get(e.id() as usize)
            .copied()
            .filter(|&s| s != u32::MAX && self.entity[s as usize] == e)
            .map(|s| s as usize)
    }

    /// The slot of the particle with this id.
    pub fn slot_of_id(&self, id: u64) -> Option<usize> {
        if self.by_id.is_empty() {
            self.id.binary_search(&id).ok()
        } else {
            self.by_id
                .binary_search_by_key(&id, |&s| self.id[s as usize])
                .ok()
                .map(|k| self.by_id[k] as usize)
        }
    }

    /// The slots in id order (what a file lists row by row).
    pub fn id_order(&self) -> impl Iterator<Item = usize> + '_ {
        let n = if self.by_id.is_empty() { self.len() } else { 0 };
        (0..n).chain(self.by_id.iter().map(|&s| s as usize))
    }

    /// Whether every rank is the id (no cell order), so that slots are in id order.
    pub fn in_id_order(&self) -> bool {
        self.by_id.is_empty()
    }
}
