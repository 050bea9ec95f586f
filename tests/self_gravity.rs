//! Self-gravity: a Kepler orbit against its closed form, the tree against
//! the direct sum, determinism across thread counts and through a
//! checkpoint, the ledger's potential-energy column, the time-step row and
//! the input checks.

mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinter-sg-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two bodies (0.6 and 0.4 kg, G = 1) on an orbit of semi-major axis 1 and
/// eccentricity 0.5, started at apocentre with the centre of mass at rest at the origin.
fn kepler(duration: &str, dt: &str, gravity: &str) -> String {
    let (m1, m2, a, e) = (0.6, 0.4, 1.0, 0.5);
    let ra: f64 = a * (1.0 + e);
    let v: f64 = ((m1 + m2) * (1.0 - e) / (a * (1.0 + e))).sqrt();
    format!(
        r#"(
    name: "kepler",
    run: (duration: {duration}, dt: {dt}),
    materials: {{"rock": (density: 1000.0, normal: Linear(k_n: 1.0))}},
    effects: [{gravity}],
    bodies: [(name: "pair", material: "rock", source: Spheres([
        (position: ({x1:e}, 0.0, 0.0), radius: 0.01, mass: {m1}, velocity: (0.0, {v1:e}, 0.0)),
        (position: ({x2:e}, 0.0, 0.0), radius: 0.01, mass: {m2}, velocity: (0.0, {v2:e}, 0.0)),
    ]))],
)"#,
        x1 = -m2 * ra,
        x2 = m1 * ra,
        v1 = -m2 * v,
        v2 = m1 * v,
    )
}

const TREE: &str = "SelfGravity(theta: 0.5, softening: 0.0, g_const: 1.0)";

fn angular_momentum(sim: &sinter::engine::sim::Simulation) -> DVec3 {
    let st = &sim.res.state;
    (0..st.len())
        .map(|k| st.dy[k].pos.cross(st.dy[k].vel) * st.mass[k])
        .sum()
}

#[test]
fn a_kepler_orbit_keeps_its_period_energy_and_angular_momentum_over_100_orbits() {
    let period = 2.0 * PI; // 2π √(a³ / (G (m₁ + m₂))) with a = G = m₁ + m₂ = 1
    let orbits = 100;
    let mut sim = common::sim(&kepler(
        &format!("Time({})", (orbits as f64 + 0.25) * period),
        "Fixed(1e-3)",
        TREE,
    ));
    sim.prime().unwrap();
    let e0 = sinter::engine::ledger::report(&mut sim.res);
    let energy0 = e0.total();
    assert!(e0.potential_gravity < 0.0);
    // W = −G m₁ m₂ / r at apocentre r = 1.5.
    assert!(
        (e0.potential_gravity + 0.24 / 1.5).abs() < 1e-15,
        "{}",
        e0.potential_gravity
    );
    let l0 = angular_momentum(&sim);
    let rel = |s: &sinter::engine::sim::Simulation| {
        let st = &s.res.state;
        st.dy[1].pos - st.dy[0].pos
    };
    // Crossings of the apocentre direction (+x), counter-clockwise, interpolated in time.
    let mut crossings = Vec::new();
    let mut prev = rel(&sim);
    let (mut worst_e, mut worst_l) = (0.0f64, 0.0f64);
    while !sim.finished() {
        let t0 = sim.res.clock.time;
        sim.step().unwrap();
        let d = rel(&sim);
        if prev.y < 0.0 && d.y >= 0.0 && d.x > 0.0 {
            let f = -prev.y / (d.y - prev.y);
            crossings.push(t0 + f * (sim.res.clock.time - t0));
        }
        prev = d;
        if sim.res.clock.step.is_multiple_of(997) {
            let l = sinter::engine::ledger::report(&mut sim.res);
            worst_e = worst_e.max(((l.total() - energy0) / energy0).abs());
            worst_l = worst_l.max((angular_momentum(&sim) - l0).length() / l0.length());
        }
    }
    assert_eq!(crossings.len(), orbits, "{crossings:?}");
    let measured = crossings[orbits - 1] / orbits as f64;
    println!(
        "period {measured:.9} vs {period:.9} ({:.2e}); worst |ΔE/E| {worst_e:.2e}; worst |ΔL|/L {worst_l:.2e}",
        (measured - period) / period
    );
    assert!(
        ((measured - period) / period).abs() < 2e-6,
        "period {measured} vs {period}"
    );
    assert!(worst_e < 1e-5, "energy drift {worst_e:e}");
    assert!(worst_l < 1e-12, "angular momentum drift {worst_l:e}");
    let l = sinter::engine::ledger::report(&mut sim.res);
    assert!(l.relative_residual.abs() < 1e-5, "{l:?}");
}

