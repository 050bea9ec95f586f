//! The twisting slot: resistance to the relative spin about the normal.

use crate::laws::rt::{RtCtx, RtOut};

/// What every twisting law provides.
pub trait TwistingModel {
    /// The law's torque (or impulse cap) for one contact, updating its
    /// twist-angle history `phi`.
    fn apply(&self, c: &RtCtx, phi: &mut f64) -> RtOut;
    /// Whether it acts as a post-kick impulse.
    fn impulse(&self) -> bool;
    /// The energy its history spring holds and the power it delivers to the
    /// relative rotation `w` (see the rolling slot).
    fn held(&self, c: &RtCtx, phi: f64, w: glam::DVec3) -> (f64, f64);
}

crate::slot! {
    /// Twisting slot (`materials.<m>.twisting`).
    spec TwistingSpec, law Twisting, none: (None), strict: false,
    laws {
        /// Schwartz et al. 2012: constant torque μ_t r_c |F_N| about the normal.
        ConstantTorque => constant_torque,
        /// Spring–dashpot–slider with shape parameter β: k_q = 2 k_t (βR*)², cap μ_t βR* μ_s |F_N|.
        Beta => beta,
    }
    dispatch {
        fn apply(c: &RtCtx, phi: &mut f64) -> RtOut = (c, phi);
        fn impulse() -> bool = ();
        fn held(c: &RtCtx, phi: f64, w: glam::DVec3) -> (f64, f64) = (c, phi, w);
    }
}
