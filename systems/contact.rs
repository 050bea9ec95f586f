//! `contact`: SSDEM particle–particle contacts over the neighbour list.
//!
//! Each listed pair is evaluated from the lower-rank (lower-slot) side exactly once. The
//! serial kernel scatters each pair's force to both particles in pair-key
//! order; the parallel kernel (large scenes) writes each pair's force into its
//! own slot and then sums per particle over the CSR incidence, which lists a
//! particle's pairs in the same key order — so both add the same numbers in
//! the same order and the result never depends on the thread count.
//!
//! Bonded pairs get the full contact force with an uncapped tangential
//! spring; when its trial force exceeds μ_s k_n x the pair is flagged for
//! `bond_break` (the check needs the trial force, so it lives here).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::laws::bond_model::BondedTrial;
use glam::DVec3;

use crate::laws::contact::{
    Coeffs, Geom, Kin, Tally, evaluate, evaluate_apart, exact_applies, release_work,
};
use crate::laws::normal::{OnsetSpeed, window_needed};
use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{ContactHistory, Dyn, FrictionOrder, NO_BOND, PairOut, Resources, RtHistory};
use crate::engine::schedule::{Need, Stage, System};

/// `Contact` takes no parameters: the laws come from the material pairs.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Spec;

pub fn build(_: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    let rt = ctx
        .res
        .params
        .materials
        .any(|p| p.has_rolling() || p.has_twisting());
    let hold = ctx.res.params.materials.any(|p| p.normal.holds());
    Ok(Box::new(Contact { rt, hold }))
}

pub struct Contact {
    /// Some pair uses rolling or twisting: only then is that code in the kernel.
    rt: bool,
    /// Some pair's law holds contacts past touching (JKR): only then is the
    /// neck's code in the kernel.
    hold: bool,
}

impl System for Contact {
    fn name(&self) -> &'static str {
        "contact"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn requires(&self) -> &'static [Need] {
        &[Need::Pairs]
    }
    fn neighbour_range(&self) -> Option<f64> {
        Some(0.0)
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        // Each combination is its own monomorphised kernel: a scene without
        // rolling/twisting laws, without the energy ledger or without a law
        // that holds past touching runs none of that code.
        let par = res.params.parallel;
        let tally = match (self.rt, res.params.energy_ledger, self.hold) {
            (false, false, false) => kernel::<false, false, false>(res, par),
            (false, true, false) => kernel::<false, true, false>(res, par),
            (true, false, false) => kernel::<true, false, false>(res, par),
            (true, true, false) => kernel::<true, true, false>(res, par),
            (false, false, true) => kernel::<false, false, true>(res, par),
            (false, true, true) => kernel::<false, true, true>(res, par),
            (true, false, true) => kernel::<true, false, true>(res, par),
            (true, true, true) => kernel::<true, true, true>(res, par),
        };
        tally.commit(res, "contact")
    }
}

/// Read-only inputs of a pair evaluation (everything but the particle dynamics).
struct Ctx<'a> {
    i: &'a [u32],
    j: &'a [u32],
    radii: &'a [[f64; 2]],
    mat: &'a [u32],
    c_n: &'a [f64],
    mu: &'a [f64],
    bond: &'a [u32],
    /// Per particle (indexed by `i`/`j`, not by pair): 0 for fixed and
    /// driven spheres, whose velocity the kick does not change.
    inv_mass: &'a [f64],
    rho0: &'a [f64],
    radius: &'a [f64],
    id: &'a [u64],
    materials: &'a crate::laws::materials::MaterialTable,
    guards: &'a crate::scene::schema::GuardSpec,
    h: f64,
    /// `run.contact_onset: Exact`.
    exact: bool,
}

/// Result of one overlapping pair.
#[derive(Default)]
struct Hit {
    out: PairOut,
    /// Bonded pairs: what the bond slot's shear test reads.
    trial: BondedTrial,
    order: FrictionOrder,
}

