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

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;
use serde_json::{Value, json};

use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::ron_cst::{self, NodeKind, PathSeg};
use crate::systems::fragment_label::{Link, label};
use crate::tools::plot::{AxisOpts, Series, Style, plot_xy};

/// The parts of the study, in report order: `--only` name and section title.
pub const PARTS: [(&str, &str); 7] = [
    ("steps", "1. Steps per collision: reference problems"),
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

const PART_NAMES: [&str; 7] = [
    "steps",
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

/// A failure with the CLI's exit code (2 bad input, 3 a run stopped, 4 I/O).
#[derive(Debug)]
struct Fail {
    code: u8,
    msg: String,
}

type Res<T> = Result<T, Fail>;

fn bad(msg: impl Into<String>) -> Fail {
    Fail {
        code: 2,
        msg: msg.into(),
    }
}

fn stopped(msg: impl Into<String>) -> Fail {
    Fail {
        code: 3,
        msg: msg.into(),
    }
}

fn io_fail(msg: impl Into<String>) -> Fail {
    Fail {
        code: 4,
        msg: msg.into(),
    }
}

// ------------------------------------------------------------ entry point

pub fn main(args: &AccuracyArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.msg);
            ExitCode::from(f.code)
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
        return Err(bad(
            "--ensemble must be at least 2 (a spread needs two runs)",
        ));
    }
    let scene = resolve_scene(args.scene.as_deref())?;
    if !(args.jitter.is_finite() && args.jitter > 0.0 && args.jitter <= 1e-3) {
        return Err(bad(format!(
            "--jitter must be a length in metres in (0, 1e-3], got {}",
            args.jitter
        )));
    }
    let mut imp = Impact::load(&scene)?;
    imp.jitter = args.jitter;
    let plots = args.out.join(PLOT_DIR);
    std::fs::create_dir_all(&plots)
        .map_err(|e| io_fail(format!("cannot create {}: {e}", plots.display())))?;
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
            "steps" => part_steps(&mut ctx)?,
            "stiffness" => part_stiffness(&mut ctx)?,
            "impact-steps" => part_impact_steps(&mut ctx)?,
            "skin" => part_skin(&mut ctx)?,
            "frame" => part_frame(&mut ctx)?,
            "dt-mode" => part_dt_mode(&mut ctx)?,
            "ledger" => part_ledger(&mut ctx)?,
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
    let report = render(&stored, &ctx);
    let md = args.out.join("accuracy-cost.md");
    crate::io::output::atomic_write(&md, report.as_bytes())
        .map_err(|e| io_fail(format!("writing {}: {e}", md.display())))?;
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
    crate::io::output::atomic_write(path, text.as_bytes())
        .map_err(|e| io_fail(format!("writing {}: {e}", path.display())))
}

/// The impact scene: as given, else `scenes/impact78.ron` from the working
/// directory, else from the source tree this binary was built from.
fn resolve_scene(given: Option<&Path>) -> Res<PathBuf> {
    if let Some(p) = given {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(bad(format!("--scene {}: file not found", p.display())))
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
    Err(bad(
        "scenes/impact78.ron not found here or in the source tree; give --scene",
    ))
}

/// What a part hands back: its section text and the numbers the
/// recommendations (and `results.json` readers) use.
struct PartOut {
    markdown: String,
    facts: Value,
}

// ------------------------------------------------------------ scene editing

/// Set `path` (e.g. `guards.stop`, `materials.glass.tangential.frame`) to
/// `value` (RON text). A field the scene lacks is added to its parent struct,
/// creating missing parent structs on the way: `--set` only replaces fields
/// that exist, and these edits need defaults the scene leaves implicit.
fn set_path(text: &str, path: &str, value: &str) -> Res<String> {
    let segs = ron_cst::parse_path(path).map_err(|e| bad(format!("{path}: {e}")))?;
    set_segs(text, &segs, value).map_err(|m| bad(format!("editing the scene at `{path}`: {m}")))
}

fn set_segs(text: &str, segs: &[PathSeg], value: &str) -> Result<String, String> {
    let root = ron_cst::parse(text).map_err(|e| e.to_string())?;
    if root.find(segs).is_some() {
        return ron_cst::set_value(text, segs, value).map_err(|e| e.message);
    }
    let (last, parent) = segs.split_last().ok_or("empty path")?;
    let PathSeg::Field(name) = last else {
        return Err("only missing struct fields can be added".into());
    };
    let node = if parent.is_empty() {
        Some(&root)
    } else {
        root.find(parent)
    };
    match node {
        Some(n) => {
            if !matches!(n.kind, NodeKind::Struct { .. }) {
                return Err(format!("the parent of `{name}` is not a struct"));
            }
            let close = text[..n.span.end]
                .rfind(')')
                .ok_or("the parent struct has no closing parenthesis")?;
            let before = text[..close].trim_end();
            let sep = if before.ends_with(',') || before.ends_with('(') {
                ""
            } else {
                ","
            };
            Ok(format!("{before}{sep} {name}: {value}{}", &text[close..]))
        }
        None => set_segs(text, parent, &format!("({name}: {value})")),
    }
}

// ------------------------------------------------------------ small runs

fn build(path: &Path, text: &str) -> Res<Simulation> {
    let loaded = crate::scene::load_str(path, text, &[])
        .map_err(|e| bad(format!("a generated scene does not load:\n{e}")))?;
    let mut sim = Simulation::new(loaded, &RunOptions::default())
        .map_err(|e| bad(format!("a generated scene does not build:\n{e}")))?;
    // One thread: the timings are per-core costs (these scenes are below the
    // parallel threshold anyway; results do not depend on it).
    sim.res.params.parallel = false;
    sim.prime()
        .map_err(|e| stopped(format!("priming failed: {e}")))?;
    Ok(sim)
}

fn gen_path() -> &'static Path {
    Path::new("<accuracy>.ron")
}

/// One step, recording its wall time.
fn timed_step(sim: &mut Simulation, times: &mut Vec<f64>) -> Res<()> {
    let t0 = Instant::now();
    let r = sim.step();
    times.push(t0.elapsed().as_secs_f64());
    r.map_err(|e| stopped(format!("a reference run stopped: {e}")))
}

