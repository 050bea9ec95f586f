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
//! A stage may also `fill`: pour seeded random beads into its scene's
//! `Mould` before the scene runs ([`fill`]; the random targets of
//! `scenes/target/random/`). The recipe's `seed` keys those draws, and
//! `--set seed=N` (any recipe field, like a scene's `--set`) makes another
//! target from the same recipe.
//!
//! The recipe, the syntax of every stage scene and every file a stage loads
//! are checked before anything runs, so a typo in the last stage fails in a
//! second, not after the whole build; a scene's values are checked (located,
//! like `sinter check`) when its stage starts, once its inputs exist. Exit
//! codes follow `run`:
//! 2 bad input, 3 a numerical guard stopped a stage, 4 an I/O error, 130
//! interrupted.

pub mod fill;
mod properties;
mod stage;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::engine::error::{SceneError, SceneIssue};
use crate::scene::Locator;
use crate::scene::body_file::BodyFile;
use crate::scene::schema::{BodySource, Scene};

pub use properties::{TargetProperties, properties};
use stage::{finish_product, run_stage};

/// A recipe file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename = "Recipe", deny_unknown_fields)]
pub struct Recipe {
    /// Free text, copied to `target.json`.
    #[serde(default)]
    pub name: String,
    /// Seed of the random fills (`fill` stages): the same seed gives the same
    /// target bit for bit; `--set seed=N` makes another. Default 0.
    #[serde(default)]
    pub seed: u64,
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
    /// Pour beads into the scene's `Mould` before it runs (see [`fill`]). Default none.
    #[serde(default)]
    pub fill: Option<fill::FillSpec>,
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
    /// What a `fill` stage poured. Absent for other stages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill: Option<FillReport>,
}

/// What a `fill` stage poured, and where.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FillReport {
    pub file: String,
    pub count: u64,
    pub radius: f64,
    /// The recipe seed, and the stage index that keys this fill's draws.
    pub seed: u64,
    pub key: u64,
    /// Where the region began along the mould axis (from the mould's centre
    /// point) and its length \[m\].
    pub base: f64,
    pub height: f64,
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
    /// `--set` overrides applied to the recipe.
    #[serde(default)]
    pub sets: Vec<String>,
    /// The recipe's seed (after overrides).
    #[serde(default)]
    pub seed: u64,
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
    /// A fill stage's beads, drawn at check time relative to the region's base.
    fill: Option<PreparedFill>,
}

struct PreparedFill {
    spec: fill::FillSpec,
    mould: crate::systems::mould::Spec,
    placed: Vec<fill::Placed>,
    seed: u64,
    key: u64,
}

/// Read and check a recipe (after `--set` overrides) and all its stage
/// scenes, without running anything.
fn prepare(recipe: &Path, sets: &[String]) -> Result<(Recipe, Vec<Stage>), BuildError> {
    let original = crate::scene::read_text(recipe)?;
    let mut r: Recipe = crate::scene::parse(recipe, &original)?;
    // Overrides one at a time, so an error one causes is blamed on it and
    // not on a position in text the user never wrote.
    let mut text = original.clone();
    for s in sets {
        let next = crate::scene::apply_sets(recipe, &text, std::slice::from_ref(s))?;
        r = crate::scene::parse(recipe, &next).map_err(|mut e| {
            for i in &mut e.issues {
                i.message = format!(
                    "`--set {s}` (overriding {}): {}",
                    recipe.display(),
                    i.message
                );
                i.file = PathBuf::from("--set");
                i.at = None;
            }
            e
        })?;
        text = next;
    }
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
        let fill = match &sp.fill {
            None => None,
            Some(f) => match prepare_fill(f, &r, i, &products, &scene, &loc, &sloc) {
                Ok(pf) => Some(pf),
                Err(mut e) => {
                    issues.append(&mut e);
                    continue;
                }
            },
        };
        for (bi, b) in scene.bodies.iter().enumerate() {
            if let BodySource::File(f) = &b.source {
                if sp.fill.as_ref().is_some_and(|fl| &fl.file == f) {
                    // Written by this stage's fill, checked by `prepare_fill`.
                } else if products.contains(f) {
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
            fill,
        });
    }
    if issues.is_empty() {
        Ok((r, stages))
    } else {
        Err(SceneError { issues }.into())
    }
}

