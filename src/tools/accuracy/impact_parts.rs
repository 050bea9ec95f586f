//! The parts that change the impact itself and compare outcome
//! distributions: part 2 (projectile–bead stiffness), part 3 (steps per
//! collision) and part 4c (Staged against Auto time step).

use std::fmt::Write as _;

use serde_json::{Value, json};

use super::impact::{Case, delta_se, ensemble_facts, ensemble_tables, fmt_delta, outcome_series};
use super::report::{plot, sci_short, table};
use super::*;
use crate::tools::plot::{Series, Style};

pub(super) fn part_stiffness(ctx: &mut Ctx) -> Res<PartOut> {
    let mu = ctx.imp.mu();
    let mut settings: Vec<(f64, Option<f64>)> = if ctx.quick {
        vec![(2e5, None), (3.5e6, None), (1e7, None)]
    } else {
        vec![
            (5.91e4, None),
            (2e5, None),
            (5e5, None),
            (1e6, None),
            (3.5e6, None),
            (1e7, None),
        ]
    };
    // The paper's raw C_n on the projectile pair: at its own k_n, and at the scene's.
    if !ctx.quick {
        settings.push((5.91e4, Some(CN)));
    }
    settings.push((3.5e6, Some(CN)));
    let mut cases = Vec::new();
    let mut extra = Vec::new();
    for &(k, c) in &settings {
        let damping = match c {
            None => "Restitution(0.4)".to_string(),
            Some(c) => format!("Coefficient({c:?})"),
        };
        let eps = match c {
            None => 0.4,
            Some(c) => closed_form(k, c, mu).0,
        };
        let predicted = ctx.imp.speed * (mu / k).sqrt() / ctx.imp.r_proj;
        let mut edits = vec![
            ("pairs[0].normal", format!("Linear(k_n: {k:?})")),
            ("pairs[0].damping", damping.clone()),
        ];
        let raised = predicted > RAISE_GUARD_ABOVE;
        if raised {
            edits.push(("guards.stop", format!("{RAISED_STOP:?}")));
        }
        let text = ctx.imp.variant(&edits)?;
        let runs = ctx.ensemble_of(&text)?;
        let label = format!(
            "k_n = {}, {}{}",
            sci_short(k),
            damping,
            if raised { " ‡" } else { "" }
        );
        eprintln!("  {label}: {:.1} ms per run", 1e3 * runs.1);
        extra.push(json!({"k_n": k, "c_n": c, "eps_n": eps, "predicted_overlap": predicted, "raised_stop": raised}));
        cases.push(Case::new(label, runs));
    }
    // Reference: the stiffest projectile with ε_n = 0.4 (closest to rigid glass).
    let reference = settings
        .iter()
        .enumerate()
        .filter(|(_, s)| s.1.is_none())
        .max_by(|a, b| a.1.0.total_cmp(&b.1.0))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The projectile–bead pair of `{}` (pair override `pairs[0]`) at a range of k_n, with `damping: Restitution(0.4)` (C_n from each k_n and the pair's reduced mass μ = {:.3e} kg), \
         and with the paper's raw `Coefficient(1.16)`. Everything else is the scene as shipped (staged step at 50 steps per collision, the stop rule of the scene). \
         ‡ marks rows whose predicted overlap v sqrt(μ/k_n) exceeds {:.0} % of the projectile radius: for them `guards.stop` is raised from 0.5 to {RAISED_STOP} \
         (the run would otherwise stop on the overlap guard); the guard changes nothing else.\n",
        ctx.imp.path.display(),
        mu,
        100.0 * RAISE_GUARD_ABOVE
    );
    let head = [
        "setting",
        "projectile–bead ε_n (closed form)",
        "predicted overlap v sqrt(μ/k_n)",
        "max projectile overlap (measured)",
        "fine h [s]",
    ];
    let body: Vec<Vec<String>> = cases
        .iter()
        .zip(&extra)
        .map(|(c, e)| {
            vec![
                c.label.clone(),
                format!("{:.3}", e["eps_n"].as_f64().unwrap_or(f64::NAN)),
                format!(
                    "{:.1} %",
                    100.0 * e["predicted_overlap"].as_f64().unwrap_or(f64::NAN)
                ),
                format!("{:.1} %", 100.0 * c.stats.overlap_max),
                format!("{:.3e}", c.stats.dt_fine),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    md.push('\n');
    md.push_str(&ensemble_tables(&cases, reference, &ctx.imp));
    let restitution: Vec<usize> = (0..settings.len())
        .filter(|&i| settings[i].1.is_none())
        .collect();
    let ks: Vec<f64> = restitution.iter().map(|&i| settings[i].0).collect();
    let sub: Vec<Case> = restitution
        .iter()
        .map(|&i| Case {
            label: cases[i].label.clone(),
            runs: Vec::new(),
            stats: cases[i].stats.clone(),
        })
        .collect();
    md.push('\n');
    md.push_str(&plot(
        ctx,
        "stiffness-outcome",
        "Impact outcome vs projectile–bead k_n (ε_n = 0.4), mean ± std",
        ("projectile–bead k_n [N/m]", "outcome"),
        outcome_series(&sub, &ks, ctx.imp.speed),
        (true, false),
    )?);
    let overlap_series = vec![
        Series::new(
            "max projectile overlap / r (measured)",
            sub.iter()
                .zip(&ks)
                .map(|(c, &k)| (k, c.stats.overlap_max))
                .collect(),
            Style::LinePoints,
        ),
        Series::new(
            "v sqrt(μ/k_n) / r (predicted)",
            ks.iter()
                .map(|&k| (k, ctx.imp.speed * (mu / k).sqrt() / ctx.imp.r_proj))
                .collect(),
            Style::Line,
        ),
        Series::new(
            "wall per run [s]",
            sub.iter()
                .zip(&ks)
                .map(|(c, &k)| (k, 1e-3 * c.stats.cost_ms))
                .collect(),
            Style::LinePoints,
        ),
    ];
    md.push_str(&plot(
        ctx,
        "stiffness-overlap-cost",
        "Projectile overlap and cost vs projectile–bead k_n",
        (
            "projectile–bead k_n [N/m]",
            "overlap / projectile radius; wall per run [s]",
        ),
        overlap_series,
        (true, true),
    )?);
    let mut facts = ensemble_facts(&cases, reference);
    if let Value::Array(a) = &mut facts {
        for (v, e) in a.iter_mut().zip(extra) {
            v["setting"] = e;
        }
    }
    Ok(PartOut {
        markdown: md,
        facts: json!({ "cases": facts, "reference": reference, "r_proj": ctx.imp.r_proj }),
    })
}

// ------------------------------------------------------------ part 3

pub(super) fn part_impact_steps(ctx: &mut Ctx) -> Res<PartOut> {
    let spcs: &[f64] = if ctx.quick {
        &[20.0, 50.0]
    } else {
        &[10.0, 20.0, 35.0, 50.0, 100.0, 200.0]
    };
    let mut cases = Vec::new();
    for &n in spcs {
        let text = ctx
            .imp
            .variant(&[("run.dt", format!("Staged(steps_per_collision: {n:?})"))])?;
        let runs = ctx.ensemble_of(&text)?;
        cases.push(Case::new(format!("Staged({n})"), runs));
    }
    let reference = cases.len() - 1;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The scene as shipped (projectile k_n = 3.5e6 N/m, ε_n = 0.4) with `run.dt = Staged(steps_per_collision: N)`: the fine step is τ/N of the stiff projectile pair, the coarse one τ/N of the bead pairs and bonds. \
         The reference is the finest setting.\n"
    );
    md.push_str(&ensemble_tables(&cases, reference, &ctx.imp));
    md.push('\n');
    md.push_str(&plot(
        ctx,
        "impact-steps-outcome",
        "Impact outcome vs steps per collision (staged), mean ± std",
        ("steps per collision", "outcome"),
        outcome_series(&cases, spcs, ctx.imp.speed),
        (true, false),
    )?);
    let cost = vec![Series::new(
        "wall per run [ms]",
        cases
            .iter()
            .zip(spcs)
            .map(|(c, &n)| (n, c.stats.cost_ms))
            .collect(),
        Style::LinePoints,
    )];
    md.push_str(&plot(
        ctx,
        "impact-steps-cost",
        "Impact cost vs steps per collision (staged)",
        ("steps per collision", "wall per run [ms]"),
        cost,
        (true, true),
    )?);
    Ok(PartOut {
        markdown: md,
        facts: json!({ "spc": spcs, "cases": ensemble_facts(&cases, reference), "reference": reference }),
    })
}

pub(super) fn part_dt_mode(ctx: &mut Ctx) -> Res<PartOut> {
    let staged = ctx.imp.text.clone();
    let auto = ctx
        .imp
        .variant(&[("run.dt", "Auto(steps_per_collision: 50.0)".into())])?;
    let cases = vec![
        Case::new("Staged(50) (scene)", ctx.ensemble_of(&staged)?),
        Case::new("Auto(50)", ctx.ensemble_of(&auto)?),
    ];
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`Staged(steps_per_collision: 50)` (the scene: τ/50 of the stiff projectile pair only while the projectile is in or near contact, τ/50 of the beads and bonds otherwise) \
         against `Auto(steps_per_collision: 50)` (τ/50 of the stiffest pair throughout).\n"
    );
    md.push_str(&ensemble_tables(&cases, 1, &ctx.imp));
    let speedup = cases[1].stats.cost_ms / cases[0].stats.cost_ms;
    let _ = writeln!(
        md,
        "\nStaged is {speedup:.1}× cheaper per run; its ⟨A⟩ differs from Auto's by {} standard errors.\n",
        fmt_delta(delta_se(
            cases[0].stats.a,
            cases[0].stats.n,
            cases[1].stats.a,
            cases[1].stats.n
        ))
    );
    let series: Vec<Series> = cases
        .iter()
        .map(|c| {
            Series::new(
                format!("{}: fidelity A", c.label),
                vec![(c.stats.cost_ms, c.stats.a[0])],
                Style::Points,
            )
            .with_y_err(vec![c.stats.a[1]])
        })
        .chain(cases.iter().map(|c| {
            Series::new(
                format!("{}: M_lr/M_t", c.label),
                vec![(c.stats.cost_ms, c.stats.lr[0])],
                Style::Points,
            )
            .with_y_err(vec![c.stats.lr[1]])
        }))
        .collect();
    md.push_str(&plot(
        ctx,
        "dt-mode",
        "Staged vs Auto: outcome (mean ± std) vs cost",
        ("wall per run [ms]", "outcome"),
        series,
        (true, false),
    )?);
    Ok(PartOut {
        markdown: md,
        facts: json!({ "cases": ensemble_facts(&cases, 1), "speedup": speedup }),
    })
}