#[test]
fn auto_dt_resolves_the_dynamical_time_and_check_prints_the_row() {
    // R = 0.9 + 0.01 (largest extent from the centre of mass), M = G = 1.
    let sim = common::sim(&kepler("Time(10.0)", "Auto(steps_per_collision: 50)", TREE));
    let tau = 0.91f64.powf(1.5);
    assert!(
        (sim.res.params.dt - tau / 50.0).abs() < 1e-15,
        "{}",
        sim.res.params.dt
    );
    let d = tmp("check");
    let p = d.join("kepler.ron");
    // A coarse fixed step only warns.
    std::fs::write(&p, kepler("Time(10.0)", "Fixed(0.1)", TREE)).unwrap();
    let o = Command::new(exe()).arg("check").arg(&p).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("self-gravity τ_dyn"), "{out}");
    assert!(out.contains("8.7 steps per dynamical time"), "{out}");
    assert!(!out.contains("the step adapts"), "{out}");
    assert!(
        out.contains("schedule: drift → self_gravity → kick → output"),
        "{out}"
    );
    // With Auto the table says the step adapts, and with which η.
    let with = |extra: &str| {
        let g = format!("SelfGravity(theta: 0.5, softening: 0.0, g_const: 1.0{extra})");
        std::fs::write(
            &p,
            kepler("Time(10.0)", "Auto(steps_per_collision: 50)", &g),
        )
        .unwrap();
        let o = Command::new(exe()).arg("check").arg(&p).output().unwrap();
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let out = with("");
    assert!(
        out.contains("the step adapts") && out.contains("η = 0.1"),
        "{out}"
    );
    assert!(
        out.contains("at the Auto step (more where the step adapts)"),
        "{out}"
    );
    assert!(with(", eta: 0.3").contains("η = 0.3"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_ledger_and_summary_carry_the_potential_energy() {
    let d = tmp("ledger");
    let p = d.join("kepler.ron");
    std::fs::write(&p, kepler("Time(63.0)", "Fixed(1e-3)", TREE)).unwrap();
    let out = d.join("out");
    let o = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let e = &s["energy"];
    let w = e["potential_gravity"].as_f64().unwrap();
    let k = e["kinetic_translational"].as_f64().unwrap();
    assert!(w < 0.0 && k > 0.0);
    // The total is conserved: kinetic + potential = the initial total.
    let init = e["initial_total"].as_f64().unwrap();
    assert!(
        (init - (-0.24 / 1.5 + 0.5 * 0.24 * (1.0f64 / 3.0))).abs() < 1e-12,
        "{init}"
    );
    assert!(((k + w - init) / init).abs() < 1e-6);
    assert!(e["relative_residual"].as_f64().unwrap().abs() < 1e-6);
    let csv = std::fs::read_to_string(out.join("energy.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("potential_gravity"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Seeded points: a dense core and a sparse halo, as scene `Spheres`.
fn cloud(n: usize, seed: u64) -> Vec<(DVec3, f64)> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let s = if i % 4 == 0 { 0.2 } else { 1.0 };
            let p = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ) * s;
            (p, 1.0 + (i % 3) as f64)
        })
        .collect()
}

fn cloud_scene(n: usize, gravity: &str) -> String {
    let spheres: String = cloud(n, 3)
        .iter()
        .map(|(p, m)| {
            format!(
                "(position: ({:e}, {:e}, {:e}), radius: 1e-3, mass: {m}),\n",
                p.x, p.y, p.z
            )
        })
        .collect();
    format!(
        r#"(
    run: (duration: Steps(10), dt: Fixed(1e-3)),
    materials: {{"rock": (density: 1000.0, normal: Linear(k_n: 1.0))}},
    effects: [{gravity}],
    bodies: [(material: "rock", source: Spheres([{spheres}]))],
)"#
    )
}

#[test]
fn the_tree_agrees_with_the_direct_sum() {
    let n = 1500;
    let forces = |g: &str| {
        let mut sim = common::sim(&cloud_scene(n, g));
        sim.prime().unwrap();
        let l = sinter::engine::ledger::report(&mut sim.res);
        let f: Vec<DVec3> = sim.res.state.dy.iter().map(|d| d.force).collect();
        (f, l.potential_gravity)
    };
    let (exact, w_exact) = forces("SelfGravity(method: Direct, softening: 0.01, g_const: 1.0)");
    let mut last = f64::INFINITY;
    // Quadrupole order: the error falls at least as θ³.
    for theta in [1.0f64, 0.8, 0.5, 0.3] {
        let (tree, w) = forces(&format!(
            "SelfGravity(theta: {theta}, softening: 0.01, g_const: 1.0)"
        ));
        let mut err: Vec<f64> = tree
            .iter()
            .zip(&exact)
            .map(|(a, b)| (*a - *b).length() / b.length())
            .collect();
        err.sort_by(f64::total_cmp);
        let (med, p99) = (err[n / 2], err[n * 99 / 100]);
        println!(
            "θ {theta}: median {med:.2e}, p99 {p99:.2e}, ΔW/W {:.2e}",
            (w - w_exact) / w_exact
        );
        let t3 = theta.powi(3);
        assert!(
            med < 1e-2 * t3 && p99 < 5e-2 * t3,
            "θ {theta}: median {med:e}, p99 {p99:e}"
        );
        assert!(med < last, "θ {theta}: median {med:e} not below {last:e}");
        last = med;
        assert!(
            ((w - w_exact) / w_exact).abs() < 1e-3 * t3,
            "θ {theta}: W {w} vs {w_exact}"
        );
    }
}

/// A cubic-lattice ball of spheres of radius `r` (touching neighbours), in
/// scaled lab units: ρ = 2000 kg/m³ with G raised so the ball's dynamical
/// time is ~100 collision times.
fn ball(radius_in_r: f64, r: f64) -> String {
    let n = radius_in_r.ceil() as i64;
    let mut s = String::new();
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let p = DVec3::new(i as f64, j as f64, k as f64) * (2.0 * r);
                if p.length() <= radius_in_r * 2.0 * r {
                    s += &format!(
                        "(position: ({:e}, {:e}, {:e}), radius: {r:e}),\n",
                        p.x, p.y, p.z
                    );
                }
            }
        }
    }
    s
}

