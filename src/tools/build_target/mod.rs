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
