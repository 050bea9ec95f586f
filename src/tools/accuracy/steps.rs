//! Part 1, steps per collision on the reference problems with closed
//! forms: two-bead restitution and contact duration over contact phases,
//! a bonded pair's period, and a frictionless gas's energy drift.

use std::fmt::Write as _;

use serde::Serialize;
use serde_json::json;

use super::report::{mean, pct, pct_abs, plot, sci, table};
use super::runs::{build, fastest_per_step, gen_path, timed_step};
use super::*;
use crate::engine::sim::Simulation;
use crate::tools::plot::{Series, Style};

pub(super) struct Collision {
    pub(super) eps: f64,
    pub(super) duration: f64,
    pub(super) times: Vec<f64>,
    pub(super) time: f64,
}

/// Two of the paper's beads head-on at 1 m/s relative speed, surfaces `gap`
/// apart: restitution and contact duration (tests/contact_normal.rs).
pub(super) fn collide(h: f64, gap: f64) -> Res<Collision> {
    let x0 = R + 0.5 * gap;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:?}), energy_ledger: false, allow_coarse_dt: true),
        materials: {{ "glass": (density: {RHO:?}, normal: Linear(k_n: {KN:?}), damping: Coefficient({CN:?})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0:?}, 0.0, 0.0), radius: {R:?}, velocity: (0.5, 0.0, 0.0)),
            (position: ({x0:?}, 0.0, 0.0), radius: {R:?}, velocity: (-0.5, 0.0, 0.0)),
        ]))],
    )"#
    );
    let mut s = build(gen_path(), &text)?;
    let overlap =
        |s: &Simulation| 2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length();
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 + (b.0 - a.0) * (0.0 - a.1) / (b.1 - a.1);
    let (mut t_on, mut t_off) = (None, None);
    let mut times = Vec::new();
    let mut prev = (s.res.clock.time, overlap(&s));
    for _ in 0..1_000_000 {
        timed_step(&mut s, &mut times)?;
        let now = (s.res.clock.time, overlap(&s));
        if t_on.is_none() && prev.1 <= 0.0 && now.1 > 0.0 {
            t_on = Some(cross(prev, now));
        }
        if t_on.is_some() && prev.1 > 0.0 && now.1 <= 0.0 {
            t_off = Some(cross(prev, now));
            break;
        }
        prev = now;
    }
    // One more step, so the last half-kick after release is in the velocity.
    timed_step(&mut s, &mut times)?;
    let (Some(on), Some(off)) = (t_on, t_off) else {
        return Err(AccuracyError::NoOutcome(
            "a two-bead collision did not complete",
        ));
    };
    Ok(Collision {
        eps: s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x,
        duration: off - on,
        times,
        time: s.res.clock.time,
    })
}

pub(super) fn bond_k_eff() -> (f64, f64) {
    let rho0 = 0.9 * 2.0 * R;
    let a = std::f64::consts::PI * R * R;
    (rho0, (2.0 * KN * R + BOND_Y * a) / rho0)
}

