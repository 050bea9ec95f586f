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

/// A scheduled unit of work.
pub trait System: Send {
    /// Registry name == file stem in `systems/` == timer label.
    fn name(&self) -> &'static str;
    /// Systems that must also be in the schedule (checked when it is built).
    fn requires(&self) -> &'static [&'static str] {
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
    /// State to carry through a checkpoint (None: the system keeps none, or
    /// derives it from the restored resources).
    fn save(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restore what `save` returned, before `init` runs.
    fn load(&mut self, _state: &[u8]) -> Result<(), String> {
        Ok(())
    }
    /// Downcasting hook for systems that expose state to tools and tests.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
}

/// The ordered list of systems with a timer each.
pub struct Schedule {
    pub systems: Vec<Box<dyn System>>,
}

impl Schedule {
    /// Sort by stage (stable, so registry order holds inside a stage) and check `requires`.
    pub fn new(mut systems: Vec<Box<dyn System>>) -> Result<Schedule, String> {
        systems.sort_by_key(|s| s.stage());
        for s in &systems {
            for r in s.requires() {
                if !systems.iter().any(|o| o.name() == *r) {
                    return Err(format!(
                        "system `{}` requires `{}`, which the scene does not schedule",
                        s.name(),
                        r
                    ));
                }
            }
        }
        Ok(Schedule { systems })
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.systems.iter().map(|s| s.name()).collect()
    }

    pub fn init(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        res.timers.names = self.names();
        res.timers.nanos = vec![0; self.systems.len()];
        for s in &mut self.systems {
            s.init(world, res)?;
        }
        Ok(())
    }

    /// One step: every system once, in order, each timed.
    pub fn step(&mut self, world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        for (k, s) in self.systems.iter_mut().enumerate() {
            let t0 = Instant::now();
            let r = s.run(world, res);
            res.timers.nanos[k] += t0.elapsed().as_nanos();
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

    pub fn get<T: 'static>(&self) -> Option<&T> {
        self.systems
            .iter()
            .find_map(|s| s.as_any().and_then(|a| a.downcast_ref::<T>()))
    }
}
