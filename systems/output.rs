//! `output`: streamed logs at log intervals (`energy.csv`, `walls.csv`,
//! `bonds_broken.csv`), snapshots at output intervals (`particles-NNNNNN.csv`
//! and `bonds-NNNNNN.csv`, numbered by output index), and the final state
//! (`particles.csv`, `bonds.csv`, optionally a body file) when the run ends.

use std::path::PathBuf;

use crate::engine::error::SimError;
use crate::engine::resources::{EnergyLedger, Resources};
use crate::engine::schedule::{Stage, System};
use crate::io::output::{
    ParticleExtras, Stream, atomic_write, energy_header, energy_row, particles_csv,
};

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
    /// `WallForceDrop` stop rule: (wall name, min force, fraction) and the peak so far.
    pub force_drop: Option<(String, f64, f64)>,
    peak_force: f64,
    /// Stream lengths to cut back to and append from (resuming a checkpoint).
    resume: Option<OutputState>,
    /// VTK snapshot writer, called with (dir, state, snapshot index) at each snapshot.
    pub vtk: Option<VtkHook>,
}

/// Writes one VTK snapshot (see `crate::io::vtk_output`).
pub type VtkHook = fn(&std::path::Path, &Resources, u64) -> std::io::Result<()>;

/// What a checkpoint keeps of the output system.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct OutputState {
    index: u64,
    energy_len: u64,
    walls_len: u64,
    breaks_len: u64,
    peak_force: f64,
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
            force_drop: None,
            peak_force: 0.0,
        }
    }

    fn log(&mut self, res: &mut Resources) -> Result<(), SimError> {
        if res.params.energy_ledger {
            self.last_ledger = crate::engine::ledger::report(res);
        }
        let (t, step) = (res.time, res.step);
        if let Some(e) = &mut self.energy {
            e.row(&energy_row(t, step, &self.last_ledger))?;
        }
        if let Some(bs) = &mut self.breaks {
            for e in &res.breaks[res.breaks_unflushed..] {
                bs.row(&format!(
                    "{},{},{},{},{:?},{},{},{},{}",
                    e.time,
                    e.step,
                    e.id_a,
                    e.id_b,
                    e.mode,
                    e.strain,
                    e.normal_force,
                    e.tangential_force,
                    e.energy
                ))?;
            }
        }
        res.breaks_unflushed = res.breaks.len();
        if let Some((wall, min_force, fraction)) = &self.force_drop
            && let Some(k) = res.walls.name.iter().position(|n| n == wall)
        {
            let f = res.walls.force[k].length();
            self.peak_force = self.peak_force.max(f);
            if !res.priming && self.peak_force > *min_force && f < fraction * self.peak_force {
                res.stop_requested = true;
            }
        }
        if let Some(w) = &mut self.walls {
            for k in 0..res.walls.len() {
                let f = res.walls.force[k];
                let p = res.walls.point[k];
                let n = res.walls.normal[k];
                w.row(&format!(
                    "{t},{step},{},{},{},{},{},{},{},{},{},{}",
                    res.walls.name[k], f.x, f.y, f.z, p.x, p.y, p.z, n.x, n.y, n.z
                ))?;
            }
        }
        Ok(())
    }

    /// Particles (and bonds, when the scene has any) as `particles{suffix}.csv`.
    fn snapshot(&mut self, res: &Resources, suffix: &str) -> Result<(), SimError> {
        if let Some(dir) = &self.dir {
            let counts = crate::engine::bonds::counts(res);
            // Labels only when they describe this very step.
            let frag = res.fragments.as_ref().filter(|f| f.step == res.step);
            let extra = ParticleExtras {
                bonds: Some(&counts),
                fragment: frag.map(|f| f.labels.as_slice()),
            };
            if let Some(f) = frag {
                atomic_write(
                    &dir.join(format!("fragments{suffix}.csv")),
                    crate::io::output::fragments_csv(&f.list).as_bytes(),
                )?;
            }
            atomic_write(
                &dir.join(format!("particles{suffix}.csv")),
                particles_csv(res, &extra).as_bytes(),
            )?;
            if !res.bonds.is_empty() {
                atomic_write(
                    &dir.join(format!("bonds{suffix}.csv")),
                    crate::io::output::bonds_csv(res).as_bytes(),
                )?;
            }
        }
        Ok(())
    }

    /// Append this snapshot to `snapshots.csv` (index, step, time), which
    /// maps snapshot numbers to steps for tools (`sinter render --step`).
    fn index_row(&mut self, res: &Resources) -> Result<(), SimError> {
        if let Some(dir) = &self.dir {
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
            text.push_str(&format!("{},{},{}\n", self.index, res.step, res.time));
            atomic_write(&path, text.as_bytes())?;
            if let Some(hook) = &self.vtk {
                hook(dir, res, self.index)?;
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

impl System for Output {
    fn name(&self) -> &'static str {
        "output"
    }
    fn stage(&self) -> Stage {
        Stage::Output
    }
    fn init(&mut self, _world: &mut hecs::World, _res: &mut Resources) -> Result<(), SimError> {
        let Some(dir) = &self.dir else { return Ok(()) };
        std::fs::create_dir_all(dir)?;
        // A run killed mid-write can leave a temporary file behind (never a
        // half-written output: those are renamed into place only when whole).
        for e in std::fs::read_dir(dir)?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
        let files = [
            ("energy.csv", energy_header()),
            (
                "walls.csv",
                "time,step,wall,fx,fy,fz,px,py,pz,nx,ny,nz".to_string(),
            ),
            (
                "bonds_broken.csv",
                "time,step,a,b,mode,strain,normal_force,tangential_force,energy".to_string(),
            ),
        ];
        let mut streams = Vec::new();
        for (k, (name, header)) in files.iter().enumerate() {
            let path = dir.join(name);
            streams.push(match self.resume {
                // Cut back to the checkpoint: rows written after it are redone.
                Some(r) => Stream::resume(path, [r.energy_len, r.walls_len, r.breaks_len][k])?,
                None => Stream::create(path, header)?,
            });
        }
        self.breaks = streams.pop();
        self.walls = streams.pop();
        self.energy = streams.pop();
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
        let len = |s: &Option<Stream>| s.as_ref().map_or(0, |s| s.len());
        let st = OutputState {
            index: self.index,
            energy_len: len(&self.energy),
            walls_len: len(&self.walls),
            breaks_len: len(&self.breaks),
            peak_force: self.peak_force,
        };
        Some(postcard::to_stdvec(&st).expect("serialises"))
    }
    fn load(&mut self, state: &[u8]) -> Result<(), String> {
        let st: OutputState = postcard::from_bytes(state).map_err(|e| e.to_string())?;
        self.index = st.index;
        self.peak_force = st.peak_force;
        self.resume = Some(st);
        Ok(())
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let step = res.step;
        if res.priming || self.log_every.due(step, res.time, res.h) {
            self.log(res)?;
        }
        if let Some(every) = self.output_every
            && (res.priming || every.due(step, res.time, res.h))
        {
            let suffix = format!("-{:06}", self.index);
            self.snapshot(res, &suffix)?;
            self.index_row(res)?;
            self.index += 1;
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if !self.log_every.due(res.step, res.time, res.h) {
            self.log(res)?;
        }
        // Every snapshot series ends on the final state, even off an output
        // step. The index is not advanced, so a checkpoint taken afterwards
        // (or a resumed run) overwrites this extra snapshot identically.
        if self
            .output_every
            .is_some_and(|e| !e.due(res.step, res.time, res.h))
        {
            let suffix = format!("-{:06}", self.index);
            self.snapshot(res, &suffix)?;
            self.index_row(res)?;
        }
        self.snapshot(res, "")?;
        if let (Some(dir), Some(name)) = (&self.dir, &self.body_file) {
            let text = crate::io::output::body_file_text(world, res, name);
            atomic_write(&dir.join(name), text.as_bytes())?;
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
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}
