//! The SSDEM contact model of Schwartz, Richardson & Michel (2012) as fixed
//! slots, evaluated in the documented order
//! normal → damping → tangential (frame, accumulate, Coulomb cap) → rolling → twisting.
//!
//! Each slot is a pure function over the contact geometry [`Geom`] and
//! kinematics [`Kin`]; the particle–particle and the wall kernels both call
//! [`evaluate`], so walls get exactly the same laws. Forces are "on i" (the
//! lower-rank particle, docs/physics.md's p); j (n, or the wall) gets the opposite
//! force and the torque `m_j`.

use glam::DVec3;

use crate::laws::frame;
use crate::laws::normal::{Normal, NormalModel, OnsetSpeed};
use crate::laws::rolling::{Rolling, RollingModel};
use crate::laws::rt::RtCtx;
use crate::laws::tangential::{Tangential, TangentialModel};
use crate::laws::twisting::{Twisting, TwistingModel};

use crate::engine::resources::{ContactHistory, RtHistory};
use crate::laws::materials::PairParams;

/// Geometry of a contact (docs/physics.md §1): overlapping, or a held
/// contact (JKR's neck) past touching.
#[derive(Debug, Clone, Copy)]
pub struct Geom {
    /// Unit normal from i towards j.
    pub n: DVec3,
    /// Centre distance |ρ| \[m\].
    pub dist: f64,
    /// Overlap x = s_i + s_j − |ρ| \[m\]: > 0 but in a held contact.
    pub x: f64,
    /// Centre-to-contact-point distances \[m\].
    pub l_i: f64,
    pub l_j: f64,
    /// Contact radius of particle i (the contact-circle radius is derived from it on demand).
    pub s_i: f64,
    /// R* = s_i · r_star_num / r_star_den (s_j / (s_i + s_j), or 1 / 1 at a
    /// wall, where the product and quotient are exact): kept as its operands
    /// because only the β laws read it, and a division eagerly computed for
    /// every pair costs more than the rest of the geometry.
    r_star_num: f64,
    r_star_den: f64,
    /// Lever arm of the constant-torque rolling law: min(l_i, l_j), or l_i at a wall \[m\].
    pub l_roll: f64,
    /// 1 / |ρ| for a sphere pair; 0 at a wall, whose normal does not turn
    /// during a drift \[1/m\].
    pub inv_dist: f64,
}

impl Geom {
    /// R* = s_i s_j / (s_i + s_j), or s_i at a wall \[m\].
    #[inline(always)]
    pub fn r_star(&self) -> f64 {
        self.s_i * self.r_star_num / self.r_star_den
    }

    /// Contact-circle radius r_c = sqrt(s_i² − l_i²) \[m\] (only the twisting law needs it).
    #[inline(always)]
    pub fn r_c(&self) -> f64 {
        (self.s_i * self.s_i - self.l_i * self.l_i).max(0.0).sqrt()
    }

    /// Geometry of two spheres with contact radii `si`, `sj` at centre offset
    /// `d` (from i to j). None when they do not overlap.
    #[inline(always)]
    pub fn spheres(d: DVec3, si: f64, sj: f64) -> Option<Geom> {
        let dist2 = d.length_squared();
        let sum = si + sj;
        if dist2 >= sum * sum || dist2 == 0.0 {
            return None;
        }
        Some(Self::spheres_at(d, dist2, si, sj))
    }

    /// As [`Geom::spheres`] whether or not they overlap (x ≤ 0 when apart);
    /// None only for coincident centres.
    #[inline(always)]
    pub fn spheres_any(d: DVec3, si: f64, sj: f64) -> Option<Geom> {
        let dist2 = d.length_squared();
        if dist2 == 0.0 {
            return None;
        }
        Some(Self::spheres_at(d, dist2, si, sj))
    }

    #[inline(always)]
    fn spheres_at(d: DVec3, dist2: f64, si: f64, sj: f64) -> Geom {
        let sum = si + sj;
        let dist = dist2.sqrt();
        // One division for the whole geometry: divisions are the kernel's
        // longest-latency operations.
        let inv = 1.0 / dist;
        let n = d * inv;
        let l_i = 0.5 * (si * si - sj * sj + dist2) * inv;
        let l_j = dist - l_i;
        Geom {
            n,
            dist,
            x: sum - dist,
            l_i,
            l_j,
            s_i: si,
            r_star_num: sj,
            r_star_den: sum,
            l_roll: l_i.min(l_j).max(0.0),
            inv_dist: inv,
        }
    }

