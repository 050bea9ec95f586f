//! `sinter build-target`: build a bonded target by running a recipe — an
//! ordered list of stage scenes, each loading the body files earlier stages
//! wrote (see `docs/target.md` for the format and the 90-bead recipe of
//! Schwartz et al. 2013, §4.1).
//!
//! ```ron
//! Recipe(
//!     name: "90-bead sintered glass target",
//!     stages: [
//!         (scene: "01_layer1.ron"),                       // writes layer1.body.ron
//!         (scene: "02_layer2.ron"),                       // loads layer1.body.ron
//!         (scene: "05_bond.ron", centre: true, result: true),  // a finished target
//!     ],
//! )
//! ```
//!
//! Each stage runs in `out/<scene stem>/` from a copy of its scene placed
//! there together with the body files it loads, so a stage directory is a
//! self-contained run (`sinter run out/02_layer2/02_layer2.ron` repeats it).
//! A stage's product is the body file its scene names in
//! `output.body_file`; with `at_rest` (the default) its velocities and spins
//! are zeroed before later stages see it — the paper's "we stop the
//! simulation" between steps, so no stage inherits the last one's rattle —
//! and with `centre` it is moved to put its centre of mass at the origin.
//! Every product is also copied to `out/`; products of `result` stages are
//! the finished targets and `out/target.json` reports their properties.
//!
//! The recipe, the syntax of every stage scene and every file a stage loads
//! are checked before anything runs, so a typo in the last stage fails in a
//! second, not after the whole build; a scene's values are checked (located,
//! like `sinter check`) when its stage starts, once its inputs exist. Exit
//! codes follow `run`:
//! 2 bad input, 3 a numerical guard stopped a stage, 4 an I/O error, 130
//! interrupted.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::engine::error::{SceneError, SceneIssue, SimError};
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::Locator;
use crate::scene::body_file::BodyFile;
use crate::scene::schema::{BodySource, Scene};

/// A recipe file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename = "Recipe", deny_unknown_fields)]
pub struct Recipe {
    /// Free text, copied to `target.json`.
    #[serde(default)]
    pub name: String,
    /// The stages, run in this order.
    pub stages: Vec<StageSpec>,
}

/// One stage of a recipe.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Scene file, relative to the recipe. It must name its product in
    /// `output.body_file`, and may load (`source: File(..)`) only products of
    /// earlier stages.
    pub scene: String,
    /// Zero the product's velocities and spins before later stages load it. Default true.
    #[serde(default = "yes")]
    pub at_rest: bool,
    /// Move the product so its centre of mass is at the origin (a finished
    /// target other scenes place with a body `offset`). Default false.
    #[serde(default)]
    pub centre: bool,
    /// The product is a finished target: reported in `target.json`. Default false.
    #[serde(default)]
    pub result: bool,
}

fn yes() -> bool {
    true
}

/// Why a build stopped; each maps to the CLI's exit code.
#[derive(Debug)]
pub enum BuildError {
    /// Bad recipe, scene or body file (exit 2).
    Input(String),
    /// A stage stopped on a numerical guard (exit 3).
    Numerical(String),
    /// Reading or writing files failed while running (exit 4).
    Io(String),
    /// SIGINT/SIGTERM (exit 130).
    Interrupted(String),
}

impl BuildError {
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            BuildError::Input(_) => 2,
            BuildError::Numerical(_) => 3,
            BuildError::Io(_) => 4,
            BuildError::Interrupted(_) => 130,
        })
    }
}

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuildError::Input(m)
            | BuildError::Numerical(m)
            | BuildError::Io(m)
            | BuildError::Interrupted(m) => f.write_str(m),
        }
    }
}

impl From<SceneError> for BuildError {
    fn from(e: SceneError) -> Self {
        BuildError::Input(e.to_string())
    }
}