impl<'a> Ctx<'a> {
    /// The per-pair inputs of pairs `base..base + n`, every slice exactly n
    /// long, so indexing them with `q < n` needs no checks.
    #[inline(always)]
    fn sub(&self, base: usize, n: usize) -> Ctx<'a> {
        Ctx {
            i: &self.i[base..][..n],
            j: &self.j[base..][..n],
            // Empty while no pair has its own contact radii.
            radii: self.radii.get(base..base + n).unwrap_or(&[]),
            mat: &self.mat[base..][..n],
            c_n: &self.c_n[base..][..n],
            // Empty without rolling/twisting laws (nothing reads it then).
            mu: self.mu.get(base..base + n).unwrap_or(&[]),
            bond: &self.bond[base..][..n],
            ..*self
        }
    }

    /// The radii pair k's contact sees.
    #[inline(always)]
    fn radii_of(&self, k: usize) -> [f64; 2] {
        crate::engine::resources::radii_in(self.radii, k, self.i[k], self.j[k], self.radius)
    }

    /// Pair k's geometry when its surfaces overlap (most evaluated pairs:
    /// the hot path), else its centre offset for [`Ctx::apart_pair`].
    ///
    /// The two outcomes are taken apart at the call site, each with its own
    /// scatter: returned as one `Option<Hit>`, the touching path's result
    /// was merged with the out-of-line paths' and went through the stack
    /// (~30 instructions a touching pair).
    #[inline(always)]
    fn overlap(&self, k: usize, di: &Dyn, dj: &Dyn) -> Result<Geom, (DVec3, [f64; 2])> {
        let [ri, rj] = self.radii_of(k);
        let d = dj.pos - di.pos;
        Geom::spheres(d, ri, rj).ok_or((d, [ri, rj]))
    }

    /// Pair k (radii `[ri, rj]`) apart at centre offset `d`: a contact that parted ends (or a
    /// held one keeps acting), and `contact_onset: Exact` may give a window
    /// force. None when the pair exerts nothing this step.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn apart_pair<const RT: bool, const LEDGER: bool, const HOLD: bool>(
        &self,
        k: usize,
        (d, [ri, rj]): (DVec3, [f64; 2]),
        di: &Dyn,
        dj: &Dyn,
        hist: &mut ContactHistory,
        rt: &mut RtHistory,
        tally: &mut Tally,
    ) -> Option<Hit> {
        
        let parted = hist.active;
        if HOLD && parted {
            // Only a contact that was made can be held past touching, so
            // the apart pairs that were never in contact (most listed
            // pairs) pay nothing for it.
            if let Some(hit) = self.held::<RT, LEDGER>(k, d, di, dj, hist, rt, tally) {
                return Some(hit);
            }
        }
        if parted {
            if LEDGER {
                tally.powers.spring_work +=
                    release_work(hist, di.vel, di.omega, ri, dj.vel, dj.omega, rj, self.h);
            }
            *hist = ContactHistory::default();
        }
        if self.exact
            && self.bond[k] == NO_BOND
            && (parted || self.may_touch(d, ri + rj, dj.vel_pred - di.vel_pred))
        {
            return self.apart::<LEDGER>(k, di, dj, tally);
        }
        None
    }

    /// Pair k in contact at geometry `g`: the contact laws, the ledger
    /// tally, the overlap guard and what the bond slot reads. `exact`:
    /// `contact_onset: Exact` applies (it never does to bonded pairs).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn touching<const RT: bool, const LEDGER: bool, const HOLD: bool>(
        &self,
        k: usize,
        g: &Geom,
        di: &Dyn,
        dj: &Dyn,
        hist: &mut ContactHistory,
        rt: &mut RtHistory,
        tally: &mut Tally,
        exact: bool,
    ) -> Hit {
        let g = *g;
        let kin = Kin::spheres_over(
            &g,
            di.vel_pred,
            dj.vel_pred,
            di.omega_pred,
            dj.omega_pred,
            di.vel,
            dj.vel,
            di.omega,
            dj.omega,
            self.h,
        );
        let p = self.materials.by_index(self.mat[k] as usize);
        let b = self.bond[k];
        let bonded = b != NO_BOND;
        // Mid-contact pairs (most of them) take the plain evaluation, which
        // a window wholly in contact equals, and skip gathering 1/m.
        let exact = exact
            && !bonded
            && (!HOLD || exact_applies(p, hist))
            && window_needed(&g, kin.u.dot(g.n), self.h);
        let e = evaluate::<RT, LEDGER>(
            p,
            &Coeffs {
                c_n: self.c_n[k],
                // Only a new contact's collision time reads μ, and only when
                // rolling/twisting laws exist; only an Exact window reads 1/μ.
                mu: if RT { self.mu[k] } else { 0.0 },
                inv_mu: if exact { self.inv_mu(k) } else { 0.0 },
            },
            &g,
            &kin,
            hist,
            rt,
            bonded,
            exact,
            self.h,
        );
        if LEDGER {
            tally.add_eval(&e);
        }
        let (i, j) = (self.i[k] as usize, self.j[k] as usize);
        let rmin = self.radius[i].min(self.radius[j]);
        let over = if bonded {
            (self.rho0[b as usize] - g.dist).max(0.0)
        } else {
            g.x
        };
        tally.guard_scaled(
            over,
            rmin,
            || (self.id[i].min(self.id[j]), self.id[i].max(self.id[j])),
            self.guards,
        );
        let trial = if bonded {
            BondedTrial {
                spring: e.trial_spring,
                dashpot: e.trial_dashpot,
                both: e.trial_t,
                contact: e.f_n,
                kx: e.kx,
            }
        } else {
            BondedTrial::default()
        };
        Hit {
            out: PairOut {
                f: e.f,
                m_i: e.m_i,
                m_j: e.m_j,
            },
            trial,
            order: FrictionOrder {
                n: g.n,
                roll_cap: e.roll_cap,
                twist_cap: e.twist_cap,
            },
        }
    }
}

