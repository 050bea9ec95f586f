//! `sinter sweep SWEEP.ron`: one base scene run over many combinations of
//! field values, in parallel, resumable (docs/sweeps.md).
//!
//! Why it is built the way it is:
//! - A run's values are cut from the sweep file's own text (through the CST),
//!   never re-printed from parsed numbers, so `0.141` reaches the scene exactly
//!   as written and run k is the same scene as `sinter run BASE --set ...`.
//! - The whole run list is expanded and every combination loaded before the
//!   output folder is touched: a typo in run 900 must not cost 899 runs.
//! - `summary.json` is the last file a run writes, atomically; resume trusts
//!   it and nothing else, so a SIGKILL at any moment leaves either a finished
//!   run or a folder that is cleared and redone.
//! - Runs are independent and each is serial, so the results cannot depend on
//!   the pool size; only the wall times do.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::RngExt;
use rayon::prelude::*;
use serde::Deserialize;
use serde::de::IgnoredAny;
use serde_json::{Value, json};

use crate::engine::error::{SceneError, SceneIssue, SimError};
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::Locator;
use crate::scene::ron_cst::{self, Node, NodeKind, PathSeg};

/// Most runs one sweep may expand to (a guard against a product typo).
pub const MAX_RUNS: usize = 1_000_000;

/// Longest readable tag in a run folder's name (after the index).
const TAG_CHARS: usize = 64;

/// Fewest seconds between two rewrites of `sweep.csv` while runs finish:
/// thousands of millisecond runs must not each pay for an fsynced rewrite.
const CSV_EVERY: Duration = Duration::from_secs(1);

/// Purpose key of the jitter generators (see `scene::build::keyed_rng`).
const JITTER_PURPOSE: u64 = 0x5357_4545_505f_4a49;

/// Issues listed before the rest are only counted.
const MAX_ISSUES: usize = 20;

/// Runs failing only in their combination that are listed one by one.
const MAX_COMBO_RUNS: usize = 10;

// ---------------------------------------------------------------- the file

/// A sweep file.
#[derive(Debug, Deserialize)]
#[serde(rename = "Sweep", deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    name: String,
    /// Base scene, relative to the sweep file.
    base: String,
    /// How the runs are formed.
    params: Combo,
    /// `path=value` overrides applied to every run, before the parameters.
    #[serde(default)]
    set: Vec<String>,
    /// Experimental fragment list for the fidelity A, relative to the sweep file.
    #[serde(default)]
    experiment: Option<String>,
}

/// A node of the combination tree. The value lists hold any RON value; their
/// text is read from the CST, so serde only checks that they are values.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
enum Combo {
    Param {
        path: String,
        values: Vec<IgnoredAny>,
    },
    Product(Vec<Combo>),
    List(Vec<Combo>),
    Rows {
        paths: Vec<String>,
        rows: Vec<Vec<IgnoredAny>>,
    },
    Seeds {
        #[serde(default = "seed_path")]
        path: String,
        count: u64,
        #[serde(default)]
        first: u64,
    },
    Jitter {
        path: String,
        around: Vec<Vector>,
        scale: Vector,
        #[serde(default)]
        dist: Noise,
        count: u64,
        #[serde(default)]
        seed: u64,
    },
}

fn seed_path() -> String {
    "run.seed".into()
}

/// The distribution of a jitter draw.
#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq, Eq)]
pub enum Noise {
    /// Uniform on [c − s, c + s).
    #[default]
    Uniform,
    /// Normal with mean c and standard deviation s.
    Normal,
}

/// A number or a tuple of numbers (a jitter centre or scale).
#[derive(Debug, Clone, PartialEq)]
struct Vector {
    values: Vec<f64>,
    scalar: bool,
}

impl<'de> Deserialize<'de> for Vector {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Vector;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a tuple of numbers, such as 1e-9 or (0.0, 1e-3)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Vector, E> {
                Ok(Vector {
                    values: vec![v],
                    scalar: true,
                })
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Vector, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Vector, E> {
                self.visit_f64(v as f64)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut s: A) -> Result<Vector, A::Error> {
                let mut values = Vec::new();
                while let Some(x) = s.next_element::<f64>()? {
                    values.push(x);
                }
                Ok(Vector {
                    values,
                    scalar: false,
                })
            }
        }
        d.deserialize_any(V)
    }
}

// ---------------------------------------------------------------- the plan

/// One column of the run table.
#[derive(Debug, Clone)]
pub struct Column {
    /// The field path as written, or `PATH:centre` for a jitter's nominal value.
    pub name: String,
    /// True when the column is applied to the scene; false when only reported.
    pub set: bool,
    /// Where the sweep file declares it (a field path in the sweep file).
    origin: String,
}

#[derive(Debug, Clone)]
struct Cell {
    text: String,
    /// Where the sweep file gives (or generates) this value.
    origin: String,
}

/// A table of rows: the result of expanding one combination node.
struct Table {
    columns: Vec<Column>,
    rows: Vec<Vec<Cell>>,
}

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct Run {
    pub index: usize,
    /// Folder name under `OUT/runs/`: padded index and a readable tag.
    pub folder: String,
    /// Every `path=value` override of this run, the sweep's `set` list first.
    pub sets: Vec<String>,
    /// One value per column (RON text as written).
    pub values: Vec<String>,
    origins: Vec<String>,
}

/// An expanded sweep: every run, ready to validate and execute.
pub struct Plan {
    pub path: PathBuf,
    pub name: String,
    /// The base scene (joined to the sweep file's folder).
    pub base: PathBuf,
    base_text: String,
    /// The sweep's `set` list.
    pub fixed: Vec<String>,
    pub experiment: Option<PathBuf>,
    pub columns: Vec<Column>,
    pub runs: Vec<Run>,
    /// SHA-256 over everything that decides the runs' results.
    pub hash: String,
    locator: Locator,
}

/// The sweep file's text and trees, for locating issues and reading values.
struct Ctx<'a> {
    text: &'a str,
    root: &'a Node,
    loc: &'a Locator,
}

