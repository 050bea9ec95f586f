//! `sinter report`: turn a sweep's results into the tables and figures of
//! Schwartz, Michel & Richardson (2013) — Table 1 (⟨A⟩ per impact point),
//! Table 2 (the 17 best runs), Fig. 7 (impact points shaded by ⟨A⟩) and
//! Fig. 5 (Brazilian-test tensile strength against plate speed).
//!
//! Everything is read from the sweep folder (`sweep.csv`, `sweep.json`, the
//! runs' `walls.csv`); the paper's numbers are embedded below, so a report
//! never depends on files outside the project. See docs/report.md.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::OnceLock;

use glam::DVec3;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

use crate::tools::plot::{AxisOpts, PlotError, Series, Style, plot_xy};
// Every column of `sweep.csv` after `index` and `folder` that is not one of
// these (docs/sweeps.md §6) is a parameter.
use crate::tools::sweep::RESULT_COLUMNS;

// ---------------------------------------------------------------------------
// Command line.

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    #[command(subcommand)]
    pub kind: ReportKind,
}

#[derive(clap::Subcommand, Debug)]
pub enum ReportKind {
    /// Impact sweep: ⟨A⟩ per impact point (Table 1), the 17 best runs (Table 2), Fig. 7.
    Impact {
        /// A sweep's output folder (holding sweep.csv).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set the paper's Table 1 and Table 2 beside ours, with a rank correlation.
        #[arg(long)]
        paper: bool,
    },
    /// Brazilian-disk sweep: peak plate force and tensile strength per plate speed and bond criterion (Fig. 5).
    Brazilian {
        /// A sweep's output folder (holding sweep.csv and runs/*/walls.csv).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Target diameter D [m] for σ_t = 2F/(πDL). Default: measured from the run's body file, else 28.34e-3.
        #[arg(long, value_name = "M")]
        diameter: Option<f64>,
        /// Target thickness L [m]. Default: measured from the run's body file, else 12.13e-3.
        #[arg(long, value_name = "M")]
        thickness: Option<f64>,
    },
}

