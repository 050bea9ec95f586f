//! `sinter accuracy`: what accuracy costs in time.
//!
//! Runs reference problems with closed forms (two-bead collisions, a bonded
//! pair, a frictionless gas, an oblique spinning collision) and the mission's
//! 78 m/s impact (`scenes/impact78.ron`) over a range of settings, and writes
//! `OUT/accuracy-cost.md`: for each part a table, a plot
//! (`OUT/accuracy-cost/*.png` and `.svg`) and the wall time the part took.
//!
//! Why it is built the way it is:
//! - Timings cover the step loop only (no scene loading, priming or
//!   analysis), on one thread, so they say what a setting costs per step and
//!   per simulated second. Where a few per cent matter (skin, ledger) the
//!   fastest of several repeats is taken: the machine may be shared, and
//!   interference only ever adds time.
//! - One collision's error depends on where inside a step contact starts and
//!   ends (the dashpot switches on and off between steps, docs/physics.md §4), so
//!   collision errors are means and worst cases over evenly spaced contact
//!   phases at non-integer steps per collision, as in tests/contact_normal.rs.
//! - The impact outcome can be chaotic, so every impact setting is an
//!   ensemble over aim points jittered by `--jitter` (1 µm). Every setting uses the same
//!   seeded draws, so settings can be compared run by run (paired) as well as
//!   in distribution.
//! - Each part's text and numbers are kept in `OUT/accuracy-cost/results.json`;
//!   `--only NAME` reruns one part and re-renders the report from the stored
//!   others, so one part can be redone without rerunning the study.

//!
//! Layout: this file holds the command line, the errors, the shared
//! context and the driver; `runs` builds, edits and times the small runs,
//! `steps` is part 1, `onset` part 1b, `onset_impact` part 1c, `impact` the impact ensembles the impact parts share,
//! `impact_parts` parts 2, 3 and 4c, `knobs` parts 4a, 4b and 4d, and
//! `report` renders `accuracy-cost.md`.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use serde_json::{Value, json};

use crate::analysis::{ExperimentError, FractionError};
use crate::engine::error::{SceneError, SimError};
use crate::tools::plot::PlotError;

mod impact;
mod impact_parts;
mod knobs;
mod onset;
mod onset_impact;
mod report;
mod runs;
mod steps;

use impact::{Impact, ImpactRun};
use report::today;

/// The parts of the study, in report order: `--only` name and section title.
pub const PARTS: [(&str, &str); 9] = [
    ("steps", "1. Steps per collision: reference problems"),
    ("onset", "1b. Contact onset and release: Step vs Exact"),
    (
        "onset-impact",
        "1c. Contact onset and the impact outcome: Step vs Exact ensembles",
    ),
    (
        "stiffness",
        "2. Projectile–bead stiffness for the 78 m/s impact",
    ),
    ("impact-steps", "3. Impact outcome vs steps per collision"),
    ("skin", "4a. Neighbour skin"),
    ("frame", "4b. Tangential frame method: Rotate vs Project"),
    ("dt-mode", "4c. Staged vs Auto time step for the impact"),
    ("ledger", "4d. Energy ledger on or off"),
];

const PART_NAMES: [&str; 9] = [
    "steps",
    "onset",
    "onset-impact",
    "stiffness",
    "impact-steps",
    "skin",
    "frame",
    "dt-mode",
    "ledger",
];

/// Folder (under `--out`) holding the plots and `results.json`; the report links into it.
const PLOT_DIR: &str = "accuracy-cost";

#[derive(clap::Args, Debug)]
pub struct AccuracyArgs {
    /// Fewer settings, smaller ensembles, shorter runs (well under a minute):
    /// a smoke test of the study, not its results.
    #[arg(long)]
    pub quick: bool,
    /// Output directory: OUT/accuracy-cost.md, plots and results.json under OUT/accuracy-cost/.
    #[arg(long, default_value = "docs")]
    pub out: PathBuf,
    /// Rerun one part only; the other parts are kept from OUT/accuracy-cost/results.json.
    #[arg(long, value_name = "NAME", value_parser = clap::builder::PossibleValuesParser::new(PART_NAMES))]
    pub only: Option<String>,
    /// The impact scene. Default: scenes/impact78.ron (from the working directory, else from the source tree).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Runs per impact ensemble (at least 2). Default 64, or 8 with --quick.
    #[arg(long)]
    pub ensemble: Option<usize>,
    /// Half-width of the uniform aim jitter of the ensembles, per axis [m].
    /// 1 µm probes chaos; 1e-4 (±0.1 mm) is the scale of a real aiming error.
    #[arg(long, value_name = "M", default_value_t = 1e-6)]
    pub jitter: f64,
}

