//! `sinter check FILE`: validate any file sinter reads — a scene, a sweep, a
//! build-target recipe or a body file, told apart by the file itself — and
//! print what it would do, without writing anything.

use std::path::Path;
use std::process::ExitCode;

use crate::engine::error::SceneError;
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::ron_cst::{self, NodeKind};

/// The kinds of RON file sinter reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    Scene,
    Sweep,
    Recipe,
    Body,
}

/// A file's kind, from the struct name its top level is written with
/// (`Sweep(..)`, `Recipe(..)`, `Body(..)`); anything else is a scene, whose
/// own errors then say what is wrong.
pub fn kind_of(text: &str) -> FileKind {
    let name = ron_cst::parse(text).ok().and_then(|root| match root.kind {
        NodeKind::Struct { name, .. } | NodeKind::Tuple { name, .. } => name,
        _ => None,
    });
    match name.as_deref() {
        Some("Sweep") => FileKind::Sweep,
        Some("Recipe") => FileKind::Recipe,
        Some("Body") => FileKind::Body,
        _ => FileKind::Scene,
    }
}

fn fail(e: &SceneError) -> ExitCode {
    eprintln!("{e}");
    ExitCode::from(2)
}

pub fn main(path: &Path, sets: &[String]) -> ExitCode {
    let text = match crate::scene::read_text(path) {
        Ok(t) => t,
        Err(e) => return fail(&e),
    };
    let kind = kind_of(&text);
    if kind != FileKind::Scene && !sets.is_empty() {
        eprintln!(
            "error: {}: --set applies to scenes; this is a {} file",
            path.display(),
            match kind {
                FileKind::Sweep => "sweep",
                FileKind::Recipe => "recipe",
                _ => "body",
            }
        );
        return ExitCode::from(2);
    }
    match kind {
        FileKind::Scene => scene(path, sets),
        FileKind::Sweep => sweep(path),
        FileKind::Recipe => recipe(path, &text),
        FileKind::Body => body(path),
    }
}

