//! Head-on collisions of two of the paper's glass beads against the closed
//! forms of the linear spring–dashpot (docs/physics.md §3–4).
//!
//! The error of one collision depends on where inside a step the contact
//! starts (the dashpot force jumps on at onset and off at release), so each
//! check runs 50 evenly spaced contact phases at a non-integer number of
//! steps per collision and judges the mean and the worst case.

mod common;
use common::*;

struct Outcome {
    restitution: f64,
    duration: f64,
}

fn collide(h: f64, gap: f64, clamped: bool) -> Outcome {
    let normal = if clamped { "LinearClamped" } else { "Linear" };
    let x0 = R + 0.5 * gap;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h}), energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: {normal}(k_n: {KN}), damping: Coefficient({CN})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: (0.5, 0.0, 0.0)),
            (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: (-0.5, 0.0, 0.0)),
        ]))],
    )"#
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let overlap = |s: &sinter::engine::sim::Simulation| {
        let d = s.res.state.dy[1].pos - s.res.state.dy[0].pos;
        2.0 * R - d.length()
    };
    let (mut t_on, mut t_off) = (None, None);
    let mut prev = (s.res.clock.time, overlap(&s));
    for _ in 0..200_000 {
        s.step().unwrap();
        let now = (s.res.clock.time, overlap(&s));
        let cross = |a: (f64, f64), b: (f64, f64)| a.0 + (b.0 - a.0) * (0.0 - a.1) / (b.1 - a.1);
        if t_on.is_none() && prev.1 <= 0.0 && now.1 > 0.0 {
            t_on = Some(cross(prev, now));
        }
        if t_on.is_some() && prev.1 > 0.0 && now.1 <= 0.0 {
            t_off = Some(cross(prev, now));
            break;
        }
        prev = now;
    }
    // One more step so the last kick after release is in.
    s.step().unwrap();
    let v = s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x;
    Outcome {
        restitution: v / 1.0,
        duration: t_off.expect("contact ended") - t_on.expect("contact started"),
    }
}

/// Returns (mean relative ε error, worst |relative ε error|, worst |relative τ error|).
fn phases(steps_per_collision: f64, clamped: bool) -> (f64, f64, f64) {
    let mu = bead_mass() / 2.0;
    let (eps, tau) = closed_form(KN, CN, mu);
    let h = tau / steps_per_collision;
    let mut errs = Vec::new();
    let mut worst_tau: f64 = 0.0;
    for k in 0..50 {
        // Relative speed 1 m/s: a gap of f·h puts the onset at phase f of a step;
        // midpoints of 50 equal phase bins, so a phase-linear error averages out.
        let gap = (3.0 + (k as f64 + 0.5) / 50.0) * h;
        let o = collide(h, gap, clamped);
        errs.push(o.restitution / eps - 1.0);
        worst_tau = worst_tau.max((o.duration / tau - 1.0).abs());
    }
    let worst = errs.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    (mean(&errs), worst, worst_tau)
}

#[test]
fn restitution_and_duration_over_contact_phases() {
    let mu = bead_mass() / 2.0;
    let alpha = CN / (2.0 * mu);
    let (_, tau) = closed_form(KN, CN, mu);
    let (m1, w1, t1) = phases(50.4, false);
    let (m2, w2, t2) = phases(100.8, false);
    eprintln!(
        "50.4 spc: mean {m1:+.5} worst {w1:.5} tau {t1:.2e}; 100.8 spc: mean {m2:+.5} worst {w2:.5} tau {t2:.2e}"
    );
    assert!(
        m1.abs() < 3e-3,
        "mean ε error {m1} at 50.4 steps per collision"
    );
    assert!(
        m2.abs() < 3e-3,
        "mean ε error {m2} at 100.8 steps per collision"
    );
    // A wrong velocity predictor leaves a bias that does not shrink with h.
    assert!(
        m2.abs() * 3.0 < m1.abs(),
        "mean error must shrink ≥ 3× when h halves: {m1} → {m2}"
    );
    for (w, spc) in [(w1, 50.4), (w2, 100.8)] {
        let bound = 2.5 * alpha * tau / spc;
        assert!(
            w < bound,
            "worst ε error {w} exceeds 2.5 α h = {bound} at {spc} steps per collision"
        );
    }
    assert!(t1 < 1e-3 && t2 < 1e-3, "contact duration error {t1}, {t2}");
}

#[test]
fn clamped_normal_law_is_less_dissipative() {
    // Clamping the total normal force at zero (LAMMPS `limit_damping`) stops the
    // dashpot pulling at the end of the contact: ε_n = 0.471 instead of 0.40
    // for the paper's beads (docs/physics.md §3).
    let mu = bead_mass() / 2.0;
    let (_, tau) = closed_form(KN, CN, mu);
    let o = collide(tau / 200.3, 3.37 * tau / 200.3, true);
    eprintln!(
        "clamped: eps = {:.5} (target 0.471 +- 0.004)",
        o.restitution
    );
    assert!(
        (o.restitution - 0.471).abs() < 0.004,
        "clamped ε = {}",
        o.restitution
    );
}

#[test]
#[ignore = "diagnostic: prints the convergence of the phase-averaged error"]
fn convergence_table() {
    for spc in [12.6, 25.2, 50.4, 100.8, 201.6, 403.2] {
        let (m, w, t) = phases(spc, false);
        eprintln!("{spc:7.1} spc: mean {m:+.6} worst {w:.6} tau {t:.2e}");
    }
}