/// The cost of a deterministic run measured `reps` times: the sum over steps
/// of each step's fastest time. Another process taking the core lands on
/// different steps in each repeat, so this removes the time stolen on a
/// shared machine and leaves what the run costs on a free core; with one
/// repeat it is the plain wall time.
fn fastest_per_step(runs: &[Vec<f64>]) -> f64 {
    let Some(first) = runs.first() else {
        return 0.0;
    };
    if runs.iter().any(|r| r.len() != first.len()) {
        // Not the same run (cannot happen for deterministic runs): the fastest total.
        return runs
            .iter()
            .map(|r| r.iter().sum::<f64>())
            .fold(f64::INFINITY, f64::min);
    }
    (0..first.len())
        .map(|k| runs.iter().map(|r| r[k]).fold(f64::INFINITY, f64::min))
        .sum()
}

/// The final state's bits (positions, velocities, spins, bond states), to
/// tell bit-identical runs from merely close ones.
fn state_bits(sim: &Simulation) -> Vec<u64> {
    let st = &sim.res.state;
    let mut v = Vec::with_capacity(st.len() * 9 + sim.res.bonds.len());
    for d in &st.dy {
        for x in [d.pos, d.vel, d.omega] {
            v.extend(x.to_array().map(f64::to_bits));
        }
    }
    v.extend(sim.res.bonds.intact.iter().map(|&b| b as u64));
    v
}

