//! Every combination loaded and built before anything is written.

use super::*;

// ---------------------------------------------------------------- validation

/// What checking every combination found besides errors.
pub struct Checked {
    /// Distinct time-step warnings and how many runs have each.
    pub warnings: Vec<(String, usize)>,
}

pub(super) type Verdict = Result<(Vec<String>, Option<PathBuf>), SceneError>;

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
    pub(super) fn blame_fixed(&self, k: usize, e: &SceneError) -> SceneError {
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
    pub(super) fn ignored_columns(&self) -> Vec<SceneIssue> {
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
    pub(super) fn explain(&self, failed: &[usize], results: &[Verdict]) -> SceneError {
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
    pub(super) fn relocate(&self, i: &SceneIssue, set: &str) -> String {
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

pub(super) fn field_under(field: &str, path: &str) -> bool {
    let Ok(c) = canonical(path) else {
        return false;
    };
    field == c || field.starts_with(&format!("{c}.")) || field.starts_with(&format!("{c}["))
}

/// Load one combination and build its simulation (nothing written); its
/// time-step warnings and experiment file.
pub(super) fn check(base: &Path, text: &str, sets: &[String]) -> Verdict {
    let loaded = crate::scene::load_str(base, text, sets)?;
    let exp = loaded
        .scene
        .output
        .experiment
        .as_ref()
        .map(|e| crate::io::paths::scene_relative(base, e));
    let sim = Simulation::new(loaded, &RunOptions::default())?;
    Ok((sim.dt.warnings.clone(), exp))
}
