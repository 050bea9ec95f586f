//! Rolling and twisting resistance (docs/physics.md §3): the 2012 constant-torque
//! laws against their closed forms, the no-energy-gain property, and the β
//! spring–dashpot–slider laws against the coupled-mode frequencies.

mod common;
use common::*;
use glam::DVec3;

const G: f64 = 9.81;

/// One bead resting on a floor (at its equilibrium overlap), with the given
/// rolling/twisting laws, floor stiffness `k_n` and initial velocity/spin.
fn on_floor(
    k_n: f64,
    mu_s: f64,
    rolling: &str,
    twisting: &str,
    damping: &str,
    v: DVec3,
    w: DVec3,
) -> (String, f64) {
    let m = bead_mass();
    let x_eq = m * G / k_n;
    let z = R - x_eq;
    let text = format!(
        r#"(
        run: (duration: Time(10.0), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {k_n}), damping: {damping},
                      tangential: Spring(mu_s: {mu_s}, c_t: 1.3), rolling: {rolling}, twisting: {twisting}) }},
        effects: [WallContact, Gravity(g: (0.0, 0.0, -{G}))],
        bodies: [(material: "glass", source: Spheres([(position: (0.0, 0.0, {z}), radius: {R},
            velocity: ({}, {}, {}), angular_velocity: ({}, {}, {}))]))],
        walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    )"#,
        v.x, v.y, v.z, w.x, w.y, w.z
    );
    (text, z)
}

#[test]
fn rolling_sphere_slows_at_the_closed_form_rate_and_stays_stopped() {
    let (mu_r, mu_s, v0) = (0.1, 0.5, 0.05);
    assert!(5.0 / 7.0 * mu_r <= mu_s, "no slip in this regime");
    let (text, l) = on_floor(
        KN,
        mu_s,
        &format!("ConstantTorque(mu_r: {mu_r})"),
        "None",
        "Coefficient(1.16)",
        DVec3::new(v0, 0.0, 0.0),
        DVec3::new(0.0, v0 / (R - bead_mass() * G / KN), 0.0),
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let decel = mu_r * G * l * l / (l * l + 0.4 * R * R);
    let t_stop = v0 / decel;
    let h = s.res.params.dt;
    let mut v = Vec::new();
    while s.res.clock.time < t_stop + (2000.0 + 10_000.0) * h {
        s.step().unwrap();
        v.push((
            s.res.clock.time,
            s.res.state.dy[0].vel.x,
            s.res.state.dy[0].omega.length(),
        ));
    }
    let at = |t: f64| v.iter().find(|p| p.0 >= t).unwrap();
    let (a, b) = (at(0.2 * t_stop), at(0.8 * t_stop));
    let rate = (a.1 - b.1) / (b.0 - a.0);
    eprintln!("rolling: decel {rate} vs {decel}, samples {}", v.len());
    assert!(
        (rate / decel - 1.0).abs() < 0.01,
        "deceleration {rate} vs closed form {decel}"
    );
    // Stopped at the closed-form time (to 1 %) ...
    let stop = v.iter().find(|p| p.2 < 1e-6).expect("the sphere stops").0;
    eprintln!(
        "rolling: stopped at {stop:.6e} s vs {t_stop:.6e} s ({:+.2e}, bound 1 %); max spin after +2000 h {:.2e} rad/s (bound 1e-9)",
        stop / t_stop - 1.0,
        v.iter()
            .filter(|p| p.0 >= t_stop + 2000.0 * h)
            .fold(0.0f64, |m, p| m.max(p.2))
    );
    assert!(
        ((stop - t_stop) / t_stop).abs() < 0.01,
        "stopped at {stop} s, closed form {t_stop} s"
    );
    // ... and stays stopped: no chatter, no creep.
    for p in v.iter().filter(|p| p.0 >= t_stop + 2000.0 * h) {
        assert!(
            p.2 < 1e-9,
            "spin {} rad/s at t = {} s after stopping",
            p.2,
            p.0
        );
    }
}

#[test]
fn rolling_friction_never_adds_energy_for_unequal_radii() {
    // A projectile-sized (1.535 mm) and a bead-sized sphere held pressed together,
    // spinning in the same sense at different rates. Frictionless tangential slot
    // so rolling is the only coupling: the paper's F_N × v_rot direction gains
    // ~1 % energy here; the relative-rotation couple must lose energy every step.
    for law in ["ConstantTorque(mu_r: 0.2)", "Beta(mu_r: 0.2, beta: 0.5)"] {
        let text = format!(
            r#"(
            run: (duration: Steps(4000), dt: Auto(steps_per_collision: 50)),
            materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}), rolling: {law}) }},
            effects: [Contact],
            bodies: [(material: "glass", motion: Fixed(spin_free: true), source: Spheres([
                (position: (0.0, 0.0, 0.0), radius: 1.535e-3, angular_velocity: (0.0, 80.0, 300.0)),
                (position: (3.9e-3, 0.0, 0.0), radius: {R}, angular_velocity: (0.0, 20.0, 100.0)),
            ]))],
        )"#
        );
        let mut s = sim(&text);
        s.prime().unwrap();
        let total = |s: &mut sinter::engine::sim::Simulation| {
            let l = sinter::engine::ledger::report(&mut s.res);
            l.kinetic_rotational + l.elastic_rolling
        };
        let e0 = total(&mut s);
        let mut e = e0;
        for k in 0..4000 {
            s.step().unwrap();
            let now = total(&mut s);
            assert!(
                now <= e * (1.0 + 1e-13),
                "{law}, step {k}: energy rose {e} → {now}"
            );
            e = now;
        }
        eprintln!(
            "{law}: rotational+rolling-spring energy {e0:.4e} -> {e:.4e} J, ratio {:.5} (never rose by > 1e-13 per step; end < 0.999)",
            e / e0
        );
        assert!(
            e < 0.999 * e0,
            "{law}: rolling friction did nothing ({e0} → {e})"
        );
    }
}

