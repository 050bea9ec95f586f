//! A sweep's output folder as the reports read it: `sweep.csv` (through
//! `io::csv`), its parameter columns, each run's status, and `sweep.json`
//! for the title, the base scene and each run's overrides.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::{Csv, ReportError, input};
// Every column of `sweep.csv` after `index` and `folder` that is not one of
// these (docs/sweeps.md §6) is a parameter.
use crate::tools::sweep::RESULT_COLUMNS;

/// Numbers of a RON tuple `(a, b, …)` or a bare number, as sweep values are written.
pub fn parse_tuple(s: &str) -> Option<Vec<f64>> {
    let t = s.trim();
    let inner = match t.strip_prefix('(') {
        Some(rest) => rest.strip_suffix(')')?,
        None => t,
    };
    inner
        .split(',')
        .map(|p| p.trim())
        .filter(|p| !p.is_empty())
        .map(|p| p.parse::<f64>().ok())
        .collect()
}

// ---------------------------------------------------------------------------
// A sweep folder.

/// One run of a sweep, as `sweep.csv` lists it.
#[derive(Debug, Clone)]
pub struct SweepRun {
    pub index: usize,
    pub folder: String,
    /// Row position in the CSV.
    pub(super) row: usize,
    pub status: String,
    pub detail: String,
}

/// A run that is not in the statistics, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct LeftOut {
    pub index: usize,
    pub folder: String,
    pub status: String,
    pub reason: String,
}

#[derive(Debug, Clone)]
pub struct SweepDir {
    pub dir: PathBuf,
    pub csv: Csv,
    /// Column indices of the parameters, in file order.
    pub params: Vec<usize>,
    pub runs: Vec<SweepRun>,
    /// `sweep.json`, when present and readable.
    pub record: Option<Value>,
}

impl SweepDir {
    pub fn open(dir: &Path) -> Result<SweepDir, ReportError> {
        if !dir.is_dir() {
            return Err(input(
                dir,
                None,
                if dir.exists() {
                    "not a directory; give the output folder of `sinter sweep`"
                } else {
                    "no such directory; give the output folder of `sinter sweep`"
                },
            ));
        }
        let path = dir.join("sweep.csv");
        if !path.is_file() {
            return Err(input(
                &path,
                None,
                "not found; is this the output folder of `sinter sweep`?",
            ));
        }
        let csv = Csv::read(&path)?;
        let ci = csv.require("index")?;
        let cf = csv.require("folder")?;
        let cs = csv.require("status")?;
        let cd = csv.col("detail");
        let params = (0..csv.header.len())
            .filter(|&c| c != ci && c != cf && !RESULT_COLUMNS.contains(&csv.header[c].as_str()))
            .collect();
        let mut runs = Vec::with_capacity(csv.rows.len());
        for (row, (_, cells)) in csv.rows.iter().enumerate() {
            let index = csv.value::<usize>(row, ci, "a run index")?;
            runs.push(SweepRun {
                index,
                folder: cells[cf].clone(),
                row,
                status: cells[cs].trim().to_string(),
                detail: cd.map(|c| cells[c].clone()).unwrap_or_default(),
            });
        }
        // The record only helps (title, base scene); a broken one is not fatal.
        let record = std::fs::read_to_string(dir.join("sweep.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        Ok(SweepDir {
            dir: dir.to_path_buf(),
            csv,
            params,
            runs,
            record,
        })
    }

    pub fn name(&self) -> String {
        self.record
            .as_ref()
            .and_then(|r| r["name"].as_str())
            .filter(|s| !s.is_empty())
            .map_or_else(|| self.dir.display().to_string(), str::to_string)
    }

    pub(super) fn cell(&self, run: &SweepRun, col: usize) -> &str {
        &self.csv.rows[run.row].1[col]
    }

    pub(super) fn line(&self, run: &SweepRun) -> usize {
        self.csv.rows[run.row].0
    }

    /// The base scene, looked for as recorded (relative to where the sweep
    /// ran), then under each folder above the sweep folder, since sweeps
    /// usually live in the project's `runs/`.
    pub fn base_scene(&self) -> Option<PathBuf> {
        let base = PathBuf::from(self.record.as_ref()?["base"].as_str()?);
        if base.is_file() {
            return Some(base);
        }
        if base.is_absolute() {
            return None;
        }
        let dir = std::fs::canonicalize(&self.dir).ok()?;
        dir.ancestors().map(|a| a.join(&base)).find(|p| p.is_file())
    }

    /// The `--set` list of run `index` (fixed sets first), from `sweep.json`.
    pub(super) fn sets_of(&self, index: usize) -> Option<Vec<String>> {
        let list = self.record.as_ref()?["list"].as_array()?;
        let entry = list
            .iter()
            .find(|e| e["index"].as_u64() == Some(index as u64))?;
        entry["sets"]
            .as_array()?
            .iter()
            .map(|s| s.as_str().map(str::to_string))
            .collect()
    }

    pub(super) fn fixed_sets(&self) -> Vec<String> {
        self.record
            .as_ref()
            .and_then(|r| r["set"].as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    }

    pub(super) fn left_out(&self, run: &SweepRun, reason: impl Into<String>) -> LeftOut {
        LeftOut {
            index: run.index,
            folder: run.folder.clone(),
            status: run.status.clone(),
            reason: reason.into(),
        }
    }
}

/// Why a run's status keeps it out of the statistics: only runs that ran to
/// their end count — a `stopped` run hit a numerical guard, so its state is
/// the last good one, not an outcome.
pub(super) fn status_problem(run: &SweepRun) -> Option<String> {
    match run.status.as_str() {
        "completed" => None,
        "pending" => Some("not run yet".into()),
        "stopped" => Some(format!("stopped on a numerical guard: {}", run.detail)),
        "failed" => Some(format!("failed: {}", run.detail)),
        other => Some(format!("status `{other}` {}", run.detail)),
    }
}

/// Short display name of a parameter path: its last field (μ for the
/// friction coefficients), unless two parameters would share it.
pub(super) fn short_names(paths: &[String]) -> Vec<String> {
    let last = |p: &str| -> String {
        let l = p.rsplit('.').next().unwrap_or(p).to_string();
        match l.as_str() {
            "mu_s" => "μ_s".into(),
            "mu_r" => "μ_r".into(),
            "mu_t" => "μ_t".into(),
            _ => l,
        }
    };
    let shorts: Vec<String> = paths.iter().map(|p| last(p)).collect();
    paths
        .iter()
        .zip(&shorts)
        .map(|(p, s)| {
            if shorts.iter().filter(|t| *t == s).count() > 1 {
                p.clone()
            } else {
                s.clone()
            }
        })
        .collect()
}