pub fn main(args: &ReportArgs) -> ExitCode {
    let result = match &args.kind {
        ReportKind::Impact {
            sweep_dir,
            out,
            paper,
        } => impact(sweep_dir, *paper).and_then(|r| {
            let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
            write_impact(&r, &out).map(|files| (files, r.notes.clone()))
        }),
        ReportKind::Brazilian {
            sweep_dir,
            out,
            diameter,
            thickness,
        } => {
            let opts = BrazilianOpts {
                diameter: *diameter,
                thickness: *thickness,
            };
            brazilian(sweep_dir, &opts).and_then(|r| {
                let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
                write_brazilian(&r, &out).map(|files| (files, r.notes.clone()))
            })
        }
    };
    match result {
        Ok((files, notes)) => {
            for n in notes {
                eprintln!("note: {n}");
            }
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            eprintln!("wrote {}", names.join(", "));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

// ---------------------------------------------------------------------------
// Errors.

/// Why a report could not be made. Input problems name the file (and line).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("drawing {}: {source}", path.display())]
    Plot {
        path: PathBuf,
        #[source]
        source: PlotError,
    },
}

impl ReportError {
    /// The CLI's convention: 2 bad input, 4 I/O while writing.
    pub fn exit_code(&self) -> u8 {
        match self {
            ReportError::Input { .. } => 2,
            ReportError::Write { .. } | ReportError::Plot { .. } => 4,
        }
    }
}

fn input(path: &Path, line: Option<usize>, message: impl Into<String>) -> ReportError {
    ReportError::Input {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

// ---------------------------------------------------------------------------
// The paper's numbers.
//
// Provenance: Schwartz, Michel & Richardson (2013), "Numerically simulating
// impact disruptions of cohesive glass bead agglomerates using the soft-sphere
// discrete element method", Icarus 226, 67–76: Table 1 (28 impact points of
// the 3.07 mm, 78 m/s impact, ⟨A⟩ over 36 friction sets each, in the paper's
// order of increasing ⟨A⟩, left column then right) and Table 2 (the 17 best
// runs). Offsets in mm from the target's centre, as printed.

/// One row of the paper's Table 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPoint {
    pub x_mm: f64,
    pub y_mm: f64,
    pub mean_a: f64,
}

/// One row of the paper's Table 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperBest {
    pub x_mm: f64,
    pub y_mm: f64,
    pub mu_s: f64,
    pub mu_r: f64,
    pub mu_t: f64,
    pub largest: f64,
    pub a: f64,
}

const fn pp(x_mm: f64, y_mm: f64, mean_a: f64) -> PaperPoint {
    PaperPoint { x_mm, y_mm, mean_a }
}

#[allow(clippy::too_many_arguments)]
const fn pb(
    x_mm: f64,
    y_mm: f64,
    mu_s: f64,
    mu_r: f64,
    mu_t: f64,
    largest: f64,
    a: f64,
) -> PaperBest {
    PaperBest {
        x_mm,
        y_mm,
        mu_s,
        mu_r,
        mu_t,
        largest,
        a,
    }
}

/// The paper's Table 1, best first. The last eight share ⟨A⟩ = 0.714857
/// (targets left whole in every run).
pub const PAPER_TABLE1: [PaperPoint; 28] = [
    pp(0.506856, 3.54584, 0.110412),
    pp(4.04949, -0.611243, 0.111942),
    pp(-6.05097, -0.0956444, 0.113853),
    pp(0.906545, 3.16675, 0.11974),
    pp(5.57488, -5.02434, 0.123184),
    pp(-5.63123, 0.618798, 0.124316),
    pp(-6.75735, -2.75084, 0.131877),
    pp(-4.47548, 2.53149, 0.142),
    pp(-3.85291, 6.84779, 0.148301),
    pp(4.67133, -3.78316, 0.149337),
    pp(-5.10094, -3.11317, 0.150283),
    pp(4.4179, 5.21704, 0.158512),
    pp(4.00789, 7.96096, 0.167667),
    pp(7.24145, -6.76692, 0.168172),
    pp(-5.4794, -2.18385, 0.175271),
    pp(4.04424, -4.56093, 0.201764),
    pp(7.5203, 7.03134, 0.214827),
    pp(-6.40953, -8.23685, 0.229588),
    pp(-7.37184, -7.76246, 0.270061),
    pp(-0.721407, -5.98887, 0.286138),
    pp(-1.28281, 0.0986582, 0.714857),
    pp(1.51821, 1.8634, 0.714857),
    pp(2.65272, -0.337877, 0.714857),
    pp(3.58045, -0.630038, 0.714857),
    pp(3.6803, -2.13386, 0.714857),
    pp(3.77577, -2.17328, 0.714857),
    pp(-3.85397, 0.328069, 0.714857),
    pp(-0.347942, -4.32904, 0.714857),
];

/// The paper's Table 2, best first. Row 15 is printed as (4.47548, 2.53149),
/// a point that is not in Table 1; it is read here as Table 1's
/// (−4.47548, 2.53149) — a dropped minus sign — so that all 17 rows are
/// Table 1 points (PHYSICS note).
pub const PAPER_TABLE2: [PaperBest; 17] = [
    pb(-6.75735, -2.75084, 0.141, 0.1, 0.05, 0.511, 0.01460),
    pb(-6.75735, -2.75084, 0.14, 0.1, 0.02, 0.511, 0.01691),
    pb(-6.75735, -2.75084, 0.143, 0.1, 0.05, 0.511, 0.01740),
    pb(-6.75735, -2.75084, 0.141, 0.15, 0.02, 0.511, 0.01790),
    pb(-6.75735, -2.75084, 0.148, 0.2, 0.02, 0.533, 0.02200),
    pb(-5.4794, -2.18385, 0.145, 0.1, 0.02, 0.522, 0.02375),
    pb(-6.75735, -2.75084, 0.142, 0.1, 0.05, 0.489, 0.02694),
    pb(-5.4794, -2.18385, 0.144, 0.1, 0.02, 0.489, 0.02743),
    pb(-6.75735, -2.75084, 0.147, 0.2, 0.02, 0.489, 0.02843),
    pb(4.04949, -0.611243, 0.148, 0.1, 0.02, 0.522, 0.04031),
    pb(-4.47548, 2.53149, 0.145, 0.1, 0.02, 0.522, 0.04031),
    pb(-6.75735, -2.75084, 0.143, 0.1, 0.02, 0.544, 0.04573),
    pb(-6.75735, -2.75084, 0.145, 0.1, 0.02, 0.533, 0.05015),
    pb(-6.75735, -2.75084, 0.146, 0.1, 0.02, 0.544, 0.05042),
    pb(-4.47548, 2.53149, 0.147, 0.1, 0.02, 0.478, 0.05119),
    pb(-6.75735, -2.75084, 0.146, 0.15, 0.02, 0.567, 0.05346),
    pb(-6.75735, -2.75084, 0.147, 0.1, 0.02, 0.544, 0.05437),
];

/// Largest remnant of the first experiment (the paper's Table 2 caption).
pub const EXPERIMENT_LARGEST: f64 = 0.516;

/// Two impact points are the same if both offsets agree within this [m]:
/// the paper prints six significant figures, so 1 µm separates every pair.
pub const POINT_TOLERANCE: f64 = 1e-6;

/// Brazilian-test strength of the real targets (Machii & Nakamura 2011, as
/// quoted by the paper: "significant variance around about 0.5 MPa") [Pa].
pub const MEASURED_STRENGTH: f64 = 0.5e6;

/// Target size from docs/target.md (both built targets), used when the
/// body file cannot be read [m].
pub const DEFAULT_DIAMETER: f64 = 28.34e-3;
pub const DEFAULT_THICKNESS: f64 = 12.13e-3;

/// Index in [`PAPER_TABLE1`] of the point within [`POINT_TOLERANCE`] of (x, y) [m].
pub fn paper_point(x: f64, y: f64) -> Option<usize> {
    PAPER_TABLE1.iter().position(|p| {
        (p.x_mm * 1e-3 - x).abs() <= POINT_TOLERANCE && (p.y_mm * 1e-3 - y).abs() <= POINT_TOLERANCE
    })
}

/// 1-based rank range of Table 1 row `k`: tied ⟨A⟩ share the range.
fn paper_rank(k: usize) -> (usize, usize) {
    let a = PAPER_TABLE1[k].mean_a;
    let lo = PAPER_TABLE1.iter().filter(|p| p.mean_a < a).count() + 1;
    let hi = PAPER_TABLE1.iter().filter(|p| p.mean_a <= a).count();
    (lo, hi)
}

// ---------------------------------------------------------------------------
// CSV.

/// A CSV file read whole: header and rows, each row with its line number.
#[derive(Debug, Clone)]
pub struct Csv {
    pub path: PathBuf,
    pub header: Vec<String>,
    /// (1-based line where the record starts, fields).
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Csv {
    pub fn read(path: &Path) -> Result<Csv, ReportError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(input(path, None, "file not found"));
            }
            Err(e) => return Err(input(path, None, e.to_string())),
        };
        Csv::parse(path, &text)
    }

    /// RFC 4180 as `sinter sweep` writes it: quoted fields may hold commas
    /// and doubled quotes (`File(""a.ron"")`).
    pub fn parse(path: &Path, text: &str) -> Result<Csv, ReportError> {
        let mut records: Vec<(usize, Vec<String>)> = Vec::new();
        let (mut field, mut rec) = (String::new(), Vec::new());
        let (mut line, mut start, mut quoted, mut was_quoted) = (1usize, 1usize, false, false);
        let mut chars = text.chars().peekable();
        while let Some(c) = chars.next() {
            if quoted {
                match c {
                    '"' if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    '"' => quoted = false,
                    '\n' => {
                        line += 1;
                        field.push(c);
                    }
                    _ => field.push(c),
                }
                continue;
            }
            match c {
                '"' if field.is_empty() && !was_quoted => {
                    quoted = true;
                    was_quoted = true;
                }
                '"' => {
                    return Err(input(
                        path,
                        Some(line),
                        "a quote inside an unquoted field (a field holding quotes must be quoted as a whole)",
                    ));
                }
                ',' => {
                    rec.push(std::mem::take(&mut field));
                    was_quoted = false;
                }
                '\r' => {}
                '\n' => {
                    rec.push(std::mem::take(&mut field));
                    records.push((start, std::mem::take(&mut rec)));
                    was_quoted = false;
                    line += 1;
                    start = line;
                }
                _ if was_quoted => {
                    return Err(input(
                        path,
                        Some(line),
                        format!("text `{c}` after the closing quote of a field"),
                    ));
                }
                _ => field.push(c),
            }
        }
        if quoted {
            return Err(input(
                path,
                Some(start),
                "a quoted field is never closed (unterminated `\"`)",
            ));
        }
        if !field.is_empty() || !rec.is_empty() || was_quoted {
            rec.push(field);
            records.push((start, rec));
        }
        // Blank lines carry nothing; a file of them is treated as empty.
        records.retain(|(_, r)| !(r.len() == 1 && r[0].trim().is_empty()));
        let mut it = records.into_iter();
        let Some((_, header)) = it.next() else {
            return Err(input(path, None, "empty file: no header line"));
        };
        let header: Vec<String> = header.into_iter().map(|h| h.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (l, r) in it {
            if r.len() != header.len() {
                return Err(input(
                    path,
                    Some(l),
                    format!(
                        "{} fields, but the header has {} ({})",
                        r.len(),
                        header.len(),
                        header.join(", ")
                    ),
                ));
            }
            rows.push((l, r));
        }
        Ok(Csv {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    pub fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    pub fn require(&self, name: &str) -> Result<usize, ReportError> {
        self.col(name).ok_or_else(|| {
            input(
                &self.path,
                Some(1),
                format!("no column `{name}` (columns: {})", self.header.join(", ")),
            )
        })
    }

    /// Cell `c` of row `r` as a number; empty is `None`.
    pub fn number(&self, r: usize, c: usize) -> Result<Option<f64>, ReportError> {
        let (line, cells) = &self.rows[r];
        let v = cells[c].trim();
        if v.is_empty() {
            return Ok(None);
        }
        v.parse::<f64>().map(Some).map_err(|_| {
            input(
                &self.path,
                Some(*line),
                format!("`{}` = `{v}` is not a number", self.header[c]),
            )
        })
    }
}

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
    row: usize,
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
        for (row, (line, cells)) in csv.rows.iter().enumerate() {
            let index = cells[ci].trim().parse::<usize>().map_err(|_| {
                input(
                    &path,
                    Some(*line),
                    format!("`index` = `{}` is not a run index", cells[ci]),
                )
            })?;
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

    fn cell(&self, run: &SweepRun, col: usize) -> &str {
        &self.csv.rows[run.row].1[col]
    }

    fn line(&self, run: &SweepRun) -> usize {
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
    fn sets_of(&self, index: usize) -> Option<Vec<String>> {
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

    fn fixed_sets(&self) -> Vec<String> {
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

    fn left_out(&self, run: &SweepRun, reason: impl Into<String>) -> LeftOut {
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
fn status_problem(run: &SweepRun) -> Option<String> {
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
fn short_names(paths: &[String]) -> Vec<String> {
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

// ---------------------------------------------------------------------------
// Statistics.

pub fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Sample standard deviation (n − 1): the spread an ensemble of n runs
/// estimates. None below two values.
pub fn sample_sd(v: &[f64]) -> Option<f64> {
    if v.len() < 2 {
        return None;
    }
    let m = mean(v)?;
    let ss: f64 = v.iter().map(|x| (x - m) * (x - m)).sum();
    Some((ss / (v.len() - 1) as f64).sqrt())
}

/// 1-based ranks, ties sharing the mean of the ranks they span.
pub fn fractional_ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut ranks = vec![0.0; v.len()];
    let mut k = 0;
    while k < order.len() {
        let mut j = k;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[k]] {
            j += 1;
        }
        let r = (k + j) as f64 / 2.0 + 1.0;
        for &i in &order[k..=j] {
            ranks[i] = r;
        }
        k = j + 1;
    }
    ranks
}

/// Spearman's ρ: the Pearson correlation of the fractional ranks (exact with
/// ties). None for fewer than three pairs or when either side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let (ra, rb) = (fractional_ranks(a), fractional_ranks(b));
    let (ma, mb) = (mean(&ra)?, mean(&rb)?);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

// ---------------------------------------------------------------------------
// Formatting.

/// `v` to `sig` significant figures, trailing zeros dropped.
fn sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i64;
    let decimals = (sig as i64 - 1 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// Offset [m] as the paper prints it: mm, six significant figures.
fn mm(v: f64) -> String {
    sig(v * 1e3, 6)
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "—".into(), f)
}

fn pm(m: f64, s: Option<f64>, f: impl Fn(f64) -> String) -> String {
    match s {
        Some(s) => format!("{} ± {}", f(m), f(s)),
        None => f(m),
    }
}

fn md_table(header: &[String], rows: &[Vec<String>]) -> String {
    let esc = |s: &str| s.replace('|', "\\|");
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {} |",
        header
            .iter()
            .map(|h| esc(h))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        s,
        "|{}|",
        header.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} |",
            r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
        );
    }
    s
}

fn left_out_section(s: &mut String, left: &[LeftOut]) {
    if left.is_empty() {
        return;
    }
    let mut by_status: BTreeMap<&str, usize> = BTreeMap::new();
    for l in left {
        *by_status.entry(l.status.as_str()).or_default() += 1;
    }
    let counts: Vec<String> = by_status.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let _ = writeln!(
        s,
        "## Runs left out\n\n{} run(s) are not in the statistics above ({}):\n",
        left.len(),
        counts.join(", ")
    );
    let rows: Vec<Vec<String>> = left
        .iter()
        .map(|l| {
            let reason: String = l.reason.chars().take(160).collect();
            vec![
                l.index.to_string(),
                format!("`{}`", l.folder),
                l.status.clone(),
                reason,
            ]
        })
        .collect();
    s.push_str(&md_table(
        &[
            "index".into(),
            "folder".into(),
            "status".into(),
            "why".into(),
        ],
        &rows,
    ));
    s.push('\n');
}

fn ensure_out(out: &Path) -> Result<(), ReportError> {
    if out.exists() && !out.is_dir() {
        return Err(input(out, None, "--out exists and is not a directory"));
    }
    std::fs::create_dir_all(out).map_err(|source| ReportError::Write {
        path: out.to_path_buf(),
        source,
    })
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::io::output::atomic_write(path, bytes).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

// ---------------------------------------------------------------------------
// Impact sweeps.

/// ⟨A⟩ and friends at one impact point (a row of the Table 1 analogue).
#[derive(Debug, Clone, PartialEq)]
pub struct PointStats {
    /// Offsets [m] (the jitter centre when the aim was jittered).
    pub x: f64,
    pub y: f64,
    pub runs: usize,
    pub mean_a: f64,
    pub sd_a: Option<f64>,
    pub min_a: f64,
    pub mean_fragments: Option<f64>,
    pub mean_largest: Option<f64>,
    /// Fraction of runs that left the target in one piece.
    pub unbroken: f64,
    /// Row of [`PAPER_TABLE1`] at this point (with `--paper`).
    pub paper: Option<usize>,
}

/// One scored run.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredRun {
    pub index: usize,
    pub folder: String,
    /// Index into [`ImpactReport::points`].
    pub point: usize,
    /// Index into [`ImpactReport::sets`].
    pub set: usize,
    /// Values of every displayed parameter, as written in `sweep.csv`.
    pub values: Vec<String>,
    /// The drawn aim minus its centre [m], for a jittered aim.
    pub aim_jitter: Option<(f64, f64)>,
    pub a: f64,
    pub fragments: Option<f64>,
    pub largest: Option<f64>,
}

/// A friction set (every parameter but the aim): ⟨A⟩ over the impact points.
#[derive(Debug, Clone, PartialEq)]
pub struct SetStats {
    /// Values of [`ImpactReport::set_params`].
    pub key: Vec<String>,
    pub runs: usize,
    pub points: usize,
    /// Mean over points of the per-point mean A (points weigh equally even
    /// if ensembles differ in size), and its spread over points.
    pub mean_a: f64,
    pub sd_a: Option<f64>,
    /// Best per-point mean and its point.
    pub best_a: f64,
    pub best_point: usize,
    /// Mean over the set's runs of the fragment count and of M_lr/M_t.
    pub mean_fragments: Option<f64>,
    pub mean_largest: Option<f64>,
}

/// Runs at the same nominal configuration (point and friction set): a
/// chaos ensemble when they differ only by jitter or seed.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleStats {
    pub point: usize,
    pub set: usize,
    pub runs: usize,
    pub mean_a: f64,
    pub sd_a: Option<f64>,
    pub min_a: f64,
    pub max_a: f64,
    pub mean_fragments: Option<f64>,
    pub sd_fragments: Option<f64>,
    pub mean_largest: Option<f64>,
    pub sd_largest: Option<f64>,
    pub unbroken: f64,
}

#[derive(Debug, Clone)]
pub struct ImpactReport {
    pub name: String,
    pub dir: PathBuf,
    pub paper: bool,
    /// The column the points were read from.
    pub aim_column: String,
    /// Sorted by ⟨A⟩, best first.
    pub points: Vec<PointStats>,
    /// Parameter paths shown for each run (not the aim).
    pub run_params: Vec<String>,
    /// Parameter paths that make a friction set.
    pub set_params: Vec<String>,
    pub sets: Vec<SetStats>,
    /// All scored runs, best first.
    pub scored: Vec<ScoredRun>,
    pub ensembles: Vec<EnsembleStats>,
    pub left_out: Vec<LeftOut>,
    /// Spearman ρ of our ⟨A⟩ against the paper's over the matched points, and how many matched.
    pub spearman: Option<f64>,
    pub matched: usize,
    /// Top-layer beads of the target in the aim plane (x, y, r) [m], for Fig. 7.
    pub outline: Vec<(f64, f64, f64)>,
    pub notes: Vec<String>,
}

/// Number of best runs in Table 2.
pub const BEST_RUNS: usize = 17;

impl ImpactReport {
    /// The best `BEST_RUNS` runs.
    pub fn best(&self) -> &[ScoredRun] {
        &self.scored[..self.scored.len().min(BEST_RUNS)]
    }

    /// (count, point) of the impact point most of the best runs share.
    pub fn shared_best(&self) -> Option<(usize, usize)> {
        let mut count: BTreeMap<usize, usize> = BTreeMap::new();
        for r in self.best() {
            *count.entry(r.point).or_default() += 1;
        }
        // Ties go to the point of the better run, as the paper's square marks the best run's point.
        let order: Vec<usize> = self.best().iter().map(|r| r.point).collect();
        count
            .into_iter()
            .max_by(|a, b| {
                a.1.cmp(&b.1).then_with(|| {
                    let pa = order.iter().position(|&p| p == a.0);
                    let pb = order.iter().position(|&p| p == b.0);
                    pb.cmp(&pa)
                })
            })
            .map(|(p, n)| (n, p))
    }
}

/// How the impact point of a row is read.
enum AimSource {
    Tuple(usize),
    Pair(usize, usize),
}

fn find_aim(csv: &Csv) -> Result<(AimSource, String, Option<usize>), ReportError> {
    let p = "projectiles[0].aim";
    let drawn = csv.col(p);
    if let Some(c) = csv.col(&format!("{p}:centre")) {
        return Ok((AimSource::Tuple(c), format!("{p}:centre"), drawn));
    }
    if let Some(c) = drawn {
        return Ok((AimSource::Tuple(c), p.to_string(), None));
    }
    let either = |k: &str| {
        csv.col(&format!("{p}.{k}:centre"))
            .or_else(|| csv.col(&format!("{p}.{k}")))
    };
    if let (Some(a), Some(b)) = (either("0"), either("1")) {
        return Ok((
            AimSource::Pair(a, b),
            format!("{} and {}", csv.header[a], csv.header[b]),
            None,
        ));
    }
    Err(input(
        &csv.path,
        Some(1),
        format!(
            "no impact-point column: expected `{p}:centre`, `{p}` or `{p}.0` and `{p}.1` (columns: {})",
            csv.header.join(", ")
        ),
    ))
}

fn read_aim(csv: &Csv, row: usize, src: &AimSource) -> Result<(f64, f64), ReportError> {
    let (line, cells) = &csv.rows[row];
    match *src {
        AimSource::Tuple(c) => match parse_tuple(&cells[c]).as_deref() {
            Some(&[x, y]) if x.is_finite() && y.is_finite() => Ok((x, y)),
            _ => Err(input(
                &csv.path,
                Some(*line),
                format!(
                    "`{}` = `{}` is not an (X, Y) offset pair",
                    csv.header[c], cells[c]
                ),
            )),
        },
        AimSource::Pair(a, b) => {
            let x = csv.number(row, a)?;
            let y = csv.number(row, b)?;
            match (x, y) {
                (Some(x), Some(y)) => Ok((x, y)),
                _ => Err(input(
                    &csv.path,
                    Some(*line),
                    "an empty impact-point offset",
                )),
            }
        }
    }
}

/// Compute the impact report of sweep folder `dir`.
pub fn impact(dir: &Path, paper: bool) -> Result<ImpactReport, ReportError> {
    let sweep = SweepDir::open(dir)?;
    let csv = &sweep.csv;
    let ca = csv.require("fidelity_A")?;
    let cfrag = csv.require("fragments")?;
    let clr = csv.require("largest_remnant_fraction")?;
    let (aim, aim_column, aim_drawn) = find_aim(csv)?;

    let names: Vec<&str> = sweep
        .params
        .iter()
        .map(|&c| csv.header[c].as_str())
        .collect();
    let has_centre = |n: &str| names.contains(&format!("{n}:centre").as_str());
    let is_aim = |n: &str| n.starts_with("projectiles[0].aim");
    // Shown per run: every parameter but the aim; a jittered one as drawn.
    let run_cols: Vec<usize> = sweep
        .params
        .iter()
        .copied()
        .filter(|&c| {
            let n = csv.header[c].as_str();
            !is_aim(n) && !n.ends_with(":centre")
        })
        .collect();
    // A friction set is the nominal configuration: jitter centres instead of
    // draws, and no seed, so ensemble members fall into one set.
    let set_cols: Vec<usize> = sweep
        .params
        .iter()
        .copied()
        .filter(|&c| {
            let n = csv.header[c].as_str();
            !is_aim(n) && !has_centre(n) && n != "run.seed"
        })
        .collect();

    let mut left_out = Vec::new();
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut set_keys: Vec<Vec<String>> = Vec::new();
    let mut scored = Vec::new();
    for run in &sweep.runs {
        let (x, y) = read_aim(csv, run.row, &aim)?;
        let a = csv.number(run.row, ca)?;
        let fragments = csv.number(run.row, cfrag)?;
        let largest = csv.number(run.row, clr)?;
        if let Some(why) = status_problem(run) {
            left_out.push(sweep.left_out(run, why));
            continue;
        }
        let Some(a) = a else {
            left_out.push(sweep.left_out(
                run,
                "no fidelity_A (the sweep named no experiment, and its base scene none)",
            ));
            continue;
        };
        let point = match points.iter().position(|&(px, py)| px == x && py == y) {
            Some(k) => k,
            None => {
                points.push((x, y));
                points.len() - 1
            }
        };
        let key: Vec<String> = set_cols
            .iter()
            .map(|&c| sweep.cell(run, c).to_string())
            .collect();
        let set = match set_keys.iter().position(|k| *k == key) {
            Some(k) => k,
            None => {
                set_keys.push(key);
                set_keys.len() - 1
            }
        };
        let aim_jitter = match aim_drawn {
            Some(c) => match parse_tuple(sweep.cell(run, c)).as_deref() {
                Some(&[dx, dy]) => Some((dx - x, dy - y)),
                _ => {
                    return Err(input(
                        &csv.path,
                        Some(sweep.line(run)),
                        format!(
                            "`{}` = `{}` is not an (X, Y) offset pair",
                            csv.header[c],
                            sweep.cell(run, c)
                        ),
                    ));
                }
            },
            None => None,
        };
        scored.push(ScoredRun {
            index: run.index,
            folder: run.folder.clone(),
            point,
            set,
            values: run_cols
                .iter()
                .map(|&c| sweep.cell(run, c).to_string())
                .collect(),
            aim_jitter,
            a,
            fragments,
            largest,
        });
    }
    if scored.is_empty() {
        return Err(input(
            &csv.path,
            None,
            format!(
                "no run has a fidelity A to report ({} runs, {} left out: {})",
                sweep.runs.len(),
                left_out.len(),
                left_out
                    .iter()
                    .take(3)
                    .map(|l| format!("run {} {}", l.index, l.reason))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
    }

    let unbroken =
        |r: &ScoredRun| r.fragments == Some(1.0) || r.largest.is_some_and(|l| l >= 1.0 - 1e-9);
    let stats_of = |rs: &[&ScoredRun]| {
        let a: Vec<f64> = rs.iter().map(|r| r.a).collect();
        let fr: Vec<f64> = rs.iter().filter_map(|r| r.fragments).collect();
        let lr: Vec<f64> = rs.iter().filter_map(|r| r.largest).collect();
        (
            a,
            fr,
            lr,
            rs.iter().filter(|r| unbroken(r)).count() as f64 / rs.len() as f64,
        )
    };

    // Table 1 analogue.
    let mut point_stats: Vec<PointStats> = points
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| {
            let rs: Vec<&ScoredRun> = scored.iter().filter(|r| r.point == k).collect();
            let (a, fr, lr, ub) = stats_of(&rs);
            PointStats {
                x,
                y,
                runs: rs.len(),
                mean_a: mean(&a).unwrap_or(f64::NAN),
                sd_a: sample_sd(&a),
                min_a: a.iter().copied().fold(f64::INFINITY, f64::min),
                mean_fragments: mean(&fr),
                mean_largest: mean(&lr),
                unbroken: ub,
                paper: if paper { paper_point(x, y) } else { None },
            }
        })
        .collect();
    // Sort points by ⟨A⟩ and renumber the runs' point indices to match.
    let mut order: Vec<usize> = (0..point_stats.len()).collect();
    order.sort_by(|&i, &j| {
        point_stats[i]
            .mean_a
            .total_cmp(&point_stats[j].mean_a)
            .then(i.cmp(&j))
    });
    let mut new_index = vec![0; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    point_stats = order.iter().map(|&k| point_stats[k].clone()).collect();
    for r in &mut scored {
        r.point = new_index[r.point];
    }
    scored.sort_by(|p, q| p.a.total_cmp(&q.a).then(p.index.cmp(&q.index)));

    // Friction sets: per-point means first, then over points.
    let mut sets: Vec<SetStats> = set_keys
        .iter()
        .enumerate()
        .map(|(s, key)| {
            let in_set: Vec<&ScoredRun> = scored.iter().filter(|r| r.set == s).collect();
            let mut per_point: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for r in &in_set {
                per_point.entry(r.point).or_default().push(r.a);
            }
            let means: Vec<(usize, f64)> = per_point
                .iter()
                .map(|(&p, v)| (p, mean(v).unwrap_or(f64::NAN)))
                .collect();
            let m: Vec<f64> = means.iter().map(|x| x.1).collect();
            let (best_point, best_a) = means
                .iter()
                .copied()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN));
            SetStats {
                key: key.clone(),
                runs: in_set.len(),
                points: means.len(),
                mean_a: mean(&m).unwrap_or(f64::NAN),
                sd_a: sample_sd(&m),
                best_a,
                best_point,
                mean_fragments: mean(
                    &in_set
                        .iter()
                        .filter_map(|r| r.fragments)
                        .collect::<Vec<_>>(),
                ),
                mean_largest: mean(&in_set.iter().filter_map(|r| r.largest).collect::<Vec<_>>()),
            }
        })
        .collect();
    let mut set_order: Vec<usize> = (0..sets.len()).collect();
    set_order.sort_by(|&i, &j| sets[i].mean_a.total_cmp(&sets[j].mean_a).then(i.cmp(&j)));
    let mut set_new = vec![0; set_order.len()];
    for (new, &old) in set_order.iter().enumerate() {
        set_new[old] = new;
    }
    sets = set_order.iter().map(|&k| sets[k].clone()).collect();
    for r in &mut scored {
        r.set = set_new[r.set];
    }

    // Ensembles: same point, same set.
    let mut groups: BTreeMap<(usize, usize), Vec<&ScoredRun>> = BTreeMap::new();
    for r in &scored {
        groups.entry((r.point, r.set)).or_default().push(r);
    }
    let mut ensembles: Vec<EnsembleStats> = Vec::new();
    if groups.values().any(|g| g.len() > 1) {
        for (&(point, set), rs) in &groups {
            let (a, fr, lr, ub) = stats_of(rs);
            ensembles.push(EnsembleStats {
                point,
                set,
                runs: rs.len(),
                mean_a: mean(&a).unwrap_or(f64::NAN),
                sd_a: sample_sd(&a),
                min_a: a.iter().copied().fold(f64::INFINITY, f64::min),
                max_a: a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                mean_fragments: mean(&fr),
                sd_fragments: sample_sd(&fr),
                mean_largest: mean(&lr),
                sd_largest: sample_sd(&lr),
                unbroken: ub,
            });
        }
        ensembles.sort_by(|p, q| p.mean_a.total_cmp(&q.mean_a));
    }

    let matched: Vec<&PointStats> = point_stats.iter().filter(|p| p.paper.is_some()).collect();
    let ours: Vec<f64> = matched.iter().map(|p| p.mean_a).collect();
    let theirs: Vec<f64> = matched
        .iter()
        .filter_map(|p| p.paper.map(|k| PAPER_TABLE1[k].mean_a))
        .collect();
    let spearman_rho = if paper {
        spearman(&ours, &theirs)
    } else {
        None
    };
    let matched = matched.len();

    let mut notes = Vec::new();
    let outline = match top_layer_outline(&sweep) {
        Ok(o) => o,
        Err(e) => {
            notes.push(format!("Fig. 7 is drawn without the target outline: {e}"));
            Vec::new()
        }
    };
    if paper && matched < point_stats.len() {
        notes.push(format!(
            "{} of {} impact points are not in the paper's Table 1 (within {} m)",
            point_stats.len() - matched,
            point_stats.len(),
            POINT_TOLERANCE
        ));
    }

    Ok(ImpactReport {
        name: sweep.name(),
        dir: dir.to_path_buf(),
        paper,
        aim_column,
        points: point_stats,
        run_params: run_cols.iter().map(|&c| csv.header[c].clone()).collect(),
        set_params: set_cols.iter().map(|&c| csv.header[c].clone()).collect(),
        sets,
        scored,
        ensembles,
        left_out,
        spearman: spearman_rho,
        matched,
        outline,
        notes,
    })
}

/// The target's top-layer beads as the projectile sees them: projected on
/// the aim plane, offsets from the centre of mass, as scene/build.rs aims.
fn top_layer_outline(sweep: &SweepDir) -> Result<Vec<(f64, f64, f64)>, String> {
    let base = sweep
        .base_scene()
        .ok_or("the sweep's base scene (sweep.json `base`) was not found")?;
    let loaded = crate::scene::load(&base, &sweep.fixed_sets()).map_err(|e| e.to_string())?;
    let pr = loaded
        .scene
        .projectiles
        .first()
        .ok_or("the base scene has no projectile")?;
    let bi = loaded
        .built
        .body_names
        .iter()
        .position(|n| *n == pr.target)
        .ok_or("the projectile's target body is not in the scene")?;
    let members: Vec<_> = loaded
        .built
        .particles
        .iter()
        .filter(|q| q.body == bi as u32 && !q.projectile)
        .collect();
    if members.is_empty() {
        return Err("the target body has no particles".into());
    }
    let pos: Vec<DVec3> = members.iter().map(|q| q.position).collect();
    let ms: Vec<f64> = members.iter().map(|q| q.mass).collect();
    let c = crate::engine::geom::centre_of_mass(&pos, &ms);
    // The aim frame of scene/build.rs, so offsets line up with the beads.
    let (ex, ey, d) = crate::engine::geom::aim_frame(pr.direction, pr.x_axis);
    let height = |p: DVec3| -(p - c).dot(d);
    let top = pos
        .iter()
        .map(|&p| height(p))
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(members
        .iter()
        .filter(|q| height(q.position) >= top - q.radius)
        .map(|q| {
            let r = q.position - c;
            (r.dot(ex), r.dot(ey), q.radius)
        })
        .collect())
}

fn point_label(p: &PointStats) -> String {
    format!("({}, {})", mm(p.x), mm(p.y))
}

fn paper_rank_text(k: usize) -> String {
    match paper_rank(k) {
        (lo, hi) if lo == hi => lo.to_string(),
        (lo, hi) => format!("{lo}–{hi}"),
    }
}

/// `report.md` of an impact sweep.
pub fn impact_markdown(r: &ImpactReport) -> String {
    let mut s = String::new();
    let scored = r.scored.len();
    let _ = writeln!(s, "# Impact sweep report: {}\n", r.name);
    let _ = writeln!(
        s,
        "Sweep folder `{}`: {} runs, {} scored, {} left out; {} impact points (from `{}`), {} friction set(s).\n",
        r.dir.display(),
        scored + r.left_out.len(),
        scored,
        r.left_out.len(),
        r.points.len(),
        r.aim_column,
        r.sets.len()
    );
    let _ = writeln!(
        s,
        "A is the fidelity parameter (Eq. 6: area between the simulated and experimental cumulative mass distributions; lower is better). σ is the sample standard deviation (n − 1). Offsets X, Y are in mm from the target's centre of mass in the aim plane.\n"
    );

    // Table 1.
    let _ = writeln!(
        s,
        "## Table 1 analogue: ⟨A⟩ per impact point\n\nSorted by ⟨A⟩, best first (the paper's Table 1; shading of `fig7.png`). *unbroken* is the fraction of runs that left the target in one piece.\n"
    );
    let mut head: Vec<String> = [
        "rank",
        "X (mm)",
        "Y (mm)",
        "runs",
        "⟨A⟩",
        "σ_A",
        "min A",
        "fragments",
        "M_lr/M_t",
        "unbroken",
    ]
    .map(String::from)
    .to_vec();
    if r.paper {
        head.extend(["paper ⟨A⟩".to_string(), "paper rank".to_string()]);
    }
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut row = vec![
                (k + 1).to_string(),
                mm(p.x),
                mm(p.y),
                p.runs.to_string(),
                format!("{:.4}", p.mean_a),
                opt(p.sd_a, |v| format!("{v:.4}")),
                format!("{:.4}", p.min_a),
                opt(p.mean_fragments, |v| format!("{v:.1}")),
                opt(p.mean_largest, |v| format!("{v:.3}")),
                format!("{:.2}", p.unbroken),
            ];
            if r.paper {
                match p.paper {
                    Some(i) => {
                        row.push(format!("{}", PAPER_TABLE1[i].mean_a));
                        row.push(paper_rank_text(i));
                    }
                    None => row.extend(["not in Table 1".to_string(), "—".to_string()]),
                }
            }
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');
    if r.paper {
        let _ = writeln!(
            s,
            "{} of {} points match a Table 1 point (within {} µm per offset). Spearman rank correlation of our ⟨A⟩ with the paper's over the matched points: {}{}.\n",
            r.matched,
            r.points.len(),
            POINT_TOLERANCE * 1e6,
            opt(r.spearman, |v| format!("ρ = {v:.3}")),
            if r.spearman.is_none() {
                " (needs ≥ 3 matched points with varying ⟨A⟩)"
            } else {
                " (ties share ranks; ρ = 1 would mean the same ordering)"
            }
        );
    }

    // Table 2.
    let best = r.best();
    let shorts = short_names(&r.run_params);
    let jittered = best.iter().any(|b| b.aim_jitter.is_some());
    let _ = writeln!(
        s,
        "## Table 2 analogue: the {} best runs\n\nOrdered by A.{}\n",
        best.len(),
        if r.paper {
            format!(
                " Right of ‖: the paper's Table 2 row of the same rank (its largest remnant in the experiment: {EXPERIMENT_LARGEST}). The paper's row 15 prints (4.47548, 2.53149), not a Table 1 point; it is read as (−4.47548, 2.53149)."
            )
        } else {
            String::new()
        }
    );
    let mut head: Vec<String> = vec!["#".into(), "run".into(), "X (mm)".into(), "Y (mm)".into()];
    if jittered {
        head.push("aim − centre (nm)".into());
    }
    head.extend(shorts.iter().cloned());
    head.extend(["A".into(), "fragments".into(), "M_lr/M_t".into()]);
    if r.paper {
        head.extend(["‖ X (mm)", "Y (mm)", "μ_s", "μ_r", "μ_t", "M_lr/M_t", "A"].map(String::from));
    }
    // With --paper, all 17 of the paper's rows are shown even when we have fewer runs.
    let n_rows = if r.paper {
        best.len().max(BEST_RUNS)
    } else {
        best.len()
    };
    let ours_width = head.len() - if r.paper { 7 } else { 0 };
    let rows: Vec<Vec<String>> = (0..n_rows)
        .map(|k| {
            let mut row = match best.get(k) {
                Some(b) => {
                    let p = &r.points[b.point];
                    let mut row = vec![(k + 1).to_string(), b.index.to_string(), mm(p.x), mm(p.y)];
                    if jittered {
                        row.push(match b.aim_jitter {
                            Some((dx, dy)) => {
                                format!("({}, {})", sig(dx * 1e9, 3), sig(dy * 1e9, 3))
                            }
                            None => "—".into(),
                        });
                    }
                    row.extend(b.values.iter().cloned());
                    row.extend([
                        format!("{:.5}", b.a),
                        opt(b.fragments, |v| format!("{v}")),
                        opt(b.largest, |v| format!("{v:.3}")),
                    ]);
                    row
                }
                None => {
                    let mut row = vec![(k + 1).to_string()];
                    row.resize(ours_width, String::new());
                    row
                }
            };
            if let Some(q) = PAPER_TABLE2.get(k).filter(|_| r.paper) {
                row.extend([
                    format!("‖ {}", q.x_mm),
                    q.y_mm.to_string(),
                    q.mu_s.to_string(),
                    q.mu_r.to_string(),
                    q.mu_t.to_string(),
                    q.largest.to_string(),
                    format!("{:.5}", q.a),
                ]);
            } else if r.paper {
                row.resize(ours_width + 7, String::new());
            }
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');
    if let Some((n, p)) = r.shared_best() {
        let _ = write!(
            s,
            "{n} of our best {} runs share one impact point, {} (rank {} in our Table 1).",
            best.len(),
            point_label(&r.points[p]),
            p + 1
        );
        if r.paper {
            let (pn, px, py) = paper_shared_best();
            let _ = write!(s, " The paper: {pn} of {BEST_RUNS} at ({px}, {py}).");
        }
        s.push_str("\n\n");
    }

    // Friction sets.
    let _ = writeln!(
        s,
        "## ⟨A⟩ per friction set\n\nA friction set is one combination of the non-aim parameters (jittered ones by their centre; `run.seed` left out). ⟨A⟩ is the mean over impact points of each point's mean A; σ its spread over points; fragments and M_lr/M_t are means over the set's runs.\n"
    );
    let set_shorts = short_names(&r.set_params);
    let mut head: Vec<String> = vec!["#".into()];
    head.extend(set_shorts.iter().cloned());
    head.extend(
        [
            "points",
            "runs",
            "⟨A⟩",
            "σ over points",
            "fragments",
            "M_lr/M_t",
            "best point",
            "its ⟨A⟩",
        ]
        .map(String::from),
    );
    let rows: Vec<Vec<String>> = r
        .sets
        .iter()
        .enumerate()
        .map(|(k, st)| {
            let mut row = vec![(k + 1).to_string()];
            row.extend(st.key.iter().cloned());
            row.extend([
                st.points.to_string(),
                st.runs.to_string(),
                format!("{:.4}", st.mean_a),
                opt(st.sd_a, |v| format!("{v:.4}")),
                opt(st.mean_fragments, |v| format!("{v:.1}")),
                opt(st.mean_largest, |v| format!("{v:.3}")),
                point_label(&r.points[st.best_point]),
                format!("{:.4}", st.best_a),
            ]);
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');

    // Ensembles.
    if !r.ensembles.is_empty() {
        let _ = writeln!(
            s,
            "## Chaos ensembles\n\nRuns with the same nominal impact point and friction set, differing only by jitter or seed: ⟨A⟩ ± σ is the spread that chaos alone produces (docs/physics.md §6).\n"
        );
        let mut head: Vec<String> = vec!["X (mm)".into(), "Y (mm)".into()];
        head.extend(set_shorts.iter().cloned());
        head.extend(
            [
                "runs",
                "⟨A⟩ ± σ",
                "min A",
                "max A",
                "fragments ± σ",
                "M_lr/M_t ± σ",
                "unbroken",
            ]
            .map(String::from),
        );
        let rows: Vec<Vec<String>> = r
            .ensembles
            .iter()
            .map(|e| {
                let p = &r.points[e.point];
                let mut row = vec![mm(p.x), mm(p.y)];
                row.extend(r.sets[e.set].key.iter().cloned());
                row.extend([
                    e.runs.to_string(),
                    pm(e.mean_a, e.sd_a, |v| format!("{v:.4}")),
                    format!("{:.4}", e.min_a),
                    format!("{:.4}", e.max_a),
                    e.mean_fragments.map_or("—".into(), |m| {
                        pm(m, e.sd_fragments, |v| format!("{v:.1}"))
                    }),
                    e.mean_largest
                        .map_or("—".into(), |m| pm(m, e.sd_largest, |v| format!("{v:.3}"))),
                    format!("{:.2}", e.unbroken),
                ]);
                row
            })
            .collect();
        s.push_str(&md_table(&head, &rows));
        s.push('\n');
    }

    let _ = writeln!(
        s,
        "## Figure\n\n`fig7.png` (and `.svg`): the impact points in the aim plane, shaded by ⟨A⟩ from light (best) to dark (worst), like the paper's Fig. 7; numbers are the ranks above, the square marks the point most of the best runs share{}.\n",
        if r.outline.is_empty() {
            ""
        } else {
            "; circles are the target's top-layer beads"
        }
    );
    left_out_section(&mut s, &r.left_out);
    for n in &r.notes {
        let _ = writeln!(s, "Note: {n}.\n");
    }
    s
}

/// (count, X mm, Y mm) of the point most of the paper's Table 2 shares.
fn paper_shared_best() -> (usize, f64, f64) {
    let mut best = (0, 0.0, 0.0);
    for p in &PAPER_TABLE2 {
        let n = PAPER_TABLE2
            .iter()
            .filter(|q| q.x_mm == p.x_mm && q.y_mm == p.y_mm)
            .count();
        if n > best.0 {
            best = (n, p.x_mm, p.y_mm);
        }
    }
    best
}

/// Write `report.md` and `fig7.png`/`.svg` into `out`; returns the files written.
pub fn write_impact(r: &ImpactReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    ensure_out(out)?;
    let md = out.join("report.md");
    write_file(&md, impact_markdown(r).as_bytes())?;
    let stem = out.join("fig7");
    let marked = r.shared_best().map(|(_, p)| p).unwrap_or(0);
    write_custom_figure(&stem, &Fig7 { report: r, marked })?;
    Ok(vec![
        md,
        stem.with_extension("png"),
        stem.with_extension("svg"),
    ])
}

// ---------------------------------------------------------------------------
// Brazilian sweeps.

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BrazilianOpts {
    /// Override D [m].
    pub diameter: Option<f64>,
    /// Override L [m].
    pub thickness: Option<f64>,
}

/// F_end / F_max above which a run is flagged as possibly not failed.
const UNFAILED_RATIO: f64 = 0.9;

/// Tensile strength of a Brazilian disk test, σ_t = 2F/(πDL) [Pa].
pub fn tensile_strength(f_max: f64, diameter: f64, thickness: f64) -> f64 {
    2.0 * f_max / (std::f64::consts::PI * diameter * thickness)
}

/// One squeezed target.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateRun {
    pub index: usize,
    pub folder: String,
    /// Closing speed of the plates [m/s].
    pub speed: f64,
    pub criterion: String,
    /// Peak normal force on the top plate [N].
    pub f_max: f64,
    /// Peak normal force on the bottom plate [N] (the check: the same peak,
    /// plus the target's weight under gravity).
    pub f_max_bottom: f64,
    /// Closing of the plates at the top plate's peak [m].
    pub disp_at_f_max: f64,
    /// Force at the last logged row over the peak: well below 1 once the target has failed.
    pub f_end_over_max: f64,
    pub diameter: f64,
    pub thickness: f64,
    pub sigma_t: f64,
    /// (closing [m], top force [N]) per logged row.
    pub curve: Vec<(f64, f64)>,
    /// Broken bonds by failure mode (`bonds_broken.csv`), when the run wrote it.
    pub breaks: Option<Vec<(String, usize)>>,
}

/// Runs at one plate speed with one bond criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateGroup {
    pub speed: f64,
    pub criterion: String,
    pub runs: usize,
    pub f_mean: f64,
    pub f_sd: Option<f64>,
    pub sigma_mean: f64,
    pub sigma_sd: Option<f64>,
    pub disp_mean: f64,
    pub disp_sd: Option<f64>,
}

#[derive(Debug, Clone)]
pub struct BrazilianReport {
    pub name: String,
    pub dir: PathBuf,
    pub runs: Vec<PlateRun>,
    /// Sorted by speed, then criterion.
    pub groups: Vec<PlateGroup>,
    pub left_out: Vec<LeftOut>,
    /// Where D and L came from, one line per source.
    pub dims: Vec<String>,
    pub notes: Vec<String>,
}

/// The tensile criterion a body file stands for: the project's two built
/// targets by name, anything else by its file name.
fn criterion_of(source: &str) -> String {
    let file = source
        .trim()
        .strip_prefix("File(")
        .and_then(|r| r.strip_suffix(')'))
        .map(|r| r.trim().trim_matches('"'))
        .unwrap_or(source.trim());
    let name = Path::new(file)
        .file_name()
        .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned());
    match name.as_str() {
        "target.body.ron" => "strain".into(),
        "target_stress.body.ron" => "stress".into(),
        _ => name,
    }
}

/// One step of `walls.csv`: time, then (force, point, normal) of the two plates.
type StepWalls = (f64, Option<WallRow>, Option<WallRow>);
type WallRow = (DVec3, DVec3, DVec3);

/// The force and closing history of one run's `walls.csv`.
pub struct WallHistory {
    /// (time, closing [m], |F_top · n_top|, |F_bottom · n_bottom|).
    pub rows: Vec<(f64, f64, f64, f64)>,
}

impl WallHistory {
    pub fn read(path: &Path) -> Result<WallHistory, ReportError> {
        let csv = Csv::read(path)?;
        let cols: Vec<usize> = [
            "time", "step", "wall", "fx", "fy", "fz", "px", "py", "pz", "nx", "ny", "nz",
        ]
        .iter()
        .map(|c| csv.require(c))
        .collect::<Result<_, _>>()?;
        let vec3 = |r: usize, k: usize| -> Result<DVec3, ReportError> {
            let mut v = [0.0; 3];
            for (j, slot) in v.iter_mut().enumerate() {
                *slot = csv.number(r, cols[k + j])?.ok_or_else(|| {
                    input(
                        path,
                        Some(csv.rows[r].0),
                        format!("empty `{}`", csv.header[cols[k + j]]),
                    )
                })?;
            }
            Ok(DVec3::from_array(v))
        };
        // Rows of one logged step share `step`; pair the plates by it.
        let mut steps: BTreeMap<u64, StepWalls> = BTreeMap::new();
        let mut names: Vec<String> = Vec::new();
        for r in 0..csv.rows.len() {
            let (line, cells) = &csv.rows[r];
            let step: u64 = cells[cols[1]].trim().parse().map_err(|_| {
                input(
                    path,
                    Some(*line),
                    format!("`step` = `{}` is not a step number", cells[cols[1]]),
                )
            })?;
            let time = csv
                .number(r, cols[0])?
                .ok_or_else(|| input(path, Some(*line), "empty `time`"))?;
            let wall = cells[cols[2]].trim().to_string();
            let f = vec3(r, 3)?;
            let p = vec3(r, 6)?;
            let n = vec3(r, 9)?;
            let entry = steps.entry(step).or_insert((time, None, None));
            match wall.as_str() {
                "top" => entry.1 = Some((f, p, n)),
                "bottom" => entry.2 = Some((f, p, n)),
                _ => {}
            }
            if !names.contains(&wall) {
                names.push(wall);
            }
        }
        for w in ["top", "bottom"] {
            if !names.iter().any(|n| n == w) {
                return Err(input(
                    path,
                    None,
                    format!(
                        "no wall named `{w}` (walls: {}); the Brazilian report needs plates `top` and `bottom`",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            }
        }
        let mut rows = Vec::new();
        let mut gap0: Option<f64> = None;
        for (time, top, bottom) in steps.into_values() {
            let (Some((ft, pt, nt)), Some((fb, pb, nb))) = (top, bottom) else {
                continue;
            };
            // The plates close along the bottom plate's normal (pointing at the top plate).
            let gap = (pt - pb).dot(nb.normalize_or_zero());
            let g0 = *gap0.get_or_insert(gap);
            rows.push((
                time,
                g0 - gap,
                ft.dot(nt.normalize_or_zero()).abs(),
                fb.dot(nb.normalize_or_zero()).abs(),
            ));
        }
        if rows.is_empty() {
            return Err(input(
                path,
                None,
                "no logged step has both plates; is the run started?",
            ));
        }
        Ok(WallHistory { rows })
    }
}

/// Broken bonds per failure mode; whether bonds failed in tension or in
/// shear is what tells the two tensile criteria apart (or shows they never
/// came into play).
fn break_modes(path: &Path) -> Result<Option<Vec<(String, usize)>>, ReportError> {
    if !path.exists() {
        return Ok(None);
    }
    let csv = Csv::read(path)?;
    let c = csv.require("mode")?;
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for (_, cells) in &csv.rows {
        *counts.entry(cells[c].trim().to_lowercase()).or_default() += 1;
    }
    Ok(Some(counts.into_iter().collect()))
}

/// D and L of a run's target: the body file's caliper size, exactly as
/// `sinter build-target` reports it (`build_target::properties`).
struct Dims {
    diameter: f64,
    thickness: f64,
    source: String,
}

fn body_dims(sweep: &SweepDir, index: usize) -> Result<Dims, String> {
    let base = sweep
        .base_scene()
        .ok_or("the sweep's base scene (sweep.json `base`) was not found")?;
    let sets = sweep
        .sets_of(index)
        .ok_or("sweep.json does not list this run's overrides")?;
    let loaded = crate::scene::load(&base, &sets).map_err(|e| e.to_string())?;
    let body = loaded.scene.bodies.first().ok_or("the scene has no body")?;
    let crate::scene::schema::BodySource::File(file) = &body.source else {
        return Err("bodies[0] is not read from a body file".into());
    };
    let path = crate::tools::analyze::scene_relative(&base, file);
    let text = crate::scene::read_text(&path).map_err(|e| e.to_string())?;
    let bf: crate::scene::body_file::BodyFile =
        crate::scene::parse(&path, &text).map_err(|e| e.to_string())?;
    if !bf.include.is_empty() || bf.particles.is_empty() {
        return Err(format!(
            "{}: includes other body files; measure it with --diameter/--thickness",
            path.display()
        ));
    }
    let p = crate::tools::build_target::properties(&bf, 0.0);
    Ok(Dims {
        diameter: p.diameter,
        thickness: p.thickness,
        source: path.display().to_string(),
    })
}

fn speed_of(sweep: &SweepDir, run: &SweepRun, hist: &WallHistory) -> Result<f64, ReportError> {
    let csv = &sweep.csv;
    let v = |name: &str| -> Result<Option<f64>, ReportError> {
        let Some(c) = csv.col(name) else {
            return Ok(None);
        };
        match parse_tuple(sweep.cell(run, c)) {
            Some(v) if !v.is_empty() && v.iter().all(|x| x.is_finite()) => {
                Ok(Some(v.iter().map(|x| x * x).sum::<f64>().sqrt()))
            }
            _ => Err(input(
                &csv.path,
                Some(sweep.line(run)),
                format!("`{name}` = `{}` is not a velocity", sweep.cell(run, c)),
            )),
        }
    };
    match (v("walls[0].velocity")?, v("walls[1].velocity")?) {
        (Some(a), Some(b)) => Ok(a + b),
        // The paper's plates move symmetrically.
        (Some(a), None) => Ok(2.0 * a),
        _ => {
            // Not swept: the closing rate the log shows, to 3 figures so
            // equal-speed runs group together.
            let &(t, d, _, _) = hist.rows.last().expect("non-empty history");
            let &(t0, _, _, _) = &hist.rows[0];
            let s = if t > t0 { d / (t - t0) } else { 0.0 };
            Ok(sig(s, 3).parse().unwrap_or(s))
        }
    }
}

/// Compute the Brazilian report of sweep folder `dir`.
pub fn brazilian(dir: &Path, opts: &BrazilianOpts) -> Result<BrazilianReport, ReportError> {
    for (flag, v) in [
        ("--diameter", opts.diameter),
        ("--thickness", opts.thickness),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(input(
                Path::new(flag),
                None,
                format!("must be a positive length in metres, got {v}"),
            ));
        }
    }
    let sweep = SweepDir::open(dir)?;
    let csource = sweep.csv.col("bodies[0].source");
    let mut left_out = Vec::new();
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    let mut dims_cache: BTreeMap<String, Result<Dims, String>> = BTreeMap::new();
    let mut dims_lines: Vec<String> = Vec::new();
    for run in &sweep.runs {
        if let Some(why) = status_problem(run) {
            left_out.push(sweep.left_out(run, why));
            continue;
        }
        let wpath = sweep.dir.join("runs").join(&run.folder).join("walls.csv");
        if !wpath.is_file() {
            return Err(input(
                &wpath,
                None,
                format!(
                    "not found, though sweep.csv lists run {} as completed: the Brazilian report needs each run's wall log (does the base scene have plates?)",
                    run.index
                ),
            ));
        }
        let hist = WallHistory::read(&wpath)?;
        let speed = speed_of(&sweep, run, &hist)?;
        let source = csource.map_or(String::new(), |c| sweep.cell(run, c).to_string());
        let criterion = if csource.is_some() {
            criterion_of(&source)
        } else {
            "base scene".into()
        };
        let (diameter, thickness) = match (opts.diameter, opts.thickness) {
            (Some(d), Some(l)) => (d, l),
            (d, l) => {
                let found = dims_cache
                    .entry(source.clone())
                    .or_insert_with(|| body_dims(&sweep, run.index));
                let (md, ml) = match found {
                    Ok(m) => (m.diameter, m.thickness),
                    Err(_) => (DEFAULT_DIAMETER, DEFAULT_THICKNESS),
                };
                (d.unwrap_or(md), l.unwrap_or(ml))
            }
        };
        let line = match (opts.diameter, opts.thickness, dims_cache.get(&source)) {
            (Some(_), Some(_), _) => "D and L from --diameter and --thickness".to_string(),
            (_, _, Some(Ok(m))) => format!(
                "{criterion}: D = {:.2} mm, L = {:.2} mm, measured on {} (build_target::properties){}",
                diameter * 1e3,
                thickness * 1e3,
                m.source,
                if opts.diameter.is_some() || opts.thickness.is_some() {
                    "; one of them overridden on the command line"
                } else {
                    ""
                }
            ),
            (_, _, Some(Err(e))) => format!(
                "{criterion}: D = {:.2} mm, L = {:.2} mm (docs/target.md defaults: {e})",
                diameter * 1e3,
                thickness * 1e3
            ),
            _ => String::new(),
        };
        if !line.is_empty() && !dims_lines.contains(&line) {
            dims_lines.push(line);
        }
        let (mut k_max, mut f_max, mut fb_max) = (0, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for (k, &(_, _, ft, fb)) in hist.rows.iter().enumerate() {
            if ft > f_max {
                f_max = ft;
                k_max = k;
            }
            fb_max = fb_max.max(fb);
        }
        let f_end = hist.rows.last().map_or(0.0, |r| r.2);
        let breaks = break_modes(
            &sweep
                .dir
                .join("runs")
                .join(&run.folder)
                .join("bonds_broken.csv"),
        )?;
        runs.push(PlateRun {
            index: run.index,
            folder: run.folder.clone(),
            speed,
            criterion,
            f_max,
            f_max_bottom: fb_max,
            disp_at_f_max: hist.rows[k_max].1,
            f_end_over_max: if f_max > 0.0 { f_end / f_max } else { f64::NAN },
            diameter,
            thickness,
            sigma_t: tensile_strength(f_max, diameter, thickness),
            curve: hist.rows.iter().map(|&(_, d, f, _)| (d, f)).collect(),
            breaks,
        });
    }
    if runs.is_empty() {
        return Err(input(
            &sweep.csv.path,
            None,
            format!(
                "no completed run to report ({} runs, all left out: {})",
                sweep.runs.len(),
                left_out
                    .iter()
                    .take(3)
                    .map(|l| format!("run {} {}", l.index, l.reason))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
    }
    let mut keys: Vec<(f64, String)> = Vec::new();
    for r in &runs {
        if !keys.iter().any(|(s, c)| *s == r.speed && *c == r.criterion) {
            keys.push((r.speed, r.criterion.clone()));
        }
    }
    keys.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let groups = keys
        .into_iter()
        .map(|(speed, criterion)| {
            let rs: Vec<&PlateRun> = runs
                .iter()
                .filter(|r| r.speed == speed && r.criterion == criterion)
                .collect();
            let f: Vec<f64> = rs.iter().map(|r| r.f_max).collect();
            let s: Vec<f64> = rs.iter().map(|r| r.sigma_t).collect();
            let d: Vec<f64> = rs.iter().map(|r| r.disp_at_f_max).collect();
            PlateGroup {
                speed,
                criterion,
                runs: rs.len(),
                f_mean: mean(&f).unwrap_or(f64::NAN),
                f_sd: sample_sd(&f),
                sigma_mean: mean(&s).unwrap_or(f64::NAN),
                sigma_sd: sample_sd(&s),
                disp_mean: mean(&d).unwrap_or(f64::NAN),
                disp_sd: sample_sd(&d),
            }
        })
        .collect();
    // A failed target sheds most of its load; a run whose last force is
    // still near its peak may have been cut short before failing.
    let unfailed: Vec<String> = runs
        .iter()
        .filter(|r| r.f_end_over_max > UNFAILED_RATIO)
        .map(|r| r.index.to_string())
        .collect();
    if !unfailed.is_empty() {
        notes.push(format!(
            "run(s) {} end with the top-plate force above {UNFAILED_RATIO} of its peak: the target may not have failed, so F_max is a lower bound there",
            unfailed.join(", ")
        ));
    }
    Ok(BrazilianReport {
        name: sweep.name(),
        dir: dir.to_path_buf(),
        runs,
        groups,
        left_out,
        dims: dims_lines,
        notes,
    })
}

/// `report.md` of a Brazilian sweep.
pub fn brazilian_markdown(r: &BrazilianReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Brazilian disk test report: {}\n", r.name);
    let _ = writeln!(
        s,
        "Sweep folder `{}`: {} runs reported, {} left out.\n",
        r.dir.display(),
        r.runs.len(),
        r.left_out.len()
    );
    let _ = writeln!(
        s,
        "F is the normal force on the top plate, F_max its peak; the closing δ is how far the plates have approached since t = 0; σ_t = 2 F_max / (π D L), the tensile strength of the paper's Fig. 5. Speed is the closing speed of the two plates. σ is the sample standard deviation (n − 1) over the runs of a row.\n"
    );
    for d in &r.dims {
        let _ = writeln!(s, "- {d}");
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "## Tensile strength per plate speed and bond criterion\n"
    );
    let head: Vec<String> = [
        "speed (mm/s)",
        "criterion",
        "runs",
        "F_max (N)",
        "σ_t (kPa)",
        "δ at F_max (mm)",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = r
        .groups
        .iter()
        .map(|g| {
            vec![
                sig(g.speed * 1e3, 3),
                g.criterion.clone(),
                g.runs.to_string(),
                pm(g.f_mean, g.f_sd, |v| format!("{v:.1}")),
                pm(g.sigma_mean * 1e-3, g.sigma_sd.map(|v| v * 1e-3), |v| {
                    format!("{v:.1}")
                }),
                pm(g.disp_mean * 1e3, g.disp_sd.map(|v| v * 1e3), |v| {
                    format!("{v:.3}")
                }),
            ]
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    let _ = writeln!(
        s,
        "\nThe real targets: {} kPa (Machii & Nakamura 2011, \"significant variance around about 0.5 MPa\").\n",
        MEASURED_STRENGTH * 1e-3
    );
    let _ = writeln!(s, "## Runs\n");
    let head: Vec<String> = [
        "run",
        "speed (mm/s)",
        "criterion",
        "F_max top (N)",
        "F_max bottom (N)",
        "δ at F_max (mm)",
        "F_end/F_max",
        "σ_t (kPa)",
        "bonds broken",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = r
        .runs
        .iter()
        .map(|p| {
            vec![
                p.index.to_string(),
                sig(p.speed * 1e3, 3),
                p.criterion.clone(),
                format!("{:.2}", p.f_max),
                format!("{:.2}", p.f_max_bottom),
                format!("{:.3}", p.disp_at_f_max * 1e3),
                format!("{:.2}", p.f_end_over_max),
                format!("{:.1}", p.sigma_t * 1e-3),
                match &p.breaks {
                    None => "—".into(),
                    Some(b) if b.is_empty() => "0".into(),
                    Some(b) => b
                        .iter()
                        .map(|(m, n)| format!("{n} {m}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                },
            ]
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    let _ = writeln!(
        s,
        "\nF_max bottom is the check on the other plate: the same peak plus the target's weight when gravity is on. F_end/F_max well below 1 shows the target failed. *bonds broken* counts failures by mode (`bonds_broken.csv`): the tensile criterion only matters where bonds fail in tension.\n"
    );
    let _ = writeln!(
        s,
        "## Figures\n\n- `strength_vs_speed.png` (and `.svg`): σ_t against plate speed, mean ± σ per criterion and every run, with the measured ~0.5 MPa — the paper's Fig. 5.\n- `force_displacement.png` (and `.svg`): F against δ for every run, coloured by speed, one panel per criterion.\n"
    );
    left_out_section(&mut s, &r.left_out);
    for n in &r.notes {
        let _ = writeln!(s, "Note: {n}.\n");
    }
    s
}

/// Write `report.md`, `strength_vs_speed.png`/`.svg` and
/// `force_displacement.png`/`.svg` into `out`; returns the files written.
pub fn write_brazilian(r: &BrazilianReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    ensure_out(out)?;
    let md = out.join("report.md");
    write_file(&md, brazilian_markdown(r).as_bytes())?;

    let criteria = criteria_of(r);
    let mut series = Vec::new();
    for (k, c) in criteria.iter().enumerate() {
        let g: Vec<&PlateGroup> = r.groups.iter().filter(|g| g.criterion == *c).collect();
        let color = CRITERION_COLOURS[k % CRITERION_COLOURS.len()];
        series.push(
            Series::new(
                format!("{c} rule, mean ± σ"),
                g.iter()
                    .map(|g| (g.speed * 1e3, g.sigma_mean * 1e-3))
                    .collect(),
                Style::LinePoints,
            )
            .with_y_err(g.iter().map(|g| g.sigma_sd.unwrap_or(0.0) * 1e-3).collect())
            .with_color(color),
        );
    }
    for (k, c) in criteria.iter().enumerate() {
        let (r0, g0, b0) = CRITERION_COLOURS[k % CRITERION_COLOURS.len()];
        let light = |v: u8| (u16::from(v) + (255 - u16::from(v)) / 2) as u8;
        series.push(
            Series::new(
                format!("{c} rule, runs"),
                r.runs
                    .iter()
                    .filter(|p| p.criterion == *c)
                    .map(|p| (p.speed * 1e3, p.sigma_t * 1e-3))
                    .collect(),
                Style::Points,
            )
            .with_color((light(r0), light(g0), light(b0))),
        );
    }
    let (lo, hi) = r.runs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.speed), hi.max(p.speed))
    });
    let (x_lo, x_hi) = (lo * 1e3 / 2.0, hi * 1e3 * 2.0);
    series.push(
        Series::new(
            "Machii & Nakamura, ~0.5 MPa",
            vec![
                (x_lo, MEASURED_STRENGTH * 1e-3),
                (x_hi, MEASURED_STRENGTH * 1e-3),
            ],
            Style::Line,
        )
        .with_color((120, 120, 120)),
    );
    let y_hi = r
        .runs
        .iter()
        .map(|p| p.sigma_t * 1e-3)
        .fold(MEASURED_STRENGTH * 1e-3, f64::max)
        * 1.15;
    let stem = out.join("strength_vs_speed");
    plot_xy(
        &stem,
        "Brazilian test: tensile strength against plate speed",
        "plate closing speed (mm/s)",
        "tensile strength σ_t (kPa)",
        &series,
        &AxisOpts {
            log_x: true,
            x_range: (x_lo > 0.0 && x_hi > x_lo).then_some((x_lo, x_hi)),
            y_range: Some((0.0, y_hi)),
            ..AxisOpts::default()
        },
    )
    .map_err(|source| ReportError::Plot {
        path: stem.with_extension("png"),
        source,
    })?;
    let stem2 = out.join("force_displacement");
    write_custom_figure(&stem2, &ForceDisplacement(r))?;
    Ok(vec![
        md,
        stem.with_extension("png"),
        stem.with_extension("svg"),
        stem2.with_extension("png"),
        stem2.with_extension("svg"),
    ])
}

fn criteria_of(r: &BrazilianReport) -> Vec<String> {
    let mut c: Vec<String> = Vec::new();
    for g in &r.groups {
        if !c.contains(&g.criterion) {
            c.push(g.criterion.clone());
        }
    }
    c.sort();
    c
}

const CRITERION_COLOURS: [(u8, u8, u8); 4] =
    [(0, 114, 178), (213, 94, 0), (0, 158, 115), (204, 121, 167)];

// ---------------------------------------------------------------------------
// Figures drawn here: plot_xy draws one x–y chart, while Fig. 7 needs
// per-point shading with a colour bar and the Brazilian curves one panel per
// criterion.

const FONT: &str = "sans-serif";
// The same embedded font as analysis/plot.rs, so text never depends on the machine's fonts.
const FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/DejaVuSans.ttf"
));

fn ensure_font() -> Result<(), String> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("embedded font could not be parsed".into())
    }
}

/// A figure that can draw itself on any plotters backend (SVG and bitmap).
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

struct Fig7<'a> {
    report: &'a ImpactReport,
    marked: usize,
}

impl Figure for Fig7<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw_fig7(root, self.report, self.marked)
    }
}

struct ForceDisplacement<'a>(&'a BrazilianReport);

impl Figure for ForceDisplacement<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw_force_displacement(root, self.0)
    }
}

/// Draw `fig` into `stem.svg` and `stem.png`, each written atomically.
fn write_custom_figure(stem: &Path, fig: &impl Figure) -> Result<(), ReportError> {
    let size = crate::tools::plot::FIGURE_SIZE;
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let fail = |path: &Path, message: String| ReportError::Plot {
        path: path.to_path_buf(),
        source: PlotError::Render {
            path: path.to_path_buf(),
            message,
        },
    };
    ensure_font().map_err(|m| fail(&png_path, m))?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        fig.draw(&root).map_err(|m| fail(&svg_path, m))?;
        root.present().map_err(|e| fail(&svg_path, e.to_string()))?;
    }
    write_file(&svg_path, svg.as_bytes())?;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        fig.draw(&root).map_err(|m| fail(&png_path, m))?;
        root.present().map_err(|e| fail(&png_path, e.to_string()))?;
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .map_err(|e| fail(&png_path, e.to_string()))?;
        w.write_image_data(&rgb)
            .map_err(|e| fail(&png_path, e.to_string()))?;
        w.finish().map_err(|e| fail(&png_path, e.to_string()))?;
    }
    write_file(&png_path, &bytes)
}

/// Grey for a normalised badness t ∈ [0, 1]: light = best, as in the paper.
fn shade(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let v = (240.0 - t * 215.0).round() as u8;
    RGBColor(v, v, v)
}

/// Keep the parts of a polyline whose points all lie inside the box;
/// plotters would otherwise clamp stray points onto the frame.
fn clip_inside(path: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for p in path {
        if inside(p) {
            cur.push(*p);
        } else if cur.len() > 1 {
            out.push(std::mem::take(&mut cur));
        } else {
            cur.clear();
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

fn draw_fig7<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &ImpactReport,
    marked: usize,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let (main, bar_area) = root.split_horizontally(w - 230);
    let pts: Vec<(f64, f64, f64)> = r
        .points
        .iter()
        .map(|p| (p.x * 1e3, p.y * 1e3, p.mean_a))
        .collect();
    let (a_lo, a_hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.2), hi.max(p.2))
        });
    let span = if a_hi > a_lo { a_hi - a_lo } else { 1.0 };
    let badness = |a: f64| (a - a_lo) / span;

    // Range: the points with a margin, widened to equal scales on both axes.
    let (mut x0, mut x1, mut y0, mut y1) = pts.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    );
    let pad = 0.08 * (x1 - x0).max(y1 - y0).max(1.0);
    x0 -= pad;
    x1 += pad;
    y0 -= pad;
    y1 += pad;
    let (pw, ph) = (f64::from(w - 230 - 40 - 110), f64::from(h - 40 - 70 - 50));
    let (sx, sy) = ((x1 - x0) / pw, (y1 - y0) / ph);
    if sx > sy {
        let grow = (sx * ph - (y1 - y0)) / 2.0;
        y0 -= grow;
        y1 += grow;
    } else {
        let grow = (sy * pw - (x1 - x0)) / 2.0;
        x0 -= grow;
        x1 += grow;
    }

    let mut chart = ChartBuilder::on(&main)
        .caption("Impact points shaded by ⟨A⟩ (light = best)", (FONT, 34))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(110)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("X offset (mm)")
        .y_desc("Y offset (mm)")
        .axis_desc_style((FONT, 28))
        .label_style((FONT, 24))
        .x_label_formatter(&|v| sig(*v, 3))
        .y_label_formatter(&|v| sig(*v, 3))
        .max_light_lines(4)
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
        .light_line_style(RGBColor(240, 240, 240).stroke_width(1))
        .axis_style(BLACK.stroke_width(2))
        .draw()
        .map_err(err)?;

    let bead = RGBColor(120, 160, 210).stroke_width(2);
    for &(bx, by, br) in &r.outline {
        let circle: Vec<(f64, f64)> = (0..=72)
            .map(|k| {
                let t = f64::from(k) * std::f64::consts::TAU / 72.0;
                (bx * 1e3 + br * 1e3 * t.cos(), by * 1e3 + br * 1e3 * t.sin())
            })
            .collect();
        for piece in clip_inside(&circle, (x0, x1), (y0, y1)) {
            chart
                .draw_series(std::iter::once(PathElement::new(piece, bead)))
                .map_err(err)?;
        }
    }
    // Worst first, so the light (best) markers sit on top where points crowd.
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.reverse();
    for k in order {
        let (x, y, a) = pts[k];
        let fill = shade(badness(a)).filled();
        let edge = BLACK.stroke_width(2);
        if k == marked {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x, y))
                        + Rectangle::new([(-14, -14), (14, 14)], fill)
                        + Rectangle::new(
                            [(-14, -14), (14, 14)],
                            RGBColor(200, 0, 0).stroke_width(3),
                        ),
                ))
                .map_err(err)?;
        } else {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x, y))
                        + Circle::new((0, 0), 11, fill)
                        + Circle::new((0, 0), 11, edge),
                ))
                .map_err(err)?;
        }
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, y))
                    + Text::new(
                        (k + 1).to_string(),
                        (13, -9),
                        (FONT, 20)
                            .into_font()
                            .color(&RGBColor(40, 40, 40))
                            .pos(Pos::new(HPos::Left, VPos::Bottom)),
                    ),
            ))
            .map_err(err)?;
    }

    // Colour bar: ⟨A⟩ from best (bottom, light) to worst (top, dark).
    bar_area
        .draw(&Text::new("⟨A⟩", (30, 60), (FONT, 28).into_font()))
        .map_err(err)?;
    let bar = bar_area.margin(100, 150, 30, 0);
    let mut cb = ChartBuilder::on(&bar)
        .y_label_area_size(0)
        .right_y_label_area_size(110)
        .build_cartesian_2d(0.0..1.0, a_lo..(a_lo + span))
        .map_err(err)?;
    cb.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style((FONT, 22))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(err)?;
    let n = 100;
    cb.draw_series((0..n).map(|k| {
        let t0 = f64::from(k) / f64::from(n);
        let t1 = f64::from(k + 1) / f64::from(n);
        Rectangle::new(
            [(0.0, a_lo + t0 * span), (1.0, a_lo + t1 * span)],
            shade(t0).filled(),
        )
    }))
    .map_err(err)?;
    Ok(())
}