fn io_err(what: &Path, e: impl std::fmt::Display) -> BuildError {
    BuildError::Io(format!("error: {}: {e}", what.display()))
}

/// What one stage did.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StageReport {
    pub scene: String,
    pub dir: String,
    pub product: String,
    pub particles: usize,
    pub bonds: usize,
    pub steps: u64,
    pub dt: f64,
    pub simulated_seconds: f64,
    pub wall_seconds: f64,
    /// Fastest particle when the stage ended (before `at_rest` zeroed it) \[m/s\]:
    /// how well the stage settled.
    pub max_speed_at_end: f64,
    /// Largest overlap the guards saw, as a fraction of the smaller radius.
    pub max_overlap_fraction: f64,
}

/// Properties of a built target, computed from its body file alone.
///
/// Geometry: the target's axis is vertical (it was built on a horizontal
/// plane) through its centre of mass. `diameter` is twice the largest
/// horizontal reach of a bead surface from the axis, `thickness` the
/// vertical extent of the bead surfaces: what calipers would read.
///
/// Porosity: `porosity = 1 − V_solid / (π D² L / 4)`, the bulk volume of a
/// cylinder of the caliper dimensions, as for a measured lab target; the
/// solid volume is the exact union of the spheres (sphere volumes minus
/// each overlapping pair's lens, exact when no three spheres share a point,
/// which `solid_volume_exact` confirms). Because the numerical target's
/// centres were moved closer by the contraction while its spheres kept their
/// size, it is denser than the touching-bead packing it models;
/// `porosity_as_packed` is the same measure on that packing (every centre
/// moved back out by 1/(1 − contraction)), the number to compare with a
/// lab target of touching sintered beads.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TargetProperties {
    pub particles: usize,
    /// Intact bonds.
    pub bonds: usize,
    /// 2 × bonds / particles.
    pub mean_coordination: f64,
    pub diameter: f64,
    pub thickness: f64,
    /// Mean bead diameter / target diameter (the paper: 0.19).
    pub bead_to_target_ratio: f64,
    /// Diameter of the sphere with the cylinder's volume, and the bead ratio against it.
    pub equivalent_sphere_diameter: f64,
    pub bead_to_equivalent_sphere_ratio: f64,
    pub mass: f64,
    pub solid_volume: f64,
    pub solid_volume_exact: bool,
    pub porosity: f64,
    /// Contraction assumed for `porosity_as_packed`.
    pub contraction: f64,
    pub porosity_as_packed: f64,
    pub diameter_as_packed: f64,
    pub thickness_as_packed: f64,
    /// Mean of x / s_eff over bonded pairs, x = s_a + s_b − ρ₀ (contraction alone gives ≈ 0.2).
    pub mean_overlap_over_radius: f64,
    pub min_overlap_over_radius: f64,
    pub max_overlap_over_radius: f64,
    /// Mean ρ₀ / s_eff (the paper: "typically 1.8").
    pub mean_rho0_over_seff: f64,
    pub youngs_mean: f64,
    pub youngs_min: f64,
    pub youngs_max: f64,
    /// "strain" or "stress" (or "mixed"), and the mean, min, max of the limits.
    pub limit_kind: String,
    pub limit_mean: f64,
    pub limit_min: f64,
    pub limit_max: f64,
    /// Particles with no intact bond (should be 0 for a sound target).
    pub unbonded_particles: usize,
    /// Connected pieces under intact bonds (1 for a sound target).
    pub pieces: usize,
}

/// A reported target: where it is and what it is.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TargetReport {
    pub file: String,
    pub stage: String,
    pub properties: TargetProperties,
}

/// `target.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BuildReport {
    pub recipe: String,
    pub name: String,
    pub sinter_version: String,
    pub git_commit: String,
    pub wall_seconds: f64,
    pub stages: Vec<StageReport>,
    pub targets: Vec<TargetReport>,
}

