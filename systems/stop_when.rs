//! `stop_when`: every stop rule of `run.stop_when`, judged in one place at
//! the log cadence, after the step's analyses (`fragment_label`) and before
//! the writers. A rule that fires sets `Resources::stop_requested`; the run
//! then ends after this step, with its outputs and summary written as at the
//! end of its duration.
//!
//! - `FragmentsSeparated { quiet, min_time }`: no bond has broken for
//!   `quiet` seconds, the time is past `min_time`, and no two fragments
//!   touch (the fragment labels of this log row).
//! - `WallForceDrop { wall, min_force, fraction }`: the force on `wall` has
//!   exceeded `min_force` and fallen below `fraction` of its peak.
//!
//! The rules' memory (the peak force, the last break seen) is checkpointed,
//! so a resumed run stops at the same step.

use serde::{Deserialize, Serialize};

use crate::engine::error::SimError;
use crate::engine::resources::Resources;
use crate::engine::schedule::{Stage, StateError, System};
use crate::engine::sim::Cadence;
use crate::scene::schema::StopRule;

pub struct StopWhen {
    rule: StopRule,
    log_every: Cadence,
    memory: Memory,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Memory {
    peak_force: f64,
    last_break_time: f64,
    seen_breaks: usize,
}

impl StopWhen {
    pub fn new(rule: StopRule, log_every: Cadence) -> StopWhen {
        StopWhen {
            rule,
            log_every,
            memory: Memory::default(),
        }
    }

    /// Whether the rule holds after this step.
    fn fires(&mut self, res: &Resources) -> bool {
        let m = &mut self.memory;
        match &self.rule {
            StopRule::FragmentsSeparated { quiet, min_time } => {
                res.clock.time >= *min_time
                    && res.clock.time - m.last_break_time >= *quiet
                    && res.fragments.is_some()
                    && !crate::systems::fragment_label::fragments_touch(res)
            }
            StopRule::WallForceDrop {
                wall,
                min_force,
                fraction,
            } => {
                let Some(k) = res.walls.name.iter().position(|n| n == wall) else {
                    return false;
                };
                let f = res.walls.force[k].length();
                m.peak_force = m.peak_force.max(f);
                m.peak_force > *min_force && f < fraction * m.peak_force
            }
        }
    }
}

impl System for StopWhen {
    fn name(&self) -> &'static str {
        "stop_when"
    }
    fn stage(&self) -> Stage {
        Stage::PostStep
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if res.bonds.breaks.len() > self.memory.seen_breaks {
            self.memory.last_break_time = res.bonds.breaks.last().map_or(0.0, |b| b.time);
            self.memory.seen_breaks = res.bonds.breaks.len();
        }
        if res.clock.priming
            || self
                .log_every
                .due(res.clock.step, res.clock.time, res.clock.h)
        {
            let fires = self.fires(res);
            if fires && !res.clock.priming {
                res.flags.stop_requested = true;
            }
        }
        Ok(())
    }
    fn save(&self) -> Option<Vec<u8>> {
        postcard::to_allocvec(&self.memory).ok()
    }
    fn load(&mut self, state: &[u8]) -> Result<(), StateError> {
        self.memory =
            postcard::from_bytes(state).map_err(StateError::decode("stop rule state: "))?;
        Ok(())
    }
}
