//! Systems and the ordered schedule.
//!
//! A system is plain code called in order over the world and the shared
//! resources (hecs is "a library, not a framework"). The scene decides which
//! systems exist; the order between them is fixed by [`Stage`] and, inside the
//! force stage, by the order of the registry in `systems/mod.rs`.

use std::time::Instant;

use crate::engine::error::SimError;
use crate::engine::resources::Resources;

/// Where a system runs within a step. The step is:
/// `drift` → `neighbour_search` → force stage → `bond_break` → `kick` → post-step → `output`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// First half-kick and drift (always present).
    Drift,
    /// Neighbour search (present when a pair law needs neighbours).
    Neighbours,
    /// Force and torque accumulation (contacts, bonds, fields).
    Force,
    /// Structural changes decided during the force stage (bond breaking).
    Structure,
    /// Second half-kick, velocity-level friction impulses, guards, write-back (always present).
    Kick,
    /// Analyses of the new state (fragment labelling).
    PostStep,
    /// Writers (always present).
    Output,
}

/// An engine service a system needs. The scene's schedule is assembled from
/// these (`systems/assemble.rs`): a system never names another system, so a
/// plug-in gets its neighbour list or bond breaking by saying it needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// The particle pair list (`neighbour_search`).
    Pairs,
    /// The particle–wall pair list (`neighbour_search`).
    WallPairs,
    /// The scene's bonds, judged after the force stage (`bond_break`); a
    /// scene whose bodies carry bonds must schedule a system that needs them.
    Bonds,
}

/// A kind of collision a force law resolves. The time-step analysis
/// (`systems::timestep`) sizes `Auto` and `Staged` steps by the collision
/// times of the kinds the scene's effects declare (the registry line in
/// `systems/mod.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collides {
    /// Particle–particle contacts.
    Particles,
    /// Particle–wall contacts.
    Walls,
}

/// Why a system's checkpointed state does not restore.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// The bytes do not decode as the system's state; `what` names the
    /// state in front of the decoder's message.
    #[error("{what}{source}")]
    Decode {
        what: String,
        source: postcard::Error,
    },
    /// They decode, but their parts do not fit together.
    #[error("{0}")]
    Inconsistent(String),
}

impl StateError {
    /// `map_err` adapter for a postcard decode of the state `what` names
    /// (`""`: the decoder's message alone).
    pub fn decode(what: impl Into<String>) -> impl FnOnce(postcard::Error) -> StateError {
        let what = what.into();
        move |source| StateError::Decode { what, source }
    }
}

/// What a checkpoint needs of the system that writes the run's files.
pub trait RunWriter {
    /// The run id the manifest and every stream carry.
    fn run_id(&self) -> &str;
    /// The run directory (None: the run writes nothing).
    fn dir(&self) -> Option<&std::path::Path>;
    /// Each stream's length and the hash of those bytes, as of now.
    fn marks(&self) -> Vec<crate::io::output::StreamMark>;
    /// Record the run's state (`"checkpoint"` and its step) in the manifest,
    /// listing `extra` files as the run's own.
    fn write_manifest(&self, state: &str, step: u64, extra: &[&str]) -> std::io::Result<()>;
}

/// A scheduled unit of work.
pub trait System: Send {
    /// Registry name == file stem in `systems/` == timer label.
    fn name(&self) -> &'static str;
    /// The engine services this system needs.
    fn requires(&self) -> &'static [Need] {
        &[]
    }
    fn stage(&self) -> Stage;
    /// Centre-distance range beyond contact this system needs in the
    /// neighbour list \[m\]; `Some(0.0)` for contact-range laws, None if it
    /// does not read the neighbour list.
    fn neighbour_range(&self) -> Option<f64> {
        None
    }
    /// Called once before the first step, after every system exists.
    fn init(&mut self, _world: &mut hecs::World, _res: &mut Resources) -> Result<(), SimError> {
        Ok(())
    }
    fn run(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError>;
    /// Called once after the last step (final outputs).
    fn finish(&mut self, _world: &mut hecs::World, _res: &mut Resources) -> Result<(), SimError> {
        Ok(())
    }
    /// Push buffered output to disk (before a checkpoint records file lengths).
    fn flush(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// The longest next step the state after this system's last run allows
    /// \[s\] (None: no opinion). Only consulted when the step adapts
    /// (`DtAnalysis::adaptive`); the engine takes the next rung at or below
    /// the least of these.
    fn max_step(&self) -> Option<f64> {
        None
    }
    /// State to carry through a checkpoint (None: the system keeps none, or
    /// derives it from the restored resources).
    fn save(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restore what `save` returned, before `init` runs.
    fn load(&mut self, _state: &[u8]) -> Result<(), StateError> {
        Ok(())
    }
    /// The run's writer, for the system that is one (`output`): checkpoints
    /// record its stream lengths and update its manifest through this.
    fn run_writer(&self) -> Option<&dyn RunWriter> {
        None
    }
    /// Downcasting hook for systems that expose state to tools and tests.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
    /// This system's own section of `summary.json`, written under its
    /// [`System::name`] (None: it has none), so a plug-in reports what it
    /// measured without the writer knowing it.
    fn summary(&self) -> Option<serde_json::Value> {
        None
    }
}

/// The ordered list of systems with a timer each.
pub struct Schedule {
    pub systems: Vec<Box<dyn System>>,
}

impl Schedule {
    /// Sort by stage (stable, so registry order holds inside a stage).
    pub fn new(mut systems: Vec<Box<dyn System>>) -> Schedule {
        systems.sort_by_key(|s| s.stage());
        Schedule { systems }
    }

    /// Whether any scheduled system needs `n`.
    pub fn needs(systems: &[Box<dyn System>], n: Need) -> bool {
        systems.iter().any(|s| s.requires().contains(&n))
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.systems.iter().map(|s| s.name()).collect()
    }

    /// Every system's `summary.json` section, by name, in schedule order.
    pub fn summaries(&self) -> Vec<(&'static str, serde_json::Value)> {
        self.systems
            .iter()
            .filter_map(|s| Some((s.name(), s.summary()?)))
            .collect()
    }

    pub fn init(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        res.diag.timers.names = self.names();
        res.diag.timers.nanos = vec![0; self.systems.len()];
        for s in &mut self.systems {
            s.init(world, res)?;
        }
        Ok(())
    }

    /// One step: every system once, in order, each timed.
    pub fn step(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        // One clock read per system boundary: a system's time runs from the
        // previous system's end (a read costs ~40 ns here, and the
        // 91-particle impact's step runs nine systems in ~40 µs).
        let mut t = Instant::now();
        for (k, s) in self.systems.iter_mut().enumerate() {
            let r = s.run(world, res);
            let now = Instant::now();
            res.diag.timers.nanos[k] += now.duration_since(t).as_nanos();
            t = now;
            r?;
        }
        Ok(())
    }

    pub fn finish(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        for s in &mut self.systems {
            s.finish(world, res)?;
        }
        Ok(())
    }

    /// The least of the systems' step limits (∞ if none has one).
    pub fn max_step(&self) -> f64 {
        self.systems
            .iter()
            .filter_map(|s| s.max_step())
            .fold(f64::INFINITY, f64::min)
    }

    pub fn get<T: 'static>(&self) -> Option<&T> {
        self.systems
            .iter()
            .find_map(|s| s.as_any().and_then(|a| a.downcast_ref::<T>()))
    }
}
