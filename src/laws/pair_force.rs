//! The pair-force-law plumbing, written once: a pair list (the bond table or
//! the neighbour list), per-pair state carried across list changes by pair
//! key, and deterministic accumulation (serial scatter in key order, or a
//! chunked parallel evaluation gathered per particle over the CSR incidence —
//! the same additions in the same order either way).
//!
//! A law implements [`PairLaw`]: what one pair feels given its geometry and
//! velocities. Wrapping it in a [`PairForceSystem`] makes it a scheduled
//! system. The cohesive bond law (`systems/cohesion.rs`) and the van der Waals
//! law (`systems/van_der_waals.rs`) are the two implementations.

use glam::DVec3;
use rayon::prelude::*;

use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{BondTable, Dyn, Incidence, PairOut, Resources};
use crate::engine::schedule::{Need, Stage, System};
use crate::laws::materials::PairParams;

/// Where a law's pairs come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PairSource {
    /// The bond table: one entry per bond (intact or not), in key order.
    Bonds,
    /// The neighbour list, which then also lists pairs whose surfaces are up
    /// to `range` apart \[m\].
    Neighbours { range: f64 },
}

/// Which ledger lines a law's energy and dissipation go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LedgerKind {
    Bond,
    Other,
}

/// What a law sees of one pair.
pub struct PairCtx<'a> {
    /// Index in the source list (bond index for `Bonds`).
    pub index: usize,
    pub di: &'a Dyn,
    pub dj: &'a Dyn,
    pub ri: f64,
    pub rj: f64,
    pub mi: f64,
    pub mj: f64,
    /// Contact parameters of the pair's materials.
    pub params: &'a PairParams,
    /// C_n of this pair (from its reduced mass).
    pub c_n: f64,
    pub bonds: &'a BondTable,
    pub h: f64,
}

/// What a law returns for one pair.
#[derive(Debug, Default, Clone, Copy)]
pub struct PairResult {
    /// Force on i \[N\] (j gets −f) and torques on i and j \[N m\].
    pub f: DVec3,
    pub m_i: DVec3,
    pub m_j: DVec3,
    /// Stored energy \[J\].
    pub energy: f64,
    /// Dissipated power \[W\] (≥ 0).
    pub dissipation: f64,
    /// Law-defined flag (bond laws: the tensile limit was exceeded).
    pub flag: bool,
    /// Law-defined value kept with the flag (bond laws: the strain).
    pub value: f64,
    /// A second law-defined value (bond laws: the bond force along n̂ \[N\]).
    pub aux: f64,
}

/// A pair force law.
pub trait PairLaw: Send + Sync + 'static {
    /// Per-pair state, carried by pair key when the list changes and
    /// through checkpoints (so it must serialise: a restart must find every
    /// pair's state as the step left it, or it would not be bit-identical).
    type State: Copy + Default + Send + Sync + serde::Serialize + serde::de::DeserializeOwned;
    /// Schedule name (== file stem in `systems/`).
    const NAME: &'static str;
    const LEDGER: LedgerKind;
    fn source(&self) -> PairSource;
    fn compute(&self, c: &PairCtx, s: &mut Self::State) -> PairResult;
}

/// A [`PairLaw`] as a scheduled system.
pub struct PairForceSystem<L: PairLaw> {
    pub law: L,
    states: Vec<L::State>,
    keys: Vec<u64>,
    /// Generation of the list `keys` was taken from (None: never aligned).
    generation: Option<u64>,
    outs: Vec<PairOut>,
    flags: Vec<(bool, f64, f64)>,
}

impl<L: PairLaw> PairForceSystem<L> {
    pub fn new(law: L) -> Self {
        PairForceSystem {
            law,
            states: Vec::new(),
            keys: Vec::new(),
            generation: None,
            outs: Vec::new(),
            flags: Vec::new(),
        }
    }

    /// Realign per-pair state with the current list (linear merge on keys).
    fn align(&mut self, keys: &[u64], generation: u64) {
        if self.generation == Some(generation) {
            return;
        }
        self.generation = Some(generation);
        let mut states = Vec::with_capacity(keys.len());
        let mut o = 0;
        for &k in keys {
            while o < self.keys.len() && self.keys[o] < k {
                o += 1;
            }
            states.push(if o < self.keys.len() && self.keys[o] == k {
                self.states[o]
            } else {
                L::State::default()
            });
        }
        self.states = states;
        self.keys = keys.to_vec();
        self.outs.resize(keys.len(), PairOut::default());
        self.flags.resize(keys.len(), (false, 0.0, 0.0));
    }
}

