//! Rolling and twisting resistance: what the two slots share.
//!
//! Two families (docs/physics.md §3):
//! - the constant-torque laws of Schwartz et al. 2012. They are applied as a
//!   velocity-level impulse after the second half-kick ([`apply_impulse`]):
//!   the impulse is the full-step torque h·M_cap, but never more than what
//!   brings the relative rolling (twisting) to zero, along the direction of
//!   the relative rotation *after* the kick. So they cannot carry the motion
//!   past zero (no chatter) and leave no creep, and a torque couple on the
//!   relative rotation can only remove energy — also for unequal radii, where
//!   the paper's F_N × v_rot direction can add energy;
//! - the β spring–dashpot–slider laws, ordinary torques integrated by the
//!   leapfrog. The rolling angle is an angle (rad), accumulated from
//!   ω_i − ω_j, so it stays finite at walls where the "rolling displacement"
//!   of other codes divides by a radius sum.

use glam::DVec3;

use crate::engine::resources::FrictionOrder;
use crate::laws::contact::{Geom, Kin};
use crate::laws::normal::NormalForce;

/// The β laws' parameters, the same for rolling and twisting: a friction
/// coefficient μ (`mu_r` or `mu_t` in the scene) and the shape parameter β
/// of the lever r = β R*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BetaLaw {
    pub mu: f64,
    pub beta: f64,
}

impl BetaLaw {
    /// Unlike materials: μ geometric, β arithmetic.
    pub fn mix(a: BetaLaw, b: BetaLaw) -> BetaLaw {
        BetaLaw {
            mu: crate::laws::tangential::geometric(a.mu, b.mu),
            beta: crate::laws::tangential::arithmetic(a.beta, b.beta),
        }
    }

    /// μ ≥ 0 (reported at `mu_field`) and β ∈ (0, 1].
    pub fn problems(&self, mu_field: &'static str) -> Vec<(&'static str, String)> {
        let mut v = Vec::new();
        crate::laws::check::non_negative(&mut v, mu_field, self.mu, "");
        crate::laws::check::in_range(&mut v, "beta", self.beta, 0.0, 1.0, true);
        v
    }
}

/// β when a scene gives none.
pub fn default_beta() -> f64 {
    0.5
}

/// What a rolling or twisting law sees of one contact.
pub struct RtCtx<'a> {
    pub g: &'a Geom,
    pub k: &'a Kin,
    pub nf: &'a NormalForce,
    /// The normal dashpot η \[kg/s\].
    pub eta: f64,
    /// The tangential spring's k_t, C_t and μ_s at this contact (0 if frictionless).
    pub k_t: f64,
    pub c_t: f64,
    pub mu_s: f64,
    /// The normal force the caps read \[N\] (k_n x for bonded pairs).
    pub f_cap: f64,
    /// Older than one collision time.
    pub persistent: bool,
    /// The normal at the previous evaluation.
    pub n_prev: DVec3,
    pub h: f64,
}

/// A rolling or twisting law's result for one contact.
#[derive(Debug, Default, Clone, Copy)]
pub struct RtOut {
    /// Torque on i \[N m\] (j gets the opposite).
    pub m: DVec3,
    /// Constant-torque cap for the post-kick impulse \[N m\] (0: none).
    pub cap: f64,
    /// Work done on the law's history spring over this step \[J\] (an
    /// energy, summed as it comes; slip is this work minus the change of
    /// `energy`), and the dashpot's power \[W\] (integrated by the trapezoid rule).
    pub w_spring: f64,
    pub p_damping: f64,
    /// Stored energy \[J\].
    pub energy: f64,
}

/// Apply one contact's constant-torque rolling and twisting impulses to the
/// spins of i and (unless it is a wall, `inv_j = 0` and `omega_j = None`) j.
/// Returns the kinetic energy removed by (rolling, twisting), computed exactly.
// Always inlined: the kick calls it once per contact in a serial
// Gauss–Seidel sweep whose time is the latency of this body; a call, the
// `Option` test and the spills around it sit on that dependency chain.
#[inline(always)]
pub fn apply_impulse(
    order: &FrictionOrder,
    omega_i: &mut DVec3,
    mut omega_j: Option<&mut DVec3>,
    inv_i: f64,
    inv_j: f64,
    h: f64,
) -> (f64, f64) {
    let k = inv_i + inv_j;
    if k == 0.0 {
        return (0.0, 0.0);
    }
    let n = order.n;
    let mut removed = (0.0, 0.0);
    if order.roll_cap > 0.0 {
        let w = *omega_i - omega_j.as_deref().copied().unwrap_or(DVec3::ZERO);
        let wt = w - w.dot(n) * n;
        let m = wt.length();
        if m > 0.0 {
            let cap = order.roll_cap * h;
            // Full stop when the cap suffices (cap k ≥ m), else slide at the cap.
            let j = if cap * k >= m { m / k } else { cap };
            let dl = wt * (-j / m);
            *omega_i += dl * inv_i;
            if let Some(oj) = omega_j.as_deref_mut() {
                *oj -= dl * inv_j;
            }
            removed.0 = j * m - 0.5 * j * j * k;
        }
    }
    if order.twist_cap > 0.0 {
        let w = *omega_i - omega_j.as_deref().copied().unwrap_or(DVec3::ZERO);
        let wn = w.dot(n);
        let m = wn.abs();
        if m > 0.0 {
            let j = (order.twist_cap * h).min(m / k);
            // −j sign(w_n) as a sign copy (m > 0 here, so w_n is not 0 or
            // NaN, and j ≥ 0): the same bits as `signum`, whose NaN test sat on the
            // pass's dependency chain.
            let dl = -j.copysign(wn) * n;
            *omega_i += dl * inv_i;
            if let Some(oj) = omega_j {
                *oj -= dl * inv_j;
            }
            removed.1 = j * m - 0.5 * j * j * k;
        }
    }
    removed
}
