//! Hard cases stay numerically stable — and fail loudly when they cannot.

mod common;
use common::*;

use std::path::Path;
use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn scenes() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

#[test]
fn the_78_m_per_s_impact_stays_finite_within_guards_and_closes_its_ledger() {
    the_78_m_per_s_impact_stays_finite_within_guards_and_closes_its_ledger_with("Step");
}

/// The same with `run.contact_onset: Exact`.
#[test]
fn the_78_m_per_s_impact_stays_finite_within_guards_and_closes_its_ledger_with_exact_onset() {
    the_78_m_per_s_impact_stays_finite_within_guards_and_closes_its_ledger_with("Exact");
}

fn the_78_m_per_s_impact_stays_finite_within_guards_and_closes_its_ledger_with(onset: &str) {
    let loaded = sinter::scene::load(
        &scenes().join("impact78.ron"),
        &[format!("run.contact_onset={onset}")],
    )
    .unwrap();
    let mut s = sinter::engine::sim::Simulation::new(loaded, &Default::default()).unwrap();
    s.run(|_| {}).expect("no numerical failure");
    let l = sinter::engine::ledger::report(&mut s.res);
    let g = s.res.diag.guards;
    eprintln!(
        "impact78: {} steps ({} fine), max overlap {:.3} of the smaller radius (severe events {}), ledger residual {:.2e} of {:.3} J",
        s.res.clock.step,
        s.fine_steps,
        g.max_fraction,
        g.severe_events,
        l.relative_residual,
        l.scale
    );
    assert!(
        s.res
            .state
            .dy
            .iter()
            .all(|d| d.pos.is_finite() && d.vel.is_finite())
    );
    assert!(
        g.max_fraction < s.res.params.guards.stop,
        "max overlap {}",
        g.max_fraction
    );
    assert!(
        g.max_fraction < 0.25,
        "the recommended projectile stiffness keeps overlaps near 15 %: {}",
        g.max_fraction
    );
    // The ledger's trapezoid books damping and friction power at predicted
    // velocities, an O(h²) error per unit time; after the impact the staged
    // step runs coarse while fragments still slide and ring, so the residual
    // is set by the coarse step (measured 3.3e-3 of the projectile's 0.116 J;
    // a uniformly fine step at 50 steps per collision gives 2.4e-4). A bug in
    // the accounting (a missed term, a wrong half step at a switch) shows up
    // at the level of whole dissipation channels, 0.01–0.09 J.
    assert!(
        l.residual.abs() < 1e-2 * 0.116,
        "ledger residual {} J",
        l.residual
    );
    assert!(!s.res.bonds.breaks.is_empty());
}

#[test]
fn a_bad_packing_started_thirty_percent_overlapping_relaxes_without_blowing_up() {
    a_bad_packing_started_thirty_percent_overlapping_relaxes_without_blowing_up_with("Step");
}

/// The same with `run.contact_onset: Exact`.
#[test]
fn a_bad_packing_started_thirty_percent_overlapping_relaxes_without_blowing_up_with_exact_onset() {
    a_bad_packing_started_thirty_percent_overlapping_relaxes_without_blowing_up_with("Exact");
}

fn a_bad_packing_started_thirty_percent_overlapping_relaxes_without_blowing_up_with(onset: &str) {
    // A 5×5×5 lattice at spacing 1.7 s: every neighbour pair overlaps by 0.3 s.
    let text = format!(
        r#"(
        run: (duration: Steps(20000), dt: Auto(steps_per_collision: 50), contact_onset: {onset}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: 0.5, c_t: 1.3)) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Lattice(radius: {R}, origin: (0.0, 0.0, 0.0), counts: (5, 5, 5), spacing: {}))],
    )"#,
        1.7 * R
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let e0 = sinter::engine::ledger::report(&mut s.res);
    assert!(e0.elastic_normal > 0.0 && e0.kinetic_translational == 0.0);
    let mut peak: f64 = 0.0;
    for _ in 0..20_000 {
        s.step().unwrap();
        let l = sinter::engine::ledger::report(&mut s.res);
        peak = peak.max(l.kinetic_translational + l.kinetic_rotational);
    }
    eprintln!(
        "bad packing: initial elastic {:.3e} J, peak kinetic {:.3e} J",
        e0.elastic_normal, peak
    );
    assert!(
        peak <= e0.total(),
        "kinetic energy {peak} exceeded the initial stored energy {}",
        e0.total()
    );
    assert!(peak > 0.1 * e0.total(), "the packing must actually relax");
}