/// A stage after validation.
struct Stage {
    spec: StageSpec,
    path: PathBuf,
    text: String,
    stem: String,
    product: String,
    /// Products of earlier stages this scene loads.
    inputs: Vec<String>,
    /// Contraction applied to the loaded bodies (for `porosity_as_packed`).
    contraction: f64,
}

/// Read and check a recipe and all its stage scenes, without running anything.
fn prepare(recipe: &Path) -> Result<(Recipe, Vec<Stage>), BuildError> {
    let text = crate::scene::read_text(recipe)?;
    let r: Recipe = crate::scene::parse(recipe, &text)?;
    let loc = Locator::for_text(recipe, &text);
    let dir = recipe.parent().unwrap_or(Path::new("."));
    let mut issues: Vec<SceneIssue> = Vec::new();
    if r.stages.is_empty() {
        issues.push(loc.issue("stages", "no stages: a recipe needs at least one"));
    }
    if !r.stages.is_empty() && !r.stages.iter().any(|s| s.result) {
        issues.push(loc.issue(
            "stages",
            "no stage is marked `result: true`: say which products are finished targets",
        ));
    }
    let mut stages: Vec<Stage> = Vec::new();
    let mut products: Vec<String> = Vec::new();
    for (i, sp) in r.stages.iter().enumerate() {
        let at = format!("stages[{i}].scene");
        let path = dir.join(&sp.scene);
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if stem.is_empty() || !sp.scene.ends_with(".ron") {
            issues.push(loc.issue(&at, format!("`{}` is not a .ron scene file name", sp.scene)));
            continue;
        }
        if stages.iter().any(|s| s.stem == stem) {
            issues.push(loc.issue(
                &at,
                format!("a second scene named `{stem}`: each stage runs in out/<scene stem>/, so stems must differ"),
            ));
            continue;
        }
        let stext = match crate::scene::read_text(&path) {
            Ok(t) => t,
            Err(e) => {
                issues
                    .push(loc.issue(&at, e.to_string().trim_start_matches("error: ").to_string()));
                continue;
            }
        };
        let scene: Scene = match crate::scene::parse(&path, &stext) {
            Ok(s) => s,
            Err(e) => {
                issues.extend(e.issues);
                continue;
            }
        };
        let sloc = Locator::for_text(&path, &stext);
        let product = match &scene.output.body_file {
            Some(p) if is_plain_body_name(p) => p.clone(),
            Some(p) => {
                issues.push(sloc.issue(
                    "output.body_file",
                    format!("`{p}`: a stage's product must be a plain file name ending in .body.ron (it is written to the stage directory and to out/)"),
                ));
                continue;
            }
            None => {
                issues.push(sloc.issue(
                    "output",
                    "a recipe stage must name its product: add `output: (body_file: \"name.body.ron\")`",
                ));
                continue;
            }
        };
        if products.contains(&product) {
            issues.push(sloc.issue(
                "output.body_file",
                format!("`{product}` is already the product of an earlier stage; products must be unique"),
            ));
            continue;
        }
        let mut inputs = Vec::new();
        let contraction = scene.bodies.iter().map(|b| b.contract).fold(0.0, f64::max);
        for (bi, b) in scene.bodies.iter().enumerate() {
            if let BodySource::File(f) = &b.source {
                if products.contains(f) {
                    if !inputs.contains(f) {
                        inputs.push(f.clone());
                    }
                } else {
                    issues.push(sloc.issue(
                        &format!("bodies[{bi}].source"),
                        format!(
                            "`{f}` is not the product of an earlier stage; in a recipe, stages load only what earlier stages wrote ({})",
                            if products.is_empty() {
                                "this is the first stage".to_string()
                            } else {
                                format!("so far: {}", products.join(", "))
                            }
                        ),
                    ));
                }
            }
        }
        products.push(product.clone());
        stages.push(Stage {
            spec: sp.clone(),
            path,
            text: stext,
            stem,
            product,
            inputs,
            contraction,
        });
    }
    if issues.is_empty() {
        Ok((r, stages))
    } else {
        Err(SceneError { issues }.into())
    }
}

