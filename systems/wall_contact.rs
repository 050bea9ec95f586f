//! `wall_contact`: the same SSDEM laws between particles and walls.
//!
//! A wall has infinite mass (μ = m_p), its velocity at the contact point
//! (translation plus spin × lever) and its spin enter the relative
//! kinematics, and the geometry is docs/physics.md §1's: l_p = s_p − x,
//! l_n = 0, along the normal of the wall's closest feature (a plane's
//! normal; a primitive's face, edge or rim: `crate::engine::walls`). Each
//! wall's received force and torque about its anchor (the opposite of what
//! it exerts) are summed in (particle rank, wall) order — the Brazilian test
//! reads the force from `walls.csv`.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::laws::contact::{
    Coeffs, Geom, Kin, Tally, evaluate, evaluate_apart, exact_applies, release_work,
};
use crate::laws::normal::OnsetSpeed;
use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{ContactHistory, Dyn, FrictionOrder, PairOut, Resources, RtHistory};
use crate::engine::schedule::{Need, Stage, System};
use crate::engine::walls::WallShape;

/// `WallContact` takes no parameters: the laws come from the material pairs.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Spec;

pub fn build(_: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    let rt = ctx
        .res
        .params
        .materials
        .any(|p| p.has_rolling() || p.has_twisting());
    let hold = ctx.res.params.materials.any(|p| p.normal.holds());
    Ok(Box::new(WallContact { rt, hold }))
}

pub struct WallContact {
    rt: bool,
    /// Some pair's law holds contacts past touching (JKR).
    hold: bool,
}

impl System for WallContact {
    fn name(&self) -> &'static str {
        "wall_contact"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn requires(&self) -> &'static [Need] {
        &[Need::WallPairs]
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let tally = match (self.rt, res.params.energy_ledger, self.hold) {
            (true, true, false) => run::<true, true, false>(res),
            (true, false, false) => run::<true, false, false>(res),
            (false, true, false) => run::<false, true, false>(res),
            (false, false, false) => run::<false, false, false>(res),
            (true, true, true) => run::<true, true, true>(res),
            (true, false, true) => run::<true, false, true>(res),
            (false, true, true) => run::<false, true, true>(res),
            (false, false, true) => run::<false, false, true>(res),
        };
        tally.commit(res, "wall")
    }
}