fn pile_scene(extra_effects: &str, duration: u64, checkpoint: Option<u64>) -> String {
    let ck = checkpoint.map_or(String::new(), |c| {
        format!("checkpoint_every: Steps({c}), output_interval: Steps(500),")
    });
    format!(
        r#"(
    run: (duration: Steps({duration}), dt: Auto(steps_per_collision: 30), log_interval: Steps(50), {ck}),
    materials: {{"rock": (density: 2000.0, normal: Linear(k_n: 2e3), damping: Restitution(0.5),
                          tangential: Spring(mu_s: 0.5))}},
    effects: [Contact, Cohesion, SelfGravity(theta: 0.5, softening: 0.0, g_const: 5e-3){extra_effects}],
    bodies: [(name: "pile", material: "rock", contract: 0.02,
              bonds: (youngs: Fixed(2e4), limit: Stress(Fixed(3e2))),
              source: Spheres([{}]))],
)"#,
        ball(4.5, 0.05)
    )
}

#[test]
fn results_are_bit_identical_on_one_and_two_threads() {
    let text = pile_scene(", SpinUp(rate: 0.5)", 300, None);
    let run = |threads: usize| {
        sinter::cli::with_threads(Some(threads), || {
            let mut sim = common::sim(&text);
            for _ in 0..300 {
                sim.step().unwrap();
            }
            assert!(
                sim.res.state.len() >= 256,
                "the parallel walk needs ≥ 256 particles"
            );
            let l = sinter::engine::ledger::report(&mut sim.res);
            let st: Vec<[u64; 6]> = sim
                .res
                .state
                .dy
                .iter()
                .map(|d| {
                    let (p, v) = (d.pos.to_array(), d.vel.to_array());
                    [p[0], p[1], p[2], v[0], v[1], v[2]].map(f64::to_bits)
                })
                .collect();
            (st, l.total().to_bits(), l.potential_gravity)
        })
        .unwrap()
    };
    let one = run(1);
    let two = run(2);
    assert!(one.2 < 0.0);
    assert!(one == two, "1 and 2 threads differ");
}

