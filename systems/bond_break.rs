//! `bond_break`: applies the bond failures the force stage decided — shear
//! (flagged by `contact`, which computes the trial tangential force) and
//! tension (flagged by `cohesion`) — serially in pair-key order, after the
//! step's forces ("a break is booked after that step's force").
//!
//! A broken bond stays as an entity with `intact = false`. If the spheres
//! still overlap, the pair is given contact radii equal to their
//! centre-to-contact-point distances at failure, kept in a persistent
//! per-pair record (`Resources::contact_radii`) that outlives the contact
//! history, so the freed pair does not kick itself apart (paper §3.3). The
//! stored energy that vanishes — bond spring, the pair's SSDEM springs — is
//! booked as released and logged with the event.

use crate::engine::components::Bond;
use crate::engine::error::SimError;
use crate::engine::resources::{BreakEvent, BreakMode, ContactHistory, NO_BOND, Resources};
use crate::engine::schedule::{Stage, System};
use crate::laws::bond_model::AfterBreak;

#[derive(Default)]
pub struct BondBreak {
    /// (bond index, mode, trial tangential force) of this step's breaks; reused.
    pending: Vec<(usize, BreakMode, f64)>,
}

impl System for BondBreak {
    fn name(&self) -> &'static str {
        "bond_break"
    }
    fn stage(&self) -> Stage {
        Stage::Structure
    }
    fn run(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        self.pending.clear();
        // The priming pass only computes a_0: a bond over its limit at t = 0
        // breaks in the first step, after the ledger has booked the energy it
        // holds (breaking here would release energy the ledger never saw).
        if res.clock.priming {
            return Ok(());
        }
        activate_deferred_radii(res);
        let pl = &res.contacts.pairs;
        for k in 0..pl.bonded_trial.len() {
            let b = pl.bond[k];
            if b == NO_BOND || !res.bonds.table.intact[b as usize] {
                continue;
            }
            let p = res.params.materials.by_index(pl.mat[k] as usize);
            let mu_s = p.mu_s();
            let bt = &res.bonds.table;
            if let Some(t) = p.bond.shear_breaks(
                &pl.bonded_trial[k],
                mu_s,
                bt.force[b as usize],
                bt.area[b as usize],
            ) {
                self.pending.push((b as usize, BreakMode::Shear, t));
            }
        }
        for b in 0..res.bonds.table.len() {
            if res.bonds.table.tensile_break[b] && res.bonds.table.intact[b] {
                self.pending.push((b, BreakMode::Tensile, 0.0));
            }
        }
        if self.pending.is_empty() {
            return Ok(());
        }
        // Key order; a bond flagged both ways counts as a shear failure.
        self.pending
            .sort_by_key(|p| (p.0, p.1 == BreakMode::Tensile));
        self.pending.dedup_by_key(|p| p.0);
        let first = res.bonds.breaks.len();
        for &(b, mode, trial) in &self.pending {
            apply_break(world, res, b, mode, trial);
        }
        // Listed by the ids of the pair, as bonds.csv lists bonds: the table
        // (and so the order breaks are applied in) is by rank.
        res.bonds.breaks[first..].sort_by_key(|e| (e.id_a, e.id_b));
        Ok(())
    }
}

/// `after_break: ContactRadiiLater`: a pair broken while overlapping takes
/// its recorded contact radii once its real spheres no longer touch.
fn activate_deferred_radii(res: &mut Resources) {
    if res.contacts.contact_radii_pending.is_empty() {
        return;
    }
    let st = &res.state;
    let ready: Vec<u64> = res
        .contacts
        .contact_radii_pending
        .keys()
        .copied()
        .filter(|&key| match res.contacts.pairs.find(key) {
            Some(k) => {
                let (i, j) = (
                    res.contacts.pairs.i[k] as usize,
                    res.contacts.pairs.j[k] as usize,
                );
                let d = (st.dy[j].pos - st.dy[i].pos).length();
                d >= st.radius[i] + st.radius[j]
            }
            // Not even within the neighbour cutoff: certainly apart.
            None => true,
        })
        .collect();
    for key in ready {
        let radii = res
            .contacts
            .contact_radii_pending
            .remove(&key)
            .expect("listed");
        if let Some(k) = res.contacts.pairs.find(key) {
            res.contacts.pairs.set_radii(k, radii, &res.state.radius);
            res.contacts.pairs.hist[k] = ContactHistory::default();
        }
        res.contacts.contact_radii.insert(key, radii);
    }
}

