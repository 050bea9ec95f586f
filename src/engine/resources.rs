//! What systems share: the dense per-step particle arrays, the pair lists
//! with their contact history, walls, bonds, the energy ledger, counters.
//!
//! Layout rules (docs/architecture.md "Data layout"): particles sit in slots
//! ordered by their *rank* — their `ParticleId`, or, in a scene sorted in
//! space (`neighbour.order`, [`crate::engine::order`]), their place in a
//! sweep of cells through the initial state. Pair keys are built from
//! ranks, so a pair list sorted by pair key is also sorted by (lower slot,
//! higher slot) and every per-particle sum runs over partners in ascending
//! rank order — the same order whichever thread computed a pair.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::engine::components::TensileLimit;
use crate::engine::guards::GuardSpec;
use crate::laws::materials::MaterialTable;

/// Marker for "this contact pair has no bond".
pub const NO_BOND: u32 = u32::MAX;

/// Pair key of two particle ranks (`ParticleState::rank`: the ids unless
/// the scene is sorted in space) or ids: (lower << 32) | higher. Total and unique.
#[inline]
pub fn pair_key(a: u64, b: u64) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    debug_assert!(hi < (1 << 32), "particle ids and ranks are limited to 2^32");
    (lo << 32) | hi
}

pub use crate::engine::particles::{Dyn, ParticleState};

/// Per-contact history, carried across neighbour rebuilds by pair key:
/// what every contact law reads. The rolling and twisting laws' part is
/// [`RtHistory`], a column of its own that scenes without those laws do not
/// allocate: the history is the largest per-pair record, and at 3.4 listed
/// pairs a particle its 48 bytes of rolling/twisting state were 165 bytes a
/// particle of a frictionless-rolling bed.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct ContactHistory {
    /// Tangential spring S \[m\], kept in the tangent plane.
    pub s: DVec3,
    /// Contact normal at the last evaluation (frame rotation needs it).
    pub n_prev: DVec3,
    /// Whether the pair overlapped at the last evaluation.
    pub active: bool,
    /// |F_T| at the last evaluation \[N\], for the ledger's work of a
    /// sliding step (½ (|F_old| + |F_new|) along the slip). An f32 fits in
    /// the padding after `active`, so the history does not grow; its 1e-7
    /// rounding is far below the ledger's own error.
    pub f_t_prev: f32,
}

/// The rolling and twisting laws' per-contact history. A contact's record
/// is only meaningful while its [`ContactHistory`] is active: a new contact
/// sets all of it.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct RtHistory {
    /// β rolling spring: accumulated relative rolling angle \[rad\] (tangent plane).
    pub roll: DVec3,
    /// β twisting spring: accumulated relative twist \[rad\].
    pub twist: f64,
    /// Time in contact \[s\] (rolling/twisting start after one collision time).
    pub age: f64,
    /// The contact's collision time τ \[s\], from its approach speed at onset.
    pub tau: f64,
}

/// A contact's whole history as a checkpoint stores it (the fields of
/// [`ContactHistory`] and [`RtHistory`], zero for a scene without rolling
/// or twisting laws), the layout checkpoints have always had.
#[derive(Debug, Default, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    pub s: DVec3,
    pub n_prev: DVec3,
    pub roll: DVec3,
    pub twist: f64,
    pub age: f64,
    pub tau: f64,
    pub active: bool,
    #[serde(default)]
    pub f_t_prev: f32,
}

impl ContactRecord {
    pub fn of(h: &ContactHistory, rt: Option<&RtHistory>) -> ContactRecord {
        let rt = rt.copied().unwrap_or_default();
        ContactRecord {
            s: h.s,
            n_prev: h.n_prev,
            roll: rt.roll,
            twist: rt.twist,
            age: rt.age,
            tau: rt.tau,
            active: h.active,
            f_t_prev: h.f_t_prev,
        }
    }
    pub fn split(&self) -> (ContactHistory, RtHistory) {
        (
            ContactHistory {
                s: self.s,
                n_prev: self.n_prev,
                active: self.active,
                f_t_prev: self.f_t_prev,
            },
            RtHistory {
                roll: self.roll,
                twist: self.twist,
                age: self.age,
                tau: self.tau,
            },
        )
    }
}

