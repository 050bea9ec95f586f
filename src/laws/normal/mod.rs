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
    /// Fraction of the kick during which the pair overlaps (1 but at the
    /// onset and release of a `contact_onset: Exact` contact): the tangential
    /// dashpot acts over this part only.
    pub window: f64,
    /// The normal relative speed the dashpot acted on \[m/s\]: the given
    /// one, or at an Exact window the one the kick gives (its power reads it).
    pub un: f64,
}

/// The normal relative speeds an Exact window needs: `un` at the predicted
/// velocities (u_{n+½} + (h/2) a_n), `un_half` at the half-step ones, and
/// `inv_mu` = 1/m_i + 1/m_j over the masses the kick moves (a fixed or
/// driven sphere, and a wall, count 0).
#[derive(Debug, Clone, Copy)]
pub struct OnsetSpeed {
    pub un: f64,
    pub un_half: f64,
    pub inv_mu: f64,
}

/// Fixed-point passes for the speed at an Exact window (see
/// [`NormalModel::evaluate_onset`]): one leaves 4e-6 of bias per
/// collision at 10 steps per collision, two leave 4e-8.
const ONSET_PASSES: usize = 2;

/// 5-point Gauss–Legendre nodes on [0, 1] and their weights.
const GL5: [(f64, f64); 5] = [
    (0.046_910_077_030_668, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// Whether a pair at geometry `g` with normal relative speed `un` touches or
/// parts within the kick of length `h` around this evaluation, so that an
/// Exact window applies; otherwise the window is wholly in contact and
/// [`NormalModel::evaluate_window`] is exactly [`NormalModel::evaluate`].
/// Kernels test it before they gather what only a window reads (the pair's
/// 1/m terms): most touching pairs are mid-contact.
#[inline(always)]
pub fn window_needed(g: &Geom, un: f64, h: f64) -> bool {
    !(g.x >= 0.5 * h * un.abs() && g.x > 0.0)
}

/// What every normal law provides. Dispatched without a virtual call by
/// [`Normal`]; every method is evaluated for the pair's reduced radius R*
/// (s_i at a wall), which the linear laws never need.
pub trait NormalModel {
    /// Whether a contact of this law, once made, holds past touching (its
    /// [`NormalModel::reach`] can be > 0). A constant, so the kernels of the
    /// other laws fold the neck's code away.
    const HOLDS: bool = false;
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
    /// acting \[m\]: JKR's neck. 0 for the others (and > 0 only when
    /// [`NormalModel::HOLDS`]).
    fn reach(&self, r: f64) -> f64;
    /// Collision time of a pair of reduced mass `mu` at approach speed `v`
    /// with dashpot `eta` \[s\]: the time scale `Auto` dt resolves. At v = 0
    /// (a resting pack) the time at the load overlap of `load` \[N\].
    fn collision_time(&self, mu: f64, r: f64, v: f64, eta: f64, load: f64) -> f64;
    /// Peak overlap of a head-on collision at approach speed `v` \[m\].
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64;
    /// Overlap under a static load `f` \[N\].
    fn load_overlap(&self, f: f64, r: f64) -> f64;

    /// While the overlap grows linearly in time from 0 to `x` > 0: the mean
    /// elastic force \[N\] and the mean damping scale. What
    /// `contact_onset: Exact` integrates over the overlapping part of a kick.
    /// This default integrates numerically (5-point Gauss–Legendre, enough
    /// for a term that acts over a fraction of one step); laws with a closed
    /// form override it.
    fn onset_mean(&self, x: f64, r: f64) -> (f64, f64) {
        let s_ref = self.stiffness_ref();
        let (mut f, mut s) = (0.0, 0.0);
        for (t, w) in GL5 {
            let xt = t * x;
            f += w * self.elastic(xt, r);
            s += w * (self.stiffness_at(xt, r) / s_ref).max(0.0).sqrt();
        }
        (f, s)
    }

    /// [`NormalModel::evaluate`] for `contact_onset: Exact`: the force the
    /// kick applies is the mean over the kick's window [t − h/2, t + h/2]
    /// around this evaluation, with the overlap linear in time and no force
    /// where it is negative. A window wholly in contact gives exactly
    /// `evaluate` (the mean of a linear law over a linear overlap is its
    /// midpoint value), so only pairs that touch or part within half a step
    /// of this evaluation — also ones whose surfaces are still apart,
    /// `g.x` ≤ 0 — take [`NormalModel::evaluate_onset`].
    #[inline(always)]
    fn evaluate_window(
        &self,
        g: &Geom,
        c_n: f64,
        eta_scales: bool,
        s: &OnsetSpeed,
        h: f64,
    ) -> NormalEval {
        if !window_needed(g, s.un, h) {
            return self.evaluate(g, c_n, eta_scales, s.un);
        }
        self.evaluate_onset(g, c_n, eta_scales, s, h)
    }

    /// The window of a pair touching or parting within this kick. The
    /// overlap's rate is the normal speed at this evaluation, which the
    /// kick itself sets: u = u_{n+½} − (h/2) F/μ with F this window's force.
    /// The predicted speed instead carries the pair's force of the last
    /// step, and across a window that force is what changes most (from
    /// none to some at onset, from the deepest to nothing at release). Used
    /// in the window, it made the release's reach too long by (h/2)|Δa| and
    /// fed an undamped gas a systematic +3.4e-5 of each collision's energy
    /// at 20 steps per collision (+5.5e-4 at 10); solved for the speed the
    /// force gives (two fixed-point passes, each contracting by ~(hω)²/8),
    /// the scheme is time-symmetric and the bias is below 1e-8. The other
    /// forces on the two particles (gravity, other contacts) are left out
    /// of u: they change little within a step, and at a window they move
    /// the reach by (h²/4)|a|, second order against the reach itself.
    #[inline(never)]
    fn evaluate_onset(
        &self,
        g: &Geom,
        c_n: f64,
        eta_scales: bool,
        s: &OnsetSpeed,
        h: f64,
    ) -> NormalEval {
        let mut ne = self.evaluate_partial(g, c_n, eta_scales, s.un, 0.5 * h * s.un.abs());
        for _ in 0..ONSET_PASSES {
            let un = s.un_half - 0.5 * h * ne.fn_scalar * s.inv_mu;
            let reach = 0.5 * h * un.abs();
            ne = if g.x >= reach && g.x > 0.0 {
                self.evaluate(g, c_n, eta_scales, un)
            } else {
                self.evaluate_partial(g, c_n, eta_scales, un, reach)
            };
        }
        ne
    }

    /// The partial-window branch of [`NormalModel::evaluate_window`]: the
    /// overlap reaches `x_end` = x + `reach` at the window's touching end and
    /// is positive for the fraction x_end / (2 reach) of it.
    #[inline(never)]
    fn evaluate_partial(
        &self,
        g: &Geom,
        c_n: f64,
        eta_scales: bool,
        un: f64,
        reach: f64,
    ) -> NormalEval {
        let x_end = g.x + reach;
        if x_end <= 0.0 || reach <= 0.0 {
            return NormalEval::default();
        }
        let window = (x_end / (2.0 * reach)).min(1.0);
        let (f_mean, s_mean) = self.onset_mean(x_end, g.r_star());
        let eta = if eta_scales { c_n * s_mean } else { c_n };
        let f_el = -window * f_mean;
        let fn_scalar = self.clamp(f_el + window * eta * un);
        // The stored energy, stiffness and contact radius stay those at the
        // evaluated overlap (the ledger reads the state, not the window).
        let nf = if g.x > 0.0 {
            NormalForce {
                f: window * f_mean,
                ..self.force(g)
            }
        } else {
            NormalForce {
                f: window * f_mean,
                ..NormalForce::default()
            }
        };
        NormalEval {
            nf,
            eta,
            f_el,
            fn_scalar,
            f_cap: self.cap_force(fn_scalar, g),
            window,
            un,
        }
    }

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
            window: 1.0,
            un,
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
        fn onset_mean(x: f64, r: f64) -> (f64, f64) = (x, r);
        fn evaluate_window(g: &Geom, c_n: f64, eta_scales: bool, s: &OnsetSpeed, h: f64) -> NormalEval = (g, c_n, eta_scales, s, h);
        fn evaluate_onset(g: &Geom, c_n: f64, eta_scales: bool, s: &OnsetSpeed, h: f64) -> NormalEval = (g, c_n, eta_scales, s, h);
        fn evaluate_partial(g: &Geom, c_n: f64, eta_scales: bool, un: f64, reach: f64) -> NormalEval = (g, c_n, eta_scales, un, reach);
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
    /// [`NormalModel::HOLDS`] of the pair's law: a contact may outlive touching.
    #[inline(always)]
    pub fn holds(&self) -> bool {
        match self {
            Normal::Linear(_) => <linear::Law as NormalModel>::HOLDS,
            Normal::LinearClamped(_) => <linear_clamped::Law as NormalModel>::HOLDS,
            Normal::Hertz(_) => <hertz::Law as NormalModel>::HOLDS,
            Normal::Jkr(_) => <jkr::Law as NormalModel>::HOLDS,
            Normal::Dmt(_) => <dmt::Law as NormalModel>::HOLDS,
        }
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    /// Hertz without its closed-form `onset_mean`: the trait's default quadrature.
    struct Numeric(hertz::Law);

    impl NormalModel for Numeric {
        fn force(&self, g: &Geom) -> NormalForce {
            self.0.force(g)
        }
        fn elastic(&self, x: f64, r: f64) -> f64 {
            self.0.elastic(x, r)
        }
        fn energy(&self, x: f64, r: f64) -> f64 {
            self.0.energy(x, r)
        }
        fn stiffness_at(&self, x: f64, r: f64) -> f64 {
            self.0.stiffness_at(x, r)
        }
        fn constant_stiffness(&self) -> Option<f64> {
            None
        }
        fn stiffness_ref(&self) -> f64 {
            self.0.stiffness_ref()
        }
        fn restitution_beta(&self, e: f64) -> f64 {
            self.0.restitution_beta(e)
        }
        fn clamp(&self, f: f64) -> f64 {
            f
        }
        fn cap_force(&self, f: f64, g: &Geom) -> f64 {
            self.0.cap_force(f, g)
        }
        fn reach(&self, _: f64) -> f64 {
            0.0
        }
        fn collision_time(&self, mu: f64, r: f64, v: f64, eta: f64, load: f64) -> f64 {
            self.0.collision_time(mu, r, v, eta, load)
        }
        fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64 {
            self.0.peak_overlap(mu, r, v)
        }
        fn load_overlap(&self, f: f64, r: f64) -> f64 {
            self.0.load_overlap(f, r)
        }
    }

    #[test]
    fn the_default_onset_quadrature_matches_the_closed_forms() {
        let law = hertz::Law { e_star: 3.3e10 };
        let (r, x) = (1.2e-3, 3e-6);
        let (f, s) = law.onset_mean(x, r);
        let (fq, sq) = Numeric(law).onset_mean(x, r);
        // F ∝ x^{3/2} is smooth enough for 5 points; the x^{1/4} scale has
        // an infinite slope at 0, which the quadrature resolves to ~1 %.
        assert!((fq / f - 1.0).abs() < 1e-3, "{fq} vs {f}");
        assert!((sq / s - 1.0).abs() < 2e-2, "{sq} vs {s}");
        // The energy is the antiderivative: the mean force is E(x)/x.
        assert!((f - law.energy(x, r) / x).abs() < 1e-12 * f);
        let lin = linear::Law { k_n: 5.91e4 };
        assert_eq!(lin.onset_mean(x, r), (0.5 * 5.91e4 * x, 1.0));
    }
}