/// Break bond `b` now, at the geometry of the current evaluation.
pub fn apply_break(
    world: &mut hecs::World,
    res: &mut Resources,
    b: usize,
    mode: BreakMode,
    trial: f64,
) {
    let bt = &res.bonds.table;
    let (i, j) = (bt.i[b] as usize, bt.j[b] as usize);
    let st = &res.state;
    let (di, dj) = (st.dy[i], st.dy[j]);
    let (ri, rj) = (st.radius[i], st.radius[j]);
    let d = dj.pos - di.pos;
    let rho = d.length();
    let n = d / rho;
    let z = bt.z[b];
    let eps = rho / z - 1.0;
    let un = (dj.vel_pred - di.vel_pred).dot(n);
    let ya = bt.youngs[b] * bt.area[b];
    let active = eps > 0.0 || bt.repulsive[b];
    let u_bond = if active {
        0.5 * ya * z * eps * eps
    } else {
        0.0
    };
    let f_bond = if active {
        ya * eps + bt.damping[b] * un
    } else {
        0.0
    };
    let params = *res.params.materials.by_index(bt.mat[b] as usize);
    let x = ri + rj - rho;
    let r_pair = ri * rj / (ri + rj);
    let f_ssdem = params.normal_force_at(bt.c_n[b], x, r_pair, un);
    let key = bt.key[b];
    // Lower id first, as bonds.csv lists a bond, whatever order the slots are in.
    let (id_a, id_b) = (st.id[i].min(st.id[j]), st.id[i].max(st.id[j]));
    let after = params.bond.after_break;
    // Under `ContactRadii` the overlap vanishes with the bond; otherwise its
    // spring stays and pushes the pair apart (its energy stays stored).
    let overlap_vanishes = after == AfterBreak::ContactRadii;
    // Power the vanishing conservative forces deliver to the particles at this
    // evaluation. The leapfrog still applies this step's force for the next
    // half step, so the energy that vanishes is the stored energy half a step
    // on: U − (h/2) P. Booking it so keeps the ledger second-order accurate
    // through breaks.
    let mut p_cons = if active { -ya * eps * un } else { 0.0 };
    // The pair's contact springs vanish with the bond.
    let (mut e_n, mut e_t, mut e_r, mut e_q, mut f_t) = (0.0, 0.0, 0.0, 0.0, trial);
    if let Some(k) = res.contacts.pairs.find(key) {
        let h: ContactHistory = res.contacts.pairs.hist[k];
        // Rolling/twisting laws exist whenever they are read below.
        let rt = res.contacts.pairs.rt.get(k).copied().unwrap_or_default();
        if h.active && x > 0.0 {
            let g = crate::laws::contact::Geom::spheres(d, ri, rj).expect("overlapping");
            let nf = params.normal.force(&g);
            if overlap_vanishes {
                e_n = nf.energy;
                p_cons += nf.f * un;
            }
            let kin = crate::laws::contact::Kin::spheres(
                &g,
                di.vel_pred,
                dj.vel_pred,
                di.omega_pred,
                dj.omega_pred,
                di.vel,
                dj.vel,
                di.omega,
                dj.omega,
            );
            let u_t = kin.u - kin.u.dot(n) * n;
            let w = kin.w();
            let k_t = params.tangential.map_or(0.0, |t| t.stiffness(&nf));
            if params.tangential.is_some() {
                e_t = 0.5 * k_t * h.s.length_squared();
                p_cons -= k_t * h.s.dot(u_t);
                if mode == BreakMode::Tensile {
                    f_t = k_t * h.s.length();
                }
            }
            // What the rolling and twisting laws' own springs hold.
            let ctx = crate::laws::rt::RtCtx {
                g: &g,
                k: &kin,
                nf: &nf,
                eta: 0.0,
                k_t,
                c_t: 0.0,
                mu_s: params.mu_s(),
                f_cap: 0.0,
                persistent: true,
                n_prev: h.n_prev,
                h: res.clock.h,
            };
            if let Some(r) = params.rolling {
                let (e, p) = r.held(&ctx, &rt.roll, w);
                e_r = e;
                p_cons += p;
            }
            if let Some(t) = params.twisting {
                let (e, p) = t.held(&ctx, rt.twist, w);
                e_q = e;
                p_cons += p;
            }
        }
        res.contacts.pairs.bond[k] = NO_BOND;
        res.contacts.pairs.hist[k] = ContactHistory::default();
    }
    if x > 0.0 {
        let l_i = (ri * ri - rj * rj + rho * rho) / (2.0 * rho);
        let radii = [l_i, rho - l_i];
        match after {
            AfterBreak::ContactRadii => {
                if let Some(k) = res.contacts.pairs.find(key) {
                    res.contacts.pairs.set_radii(k, radii, &res.state.radius);
                }
                res.contacts.contact_radii.insert(key, radii);
            }
            AfterBreak::Release => {}
            AfterBreak::ContactRadiiLater => {
                res.contacts.contact_radii_pending.insert(key, radii);
            }
        }
    }
    let released = u_bond + e_n + e_t + e_r + e_q - 0.5 * res.clock.h * p_cons;
    // The current evaluation's stored energies lose what vanished, so the
    // ledger is exact at this very step.
    res.energy.elastic.bond -= u_bond;
    res.energy.elastic.normal -= e_n;
    res.energy.elastic.tangential -= e_t;
    res.energy.elastic.rolling -= e_r;
    res.energy.elastic.twisting -= e_q;
    let l = &mut res.energy.ledger;
    l.released_at_breaks += released;
    l.removed.tangential += e_t;
    l.removed.rolling += e_r;
    l.removed.twisting += e_q;
    res.bonds.table.intact[b] = false;
    if let Ok(mut bond) = world.get::<&mut Bond>(res.bonds.table.entity[b]) {
        bond.intact = false;
    }
    res.bonds.breaks.push(BreakEvent {
        time: res.clock.time,
        step: res.clock.step + 1,
        id_a,
        id_b,
        mode,
        strain: eps,
        normal_force: f_bond + f_ssdem,
        tangential_force: f_t,
        energy: released,
    });
}