// ------------------------------------------------------------ constants

/// The paper's glass bead (docs/physics.md §7).
const R: f64 = 2.4e-3;
const RHO: f64 = 2500.0;
const KN: f64 = 5.91e4;
const CN: f64 = 1.16;
/// Bonded-pair test: centres 10 % closer than touching, Y = 4 MPa (docs/physics.md §5).
const BOND_Y: f64 = 4e6;
/// Steps per collision are the nominal values × this, so the release does not
/// fall at the same phase of a step as the onset (a whole number would
/// correlate the two switching errors).
const SPC_SCALE: f64 = 1.008;
/// Seed of the aim jitter draws (the half-width is `--jitter`).
const JITTER_SEED: u64 = 78;
/// A predicted projectile overlap above this fraction of its radius gets the
/// stop guard raised (the default stop is 0.5; the estimate ignores damping).
const RAISE_GUARD_ABOVE: f64 = 0.45;
const RAISED_STOP: f64 = 3.0;

fn bead_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// Closed-form ε_n and τ of the linear spring–dashpot (docs/physics.md §3).
fn closed_form(k: f64, c: f64, mu: f64) -> (f64, f64) {
    let alpha = c / (2.0 * mu);
    let w1 = (k / mu - alpha * alpha).sqrt();
    (
        (-std::f64::consts::PI * alpha / w1).exp(),
        std::f64::consts::PI / w1,
    )
}

// ------------------------------------------------------------ errors

