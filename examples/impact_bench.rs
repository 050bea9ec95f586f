//! Times the whole impact78 run (`scenes/impact78.ron`, run from the crate
//! root) with no output directory, so the snapshots' fsyncs stay out of the
//! number: `cargo run --release --example impact_bench [repetitions]`.
//! Prints the best of the repetitions. `DIAG=1` first reports the average
//! pair-list, contact and friction-order counts per step.
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut best = f64::INFINITY;
    let mut steps = 0;
    for _ in 0..reps {
        let loaded = sinter::scene::load(std::path::Path::new("scenes/impact78.ron"), &[]).unwrap();
        let mut sim = sinter::engine::sim::Simulation::new(loaded, &Default::default()).unwrap();
        sim.prime().unwrap();
        let t0 = Instant::now();
        if std::env::var("DIAG").is_ok() {
            let mut tot = 0usize;
            let mut touch = 0usize;
            let mut n = 0usize;
            let mut fr = 0usize;
            while !sim.finished() && !sim.res.flags.stop_requested {
                sim.step().unwrap();
                n += 1;
                tot += sim.res.contacts.pairs.i.len();
                touch += sim
                    .res
                    .contacts
                    .pairs
                    .hist
                    .iter()
                    .filter(|h| h.active)
                    .count();
                fr += sim
                    .res
                    .contacts
                    .pairs
                    .friction
                    .iter()
                    .filter(|o| o.roll_cap > 0.0 || o.twist_cap > 0.0)
                    .count();
            }
            println!(
                "avg pairs {} touching {} friction {}",
                tot / n,
                touch / n,
                fr / n
            );
        }
        sim.run(|_| {}).unwrap();
        let s = t0.elapsed().as_secs_f64();
        steps = sim.res.clock.step;
        best = best.min(s);
    }
    println!(
        "steps {steps} best {:.4} s  {:.0} steps/s  {:.2} us/step",
        best,
        steps as f64 / best,
        best / steps as f64 * 1e6
    );
}
