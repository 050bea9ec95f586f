//! `output`: streamed logs at log intervals (`energy.csv`, `walls.csv`),
//! snapshots at output intervals (`particles-NNNNNN.csv`, numbered by output
//! index), and the final state (`particles.csv`) when the run ends.

use std::path::PathBuf;

use crate::error::SimError;
use crate::output::{
    ParticleExtras, Stream, atomic_write, energy_header, energy_row, particles_csv,
};
use crate::resources::{EnergyLedger, Resources};
use crate::schedule::{Stage, System};

pub struct Output {
    pub dir: Option<PathBuf>,
    pub output_every: Option<u64>,
    pub log_every: u64,
    energy: Option<Stream>,
    walls: Option<Stream>,
    /// Next snapshot index.
    pub index: u64,
    /// The ledger at the last log row.
    pub last_ledger: EnergyLedger,
}

impl Output {
    pub fn new(dir: Option<PathBuf>, output_every: Option<u64>, log_every: u64) -> Output {
        Output {
            dir,
            output_every,
            log_every,
            energy: None,
            walls: None,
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

    fn snapshot(&mut self, res: &Resources, name: &str) -> Result<(), SimError> {
        if let Some(dir) = &self.dir {
            atomic_write(
                &dir.join(name),
                particles_csv(res, &ParticleExtras::default()).as_bytes(),
            )?;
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
            let name = format!("particles-{:06}.csv", self.index);
            self.snapshot(res, &name)?;
            self.index += 1;
        }
        Ok(())
    }
    fn finish(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if !res.step.is_multiple_of(self.log_every) {
            self.log(res)?;
        }
        self.snapshot(res, "particles.csv")?;
        if let Some(e) = &mut self.energy {
            e.sync()?;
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