    /// Geometry of a sphere of radius `s` whose centre is at signed distance
    /// `d` from a wall with unit normal `wall_normal` (pointing to the sphere's side).
    #[inline(always)]
    pub fn wall(d: f64, s: f64, wall_normal: DVec3) -> Option<Geom> {
        if s - d <= 0.0 {
            return None;
        }
        Some(Self::wall_any(d, s, wall_normal))
    }

    /// As [`Geom::wall`] whether or not the sphere touches it (x ≤ 0 when apart).
    #[inline(always)]
    pub fn wall_any(d: f64, s: f64, wall_normal: DVec3) -> Geom {
        let x = s - d;
        let l_i = d;
        Geom {
            n: -wall_normal,
            dist: d,
            x,
            l_i,
            l_j: 0.0,
            s_i: s,
            r_star_num: 1.0,
            r_star_den: 1.0,
            l_roll: l_i.max(0.0),
            inv_dist: 0.0,
        }
    }
}

/// Relative kinematics at the contact point.
#[derive(Debug, Clone, Copy)]
pub struct Kin {
    /// u = v_j − v_i + l_j (n̂ × ω_j) + l_i (n̂ × ω_i) at the predicted velocities.
    pub u: DVec3,
    /// The same from the half-step (drift) velocities; the spring accumulates it.
    pub u_half: DVec3,
    /// (v_j − v_i)·n̂ at the half-step velocities (an Exact window's speed
    /// starts from it).
    pub un_half: f64,
    /// The spins, predicted and half-step: ω_i − ω_j is formed on demand
    /// because only the β laws and the bond check read it, and computed
    /// eagerly it costs every pair of a constant-torque scene.
    pub wi: DVec3,
    pub wj: DVec3,
    pub wi_h: DVec3,
    pub wj_h: DVec3,
}

impl Kin {
    /// Kinematics of a sphere pair. docs/physics.md §2: the l_i term has a PLUS sign
    /// (the 2012 paper's Eq. 8 prints a minus, which makes friction add spin).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn spheres(
        g: &Geom,
        vi: DVec3,
        vj: DVec3,
        wi: DVec3,
        wj: DVec3,
        vi_h: DVec3,
        vj_h: DVec3,
        wi_h: DVec3,
        wj_h: DVec3,
    ) -> Kin {
        Self::spheres_over(g, vi, vj, wi, wj, vi_h, vj_h, wi_h, wj_h, 0.0)
    }

    /// As [`Kin::spheres`], with the drift's relative displacement taken at
    /// the middle of the drift of length `h` that led to this geometry.
    ///
    /// The spring accumulates u_half h, and u_half's spin terms turn about
    /// the normal: taken at the end of the drift, a pair turning rigidly
    /// at Ω gets a false slip ½ h Ω × (Ω × n)-like each step, of one sign
    /// in the turning frame, so the spring of a spinning bonded body grows
    /// and feeds energy in at first order (a tumbling bonded cube gained
    /// 1.7 % of its kinetic energy in 10 ms at 50 steps per collision). At
    /// the midpoint, n_m = n − ½ h (v_j − v_i)_t / |ρ| to second order, a
    /// rigid turn gives no slip.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn spheres_over(
        g: &Geom,
        vi: DVec3,
        vj: DVec3,
        wi: DVec3,
        wj: DVec3,
        vi_h: DVec3,
        vj_h: DVec3,
        wi_h: DVec3,
        wj_h: DVec3,
        h: f64,
    ) -> Kin {
        let n = g.n;
        let vr_h = vj_h - vi_h;
        let n_m = n - (0.5 * h * g.inv_dist) * (vr_h - vr_h.dot(n) * n);
        Kin {
            u: vj - vi + g.l_j * n.cross(wj) + g.l_i * n.cross(wi),
            u_half: vr_h + n_m.cross(g.l_j * wj_h + g.l_i * wi_h),
            un_half: vr_h.dot(n),
            wi,
            wj,
            wi_h,
            wj_h,
        }
    }

    /// ω_i − ω_j at the predicted spins.
    #[inline(always)]
    pub fn w(&self) -> DVec3 {
        self.wi - self.wj
    }

    /// ω_i − ω_j at the half-step spins.
    #[inline(always)]
    pub fn w_half(&self) -> DVec3 {
        self.wi_h - self.wj_h
    }
}

/// Per-pair constants cached at neighbour rebuild.
#[derive(Debug, Clone, Copy)]
pub struct Coeffs {
    /// The damping law's constant for this pair's reduced mass (its η for
    /// laws of constant stiffness) \[kg/s\].
    pub c_n: f64,
    /// Reduced mass μ \[kg\] (a new contact's collision time needs it).
    pub mu: f64,
    /// 1/m_i + 1/m_j of the masses the kick moves (0 for a fixed or driven
    /// sphere) \[1/kg\]: how fast the pair's own force changes its normal
    /// speed, which an Exact window solves for.
    pub inv_mu: f64,
}

