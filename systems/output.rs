//! `output`: streamed logs at log intervals (`energy.csv`, `walls.csv`,
//! `bonds_broken.csv`), snapshots at output intervals (`particles-NNNNNN.csv`
//! and `bonds-NNNNNN.csv`, numbered by output index), and the final state
//! (`particles.csv`, `bonds.csv`, optionally a body file) when the run ends.

use std::path::PathBuf;

use crate::error::SimError;
use crate::output::{
    ParticleExtras, Stream, atomic_write, energy_header, energy_row, particles_csv,
};
use crate::resources::{EnergyLedger, Resources};
use crate::schedule::{Stage, System};

pub struct Output {
    pub dir: Option<PathBuf>,
    /// Write the final state as a body file of this name (in `dir`).
    pub body_file: Option<String>,
    pub output_every: Option<u64>,
    pub log_every: u64,
    energy: Option<Stream>,
    walls: Option<Stream>,
    breaks: Option<Stream>,
    /// Next snapshot index.
    pub index: u64,
    /// The ledger at the last log row.
    pub last_ledger: EnergyLedger,
}

impl Output {
    pub fn new(dir: Option<PathBuf>, output_every: Option<u64>, log_every: u64) -> Output {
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
        }
    }

    fn log(&mut self, res: &mut Resources) -> Result<(), SimError> {
        if res.params.energy_ledger {
            self.last_ledger = crate::energy::report(res);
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
        if let Some(w) = &mut self.walls {
            for k in 0..res.walls.len() {
                let f = res.walls.force[k];
                let p = res.walls.point[k];
                w.row(&format!(
                    "{t},{step},{},{},{},{},{},{},{}",
                    res.walls.name[k], f.x, f.y, f.z, p.x, p.y, p.z
                ))?;
            }
        }
        Ok(())
    }

    /// Particles (and bonds, when the scene has any) as `particles{suffix}.csv`.
    fn snapshot(&mut self, res: &Resources, suffix: &str) -> Result<(), SimError> {
        if let Some(dir) = &self.dir {
            let counts = crate::bonds::counts(res);
            // Labels only when they describe this very step.
            let frag = res.fragments.as_ref().filter(|f| f.step == res.step);
            let extra = ParticleExtras {
                bonds: Some(&counts),
                fragment: frag.map(|f| f.labels.as_slice()),
            };
            if let Some(f) = frag {
                atomic_write(
                    &dir.join(format!("fragments{suffix}.csv")),
                    crate::output::fragments_csv(&f.list).as_bytes(),
                )?;
            }
            atomic_write(
                &dir.join(format!("particles{suffix}.csv")),
                particles_csv(res, &extra).as_bytes(),
            )?;
            if !res.bonds.is_empty() {
                atomic_write(
                    &dir.join(format!("bonds{suffix}.csv")),
                    crate::output::bonds_csv(res).as_bytes(),
                )?;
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
        if let Some(dir) = &self.dir {
            std::fs::create_dir_all(dir)?;
            self.energy = Some(Stream::create(dir.join("energy.csv"), &energy_header())?);
            self.walls = Some(Stream::create(
                dir.join("walls.csv"),
                "time,step,wall,fx,fy,fz,px,py,pz",
            )?);
            self.breaks = Some(Stream::create(
                dir.join("bonds_broken.csv"),
                "time,step,a,b,mode,strain,normal_force,tangential_force,energy",
            )?);
        }
        Ok(())
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let step = res.step;
        if res.priming || step.is_multiple_of(self.log_every) {
            self.log(res)?;
        }
        if let Some(every) = self.output_every
            && (res.priming || step.is_multiple_of(every))
        {
            let suffix = format!("-{:06}", self.index);
            self.snapshot(res, &suffix)?;
            self.index += 1;
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if !res.step.is_multiple_of(self.log_every) {
            self.log(res)?;
        }
        self.snapshot(res, "")?;
        if let (Some(dir), Some(name)) = (&self.dir, &self.body_file) {
            let text = crate::output::body_file_text(world, res, name);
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
