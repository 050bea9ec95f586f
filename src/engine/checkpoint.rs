//! Checkpoints: the full state of a run, written atomically, from which
//! `sinter resume` continues bit-identically.
//!
//! ## Format (version 6)
//! `b"SINTERCK"`, the format version as a little-endian u32, a postcard
//! (serde) encoding of [`Checkpoint`], then the SHA-256 of every byte before
//! it. A file whose magic, version or checksum is wrong is refused (exit 2)
//! with a message saying which; so is one whose embedded scene text does not
//! match the scene hash stored beside it. Version 1 had no checksum; version 2 no
//! pending contact-radii list; version 3 no ledger term for the energy held
//! contacts (JKR necks) lose when they snap off; version 4 no tick count
//! (the adaptive step's exact clock); version 5 keyed the contact history
//! of every scene by particle id, where a scene sorted in space
//! (`neighbour.order`) now keys it by rank.
//!
//! ## What is in it, and why that is enough
//! - the scene text (after `--set` overrides), its SHA-256, and its absolute
//!   path: resuming rebuilds the same world and schedule from it (body files
//!   resolve next to the scene wherever `resume` is started), then
//!   overwrites every dynamic part. Body files the scene loads must still be
//!   there and unchanged; a hash of the initial particle set checks that;
//! - the run id and, per streamed file, its length and the SHA-256 of those
//!   bytes: resume refuses a directory whose manifest is another run's, or
//!   whose streams no longer begin with what the checkpoint saw
//!   (`crate::io::run_dir`);
//! - step, time, step size and the tick count of an adaptive step
//!   (`Simulation::ticks`);
//! - every particle's position, velocity, spin, and last force and torque
//!   (the first half-kick of the next step needs them);
//! - walls (position, received force), bond intact flags;
//! - contact history by pair key and (particle, wall) key, and the persistent
//!   post-break contact radii;
//! - the break log, the energy-ledger integrals, guard counters;
//! - each system's own state (`System::save`), e.g. the output stream lengths.
//!
//! Not in it: neighbour lists and other scratch (rebuilt on resume — a
//! rebuild never changes results, see `neighbour_search`), and random number
//! generator state, because there is none to carry: every draw is keyed by
//! (scene seed, ids), never by call order.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::engine::components::*;
use crate::engine::resources::{
    BreakEvent, ContactRecord, ElasticSums, GuardCounters, LedgerIntegrals, PowerSums,
};
use crate::engine::sim::Simulation;
use crate::io::output::StreamMark;

pub const MAGIC: &[u8; 8] = b"SINTERCK";
pub const VERSION: u32 = 6;
/// Bytes of the trailing checksum.
const SUM: usize = 32;
/// Largest checkpoint read (a guard against reading a disk image by mistake).
pub const MAX_BYTES: u64 = 64 << 30;

/// Why a checkpoint cannot be resumed. All of these are bad input (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: crate::io::paths::InputError,
    },
    #[error("{}: not a sinter checkpoint (bad magic bytes)", path.display())]
    Magic { path: PathBuf },
    #[error(
        "{}: checkpoint format version {found}; this sinter ({}) reads version {VERSION} only — resume it with the sinter that wrote it",
        path.display(), env!("CARGO_PKG_VERSION")
    )]
    Version { path: PathBuf, found: u32 },
    #[error(
        "{}: damaged checkpoint: its checksum does not match its contents (changed or corrupted after it was written); resume from an intact copy or rerun",
        path.display()
    )]
    Checksum { path: PathBuf },
    #[error("{}: corrupt checkpoint ({why})", path.display())]
    Corrupt { path: PathBuf, why: String },
    #[error(
        "{}: the scene text inside the checkpoint does not match the scene hash stored with it; it was edited — a checkpoint resumes the scene it was written from, unchanged",
        path.display()
    )]
    SceneEdited { path: PathBuf },
    #[error("{0}")]
    Mismatch(String),
}

