//! The damping slot: the normal dashpot, η u_n. A law gives the pair's
//! constant (cached per pair at neighbour rebuilds, it depends on the pair's
//! reduced mass) and says whether η also scales with the contact stiffness,
//! η = constant × `NormalForce::damping_scale` (for laws of constant
//! stiffness the scale is folded into the constant).

use crate::laws::normal::Normal;

/// What every damping law provides.
pub trait DampingModel {
    /// The pair's damping constant for reduced mass `mu` \[kg/s, or kg/s per
    /// unit of damping scale\].
    fn prefactor(&self, normal: &Normal, mu: f64) -> f64;
    /// Whether η = prefactor × damping scale (true) or η = prefactor.
    fn scales_with_stiffness(&self) -> bool;
}

crate::slot! {
    /// Normal damping slot (`materials.<m>.damping`). An undamped and a
    /// damped material do not mix: give the pair in `pairs`.
    spec DampingSpec, law Damping, none: (Undamped), strict: true,
    laws {
        /// C_n \[kg/s\] given directly.
        Coefficient => coefficient,
        /// The dashpot that gives this restitution coefficient (0, 1] at every
        /// impact speed: C_n = −2 ln ε √(k_n μ/(π² + ln² ε)) for the linear law,
        /// η = β(ε) √(μ S(δ)) for the Hertz family.
        Restitution => restitution,
        /// Tsuji et al. (1992): η = α √(μ k̂) δ^{1/4} with k̂ = (4/3) E* √R*,
        /// the Hertz family only.
        Tsuji => tsuji,
    }
    dispatch {
        fn prefactor(normal: &Normal, mu: f64) -> f64 = (normal, mu);
        fn scales_with_stiffness() -> bool = ();
    }
}