impl<L: PairLaw> System for PairForceSystem<L> {
    fn name(&self) -> &'static str {
        L::NAME
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn requires(&self) -> &'static [Need] {
        match self.law.source() {
            PairSource::Neighbours { .. } => &[Need::Pairs],
            PairSource::Bonds => &[Need::Bonds],
        }
    }
    fn neighbour_range(&self) -> Option<f64> {
        match self.law.source() {
            PairSource::Neighbours { range } => Some(range),
            PairSource::Bonds => None,
        }
    }
    /// Per-pair state by pair key. A law whose state is `()` still writes
    /// its key list: small, and it keeps one code path.
    fn save(&self) -> Option<Vec<u8>> {
        postcard::to_allocvec(&(&self.keys, &self.states)).ok()
    }
    fn load(&mut self, state: &[u8]) -> Result<(), crate::engine::schedule::StateError> {
        let (keys, states): (Vec<u64>, Vec<L::State>) = postcard::from_bytes(state).map_err(
            crate::engine::schedule::StateError::decode(format!("`{}` pair state: ", L::NAME)),
        )?;
        if keys.len() != states.len() {
            return Err(crate::engine::schedule::StateError::Inconsistent(format!(
                "`{}` pair state: {} keys but {} states",
                L::NAME,
                keys.len(),
                states.len()
            )));
        }
        self.keys = keys;
        self.states = states;
        // Realigned against the restored list on the first run, by key.
        self.generation = None;
        Ok(())
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let source = self.law.source();
        match source {
            PairSource::Bonds => self.align_from(res, true),
            PairSource::Neighbours { .. } => self.align_from(res, false),
        }
        let n = self.keys.len();
        if n == 0 {
            return Ok(());
        }
        let (is, js, inc): (&[u32], &[u32], &Incidence) = match source {
            PairSource::Bonds => (
                &res.bonds.table.i,
                &res.bonds.table.j,
                &res.bonds.table.incidence,
            ),
            PairSource::Neighbours { .. } => (
                &res.contacts.pairs.i,
                &res.contacts.pairs.j,
                &res.contacts.pairs.incidence,
            ),
        };
        let st = &mut res.state;
        let env = Env {
            is,
            js,
            mass: &st.mass,
            radius: &st.radius,
            mat_of: &st.material,
            materials: &res.params.materials,
            bonds: &res.bonds.table,
            law: &self.law,
            source,
            h: res.clock.h,
        };
        let mut energy = 0.0;
        let mut dissipation = 0.0;
        if res.params.parallel {
            let dy: &[Dyn] = &st.dy;
            let sums: Vec<(f64, f64)> = self
                .states
                .par_chunks_mut(CHUNK)
                .zip(self.outs.par_chunks_mut(CHUNK))
                .zip(self.flags.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((s, o), fl))| {
                    let (mut e, mut d) = (0.0, 0.0);
                    for q in 0..s.len() {
                        let k = c * CHUNK + q;
                        let r = env.eval(k, &dy[is[k] as usize], &dy[js[k] as usize], &mut s[q]);
                        o[q] = PairOut {
                            f: r.f,
                            m_i: r.m_i,
                            m_j: r.m_j,
                        };
                        fl[q] = (r.flag, r.value, r.aux);
                        e += r.energy;
                        d += r.dissipation;
                    }
                    (e, d)
                })
                .collect();
            for (e, d) in sums {
                energy += e;
                dissipation += d;
            }
            crate::engine::par::gather(&mut st.dy, inc, &self.outs);
        } else {
            // Summed per CHUNK and folded in chunk order, as in parallel.
            // Local slices, each exactly n long where indexed by pair: the
            // scatter's stores would otherwise make the compiler reload the
            // vectors' pointers and recheck their bounds for every pair.
            let dy: &mut [Dyn] = &mut st.dy;
            let (states, flags) = (&mut self.states[..n], &mut self.flags[..n]);
            let (is, js) = (&is[..n], &js[..n]);
            for c in 0..n.div_ceil(CHUNK) {
                let (mut e, mut d) = (0.0, 0.0);
                for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let (i, j) = (is[k] as usize, js[k] as usize);
                    let r = env.eval(k, &dy[i], &dy[j], &mut states[k]);
                    flags[k] = (r.flag, r.value, r.aux);
                    e += r.energy;
                    d += r.dissipation;
                    // Scatter in key order: each particle receives its pairs in ascending key order.
                    dy[i].force += r.f;
                    dy[i].torque += r.m_i;
                    dy[j].force -= r.f;
                    dy[j].torque += r.m_j;
                }
                energy += e;
                dissipation += d;
            }
        }
        match L::LEDGER {
            LedgerKind::Bond => {
                res.energy.elastic.bond += energy;
                res.energy.powers.bond_damping += dissipation;
            }
            LedgerKind::Other => {
                res.energy.elastic.other += energy;
                res.energy.powers.other_total += dissipation;
            }
        }
        if source == PairSource::Bonds {
            let bt = &mut res.bonds.table;
            // Aligned with the table by key, so the zip below drops nothing.
            debug_assert_eq!(self.flags.len(), bt.tensile_break.len());
            for (((&(flag, value, aux), t), s), f) in self
                .flags
                .iter()
                .zip(&mut bt.tensile_break)
                .zip(&mut bt.strain)
                .zip(&mut bt.force)
            {
                *t = flag;
                *s = value;
                *f = aux;
            }
        }
        Ok(())
    }
}

