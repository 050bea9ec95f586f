//! `run.contact_onset: Exact` against closed forms: head-on collisions of
//! two of the paper's beads (scenes/two_beads.ron), a bead on a wall and a
//! Hertz pair, each over 50 contact phases at non-integer steps per
//! collision, where `Step` has its first-order onset/release error; the
//! ledger, a frictionless gas, thread counts and bit-identity of the
//! kernels that never reach the partial-window path.

mod common;
use common::*;

use std::path::Path;

use sinter::engine::sim::Simulation;

fn two_beads() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/two_beads.ron");
    std::fs::read_to_string(p).unwrap()
}

/// Steps until the pair's overlap has come and gone, plus one step for the
/// last half-kick; returns the relative normal velocity after.
fn run_collision(s: &mut Simulation, overlap: impl Fn(&Simulation) -> f64) -> f64 {
    run_through_contact(s, overlap);
    s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x
}

/// Steps until the contact whose overlap `overlap` reads has come and gone,
/// and two steps more.
fn run_through_contact(s: &mut Simulation, overlap: impl Fn(&Simulation) -> f64) {
    s.prime().unwrap();
    let mut touched = false;
    for _ in 0..1_000_000 {
        s.step().unwrap();
        let x = overlap(s);
        touched |= x > 0.0;
        if touched && x <= 0.0 {
            break;
        }
    }
    assert!(touched, "the contact never started");
    // With Exact the kick after release still holds part of the contact, and
    // the step after that half of it: two more steps take all of it in.
    s.step().unwrap();
    s.step().unwrap();
}

/// scenes/two_beads.ron at `spc` steps per collision with the surfaces
/// `gap` apart: ε_n.
fn beads(spc: f64, gap: f64, onset: &str) -> f64 {
    beads_with(spc, gap, onset, &[])
}

/// As [`beads`], with further `--set` overrides.
fn beads_with(spc: f64, gap: f64, onset: &str, extra: &[&str]) -> f64 {
    let x0 = R + 0.5 * gap;
    let dt = format!("run.dt=Auto(steps_per_collision: {spc})");
    let on = format!("run.contact_onset={onset}");
    let src = format!(
        "bodies[0].source=Spheres([(position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)), \
         (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: (-0.5, 0.0, 0.0))])"
    );
    let mut sets = vec![dt.as_str(), &on, &src, "run.duration=Steps(1000000)"];
    sets.extend_from_slice(extra);
    let mut s = sim_with(&two_beads(), &sets);
    run_collision(&mut s, |s| {
        2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length()
    })
}

/// The relative errors of `f(gap)` against `want` over 50 onset phases of
/// a step `h` (1 m/s: a gap of f·h puts the onset at phase f).
fn errors(h: f64, want: f64, f: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..50)
        .map(|k| f((3.0 + (k as f64 + 0.5) / 50.0) * h) / want - 1.0)
        .collect()
}

fn worst(e: &[f64]) -> f64 {
    e.iter().fold(0.0f64, |m, e| m.max(e.abs()))
}

/// max − min: the part of the error that depends on the onset phase.
fn spread(e: &[f64]) -> f64 {
    e.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - e.iter().copied().fold(f64::INFINITY, f64::min)
}

/// (mean, worst |.|) over the 50 phases.
fn over_phases(h: f64, want: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let e = errors(h, want, f);
    (mean(&e), worst(&e))
}

fn bead_phases(spc: f64, onset: &str) -> (f64, f64) {
    let (eps, tau) = closed_form(KN, CN, bead_mass() / 2.0);
    over_phases(tau / spc, eps, |gap| beads(spc, gap, onset))
}

#[test]
fn exact_onset_meets_the_two_bead_goal_where_step_is_first_order() {
    for (spc, goal) in [(50.4, 3e-3), (20.16, 1.5e-2)] {
        let (m_s, w_s) = bead_phases(spc, "Step");
        let (m_e, w_e) = bead_phases(spc, "Exact");
        eprintln!(
            "{spc} steps per collision: Step mean {m_s:+.3e} worst {w_s:.3e}; Exact mean {m_e:+.3e} worst {w_e:.3e}"
        );
        assert!(w_e <= goal, "Exact worst {w_e} at {spc} (goal {goal})");
        // Step's worst case is the first-order switching error (2.4 % at 50.4).
        assert!(w_s > 4.0 * w_e, "Step {w_s} vs Exact {w_e}");
    }
}