impl Ctx<'_> {
    /// A contact made earlier whose surfaces are now apart (centre offset
    /// `d`): a law that holds past touching (JKR's neck) keeps acting while
    /// the overlap stays above −reach(R*); beyond, the neck fails and the
    /// energy it stored at −reach (elastic plus surface) is booked as
    /// dissipated. None when the contact ends (the caller clears its
    /// history). Out of line: it runs once per parting contact, or each step
    /// of a held one.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn held<const RT: bool, const LEDGER: bool>(
        &self,
        k: usize,
        d: DVec3,
        di: &Dyn,
        dj: &Dyn,
        hist: &mut ContactHistory,
        rt: &mut RtHistory,
        tally: &mut Tally,
    ) -> Option<Hit> {
        let normal = &self.materials.by_index(self.mat[k] as usize).normal;
        if !normal.holds() {
            return None;
        }
        let [ri, rj] = self.radii_of(k);
        let g = Geom::spheres_any(d, ri, rj)?;
        let r = g.r_star();
        let reach = normal.reach(r);
        if g.x > -reach {
            // The neck's force is continuous, and `Exact`'s window is for
            // surfaces that meet or part inside a kick: not this contact's.
            return Some(self.touching::<RT, LEDGER, true>(k, &g, di, dj, hist, rt, tally, false));
        }
        if LEDGER {
            tally.snap_off += normal.energy(-reach, r);
        }
        None
    }

    /// 1/m_i + 1/m_j of pair k over the masses the kick moves.
    #[inline(always)]
    fn inv_mu(&self, k: usize) -> f64 {
        self.inv_mass[self.i[k] as usize] + self.inv_mass[self.j[k] as usize]
    }

    /// Whether a pair apart at centre offset `d`, radius sum `sum`, relative
    /// velocity `dv` can touch within the next half step: a necessary
    /// condition without square root or division, since most listed pairs
    /// are apart and this runs for each of them every step. Touching needs
    /// |ρ| − sum < (h/2)|a|/|ρ| < (h/2)|a|/sum =: t with a = dv·ρ < 0, so
    /// |ρ|² < sum² + h|a| + t². (A pair parting is caught by its history.)
    #[inline(always)]
    fn may_touch(&self, d: DVec3, sum: f64, dv: DVec3) -> bool {
        let a = dv.dot(d);
        if a >= 0.0 {
            return false;
        }
        let s2 = sum * sum;
        let ha = -self.h * a;
        (d.length_squared() - s2 - ha) * 4.0 * s2 < ha * ha
    }

    /// `contact_onset: Exact` for pair k whose surfaces are apart: the part
    /// of the kick in which they overlap, if any (the normal force and the
    /// tangential dashpot; no spring history is kept).
    #[inline(never)]
    fn apart<const LEDGER: bool>(&self, k: usize, di: &Dyn, dj: &Dyn, tally: &mut Tally) -> Option<Hit> {
        let [ri, rj] = self.radii_of(k);
        let g = Geom::spheres_any(dj.pos - di.pos, ri, rj)?;
        // Spin terms of the contact-point velocity are tangent to n̂.
        let speed = OnsetSpeed {
            un: (dj.vel_pred - di.vel_pred).dot(g.n),
            un_half: (dj.vel - di.vel).dot(g.n),
            inv_mu: self.inv_mu(k),
        };
        let p = self.materials.by_index(self.mat[k] as usize);
        let e = evaluate_apart(p, self.c_n[k], &g, &speed, self.h, || {
            dj.vel_pred - di.vel_pred
                + g.l_j * g.n.cross(dj.omega_pred)
                + g.l_i * g.n.cross(di.omega_pred)
        })?;
        if LEDGER {
            tally.add_eval(&e);
        }
        Some(Hit {
            out: PairOut {
                f: e.f,
                m_i: e.m_i,
                m_j: e.m_j,
            },
            trial: BondedTrial::default(),
            order: FrictionOrder {
                n: g.n,
                ..FrictionOrder::default()
            },
        })
    }
}