/// Result of one contact evaluation.
#[derive(Debug, Default, Clone, Copy)]
pub struct Eval {
    pub f: DVec3,
    pub m_i: DVec3,
    pub m_j: DVec3,
    /// The normal force the caps read (|F_N| for non-adhesive laws) \[N\].
    pub f_n: f64,
    /// Bonded pairs only: |k_t S + C_t u_t|, never capped \[N\] (the bonded
    /// shear check reads it).
    pub trial_t: f64,
    /// Bonded pairs only: |k_t S| and |C_t u_t| of the trial force \[N\].
    pub trial_spring: f64,
    pub trial_dashpot: f64,
    /// The elastic normal force, k_n x for the linear law \[N\].
    pub kx: f64,
    /// Constant-torque rolling / twisting caps for the post-kick impulse pass \[N m\].
    pub roll_cap: f64,
    pub twist_cap: f64,
    /// Powers \[W\] (force on i · relative velocity, positive = taken from motion).
    pub p_normal_damping: f64,
    pub p_tangential_damping: f64,
    /// Work done on the tangential spring over this step's displacement \[J\]
    /// (an energy, summed, not a power integrated by the trapezoid rule).
    pub w_spring: f64,
    /// Work done on the β rolling / twisting springs this step \[J\].
    pub w_rolling: f64,
    pub p_rolling_damping: f64,
    pub w_twisting: f64,
    pub p_twisting_damping: f64,
    /// Stored energies \[J\].
    pub e_normal: f64,
    pub e_tangential: f64,
    pub e_rolling: f64,
    pub e_twisting: f64,
}

