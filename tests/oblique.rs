//! Oblique impacts: energy with the tangential spring, the ledger with slip
//! and damping, tangential restitution against its closed form, and the
//! angular momentum of a cluster with every friction law on.

mod common;
use common::*;
use glam::DVec3;

fn pair_scene(angle_deg: f64, h: f64, gap: f64, material: &str) -> String {
    // Sphere 1 moves at 0.5 m/s towards a resting sphere 0, hitting it with
    // the contact normal at `angle` from the velocity.
    let a = angle_deg.to_radians();
    let d = 2.0 * R + gap;
    let (x, y) = (-d * a.cos(), d * a.sin());
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h})),
        materials: {{ "glass": {material} }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (0.0, 0.0, 0.0), radius: {R}),
            (position: ({x}, {y}, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)),
        ]))],
    )"#
    )
}

fn wall_scene(angle_deg: f64, h: f64, gap: f64, material: &str) -> String {
    let a = angle_deg.to_radians();
    let v = DVec3::new(0.5 * a.sin(), 0.0, -0.5 * a.cos());
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h})),
        materials: {{ "glass": {material} }},
        effects: [WallContact],
        bodies: [(material: "glass", source: Spheres([(position: (0.0, 0.0, {}), radius: {R}, velocity: ({}, 0.0, {}))]))],
        walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    )"#,
        R + gap,
        v.x,
        v.z
    )
}

/// Run until every contact has ended; return the ledger.
fn run_collision(text: &str) -> sinter::engine::resources::EnergyLedger {
    let mut s = sim(text);
    s.prime().unwrap();
    let mut touched = false;
    for _ in 0..400_000 {
        s.step().unwrap();
        let active = s
            .res
            .contacts
            .pairs
            .hist
            .iter()
            .chain(&s.res.contacts.wall_pairs.hist)
            .any(|h| h.active);
        touched |= active;
        if touched && !active {
            break;
        }
    }
    assert!(touched, "no contact happened");
    sinter::engine::ledger::report(&mut s.res)
}

const ELASTIC_STICKY: &str =
    "(density: 2500.0, normal: Linear(k_n: 5.91e4), tangential: Spring(mu_s: 1e6, c_t: 0.0))";
const LOSSY: &str = "(density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16), tangential: Spring(mu_s: 0.15, c_t: 1.3))";

#[test]
fn no_slip_undamped_oblique_impacts_conserve_energy() {
    // Two measures: the mechanical energy change (which also contains the
    // tangential-spring energy the model drops when a contact ends with S ≠ 0,
    // a model effect, not an integration error), and the ledger residual with
    // that drop booked, which is the integrator's own error. One collision's
    // error depends on the contact phase, so each check takes the worst of 8.
    let mu = bead_mass() / 2.0;
    let (_, tau) = closed_form(KN, 0.0, mu);
    let (_, tau_w) = closed_form(KN, 0.0, bead_mass());
    for angle in [10.0, 30.0, 45.0, 60.0, 80.0] {
        for (kind, tau) in [("pair", tau), ("wall", tau_w)] {
            let mut worst = Vec::new();
            let mut mech = Vec::new();
            for spc in [50.3, 100.6] {
                let h = tau / spc;
                let mut w: f64 = 0.0;
                let mut wde: f64 = 0.0;
                for k in 0..8 {
                    // 0.5 m/s approach: this gap puts the onset at phase (k + ½)/8.
                    let gap = 0.5 * h * (1.0 + (k as f64 + 0.5) / 8.0) / angle_factor(kind, angle);
                    let text = if kind == "pair" {
                        pair_scene(angle, h, gap, ELASTIC_STICKY)
                    } else {
                        wall_scene(angle, h, gap, ELASTIC_STICKY)
                    };
                    let l = run_collision(&text);
                    assert_eq!(l.dissipated_normal_damping, 0.0);
                    let de = (l.total() - l.initial_total) / l.initial_total;
                    assert!(
                        de <= 1e-3,
                        "{kind} at {angle}°, {spc} spc: energy gained {de:.2e}"
                    );
                    assert!(
                        de.abs() <= 1e-3,
                        "{kind} at {angle}°, {spc} spc: |ΔE|/E = {de:.2e}"
                    );
                    w = w.max(l.relative_residual.abs());
                    wde = wde.max(de.abs());
                }
                eprintln!("{kind} {angle}° {spc} spc: worst |ΔE|/E {wde:.2e}");
                worst.push(w);
                mech.push(wde);
            }
            eprintln!(
                "{kind} {angle}°: worst ledger residual {:.2e} (50 spc), {:.2e} (100 spc)",
                worst[0], worst[1]
            );
            assert!(worst[0] <= 1e-3);
            assert!(
                worst[1] < 0.5 * worst[0],
                "{kind} at {angle}°: integration error must shrink with dt: {worst:?}"
            );
            // |ΔE| tends to the spring energy a contact ending with S ≠ 0
            // drops, which does not vanish with dt: once the coarse step is
            // within 1e-4 of it there is no fall to demand (wall at 60°:
            // 8.1e-5 at 50 spc with `Exact`, 8.9e-5 at 100 with either onset).
            assert!(
                mech[1] < mech[0] || mech[0] <= 1e-4,
                "{kind} at {angle}°: |ΔE| must shrink with dt: {mech:?}"
            );
        }
    }
}

