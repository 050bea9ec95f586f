//! Checkpoints: the full state of a run, written atomically, from which
//! `sinter resume` continues bit-identically.
//!
//! ## Format (version 2)
//! `b"SINTERCK"`, then the format version as a little-endian u32, then a
//! postcard (serde) encoding of [`Checkpoint`]. A file whose magic or
//! version differ is refused with a message naming both versions.
//!
//! ## What is in it, and why that is enough
//! - the scene text (after `--set` overrides) and its path: resuming rebuilds
//!   the same world and schedule from it, then overwrites every dynamic part.
//!   Body files the scene loads must still be there and unchanged; a hash of
//!   the initial particle set checks that;
//! - step, time and step size;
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
use crate::engine::resources::{BreakEvent, ContactHistory, GuardCounters, LedgerIntegrals};
use crate::engine::sim::Simulation;

pub const MAGIC: &[u8; 8] = b"SINTERCK";
pub const VERSION: u32 = 2;

#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    pub sinter_version: String,
    pub scene_path: PathBuf,
    pub scene_text: String,
    pub sets: Vec<String>,
    /// SHA-256 of the initial particle set the scene builds (body files included).
    pub built_hash: String,
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    /// (id, position, velocity, spin, force, torque).
    pub particles: Vec<(u64, [DVec3; 5])>,
    /// (name, point, received force).
    pub walls: Vec<(String, DVec3, DVec3)>,
    /// (id a, id b, intact).
    pub bonds: Vec<(u64, u64, bool)>,
    pub pair_history: Vec<(u64, ContactHistory)>,
    pub wall_history: Vec<(u64, u16, ContactHistory)>,
    pub contact_radii: Vec<(u64, [f64; 2])>,
    /// Radii waiting for their pair to separate (`after_break: ContactRadiiLater`).
    pub contact_radii_pending: Vec<(u64, [f64; 2])>,
    pub breaks: Vec<BreakEvent>,
    pub ledger: LedgerIntegrals,
    pub guards: GuardCounters,
    pub neighbour_rebuilds: u64,
    /// (system name, its saved state).
    pub systems: Vec<(String, Vec<u8>)>,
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
    let bonds = (0..res.bonds.len())
        .map(|k| {
            let (a, b) = crate::engine::resources::key_ids(res.bonds.key[k]);
            (a, b, res.bonds.intact[k])
        })
        .collect();
    let pair_history = (0..res.pairs.len())
        .filter(|&k| res.pairs.hist[k].active)
        .map(|k| (res.pairs.key[k], res.pairs.hist[k]))
        .collect();
    let wall_history = (0..res.wall_pairs.len())
        .filter(|&k| res.wall_pairs.hist[k].active)
        .map(|k| {
            (
                res.wall_pairs.id[k],
                res.wall_pairs.wall[k],
                res.wall_pairs.hist[k],
            )
        })
        .collect();
    Checkpoint {
        sinter_version: env!("CARGO_PKG_VERSION").to_string(),
        scene_path: sim.loaded.source.path.clone(),
        scene_text: sim.loaded.source.text.clone(),
        sets: sim.loaded.source.sets.clone(),
        built_hash: built_hash(&sim.loaded.built),
        step: res.step,
        time: res.time,
        dt: res.params.dt,
        particles,
        walls,
        bonds,
        pair_history,
        wall_history,
        contact_radii: res.contact_radii.iter().map(|(k, v)| (*k, *v)).collect(),
        contact_radii_pending: res
            .contact_radii_pending
            .iter()
            .map(|(k, v)| (*k, *v))
            .collect(),
        breaks: res.breaks.clone(),
        ledger: res.ledger,
        guards: res.guards,
        neighbour_rebuilds: res.neighbour_rebuilds,
        systems,
    }
}

/// Encode with the versioned header.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let mut out = Vec::with_capacity(1 << 16);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend(postcard::to_stdvec(c).expect("a checkpoint serialises"));
    out
}

/// Decode, refusing other formats and versions with a clear message.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, String> {
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(format!(
            "{}: not a sinter checkpoint (bad magic bytes)",
            path.display()
        ));
    }
    let v = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if v != VERSION {
        return Err(format!(
            "{}: checkpoint format version {v}; this sinter ({}) reads version {VERSION} only — resume it with the sinter that wrote it",
            path.display(),
            env!("CARGO_PKG_VERSION")
        ));
    }
    postcard::from_bytes(&bytes[12..])
        .map_err(|e| format!("{}: corrupt checkpoint ({e})", path.display()))
}

/// Write `sim`'s checkpoint atomically to `path`.
pub fn write(sim: &mut Simulation, path: &Path) -> std::io::Result<()> {
    // Streams first, so the recorded lengths cover every row written so far.
    sim.flush_streams()?;
    let c = capture(sim);
    crate::io::output::atomic_write(path, &encode(&c))
}

/// Rebuild a simulation from a checkpoint.
pub fn restore(path: &Path, out_dir: Option<PathBuf>) -> Result<Simulation, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let c = decode(path, &bytes)?;
    let loaded = crate::scene::load_str(&c.scene_path, &c.scene_text, &[])
        .map_err(|e| format!("rebuilding the checkpoint's scene: {e}"))?;
    if built_hash(&loaded.built) != c.built_hash {
        return Err(format!(
            "{}: the scene's body files changed since the checkpoint was written (the initial particle set differs); restore them to resume",
            path.display()
        ));
    }
    let mut loaded = loaded;
    loaded.source.sets = c.sets.clone();
    let mut sim = Simulation::new(loaded, &crate::engine::sim::RunOptions { out_dir })
        .map_err(|e| e.to_string())?;
    if sim.res.params.dt.to_bits() != c.dt.to_bits() {
        return Err(format!(
            "{}: the time step resolves differently now ({} vs {} s)",
            path.display(),
            sim.res.params.dt,
            c.dt
        ));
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
        for (wall, force) in world.query_mut::<(&mut Wall, &mut WallForce)>() {
            if let Some((p, f)) = walls.get(wall.name.as_str()) {
                wall.point = *p;
                force.0 = *f;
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
    res.step = c.step;
    res.time = c.time;
    res.h = c.dt;
    res.structure_dirty = true;
    res.bonds_dirty = true;
    res.rebuild_neighbours = true;
    // History enters through the neighbour rebuild's merge by key.
    res.pairs.key = c.pair_history.iter().map(|p| p.0).collect();
    res.pairs.hist = c.pair_history.iter().map(|p| p.1).collect();
    res.wall_pairs.id = c.wall_history.iter().map(|p| p.0).collect();
    res.wall_pairs.wall = c.wall_history.iter().map(|p| p.1).collect();
    res.wall_pairs.hist = c.wall_history.iter().map(|p| p.2).collect();
    res.contact_radii = c.contact_radii.iter().copied().collect();
    res.contact_radii_pending = c.contact_radii_pending.iter().copied().collect();
    res.breaks_unflushed = c.breaks.len();
    res.breaks = c.breaks;
    res.ledger = c.ledger;
    res.guards = c.guards;
    res.neighbour_rebuilds = c.neighbour_rebuilds;
    for (name, state) in &c.systems {
        if let Some(s) = sim.schedule.systems.iter_mut().find(|s| s.name() == name) {
            s.load(state)
                .map_err(|e| format!("{}: system `{name}`: {e}", path.display()))?;
        }
    }
    sim.resumed = true;
    Ok(sim)
}