/// Evaluate one contact (overlapping, or within an adhesive law's reach
/// once made) and update its history, slot by slot in the documented
/// order: normal → damping → tangential (frame, accumulate, Coulomb cap) →
/// rolling → twisting.
///
/// `bonded`: the pair is held by an intact bond — the tangential spring is
/// not capped (the bond breaks instead, see `trial_t`) and the rolling and
/// twisting caps use the elastic normal force (k_n x) rather than |F_N|,
/// because a bond at rest carries zero net normal force.
/// `RT`: whether the scene uses any rolling/twisting law; when false that
/// code is compiled out of the kernel.
/// `exact`: `contact_onset: Exact` (never for bonded pairs, which are not
/// released mid-step, nor for a held contact, which is not released at
/// touching: see [`exact_applies`]): the normal force and the tangential
/// dashpot act only over the part of the kick in which the pair overlaps.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<const RT: bool, const LEDGER: bool>(
    p: &PairParams,
    c: &Coeffs,
    g: &Geom,
    k: &Kin,
    hist: &mut ContactHistory,
    rt: &mut RtHistory,
    bonded: bool,
    exact: bool,
    h: f64,
) -> Eval {
    let n = g.n;
    let mut e = Eval::default();

    // Normal: the law's elastic force, then the dashpot; force on i along n̂
    // (positive pulls), after the law's own limit.
    let un = k.u.dot(n);
    // The linear law, by far the most used, gets its own straight-line path.
    let speed = OnsetSpeed {
        un,
        un_half: k.un_half,
        inv_mu: c.inv_mu,
    };
    let ne = match (&p.normal, exact) {
        (Normal::Linear(l), false) => l.evaluate(g, c.c_n, p.eta_scales, un),
        (Normal::Linear(l), true) => l.evaluate_window(g, c.c_n, p.eta_scales, &speed, h),
        (other, false) => other.evaluate(g, c.c_n, p.eta_scales, un),
        (other, true) => other.evaluate_window(g, c.c_n, p.eta_scales, &speed, h),
    };
    let (nf, eta, f_el, fn_scalar) = (ne.nf, ne.eta, ne.f_el, ne.fn_scalar);
    let f_normal = fn_scalar * n;
    e.f_n = ne.f_cap;
    e.p_normal_damping = (fn_scalar - f_el) * ne.un;
    e.e_normal = nf.energy;
    e.kx = nf.f;

    // A fresh contact starts with an empty history, and its first step only
    // counts the part of the step since the surfaces met: x / (approach
    // speed) ago, at most h. Counting the whole step would put the tangential
    // spring a fraction of a step ahead of the normal one, an O(h) phase error
    // that shows as spring energy left over at release. Its collision time
    // (the age at which rolling and twisting start) is taken at its own
    // approach speed, which only the Hertz family depends on.
    let mut dt_spring = h;
    if !hist.active {
        let approach = -k.u_half.dot(n);
        *hist = ContactHistory {
            n_prev: n,
            active: true,
            ..Default::default()
        };
        if RT {
            *rt = RtHistory {
                tau: p.collision_time(c.mu, g.r_star(), approach.abs(), 0.0),
                ..Default::default()
            };
        }
        if approach > 0.0 {
            dt_spring = (g.x / approach).clamp(0.0, h);
        }
    }

    let (mut k_t, mut c_t, mut mu_s) = (0.0, 0.0, 0.0);
    let mut f_t = DVec3::ZERO;
    if let Some(t) = &p.tangential {
        // Keep S in the current tangent plane as n̂ turns, then accumulate
        // the half-step tangential displacement (docs/physics.md §3).
        let cl = match t {
            Tangential::Spring(s) => s.coulomb(&nf),
            other => other.coulomb(&nf),
        };
        hist.s = frame::follow(hist.s, hist.n_prev, n, cl.frame);
        hist.s = twist(hist.s, n, 0.5 * dt_spring * (k.wi_h + k.wj_h).dot(n));
        let u_t = k.u - un * n;
        let d = k.u_half * dt_spring;
        let ds = d - d.dot(n) * n;
        let s_prev = hist.s;
        hist.s += ds;
        k_t = cl.k_t;
        // The dashpot acts over the overlapping part of the kick only, as
        // the normal one does (× 1, exactly, but at an Exact onset or release).
        c_t = cl.c_t.unwrap_or(eta) * ne.window;
        mu_s = cl.mu_s;
        let trial = k_t * hist.s + c_t * u_t;
        // Squares decide stick or slip, so a sticking contact of a scene
        // without the ledger takes no square root here (cap ≥ 0).
        let trial2 = trial.length_squared();
        if bonded {
            e.trial_t = trial2.sqrt();
            e.trial_spring = k_t * hist.s.length();
            e.trial_dashpot = c_t * u_t.length();
        }
        let cap = mu_s * e.f_n;
        if !bonded && trial2 > cap * cap {
            // Slip: force at the cap along its own direction; spring restarts at b × cap.
            let dir = trial * (1.0 / trial2.sqrt());
            f_t = cap * dir;
            hist.s = (cl.slip_reset * cap / k_t) * dir;
            // Sliding at the cap: the contact resisted the step's
            // displacement with a force going from last step's to the cap,
            // along the slip (S cannot say what it was: the default
            // slip_reset 0 leaves S = 0 between sliding steps); what the
            // spring does not keep of that work is slip. Over the whole
            // drift, also at onset: the kick applies the force for it all.
            if LEDGER {
                e.w_spring = 0.5 * (f64::from(hist.f_t_prev) + cap) * dir.dot(k.u_half) * h;
                hist.f_t_prev = cap as f32;
            }
        } else {
            f_t = trial;
            e.p_tangential_damping = c_t * u_t.length_squared();
            // Trapezoid along the spring's own displacement: exactly the
            // change of ½ k_t |S|² for a constant k_t, so a stuck spring
            // books no slip (a trapezoid of f·u over the predicted
            // velocities drifts by O(h³) per unit time, item 20).
            if LEDGER {
                e.w_spring = 0.5 * k_t * (s_prev + hist.s).dot(ds);
                hist.f_t_prev = trial2.sqrt() as f32;
            }
        }
        e.e_tangential = 0.5 * k_t * hist.s.length_squared();
    }
    e.f = f_normal + f_t;
    e.m_i = g.l_i * n.cross(f_t);
    e.m_j = g.l_j * n.cross(f_t);

    // The bond slot may switch rolling and twisting friction off across intact bonds.
    if RT && (!bonded || p.bond.rolling_twisting) {
        let ctx = RtCtx {
            g,
            k,
            nf: &nf,
            eta,
            k_t,
            c_t,
            mu_s,
            f_cap: if bonded { nf.f } else { e.f_n },
            persistent: rt.age >= rt.tau,
            n_prev: hist.n_prev,
            h,
        };
        // The paper's constant-torque laws only set a cap for the post-kick
        // impulse; every other law is a torque, added here.
        match &p.rolling {
            None => {}
            Some(Rolling::ConstantTorque(l)) => e.roll_cap = l.apply(&ctx, &mut rt.roll).cap,
            Some(r) => {
                let o = r.apply(&ctx, &mut rt.roll);
                e.roll_cap = o.cap;
                e.m_i += o.m;
                e.m_j -= o.m;
                e.w_rolling = o.w_spring;
                e.p_rolling_damping = o.p_damping;
                e.e_rolling = o.energy;
            }
        }
        match &p.twisting {
            None => {}
            Some(Twisting::ConstantTorque(l)) => e.twist_cap = l.apply(&ctx, &mut rt.twist).cap,
            Some(t) => {
                let o = t.apply(&ctx, &mut rt.twist);
                e.twist_cap = o.cap;
                e.m_i += o.m;
                e.m_j -= o.m;
                e.w_twisting = o.w_spring;
                e.p_twisting_damping = o.p_damping;
                e.e_twisting = o.energy;
            }
        }
    }
    hist.n_prev = n;
    if RT {
        rt.age += h;
    }
    e
}