#[test]
fn a_resumed_spin_up_run_is_bit_identical() {
    let d = tmp("ck");
    let p = d.join("pile.ron");
    std::fs::write(
        &p,
        pile_scene(
            ", SpinUp(rate: 2.0, stop_at_shed: 0.5), FragmentLabel(link: Bound())",
            2000,
            Some(1000),
        ),
    )
    .unwrap();
    let full = d.join("full");
    let o = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&full)
        .arg(&p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Stop after the checkpoint at step 1000 and resume from it.
    let part = d.join("part");
    let loaded = sinter::scene::load(&p, &[]).unwrap();
    let mut sim = sinter::engine::sim::Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(part.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    sim.end_step = 1000;
    sim.run(|_| {}).unwrap();
    drop(sim);
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(part.join("checkpoint.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "particles.csv",
        "energy.csv",
        "fragments.csv",
        "particles-000003.csv",
    ] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(part.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    let summary = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&full), summary(&part));
    assert_eq!(a["spin_up"], b["spin_up"]);
    assert!(
        a["spin_up"]["omega"].as_f64().unwrap() > 0.0,
        "{}",
        a["spin_up"]
    );
    assert_eq!(a["energy"], b["energy"]);
    let _ = std::fs::remove_dir_all(&d);
}

fn check_error(gravity: &str) -> String {
    let d = tmp("bad");
    let p = d.join("bad.ron");
    std::fs::write(&p, kepler("Time(1.0)", "Fixed(1e-3)", gravity)).unwrap();
    let o = Command::new(exe()).arg("check").arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{gravity}");
    let _ = std::fs::remove_dir_all(&d);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_self_gravity_specs_are_located_errors() {
    let e = check_error("SelfGravity(theta: 1.5, softening: 0.0, g_const: 1.0)");
    assert!(e.contains("bad.ron:") && e.contains("effects[0]"), "{e}");
    assert!(e.contains("`theta` must be in (0, 1], got 1.5"), "{e}");
    let e = check_error("SelfGravity(method: Direct, theta: 0.5, softening: 0.0)");
    assert!(e.contains("`theta` applies to `method: Tree` only"), "{e}");
    let e = check_error("SelfGravity(theta: 0.5, softening: -1.0)");
    assert!(
        e.contains("`softening` must be a finite length ≥ 0 m"),
        "{e}"
    );
    let e = check_error("SelfGravity(theta: 0.5)");
    assert!(e.contains("softening"), "{e}");
    let e = check_error("SelfGravity(theta: 0.5, softening: 0.0, g: 1.0)");
    assert!(e.contains("`g`") && e.contains("g_const"), "{e}");
    let e = check_error("SelfGravity(theta: 0.5, softening: 0.0), SpinUp(rate: -1.0)");
    assert!(
        e.contains("effects[1]") && e.contains("`rate` must be"),
        "{e}"
    );
    let e = check_error("SelfGravity(theta: 0.5, softening: 0.0, g_const: 1.0, eta: 0.1)");
    assert!(
        e.contains("effects[0]") && e.contains("`run.dt: Fixed` never changes it"),
        "{e}"
    );
    let e = check_error("SelfGravity(theta: 0.5, softening: 0.0, g_const: 1.0, eta: 2.0)");
    assert!(e.contains("`eta` must be in (0, 1], got 2"), "{e}");
    let e = check_error("FragmentLabel(link: Bound())");
    assert!(e.contains("`link: Bound` needs G"), "{e}");
}

/// A simple-cubic lattice of touching spheres (radius ½, spacing 1) cut to
/// the lattice points within `rc` of the origin: (positions, the radius R
/// of the ball of the same bulk volume, N × 1).
fn lattice_ball(rc: f64) -> (Vec<DVec3>, f64) {
    let n = rc.ceil() as i64;
    let mut pos = Vec::new();
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let p = DVec3::new(i as f64, j as f64, k as f64);
                if p.length() <= rc {
                    pos.push(p);
                }
            }
        }
    }
    let r = (3.0 * pos.len() as f64 / (4.0 * PI)).cbrt();
    (pos, r)
}

