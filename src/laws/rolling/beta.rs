//! `Beta(mu_r, beta)`: rolling as a spring–dashpot–slider on the
//! accumulated relative rolling angle (Zhang et al. 2017, Jiang et al.
//! 2015): k_r = S (βR*)², C_r = η (βR*)², cap μ_r βR* |F_N|, with S and η the
//! pair's normal stiffness and dashpot at this contact. `beta` default 0.5.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::RollingModel;
use crate::laws::frame::{self, FrameMethod};
use crate::laws::rt::{BetaLaw, RtCtx, RtOut};
use crate::laws::slot::MixCtx;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_r, the rolling friction coefficient.
    pub mu_r: f64,
    /// Shape parameter β. Default 0.5.
    #[serde(default = "crate::laws::rt::default_beta")]
    pub beta: f64,
}

impl Spec {
    fn law(&self) -> Law {
        Law {
            mu: self.mu_r,
            beta: self.beta,
        }
    }
}

/// μ is μ_r.
pub type Law = BetaLaw;

pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law::mix(a.law(), b.law()))
}

pub fn pair(s: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(s.law())
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    s.law().problems("mu_r")
}

impl RollingModel for Law {
    #[inline(always)]
    fn apply(&self, c: &RtCtx, theta: &mut DVec3) -> RtOut {
        let r = self.beta * c.g.r_star();
        let (m, w_spring, p_damping, energy) = beta_rolling(
            theta,
            c.n_prev,
            c.g.n,
            c.k.w(),
            c.k.w_half(),
            c.nf.stiffness * r * r,
            c.eta * r * r,
            self.mu * r * c.f_cap,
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
    fn held(&self, c: &RtCtx, theta: &DVec3, w: DVec3) -> (f64, f64) {
        let k_r = c.nf.stiffness * (self.beta * c.g.r_star()).powi(2);
        let w_t = w - w.dot(c.g.n) * c.g.n;
        (0.5 * k_r * theta.length_squared(), -k_r * theta.dot(w_t))
    }
}

/// β rolling. Returns (torque on i, work done on the spring over this
/// step \[J\], dashpot power \[W\], stored energy \[J\]). The partner gets the
/// opposite torque. The work is summed along the spring's own increment, as
/// for the tangential spring, so a stuck spring books no slip.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn beta_rolling(
    theta: &mut DVec3,
    n_prev: DVec3,
    n: DVec3,
    w: DVec3,
    w_half: DVec3,
    k_r: f64,
    c_r: f64,
    cap: f64,
    persistent: bool,
    h: f64,
) -> (DVec3, f64, f64, f64) {
    if !persistent || k_r <= 0.0 {
        *theta = DVec3::ZERO;
        return (DVec3::ZERO, 0.0, 0.0, 0.0);
    }
    *theta = frame::follow(*theta, n_prev, n, FrameMethod::Rotate);
    let wt = w - w.dot(n) * n;
    let wht = w_half - w_half.dot(n) * n;
    let theta_old = *theta;
    let dtheta = wht * h;
    *theta += dtheta;
    let trial = -k_r * *theta - c_r * wt;
    let mag = trial.length();
    let (m, w_spring, p_damp) = if mag > cap {
        // Slide at the cap; the spring carries the whole cap torque.
        let m = trial * (cap / mag);
        *theta = -m / k_r;
        (m, -m.dot(dtheta), 0.0)
    } else {
        (trial, 0.5 * k_r * (theta_old + *theta).dot(dtheta), c_r * wt.length_squared())
    };
    (m, w_spring, p_damp, 0.5 * k_r * theta.length_squared())
}