#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    pub sinter_version: String,
    /// The run this checkpoint belongs to (its directory's `manifest.json`).
    pub run_id: String,
    /// Absolute path of the scene file.
    pub scene_path: PathBuf,
    pub scene_text: String,
    /// SHA-256 of `scene_text`.
    pub scene_sha256: String,
    pub sets: Vec<String>,
    /// SHA-256 of the initial particle set the scene builds (body files included).
    pub built_hash: String,
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    /// `Simulation::ticks`.
    pub ticks: u64,
    /// (id, position, velocity, spin, force, torque).
    pub particles: Vec<(u64, [DVec3; 5])>,
    /// (name, point, received force).
    pub walls: Vec<(String, DVec3, DVec3)>,
    /// (name, angle turned, received torque) of the same walls.
    pub wall_motion: Vec<(String, f64, DVec3)>,
    /// (id a, id b, intact).
    pub bonds: Vec<(u64, u64, bool)>,
    pub pair_history: Vec<(u64, ContactRecord)>,
    pub wall_history: Vec<(u64, u16, ContactRecord)>,
    pub contact_radii: Vec<(u64, [f64; 2])>,
    /// Radii waiting for their pair to separate (`after_break: ContactRadiiLater`).
    pub contact_radii_pending: Vec<(u64, [f64; 2])>,
    pub breaks: Vec<BreakEvent>,
    pub ledger: LedgerIntegrals,
    pub guards: GuardCounters,
    pub neighbour_rebuilds: u64,
    /// (system name, its saved state).
    pub systems: Vec<(String, Vec<u8>)>,
    /// The streamed files as they stood (length, prefix hash).
    pub streams: Vec<StreamMark>,
    /// What the last step's force evaluation left that the outputs report:
    /// bond strains by pair key, stored energies and powers. A continued
    /// run recomputes them at its first step; a checkpoint of the last step
    /// has no step left, and its final rows must still say what they said.
    pub bond_strains: Vec<(u64, f64)>,
    pub elastic: ElasticSums,
    pub powers: PowerSums,
}

