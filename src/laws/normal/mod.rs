//! The normal slot: the elastic normal force of a contact and everything
//! derived from it — its stored energy, its stiffness (which the damping and
//! the β rolling laws scale with), the normal force a friction cap reads,
//! the time scale the step must resolve, the overlaps `sinter check`
//! predicts, and the restitution → damping map of `damping: Restitution(e)`.
//!
//! Every law here is "push positive": [`NormalForce::f`] > 0 pushes the pair
//! apart, < 0 pulls it together (adhesion).

use crate::laws::contact::Geom;

/// The elastic part of one contact's normal force, as a law evaluates it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalForce {
    /// Elastic force magnitude \[N\], positive pushing the spheres apart.
    pub f: f64,
    /// Stored energy \[J\] (elastic, plus surface energy for adhesive laws),
    /// zero when the surfaces just touch.
    pub energy: f64,
    /// Contact stiffness dF/dx at this overlap \[N/m\].
    pub stiffness: f64,
    /// √(S/S_ref): how the stiffness-proportional damping of this contact
    /// scales against the pair's constant (1 for laws of constant stiffness).
    pub damping_scale: f64,
    /// Contact radius a \[m\] (Hertz family; 0 for linear laws).
    pub contact_radius: f64,
}

/// One contact's normal force with its dashpot, as the kernel needs it.
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalEval {
    /// The elastic part.
    pub nf: NormalForce,
    /// The dashpot coefficient η at this contact \[kg/s\].
    pub eta: f64,
    /// The elastic force on i along n̂ (−nf.f) \[N\].
    pub f_el: f64,
    /// The total normal force on i along n̂ after the law's limit (positive pulls) \[N\].
    pub fn_scalar: f64,
    /// The normal force the caps read \[N\].
    pub f_cap: f64,
}

/// What every normal law provides. Dispatched without a virtual call by
/// [`Normal`]; every method is evaluated for the pair's reduced radius R*
/// (s_i at a wall), which the linear laws never need.
pub trait NormalModel {
    /// The force at the contact's overlap `g.x` (negative only for adhesive
    /// laws within their reach).
    fn force(&self, g: &Geom) -> NormalForce;
    /// Elastic force at overlap `x` for reduced radius `r` (bond
    /// equilibrium, the stress rule, a break's energy booking).
    fn elastic(&self, x: f64, r: f64) -> f64;
    /// Stored energy at overlap `x` \[J\].
    fn energy(&self, x: f64, r: f64) -> f64;
    /// Stiffness dF/dx at overlap `x` \[N/m\].
    fn stiffness_at(&self, x: f64, r: f64) -> f64;
    /// Some(k) when the stiffness is the constant k: damping then folds √k
    /// into the pair's constant and the kernel skips the scaling.
    fn constant_stiffness(&self) -> Option<f64>;
    /// The stiffness stiffness-proportional damping is written against: the
    /// damping coefficient is η = β √(μ S_ref) × `damping_scale`.
    fn stiffness_ref(&self) -> f64;
    /// β of `damping: Restitution(e)`, η = β √(μ S(δ)), such that a head-on
    /// collision rebounds with restitution `e` at every speed.
    fn restitution_beta(&self, e: f64) -> f64;
    /// The total normal force on i along n̂ (dashpot included; positive
    /// pulls i towards j) after the law's own limit (`LinearClamped` never
    /// lets it pull).
    fn clamp(&self, f_total: f64) -> f64;
    /// The normal force a Coulomb, rolling or twisting cap reads \[N\], from
    /// that total force (|F_N| for non-adhesive laws).
    fn cap_force(&self, f_total: f64, g: &Geom) -> f64;
    /// How far past touching (negative overlap) a contact, once made, keeps
    /// acting \[m\]: JKR's neck. 0 for the others.
    fn reach(&self, r: f64) -> f64;
    /// Collision time of a pair of reduced mass `mu` at approach speed `v`
    /// with dashpot `eta` \[s\]: the time scale `Auto` dt resolves. At v = 0
    /// (a resting pack) the time at the load overlap of `load` \[N\].
    fn collision_time(&self, mu: f64, r: f64, v: f64, eta: f64, load: f64) -> f64;
    /// Peak overlap of a head-on collision at approach speed `v` \[m\].
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64;
    /// Overlap under a static load `f` \[N\].
    fn load_overlap(&self, f: f64, r: f64) -> f64;

