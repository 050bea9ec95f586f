//! Head-on collisions of two glass-like beads (R = 1.5 mm, E = 63 GPa,
//! ν = 0.2) under the Hertz law, run as whole scenes, against closed forms
//! computed here, independently of the law files: the undamped Hertz
//! collision time, and the restitution of the contact ODE
//! μ ẍ = −k̂ x^{3/2} − η(x) ẋ integrated by RK4 for the dashpots whose
//! restitution has no closed form (Tsuji, a constant coefficient).
//! `bench/laws/` runs the same cases against LAMMPS.
//!
//! Tolerances: the step is τ/100 at each speed. Velocity Verlet is second
//! order for the conservative force: the undamped duration comes out 5e-5
//! short (the linear interpolation of the overlap's zero crossings) and e
//! within 1e-7, so 5e-4 and 2e-4. The Tsuji and `Restitution` dashpots
//! vanish at touching (∝ δ^{1/4}) but are evaluated from a predicted
//! velocity, an O(h) error: 1e-4 to 3e-4 in e at this step, so 1e-3
//! (`tsuji_restitution_converges_with_the_step` shows the error shrinking
//! with h, so the tolerance is not hiding a bias). A constant dashpot is
//! judged against 2.5 α h (see that test).

mod common;
use common::sim;

const R: f64 = 1.5e-3;
const RHO: f64 = 2500.0;
const E: f64 = 6.3e10;
const NU: f64 = 0.2;
const SPEEDS: [f64; 3] = [0.1, 1.0, 10.0];

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}
fn mu() -> f64 {
    mass() / 2.0
}
fn r_star() -> f64 {
    R / 2.0
}
fn e_star() -> f64 {
    E / (2.0 * (1.0 - NU * NU))
}
/// F = k̂ x^{3/2}.
fn k_hat() -> f64 {
    4.0 / 3.0 * e_star() * r_star().sqrt()
}

/// Undamped Hertz collision time, 2 ∫₀¹ (1 − ξ^{5/2})^{−1/2} dξ (15/16)^{2/5}
/// (μ²/(R* E*² v))^{1/5}; the integral by Simpson's rule after ξ = 1 − s².
fn hertz_time(v: f64) -> f64 {
    let n = 20_000;
    let f = |s: f64| {
        if s == 0.0 {
            2.0 / 2.5f64.sqrt()
        } else {
            let u = 1.0 - s * s;
            2.0 * s / (1.0 - u.powf(2.5)).sqrt()
        }
    };
    let h = 1.0 / n as f64;
    let mut acc = f(0.0) + f(1.0);
    for k in 1..n {
        acc += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    let c = 2.0 * acc * h / 3.0 * (15.0f64 / 16.0).powf(0.4);
    c * (mu() * mu() / (r_star() * e_star() * e_star() * v)).powf(0.2)
}

/// Restitution of μ ẍ = −k̂ x^{3/2} − η(x) ẋ from x = 0, ẋ = v (RK4).
fn ode_restitution(v: f64, eta: impl Fn(f64) -> f64) -> f64 {
    let (m, k) = (mu(), k_hat());
    let acc = |x: f64, xd: f64| {
        let xp = x.max(0.0);
        (-k * xp * xp.sqrt() - eta(xp) * xd) / m
    };
    let dt = hertz_time(v) / 200_000.0;
    let (mut x, mut xd) = (0.0f64, v);
    for _ in 0..10_000_000 {
        let (k1x, k1v) = (xd, acc(x, xd));
        let (k2x, k2v) = (
            xd + 0.5 * dt * k1v,
            acc(x + 0.5 * dt * k1x, xd + 0.5 * dt * k1v),
        );
        let (k3x, k3v) = (
            xd + 0.5 * dt * k2v,
            acc(x + 0.5 * dt * k2x, xd + 0.5 * dt * k2v),
        );
        let (k4x, k4v) = (xd + dt * k3v, acc(x + dt * k3x, xd + dt * k3v));
        let nx = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = xd + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nx <= 0.0 && nv < 0.0 {
            let w = x / (x - nx);
            return -(xd + w * (nv - xd)) / v;
        }
        x = nx;
        xd = nv;
    }
    panic!("the ODE collision did not end");
}

struct Outcome {
    restitution: f64,
    duration: f64,
}

/// One head-on collision at relative speed `v`, `spc` steps per undamped
/// Hertz collision time, with the given `damping:` slot.
fn collide(v: f64, spc: f64, damping: &str) -> Outcome {
    let h = hertz_time(v) / spc;
    // Contact starts 3.37 steps in: not on a step boundary.
    let x0 = R + 0.5 * 3.37 * h * v;
    let m = mass();
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:e}), energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: Hertz(youngs: {E:e}, poisson: {NU}), damping: {damping}) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: ({hv:e}, 0.0, 0.0)),
            (position: ({x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: (-{hv:e}, 0.0, 0.0)),
        ]))],
    )"#,
        hv = 0.5 * v
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let overlap = |s: &sinter::engine::sim::Simulation| {
        let d = s.res.state.dy[1].pos - s.res.state.dy[0].pos;
        2.0 * R - d.length()
    };
    let (mut t_on, mut t_off) = (None, None);
    let mut prev = (s.res.time, overlap(&s));
    for _ in 0..(10.0 * spc) as usize {
        s.step().unwrap();
        let now = (s.res.time, overlap(&s));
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
    // One more step so the last half-kick after release is in.
    s.step().unwrap();
    Outcome {
        restitution: (s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x) / v,
        duration: t_off.expect("contact ended") - t_on.expect("contact started"),
    }
}