/// Approach speed along the normal per unit speed (phase spacing of the gap).
fn angle_factor(_kind: &str, angle: f64) -> f64 {
    angle.to_radians().cos().max(0.1)
}

#[test]
fn slip_and_damping_losses_match_the_ledger() {
    let mu = bead_mass() / 2.0;
    let (_, tau) = closed_form(KN, CN, mu);
    let h = tau / 50.3;
    for angle in [20.0, 50.0, 75.0] {
        for kind in ["pair", "wall"] {
            let text = if kind == "pair" {
                pair_scene(angle, h, 0.5 * h, LOSSY)
            } else {
                wall_scene(angle, h, 0.5 * h, LOSSY)
            };
            let l = run_collision(&text);
            let ke_loss = l.initial_total - (l.kinetic_translational + l.kinetic_rotational);
            let booked = l.dissipated() + l.elastic_tangential + l.elastic_normal;
            assert!(
                l.dissipated_sliding > 0.0 || angle < 30.0,
                "{kind} {angle}°: expected sliding"
            );
            let rel = (booked - ke_loss) / ke_loss;
            eprintln!(
                "{kind} {angle}°: KE loss {ke_loss:.4e} J, booked {booked:.4e} J (slip {:.3e}), rel {rel:+.2e}",
                l.dissipated_sliding
            );
            assert!(
                rel.abs() < 0.01,
                "{kind} at {angle}°: ledger {booked} vs KE loss {ke_loss}"
            );
        }
    }
}

#[test]
#[ignore = "diagnostic"]
fn diag_energy_vs_dt() {
    let mu = bead_mass() / 2.0;
    let (_, tau) = closed_form(KN, 0.0, mu);
    for mat in [
        ELASTIC_STICKY,
        "(density: 2500.0, normal: Linear(k_n: 5.91e4))",
    ] {
        for angle in [0.0, 10.0, 45.0] {
            for spc in [25.15, 50.3, 100.6, 201.2, 402.4] {
                let h = tau / spc;
                let l = run_collision(&pair_scene(angle, h, 1.37 * h * 0.5, mat));
                eprintln!(
                    "{} {angle}° {spc}: ΔE/E {:+.3e} slide {:.3e} resid {:+.3e}",
                    mat.len(),
                    (l.total() - l.initial_total) / l.initial_total,
                    l.dissipated_sliding / l.initial_total,
                    l.relative_residual
                );
            }
        }
    }
}

/// Tangential restitution of a no-slip two-sphere collision: the relative
/// tangential velocity of the contact points obeys m_t S̈ = −k_t S − C_t Ṡ,
/// 1/m_t = 1/m_i + 1/m_j + l_i²/I_i + l_j²/I_j, over the normal contact time τ.
/// With α_t = C_t/(2 m_t), ω_t = sqrt(k_t/m_t − α_t²):
/// ε_t = −e^{−α_t τ} (cos ω_t τ − (α_t/ω_t) sin ω_t τ)   (the regime of the 2012 paper's Eq. 35).
#[test]
fn tangential_restitution_matches_the_damped_oscillator_closed_form() {
    let m = bead_mass();
    let mu = m / 2.0;
    let c_t = 0.2; // underdamped: α_t/ω_0t ≈ 0.17
    let k_t = 2.0 / 7.0 * KN;
    let m_t = 1.0 / (2.0 / m + 2.0 * R * R / (0.4 * m * R * R));
    let (alpha_t, w0t) = (c_t / (2.0 * m_t), (k_t / m_t).sqrt());
    assert!(alpha_t < w0t);
    let wt = (w0t * w0t - alpha_t * alpha_t).sqrt();
    let (_, tau) = closed_form(KN, CN, mu);
    let eps_t = -(-alpha_t * tau).exp() * ((wt * tau).cos() - alpha_t / wt * (wt * tau).sin());
    let h = tau / 50.3;
    let (vn, vt) = (0.1, 0.05);
    let mut errs = Vec::new();
    for k in 0..24 {
        let gap = vn * h * (2.0 + (k as f64 + 0.5) / 24.0);
        let text = format!(
            r#"(
            run: (duration: Steps(100000), dt: Fixed({h})),
            materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                          tangential: Spring(mu_s: 1e6, c_t: {c_t})) }},
            effects: [Contact],
            bodies: [(material: "glass", source: Spheres([
                (position: (0.0, 0.0, 0.0), radius: {R}),
                (position: ({}, 0.0, 0.0), radius: {R}, velocity: (-{vn}, {vt}, 0.0)),
            ]))],
        )"#,
            2.0 * R + gap
        );
        let mut s = sim(&text);
        s.prime().unwrap();
        let mut touched = false;
        loop {
            s.step().unwrap();
            let active = s.res.contacts.pairs.hist.iter().any(|h| h.active);
            touched |= active;
            if touched && !active {
                break;
            }
        }
        // Contact-point velocities at separation (lever arms = radii).
        let (a, b) = (s.res.state.dy[0], s.res.state.dy[1]);
        let n = (b.pos - a.pos).normalize();
        let u = b.vel - a.vel + R * n.cross(b.omega) + R * n.cross(a.omega);
        let ut = u - u.dot(n) * n;
        let measured = -ut.y / vt;
        errs.push(measured / eps_t - 1.0);
    }
    let m_err = mean(&errs);
    let worst = errs.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    eprintln!("ε_t closed form {eps_t:.5}: mean error {m_err:+.2e}, worst {worst:.2e}");
    assert!(m_err.abs() < 5e-3, "mean ε_t error {m_err}");
    assert!(worst < 3e-2, "worst ε_t error {worst}");
}