#[test]
fn twisting_friction_stops_a_spinning_sphere_in_the_implied_time() {
    // A soft floor so the contact circle (and the twisting torque) is sizeable.
    let (k_n, mu_t, w0) = (1000.0, 0.1, 10.0);
    let (text, _) = on_floor(
        k_n,
        0.5,
        "None",
        &format!("ConstantTorque(mu_t: {mu_t})"),
        "Coefficient(0.1)",
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, w0),
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let m = bead_mass();
    let x = m * G / k_n;
    let r_c = (R * R - (R - x).powi(2)).sqrt();
    let torque = mu_t * r_c * m * G;
    let t_stop = 0.4 * m * R * R * w0 / torque;
    let h = s.res.params.dt;
    let mut stop = None;
    while s.res.clock.time < t_stop + 12_000.0 * h {
        s.step().unwrap();
        let w = s.res.state.dy[0].omega.z;
        if stop.is_none() && w.abs() < 1e-9 {
            stop = Some(s.res.clock.time);
        }
        if s.res.clock.time > t_stop + 2000.0 * h {
            assert!(
                w.abs() < 1e-9,
                "spin {w} rad/s at {} s after stopping",
                s.res.clock.time
            );
        }
    }
    let stop = stop.expect("stops");
    eprintln!(
        "twisting: stopped at {stop:.6e} s vs implied {t_stop:.6e} s ({:+.2e}, bound 1 %)",
        stop / t_stop - 1.0
    );
    assert!(
        ((stop - t_stop) / t_stop).abs() < 0.01,
        "stopped at {stop} s, implied {t_stop} s"
    );
}

/// Frequencies of the coupled translation–spin modes of a sphere on a plane
/// held by a tangential spring k_t at lever arm l and a rolling spring k_r:
/// m ü = −k_t (u − l φ), I φ̈ = k_t l (u − l φ) − k_r φ.
fn coupled_modes(m: f64, i: f64, l: f64, k_t: f64, k_r: f64) -> [(f64, DVec3); 2] {
    // det(K − ω² M) = 0: (k_t − m w)(k_t l² + k_r − I w) − k_t² l² = 0, w = ω².
    let a = m * i;
    let b = -(m * (k_t * l * l + k_r) + i * k_t);
    let c = k_t * k_r;
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)];
    w.map(|w| {
        // Eigenvector (u, φ): (k_t − m w) u = k_t l φ.
        let phi = 1.0;
        let u = k_t * l * phi / (k_t - m * w);
        (w.sqrt(), DVec3::new(u, phi, 0.0))
    })
}

