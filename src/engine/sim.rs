//! A simulation: the world, the shared resources and the schedule built
//! from a loaded scene, and the step loop.

use crate::engine::walls::WallShape;
use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;

use crate::engine::components::*;
use crate::engine::error::SimError;
use crate::engine::resources::*;
use crate::engine::schedule::Schedule;
use crate::engine::timestep::DtAnalysis;
use crate::scene::Loaded;
use crate::scene::schema::Span;

/// How a run writes and reports.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory; None writes nothing (tests, benchmarks).
    pub out_dir: Option<PathBuf>,
    /// Which files the run keeps: a plain run keeps everything, a sweep's
    /// runs only what its reports read, unless the sweep asks for more.
    pub keep: Keep,
}

/// Which of its files a run writes. The final state, the summary, the
/// manifest, `walls.csv` and `bonds_broken.csv` are always written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Keep {
    /// Everything: the numbered snapshots, `energy.csv`, VTK, plots.
    #[default]
    All,
    /// The final state and the numbered snapshots (`particles-NNNNNN.csv`
    /// with `snapshots.csv`: what the hopper report reads); no `energy.csv`,
    /// VTK or plots.
    Snapshots,
    /// The final state only: what the impact, Brazilian and discrimination
    /// reports read.
    Final,
}

impl Keep {
    pub const NAMES: &'static str = "final, snapshots or all";
    pub fn snapshots(self) -> bool {
        self != Keep::Final
    }
    /// `energy.csv`, VTK files and per-run plots.
    pub fn extras(self) -> bool {
        self == Keep::All
    }
}

/// A `--keep` value that names no level.
#[derive(Debug, Clone, thiserror::Error)]
#[error("`{0}` is not a keep level: use {names}", names = Keep::NAMES)]
pub struct UnknownKeep(pub String);

impl std::str::FromStr for Keep {
    type Err = UnknownKeep;
    fn from_str(s: &str) -> Result<Keep, UnknownKeep> {
        match s.to_ascii_lowercase().as_str() {
            "all" => Ok(Keep::All),
            "snapshots" => Ok(Keep::Snapshots),
            "final" => Ok(Keep::Final),
            _ => Err(UnknownKeep(s.to_owned())),
        }
    }
}

pub struct Simulation {
    /// The entities. Read it through [`Simulation::world`] (which first writes
    /// the dense state back) and edit it through [`Simulation::world_mut`]
    /// (which also makes the next step re-read it).
    pub(crate) world: hecs::World,
    pub res: Resources,
    pub schedule: Schedule,
    /// The scene as loaded. Its `built.particles` is emptied once the
    /// entities are spawned: the entities and the dense state hold the
    /// particles, and a third copy (160 bytes a particle) would outlive
    /// its use for the whole run. `built_hash` keeps what a checkpoint needs of it.
    pub loaded: Loaded,
    /// `checkpoint::built_hash` of the scene's initial particle set and bonds.
    pub built_hash: String,
    pub dt: DtAnalysis,
    /// Last step to run.
    pub end_step: u64,
    pub primed: bool,
    /// Rebuilt from a checkpoint: no priming pass, streams are appended to.
    pub resumed: bool,
    pub(crate) initialised: bool,
    /// Checkpoint cadence in steps, and where to write it.
    pub checkpoint_every: Option<u64>,
    pub out_dir: Option<PathBuf>,
    pub wall_seconds: f64,
    /// A staged run stops when the simulated time reaches this (its step varies).
    pub end_time: Option<f64>,
    /// Steps taken at the fine and at the coarse size (staged runs).
    pub fine_steps: u64,
    pub coarse_steps: u64,
    /// Time run, in `timestep::TICKS_PER_STEP` parts of an Auto step: an
    /// adaptive run ends, and changes rung, on exact tick counts
    /// (checkpointed; unused by staged runs, whose time is not a tick count).
    pub ticks: u64,
    /// A file open since before the run's first deferred write, on the file
    /// system it writes to (the run directory's lock): what a checkpoint
    /// flushes the deferred writes through (`io::atomic::write_checkpoint`).
    /// None: nothing is deferred, every file flushes as it is written.
    pub flush_anchor: Option<std::fs::File>,
}