/// Check a stage's `fill` against its scene and draw its beads.
fn prepare_fill(
    f: &fill::FillSpec,
    r: &Recipe,
    index: usize,
    products: &[String],
    scene: &Scene,
    loc: &Locator,
    sloc: &Locator,
) -> Result<PreparedFill, Vec<SceneIssue>> {
    let at = |field: &str| format!("stages[{index}].fill.{field}");
    let mut issues = Vec::new();
    if !is_plain_body_name(&f.file) {
        issues.push(loc.issue(
            &at("file"),
            format!("`{}`: the fill's body file must be a plain file name ending in .body.ron (it is written to the stage directory)", f.file),
        ));
    } else if products.contains(&f.file) || scene.output.body_file.as_ref() == Some(&f.file) {
        issues.push(loc.issue(
            &at("file"),
            format!(
                "`{}` is also a stage's product; name the fill's beads differently",
                f.file
            ),
        ));
    }
    let loading: Vec<usize> = scene
        .bodies
        .iter()
        .enumerate()
        .filter(|(_, b)| matches!(&b.source, BodySource::File(x) if *x == f.file))
        .map(|(bi, _)| bi)
        .collect();
    if loading.len() != 1 {
        issues.push(sloc.issue(
            "bodies",
            format!(
                "the recipe pours beads into `{}` for this scene (stages[{index}].fill.file), so exactly one body must load it with `source: File(\"{}\")`; {} do",
                f.file,
                f.file,
                loading.len()
            ),
        ));
    }
    // The fill is drawn in the mould's frame from the files as written, so
    // no body may move, turn or shrink what it loads.
    for (bi, b) in scene.bodies.iter().enumerate() {
        if b.offset != glam::DVec3::ZERO || b.rotate.is_some() || b.contract != 0.0 {
            issues.push(sloc.issue(
                &format!("bodies[{bi}]"),
                "in a fill stage bodies are loaded as they are: remove `offset`, `rotate` and `contract` (the beads are poured into the mould where it stands)",
            ));
        }
    }
    let Some(mould) = fill::mould_of(scene) else {
        issues.push(sloc.issue(
            "effects",
            "a fill stage pours beads into a mould: add `Mould(radius: .., k_n: ..)` to `effects`",
        ));
        return Err(issues);
    };
    let loads_products = scene
        .bodies
        .iter()
        .any(|b| matches!(&b.source, BodySource::File(x) if products.contains(x)));
    let a = mould.axis.normalize_or_zero();
    let floor = scene
        .walls
        .iter()
        .filter_map(|w| w.plane())
        .any(|(_, n)| n.dot(a) > 1.0 - 1e-9);
    if !loads_products && !floor {
        issues.push(sloc.issue(
            "walls",
            "nothing to pour onto: a fill stage needs a floor (a wall whose normal points along the mould's axis) or beads from an earlier stage",
        ));
    }
    let key = index as u64;
    let placed = match fill::scatter(f, mould.radius, r.seed, key) {
        Ok(p) => p,
        Err(e) => {
            let field = match e {
                fill::FillError::NoBeads => "count",
                fill::FillError::BadRadius(_) | fill::FillError::TooWide { .. } => "radius",
                fill::FillError::BadHeight { .. } | fill::FillError::NoRoom { .. } => "height",
            };
            issues.push(loc.issue(&at(field), e.to_string()));
            Vec::new()
        }
    };
    if issues.is_empty() {
        Ok(PreparedFill {
            spec: f.clone(),
            mould: mould.clone(),
            placed,
            seed: r.seed,
            key,
        })
    } else {
        Err(issues)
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

/// Run a recipe into `out`. Nothing outside `out` is written.
pub fn build(recipe: &Path, out: &Path, quiet: bool) -> Result<BuildReport, BuildError> {
    build_with(recipe, &[], out, quiet)
}

/// [`build`] with `--set path=value` overrides of the recipe (e.g. `seed=3`).
pub fn build_with(
    recipe: &Path,
    sets: &[String],
    out: &Path,
    quiet: bool,
) -> Result<BuildReport, BuildError> {
    let t0 = Instant::now();
    let (r, stages) = prepare(recipe, sets)?;
    // How the products say they were made.
    let mut command = format!("sinter build-target {}", recipe.display());
    for s in sets {
        command.push_str(&format!(" --set {s}"));
    }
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
        let (report, text) = run_stage(st, i, stages.len(), out, &carried, &command, quiet)?;
        let product_path = out.join(&st.stem).join(&st.product);
        let text = finish_product(&product_path, &text, &st.spec, &st.stem, &command)?;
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
        sets: sets.to_vec(),
        seed: r.seed,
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
pub fn main(recipe: &Path, sets: &[String], out: Option<PathBuf>, quiet: bool) -> ExitCode {
    let out = out.unwrap_or_else(|| default_out(recipe));
    crate::engine::signals::install();
    match build_with(recipe, sets, &out, quiet) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_product_names_only() {
        assert!(is_plain_body_name("layer1.body.ron"));
        assert!(!is_plain_body_name("../layer1.body.ron"));
        assert!(!is_plain_body_name("layer1.ron"));
        assert!(!is_plain_body_name(".body.ron"));
    }
}
