//! Part 1b, `run.contact_onset: Step` against `Exact` on scenes/two_beads.ron:
//! worst and mean ε_n error over contact phases and the cost per collision
//! at several steps per collision, and the headline — how many steps per
//! collision, and how much wall time per collision, each scheme needs for a
//! 1 % and a 0.3 % worst-case error.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;
use serde_json::json;

use super::report::{mean, pct, pct_abs, plot, table};
use super::runs::{build, fastest_per_step, set_path, timed_step};
use super::*;
use crate::tools::plot::{Series, Style};

const SCHEMES: [&str; 2] = ["Step", "Exact"];
const TARGETS: [f64; 2] = [1e-2, 3e-3];

/// scenes/two_beads.ron from the working directory, else from the source tree.
fn two_beads() -> Res<(PathBuf, String)> {
    let local = PathBuf::from("scenes/two_beads.ron");
    let p = if local.is_file() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/two_beads.ron")
    };
    let text = std::fs::read_to_string(&p).map_err(|_| AccuracyError::SceneNotFound(p.clone()))?;
    Ok((p, text))
}

/// One collision of the scene's pair at `spc` steps per collision
/// (`run.dt=Auto(steps_per_collision: spc)`) with the surfaces `gap` apart:
/// (ε_n, step times).
fn collide(scene: &(PathBuf, String), spc: f64, gap: f64, onset: &str) -> Res<(f64, Vec<f64>)> {
    collide_with(scene, spc, gap, onset, None)
}

/// As [`collide`], with the material's `damping` replaced when given.
fn collide_with(
    scene: &(PathBuf, String),
    spc: f64,
    gap: f64,
    onset: &str,
    damping: Option<&str>,
) -> Res<(f64, Vec<f64>)> {
    let x0 = R + 0.5 * gap;
    let mut text = scene.1.clone();
    if let Some(d) = damping {
        text = set_path(&text, "materials.glass.damping", d)?;
    }
    text = set_path(
        &text,
        "run.dt",
        &format!("Auto(steps_per_collision: {spc:?})"),
    )?;
    text = set_path(&text, "run.contact_onset", onset)?;
    text = set_path(&text, "run.duration", "Steps(1000000)")?;
    text = set_path(
        &text,
        "bodies[0].source",
        &format!(
            "Spheres([(position: (-{x0:?}, 0.0, 0.0), radius: {R:?}, velocity: (0.5, 0.0, 0.0)), \
             (position: ({x0:?}, 0.0, 0.0), radius: {R:?}, velocity: (-0.5, 0.0, 0.0))])"
        ),
    )?;
    let mut s = build(&scene.0, &text)?;
    let overlap = |s: &crate::engine::sim::Simulation| {
        2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length()
    };
    let mut times = Vec::new();
    let mut touched = false;
    for _ in 0..10_000_000 {
        timed_step(&mut s, &mut times)?;
        let x = overlap(&s);
        touched |= x > 0.0;
        if touched && x <= 0.0 {
            break;
        }
    }
    if !touched || overlap(&s) > 0.0 {
        return Err(AccuracyError::NoOutcome(
            "a two-bead collision did not complete",
        ));
    }
    // Exact: the kick after release still holds part of the contact and the
    // next step's first half-kick half of that; two steps take it all in.
    timed_step(&mut s, &mut times)?;
    timed_step(&mut s, &mut times)?;
    Ok((s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x, times))
}

/// Errors over `phases` onset phases at one setting, and the wall time per
/// collision (step loop, fastest of `reps` repeats).
struct Sweep {
    errs: Vec<f64>,
    per_collision: f64,
}

