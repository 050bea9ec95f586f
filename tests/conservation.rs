//! Conservation laws: energy of a frictionless undamped gas, linear and
//! angular momentum to round-off.

mod common;
use common::*;
use glam::DVec3;

/// A frictionless, undamped gas of `n` beads at 1 m/s in a box (walls optional).
fn gas(n: u64, walls: bool, spc: f64, seed: u64) -> String {
    let side = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) / 0.25).cbrt();
    let wall_list = if walls {
        format!(
            r#"walls: [
            (name: "x0", point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass"),
            (name: "x1", point: ({side}, 0.0, 0.0), normal: (-1.0, 0.0, 0.0), material: "glass"),
            (name: "y0", point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0), material: "glass"),
            (name: "y1", point: (0.0, {side}, 0.0), normal: (0.0, -1.0, 0.0), material: "glass"),
            (name: "z0", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
            (name: "z1", point: (0.0, 0.0, {side}), normal: (0.0, 0.0, -1.0), material: "glass"),
        ],"#
        )
    } else {
        String::new()
    };
    let effects = if walls {
        "[Contact, WallContact]"
    } else {
        "[Contact]"
    };
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: {spc}), seed: {seed}),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN})) }},
        effects: {effects},
        bodies: [(name: "gas", material: "glass",
            source: RandomPacking(count: {n}, radius: Fixed({R}), min: (0.0, 0.0, 0.0), max: ({side}, {side}, {side}), speed: 1.0))],
        {wall_list}
    )"#
    )
}

/// Largest relative energy error seen over `steps` steps, sampled every `every`.
fn energy_error(text: &str, steps: u64, every: u64) -> Vec<f64> {
    let mut s = sim(text);
    s.prime().unwrap();
    let mut errs = Vec::new();
    for k in 1..=steps {
        s.step().unwrap();
        if k % every == 0 {
            let l = sinter::engine::ledger::report(&mut s.res);
            assert_eq!(l.dissipated(), 0.0);
            errs.push(((l.total() - l.initial_total) / l.initial_total).abs());
        }
    }
    errs
}

#[test]
fn gas_energy_error_is_small_second_order_and_not_secular() {
    // Same simulated time at 50 and 100 steps per collision.
    let e50 = energy_error(&gas(1000, true, 50.0, 3), 20_000, 10);
    let e100 = energy_error(&gas(1000, true, 100.0, 3), 40_000, 20);
    let m50 = e50.iter().copied().fold(0.0, f64::max);
    let m100 = e100.iter().copied().fold(0.0, f64::max);
    eprintln!("max relative energy error: {m50:.3e} at 50 spc, {m100:.3e} at 100 spc");
    assert!(m50 < 1e-3, "{m50}");
    let ratio = m50 / m100;
    assert!(
        (3.0..5.5).contains(&ratio),
        "halving dt should cut the error ~4×, got {ratio}"
    );
}

#[test]
fn gas_energy_has_no_secular_growth_over_1e5_steps() {
    let e = energy_error(&gas(1000, true, 50.0, 5), 100_000, 100);
    let half = e.len() / 2;
    let first = e[..half].iter().copied().fold(0.0, f64::max);
    let second = e[half..].iter().copied().fold(0.0, f64::max);
    eprintln!("max error first half {first:.3e}, second half {second:.3e}");
    assert!(second < 1e-3 && first < 1e-3);
    // A secular drift would make the second half clearly worse.
    assert!(
        second < 2.0 * first + 1e-5,
        "energy error grows: {first:.3e} → {second:.3e}"
    );
}

fn momentum(s: &sinter::engine::sim::Simulation) -> (DVec3, f64) {
    let st = &s.res.state;
    let mut p = DVec3::ZERO;
    let mut scale = 0.0;
    for k in 0..st.len() {
        p += st.mass[k] * st.dy[k].vel;
        scale += st.mass[k] * st.dy[k].vel.length();
    }
    (p, scale)
}

#[test]
fn linear_momentum_conserved_to_round_off_without_walls() {
    let mut s = sim(&gas(1000, false, 50.0, 7));
    s.prime().unwrap();
    let (p0, scale) = momentum(&s);
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        s.step().unwrap();
        worst = worst.max((momentum(&s).0 - p0).length() / scale);
    }
    eprintln!("worst |ΔP| / Σ m|v| = {worst:.3e}");
    assert!(worst < 1e-13, "{worst}");
    assert!(s.res.diag.neighbour_rebuilds > 1);
}

fn angular_momentum(s: &sinter::engine::sim::Simulation) -> DVec3 {
    let st = &s.res.state;
    (0..st.len())
        .map(|k| st.dy[k].pos.cross(st.mass[k] * st.dy[k].vel) + st.inertia[k] * st.dy[k].omega)
        .sum()
}

#[test]
fn angular_momentum_conserved_in_oblique_frictional_collision() {
    // Off-centre, spinning, frictional and damped: every torque term is active.
    let text = format!(
        r#"(
        run: (duration: Steps(4000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: 0.3, c_t: 1.3)) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-2.6e-3, -1.5e-3, 0.3e-3), radius: {R}, velocity: (0.6, 0.1, 0.0), angular_velocity: (50.0, -20.0, 300.0)),
            (position: (2.6e-3, 1.5e-3, 0.0), radius: 2.0e-3, velocity: (-0.4, 0.0, 0.05), angular_velocity: (0.0, 100.0, -40.0)),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let l0 = angular_momentum(&s);
    let mut worst: f64 = 0.0;
    let mut touched = false;
    for _ in 0..4000 {
        s.step().unwrap();
        touched |= s
            .res
            .contacts
            .pairs
            .hist
            .iter()
            .any(|h| h.active && h.s != DVec3::ZERO);
        worst = worst.max((angular_momentum(&s) - l0).length() / l0.length());
    }
    eprintln!("worst |ΔL| / |L| = {worst:.3e}");
    assert!(
        touched,
        "the spheres must touch with a loaded tangential spring"
    );
    assert!(worst < 1e-13, "{worst}");
}
