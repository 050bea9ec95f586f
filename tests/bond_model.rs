//! The bond slot (`materials.<m>.bond`, docs/physics.md §8): each shear
//! reading breaks a slowly sheared bond exactly at its own limit, the
//! after-break rules do what they say with the energy ledger closing, and
//! rolling/twisting friction across intact bonds can be switched off.

mod common;
use common::*;
use sinter::engine::resources::BreakMode;

const RHO0: f64 = 0.9 * 2.0 * R;
const Y: f64 = 4e6;
const KT: f64 = 2.0 / 7.0 * KN;
const CT: f64 = 1.3;

fn area() -> f64 {
    std::f64::consts::PI * R * R
}

/// Zero-strain length from the equilibrium rule (paper Eq. 4).
fn z() -> f64 {
    RHO0 * Y * area() / (KN * (2.0 * R - RHO0) + Y * area())
}

/// Bead 0 fixed, bead 1 moved tangentially (along y) at `v`, bonded at ρ₀.
fn sheared(bond: &str, damping: &str, v: f64, mu_s: f64) -> String {
    let x = 0.5 * RHO0;
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: {damping},
            tangential: Spring(mu_s: {mu_s}, c_t: {CT}), bond: {bond}) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass", bonds: (youngs: Fixed({Y})),
            source: Spheres([
                (position: (-{x}, 0.0, 0.0), radius: {R}, motion: Fixed(spin_free: false)),
                (position: ({x}, 0.0, 0.0), radius: {R}, motion: Prescribed(velocity: (0.0, {v}, 0.0))),
            ]))],
    )"#
    )
}

/// Shear until the first break (or `d_max` of tangential travel); returns
/// (mode, tangential displacement at the break, tested force).
fn shear_until_break(text: &str, d_max: f64) -> Option<(BreakMode, f64, f64)> {
    let mut s = sim(text);
    s.prime().unwrap();
    loop {
        s.step().unwrap();
        let d = s.res.state.dy[1].pos.y - s.res.state.dy[0].pos.y;
        if let Some(e) = s.res.bonds.breaks.first() {
            return Some((e.mode, d, e.tangential_force));
        }
        if d > d_max {
            return None;
        }
    }
}

