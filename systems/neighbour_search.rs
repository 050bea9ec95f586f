//! `neighbour_search`: Verlet pair lists on a cell grid.
//!
//! Pairs whose centres are closer than s_i + s_j + skin (+ the extra range
//! that non-contact laws ask for) are listed; the lists are rebuilt only when
//! some particle has moved more than half the skin since the last rebuild
//! (two particles closing on each other then still cannot meet unlisted), when
//! a wall's surface may have moved half the skin (a plane along its normal,
//! a primitive by its shift plus its turn times its reach), or when the
//! particle set changed. On a rebuild the contact history of surviving pairs is carried
//! over by a linear merge on pair keys, so a rebuild never changes results.
//!
//! The grid is dense over the particles' bounding box with cells at least one
//! cutoff wide; if that box would need more than 8 cells per particle (a
//! fragment flown far away) the cells grow, which keeps memory bounded at the
//! price of more candidates.

use glam::DVec3;
use rayon::prelude::*;

use crate::engine::components::Motion;
use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{
    ContactHistory, FrictionOrder, Incidence, NO_BOND, PairList, PairOut, Resources, WallPairList,
    pair_key,
};
use crate::engine::schedule::{Stage, System};
use crate::engine::walls::WallShape;

pub struct NeighbourSearch {
    /// Wall points at the last rebuild (the particles' are
    /// `Contacts::ref_pos`, which `drift` measures against).
    ref_wall: Vec<DVec3>,
    /// Wall angles at the last rebuild.
    ref_angle: Vec<f64>,
    /// Whether wall candidates are needed (wall contact scheduled).
    walls: bool,
    /// Whether particle pairs are needed.
    pairs: bool,
    // Reused scratch (no allocation per step; rebuilds reuse capacity).
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
}

impl NeighbourSearch {
    pub fn new(pairs: bool, walls: bool) -> NeighbourSearch {
        NeighbourSearch {
            ref_wall: Vec::new(),
            ref_angle: Vec::new(),
            walls,
            pairs,
            cell_of: Vec::new(),
            cell_start: Vec::new(),
            order: Vec::new(),
        }
    }
}

impl System for NeighbourSearch {
    fn name(&self) -> &'static str {
        "neighbour_search"
    }
    fn stage(&self) -> Stage {
        Stage::Neighbours
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if res.flags.rebuild_neighbours || self.needs_rebuild(res) {
            // A grid over non-finite positions is meaningless: report the
            // particle instead (the step is then abandoned, state kept).
            if let Some(k) = res
                .state
                .dy
                .iter()
                .position(|d| !d.pos.is_finite() || d.pos.abs().max_element() > 1e150)
            {
                return Err(SimError::Numerical {
                    step: res.clock.step + 1,
                    time: res.clock.time,
                    last_good_step: res.clock.step,
                    particles: vec![res.state.id[k]],
                    cause: format!("particle {} has a non-finite or absurd position {:?}", res.state.id[k], res.state.dy[k].pos),
                    hint: "Likely causes: a time step far above the collision time, or forces that overflowed; run `sinter check` on the scene.".into(),
                });
            }
            self.rebuild(res);
            res.flags.rebuild_neighbours = false;
            res.diag.neighbour_rebuilds += 1;
        }
        Ok(())
    }
}

impl NeighbourSearch {
    fn needs_rebuild(&self, res: &Resources) -> bool {
        let st = &res.state;
        if res.contacts.ref_pos.len() != st.len()
            || self.ref_wall.len() != res.walls.len()
            || self.ref_angle.len() != res.walls.len()
        {
            return true;
        }
        let limit = 0.25 * res.params.skin * res.params.skin;
        // `drift` measured the displacements (NaN-preserving, order-free).
        // A NaN displacement also forces a rebuild; the kick's guard then reports it.
        let moved = res.contacts.moved_sq;
        if moved > limit || moved.is_nan() {
            return true;
        }
        let half_skin = 0.5 * res.params.skin;
        let ws = &res.walls;
        (0..ws.len()).any(|k| {
            let shift = ws.point[k] - self.ref_wall[k];
            // How far the surface can have moved: a plane along its normal,
            // a primitive anywhere, plus what turning by Δθ sweeps at its
            // farthest point (nothing for a drum about its own axis).
            let moved = if matches!(ws.shape[k], WallShape::Plane) {
                shift.dot(ws.normal[k]).abs()
            } else {
                shift.length()
            };
            let dtheta = (ws.angle[k] - self.ref_angle[k]).abs();
            let turned = if ws.symmetric[k] || dtheta == 0.0 {
                0.0
            } else {
                dtheta * ws.bound[k]
            };
            // NaN (a broken wall state) rebuilds too; the guards report it.
            let sweep = moved + turned;
            sweep > half_skin || sweep.is_nan()
        })
    }