fn scene(path: &Path, sets: &[String]) -> ExitCode {
    let loaded = match crate::scene::load(path, sets) {
        Ok(l) => l,
        Err(e) => return fail(&e),
    };
    for w in &loaded.warnings {
        say!("warning: {w}");
    }
    let dt = crate::systems::timestep::analyse(&loaded.scene, &loaded.built);
    say!("scene: {}", path.display());
    say!(
        "particles: {} ({} projectiles), bonds: {}, walls: {}",
        loaded.built.particles.len(),
        loaded
            .built
            .particles
            .iter()
            .filter(|p| p.projectile)
            .count(),
        loaded.built.bonds.len(),
        loaded.built.walls.len()
    );
    say!("time step: {:.4e} s", dt.dt);
    if let Some(eta) = dt.adaptive {
        say!(
            "the step adapts: each step is the one above halved (up to 2^-{} of it) while self-gravity's η √(ℓ/max|a|), η = {eta}, is shorter; re-evaluated after every step",
            crate::engine::timestep::MAX_RUNG
        );
    }
    say!();
    say!(
        "{:<28} {:>10} {:>10} {:>10} {:>8} {:>9} {:>10} {:>9} {:>8}",
        "pair",
        "k [N/m]",
        "mu [kg]",
        "tau [s]",
        "steps",
        "v [m/s]",
        "x_v [m]",
        "F [N]",
        "x/r"
    );
    for r in &dt.rows {
        say!(
            "{:<28} {:>10.3e} {:>10.3e} {:>10.3e} {:>8.1} {:>9.3} {:>10.3e} {:>9.3e} {:>7.2}%",
            r.pair,
            r.k,
            r.mu,
            r.tau,
            r.steps_per_collision,
            r.approach_speed,
            r.overlap_kinetic,
            r.load,
            100.0 * r.overlap_fraction
        );
    }
    say!();
    say!(
        "overlap guards: warn {:.0} %, severe {:.0} %, stop {:.0} % of the smaller radius",
        100.0 * loaded.scene.guards.warn,
        100.0 * loaded.scene.guards.severe,
        100.0 * loaded.scene.guards.stop
    );
    for w in &dt.warnings {
        say!("warning: {w}");
    }
    // Building the simulation re-checks the step (with located errors) and the schedule.
    match Simulation::new(loaded, &RunOptions::default()) {
        Ok(sim) => {
            say!("schedule: {}", sim.schedule.names().join(" → "));
            match (sim.end_time, sim.dt.coarse_dt) {
                (Some(t), Some(c)) => say!(
                    "staged step: fine {:.4e} s near projectiles, coarse {c:.4e} s otherwise; run to t = {t} s",
                    sim.res.params.dt
                ),
                _ if sim.dt.adaptive.is_some() => say!(
                    "steps to run: {} at the Auto step (more where the step adapts)",
                    sim.end_step
                ),
                _ => say!("steps to run: {}", sim.end_step),
            }
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}

/// A sweep: every run loaded and built, then the plan.
fn sweep(path: &Path) -> ExitCode {
    let plan = match crate::tools::sweep::plan(path) {
        Ok(p) => p,
        Err(e) => return fail(&e),
    };
    let checked = match plan.validate() {
        Ok(c) => c,
        Err(e) => return fail(&e),
    };
    let n = plan.runs.len();
    say!(
        "sweep: {}{}",
        path.display(),
        if plan.name.is_empty() {
            String::new()
        } else {
            format!(" (\"{}\")", plan.name)
        }
    );
    say!("base scene: {}", plan.base.display());
    if !plan.fixed.is_empty() {
        say!("set in every run: {}", plan.fixed.join(", "));
    }
    say!("runs: {n}, every one loads and builds");
    let cols: Vec<&str> = plan.columns.iter().map(|c| c.name.as_str()).collect();
    say!();
    say!("{:>6}  {}", "index", cols.join("  "));
    const HEAD: usize = 10;
    for r in plan.runs.iter().take(HEAD) {
        say!("{:>6}  {}", r.index, r.values.join("  "));
    }
    if n > HEAD {
        say!("   …    ({} more)", n - HEAD);
    }
    say!();
    let out = crate::tools::sweep::default_out(path);
    say!(
        "output (default --out {}): sweep.json (the plan), sweep.csv (one row per run), runs/<folder>/ per run, e.g. runs/{}",
        out.display(),
        plan.runs.first().map_or("", |r| r.folder.as_str())
    );
    for (w, k) in &checked.warnings {
        say!("warning: {w} ({k} of {n} runs)");
    }
    ExitCode::SUCCESS
}

/// A recipe: its file and every stage scene checked (the bodies later stages
/// load are built by earlier ones, so stage scenes are validated, not built).
fn recipe(path: &Path, text: &str) -> ExitCode {
    let r: crate::tools::build_target::Recipe = match crate::scene::parse(path, text) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let loc = crate::scene::Locator::for_text(path, text);
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut issues = Vec::new();
    if r.stages.is_empty() {
        issues.push(loc.issue("stages", "no stages: a recipe needs at least one"));
    }
    let mut lines = Vec::new();
    for (i, st) in r.stages.iter().enumerate() {
        let scene = dir.join(&st.scene);
        match crate::scene::read_text(&scene)
            .and_then(|t| crate::scene::check_text(&scene, &t).map(|s| (s, t)))
        {
            Ok((s, _)) => lines.push(format!(
                "  {}. {} → {}{}",
                i + 1,
                scene.display(),
                s.output
                    .body_file
                    .as_deref()
                    .unwrap_or("(no product: add output.body_file)"),
                if st.result { " (result)" } else { "" }
            )),
            Err(e) => {
                let at = format!("stages[{i}].scene");
                for m in e.issues {
                    issues.push(loc.issue(&at, m.to_string()));
                }
            }
        }
    }
    if !issues.is_empty() {
        return fail(&SceneError { issues });
    }
    say!(
        "recipe: {}{}",
        path.display(),
        if r.name.is_empty() {
            String::new()
        } else {
            format!(" (\"{}\")", r.name)
        }
    );
    say!(
        "stages ({}), each scene validated; products are built in order by `sinter build-target`:",
        r.stages.len()
    );
    for l in lines {
        say!("{l}");
    }
    say!(
        "output (default --out {}): one folder per stage, the products, target.json",
        crate::tools::build_target::default_out(path).display()
    );
    ExitCode::SUCCESS
}

/// A body file (with its includes): particles and bonds checked.
fn body(path: &Path) -> ExitCode {
    match crate::scene::build::check_body_file(path) {
        Ok(s) => {
            say!("body file: {}", path.display());
            say!(
                "particles: {}, bonds: {} ({} intact), files: {}",
                s.particles,
                s.bonds,
                s.intact,
                s.files
            );
            say!(
                "load it from a scene with `source: File(\"{}\")` (relative to the scene)",
                path.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}