impl Ctx<'_> {
    /// The RON text of the value at `path`: a string holds RON text itself,
    /// anything else is taken as written.
    fn value_text(&self, path: &str) -> Result<String, SceneIssue> {
        let node = ron_cst::parse_path(path)
            .ok()
            .and_then(|segs| self.root.find(&segs))
            .ok_or_else(|| self.loc.issue(path, "cannot find this value in the file"))?;
        Ok(match &node.kind {
            NodeKind::Str(s) => s.trim().to_string(),
            _ => self.text[node.span.start..node.span.end].trim().to_string(),
        })
    }
}

/// Read and expand a sweep file. Checks the file and the combination tree
/// (located errors); loads no scene beyond reading the base's text.
pub fn plan(path: &Path) -> Result<Plan, SceneError> {
    plan_str(path, &crate::scene::read_text(path)?)
}

/// [`plan`] on sweep text as if read from `path` (the base and the
/// experiment are found relative to `path`'s folder).
pub fn plan_str(path: &Path, text: &str) -> Result<Plan, SceneError> {
    let file: SweepFile = crate::scene::parse(path, text)?;
    let root = ron_cst::parse(text).map_err(|e| {
        SceneError::single(SceneIssue {
            file: path.to_path_buf(),
            at: Some((e.at.line, e.at.col)),
            field: None,
            message: e.message,
        })
    })?;
    let loc = Locator::for_text(path, text);
    let ctx = Ctx {
        text,
        root: &root,
        loc: &loc,
    };
    let mut issues = Vec::new();
    let table = match expand(&file.params, "params", &ctx) {
        Ok(t) => Some(t),
        Err(mut e) => {
            issues.append(&mut e);
            None
        }
    };
    // Fixed overrides: well-formed, and not also varied (which value would win is a trap).
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    for (k, s) in file.set.iter().enumerate() {
        let at = format!("set[{k}]");
        match s.split_once('=') {
            None => {
                issues.push(loc.issue(&at, format!("`{s}` is not of the form path.to.field=VALUE")))
            }
            Some((p, _)) => match canonical(p) {
                Ok(c) => {
                    seen.insert(c, at);
                }
                Err(m) => issues.push(loc.issue(&at, m)),
            },
        }
    }
    if let Some(t) = &table {
        for col in t.columns.iter().filter(|c| c.set) {
            match canonical(&col.name) {
                Err(m) => issues.push(loc.issue(&col.origin, m)),
                Ok(c) => {
                    if let Some(first) = seen.get(&c) {
                        issues.push(loc.issue(
                            &col.origin,
                            format!(
                                "`{c}` is already given a value by `{first}`; a run can give a field only one value"
                            ),
                        ));
                    } else {
                        seen.insert(c, col.origin.clone());
                    }
                }
            }
        }
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let base = dir.join(&file.base);
    let base_text = match crate::scene::read_text(&base) {
        Ok(t) => Some(t),
        Err(e) => {
            let m = e
                .issues
                .first()
                .map_or(String::new(), |i| i.message.clone());
            issues.push(loc.issue("base", format!("{}: {m}", base.display())));
            None
        }
    };
    let experiment = file.experiment.as_ref().map(|e| dir.join(e));
    let mut experiment_text = String::new();
    if let Some(e) = &experiment {
        match crate::analysis::read_experiment_fragments(e) {
            Ok(_) => experiment_text = std::fs::read_to_string(e).unwrap_or_default(),
            Err(err) => issues.push(loc.issue("experiment", err.to_string())),
        }
    }
    let (Some(table), Some(base_text), true) = (table, base_text, issues.is_empty()) else {
        return Err(capped(issues));
    };
    let runs = make_runs(&table, &file.set);
    let hash = plan_hash(
        &base_text,
        &file.set,
        file.experiment.as_deref(),
        &experiment_text,
        &runs,
    );
    Ok(Plan {
        path: path.to_path_buf(),
        name: file.name,
        base,
        base_text,
        fixed: file.set,
        experiment,
        columns: table.columns,
        runs,
        hash,
        locator: loc,
    })
}

fn canonical(p: &str) -> Result<String, String> {
    ron_cst::parse_path(p.trim())
        .map(|s| ron_cst::display_path(&s))
        .map_err(|e| format!("`{}` is not a field path: {e}", p.trim()))
}

fn capped(mut issues: Vec<SceneIssue>) -> SceneError {
    if issues.len() > MAX_ISSUES {
        let more = issues.len() - MAX_ISSUES;
        let file = issues[0].file.clone();
        issues.truncate(MAX_ISSUES);
        issues.push(SceneIssue {
            file,
            at: None,
            field: None,
            message: format!("… and {more} more problems"),
        });
    }
    SceneError { issues }
}

fn column(name: &str, set: bool, origin: String) -> Column {
    Column {
        name: name.trim().to_string(),
        set,
        origin,
    }
}

fn expand(c: &Combo, p: &str, ctx: &Ctx) -> Result<Table, Vec<SceneIssue>> {
    let loc = ctx.loc;
    let one = |path: &str, m: String| vec![loc.issue(path, m)];
    match c {
        Combo::Param { path, values } => {
            if values.is_empty() {
                return Err(one(
                    &format!("{p}.values"),
                    "needs at least one value".into(),
                ));
            }
            let mut rows = Vec::with_capacity(values.len());
            for k in 0..values.len() {
                let origin = format!("{p}.values[{k}]");
                let text = ctx.value_text(&origin).map_err(|i| vec![i])?;
                rows.push(vec![Cell { text, origin }]);
            }
            Ok(Table {
                columns: vec![column(path, true, format!("{p}.path"))],
                rows,
            })
        }
        Combo::Rows { paths, rows } => {
            if paths.is_empty() {
                return Err(one(&format!("{p}.paths"), "needs at least one path".into()));
            }
            if rows.is_empty() {
                return Err(one(&format!("{p}.rows"), "needs at least one row".into()));
            }
            let mut out = Vec::with_capacity(rows.len());
            let mut issues = Vec::new();
            for (r, row) in rows.iter().enumerate() {
                if row.len() != paths.len() {
                    issues.push(loc.issue(
                        &format!("{p}.rows[{r}]"),
                        format!(
                            "has {} values; `paths` names {} fields",
                            row.len(),
                            paths.len()
                        ),
                    ));
                    continue;
                }
                let mut cells = Vec::with_capacity(row.len());
                for k in 0..row.len() {
                    let origin = format!("{p}.rows[{r}][{k}]");
                    match ctx.value_text(&origin) {
                        Ok(text) => cells.push(Cell { text, origin }),
                        Err(i) => issues.push(i),
                    }
                }
                out.push(cells);
            }
            if !issues.is_empty() {
                return Err(issues);
            }
            Ok(Table {
                columns: paths
                    .iter()
                    .enumerate()
                    .map(|(k, path)| column(path, true, format!("{p}.paths[{k}]")))
                    .collect(),
                rows: out,
            })
        }
        Combo::Seeds { path, count, first } => {
            if *count == 0 || *count > MAX_RUNS as u64 {
                return Err(one(
                    &format!("{p}.count"),
                    format!("must be in 1..={MAX_RUNS}"),
                ));
            }
            if first.checked_add(*count - 1).is_none() {
                return Err(one(
                    &format!("{p}.first"),
                    "first + count − 1 must fit in a u64".into(),
                ));
            }
            Ok(Table {
                columns: vec![column(path, true, format!("{p}.path"))],
                rows: (0..*count)
                    .map(|k| {
                        vec![Cell {
                            text: (first + k).to_string(),
                            origin: p.to_string(),
                        }]
                    })
                    .collect(),
            })
        }
        Combo::Jitter {
            path,
            around,
            scale,
            dist,
            count,
            seed,
        } => {
            let mut issues = Vec::new();
            if around.is_empty() {
                issues.push(loc.issue(&format!("{p}.around"), "needs at least one centre"));
            }
            let total = (*count as usize).checked_mul(around.len());
            if *count == 0 || total.is_none_or(|n| n > MAX_RUNS) {
                issues.push(loc.issue(
                    &format!("{p}.count"),
                    format!("must be ≥ 1, and count × centres at most {MAX_RUNS}"),
                ));
            }
            let dim = around.first().map_or(1, |c| c.values.len());
            for (k, c) in around.iter().enumerate() {
                if c.values.is_empty() || c.values.len() != dim || c.scalar != around[0].scalar {
                    issues.push(loc.issue(
                        &format!("{p}.around[{k}]"),
                        format!(
                            "every centre must be like the first ({}); this one has {} components",
                            if around[0].scalar {
                                "a number".to_string()
                            } else {
                                format!("a tuple of {dim}")
                            },
                            c.values.len()
                        ),
                    ));
                } else if c.values.iter().any(|v| !v.is_finite()) {
                    issues.push(loc.issue(&format!("{p}.around[{k}]"), "must be finite"));
                }
            }
            if !(scale.scalar || scale.values.len() == dim) {
                issues.push(loc.issue(
                    &format!("{p}.scale"),
                    format!(
                        "has {} components; give one number for all, or {dim} like the centres",
                        scale.values.len()
                    ),
                ));
            } else if scale.values.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
                issues.push(loc.issue(&format!("{p}.scale"), "must be finite and ≥ 0"));
            }
            if !issues.is_empty() {
                return Err(issues);
            }
            let s: Vec<f64> = if scale.scalar {
                vec![scale.values[0]; dim]
            } else {
                scale.values.clone()
            };
            let mut rows = Vec::with_capacity(total.unwrap_or(0));
            for (k, c) in around.iter().enumerate() {
                let origin = format!("{p}.around[{k}]");
                let centre = ctx.value_text(&origin).map_err(|i| vec![i])?;
                for v in jitter(&c.values, &s, *dist, *count as usize, *seed, k as u64) {
                    rows.push(vec![
                        Cell {
                            text: format_values(&v, c.scalar),
                            origin: origin.clone(),
                        },
                        Cell {
                            text: centre.clone(),
                            origin: origin.clone(),
                        },
                    ]);
                }
            }
            Ok(Table {
                columns: vec![
                    column(path, true, format!("{p}.path")),
                    column(
                        &format!("{}:centre", path.trim()),
                        false,
                        format!("{p}.around"),
                    ),
                ],
                rows,
            })
        }
        Combo::Product(parts) | Combo::List(parts) => {
            if parts.is_empty() {
                return Err(one(p, "needs at least one entry".into()));
            }
            let mut tables = Vec::new();
            let mut issues = Vec::new();
            for (k, part) in parts.iter().enumerate() {
                match expand(part, &format!("{p}[{k}]"), ctx) {
                    Ok(t) => tables.push(t),
                    Err(mut e) => issues.append(&mut e),
                }
            }
            if !issues.is_empty() {
                return Err(issues);
            }
            let columns: Vec<Column> = tables.iter().flat_map(|t| t.columns.clone()).collect();
            if matches!(c, Combo::List(_)) {
                let n = tables[0].rows.len();
                if tables.iter().any(|t| t.rows.len() != n) {
                    let lens: Vec<String> = tables
                        .iter()
                        .enumerate()
                        .map(|(k, t)| format!("{p}[{k}] has {}", t.rows.len()))
                        .collect();
                    return Err(one(
                        p,
                        format!(
                            "a List zips its entries row by row, so they need the same number of rows: {}",
                            lens.join(", ")
                        ),
                    ));
                }
                let rows = (0..n)
                    .map(|r| {
                        tables
                            .iter()
                            .flat_map(|t| t.rows[r].iter().cloned())
                            .collect()
                    })
                    .collect();
                return Ok(Table { columns, rows });
            }
            let total = tables
                .iter()
                .try_fold(1usize, |a, t| a.checked_mul(t.rows.len()))
                .filter(|n| *n <= MAX_RUNS);
            let Some(total) = total else {
                return Err(one(p, format!("expands to more than {MAX_RUNS} runs")));
            };
            // The first entry varies slowest, like nested loops written in order.
            let mut rows = Vec::with_capacity(total);
            for mut r in 0..total {
                let mut picks = vec![0; tables.len()];
                for k in (0..tables.len()).rev() {
                    let n = tables[k].rows.len();
                    picks[k] = r % n;
                    r /= n;
                }
                rows.push(
                    tables
                        .iter()
                        .zip(&picks)
                        .flat_map(|(t, &i)| t.rows[i].iter().cloned())
                        .collect(),
                );
            }
            Ok(Table { columns, rows })
        }
    }
}

