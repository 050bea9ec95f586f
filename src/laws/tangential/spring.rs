//! `Spring(mu_s, k_t, c_t, slip_reset, frame)`: the linear history spring
//! of Schwartz et al. (2012), k_t S + C_t u_t capped at μ_s |F_N|.

use serde::{Deserialize, Serialize};

use super::{TangentialModel, arithmetic, coulomb_problems, geometric, mix_c_t, same_frame};
use crate::laws::frame::FrameMethod;
use crate::laws::normal::{NormalForce, NormalSpec, harmonic};
use crate::laws::slot::MixCtx;

/// One material's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_s, static friction coefficient.
    pub mu_s: f64,
    /// k_t \[N/m\]. Default (2/7) k_n (of each material's linear normal law).
    #[serde(default)]
    pub k_t: Option<f64>,
    /// C_t \[kg/s\]. Default: the pair's normal dashpot C_n.
    #[serde(default)]
    pub c_t: Option<f64>,
    /// b ∈ \[0, 1\]: on slip the spring restarts at b μ_s |F_N| / k_t. Default 0 (pkdgrav).
    #[serde(default)]
    pub slip_reset: f64,
    /// How S is kept in the tangent plane as the normal turns. Default `Rotate`.
    #[serde(default)]
    pub frame: FrameMethod,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub k_t: f64,
    pub c_t: Option<f64>,
    pub mu_s: f64,
    pub slip_reset: f64,
    pub frame: FrameMethod,
}

/// The (2/7) k_n default needs a linear normal law to read k_n from.
fn default_k_t(n: &NormalSpec) -> Result<f64, crate::laws::slot::MixError> {
    match n {
        NormalSpec::Linear(s) | NormalSpec::LinearClamped(s) => Ok(2.0 / 7.0 * s.k_n),
        _ => Err(format!(
            "`Spring` needs `k_t` with a `{}` normal law (its stiffness changes with the overlap); give k_t, or use `Mindlin`",
            n.name()
        )
        .into()),
    }
}

/// Unlike materials: μ_s geometric, k_t harmonic (each side's default
/// (2/7) of its own k_n), C_t and b arithmetic.
pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    let frame = same_frame(a.frame, b.frame)?;
    let kt1 = match a.k_t {
        Some(k) => k,
        None => default_k_t(&ctx.a.normal)?,
    };
    let kt2 = match b.k_t {
        Some(k) => k,
        None => default_k_t(&ctx.b.normal)?,
    };
    Ok(Law {
        mu_s: geometric(a.mu_s, b.mu_s),
        k_t: harmonic(kt1, kt2),
        c_t: mix_c_t(a.c_t, b.c_t)?,
        slip_reset: arithmetic(a.slip_reset, b.slip_reset),
        frame,
    })
}

/// An explicit pair: its k_t, or (2/7) of the pair's own k_n.
pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    let k_t = match s.k_t {
        Some(k) => k,
        None => match ctx.normal.and_then(|n| n.constant_stiffness()) {
            Some(k) => 2.0 / 7.0 * k,
            None => default_k_t(ctx.normal_specs.0)?,
        },
    };
    Ok(Law {
        k_t,
        c_t: s.c_t,
        mu_s: s.mu_s,
        slip_reset: s.slip_reset,
        frame: s.frame,
    })
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut v = coulomb_problems(s.mu_s, s.c_t, s.slip_reset);
    if let Some(k) = s.k_t {
        crate::laws::check::positive(&mut v, "k_t", k, "N/m");
    }
    v
}

impl TangentialModel for Law {
    #[inline(always)]
    fn stiffness(&self, _: &NormalForce) -> f64 {
        self.k_t
    }
    coulomb_fields!();
}