/// The components every particle entity carries, in one bundle: each
/// later `insert_one` would move the particle to another archetype, and
/// hecs keeps the storage it left (for 10⁵ particles, tens of MB). A free
/// particle carries no [`Motion`] (56 bytes it would store for nothing),
/// a body's particles carry their [`BodyId`]: four archetypes, each
/// spawned whole.
macro_rules! particle_bundle {
    ($($extra:ty),*) => {
        (
            ParticleId,
            Position,
            Velocity,
            AngularVelocity,
            Force,
            Torque,
            Radius,
            Mass,
            Inertia,
            MaterialId,
            Slot,
            $($extra),*
        )
    };
}
type ParticleBundle = particle_bundle!();
// Flat tuples: hecs would take a nested one for a single component.
type BodyParticleBundle = particle_bundle!(BodyId);
type DrivenParticleBundle = particle_bundle!(Motion);
type DrivenBodyParticleBundle = particle_bundle!(Motion, BodyId);

/// Reserve exactly the archetype storage `particles` will take: spawning
/// one by one grows it by doubling, up to twice the ~160 bytes a particle
/// its components need.
pub fn reserve_particles(world: &mut hecs::World, particles: &[crate::scene::BuiltParticle]) {
    let mut n = [0usize; 4];
    for p in particles {
        n[usize::from(p.body != u32::MAX) + 2 * usize::from(p.motion != Motion::Free)] += 1;
    }
    let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    if n[0] > 0 {
        world.reserve::<ParticleBundle>(count(n[0]));
    }
    if n[1] > 0 {
        world.reserve::<BodyParticleBundle>(count(n[1]));
    }
    if n[2] > 0 {
        world.reserve::<DrivenParticleBundle>(count(n[2]));
    }
    if n[3] > 0 {
        world.reserve::<DrivenBodyParticleBundle>(count(n[3]));
    }
}

/// Spawn one particle entity with every component the engine expects
/// (the dense slot as a placeholder; the body id and the motion when
/// there are).
pub fn spawn_particle(world: &mut hecs::World, p: &crate::scene::BuiltParticle) -> hecs::Entity {
    let inertia = 0.4 * p.mass * p.radius * p.radius;
    macro_rules! spawn {
        ($($extra:expr),*) => {
            world.spawn((
                ParticleId(p.id),
                Position(p.position),
                Velocity(p.velocity),
                AngularVelocity(p.angular_velocity),
                Force::default(),
                Torque::default(),
                Radius(p.radius),
                Mass(p.mass),
                Inertia(inertia),
                MaterialId(p.material),
                Slot(u32::MAX),
                $($extra),*
            ))
        };
    }
    let e = match (p.body != u32::MAX, p.motion != Motion::Free) {
        (false, false) => spawn!(),
        (true, false) => spawn!(BodyId(p.body)),
        (false, true) => spawn!(p.motion),
        (true, true) => spawn!(p.motion, BodyId(p.body)),
    };
    if p.projectile {
        world.insert_one(e, Projectile).expect("spawned");
    }
    e
}

/// When a periodic action is due: every n steps, or (staged runs, whose step
/// size varies) each time the simulated time passes a multiple of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cadence {
    Steps(u64),
    Time(f64),
}

impl Cadence {
    /// `Time` spans stay in time only when the step varies; with a fixed step
    /// they become step counts, so outputs land on exact steps.
    pub fn new(span: &Span, dt: &DtAnalysis) -> Cadence {
        match (span, dt.coarse_dt) {
            (Span::Time(t), Some(_)) => Cadence::Time(*t),
            // An adaptive step tiles every Auto step exactly, so a cadence
            // of whole Auto steps is a time that steps always land on, and
            // the same steps as `Steps` while the step never shrinks.
            _ if dt.adaptive.is_some() => Cadence::Time(span_steps(span, dt.dt) as f64 * dt.dt),
            _ => Cadence::Steps(span_steps(span, dt.dt)),
        }
    }
    /// Due after the step that ended at `time` with size `h`? A multiple of
    /// the interval in (time − h/2, time + h/2] makes it due, once per multiple.
    pub fn due(&self, step: u64, time: f64, h: f64) -> bool {
        match *self {
            Cadence::Steps(n) => step.is_multiple_of(n),
            Cadence::Time(t) => ((time + 0.5 * h) / t).floor() > ((time - 0.5 * h) / t).floor(),
        }
    }
}