/// The pair-sum potential energy of a lattice ball of unit masses (G = 1)
/// against −3 G M² / (5 R), for each cut radius: (N, W_pairs / W_ball − 1,
/// (W_pairs + N W_self) / W_ball − 1) with W_self = −(3/5) G m² / s the
/// self-energy of one uniform sphere of radius s = ½.
fn ball_energies(cuts: &[f64], theta: Option<f64>) -> Vec<(usize, f64, f64)> {
    use sinter::laws::gravity::{Kernel, Octree, direct, uniform_ball_energy};
    cuts.iter()
        .map(|&rc| {
            let (pos, r) = lattice_ball(rc);
            let n = pos.len();
            let mass = vec![1.0; n];
            let k = Kernel::new(1.0, 0.0);
            let f = match theta {
                None => direct(&pos, &mass, k, true).unwrap(),
                Some(t) => {
                    let mut tree = Octree::new();
                    tree.build(&pos, &mass, t).unwrap();
                    tree.field(k, true)
                }
            };
            let w = f.potential_energy(&mass);
            let ball = uniform_ball_energy(1.0, n as f64, r);
            let own = -0.6 * n as f64 / 0.5;
            (n, w / ball - 1.0, (w + own) / ball - 1.0)
        })
        .collect()
}

#[test]
fn the_self_energy_of_a_ball_of_spheres_converges_to_3gm2_over_5r_as_n_to_the_minus_two_thirds() {
    let rows = ball_energies(&[4.0, 6.0, 8.0, 10.0], None);
    println!("{rows:?}");
    for &(n, e, _) in &rows {
        // The pair sum leaves out each sphere's own energy: |W_pairs| < |W_ball|.
        assert!(e < 0.0, "N {n}: {e:e}");
    }
    // Slope of log|error| against log N.
    let (a, b) = (rows[0], rows[rows.len() - 1]);
    let slope = (b.1.abs() / a.1.abs()).ln() / (b.0 as f64 / a.0 as f64).ln();
    assert!(
        (slope + 2.0 / 3.0).abs() < 0.1,
        "slope {slope}, rows {rows:?}"
    );
    // Adding the spheres' self-energies back leaves a smaller error.
    assert!(b.2.abs() < b.1.abs(), "{b:?}");
}

/// `cargo test --release --test self_gravity -- --ignored --nocapture verify_self_energy`
#[test]
#[ignore = "documented run (docs/verification.md §12)"]
fn verify_self_energy_of_a_ball() {
    let cuts = [3.0, 5.0, 8.0, 13.0, 20.0, 30.0];
    let rows = ball_energies(&cuts, Some(0.2));
    println!("| N | W_pairs/W_ball − 1 | × N^(2/3) | (W_pairs + N W_self)/W_ball − 1 |");
    println!("|---|---|---|---|");
    for &(n, e, c) in &rows {
        println!(
            "| {n} | {e:.3e} | {:.3} | {c:.3e} |",
            e * (n as f64).powf(2.0 / 3.0)
        );
    }
    let (a, b) = (rows[1], rows[rows.len() - 1]);
    let slope = (b.1.abs() / a.1.abs()).ln() / (b.0 as f64 / a.0 as f64).ln();
    println!("slope of log|W_pairs/W_ball − 1| against log N: {slope:.3}");
    assert!((slope + 2.0 / 3.0).abs() < 0.05, "slope {slope}");
}

/// A cold collapse: `n` particles of equal mass at rest, uniform in a unit
/// ball (M = G = 1), no contacts, softening `eps`, run for `t_ffs` free-fall
/// times t_ff = (π/2) √(R³ / (2 G M)) with the given `dt` and `gravity`
/// options (appended to `SelfGravity(…)`).
fn collapse_scene(n: usize, eps: f64, t_ffs: f64, dt: &str, extra: &str) -> String {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut spheres = String::new();
    let mut count = 0;
    while count < n {
        let p = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if p.length() <= 1.0 {
            spheres += &format!(
                "(position: ({:e}, {:e}, {:e}), radius: 1e-4, mass: {:e}),\n",
                p.x,
                p.y,
                p.z,
                1.0 / n as f64
            );
            count += 1;
        }
    }
    format!(
        r#"(
    run: (duration: Time({}), dt: {dt}),
    materials: {{"dust": (density: 1000.0, normal: Linear(k_n: 1.0))}},
    effects: [SelfGravity(softening: {eps:e}, g_const: 1.0{extra})],
    bodies: [(material: "dust", source: Spheres([{spheres}]))],
)"#,
        t_ffs * T_FF
    )
}

