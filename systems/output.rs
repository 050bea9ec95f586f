//! `output`: streamed logs at log intervals (`energy.csv`, `walls.csv`,
//! `bonds_broken.csv`), snapshots at output intervals (`particles-NNNNNN.csv`
//! and `bonds-NNNNNN.csv`, numbered by output index), and the final state
//! (`particles.csv`, `bonds.csv`, optionally a body file) when the run ends.
//!
//! It also keeps the run's `manifest.json` (`crate::io::run_dir`): the run id,
//! the scene, and every file written here with its length, rewritten at the
//! start, at each checkpoint and at the end. Every write error names its file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::engine::error::SimError;
use crate::engine::resources::{EnergyLedger, Resources};
use crate::engine::schedule::{Stage, StateError, System};
use crate::io::num::Num;
use crate::io::output::{ParticleExtras, Stream, StreamMark, energy_header, energy_row};
use crate::io::run_dir::{MANIFEST_FORMAT, Manifest, SceneId};

/// Write a whole file atomically, the error naming it.
fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    crate::io::atomic::write(path, bytes).map_err(|e| e.into_io())
}

/// The streamed files, in the order of `Output::streams`.
pub const STREAMS: [&str; 3] = ["energy.csv", "walls.csv", "bonds_broken.csv"];

pub struct Output {
    pub dir: Option<PathBuf>,
    /// Write the final state as a body file of this name (in `dir`).
    pub body_file: Option<String>,
    pub output_every: Option<crate::engine::sim::Cadence>,
    pub log_every: crate::engine::sim::Cadence,
    energy: Option<Stream>,
    walls: Option<Stream>,
    breaks: Option<Stream>,
    /// Next snapshot index.
    pub index: u64,
    /// The ledger at the last log row.
    pub last_ledger: EnergyLedger,
    /// Stream lengths to cut back to and append from (resuming a checkpoint).
    resume: Option<OutputState>,
    /// VTK snapshot writer, called with (dir, state, snapshot index) at each snapshot.
    pub vtk: Option<VtkHook>,
    /// The scene, for the manifest.
    pub scene: Option<SceneId>,
    /// This run's id (new at a fresh start, carried through checkpoints).
    pub run_id: String,
    /// Files written so far, relative to `dir`.
    owned: BTreeSet<String>,
    /// Which files to write (a sweep's runs skip snapshots and logs no report reads).
    pub keep: crate::engine::sim::Keep,
}

/// Writes one VTK snapshot (see `crate::io::vtk_output`).
pub type VtkHook = fn(&std::path::Path, &Resources, u64) -> std::io::Result<()>;

/// What a checkpoint keeps of the output system.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct OutputState {
    index: u64,
    streams: Vec<StreamMark>,
    run_id: String,
    owned: BTreeSet<String>,
}

impl Output {
    pub fn new(
        dir: Option<PathBuf>,
        output_every: Option<crate::engine::sim::Cadence>,
        log_every: crate::engine::sim::Cadence,
    ) -> Output {
        Output {
            dir,
            body_file: None,
            output_every,
            log_every,
            energy: None,
            walls: None,
            breaks: None,
            index: 0,
            last_ledger: EnergyLedger::default(),
            resume: None,
            vtk: None,
            scene: None,
            run_id: String::new(),
            owned: BTreeSet::new(),
            keep: crate::engine::sim::Keep::All,
        }
    }

    /// Length and prefix hash of each stream (after `flush`), for checkpoints.
    pub fn marks(&self) -> Vec<StreamMark> {
        [&self.energy, &self.walls, &self.breaks]
            .into_iter()
            .flatten()
            .map(|s| s.mark())
            .collect()
    }

    /// Files this run has written, relative to its directory.
    pub fn owned(&self) -> &BTreeSet<String> {
        &self.owned
    }

    /// Rewrite `manifest.json`: the run, its state, every file it owns
    /// (with `extra`, files written by others for this run) and their lengths.
    pub fn write_manifest(&self, state: &str, step: u64, extra: &[&str]) -> std::io::Result<()> {
        let (Some(dir), Some(scene)) = (&self.dir, &self.scene) else {
            return Ok(());
        };
        let files = self
            .owned
            .iter()
            .map(String::as_str)
            .chain(extra.iter().copied())
            .filter_map(|n| {
                std::fs::metadata(dir.join(n))
                    .ok()
                    .map(|m| (n.to_string(), m.len()))
            })
            .collect();
        Manifest {
            format: MANIFEST_FORMAT,
            run_id: self.run_id.clone(),
            scene: scene.clone(),
            state: state.to_string(),
            step,
            files,
        }
        .write(dir)
        .map_err(|e| e.into_io())
    }

    /// Write `name` (relative to the run directory) whole, and own it.
    fn put(&mut self, name: String, bytes: &[u8]) -> Result<(), SimError> {
        if let Some(dir) = &self.dir {
            atomic_write(&dir.join(&name), bytes)?;
            self.owned.insert(name);
        }
        Ok(())
    }

