//! `Hertz(youngs: Pa, poisson)`: F = (4/3) E* √R* δ^{3/2} between elastic
//! spheres, 1/E* = (1 − ν_i²)/E_i + (1 − ν_j²)/E_j (docs/physics.md §9).
//!
//! The contact stiffness S = dF/dδ = 2 E* a grows with the contact radius
//! a = √(R* δ), so a dashpot of constant C_n gives a restitution that rises
//! with impact speed (a faster impact is stiffer, so the dashpot has less
//! time to act: 0.61, 0.74, 0.83 at 0.1, 1, 10 m/s for C_n = 1 kg/s on glass
//! beads, `tests/laws_closed_form.rs`). `damping: Restitution(e)` instead scales the dashpot
//! with √S (η = β √(μ S), the form of Tsuji et al. 1992), for which the
//! restitution is the same at every speed: in units of the peak overlap and
//! its time the collision obeys X'' = −X^{3/2} − β√1.5 X^{1/4} X', with no
//! speed left in it. [`restitution_of`] integrates that once and
//! [`beta_for`] inverts it.

use std::collections::BTreeMap;
use std::sync::{Mutex, OnceLock};

use serde::{Deserialize, Serialize};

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
}

/// A pair's law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    /// Effective modulus E* \[Pa\].
    pub e_star: f64,
}

pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        e_star: e_star(a.youngs, a.poisson, b.youngs, b.poisson),
    })
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    mix(s, s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    moduli_problems(s.youngs, s.poisson)
}

/// Dimensionless Hertz collision time: τ = HERTZ_TIME (μ²/(R* E*² v))^{1/5}
/// (2 ∫₀¹ (1 − ξ^{5/2})^{−1/2} dξ × (15/16)^{2/5}).
pub const HERTZ_TIME: f64 = 2.868_265_699;

/// Hertz pieces shared by the adhesive laws: force, energy, stiffness at overlap x.
#[inline(always)]
pub fn hertz(e_star: f64, x: f64, r: f64) -> NormalForce {
    let a = (r * x).sqrt();
    let f = (4.0 / 3.0) * e_star * a * x;
    NormalForce {
        f,
        energy: 0.4 * f * x,
        stiffness: 2.0 * e_star * a,
        damping_scale: a.sqrt(),
        contact_radius: a,
    }
}

/// Undamped Hertz collision time at approach speed v; a resting pair (v = 0)
/// gets the linearised time at the overlap of `load` (or of 1 mm/s if
/// nothing loads it) — still the scale a step must resolve.
pub fn hertz_time(e_star: f64, mu: f64, r: f64, v: f64, load: f64) -> f64 {
    if v > 0.0 {
        return HERTZ_TIME * (mu * mu / (r * e_star * e_star * v)).powf(0.2);
    }
    if load > 0.0 {
        let x = hertz_load_overlap(e_star, load, r);
        return std::f64::consts::PI * (mu / (2.0 * e_star * (r * x).sqrt())).sqrt();
    }
    hertz_time(e_star, mu, r, 1e-3, 0.0)
}

pub fn hertz_peak_overlap(e_star: f64, mu: f64, r: f64, v: f64) -> f64 {
    (15.0 * mu * v * v / (16.0 * e_star * r.sqrt())).powf(0.4)
}

pub fn hertz_load_overlap(e_star: f64, f: f64, r: f64) -> f64 {
    (3.0 * f / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0)
}

/// Restitution of X'' = −X^{3/2} − c X^{1/4} X', X(0) = 0, X'(0) = 1, with the
/// contact over when X returns to 0 (the dashpot vanishes there with X^{1/4}).
pub fn restitution_of(c: f64) -> f64 {
    let acc = |x: f64, v: f64| {
        let xp = x.max(0.0);
        -xp * xp.sqrt() - c * xp.sqrt().sqrt() * v
    };
    // RK4; the collision lasts about 3.2 time units. The X^{1/4} kink at
    // X = 0 makes the scheme first order at the ends, so the step is small.
    let dt = 2e-5;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..10_000_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * dt * k1v, acc(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
        let (k3x, k3v) = (v + 0.5 * dt * k2v, acc(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
        let (k4x, k4v) = (v + dt * k3v, acc(x + dt * k3x, v + dt * k3v));
        let nx = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nx <= 0.0 && nv < 0.0 {
            // Linear interpolation of the velocity to the crossing.
            let w = x / (x - nx);
            return -(v + w * (nv - v));
        }
        if nv >= 0.0 && nx <= 0.0 {
            return 0.0;
        }
        x = nx;
        v = nv;
    }
    0.0
}

/// β such that η = β √(μ S(δ)) gives restitution `e` for the Hertz law
/// (c = β √1.5 in [`restitution_of`]), cached per e.
pub fn beta_for(e: f64) -> f64 {
    static CACHE: OnceLock<Mutex<BTreeMap<u64, f64>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(BTreeMap::new()));
    if let Some(b) = cache.lock().expect("cache").get(&e.to_bits()) {
        return *b;
    }
    let beta = if e >= 1.0 {
        0.0
    } else {
        // e(c) falls monotonically from 1 at c = 0.
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        while restitution_of(hi) > e && hi < 1e6 {
            hi *= 2.0;
        }
        for _ in 0..48 {
            let mid = 0.5 * (lo + hi);
            if restitution_of(mid) > e { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi) / 1.5f64.sqrt()
    };
    cache.lock().expect("cache").insert(e.to_bits(), beta);
    beta
}

impl NormalModel for Law {
    // Called, not inlined, into the kernel: the linear laws' kernel stays small.
    #[inline]
    fn force(&self, g: &Geom) -> NormalForce {
        hertz(self.e_star, g.x, g.r_star())
    }
    fn elastic(&self, x: f64, r: f64) -> f64 {
        if x > 0.0 { hertz(self.e_star, x, r).f } else { 0.0 }
    }
    fn energy(&self, x: f64, r: f64) -> f64 {
        if x > 0.0 { hertz(self.e_star, x, r).energy } else { 0.0 }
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
        beta_for(e)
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
    fn collision_time(&self, mu: f64, r: f64, v: f64, _: f64, load: f64) -> f64 {
        hertz_time(self.e_star, mu, r, v, load)
    }
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64 {
        hertz_peak_overlap(self.e_star, mu, r, v)
    }
    fn load_overlap(&self, f: f64, r: f64) -> f64 {
        hertz_load_overlap(self.e_star, f, r)
    }
    /// F ∝ ξ^{3/2} and the damping scale ∝ ξ^{1/4} average to 2/5 and 4/5 of their end values.
    fn onset_mean(&self, x: f64, r: f64) -> (f64, f64) {
        let h = hertz(self.e_star, x, r);
        (0.4 * h.f, 0.8 * h.damping_scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dimensionless_collision_conserves_energy_undamped_and_inverts_for_beta() {
        assert!((restitution_of(0.0) - 1.0).abs() < 1e-6, "{}", restitution_of(0.0));
        for e in [0.3, 0.5, 0.9] {
            let b = beta_for(e);
            let back = restitution_of(b * 1.5f64.sqrt());
            assert!((back - e).abs() < 1e-9, "{e}: {back}");
        }
        // Convergence of the integrator: halving the step moves e by < 1e-5.
        // (Checked by the collision tests in tests/hertz.rs at the system level.)
        assert!(restitution_of(0.5) < restitution_of(0.4));
    }
}
