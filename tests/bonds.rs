//! Cohesive bonds (docs/physics.md §5): oscillation about the built equilibrium,
//! rest, tensile and shear failure where predicted, friction of a bonded
//! block on an incline, per-bond draws, and the ledger through breaks.

mod common;
use common::*;
use glam::DVec3;
use sinter::engine::resources::BreakMode;

/// Two beads at centre distance `rho0`, bonded with Young's modulus `y`.
fn bonded_pair(
    rho0: f64,
    y: f64,
    extra: &str,
    damping: &str,
    v: f64,
    limit: &str,
    motion: (&str, &str),
) -> String {
    let x = 0.5 * rho0;
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: {damping} {extra}) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass",
            bonds: (youngs: Fixed({y}), limit: {limit}),
            source: Spheres([
                (position: (-{x}, 0.0, 0.0), radius: {R}, velocity: (-{v}, 0.0, 0.0), motion: {}),
                (position: ({x}, 0.0, 0.0), radius: {R}, velocity: ({v}, 0.0, 0.0), motion: {}),
            ]))],
    )"#,
        motion.0, motion.1
    )
}

fn k_eff(rho0: f64, y: f64) -> f64 {
    let a = std::f64::consts::PI * R * R;
    (2.0 * KN * R + y * a) / rho0
}

#[test]
fn bonded_pair_oscillates_with_the_effective_stiffness() {
    let rho0 = 0.9 * 2.0 * R;
    let y = 4e6;
    let mut s = sim(&bonded_pair(
        rho0,
        y,
        "",
        "Undamped",
        1e-3,
        "DefaultStrain",
        ("Free", "Free"),
    ));
    s.prime().unwrap();
    assert_eq!(s.res.bonds.table.len(), 1);
    // z from the equilibrium rule: the pair starts at rest at ρ₀ (zero net force).
    assert!(
        s.res.state.dy[0].force.length() < 1e-9,
        "{:?}",
        s.res.state.dy[0].force
    );
    let mu = bead_mass() / 2.0;
    let want = 2.0 * std::f64::consts::PI * (mu / k_eff(rho0, y)).sqrt();
    let mut crossings = Vec::new();
    let mut prev = (s.res.clock.time, 2e-3);
    while crossings.len() < 12 {
        s.step().unwrap();
        let now = (
            s.res.clock.time,
            s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x,
        );
        if prev.1 > 0.0 && now.1 <= 0.0 {
            crossings.push(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
        }
        prev = now;
    }
    let period = (crossings[11] - crossings[1]) / 10.0;
    eprintln!(
        "bond period {period:.6e} s, closed form {want:.6e} s (k_eff = {:.4e} N/m)",
        k_eff(rho0, y)
    );
    assert!(
        (period / want - 1.0).abs() < 5e-3,
        "period {period} vs {want}"
    );
    assert!(
        (k_eff(rho0, y) - 8.24e4).abs() < 0.01e4,
        "docs/physics.md quotes 8.24e4 N/m for the paper's beads"
    );
}

#[test]
fn damped_bond_decays_like_the_damped_oscillator() {
    let rho0 = 0.9 * 2.0 * R;
    let y = 4e6;
    let mu = bead_mass() / 2.0;
    let ke = k_eff(rho0, y);
    let a = std::f64::consts::PI * R * R;
    // z from the equilibrium rule, for γ_crit.
    let z = rho0 * y * a / (KN * (2.0 * R - rho0) + y * a);
    let frac = 0.05;
    let gamma = frac * (4.0 * mu * y * a / z).sqrt();
    let c_n = 0.3;
    let text = bonded_pair(
        rho0,
        y,
        "",
        &format!("Coefficient({c_n})"),
        1e-3,
        "DefaultStrain",
        ("Free", "Free"),
    )
    .replace(
        "limit: DefaultStrain",
        &format!("limit: DefaultStrain, damping: CriticalFraction({frac})"),
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    assert!((s.res.bonds.table.damping[0] - gamma).abs() < 1e-12 * gamma);
    // Net: F = −k_eff δρ − (γ + C_n) u_n ⇒ α = (γ + C_n)/(2μ).
    let alpha = (gamma + c_n) / (2.0 * mu);
    let wd = (ke / mu - alpha * alpha).sqrt();
    // Successive positive peaks of the relative velocity shrink by e^{−α T_d}.
    let mut peaks = Vec::new();
    let (mut a1, mut a2) = (0.0f64, 0.0f64);
    while peaks.len() < 6 {
        s.step().unwrap();
        let u = s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x;
        if a2 < a1 && a1 > u && a1 > 0.0 {
            peaks.push((s.res.clock.time, a1));
        }
        a2 = a1;
        a1 = u;
    }
    let ratio = peaks[5].1 / peaks[1].1;
    let want = (-alpha * 4.0 * 2.0 * std::f64::consts::PI / wd).exp();
    let td = (peaks[5].0 - peaks[1].0) / 4.0;
    eprintln!(
        "decay over 4 periods {ratio:.5} vs {want:.5}; T_d {td:.5e} vs {:.5e}",
        2.0 * std::f64::consts::PI / wd
    );
    assert!((ratio / want - 1.0).abs() < 0.01, "decay {ratio} vs {want}");
    assert!((td * wd / (2.0 * std::f64::consts::PI) - 1.0).abs() < 0.005);
}

/// A 90-bead block: a 6×5×3 touching lattice contracted 10 % and bonded.
fn block_90(extra_effects: &str) -> String {
    format!(
        r#"(
        run: (duration: Steps(10000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: 0.5, c_t: 1.3), rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)) }},
        effects: [Contact, Cohesion {extra_effects}],
        bodies: [(name: "block", material: "glass", contract: 0.1,
            bonds: (youngs: Gaussian(mean: 4e6, std: 1e6, min: 2e6, max: 6e6)),
            source: Lattice(radius: {R}, origin: (0.0, 0.0, 0.0), counts: (6, 5, 3)))],
    )"#
    )
}