fn is_plain_body_name(p: &str) -> bool {
    p.ends_with(".body.ron")
        && !p.contains('/')
        && !p.contains('\\')
        && !p.starts_with('.')
        && p.len() > ".body.ron".len()
}

/// Default output directory: `runs/<recipe stem>`, or `runs/<folder>` for a
/// file called `recipe.ron` (so `scenes/target/recipe.ron` builds in `runs/target`).
pub fn default_out(recipe: &Path) -> PathBuf {
    let stem = recipe
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "target".into());
    let name = if stem == "recipe" {
        recipe
            .canonicalize()
            .ok()
            .and_then(|p| {
                p.parent()
                    .and_then(|d| d.file_name())
                    .map(|n| n.to_string_lossy().into_owned())
            })
            .unwrap_or(stem)
    } else {
        stem
    };
    PathBuf::from("runs").join(name)
}

/// The product as later stages see it: at rest and/or centred as the stage
/// asks, its provenance naming the recipe and stage and what was done.
fn finish_product(
    path: &Path,
    text: &str,
    spec: &StageSpec,
    stage: &str,
    recipe: &Path,
) -> Result<String, BuildError> {
    let mut body: BodyFile = crate::scene::parse(path, text)?;
    body.provenance.push_str(&format!(
        "; stage {stage} of `sinter build-target {}`",
        recipe.display()
    ));
    if spec.at_rest {
        for p in &mut body.particles {
            p.velocity = DVec3::ZERO;
            p.angular_velocity = DVec3::ZERO;
        }
        body.provenance
            .push_str("; velocities and spins zeroed (at_rest)");
    }
    if spec.centre {
        let pos: Vec<DVec3> = body.particles.iter().map(|p| p.position).collect();
        let mass: Vec<f64> = body
            .particles
            .iter()
            .map(|p| p.mass.unwrap_or(p.radius.powi(3)))
            .collect();
        let c = crate::engine::geom::centre_of_mass(&pos, &mass);
        for p in &mut body.particles {
            p.position -= c;
        }
        body.provenance.push_str(&format!(
            "; moved by ({:e}, {:e}, {:e}) m to put its centre of mass at the origin (centre)",
            -c.x, -c.y, -c.z
        ));
    }
    Ok(body_text(&body))
}

/// Body-file text in the layout `output::body_file_text` writes.
fn body_text(body: &BodyFile) -> String {
    let cfg = ron::ser::PrettyConfig::new()
        .depth_limit(3)
        .struct_names(true);
    ron::ser::to_string_pretty(body, cfg).expect("a body file serialises")
}

fn max_speed(path: &Path, text: &str) -> Result<f64, BuildError> {
    let body: BodyFile = crate::scene::parse(path, text)?;
    Ok(body
        .particles
        .iter()
        .map(|p| p.velocity.length())
        .fold(0.0, f64::max))
}

/// Rewrite issues about the stage's copy of a scene to name the recipe's original.
fn blame_original(mut e: SceneError, copy: &Path, original: &Path) -> SceneError {
    for i in &mut e.issues {
        if i.file == copy {
            i.file = original.to_path_buf();
        }
    }
    e
}