/// Largest |Δx| between two states' positions \[m\] (for non-identical runs).
fn max_position_diff(a: &[u64], b: &[u64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    let n = a.len().min(b.len());
    let mut worst = 0.0f64;
    // Positions are the first 3 of every 9 words.
    for k in (0..n).step_by(9) {
        if k + 3 > n {
            break;
        }
        for c in 0..3 {
            let d = (f64::from_bits(a[k + c]) - f64::from_bits(b[k + c])).abs();
            worst = worst.max(d);
        }
    }
    worst
}

fn neighbour_seconds(sim: &Simulation) -> f64 {
    let t = &sim.res.timers;
    t.names
        .iter()
        .zip(&t.nanos)
        .filter(|(n, _)| **n == "neighbour_search")
        .map(|(_, ns)| *ns as f64 * 1e-9)
        .sum()
}

// ------------------------------------------------------------ part 1

struct Collision {
    eps: f64,
    duration: f64,
    times: Vec<f64>,
    time: f64,
}

/// Two of the paper's beads head-on at 1 m/s relative speed, surfaces `gap`
/// apart: restitution and contact duration (tests/contact_normal.rs).
fn collide(h: f64, gap: f64) -> Res<Collision> {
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
    let mut prev = (s.res.time, overlap(&s));
    for _ in 0..1_000_000 {
        timed_step(&mut s, &mut times)?;
        let now = (s.res.time, overlap(&s));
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
        return Err(stopped("a two-bead collision did not complete"));
    };
    Ok(Collision {
        eps: s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x,
        duration: off - on,
        times,
        time: s.res.time,
    })
}

fn bond_k_eff() -> (f64, f64) {
    let rho0 = 0.9 * 2.0 * R;
    let a = std::f64::consts::PI * R * R;
    (rho0, (2.0 * KN * R + BOND_Y * a) / rho0)
}

/// Relative error of the period of an undamped bonded pair against
/// 2π sqrt(μ/k_eff) at `spc` steps per bond collision time, with the
/// leapfrog's own prediction and the cost (tests/bonds.rs).
fn bond_period(spc: f64) -> Res<(f64, f64, Vec<f64>, f64)> {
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
    let mut prev = (s.res.time, 2e-3);
    while crossings.len() < 12 {
        timed_step(&mut s, &mut times)?;
        let now = (
            s.res.time,
            s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x,
        );
        if prev.1 > 0.0 && now.1 <= 0.0 {
            crossings.push(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
        }
        prev = now;
        if s.res.step > 100_000_000 {
            return Err(stopped("the bonded pair does not oscillate"));
        }
    }
    let period = (crossings[11] - crossings[1]) / 10.0;
    // Leapfrog on a harmonic oscillator: ω_num h = 2 asin(ω h / 2).
    let wh = omega * h;
    let predicted = wh / (2.0 * (wh / 2.0).asin()) - 1.0;
    Ok((period / want - 1.0, predicted, times, s.res.time))
}

/// A frictionless, undamped gas of `n` beads at 1 m/s in a walled box at 25 %
/// solid fraction (tests/conservation.rs), with a skin and the ledger switch.
fn gas_text(n: usize, spc: f64, skin: f64, ledger: bool) -> String {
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

struct GasEnergy {
    max_err: f64,
    times: Vec<f64>,
    time: f64,
    steps: u64,
}

/// Largest relative energy error of the gas over `taus` bead collision
/// times, sampled ten times per collision time (the ledger reports are not timed).
fn gas_energy(n: usize, spc: f64, taus: f64) -> Res<GasEnergy> {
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
        time: s.res.time,
        steps,
    })
}

#[derive(Serialize)]
struct StepsRow {
    nominal: f64,
    spc: f64,
    h_pair: f64,
    eps_mean: f64,
    eps_worst: f64,
    eps_min: f64,
    eps_max: f64,
    bound_2ah: f64,
    tau_mean: f64,
    tau_worst: f64,
    bond_err: f64,
    bond_predicted: f64,
    gas_err: f64,
    cost_pair: f64,
    cost_bond: f64,
    cost_gas: f64,
    gas_us_per_step: f64,
}

fn part_steps(ctx: &mut Ctx) -> Res<PartOut> {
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
         ±2αh is the first-order onset/release bound of docs/physics.md §4 (α = C_n/2μ).\n",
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
        let _ = writeln!(
            md,
            "- From {:.0} to {:.0} steps per collision the worst ε_n error falls {:.0}× (observed order {:.2}: first order, set by the dashpot switching on and off between steps), \
             the bond period error {:.0}× (order {:.2}), the gas energy error {:.0}× (order {:.2}); the cost grows {:.0}× (gas).",
            a.spc,
            b.spc,
            a.eps_worst / b.eps_worst,
            order(a.eps_worst, b.eps_worst),
            (a.bond_err / b.bond_err).abs(),
            order(a.bond_err.abs(), b.bond_err.abs()),
            a.gas_err / b.gas_err,
            order(a.gas_err, b.gas_err),
            b.cost_gas / a.cost_gas,
        );
    }
    let within = rows.iter().filter(|r| r.eps_worst <= r.bound_2ah).count();
    let _ = writeln!(
        md,
        "- The worst ε_n error is within ±2αh at {within} of {} settings; the mean error is far smaller than the worst case, because onset and release errors of opposite sign average out over phases.",
        rows.len()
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

// ------------------------------------------------------------ the impact

/// The impact scene and what the parts need to know about it.
struct Impact {
    path: PathBuf,
    text: String,
    aim: (f64, f64),
    experiment: Vec<f64>,
    r_proj: f64,
    m_proj: f64,
    m_bead: f64,
    speed: f64,
    /// Half-width of the ensembles' aim jitter per axis [m].
    jitter: f64,
}

impl Impact {
    fn load(path: &Path) -> Res<Impact> {
        let text = crate::scene::read_text(path).map_err(|e| bad(e.to_string()))?;
        let loaded = crate::scene::load_str(path, &text, &[]).map_err(|e| bad(e.to_string()))?;
        let sc = &loaded.scene;
        let p = sc
            .projectiles
            .first()
            .ok_or_else(|| bad(format!("{}: the scene has no projectile", path.display())))?;
        let exp = sc.output.experiment.as_ref().ok_or_else(|| {
            bad(format!(
                "{}: the scene names no `output.experiment`, so the fidelity A cannot be computed",
                path.display()
            ))
        })?;
        let exp_path = crate::tools::analyze::scene_relative(path, exp);
        let experiment = crate::analysis::read_experiment_fragments(&exp_path)
            .map_err(|e| bad(format!("{}: {e}", exp_path.display())))?;
        let proj = loaded
            .built
            .particles
            .iter()
            .find(|q| q.projectile)
            .ok_or_else(|| bad("the projectile was not built"))?;
        let m_bead = loaded
            .built
            .particles
            .iter()
            .filter(|q| !q.projectile)
            .map(|q| q.mass)
            .fold(f64::INFINITY, f64::min);
        Ok(Impact {
            path: path.to_path_buf(),
            aim: p.aim,
            experiment,
            r_proj: proj.radius,
            m_proj: proj.mass,
            m_bead,
            speed: p.speed,
            text,
            jitter: 1e-6,
        })
    }

    /// Reduced mass of the projectile–bead pair.
    fn mu(&self) -> f64 {
        self.m_proj * self.m_bead / (self.m_proj + self.m_bead)
    }

    /// The scene with `edits` (path, RON value) applied.
    fn variant(&self, edits: &[(&str, String)]) -> Res<String> {
        let mut t = self.text.clone();
        for (p, v) in edits {
            t = set_path(&t, p, v)?;
        }
        Ok(t)
    }
}

/// One impact run's cost and outcome.
#[derive(Debug, Clone)]
struct ImpactRun {
    wall: f64,
    steps: u64,
    fine: u64,
    coarse: u64,
    time: f64,
    dt_fine: f64,
    dt_coarse: Option<f64>,
    /// Largest projectile–bead overlap / the smaller radius.
    overlap: f64,
    /// Largest overlap over all pairs as the guards measure it.
    guard: f64,
    lr: f64,
    count: usize,
    a: f64,
    broken: usize,
    v_out: f64,
    stop: Option<String>,
    /// Fragment sizes (bead counts, largest first): runs with equal keys broke the same way.
    key: String,
    bits: Vec<u64>,
    rebuilds: u64,
    ns_seconds: f64,
    pairs: usize,
    particles: usize,
}

fn projectile_overlap(sim: &Simulation, proj: &[usize]) -> f64 {
    let st = &sim.res.state;
    let mut worst = 0.0f64;
    for &p in proj {
        for q in 0..st.len() {
            if st.projectile[q] {
                continue;
            }
            let x = st.radius[p] + st.radius[q] - (st.dy[q].pos - st.dy[p].pos).length();
            if x > 0.0 {
                worst = worst.max(x / st.radius[p].min(st.radius[q]));
            }
        }
    }
    worst
}

/// Run one impact to its stop rule (or end), timing the step loop. A run
/// stopped by a numerical guard is recorded as such, with its last good state.
fn run_impact(imp: &Impact, text: &str) -> Res<(ImpactRun, Vec<f64>)> {
    let mut sim = build(&imp.path, text)?;
    let proj: Vec<usize> = (0..sim.res.state.len())
        .filter(|&k| sim.res.state.projectile[k])
        .collect();
    let mut times = Vec::new();
    let mut overlap = 0.0f64;
    let mut stop = None;
    while !sim.finished() {
        let t0 = Instant::now();
        let r = sim.step();
        times.push(t0.elapsed().as_secs_f64());
        if let Err(e) = r {
            stop = Some(e.to_string());
            break;
        }
        overlap = overlap.max(projectile_overlap(&sim, &proj));
        if sim.res.stop_requested {
            break;
        }
    }
    let frag = label(&sim.res, Link::Bonds);
    let fractions = crate::analysis::mass_fractions(&frag.list);
    let a = crate::analysis::fidelity(&fractions, &imp.experiment)
        .map_err(|e| stopped(format!("fidelity: {e}")))?;
    let broken = sim.res.breaks.len();
    let sizes: Vec<String> = frag.list.iter().map(|f| f.count.to_string()).collect();
    let v_out = proj
        .first()
        .map_or(0.0, |&p| sim.res.state.dy[p].vel.length());
    let run = ImpactRun {
        wall: times.iter().sum(),
        steps: sim.res.step,
        fine: sim.fine_steps,
        coarse: sim.coarse_steps,
        time: sim.res.time,
        dt_fine: sim.res.params.dt,
        dt_coarse: sim.dt.coarse_dt,
        overlap,
        guard: sim.res.guards.max_fraction,
        lr: frag.summary.largest_fraction,
        count: frag.summary.fragment_count,
        a,
        broken,
        v_out,
        stop,
        key: sizes.join("+"),
        bits: state_bits(&sim),
        rebuilds: sim.res.neighbour_rebuilds,
        ns_seconds: neighbour_seconds(&sim),
        pairs: sim.res.pairs.len(),
        particles: sim.res.state.len(),
    };
    Ok((run, times))
}

impl Ctx {
    /// The ensemble of `text` over the jittered aim points, and the cost of
    /// one run at the nominal aim [s] (cached per invocation).
    fn ensemble_of(&mut self, text: &str) -> Res<(Vec<ImpactRun>, f64)> {
        if let Some(r) = self.cache.get(text) {
            return Ok(r.clone());
        }
        let (ax, ay) = self.imp.aim;
        let aims = crate::tools::sweep::jitter(
            &[ax, ay],
            &[self.imp.jitter, self.imp.jitter],
            crate::tools::sweep::Noise::Uniform,
            self.ensemble,
            JITTER_SEED,
            0,
        );
        let mut runs = Vec::with_capacity(aims.len());
        for a in aims {
            let t = set_path(
                text,
                "projectiles[0].aim",
                &format!("({:?}, {:?})", a[0], a[1]),
            )?;
            runs.push(run_impact(&self.imp, &t)?.0);
        }
        let cost = impact_timing(&self.imp, text, self.reps)?.0.wall;
        self.cache.insert(text.to_string(), (runs.clone(), cost));
        Ok((runs, cost))
    }
}

/// An ensemble's summary.
#[derive(Debug, Clone, Serialize)]
struct Stats {
    n: usize,
    stopped: usize,
    /// Cost of one run at the nominal aim, fastest per step over the repeats \[ms\].
    cost_ms: f64,
    /// Wall time of the ensemble's runs as measured (mean, std) \[ms\].
    wall_ms: [f64; 2],
    steps: f64,
    fine: f64,
    coarse: f64,
    dt_fine: f64,
    dt_coarse: Option<f64>,
    sim_time_ms: f64,
    overlap_max: f64,
    overlap_mean: f64,
    guard_max: f64,
    lr: [f64; 2],
    count: [f64; 2],
    a: [f64; 2],
    broken: [f64; 2],
    v_out: [f64; 2],
    distinct: usize,
    /// The most common outcome and how many runs had it.
    mode: String,
    mode_runs: usize,
}

fn stats(runs: &[ImpactRun]) -> Stats {
    let f = |g: &dyn Fn(&ImpactRun) -> f64| -> [f64; 2] {
        let v: Vec<f64> = runs.iter().map(g).collect();
        [mean(&v), std_dev(&v)]
    };
    let mut modes: BTreeMap<&str, usize> = BTreeMap::new();
    for r in runs {
        *modes.entry(r.key.as_str()).or_default() += 1;
    }
    let (mode, mode_runs) = modes
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(k, n)| (k.to_string(), *n))
        .unwrap_or_default();
    Stats {
        n: runs.len(),
        stopped: runs.iter().filter(|r| r.stop.is_some()).count(),
        cost_ms: f64::NAN,
        wall_ms: f(&|r| 1e3 * r.wall),
        steps: f(&|r| r.steps as f64)[0],
        fine: f(&|r| r.fine as f64)[0],
        coarse: f(&|r| r.coarse as f64)[0],
        dt_fine: runs.first().map_or(0.0, |r| r.dt_fine),
        dt_coarse: runs.first().and_then(|r| r.dt_coarse),
        sim_time_ms: f(&|r| 1e3 * r.time)[0],
        overlap_max: runs.iter().map(|r| r.overlap).fold(0.0, f64::max),
        overlap_mean: f(&|r| r.overlap)[0],
        guard_max: runs.iter().map(|r| r.guard).fold(0.0, f64::max),
        lr: f(&|r| r.lr),
        count: f(&|r| r.count as f64),
        a: f(&|r| r.a),
        broken: f(&|r| r.broken as f64),
        v_out: f(&|r| r.v_out),
        distinct: modes.len(),
        mode,
        mode_runs,
    }
}

/// One labelled ensemble in a comparison.
struct Case {
    label: String,
    runs: Vec<ImpactRun>,
    stats: Stats,
}

impl Case {
    fn new(label: impl Into<String>, (runs, cost): (Vec<ImpactRun>, f64)) -> Case {
        let mut stats = stats(&runs);
        stats.cost_ms = 1e3 * cost;
        Case {
            label: label.into(),
            runs,
            stats,
        }
    }
}

/// (mean₁ − mean₂) in units of the standard error of the difference.
/// A spread below round-off (identical outcomes summed in a different order)
/// counts as none, so it cannot turn a real difference into a huge ratio.
fn delta_se(a: [f64; 2], na: usize, b: [f64; 2], nb: usize) -> f64 {
    let d = a[0] - b[0];
    let se = (a[1] * a[1] / na as f64 + b[1] * b[1] / nb as f64).sqrt();
    let tiny = 1e-9 * a[0].abs().max(b[0].abs());
    if se > tiny {
        d / se
    } else if d.abs() <= tiny {
        0.0
    } else {
        d.signum() * f64::INFINITY
    }
}

fn fmt_delta(x: f64) -> String {
    if x.is_infinite() {
        // Both ensembles without spread, and different: the distributions do not overlap.
        if x > 0.0 { "+∞" } else { "−∞" }.to_string()
    } else if x.is_nan() {
        "—".to_string()
    } else {
        format!("{x:+.1}")
    }
}

/// Runs whose fragment sizes equal those of the reference run with the same aim.
fn same_as(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x.key == y.key).count()
}

