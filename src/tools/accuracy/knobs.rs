//! The parts on settings that should change cost but not results: part 4a
//! (neighbour skin), 4b (tangential frame method, Rotate against Project,
//! on an oblique spinning collision with a closed form) and 4d (the energy
//! ledger on or off).

use std::fmt::Write as _;

use glam::DVec3;
use serde::Serialize;
use serde_json::{Value, json};

use super::impact::{
    Case, bit_identical_runs, ensemble_facts, ensemble_tables, impact_timing, outcome_series,
};
use super::report::{mean, pct, pct_abs, plot, sci, table};
use super::runs::{Timing, build, gas_timing, gen_path, max_position_diff, timed_step};
use super::*;
use crate::engine::sim::Simulation;
use crate::tools::plot::{Series, Style};

pub(super) fn part_skin(ctx: &mut Ctx) -> Res<PartOut> {
    let skins: &[f64] = if ctx.quick {
        &[0.1, 0.3, 1.0]
    } else {
        &[0.05, 0.1, 0.2, 0.3, 0.5, 1.0]
    };
    let reference = skins.iter().position(|&s| s == 0.3).unwrap_or(0);
    let repeats = ctx.reps;
    let (gas_n, gas_steps) = if ctx.quick {
        (200, 2000)
    } else {
        (1000, 10_000)
    };
    let mut rows = Vec::new();
    for &skin in skins {
        let text = ctx
            .imp
            .variant(&[("neighbour.skin", format!("{skin:?}"))])?;
        let (imp_t, _) = impact_timing(&ctx.imp, &text, repeats)?;
        let gas_t = gas_timing(gas_n, gas_steps, skin, true, repeats)?;
        eprintln!(
            "  skin {skin}: impact {:.1} µs/step, gas {:.1} µs/step",
            1e6 * imp_t.wall / imp_t.steps as f64,
            1e6 * gas_t.wall / gas_t.steps as f64
        );
        rows.push((skin, imp_t, gas_t));
    }
    let (_, ref_imp, ref_gas) = rows[reference].clone();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`neighbour.skin` (a fraction of the smallest radius: in the impact that is the projectile's, 1.535 mm) on two workloads: the impact at its nominal aim point, and a frictionless undamped gas of {gas_n} beads \
         (25 % solid fraction, 1 m/s, walls, 50.4 steps per collision) for {gas_steps} steps. Wall time: {repeats} repeat(s), each step's fastest time kept. \
         “bit-identical” compares every position, velocity and spin bit of the final state (and every bond's state) with the default skin 0.3.\n"
    );
    let head = [
        "skin",
        "impact: rebuilds per 1000 steps",
        "impact: µs per step",
        "impact: neighbour search share",
        "impact: bit-identical",
        "gas: rebuilds per 1000 steps",
        "gas: candidate pairs",
        "gas: µs per step",
        "gas: neighbour search share",
        "gas: bit-identical",
    ];
    let ident = |t: &Timing, r: &Timing| {
        if t.bits == r.bits {
            "yes".to_string()
        } else {
            format!(
                "no (max abs(Δx) {:.1e} m)",
                max_position_diff(&t.bits, &r.bits)
            )
        }
    };
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|(skin, i, g)| {
            vec![
                format!("{skin}"),
                format!("{:.0}", 1e3 * i.rebuilds as f64 / i.steps as f64),
                format!("{:.1}", 1e6 * i.wall / i.steps as f64),
                format!("{:.0} %", 100.0 * i.ns_seconds / i.wall),
                ident(i, &ref_imp),
                format!("{:.1}", 1e3 * g.rebuilds as f64 / g.steps as f64),
                format!("{}", g.pairs),
                format!("{:.1}", 1e6 * g.wall / g.steps as f64),
                format!("{:.0} %", 100.0 * g.ns_seconds / g.wall),
                ident(g, &ref_gas),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    md.push_str("\nThe neighbour-search share is that system's timer over the step loop's wall time (the timers run on the same clock, so it can read a few per cent high).\n\n");
    let all_identical = rows
        .iter()
        .all(|(_, i, g)| i.bits == ref_imp.bits && g.bits == ref_gas.bits);
    let _ = writeln!(
        md,
        "Results across skins: **{}**.\n",
        if all_identical {
            "bit-identical for every skin on both workloads"
        } else {
            "NOT bit-identical for every skin (see the table)"
        }
    );
    let series = vec![
        Series::new(
            "impact: µs per step",
            rows.iter()
                .map(|(s, i, _)| (*s, 1e6 * i.wall / i.steps as f64))
                .collect(),
            Style::LinePoints,
        ),
        Series::new(
            format!("gas of {gas_n}: µs per step"),
            rows.iter()
                .map(|(s, _, g)| (*s, 1e6 * g.wall / g.steps as f64))
                .collect(),
            Style::LinePoints,
        ),
        Series::new(
            "impact: rebuilds per 1000 steps",
            rows.iter()
                .map(|(s, i, _)| (*s, 1e3 * i.rebuilds as f64 / i.steps as f64))
                .collect(),
            Style::LinePoints,
        ),
        Series::new(
            format!("gas of {gas_n}: rebuilds per 1000 steps"),
            rows.iter()
                .map(|(s, _, g)| (*s, 1e3 * g.rebuilds as f64 / g.steps as f64))
                .collect(),
            Style::LinePoints,
        ),
    ];
    md.push_str(&plot(
        ctx,
        "skin",
        "Neighbour skin: cost per step and rebuild rate",
        (
            "skin / smallest radius",
            "µs per step; rebuilds per 1000 steps",
        ),
        series,
        (true, true),
    )?);
    let facts: Vec<Value> = rows
        .iter()
        .map(|(s, i, g)| {
            json!({
                "skin": s,
                "impact": {"us_per_step": 1e6 * i.wall / i.steps as f64, "rebuilds_per_1000": 1e3 * i.rebuilds as f64 / i.steps as f64, "identical": i.bits == ref_imp.bits},
                "gas": {"us_per_step": 1e6 * g.wall / g.steps as f64, "rebuilds_per_1000": 1e3 * g.rebuilds as f64 / g.steps as f64, "pairs": g.pairs, "identical": g.bits == ref_gas.bits},
            })
        })
        .collect();
    Ok(PartOut {
        markdown: md,
        facts: json!({ "rows": facts, "all_identical": all_identical, "gas_particles": gas_n }),
    })
}

/// Tangential restitution of a no-slip oblique collision whose contact also
/// carries spin, so the spring S has a component out of the plane the normal
/// turns in (the only case where Rotate and Project differ, contact_model/frame.rs).
/// Returns (ε_t along the incoming tangential direction, perpendicular part, u_t after).
pub(super) fn oblique(h: f64, gap: f64, method: &str) -> Res<(f64, f64, DVec3)> {
    let (vn, vt) = (0.1, 0.5);
    let w = vt / R;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:?}), energy_ledger: false, allow_coarse_dt: true),
        materials: {{ "glass": (density: {RHO:?}, normal: Linear(k_n: {KN:?}), damping: Coefficient({CN:?}),
                      tangential: Spring(mu_s: 1e6, c_t: 0.2, frame: {method})) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (0.0, 0.0, 0.0), radius: {R:?}),
            (position: ({:?}, 0.0, 0.0), radius: {R:?}, velocity: (-{vn:?}, {vt:?}, 0.0), angular_velocity: (0.0, {w:?}, 0.0)),
        ]))],
    )"#,
        2.0 * R + gap
    );
    let mut s = build(gen_path(), &text)?;
    // Tangential velocity of the contact points (lever arms = radii, docs/physics.md §2).
    let ut = |s: &Simulation| {
        let (a, b) = (s.res.state.dy[0], s.res.state.dy[1]);
        let n = (b.pos - a.pos).normalize();
        let u = b.vel - a.vel + R * n.cross(b.omega) + R * n.cross(a.omega);
        u - u.dot(n) * n
    };
    let u0 = ut(&s);
    let mut touched = false;
    let mut times = Vec::new();
    for _ in 0..1_000_000 {
        timed_step(&mut s, &mut times)?;
        let active = s.res.contacts.pairs.hist.iter().any(|h| h.active);
        touched |= active;
        if touched && !active {
            break;
        }
    }
    if !touched {
        return Err(AccuracyError::NoOutcome(
            "the oblique collision did not happen",
        ));
    }
    let u1 = ut(&s);
    let d = u0 / u0.length();
    let par = -u1.dot(d) / u0.length();
    let perp = (u1 - u1.dot(d) * d).length() / u0.length();
    Ok((par, perp, u1 / u0.length()))
}

