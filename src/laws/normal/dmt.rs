//! `Dmt(youngs: Pa, poisson, work_of_adhesion: J/m²)`: Derjaguin–Muller–
//! Toporov adhesion — the Hertz force minus a constant pull 2π w R* while
//! the spheres overlap. The pull-off force is 2π w R* (docs/physics.md §9).
//! LAMMPS's `dmt` takes a surface energy γ = w/2 and writes it 4πγR.

use serde::{Deserialize, Serialize};

use super::hertz::{hertz, hertz_load_overlap, hertz_peak_overlap, hertz_time};
use super::{NormalForce, NormalModel, e_star, moduli_problems};
use crate::laws::contact::Geom;
use crate::laws::slot::MixCtx;

/// One material's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Young's modulus E \[Pa\].
    pub youngs: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson: f64,
    /// Work of adhesion w \[J/m²\] (twice the surface energy of each side).
    pub work_of_adhesion: f64,
}

/// A pair's law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub e_star: f64,
    /// Work of adhesion of the pair \[J/m²\].
    pub w: f64,
}

/// Unlike materials: E* by the Hertz rule, w as the geometric mean (the
/// Berthelot rule for the work of adhesion between unlike surfaces).
pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        e_star: e_star(a.youngs, a.poisson, b.youngs, b.poisson),
        w: if a.work_of_adhesion == b.work_of_adhesion {
            a.work_of_adhesion
        } else {
            (a.work_of_adhesion * b.work_of_adhesion).sqrt()
        },
    })
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    mix(s, s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut v = moduli_problems(s.youngs, s.poisson);
    crate::laws::check::non_negative(&mut v, "work_of_adhesion", s.work_of_adhesion, "J/m²");
    v
}

impl Law {
    /// Pull-off force 2π w R* \[N\].
    pub fn pull_off(&self, r: f64) -> f64 {
        2.0 * std::f64::consts::PI * self.w * r
    }
}

impl NormalModel for Law {
    // Called, not inlined, into the kernel: the linear laws' kernel stays small.
    #[inline]
    fn force(&self, g: &Geom) -> NormalForce {
        let r = g.r_star();
        let mut nf = hertz(self.e_star, g.x, r);
        let po = self.pull_off(r);
        nf.f -= po;
        nf.energy -= po * g.x;
        nf
    }
    fn elastic(&self, x: f64, r: f64) -> f64 {
        if x > 0.0 { hertz(self.e_star, x, r).f - self.pull_off(r) } else { 0.0 }
    }
    fn energy(&self, x: f64, r: f64) -> f64 {
        if x > 0.0 { hertz(self.e_star, x, r).energy - self.pull_off(r) * x } else { 0.0 }
    }
    fn stiffness_at(&self, x: f64, r: f64) -> f64 {
        2.0 * self.e_star * (r * x.max(0.0)).sqrt()
    }
    fn constant_stiffness(&self) -> Option<f64> {
        None
    }
    fn stiffness_ref(&self) -> f64 {
        2.0 * self.e_star
    }
    fn restitution_beta(&self, e: f64) -> f64 {
        // The Hertz map: adhesion changes the rebound of slow impacts, which
        // this law then resolves itself.
        super::hertz::beta_for(e)
    }
    #[inline(always)]
    fn clamp(&self, f: f64) -> f64 {
        f
    }
    /// Friction reads |F_ne + 2 F_po|, which stays positive at zero net load
    /// (the adhesive contact still carries friction).
    #[inline(always)]
    fn cap_force(&self, f: f64, g: &Geom) -> f64 {
        (-f + 2.0 * self.pull_off(g.r_star())).abs()
    }
    fn reach(&self, _: f64) -> f64 {
        0.0
    }
    fn collision_time(&self, mu: f64, r: f64, v: f64, _: f64, load: f64) -> f64 {
        hertz_time(self.e_star, mu, r, v, load)
    }
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64 {
        hertz_peak_overlap(self.e_star, mu, r, v)
    }
    fn load_overlap(&self, f: f64, r: f64) -> f64 {
        hertz_load_overlap(self.e_star, f, r)
    }
    /// The Hertz means (2/5 and 4/5 of the end values) less the constant pull.
    fn onset_mean(&self, x: f64, r: f64) -> (f64, f64) {
        let h = hertz(self.e_star, x, r);
        (0.4 * h.f - self.pull_off(r), 0.8 * h.damping_scale)
    }
}