/// What one pair evaluation leaves for the per-particle gather.
#[derive(Debug, Default, Clone, Copy)]
pub struct PairOut {
    /// Force on the lower-slot particle i \[N\] (j gets −f).
    pub f: DVec3,
    /// Torques on i and j \[N m\].
    pub m_i: DVec3,
    pub m_j: DVec3,
}

/// Constant-torque rolling/twisting work order for the post-kick impulse pass.
#[derive(Debug, Default, Clone, Copy)]
pub struct FrictionOrder {
    /// Contact normal.
    pub n: DVec3,
    /// Rolling torque cap \[N m\] (0: inactive).
    pub roll_cap: f64,
    /// Twisting torque cap \[N m\] (0: inactive).
    pub twist_cap: f64,
}

/// CSR incidence: for each particle, its pairs in ascending partner rank
/// (= pair index) order, each flagged i-side or j-side.
#[derive(Debug, Default, Clone)]
pub struct Incidence {
    pub start: Vec<u32>,
    /// (pair index << 1) | (1 if the particle is the j side).
    pub entries: Vec<u32>,
}

impl Incidence {
    /// Build from (i, j) slot lists of a pair list sorted by key.
    pub fn build(n: usize, i: &[u32], j: &[u32]) -> Incidence {
        let mut count = vec![0u32; n + 1];
        for (&a, &b) in i.iter().zip(j) {
            count[a as usize + 1] += 1;
            count[b as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut entries = vec![0u32; i.len() * 2];
        // Pairs are visited in key order, so each particle's list is filled in
        // ascending pair index: for particle p, pairs (k, p) with k < p come
        // first (lower keys), then (p, j) by ascending j — ascending partner rank.
        for (k, (&a, &b)) in i.iter().zip(j).enumerate() {
            entries[fill[a as usize] as usize] = (k as u32) << 1;
            fill[a as usize] += 1;
            entries[fill[b as usize] as usize] = ((k as u32) << 1) | 1;
            fill[b as usize] += 1;
        }
        Incidence {
            start: count,
            entries,
        }
    }
}

/// Particle–particle pairs within the neighbour cutoff, sorted by key, with
/// per-pair cached parameters, contact history and evaluation output.
#[derive(Debug, Default, Clone)]
pub struct PairList {
    pub key: Vec<u64>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Index into the material pair table.
    pub mat: Vec<u32>,
    /// Reduced mass \[kg\] and the damping law's constant c_n, cached per
    /// pair at neighbour rebuilds (both depend on the pair's masses). Only
    /// a new contact's collision time reads μ, and only when rolling or
    /// twisting laws exist: without them `mu` is empty.
    pub mu: Vec<f64>,
    pub c_n: Vec<f64>,
    /// Radii the contact sees where some pair's are not its spheres' own
    /// (the post-break contact radii); empty while no pair has such radii,
    /// since 16 bytes a pair repeating `ParticleState::radius` were 55 bytes
    /// a particle of a dense bed. Read it with [`PairList::radii_of`].
    pub radii: Vec<[f64; 2]>,
    /// Index into the bond table, or NO_BOND.
    pub bond: Vec<u32>,
    pub hist: Vec<ContactHistory>,
    /// One per pair when some pair has rolling or twisting laws, else empty.
    pub rt: Vec<RtHistory>,
    pub out: Vec<PairOut>,
    /// Bonded pairs: the trial tangential forces and normal forces the bond
    /// slot's shear test reads, written by the contact kernel and judged by
    /// `bond_break` once the bond's own force is known. Empty in scenes
    /// without bonds.
    pub bonded_trial: Vec<crate::laws::bond_model::BondedTrial>,
    pub friction: Vec<FrictionOrder>,
    pub incidence: Incidence,
    /// Bumped at every rebuild, so systems can tell their cached indices are stale.
    pub generation: u64,
}

impl PairList {
    pub fn len(&self) -> usize {
        self.key.len()
    }
    pub fn is_empty(&self) -> bool {
        self.key.is_empty()
    }
    /// Index of a key (binary search).
    pub fn find(&self, key: u64) -> Option<usize> {
        self.key.binary_search(&key).ok()
    }

    /// The radii pair k's contact sees; `radius`: `ParticleState::radius`.
    #[inline(always)]
    pub fn radii_of(&self, k: usize, radius: &[f64]) -> [f64; 2] {
        radii_in(&self.radii, k, self.i[k], self.j[k], radius)
    }

    /// Give pair k its own contact radii (the column is filled from the
    /// spheres' radii the first time).
    pub fn set_radii(&mut self, k: usize, r: [f64; 2], radius: &[f64]) {
        if self.radii.is_empty() {
            self.radii = (0..self.len())
                .map(|q| [radius[self.i[q] as usize], radius[self.j[q] as usize]])
                .collect();
        }
        self.radii[k] = r;
    }
}

/// The radii of pair k (slots i, j) from a radii column that may be empty
/// (see [`PairList::radii`]).
#[inline(always)]
pub fn radii_in(radii: &[[f64; 2]], k: usize, i: u32, j: u32, radius: &[f64]) -> [f64; 2] {
    match radii.get(k) {
        Some(r) => *r,
        None => [radius[i as usize], radius[j as usize]],
    }
}

/// Particle–wall candidates, sorted by (slot, wall).
#[derive(Debug, Default, Clone)]
pub struct WallPairList {
    pub slot: Vec<u32>,
    /// Particle ids (history is matched by (id, wall) across rebuilds).
    pub id: Vec<u64>,
    pub wall: Vec<u16>,
    pub mat: Vec<u32>,
    /// The damping law's constant for the particle's mass (a wall is infinitely heavy).
    pub c_n: Vec<f64>,
    pub hist: Vec<ContactHistory>,
    /// One per wall pair, in every scene: wall pairs are few.
    pub rt: Vec<RtHistory>,
    /// Force and torque on the particle.
    pub out: Vec<PairOut>,
    pub friction: Vec<FrictionOrder>,
    /// Contact points of this step (for the torque on each wall): kept
    /// between steps so the wall kernel allocates nothing per step.
    pub at: Vec<DVec3>,
}

impl WallPairList {
    pub fn len(&self) -> usize {
        self.slot.len()
    }
    pub fn is_empty(&self) -> bool {
        self.slot.is_empty()
    }
}

/// Dense wall arrays (walls are entities; this is their per-step copy).
#[derive(Debug, Default, Clone)]
pub struct WallState {
    pub entity: Vec<hecs::Entity>,
    pub name: Vec<String>,
    pub point: Vec<DVec3>,
    pub normal: Vec<DVec3>,
    pub velocity: Vec<DVec3>,
    pub material: Vec<u16>,
    /// Force the particles exert on each wall in the current evaluation \[N\].
    pub force: Vec<DVec3>,
    /// Their torque about the wall's anchor (`point`) \[N m\].
    pub torque: Vec<DVec3>,
    /// Geometry in each wall's frame (`crate::engine::walls`).
    pub shape: Vec<crate::engine::walls::WallShape>,
    /// A plane's normal at angle 0 (`normal` is the current one).
    pub normal0: Vec<DVec3>,
    /// Prescribed angular velocity about the anchor \[rad/s\].
    pub spin: Vec<DVec3>,
    /// Angle turned so far \[rad\], and the rotation it makes (and its inverse).
    pub angle: Vec<f64>,
    pub rot: Vec<glam::DQuat>,
    pub rot_inv: Vec<glam::DQuat>,
    /// How far from the anchor the surface reaches \[m\] (∞ for a plane).
    pub bound: Vec<f64>,
    /// The rotation leaves the surface in place (a drum about its axis).
    pub symmetric: Vec<bool>,
}

impl WallState {
    pub fn len(&self) -> usize {
        self.point.len()
    }
    pub fn is_empty(&self) -> bool {
        self.point.is_empty()
    }
}

/// Dense bond arrays in key order (bonds are entities; intact flags are
/// written back to them when a bond breaks).
#[derive(Debug, Default, Clone)]
pub struct BondTable {
    pub entity: Vec<hecs::Entity>,
    pub key: Vec<u64>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub z: Vec<f64>,
    pub rho0: Vec<f64>,
    pub youngs: Vec<f64>,
    pub area: Vec<f64>,
    pub damping: Vec<f64>,
    pub limit: Vec<TensileLimit>,
    pub repulsive: Vec<bool>,
    pub intact: Vec<bool>,
    /// Material pair index, k_n and C_n of the pair (the stress rule and the guards need the SSDEM normal force).
    pub mat: Vec<u32>,
    pub c_n: Vec<f64>,
    /// Strain at the last evaluation.
    pub strain: Vec<f64>,
    /// The bond's own force along n̂ at the last evaluation, Y A_eff ε + γ u_n \[N\].
    pub force: Vec<f64>,
    /// Set by `cohesion` when the tensile limit is exceeded.
    pub tensile_break: Vec<bool>,
    pub incidence: Incidence,
    /// Bumped whenever the table is rebuilt.
    pub generation: u64,
}

impl BondTable {
    pub fn len(&self) -> usize {
        self.key.len()
    }
    pub fn is_empty(&self) -> bool {
        self.key.is_empty()
    }
    pub fn find(&self, key: u64) -> Option<usize> {
        self.key.binary_search(&key).ok()
    }
}

/// How a bond broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BreakMode {
    Tensile,
    Shear,
}

/// One bond failure, for `bonds_broken.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BreakEvent {
    pub time: f64,
    pub step: u64,
    pub id_a: u64,
    pub id_b: u64,
    pub mode: BreakMode,
    pub strain: f64,
    /// Net normal force across the bond (positive = tensile) \[N\].
    pub normal_force: f64,
    /// Trial tangential force magnitude \[N\].
    pub tangential_force: f64,
    /// Stored energy that vanished with the bond \[J\].
    pub energy: f64,
}