#[test]
fn undamped_hertz_collision_time_at_three_speeds() {
    let mut taus = Vec::new();
    for v in SPEEDS {
        let tau = hertz_time(v);
        let o = collide(v, 100.3, "Undamped");
        eprintln!(
            "v = {v}: tau {:.6e} vs {tau:.6e} ({:+.2e}), e = {:.7}",
            o.duration,
            o.duration / tau - 1.0,
            o.restitution
        );
        assert!(
            (o.duration / tau - 1.0).abs() < 5e-4,
            "v = {v}: τ {} vs {tau}",
            o.duration
        );
        assert!(
            (o.restitution - 1.0).abs() < 2e-4,
            "v = {v}: undamped e = {}",
            o.restitution
        );
        taus.push(o.duration);
    }
    // τ ∝ v^{-1/5}: a decade of speed shortens it by 10^{1/5}.
    for w in taus.windows(2) {
        assert!(
            (w[0] / w[1] / 10f64.powf(0.2) - 1.0).abs() < 1e-3,
            "{taus:?}"
        );
    }
}

#[test]
fn restitution_law_gives_the_asked_e_at_every_speed() {
    for e in [0.9, 0.5] {
        let got: Vec<f64> = SPEEDS
            .iter()
            .map(|&v| collide(v, 100.3, &format!("Restitution({e})")).restitution)
            .collect();
        eprintln!("Restitution({e}): {got:?}");
        for (v, g) in SPEEDS.iter().zip(&got) {
            assert!((g - e).abs() < 1e-3, "Restitution({e}) at {v} m/s gave {g}");
        }
    }
}

#[test]
fn tsuji_restitution_matches_its_ode_and_does_not_depend_on_speed() {
    let (m, k) = (mu(), k_hat());
    for alpha in [0.0529, 0.34] {
        for v in SPEEDS {
            // η = α √(μ k̂) x^{1/4}
            let want = ode_restitution(v, |x| alpha * (m * k).sqrt() * x.sqrt().sqrt());
            let got = collide(v, 100.3, &format!("Tsuji({alpha})")).restitution;
            eprintln!("Tsuji({alpha}) at {v} m/s: {got:.6} vs ODE {want:.6}");
            assert!(
                (got - want).abs() < 1e-3,
                "Tsuji({alpha}) at {v} m/s: {got} vs {want}"
            );
        }
    }
}

#[test]
fn tsuji_restitution_converges_with_the_step() {
    let (m, k) = (mu(), k_hat());
    let alpha = 0.34;
    let want = ode_restitution(1.0, |x| alpha * (m * k).sqrt() * x.sqrt().sqrt());
    let err = |spc: f64| (collide(1.0, spc, &format!("Tsuji({alpha})")).restitution - want).abs();
    let (coarse, fine) = (err(25.3), err(100.3));
    eprintln!("Tsuji({alpha}) error: {coarse:.2e} at 25 steps, {fine:.2e} at 100");
    assert!(fine < coarse / 2.0, "{coarse} -> {fine}");
}

