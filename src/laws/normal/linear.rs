//! `Linear(k_n: N/m)`: F = k_n x. The dashpot may pull at the end of a
//! contact; the closed forms (docs/physics.md §3) assume it does.

use serde::{Deserialize, Serialize};

use super::{NormalForce, NormalModel, harmonic};
use crate::laws::check::{self, Problems};
use crate::laws::contact::Geom;
use crate::laws::slot::MixCtx;

/// One material's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Normal stiffness k_n \[N/m\].
    pub k_n: f64,
}

/// A pair's law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub k_n: f64,
}

/// Unlike materials: two half-contacts in series (harmonic mean).
pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        k_n: harmonic(a.k_n, b.k_n),
    })
}

pub fn pair(s: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law { k_n: s.k_n })
}

pub fn problems(s: &Spec) -> Problems {
    let mut p = Problems::new();
    check::positive(&mut p, "k_n", s.k_n, "N/m");
    p
}

/// f(ε) = −2 ln ε / √(π² + ln² ε): C_n = f √(k_n μ) gives restitution ε.
pub fn restitution_factor(e: f64) -> f64 {
    let l = e.ln();
    -2.0 * l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Collision time of the damped linear oscillator; an overdamped pair gets
/// its undamped half-period, still the time scale the step must resolve.
pub fn linear_collision_time(k: f64, mu: f64, eta: f64) -> f64 {
    let alpha = eta / (2.0 * mu);
    let w2 = k / mu - alpha * alpha;
    if w2 > 0.0 {
        std::f64::consts::PI / w2.sqrt()
    } else {
        std::f64::consts::PI * (mu / k).sqrt()
    }
}

impl NormalModel for Law {
    #[inline(always)]
    fn force(&self, g: &Geom) -> NormalForce {
        let f = self.k_n * g.x;
        NormalForce {
            f,
            energy: 0.5 * f * g.x,
            stiffness: self.k_n,
            damping_scale: 1.0,
            contact_radius: 0.0,
        }
    }
    fn elastic(&self, x: f64, _: f64) -> f64 {
        self.k_n * x
    }
    fn energy(&self, x: f64, _: f64) -> f64 {
        0.5 * self.k_n * x * x
    }
    fn stiffness_at(&self, _: f64, _: f64) -> f64 {
        self.k_n
    }
    fn constant_stiffness(&self) -> Option<f64> {
        Some(self.k_n)
    }
    fn stiffness_ref(&self) -> f64 {
        self.k_n
    }
    fn restitution_beta(&self, e: f64) -> f64 {
        restitution_factor(e)
    }
    #[inline(always)]
    fn clamp(&self, f: f64) -> f64 {
        f
    }
    #[inline(always)]
    fn cap_force(&self, f: f64, _: &Geom) -> f64 {
        f.abs()
    }
    fn reach(&self, _: f64) -> f64 {
        0.0
    }
    fn collision_time(&self, mu: f64, _: f64, _: f64, eta: f64, _: f64) -> f64 {
        linear_collision_time(self.k_n, mu, eta)
    }
    fn peak_overlap(&self, mu: f64, _: f64, v: f64) -> f64 {
        v * (mu / self.k_n).sqrt()
    }
    fn load_overlap(&self, f: f64, _: f64) -> f64 {
        f / self.k_n
    }
    /// ∫₀ˣ k_n ξ dξ / x.
    #[inline(always)]
    fn onset_mean(&self, x: f64, _: f64) -> (f64, f64) {
        (0.5 * self.k_n * x, 1.0)
    }
}