/// The energy ledger. Stored energies are recomputed when reported; work
/// and dissipation accumulate every step by the trapezoid rule over force
/// evaluations (power P_k at the predicted velocity of evaluation k), which is
/// the work the kick–drift–kick integrator actually does to second order.
#[derive(Debug, Default, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct EnergyLedger {
    pub kinetic_translational: f64,
    pub kinetic_rotational: f64,
    pub elastic_normal: f64,
    pub elastic_tangential: f64,
    pub elastic_rolling: f64,
    pub elastic_twisting: f64,
    pub elastic_bond: f64,
    pub elastic_other: f64,
    /// Gravitational potential energy of the particles' mutual attraction (`SelfGravity`), ≤ 0.
    pub potential_gravity: f64,
    /// Work done on the particles by moving walls, prescribed particles and gravity.
    pub work_walls: f64,
    pub work_prescribed: f64,
    pub work_gravity: f64,
    /// Work of external driving torques (`SpinUp`).
    pub work_external: f64,
    pub dissipated_normal_damping: f64,
    pub dissipated_tangential_damping: f64,
    pub dissipated_sliding: f64,
    pub dissipated_rolling: f64,
    pub dissipated_twisting: f64,
    pub dissipated_bond_damping: f64,
    pub dissipated_other: f64,
    pub released_at_breaks: f64,
    /// What held contacts (JKR necks) stored when they snapped off past
    /// touching: elastic plus surface energy at the neck's failure, δ_c.
    pub dissipated_snap_off: f64,
    /// Total (kinetic + elastic) at t = 0.
    pub initial_total: f64,
    /// (total − initial) − work + dissipated: zero for an exact integrator.
    pub residual: f64,
    /// residual / scale, scale = max(initial total, max kinetic seen, |work|, dissipated).
    pub relative_residual: f64,
    pub scale: f64,
    /// The energy in play: the largest kinetic energy seen plus the work
    /// done on the system (|walls| + |prescribed| + |gravity|). Unlike
    /// `scale` it leaves out static stored energy (a bonded target's
    /// pre-stress), which would otherwise hide the integrator's error.
    pub energy_in_play: f64,
    /// residual / energy_in_play: the integrator's own error, ~ (ω₀h)² for
    /// a collision resolved with ω₀h per step.
    pub residual_in_play: f64,
}