    fn log(&mut self, res: &mut Resources) -> Result<(), SimError> {
        if res.params.energy_ledger {
            self.last_ledger = crate::engine::ledger::report(res);
        }
        let (t, step) = (res.clock.time, res.clock.step);
        if let Some(e) = &mut self.energy {
            e.row(&energy_row(t, step, &self.last_ledger))?;
        }
        if let Some(bs) = &mut self.breaks {
            for e in &res.bonds.breaks[res.bonds.breaks_unflushed..] {
                bs.row(&format!(
                    "{},{},{},{},{:?},{},{},{},{}",
                    Num(e.time),
                    e.step,
                    e.id_a,
                    e.id_b,
                    e.mode,
                    Num(e.strain),
                    Num(e.normal_force),
                    Num(e.tangential_force),
                    Num(e.energy)
                ))?;
            }
        }
        res.bonds.breaks_unflushed = res.bonds.breaks.len();
        if let Some(w) = &mut self.walls {
            for k in 0..res.walls.len() {
                let f = res.walls.force[k];
                let p = res.walls.point[k];
                let n = res.walls.normal[k];
                let m = res.walls.torque[k];
                w.row(&format!(
                    "{},{step},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    Num(t),
                    res.walls.name[k],
                    Num(f.x),
                    Num(f.y),
                    Num(f.z),
                    Num(p.x),
                    Num(p.y),
                    Num(p.z),
                    Num(n.x),
                    Num(n.y),
                    Num(n.z),
                    Num(m.x),
                    Num(m.y),
                    Num(m.z),
                    Num(res.walls.angle[k])
                ))?;
            }
        }
        Ok(())
    }

    /// Particles (and bonds, when the scene has any) as `particles{suffix}.csv`.
    fn snapshot(&mut self, res: &Resources, suffix: &str) -> Result<(), SimError> {
        if self.dir.is_none() {
            return Ok(());
        }
        let counts = crate::engine::bonds::counts(res);
        // Labels only when they describe this very step.
        let frag = res.fragments.as_ref().filter(|f| f.step == res.clock.step);
        let extra = ParticleExtras {
            bonds: Some(&counts),
            fragment: frag.map(|f| f.labels.as_slice()),
        };
        if let Some(f) = frag {
            let text = crate::io::output::fragments_csv(&f.list);
            self.put(format!("fragments{suffix}.csv"), text.as_bytes())?;
        }
        let name = format!("particles{suffix}.csv");
        if let Some(dir) = &self.dir {
            crate::io::atomic::write_with(&dir.join(&name), |w| {
                crate::io::output::write_particles_csv(w, res, &extra)
            })
            .map_err(|e| e.into_io())?;
            self.owned.insert(name);
        }
        if !res.bonds.table.is_empty() {
            let text = crate::io::output::bonds_csv(res);
            self.put(format!("bonds{suffix}.csv"), text.as_bytes())?;
        }
        Ok(())
    }

    /// Append this snapshot to `snapshots.csv` (index, step, time), which
    /// maps snapshot numbers to steps for tools (`sinter render --step`).
    fn index_row(&mut self, res: &Resources) -> Result<(), SimError> {
        let Some(dir) = self.dir.clone() else {
            return Ok(());
        };
        let path = dir.join("snapshots.csv");
        // Keep earlier rows only: after a resume, rows past the checkpoint are redone.
        let mut text = String::from("index,step,time\n");
        if self.index > 0 {
            let old = std::fs::read_to_string(&path).unwrap_or_default();
            for line in old.lines().skip(1) {
                let idx = line.split(',').next().and_then(|v| v.parse::<u64>().ok());
                if idx.is_some_and(|i| i < self.index) {
                    text.push_str(line);
                    text.push('\n');
                }
            }
        }
        text.push_str(&format!(
            "{},{},{}\n",
            self.index,
            res.clock.step,
            Num(res.clock.time)
        ));
        self.put("snapshots.csv".into(), text.as_bytes())?;
        if let Some(hook) = &self.vtk {
            hook(&dir, res, self.index).map_err(|e| {
                let vdir = dir.join(crate::io::vtk_output::VTK_DIR);
                crate::io::paths::at("writing VTK snapshot files under", &vdir)(e)
            })?;
            use crate::io::vtk_output::{VTK_DIR, particles_file, walls_file};
            for name in [
                format!("{VTK_DIR}/{}", particles_file(self.index)),
                format!("{VTK_DIR}/{}", walls_file(self.index)),
                "particles.pvd".to_string(),
                "walls.pvd".to_string(),
            ] {
                if dir.join(&name).is_file() {
                    self.owned.insert(name);
                }
            }
        }
        Ok(())
    }

    /// Flush the streams and report their lengths (checkpoints record them).
    pub fn flush(&mut self) -> Result<(u64, u64), SimError> {
        let e = match &mut self.energy {
            Some(s) => s.flush()?,
            None => 0,
        };
        let w = match &mut self.walls {
            Some(s) => s.flush()?,
            None => 0,
        };
        Ok((e, w))
    }
}