/// Why the study stopped, with the CLI's exit code: 2 bad input (flags, the
/// scene, a generated scene or edit), 3 a reference run that stopped or
/// gave no outcome, 4 output that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AccuracyError {
    #[error("--ensemble must be at least 2 (a spread needs two runs)")]
    Ensemble,
    #[error("--jitter must be a length in metres in (0, 1e-3], got {0}")]
    Jitter(f64),
    #[error("--scene {}: file not found", .0.display())]
    SceneNotFound(PathBuf),
    #[error("scenes/impact78.ron not found here or in the source tree; give --scene")]
    NoDefaultScene,
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("{}: the scene has no projectile", .0.display())]
    NoProjectile(PathBuf),
    #[error("{}: the scene names no `output.experiment`, so the fidelity A cannot be computed", .0.display())]
    NoExperiment(PathBuf),
    #[error("{}: {source}", path.display())]
    Experiment {
        path: PathBuf,
        #[source]
        source: ExperimentError,
    },
    #[error("the projectile was not built")]
    ProjectileNotBuilt,
    #[error("{path}: {message}")]
    EditPath { path: String, message: String },
    #[error("editing the scene at `{path}`: {source}")]
    Edit {
        path: String,
        #[source]
        source: runs::EditError,
    },
    #[error("a generated scene does not load:\n{0}")]
    GeneratedLoad(#[source] SceneError),
    #[error("a generated scene does not build:\n{0}")]
    GeneratedBuild(#[source] SceneError),
    #[error("priming failed: {0}")]
    Priming(#[source] SimError),
    #[error("a reference run stopped: {0}")]
    RunStopped(#[source] SimError),
    /// A reference problem that ran but never produced what is measured.
    #[error("{0}")]
    NoOutcome(&'static str),
    #[error("fidelity: {0}")]
    Fidelity(#[source] FractionError),
    #[error("cannot create {}: {source}", path.display())]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("plot {stem}: {source}")]
    Plot {
        stem: String,
        #[source]
        source: PlotError,
    },
}

impl AccuracyError {
    pub fn exit_code(&self) -> u8 {
        use AccuracyError::*;
        match self {
            Priming(_) | RunStopped(_) | NoOutcome(_) | Fidelity(_) => 3,
            CreateDir { .. } | Write { .. } | Plot { .. } => 4,
            _ => 2,
        }
    }
}

type Res<T> = Result<T, AccuracyError>;

// ------------------------------------------------------------ entry point

pub fn main(args: &AccuracyArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Everything the parts share.
struct Ctx {
    quick: bool,
    /// Repeats of every timed run (see `fastest_per_step`).
    reps: usize,
    plots: PathBuf,
    imp: Impact,
    ensemble: usize,
    /// Ensembles (and the nominal run's cost) by scene text: parts share the
    /// reference ensemble, and runs are deterministic, so once per invocation is enough.
    cache: HashMap<String, (Vec<ImpactRun>, f64)>,
}

fn run(args: &AccuracyArgs) -> Res<()> {
    let t_all = Instant::now();
    let ensemble = args.ensemble.unwrap_or(if args.quick { 8 } else { 64 });
    if ensemble < 2 {
        return Err(AccuracyError::Ensemble);
    }
    let scene = resolve_scene(args.scene.as_deref())?;
    if !(args.jitter.is_finite() && args.jitter > 0.0 && args.jitter <= 1e-3) {
        return Err(AccuracyError::Jitter(args.jitter));
    }
    let mut imp = Impact::load(&scene)?;
    imp.jitter = args.jitter;
    let plots = args.out.join(PLOT_DIR);
    std::fs::create_dir_all(&plots).map_err(|source| AccuracyError::CreateDir {
        path: plots.clone(),
        source,
    })?;
    let results_path = plots.join("results.json");
    // A full study replaces every part; `--only` keeps the others.
    let mut stored: BTreeMap<String, Value> = if args.only.is_some() {
        std::fs::read_to_string(&results_path)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .and_then(|v| v["parts"].as_object().cloned())
            .map(|m| m.into_iter().collect())
            .unwrap_or_default()
    } else {
        BTreeMap::new()
    };
    let mut ctx = Ctx {
        quick: args.quick,
        reps: if args.quick { 1 } else { 3 },
        plots,
        imp,
        ensemble,
        cache: HashMap::new(),
    };
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "));
    for (name, _) in PARTS {
        if args.only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        eprintln!("accuracy: {name} …");
        let t0 = Instant::now();
        let cpu0 = cpu_seconds();
        let out = match name {
            "steps" => steps::part_steps(&mut ctx)?,
            "onset" => onset::part_onset(&mut ctx)?,
            "onset-impact" => onset_impact::part_onset_impact(&mut ctx)?,
            "stiffness" => impact_parts::part_stiffness(&mut ctx)?,
            "impact-steps" => impact_parts::part_impact_steps(&mut ctx)?,
            "skin" => knobs::part_skin(&mut ctx)?,
            "frame" => knobs::part_frame(&mut ctx)?,
            "dt-mode" => impact_parts::part_dt_mode(&mut ctx)?,
            "ledger" => knobs::part_ledger(&mut ctx)?,
            _ => unreachable!("every part is listed"),
        };
        let wall = t0.elapsed().as_secs_f64();
        let cpu = cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        eprintln!("accuracy: {name} done in {wall:.1} s");
        stored.insert(
            name.to_string(),
            json!({
                "markdown": out.markdown,
                "facts": out.facts,
                "wall_seconds": wall,
                "cpu_seconds": cpu,
                "quick": ctx.quick,
                "ensemble": ctx.ensemble,
                "date": today(),
                "load_average_at_start": load,
            }),
        );
        // Written after every part, so an interrupted study keeps what it measured.
        write_results(&results_path, &stored, &ctx)?;
    }
    let report = report::render(&stored, &ctx);
    let md = args.out.join("accuracy-cost.md");
    crate::io::output::atomic_write(&md, report.as_bytes()).map_err(|source| {
        AccuracyError::Write {
            path: md.clone(),
            source,
        }
    })?;
    eprintln!(
        "accuracy: wrote {} and {}/ in {:.1} s",
        md.display(),
        ctx.plots.display(),
        t_all.elapsed().as_secs_f64()
    );
    Ok(())
}

/// CPU time of this process so far \[s\] (Linux: utime + stime from
/// /proc/self/stat, at the usual 100 ticks per second). Set against a part's
/// wall time it shows how much of that wall time was spent waiting for a
/// core on a shared machine.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may contain spaces) in parentheses.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

fn write_results(path: &Path, stored: &BTreeMap<String, Value>, ctx: &Ctx) -> Res<()> {
    let doc = json!({
        "scene": ctx.imp.path.display().to_string(),
        "scene_sha256": crate::io::summary::content_hash(&ctx.imp.text),
        "sinter_version": env!("CARGO_PKG_VERSION"),
        "git_commit": crate::io::summary::GIT_COMMIT,
        "parts": stored,
    });
    let text = serde_json::to_string_pretty(&doc).expect("results serialise");
    crate::io::output::atomic_write(path, text.as_bytes()).map_err(|source| AccuracyError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The impact scene: as given, else `scenes/impact78.ron` from the working
/// directory, else from the source tree this binary was built from.
fn resolve_scene(given: Option<&Path>) -> Res<PathBuf> {
    if let Some(p) = given {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(AccuracyError::SceneNotFound(p.to_path_buf()))
        };
    }
    let local = PathBuf::from("scenes/impact78.ron");
    if local.is_file() {
        return Ok(local);
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/impact78.ron");
    if built.is_file() {
        return Ok(built);
    }
    Err(AccuracyError::NoDefaultScene)
}

/// What a part hands back: its section text and the numbers the
/// recommendations (and `results.json` readers) use.
struct PartOut {
    markdown: String,
    facts: Value,
}