/// The log cadence: the scene's, or a thousandth of the run.
pub fn log_cadence(scene: &crate::scene::schema::Scene, dt: &DtAnalysis) -> Cadence {
    match &scene.run.log_interval {
        Some(s) => Cadence::new(s, dt),
        None => match (scene.run.duration, dt.coarse_dt) {
            (Span::Time(t), Some(_)) => Cadence::Time(t / 1000.0),
            _ => {
                let n = (span_steps(&scene.run.duration, dt.dt) / 1000).max(1);
                if dt.adaptive.is_some() {
                    Cadence::Time(n as f64 * dt.dt)
                } else {
                    Cadence::Steps(n)
                }
            }
        },
    }
}

/// Most steps a run may ask for (a guard against a duration typo running forever).
pub const MAX_STEPS: u64 = 1_000_000_000_000;

/// Steps in a span at step size dt (at least 1).
pub fn span_steps(s: &Span, dt: f64) -> u64 {
    match *s {
        Span::Steps(n) => n.max(1),
        Span::Time(t) => ((t / dt).round() as u64).max(1),
    }
}

impl Simulation {
    /// Initialise every system once (opens output files).
    fn init_once(&mut self) -> Result<(), SimError> {
        if !self.initialised {
            self.schedule.init(&mut self.world, &mut self.res)?;
            self.initialised = true;
        }
        Ok(())
    }

    /// Flush every system's buffered output.
    pub fn flush_streams(&mut self) -> std::io::Result<()> {
        for s in &mut self.schedule.systems {
            s.flush().map_err(std::io::Error::other)?;
        }
        Ok(())
    }

    /// Where checkpoints go.
    pub fn checkpoint_path(&self) -> Option<PathBuf> {
        self.out_dir.as_ref().map(|d| d.join("checkpoint.bin"))
    }

    /// The priming pass: a_0 at t = 0, the ledger's initial state, step-0 outputs.
    /// A resumed simulation only initialises its systems.
    pub fn prime(&mut self) -> Result<(), SimError> {
        self.init_once()?;
        if self.resumed {
            self.primed = true;
            return Ok(());
        }
        self.res.clock.priming = true;
        self.res.clock.h = 0.0;
        let r = self.schedule.step(&mut self.world, &mut self.res);
        self.res.clock.priming = false;
        self.res.clock.h = self.res.params.dt;
        r?;
        self.primed = true;
        Ok(())
    }

    /// One step. On error the dense state and the entities are left at the
    /// last good step.
    pub fn step(&mut self) -> Result<(), SimError> {
        if !self.primed {
            self.prime()?;
        }
        let base = match self.dt.coarse_dt {
            Some(coarse) if !self.projectile_near(coarse) => {
                self.coarse_steps += 1;
                coarse
            }
            _ => {
                self.fine_steps += 1;
                self.res.params.dt
            }
        };
        // Between steps, the kick–drift–kick is synchronised (the last
        // half kick used the old step), so the new one opens cleanly.
        let k = match self.dt.adaptive {
            Some(_) => crate::engine::timestep::rung(base, self.schedule.max_step(), self.ticks),
            None => 0,
        };
        self.res.clock.h = crate::engine::timestep::rung_step(base, k);
        let t = self.res.clock.time;
        let r = self.schedule.step(&mut self.world, &mut self.res);
        if r.is_ok() {
            self.ticks += crate::engine::timestep::TICKS_PER_STEP >> k;
        } else {
            // `drift` swapped the buffers: the previous one is the last good state.
            let st = &mut self.res.state;
            std::mem::swap(&mut st.dy, &mut st.dy_prev);
            self.res.clock.time = t;
            crate::engine::sync::write_back(&mut self.world, &self.res);
        }
        r
    }

    /// Whether any projectile is in contact, or could reach a particle or a
    /// wall within three coarse steps at the current closing speed — then the
    /// staged step stays fine.
    fn projectile_near(&self, coarse: f64) -> bool {
        let st = &self.res.state;
        let ws = &self.res.walls;
        let reach = 3.0 * coarse;
        (0..st.len()).filter(|&p| st.projectile[p]).any(|p| {
            let (xp, vp, rp) = (st.dy[p].pos, st.dy[p].vel, st.radius[p]);
            let near_particle = (0..st.len()).any(|q| {
                q != p && {
                    let gap = (st.dy[q].pos - xp).length() - rp - st.radius[q];
                    gap < reach * (st.dy[q].vel - vp).length()
                }
            });
            near_particle
                || (0..ws.len()).any(|w| {
                    let (gap, vw) = if matches!(ws.shape[w], WallShape::Plane) {
                        ((xp - ws.point[w]).dot(ws.normal[w]) - rp, ws.velocity[w])
                    } else {
                        let h = ws.nearest(w, xp);
                        (h.dist.abs() - rp, ws.velocity_at(w, h.q))
                    };
                    gap < reach * (vp - vw).length()
                })
        })
    }