#[test]
fn exact_onset_is_second_order_in_the_step() {
    // Worst-case error ∝ h²: doubling the steps per collision divides it by ~4.
    let (_, a) = bead_phases(25.2, "Exact");
    let (_, b) = bead_phases(50.4, "Exact");
    let order = (a / b).log2();
    eprintln!("Exact worst {a:.3e} at 25.2, {b:.3e} at 50.4: order {order:.2}");
    assert!(order > 1.7, "observed order {order}");
}

/// Mean and worst energy error per undamped head-on collision, (v_out/v_in)² − 1,
/// over the 50 onset phases at `spc` steps per collision.
fn undamped_phases(spc: f64, onset: &str) -> (f64, f64) {
    let (_, tau) = closed_form(KN, 0.0, bead_mass() / 2.0);
    let e: Vec<f64> = errors(tau / spc, 1.0, |gap| {
        beads_with(
            spc,
            gap,
            onset,
            &["materials.glass.damping=Coefficient(0.0)"],
        )
    })
    .iter()
    .map(|e| (1.0 + e).powi(2) - 1.0)
    .collect();
    (mean(&e), worst(&e))
}

#[test]
fn exact_onset_feeds_no_energy_into_undamped_collisions() {
    // Step's kick is symplectic (the linear force vanishes at touching), so
    // its per-collision errors average out over phases: mean 4.5e-6 at 10.08
    // steps per collision, worst 3.6e-3. Exact must not trade that for a
    // bias: with the window's reach taken from the predicted speed, which
    // still carries the last step's force at release, every collision
    // gained +5.5e-4 on average at 10.08 (+3.4e-5 at 20.16), and a gas
    // heated steadily. With the speed the kick gives it is −4.4e-8 and
    // −1.4e-9: the 1e-6 bound sits between that and Step's own 4.5e-6 /
    // 2.9e-6, and 30× below the bias it guards against.
    for spc in [10.08, 20.16] {
        let (m_s, w_s) = undamped_phases(spc, "Step");
        let (m_e, w_e) = undamped_phases(spc, "Exact");
        eprintln!(
            "undamped at {spc}: Step mean {m_s:+.3e} worst {w_s:.3e}; Exact mean {m_e:+.3e} worst {w_e:.3e}"
        );
        assert!(
            m_e.abs() < 1e-6,
            "Exact's mean energy error per collision {m_e} at {spc}"
        );
        assert!(w_e < w_s, "Exact worst {w_e} vs Step {w_s} at {spc}");
    }
}

/// A bead at 1 m/s onto a `Fixed` bead of the same mass, undamped: the
/// velocity after. The fixed bead's mass is finite but the kick never moves
/// it, so the pair's own force changes the normal speed at 1/m, not 1/μ.
fn onto_fixed(h: f64, gap: f64, onset: &str) -> f64 {
    let z = 2.0 * R + gap;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h}), contact_onset: {onset}, energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact],
        bodies: [
            (name: "free", material: "glass", source: Spheres([
                (position: (0.0, 0.0, {z}), radius: {R}, velocity: (0.0, 0.0, -1.0)),
            ])),
            (name: "anvil", material: "glass", motion: Fixed(spin_free: false), source: Spheres([
                (position: (0.0, 0.0, 0.0), radius: {R}),
            ])),
        ],
    )"#
    );
    let mut s = sim(&text);
    run_through_contact(&mut s, |s| {
        2.0 * R - (s.res.state.dy[0].pos - s.res.state.dy[1].pos).length()
    });
    assert_eq!(s.res.state.dy[1].vel, glam::DVec3::ZERO, "the anvil moved");
    s.res.state.dy[0].vel.z
}

#[test]
fn exact_onset_solves_the_window_speed_with_the_masses_the_kick_moves() {
    // Taking 1/μ = 2/m for this pair (its masses, not its motion) doubles the
    // speed correction and brings back a bias: measured +2.3e-4 per
    // collision at 10.08 steps per collision, where 1/m gives −4.4e-8 as
    // for two free beads (tolerance: the free pair's 1e-6).
    let (_, tau) = closed_form(KN, 0.0, bead_mass());
    let spc = 10.08;
    let h = tau / spc;
    let e: Vec<f64> = errors(h, 1.0, |gap| onto_fixed(h, gap, "Exact"))
        .iter()
        .map(|e| (1.0 + e).powi(2) - 1.0)
        .collect();
    eprintln!(
        "onto a fixed bead at {spc}: Exact mean {:+.3e} worst {:.3e}",
        mean(&e),
        worst(&e)
    );
    assert!(
        mean(&e).abs() < 1e-6,
        "mean energy error per collision {}",
        mean(&e)
    );
}

