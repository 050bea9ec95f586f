//! A fixed amount of stepping on a standard workload, for instruction counts
//! that do not depend on how busy the machine is:
//!
//! ```sh
//! RUSTFLAGS= CARGO_TARGET_DIR=target/generic cargo build --release --example step_bench
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*measured_steps*' \
//!     target/generic/release/examples/step_bench bed 1000 2000 200
//! ```
//!
//! (`RUSTFLAGS=` drops `.cargo/config.toml`'s `target-cpu=native`:
//! valgrind cannot run AVX-512 code. The counts are then those of generic
//! x86-64 code; the bits are the same.)
//!
//! Workloads: `bed N WARMUP STEPS` (the `sinter bench` settling bed of N
//! beads: WARMUP steps to build the contact network, then STEPS measured) and
//! `impact WARMUP STEPS` (scenes/impact78.ron at its fine step), and
//! `scene PATH WARMUP STEPS` (any scene file), and
//! `lattice N WARMUP STEPS` (N touching beads on a jittered cubic lattice:
//! a dense contact network from the first step, the contact kernel's case). Prints the
//! wall time of the measured steps too. Trailing words: `exact` runs the
//! workload with `run.contact_onset: Exact` (the default), `step` with
//! `Step`; `serial` forces the serial
//! kernels (`parallel` the parallel ones, whatever the scene's size), whose work stays on the calling thread, where callgrind's
//! `--toggle-collect` counts it (rayon's workers are not counted).
use std::time::Instant;

use sinter::engine::sim::Simulation;

#[inline(never)]
fn measured_steps(sim: &mut Simulation, steps: u64) {
    for _ in 0..steps {
        sim.step().expect("benchmark scene runs");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: usize, d: u64| args.get(k).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (mut sim, warmup, steps) = match args.get(1).map(String::as_str) {
        Some("impact") => {
            let loaded = sinter::scene::load(
                std::path::Path::new("scenes/impact78.ron"),
                &["run.dt=Auto(steps_per_collision: 50)".to_string()],
            )
            .expect("scene loads");
            let sim = Simulation::new(loaded, &Default::default()).expect("scene builds");
            (sim, arg(2, 200), arg(3, 2000))
        }
        Some("scene") => {
            // Any scene file, e.g. the settled beds bench/compare.py writes
            // (WORK/bedN/sinter.ron): the workload of the LAMMPS comparison.
            let path = args.get(2).expect("scene PATH WARMUP STEPS");
            let loaded = sinter::scene::load(std::path::Path::new(path), &[]).expect("scene loads");
            let sim = Simulation::new(loaded, &Default::default()).expect("scene builds");
            (sim, arg(3, 10), arg(4, 100))
        }
        Some("lattice") => {
            // A dense contact network from the first step: a jittered cubic
            // lattice of touching beads (~6 contacts each), frictional and damped.
            let side = (arg(2, 1000) as f64).cbrt().round() as u64;
            let text = format!(
                r#"(
    run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50), seed: 1, energy_ledger: false),
    materials: {{ "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                            tangential: Spring(mu_s: 0.5, c_t: 1.16)) }},
    effects: [Contact],
    bodies: [(name: "block", material: "glass",
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 0.0), counts: ({side}, {side}, {side}),
                              spacing: 4.78e-3, jitter: 0.01))],
)"#
            );
            let loaded = sinter::tools::bench::load_text(&text).expect("lattice loads");
            let sim = Simulation::new(loaded, &Default::default()).expect("lattice builds");
            (sim, arg(3, 10), arg(4, 100))
        }
        _ => {
            let n = arg(2, 1000);
            let text = sinter::tools::bench::bed_scene(n, false);
            let loaded = sinter::tools::bench::load_text(&text).expect("bed loads");
            let sim = Simulation::new(loaded, &Default::default()).expect("bed builds");
            (sim, arg(3, 2000), arg(4, 200))
        }
    };
    if args[1..].iter().any(|a| a == "exact") {
        sim.res.params.exact_onset = true;
    }
    if args[1..].iter().any(|a| a == "step") {
        sim.res.params.exact_onset = false;
    }
    if args[1..].iter().any(|a| a == "noledger") {
        sim.res.params.energy_ledger = false;
    }
    if args[1..].iter().any(|a| a == "serial") {
        sim.res.params.parallel = false;
    }
    if args[1..].iter().any(|a| a == "parallel") {
        sim.res.params.parallel = true;
    }
    sim.prime().expect("primes");
    warm_up(&mut sim, warmup);
    let t0 = Instant::now();
    measured_steps(&mut sim, steps);
    let s = t0.elapsed().as_secs_f64();
    let n = sim.res.state.len();
    let touching = sim
        .res
        .contacts
        .pairs
        .hist
        .iter()
        .filter(|h| h.active)
        .count();
    println!(
        "{n} particles, {} pairs ({touching} touching), {steps} steps in {s:.4} s: {:.3e} particle-steps/s",
        sim.res.contacts.pairs.len(),
        (n as f64 * steps as f64) / s
    );
}

#[inline(never)]
fn warm_up(sim: &mut Simulation, steps: u64) {
    for _ in 0..steps {
        sim.step().expect("benchmark scene runs");
    }
}