pub(super) fn eps_t_closed_form() -> f64 {
    let m = bead_mass();
    let c_t = 0.2;
    let k_t = 2.0 / 7.0 * KN;
    let m_t = 1.0 / (2.0 / m + 2.0 * R * R / (0.4 * m * R * R));
    let (alpha_t, w0t) = (c_t / (2.0 * m_t), (k_t / m_t).sqrt());
    let wt = (w0t * w0t - alpha_t * alpha_t).sqrt();
    let (_, tau) = closed_form(KN, CN, m / 2.0);
    -(-alpha_t * tau).exp() * ((wt * tau).cos() - alpha_t / wt * (wt * tau).sin())
}

#[derive(Serialize)]
pub(super) struct FrameRow {
    pub(super) spc: f64,
    pub(super) rotate_mean: f64,
    pub(super) rotate_worst: f64,
    pub(super) project_mean: f64,
    pub(super) project_worst: f64,
    pub(super) perp_max: f64,
    pub(super) diff_max: f64,
}

pub(super) fn part_frame(ctx: &mut Ctx) -> Res<PartOut> {
    let nominal: &[f64] = if ctx.quick {
        &[50.0]
    } else {
        &[20.0, 50.0, 100.0, 200.0]
    };
    let phases = if ctx.quick { 8 } else { 24 };
    let eps_t = eps_t_closed_form();
    let (_, tau) = closed_form(KN, CN, bead_mass() / 2.0);
    let mut rows = Vec::new();
    for &nom in nominal {
        let spc = nom * SPC_SCALE;
        let h = tau / spc;
        let (mut er, mut ep) = (Vec::new(), Vec::new());
        let (mut perp, mut diff) = (0.0f64, 0.0f64);
        for k in 0..phases {
            let gap = 0.1 * h * (2.0 + (k as f64 + 0.5) / phases as f64);
            let (pr, qr, ur) = oblique(h, gap, "Rotate")?;
            let (pp, qp, up) = oblique(h, gap, "Project")?;
            er.push(pr / eps_t - 1.0);
            ep.push(pp / eps_t - 1.0);
            perp = perp.max(qr).max(qp);
            diff = diff.max((ur - up).length());
        }
        let worst = |v: &[f64]| v.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        rows.push(FrameRow {
            spc,
            rotate_mean: mean(&er),
            rotate_worst: worst(&er),
            project_mean: mean(&ep),
            project_worst: worst(&ep),
            perp_max: perp,
            diff_max: diff,
        });
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "**(a) Oblique collision.** Two of the paper's beads, no slip (μ_s = 10⁶), c_t = 0.2 kg/s (underdamped, so the closed form ε_t = {eps_t:.5} of tests/oblique.rs applies), \
         approach 0.1 m/s along the normal and 0.5 m/s across it, the moving bead spinning at 0.5 m/s / r about the axis that makes its contact point slide out of the plane the normal turns in: \
         S is then loaded both in and out of that plane, the only case where the two methods differ (src/laws/frame.rs). \
         ε_t is the tangential contact-point velocity after separation along the incoming one, over {phases} contact phases; \
         “perpendicular” is the part of it turned away from the incoming direction; “Rotate − Project” is the largest difference of the outgoing tangential velocity vectors (relative to the incoming speed).\n"
    );
    let head = [
        "steps per collision",
        "Rotate: ε_t mean error",
        "Rotate: worst",
        "Project: ε_t mean error",
        "Project: worst",
        "max perpendicular part",
        "max abs(Rotate − Project)",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!("{:.2}", r.spc),
                pct(r.rotate_mean),
                pct_abs(r.rotate_worst),
                pct(r.project_mean),
                pct_abs(r.project_worst),
                sci(r.perp_max),
                sci(r.diff_max),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let same = rows
        .iter()
        .map(|r| {
            (r.rotate_mean - r.project_mean)
                .abs()
                .max((r.rotate_worst - r.project_worst).abs())
        })
        .fold(0.0, f64::max);
    let _ = writeln!(
        md,
        "\nThe errors against the closed form are those of the closed form's assumptions as much as the integrator's (it takes a fixed normal and lever arms r, while here the normal turns and the spin carries the contact point), \
         and they are the same for both methods to {same:.1e}: the methods differ only at second order in the per-step turn of the normal (src/laws/frame.rs), far below every other error.\n"
    );
    let series = vec![
        Series::new(
            "Rotate: worst ε_t error",
            rows.iter().map(|r| (r.spc, r.rotate_worst)).collect(),
            Style::LinePoints,
        ),
        Series::new(
            "Project: worst ε_t error",
            rows.iter().map(|r| (r.spc, r.project_worst)).collect(),
            Style::Points,
        ),
        Series::new(
            "max abs(Rotate − Project)",
            rows.iter().map(|r| (r.spc, r.diff_max)).collect(),
            Style::LinePoints,
        ),
    ];
    md.push_str(&plot(
        ctx,
        "frame-eps-t",
        "Tangential restitution: Rotate vs Project",
        ("steps per collision", "relative error / difference"),
        series,
        (true, true),
    )?);
    // (b) The impact ensembles.
    let rotate = ctx.imp.text.clone();
    let project = ctx.imp.variant(&[
        ("materials.glass.tangential.frame", "Project".into()),
        ("materials.projectile.tangential.frame", "Project".into()),
    ])?;
    let cases = vec![
        Case::new("Rotate (scene)", ctx.ensemble_of(&rotate)?),
        Case::new("Project", ctx.ensemble_of(&project)?),
    ];
    let ident = bit_identical_runs(&cases[1].runs, &cases[0].runs);
    let _ = writeln!(
        md,
        "\n**(b) The impact.** The scene with `frame: Project` on both materials' tangential springs, against the shipped `Rotate`. \
         {ident} of {} paired runs end in bit-identical states.\n",
        cases[0].stats.n
    );
    md.push_str(&ensemble_tables(&cases, 0, &ctx.imp));
    md.push('\n');
    md.push_str(&plot(
        ctx,
        "frame-impact",
        "Impact outcome: Rotate (x = 1) vs Project (x = 2), mean ± std",
        ("frame method", "outcome"),
        outcome_series(&cases, &[1.0, 2.0], ctx.imp.speed),
        (false, false),
    )?);
    Ok(PartOut {
        markdown: md,
        facts: json!({ "eps_t": eps_t, "rows": rows, "cases": ensemble_facts(&cases, 0), "bit_identical": ident }),
    })
}

pub(super) fn part_ledger(ctx: &mut Ctx) -> Res<PartOut> {
    // A few per cent is the effect to resolve: more repeats than elsewhere.
    let repeats = if ctx.quick { 1 } else { 5 };
    let (gas_n, gas_steps) = if ctx.quick {
        (200, 2000)
    } else {
        (1000, 10_000)
    };
    let on = ctx.imp.text.clone();
    let off = ctx.imp.variant(&[("run.energy_ledger", "false".into())])?;
    let (imp_on, _) = impact_timing(&ctx.imp, &on, repeats)?;
    let (imp_off, _) = impact_timing(&ctx.imp, &off, repeats)?;
    let gas_on = gas_timing(gas_n, gas_steps, 0.3, true, repeats)?;
    let gas_off = gas_timing(gas_n, gas_steps, 0.3, false, repeats)?;
    let ens_on = ctx.ensemble_of(&on)?.0;
    let ens_off = ctx.ensemble_of(&off)?.0;
    let ens_ident = bit_identical_runs(&ens_off, &ens_on);
    let us = |t: &Timing| 1e6 * t.wall / t.steps as f64;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`run.energy_ledger` on (default) and off, on the impact at its nominal aim and on the frictionless gas of {gas_n} beads ({gas_steps} steps); {repeats} repeat(s), each step's fastest time kept. \
         The ledger only books energy, so the dynamics must not change: the final states are compared bit by bit, and over the whole impact ensemble ({ens_ident} of {} paired runs bit-identical).\n",
        ens_on.len()
    );
    let head = [
        "workload",
        "ledger on [µs per step]",
        "ledger off [µs per step]",
        "cost of the ledger",
        "bit-identical",
    ];
    let row = |name: String, a: &Timing, b: &Timing| {
        vec![
            name,
            format!("{:.1}", us(a)),
            format!("{:.1}", us(b)),
            format!("{:+.1} %", 100.0 * (us(a) / us(b) - 1.0)),
            if a.bits == b.bits { "yes" } else { "no" }.to_string(),
        ]
    };
    let body = vec![
        row(
            format!("impact ({} particles, nominal aim)", imp_on.particles),
            &imp_on,
            &imp_off,
        ),
        row(format!("gas of {gas_n}"), &gas_on, &gas_off),
    ];
    md.push_str(&table(&head, &body));
    md.push('\n');
    let n_imp = imp_on.particles as f64;
    let series = vec![
        Series::new(
            "ledger on",
            vec![(n_imp, us(&imp_on)), (gas_n as f64, us(&gas_on))],
            Style::LinePoints,
        ),
        Series::new(
            "ledger off",
            vec![(n_imp, us(&imp_off)), (gas_n as f64, us(&gas_off))],
            Style::LinePoints,
        ),
    ];
    md.push_str(&plot(
        ctx,
        "ledger",
        "Energy ledger: cost per step",
        ("particles", "µs per step"),
        series,
        (true, true),
    )?);
    Ok(PartOut {
        markdown: md,
        facts: json!({
            "impact": {"on": us(&imp_on), "off": us(&imp_off), "identical": imp_on.bits == imp_off.bits},
            "gas": {"on": us(&gas_on), "off": us(&gas_off), "identical": gas_on.bits == gas_off.bits, "particles": gas_n},
            "ensemble_identical": ens_ident,
            "ensemble": ens_on.len(),
        }),
    })
}
