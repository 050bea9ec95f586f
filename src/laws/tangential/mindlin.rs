//! `Mindlin(mu_s, c_t, slip_reset, frame)`: the tangential stiffness of
//! two elastic spheres in Hertzian contact, k_t = 8 G* a with the contact
//! radius a = √(R* δ) of the normal law and 1/G* = (2 − ν_i)/G_i +
//! (2 − ν_j)/G_j, G = E/(2(1 + ν)) (docs/physics.md §9). The history spring
//! S accumulates u_t h as for `Spring`; the force k_t(a) S follows the
//! contact radius without rescaling S (the "no-slip Mindlin" of the DEM
//! literature, LAMMPS `mindlin`), capped at μ_s |F_N|.

use serde::{Deserialize, Serialize};

use super::{TangentialModel, arithmetic, coulomb_problems, geometric, mix_c_t, same_frame};
use crate::laws::frame::FrameMethod;
use crate::laws::normal::NormalForce;
use crate::laws::slot::MixCtx;

/// One material's parameters; the moduli come from its normal law.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_s, static friction coefficient.
    pub mu_s: f64,
    /// C_t \[kg/s\]. Default: the pair's normal dashpot η.
    #[serde(default)]
    pub c_t: Option<f64>,
    /// b ∈ \[0, 1\], as for `Spring`. Default 0.
    #[serde(default)]
    pub slip_reset: f64,
    /// Default `Rotate`.
    #[serde(default)]
    pub frame: FrameMethod,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    /// 8 G* \[Pa\].
    pub eight_g_star: f64,
    pub c_t: Option<f64>,
    pub mu_s: f64,
    pub slip_reset: f64,
    pub frame: FrameMethod,
}

fn g_star(ctx: &MixCtx) -> Result<f64, crate::laws::slot::MixError> {
    let (na, nb) = ctx.normal_specs;
    let (Some((ea, va)), Some((eb, vb))) = (na.moduli(), nb.moduli()) else {
        return Err("`Mindlin` needs Young's modulus and Poisson's ratio from a Hertz-family normal law (Hertz, Jkr, Dmt)".into());
    };
    let (ga, gb) = (ea / (2.0 * (1.0 + va)), eb / (2.0 * (1.0 + vb)));
    Ok(1.0 / ((2.0 - va) / ga + (2.0 - vb) / gb))
}

pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    let frame = same_frame(a.frame, b.frame)?;
    Ok(Law {
        eight_g_star: 8.0 * g_star(ctx)?,
        c_t: mix_c_t(a.c_t, b.c_t)?,
        mu_s: geometric(a.mu_s, b.mu_s),
        slip_reset: arithmetic(a.slip_reset, b.slip_reset),
        frame,
    })
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    mix(s, s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    coulomb_problems(s.mu_s, s.c_t, s.slip_reset)
}

impl TangentialModel for Law {
    #[inline(always)]
    fn stiffness(&self, nf: &NormalForce) -> f64 {
        self.eight_g_star * nf.contact_radius
    }
    coulomb_fields!();
}
