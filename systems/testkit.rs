//! Test helpers for systems run on their own, between the engine's drift
//! and kick (no schedule, no scene).

use crate::engine::resources::Resources;
use crate::engine::schedule::System;
use crate::systems::{drift::Drift, kick::Kick};

/// Prime, then `n` steps of drift → `sys` → kick, calling `each` after every step.
pub fn run_between_drift_and_kick(
    world: &mut hecs::World,
    res: &mut Resources,
    sys: &mut dyn System,
    n: usize,
    mut each: impl FnMut(&Resources),
) {
    let h = res.clock.h;
    res.clock.priming = true;
    res.clock.h = 0.0;
    Drift.run(world, res).unwrap();
    sys.run(world, res).unwrap();
    Kick::default().run(world, res).unwrap();
    res.clock.priming = false;
    res.clock.h = h;
    for _ in 0..n {
        Drift.run(world, res).unwrap();
        sys.run(world, res).unwrap();
        Kick::default().run(world, res).unwrap();
        each(res);
    }
}