/// Sequential colours from slow (dark blue) to fast (red).
fn speed_colour(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (20, 30, 140),
        (0, 120, 200),
        (0, 160, 120),
        (230, 150, 0),
        (200, 20, 20),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn draw_force_displacement<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &BrazilianReport,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            "Brazilian test: top-plate force against plate closing",
            (FONT, 34),
        )
        .map_err(err)?;
    let criteria = criteria_of(r);
    let panels = root.split_evenly((1, criteria.len().max(1)));
    let mut speeds: Vec<f64> = r.runs.iter().map(|p| p.speed).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let colour = |s: f64| {
        let k = speeds.iter().position(|&v| v == s).unwrap_or(0);
        speed_colour(if speeds.len() > 1 {
            k as f64 / (speeds.len() - 1) as f64
        } else {
            0.0
        })
    };
    let d_hi = r
        .runs
        .iter()
        .flat_map(|p| p.curve.iter().map(|c| c.0 * 1e3))
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.05;
    let f_hi = r
        .runs
        .iter()
        .map(|p| p.f_max)
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.1;
    let d_lo = r
        .runs
        .iter()
        .flat_map(|p| p.curve.iter().map(|c| c.0 * 1e3))
        .fold(0.0f64, f64::min);
    for (panel, c) in panels.iter().zip(&criteria) {
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{c} rule"), (FONT, 28))
            .margin(15)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(d_lo..d_hi, 0.0..f_hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("plate closing δ (mm)")
            .y_desc("force on the top plate F (N)")
            .axis_desc_style((FONT, 24))
            .label_style((FONT, 20))
            .x_label_formatter(&|v| sig(*v, 3))
            .y_label_formatter(&|v| sig(*v, 3))
            .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
            .light_line_style(RGBColor(240, 240, 240).stroke_width(1))
            .axis_style(BLACK.stroke_width(2))
            .draw()
            .map_err(err)?;
        let mut labelled: Vec<f64> = Vec::new();
        for p in r.runs.iter().filter(|p| p.criterion == *c) {
            let col = colour(p.speed);
            let pts: Vec<(f64, f64)> = p.curve.iter().map(|&(d, f)| (d * 1e3, f)).collect();
            let anno = chart
                .draw_series(std::iter::once(PathElement::new(pts, col.stroke_width(2))))
                .map_err(err)?;
            if !labelled.contains(&p.speed) {
                labelled.push(p.speed);
                anno.label(format!("{} mm/s", sig(p.speed * 1e3, 3)))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 32, y)], col.stroke_width(3))
                    });
            }
            chart
                .draw_series(std::iter::once(Circle::new(
                    (p.disp_at_f_max * 1e3, p.f_max),
                    5,
                    col.filled(),
                )))
                .map_err(err)?;
        }
        if !labelled.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .margin(12)
                .legend_area_size(44)
                .label_font((FONT, 20))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.stroke_width(1))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}