/// `count` draws around `centre`, each component `c + s·u` with u uniform on
/// [−1, 1) or standard normal. The generator is keyed by (seed, stream), so
/// adding a centre to a sweep leaves the draws around the others unchanged.
pub fn jitter(
    centre: &[f64],
    scale: &[f64],
    noise: Noise,
    count: usize,
    seed: u64,
    stream: u64,
) -> Vec<Vec<f64>> {
    let mut rng = crate::scene::build::keyed_rng(seed, JITTER_PURPOSE, stream);
    (0..count)
        .map(|_| {
            centre
                .iter()
                .zip(scale)
                .map(|(c, s)| {
                    // Draw even where s = 0, so one component's scale never shifts another's draws.
                    let u: f64 = match noise {
                        Noise::Uniform => 2.0 * rng.random::<f64>() - 1.0,
                        Noise::Normal => rng.sample(rand_distr::StandardNormal),
                    };
                    c + s * u
                })
                .collect()
        })
        .collect()
}

/// RON text of generated numbers; `{:?}` is Rust's shortest round-trip form.
fn format_values(v: &[f64], scalar: bool) -> String {
    if scalar {
        format!("{:?}", v[0])
    } else {
        let parts: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("({})", parts.join(", "))
    }
}

fn make_runs(t: &Table, fixed: &[String]) -> Vec<Run> {
    let width = t.rows.len().saturating_sub(1).to_string().len().max(4);
    t.rows
        .iter()
        .enumerate()
        .map(|(index, row)| {
            let mut sets = fixed.to_vec();
            let mut tag = String::new();
            for (col, cell) in t.columns.iter().zip(row) {
                if !col.set {
                    continue;
                }
                sets.push(format!("{}={}", col.name, cell.text));
                if !tag.is_empty() {
                    tag.push('+');
                }
                let _ = write!(tag, "{}={}", short_name(&col.name), sanitise(&cell.text));
            }
            let tag: String = tag.chars().take(TAG_CHARS).collect();
            Run {
                index,
                folder: format!("{index:0width$}-{tag}"),
                sets,
                values: row.iter().map(|c| c.text.clone()).collect(),
                origins: row.iter().map(|c| c.origin.clone()).collect(),
            }
        })
        .collect()
}