impl crate::engine::schedule::RunWriter for Output {
    fn run_id(&self) -> &str {
        &self.run_id
    }
    fn dir(&self) -> Option<&std::path::Path> {
        self.dir.as_deref()
    }
    fn marks(&self) -> Vec<StreamMark> {
        Output::marks(self)
    }
    fn write_manifest(&self, state: &str, step: u64, extra: &[&str]) -> std::io::Result<()> {
        Output::write_manifest(self, state, step, extra)
    }
}

impl System for Output {
    fn name(&self) -> &'static str {
        "output"
    }
    fn run_writer(&self) -> Option<&dyn crate::engine::schedule::RunWriter> {
        Some(self)
    }
    fn stage(&self) -> Stage {
        Stage::Output
    }
    fn init(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let Some(dir) = self.dir.clone() else {
            return Ok(());
        };
        std::fs::create_dir_all(&dir).map_err(crate::io::paths::at("creating", &dir))?;
        // A run killed mid-write can leave a temporary file behind (never a
        // half-written output: those are renamed into place only when whole).
        if let Ok(entries) = std::fs::read_dir(&dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') && name.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let headers = [
            energy_header(),
            "time,step,wall,fx,fy,fz,px,py,pz,nx,ny,nz,tx,ty,tz,angle".to_string(),
            "time,step,a,b,mode,strain,normal_force,tangential_force,energy".to_string(),
        ];
        let resume = self.resume.take();
        if resume.is_none() {
            if let Some(scene) = &self.scene {
                self.run_id = crate::io::run_dir::new_run_id(scene, &dir);
            }
            // The manifest names the run before any of its files exist (and
            // is flushed with its folder even in a deferred run).
            self.write_manifest("running", res.clock.step, &[])?;
        }
        let mut streams = Vec::new();
        for (k, name) in STREAMS.iter().enumerate() {
            if *name == "energy.csv" && !self.keep.extras() {
                streams.push(None);
                continue;
            }
            let path = dir.join(name);
            streams.push(Some(match &resume {
                // Cut back to the checkpoint: rows written after it are redone.
                Some(r) => {
                    let mark = r.streams.iter().find(|m| m.name == *name).ok_or_else(|| {
                        SimError::Other(format!("the checkpoint records no length for {name}"))
                    })?;
                    Stream::resume(path, mark)?
                }
                None => Stream::create(path, &headers[k])?,
            }));
            self.owned.insert(name.to_string());
        }
        self.breaks = streams.pop().flatten();
        self.walls = streams.pop().flatten();
        self.energy = streams.pop().flatten();
        Ok(())
    }
    fn flush(&mut self) -> Result<(), SimError> {
        for s in [&mut self.energy, &mut self.walls, &mut self.breaks]
            .into_iter()
            .flatten()
        {
            s.flush()?;
        }
        Ok(())
    }
    fn save(&self) -> Option<Vec<u8>> {
        let st = OutputState {
            index: self.index,
            streams: self.marks(),
            run_id: self.run_id.clone(),
            owned: self.owned.clone(),
        };
        Some(postcard::to_stdvec(&st).expect("serialises"))
    }
    fn load(&mut self, state: &[u8]) -> Result<(), StateError> {
        let st: OutputState = postcard::from_bytes(state).map_err(StateError::decode(""))?;
        self.index = st.index;
        self.run_id = st.run_id.clone();
        self.owned = st.owned.clone();
        self.resume = Some(st);
        Ok(())
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let step = res.clock.step;
        if res.clock.priming || self.log_every.due(step, res.clock.time, res.clock.h) {
            self.log(res)?;
        }
        if let Some(every) = self.output_every
            && self.keep.snapshots()
            && (res.clock.priming || every.due(step, res.clock.time, res.clock.h))
        {
            let suffix = format!("-{:06}", self.index);
            self.snapshot(res, &suffix)?;
            self.index_row(res)?;
            self.index += 1;
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if !self
            .log_every
            .due(res.clock.step, res.clock.time, res.clock.h)
        {
            self.log(res)?;
        }
        // Every snapshot series ends on the final state, even off an output
        // step. The index is not advanced, so a checkpoint taken afterwards
        // (or a resumed run) overwrites this extra snapshot identically.
        if self.keep.snapshots()
            && self
                .output_every
                .is_some_and(|e| !e.due(res.clock.step, res.clock.time, res.clock.h))
        {
            let suffix = format!("-{:06}", self.index);
            self.snapshot(res, &suffix)?;
            self.index_row(res)?;
        }
        self.snapshot(res, "")?;
        if let (Some(dir), Some(name)) = (self.dir.clone(), self.body_file.clone()) {
            let text = crate::io::output::body_file_text(world, res, &name);
            if let Some(parent) = dir.join(&name).parent() {
                std::fs::create_dir_all(parent)
                    .map_err(crate::io::paths::at("creating", parent))?;
            }
            self.put(name, text.as_bytes())?;
        }
        if let Some(e) = &mut self.energy {
            e.sync()?;
        }
        if let Some(b) = &mut self.breaks {
            b.sync()?;
        }
        if let Some(w) = &mut self.walls {
            w.sync()?;
        }
        self.write_manifest("finished", res.clock.step, &[])?;
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
