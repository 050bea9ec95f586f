//! `ConstantTorque(mu_t)`: the twisting friction of Schwartz et al. (2012),
//! μ_t r_c |F_N| about n̂ driving the two spins about n̂ together, with the
//! same no-reversal impulse as rolling (`crate::laws::rt`).

use serde::{Deserialize, Serialize};

use super::TwistingModel;
use crate::laws::rt::{RtCtx, RtOut};
use crate::laws::slot::MixCtx;
use crate::laws::tangential::geometric;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_t, the twisting friction coefficient.
    pub mu_t: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub mu_t: f64,
}

pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        mu_t: geometric(a.mu_t, b.mu_t),
    })
}

pub fn pair(s: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law { mu_t: s.mu_t })
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    crate::laws::check::non_negative(&mut p, "mu_t", s.mu_t, "");
    p
}

impl TwistingModel for Law {
    #[inline(always)]
    fn apply(&self, c: &RtCtx, _: &mut f64) -> RtOut {
        RtOut {
            cap: if c.persistent { self.mu_t * c.g.r_c() * c.f_cap } else { 0.0 },
            ..Default::default()
        }
    }
    fn impulse(&self) -> bool {
        true
    }
    fn held(&self, _: &RtCtx, _: f64, _: glam::DVec3) -> (f64, f64) {
        (0.0, 0.0)
    }
}