fn run<const RT: bool, const LEDGER: bool, const HOLD: bool>(res: &mut Resources) -> Tally {
    let h = res.clock.h;
    let mut hist = std::mem::take(&mut res.contacts.wall_pairs.hist);
    let mut rt = std::mem::take(&mut res.contacts.wall_pairs.rt);
    let mut out = std::mem::take(&mut res.contacts.wall_pairs.out);
    let mut friction = std::mem::take(&mut res.contacts.wall_pairs.friction);
    let mut at = std::mem::take(&mut res.contacts.wall_pairs.at);
    let wl = &res.contacts.wall_pairs;
    let st = &res.state;
    let ws = &res.walls;
    let materials = &res.params.materials;
    let guards = &res.params.guards;
    let want_orders = res.contacts.friction_orders;
    let exact = res.params.exact_onset;
    let eval = |k: usize,
                hist: &mut ContactHistory,
                rt: &mut RtHistory,
                t: &mut Tally|
     -> Option<(PairOut, FrictionOrder, DVec3)> {
        let s = wl.slot[k] as usize;
        let w = wl.wall[k] as usize;
        let d = &st.dy[s];
        let r = st.radius[s];
        // A plane keeps its original arithmetic; a primitive contacts at its
        // closest feature, moving with the wall's rigid motion there.
        let (dist, nrm, vw, ww, q) = if matches!(ws.shape[w], WallShape::Plane) {
            let nrm = ws.normal[w];
            let dist = (d.pos - ws.point[w]).dot(nrm);
            let q = d.pos - dist * nrm;
            let vw = if ws.spins(w) {
                ws.velocity_at(w, q)
            } else {
                ws.velocity[w]
            };
            (dist, nrm, vw, ws.spin[w], q)
        } else {
            let hit = ws.nearest(w, d.pos);
            if hit.one_sided && hit.dist <= -r {
                // Straddles no more: past the face from behind.
                if hist.active {
                    if LEDGER {
                        let vw = ws.velocity_at(w, hit.q);
                        t.powers.spring_work +=
                            release_work(hist, d.vel, d.omega, r, vw, DVec3::ZERO, 0.0, h);
                    }
                    *hist = ContactHistory::default();
                }
                return None;
            }
            (hit.dist, hit.n, ws.velocity_at(w, hit.q), ws.spin[w], hit.q)
        };
        let (g, exact) = match Geom::wall(dist, r, nrm) {
            Some(g) => (g, exact),
            None => {
                // A held contact (JKR's neck) keeps acting past touching
                // while the gap stays below its reach; when the neck fails,
                // what it stored is booked as dissipated. Only a contact
                // that was made is looked at.
                let mut held = None;
                if hist.active {
                    if HOLD {
                        let normal = &materials.by_index(wl.mat[k] as usize).normal;
                        if normal.holds() {
                            let g = Geom::wall_any(dist, r, nrm);
                            let reach = normal.reach(r);
                            if g.x > -reach {
                                held = Some(g);
                            } else if LEDGER {
                                t.snap_off += normal.energy(-reach, r);
                            }
                        }
                    }
                    if held.is_none() {
                        if LEDGER {
                            t.powers.spring_work +=
                                release_work(hist, d.vel, d.omega, r, vw, DVec3::ZERO, 0.0, h);
                        }
                        *hist = ContactHistory::default();
                    }
                }
                match held {
                    // The neck's force is continuous: no `Exact` window.
                    Some(g) => (g, false),
                    None if !exact => return None,
                    None => {
                        // Apart now, but possibly touching (or just parted) within the kick.
                        let g = Geom::wall_any(dist, r, nrm);
                        let speed = OnsetSpeed {
                            un: (vw - d.vel_pred).dot(g.n),
                            un_half: (vw - d.vel).dot(g.n),
                            inv_mu: st.inv_mass[s],
                        };
                        let e = evaluate_apart(materials.by_index(wl.mat[k] as usize), wl.c_n[k], &g, &speed, h, || {
                            vw - d.vel_pred + g.l_i * g.n.cross(d.omega_pred)
                        })?;
                        if LEDGER {
                            t.add_eval(&e);
                            t.powers.walls += e.f.dot(vw);
                        }
                        return Some((
                            PairOut {
                                f: e.f,
                                m_i: e.m_i,
                                m_j: e.m_j,
                            },
                            FrictionOrder {
                                n: g.n,
                                ..FrictionOrder::default()
                            },
                            q,
                        ));
                    }
                }
            }
        };
        let kin = Kin::spheres(
            &g,
            d.vel_pred,
            vw,
            d.omega_pred,
            ww,
            d.vel,
            vw,
            d.omega,
            ww,
        );
        let p = materials.by_index(wl.mat[k] as usize);
        let exact = exact && (!HOLD || exact_applies(p, hist));
        let e = evaluate::<RT, LEDGER>(
            p,
            &Coeffs {
                c_n: wl.c_n[k],
                mu: st.mass[s],
                inv_mu: st.inv_mass[s],
            },
            &g,
            &kin,
            hist,
            rt,
            false,
            exact,
            h,
        );
        if LEDGER {
            t.add_eval(&e);
            // The wall's work: its force at the contact point's velocity,
            // and the couples it exerts (−m_j on the particle) at its spin.
            t.powers.walls += e.f.dot(vw) - e.m_j.dot(ww);
        }
        t.guard_scaled(g.x, r, || (st.id[s], u64::MAX - w as u64), guards);
        Some((
            PairOut {
                f: e.f,
                m_i: e.m_i,
                m_j: e.m_j,
            },
            FrictionOrder {
                n: g.n,
                roll_cap: e.roll_cap,
                twist_cap: e.twist_cap,
            },
            q,
        ))
    };
    let n = hist.len();
    // Contact points, for the torque on each wall.
    at.resize(n, DVec3::ZERO);
    let tally = if res.params.parallel && n > CHUNK {
        let mut fr: Vec<Option<&mut [FrictionOrder]>> = if want_orders {
            friction.chunks_mut(CHUNK).map(Some).collect()
        } else {
            Vec::new()
        };
        fr.resize_with(n.div_ceil(CHUNK), || None);
        let parts: Vec<Tally> = hist
            .par_chunks_mut(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .zip(at.par_chunks_mut(CHUNK))
            .zip(fr.into_par_iter())
            .zip(rt.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((((h, o), a), mut f), r))| {
                let mut t = Tally::default();
                for q in 0..h.len() {
                    let (po, order, p) =
                        eval(c * CHUNK + q, &mut h[q], &mut r[q], &mut t).unwrap_or_default();
                    o[q] = po;
                    a[q] = p;
                    if let Some(f) = f.as_deref_mut() {
                        f[q] = order;
                    }
                }
                t
            })
            .collect();
        parts.into_iter().fold(Tally::default(), Tally::merge)
    } else {
        // Chunked like the parallel path, so both give the same sums.
        let mut total = Tally::default();
        for c in 0..n.div_ceil(CHUNK) {
            let mut t = Tally::default();
            for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let (po, order, p) = eval(k, &mut hist[k], &mut rt[k], &mut t).unwrap_or_default();
                out[k] = po;
                at[k] = p;
                if want_orders {
                    friction[k] = order;
                }
            }
            total = total.merge(t);
        }
        total
    };
    // Apply in (particle, wall) order on one thread: wall pairs are few, and
    // the wall sums then have one fixed order whatever the kernel path.
    let slots = std::mem::take(&mut res.contacts.wall_pairs.slot);
    {
        // Slices, not the vectors: the stores would otherwise make the
        // compiler reload each vector's pointer and length for every pair.
        let dy: &mut [Dyn] = &mut res.state.dy;
        let (wf, wt, wp): (&mut [DVec3], &mut [DVec3], &[DVec3]) =
            (&mut res.walls.force, &mut res.walls.torque, &res.walls.point);
        let wall: &[u16] = &res.contacts.wall_pairs.wall;
        for k in 0..n {
            let o = out[k];
            let s = slots[k] as usize;
            dy[s].force += o.f;
            dy[s].torque += o.m_i;
            let w = wall[k] as usize;
            wf[w] -= o.f;
            wt[w] += (at[k] - wp[w]).cross(-o.f) + o.m_j;
        }
    }
    let wl = &mut res.contacts.wall_pairs;
    wl.slot = slots;
    wl.hist = hist;
    wl.rt = rt;
    wl.out = out;
    wl.friction = friction;
    wl.at = at;
    tally
}
