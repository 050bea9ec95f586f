//! `van_der_waals`: a Hamaker-type attraction between sphere surfaces, the
//! second cohesive law on the [`PairLaw`] interface (and the worked example
//! of "Adding a force law" in the README).
//!
//! For surface separation D = ρ − s_i − s_j and R* = s_i s_j / (s_i + s_j),
//! the Derjaguin sphere–sphere force is F = A R* / (6 D²), attractive, for
//! D_min ≤ D < D_max; it is capped at its D_min value when the surfaces are
//! closer or overlap (the contact model carries the repulsion), and cut off
//! beyond D_max. The potential U = −(A R*/6)(1/D − 1/D_max) is continuous
//! (zero at the cut-off), extended linearly inside D_min, so the ledger books
//! it as stored energy.

use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::laws::pair_force::{LedgerKind, PairCtx, PairForceSystem, PairLaw, PairResult, PairSource};
use crate::engine::schedule::System;

/// `VanDerWaals(hamaker: 6.5e-20, d_min: 4e-10, d_max: 1e-6)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Hamaker constant A \[J\] (glass ≈ 6.5e-20).
    pub hamaker: f64,
    /// Closest separation D_min \[m\]; the force is capped at its value there. Default 4e-10.
    #[serde(default = "d_min")]
    pub d_min: f64,
    /// Cut-off separation D_max \[m\].
    pub d_max: f64,
}

fn d_min() -> f64 {
    4e-10
}

pub fn build(spec: &Spec, _ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    if !(spec.hamaker.is_finite() && spec.hamaker >= 0.0) {
        return Err(format!("`hamaker` must be ≥ 0 J, got {}", spec.hamaker).into());
    }
    if !(spec.d_min.is_finite() && spec.d_min > 0.0 && spec.d_max.is_finite() && spec.d_max > spec.d_min) {
        return Err(format!("need 0 < d_min < d_max (finite, metres), got d_min = {}, d_max = {}", spec.d_min, spec.d_max).into());
    }
    Ok(Box::new(PairForceSystem::new(VanDerWaals { spec: spec.clone() })))
}

pub struct VanDerWaals {
    pub spec: Spec,
}

impl PairLaw for VanDerWaals {
    type State = ();
    const NAME: &'static str = "van_der_waals";
    const LEDGER: LedgerKind = LedgerKind::Other;

    fn source(&self) -> PairSource {
        PairSource::Neighbours { range: self.spec.d_max }
    }

    #[inline]
    fn compute(&self, c: &PairCtx, _: &mut ()) -> PairResult {
        let d = c.dj.pos - c.di.pos;
        let rho = d.length();
        let gap = rho - c.ri - c.rj;
        let Spec { hamaker, d_min, d_max } = self.spec;
        if gap >= d_max {
            return PairResult::default();
        }
        let r_star = c.ri * c.rj / (c.ri + c.rj);
        let a = hamaker * r_star / 6.0;
        let dd = gap.max(d_min);
        let f = a / (dd * dd);
        let mut u = -a * (1.0 / dd - 1.0 / d_max);
        if gap < d_min {
            u -= f * (d_min - gap);
        }
        PairResult {
            // Attractive: pulls i towards j.
            f: f * (d / rho),
            energy: u,
            ..Default::default()
        }
    }
}
