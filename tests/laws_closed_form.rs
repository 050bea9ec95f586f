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
    let mut prev = (s.res.clock.time, overlap(&s));
    for _ in 0..(10.0 * spc) as usize {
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
    jkr_snap_energy_at(w, r_star())
}

/// [`jkr_snap_energy`] at reduced radius `r` (R at a wall).
fn jkr_snap_energy_at(w: f64, r: f64) -> f64 {
    let e = e_star();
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
    // It went past touching (the neck held it) and came back.
    assert!(least < 0.0, "never past touching: least overlap {least:e}");
    assert!(
        least > -delta_c,
        "the pair came apart: least overlap {least:e} < −δ_c = {:e}",
        -delta_c
    );
}

/// −δ_c = 3 a_c²/R*, a_c³ = π w R*²/(8E*): how far past touching the JKR
/// neck holds under displacement control.
fn jkr_reach(w: f64, r: f64) -> f64 {
    let ac = (std::f64::consts::PI * w * r * r / (8.0 * e_star())).cbrt();
    3.0 * ac * ac / r
}

/// Two free JKR beads approaching head-on at relative speed `v`, the
/// surfaces meeting 5.37 steps in, with the energy ledger on.
fn jkr_pair(w: f64, v: f64, h: f64) -> sinter::engine::sim::Simulation {
    let x0 = R + 0.5 * 5.37 * h * v;
    let m = mass();
    sim(&format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:e}), energy_ledger: true),
        materials: {{ "glass": (density: {RHO}, normal: Jkr(youngs: {E:e}, poisson: {NU}, work_of_adhesion: {w})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: ({hv:e}, 0.0, 0.0)),
            (position: ({x0:e}, 0.0, 0.0), radius: {R:e}, mass: {m:e}, velocity: (-{hv:e}, 0.0, 0.0)),
        ]))],
    )"#,
        hv = 0.5 * v
    ))
}