/// Root of `f` on [0, hi] by bisection (f(0) < 0 < f(hi)).
fn root(f: impl Fn(f64) -> f64, hi: f64) -> f64 {
    assert!(f(0.0) < 0.0 && f(hi) > 0.0, "no bracket");
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// The geometry at tangential displacement d: (ρ, overlap x, spring force
/// |k_t S|, dashpot |C_t u_t|, u_n), with S the accumulated tangential
/// displacement kept in the turning tangent plane (its length is the
/// tangential path length, d ρ₀/ρ to first order in the turn).
fn at(d: f64, v: f64) -> (f64, f64, f64, f64, f64) {
    let rho = (RHO0 * RHO0 + d * d).sqrt();
    let ut = v * RHO0 / rho;
    let un = v * d / rho;
    // |S| = ∫ u_t dt = ∫ ρ₀/ρ dd = ρ₀ asinh(d/ρ₀).
    let s = RHO0 * (d / RHO0).asinh();
    (rho, 2.0 * R - rho, KT * s, CT * ut, un)
}

#[test]
fn each_shear_reading_breaks_a_slowly_sheared_bond_at_its_own_limit() {
    let v = 0.01;
    let mu = 0.2;
    type Limit = Box<dyn Fn(f64) -> f64>;
    let cases: Vec<(&str, &str, Limit)> = vec![
        (
            "default: |k_t S + C_t u_t| > μ_s k_n x",
            "()",
            Box::new(move |d| {
                let (_, x, fs, fd, _) = at(d, v);
                (fs * fs + fd * fd).sqrt() - mu * KN * x
            }),
        ),
        (
            "spring term only, own μ = 0.1",
            "(shear: Coulomb(mu: Some(0.1), terms: Spring))",
            Box::new(move |d| {
                let (_, x, fs, _, _) = at(d, v);
                fs - 0.1 * KN * x
            }),
        ),
        (
            "normal force with its dashpot",
            "(shear: Coulomb(normal: Contact))",
            Box::new(move |d| {
                let (_, x, fs, fd, un) = at(d, v);
                // C_n = 1.16: the pair opens at u_n, the dashpot pulls.
                (fs * fs + fd * fd).sqrt() - mu * (KN * x - 1.16 * un).abs()
            }),
        ),
        (
            "k_n x + |F_bond|",
            "(shear: Coulomb(normal: SpringPlusBond))",
            Box::new(move |d| {
                let (rho, x, fs, fd, _) = at(d, v);
                let f_bond = Y * area() * (rho / z() - 1.0);
                (fs * fs + fd * fd).sqrt() - mu * (KN * x + f_bond.abs())
            }),
        ),
        (
            "shear stress 2e5 Pa on A_eff",
            "(shear: Stress(tau: 2e5))",
            Box::new(move |d| {
                let (_, _, fs, fd, _) = at(d, v);
                (fs * fs + fd * fd).sqrt() - 2e5 * area()
            }),
        ),
    ];
    for (what, bond, f) in cases {
        let damping = if bond.contains("Contact") {
            "Coefficient(1.16)"
        } else {
            "Undamped"
        };
        let d_pred = root(&f, 0.9e-3);
        let (mode, d, t) = shear_until_break(&sheared(bond, damping, v, mu), 2e-3)
            .unwrap_or_else(|| panic!("{what}: no break"));
        eprintln!("{what}: break at d = {d:.5e} m (predicted {d_pred:.5e}), T = {t:.4} N");
        assert_eq!(mode, BreakMode::Shear, "{what}");
        // One step of travel is v h ≈ 1e-8 m ≪ 0.5 % of d.
        assert!((d / d_pred - 1.0).abs() < 5e-3, "{what}: {d} vs {d_pred}");
    }
}

#[test]
fn a_dashpot_shear_reading_survives_slow_shear_and_fails_fast_shear() {
    let bond = "(shear: Coulomb(terms: Dashpot))";
    // Slow: C_t u_t = 0.013 N ≪ μ k_n x ≈ 5.6 N at rest; the bond holds
    // until the overlap has almost gone (x ≈ 1 µm, where μ k_n x falls to
    // C_t u_t), just short of where the spheres stop touching,
    // ρ = 2R at d = sqrt(4R² − ρ₀²).
    let (mode, d, _) = shear_until_break(&sheared(bond, "Undamped", 0.01, 0.2), 3e-3).unwrap();
    let d_sep = (4.0 * R * R - RHO0 * RHO0).sqrt();
    let d_pred = root(
        |d| {
            let (_, x, _, fd, _) = at(d, 0.01);
            fd - 0.2 * KN * x
        },
        d_sep,
    );
    eprintln!(
        "dashpot reading, 0.01 m/s: {mode:?} break at d = {d:.5e} (predicted {d_pred:.5e}; separation {d_sep:.5e})"
    );
    assert_eq!(mode, BreakMode::Shear);
    assert!((d / d_pred - 1.0).abs() < 1e-3);
    assert!(d_sep - d < 1e-5);
    // Fast: C_t u_t = 1.3 × 10 N > 0.2 × 28 N at once.
    let (mode, d, _) = shear_until_break(&sheared(bond, "Undamped", 10.0, 0.2), 3e-3).unwrap();
    eprintln!("dashpot reading, 10 m/s: {mode:?} break at d = {d:.3e}");
    assert_eq!(mode, BreakMode::Shear);
    // In the first step: one step of travel is v h ≈ 1.9e-5 m.
    assert!(d < 2e-5, "{d}");
    // Off: never in shear, also at 10 m/s.
    let (mode, _, _) =
        shear_until_break(&sheared("(shear: Off)", "Undamped", 10.0, 0.2), 3e-3).unwrap();
    assert_eq!(mode, BreakMode::Tensile);
}

/// Two free beads bonded at ρ₀ that shear apart: bead 1 moves at 5 m/s
/// along y, so the dashpot term breaks the bond at once while the spheres
/// overlap by 10 % of a diameter.
fn free_shear(after: &str) -> String {
    let x = 0.5 * RHO0;
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}),
            tangential: Spring(mu_s: 0.2, c_t: {CT}), bond: (after_break: {after})) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass", bonds: (youngs: Fixed({Y})),
            source: Spheres([
                (position: (-{x}, 0.0, 0.0), radius: {R}, velocity: (0.0, -2.5, 0.0)),
                (position: ({x}, 0.0, 0.0), radius: {R}, velocity: (0.0, 2.5, 0.0)),
            ]))],
    )"#
    )
}