/// Relative error of the period of an undamped bonded pair against
/// 2π sqrt(μ/k_eff) at `spc` steps per bond collision time, with the
/// leapfrog's own prediction and the cost (tests/bonds.rs).
pub(super) fn bond_period(spc: f64) -> Res<(f64, f64, Vec<f64>, f64)> {
    let (rho0, k_eff) = bond_k_eff();
    let mu = bead_mass() / 2.0;
    let omega = (k_eff / mu).sqrt();
    let h = std::f64::consts::PI / omega / spc;
    let x = 0.5 * rho0;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:?}), energy_ledger: false, allow_coarse_dt: true),
        materials: {{ "glass": (density: {RHO:?}, normal: Linear(k_n: {KN:?})) }},
        effects: [Contact, Cohesion],
        bodies: [(name: "pair", material: "glass",
            bonds: (youngs: Fixed({BOND_Y:?})),
            source: Spheres([
                (position: (-{x:?}, 0.0, 0.0), radius: {R:?}, velocity: (-1e-3, 0.0, 0.0)),
                (position: ({x:?}, 0.0, 0.0), radius: {R:?}, velocity: (1e-3, 0.0, 0.0)),
            ]))],
    )"#
    );
    let mut s = build(gen_path(), &text)?;
    let want = 2.0 * std::f64::consts::PI / omega;
    let mut crossings = Vec::new();
    let mut times = Vec::new();
    let mut prev = (s.res.clock.time, 2e-3);
    while crossings.len() < 12 {
        timed_step(&mut s, &mut times)?;
        let now = (
            s.res.clock.time,
            s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x,
        );
        if prev.1 > 0.0 && now.1 <= 0.0 {
            crossings.push(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
        }
        prev = now;
        if s.res.clock.step > 100_000_000 {
            return Err(AccuracyError::NoOutcome(
                "the bonded pair does not oscillate",
            ));
        }
    }
    let period = (crossings[11] - crossings[1]) / 10.0;
    // Leapfrog on a harmonic oscillator: ω_num h = 2 asin(ω h / 2).
    let wh = omega * h;
    let predicted = wh / (2.0 * (wh / 2.0).asin()) - 1.0;
    Ok((period / want - 1.0, predicted, times, s.res.clock.time))
}

/// A frictionless, undamped gas of `n` beads at 1 m/s in a walled box at 25 %
/// solid fraction (tests/conservation.rs), with a skin and the ledger switch.
pub(super) fn gas_text(n: usize, spc: f64, skin: f64, ledger: bool) -> String {
    let side = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) / 0.25).cbrt();
    format!(
        r#"(
        run: (duration: Steps(100000000), dt: Auto(steps_per_collision: {spc:?}), seed: 3, energy_ledger: {ledger}),
        materials: {{ "glass": (density: {RHO:?}, normal: Linear(k_n: {KN:?})) }},
        effects: [Contact, WallContact],
        neighbour: (skin: {skin:?}),
        bodies: [(name: "gas", material: "glass",
            source: RandomPacking(count: {n}, radius: Fixed({R:?}), min: (0.0, 0.0, 0.0), max: ({side:?}, {side:?}, {side:?}), speed: 1.0))],
        walls: [
            (name: "x0", point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass"),
            (name: "x1", point: ({side:?}, 0.0, 0.0), normal: (-1.0, 0.0, 0.0), material: "glass"),
            (name: "y0", point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0), material: "glass"),
            (name: "y1", point: (0.0, {side:?}, 0.0), normal: (0.0, -1.0, 0.0), material: "glass"),
            (name: "z0", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
            (name: "z1", point: (0.0, 0.0, {side:?}), normal: (0.0, 0.0, -1.0), material: "glass"),
        ],
    )"#
    )
}

pub(super) struct GasEnergy {
    pub(super) max_err: f64,
    pub(super) times: Vec<f64>,
    pub(super) time: f64,
    pub(super) steps: u64,
}

/// Largest relative energy error of the gas over `taus` bead collision
/// times, sampled ten times per collision time (the ledger reports are not timed).
pub(super) fn gas_energy(n: usize, spc: f64, taus: f64) -> Res<GasEnergy> {
    let mut s = build(gen_path(), &gas_text(n, spc, 0.3, true))?;
    let (_, tau) = closed_form(KN, 0.0, bead_mass() / 2.0);
    let steps = ((taus * tau / s.res.params.dt).round() as u64).max(1);
    let every = ((spc / 10.0).round() as u64).max(1);
    let mut times = Vec::with_capacity(steps as usize);
    let mut worst = 0.0f64;
    for k in 1..=steps {
        timed_step(&mut s, &mut times)?;
        if k % every == 0 || k == steps {
            let l = crate::engine::ledger::report(&mut s.res);
            worst = worst.max(((l.total() - l.initial_total) / l.initial_total).abs());
        }
    }
    Ok(GasEnergy {
        max_err: worst,
        times,
        time: s.res.clock.time,
        steps,
    })
}