/// (π/2) √(R³ / (2 G M)) with R = G = M = 1.
const T_FF: f64 = PI / 2.0 * std::f64::consts::FRAC_1_SQRT_2;

/// What a collapse run measured.
#[derive(Debug)]
struct Collapse {
    /// The Auto (or fixed) step.
    dt: f64,
    steps: u64,
    /// Worst |ΔE/E₀| over every step.
    worst: f64,
    w0: f64,
    /// Deepest potential energy and when.
    w_min: f64,
    t_min: f64,
    /// The step taken at the deepest W.
    h_at_min: f64,
    shortest: f64,
    residual: f64,
    virial: f64,
    wall: f64,
}

fn run_collapse(sim: &mut sinter::engine::sim::Simulation) -> Collapse {
    sim.prime().unwrap();
    let l0 = sinter::engine::ledger::report(&mut sim.res);
    let (mut w_min, mut t_min, mut h_at_min) = (0.0f64, 0.0, 0.0);
    let (mut worst, mut shortest) = (0.0f64, f64::INFINITY);
    let t0 = std::time::Instant::now();
    while !sim.finished() {
        sim.step().unwrap();
        shortest = shortest.min(sim.res.clock.h);
        let l = sinter::engine::ledger::report(&mut sim.res);
        if l.potential_gravity < w_min {
            (w_min, t_min, h_at_min) = (l.potential_gravity, sim.res.clock.time, sim.res.clock.h);
        }
        worst = worst.max(((l.total() - l0.total()) / l0.total()).abs());
    }
    let l = sinter::engine::ledger::report(&mut sim.res);
    Collapse {
        dt: sim.res.params.dt,
        steps: sim.res.clock.step,
        worst,
        w0: l0.potential_gravity,
        w_min,
        t_min,
        h_at_min,
        shortest,
        residual: l.relative_residual,
        virial: 2.0 * l.kinetic_translational / l.potential_gravity.abs(),
        wall: t0.elapsed().as_secs_f64(),
    }
}

/// The scene of the cheap collapse checks: 1000 direct-summed particles,
/// ε = 0.02, to 1.3 t_ff (past the bounce at ~1.05 t_ff). At 20 steps per
/// `ε core` time the Auto step (3.2e-3) is 1.1 × √(ε³/(G M)), the time
/// scale of the bounce: the 10⁴-particle verification's regime (1.4 × there).
fn small_collapse(dt: &str, extra: &str) -> String {
    collapse_scene(1000, 0.02, 1.3, dt, &format!(", method: Direct{extra}"))
}

#[test]
fn an_adaptive_step_shrinks_through_the_bounce_of_a_cold_collapse() {
    let mut sim = common::sim(&small_collapse("Auto(steps_per_collision: 20)", ""));
    let dt = sim.res.params.dt;
    assert_eq!(
        sim.dt.adaptive,
        Some(sinter::systems::self_gravity::DEFAULT_ETA)
    );
    let adaptive = run_collapse(&mut sim);
    let fixed = run_collapse(&mut common::sim(&small_collapse(
        &format!("Fixed({dt:?})"),
        "",
    )));
    println!("adaptive {adaptive:?}\nfixed    {fixed:?}");
    // Far from the bounce nothing changes: the run starts at the Auto step…
    assert_eq!(fixed.dt, dt);
    // …and it shrinks by halvings where the mass crowds into the core.
    assert!(adaptive.h_at_min <= dt / 4.0, "{adaptive:?}");
    assert!(adaptive.shortest < dt && adaptive.steps > fixed.steps);
    assert!((adaptive.t_min / T_FF - 1.0).abs() < 0.1, "{adaptive:?}");
    // Measured 1.3e-2 at the fixed step, 7.8e-4 adaptive, falling as η²
    // (3.5e-3, 7.8e-4, 2.0e-4 at η = 0.2, 0.1, 0.05: the leapfrog's own
    // O(h²) error). 2e-3 leaves room for round-off and fails a step that does
    // not shrink, or shrinks a rung too few.
    assert!(fixed.worst > 1e-2, "{fixed:?}");
    assert!(adaptive.worst < 2e-3, "{adaptive:?}");
    let s = sim_summary(&sim);
    assert_eq!(s["self_gravity"]["eta"], 0.1);
    assert!(s["self_gravity"]["steps_shortened"].as_u64().unwrap() > 0);
    assert_eq!(
        s["self_gravity"]["shortest_step"].as_f64().unwrap(),
        adaptive.shortest
    );
}

