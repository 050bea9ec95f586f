//! Executing runs, the results table, the output folder.

use super::*;

// ---------------------------------------------------------------- running

/// What became of one run.
#[derive(Debug, Clone)]
pub(super) enum State {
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
pub(super) struct Row {
    pub(super) word: &'static str,
    pub(super) cells: Vec<String>,
}

impl Row {
    pub(super) fn of(doc: &Value) -> Row {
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

impl Row {
    /// A row from its cells as `Row::of` made them (sent between MPI ranks).
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(super) fn from_cells(cells: Vec<String>) -> Row {
        let word = match cells.first().map(String::as_str) {
            Some("completed") => "completed",
            Some("stopped") => "stopped",
            _ => "failed",
        };
        Row { word, cells }
    }
}

/// A summary's status word: `completed`, `stopped` (numerical guard) or `failed`.
pub(super) fn status_word(doc: &Value) -> &'static str {
    match doc["status"].as_str() {
        Some("completed") => "completed",
        Some(s) if s.starts_with("stopped") => "stopped",
        _ => "failed",
    }
}

/// The run's summary if it finished: written whole (atomically), parseable,
/// by this sweep, and completed or stopped on a guard. Anything else is redone.
pub(super) fn finished(dir: &Path, hash: &str) -> Option<Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let doc: Value = serde_json::from_str(&text).ok()?;
    doc["status"].as_str()?;
    if doc["sweep"]["hash"].as_str() != Some(hash) || status_word(&doc) == "failed" {
        return None;
    }
    Some(doc)
}

/// What trying to execute a run came to.
pub(super) enum Attempt {
    Ran(State),
    /// Stopped by SIGINT/SIGTERM.
    Interrupted,
    /// Another process holds the run's folder (a second sweep on the same --out).
    Busy,
    /// Another process finished it meanwhile.
    Elsewhere(State),
}

/// Files a sweep run writes besides the output system's.
const AFTER_RUN: [&str; 5] = [
    "summary.json",
    "fragments.csv",
    "analysis.json",
    "cumulative.png",
    "cumulative.svg",
];

/// Execute run `i` into `OUT/runs/<folder>`, holding the folder's lock.
/// Its files are flushed to disk once, through the lock file, just before
/// its summary is named (`crate::io::atomic::deferred`): a run is redone
/// whole unless that summary is there, so its other files need no flush of
/// their own.
pub(super) fn execute(plan: &Plan, i: usize, out: &Path) -> Attempt {
    let t0 = Instant::now();
    let dir = out.join("runs").join(&plan.runs[i].folder);
    let lock = match crate::io::run_dir::RunDir::claim(&dir) {
        Ok(Some(l)) => l,
        Ok(None) => return Attempt::Busy,
        Err(e) => return Attempt::Ran(State::Failed(e.to_string())),
    };
    // Another process may have finished it since the folders were scanned.
    if let Some(doc) = finished(&dir, &plan.hash) {
        return Attempt::Elsewhere(State::Done(Row::of(&doc)));
    }
    crate::io::atomic::deferred(lock.anchor(), || {
        // Whatever is here lacks a finished summary: a killed or failed attempt.
        if let Err(e) = lock.clear() {
            return Attempt::Ran(State::Failed(format!("cannot clear the run's folder: {e}")));
        }
        match run_in(plan, i, &dir, t0, &lock) {
            Some(state) => Attempt::Ran(state),
            None => Attempt::Interrupted,
        }
    })
}

/// The run itself, in its claimed and emptied folder. None: interrupted.
fn run_in(
    plan: &Plan,
    i: usize,
    dir: &Path,
    t0: Instant,
    lock: &crate::io::run_dir::RunDir,
) -> Option<State> {
    let run = &plan.runs[i];
    let dir = dir.to_path_buf();
    // Nothing a sweep keeps short of `all` reads the energy ledger (its
    // reports read the final state; energy.csv is an extra), and booking it
    // is ~7 % of an impact step. The ledger never feeds back into the
    // motion, so the run's results are the same bits either way. As an
    // override, so the summary's provenance and a checkpoint the run leaves
    // say so, and a sweep that sets the field itself keeps its value.
    let mut sets = run.sets.clone();
    if !plan.keep.extras() && !sets.iter().any(|s| s.starts_with("run.energy_ledger=")) {
        sets.push("run.energy_ledger=false".into());
    }
    let loaded = match crate::scene::load_str(&plan.base, &plan.base_text, &sets) {
        Ok(l) => l,
        Err(e) => return Some(State::Failed(e.to_string())),
    };
    let experiment = plan.experiment.clone().or_else(|| {
        loaded
            .scene
            .output
            .experiment
            .as_ref()
            .map(|e| crate::io::paths::scene_relative(&plan.base, e))
    });
    let mut sim = match Simulation::new(
        loaded,
        &RunOptions {
            out_dir: Some(dir.clone()),
            keep: plan.keep,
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
        Err(e @ SimError::Numerical { .. }) => {
            format!("stopped: {}", e.describe(&sim.res.walls.name))
        }
        Err(e) => format!("failed: {e}"),
    };
    let mut doc = crate::io::summary::summary(&mut sim, &status, 1);
    if let Some(exp) = &experiment {
        match crate::tools::analyze::analyze(&dir, Some(exp), None, plan.keep.extras()) {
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
    // The manifest lists the summary before it exists, so that the summary
    // stays the last file the run writes (the one flush covers the manifest).
    if let Err(e) = lock.record(
        &AFTER_RUN,
        &[("summary.json", text.len() as u64)],
        "finished",
    ) {
        return Some(State::Failed(e.to_string()));
    }
    if let Err(e) = crate::io::atomic::write_after_flush(
        &dir.join("summary.json"),
        text.as_bytes(),
        lock.anchor(),
    ) {
        return Some(State::Failed(e.to_string()));
    }
    Some(State::Done(Row::of(&doc)))
}

/// A CSV field: white space squeezed (multi-line values), quoted when it holds a comma or quote.
pub(super) fn csv_field(s: &str) -> String {
    let s = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

pub(super) fn json_cell(v: &Value) -> String {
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

/// `sweep.csv`: one row per run in index order, pending runs included; a
/// shard's table holds the shard's runs only.
pub(super) fn csv_text(plan: &Plan, states: &[State], shard: Option<Shard>) -> String {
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
        if shard.is_some_and(|sh| !sh.owns(run.index)) {
            continue;
        }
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
pub(super) struct Book {
    pub(super) states: Vec<State>,
    pub(super) written: Option<Instant>,
    /// `sweep.csv`, or the shard's own table.
    pub(super) file: PathBuf,
    pub(super) shard: Option<Shard>,
    /// `OUT/.sinter.lock`, opened before any run: the table's flushes go
    /// through it, so they report any write-back error of the sweep's.
    anchor: Option<std::fs::File>,
    /// The first flush that failed (sticky: a later flush need not see it again).
    pub(super) flush_failed: Option<String>,
}

impl Book {
    pub(super) fn new(states: Vec<State>, out: &Path, shard: Option<Shard>) -> Book {
        let name = shard.map_or_else(|| "sweep.csv".to_string(), |s| s.csv_name());
        // `open_out` made it. Where runs flush file by file (no deferral
        // there) the table needs no flush of the whole file system.
        let anchor = std::fs::OpenOptions::new()
            .write(true)
            .open(out.join(crate::io::run_dir::LOCK))
            .ok()
            .filter(crate::io::atomic::whole_flush_reliable);
        Book {
            states,
            written: None,
            file: out.join(name),
            shard,
            anchor,
            flush_failed: None,
        }
    }

    /// Rewrite the table (atomically) unless it was written under `CSV_EVERY` ago.
    pub(super) fn write(&mut self, plan: &Plan, force: bool) -> std::io::Result<()> {
        if !force && self.written.is_some_and(|t| t.elapsed() < CSV_EVERY) {
            return Ok(());
        }
        self.written = Some(Instant::now());
        // The runs' summaries reach the disk before a table that lists them
        // (a deferred run's summary is renamed after its one flush). A failed
        // flush is kept for `finish`; the table is written all the same.
        if let Some(a) = &self.anchor
            && let Err(e) = crate::io::atomic::flush_through(a)
            && self.flush_failed.is_none()
        {
            let dir = self.file.parent().unwrap_or(Path::new("."));
            self.flush_failed = Some(format!("flushing {}: {e}", dir.display()));
        }
        crate::io::output::atomic_write(
            &self.file,
            csv_text(plan, &self.states, self.shard).as_bytes(),
        )
    }
}

/// Check (and, when new, claim) the output folder. Err: (message, exit code).
pub(super) fn open_out(out: &Path, plan: &Plan) -> Result<(), (String, u8)> {
    if out.exists() && !out.is_dir() {
        return Err((
            format!(
                "error: --out {}: exists and is not a directory",
                out.display()
            ),
            2,
        ));
    }
    if let Err(e) = crate::io::paths::check_writable(out) {
        return Err((format!("error: --out {}: {e}", out.display()), 4));
    }
    let io = |e: std::io::Error| (format!("error: {}: {e}", out.display()), 4);
    // Several processes may start on one --out at once: one sets it up at a
    // time (the lock is the folder's; runs lock their own folders).
    std::fs::create_dir_all(out).map_err(io)?;
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(out.join(crate::io::run_dir::LOCK))
        .and_then(|f| f.lock().map(|()| f))
        .map_err(io)?;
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
    // The lock and a starting shard's write probe are not content.
    let holds_more = std::fs::read_dir(out).is_ok_and(|d| {
        d.flatten().any(|e| {
            let name = e.file_name();
            name != crate::io::run_dir::LOCK && !crate::io::paths::is_write_probe(&name)
        })
    });
    if holds_more {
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
    let r = crate::io::output::atomic_write(&record, text.as_bytes()).map_err(io);
    drop(lock);
    r
}

pub fn default_out(sweep: &Path) -> PathBuf {
    let stem = sweep
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    PathBuf::from("runs").join(stem)
}
