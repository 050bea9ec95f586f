//! `Beta(mu_t, beta)`: twisting as a spring–dashpot–slider on the
//! accumulated relative twist, k_q = 2 k_t (βR*)², C_q = 2 C_t (βR*)², cap
//! μ_t βR* μ_s |F_N|; it scales with the tangential law, so it needs one.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::TwistingModel;
use crate::laws::rt::{BetaLaw, RtCtx, RtOut};
use crate::laws::slot::MixCtx;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_t, the twisting friction coefficient.
    pub mu_t: f64,
    /// Shape parameter β. Default 0.5.
    #[serde(default = "crate::laws::rt::default_beta")]
    pub beta: f64,
}

impl Spec {
    fn law(&self) -> Law {
        Law {
            mu: self.mu_t,
            beta: self.beta,
        }
    }
}

/// μ is μ_t.
pub type Law = BetaLaw;

fn needs_tangential(ctx: &MixCtx) -> Result<(), crate::laws::slot::MixError> {
    if ctx.tangential.is_none() {
        return Err("the β twisting law scales with k_t, C_t and μ_s, so it needs a tangential law (this pair is frictionless)".into());
    }
    Ok(())
}

pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    needs_tangential(ctx)?;
    Ok(Law::mix(a.law(), b.law()))
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    needs_tangential(ctx)?;
    Ok(s.law())
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    s.law().problems("mu_t")
}

impl TwistingModel for Law {
    #[inline(always)]
    fn apply(&self, c: &RtCtx, phi: &mut f64) -> RtOut {
        let r = self.beta * c.g.r_star();
        let (m, w_spring, p_damping, energy) = beta_twisting(
            phi,
            c.g.n,
            c.k.w(),
            c.k.w_half(),
            2.0 * c.k_t * r * r,
            2.0 * c.c_t * r * r,
            self.mu * r * c.mu_s * c.f_cap,
            c.persistent,
            c.h,
        );
        RtOut {
            m,
            cap: 0.0,
            w_spring,
            p_damping,
            energy,
        }
    }
    fn impulse(&self) -> bool {
        false
    }
    fn held(&self, c: &RtCtx, phi: f64, w: DVec3) -> (f64, f64) {
        let k_q = 2.0 * c.k_t * (self.beta * c.g.r_star()).powi(2);
        (0.5 * k_q * phi * phi, -k_q * phi * w.dot(c.g.n))
    }
}

/// β twisting about the normal. Same return convention as [`beta_rolling`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn beta_twisting(
    phi: &mut f64,
    n: DVec3,
    w: DVec3,
    w_half: DVec3,
    k_q: f64,
    c_q: f64,
    cap: f64,
    persistent: bool,
    h: f64,
) -> (DVec3, f64, f64, f64) {
    if !persistent || k_q <= 0.0 {
        *phi = 0.0;
        return (DVec3::ZERO, 0.0, 0.0, 0.0);
    }
    let wn = w.dot(n);
    let phi_old = *phi;
    let dphi = w_half.dot(n) * h;
    *phi += dphi;
    let trial = -k_q * *phi - c_q * wn;
    let (m, w_spring, p_damp) = if trial.abs() > cap {
        let m = cap * trial.signum();
        *phi = -m / k_q;
        (m, -m * dphi, 0.0)
    } else {
        (trial, 0.5 * k_q * (phi_old + *phi) * dphi, c_q * wn * wn)
    };
    (m * n, w_spring, p_damp, 0.5 * k_q * *phi * *phi)
}