/// `materials.glass.tangential.mu_s` → `mu_s`; `projectiles[0].aim.1` → `aim.1`.
fn short_name(path: &str) -> String {
    let Ok(segs) = ron_cst::parse_path(path) else {
        return sanitise(path);
    };
    let last = segs
        .iter()
        .rposition(|s| !matches!(s, PathSeg::Index(_)))
        .unwrap_or(0);
    let mut s = String::new();
    for seg in &segs[last..] {
        match seg {
            PathSeg::Field(n) | PathSeg::Key(n) => s.push_str(n),
            PathSeg::Index(i) => {
                let _ = write!(s, ".{i}");
            }
        }
    }
    sanitise(&s)
}

/// Keep what is safe and readable in a folder name; squeeze the rest to `_`.
fn sanitise(s: &str) -> String {
    let mut out = String::new();
    for ch in s.chars() {
        if ch.is_ascii_alphanumeric() || matches!(ch, '.' | '-' | '+') {
            out.push(ch);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

fn plan_hash(
    base_text: &str,
    fixed: &[String],
    experiment: Option<&str>,
    experiment_text: &str,
    runs: &[Run],
) -> String {
    let mut s = String::from("sinter sweep v1\n");
    let _ = writeln!(s, "base {}", crate::io::summary::content_hash(base_text));
    for f in fixed {
        let _ = writeln!(s, "set {f}");
    }
    // Paths as written, not as joined: the same sweep started from another
    // working folder is the same sweep.
    if let Some(e) = experiment {
        let _ = writeln!(
            s,
            "experiment {e} {}",
            crate::io::summary::content_hash(experiment_text)
        );
    }
    for r in runs {
        let _ = writeln!(s, "run {} {} {}", r.index, r.folder, r.sets.join("\u{1f}"));
    }
    crate::io::summary::content_hash(&s)
}

// ---------------------------------------------------------------- validation

/// What checking every combination found besides errors.
pub struct Checked {
    /// Distinct time-step warnings and how many runs have each.
    pub warnings: Vec<(String, usize)>,
}

type Verdict = Result<(Vec<String>, Option<PathBuf>), SceneError>;

impl Plan {
    /// Load every run's scene (with its overrides) and build its simulation,
    /// in parallel on the current pool. Errors point at the sweep file's value
    /// that causes them when one does, and name the run otherwise.
    pub fn validate(&self) -> Result<Checked, SceneError> {
        // Like `--set`: the base must parse on its own, then each override is
        // applied and re-parsed, so a fixed `set` that breaks it is named. The
        // full checks come per run: a base may need the parameters to be valid.
        crate::scene::parse::<crate::scene::schema::Scene>(&self.base, &self.base_text)?;
        for k in 0..self.fixed.len() {
            let step = crate::scene::apply_sets(&self.base, &self.base_text, &self.fixed[..=k])
                .and_then(|t| {
                    crate::scene::parse::<crate::scene::schema::Scene>(&self.base, &t).map(|_| ())
                });
            if let Err(e) = step {
                return Err(self.blame_fixed(k, &e));
            }
        }
        let ignored = self.ignored_columns();
        if !ignored.is_empty() {
            return Err(capped(ignored));
        }
        let results: Vec<Verdict> = self
            .runs
            .par_iter()
            .map(|r| check(&self.base, &self.base_text, &r.sets))
            .collect();
        let failed: Vec<usize> = (0..results.len())
            .filter(|&k| results[k].is_err())
            .collect();
        if failed.len() == results.len()
            && let Err(e) = check(&self.base, &self.base_text, &self.fixed)
        {
            // Nothing loads, and not because of the parameters: say it once.
            check(&self.base, &self.base_text, &[])?;
            // The base alone is fine: the first fixed `set` that breaks it is to blame.
            let k = (0..self.fixed.len())
                .find(|&k| check(&self.base, &self.base_text, &self.fixed[..=k]).is_err())
                .unwrap_or(self.fixed.len() - 1);
            return Err(self.blame_fixed(k, &e));
        }
        if !failed.is_empty() {
            return Err(self.explain(&failed, &results));
        }
        let mut warnings: BTreeMap<String, usize> = BTreeMap::new();
        let mut experiments = BTreeSet::new();
        for (w, e) in results.into_iter().flatten() {
            for w in w {
                *warnings.entry(w).or_default() += 1;
            }
            if self.experiment.is_none()
                && let Some(e) = e
            {
                experiments.insert(e);
            }
        }
        // A scene's own experiment file is read after each run; a bad one must fail now.
        for e in &experiments {
            if let Err(err) = crate::analysis::read_experiment_fragments(e) {
                return Err(SceneError::single(
                    Locator::for_text(&self.base, &self.base_text)
                        .issue("output.experiment", err.to_string()),
                ));
            }
        }
        Ok(Checked {
            warnings: warnings.into_iter().collect(),
        })
    }

    /// Issues caused by the fixed `set` list (up to entry `k`), at `set[k]`.
    fn blame_fixed(&self, k: usize, e: &SceneError) -> SceneError {
        let at = format!("set[{k}]");
        SceneError {
            issues: e
                .issues
                .iter()
                .map(|i| self.locator.issue(&at, self.relocate(i, &self.fixed[k])))
                .collect(),
        }
    }

    /// Columns naming a field that the base does not have and that the
    /// loaded scene does not have either: the loader dropped it (any serde
    /// type without `deny_unknown_fields` would), so every run would silently
    /// be the same. Judged on the scene as serde writes it back, which names
    /// every field the schema knows.
    fn ignored_columns(&self) -> Vec<SceneIssue> {
        let Ok(fixed_text) = crate::scene::apply_sets(&self.base, &self.base_text, &self.fixed)
        else {
            return Vec::new();
        };
        let in_text = Locator::for_text(&self.base, &fixed_text);
        let mut issues = Vec::new();
        for (c, col) in self.columns.iter().enumerate() {
            let Ok(path) = canonical(&col.name) else {
                continue;
            };
            if !col.set || in_text.position_exact(&path).is_some() {
                continue;
            }
            let set = [format!("{}={}", col.name, self.runs[0].values[c])];
            // A set that fails to apply or parse is reported by the full check.
            let Some(written) = crate::scene::apply_sets(&self.base, &fixed_text, &set)
                .ok()
                .and_then(|t| {
                    crate::scene::parse::<crate::scene::schema::Scene>(&self.base, &t).ok()
                })
                .and_then(|scene| ron::to_string(&scene).ok())
            else {
                continue;
            };
            if Locator::for_text(&self.base, &written)
                .position_exact(&path)
                .is_none()
            {
                issues.push(self.locator.issue(
                    &col.origin,
                    format!(
                        "the scene has no field `{path}` ({} loads with it ignored): misspelt? Every run would be the same",
                        self.base.display()
                    ),
                ));
            }
        }
        issues
    }

    /// Turn failed combinations into issues in the sweep file.
    fn explain(&self, failed: &[usize], results: &[Verdict]) -> SceneError {
        let set_cols: Vec<usize> = (0..self.columns.len())
            .filter(|&c| self.columns[c].set)
            .collect();
        let set_of = |c: usize, v: &str| format!("{}={v}", self.columns[c].name);
        // A value that fails on its own is that value's fault: test each
        // distinct (column, value) of the failed runs once.
        let mut keys = BTreeSet::new();
        for &k in failed {
            for &c in &set_cols {
                keys.insert((c, self.runs[k].values[c].clone()));
            }
        }
        let keys: Vec<(usize, String)> = keys.into_iter().collect();
        let verdicts: Vec<Option<SceneError>> = keys
            .par_iter()
            .map(|(c, v)| {
                let mut sets = self.fixed.clone();
                sets.push(set_of(*c, v));
                check(&self.base, &self.base_text, &sets).err()
            })
            .collect();
        let alone: HashMap<(usize, String), Option<SceneError>> =
            keys.into_iter().zip(verdicts).collect();
        let fails_alone =
            |c: usize, v: &str| alone.get(&(c, v.to_string())).and_then(|e| e.as_ref());
        let base_loc = Locator::for_text(&self.base, &self.base_text);
        let mut issues = Vec::new();
        let mut reported = BTreeSet::new();
        // Every value fails on its own and the base has no such field: the path is wrong.
        for &c in &set_cols {
            let all_fail = self
                .runs
                .iter()
                .all(|r| fails_alone(c, &r.values[c]).is_some());
            let absent = canonical(&self.columns[c].name)
                .ok()
                .and_then(|p| base_loc.position_exact(&p))
                .is_none();
            if all_fail && absent {
                let v = &self.runs[0].values[c];
                let e = fails_alone(c, v).expect("fails");
                for i in &e.issues {
                    issues.push(
                        self.locator
                            .issue(&self.columns[c].origin, self.relocate(i, &set_of(c, v))),
                    );
                }
                reported.insert(c);
            }
        }
        let mut said = BTreeSet::new();
        let mut combos = 0usize;
        for &k in failed {
            let run = &self.runs[k];
            let mut explained = false;
            for &c in &set_cols {
                let v = &run.values[c];
                if let Some(e) = fails_alone(c, v) {
                    explained = true;
                    if !reported.contains(&c) && said.insert((c, v.clone())) {
                        for i in &e.issues {
                            issues.push(
                                self.locator
                                    .issue(&run.origins[c], self.relocate(i, &set_of(c, v))),
                            );
                        }
                    }
                }
            }
            if explained {
                continue;
            }
            // Only this combination fails: name the run and its values.
            combos += 1;
            if combos > MAX_COMBO_RUNS {
                continue;
            }
            let e = results[k].as_ref().expect_err("failed");
            let what: Vec<String> = set_cols
                .iter()
                .map(|&c| set_of(c, &run.values[c]))
                .collect();
            for i in &e.issues {
                // Point at the value whose field the loader blamed, if any.
                let c = set_cols.iter().copied().find(|&c| {
                    i.message
                        .contains(&format!("--set {}", set_of(c, &run.values[c])))
                        || i.field
                            .as_ref()
                            .is_some_and(|f| field_under(f, &self.columns[c].name))
                });
                let at = c.map_or("params".to_string(), |c| run.origins[c].clone());
                let set = c.map_or(String::new(), |c| set_of(c, &run.values[c]));
                issues.push(self.locator.issue(
                    &at,
                    format!(
                        "run {} ({}) fails in this combination: {}",
                        run.index,
                        what.join(", "),
                        self.relocate(i, &set)
                    ),
                ));
            }
        }
        if combos > MAX_COMBO_RUNS {
            issues.push(self.locator.issue(
                "params",
                format!(
                    "… and {} more runs fail in their combination",
                    combos - MAX_COMBO_RUNS
                ),
            ));
        }
        capped(issues)
    }

    /// A scene issue, reworded for the sweep: the base scene's location stays,
    /// the `--set` wording goes (the user wrote a sweep value, not a `--set`).
    fn relocate(&self, i: &SceneIssue, set: &str) -> String {
        let mut i = i.clone();
        if !set.is_empty() {
            for pre in [
                format!("set by `--set {set}`: "),
                format!("`--set {set}` (overriding {}): ", self.base.display()),
            ] {
                if let Some(rest) = i.message.strip_prefix(&pre) {
                    i.message = rest.to_string();
                }
            }
        }
        if i.file == Path::new("--set") {
            i.file = self.base.clone();
        }
        if set.is_empty() {
            i.to_string()
        } else {
            format!("{set}: {i}")
        }
    }
}

fn field_under(field: &str, path: &str) -> bool {
    let Ok(c) = canonical(path) else {
        return false;
    };
    field == c || field.starts_with(&format!("{c}.")) || field.starts_with(&format!("{c}["))
}

/// Load one combination and build its simulation (nothing written); its
/// time-step warnings and experiment file.
fn check(base: &Path, text: &str, sets: &[String]) -> Verdict {
    let loaded = crate::scene::load_str(base, text, sets)?;
    let exp = loaded
        .scene
        .output
        .experiment
        .as_ref()
        .map(|e| crate::tools::analyze::scene_relative(base, e));
    let sim = Simulation::new(loaded, &RunOptions::default())?;
    Ok((sim.dt.warnings.clone(), exp))
}

// ---------------------------------------------------------------- running

/// What became of one run.
#[derive(Debug, Clone)]
enum State {
    Pending,
    /// Finished (now, or before this invocation): its result cells, taken
    /// from its summary; the summary itself is not kept (a million of them
    /// would not fit).
    Done(Row),
    /// It could not be set up or its summary not written; redone on resume.
    Failed(String),
}

/// The result columns of one finished run, as `sweep.csv` prints them.
#[derive(Debug, Clone)]
struct Row {
    word: &'static str,
    cells: Vec<String>,
}

impl Row {
    fn of(doc: &Value) -> Row {
        let word = status_word(doc);
        Row {
            word,
            cells: vec![
                word.to_string(),
                json_cell(&doc["steps"]),
                json_cell(&doc["simulated_time"]),
                json_cell(&doc["sweep"]["wall_seconds"]),
                json_cell(&doc["fragments"]["count"]),
                json_cell(&doc["fragments"]["largest_remnant_fraction"]),
                json_cell(&doc["fidelity_A"]),
                if word == "completed" {
                    String::new()
                } else {
                    json_cell(&doc["status"])
                },
            ],
        }
    }
}

/// A summary's status word: `completed`, `stopped` (numerical guard) or `failed`.
fn status_word(doc: &Value) -> &'static str {
    match doc["status"].as_str() {
        Some("completed") => "completed",
        Some(s) if s.starts_with("stopped") => "stopped",
        _ => "failed",
    }
}

/// The run's summary if it finished: written whole (atomically), parseable,
/// by this sweep, and completed or stopped on a guard. Anything else is redone.
fn finished(dir: &Path, hash: &str) -> Option<Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let doc: Value = serde_json::from_str(&text).ok()?;
    doc["status"].as_str()?;
    if doc["sweep"]["hash"].as_str() != Some(hash) || status_word(&doc) == "failed" {
        return None;
    }
    Some(doc)
}

/// Execute run `i` into `OUT/runs/<folder>`. None: interrupted by a signal.
fn execute(plan: &Plan, i: usize, out: &Path) -> Option<State> {
    let t0 = Instant::now();
    let run = &plan.runs[i];
    let dir = out.join("runs").join(&run.folder);
    // Whatever is here lacks a finished summary: a killed or failed attempt.
    if dir.exists()
        && let Err(e) = std::fs::remove_dir_all(&dir)
    {
        return Some(State::Failed(format!(
            "cannot clear {}: {e}",
            dir.display()
        )));
    }
    let loaded = match crate::scene::load_str(&plan.base, &plan.base_text, &run.sets) {
        Ok(l) => l,
        Err(e) => return Some(State::Failed(e.to_string())),
    };
    let experiment = plan.experiment.clone().or_else(|| {
        loaded
            .scene
            .output
            .experiment
            .as_ref()
            .map(|e| crate::tools::analyze::scene_relative(&plan.base, e))
    });
    let mut sim = match Simulation::new(
        loaded,
        &RunOptions {
            out_dir: Some(dir.clone()),
        },
    ) {
        Ok(s) => s,
        Err(e) => return Some(State::Failed(e.to_string())),
    };
    // Parallelism is across runs: a large scene must not also fan out inside
    // the pool (results are the same either way; throughput is not).
    sim.res.params.parallel = false;
    let r = sim.run(|_| {});
    let status = match &r {
        Ok(()) => "completed".to_string(),
        Err(SimError::Interrupted { .. }) => return None,
        Err(e @ SimError::Numerical { .. }) => format!("stopped: {e}"),
        Err(e) => format!("failed: {e}"),
    };
    let mut doc = crate::io::summary::summary(&mut sim, &status, 1);
    if let Some(exp) = &experiment {
        match crate::tools::analyze::analyze(&dir, Some(exp), None) {
            Ok(a) => {
                doc["fidelity_A"] = json!(a.fidelity);
                doc["experiment"] = json!(exp.display().to_string());
            }
            Err(e) => doc["analysis_error"] = json!(e),
        }
    }
    let params: serde_json::Map<String, Value> = plan
        .columns
        .iter()
        .zip(&run.values)
        .map(|(c, v)| (c.name.clone(), json!(v)))
        .collect();
    doc["sweep"] = json!({
        "file": plan.path.display().to_string(),
        "hash": plan.hash,
        "index": run.index,
        "folder": run.folder,
        "parameters": params,
        // The whole run (setup, steps, outputs, analysis): what a sweep budgets.
        "wall_seconds": t0.elapsed().as_secs_f64(),
    });
    let text = serde_json::to_string_pretty(&doc).expect("summary serialises");
    if let Err(e) = crate::io::output::atomic_write(&dir.join("summary.json"), text.as_bytes()) {
        return Some(State::Failed(format!("writing summary.json: {e}")));
    }
    Some(State::Done(Row::of(&doc)))
}

/// A CSV field: white space squeezed (multi-line values), quoted when it holds a comma or quote.
fn csv_field(s: &str) -> String {
    let s = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

fn json_cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Result columns of `sweep.csv`, after the parameters.
pub const RESULT_COLUMNS: [&str; 8] = [
    "status",
    "steps",
    "simulated_time",
    "wall_seconds",
    "fragments",
    "largest_remnant_fraction",
    "fidelity_A",
    "detail",
];

/// `sweep.csv`: one row per run in index order, pending runs included.
fn csv_text(plan: &Plan, states: &[State]) -> String {
    let mut s = String::from("index,folder");
    for c in &plan.columns {
        s.push(',');
        s.push_str(&csv_field(&c.name));
    }
    for c in RESULT_COLUMNS {
        s.push(',');
        s.push_str(c);
    }
    s.push('\n');
    for (run, st) in plan.runs.iter().zip(states) {
        let _ = write!(s, "{},{}", run.index, csv_field(&run.folder));
        for v in &run.values {
            s.push(',');
            s.push_str(&csv_field(v));
        }
        let cells: Vec<String> = match st {
            State::Pending => vec!["pending".into()],
            State::Failed(m) => {
                let mut v = vec!["failed".to_string()];
                v.resize(RESULT_COLUMNS.len() - 1, String::new());
                v.push(m.clone());
                v
            }
            State::Done(r) => r.cells.clone(),
        };
        for k in 0..RESULT_COLUMNS.len() {
            s.push(',');
            s.push_str(&csv_field(cells.get(k).map_or("", |c| c.as_str())));
        }
        s.push('\n');
    }
    s
}

/// The results table and when it was last written.
struct Book {
    states: Vec<State>,
    written: Option<Instant>,
}

impl Book {
    /// Rewrite `sweep.csv` (atomically) unless it was written under `CSV_EVERY` ago.
    fn write(&mut self, plan: &Plan, out: &Path, force: bool) -> std::io::Result<()> {
        if !force && self.written.is_some_and(|t| t.elapsed() < CSV_EVERY) {
            return Ok(());
        }
        self.written = Some(Instant::now());
        crate::io::output::atomic_write(
            &out.join("sweep.csv"),
            csv_text(plan, &self.states).as_bytes(),
        )
    }
}

/// Check (and, when new, claim) the output folder. Err: (message, exit code).
fn open_out(out: &Path, plan: &Plan) -> Result<(), (String, u8)> {
    if out.exists() && !out.is_dir() {
        return Err((
            format!(
                "error: --out {}: exists and is not a directory",
                out.display()
            ),
            2,
        ));
    }
    let io = |e: std::io::Error| (format!("error: {}: {e}", out.display()), 4);
    let record = out.join("sweep.json");
    if record.exists() {
        let old: Option<Value> = std::fs::read_to_string(&record)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let Some(old) = old else {
            return Err((
                format!(
                    "error: {}: cannot be read as a sweep record; delete it or use another --out",
                    record.display()
                ),
                2,
            ));
        };
        if old["hash"].as_str() != Some(plan.hash.as_str()) {
            return Err((
                format!(
                    "error: {} holds the results of a different sweep ({}, {} runs); {} ({} runs) has a different base scene, values or run list, and the two must not be mixed. Use another --out, or delete {} to start over.",
                    out.display(),
                    old["sweep"].as_str().unwrap_or("?"),
                    old["runs"].as_u64().map_or("?".into(), |n| n.to_string()),
                    plan.path.display(),
                    plan.runs.len(),
                    out.display()
                ),
                2,
            ));
        }
        return std::fs::create_dir_all(out.join("runs")).map_err(io);
    }
    if out.is_dir() && std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some()) {
        return Err((
            format!(
                "error: --out {}: exists, is not empty and holds no sweep.json; refusing to write a sweep into it",
                out.display()
            ),
            2,
        ));
    }
    std::fs::create_dir_all(out.join("runs")).map_err(io)?;
    let doc = json!({
        "sweep": plan.path.display().to_string(),
        "name": plan.name,
        "base": plan.base.display().to_string(),
        "hash": plan.hash,
        "runs": plan.runs.len(),
        "columns": plan.columns.iter().map(|c| json!({"name": c.name, "set": c.set})).collect::<Vec<_>>(),
        "set": plan.fixed,
        "experiment": plan.experiment.as_ref().map(|e| e.display().to_string()),
        "sinter_version": env!("CARGO_PKG_VERSION"),
        "git_commit": crate::io::summary::GIT_COMMIT,
        "list": plan.runs.iter().map(|r| json!({"index": r.index, "folder": r.folder, "sets": r.sets})).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&doc).expect("json");
    crate::io::output::atomic_write(&record, text.as_bytes()).map_err(io)
}

fn default_out(sweep: &Path) -> PathBuf {
    let stem = sweep
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    PathBuf::from("runs").join(stem)
}

fn progress_bar(len: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} runs {msg} [{elapsed}, ETA {eta}]",
        )
        .expect("valid template"),
    );
    // Runs may take minutes: keep the clock moving between them.
    bar.enable_steady_tick(Duration::from_millis(500));
    bar
}

