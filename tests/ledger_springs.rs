//! The tangential spring in a turning, spinning body: what the ledger books
//! as slip, and whether the spring feeds energy in.
//!
//! A bonded 2×2×2 cube of the paper's glass beads (impact 1's laws, rolling
//! and twisting on) turns rigidly at Ω = (3000, 2000, 1000) rad/s. No bond
//! can slip (bonded springs are never capped), so the slip dissipation must
//! be zero, and the energy balance must close at the integrator's level.
//! Measured before the fixes (50 / 400 steps per collision): slip booked
//! as −2.0e-5 / −2.4e-6 J, i.e. −1.7 % / −0.2 % of the kinetic energy and
//! first order in h (the spring's false slip at the end of the drift fed
//! that energy in, and the trapezoid of f·u over predicted velocities
//! booked it as negative slip). After: slip ~1e-11 of the energy in play
//! (the co-turn's t⁴ shrinkage of |S|), and residual / energy in play
//! 9.1e-7 / 1.2e-8 damped (second order: ratio 77 for 8× smaller h),
//! 1.1e-4 / 1.1e-5 undamped (first order at that small level).

mod common;
use common::*;

fn cube(steps_per_collision: u32, damped: bool) -> String {
    let w = [3000.0f64, 2000.0, 1000.0];
    let r = 1e-3;
    let mut spheres = Vec::new();
    for x in [-1.0f64, 1.0] {
        for y in [-1.0f64, 1.0] {
            for z in [-1.0f64, 1.0] {
                let p = [x * r * 0.9, y * r * 0.9, z * r * 0.9];
                // v = Ω × r, plus a drift so the body also translates.
                let v = [
                    w[1] * p[2] - w[2] * p[1] + 0.1,
                    w[2] * p[0] - w[0] * p[2],
                    w[0] * p[1] - w[1] * p[0],
                ];
                spheres.push(format!(
                    "(position: ({:e}, {:e}, {:e}), radius: {r:e}, velocity: ({:e}, {:e}, {:e}), angular_velocity: ({:e}, {:e}, {:e}))",
                    p[0], p[1], p[2], v[0], v[1], v[2], w[0], w[1], w[2]
                ));
            }
        }
    }
    let (c_n, c_t) = if damped { (1.16, 1.30) } else { (0.0, 0.0) };
    format!(
        r#"(
        run: (duration: Time(0.01), dt: Auto(steps_per_collision: {steps_per_collision}), energy_ledger: true),
        materials: {{ "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient({c_n}),
            tangential: Spring(mu_s: 0.141, k_t: 1.69e4, c_t: {c_t}),
            rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "cube", material: "glass", bonds: (youngs: Fixed(4e6)), source: Spheres([{}]))],
    )"#,
        spheres.join(", ")
    )
}

/// (dissipated_sliding / max kinetic, residual_in_play).
fn run(steps_per_collision: u32, damped: bool) -> (f64, f64) {
    let mut s = sim(&cube(steps_per_collision, damped));
    s.prime().unwrap();
    while s.res.clock.time < 0.01 {
        s.step().unwrap();
    }
    let l = sinter::engine::ledger::report(&mut s.res);
    assert!(l.energy_in_play > 1e-3, "{}", l.energy_in_play);
    (l.dissipated_sliding / l.energy_in_play, l.residual_in_play)
}

#[test]
fn a_tumbling_bonded_cube_books_no_slip_and_gains_no_energy() {
    for damped in [false, true] {
        let (slip50, r50) = run(50, damped);
        let (slip400, r400) = run(400, damped);
        eprintln!(
            "damped {damped}: slip/E {slip50:e} {slip400:e}, residual_in_play {r50:e} {r400:e}"
        );
        // Nothing can slip. What is booked is the division-free co-turn of S
        // shrinking |S| by t⁴ a step (t = half the turn), ~1e-11 here,
        // against 1.7e-2 before the fix.
        assert!(
            slip50.abs() < 1e-10 && slip400.abs() < 1e-10,
            "{slip50:e} {slip400:e}"
        );
        // Before: 1.7e-2 at 50 steps per collision. After: 1.1e-4 undamped,
        // 9e-7 damped.
        assert!(r50.abs() < 2e-4, "{r50:e}");
        // Converging: at least first order (ratio 8 for 8× smaller h);
        // the damped body, whose ringing decays, converges at second order.
        let need = if damped { 30.0 } else { 6.0 };
        assert!(r400.abs() * need < r50.abs(), "{r50:e} → {r400:e}");
    }
}

/// A bonded pair whose spring is loaded, then left undamped and stuck for
/// 200 tangential periods: the spring exchanges energy with the motion,
/// nothing slips, so no slip dissipation may accumulate. Before: it grew
/// linearly with time, reaching ~1 % of the kinetic energy (the trapezoid of
/// f·u over predicted velocities drifts by O(h³) per unit time).
#[test]
fn a_stuck_undamped_spring_books_no_slip() {
    let kt: f64 = 1.69e4;
    let m = bead_mass();
    // Relative tangential oscillation of a pair: ω_t² ≈ k_t (1/m + ... ) —
    // the spins take part too; 200 periods of the slowest estimate is enough.
    let period = 2.0 * std::f64::consts::PI * (m / (2.0 * kt)).sqrt();
    let text = format!(
        r#"(
        run: (duration: Time({:e}), dt: Auto(steps_per_collision: 50), energy_ledger: true),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Undamped,
            tangential: Spring(mu_s: 0.5, k_t: {kt}, c_t: 0.0)) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass", bonds: (youngs: Fixed(4e6)), contract: 0.1, source: Spheres([
            (position: (-{R:e}, 0.0, 0.0), radius: {R:e}, velocity: (0.0, -1e-3, 0.0)),
            (position: ({R:e}, 0.0, 0.0), radius: {R:e}, velocity: (0.0, 1e-3, 0.0)),
        ]))],
    )"#,
        200.0 * period
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let mut max_t_energy = 0.0f64;
    while s.res.clock.time < 200.0 * period {
        s.step().unwrap();
        max_t_energy = max_t_energy.max(s.res.energy.elastic.tangential);
    }
    let l = sinter::engine::ledger::report(&mut s.res);
    eprintln!(
        "slip {:e} J, tangential spring peak {max_t_energy:e} J, residual_in_play {:e}",
        l.dissipated_sliding, l.residual_in_play
    );
    // The spring is loaded (the test exercises it)…
    assert!(max_t_energy > 1e-3 * l.energy_in_play, "{max_t_energy:e}");
    // …and books no slip.
    assert!(
        l.dissipated_sliding.abs() < 1e-12 * l.energy_in_play,
        "{:e}",
        l.dissipated_sliding
    );
    assert!(l.residual_in_play.abs() < 1e-3, "{:e}", l.residual_in_play);
}