#[test]
fn undamped_jkr_pair_above_the_sticking_speed_rebounds_with_the_snap_energy_lost() {
    // Approach at 3 v_stick: the neck holds to δ_c, then fails and takes
    // E_snap with it, so the rebound's kinetic energy is (1/2) μ v² − E_snap
    // (8/9 of the approach's), where a contact released at touching keeps
    // all of it.
    let w = 0.1;
    let pi = std::f64::consts::PI;
    let e_snap = jkr_snap_energy(w);
    let v = 3.0 * (2.0 * e_snap / mu()).sqrt();
    let reach = jkr_reach(w, r_star());
    // The force jumps twice inside a step, which no step-size trick removes:
    // to −(4/3)π w R* when the surfaces meet, and from −(5/6)π w R* to 0 when
    // the neck fails. Each jump's work is wrong by at most |ΔF| × (distance
    // moved in a step), so the energy error is bounded by (4/3 + 5/6)π w R*
    // v h (the O(h²) error of the smooth part is far below it). At τ/2000
    // that is 0.5 % of E_snap: a missing neck or a missing booking is off by
    // all of E_snap.
    let h = hertz_time(v) / 2000.0;
    let bound = (4.0 / 3.0 + 5.0 / 6.0) * pi * w * r_star() * v * h;
    assert!(bound < 0.01 * e_snap, "{bound:e} vs {e_snap:e}");
    let mut s = jkr_pair(w, v, h);
    s.prime().unwrap();
    let gap = |s: &sinter::engine::sim::Simulation| {
        (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length() - 2.0 * R
    };
    let (mut touched, mut held_past_touching) = (false, false);
    for _ in 0..100_000 {
        s.step().unwrap();
        let x = -gap(&s);
        touched |= x > 0.0;
        // Past touching on the way out, with the neck still pulling.
        held_past_touching |= touched && x < -0.5 * reach && s.res.state.dy[0].force.x > 0.0;
        if touched && gap(&s) > 2.0 * reach {
            break;
        }
    }
    assert!(touched && held_past_touching, "the neck never held");
    assert!(gap(&s) > 2.0 * reach, "the pair did not separate");
    s.step().unwrap();
    let u = s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x;
    let ke = 0.5 * mu() * u * u;
    let want = 0.5 * mu() * v * v - e_snap;
    eprintln!(
        "rebound {u:.6e} m/s, KE {ke:.6e} J vs {want:.6e} (E_snap {e_snap:.4e}, bound {bound:.2e})"
    );
    assert!((ke - want).abs() < bound, "KE {ke:e} vs {want:e}");
    // The ledger books what the neck stored at δ_c (the law's closed form;
    // this file's quadrature to its own accuracy), so its residual is only
    // the integrator's error, within the same bound.
    let l = sinter::engine::ledger::report(&mut s.res);
    eprintln!(
        "ledger: snap-off {:.6e} J, residual {:.2e} J ({:.2e} in play)",
        l.dissipated_snap_off, l.residual, l.residual_in_play
    );
    assert!(
        (l.dissipated_snap_off - e_snap).abs() < 1e-6 * e_snap,
        "{} vs {e_snap}",
        l.dissipated_snap_off
    );
    assert_eq!(l.elastic_normal, 0.0);
    assert!(l.residual.abs() < bound, "residual {:e}", l.residual);
}

#[test]
fn jkr_contact_pulled_apart_slowly_peaks_at_the_pull_off_force_and_fails_at_delta_c() {
    // Displacement control: one bead fixed, the other (or a wall) drawn
    // away at constant speed, so the force is the law's F(δ) at each step.
    // Along the way the tension peaks at the load-controlled pull-off force
    // 1.5 π w R* (at a³ = 9 a_c³, δ = (9^{2/3} − 4·9^{1/6}) a_c²/R* = 0.4807 δ_c),
    // and the neck fails at δ_c, where it
    // still pulls with 5/9 of that, not at touching.
    let w = 0.1;
    let pi = std::f64::consts::PI;
    for wall in [false, true] {
        let r = if wall { R } else { r_star() };
        let reach = jkr_reach(w, r);
        let po = 1.5 * pi * w * r;
        let h = 1e-7;
        let v_pull = reach / (4000.0 * h);
        let x0 = 0.5 * reach;
        let body = if wall {
            format!("(position: (0.0, 0.0, 0.0), radius: {R:e}, motion: Fixed())")
        } else {
            format!(
                "(position: (-{p:e}, 0.0, 0.0), radius: {R:e}, motion: Fixed()),
                 (position: ({p:e}, 0.0, 0.0), radius: {R:e}, motion: Prescribed(velocity: ({v_pull:e}, 0.0, 0.0)))",
                p = R - 0.5 * x0
            )
        };
        let walls = if wall {
            format!(
                r#"walls: [(name: "plate", point: (-{p:e}, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass", velocity: (-{v_pull:e}, 0.0, 0.0))],"#,
                p = R - x0
            )
        } else {
            String::new()
        };
        let mut s = sim(&format!(
            r#"(
            run: (duration: Steps(1000000), dt: Fixed({h:e}), energy_ledger: true),
            materials: {{ "glass": (density: {RHO}, normal: Jkr(youngs: {E:e}, poisson: {NU}, work_of_adhesion: {w})) }},
            effects: [{effects}],
            bodies: [(material: "glass", source: Spheres([{body}]))],
            {walls}
        )"#,
            effects = if wall { "WallContact" } else { "Contact" },
        ));
        s.prime().unwrap();
        let overlap = |s: &sinter::engine::sim::Simulation| {
            if wall {
                R - (s.res.state.dy[0].pos - s.res.walls.point[0]).x
            } else {
                2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length()
            }
        };
        // Tension: the pull on bead 0 towards its partner.
        let tension = |s: &sinter::engine::sim::Simulation| {
            let f = s.res.state.dy[0].force.x;
            if wall { -f } else { f }
        };
        let (mut f_max, mut x_at_max) = (f64::NEG_INFINITY, 0.0);
        let mut last_held = None;
        let mut after = None;
        for _ in 0..20_000 {
            s.step().unwrap();
            let (x, f) = (overlap(&s), tension(&s));
            if f > f_max {
                (f_max, x_at_max) = (f, x);
            }
            if f != 0.0 {
                last_held = Some((x, f));
            } else if last_held.is_some() {
                after = Some(x);
                break;
            }
        }
        let (x_last, f_last) = last_held.expect("the contact pulled");
        let x_after = after.expect("the neck never failed");
        let tag = if wall { "wall" } else { "pair" };
        eprintln!(
            "{tag}: max tension {f_max:.6e} N at δ = {x_at_max:.3e} (1.5 π w R* = {po:.6e}); \
             last held at δ = {x_last:.4e} with {f_last:.4e} N, δ_c = {:.4e}",
            -reach
        );
        // The peak is a smooth maximum sampled every v h = |δ_c|/4000: the
        // sampled value is within 1e-5 of it.
        assert!(
            (f_max / po - 1.0).abs() < 1e-4,
            "{tag}: peak {f_max:e} vs {po:e}"
        );
        // Where it peaks: the top is flat, so 1e-5 in force is ~0.5 % in δ.
        let at = (4.0 * 9f64.powf(1.0 / 6.0) - 9f64.powf(2.0 / 3.0)) / 3.0;
        assert!(
            (x_at_max / -reach - at).abs() < 0.02,
            "{tag}: peak at {x_at_max:e}, want {:e}",
            -at * reach
        );
        // Held to within one step's motion of δ_c, and released on the step past it.
        let step = v_pull * h;
        assert!(
            x_last > -reach && x_last < -reach + 1.01 * step,
            "{tag}: last held at {x_last:e}"
        );
        assert!(x_after <= -reach, "{tag}: released at {x_after:e}");
        // F(δ) has an infinite slope at δ_c (F − F_c ∝ (δ − δ_c)^{1/2}), so up
        // to a step short of it (1/4000 of |δ_c|) the tension is within
        // ~1e-3 of 5/9 F_po (7e-4 measured); a release at touching would
        // leave 8/9 F_po as the last tension.
        assert!(
            (f_last / (5.0 / 9.0 * po) - 1.0).abs() < 3e-3,
            "{tag}: tension at failure {f_last:e} vs {:e}",
            5.0 / 9.0 * po
        );
        let l = sinter::engine::ledger::report(&mut s.res);
        let e_snap = jkr_snap_energy_at(w, r);
        assert!(
            (l.dissipated_snap_off - e_snap).abs() < 1e-6 * e_snap,
            "{tag}: booked {:e} vs {e_snap:e}",
            l.dissipated_snap_off
        );
    }
}
