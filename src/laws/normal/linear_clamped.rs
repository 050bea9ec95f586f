//! `LinearClamped(k_n: N/m)`: the linear law whose total normal force
//! (spring plus dashpot) never attracts — LAMMPS's `limit_damping`. For the
//! paper's beads it raises ε_n from 0.40 to 0.47 (docs/physics.md §3).

use super::{NormalForce, NormalModel};
use crate::laws::contact::Geom;
use crate::laws::slot::MixCtx;

pub use super::linear::Spec;

/// A pair's law: the linear law plus the clamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law(pub super::linear::Law);

pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    super::linear::mix(a, b, ctx).map(Law)
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    super::linear::pair(s, ctx).map(Law)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    super::linear::problems(s)
}

impl NormalModel for Law {
    #[inline(always)]
    fn force(&self, g: &Geom) -> NormalForce {
        self.0.force(g)
    }
    fn elastic(&self, x: f64, r: f64) -> f64 {
        self.0.elastic(x, r)
    }
    fn energy(&self, x: f64, r: f64) -> f64 {
        self.0.energy(x, r)
    }
    fn stiffness_at(&self, x: f64, r: f64) -> f64 {
        self.0.stiffness_at(x, r)
    }
    fn constant_stiffness(&self) -> Option<f64> {
        self.0.constant_stiffness()
    }
    fn stiffness_ref(&self) -> f64 {
        self.0.stiffness_ref()
    }
    fn restitution_beta(&self, e: f64) -> f64 {
        self.0.restitution_beta(e)
    }
    /// The force on i along n̂ (positive pulls) is never positive.
    #[inline(always)]
    fn clamp(&self, f: f64) -> f64 {
        if f > 0.0 { 0.0 } else { f }
    }
    #[inline(always)]
    fn cap_force(&self, f: f64, g: &Geom) -> f64 {
        self.0.cap_force(f, g)
    }
    fn reach(&self, r: f64) -> f64 {
        self.0.reach(r)
    }
    fn collision_time(&self, mu: f64, r: f64, v: f64, eta: f64, load: f64) -> f64 {
        self.0.collision_time(mu, r, v, eta, load)
    }
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64 {
        self.0.peak_overlap(mu, r, v)
    }
    fn load_overlap(&self, f: f64, r: f64) -> f64 {
        self.0.load_overlap(f, r)
    }
    #[inline(always)]
    fn onset_mean(&self, x: f64, r: f64) -> (f64, f64) {
        self.0.onset_mean(x, r)
    }
}