#[test]
fn beta_rolling_oscillates_at_the_coupled_mode_frequencies_below_the_cap() {
    let m = bead_mass();
    let i = 0.4 * m * R * R;
    let k_t = 2.0 / 7.0 * KN;
    let beta = 0.5;
    let k_r = KN * (beta * R).powi(2); // R* = s at a wall
    let (text, l) = on_floor(
        KN,
        0.5,
        &format!("Beta(mu_r: 0.1, beta: {beta})"),
        "None",
        "Undamped",
        DVec3::ZERO,
        DVec3::ZERO,
    );
    let text = text.replace("c_t: 1.3", "c_t: 0.0");
    for (omega, mode) in coupled_modes(m, i, l, k_t, k_r) {
        let mut s = sim(&text);
        s.prime().unwrap();
        // Let the contact become persistent (older than one collision time) at rest.
        for _ in 0..200 {
            s.step().unwrap();
        }
        // Kick it along the mode shape: tiny, far below the caps.
        let amp = 1e-6 / mode.y.abs().max(mode.x.abs() / l);
        {
            let w = s.world_mut();
            for (v, spin) in w.query_mut::<(
                &mut sinter::engine::components::Velocity,
                &mut sinter::engine::components::AngularVelocity,
            )>() {
                v.0 = DVec3::new(mode.x * amp * omega, 0.0, 0.0);
                spin.0 = DVec3::new(0.0, mode.y * amp * omega, 0.0);
            }
        }
        // Period from upward zero crossings of the centre velocity.
        let mut crossings = Vec::new();
        let mut prev = (s.res.clock.time, f64::NAN);
        for _ in 0..40_000 {
            s.step().unwrap();
            let now = (s.res.clock.time, s.res.state.dy[0].vel.x);
            if prev.1 < 0.0 && now.1 >= 0.0 {
                crossings.push(prev.0 + (now.0 - prev.0) * (-prev.1) / (now.1 - prev.1));
            }
            prev = now;
            if crossings.len() > 12 {
                break;
            }
        }
        assert!(crossings.len() > 10, "no oscillation seen");
        let period = (crossings.last().unwrap() - crossings[1]) / (crossings.len() - 2) as f64;
        let measured = 2.0 * std::f64::consts::PI / period;
        eprintln!(
            "beta mode {omega} measured {measured}, crossings {}",
            crossings.len()
        );
        assert!(
            (measured / omega - 1.0).abs() < 0.01,
            "mode ω = {omega:.1} rad/s, measured {measured:.1}"
        );
    }
}

#[test]
fn beta_rolling_above_the_cap_slides_at_the_cap_torque() {
    let (mu_r, beta, v0) = (0.1, 0.5, 0.05);
    let (text, l) = on_floor(
        KN,
        0.5,
        &format!("Beta(mu_r: {mu_r}, beta: {beta})"),
        "None",
        "Coefficient(1.16)",
        DVec3::new(v0, 0.0, 0.0),
        DVec3::new(0.0, v0 / (R - bead_mass() * G / KN), 0.0),
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let m = bead_mass();
    let cap = mu_r * beta * R * m * G;
    let decel = cap * l / (0.4 * m * R * R + m * l * l);
    let t_stop = v0 / decel;
    let mut v = Vec::new();
    while s.res.clock.time < 0.8 * t_stop {
        s.step().unwrap();
        v.push((s.res.clock.time, s.res.state.dy[0].vel.x));
    }
    let at = |t: f64| v.iter().find(|p| p.0 >= t).unwrap();
    let (a, b) = (at(0.2 * t_stop), at(0.7 * t_stop));
    let rate = (a.1 - b.1) / (b.0 - a.0);
    eprintln!(
        "beta above cap: decel {rate:.5e} vs cap-torque {decel:.5e} ({:+.2e}, bound 1 %)",
        rate / decel - 1.0
    );
    assert!(
        (rate / decel - 1.0).abs() < 0.01,
        "deceleration {rate} vs cap-torque closed form {decel}"
    );
}
