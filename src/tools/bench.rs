//! `sinter bench`: throughput of the step loop on standard workloads.
//!
//! - a granular bed of 10³, 10⁴, 10⁵ glass beads (frictional, damped) falling
//!   and settling onto a floor in a walled box under gravity, on 1 and 2 threads;
//! - a ~90-particle scene where per-step overhead dominates.
//!
//! Numbers are particle-steps per second of the timed window after a warm-up
//! (so the neighbour lists and the contact network exist); results are
//! identical on any thread count, only the time changes.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use serde_json::json;

use crate::engine::sim::{RunOptions, Simulation};

/// Scene text of a settling bed of `n` beads (radius 2.4 mm, the paper's glass).
pub fn bed_scene(n: u64, rolling: bool) -> String {
    let r = 2.4e-3;
    let vol = n as f64 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    // Footprint for a bed about 10 beads deep once settled; loose packing at 25 %.
    let side = (vol / (0.6 * 10.0 * 2.0 * r)).sqrt().max(8.0 * r);
    let height = vol / (0.25 * side * side);
    let roll = if rolling {
        "rolling: Beta(mu_r: 0.1, beta: 0.5), twisting: Beta(mu_t: 0.1, beta: 0.5),"
    } else {
        ""
    };
    format!(
        r#"(
    name: "bench bed {n}",
    run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50), seed: 1, energy_ledger: false),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.5, c_t: 1.16), {roll}),
    }},
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    neighbour: (skin: 0.2),
    bodies: [(name: "bed", material: "glass",
              source: RandomPacking(count: {n}, radius: Fixed({r}), min: (0.0, 0.0, 0.0), max: ({side}, {side}, {height}), speed: 0.05))],
    walls: [
        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
        (name: "x0", point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass"),
        (name: "x1", point: ({side}, 0.0, 0.0), normal: (-1.0, 0.0, 0.0), material: "glass"),
        (name: "y0", point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0), material: "glass"),
        (name: "y1", point: (0.0, {side}, 0.0), normal: (0.0, -1.0, 0.0), material: "glass"),
    ],
)"#
    )
}

/// Load generated scene text (no file involved).
pub fn load_text(text: &str) -> Result<crate::scene::Loaded, crate::engine::error::SceneError> {
    crate::scene::load_str(Path::new("<generated>.ron"), text, &[])
}

/// Time `steps` steps after `warmup` steps; returns (seconds, per-system seconds).
pub fn time_steps(sim: &mut Simulation, warmup: u64, steps: u64) -> (f64, Vec<(String, f64)>) {
    for _ in 0..warmup {
        sim.step().expect("benchmark scene runs");
    }
    let before = sim.res.diag.timers.nanos.clone();
    let t0 = Instant::now();
    for _ in 0..steps {
        sim.step().expect("benchmark scene runs");
    }
    let secs = t0.elapsed().as_secs_f64();
    let per = sim
        .res
        .diag
        .timers
        .names
        .iter()
        .zip(sim.res.diag.timers.nanos.iter().zip(&before))
        .map(|(n, (a, b))| (n.to_string(), (a - b) as f64 * 1e-9))
        .collect();
    (secs, per)
}

pub fn main(quick: bool, json_out: Option<&Path>) -> ExitCode {
    let sizes: &[u64] = if quick {
        &[1_000, 10_000]
    } else {
        &[1_000, 10_000, 100_000]
    };
    let mut rows = Vec::new();
    println!(
        "{:<28} {:>8} {:>10} {:>14} {:>12}",
        "workload", "threads", "steps", "part-steps/s", "steps/s"
    );
    for &n in sizes {
        for threads in [1usize, 2] {
            let steps = if quick {
                200
            } else {
                (2_000_000 / n).clamp(100, 2000)
            };
            let warm = steps / 2;
            let r = crate::engine::threads::with_threads(Some(threads), || {
                let loaded = load_text(&bed_scene(n, false)).expect("bench scene is valid");
                let mut sim =
                    Simulation::new(loaded, &RunOptions::default()).expect("bench scene builds");
                let (secs, per) = time_steps(&mut sim, warm, steps);
                (secs, per, sim.res.state.len())
            })
            .expect("thread pool");
            let (secs, per, np) = r;
            let ps = np as f64 * steps as f64 / secs;
            println!(
                "{:<28} {:>8} {:>10} {:>14.3e} {:>12.1}",
                format!("bed {n}"),
                threads,
                steps,
                ps,
                steps as f64 / secs
            );
            rows.push(json!({"workload": format!("bed_{n}"), "particles": np, "threads": threads, "steps": steps,
                "seconds": secs, "particle_steps_per_s": ps, "systems": per}));
        }
    }
    if let Some(p) = json_out {
        let text = serde_json::to_string_pretty(&json!({"results": rows})).expect("json");
        if let Err(e) = crate::io::output::atomic_write(p, text.as_bytes()) {
            eprintln!("error: {}: {e}", p.display());
            return ExitCode::from(4);
        }
    }
    ExitCode::SUCCESS
}
