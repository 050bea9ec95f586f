//! The determinism promise: same scene and seed ⇒ bit-identical results for
//! any thread count, on a scene big enough to run the chunked parallel
//! kernels (≥ 10⁴ particles, many chunks).

mod common;
use sinter::io::output::{ParticleExtras, particles_csv};

fn run_bed(n: u64, threads: usize, steps: u64, force_parallel: Option<bool>) -> String {
    run_bed_with(n, threads, steps, force_parallel, "Step")
}

fn run_bed_with(
    n: u64,
    threads: usize,
    steps: u64,
    force_parallel: Option<bool>,
    onset: &str,
) -> String {
    sinter::cli::with_threads(Some(threads), || {
        let on = format!("run.contact_onset={onset}");
        let mut s = common::sim_with(
            &sinter::tools::bench::bed_scene(n, false),
            &["bodies[0].source.speed=2.0", &on],
        );
        if let Some(p) = force_parallel {
            s.res.params.parallel = p;
        }
        s.prime().unwrap();
        for _ in 0..steps {
            s.step().unwrap();
        }
        assert!(
            s.res.diag.neighbour_rebuilds >= 2,
            "the run must rebuild its lists"
        );
        let active = s
            .res
            .contacts
            .pairs
            .hist
            .iter()
            .filter(|h| h.active)
            .count();
        assert!(
            active > n as usize / 50,
            "contacts must exist, got {active}"
        );
        particles_csv(&s.res, &ParticleExtras::default())
    })
    .unwrap()
}

#[test]
fn one_and_two_threads_give_identical_particles_on_1e4_particles() {
    let a = run_bed(10_000, 1, 400, None);
    let b = run_bed(10_000, 2, 400, None);
    assert!(a.lines().count() > 10_000);
    assert!(a == b, "particles.csv differs between 1 and 2 threads");
}

#[test]
fn serial_scatter_and_parallel_gather_agree_bit_for_bit() {
    // The two kernel paths add the same numbers in the same order.
    let a = run_bed(3_000, 2, 300, Some(false));
    let b = run_bed(3_000, 2, 300, Some(true));
    assert!(a == b, "serial and parallel kernels differ");
}

#[test]
fn exact_onset_is_identical_for_any_thread_count_and_either_kernel() {
    // Onset and release windows (pairs still apart get a force) on many chunks.
    let a = run_bed_with(3_000, 1, 300, Some(true), "Exact");
    let b = run_bed_with(3_000, 2, 300, Some(true), "Exact");
    let c = run_bed_with(3_000, 2, 300, Some(false), "Exact");
    assert!(
        a == b,
        "Exact: particles.csv differs between 1 and 2 threads"
    );
    assert!(a == c, "Exact: serial and parallel kernels differ");
    assert!(
        a != run_bed(3_000, 2, 300, Some(true)),
        "Exact must change the run"
    );
}

/// The bed with JKR contacts: (particles.csv, pairs held past touching).
fn run_bed_jkr(n: u64, threads: usize, steps: u64, parallel: bool) -> (String, usize) {
    sinter::cli::with_threads(Some(threads), || {
        let mut s = common::sim_with(
            &sinter::tools::bench::bed_scene(n, false),
            &[
                "bodies[0].source.speed=2.0",
                "materials.glass.normal=Jkr(youngs: 1e7, poisson: 0.2, work_of_adhesion: 0.5)",
                "materials.glass.tangential=Mindlin(mu_s: 0.5)",
            ],
        );
        s.res.params.parallel = parallel;
        s.prime().unwrap();
        let mut held = 0;
        for _ in 0..steps {
            s.step().unwrap();
            let (st, pl) = (&s.res.state, &s.res.contacts.pairs);
            held += (0..pl.len())
                .filter(|&k| {
                    let [ri, rj] = pl.radii_of(k, &st.radius);
                    let d = st.dy[pl.j[k] as usize].pos - st.dy[pl.i[k] as usize].pos;
                    pl.hist[k].active && d.length() > ri + rj
                })
                .count();
        }
        (particles_csv(&s.res, &ParticleExtras::default()), held)
    })
    .unwrap()
}

#[test]
fn held_jkr_contacts_are_identical_for_any_thread_count_and_either_kernel() {
    // Necks held past touching are per-pair history: the same on every path.
    let (a, held) = run_bed_jkr(3_000, 1, 300, true);
    let (b, _) = run_bed_jkr(3_000, 2, 300, true);
    let (c, _) = run_bed_jkr(3_000, 2, 300, false);
    eprintln!("pair-steps held past touching: {held}");
    assert!(
        held > 100,
        "the run must hold necks past touching, got {held}"
    );
    assert!(a == b, "JKR: particles.csv differs between 1 and 2 threads");
    assert!(a == c, "JKR: serial and parallel kernels differ");
}

