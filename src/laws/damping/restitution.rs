//! `Restitution(e)`: the dashpot that gives restitution e at every impact
//! speed. The pair's normal law supplies the map e → β
//! (`NormalModel::restitution_beta`) with η = β √(μ S(δ)): for the linear
//! law that is the closed form C_n = −2 ln e √(k_n μ/(π² + ln² e)); for the
//! Hertz family the numerically inverted dimensionless collision
//! (`crate::laws::normal::hertz`). Applying the linear map to a Hertz
//! stiffness instead would give 0.91 for e = 0.9 and 0.54 for e = 0.5, and
//! a restitution that drifts with speed.

use super::DampingModel;
use crate::laws::normal::Normal;
use crate::laws::slot::MixCtx;

/// The coefficient of restitution e ∈ (0, 1].
pub type Spec = f64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub e: f64,
    /// β for the pair's normal law.
    pub beta: f64,
}

fn law(e: f64, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    let normal = ctx
        .normal
        .ok_or("the restitution damping needs the pair's normal law")?;
    Ok(Law {
        e,
        beta: normal.restitution_beta(e),
    })
}

/// Unlike materials: the geometric mean of the restitutions.
pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    law(if a == b { *a } else { (a * b).sqrt() }, ctx)
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    law(*s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    crate::laws::check::in_range(&mut p, "", *s, 0.0, 1.0, true);
    p
}

impl DampingModel for Law {
    fn prefactor(&self, normal: &Normal, mu: f64) -> f64 {
        match normal.constant_stiffness() {
            Some(k) => self.beta * (k * mu).sqrt(),
            None => self.beta * (mu * normal.stiffness_ref()).sqrt(),
        }
    }
    fn scales_with_stiffness(&self) -> bool {
        true
    }
}