/// A bead dropped onto a wall at 1 m/s (μ = m): ε_n.
fn wall(h: f64, gap: f64, onset: &str) -> f64 {
    let z = R + gap;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h}), contact_onset: {onset}, energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN})) }},
        effects: [WallContact],
        bodies: [(material: "glass", source: Spheres([
            (position: (0.0, 0.0, {z}), radius: {R}, velocity: (0.0, 0.0, -1.0)),
        ]))],
        walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    )"#
    );
    let mut s = sim(&text);
    run_through_contact(&mut s, |s| R - s.res.state.dy[0].pos.z);
    s.res.state.dy[0].vel.z
}

#[test]
fn exact_onset_covers_wall_contacts() {
    // The wall damping C_n for μ = m is the pair's coefficient: the closed form at μ = m.
    let (eps, tau) = closed_form(KN, CN, bead_mass());
    let spc = 50.4;
    let h = tau / spc;
    let (_, w_s) = over_phases(h, eps, |gap| wall(h, gap, "Step"));
    let (m_e, w_e) = over_phases(h, eps, |gap| wall(h, gap, "Exact"));
    eprintln!(
        "bead on a wall at {spc}: Step worst {w_s:.3e}; Exact mean {m_e:+.3e} worst {w_e:.3e}"
    );
    assert!(w_e <= 3e-3, "Exact worst {w_e}");
    assert!(w_s > 4.0 * w_e, "Step {w_s} vs Exact {w_e}");
}

/// Two Hertz glass beads with `Restitution(0.5)` damping (ε_n = 0.5 at every speed).
fn hertz(h: f64, gap: f64, onset: &str) -> f64 {
    let x0 = R + 0.5 * gap;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h}), contact_onset: {onset}, energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: Hertz(youngs: 6.3e10, poisson: 0.2), damping: Restitution(0.5)) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)),
            (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: (-0.5, 0.0, 0.0)),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    run_collision(&mut s, |s| {
        2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length()
    })
}

#[test]
fn exact_onset_covers_the_hertz_law_and_its_scaled_dashpot() {
    let e_star = 6.3e10 / (2.0 * (1.0 - 0.04));
    let tau = sinter::laws::normal::hertz::hertz_time(e_star, bead_mass() / 2.0, 0.5 * R, 1.0, 0.0);
    let spc = 30.24;
    let h = tau / spc;
    let s = errors(h, 0.5, |gap| hertz(h, gap, "Step"));
    let e = errors(h, 0.5, |gap| hertz(h, gap, "Exact"));
    eprintln!(
        "Hertz at {spc} steps per undamped collision: Step mean {:+.3e} worst {:.3e} spread {:.3e}; Exact mean {:+.3e} worst {:.3e} spread {:.3e}",
        mean(&s),
        worst(&s),
        spread(&s),
        mean(&e),
        worst(&e),
        spread(&e)
    );
    // The Hertz force vanishes at touching, so only its √S-scaled dashpot
    // switches: a smaller onset error than the linear law's, on top of the
    // phase-independent bulk error of the step that both schemes share.
    assert!(
        worst(&e) < worst(&s),
        "Exact {} vs Step {}",
        worst(&e),
        worst(&s)
    );
    assert!(
        spread(&e) < 0.25 * spread(&s),
        "phase spread: Exact {} vs Step {}",
        spread(&e),
        spread(&s)
    );
}

/// Largest |ledger residual| (relative) over one damped two-bead collision at
/// `spc` steps per collision, onset at phase 0.37 of a step.
fn two_bead_residual(spc: f64, onset: &str) -> f64 {
    let (_, tau) = closed_form(KN, CN, bead_mass() / 2.0);
    let x0 = R + 0.5 * 3.37 * tau / spc;
    let dt = format!("run.dt=Auto(steps_per_collision: {spc})");
    let on = format!("run.contact_onset={onset}");
    let src = format!(
        "bodies[0].source=Spheres([(position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)), \
         (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: (-0.5, 0.0, 0.0))])"
    );
    let mut s = sim_with(
        &two_beads(),
        &[&dt, &on, &src, "run.duration=Steps(1000000)"],
    );
    s.prime().unwrap();
    let mut worst = 0.0f64;
    for _ in 0..(3.0 * spc) as usize {
        s.step().unwrap();
        let l = sinter::engine::ledger::report(&mut s.res);
        worst = worst.max(l.relative_residual.abs());
    }
    worst
}