fn sim_summary(sim: &sinter::engine::sim::Simulation) -> serde_json::Value {
    let s = sim
        .schedule
        .get::<sinter::systems::self_gravity::SelfGravity>()
        .unwrap();
    serde_json::json!({"self_gravity": {
        "eta": sim.dt.adaptive,
        "steps_shortened": s.adapt.shortened,
        "shortest_step": s.adapt.shortest,
    }})
}

/// A 400-particle tree collapse (the parallel walk needs ≥ 256) up to the bounce.
fn thread_collapse() -> String {
    collapse_scene(
        400,
        0.02,
        1.1,
        "Auto(steps_per_collision: 20)",
        ", theta: 0.5",
    )
}

#[test]
fn an_adaptive_collapse_is_bit_identical_on_one_and_two_threads() {
    let text = thread_collapse();
    let run = |threads: usize| {
        sinter::cli::with_threads(Some(threads), || {
            let mut sim = common::sim(&text);
            let mut steps = Vec::new();
            while !sim.finished() {
                sim.step().unwrap();
                steps.push(sim.res.clock.h.to_bits());
            }
            let st: Vec<[u64; 6]> = sim
                .res
                .state
                .dy
                .iter()
                .map(|d| {
                    let (p, v) = (d.pos.to_array(), d.vel.to_array());
                    [p[0], p[1], p[2], v[0], v[1], v[2]].map(f64::to_bits)
                })
                .collect();
            (steps, st, sim.res.params.dt)
        })
        .unwrap()
    };
    let one = run(1);
    let two = run(2);
    assert!(
        one.0.iter().any(|&h| f64::from_bits(h) < one.2),
        "the step never adapted"
    );
    assert!(one == two, "1 and 2 threads differ");
}