/// What evaluating one pair reads besides the two particles' dynamics.
struct Env<'a, L: PairLaw> {
    is: &'a [u32],
    js: &'a [u32],
    mass: &'a [f64],
    radius: &'a [f64],
    mat_of: &'a [u16],
    materials: &'a crate::laws::materials::MaterialTable,
    bonds: &'a BondTable,
    law: &'a L,
    source: PairSource,
    h: f64,
}

impl<L: PairLaw> Env<'_, L> {
    // Inlined into both loops: as a call (what the closure this replaces
    // compiled to), its 72-byte result goes through memory for every pair,
    // at about the cost of the bond law itself.
    #[inline(always)]
    fn eval(&self, k: usize, di: &Dyn, dj: &Dyn, s: &mut L::State) -> PairResult {
        let (i, j) = (self.is[k] as usize, self.js[k] as usize);
        let (mi, mj) = (self.mass[i], self.mass[j]);
        let params = self.materials.params(self.mat_of[i], self.mat_of[j]);
        let c_n = match self.source {
            PairSource::Bonds => self.bonds.c_n[k],
            PairSource::Neighbours { .. } => params.c_n(mi * mj / (mi + mj)),
        };
        self.law.compute(
            &PairCtx {
                index: k,
                di,
                dj,
                ri: self.radius[i],
                rj: self.radius[j],
                mi,
                mj,
                params,
                c_n,
                bonds: self.bonds,
                h: self.h,
            },
            s,
        )
    }
}

impl<L: PairLaw> PairForceSystem<L> {
    fn align_from(&mut self, res: &Resources, bonds: bool) {
        if bonds {
            self.align(&res.bonds.table.key, res.bonds.table.generation);
        } else {
            self.align(&res.contacts.pairs.key, res.contacts.pairs.generation);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stateful plug-in: counts the steps each pair has been in range.
    struct Counting;
    impl PairLaw for Counting {
        type State = (u32, f64);
        const NAME: &'static str = "counting";
        const LEDGER: LedgerKind = LedgerKind::Other;
        fn source(&self) -> PairSource {
            PairSource::Neighbours { range: 0.0 }
        }
        fn compute(&self, _: &PairCtx, s: &mut Self::State) -> PairResult {
            s.0 += 1;
            PairResult::default()
        }
    }

    /// A checkpoint carries every pair's state by key, and a restored
    /// system realigns it with the restored list as the running one would:
    /// without this a stateful plug-in would restart from default state.
    #[test]
    fn pair_state_survives_save_and_load_by_key() {
        let mut a = PairForceSystem::new(Counting);
        a.align(&[3, 7, 11], 1);
        a.states = vec![(1, 0.5), (2, -1.0), (3, 1e-300)];
        let saved = a.save().expect("saved");
        let mut b = PairForceSystem::new(Counting);
        b.load(&saved).expect("loaded");
        // The list after restart: pair 3 gone, pair 9 new.
        b.align(&[7, 9, 11], 4);
        a.align(&[7, 9, 11], 4);
        assert_eq!(b.states, a.states);
        assert_eq!(b.states, vec![(2, -1.0), (0, 0.0), (3, 1e-300)]);
        assert!(b.load(&saved[..saved.len() / 2]).is_err());
    }
}