#[test]
fn the_ledger_residual_does_not_grow_with_exact_onset() {
    for spc in [20.16, 50.4] {
        let st = two_bead_residual(spc, "Step");
        let ex = two_bead_residual(spc, "Exact");
        eprintln!("two beads at {spc}: max relative ledger residual Step {st:.3e}, Exact {ex:.3e}");
        assert!(ex <= st, "Exact {ex} vs Step {st}");
    }
}

/// Largest |ΔE|/E of a frictionless, undamped gas of 300 beads in a walled
/// box (25 % solid fraction) over 300 collision times at `spc` steps per collision.
fn gas_energy(onset: &str, spc: u32) -> f64 {
    let n = 300;
    let side = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) / 0.25).cbrt();
    let text = format!(
        r#"(
        run: (duration: Steps(100000000), dt: Auto(steps_per_collision: {spc}), seed: 3, contact_onset: {onset}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: [Contact, WallContact],
        bodies: [(name: "gas", material: "glass",
            source: RandomPacking(count: {n}, radius: Fixed({R}), min: (0.0, 0.0, 0.0), max: ({side}, {side}, {side}), speed: 1.0))],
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
    let mut worst = 0.0f64;
    let mut contacts = 0;
    for k in 1..=300 * spc {
        s.step().unwrap();
        contacts += s
            .res
            .contacts
            .pairs
            .hist
            .iter()
            .filter(|h| h.active)
            .count();
        if k % 2 == 0 {
            let l = sinter::engine::ledger::report(&mut s.res);
            worst = worst.max(((l.total() - l.initial_total) / l.initial_total).abs());
        }
    }
    assert!(
        contacts > 1000,
        "the gas must collide: {contacts} contact-steps"
    );
    worst
}

#[test]
fn a_frictionless_gas_keeps_its_energy_at_least_as_well_with_exact_onset() {
    // Undamped, the linear force vanishes at touching, so Step's switching
    // error is already second order here and its fluctuation is bounded. A
    // window booked wrongly (a missing or doubled part of an onset impulse)
    // is a first-order error per collision, and a window whose reach came
    // from the predicted speed fed each collision +5.5e-4 of its energy at
    // 10 steps per collision: this gas then reached 4.6e-3, against Step's
    // 1.8e-3 (now: 9.7e-4; at 20, 2.6e-4 against 3.2e-4).
    for spc in [10, 20] {
        let st = gas_energy("Step", spc);
        let ex = gas_energy("Exact", spc);
        eprintln!(
            "gas of 300 at {spc} steps per collision: max |ΔE|/E Step {st:.3e}, Exact {ex:.3e}"
        );
        assert!(ex <= st, "Exact {ex} vs Step {st} at {spc}");
        // And in absolute terms at 20, where the measured 2.6e-4 has room
        // to 1e-3 and a first-order booking error per collision does not.
        if spc == 20 {
            assert!(ex < 1e-3, "{ex} at {spc}");
        }
    }
}

#[test]
fn exact_onset_is_bit_identical_to_a_scene_without_the_field() {
    // Exact is the default: naming it changes nothing, naming Step does.
    let run = |sets: &[&str]| {
        let mut s = sim_with(&two_beads(), sets);
        s.prime().unwrap();
        for _ in 0..300 {
            s.step().unwrap();
        }
        s.res
            .state
            .dy
            .iter()
            .map(|d| (d.pos, d.vel))
            .collect::<Vec<_>>()
    };
    assert!(run(&[]) == run(&["run.contact_onset=Exact"]));
    assert!(run(&[]) != run(&["run.contact_onset=Step"]));
}

#[test]
fn a_bad_contact_onset_is_refused_with_its_location_and_the_valid_values() {
    let text = two_beads().replace(
        "log_interval: Steps(1),",
        "log_interval: Steps(1), contact_onset: Smooth,",
    );
    let e = sinter::scene::load_str(Path::new("two_beads.ron"), &text, &[])
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("two_beads.ron:")
            && e.contains("Smooth")
            && e.contains("Step")
            && e.contains("Exact"),
        "{e}"
    );
}