impl EnergyLedger {
    pub fn total(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.elastic_normal
            + self.elastic_tangential
            + self.elastic_rolling
            + self.elastic_twisting
            + self.elastic_bond
            + self.elastic_other
            + self.potential_gravity
    }
    pub fn work(&self) -> f64 {
        self.work_walls + self.work_prescribed + self.work_gravity + self.work_external
    }
    pub fn dissipated(&self) -> f64 {
        self.dissipated_normal_damping
            + self.dissipated_tangential_damping
            + self.dissipated_sliding
            + self.dissipated_rolling
            + self.dissipated_twisting
            + self.dissipated_bond_damping
            + self.dissipated_other
            + self.released_at_breaks
            + self.dissipated_snap_off
    }
    /// Column names and values for `energy.csv` / `summary.json`.
    pub fn columns(&self) -> [(&'static str, f64); 27] {
        [
            ("kinetic_translational", self.kinetic_translational),
            ("kinetic_rotational", self.kinetic_rotational),
            ("elastic_normal", self.elastic_normal),
            ("elastic_tangential", self.elastic_tangential),
            ("elastic_rolling", self.elastic_rolling),
            ("elastic_twisting", self.elastic_twisting),
            ("elastic_bond", self.elastic_bond),
            ("elastic_other", self.elastic_other),
            ("potential_gravity", self.potential_gravity),
            ("work_walls", self.work_walls),
            ("work_prescribed", self.work_prescribed),
            ("work_gravity", self.work_gravity),
            ("work_external", self.work_external),
            ("dissipated_normal_damping", self.dissipated_normal_damping),
            (
                "dissipated_tangential_damping",
                self.dissipated_tangential_damping,
            ),
            ("dissipated_sliding", self.dissipated_sliding),
            ("dissipated_rolling", self.dissipated_rolling),
            ("dissipated_twisting", self.dissipated_twisting),
            ("dissipated_bond_damping", self.dissipated_bond_damping),
            ("dissipated_other", self.dissipated_other),
            ("released_at_breaks", self.released_at_breaks),
            ("dissipated_snap_off", self.dissipated_snap_off),
            ("total", self.total()),
            ("initial_total", self.initial_total),
            ("residual", self.residual),
            ("relative_residual", self.relative_residual),
            ("residual_in_play", self.residual_in_play),
        ]
    }
}

/// Per-evaluation power sums, combined by the trapezoid rule into the ledger.
#[derive(Debug, Default, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct PowerSums {
    pub normal_damping: f64,
    pub tangential_damping: f64,
    /// Work done on the tangential springs this evaluation \[J\]: an energy
    /// increment, summed as it comes (not by the trapezoid rule); slip is
    /// this work minus the change of the springs' stored energy.
    #[serde(default)]
    pub spring_work: f64,
    /// Work done on the β rolling / twisting springs \[J\], summed like `spring_work`.
    #[serde(default)]
    pub rolling_spring_work: f64,
    pub rolling_damping: f64,
    #[serde(default)]
    pub twisting_spring_work: f64,
    pub twisting_damping: f64,
    pub bond_damping: f64,
    pub other_total: f64,
    pub walls: f64,
    pub prescribed: f64,
    pub gravity: f64,
    pub external: f64,
}

