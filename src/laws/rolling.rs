//! Rolling and twisting resistance.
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
//! - the β spring–dashpot–slider laws ([`beta_rolling`], [`beta_twisting`]),
//!   ordinary forces integrated by the leapfrog. The rolling angle is an
//!   angle (rad), accumulated from ω_i − ω_j, so it stays finite at walls
//!   where the "rolling displacement" of other codes divides by a radius sum.

use glam::DVec3;

use crate::engine::resources::FrictionOrder;
use crate::laws::frame;
use crate::scene::schema::FrameMethod;

/// β rolling. Returns (torque on i, power taken from the relative rotation,
/// damping part of it, stored energy). The partner gets the opposite torque.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn beta_rolling(
    theta: &mut DVec3,
    n_prev: DVec3,
    n: DVec3,
    w: DVec3,
    w_half: DVec3,
    k_r: f64,
    c_r: f64,
    cap: f64,
    persistent: bool,
    h: f64,
) -> (DVec3, f64, f64, f64) {
    if !persistent || k_r <= 0.0 {
        *theta = DVec3::ZERO;
        return (DVec3::ZERO, 0.0, 0.0, 0.0);
    }
    *theta = frame::follow(*theta, n_prev, n, FrameMethod::Rotate);
    let wt = w - w.dot(n) * n;
    let wht = w_half - w_half.dot(n) * n;
    *theta += wht * h;
    let trial = -k_r * *theta - c_r * wt;
    let mag = trial.length();
    let (m, p_damp) = if mag > cap {
        // Slide at the cap; the spring carries the whole cap torque.
        let m = trial * (cap / mag);
        *theta = -m / k_r;
        (m, 0.0)
    } else {
        (trial, c_r * wt.length_squared())
    };
    (m, -m.dot(wt), p_damp, 0.5 * k_r * theta.length_squared())
}

/// β twisting about the normal. Same return convention as [`beta_rolling`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn beta_twisting(
    phi: &mut f64,
    n: DVec3,
    w: DVec3,
    w_half: DVec3,
    k_q: f64,
    c_q: f64,
    cap: f64,
    persistent: bool,
    h: f64,
) -> (DVec3, f64, f64, f64) {
    if !persistent || k_q <= 0.0 {
        *phi = 0.0;
        return (DVec3::ZERO, 0.0, 0.0, 0.0);
    }
    let wn = w.dot(n);
    *phi += w_half.dot(n) * h;
    let trial = -k_q * *phi - c_q * wn;
    let (m, p_damp) = if trial.abs() > cap {
        let m = cap * trial.signum();
        *phi = -m / k_q;
        (m, 0.0)
    } else {
        (trial, c_q * wn * wn)
    };
    (m * n, -m * wn, p_damp, 0.5 * k_q * *phi * *phi)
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
            let dl = -j * wn.signum() * n;
            *omega_i += dl * inv_i;
            if let Some(oj) = omega_j {
                *oj -= dl * inv_j;
            }
            removed.1 = j * m - 0.5 * j * j * k;
        }
    }
    removed
}