macro_rules! split_ctx {
    ($res:ident) => {{
        let pl = &mut $res.contacts.pairs;
        (
            Ctx {
                i: &pl.i,
                j: &pl.j,
                radii: &pl.radii,
                mat: &pl.mat,
                c_n: &pl.c_n,
                mu: &pl.mu,
                bond: &pl.bond,
                inv_mass: &$res.state.inv_mass,
                rho0: &$res.bonds.table.rho0,
                // As long as `dy`, so the checks of `dy[i]` cover `radius[i]` too.
                radius: &$res.state.radius[..$res.state.dy.len()],
                id: &$res.state.id,
                materials: &$res.params.materials,
                guards: &$res.params.guards,
                h: $res.clock.h,
                exact: $res.params.exact_onset,
            },
            &mut pl.hist,
            &mut pl.rt,
            &mut pl.out,
            &mut pl.bonded_trial,
            &mut pl.friction,
            &mut $res.state.dy,
            $res.contacts.friction_orders,
        )
    }};
}

fn kernel<const RT: bool, const LEDGER: bool, const HOLD: bool>(res: &mut Resources, parallel: bool) -> Tally {
    if parallel {
        parallel_kernel::<RT, LEDGER, HOLD>(res)
    } else {
        serial::<RT, LEDGER, HOLD>(res)
    }
}