impl PowerSums {
    pub fn add(&mut self, o: &PowerSums) {
        self.normal_damping += o.normal_damping;
        self.tangential_damping += o.tangential_damping;
        self.spring_work += o.spring_work;
        self.rolling_spring_work += o.rolling_spring_work;
        self.rolling_damping += o.rolling_damping;
        self.twisting_spring_work += o.twisting_spring_work;
        self.twisting_damping += o.twisting_damping;
        self.bond_damping += o.bond_damping;
        self.other_total += o.other_total;
        self.walls += o.walls;
        self.prescribed += o.prescribed;
        self.gravity += o.gravity;
        self.external += o.external;
    }
}

/// Stored energies of the current evaluation \[J\].
#[derive(Debug, Default, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct ElasticSums {
    pub normal: f64,
    pub tangential: f64,
    pub rolling: f64,
    pub twisting: f64,
    pub bond: f64,
    pub other: f64,
    /// Self-gravity's potential energy.
    pub gravity: f64,
}

impl ElasticSums {
    pub fn add(&mut self, o: &ElasticSums) {
        self.normal += o.normal;
        self.tangential += o.tangential;
        self.rolling += o.rolling;
        self.twisting += o.twisting;
        self.bond += o.bond;
        self.other += o.other;
        self.gravity += o.gravity;
    }
}