#[test]
fn a_thousandfold_mass_ratio_and_tenfold_radius_ratio_collide_stably() {
    a_thousandfold_mass_ratio_and_tenfold_radius_ratio_collide_stably_with("Step");
}

/// The same with `run.contact_onset: Exact`.
#[test]
fn a_thousandfold_mass_ratio_and_tenfold_radius_ratio_collide_stably_with_exact_onset() {
    a_thousandfold_mass_ratio_and_tenfold_radius_ratio_collide_stably_with("Exact");
}

fn a_thousandfold_mass_ratio_and_tenfold_radius_ratio_collide_stably_with(onset: &str) {
    // A 0.24 mm bead (1000× lighter) hitting a 2.4 mm bead at 1 m/s, undamped:
    // the automatic step follows the smaller reduced mass; energy is conserved.
    let r = 0.24e-3;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50), contact_onset: {onset}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (0.0, 0.0, 0.0), radius: {R}),
            (position: ({}, 0.0, 0.0), radius: {r}, velocity: (-1.0, 0.0, 0.0)),
        ]))],
    )"#,
        R + r + 1e-6
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let ratio = s.res.state.mass[0] / s.res.state.mass[1];
    assert!((ratio - 1000.0).abs() < 1e-6, "mass ratio {ratio}");
    let mut touched = false;
    for _ in 0..200_000 {
        s.step().unwrap();
        let active = s.res.contacts.pairs.hist.iter().any(|h| h.active);
        touched |= active;
        if touched && !active {
            break;
        }
    }
    assert!(touched);
    let l = sinter::engine::ledger::report(&mut s.res);
    let v = s.res.state.dy[1].vel.x;
    eprintln!(
        "light bead rebounds at {v:.5} m/s; energy error {:.2e}",
        l.relative_residual
    );
    assert!(
        v > 0.99 && v < 1.01,
        "elastic rebound off a 1000× heavier bead: {v}"
    );
    assert!(l.relative_residual.abs() < 1e-3);
}

#[test]
fn stiff_bonds_get_a_stable_automatic_step() {
    stiff_bonds_get_a_stable_automatic_step_with("Step");
}

/// The same with `run.contact_onset: Exact`.
#[test]
fn stiff_bonds_get_a_stable_automatic_step_with_exact_onset() {
    stiff_bonds_get_a_stable_automatic_step_with("Exact");
}