    /// How far the run is, in the units of `end_step` (Auto steps when the
    /// step adapts, steps otherwise).
    pub fn progress_steps(&self) -> u64 {
        match self.dt.adaptive {
            Some(_) => self.ticks / crate::engine::timestep::TICKS_PER_STEP,
            None => self.res.clock.step,
        }
    }

    /// Whether the run has reached its end.
    pub fn finished(&self) -> bool {
        match self.end_time {
            Some(t) => self.res.clock.time >= t - 0.25 * self.res.params.dt,
            // `end_step` counts Auto steps; shorter ones are parts of them.
            None if self.dt.adaptive.is_some() => {
                self.ticks
                    >= self
                        .end_step
                        .saturating_mul(crate::engine::timestep::TICKS_PER_STEP)
            }
            None => self.res.clock.step >= self.end_step,
        }
    }

    /// The entities, brought up to date with the dense state.
    pub fn world(&mut self) -> &hecs::World {
        crate::engine::sync::write_back(&mut self.world, &self.res);
        &self.world
    }

    /// The entities for editing; the next step re-reads particles and walls from them.
    pub fn world_mut(&mut self) -> &mut hecs::World {
        crate::engine::sync::write_back(&mut self.world, &self.res);
        self.res.flags.world_dirty = true;
        &mut self.world
    }

    /// The entities and the resources at once, with no write-back: for
    /// filling the dense state from restored entities (checkpoint restore).
    pub fn entities_and_resources(&mut self) -> (&mut hecs::World, &mut Resources) {
        (&mut self.world, &mut self.res)
    }

    /// Run to the end (or the stop rule), calling `progress` every so often.
    pub fn run(&mut self, progress: impl FnMut(&Simulation)) -> Result<(), SimError> {
        let r = self.run_steps(progress);
        self.finish_run(r)
    }

    /// The steps of [`run`](Self::run) without its final outputs: the caller
    /// hands the result to [`finish_run`](Self::finish_run), which `sinter
    /// run` does with the outputs' flushes deferred to one.
    pub fn run_steps(&mut self, mut progress: impl FnMut(&Simulation)) -> Result<(), SimError> {
        let t0 = Instant::now();
        if !self.primed {
            self.prime()?;
        }
        let mut result = Ok(());
        while !self.finished() {
            if let Err(e) = self.step() {
                result = Err(e);
                break;
            }
            if self.res.clock.step.is_multiple_of(256) {
                progress(self);
            }
            if self.res.flags.stop_requested {
                break;
            }
            if let (Some(every), Some(path)) = (self.checkpoint_every, self.checkpoint_path())
                && self.res.clock.step.is_multiple_of(every)
                && let Err(e) = crate::engine::checkpoint::write(self, &path)
            {
                result = Err(SimError::Io(e));
                break;
            }
            if crate::engine::signals::stop_requested() {
                // Finish cleanly: the step is done; checkpoint so the run can be resumed.
                if let Some(path) = self.checkpoint_path()
                    && let Err(e) = crate::engine::checkpoint::write(self, &path)
                {
                    result = Err(SimError::Io(e));
                    break;
                }
                result = Err(SimError::Interrupted {
                    step: self.res.clock.step,
                });
                break;
            }
        }
        self.wall_seconds += t0.elapsed().as_secs_f64();
        result
    }

    /// The final outputs after [`run_steps`](Self::run_steps); `result` is
    /// what it returned (its error comes first).
    pub fn finish_run(&mut self, result: Result<(), SimError>) -> Result<(), SimError> {
        // Final outputs describe the last good state even after an error.
        crate::engine::sync::write_back(&mut self.world, &self.res);
        let f = self.schedule.finish(&mut self.world, &mut self.res);
        result.and(f)
    }

    /// Particle ids and positions straight from the entities (tests).
    pub fn positions(&mut self) -> Vec<(u64, DVec3)> {
        let mut v: Vec<(u64, DVec3)> = self
            .world()
            .query::<(&ParticleId, &Position)>()
            .iter()
            .map(|(id, p)| (id.0, p.0))
            .collect();
        v.sort_by_key(|r| r.0);
        v
    }
}