/// `s` (in the plane normal to `n`) turned by `angle` about `n`: the
/// spring turns with the pair's mean spin about the normal, as the
/// material it is attached to does. Carried by the normal alone, a pair
/// spinning about its axis sees its load turn the other way, and a
/// spinning bonded body rings and damps for nothing (ten times the
/// tangential dashpot loss of the co-turning spring in a tumbling cube).
/// Cayley's form with 1/(1 + t²) taken as 1 − t²: no trigonometry and no
/// division in the kernel's hottest loop, and |S| shrinks by t⁴ ≈ 1e-13 a
/// step at 50 steps per collision in a body spinning at 10⁴ rad/s.
#[inline(always)]
fn twist(s: DVec3, n: DVec3, angle: f64) -> DVec3 {
    let t = 0.5 * angle;
    let q = 1.0 - t * t;
    s * ((1.0 - t * t) * q) + n.cross(s) * (2.0 * t * q)
}

/// The work the kicks did on a contact's tangential force over the drift
/// in which it parted \[J\]: i at half-step velocity `vi`, spin `wi` and
/// lever arm `li`, j likewise (a wall: its surface velocity, lever 0), the
/// contact point's relative velocity taken at the last normal with the
/// surfaces touching. The
/// spring-work sum gets each drift's ½ (F_old + F_new)·d at the evaluation
/// that ends it; a parting pair has no such evaluation, and leaving out its
/// ½ F_old·d under-books slip by ~1/(2 × steps per contact) (1 % of a
/// 75° oblique impact's slip at 50 steps per collision). The last force
/// points along S, or along the slip when S was reset to zero.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub fn release_work(
    hist: &ContactHistory,
    vi: DVec3,
    wi: DVec3,
    li: f64,
    vj: DVec3,
    wj: DVec3,
    lj: f64,
    h: f64,
) -> f64 {
    let f = f64::from(hist.f_t_prev);
    if f == 0.0 {
        return 0.0;
    }
    let n = hist.n_prev;
    let u_half = vj - vi + n.cross(lj * wj + li * wi);
    let dir = if hist.s != DVec3::ZERO {
        hist.s.normalize_or_zero()
    } else {
        (u_half - u_half.dot(n) * n).normalize_or_zero()
    };
    0.5 * f * dir.dot(u_half) * h
}

/// Whether `contact_onset: Exact`'s window applies to a contact with this
/// history: not to a held one (JKR) already made, whose force does not
/// vanish at touching; only its onset falls inside a kick. Callers test
/// `exact` first, so runs without `Exact` never read the law here.
#[inline(always)]
pub fn exact_applies(p: &PairParams, hist: &ContactHistory) -> bool {
    !(hist.active && p.normal.holds())
}

/// `contact_onset: Exact` for a pair whose surfaces are apart at this
/// evaluation (`g.x` ≤ 0) but overlap during part of the kick around it —
/// about to touch, or just parted: the normal slot's window force and the
/// tangential dashpot over the same part of the kick, or None when the
/// surfaces stay apart over the whole kick. No history is kept: the
/// tangential spring starts when the surfaces touch, and a parted
/// contact's history is already cleared.
///
/// The dashpot matters: at onset the tangential velocity is at its largest,
/// and leaving the window's share out (while the overlapping side of the
/// same phase gets it, scaled by its window) biased the tangential
/// restitution by +0.6 % on average over contact phases.
/// `speed`: the normal relative speeds and μ ([`OnsetSpeed`]); `u_of`:
/// the contact-point relative velocity at the predicted velocities, asked
/// for only when the window overlaps.
#[inline(never)]
pub fn evaluate_apart(
    p: &PairParams,
    c_n: f64,
    g: &Geom,
    speed: &OnsetSpeed,
    h: f64,
    u_of: impl FnOnce() -> DVec3,
) -> Option<Eval> {
    if g.x + 0.5 * h * speed.un.abs() <= 0.0 {
        return None;
    }
    let ne = p.normal.evaluate_onset(g, c_n, p.eta_scales, speed, h);
    let n = g.n;
    let mut e = Eval {
        f: ne.fn_scalar * n,
        f_n: ne.f_cap,
        kx: ne.nf.f,
        p_normal_damping: (ne.fn_scalar - ne.f_el) * ne.un,
        ..Eval::default()
    };
    if let Some(t) = &p.tangential {
        let cl = match t {
            Tangential::Spring(s) => s.coulomb(&ne.nf),
            other => other.coulomb(&ne.nf),
        };
        let c_t = cl.c_t.unwrap_or(ne.eta) * ne.window;
        if c_t > 0.0 {
            let u = u_of();
            let u_t = u - u.dot(n) * n;
            let mut f_t = c_t * u_t;
            // The same Coulomb cap as in contact: a dashpot alone cannot
            // exceed what friction allows either.
            let cap = cl.mu_s * e.f_n;
            let mag = f_t.length();
            if mag > cap {
                f_t *= cap / mag;
            }
            e.f += f_t;
            e.m_i = g.l_i * n.cross(f_t);
            e.m_j = g.l_j * n.cross(f_t);
            // Booked as dashpot loss even when the cap binds: a pair apart
            // has no spring whose slip could carry it.
            e.p_tangential_damping = f_t.dot(u_t);
        }
    }
    Some(e)
}