/// Hash of the initial particle set, to detect changed body files on resume.
pub fn built_hash(b: &crate::scene::Built) -> String {
    let mut h = Sha256::new();
    for p in &b.particles {
        h.update(p.id.to_le_bytes());
        for v in [p.position, p.velocity, p.angular_velocity] {
            for c in v.to_array() {
                h.update(c.to_bits().to_le_bytes());
            }
        }
        h.update(p.radius.to_bits().to_le_bytes());
        h.update(p.mass.to_bits().to_le_bytes());
    }
    for bd in &b.bonds {
        h.update(bd.a.to_le_bytes());
        h.update(bd.b.to_le_bytes());
        h.update(bd.z.to_bits().to_le_bytes());
        h.update(bd.youngs.to_bits().to_le_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Capture the state of `sim` (at a step boundary).
pub fn capture(sim: &mut Simulation) -> Checkpoint {
    let systems = sim
        .schedule
        .systems
        .iter()
        .filter_map(|s| s.save().map(|b| (s.name().to_string(), b)))
        .collect();
    let res = &sim.res;
    let st = &res.state;
    let particles = (0..st.len())
        .map(|k| {
            let d = &st.dy[k];
            (st.id[k], [d.pos, d.vel, d.omega, d.force, d.torque])
        })
        .collect();
    let walls = (0..res.walls.len())
        .map(|k| {
            (
                res.walls.name[k].clone(),
                res.walls.point[k],
                res.walls.force[k],
            )
        })
        .collect();
    let wall_motion = (0..res.walls.len())
        .map(|k| {
            (
                res.walls.name[k].clone(),
                res.walls.angle[k],
                res.walls.torque[k],
            )
        })
        .collect();
    let bonds = (0..res.bonds.table.len())
        .map(|k| {
            // By particle id: a bond's key is built from ranks.
            let (a, b) = (
                st.id[res.bonds.table.i[k] as usize],
                st.id[res.bonds.table.j[k] as usize],
            );
            (a.min(b), a.max(b), res.bonds.table.intact[k])
        })
        .collect();
    let pl = &res.contacts.pairs;
    let pair_history = (0..pl.len())
        .filter(|&k| pl.hist[k].active)
        .map(|k| (pl.key[k], ContactRecord::of(&pl.hist[k], pl.rt.get(k))))
        .collect();
    let wall_history = (0..res.contacts.wall_pairs.len())
        .filter(|&k| res.contacts.wall_pairs.hist[k].active)
        .map(|k| {
            (
                res.contacts.wall_pairs.id[k],
                res.contacts.wall_pairs.wall[k],
                ContactRecord::of(
                    &res.contacts.wall_pairs.hist[k],
                    res.contacts.wall_pairs.rt.get(k),
                ),
            )
        })
        .collect();
    let output = output_of(sim);
    Checkpoint {
        sinter_version: env!("CARGO_PKG_VERSION").to_string(),
        run_id: output.map_or(String::new(), |o| o.run_id().to_string()),
        scene_path: crate::io::paths::absolute(&sim.loaded.source.path),
        scene_text: sim.loaded.source.text.clone(),
        scene_sha256: crate::io::summary::content_hash(&sim.loaded.source.text),
        sets: sim.loaded.source.sets.clone(),
        built_hash: sim.built_hash.clone(),
        step: res.clock.step,
        time: res.clock.time,
        dt: res.params.dt,
        ticks: sim.ticks,
        particles,
        walls,
        wall_motion,
        bonds,
        pair_history,
        wall_history,
        contact_radii: res
            .contacts
            .contact_radii
            .iter()
            .map(|(k, v)| (*k, *v))
            .collect(),
        contact_radii_pending: res
            .contacts
            .contact_radii_pending
            .iter()
            .map(|(k, v)| (*k, *v))
            .collect(),
        breaks: res.bonds.breaks.clone(),
        ledger: res.energy.ledger,
        guards: res.diag.guards,
        neighbour_rebuilds: res.diag.neighbour_rebuilds,
        systems,
        streams: output.map_or(Vec::new(), |o| o.marks()),
        bond_strains: (0..res.bonds.table.len())
            .map(|k| (res.bonds.table.key[k], res.bonds.table.strain[k]))
            .collect(),
        elastic: res.energy.elastic,
        powers: res.energy.powers,
    }
}

/// The run's writer (the output system), if the schedule has one.
pub fn output_of(sim: &Simulation) -> Option<&dyn crate::engine::schedule::RunWriter> {
    sim.schedule.systems.iter().find_map(|s| s.run_writer())
}

/// Encode with the versioned header and the trailing checksum.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let mut out = Vec::with_capacity(1 << 16);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend(postcard::to_stdvec(c).expect("a checkpoint serialises"));
    let sum = Sha256::digest(&out);
    out.extend_from_slice(&sum);
    out
}

/// Decode, refusing other formats, versions, damaged files and edited scenes.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let path_buf = || path.to_path_buf();
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::Magic { path: path_buf() });
    }
    let v = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if v != VERSION {
        return Err(CheckpointError::Version {
            path: path_buf(),
            found: v,
        });
    }
    if bytes.len() < 12 + SUM {
        return Err(CheckpointError::Checksum { path: path_buf() });
    }
    let (body, sum) = bytes.split_at(bytes.len() - SUM);
    if Sha256::digest(body).as_slice() != sum {
        return Err(CheckpointError::Checksum { path: path_buf() });
    }
    let c: Checkpoint =
        postcard::from_bytes(&body[12..]).map_err(|e| CheckpointError::Corrupt {
            path: path_buf(),
            why: e.to_string(),
        })?;
    if crate::io::summary::content_hash(&c.scene_text) != c.scene_sha256 {
        return Err(CheckpointError::SceneEdited { path: path_buf() });
    }
    Ok(c)
}

/// Read and decode a checkpoint file (regular files only: a FIFO would block).
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = crate::io::paths::read_regular(path, MAX_BYTES).map_err(|source| {
        CheckpointError::Read {
            path: path.to_path_buf(),
            source,
        }
    })?;
    decode(path, &bytes)
}

