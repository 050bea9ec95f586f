//! The ledger's residual judged against the energy in play (issue: a
//! bonded target's pre-stress is ~98 % of its initial total energy, so the
//! residual relative to that total hides the integrator's error).

mod common;
use common::*;

/// Two undamped glass beads collide head-on. `residual_in_play` divides
/// the residual by the kinetic energy in play (not by a total that a static
/// pre-stress can dominate), so it shows the integrator's own error. Measured:
/// 2.66e-3 at 20.16 steps per collision, 1.01e-3 at 40.32 — a ratio of
/// 2.6, between first and second order, because the force switches on and
/// off mid-step (the first-order onset error of docs/physics.md §4). The
/// test holds it under (ω₀h)² and requires it to fall faster than h.
fn residual_after_collision(steps_per_collision: f64) -> (f64, f64) {
    let mu = bead_mass() / 2.0;
    let w0 = (KN / mu).sqrt();
    let h = std::f64::consts::PI / w0 / steps_per_collision;
    let x0 = R + 0.25 * R;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h}), energy_ledger: true),
        materials: {{ "glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Undamped) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)),
            (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: (-0.5, 0.0, 0.0)),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let t_end = 2.0 * (0.25 * R) / 1.0 + 2.0 * std::f64::consts::PI / w0;
    while s.res.clock.time < t_end {
        s.step().unwrap();
    }
    let l = sinter::engine::ledger::report(&mut s.res);
    (l.residual_in_play, (w0 * h).powi(2))
}

#[test]
fn residual_in_play_is_the_integrators_own_second_order_error() {
    let (r1, bound1) = residual_after_collision(20.16);
    let (r2, bound2) = residual_after_collision(40.32);
    eprintln!("residual_in_play {r1:e} (bound {bound1:e}), {r2:e} (bound {bound2:e})");
    assert!(r1.abs() <= bound1 && r2.abs() <= bound2, "{r1:e} {r2:e}");
    assert!(r2.abs() < 0.5 * r1.abs(), "not converging: {r1:e} → {r2:e}");
}
