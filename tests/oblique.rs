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
fn run_collision(text: &str) -> sinter::resources::EnergyLedger {
    let mut s = sim(text);
    s.prime().unwrap();
    let mut touched = false;
    for _ in 0..400_000 {
        s.step().unwrap();
        let active = s
            .res
            .pairs
            .hist
            .iter()
            .chain(&s.res.wall_pairs.hist)
            .any(|h| h.active);
        touched |= active;
        if touched && !active {
            break;
        }
    }
    assert!(touched, "no contact happened");
    sinter::energy::report(&mut s.res)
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
            assert!(
                mech[1] < mech[0],
                "{kind} at {angle}°: |ΔE| must shrink with dt: {mech:?}"
            );
        }
    }
}

/// Approach speed along the normal per unit speed (phase spacing of the gap).
fn angle_factor(kind: &str, angle: f64) -> f64 {
    if kind == "pair" {
        angle.to_radians().cos().max(0.1)
    } else {
        angle.to_radians().cos().max(0.1)
    }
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
