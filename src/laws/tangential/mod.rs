//! The tangential slot: the history spring's stiffness and dashpot and the
//! Coulomb limit's parameters. The evaluation order shared by every law —
//! keep S in the turning tangent plane, accumulate u_t h, trial force
//! k_t S + C_t u_t, cap at μ_s times the normal law's cap force, restart the
//! spring at b × cap — is written once in `crate::laws::contact::evaluate`.

use crate::laws::frame::FrameMethod;
use crate::laws::normal::NormalForce;
use crate::laws::slot::MixError;

/// The tangential law's parameters at one contact.
#[derive(Debug, Clone, Copy)]
pub struct Coulomb {
    pub k_t: f64,
    pub c_t: Option<f64>,
    pub mu_s: f64,
    pub slip_reset: f64,
    pub frame: FrameMethod,
}

/// What every tangential law provides.
pub trait TangentialModel {
    /// Spring stiffness k_t at this contact \[N/m\].
    fn stiffness(&self, nf: &NormalForce) -> f64;
    /// C_t \[kg/s\]; None: the pair's normal dashpot η.
    fn c_t(&self) -> Option<f64>;
    /// Static friction coefficient μ_s.
    fn mu_s(&self) -> f64;
    /// b ∈ \[0, 1\]: the spring restarts at b μ_s |F_N| / k_t on slip.
    fn slip_reset(&self) -> f64;
    /// How S follows a turning normal.
    fn frame(&self) -> FrameMethod;

    /// Everything the shared Coulomb evaluation reads, in one dispatch.
    #[inline(always)]
    fn coulomb(&self, nf: &NormalForce) -> Coulomb {
        Coulomb {
            k_t: self.stiffness(nf),
            c_t: self.c_t(),
            mu_s: self.mu_s(),
            slip_reset: self.slip_reset(),
            frame: self.frame(),
        }
    }
}

/// The Coulomb accessors of [`TangentialModel`] for a `Law` that holds
/// `c_t`, `mu_s`, `slip_reset` and `frame` as fields (every law here: they
/// differ only in their stiffness). Written inside the law's `impl`.
macro_rules! coulomb_fields {
    () => {
        #[inline(always)]
        fn c_t(&self) -> Option<f64> {
            self.c_t
        }
        #[inline(always)]
        fn mu_s(&self) -> f64 {
            self.mu_s
        }
        #[inline(always)]
        fn slip_reset(&self) -> f64 {
            self.slip_reset
        }
        #[inline(always)]
        fn frame(&self) -> FrameMethod {
            self.frame
        }
    };
}

crate::slot! {
    /// Tangential slot (`materials.<m>.tangential`). A frictionless side makes the pair frictionless.
    spec TangentialSpec, law Tangential, none: (Frictionless), strict: false,
    laws {
        /// History spring k_t S + C_t u_t capped at μ_s |F_N| (Coulomb).
        Spring => spring,
        /// Mindlin's spring for Hertzian contacts, k_t = 8 G* a, capped at μ_s |F_N|.
        Mindlin => mindlin,
    }
    dispatch {
        fn stiffness(nf: &NormalForce) -> f64 = (nf);
        fn coulomb(nf: &NormalForce) -> Coulomb = (nf);
        fn c_t() -> Option<f64> = ();
        fn mu_s() -> f64 = ();
        fn slip_reset() -> f64 = ();
        fn frame() -> FrameMethod = ();
    }
}

/// Geometric mean, exact for equal values (a frictionless side makes the pair frictionless).
pub fn geometric(a: f64, b: f64) -> f64 {
    if a == b { a } else { (a * b).sqrt() }
}

/// Arithmetic mean, exact for equal values.
pub fn arithmetic(a: f64, b: f64) -> f64 {
    if a == b { a } else { 0.5 * (a + b) }
}

/// Unlike materials must keep S in the tangent plane the same way.
pub fn same_frame(a: FrameMethod, b: FrameMethod) -> Result<FrameMethod, MixError> {
    if a != b {
        return Err("the two materials keep the tangential spring in the tangent plane differently (`frame`); add a `pairs` entry".into());
    }
    Ok(a)
}

/// C_t of unlike materials: arithmetic when both give one, the pair's
/// dashpot when neither does; one without the other is ambiguous.
pub fn mix_c_t(a: Option<f64>, b: Option<f64>) -> Result<Option<f64>, MixError> {
    match (a, b) {
        (Some(x), Some(y)) => Ok(Some(arithmetic(x, y))),
        (None, None) => Ok(None),
        _ => Err("one material gives c_t and the other does not; add a `pairs` entry".into()),
    }
}

/// Problems shared by the Coulomb parameters.
pub fn coulomb_problems(
    mu_s: f64,
    c_t: Option<f64>,
    slip_reset: f64,
) -> Vec<(&'static str, String)> {
    use crate::laws::check;
    let mut v = Vec::new();
    check::non_negative(&mut v, "mu_s", mu_s, "");
    if let Some(c) = c_t {
        check::non_negative(&mut v, "c_t", c, "kg/s");
    }
    check::in_range(&mut v, "slip_reset", slip_reset, 0.0, 1.0, false);
    v
}