/// A bonded, rolling, twisting block dropped on a floor with the energy
/// ledger on: every path that sums (contact, wall contact, bonds, kick)
/// with more chunks than threads. (particles.csv, the ledger's numbers.)
fn run_block(threads: usize, parallel: Option<bool>) -> (String, String) {
    let text = r#"(
    run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50), seed: 3, energy_ledger: true),
    materials: { "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                           tangential: Spring(mu_s: 0.5, c_t: 1.16),
                           rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)) },
    effects: [Contact, WallContact, Cohesion, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [(name: "block", material: "glass", contract: 0.05, velocity: (0.3, 0.0, -1.5),
              angular_velocity: (0.0, 40.0, 0.0), bonds: (youngs: Fixed(4e6), limit: Strain(Fixed(0.02))),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 3.0e-3), counts: (12, 10, 8),
                              spacing: 4.8e-3, jitter: 0.02))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
)"#;
    sinter::cli::with_threads(Some(threads), || {
        let mut s = common::sim(text);
        if let Some(p) = parallel {
            s.res.params.parallel = p;
        }
        s.prime().unwrap();
        for _ in 0..600 {
            s.step().unwrap();
        }
        let broken = s.res.bonds.table.intact.iter().filter(|b| !**b).count();
        assert!(broken > 0, "the drop must break bonds");
        assert!(
            s.res
                .contacts
                .wall_pairs
                .hist
                .iter()
                .filter(|h| h.active)
                .count()
                > 20,
            "the block must rest on the floor"
        );
        let l = sinter::engine::ledger::report(&mut s.res);
        (
            particles_csv(&s.res, &ParticleExtras::default()),
            format!("{l:?}"),
        )
    })
    .unwrap()
}

#[test]
fn serial_and_parallel_paths_give_the_same_ledger_bit_for_bit() {
    // The serial kernels sum per chunk in the parallel kernels' order, so
    // which path runs (1 thread: serial) changes no bit of the state or the
    // energy ledger.
    let one = run_block(1, None);
    let two = run_block(2, None);
    assert!(one.0 == two.0, "particles differ between 1 and 2 threads");
    assert_eq!(one.1, two.1, "the ledger differs between 1 and 2 threads");
    let forced_serial = run_block(2, Some(false));
    let forced_parallel = run_block(1, Some(true));
    assert_eq!(one.1, forced_serial.1);
    assert_eq!(one.1, forced_parallel.1);
    assert!(one.0 == forced_serial.0 && one.0 == forced_parallel.0);
}

/// A bed of 3000 (three particle chunks) with the energy ledger on: the
/// chunked gravity pass (its power too) and the displacement test `drift`
/// makes for the neighbour lists give the same bits on either path and
/// any thread count.
fn run_ledger_bed(threads: usize, parallel: Option<bool>) -> (String, String, u64) {
    sinter::cli::with_threads(Some(threads), || {
        let mut s = common::sim_with(
            &sinter::tools::bench::bed_scene(3000, false),
            &["bodies[0].source.speed=2.0", "run.energy_ledger=true"],
        );
        if let Some(p) = parallel {
            s.res.params.parallel = p;
        }
        s.prime().unwrap();
        for _ in 0..300 {
            s.step().unwrap();
        }
        let rebuilds = s.res.diag.neighbour_rebuilds;
        let l = sinter::engine::ledger::report(&mut s.res);
        assert!(l.work_gravity.abs() > 0.0, "gravity must do work");
        (
            particles_csv(&s.res, &ParticleExtras::default()),
            format!("{l:?}"),
            rebuilds,
        )
    })
    .unwrap()
}

#[test]
fn gravity_and_the_rebuild_test_agree_on_every_path() {
    let one = run_ledger_bed(1, None);
    assert!(one.2 >= 3, "the bed must rebuild its lists, got {}", one.2);
    for (threads, parallel) in [(2, Some(true)), (1, Some(true)), (2, Some(false))] {
        let other = run_ledger_bed(threads, parallel);
        assert!(
            one.0 == other.0,
            "particles differ ({threads} threads, parallel {parallel:?})"
        );
        assert_eq!(
            one.1, other.1,
            "ledger differs ({threads} threads, parallel {parallel:?})"
        );
        assert_eq!(
            one.2, other.2,
            "rebuild count differs ({threads} threads, parallel {parallel:?})"
        );
    }
}