#[test]
fn a_collapse_resumed_in_the_middle_of_an_auto_step_is_bit_identical() {
    let d = tmp("ck-adapt");
    let p = d.join("collapse.ron");
    let text = collapse_scene(
        300,
        0.02,
        1.3,
        "Auto(steps_per_collision: 8), output_interval: Time(0.25), log_interval: Steps(5)",
        ", method: Direct",
    );
    std::fs::write(&p, &text).unwrap();
    let full = d.join("full");
    let o = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&full)
        .arg(&p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Step to a shortened step that ends inside an Auto step, checkpoint there, resume.
    let part = d.join("part");
    let loaded = sinter::scene::load(&p, &[]).unwrap();
    let mut sim = sinter::engine::sim::Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(part.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    let per = sinter::engine::timestep::TICKS_PER_STEP;
    loop {
        sim.step().unwrap();
        assert!(!sim.finished(), "the step never shrank");
        if !sim.ticks.is_multiple_of(per) {
            break;
        }
    }
    sinter::engine::checkpoint::write(&mut sim, &part.join("checkpoint.bin")).unwrap();
    drop(sim);
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(part.join("checkpoint.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["particles.csv", "energy.csv", "particles-000004.csv"] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(part.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    let summary = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&full), summary(&part));
    assert_eq!(a["energy"], b["energy"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["self_gravity"], b["self_gravity"]);
    assert!(a["self_gravity"]["steps_shortened"].as_u64().unwrap() > 0);
    // The run ends on the Auto step nearest the duration, as a fixed one would.
    let t_end = a["simulated_time"].as_f64().unwrap();
    let dt = a["provenance"]["dt"].as_f64().unwrap();
    let want = (1.3 * T_FF / dt).round() * dt;
    assert!((t_end - want).abs() < 1e-12, "t = {t_end}, want {want}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `cargo test --release --test self_gravity -- --ignored --nocapture verify_cold_collapse`
///
/// 10⁴ particles at rest, uniform in a unit ball (M = G = 1), no contacts,
/// softening 0.02: they fall to the centre in about the free-fall time
/// t_ff and rebound; the ledger's residual is the integrator's and the
/// tree's error.
#[test]
#[ignore = "documented run (docs/verification.md §12)"]
fn verify_cold_collapse() {
    let n: usize = std::env::var("COLLAPSE_N").map_or(10_000, |v| v.parse().unwrap());
    let text = collapse_scene(
        n,
        0.02,
        3.0,
        "Auto(steps_per_collision: 50)",
        ", theta: 0.5",
    );
    let mut sim = common::sim(&text);
    println!("dt = {:.4e} ({:?})", sim.res.params.dt, sim.dt.rows[0].pair);
    let c = run_collapse(&mut sim);
    println!(
        "N {n}: steps {}, wall {:.1} s; W0 = {:.5} (uniform ball −0.6); deepest W = {:.4} at t = {:.4} = {:.3} t_ff (step there {:.3e}, shortest {:.3e}); \
         worst |ΔE/E0| = {:.2e}; final relative residual {:.2e}; final 2K/|W| = {:.3}",
        c.steps,
        c.wall,
        c.w0,
        c.w_min,
        c.t_min,
        c.t_min / T_FF,
        c.h_at_min,
        c.shortest,
        c.worst,
        c.residual,
        c.virial
    );
    assert!(
        (c.t_min / T_FF - 1.0).abs() < 0.1,
        "collapse at {} t_ff",
        c.t_min / T_FF
    );
    assert!(c.worst < 1e-2, "energy error {:e}", c.worst);
    assert!((c.w0 + 0.6).abs() < 0.02);
}

/// `cargo test --release --test self_gravity -- --ignored --nocapture verify_rubble_pile_virial`
///
/// `scenes/gravity/pile_settle.ron` (1000 spheres collapsing and settling
/// under their own gravity) ends at rest, where the virial balance with
/// contacts, 2K + W + Σ r_ij·F_ij = 0, says the contacts' virial carries the
/// whole gravitational one. The contact virial is summed over overlapping
/// pairs from their elastic normal force k_n x (the dashpot and tangential
/// parts vanish at rest or are perpendicular to r_ij).
#[test]
#[ignore = "documented run (docs/verification.md §12)"]
fn verify_rubble_pile_virial() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/gravity/pile_settle.ron");
    let loaded = sinter::scene::load(&path, &[]).unwrap();
    let mut sim =
        sinter::engine::sim::Simulation::new(loaded, &sinter::engine::sim::RunOptions::default())
            .unwrap();
    let t0 = std::time::Instant::now();
    let k_n = 2e4;
    let mut rows = Vec::new();
    sim.prime().unwrap();
    while !sim.finished() {
        sim.step().unwrap();
        if sim.res.clock.step.is_multiple_of(2000) || sim.finished() {
            let l = sinter::engine::ledger::report(&mut sim.res);
            let st = &sim.res.state;
            let pl = &sim.res.contacts.pairs;
            let mut vc = 0.0;
            let mut contacts = 0;
            for k in 0..pl.len() {
                let (i, j) = (pl.i[k] as usize, pl.j[k] as usize);
                let rho = (st.dy[i].pos - st.dy[j].pos).length();
                let x = st.radius[i] + st.radius[j] - rho;
                if x > 0.0 {
                    vc += rho * k_n * x;
                    contacts += 1;
                }
            }
            // Spins do not enter the virial of the centres' motion.
            let k2 = 2.0 * l.kinetic_translational;
            let w = l.potential_gravity;
            rows.push((sim.res.clock.time, k2, w, vc, contacts, l.relative_residual));
        }
    }
    println!(
        "| t [s] | 2K [J] | W [J] | Σ r·F [J] | contacts | (2K + W + Σ r·F)/|W| | ledger residual |"
    );
    println!("|---|---|---|---|---|---|---|");
    for &(t, k2, w, vc, c, res) in &rows {
        println!(
            "| {t:.0} | {k2:.3e} | {w:.4e} | {vc:.4e} | {c} | {:.2e} | {res:.1e} |",
            (k2 + w + vc) / w.abs()
        );
    }
    println!("wall {:.0} s", t0.elapsed().as_secs_f64());
    let &(_, k2, w, vc, _, _) = rows.last().unwrap();
    assert!(
        k2 / w.abs() < 1e-3,
        "not at rest: 2K/|W| = {}",
        k2 / w.abs()
    );
    assert!(
        ((k2 + w + vc) / w).abs() < 1e-2,
        "virial {}",
        (k2 + w + vc) / w
    );
}