    /// The whole normal slot for one contact in one dispatch: elastic force,
    /// dashpot (η = c_n, or c_n × damping scale when `eta_scales`), the
    /// law's limit and the cap force, at normal relative speed `un`.
    #[inline(always)]
    fn evaluate(&self, g: &Geom, c_n: f64, eta_scales: bool, un: f64) -> NormalEval {
        let nf = self.force(g);
        let eta = if eta_scales {
            c_n * nf.damping_scale
        } else {
            c_n
        };
        let f_el = -nf.f;
        let fn_scalar = self.clamp(f_el + eta * un);
        NormalEval {
            nf,
            eta,
            f_el,
            fn_scalar,
            f_cap: self.cap_force(fn_scalar, g),
        }
    }
}

crate::slot! {
    /// Normal elastic slot (`materials.<m>.normal`).
    spec NormalSpec, law Normal, none: (), strict: false,
    laws {
        /// F = k_n x; the dashpot may pull at the end of a contact (the closed form assumes it).
        Linear => linear,
        /// As `Linear`, but the total normal force never attracts (LAMMPS `limit_damping`).
        LinearClamped => linear_clamped,
        /// F = (4/3) E* √R* δ^{3/2} from each material's Young's modulus and Poisson ratio.
        Hertz => hertz,
        /// Johnson–Kendall–Roberts adhesion: Hertz plus surface energy, a neck that holds past touching.
        Jkr => jkr,
        /// Derjaguin–Muller–Toporov adhesion: Hertz minus a constant pull 2π w R* while in contact.
        Dmt => dmt,
    }
    dispatch {
        fn force(g: &Geom) -> NormalForce = (g);
        fn evaluate(g: &Geom, c_n: f64, eta_scales: bool, un: f64) -> NormalEval = (g, c_n, eta_scales, un);
        fn elastic(x: f64, r: f64) -> f64 = (x, r);
        fn energy(x: f64, r: f64) -> f64 = (x, r);
        fn stiffness_at(x: f64, r: f64) -> f64 = (x, r);
        fn constant_stiffness() -> Option<f64> = ();
        fn stiffness_ref() -> f64 = ();
        fn restitution_beta(e: f64) -> f64 = (e);
        fn clamp(f_total: f64) -> f64 = (f_total);
        fn cap_force(f_total: f64, g: &Geom) -> f64 = (f_total, g);
        fn reach(r: f64) -> f64 = (r);
        fn collision_time(mu: f64, r: f64, v: f64, eta: f64, load: f64) -> f64 = (mu, r, v, eta, load);
        fn peak_overlap(mu: f64, r: f64, v: f64) -> f64 = (mu, r, v);
        fn load_overlap(f: f64, r: f64) -> f64 = (f, r);
    }
}

impl NormalSpec {
    /// A representative stiffness of one material's law \[N/m\]: k_n, or for
    /// the Hertz family E (a tangential spring's default is 2/7 of the pair's).
    pub fn stiffness_hint(&self) -> f64 {
        match self {
            NormalSpec::Linear(s) | NormalSpec::LinearClamped(s) => s.k_n,
            NormalSpec::Hertz(s) => s.youngs,
            NormalSpec::Jkr(s) => s.youngs,
            NormalSpec::Dmt(s) => s.youngs,
        }
    }

    /// Young's modulus and Poisson ratio, for the laws that have them.
    pub fn moduli(&self) -> Option<(f64, f64)> {
        match self {
            NormalSpec::Linear(_) | NormalSpec::LinearClamped(_) => None,
            NormalSpec::Hertz(s) => Some((s.youngs, s.poisson)),
            NormalSpec::Jkr(s) => Some((s.youngs, s.poisson)),
            NormalSpec::Dmt(s) => Some((s.youngs, s.poisson)),
        }
    }
}

impl Normal {
    /// Whether the law attracts (it needs contacts kept past touching, and
    /// its snap-off is booked in the ledger).
    pub fn adhesive(&self) -> bool {
        matches!(self, Normal::Jkr(_) | Normal::Dmt(_))
    }
}

/// Harmonic mean, exact for equal values: two half-contacts in series.
pub fn harmonic(a: f64, b: f64) -> f64 {
    if a == b { a } else { 2.0 * a * b / (a + b) }
}

/// 1/E* = (1 − ν_a²)/E_a + (1 − ν_b²)/E_b.
pub fn e_star(ea: f64, na: f64, eb: f64, nb: f64) -> f64 {
    1.0 / ((1.0 - na * na) / ea + (1.0 - nb * nb) / eb)
}

/// Problems of a Young's modulus and Poisson ratio pair.
pub fn moduli_problems(youngs: f64, poisson: f64) -> crate::laws::check::Problems {
    let mut p = Vec::new();
    crate::laws::check::positive(&mut p, "youngs", youngs, "Pa");
    crate::laws::check::in_open(&mut p, "poisson", poisson, -1.0, 0.5);
    p
}