/// What a kernel pass sums besides forces: powers and stored energies for
/// the ledger, and the overlap guard statistics.
#[derive(Debug, Default, Clone, Copy)]
pub struct Tally {
    pub powers: crate::engine::resources::PowerSums,
    pub elastic: crate::engine::resources::ElasticSums,
    /// Energy that held contacts stored when they snapped off this pass \[J\].
    pub snap_off: f64,
    pub warn: u64,
    pub severe: u64,
    pub max_frac: f64,
    pub max_ids: (u64, u64),
    /// First pair (in pair order) beyond the stop threshold: (fraction, id, id).
    pub stop: Option<(f64, u64, u64)>,
}

impl Tally {
    #[inline(always)]
    pub fn add_eval(&mut self, e: &Eval) {
        let p = &mut self.powers;
        p.normal_damping += e.p_normal_damping;
        p.spring_work += e.w_spring;
        p.tangential_damping += e.p_tangential_damping;
        p.rolling_spring_work += e.w_rolling;
        p.rolling_damping += e.p_rolling_damping;
        p.twisting_spring_work += e.w_twisting;
        p.twisting_damping += e.p_twisting_damping;
        let el = &mut self.elastic;
        el.normal += e.e_normal;
        el.tangential += e.e_tangential;
        el.rolling += e.e_rolling;
        el.twisting += e.e_twisting;
    }

    /// Record an overlap of `frac` (fraction of the smaller radius).
    #[inline(always)]
    pub fn guard(&mut self, frac: f64, ids: (u64, u64), g: &crate::engine::guards::GuardSpec) {
        self.guard_scaled(frac, 1.0, || ids, g);
    }

    /// As `guard` for an overlap `x` on a length scale `r` (frac = x / r),
    /// dividing only when the overlap matters: most pairs are below every
    /// threshold and below the maximum seen.
    #[inline(always)]
    ///
    /// `ids` is only called past that test: looking the ids up for every pair
    /// costs two loads and two index checks it almost never needs.
    pub fn guard_scaled(
        &mut self,
        x: f64,
        r: f64,
        ids: impl FnOnce() -> (u64, u64),
        g: &crate::engine::guards::GuardSpec,
    ) {
        if x <= g.warn * r && x <= self.max_frac * r {
            return;
        }
        let ids = ids();
        let frac = x / r;
        if frac > g.warn {
            self.warn += 1;
            if frac > g.severe {
                self.severe += 1;
                if frac > g.stop && self.stop.is_none() {
                    self.stop = Some((frac, ids.0, ids.1));
                }
            }
        }
        if frac > self.max_frac {
            self.max_frac = frac;
            self.max_ids = ids;
        }
    }

    /// Combine with a later chunk's tally (order matters only for the float sums).
    pub fn merge(mut self, o: Tally) -> Tally {
        self.powers.add(&o.powers);
        self.elastic.add(&o.elastic);
        self.snap_off += o.snap_off;
        self.warn += o.warn;
        self.severe += o.severe;
        if o.max_frac > self.max_frac {
            self.max_frac = o.max_frac;
            self.max_ids = o.max_ids;
        }
        if self.stop.is_none() {
            self.stop = o.stop;
        }
        self
    }

