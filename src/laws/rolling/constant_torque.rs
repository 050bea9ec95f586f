//! `ConstantTorque(mu_r)`: the rolling friction of Schwartz et al. (2012),
//! a torque couple μ_r l |F_N| against the relative rolling, l = min(l_i, l_j)
//! (l_i at a wall), applied after the kick as an impulse that cannot carry
//! the relative rolling past zero (`crate::laws::rt`).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::RollingModel;
use crate::laws::rt::{RtCtx, RtOut};
use crate::laws::slot::MixCtx;
use crate::laws::tangential::geometric;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// μ_r, the rolling friction coefficient.
    pub mu_r: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub mu_r: f64,
}

pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        mu_r: geometric(a.mu_r, b.mu_r),
    })
}

pub fn pair(s: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law { mu_r: s.mu_r })
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    crate::laws::check::non_negative(&mut p, "mu_r", s.mu_r, "");
    p
}

impl RollingModel for Law {
    #[inline(always)]
    fn apply(&self, c: &RtCtx, _: &mut DVec3) -> RtOut {
        RtOut {
            cap: if c.persistent { self.mu_r * c.g.l_roll * c.f_cap } else { 0.0 },
            ..Default::default()
        }
    }
    fn impulse(&self) -> bool {
        true
    }
    fn held(&self, _: &RtCtx, _: &DVec3, _: DVec3) -> (f64, f64) {
        (0.0, 0.0)
    }
}