fn serial<const RT: bool, const LEDGER: bool, const HOLD: bool>(res: &mut Resources) -> Tally {
    let (ctx, hist, rt, _out, trials, friction, dy, want_orders) = split_ctx!(res);
    let n = hist.len();
    let ctx = ctx.sub(0, n);
    // Slices, not the vectors: the scatter's stores would otherwise make the
    // compiler reload each vector's pointer and length for every pair.
    let (dy, hist, rt): (&mut [Dyn], &mut [ContactHistory], &mut [RtHistory]) = (dy, hist, rt);
    let (trials, friction): (&mut [BondedTrial], &mut [FrictionOrder]) = (trials, friction);
    // Stands in for the rolling/twisting column a scene without those laws
    // does not have (the kernel then never touches it).
    let mut no_rt = RtHistory::default();
    // Tallied per CHUNK of pairs and folded in chunk order, as the parallel
    // kernel does, so the two paths give the same sums to the bit and which
    // one runs can depend on the thread count.
    let mut total = Tally::default();
    for c in 0..n.div_ceil(CHUNK) {
        let mut tally = Tally::default();
        for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
            let (i, j) = (ctx.i[k] as usize, ctx.j[k] as usize);
            let r = if RT { &mut rt[k] } else { &mut no_rt };
            // Scatter in pair order: each particle receives its pairs in ascending key order.
            // Shared borrows end with each call, so the scatter needs no copies.
            macro_rules! put {
                ($hit:expr) => {{
                    let hit: Hit = $hit;
                    if ctx.bond[k] != NO_BOND {
                        trials[k] = hit.trial;
                    }
                    if want_orders {
                        friction[k] = hit.order;
                    }
                    let o = hit.out;
                    dy[i].force += o.f;
                    dy[i].torque += o.m_i;
                    dy[j].force -= o.f;
                    dy[j].torque += o.m_j;
                }};
            }
            match ctx.overlap(k, &dy[i], &dy[j]) {
                Ok(g) => put!(ctx.touching::<RT, LEDGER, HOLD>(
                    k, &g, &dy[i], &dy[j], &mut hist[k], r, &mut tally, ctx.exact
                )),
                Err(d) => match ctx.apart_pair::<RT, LEDGER, HOLD>(k, d, &dy[i], &dy[j], &mut hist[k], r, &mut tally) {
                    Some(hit) => put!(hit),
                    None => {
                        if ctx.bond[k] != NO_BOND {
                            trials[k] = BondedTrial::default();
                        }
                        if want_orders {
                            friction[k] = FrictionOrder::default();
                        }
                    }
                },
            }
        }
        total = total.merge(tally);
    }
    total
}

