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
            s.res.neighbour_rebuilds >= 2,
            "the run must rebuild its lists"
        );
        let active = s.res.pairs.hist.iter().filter(|h| h.active).count();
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
            let (st, pl) = (&s.res.state, &s.res.pairs);
            held += (0..pl.len())
                .filter(|&k| {
                    let [ri, rj] = pl.radii[k];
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