fn stiff_bonds_get_a_stable_automatic_step_with(onset: &str) {
    // Y = 100 MPa: k_eff ≈ 25× the paper's; Auto dt must resolve the bond.
    let rho0 = 0.9 * 2.0 * R;
    let x = 0.5 * rho0;
    let text = format!(
        r#"(
        run: (duration: Steps(100000), dt: Auto(steps_per_collision: 50), contact_onset: {onset}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact, Cohesion],
        bodies: [(material: "glass", bonds: (youngs: Fixed(1e8)), source: Spheres([
            (position: (-{x}, 0.0, 0.0), radius: {R}, velocity: (-1e-3, 0.0, 0.0)),
            (position: ({x}, 0.0, 0.0), radius: {R}, velocity: (1e-3, 0.0, 0.0)),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    let a = std::f64::consts::PI * R * R;
    let k_eff = (2.0 * KN * R + 1e8 * a) / rho0;
    let mu = bead_mass() / 2.0;
    let tau = std::f64::consts::PI * (mu / k_eff).sqrt();
    assert!(
        s.res.params.dt <= tau / 49.9,
        "dt {} vs bond τ/50 = {}",
        s.res.params.dt,
        tau / 50.0
    );
    s.prime().unwrap();
    let mut crossings = Vec::new();
    let mut prev = (0.0, 2e-3);
    while crossings.len() < 10 {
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
    let period = (crossings[9] - crossings[1]) / 8.0;
    let want = 2.0 * tau;
    eprintln!(
        "stiff bond: dt {:.4e} s vs tau/50 {:.4e} s; period {period:.6e} s vs {want:.6e} s ({:+.2e}, bound 5e-3)",
        s.res.params.dt,
        tau / 50.0,
        period / want - 1.0
    );
    assert!(
        (period / want - 1.0).abs() < 5e-3,
        "stiff bond period {period} vs {want}"
    );
    let l = sinter::engine::ledger::report(&mut s.res);
    eprintln!(
        "stiff bond: ledger relative residual {:.2e} (bound 1e-3)",
        l.relative_residual
    );
    assert!(l.relative_residual.abs() < 1e-3);
}

#[test]
fn a_million_frictionless_undamped_steps_keep_energy_bounded() {
    a_million_frictionless_undamped_steps_keep_energy_bounded_with("Step");
}

/// The same with `run.contact_onset: Exact`.
#[test]
fn a_million_frictionless_undamped_steps_keep_energy_bounded_with_exact_onset() {
    a_million_frictionless_undamped_steps_keep_energy_bounded_with("Exact");
}

fn a_million_frictionless_undamped_steps_keep_energy_bounded_with(onset: &str) {
    // A small dense gas in a box: 10^6 steps, the energy error stays bounded
    // with no secular drift (symplectic leapfrog; contacts are conservative).
    let n = 27u64;
    let side = 6.0 * R * 2.0;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50), seed: 9, energy_ledger: true, contact_onset: {onset}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact, WallContact],
        bodies: [(name: "gas", material: "glass", source: RandomPacking(count: {n}, radius: Fixed({R}),
            min: (0.0, 0.0, 0.0), max: ({side}, {side}, {side}), speed: 1.0))],
        walls: [
            (name: "x0", point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass"),
            (name: "x1", point: ({side}, 0.0, 0.0), normal: (-1.0, 0.0, 0.0), material: "glass"),
            (name: "y0", point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0), material: "glass"),
            (name: "y1", point: (0.0, {side}, 0.0), normal: (0.0, -1.0, 0.0), material: "glass"),
            (name: "z0", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
            (name: "z1", point: (0.0, 0.0, {side}), normal: (0.0, 0.0, -1.0), material: "glass"),
        ],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let mut quarters = [0.0f64; 4];
    for k in 0..1_000_000u64 {
        s.step().unwrap();
        if k % 1000 == 0 {
            let l = sinter::engine::ledger::report(&mut s.res);
            let e = (l.total() - l.initial_total).abs() / l.initial_total;
            let q = (k / 250_000) as usize;
            quarters[q] = quarters[q].max(e);
        }
    }
    eprintln!("energy error by quarter of 10^6 steps: {quarters:?}");
    assert!(quarters.iter().all(|e| *e < 1e-3), "{quarters:?}");
    // No secular growth: the last quarter is no worse than twice the first.
    assert!(quarters[3] < 2.0 * quarters[0] + 1e-5, "{quarters:?}");
}

fn coarse_scene(dir: &Path) -> std::path::PathBuf {
    // A bonded pair (a persistent spring) with a step of τ/1.2 — above the
    // leapfrog's stability limit ω h = 2, so any oscillation grows geometrically.
    let rho0 = 0.9 * 2.0 * R;
    let a = std::f64::consts::PI * R * R;
    let k_eff = (2.0 * KN * R + 4e6 * a) / rho0;
    let tau = std::f64::consts::PI * (bead_mass() / 2.0 / k_eff).sqrt();
    let x = 0.5 * rho0;
    let text = format!(
        r#"(
        run: (duration: Steps(2000), dt: Fixed({})),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact, Cohesion],
        bodies: [(material: "glass", bonds: (youngs: Fixed(4e6), limit: Strain(Fixed(10.0))), source: Spheres([
            (position: (-{x}, 0.0, 0.0), radius: {R}, velocity: (-1e-3, 0.0, 0.0)),
            (position: ({x}, 0.0, 0.0), radius: {R}, velocity: (1e-3, 0.0, 0.0)),
        ]))],
    )"#,
        tau / 1.2
    );
    let p = dir.join("coarse.ron");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_step_above_the_stability_limit_is_refused_and_forced_runs_stop_cleanly() {
    let dir = std::env::temp_dir().join(format!("sinter-hard-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = coarse_scene(&dir);
    // check refuses it, naming the pair and the limit.
    let o = Command::new(exe())
        .arg("check")
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("steps per collision")
            && e.contains("stability limit")
            && e.contains("coarse.ron:"),
        "{e}"
    );
    // Forced: the run stops with a numerical-instability error and keeps the last good state.
    let out = dir.join("out");
    let o = Command::new(exe())
        .args([
            "run",
            "--quiet",
            "--set",
            "run.allow_coarse_dt=true",
            "--out",
        ])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("numerical instability at step")
            && e.contains("particles")
            && e.contains("last good state"),
        "{e}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["status"].as_str().unwrap().starts_with("stopped:"));
    let p = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let row: Vec<f64> = p
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .skip(1)
        .take(9)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        row.iter().all(|v| v.is_finite()),
        "the written state must be the last good one: {row:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