fn parallel_kernel<const RT: bool, const LEDGER: bool, const HOLD: bool>(res: &mut Resources) -> Tally {
    let tallies: Vec<Tally> = {
        let (ctx, hist, rt, out, trials, friction, dy, want_orders) = split_ctx!(res);
        let dy: &[Dyn] = dy;
        let mut rt_chunks = if RT {
            rt.chunks_mut(CHUNK).map(Some).collect::<Vec<_>>()
        } else {
            Vec::new()
        };
        rt_chunks.resize_with(hist.len().div_ceil(CHUNK), || None);
        // Only scenes with bonds keep trial records (one per pair).
        let mut tr_chunks = trials.chunks_mut(CHUNK).map(Some).collect::<Vec<_>>();
        tr_chunks.resize_with(hist.len().div_ceil(CHUNK), || None);
        let mut fr_chunks = if want_orders {
            friction.chunks_mut(CHUNK).map(Some).collect::<Vec<_>>()
        } else {
            Vec::new()
        };
        fr_chunks.resize_with(hist.len().div_ceil(CHUNK), || None);
        hist.par_chunks_mut(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .zip(tr_chunks.into_par_iter())
            .zip(fr_chunks.into_par_iter())
            .zip(rt_chunks.into_par_iter())
            .enumerate()
            .map(|(c, ((((h, o), mut tr), mut fr), mut rt))| {
                let mut t = Tally::default();
                let mut no_rt = RtHistory::default();
                let n = h.len();
                let ctx = ctx.sub(c * CHUNK, n);
                let o = &mut o[..n];
                for q in 0..n {
                    let (i, j) = (ctx.i[q] as usize, ctx.j[q] as usize);
                    let r = match rt.as_deref_mut() {
                        Some(r) => &mut r[q],
                        None => &mut no_rt,
                    };
                    let hit = match ctx.overlap(q, &dy[i], &dy[j]) {
                        Ok(g) => ctx.touching::<RT, LEDGER, HOLD>(q, &g, &dy[i], &dy[j], &mut h[q], r, &mut t, ctx.exact),
                        Err(d) => ctx
                            .apart_pair::<RT, LEDGER, HOLD>(q, d, &dy[i], &dy[j], &mut h[q], r, &mut t)
                            .unwrap_or_default(),
                    };
                    o[q] = hit.out;
                    if ctx.bond[q] != NO_BOND
                        && let Some(tr) = tr.as_deref_mut()
                    {
                        tr[q] = hit.trial;
                    }
                    if let Some(f) = fr.as_deref_mut() {
                        f[q] = hit.order;
                    }
                }
                t
            })
            .collect()
    };
    crate::engine::par::gather(&mut res.state.dy, &res.contacts.pairs.incidence, &res.contacts.pairs.out);
    tallies.into_iter().fold(Tally::default(), Tally::merge)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::{drift::Drift, neighbour_search::NeighbourSearch};
    use crate::engine::testkit;

    #[test]
    fn two_overlapping_beads_repel_with_k_n_x_and_nothing_else() {
        let x = 1e-5;
        let d = 2.4e-3 - 0.5 * x;
        let mut world = testkit::world(&[
            testkit::bead(0, DVec3::new(-d, 0.0, 0.0), DVec3::ZERO),
            testkit::bead(1, DVec3::new(d, 0.0, 0.0), DVec3::ZERO),
        ]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.clock.h = 0.0; // evaluate forces at the current state
        Drift.run(&mut world, &mut res).unwrap();
        NeighbourSearch::new(true, false).run(&mut world, &mut res).unwrap();
        Contact { rt: false, hold: false }.run(&mut world, &mut res).unwrap();
        let f0 = res.state.dy[0].force;
        let f1 = res.state.dy[1].force;
        let k_x = 5.91e4 * x;
        assert!((f0.x + k_x).abs() < 1e-12 * k_x, "{f0:?}");
        assert_eq!(f0.y, 0.0);
        assert_eq!(f0 + f1, DVec3::ZERO, "Newton's third law, exactly");
        assert_eq!(res.state.dy[0].torque, DVec3::ZERO);
        let e = 0.5 * 5.91e4 * x * x;
        assert!((res.energy.elastic.normal - e).abs() < 1e-9 * e, "{} vs {e}", res.energy.elastic.normal);
    }

    #[test]
    fn bonded_pair_with_large_trial_force_is_flagged_for_shear_failure() {
        let mut world = testkit::world(&[
            testkit::bead(0, DVec3::new(-2.3e-3, 0.0, 0.0), DVec3::new(0.0, -5.0, 0.0)),
            testkit::bead(1, DVec3::new(2.3e-3, 0.0, 0.0), DVec3::new(0.0, 5.0, 0.0)),
        ]);
        let mut res = testkit::resources(testkit::glass(Some(0.1)), 1e-6);
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        NeighbourSearch::new(true, false).run(&mut world, &mut res).unwrap();
        // Mark the pair bonded: C_t u_t = 1.3 × 10 N ≫ μ_s k_n x = 0.1 × 5.91e4 × 2e-4 N.
        res.bonds.table.rho0 = vec![4.6e-3];
        res.contacts.pairs.bond[0] = 0;
        res.contacts.pairs.bonded_trial = vec![Default::default(); res.contacts.pairs.len()];
        Contact { rt: false, hold: false }.run(&mut world, &mut res).unwrap();
        // The bond slot's default reading: |k_t S + C_t u_t| against μ_s k_n x.
        let t = res.contacts.pairs.bonded_trial[0];
        assert!(t.both > 10.0 && t.dashpot > 10.0, "{t:?}");
        assert!((t.kx - 5.91e4 * 2e-4).abs() < 1e-9);
        let mu_s = res.params.materials.by_index(0).mu_s();
        assert!(res.params.materials.by_index(0).bond.shear_breaks(&t, mu_s, 0.0, 1e-5).is_some());
        // Bonded: the tangential force is not capped at μ_s |F_N|.
        let ft = res.state.dy[0].force.y.abs();
        assert!(ft > 10.0, "{ft}");
    }
}