/// `sinter sweep`. Exit codes: 0 every run completed; 2 bad input (nothing
/// run or written); 3 every run finished but some stopped on a numerical
/// guard; 4 some runs could not be set up or written; 130 interrupted.
pub fn main(sweep: &Path, out: Option<PathBuf>, threads: Option<usize>, quiet: bool) -> ExitCode {
    let t0 = Instant::now();
    let nthreads = match threads {
        Some(0) => {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(nthreads)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start {nthreads} threads: {e}");
            return ExitCode::from(2);
        }
    };
    let plan = match plan(sweep) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let checked = match pool.install(|| plan.validate()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let n = plan.runs.len();
    for (w, k) in &checked.warnings {
        eprintln!("warning: {w} ({k} of {n} runs)");
    }
    let out = out.unwrap_or_else(|| default_out(sweep));
    if let Err((msg, code)) = open_out(&out, &plan) {
        eprintln!("{msg}");
        return ExitCode::from(code);
    }
    let mut states = vec![State::Pending; n];
    let mut todo = Vec::new();
    for (k, run) in plan.runs.iter().enumerate() {
        match finished(&out.join("runs").join(&run.folder), &plan.hash) {
            Some(doc) => states[k] = State::Done(Row::of(&doc)),
            None => todo.push(k),
        }
    }
    let skipped = n - todo.len();
    let book = Mutex::new(Book {
        states,
        written: None,
    });
    if let Err(e) = book.lock().expect("lock").write(&plan, &out, true) {
        eprintln!("error: writing {}: {e}", out.join("sweep.csv").display());
        return ExitCode::from(4);
    }
    crate::engine::signals::install();
    let bar = progress_bar(n as u64, quiet);
    bar.set_position(skipped as u64);
    bar.reset_eta();
    let ran = AtomicUsize::new(0);
    let bad = AtomicUsize::new(0);
    let next = AtomicUsize::new(0);
    let t_run = Instant::now();
    // A shared counter hands out runs in index order, so a killed sweep has
    // finished a prefix of the list, give or take the runs in flight.
    pool.scope(|s| {
        for _ in 0..nthreads.min(todo.len()) {
            s.spawn(|_| {
                while !crate::engine::signals::stop_requested() {
                    let Some(&i) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let Some(state) = execute(&plan, i, &out) else {
                        break;
                    };
                    ran.fetch_add(1, Ordering::Relaxed);
                    let problem = match &state {
                        State::Done(r) if r.word != "completed" => Some(r.cells[7].clone()),
                        State::Failed(m) => Some(format!("failed: {m}")),
                        _ => None,
                    };
                    if let Some(p) = problem {
                        let k = bad.fetch_add(1, Ordering::Relaxed) + 1;
                        bar.set_message(format!("({k} not completed)"));
                        bar.suspend(|| eprintln!("run {i} ({}): {p}", plan.runs[i].folder));
                    }
                    let mut b = book.lock().expect("lock");
                    b.states[i] = state;
                    if let Err(e) = b.write(&plan, &out, false) {
                        bar.suspend(|| eprintln!("warning: writing sweep.csv: {e}"));
                    }
                    drop(b);
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    let mut b = book.into_inner().expect("lock");
    if let Err(e) = b.write(&plan, &out, true) {
        eprintln!("error: writing {}: {e}", out.join("sweep.csv").display());
        return ExitCode::from(4);
    }
    let (mut stopped, mut failed, mut pending) = (0, 0, 0);
    for st in &b.states {
        match st {
            State::Pending => pending += 1,
            State::Failed(_) => failed += 1,
            State::Done(r) => match r.word {
                "stopped" => stopped += 1,
                "failed" => failed += 1,
                _ => {}
            },
        }
    }
    let ran = ran.into_inner();
    let minutes = t_run.elapsed().as_secs_f64() / 60.0;
    eprintln!(
        "sweep{}: {n} runs: {ran} run now, {skipped} skipped (finished before), {stopped} stopped on a numerical guard, {failed} failed{}; {:.2} s wall, {:.1} runs/min; table: {}",
        if plan.name.is_empty() {
            String::new()
        } else {
            format!(" \"{}\"", plan.name)
        },
        if pending > 0 {
            format!(", {pending} not run")
        } else {
            String::new()
        },
        t0.elapsed().as_secs_f64(),
        if minutes > 0.0 {
            ran as f64 / minutes
        } else {
            0.0
        },
        out.join("sweep.csv").display()
    );
    if pending > 0 {
        eprintln!("interrupted: rerun the same command to resume (finished runs are kept)");
        return ExitCode::from(130);
    }
    if failed > 0 {
        ExitCode::from(4)
    } else if stopped > 0 {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    }
}
