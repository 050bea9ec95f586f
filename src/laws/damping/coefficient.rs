//! `Coefficient(C_n)`: a dashpot of constant coefficient \[kg/s\].

use super::DampingModel;
use crate::laws::normal::Normal;
use crate::laws::slot::MixCtx;

/// C_n \[kg/s\].
pub type Spec = f64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub c_n: f64,
}

/// Unlike materials: the arithmetic mean.
pub fn mix(a: &Spec, b: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law {
        c_n: if a == b { *a } else { 0.5 * (a + b) },
    })
}

pub fn pair(s: &Spec, _: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    Ok(Law { c_n: *s })
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    crate::laws::check::non_negative(&mut p, "", *s, "kg/s");
    p
}

impl DampingModel for Law {
    fn prefactor(&self, _: &Normal, _: f64) -> f64 {
        self.c_n
    }
    fn scales_with_stiffness(&self) -> bool {
        false
    }
}