#[derive(Serialize)]
pub(super) struct StepsRow {
    pub(super) nominal: f64,
    pub(super) spc: f64,
    pub(super) h_pair: f64,
    pub(super) eps_mean: f64,
    pub(super) eps_worst: f64,
    pub(super) eps_min: f64,
    pub(super) eps_max: f64,
    pub(super) bound_2ah: f64,
    pub(super) tau_mean: f64,
    pub(super) tau_worst: f64,
    pub(super) bond_err: f64,
    pub(super) bond_predicted: f64,
    pub(super) gas_err: f64,
    pub(super) cost_pair: f64,
    pub(super) cost_bond: f64,
    pub(super) cost_gas: f64,
    pub(super) gas_us_per_step: f64,
}

pub(super) fn part_steps(ctx: &mut Ctx) -> Res<PartOut> {
    let nominal: &[f64] = if ctx.quick {
        &[10.0, 50.0, 100.0]
    } else {
        &[5.0, 10.0, 20.0, 35.0, 50.0, 100.0, 200.0]
    };
    let phases = if ctx.quick { 20 } else { 50 };
    // The gas of tests/conservation.rs: 1000 beads for 400 collision times (20 000 steps at 50).
    let (gas_n, gas_taus) = if ctx.quick {
        (200, 60.0)
    } else {
        (1000, 400.0)
    };
    // Every run is repeated for its cost (see `fastest_per_step`); the errors
    // are deterministic, so they come from the first repeat.
    let reps = ctx.reps;
    let mu = bead_mass() / 2.0;
    let (eps0, tau0) = closed_form(KN, CN, mu);
    let alpha = CN / (2.0 * mu);
    let mut rows = Vec::new();
    for &nom in nominal {
        let spc = nom * SPC_SCALE;
        let h = tau0 / spc;
        let (mut eps_err, mut tau_err) = (Vec::new(), Vec::new());
        let (mut wall, mut time) = (0.0, 0.0);
        for k in 0..phases {
            // At 1 m/s a gap of f·h puts the onset at phase f of a step; the
            // midpoints of equal phase bins, so a phase-linear error averages out.
            let gap = (3.0 + (k as f64 + 0.5) / phases as f64) * h;
            let c = collide(h, gap)?;
            eps_err.push(c.eps / eps0 - 1.0);
            tau_err.push(c.duration / tau0 - 1.0);
            time += c.time;
            let mut all = vec![c.times];
            for _ in 1..reps {
                all.push(collide(h, gap)?.times);
            }
            wall += fastest_per_step(&all);
        }
        let (bond_err, bond_pred, bt0, bt) = bond_period(spc)?;
        let mut all = vec![bt0];
        for _ in 1..reps {
            all.push(bond_period(spc)?.2);
        }
        let bw = fastest_per_step(&all);
        let gas = gas_energy(gas_n, spc, gas_taus)?;
        let mut all = vec![gas.times.clone()];
        for _ in 1..reps {
            all.push(gas_energy(gas_n, spc, gas_taus)?.times);
        }
        let gas_wall = fastest_per_step(&all);
        let worst = |v: &[f64]| v.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        rows.push(StepsRow {
            nominal: nom,
            spc,
            h_pair: h,
            eps_mean: mean(&eps_err),
            eps_worst: worst(&eps_err),
            eps_min: eps_err.iter().copied().fold(f64::INFINITY, f64::min),
            eps_max: eps_err.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            bound_2ah: 2.0 * alpha * h,
            tau_mean: mean(&tau_err),
            tau_worst: worst(&tau_err),
            bond_err,
            bond_predicted: bond_pred,
            gas_err: gas.max_err,
            cost_pair: wall / time,
            cost_bond: bw / bt,
            cost_gas: gas_wall / gas.time,
            gas_us_per_step: 1e6 * gas_wall / gas.steps as f64,
        });
        eprintln!(
            "  {spc:.2} steps per collision: ε_n mean {:+.2e} worst {:.2e}, gas {:.2e}",
            rows.last().unwrap().eps_mean,
            rows.last().unwrap().eps_worst,
            gas.max_err
        );
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Two of the paper's beads (r = 2.4 mm, k_n = 5.91e4 N/m, C_n = 1.16 kg/s: ε_n = {eps0:.5}, τ = {tau0:.4e} s) collide head-on at 1 m/s, \
         {phases} times per setting with the contact onset at evenly spaced phases of a step; ε_n and the contact duration τ are compared with the closed forms (docs/physics.md §3). \
         Steps per collision are the nominal value × {SPC_SCALE} (non-integer, so onset and release phases differ). \
         The bonded pair (ρ₀ = 0.9 × 2r, Y = 4 MPa, undamped: k_eff = {:.4e} N/m) measures its period over 10 oscillations against 2π sqrt(μ/k_eff), \
         at the same number of steps per *bond* collision time π sqrt(μ/k_eff); the leapfrog's own prediction ω_num h = 2 asin(ωh/2) is listed beside it. \
         The gas is {gas_n} frictionless, undamped beads at 1 m/s in a walled box (25 % solid fraction) run for {gas_taus} bead collision times \
         (the same simulated time at every setting, {:.4} s), its energy error sampled ten times per collision time. \
         Every run uses the default `run.contact_onset` (`Exact`; part 1b sets `Step` beside it). \
         ±2αh is the bound of a first-order onset and release (`Step`, docs/physics.md §4; α = C_n/2μ).\n",
        bond_k_eff().1,
        gas_taus * closed_form(KN, 0.0, mu).1,
    );
    md.push_str("\n**Errors** (relative; ε_n and τ: mean and worst over the contact phases)\n\n");
    let head = [
        "steps per collision",
        "ε_n mean error",
        "ε_n worst abs error",
        "ε_n error range",
        "±2αh",
        "τ mean error",
        "τ worst abs error",
        "bond period error",
        "leapfrog prediction",
        "gas max abs(ΔE)/E",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!("{:.2}", r.spc),
                pct(r.eps_mean),
                pct_abs(r.eps_worst),
                format!("{} … {}", pct(r.eps_min), pct(r.eps_max)),
                pct_abs(r.bound_2ah),
                pct(r.tau_mean),
                pct_abs(r.tau_worst),
                pct(r.bond_err),
                pct(r.bond_predicted),
                sci(r.gas_err),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let _ = writeln!(
        md,
        "\n**Cost** (wall time of the step loop per simulated second, one thread; every run repeated {reps}× and each step's fastest time kept)\n"
    );
    let gas_col = format!("gas of {gas_n} [s/s]");
    let head = [
        "steps per collision",
        "h (two beads) [s]",
        "two beads [s/s]",
        "bonded pair [s/s]",
        gas_col.as_str(),
        "gas [µs per step]",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!("{:.2}", r.spc),
                format!("{:.3e}", r.h_pair),
                format!("{:.3}", r.cost_pair),
                format!("{:.3}", r.cost_bond),
                format!("{:.1}", r.cost_gas),
                format!("{:.0}", r.gas_us_per_step),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let pts = |f: &dyn Fn(&StepsRow) -> (f64, f64)| rows.iter().map(f).collect::<Vec<_>>();
    let series = vec![
        Series::new(
            "abs(mean ε_n error), two beads",
            pts(&|r| (r.cost_pair, r.eps_mean.abs())),
            Style::LinePoints,
        ),
        Series::new(
            "worst ε_n error, two beads",
            pts(&|r| (r.cost_pair, r.eps_worst)),
            Style::LinePoints,
        ),
        Series::new(
            "worst τ error, two beads",
            pts(&|r| (r.cost_pair, r.tau_worst)),
            Style::LinePoints,
        ),
        Series::new(
            "abs(bond period error), bonded pair",
            pts(&|r| (r.cost_bond, r.bond_err.abs())),
            Style::LinePoints,
        ),
        Series::new(
            format!("max abs(ΔE)/E, gas of {gas_n}"),
            pts(&|r| (r.cost_gas, r.gas_err)),
            Style::LinePoints,
        ),
    ];
    md.push('\n');
    md.push_str(&plot(
        ctx,
        "steps-error-vs-cost",
        "Error vs cost: 5 to 200 steps per collision (left to right)",
        ("wall time per simulated second [s]", "relative error"),
        series.clone(),
        (true, true),
    )?);
    let by_spc: Vec<Series> = series
        .into_iter()
        .zip([
            pts(&|r| (r.spc, r.eps_mean.abs())),
            pts(&|r| (r.spc, r.eps_worst)),
            pts(&|r| (r.spc, r.tau_worst)),
            pts(&|r| (r.spc, r.bond_err.abs())),
            pts(&|r| (r.spc, r.gas_err)),
        ])
        .map(|(mut s, p)| {
            s.points = p;
            s
        })
        .chain(std::iter::once(Series::new(
            "±2αh bound",
            pts(&|r| (r.spc, r.bound_2ah)),
            Style::Line,
        )))
        .collect();
    md.push_str(&plot(
        ctx,
        "steps-error-vs-spc",
        "Error vs steps per collision",
        ("steps per collision", "relative error"),
        by_spc,
        (true, true),
    )?);
    // Observations computed from the numbers, so the text cannot drift from them.
    md.push('\n');
    if let (Some(a), Some(b)) = (rows.first(), rows.last())
        && rows.len() >= 2
    {
        let order = |e1: f64, e2: f64| (e1 / e2).ln() / (b.spc / a.spc).ln();
        let eps_order = order(a.eps_worst, b.eps_worst);
        // Every run here takes the default onset; the order is read off the measurement.
        let why = "with the default `contact_onset: Exact`; part 1b sets `Step` beside it";
        let _ = writeln!(
            md,
            "- From {:.0} to {:.0} steps per collision the worst ε_n error falls {:.0}× (observed order {eps_order:.2}, {why}), \
             the bond period error {:.0}× (order {:.2}), the gas energy error {:.0}× (order {:.2}); the cost grows {:.0}× (gas).",
            a.spc,
            b.spc,
            a.eps_worst / b.eps_worst,
            (a.bond_err / b.bond_err).abs(),
            order(a.bond_err.abs(), b.bond_err.abs()),
            a.gas_err / b.gas_err,
            order(a.gas_err, b.gas_err),
            b.cost_gas / a.cost_gas,
        );
    }
    let within = rows.iter().filter(|r| r.eps_worst <= r.bound_2ah).count();
    // Worst over mean: large when the error depends on the contact phase (Step), near 1 when it does not (Exact).
    let spread = rows
        .iter()
        .map(|r| r.eps_worst / r.eps_mean.abs().max(f64::MIN_POSITIVE))
        .fold(0.0f64, f64::max);
    let _ = writeln!(
        md,
        "- The worst ε_n error is within ±2αh (the bound of a first-order onset) at {within} of {} settings. {}",
        rows.len(),
        if spread > 5.0 {
            "The mean error is far smaller than the worst case, because onset and release errors of opposite sign average out over phases.".to_string()
        } else if spread < 1.5 {
            "The worst and mean errors nearly coincide at every setting (worst/mean < 1.5): the error hardly depends on where in a step the contact starts.".to_string()
        } else {
            format!("The worst error is at most {spread:.1}× the mean.")
        }
    );
    let bond_fit = rows
        .iter()
        .map(|r| (r.bond_err / r.bond_predicted - 1.0).abs())
        .fold(0.0f64, f64::max);
    let _ = writeln!(
        md,
        "- The bond period error is the leapfrog's own phase error (measured/predicted − 1 at most {bond_fit:.1e}): a bonded pair never switches contact, so it is second order."
    );
    Ok(PartOut {
        markdown: md,
        facts: json!({ "rows": rows, "gas_particles": gas_n, "phases": phases }),
    })
}