/// Run one stage; returns its report and its product's text (as written).
fn run_stage(
    st: &Stage,
    index: usize,
    count: usize,
    out: &Path,
    carried: &BTreeMap<String, String>,
    quiet: bool,
) -> Result<(StageReport, String), BuildError> {
    let dir = out.join(&st.stem);
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    for name in &st.inputs {
        let p = dir.join(name);
        crate::io::output::atomic_write(&p, carried[name].as_bytes()).map_err(|e| io_err(&p, e))?;
    }
    let file_name = st.path.file_name().expect("checked: a .ron file name");
    let copy = dir.join(file_name);
    crate::io::output::atomic_write(&copy, st.text.as_bytes()).map_err(|e| io_err(&copy, e))?;
    let loaded = crate::scene::load_str(&copy, &st.text, &[])
        .map_err(|e| blame_original(e, &copy, &st.path))?;
    let mut sim = Simulation::new(
        loaded,
        &RunOptions {
            out_dir: Some(dir.clone()),
        },
    )
    .map_err(|e| blame_original(e, &copy, &st.path))?;
    if !quiet {
        for w in &sim.dt.warnings {
            eprintln!("warning: {}: {w}", st.path.display());
        }
    }
    let bar = if quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(sim.end_step);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} {bar:30.cyan/blue} {pos}/{len} steps",
            )
            .expect("valid template"),
        );
        b.set_prefix(format!("[{}/{count}] {}", index + 1, st.stem));
        b
    };
    let r = sim.run(|s| bar.set_position(s.res.step));
    bar.finish_and_clear();
    let status = match &r {
        Ok(()) => "completed".to_string(),
        Err(e) => format!("stopped: {e}"),
    };
    let doc = crate::io::summary::summary(&mut sim, &status, rayon::current_num_threads());
    let summary_path = dir.join("summary.json");
    crate::io::output::atomic_write(
        &summary_path,
        serde_json::to_string_pretty(&doc)
            .expect("summary serialises")
            .as_bytes(),
    )
    .map_err(|e| io_err(&summary_path, e))?;
    if let Err(e) = r {
        let msg = format!("error: stage {} ({}): {e}", index + 1, st.path.display());
        return Err(match e {
            SimError::Numerical { .. } => BuildError::Numerical(msg),
            SimError::Interrupted { .. } => BuildError::Interrupted(msg),
            SimError::Io(_) => BuildError::Io(msg),
            // Raised by systems that can only check their parameters once
            // the masses are known (the tether's stiffness against the step):
            // the scene asks for something that cannot run.
            SimError::Other(_) => BuildError::Input(msg),
        });
    }
    let product_path = dir.join(&st.product);
    let text = std::fs::read_to_string(&product_path).map_err(|e| io_err(&product_path, e))?;
    let report = StageReport {
        scene: st.path.display().to_string(),
        dir: dir.display().to_string(),
        product: st.product.clone(),
        particles: sim.res.state.len(),
        bonds: sim.res.bonds.intact.iter().filter(|b| **b).count(),
        steps: sim.res.step,
        dt: sim.res.params.dt,
        simulated_seconds: sim.res.time,
        wall_seconds: sim.wall_seconds,
        max_speed_at_end: max_speed(&product_path, &text)?,
        max_overlap_fraction: sim.res.guards.max_fraction,
    };
    if !quiet {
        eprintln!(
            "[{}/{count}] {}: {} particles, {} bonds, {} steps ({:.3e} s simulated) in {:.2} s; fastest particle at the end {:.2e} m/s",
            index + 1,
            st.stem,
            report.particles,
            report.bonds,
            report.steps,
            report.simulated_seconds,
            report.wall_seconds,
            report.max_speed_at_end
        );
    }
    Ok((report, text))
}