    fn rebuild(&mut self, res: &mut Resources) {
        let st = &res.state;
        let n = st.len();
        // Held contacts (JKR's neck) act up to their reach past touching: the
        // lists look that much further, so a held pair is never unlisted.
        let held = held_reach(res);
        let skin = res.params.skin + held;
        if self.pairs {
            let (i, j) = self.build_pairs(res, held);
            let old = std::mem::take(&mut res.contacts.pairs);
            res.contacts.pairs = merge_pairs(i, j, old, res);
        }
        if self.walls {
            let new = build_wall_pairs(res, skin);
            let old = std::mem::take(&mut res.contacts.wall_pairs);
            res.contacts.wall_pairs = merge_wall_pairs(new, old, res);
        }
        let mut ref_pos = std::mem::take(&mut res.contacts.ref_pos);
        ref_pos.clear();
        ref_pos.extend(res.state.dy.iter().map(|d| d.pos));
        res.contacts.ref_pos = ref_pos;
        self.ref_wall.clear();
        self.ref_wall.extend_from_slice(&res.walls.point);
        self.ref_angle.clear();
        self.ref_angle.extend_from_slice(&res.walls.angle);
        debug_assert_eq!(res.contacts.ref_pos.len(), n);
    }

    /// Candidate (i, j) slot pairs with i < j, sorted by (i, j) — which is
    /// pair-key order because slots follow rank order — as the two
    /// slot columns of the new list, without spare capacity.
    fn build_pairs(&mut self, res: &Resources, held: f64) -> (Vec<u32>, Vec<u32>) {
        let st = &res.state;
        let n = st.len();
        if n < 2 {
            return (Vec::new(), Vec::new());
        }
        let r_max = st.radius.iter().copied().fold(0.0, f64::max);
        let reach = res.params.skin + res.params.extra_range.max(held);
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for d in &st.dy {
            lo = lo.min(d.pos);
            hi = hi.max(d.pos);
        }
        let extent = (hi - lo).max(DVec3::splat(1e-300));
        let mut cell = (2.0 * r_max + reach).max(1e-300);
        let max_cells = (8 * n).max(64) as f64;
        let mut dims = (extent / cell).floor() + DVec3::ONE;
        while dims.x * dims.y * dims.z > max_cells {
            cell *= 1.5;
            dims = (extent / cell).floor() + DVec3::ONE;
        }
        let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
        let ncell = nx * ny * nz;
        let inv = 1.0 / cell;
        let coord = |p: DVec3| -> (usize, usize, usize) {
            let c = ((p - lo) * inv).floor();
            (
                (c.x as usize).min(nx - 1),
                (c.y as usize).min(ny - 1),
                (c.z as usize).min(nz - 1),
            )
        };
        // Counting sort of slots by cell; ascending slots within a cell.
        self.cell_of.clear();
        self.cell_of.extend(st.dy.iter().map(|d| {
            let (x, y, z) = coord(d.pos);
            ((z * ny + y) * nx + x) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.order.clear();
        self.order.resize(n, 0);
        {
            let mut fill = self.cell_start.clone();
            for (s, &c) in self.cell_of.iter().enumerate() {
                self.order[fill[c as usize] as usize] = s as u32;
                fill[c as usize] += 1;
            }
        }
        let cell_of = &self.cell_of;
        let cell_start = &self.cell_start;
        let order = &self.order;
        let radius = &st.radius;
        let dy = &st.dy;
        let candidates = |i: usize, out: &mut Vec<(u32, u32)>| {
            let c = cell_of[i] as usize;
            let (cx, cy, cz) = (c % nx, (c / nx) % ny, c / (nx * ny));
            let xi = dy[i].pos;
            let ri = radius[i];
            let start = out.len();
            for z in cz.saturating_sub(1)..(cz + 2).min(nz) {
                for y in cy.saturating_sub(1)..(cy + 2).min(ny) {
                    let row = (z * ny + y) * nx;
                    let a = cell_start[row + cx.saturating_sub(1)] as usize;
                    let b = cell_start[row + (cx + 2).min(nx)] as usize;
                    for &j in &order[a..b] {
                        let j = j as usize;
                        if j <= i {
                            continue;
                        }
                        // Two particles that can never move relative to each other need no pair.
                        if static_pair(&st.motion(i), &st.motion(j)) {
                            continue;
                        }
                        let cut = ri + radius[j] + reach;
                        if (dy[j].pos - xi).length_squared() < cut * cut {
                            out.push((i as u32, j as u32));
                        }
                    }
                }
            }
            out[start..].sort_unstable();
        };
        // The columns are filled straight from the candidates: a list of
        // (i, j) tuples beside them would be 8 more bytes a pair at the
        // rebuild's peak, when the old pair list is still alive.
        let (mut ci, mut cj) = (Vec::new(), Vec::new());
        if res.params.parallel {
            let parts: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
                .into_par_iter()
                .map(|c| {
                    let mut v = Vec::new();
                    for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                        candidates(i, &mut v);
                    }
                    v
                })
                .collect();
            let total = parts.iter().map(Vec::len).sum();
            ci.reserve_exact(total);
            cj.reserve_exact(total);
            for part in parts {
                ci.extend(part.iter().map(|p| p.0));
                cj.extend(part.iter().map(|p| p.1));
            }
        } else {
            let mut v = Vec::new();
            for i in 0..n {
                candidates(i, &mut v);
                ci.extend(v.iter().map(|p| p.0));
                cj.extend(v.iter().map(|p| p.1));
                v.clear();
            }
            ci.shrink_to_fit();
            cj.shrink_to_fit();
        }
        (ci, cj)
    }
}

/// The longest reach past touching of any held contact \[m\] (0 unless a
/// pair's law holds, JKR): bounded by its value at the largest contact
/// radius, since it grows with R*.
fn held_reach(res: &Resources) -> f64 {
    if !res.params.materials.any(|p| p.normal.holds()) {
        return 0.0;
    }
    let st = &res.state;
    let r_max = st
        .radius
        .iter()
        .copied()
        .chain(res.contacts.contact_radii.values().flatten().copied())
        .fold(0.0, f64::max);
    if r_max > 0.0 {
        res.params.materials.max_reach(r_max)
    } else {
        0.0
    }
}

/// True if neither particle of the pair is ever moved by forces and their
/// relative position is constant (both fixed, or prescribed with equal velocity).
fn static_pair(a: &Motion, b: &Motion) -> bool {
    let va = match a {
        Motion::Fixed { .. } => DVec3::ZERO,
        Motion::Prescribed { velocity, .. } => *velocity,
        Motion::Free => return false,
    };
    let vb = match b {
        Motion::Fixed { .. } => DVec3::ZERO,
        Motion::Prescribed { velocity, .. } => *velocity,
        Motion::Free => return false,
    };
    va == vb && a.rotates_freely() == b.rotates_freely() && !a.rotates_freely()
}

/// Build the new pair list from its slot columns and carry state over
/// from `old` by key. The old list's columns are freed as soon as nothing
/// needs them and its contact history is rearranged in place, so a rebuild
/// holds little more than one list at a time (two lists side by side were
/// the peak of a long run's memory).
fn merge_pairs(i: Vec<u32>, j: Vec<u32>, mut old: PairList, res: &Resources) -> PairList {
    let st = &res.state;
    let m = &res.params.materials;
    let p = i.len();
    let key: Vec<u64> = i
        .iter()
        .zip(&j)
        .map(|(&a, &b)| pair_key(st.rank[a as usize], st.rank[b as usize]))
        .collect();
    // Where each new pair's history is in the old list (both are sorted by key).
    let mut src = Vec::with_capacity(p);
    let mut o = 0usize;
    for &k in &key {
        while o < old.key.len() && old.key[o] < k {
            o += 1;
        }
        src.push(if o < old.key.len() && old.key[o] == k {
            o as u32
        } else {
            u32::MAX
        });
    }
    let mut hist = std::mem::take(&mut old.hist);
    // The rolling/twisting column only for scenes that have those laws; a
    // restored or first list may not have it yet, so it is sized to the
    // old list before the gather reads it by old index.
    let keeps_rt = m.any(|p| p.has_rolling() || p.has_twisting());
    let mut rt = if keeps_rt {
        let mut rt = std::mem::take(&mut old.rt);
        rt.resize(hist.len(), Default::default());
        rt
    } else {
        Vec::new()
    };
    let generation = old.generation + 1;
    drop(old);
    let mut mat = Vec::with_capacity(p);
    let mut mu_col = Vec::with_capacity(if keeps_rt { p } else { 0 });
    let mut c_n_col = Vec::with_capacity(p);
    // The radii column only once some pair has contact radii of its own.
    let keeps_radii = !res.contacts.contact_radii.is_empty();
    let mut radii = Vec::with_capacity(if keeps_radii { p } else { 0 });
    let mut bond = Vec::with_capacity(p);
    let mut b = 0usize;
    let bonds = &res.bonds.table;
    let mut radii_iter = res.contacts.contact_radii.iter().peekable();
    // Consecutive pairs mostly share materials and masses (a packing of one
    // bead size), and the coefficients of the previous pair are then reused:
    // computing them (divisions and square roots) was most of a rebuild.
    // They are the same functions of the same inputs, so no number changes.
    let mut memo: Option<((usize, u64, u64), [f64; 2])> = None;
    for ((&iu, &ju), &key) in i.iter().zip(&j).zip(&key) {
        let (iu, ju) = (iu as usize, ju as usize);
        let mi = st.mass[iu];
        let mj = st.mass[ju];
        let pm = m.pair_index(st.material[iu], st.material[ju]);
        let memo_key = (pm, mi.to_bits(), mj.to_bits());
        let [mu, c_n] = match memo {
            Some((k, v)) if k == memo_key => v,
            _ => {
                let mu = mi * mj / (mi + mj);
                let pp = m.by_index(pm);
                let v = [mu, pp.c_n(mu)];
                memo = Some((memo_key, v));
                v
            }
        };
        mat.push(pm as u32);
        if keeps_rt {
            mu_col.push(mu);
        }
        c_n_col.push(c_n);
        while b < bonds.key.len() && bonds.key[b] < key {
            b += 1;
        }
        bond.push(
            if b < bonds.key.len() && bonds.key[b] == key && bonds.intact[b] {
                b as u32
            } else {
                NO_BOND
            },
        );
        if keeps_radii {
            while radii_iter.peek().is_some_and(|(k, _)| **k < key) {
                radii_iter.next();
            }
            radii.push(match radii_iter.peek() {
                Some((k, r)) if **k == key => **r,
                _ => [st.radius[iu], st.radius[ju]],
            });
        }
    }
    gather_in_place(&mut hist, &src);
    if keeps_rt {
        gather_in_place(&mut rt, &src);
    }
    drop(src);
    let incidence = if res.params.parallel {
        Incidence::build(st.len(), &i, &j)
    } else {
        Incidence::default()
    };
    PairList {
        key,
        i,
        j,
        mat,
        mu: mu_col,
        c_n: c_n_col,
        radii,
        bond,
        hist,
        rt,
        // Per-pair force slots only for the parallel kernel (the serial one
        // scatters directly), like the incidence: 72 bytes a pair.
        out: if res.params.parallel {
            vec![PairOut::default(); p]
        } else {
            Vec::new()
        },
        bonded_trial: if res.bonds.table.is_empty() {
            Vec::new()
        } else {
            vec![Default::default(); p]
        },
        friction: if res.contacts.friction_orders {
            vec![FrictionOrder::default(); p]
        } else {
            Vec::new()
        },
        incidence,
        generation,
    }
}

/// `v[k] = old v[src[k]]` for every k of `src` (`u32::MAX`: a default
/// record), in place; `v` ends with `src.len()` entries and no spare
/// capacity. The matched entries of `src` increase strictly (both lists
/// are sorted by key), so an entry moving down (src[k] ≥ k) is copied in
/// ascending k and one moving up in descending k, and neither pass
/// overwrites a source another entry still needs.
fn gather_in_place<T: Copy + Default>(v: &mut Vec<T>, src: &[u32]) {
    let p = src.len();
    if v.len() < p {
        v.reserve_exact(p - v.len());
        v.resize(p, T::default());
    }
    for (k, &s) in src.iter().enumerate() {
        if s != u32::MAX && s as usize >= k {
            v[k] = v[s as usize];
        }
    }
    for (k, &s) in src.iter().enumerate().rev() {
        if s != u32::MAX && (s as usize) < k {
            v[k] = v[s as usize];
        }
    }
    for (k, &s) in src.iter().enumerate() {
        if s == u32::MAX {
            v[k] = T::default();
        }
    }
    v.truncate(p);
    v.shrink_to_fit();
}

fn build_wall_pairs(res: &Resources, skin: f64) -> Vec<(u32, u16)> {
    let st = &res.state;
    let ws = &res.walls;
    let mut v = Vec::new();
    for s in 0..st.len() {
        let x = st.dy[s].pos;
        let r = st.radius[s];
        let held = match st.motion(s) {
            Motion::Free | Motion::Fixed { spin_free: true } => None,
            Motion::Fixed { spin_free: false } => Some(DVec3::ZERO),
            Motion::Prescribed { velocity, .. } => Some(velocity),
        };
        for w in 0..ws.len() {
            // A driven particle moving with the wall never changes its contact.
            if held == Some(ws.velocity[w]) && !ws.spins(w) {
                continue;
            }
            let near = if matches!(ws.shape[w], WallShape::Plane) {
                let d = (x - ws.point[w]).dot(ws.normal[w]);
                d - r < skin && d > -r
            } else {
                ws.nearest(w, x).within(r + skin)
            };
            if near {
                v.push((s as u32, w as u16));
            }
        }
    }
    v
}

fn merge_wall_pairs(new: Vec<(u32, u16)>, old: WallPairList, res: &Resources) -> WallPairList {
    let st = &res.state;
    let m = &res.params.materials;
    let p = new.len();
    let mut out = WallPairList {
        slot: Vec::with_capacity(p),
        id: Vec::with_capacity(p),
        wall: Vec::with_capacity(p),
        mat: Vec::with_capacity(p),
        c_n: Vec::with_capacity(p),
        hist: Vec::with_capacity(p),
        rt: Vec::with_capacity(p),
        out: vec![PairOut::default(); p],
        friction: if res.contacts.friction_orders {
            vec![FrictionOrder::default(); p]
        } else {
            Vec::new()
        },
        at: vec![DVec3::ZERO; p],
    };
    // Old entries are matched by (particle rank, wall), never by slot: slots
    // change when the particle set changes. Both lists are in slot order,
    // which is rank order (a restored list too: the checkpoint keeps the
    // order it was captured in), so the merge walks them side by side.
    let rank_of = |id: u64| match &st.order {
        Some(o) => crate::engine::order::rank_of(o, id),
        None => id,
    };
    let old_keys: Vec<(u64, u16)> = old
        .id
        .iter()
        .map(|&id| rank_of(id))
        .zip(old.wall.iter().copied())
        .collect();
    let mut o = 0usize;
    for &(s, w) in &new {
        let su = s as usize;
        let key = (st.rank[su], w);
        let mu = st.mass[su];
        let mat = m.pair_index(st.material[su], res.walls.material[w as usize]);
        let pp = m.by_index(mat);
        out.slot.push(s);
        out.id.push(st.id[su]);
        out.wall.push(w);
        out.mat.push(mat as u32);
        out.c_n.push(pp.c_n(mu));
        while o < old_keys.len() && old_keys[o] < key {
            o += 1;
        }
        let carried = o < old_keys.len() && old_keys[o] == key;
        out.hist.push(if carried {
            old.hist[o]
        } else {
            ContactHistory::default()
        });
        // A restored list may come without the column.
        out.rt.push(if carried {
            old.rt.get(o).copied().unwrap_or_default()
        } else {
            Default::default()
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::engine::testkit;
    use crate::systems::drift::Drift;

    fn cloud(n: u64) -> Vec<crate::scene::BuiltParticle> {
        // A deterministic jumble (no RNG needed): a Lissajous-like curve.
        (0..n)
            .map(|i| {
                let t = i as f64;
                let p = DVec3::new((t * 0.37).sin(), (t * 0.53).cos(), (t * 0.11).sin()) * 0.02;
                testkit::bead(i, p, DVec3::ZERO)
            })
            .collect()
    }

    #[test]
    fn lists_exactly_the_pairs_within_the_cutoff_in_key_order() {
        let ps = cloud(400);
        let mut world = testkit::world(&ps);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        NeighbourSearch::new(true, false)
            .run(&mut world, &mut res)
            .unwrap();
        let cut = 2.0 * 2.4e-3 + res.params.skin;
        let mut want = Vec::new();
        for i in 0..ps.len() {
            for j in i + 1..ps.len() {
                if (ps[i].position - ps[j].position).length() < cut {
                    want.push(crate::engine::resources::pair_key(i as u64, j as u64));
                }
            }
        }
        assert!(!want.is_empty());
        assert_eq!(res.contacts.pairs.key, want);
    }

    #[test]
    fn rebuild_carries_contact_history_over_by_key() {
        let ps = cloud(200);
        let mut world = testkit::world(&ps);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        let mut ns = NeighbourSearch::new(true, false);
        ns.run(&mut world, &mut res).unwrap();
        for (k, h) in res.contacts.pairs.hist.iter_mut().enumerate() {
            h.s.x = k as f64;
            h.active = true;
        }
        let before: Vec<(u64, f64)> = res
            .contacts
            .pairs
            .key
            .iter()
            .zip(&res.contacts.pairs.hist)
            .map(|(k, h)| (*k, h.s.x))
            .collect();
        res.flags.rebuild_neighbours = true;
        ns.run(&mut world, &mut res).unwrap();
        let after: Vec<(u64, f64)> = res
            .contacts
            .pairs
            .key
            .iter()
            .zip(&res.contacts.pairs.hist)
            .map(|(k, h)| (*k, h.s.x))
            .collect();
        assert_eq!(before, after);
        assert_eq!(res.diag.neighbour_rebuilds, 2);
    }

    #[test]
    fn history_gathers_in_place_like_a_copy() {
        // Random old and new key sets (shrinking, growing, shifting both
        // ways): the in-place gather must equal a plain copy by key.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for round in 0..200 {
            let universe = 1 + (round % 60);
            let old: Vec<u64> = (0..universe).filter(|_| next() % 3 != 0).collect();
            let new: Vec<u64> = (0..universe).filter(|_| next() % 2 == 0).collect();
            let src: Vec<u32> = new
                .iter()
                .map(|k| old.binary_search(k).map_or(u32::MAX, |o| o as u32))
                .collect();
            let mut v: Vec<u64> = old.iter().map(|k| k + 1000).collect();
            let want: Vec<u64> = new
                .iter()
                .map(|k| if old.contains(k) { k + 1000 } else { 0 })
                .collect();
            gather_in_place(&mut v, &src);
            assert_eq!(v, want, "old {old:?} new {new:?}");
            assert_eq!(v.capacity(), v.len());
        }
    }

    #[test]
    fn a_rebuilt_serial_list_has_no_spare_capacity_nor_parallel_slots() {
        let ps = cloud(3000);
        let mut world = testkit::world(&ps);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.params.parallel = false;
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        let mut ns = NeighbourSearch::new(true, false);
        for round in 0..2 {
            // The second rebuild lists fewer pairs: its history, rearranged
            // in the old one's storage, must not keep the old length.
            if round == 1 {
                res.params.skin *= 0.5;
            }
            res.flags.rebuild_neighbours = true;
            ns.run(&mut world, &mut res).unwrap();
            let pl = &res.contacts.pairs;
            assert!(pl.len() > 500, "{} pairs", pl.len());
            let caps = [
                pl.key.capacity(),
                pl.i.capacity(),
                pl.j.capacity(),
                pl.mat.capacity(),
                pl.c_n.capacity(),
                pl.bond.capacity(),
                pl.hist.capacity(),
            ];
            assert_eq!(caps, [pl.len(); 7]);
            // Without rolling/twisting laws, neither their history nor μ;
            // without contact radii of their own, no radii column.
            assert_eq!((pl.rt.capacity(), pl.mu.capacity()), (0, 0));
            assert_eq!(pl.radii.capacity(), 0);
            assert_eq!(pl.out.capacity(), 0);
            assert_eq!(pl.friction.capacity(), 0);
            assert_eq!(pl.bonded_trial.capacity(), 0);
            assert!(pl.incidence.entries.is_empty() && pl.incidence.start.is_empty());
        }
    }

    #[test]
    fn the_first_contact_radii_of_a_pair_fill_the_column_from_the_spheres() {
        let radius = [1.0e-3, 2.0e-3, 3.0e-3];
        let mut pl = PairList {
            key: vec![1, 2, 5],
            i: vec![0, 0, 1],
            j: vec![1, 2, 2],
            ..PairList::default()
        };
        assert_eq!(pl.radii_of(2, &radius), [2.0e-3, 3.0e-3]);
        pl.set_radii(1, [0.5e-3, 0.7e-3], &radius);
        assert_eq!(pl.radii.len(), 3);
        let seen: Vec<[f64; 2]> = (0..3).map(|k| pl.radii_of(k, &radius)).collect();
        assert_eq!(seen, [[1.0e-3, 2.0e-3], [0.5e-3, 0.7e-3], [2.0e-3, 3.0e-3]]);
        // Later ones only overwrite their own pair.
        pl.set_radii(0, [0.1e-3, 0.2e-3], &radius);
        assert_eq!(pl.radii_of(1, &radius), [0.5e-3, 0.7e-3]);
        assert_eq!(pl.radii_of(0, &radius), [0.1e-3, 0.2e-3]);
    }
}