/// Runs that broke as many bonds as the reference run with the same aim.
fn same_broken(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.broken == y.broken)
        .count()
}

fn bit_identical_runs(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x.bits == y.bits).count()
}

/// The cost and outcome tables of a list of ensembles, compared with `cases[reference]`.
fn ensemble_tables(cases: &[Case], reference: usize, imp: &Impact) -> String {
    let mut md = String::new();
    let rf = &cases[reference];
    md.push_str("**Cost** (wall per run: the run at the nominal aim, repeated and each step's fastest time kept, i.e. the cost on a free core; the ensemble's own wall times, mean ± std, include whatever else the machine was doing; step counts are ensemble means; the fine step is used while the projectile is in or near contact)\n\n");
    let head = [
        "setting",
        "fine h [s]",
        "coarse h [s]",
        "fine + coarse steps",
        "simulated [ms]",
        "wall per run [ms]",
        "wall vs reference",
        "ensemble wall per run, as measured [ms]",
        "max projectile overlap",
        "max guard overlap",
    ];
    let body: Vec<Vec<String>> = cases
        .iter()
        .map(|c| {
            let s = &c.stats;
            vec![
                c.label.clone(),
                format!("{:.3e}", s.dt_fine),
                s.dt_coarse.map_or("—".into(), |d| format!("{d:.3e}")),
                format!("{:.0} + {:.0}", s.fine, s.coarse),
                format!("{:.2}", s.sim_time_ms),
                format!("{:.1}", s.cost_ms),
                format!("{:.2}×", s.cost_ms / rf.stats.cost_ms),
                format!("{:.0} ± {:.0}", s.wall_ms[0], s.wall_ms[1]),
                format!("{:.1} %", 100.0 * s.overlap_max),
                format!("{:.1} %", 100.0 * s.guard_max),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let _ = writeln!(
        md,
        "\n**Outcome** (mean ± std over {} runs, aim jittered uniformly by ±{} on each axis, the same draws for every setting; \
         reference: {}; ΔA is ⟨A⟩ minus the reference's, ΔA/SE the same in units of the standard error of the difference (±∞: neither ensemble has any spread); \
         “same fragments” and “same bonds broken” count runs that match the reference run at the same aim)\n",
        rf.stats.n,
        length_text(imp.jitter),
        rf.label
    );
    let head = [
        "setting",
        "M_lr/M_t",
        "fragments",
        "A",
        "bonds broken",
        "projectile v_out [m/s]",
        "distinct fragment sets",
        "most common fragments (runs)",
        "same fragments as reference",
        "same bonds broken",
        "ΔA",
        "ΔA/SE",
        "stopped by a guard",
    ];
    let body: Vec<Vec<String>> = cases
        .iter()
        .map(|c| {
            let s = &c.stats;
            vec![
                c.label.clone(),
                pm(s.lr, 3),
                pm(s.count, 2),
                pm(s.a, 4),
                pm(s.broken, 1),
                pm(s.v_out, 2),
                format!("{} of {}", s.distinct, s.n),
                format!("{} ({})", s.mode, s.mode_runs),
                format!("{} of {}", same_as(&c.runs, &rf.runs), s.n),
                format!("{} of {}", same_broken(&c.runs, &rf.runs), s.n),
                format!("{:+.4}", s.a[0] - rf.stats.a[0]),
                fmt_delta(delta_se(s.a, s.n, rf.stats.a, rf.stats.n)),
                format!("{}", s.stopped),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let _ = writeln!(
        md,
        "\nThe projectile comes in at {:.0} m/s; v_out is its speed when the run ends. Fragment sizes are bead counts, largest first.",
        imp.speed
    );
    md.push_str(&spread_note(cases, imp.jitter));
    md
}

/// Say how much the jitter moved the outcome: whether the ensembles show
/// the chaos the paper warns of, or a robust outcome at this aim point.
/// A short length for prose: 1 µm, 0.1 mm.
fn length_text(m: f64) -> String {
    if m >= 1e-4 {
        format!("{} mm", m * 1e3)
    } else if m >= 1e-7 {
        format!("{} µm", m * 1e6)
    } else {
        format!("{} nm", m * 1e9)
    }
}

fn spread_note(cases: &[Case], jitter: f64) -> String {
    let fixed: Vec<&str> = cases
        .iter()
        .filter(|c| c.stats.distinct == 1)
        .map(|c| c.label.as_str())
        .collect();
    let vmax = cases
        .iter()
        .map(|c| c.stats.v_out[1] / c.stats.v_out[0])
        .fold(0.0, f64::max);
    let bmax = cases.iter().map(|c| c.stats.broken[1]).fold(0.0, f64::max);
    let mut s = String::new();
    if fixed.len() == cases.len() {
        let _ = writeln!(
            s,
            "\nEvery run of every setting here broke into the same fragments as the other runs of its setting: at this aim point a {} jitter does not change the fragments. \
             It does move the continuous outcomes (relative spread of v_out up to {:.1e}, of the broken-bond count up to ±{bmax:.1}), so the ensembles still separate what a setting changes from what the jitter changes.",
            length_text(jitter),
            vmax
        );
    } else {
        let _ = writeln!(
            s,
            "\nThe jitter changes the fragments in {} of {} settings (those with more than one distinct fragment set): there, single runs are not a reference and only the distributions compare.",
            cases.len() - fixed.len(),
            cases.len()
        );
    }
    s
}

/// Outcome means ± std against a numeric setting, as plot series.
fn outcome_series(cases: &[Case], xs: &[f64], v_in: f64) -> Vec<Series> {
    let mk = |label: &str, g: &dyn Fn(&Stats) -> [f64; 2], scale: f64| {
        let pts: Vec<(f64, f64)> = cases
            .iter()
            .zip(xs)
            .map(|(c, &x)| (x, g(&c.stats)[0] / scale))
            .collect();
        let err: Vec<f64> = cases.iter().map(|c| g(&c.stats)[1] / scale).collect();
        Series::new(label, pts, Style::LinePoints).with_y_err(err)
    };
    vec![
        mk("fidelity A", &|s| s.a, 1.0),
        mk("M_lr/M_t", &|s| s.lr, 1.0),
        mk("projectile v_out / v_in", &|s| s.v_out, v_in),
    ]
}

fn ensemble_facts(cases: &[Case], reference: usize) -> Value {
    let rf = &cases[reference];
    Value::Array(
        cases
            .iter()
            .map(|c| {
                json!({
                    "label": c.label,
                    "stats": c.stats,
                    "same_as_reference": same_as(&c.runs, &rf.runs),
                    "same_broken_as_reference": same_broken(&c.runs, &rf.runs),
                    "bit_identical_to_reference": bit_identical_runs(&c.runs, &rf.runs),
                    "delta_a_se": delta_se(c.stats.a, c.stats.n, rf.stats.a, rf.stats.n),
                })
            })
            .collect(),
    )
}

// ------------------------------------------------------------ part 2

fn part_stiffness(ctx: &mut Ctx) -> Res<PartOut> {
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

fn part_impact_steps(ctx: &mut Ctx) -> Res<PartOut> {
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

// ------------------------------------------------------------ part 4a

#[derive(Clone)]
struct Timing {
    wall: f64,
    steps: u64,
    rebuilds: u64,
    ns_seconds: f64,
    pairs: usize,
    particles: usize,
    bits: Vec<u64>,
}

/// The gas for `steps` steps, its cost over `repeats` runs (`fastest_per_step`).
fn gas_timing(n: usize, steps: u64, skin: f64, ledger: bool, repeats: usize) -> Res<Timing> {
    let mut all = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut s = build(gen_path(), &gas_text(n, 50.0 * SPC_SCALE, skin, ledger))?;
        let mut times = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            timed_step(&mut s, &mut times)?;
        }
        all.push(times);
        last = Some(s);
    }
    let s = last.expect("at least one repeat");
    Ok(Timing {
        wall: fastest_per_step(&all),
        steps,
        rebuilds: s.res.neighbour_rebuilds,
        ns_seconds: neighbour_seconds(&s),
        pairs: s.res.pairs.len(),
        particles: s.res.state.len(),
        bits: state_bits(&s),
    })
}

/// The impact of `text` (at the aim it names), its cost over `repeats` runs (`fastest_per_step`).
fn impact_timing(imp: &Impact, text: &str, repeats: usize) -> Res<(Timing, ImpactRun)> {
    let mut all = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let (r, times) = run_impact(imp, text)?;
        all.push(times);
        last = Some(r);
    }
    let r = last.expect("at least one repeat");
    Ok((
        Timing {
            wall: fastest_per_step(&all),
            steps: r.steps,
            rebuilds: r.rebuilds,
            ns_seconds: r.ns_seconds,
            pairs: r.pairs,
            particles: r.particles,
            bits: r.bits.clone(),
        },
        r,
    ))
}

fn part_skin(ctx: &mut Ctx) -> Res<PartOut> {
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

// ------------------------------------------------------------ part 4b

/// Tangential restitution of a no-slip oblique collision whose contact also
/// carries spin, so the spring S has a component out of the plane the normal
/// turns in (the only case where Rotate and Project differ, contact_model/frame.rs).
/// Returns (ε_t along the incoming tangential direction, perpendicular part, u_t after).
fn oblique(h: f64, gap: f64, method: &str) -> Res<(f64, f64, DVec3)> {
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
        let active = s.res.pairs.hist.iter().any(|h| h.active);
        touched |= active;
        if touched && !active {
            break;
        }
    }
    if !touched {
        return Err(stopped("the oblique collision did not happen"));
    }
    let u1 = ut(&s);
    let d = u0 / u0.length();
    let par = -u1.dot(d) / u0.length();
    let perp = (u1 - u1.dot(d) * d).length() / u0.length();
    Ok((par, perp, u1 / u0.length()))
}

fn eps_t_closed_form() -> f64 {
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
struct FrameRow {
    spc: f64,
    rotate_mean: f64,
    rotate_worst: f64,
    project_mean: f64,
    project_worst: f64,
    perp_max: f64,
    diff_max: f64,
}

fn part_frame(ctx: &mut Ctx) -> Res<PartOut> {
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

// ------------------------------------------------------------ part 4c

fn part_dt_mode(ctx: &mut Ctx) -> Res<PartOut> {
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

// ------------------------------------------------------------ part 4d

fn part_ledger(ctx: &mut Ctx) -> Res<PartOut> {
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

// ------------------------------------------------------------ the report

fn render(stored: &BTreeMap<String, Value>, ctx: &Ctx) -> String {
    let mut md = String::new();
    let quick_parts: Vec<&str> = PARTS
        .iter()
        .filter(|(n, _)| {
            stored
                .get(*n)
                .is_some_and(|p| p["quick"].as_bool() == Some(true))
        })
        .map(|(n, _)| *n)
        .collect();
    md.push_str("# Accuracy versus cost\n\n");
    md.push_str("<!-- Generated by `sinter accuracy` (src/tools/accuracy.rs); edits here are overwritten. -->\n\n");
    if !quick_parts.is_empty() {
        let _ = writeln!(
            md,
            "> **Quick mode** (`--quick`) for: {}. Those numbers come from reduced settings and ensembles and are a smoke test, not the study.\n",
            quick_parts.join(", ")
        );
    }
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let _ = writeln!(
        md,
        "What accuracy costs in time in sinter: reference problems with closed forms at 5 to 200 steps per collision, then the mission's 78 m/s impact into the 90-bead target \
         (`{}`) over the settings that trade accuracy for speed. Every wall time is the step loop alone (no loading or analysis) on one thread of a {cpu} ({cores} cores, shared with other work while this ran: see the load averages below). \
         Each timed run is repeated and the fastest time of each step is kept: another process taking the core lands on different steps in each repeat, so this is the cost on a free core \
         (where a table says “as measured” it is one run's plain wall time). sinter {} (commit {}).\n",
        ctx.imp.path.display(),
        env!("CARGO_PKG_VERSION"),
        crate::io::summary::GIT_COMMIT
    );
    md.push_str("Regenerate everything with `cargo run --release -- accuracy` (writes `docs/accuracy-cost.md` and `docs/accuracy-cost/`), or one part with `cargo run --release -- accuracy --only NAME`.\n\n");
    let mut total = 0.0;
    let mut total_cpu = 0.0;
    let mut rows = Vec::new();
    for (name, title) in PARTS {
        let (wall, cpu, date, load) = stored.get(name).map_or((None, None, None, None), |p| {
            (
                p["wall_seconds"].as_f64(),
                p["cpu_seconds"].as_f64(),
                p["date"].as_str().map(String::from),
                p["load_average_at_start"].as_str().map(String::from),
            )
        });
        total += wall.unwrap_or(0.0);
        total_cpu += cpu.unwrap_or(0.0);
        rows.push(vec![
            title.to_string(),
            format!("`sinter accuracy --only {name}`"),
            wall.map_or("not run".into(), |w| format!("{w:.1} s")),
            match (cpu, wall) {
                (Some(c), Some(w)) if w > 0.0 => format!("{c:.1} s ({:.0} %)", 100.0 * c / w),
                _ => "—".into(),
            },
            load.unwrap_or_default(),
            date.unwrap_or_default(),
        ]);
    }
    md.push_str(&table(
        &[
            "part",
            "regenerate",
            "wall time",
            "CPU time (share of wall)",
            "load average at start",
            "run on",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nTotal wall time of the parts: {total:.0} s ({:.1} min), CPU time {total_cpu:.0} s. A CPU share well below 100 % means the process waited for a core: \
         the part's own wall time (and any “as measured” time below) is then inflated by roughly the inverse of that share; the per-step fastest times are not.\n",
        total / 60.0
    );
    md.push_str("Contents: ");
    let links: Vec<String> = PARTS
        .iter()
        .map(|(_, t)| format!("[{t}](#{})", anchor(t)))
        .chain(std::iter::once(
            "[5. Recommended settings](#5-recommended-settings)".to_string(),
        ))
        .collect();
    md.push_str(&links.join(" · "));
    md.push_str("\n\n");
    for (name, title) in PARTS {
        let _ = writeln!(md, "## {title}\n");
        match stored.get(name) {
            Some(p) => {
                let _ = writeln!(
                    md,
                    "Regenerate: `sinter accuracy --only {name}` · measured wall time {:.1} s{}{}\n",
                    p["wall_seconds"].as_f64().unwrap_or(0.0),
                    if p["quick"].as_bool() == Some(true) {
                        " · quick mode"
                    } else {
                        ""
                    },
                    p["ensemble"]
                        .as_u64()
                        .filter(|_| !matches!(name, "steps" | "skin"))
                        .map_or(String::new(), |n| format!(" · ensembles of {n} runs")),
                );
                md.push_str(p["markdown"].as_str().unwrap_or(""));
            }
            None => md.push_str("Not run yet.\n"),
        }
        md.push('\n');
    }
    md.push_str("## 5. Recommended settings\n\n");
    md.push_str(&recommend(stored));
    md
}

/// GitHub's heading anchor: lower case, spaces to hyphens, punctuation dropped.
fn anchor(title: &str) -> String {
    title
        .to_lowercase()
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                Some(c)
            } else if c == ' ' {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The recommendations, each with the measured numbers behind it.
fn recommend(stored: &BTreeMap<String, Value>) -> String {
    let mut md = String::new();
    let facts = |n: &str| stored.get(n).map(|p| &p["facts"]);
    if let Some(s) = facts("steps") {
        let rows = s["rows"].as_array().cloned().unwrap_or_default();
        let at = |n: f64| rows.iter().find(|r| f(&r["nominal"]) == n);
        let gas_n = s["gas_particles"].as_u64().unwrap_or(0);
        if let Some(r50) = at(50.0) {
            let _ = write!(
                md,
                "- **50 steps per collision** (`dt: Auto(steps_per_collision: 50)`, the default): ε_n mean error {}, worst {} (±2αh = {}), contact duration worst {}, bond period {}, gas energy {}; \
                 cost {:.1} s per simulated second for the {gas_n}-bead gas.",
                pct(f(&r50["eps_mean"])),
                pct_abs(f(&r50["eps_worst"])),
                pct_abs(f(&r50["bound_2ah"])),
                pct_abs(f(&r50["tau_worst"])),
                pct(f(&r50["bond_err"])),
                sci(f(&r50["gas_err"])),
                f(&r50["cost_gas"]),
            );
            for n in [20.0, 100.0] {
                if let Some(r) = at(n) {
                    let _ = write!(
                        md,
                        " At {n:.0}: worst ε_n {}, gas energy {}, {:.2}× the cost.",
                        pct_abs(f(&r["eps_worst"])),
                        sci(f(&r["gas_err"])),
                        f(&r["cost_gas"]) / f(&r50["cost_gas"])
                    );
                }
            }
            md.push_str(" The worst-case restitution error is first order in h, so halving it doubles the cost; 20 steps per collision is the floor for a 10 % per-collision restitution budget.\n");
        }
    }
    if let Some(s) = facts("stiffness") {
        let cases = s["cases"].as_array().cloned().unwrap_or_default();
        let r_ok: Vec<&Value> = cases
            .iter()
            .filter(|c| c["setting"]["c_n"].is_null() && f(&c["stats"]["overlap_max"]) <= 0.15)
            .collect();
        let rec = r_ok
            .iter()
            .min_by(|a, b| f(&a["setting"]["k_n"]).total_cmp(&f(&b["setting"]["k_n"])));
        let refc = cases.get(s["reference"].as_u64().unwrap_or(0) as usize);
        if let (Some(c), Some(rf)) = (rec, refc) {
            let st = &c["stats"];
            let _ = writeln!(
                md,
                "- **Projectile–bead k_n = {} N/m with `Restitution(0.4)`**: the softest tested value whose measured projectile overlap stays ≤ 15 % of its radius ({:.1} %); fine step {:.2e} s, {:.0} ms per run; \
                 outcome M_lr/M_t = {}, fragments {}, A = {} (over {} jittered runs; {} distinct outcomes), against the stiffest ({}): A = {}, ΔA/SE = {}, at {:.2}× the cost. \
                 The paper's bead k_n (5.91e4 N/m) on the projectile pair overlaps {} of the projectile radius, and a raw C_n = 1.16 kg/s on the stiff pair gives ε_n = {:.2}, not 0.4.",
                sci_short(f(&c["setting"]["k_n"])),
                100.0 * f(&st["overlap_max"]),
                f(&st["dt_fine"]),
                f(&st["cost_ms"]),
                pm_v(&st["lr"], 3),
                pm_v(&st["count"], 2),
                pm_v(&st["a"], 4),
                st["n"],
                st["distinct"],
                rf["label"].as_str().unwrap_or(""),
                pm_v(&rf["stats"]["a"], 4),
                fmt_delta(f(&c["delta_a_se"])),
                f(&st["cost_ms"]) / f(&rf["stats"]["cost_ms"]),
                cases
                    .iter()
                    .find(|x| f(&x["setting"]["k_n"]) < 1e5 && x["setting"]["c_n"].is_null())
                    .map_or("— (not run)".to_string(), |x| format!(
                        "{:.0} %",
                        100.0 * f(&x["stats"]["overlap_max"])
                    )),
                cases
                    .iter()
                    .find(|x| f(&x["setting"]["k_n"]) == 3.5e6 && !x["setting"]["c_n"].is_null())
                    .map_or(f64::NAN, |x| f(&x["setting"]["eps_n"])),
            );
        }
    }
    if let Some(s) = facts("impact-steps") {
        let cases = s["cases"].as_array().cloned().unwrap_or_default();
        let spc: Vec<f64> = s["spc"]
            .as_array()
            .map_or(Vec::new(), |a| a.iter().map(f).collect());
        let k50 = spc.iter().position(|&n| n == 50.0);
        let k100 = spc
            .iter()
            .position(|&n| n == 100.0)
            .or(spc.len().checked_sub(1));
        if let (Some(a), Some(b)) = (k50, k100) {
            let (c, d) = (&cases[a], &cases[b]);
            let _ = writeln!(
                md,
                "- **Impact: `Staged(steps_per_collision: 50)`**: {:.0} ms per run; A = {} vs {} at {} ({:.2}× the cost, ΔA/SE vs the finest = {}).",
                f(&c["stats"]["cost_ms"]),
                pm_v(&c["stats"]["a"], 4),
                pm_v(&d["stats"]["a"], 4),
                d["label"].as_str().unwrap_or(""),
                f(&d["stats"]["cost_ms"]) / f(&c["stats"]["cost_ms"]),
                fmt_delta(f(&c["delta_a_se"])),
            );
        }
    }
    if let Some(s) = facts("dt-mode") {
        let cases = s["cases"].as_array().cloned().unwrap_or_default();
        if cases.len() == 2 {
            let _ = writeln!(
                md,
                "- **Staged, not Auto, for impacts**: {:.1}× cheaper per run; A = {} (Staged) vs {} (Auto), ΔA/SE = {}.",
                f(&s["speedup"]),
                pm_v(&cases[0]["stats"]["a"], 4),
                pm_v(&cases[1]["stats"]["a"], 4),
                fmt_delta(f(&cases[0]["delta_a_se"])),
            );
        }
    }
    if let Some(s) = facts("skin") {
        let rows = s["rows"].as_array().cloned().unwrap_or_default();
        let best = |w: &str| {
            rows.iter()
                .min_by(|a, b| f(&a[w]["us_per_step"]).total_cmp(&f(&b[w]["us_per_step"])))
                .map(|r| (f(&r["skin"]), f(&r[w]["us_per_step"])))
        };
        let default = rows.iter().find(|r| f(&r["skin"]) == 0.3);
        if let (Some((si, ti)), Some((sg, tg)), Some(d)) = (best("impact"), best("gas"), default) {
            let _ = writeln!(
                md,
                "- **Neighbour skin**: results are {} across skins, so the skin is a pure speed knob. Fastest: {si} for the impact ({ti:.1} µs per step vs {:.1} at 0.3), {sg} for the gas ({tg:.1} vs {:.1} at 0.3).",
                if s["all_identical"].as_bool() == Some(true) {
                    "bit-identical"
                } else {
                    "not all bit-identical (see 4a)"
                },
                f(&d["impact"]["us_per_step"]),
                f(&d["gas"]["us_per_step"]),
            );
        }
    }
    if let Some(s) = facts("frame") {
        let rows = s["rows"].as_array().cloned().unwrap_or_default();
        let diff = rows.iter().map(|r| f(&r["diff_max"])).fold(0.0, f64::max);
        let cases = s["cases"].as_array().cloned().unwrap_or_default();
        if let Some(p) = cases.get(1) {
            let _ = writeln!(
                md,
                "- **Tangential frame: keep `Rotate`** (default). The two methods differ by at most {} in the oblique test's outgoing tangential velocity; in the impact {} of {} paired runs have the same outcome (ΔA/SE = {}). The choice is not an accuracy knob at resolved steps.",
                sci(diff),
                p["same_as_reference"],
                p["stats"]["n"],
                fmt_delta(f(&p["delta_a_se"])),
            );
        }
    }
    if let Some(s) = facts("ledger") {
        let _ = writeln!(
            md,
            "- **Energy ledger: keep it on** unless the last few per cent matter: it costs {:+.1} % per step on the impact and {:+.1} % on the gas of {}, and changes no result ({}).",
            100.0 * (f(&s["impact"]["on"]) / f(&s["impact"]["off"]) - 1.0),
            100.0 * (f(&s["gas"]["on"]) / f(&s["gas"]["off"]) - 1.0),
            s["gas"]["particles"],
            if s["impact"]["identical"].as_bool() == Some(true)
                && s["gas"]["identical"].as_bool() == Some(true)
            {
                "bit-identical final states"
            } else {
                "NOT bit-identical: see 4d"
            }
        );
    }
    if md.is_empty() {
        md.push_str("No part has been run yet.\n");
    }
    md
}

// ------------------------------------------------------------ helpers

/// Write `stem.png` and `stem.svg` under the plot folder; returns the Markdown that shows it.
fn plot(
    ctx: &Ctx,
    stem: &str,
    title: &str,
    (x_label, y_label): (&str, &str),
    series: Vec<Series>,
    (log_x, log_y): (bool, bool),
) -> Res<String> {
    let opts = AxisOpts {
        log_x,
        log_y,
        ..Default::default()
    };
    plot_xy(
        &ctx.plots.join(stem),
        title,
        x_label,
        y_label,
        &series,
        &opts,
    )
    .map_err(|e| io_fail(format!("plot {stem}: {e}")))?;
    Ok(format!(
        "![{title}]({PLOT_DIR}/{stem}.png)\n\n[{stem}.svg]({PLOT_DIR}/{stem}.svg)\n\n"
    ))
}

fn table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (0 for fewer than two values).
fn std_dev(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// A signed relative error as a percentage, keeping small values readable.
fn pct(x: f64) -> String {
    let p = 100.0 * x;
    if p == 0.0 {
        "0 %".into()
    } else if p.abs() >= 0.1 {
        format!("{p:+.2} %")
    } else {
        format!("{p:+.1e} %")
    }
}

fn pct_abs(x: f64) -> String {
    pct(x).trim_start_matches('+').to_string()
}

fn sci(x: f64) -> String {
    format!("{x:.2e}")
}

/// `3.5e6`, `1e7`, `59100` → short scientific text for labels.
fn sci_short(x: f64) -> String {
    let s = format!("{x:e}");
    s.replace("e0", "")
}

fn pm(v: [f64; 2], prec: usize) -> String {
    format!("{:.*} ± {:.*}", prec, v[0], prec, v[1])
}

fn pm_v(v: &Value, prec: usize) -> String {
    pm([f(&v[0]), f(&v[1])], prec)
}

/// Today's date (UTC) as YYYY-MM-DD, from the days since 1970 (civil calendar).
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_path_replaces_adds_and_creates_fields() {
        let text = "(\n    run: (duration: Time(1.0)),\n    materials: { \"g\": (density: 1.0, tangential: Spring(mu_s: 0.1)) },\n)";
        let t = set_path(text, "run.duration", "Steps(3)").unwrap();
        assert!(t.contains("duration: Steps(3)"), "{t}");
        let t = set_path(text, "run.energy_ledger", "false").unwrap();
        assert!(t.contains("energy_ledger: false"), "{t}");
        let t = set_path(text, "guards.stop", "3.0").unwrap();
        assert!(t.contains("guards: (stop: 3.0)"), "{t}");
        let t = set_path(text, "materials.g.tangential.frame", "Project").unwrap();
        assert!(t.contains("Spring(mu_s: 0.1, frame: Project)"), "{t}");
        assert!(ron_cst::parse(&t).is_ok());
    }

    #[test]
    fn civil_date_is_well_formed() {
        let d = today();
        assert_eq!(d.len(), 10);
        assert!(d.starts_with("20"));
    }

    #[test]
    fn anchors_follow_github() {
        assert_eq!(anchor("4a. Neighbour skin"), "4a-neighbour-skin");
    }
}