/// Run a recipe into `out`. Nothing outside `out` is written.
pub fn build(recipe: &Path, out: &Path, quiet: bool) -> Result<BuildReport, BuildError> {
    let t0 = Instant::now();
    let (r, stages) = prepare(recipe)?;
    if out.exists() && !out.is_dir() {
        return Err(BuildError::Input(format!(
            "error: --out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    let mut carried: BTreeMap<String, String> = BTreeMap::new();
    let mut reports = Vec::new();
    let mut targets = Vec::new();
    for (i, st) in stages.iter().enumerate() {
        let (report, text) = run_stage(st, i, stages.len(), out, &carried, quiet)?;
        let product_path = out.join(&st.stem).join(&st.product);
        let text = finish_product(&product_path, &text, &st.spec, &st.stem, recipe)?;
        let top = out.join(&st.product);
        crate::io::output::atomic_write(&top, text.as_bytes()).map_err(|e| io_err(&top, e))?;
        if st.spec.result {
            let body: BodyFile = crate::scene::parse(&top, &text)?;
            targets.push(TargetReport {
                file: st.product.clone(),
                stage: st.stem.clone(),
                properties: properties(&body, st.contraction),
            });
        }
        carried.insert(st.product.clone(), text);
        reports.push(report);
    }
    let report = BuildReport {
        recipe: recipe.display().to_string(),
        name: r.name.clone(),
        sinter_version: env!("CARGO_PKG_VERSION").to_string(),
        git_commit: crate::io::summary::GIT_COMMIT.to_string(),
        wall_seconds: t0.elapsed().as_secs_f64(),
        stages: reports,
        targets,
    };
    let json_path = out.join("target.json");
    crate::io::output::atomic_write(
        &json_path,
        serde_json::to_string_pretty(&report)
            .expect("report serialises")
            .as_bytes(),
    )
    .map_err(|e| io_err(&json_path, e))?;
    Ok(report)
}

/// The `build-target` subcommand.
pub fn main(recipe: &Path, out: Option<PathBuf>, quiet: bool) -> ExitCode {
    let out = out.unwrap_or_else(|| default_out(recipe));
    crate::engine::signals::install();
    match build(recipe, &out, quiet) {
        Ok(rep) => {
            if !quiet {
                for t in &rep.targets {
                    let p = &t.properties;
                    eprintln!(
                        "{}: {} beads, {} bonds (coordination {:.2}), D = {:.2} mm, L = {:.2} mm, porosity {:.1} % ({:.1} % as packed), mean overlap {:.3} s",
                        out.join(&t.file).display(),
                        p.particles,
                        p.bonds,
                        p.mean_coordination,
                        1e3 * p.diameter,
                        1e3 * p.thickness,
                        100.0 * p.porosity,
                        100.0 * p.porosity_as_packed,
                        p.mean_overlap_over_radius
                    );
                }
                eprintln!(
                    "built in {:.1} s; report in {}",
                    rep.wall_seconds,
                    out.join("target.json").display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            e.exit_code()
        }
    }
}

/// Volume of the intersection of two spheres of radii a, b at centre distance d.
fn lens_volume(a: f64, b: f64, d: f64) -> f64 {
    if d >= a + b {
        return 0.0;
    }
    if d <= (a - b).abs() {
        let r = a.min(b);
        return 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    }
    let x = a + b - d;
    std::f64::consts::PI * x * x * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b) * (a - b))
        / (12.0 * d)
}

/// Union volume of spheres by inclusion–exclusion to pairs, and whether that
/// is exact (no point lies in three spheres).
fn union_volume(pos: &[DVec3], rad: &[f64]) -> (f64, bool) {
    let mut v: f64 = rad
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let pairs = crate::engine::geom::pairs_within(pos, rad, 0.0);
    let mut nbr: Vec<Vec<usize>> = vec![Vec::new(); pos.len()];
    for &(i, j) in &pairs {
        nbr[i].push(j);
        nbr[j].push(i);
    }
    let mut exact = true;
    for &(i, j) in &pairs {
        let d = (pos[j] - pos[i]).length();
        v -= lens_volume(rad[i], rad[j], d);
        // The lens lies inside the ball on its contact circle (centre m,
        // radius r_c) when both centres are on opposite sides of the circle's
        // plane; a third sphere missing that ball cannot share a point with it.
        let li = (rad[i] * rad[i] - rad[j] * rad[j] + d * d) / (2.0 * d);
        let lj = d - li;
        let rc = (rad[i] * rad[i] - li * li).max(0.0).sqrt();
        let m = pos[i] + (pos[j] - pos[i]) * (li / d);
        for &k in &nbr[i] {
            if k != j
                && nbr[j].contains(&k)
                && ((pos[k] - m).length() < rad[k] + rc || li < 0.0 || lj < 0.0)
            {
                exact = false;
            }
        }
    }
    (v, exact)
}

/// (diameter, thickness, bulk cylinder volume) about a vertical axis through `c`.
fn caliper(pos: &[DVec3], rad: &[f64], c: DVec3) -> (f64, f64, f64) {
    let mut reach: f64 = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, r) in pos.iter().zip(rad) {
        let q = *p - c;
        reach = reach.max((q.x * q.x + q.y * q.y).sqrt() + r);
        lo = lo.min(p.z - r);
        hi = hi.max(p.z + r);
    }
    let d = 2.0 * reach;
    let l = hi - lo;
    (d, l, std::f64::consts::PI * d * d * l / 4.0)
}

/// Properties of a built target (see [`TargetProperties`]); `contraction` is
/// the fraction by which its centres were moved towards the centroid.
pub fn properties(body: &BodyFile, contraction: f64) -> TargetProperties {
    let n = body.particles.len();
    let pos: Vec<DVec3> = body.particles.iter().map(|p| p.position).collect();
    let rad: Vec<f64> = body.particles.iter().map(|p| p.radius).collect();
    // Masses only weight the centre; a file without them has equal beads of one material.
    let mass: Vec<f64> = body
        .particles
        .iter()
        .map(|p| p.mass.unwrap_or(p.radius.powi(3)))
        .collect();
    let c = crate::engine::geom::centre_of_mass(&pos, &mass);
    let (diameter, thickness, bulk) = caliper(&pos, &rad, c);
    let (solid, exact) = union_volume(&pos, &rad);
    // A contraction outside [0, 1) cannot have been applied (the scene checks); treat it as none.
    let keep = if (0.0..1.0).contains(&contraction) {
        1.0 - contraction
    } else {
        1.0
    };
    let packed: Vec<DVec3> = pos.iter().map(|p| c + (*p - c) / keep).collect();
    let (d0, l0, bulk0) = caliper(&packed, &rad, c);
    let (solid0, _) = union_volume(&packed, &rad);
    let slot: BTreeMap<u64, usize> = body
        .particles
        .iter()
        .enumerate()
        .map(|(k, p)| (p.id, k))
        .collect();
    let intact: Vec<_> = body
        .bonds
        .iter()
        .filter(|b| b.intact && slot.contains_key(&b.a) && slot.contains_key(&b.b))
        .collect();
    let nb = intact.len();
    let mut overlaps = Vec::with_capacity(nb);
    let mut rho_ratio = 0.0;
    let (mut ys, mut lims) = (Vec::with_capacity(nb), Vec::with_capacity(nb));
    let (mut strain, mut stress) = (0usize, 0usize);
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut bonded = vec![false; n];
    for b in &intact {
        let (i, j) = (slot[&b.a], slot[&b.b]);
        let s_eff = 0.5 * (rad[i] + rad[j]);
        overlaps.push((rad[i] + rad[j] - b.rho0) / s_eff);
        rho_ratio += b.rho0 / s_eff;
        ys.push(b.youngs);
        match b.limit {
            crate::engine::components::TensileLimit::Strain(v) => {
                strain += 1;
                lims.push(v);
            }
            crate::engine::components::TensileLimit::Stress(v) => {
                stress += 1;
                lims.push(v);
            }
        }
        bonded[i] = true;
        bonded[j] = true;
        let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
        parent[ri] = rj;
    }
    let pieces = (0..n).filter(|&i| root(&mut parent, i) == i).count();
    let stats = |v: &[f64]| -> (f64, f64, f64) {
        if v.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        (
            v.iter().sum::<f64>() / v.len() as f64,
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (ov, ov_min, ov_max) = stats(&overlaps);
    let (y, y_min, y_max) = stats(&ys);
    let (lim, lim_min, lim_max) = stats(&lims);
    let mean_d = 2.0 * rad.iter().sum::<f64>() / n.max(1) as f64;
    let d_eq = (6.0 * bulk / std::f64::consts::PI).cbrt();
    TargetProperties {
        particles: n,
        bonds: nb,
        mean_coordination: if n > 0 {
            2.0 * nb as f64 / n as f64
        } else {
            0.0
        },
        diameter,
        thickness,
        bead_to_target_ratio: mean_d / diameter,
        equivalent_sphere_diameter: d_eq,
        bead_to_equivalent_sphere_ratio: mean_d / d_eq,
        mass: body.particles.iter().filter_map(|p| p.mass).sum(),
        solid_volume: solid,
        solid_volume_exact: exact,
        porosity: 1.0 - solid / bulk,
        contraction,
        porosity_as_packed: 1.0 - solid0 / bulk0,
        diameter_as_packed: d0,
        thickness_as_packed: l0,
        mean_overlap_over_radius: ov,
        min_overlap_over_radius: ov_min,
        max_overlap_over_radius: ov_max,
        mean_rho0_over_seff: if nb > 0 { rho_ratio / nb as f64 } else { 0.0 },
        youngs_mean: y,
        youngs_min: y_min,
        youngs_max: y_max,
        limit_kind: match (strain, stress) {
            (_, 0) => "strain",
            (0, _) => "stress",
            _ => "mixed",
        }
        .to_string(),
        limit_mean: lim,
        limit_min: lim_min,
        limit_max: lim_max,
        unbonded_particles: bonded.iter().filter(|b| !**b).count(),
        pieces,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lens_volume_matches_its_limits() {
        let r = 2.4e-3;
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert_eq!(lens_volume(r, r, 2.0 * r), 0.0);
        assert!((lens_volume(r, r, 0.0) - sphere).abs() < 1e-18);
        // Two caps of height x/2: 2 π h² (3r − h) / 3.
        let d = 1.8 * r;
        let h = (2.0 * r - d) / 2.0;
        let caps = 2.0 * std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
        assert!((lens_volume(r, r, d) / caps - 1.0).abs() < 1e-12);
        // Unequal spheres: continuous at internal tangency.
        let (a, b) = (2e-3, 1e-3);
        assert!((lens_volume(a, b, a - b + 1e-12) / lens_volume(a, b, a - b) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn union_volume_flags_triple_overlaps() {
        let r = 1.0;
        let pos = [DVec3::ZERO, DVec3::new(1.8, 0.0, 0.0)];
        let (v, exact) = union_volume(&pos, &[r, r]);
        assert!(exact);
        let sphere = 4.0 / 3.0 * std::f64::consts::PI;
        assert!((v - (2.0 * sphere - lens_volume(r, r, 1.8))).abs() < 1e-12);
        // Three spheres around a point closer than their radius all share it.
        let tight = [
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(-0.25, 0.433, 0.0),
            DVec3::new(-0.25, -0.433, 0.0),
        ];
        assert!(!union_volume(&tight, &[r, r, r]).1);
        // An equilateral triangle of side 1.8 r: pairwise lenses, no common point.
        let h = 1.8 / 3f64.sqrt();
        let loose: Vec<DVec3> = (0..3)
            .map(|k| {
                let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
                DVec3::new(h * a.cos(), h * a.sin(), 0.0)
            })
            .collect();
        assert!(union_volume(&loose, &[r, r, r]).1);
    }

    #[test]
    fn plain_product_names_only() {
        assert!(is_plain_body_name("layer1.body.ron"));
        assert!(!is_plain_body_name("../layer1.body.ron"));
        assert!(!is_plain_body_name("layer1.ron"));
        assert!(!is_plain_body_name(".body.ron"));
    }
}
