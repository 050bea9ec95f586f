//! `Tsuji(alpha)`: the Hertzian dashpot of Tsuji, Tanaka & Ishida (1992),
//! η = α √(μ k̂) δ^{1/4}, k̂ = (4/3) E* √R*. Its restitution depends on α
//! alone, not on the impact speed (`tests/laws_closed_form.rs` measures it). In terms
//! of this crate's stiffness-proportional form η = β √(μ S(δ)),
//! S = 2 E* √(R* δ), it is β = α √(2/3).

use super::DampingModel;
use crate::laws::normal::Normal;
use crate::laws::slot::MixCtx;

/// The damping constant α (dimensionless, ≥ 0).
pub type Spec = f64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub alpha: f64,
}

fn law(alpha: f64, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    match ctx.normal {
        Some(n) if n.constant_stiffness().is_none() => Ok(Law { alpha }),
        _ => Err("`Tsuji` damping is written for a Hertz-family normal law (Hertz, Jkr, Dmt); use `Restitution` or `Coefficient` with a linear law".into()),
    }
}

/// Unlike materials: the arithmetic mean.
pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    law(if a == b { *a } else { 0.5 * (a + b) }, ctx)
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    law(*s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    crate::laws::check::non_negative(&mut p, "", *s, "");
    p
}

impl DampingModel for Law {
    fn prefactor(&self, normal: &Normal, mu: f64) -> f64 {
        self.alpha * (2.0f64 / 3.0).sqrt() * (mu * normal.stiffness_ref()).sqrt()
    }
    fn scales_with_stiffness(&self) -> bool {
        true
    }
}