#[test]
fn constant_coefficient_restitution_matches_its_ode_and_rises_with_speed() {
    // A constant dashpot on a Hertz spring: e rises with the speed, because
    // the contact gets shorter (τ ∝ v^{-1/5}) while the dashpot's own time
    // 2μ/C_n stays: 0.61, 0.74, 0.83 at 0.1, 1, 10 m/s for C_n = 1 kg/s.
    let c_n = 1.0;
    let spc = 100.3;
    let mut got = Vec::new();
    for v in SPEEDS {
        let want = ode_restitution(v, |_| c_n);
        let g = collide(v, spc, &format!("Coefficient({c_n})")).restitution;
        // Unlike Tsuji's, this dashpot is at full strength the moment the
        // surfaces meet, inside a step: an O(α h) error, α = C_n/(2μ), the
        // bound tests/contact_normal.rs uses for the linear law.
        let bound = 2.5 * c_n / (2.0 * mu()) * hertz_time(v) / spc;
        eprintln!("Coefficient({c_n}) at {v} m/s: {g:.6} vs ODE {want:.6} (bound {bound:.1e})");
        assert!(
            (g - want).abs() < bound,
            "Coefficient({c_n}) at {v} m/s: {g} vs {want}"
        );
        got.push(g);
    }
    assert!(got[0] + 0.05 < got[1] && got[1] + 0.05 < got[2], "{got:?}");
}

/// Work the JKR neck absorbs from touching (δ = 0, a₀³ = 2π w R*²/E*) to its
/// failure under displacement control (a_c³ = π w R*²/(8E*)): ∫ −F dδ over
/// the contact radius, Simpson's rule.
fn jkr_snap_energy(w: f64) -> f64 {
    let (r, e) = (r_star(), e_star());
    let pi = std::f64::consts::PI;
    let ac = (pi * w * r * r / (8.0 * e)).cbrt();
    let a0 = (2.0 * pi * w * r * r / e).cbrt();
    let g = |a: f64| {
        let f = 4.0 * e * a.powi(3) / (3.0 * r) - (8.0 * pi * w * e * a.powi(3)).sqrt();
        let dd = 2.0 * a / r - 0.5 * (2.0 * pi * w / (e * a)).sqrt();
        -f * dd
    };
    let n = 20_000;
    let h = (a0 - ac) / n as f64;
    let mut acc = g(ac) + g(a0);
    for k in 1..n {
        acc += if k % 2 == 1 { 4.0 } else { 2.0 } * g(ac + k as f64 * h);
    }
    acc * h / 3.0
}

#[test]
#[ignore = "sinter bug: a JKR contact ends at touching, `reach()` is never used (bench/laws/RESULTS.md, finding 6)"]
fn undamped_jkr_pair_below_the_sticking_speed_stays_bound() {
    // Approach energy a quarter of what the neck absorbs before it fails:
    // the pair can never reach δ_c with kinetic energy left, and an undamped
    // contact conserves energy, so it oscillates bound for ever.
    let w = 0.1;
    let pi = std::f64::consts::PI;
    let v_stick = (2.0 * jkr_snap_energy(w) / mu()).sqrt();
    let v = 0.5 * v_stick;
    let delta_c = 3.0
        * (pi * w * r_star() * r_star() / (8.0 * e_star()))
            .cbrt()
            .powi(2)
        / r_star();
    let h = hertz_time(v) / 200.0;
    let x0 = R + 0.5 * 5.37 * h * v;
    let m = mass();
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:e}), energy_ledger: false),
        materials: {{ "glass": (density: {RHO}, normal: Jkr(youngs: {E:e}, poisson: {NU}, work_of_adhesion: {w})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: ({hv:e}, 0.0, 0.0)),
            (position: ({x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: (-{hv:e}, 0.0, 0.0)),
        ]))],
    )"#,
        hv = 0.5 * v
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let mut touched = false;
    let mut least: f64 = f64::INFINITY;
    for _ in 0..8000 {
        s.step().unwrap();
        let d = s.res.state.dy[1].pos - s.res.state.dy[0].pos;
        let x = 2.0 * R - d.length();
        touched |= x > 0.0;
        if touched {
            least = least.min(x);
        }
    }
    assert!(touched);
    assert!(
        least > -delta_c,
        "the pair came apart: least overlap {least:e} < −δ_c = {:e}",
        -delta_c
    );
}
