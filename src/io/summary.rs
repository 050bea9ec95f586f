//! `summary.json`: provenance, what ran, how long each system took, the
//! energy ledger, the guards, and how the run ended.

use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use crate::engine::sim::Simulation;

/// The git commit sinter was built from (set by build.rs; "unknown" outside a checkout).
pub const GIT_COMMIT: &str = env!("SINTER_GIT_COMMIT");

pub fn content_hash(text: &str) -> String {
    let d = Sha256::digest(text.as_bytes());
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Build the summary document.
pub fn summary(sim: &mut Simulation, status: &str, threads: usize) -> Value {
    let res = &mut sim.res;
    let ledger = if res.params.energy_ledger {
        crate::engine::ledger::report(res)
    } else {
        Default::default()
    };
    let mut systems = Vec::new();
    for (k, name) in res.diag.timers.names.iter().enumerate() {
        systems.push(json!({"name": name, "seconds": res.diag.timers.nanos[k] as f64 * 1e-9}));
    }
    let mut energy = serde_json::Map::new();
    for (n, v) in ledger.columns() {
        energy.insert(n.to_string(), json!(v));
    }
    energy.insert("scale".into(), json!(ledger.scale));
    energy.insert("energy_in_play".into(), json!(ledger.energy_in_play));
    let src = &sim.loaded.source;
    let walls = &res.walls.name;
    // Walls appear in id pairs as `u64::MAX - w`: name them instead.
    let pair_ids = [res.diag.guards.max_ids.0, res.diag.guards.max_ids.1].map(|id| {
        match crate::engine::error::wall_of(id) {
            Some(_) => json!(crate::engine::error::describe_id(id, walls)),
            None => json!(id),
        }
    });
    let max_pair_words = crate::engine::error::describe_ids(
        &[res.diag.guards.max_ids.0, res.diag.guards.max_ids.1],
        walls,
    );
    let ended_by = match &sim.loaded.scene.run.stop_when {
        Some(rule) if res.flags.stop_requested => {
            json!(format!("run.stop_when: {}", stop_rule_name(rule)))
        }
        _ => Value::Null,
    };
    let projectiles = res.state.projectile.iter().filter(|p| **p).count();
    let intact = res.bonds.table.intact.iter().filter(|b| **b).count();
    let mut out = json!({
        "status": status,
        "provenance": {
            "scene": src.path.display().to_string(),
            "scene_sha256": content_hash(&src.text),
            "overrides": src.sets,
            "sinter_version": env!("CARGO_PKG_VERSION"),
            "git_commit": GIT_COMMIT,
            "seed": sim.loaded.scene.run.seed,
            "threads": threads,
            "dt": res.params.dt,
        },
        "name": sim.loaded.scene.name,
        "steps": res.clock.step,
        "stopped_early_by": ended_by,
        "simulated_time": res.clock.time,
        "wall_seconds": sim.wall_seconds,
        "steps_per_second": if sim.wall_seconds > 0.0 { res.clock.step as f64 / sim.wall_seconds } else { 0.0 },
        "particles": res.state.len(),
        "projectiles": projectiles,
        "bonds": {"total": res.bonds.table.len(), "intact": intact, "broken": res.bonds.breaks.len()},
        "neighbour_rebuilds": res.diag.neighbour_rebuilds,
        "energy_ledger": res.params.energy_ledger,
        "fine_steps": sim.fine_steps,
        "coarse_steps": sim.coarse_steps,
        "systems": systems,
        // Null without the ledger (a sweep below `keep: all` runs without
        // it): zeros would read as a run that moved no energy.
        "energy": if res.params.energy_ledger { Value::Object(energy) } else { Value::Null },
        "guards": {
            "warn_fraction": res.params.guards.warn,
            "severe_fraction": res.params.guards.severe,
            "stop_fraction": res.params.guards.stop,
            "warn_events": res.diag.guards.warn_events,
            "severe_events": res.diag.guards.severe_events,
            "max_overlap_fraction": res.diag.guards.max_fraction,
            "max_overlap_step": res.diag.guards.max_at_step,
            "max_overlap_pair": pair_ids,
            "max_overlap_between": if res.diag.guards.max_fraction > 0.0 { json!(max_pair_words) } else { Value::Null },
        },
        "time_step": serde_json::to_value(&sim.dt).unwrap_or(Value::Null),
        "fragments": res.fragments.as_ref().map(|f| json!({
            "step": f.step,
            "count": f.summary.fragment_count,
            "largest_remnant_fraction": f.summary.largest_fraction,
            "single_particle_fragments": f.summary.single_particle_count,
            "sum_squared_fractions": f.summary.sum_squared_fractions,
        })),
    });
    // Systems that measure something of their own (spin_up, self_gravity)
    // add it under their name; absent systems add nothing.
    if let Value::Object(m) = &mut out {
        for (name, v) in sim.schedule.summaries() {
            // A registry name equal to a top-level key would silently
            // replace it; registry names are fixed at compile time.
            debug_assert!(!m.contains_key(name), "summary key {name} taken");
            m.insert(name.to_string(), v);
        }
    }
    out
}

/// The variant name of a stop rule, for messages.
pub fn stop_rule_name(rule: &crate::scene::schema::StopRule) -> &'static str {
    match rule {
        crate::scene::schema::StopRule::FragmentsSeparated { .. } => "FragmentsSeparated",
        crate::scene::schema::StopRule::WallForceDrop { .. } => "WallForceDrop",
    }
}
