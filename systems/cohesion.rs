//! `cohesion`: the cohesive bonds of Schwartz, Michel & Richardson (2013),
//! paper Eqs. 1–2, as a [`PairLaw`] over the bond table.
//!
//! A bond is a damped Hooke spring along the centre line:
//! F on i = (Y A_eff ε + γ u_n) n̂, ε = ρ/z − 1, u_n = (v_j − v_i)·n̂, acting
//! in compression only if the bond is `repulsive`. Bonded pairs also feel the
//! full SSDEM contact (`contact`). The tensile limit is checked here and the
//! break applied by `bond_break` after the force stage:
//! - `Strain(ε_max)`: ε > ε_max (default 2 s_eff / z − 1: the spheres stop touching);
//! - `Stress(σ)`: the *net* normal force across the bond — bond force plus the
//!   SSDEM normal force — over A_eff exceeds σ. The cohesive term alone
//!   already carries k_n x₀ / A_eff ≈ 1.57 MPa at rest for the paper's
//!   beads, so judging it alone would break ~35 % of bonds at t = 0
//!   (docs/physics.md §5); the net force is ≈ 0 at rest, as it should be.

use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::components::TensileLimit;
use crate::laws::pair_force::{LedgerKind, PairCtx, PairForceSystem, PairLaw, PairResult, PairSource};
use crate::engine::schedule::System;

/// `Cohesion` takes no parameters: each bond carries its own.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Spec;

pub fn build(_: &Spec, _ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    Ok(Box::new(PairForceSystem::new(BondLaw)))
}

/// The paper's bond law.
pub struct BondLaw;

impl PairLaw for BondLaw {
    type State = ();
    const NAME: &'static str = "cohesion";
    const LEDGER: LedgerKind = LedgerKind::Bond;

    fn source(&self) -> PairSource {
        PairSource::Bonds
    }

    #[inline(always)]
    fn compute(&self, c: &PairCtx, _: &mut ()) -> PairResult {
        let b = c.bonds;
        let k = c.index;
        if !b.intact[k] {
            return PairResult::default();
        }
        let d = c.dj.pos - c.di.pos;
        let rho = d.length();
        let n = d / rho;
        let z = b.z[k];
        let eps = rho / z - 1.0;
        let un = (c.dj.vel_pred - c.di.vel_pred).dot(n);
        let active = eps > 0.0 || b.repulsive[k];
        let ya = b.youngs[k] * b.area[k];
        let (f_el, f_d) = if active { (ya * eps, b.damping[k] * un) } else { (0.0, 0.0) };
        let breaks = match b.limit[k] {
            TensileLimit::Strain(max) => eps > max,
            TensileLimit::Stress(sigma) => (f_el + f_d + ssdem_normal(c, rho, un)) / b.area[k] > sigma,
        };
        PairResult {
            f: (f_el + f_d) * n,
            energy: if active { 0.5 * ya * z * eps * eps } else { 0.0 },
            dissipation: f_d * un,
            flag: breaks,
            value: eps,
            aux: f_el + f_d,
            ..Default::default()
        }
    }
}

/// The SSDEM normal force on i along n̂ (negative = pushing apart), exactly as
/// `contact` computes it for this pair.
pub fn ssdem_normal(c: &PairCtx, rho: f64, un: f64) -> f64 {
    let x = c.ri + c.rj - rho;
    if x <= 0.0 {
        return 0.0;
    }
    c.params
        .normal_force_at(c.c_n, x, c.ri * c.rj / (c.ri + c.rj), un)
}