#[test]
fn bonded_ninety_bead_body_stays_at_rest() {
    let mut s = sim(&block_90(""));
    s.prime().unwrap();
    assert_eq!(s.res.state.len(), 90);
    assert!(
        s.res.bonds.table.len() > 150,
        "{} bonds",
        s.res.bonds.table.len()
    );
    let mut vmax: f64 = 0.0;
    for _ in 0..10_000 {
        s.step().unwrap();
        vmax = s
            .res
            .state
            .dy
            .iter()
            .fold(vmax, |m, d| m.max(d.vel.length()));
    }
    eprintln!("max speed over 10^4 steps: {vmax:.3e} m/s");
    assert!(vmax < 1e-9, "{vmax}");
    assert_eq!(s.res.bonds.breaks.len(), 0);
}

#[test]
fn pull_test_breaks_at_the_strain_and_stress_limits() {
    let rho0 = 0.9 * 2.0 * R;
    let y = 4e6;
    let a = std::f64::consts::PI * R * R;
    let z = rho0 * y * a / (KN * (2.0 * R - rho0) + y * a);
    let v = 0.01; // slow, so damping-free force ≈ quasi-static
    // Strain rule: breaks when the spheres stop touching, at F = Y A (2R/z − 1).
    for (limit, want_rho, want_f) in [
        (
            "DefaultStrain".to_string(),
            2.0 * R,
            y * a * (2.0 * R / z - 1.0),
        ),
        (
            "Stress(Fixed(1.59e6))".to_string(),
            rho0 + 1.59e6 * a / k_eff(rho0, y),
            1.59e6 * a,
        ),
    ] {
        let text = bonded_pair(
            rho0,
            y,
            "",
            "Undamped",
            0.0,
            &limit,
            (
                "Fixed(spin_free: false)",
                &format!("Prescribed(velocity: ({v}, 0.0, 0.0))"),
            ),
        );
        let mut s = sim(&text);
        s.prime().unwrap();
        while s.res.bonds.breaks.is_empty() {
            s.step().unwrap();
            assert!(s.res.clock.time < 1.0);
        }
        let e = &s.res.bonds.breaks[0];
        let rho = (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length();
        eprintln!(
            "{limit}: broke at ρ = {rho:.6e} (predicted {want_rho:.6e}), F = {:.4} N (predicted {want_f:.4} N)",
            e.normal_force
        );
        assert_eq!(e.mode, BreakMode::Tensile);
        assert!(
            (rho / want_rho - 1.0).abs() < 0.01,
            "separation {rho} vs {want_rho}"
        );
        assert!(
            (e.normal_force / want_f - 1.0).abs() < 0.01,
            "force {} vs {want_f}",
            e.normal_force
        );
    }
}

#[test]
fn shear_test_breaks_at_the_predicted_tangential_displacement() {
    // One bead fixed, the other moved tangentially at constant speed: the
    // bonded tangential spring is not capped; it breaks when
    // |k_t S + C_t u_t| > μ_s k_n x.
    let rho0 = 0.9 * 2.0 * R;
    let (mu_s, c_t, v) = (0.2, 1.3, 0.01);
    let k_t = 2.0 / 7.0 * KN;
    let text = bonded_pair(
        rho0,
        4e6,
        &format!(", tangential: Spring(mu_s: {mu_s}, c_t: {c_t})"),
        "Undamped",
        0.0,
        "DefaultStrain",
        (
            "Fixed(spin_free: false)",
            &format!("Prescribed(velocity: (0.0, {v}, 0.0))"),
        ),
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    while s.res.bonds.breaks.is_empty() {
        s.step().unwrap();
        assert!(s.res.clock.time < 1.0);
    }
    let e = &s.res.bonds.breaks[0];
    assert_eq!(e.mode, BreakMode::Shear);
    // Predicted: the tangential displacement d solves k_t d + C_t u_t = μ_s k_n x(d),
    // with x(d) = 2R − sqrt(ρ₀² + d²) and u_t the tangential part of v at that geometry.
    let f = |d: f64| {
        let rho = (rho0 * rho0 + d * d).sqrt();
        let ut = v * rho0 / rho;
        k_t * d * rho0 / rho + c_t * ut - mu_s * KN * (2.0 * R - rho)
    };
    let (mut lo, mut hi) = (0.0, 1e-3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    let d_pred = 0.5 * (lo + hi);
    let d = s.res.state.dy[1].pos.y - s.res.state.dy[0].pos.y;
    eprintln!(
        "shear break at d = {d:.6e} m (predicted {d_pred:.6e}), trial F_t = {:.4} N",
        e.tangential_force
    );
    assert!((d / d_pred - 1.0).abs() < 0.01, "{d} vs {d_pred}");
}

#[test]
fn momentum_is_conserved_through_breaking() {
    // A free bonded pair flying apart at 2 m/s relative: the bond breaks mid-run.
    let rho0 = 0.9 * 2.0 * R;
    let mut s = sim(&bonded_pair(
        rho0,
        4e6,
        ", tangential: Spring(mu_s: 0.3, c_t: 1.3)",
        "Coefficient(1.16)",
        15.0,
        "DefaultStrain",
        ("Free", "Free"),
    ));
    s.prime().unwrap();
    let p = |s: &sinter::engine::sim::Simulation| -> DVec3 {
        (0..2)
            .map(|k| s.res.state.mass[k] * s.res.state.dy[k].vel)
            .sum()
    };
    let p0 = p(&s);
    let scale = 2.0 * s.res.state.mass[0] * 15.0;
    for _ in 0..2000 {
        s.step().unwrap();
        assert!((p(&s) - p0).length() < 1e-15 * scale, "{:?}", p(&s) - p0);
    }
    eprintln!(
        "through a break: final |dP| / (2 m v) = {:.2e} (bound 1e-15 every step), breaks {}",
        (p(&s) - p0).length() / scale,
        s.res.bonds.breaks.len()
    );
    assert_eq!(s.res.bonds.breaks.len(), 1, "the bond must break");
}

#[test]
fn ledger_of_a_breaking_pull_test_closes() {
    // Trapezoid rule over steps, break booked after that step's force: the
    // residual is the quadrature error of the work integral.
    let rho0 = 0.9 * 2.0 * R;
    for limit in ["DefaultStrain", "Stress(Fixed(1.59e6))"] {
        let text = bonded_pair(
            rho0,
            4e6,
            ", tangential: Spring(mu_s: 0.3, c_t: 1.3)",
            "Undamped",
            0.0,
            limit,
            (
                "Fixed(spin_free: false)",
                "Prescribed(velocity: (1e-3, 0.0, 0.0))",
            ),
        );
        let mut s = sim(&text);
        s.prime().unwrap();
        let mut after = 0;
        while after < 200 {
            s.step().unwrap();
            if !s.res.bonds.breaks.is_empty() {
                after += 1;
            }
        }
        let l = sinter::engine::ledger::report(&mut s.res);
        eprintln!(
            "{limit}: work {:.6e} J, released {:.6e} J, residual {:.3e} (relative {:.3e})",
            l.work_prescribed, l.released_at_breaks, l.residual, l.relative_residual
        );
        assert!(l.released_at_breaks > 0.0);
        assert!(
            l.relative_residual.abs() < 1e-6,
            "{limit}: {}",
            l.relative_residual
        );
    }
}

#[test]
fn pre_stressed_body_ledger_closes_through_an_impact() {
    // The 90-bead block hit by the paper's projectile at 78 m/s: bonds break,
    // stored energy (≈ 5 J, 40× the projectile's) is released.
    let text = block_90("")
        .replace("run: (duration: Steps(10000)", "run: (duration: Steps(6000)")
        .replace(r#"materials: {"#, r#"materials: { "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),"#)
        .replace("bodies: [", r#"pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4))],
        projectiles: [(material: "hard", radius: 1.535e-3, speed: 78.0, target: "block", direction: (0.0, 0.0, -1.0))],
        bodies: ["#)
        .replace("mu_s: 0.5", "mu_s: 0.14");
    let mut s = sim(&text);
    s.prime().unwrap();
    for _ in 0..6000 {
        s.step().unwrap();
    }
    let l = sinter::engine::ledger::report(&mut s.res);
    eprintln!(
        "impact: {} breaks, initial {:.4e} J, released {:.4e} J, residual rel {:.3e}",
        s.res.bonds.breaks.len(),
        l.initial_total,
        l.released_at_breaks,
        l.relative_residual
    );
    assert!(!s.res.bonds.breaks.is_empty());
    assert!(l.relative_residual.abs() < 1e-4, "{}", l.relative_residual);
}

#[test]
fn truncated_gaussian_draws_have_the_truncated_std() {
    // ±1σ truncation: std of the truncated law is sqrt(1 − 2φ(1)/(2Φ(1) − 1)) σ ≈ 0.5377 σ.
    let d = sinter::scene::schema::Dist::Gaussian {
        mean: 4e6,
        std: 1e6,
        min: 3e6,
        max: 5e6,
    };
    let draws: Vec<f64> = (0..10_000u64)
        .map(|k| sinter::scene::build::draw(&d, &mut sinter::scene::build::keyed_rng(7, 3, k)))
        .collect();
    let m = mean(&draws);
    let sd = (draws.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (draws.len() - 1) as f64).sqrt();
    let phi1 = (-0.5f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let big_phi1 = 0.841_344_746_068_542_9;
    let want = (1.0 - 2.0 * phi1 / (2.0 * big_phi1 - 1.0)).sqrt() * 1e6;
    eprintln!("truncated std {sd:.4e} vs {want:.4e} (untruncated 1e6)");
    assert!((sd / want - 1.0).abs() < 0.03, "{sd} vs {want}");
    assert!(draws.iter().all(|x| (3e6..=5e6).contains(x)));
}

#[test]
fn bond_draws_are_the_same_on_one_and_two_threads() {
    let build = |threads| {
        sinter::cli::with_threads(Some(threads), || {
            let mut s = sim(&block_90(""));
            s.prime().unwrap();
            (
                s.res.bonds.table.key.clone(),
                s.res.bonds.table.youngs.clone(),
                s.res.bonds.table.z.clone(),
            )
        })
        .unwrap()
    };
    assert_eq!(build(1), build(2));
}

/// A bonded 3×3 block on a floor, gravity tilted by θ over 10 ms (slip reset
/// b = 1). Rolling and twisting friction as in the paper's targets: without
/// them the bonded beads can counter-rotate like gears (bonds carry no
/// torque) and the block creeps down by rolling on alternate beads.
fn incline(theta: f64, mu_s: f64) -> sinter::engine::sim::Simulation {
    let m = bead_mass();
    let z = R - m * 9.81 / KN;
    sim(&format!(
        r#"(
        run: (duration: Time(0.05), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: {mu_s}, c_t: 1.3, slip_reset: 1.0),
                      rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)) }},
        effects: [Contact, WallContact, Cohesion,
                  Gravity(g: (0.0, 0.0, -9.81), tilt: (axis: (0.0, 1.0, 0.0), angle: {theta}, duration: 0.01))],
        bodies: [(name: "block", material: "glass", contract: 0.1,
            bonds: (youngs: Fixed(4e6)),
            source: Lattice(radius: {R}, origin: (0.0, 0.0, {z}), counts: (3, 3, 1)))],
        walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    )"#
    ))
}

fn block_velocity(s: &sinter::engine::sim::Simulation) -> f64 {
    let st = &s.res.state;
    let m: f64 = st.mass.iter().sum();
    (0..st.len())
        .map(|k| st.mass[k] * st.dy[k].vel.x)
        .sum::<f64>()
        / m
}

#[test]
fn bonded_block_sticks_below_and_slides_above_the_friction_angle() {
    let mu_s: f64 = 0.5;
    // Below: tan θ = 0.9 μ_s — it holds.
    let theta = (0.9 * mu_s).atan();
    let mut s = incline(theta, mu_s);
    s.prime().unwrap();
    let x0 = s.res.state.dy[4].pos.x;
    while s.res.clock.time < 0.05 {
        s.step().unwrap();
    }
    let v = block_velocity(&s);
    let moved = (s.res.state.dy[4].pos.x - x0).abs();
    eprintln!("tan θ = 0.9 μ_s: v = {v:.3e} m/s, moved {moved:.3e} m");
    assert!(
        v.abs() < 1e-5 && moved < 1e-5,
        "the block should stick: v = {v}, moved {moved}"
    );
    // Above: tan θ = 1.1 μ_s — it slides at g (sin θ − μ_s cos θ).
    let theta = (1.1 * mu_s).atan();
    let mut s = incline(theta, mu_s);
    s.prime().unwrap();
    let mut samples = Vec::new();
    while s.res.clock.time < 0.05 {
        s.step().unwrap();
        samples.push((s.res.clock.time, block_velocity(&s)));
    }
    let at = |t: f64| *samples.iter().find(|p| p.0 >= t).unwrap();
    let (a, b) = (at(0.02), at(0.045));
    let accel = -(b.1 - a.1) / (b.0 - a.0);
    let want = 9.81 * (theta.sin() - mu_s * theta.cos());
    eprintln!("tan θ = 1.1 μ_s: a = {accel:.5} m/s², closed form {want:.5}");
    assert!((accel / want - 1.0).abs() < 0.01, "{accel} vs {want}");
    assert!(s.res.bonds.breaks.is_empty());
}

#[test]
fn a_bonded_body_round_trips_through_a_body_file() {
    let dir = std::env::temp_dir().join(format!("sinter-body-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = block_90("").replace(
        "run: (duration: Steps(10000)",
        "output: (body_file: \"block.body.ron\"),\n        run: (duration: Steps(10)",
    );
    let loaded = sinter::scene::load_str(&dir.join("build.ron"), &text, &[]).unwrap();
    let mut s = sinter::engine::sim::Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(dir.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    s.run(|_| {}).unwrap();
    let written: Vec<(u64, u64, f64, f64)> = (0..s.res.bonds.table.len())
        .map(|k| {
            (
                s.res.bonds.table.key[k] >> 32,
                s.res.bonds.table.key[k] & 0xffff_ffff,
                s.res.bonds.table.z[k],
                s.res.bonds.table.youngs[k],
            )
        })
        .collect();
    // Load it back as a body of another scene.
    let reuse = format!(
        r#"(
        run: (duration: Steps(10)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN})) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "target", source: File("block.body.ron"))],
    )"#
    );
    let loaded = sinter::scene::load_str(&dir.join("reuse.ron"), &reuse, &[]).unwrap();
    assert_eq!(loaded.built.particles.len(), 90);
    let read: Vec<(u64, u64, f64, f64)> = loaded
        .built
        .bonds
        .iter()
        .map(|b| (b.a, b.b, b.z, b.youngs))
        .collect();
    assert_eq!(read, written, "bonds must come back bit for bit");
    // Without `Cohesion` the bonds would be inert: that is an error.
    let inert = reuse.replace("effects: [Contact, Cohesion]", "effects: [Contact]");
    let loaded = sinter::scene::load_str(&dir.join("inert.ron"), &inert, &[]).unwrap();
    let err =
        sinter::engine::sim::Simulation::new(loaded, &sinter::engine::sim::RunOptions::default())
            .err()
            .expect("must fail")
            .to_string();
    assert!(err.contains("Cohesion"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn van_der_waals_attraction_follows_the_hamaker_law_and_conserves_energy() {
    // Two beads 1 µm apart (surface to surface), attracting each other from rest.
    let (a_h, d_max) = (6.5e-20, 1e-5);
    let gap = 1e-6;
    let x = R + 0.5 * gap;
    let text = format!(
        r#"(
        run: (duration: Steps(100000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact, VanDerWaals(hamaker: {a_h}, d_max: {d_max})],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x}, 0.0, 0.0), radius: {R}),
            (position: ({x}, 0.0, 0.0), radius: {R}),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let f = s.res.state.dy[0].force.x;
    let want = a_h * (R / 2.0) / (6.0 * gap * gap);
    assert!(
        (f / want - 1.0).abs() < 1e-12,
        "force {f} vs A R*/(6 D²) = {want}"
    );
    assert_eq!(s.res.state.dy[1].force.x, -f);
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        s.step().unwrap();
        let l = sinter::engine::ledger::report(&mut s.res);
        worst = worst.max((l.total() - l.initial_total).abs());
    }
    let l = sinter::engine::ledger::report(&mut s.res);
    // Energy error relative to the energy exchanged (the kinetic energy gained).
    let worst = worst / l.kinetic_translational;
    eprintln!(
        "vdW: KE gained {:.3e} J, U {:.3e} J (initial total {:.6e}), energy error relative to KE {worst:.2e}",
        l.kinetic_translational, l.elastic_other, l.initial_total
    );
    assert!(
        l.kinetic_translational > 0.0,
        "they must accelerate towards each other"
    );
    assert!(worst < 1e-3, "{worst}");
}