fn sweep(
    scene: &(PathBuf, String),
    spc: f64,
    onset: &str,
    phases: usize,
    reps: usize,
) -> Res<Sweep> {
    let mu = bead_mass() / 2.0;
    let (eps0, tau0) = closed_form(KN, CN, mu);
    let h = tau0 / spc;
    let mut errs = Vec::with_capacity(phases);
    let mut wall = 0.0;
    for k in 0..phases {
        // 1 m/s: a gap of f·h puts the onset at phase f of a step (bin midpoints).
        let gap = (3.0 + (k as f64 + 0.5) / phases as f64) * h;
        let (eps, t) = collide(scene, spc, gap, onset)?;
        errs.push(eps / eps0 - 1.0);
        let mut all = vec![t];
        for _ in 1..reps {
            all.push(collide(scene, spc, gap, onset)?.1);
        }
        wall += fastest_per_step(&all);
    }
    Ok(Sweep {
        errs,
        per_collision: wall / phases as f64,
    })
}

/// Energy error per undamped collision, (v_out/v_in)² − 1, over `phases`
/// onset phases: Step's symplectic kick averages it out, and a window must
/// not add a bias (docs/physics.md §4).
fn sweep_undamped(
    scene: &(PathBuf, String),
    spc: f64,
    onset: &str,
    phases: usize,
) -> Res<Vec<f64>> {
    let (_, tau0) = closed_form(KN, 0.0, bead_mass() / 2.0);
    let h = tau0 / spc;
    (0..phases)
        .map(|k| {
            let gap = (3.0 + (k as f64 + 0.5) / phases as f64) * h;
            let (e, _) = collide_with(scene, spc, gap, onset, Some("Coefficient(0.0)"))?;
            Ok(e * e - 1.0)
        })
        .collect()
}