/// Write `sim`'s checkpoint atomically to `path` and record it in the
/// run's manifest. Errors name the file.
pub fn write(sim: &mut Simulation, path: &Path) -> std::io::Result<()> {
    // Streams first, so the recorded lengths cover every row written so far.
    sim.flush_streams()?;
    let c = capture(sim);
    // When the run's flushes are deferred (`sinter run`), the checkpoint is
    // their marker: everything written before it, the streams' rows up to
    // the lengths it records included, is made durable before it is named,
    // so a checkpoint that survives a crash never points past its outputs.
    crate::io::atomic::write_checkpoint(path, &encode(&c), sim.flush_anchor.as_ref())
        .map_err(|e| e.into_io())?;
    if let Some(o) = output_of(sim) {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let own = name.as_deref().filter(|_| o.dir() == path.parent());
        o.write_manifest("checkpoint", c.step, own.as_slice())?;
    }
    Ok(())
}

/// Check that the streamed files in `dir` still begin with the bytes the
/// checkpoint saw; nothing is modified.
pub fn verify_streams(c: &Checkpoint, dir: &Path, path: &Path) -> Result<(), CheckpointError> {
    for m in &c.streams {
        let file = dir.join(&m.name);
        let ok = crate::io::output::prefix_hash(&file, m.len)
            .ok()
            .flatten()
            .is_some_and(|(_, d)| d == m.sha256);
        if !ok {
            return Err(CheckpointError::Mismatch(format!(
                "{}: {} does not begin with the {} bytes that {} recorded (it is missing, shorter, or was rewritten by another run); resuming would mix two runs. Resume in the checkpoint's own, unmodified run directory",
                dir.display(),
                m.name,
                m.len,
                path.display()
            )));
        }
    }
    Ok(())
}

/// Rebuild a simulation from a checkpoint file.
pub fn restore(path: &Path, out_dir: Option<PathBuf>) -> Result<Simulation, CheckpointError> {
    let c = read(path)?;
    restore_from(c, path, out_dir)
}