/// Running integrals behind the ledger.
#[derive(Debug, Default, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct LedgerIntegrals {
    /// Powers of the previous evaluation (for the trapezoid rule).
    pub last: PowerSums,
    /// ∫ P dt of each power.
    pub int: PowerSums,
    /// Energy taken out by the post-kick constant-torque impulses (exact per step).
    pub rolling_impulse: f64,
    pub twisting_impulse: f64,
    pub released_at_breaks: f64,
    /// Energy held contacts stored when they snapped off (exact per event).
    pub snap_off: f64,
    /// Stored energy of each history-spring kind removed by breaks.
    pub removed: crate::engine::ledger::Removed,
    pub initial_total: f64,
    pub initial_elastic: ElasticSums,
    pub max_kinetic: f64,
    pub initialised: bool,
}

/// Overlap guard counters (docs/physics.md §4).
#[derive(Debug, Default, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct GuardCounters {
    /// Pair-evaluations whose overlap exceeded the warn / severe fraction.
    pub warn_events: u64,
    pub severe_events: u64,
    /// Largest overlap fraction seen (unbonded: x / min radius; bonded: max(0, ρ₀ − ρ) / min radius).
    pub max_fraction: f64,
    pub max_at_step: u64,
    pub max_ids: (u64, u64),
}

/// Per-system wall time.
#[derive(Debug, Default, Clone)]
pub struct Timers {
    pub names: Vec<&'static str>,
    pub nanos: Vec<u128>,
}

/// Engine-wide settings resolved from the scene.
#[derive(Debug, Clone)]
pub struct Params {
    pub dt: f64,
    pub materials: MaterialTable,
    pub guards: GuardSpec,
    /// Verlet skin \[m\].
    pub skin: f64,
    /// Extra neighbour range requested by non-contact pair laws \[m\].
    pub extra_range: f64,
    pub energy_ledger: bool,
    /// `run.contact_onset: Exact`: integrate onset and release within the kick.
    pub exact_onset: bool,
    pub seed: u64,
    /// Use the chunked parallel kernels (decided from the scene size alone).
    pub parallel: bool,
}

/// The latest fragment labelling (`fragment_label`).
#[derive(Debug, Clone, Default)]
pub struct FragmentState {
    /// Step it describes.
    pub step: u64,
    /// Label (smallest ParticleId of the fragment) per slot.
    pub labels: Vec<u64>,
    /// Target fragments, largest first.
    pub list: Vec<crate::analysis::Fragment>,
    pub summary: crate::analysis::FragmentSummary,
}

/// Where the run is in time.
#[derive(Debug, Clone, Default)]
pub struct Clock {
    /// Simulated time \[s\] at the end of the last completed step.
    pub time: f64,
    pub step: u64,
    /// Step size of the current step \[s\] (0 in the priming pass).
    pub h: f64,
    /// True during the priming pass that computes a_0 before the first step.
    pub priming: bool,
}