fn worst(e: &[f64]) -> f64 {
    e.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[derive(Serialize)]
struct Row {
    nominal: f64,
    spc: f64,
    /// Per scheme (Step, Exact): worst |error|, mean error, wall time per collision \[s\].
    worst: [f64; 2],
    mean: [f64; 2],
    per_collision: [f64; 2],
    /// Undamped (C_n = 0): mean and worst energy error per collision.
    undamped_mean: [f64; 2],
    undamped_worst: [f64; 2],
}

#[derive(Serialize)]
struct Need {
    target: f64,
    scheme: &'static str,
    /// Smallest steps per collision on the scan grid from which on the worst
    /// error stays within the target (None: not within the scan).
    spc: Option<f64>,
    worst: f64,
    per_collision: f64,
}

pub(super) fn part_onset(ctx: &mut Ctx) -> Res<PartOut> {
    let scene = two_beads()?;
    let nominal: &[f64] = if ctx.quick {
        &[10.0, 20.0, 50.0]
    } else {
        &[5.0, 10.0, 20.0, 35.0, 50.0, 100.0, 200.0]
    };
    let phases = if ctx.quick { 10 } else { 50 };
    let reps = ctx.reps;
    let mut rows = Vec::new();
    for &nom in nominal {
        let spc = nom * SPC_SCALE;
        let s = sweep(&scene, spc, SCHEMES[0], phases, reps)?;
        let e = sweep(&scene, spc, SCHEMES[1], phases, reps)?;
        let us = sweep_undamped(&scene, spc, SCHEMES[0], phases)?;
        let ue = sweep_undamped(&scene, spc, SCHEMES[1], phases)?;
        eprintln!(
            "  {spc:.2} steps per collision: worst ε_n error Step {:.3e}, Exact {:.3e}; undamped energy mean Step {:+.1e}, Exact {:+.1e}",
            worst(&s.errs),
            worst(&e.errs),
            mean(&us),
            mean(&ue)
        );
        rows.push(Row {
            nominal: nom,
            spc,
            worst: [worst(&s.errs), worst(&e.errs)],
            mean: [mean(&s.errs), mean(&e.errs)],
            per_collision: [s.per_collision, e.per_collision],
            undamped_mean: [mean(&us), mean(&ue)],
            undamped_worst: [worst(&us), worst(&ue)],
        });
    }
    // The headline: scan a geometric grid (ratio 1.1, non-integer values)
    // upwards; a setting counts once it and the next two are all within the
    // target, so one lucky alignment of onset and release phases does not.
    let grid: Vec<f64> = (0..)
        .map(|k| 5.0 * SPC_SCALE * 1.1f64.powi(k))
        .take_while(|s| *s <= if ctx.quick { 400.0 } else { 2000.0 })
        .collect();
    let mut needs = Vec::new();
    for scheme in SCHEMES {
        let mut scanned: Vec<(f64, f64)> = Vec::new();
        let mut found = [None; 2];
        for &spc in &grid {
            let w = worst(&sweep(&scene, spc, scheme, phases, 1)?.errs);
            scanned.push((spc, w));
            for (ti, t) in TARGETS.iter().enumerate() {
                let n = scanned.len();
                if found[ti].is_none() && n >= 3 && scanned[n - 3..].iter().all(|p| p.1 <= *t) {
                    found[ti] = Some(scanned[n - 3].0);
                }
            }
            if found.iter().all(Option::is_some) {
                break;
            }
        }
        for (ti, t) in TARGETS.iter().enumerate() {
            let need = match found[ti] {
                Some(spc) => {
                    let s = sweep(&scene, spc, scheme, phases, reps)?;
                    Need {
                        target: *t,
                        scheme,
                        spc: Some(spc),
                        worst: worst(&s.errs),
                        per_collision: s.per_collision,
                    }
                }
                None => Need {
                    target: *t,
                    scheme,
                    spc: None,
                    worst: f64::NAN,
                    per_collision: f64::NAN,
                },
            };
            eprintln!(
                "  {scheme} needs {:?} steps per collision for {} worst error",
                need.spc,
                pct_abs(*t)
            );
            needs.push(need);
        }
    }
    let (eps0, tau0) = closed_form(KN, CN, bead_mass() / 2.0);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`run.contact_onset: Step` (the default before 2026-12-21) applies the force at the evaluated overlap over the whole kick, so a contact that starts or ends inside a step gets its dashpot \
         (and spring) for the whole step or not at all, a first-order error; `Exact` (the default) integrates the impulse over only the part of the kick in which the pair overlaps, \
         with the overlap linear in time (docs/physics.md §4). scenes/two_beads.ron (k_n = {KN:.3e} N/m, C_n = {CN} kg/s: ε_n = {eps0:.5}, τ = {tau0:.4e} s) with \
         `run.dt=Auto(steps_per_collision: …)` and `run.contact_onset=…` set, {phases} contact phases per setting, steps per collision the nominal value × {SPC_SCALE}. \
         Cost: wall time of the step loop per collision (about steps per collision + 5 steps), one thread, fastest of {reps} repeat(s) per step.\n"
    );
    let head = [
        "steps per collision",
        "Step worst",
        "Step mean",
        "Exact worst",
        "Exact mean",
        "Step [µs per collision]",
        "Exact [µs per collision]",
        "Exact / Step cost",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!("{:.2}", r.spc),
                pct_abs(r.worst[0]),
                pct(r.mean[0]),
                pct_abs(r.worst[1]),
                pct(r.mean[1]),
                format!("{:.0}", 1e6 * r.per_collision[0]),
                format!("{:.0}", 1e6 * r.per_collision[1]),
                format!("{:.2}", r.per_collision[1] / r.per_collision[0]),
            ]
        })
        .collect();
    md.push_str("\n**ε_n error over contact phases**\n\n");
    md.push_str(&table(&head, &body));
    md.push_str(
        "\n**Energy per undamped collision** (C_n = 0: (v_out/v_in)² − 1 over the same contact phases; a scheme that feeds or drains energy \
         shows a mean that does not average out, which over many collisions heats or cools a gas)\n\n",
    );
    let head = [
        "steps per collision",
        "Step mean",
        "Step worst",
        "Exact mean",
        "Exact worst",
    ];
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!("{:.2}", r.spc),
                format!("{:+.1e}", r.undamped_mean[0]),
                format!("{:.1e}", r.undamped_worst[0]),
                format!("{:+.1e}", r.undamped_mean[1]),
                format!("{:.1e}", r.undamped_worst[1]),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    md.push_str("\n**What each scheme needs** (the smallest steps per collision on a ×1.1 grid from which on the worst error stays within the target, and the two-bead wall time per collision there)\n\n");
    let head = [
        "worst ε_n error",
        "Step: steps per collision",
        "Step: worst / µs per collision",
        "Exact: steps per collision",
        "Exact: worst / µs per collision",
        "Step / Exact wall time",
    ];
    let body: Vec<Vec<String>> = TARGETS
        .iter()
        .map(|t| {
            let get = |s: &str| needs.iter().find(|n| n.target == *t && n.scheme == s);
            let cell = |n: Option<&Need>| match n.and_then(|n| n.spc.map(|s| (s, n))) {
                Some((s, n)) => (
                    format!("{s:.1}"),
                    format!("{} / {:.0}", pct_abs(n.worst), 1e6 * n.per_collision),
                ),
                None => ("beyond the scan".into(), "—".into()),
            };
            let (a, b) = (get("Step"), get("Exact"));
            let ratio = match (a, b) {
                (Some(a), Some(b)) if a.spc.is_some() && b.spc.is_some() => {
                    format!("{:.1}×", a.per_collision / b.per_collision)
                }
                _ => "—".into(),
            };
            let (sa, sb) = cell(a);
            let (ea, eb) = cell(b);
            vec![format!("≤ {}", pct_abs(*t)), sa, sb, ea, eb, ratio]
        })
        .collect();
    md.push_str(&table(&head, &body));
    md.push('\n');
    let pts = |i: usize| rows.iter().map(|r| (r.spc, r.worst[i])).collect::<Vec<_>>();
    md.push_str(&plot(
        ctx,
        "onset-error-vs-spc",
        "Worst ε_n error vs steps per collision: Step and Exact onset",
        ("steps per collision", "worst abs(ε_n error)"),
        vec![
            Series::new("Step", pts(0), Style::LinePoints),
            Series::new("Exact", pts(1), Style::LinePoints),
        ],
        (true, true),
    )?);
    if let (Some(a), Some(b)) = (rows.first(), rows.last())
        && rows.len() >= 2
    {
        let order = |i: usize| (a.worst[i] / b.worst[i]).ln() / (b.spc / a.spc).ln();
        let _ = writeln!(
            md,
            "- From {:.0} to {:.0} steps per collision the worst error falls with observed order {:.2} for Step and {:.2} for Exact; \
             Exact's mean and worst errors nearly coincide (what is left is the leapfrog's phase-independent error), Step's differ by the switching error.",
            a.spc,
            b.spc,
            order(0),
            order(1)
        );
    }
    let cost: Vec<f64> = rows
        .iter()
        .map(|r| r.per_collision[1] / r.per_collision[0])
        .collect();
    let _ = writeln!(
        md,
        "- Per step, Exact costs {:.2}× Step on the two beads (the window test runs on every step of a pair listed but not in contact), so the wall time a target needs scales with its steps per collision.",
        mean(&cost)
    );
    let bias = |i: usize| {
        rows.iter()
            .fold(0.0f64, |m, r| m.max(r.undamped_mean[i].abs()))
    };
    let spread = |i: usize| rows.iter().fold(0.0f64, |m, r| m.max(r.undamped_worst[i]));
    let _ = writeln!(
        md,
        "- Undamped, the largest mean energy error per collision over these settings is {:.1e} for Step and {:.1e} for Exact, the largest single collision's {:.1e} and {:.1e}.",
        bias(0),
        bias(1),
        spread(0),
        spread(1)
    );
    Ok(PartOut {
        markdown: md,
        facts: json!({ "rows": rows, "needs": needs, "phases": phases }),
    })
}
