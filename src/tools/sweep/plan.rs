//! The sweep file and its expansion into a run list.

use super::*;

// ---------------------------------------------------------------- the file

/// A sweep file.
#[derive(Debug, Deserialize)]
#[serde(rename = "Sweep", deny_unknown_fields)]
pub(super) struct SweepFile {
    #[serde(default)]
    pub(super) name: String,
    /// Base scene, relative to the sweep file.
    pub(super) base: String,
    /// How the runs are formed.
    pub(super) params: Combo,
    /// `path=value` overrides applied to every run, before the parameters.
    #[serde(default)]
    pub(super) set: Vec<String>,
    /// Experimental fragment list for the fidelity A, relative to the sweep file.
    #[serde(default)]
    pub(super) experiment: Option<String>,
    /// Which files each run keeps (`Final`, `Snapshots`, `All`); default `Final`.
    #[serde(default)]
    pub(super) keep: Option<crate::engine::sim::Keep>,
}

/// A node of the combination tree. The value lists hold any RON value; their
/// text is read from the CST, so serde only checks that they are values.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) enum Combo {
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

pub(super) fn seed_path() -> String {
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
pub(super) struct Vector {
    pub(super) values: Vec<f64>,
    pub(super) scalar: bool,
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
    pub(super) origin: String,
}

#[derive(Debug, Clone)]
pub(super) struct Cell {
    pub(super) text: String,
    /// Where the sweep file gives (or generates) this value.
    pub(super) origin: String,
}

/// A table of rows: the result of expanding one combination node.
pub(super) struct Table {
    pub(super) columns: Vec<Column>,
    pub(super) rows: Vec<Vec<Cell>>,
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
    pub(super) origins: Vec<String>,
}

/// An expanded sweep: every run, ready to validate and execute.
pub struct Plan {
    pub path: PathBuf,
    pub name: String,
    /// The base scene (joined to the sweep file's folder).
    pub base: PathBuf,
    pub(super) base_text: String,
    /// The sweep's `set` list.
    pub fixed: Vec<String>,
    pub experiment: Option<PathBuf>,
    pub columns: Vec<Column>,
    pub runs: Vec<Run>,
    /// SHA-256 over everything that decides the runs' results.
    pub hash: String,
    pub(super) locator: Locator,
    /// Which files each run keeps: not part of the hash (it decides no result).
    pub keep: crate::engine::sim::Keep,
}

/// The sweep file's text and trees, for locating issues and reading values.
pub(super) struct Ctx<'a> {
    pub(super) text: &'a str,
    pub(super) root: &'a Node,
    pub(super) loc: &'a Locator,
}

impl Ctx<'_> {
    /// The RON text of the value at `path`: a string holds RON text itself,
    /// anything else is taken as written.
    pub(super) fn value_text(&self, path: &str) -> Result<String, SceneIssue> {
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
                Err(m) => issues.push(loc.issue(&at, m.to_string())),
            },
        }
    }
    if let Some(t) = &table {
        for col in t.columns.iter().filter(|c| c.set) {
            match canonical(&col.name) {
                Err(m) => issues.push(loc.issue(&col.origin, m.to_string())),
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
        keep: file.keep.unwrap_or(crate::engine::sim::Keep::Final),
    })
}

/// A sweep's `set` or column name that is not a field path.
#[derive(Debug, thiserror::Error)]
#[error("`{path}` is not a field path: {source}")]
pub(super) struct NotAPath {
    path: String,
    source: ron_cst::PathError,
}

pub(super) fn canonical(p: &str) -> Result<String, NotAPath> {
    ron_cst::parse_path(p.trim())
        .map(|s| ron_cst::display_path(&s))
        .map_err(|source| NotAPath {
            path: p.trim().to_owned(),
            source,
        })
}

pub(super) fn capped(mut issues: Vec<SceneIssue>) -> SceneError {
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

pub(super) fn column(name: &str, set: bool, origin: String) -> Column {
    Column {
        name: name.trim().to_string(),
        set,
        origin,
    }
}

pub(super) fn expand(c: &Combo, p: &str, ctx: &Ctx) -> Result<Table, Vec<SceneIssue>> {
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
pub(super) fn format_values(v: &[f64], scalar: bool) -> String {
    if scalar {
        format!("{:?}", v[0])
    } else {
        let parts: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("({})", parts.join(", "))
    }
}

pub(super) fn make_runs(t: &Table, fixed: &[String]) -> Vec<Run> {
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
pub(super) fn short_name(path: &str) -> String {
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
pub(super) fn sanitise(s: &str) -> String {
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

pub(super) fn plan_hash(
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