/// Requests one system leaves for another (or for the sim loop): each is
/// set by whoever caused the change and cleared by whoever acts on it.
#[derive(Debug, Clone)]
pub struct ChangeFlags {
    /// Set when particles were added or removed: the next `drift` rebuilds
    /// the dense arrays and the next `neighbour_search` rebuilds its lists.
    pub structure_dirty: bool,
    /// Set when particle or wall components in the world were edited from
    /// outside the step (`Simulation::world_mut`): the next `drift` re-reads them.
    pub world_dirty: bool,
    /// Force a neighbour rebuild at the next `neighbour_search` (structure change, restart, new bonds).
    pub rebuild_neighbours: bool,
    /// The bond table must be rebuilt from the bond entities.
    pub bonds_dirty: bool,
    /// A stop rule was met: the run ends after this step.
    pub stop_requested: bool,
}

impl Default for ChangeFlags {
    /// Everything dirty: the first step builds every dense array from the world.
    fn default() -> ChangeFlags {
        ChangeFlags {
            structure_dirty: true,
            world_dirty: true,
            rebuild_neighbours: true,
            bonds_dirty: true,
            stop_requested: false,
        }
    }
}

/// The contact pairs and what outlives a pair's presence in the lists.
#[derive(Debug, Clone, Default)]
pub struct Contacts {
    pub pairs: PairList,
    pub wall_pairs: WallPairList,
    /// Persistent post-break contact radii by pair key: outlives contact history.
    pub contact_radii: BTreeMap<u64, [f64; 2]>,
    /// Contact radii recorded at a break under `after_break: ContactRadiiLater`,
    /// taking effect once the pair has separated.
    pub contact_radii_pending: BTreeMap<u64, [f64; 2]>,
    /// Rolling / twisting constant-torque orders are written by the contact kernels this step.
    pub friction_orders: bool,
    /// Particle positions at the last neighbour rebuild (`neighbour_search`
    /// sets them; empty until its first rebuild, and after a restart).
    pub ref_pos: Vec<DVec3>,
    /// The largest squared displacement from `ref_pos`, as `drift` left it
    /// (NaN if any displacement is NaN; ∞ when `ref_pos` does not match the
    /// particles). `drift` measures it in its own pass over the particles,
    /// so the rebuild test costs no pass (nor, with threads, fork–join) of its own.
    pub moved_sq: f64,
}

/// The bonds and the record of their failures.
#[derive(Debug, Clone, Default)]
pub struct Bonds {
    pub table: BondTable,
    pub breaks: Vec<BreakEvent>,
    /// Breaks since the last output flush (for `bonds_broken.csv`).
    pub breaks_unflushed: usize,
}

/// What the energy ledger accumulates from the force evaluations.
#[derive(Debug, Clone, Default)]
pub struct Energy {
    /// Powers of the current evaluation.
    pub powers: PowerSums,
    /// Stored energies of the current evaluation.
    pub elastic: ElasticSums,
    pub ledger: LedgerIntegrals,
}

/// Counters that describe the run but never feed back into it.
#[derive(Debug, Clone, Default)]
pub struct Diagnostics {
    pub guards: GuardCounters,
    pub neighbour_rebuilds: u64,
    pub timers: Timers,
}

/// Everything systems share, in parts with one job each so a system can
/// borrow the parts it writes apart from those it reads.
#[derive(Debug, Clone)]
pub struct Resources {
    pub params: Params,
    pub clock: Clock,
    pub state: ParticleState,
    pub walls: WallState,
    pub flags: ChangeFlags,
    pub contacts: Contacts,
    pub bonds: Bonds,
    pub energy: Energy,
    pub diag: Diagnostics,
    pub fragments: Option<FragmentState>,
}

impl Resources {
    /// Empty resources for `params`; the first `drift` fills them from the world.
    pub fn new(params: Params) -> Resources {
        Resources {
            clock: Clock {
                h: params.dt,
                ..Clock::default()
            },
            params,
            state: ParticleState::default(),
            walls: WallState::default(),
            flags: ChangeFlags::default(),
            contacts: Contacts::default(),
            bonds: Bonds::default(),
            energy: Energy::default(),
            diag: Diagnostics::default(),
            fragments: None,
        }
    }
}