/// Rebuild a simulation from a decoded checkpoint (read from `path`).
pub fn restore_from(
    c: Checkpoint,
    path: &Path,
    out_dir: Option<PathBuf>,
) -> Result<Simulation, CheckpointError> {
    let mismatch = CheckpointError::Mismatch;
    let loaded = crate::scene::load_str(&c.scene_path, &c.scene_text, &[])
        .map_err(|e| mismatch(format!("rebuilding the checkpoint's scene: {e}")))?;
    if built_hash(&loaded.built) != c.built_hash {
        return Err(mismatch(format!(
            "{}: the scene's body files changed since the checkpoint was written (the initial particle set differs); restore them to resume",
            path.display()
        )));
    }
    let mut loaded = loaded;
    loaded.source.sets = c.sets.clone();
    let mut sim = Simulation::new(
        loaded,
        &crate::engine::sim::RunOptions {
            out_dir,
            ..Default::default()
        },
    )
    .map_err(|e| mismatch(e.to_string()))?;
    if sim.res.params.dt.to_bits() != c.dt.to_bits() {
        return Err(mismatch(format!(
            "{}: the time step resolves differently now ({} vs {} s)",
            path.display(),
            crate::io::num::Num(sim.res.params.dt),
            crate::io::num::Num(c.dt)
        )));
    }
    {
        let world = sim.world_mut();
        let by_id: std::collections::BTreeMap<u64, [DVec3; 5]> =
            c.particles.iter().copied().collect();
        for (id, x, v, w, f, t) in world.query_mut::<(
            &ParticleId,
            &mut Position,
            &mut Velocity,
            &mut AngularVelocity,
            &mut Force,
            &mut Torque,
        )>() {
            if let Some(s) = by_id.get(&id.0) {
                x.0 = s[0];
                v.0 = s[1];
                w.0 = s[2];
                f.0 = s[3];
                t.0 = s[4];
            }
        }
        let walls: std::collections::BTreeMap<&str, (DVec3, DVec3)> = c
            .walls
            .iter()
            .map(|(n, p, f)| (n.as_str(), (*p, *f)))
            .collect();
        let motion: std::collections::BTreeMap<&str, (f64, DVec3)> = c
            .wall_motion
            .iter()
            .map(|(n, a, t)| (n.as_str(), (*a, *t)))
            .collect();
        for (wall, force, torque) in
            world.query_mut::<(&mut Wall, &mut WallForce, &mut WallTorque)>()
        {
            if let Some((p, f)) = walls.get(wall.name.as_str()) {
                wall.point = *p;
                force.0 = *f;
            }
            if let Some((a, t)) = motion.get(wall.name.as_str()) {
                wall.angle = *a;
                torque.0 = *t;
            }
        }
        let intact: std::collections::BTreeMap<(u64, u64), bool> =
            c.bonds.iter().map(|(a, b, i)| ((*a, *b), *i)).collect();
        for bond in world.query_mut::<&mut Bond>() {
            if let Some(i) =
                intact.get(&(bond.id_a.0.min(bond.id_b.0), bond.id_a.0.max(bond.id_b.0)))
            {
                bond.intact = *i;
            }
        }
    }
    let res = &mut sim.res;
    res.clock.step = c.step;
    res.clock.time = c.time;
    res.clock.h = c.dt;
    sim.ticks = c.ticks;
    res.flags.structure_dirty = true;
    res.flags.bonds_dirty = true;
    res.flags.rebuild_neighbours = true;
    // History enters through the neighbour rebuild's merge by key.
    res.contacts.pairs.key = c.pair_history.iter().map(|p| p.0).collect();
    (res.contacts.pairs.hist, res.contacts.pairs.rt) =
        c.pair_history.iter().map(|p| p.1.split()).unzip();
    res.contacts.wall_pairs.id = c.wall_history.iter().map(|p| p.0).collect();
    res.contacts.wall_pairs.wall = c.wall_history.iter().map(|p| p.1).collect();
    (res.contacts.wall_pairs.hist, res.contacts.wall_pairs.rt) =
        c.wall_history.iter().map(|p| p.2.split()).unzip();
    res.contacts.contact_radii = c.contact_radii.iter().copied().collect();
    res.contacts.contact_radii_pending = c.contact_radii_pending.iter().copied().collect();
    res.bonds.breaks_unflushed = c.breaks.len();
    res.bonds.breaks = c.breaks;
    res.energy.ledger = c.ledger;
    res.diag.guards = c.guards;
    res.diag.neighbour_rebuilds = c.neighbour_rebuilds;
    for (name, state) in &c.systems {
        if let Some(s) = sim.schedule.systems.iter_mut().find(|s| s.name() == name) {
            s.load(state)
                .map_err(|e| mismatch(format!("{}: system `{name}`: {e}", path.display())))?;
        }
    }
    // The dense arrays are what the outputs read. Fill them now, not at the
    // first step: a checkpoint of the last step has no step left to take,
    // and the final outputs and summary must still describe its state. The
    // first step re-reads the same entities (the dirty flags stay set), so a
    // resumed run follows the same path as before.
    fill_dense_state(&mut sim);
    let strain: std::collections::BTreeMap<u64, f64> = c.bond_strains.iter().copied().collect();
    let b = &mut sim.res.bonds.table;
    for k in 0..b.len() {
        if let Some(v) = strain.get(&b.key[k]) {
            b.strain[k] = *v;
        }
    }
    sim.res.energy.elastic = c.elastic;
    sim.res.energy.powers = c.powers;
    sim.resumed = true;
    Ok(sim)
}

/// The dense particle, bond and wall arrays from the entities.
fn fill_dense_state(sim: &mut Simulation) {
    let (world, res) = sim.entities_and_resources();
    crate::engine::sync::rebuild_state(world, &mut res.state);
    let walls: Vec<(hecs::Entity, Wall, DVec3, DVec3)> = world
        .query::<(hecs::Entity, &Wall, &WallForce, &WallTorque)>()
        .iter()
        .map(|(e, w, f, t)| (e, w.clone(), f.0, t.0))
        .collect();
    // Name order, as `drift` gathers them.
    crate::engine::walls::fill(&mut res.walls, walls);
    crate::engine::bonds::refresh(world, res);
}