/// Angular momentum of an isolated frictional cluster with every friction
/// law on: the torque couples of rolling and twisting and the post-kick
/// impulses are equal and opposite, so L is conserved to round-off.
#[test]
fn cluster_with_rolling_and_twisting_conserves_angular_momentum() {
    for (roll, twist) in [
        ("ConstantTorque(mu_r: 0.1)", "ConstantTorque(mu_t: 0.05)"),
        ("Beta(mu_r: 0.1)", "Beta(mu_t: 0.05)"),
    ] {
        // A touching 3×3×3 block squeezed inwards, with random spins: the
        // contacts last many collision times, so rolling and twisting engage.
        let mut spheres = String::new();
        for k in 0..27u32 {
            let p = DVec3::new(
                (k % 3) as f64 - 1.0,
                ((k / 3) % 3) as f64 - 1.0,
                (k / 9) as f64 - 1.0,
            );
            let f = |a: u32| (a.wrapping_mul(2654435761u32) % 1000) as f64 / 1000.0 - 0.5;
            let x = p * 2.0 * R;
            let v = -0.05 * p + 0.02 * DVec3::new(f(k), f(k + 100), f(k + 200));
            let w = 300.0 * DVec3::new(f(k + 300), f(k + 400), f(k + 500));
            spheres.push_str(&format!(
                "(position: ({}, {}, {}), radius: {R}, velocity: ({}, {}, {}), angular_velocity: ({}, {}, {})),\n",
                x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z
            ));
        }
        let text = format!(
            r#"(
            run: (duration: Steps(2000), dt: Auto(steps_per_collision: 50)),
            materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),
                          tangential: Spring(mu_s: 0.3, c_t: 1.3), rolling: {roll}, twisting: {twist}) }},
            effects: [Contact],
            bodies: [(material: "glass", source: Spheres([{spheres}]))],
        )"#
        );
        let mut s = sim(&text);
        s.prime().unwrap();
        // L and the sum of the magnitudes of its terms (the round-off scale).
        let lmom = |s: &sinter::engine::sim::Simulation| -> (DVec3, f64) {
            let st = &s.res.state;
            let mut l = DVec3::ZERO;
            let mut scale = 0.0;
            for k in 0..st.len() {
                let a = st.dy[k].pos.cross(st.mass[k] * st.dy[k].vel);
                let b = st.inertia[k] * st.dy[k].omega;
                l += a + b;
                scale += a.length() + b.length();
            }
            (l, scale)
        };
        let (l0, scale) = lmom(&s);
        let mut worst: f64 = 0.0;
        let mut roll_active = 0usize;
        for _ in 0..2000 {
            s.step().unwrap();
            worst = worst.max((lmom(&s).0 - l0).length() / scale);
            roll_active = roll_active.max(
                s.res
                    .contacts
                    .pairs
                    .friction
                    .iter()
                    .filter(|o| o.roll_cap > 0.0)
                    .count(),
            );
        }
        eprintln!("persistent contacts with constant-torque orders: up to {roll_active}");
        let l = sinter::engine::ledger::report(&mut s.res);
        eprintln!(
            "{roll}/{twist}: worst |ΔL|/|L| = {worst:.2e}; rolling {:.2e} J, twisting {:.2e} J dissipated",
            l.dissipated_rolling, l.dissipated_twisting
        );
        assert!(
            l.dissipated_rolling > 0.0 && l.dissipated_twisting > 0.0,
            "rolling and twisting must act"
        );
        assert!(worst < 1e-13, "{roll}/{twist}: |ΔL| / Σ|L terms| = {worst}");
    }
}
