//! The rolling slot: resistance to the relative rolling (ω_i − ω_j) × n̂.

use glam::DVec3;

use crate::laws::rt::{RtCtx, RtOut};

/// What every rolling law provides.
pub trait RollingModel {
    /// The law's torque (or impulse cap) for one contact, updating its
    /// rolling-angle history `theta`.
    fn apply(&self, c: &RtCtx, theta: &mut DVec3) -> RtOut;
    /// Whether it acts as a post-kick impulse (the kick then runs the pass).
    fn impulse(&self) -> bool;
    /// The energy its history spring holds and the power that spring
    /// delivers to the relative rotation `w` (ω_i − ω_j) — what vanishes
    /// when a bond breaks and the contact history is reset.
    fn held(&self, c: &RtCtx, theta: &DVec3, w: DVec3) -> (f64, f64);
}

crate::slot! {
    /// Rolling slot (`materials.<m>.rolling`). A side without rolling resistance makes the pair have none.
    spec RollingSpec, law Rolling, none: (None), strict: false,
    laws {
        /// Schwartz et al. 2012: constant torque μ_r min(l_p, l_n) |F_N| against the relative rolling.
        ConstantTorque => constant_torque,
        /// Spring–dashpot–slider with shape parameter β (Zhang et al. 2017).
        Beta => beta,
    }
    dispatch {
        fn apply(c: &RtCtx, theta: &mut DVec3) -> RtOut = (c, theta);
        fn impulse() -> bool = ();
        fn held(c: &RtCtx, theta: &DVec3, w: DVec3) -> (f64, f64) = (c, theta, w);
    }
}