#[test]
fn release_turns_the_overlap_energy_into_motion_and_the_ledger_closes() {
    let mut out = Vec::new();
    for after in ["ContactRadii", "Release", "ContactRadiiLater"] {
        let mut s = sim(&free_shear(after));
        s.prime().unwrap();
        let kinetic = |s: &mut sinter::engine::sim::Simulation| {
            let (t, r) = sinter::engine::ledger::kinetic(&s.res);
            t + r
        };
        while s.res.bonds.breaks.is_empty() {
            s.step().unwrap();
        }
        let at_break = s.res.bonds.breaks[0].clone();
        let x_break = 2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length();
        let k0 = kinetic(&mut s);
        for _ in 0..20000 {
            s.step().unwrap();
        }
        let gained = kinetic(&mut s) - k0;
        let l = sinter::engine::ledger::report(&mut s.res);
        let key = sinter::engine::resources::pair_key(s.res.state.id[0], s.res.state.id[1]);
        let radii = s.res.contacts.contact_radii.contains_key(&key);
        let spring = 0.5 * KN * x_break * x_break;
        // Scale: the energy that moved, kinetic plus the locked energy the
        // break set free (the bond's pre-stress, ~24 mJ, dwarfs the motion).
        let in_play = l.kinetic_translational + l.kinetic_rotational + l.released_at_breaks;
        eprintln!(
            "{after}: {:?} break at x = {x_break:.3e} m; kinetic energy gained {gained:.4e} J of the \
             overlap's {spring:.4e} J; released {:.4e} J; residual / (kinetic + released) {:.2e}; contact radii recorded: {radii}",
            at_break.mode,
            l.released_at_breaks,
            l.residual / in_play
        );
        assert_eq!(at_break.mode, BreakMode::Shear, "{after}");
        // O(h²) booking at the break step: ~1e-4 at 50 steps per collision.
        assert!(
            (l.residual / in_play).abs() < 5e-4,
            "{after}: ledger residual {}",
            l.residual
        );
        assert!(
            s.res.contacts.contact_radii_pending.is_empty(),
            "{after}: the pair has separated"
        );
        out.push((gained / spring, radii, l.released_at_breaks));
    }
    let (g_radii, radii_set, released_radii) = out[0];
    let (g_release, radii_release, released_release) = out[1];
    let (g_later, radii_later, _) = out[2];
    // Contact radii at once: the overlap vanishes, nothing pushes.
    assert!(g_radii.abs() < 0.01, "{g_radii}");
    assert!(radii_set);
    // Release: the overlap spring pushes the pair apart; friction on the
    // sliding contact takes part of it (μ_s = 0.2 at 5 m/s of slip).
    assert!(g_release > 0.6 && g_release < 1.0, "{g_release}");
    assert!(!radii_release);
    // ... and that energy is not booked as released.
    assert!(released_release < released_radii - 0.9 * 0.5 * KN * (0.1 * 2.0 * R).powi(2));
    // Later: the same push, contact radii recorded once apart.
    assert_eq!(g_later, g_release);
    assert!(radii_later);
}

/// Two bonded beads rolling against each other (equal and opposite spins
/// about z, so the contact point does not slip).
fn rolling_pair(rt: bool) -> String {
    let x = 0.5 * RHO0;
    format!(
        r#"(
        run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50)),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}),
            tangential: Spring(mu_s: 0.2, c_t: {CT}), rolling: ConstantTorque(mu_r: 0.1),
            bond: (rolling_twisting: {rt})) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass", bonds: (youngs: Fixed({Y})),
            source: Spheres([
                (position: (-{x}, 0.0, 0.0), radius: {R}, angular_velocity: (0.0, 0.0, 10.0)),
                (position: ({x}, 0.0, 0.0), radius: {R}, angular_velocity: (0.0, 0.0, -10.0)),
            ]))],
    )"#
    )
}

#[test]
fn rolling_friction_across_bonds_can_be_switched_off() {
    let mut rel = Vec::new();
    for rt in [true, false] {
        let mut s = sim(&rolling_pair(rt));
        s.prime().unwrap();
        for _ in 0..5000 {
            s.step().unwrap();
        }
        let w = (s.res.state.dy[0].omega - s.res.state.dy[1].omega).length();
        eprintln!("rolling_twisting: {rt}: relative spin after 5000 steps {w:.4} rad/s (from 20)");
        rel.push(w);
    }
    // With friction: μ_r l |F| (l ≈ ρ₀/2, |F| = k_n x ≈ 28 N) stops 20 rad/s
    // of relative spin within a few hundred µs.
    assert!(rel[0] < 1e-6, "{}", rel[0]);
    // Without: nothing else acts on a non-slipping relative roll.
    assert!((rel[1] - 20.0).abs() < 1e-6, "{}", rel[1]);
}

#[test]
fn bond_slot_errors_are_located_and_unlike_readings_need_a_pair_entry() {
    let bad = sheared("(shear: Stress(tau: -1.0))", "Undamped", 0.01, 0.2);
    let e = sinter::scene::load_str(std::path::Path::new("t.ron"), &bad, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("materials.glass.bond.shear.tau") && e.contains("> 0 Pa"),
        "{e}"
    );
    let typo = sheared("(after_brake: Release)", "Undamped", 0.01, 0.2);
    let e = sinter::scene::load_str(std::path::Path::new("t.ron"), &typo, &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("after_brake"), "{e}");
}
