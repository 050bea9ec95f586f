//! Tangential friction: it removes energy, it leaves rolling alone, and a
//! sliding sphere obeys the Coulomb closed forms (docs/physics.md §2–3).

mod common;
use common::*;

fn pressed_pair(w_left: f64, w_right: f64) -> String {
    // Held in place 1 % of a radius into each other, spins free.
    let x = R - 0.005 * R;
    format!(
        r#"(
        run: (duration: Steps(20000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: 0.5, c_t: 1.3)) }},
        effects: [Contact],
        bodies: [(material: "glass", motion: Fixed(spin_free: true), source: Spheres([
            (position: (-{x}, 0.0, 0.0), radius: {R}, angular_velocity: (0.0, 0.0, {w_left})),
            (position: ({x}, 0.0, 0.0), radius: {R}, angular_velocity: (0.0, 0.0, {w_right})),
        ]))],
    )"#
    )
}

fn spin_energy(s: &sinter::engine::sim::Simulation) -> f64 {
    let st = &s.res.state;
    (0..st.len())
        .map(|k| 0.5 * st.inertia[k] * st.dy[k].omega.length_squared())
        .sum()
}

#[test]
fn friction_slows_spheres_spinning_in_the_same_sense() {
    // Same sense: the surfaces slide past each other at 2 l ω, so friction
    // must take energy out (with the wrong sign of docs/physics.md §2 it adds spin).
    // Spin energy is traded with the tangential spring once sliding stops, so
    // the monotone quantity is spin + spring energy.
    let mut s = sim(&pressed_pair(100.0, 100.0));
    s.prime().unwrap();
    let total = |s: &mut sinter::engine::sim::Simulation| {
        let l = sinter::engine::ledger::report(&mut s.res);
        l.kinetic_rotational + l.elastic_tangential
    };
    let e0 = total(&mut s);
    let mut e = e0;
    let mut slid = 0;
    for k in 0..2000 {
        s.step().unwrap();
        let now = total(&mut s);
        assert!(
            now <= e * (1.0 + 1e-12),
            "step {k}: friction added energy ({e} → {now})"
        );
        e = now;
        let w = s.res.state.dy[0].omega.z;
        if k < 5 {
            assert!(
                w > 0.0 && w < 100.0,
                "spin must decrease while sliding, got {w}"
            );
        }
        slid += (w > 1.0) as usize;
    }
    eprintln!(
        "same sense: slid {slid} steps, spin+spring energy {e0:.3e} -> {e:.3e} J ({:.2e} of initial, bound 1e-3)",
        e / e0
    );
    assert!(slid > 3, "the spheres slid for {slid} steps");
    assert!(e < 1e-3 * e0, "spins did not stop: {e0} → {e}");
    assert!(spin_energy(&s) < 1e-3 * e0);
}

#[test]
fn counter_rotating_equal_spheres_roll_without_slip() {
    // Opposite senses at equal rates: the contact points move together (gears).
    let mut s = sim(&pressed_pair(100.0, -100.0));
    s.prime().unwrap();
    let e0 = spin_energy(&s);
    for _ in 0..2000 {
        s.step().unwrap();
    }
    let e = spin_energy(&s);
    eprintln!(
        "counter-rotating: |dE|/E = {:.2e} (bound 1e-12), |S| = {:.2e} m (bound 1e-15)",
        ((e - e0) / e0).abs(),
        s.res.contacts.pairs.hist[0].s.length()
    );
    assert!(
        ((e - e0) / e0).abs() < 1e-12,
        "rolling contact lost energy: {e0} → {e}"
    );
    assert!(
        s.res.contacts.pairs.hist[0].s.length() < 1e-15,
        "tangential spring loaded: {:?}",
        s.res.contacts.pairs.hist[0].s
    );
}

#[test]
fn sliding_sphere_decelerates_at_mu_g_and_rolls_at_five_sevenths() {
    let (mu_s, g, v0) = (0.3, 9.81, 0.5);
    let m = bead_mass();
    let x_eq = m * g / KN; // resting overlap: the normal force carries the weight
    let z = R - x_eq;
    let text = format!(
        r#"(
        run: (duration: Time(0.12), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                      tangential: Spring(mu_s: {mu_s}, c_t: 1.3)) }},
        effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -{g}))],
        bodies: [(material: "glass", source: Spheres([(position: (0.0, 0.0, {z}), radius: {R}, velocity: ({v0}, 0.0, 0.0))]))],
        walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    // Closed forms with the actual lever arm l = s − x.
    let l = z;
    let inertia = 0.4 * m * R * R;
    let ratio = m * l * l / inertia;
    let t_roll = v0 / (mu_s * g * (1.0 + ratio));
    let v_roll = v0 * ratio / (1.0 + ratio);
    let mut samples = Vec::new();
    let mut stuck_at = None;
    while s.res.clock.time < 0.12 {
        s.step().unwrap();
        let d = s.res.state.dy[0];
        samples.push((s.res.clock.time, d.vel.x));
        let slip = d.vel.x - d.omega.y * l;
        if stuck_at.is_none() && slip.abs() < 1e-6 {
            stuck_at = Some(s.res.clock.time);
        }
    }
    // Deceleration over the middle of the sliding phase.
    let (ta, tb) = (0.2 * t_roll, 0.8 * t_roll);
    let va = samples.iter().find(|p| p.0 >= ta).unwrap();
    let vb = samples.iter().find(|p| p.0 >= tb).unwrap();
    let decel = (va.1 - vb.1) / (vb.0 - va.0);
    eprintln!(
        "sliding: decel/(mu g) - 1 = {:+.2e} (bound 1e-4); roll onset {stuck_at:?} s vs {t_roll:.6e} s (bound 2 %); final v/v_roll - 1 = {:+.2e} (bound 1e-4)",
        decel / (mu_s * g) - 1.0,
        samples.last().unwrap().1 / v_roll - 1.0
    );
    assert!(
        (decel / (mu_s * g) - 1.0).abs() < 1e-4,
        "deceleration {decel} vs μ g = {}",
        mu_s * g
    );
    let stuck = stuck_at.expect("starts rolling");
    assert!(
        ((stuck - t_roll) / t_roll).abs() < 2e-2,
        "rolling starts at {stuck} s, closed form {t_roll} s"
    );
    let v_end = samples.last().unwrap().1;
    assert!(
        (v_end / v_roll - 1.0).abs() < 1e-4,
        "rolling speed {v_end} vs (5/7-like) {v_roll}"
    );
    assert!((v_roll / v0 - 5.0 / 7.0).abs() < 1e-4);
}