    /// Fold into the shared resources; an overlap past the stop guard is an error.
    pub fn commit(
        self,
        res: &mut crate::engine::resources::Resources,
        what: &str,
    ) -> Result<(), crate::engine::error::SimError> {
        res.energy.powers.add(&self.powers);
        res.energy.elastic.add(&self.elastic);
        res.energy.ledger.snap_off += self.snap_off;
        let gc = &mut res.diag.guards;
        gc.warn_events += self.warn;
        gc.severe_events += self.severe;
        if self.max_frac > gc.max_fraction {
            gc.max_fraction = self.max_frac;
            gc.max_at_step = res.clock.step + 1;
            gc.max_ids = self.max_ids;
        }
        if let Some((frac, a, b)) = self.stop {
            return Err(crate::engine::error::SimError::Numerical {
                step: res.clock.step + 1,
                time: res.clock.time,
                last_good_step: res.clock.step,
                particles: vec![a, b],
                cause: format!(
                    "{what} overlap reached {:.1} % of the smaller radius (stop guard {:.0} %)",
                    100.0 * frac,
                    100.0 * res.params.guards.stop
                ),
                hint: "Likely causes: a stiffness too low for the approach speed (run `sinter check` for the predicted overlap), or a time step too large for the stiffness.".into(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::*;
    use crate::laws::frame::FrameMethod;
    use crate::laws::materials::PairParams;
    use crate::laws::normal::{Normal, linear};
    use crate::laws::tangential::{Tangential, spring};

    /// The ledger books energies and never moves anything: a contact that
    /// sticks, then slides, evaluated with and without it, gives the same
    /// bits (forces, moments and spring), bonded or not.
    #[test]
    fn the_ledger_changes_no_force_and_no_spring() {
        fn eval<const LEDGER: bool>(
            p: &PairParams,
            c: &Coeffs,
            g: &Geom,
            kin: &Kin,
            hist: &mut ContactHistory,
            bonded: bool,
        ) -> Eval {
            let mut rt = RtHistory::default();
            evaluate::<false, LEDGER>(p, c, g, kin, hist, &mut rt, bonded, false, 1e-6)
        }
        let p = PairParams {
            normal: Normal::Linear(linear::Law { k_n: 5.91e4 }),
            damping: None,
            tangential: Some(Tangential::Spring(spring::Law {
                k_t: 1.69e4,
                c_t: Some(1.3),
                mu_s: 0.3,
                slip_reset: 0.5,
                frame: FrameMethod::Rotate,
            })),
            rolling: None,
            twisting: None,
            bond: Default::default(),
            eta_scales: false,
        };
        let c = Coeffs {
            c_n: 1.16,
            mu: 1.0,
            inv_mu: 2.0,
        };
        for bonded in [false, true] {
            let mut runs = [ContactHistory::default(); 2];
            let (mut slid, mut stuck) = (0, 0);
            for k in 0..400 {
                // The normal turns slowly while the surfaces shear past each other.
                let n = DQuat::from_rotation_z(1e-3 * k as f64) * DVec3::X;
                let g = Geom::spheres(n * (4.8e-3 - 1e-5), 2.4e-3, 2.4e-3).unwrap();
                let t = n.cross(DVec3::Z);
                let kin = Kin {
                    u: 0.1 * t + 1e-3 * n,
                    u_half: 0.1 * t,
                    un_half: 0.0,
                    wi: DVec3::new(0.0, 0.0, 3.0),
                    wj: DVec3::ZERO,
                    wi_h: DVec3::new(0.0, 0.0, 3.0),
                    wj_h: DVec3::ZERO,
                };
                let [a, b] = &mut runs;
                let with = eval::<true>(&p, &c, &g, &kin, a, bonded);
                let without = eval::<false>(&p, &c, &g, &kin, b, bonded);
                assert_eq!(
                    (with.f, with.m_i, with.m_j),
                    (without.f, without.m_i, without.m_j),
                    "step {k}"
                );
                assert_eq!((a.s, a.n_prev), (b.s, b.n_prev), "step {k}");
                assert_eq!(
                    with.trial_t.to_bits(),
                    without.trial_t.to_bits(),
                    "step {k}"
                );
                let cap = 0.3 * with.f_n;
                let ft = (with.f - with.f.dot(g.n) * g.n).length();
                if ft > cap * (1.0 - 1e-9) {
                    slid += 1
                } else {
                    stuck += 1
                }
            }
            // Both regimes were met: below the cap, and at it (bonded
            // pairs, never capped, beyond it).
            assert!(
                stuck > 10 && slid > 10,
                "{bonded}: {stuck} stuck, {slid} slid"
            );
        }
    }

    /// A contact whose normal turns about an axis tilted out of the plane
    /// holding S, with no relative motion: the spring force must stay
    /// tangent and keep its magnitude, for both frame methods.
    #[test]
    fn spring_force_follows_a_turning_normal_in_the_contact_kernel() {
        for frame in [FrameMethod::Rotate, FrameMethod::Project] {
            let p = PairParams {
                normal: Normal::Linear(linear::Law { k_n: 5.91e4 }),
                damping: None,
                tangential: Some(Tangential::Spring(spring::Law {
                    k_t: 1.69e4,
                    c_t: Some(0.0),
                    mu_s: 1e6,
                    slip_reset: 0.0,
                    frame,
                })),
                rolling: None,
                twisting: None,
                bond: Default::default(),
                eta_scales: false,
            };
            let c = Coeffs {
                c_n: 0.0,
                mu: 1.0,
                inv_mu: 2.0,
            };
            let axis = DVec3::new(0.3, 0.2, 1.0).normalize();
            let n0 = axis.any_orthonormal_vector();
            let mut hist = ContactHistory {
                s: (axis + 0.7 * axis.cross(n0)).normalize() * 2e-5,
                n_prev: n0,
                active: true,
                ..Default::default()
            };
            let s_len = hist.s.length();
            let zero = Kin {
                u: DVec3::ZERO,
                u_half: DVec3::ZERO,
                un_half: 0.0,
                wi: DVec3::ZERO,
                wj: DVec3::ZERO,
                wi_h: DVec3::ZERO,
                wj_h: DVec3::ZERO,
            };
            for k in 1..=200 {
                let n = DQuat::from_axis_angle(axis, 0.005 * k as f64) * n0;
                let g = Geom::spheres(n * 4.7e-3, 2.4e-3, 2.4e-3).unwrap();
                let e = evaluate::<false, true>(
                    &p,
                    &c,
                    &g,
                    &zero,
                    &mut hist,
                    &mut RtHistory::default(),
                    false,
                    false,
                    1e-6,
                );
                let f_t = e.f - e.f.dot(g.n) * g.n;
                assert!(e.f.dot(g.n).abs() > 0.0);
                assert!(
                    hist.s.dot(g.n).abs() < 1e-12 * s_len,
                    "{frame:?}: S left the tangent plane at step {k}"
                );
                assert!(
                    (f_t.length() - 1.69e4 * s_len).abs() < 1e-9 * f_t.length(),
                    "{frame:?}: |F_T| changed"
                );
            }
        }
    }

    /// Two spheres spinning together at Ω about their line of centres turn
    /// rigidly: the loaded spring turns with them, by Ω t about n̂, and
    /// keeps its length (objectivity). Carried by the normal alone it would
    /// stay put while the material turns under it.
    #[test]
    fn spring_turns_with_a_pair_spinning_about_its_normal() {
        let p = PairParams {
            normal: Normal::Linear(linear::Law { k_n: 5.91e4 }),
            damping: None,
            tangential: Some(Tangential::Spring(spring::Law {
                k_t: 1.69e4,
                c_t: Some(0.0),
                mu_s: 1e6,
                slip_reset: 0.0,
                frame: FrameMethod::Rotate,
            })),
            rolling: None,
            twisting: None,
            bond: Default::default(),
            eta_scales: false,
        };
        let c = Coeffs {
            c_n: 0.0,
            mu: 1.0,
            inv_mu: 2.0,
        };
        let n = DVec3::new(0.3, 0.2, 1.0).normalize();
        let s0 = n.any_orthonormal_vector() * 2e-5;
        let mut hist = ContactHistory {
            s: s0,
            n_prev: n,
            active: true,
            ..Default::default()
        };
        let omega = 2000.0 * n;
        let h = 1e-6;
        let g = Geom::spheres(n * 4.7e-3, 2.4e-3, 2.4e-3).unwrap();
        // Spin along n̂ adds nothing to the relative velocity at the contact.
        let kin = Kin::spheres_over(
            &g,
            DVec3::ZERO,
            DVec3::ZERO,
            omega,
            omega,
            DVec3::ZERO,
            DVec3::ZERO,
            omega,
            omega,
            h,
        );
        // (to round-off of |ω| l ≈ 5 m/s)
        assert!(kin.u.length() < 1e-13 && kin.u_half.length() < 1e-13);
        let steps = 500;
        for _ in 0..steps {
            evaluate::<false, true>(
                &p,
                &c,
                &g,
                &kin,
                &mut hist,
                &mut RtHistory::default(),
                true,
                false,
                h,
            );
        }
        let want = DQuat::from_axis_angle(n, 2000.0 * h * steps as f64) * s0;
        let err = (hist.s - want).length() / s0.length();
        // Cayley's angle 2 atan(θ/2) differs from θ by θ³/12 a step: 500 ×
        // (2e-3)³/12 = 3.3e-7 rad over the 1 rad turn.
        assert!(
            err < 1e-6,
            "spring off its co-turning position by {err:e} of |S|"
        );
        // |S| shrinks by t⁴ = 1e-12 a step.
        assert!((hist.s.length() - s0.length()).abs() < 1e-9 * s0.length());
    }
}
