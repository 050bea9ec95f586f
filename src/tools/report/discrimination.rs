//! `sinter report discrimination DIR`: the bond-model readings of
//! docs/physics.md §8 set side by side against the paper's results.
//!
//! DIR holds one sweep folder per experiment (`sinter sweep` output), each
//! with a `name` parameter that labels the reading a run used. A folder
//! whose runs aim a projectile is an impact sweep; one whose runs log plates
//! (`walls.csv`) is a Brazilian sweep. Per reading this gives, for impacts:
//! how many of the 28 Table 1 points stay whole in every run (the paper: 8),
//! the range of ⟨A⟩ over the broken ones (the paper: 0.110–0.286), the mean
//! distance of ⟨A⟩ from Table 1 point by point, the rank correlation with
//! Table 1, and the best run; for Brazilian tests: the tensile strength per
//! plate speed (the paper and the experiment: ~0.5 MPa), how the bonds broke
//! and into how many pieces the disk went. A run stopped by a numerical guard
//! is shown as such: its peak force is a lower bound.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::brazilian::break_modes;
use super::impact::{find_aim, read_aim};
use super::sweep::SweepDir;
use super::tables::{ensure_out, md_table, sig, write_file};
use super::{
    DEFAULT_DIAMETER, DEFAULT_THICKNESS, MEASURED_STRENGTH, PAPER_TABLE1, ReportError, WallHistory,
    input, paper_point, sample_sd, spearman, tensile_strength,
};
use crate::tools::plot::{AxisOpts, Series, Style, plot_xy};

/// The paper's impact-1 outcome in Table 1's terms.
const PAPER_WHOLE: usize = 8;
const PAPER_BROKEN_RANGE: (f64, f64) = (0.110412, 0.286138);
const PAPER_BEST_A: f64 = 0.0146;
const WHOLE_A: f64 = 0.714857;

/// One reading's impact outcome over a sweep.
#[derive(Debug, Clone)]
pub struct ReadingImpact {
    pub reading: String,
    pub runs: usize,
    pub left_out: usize,
    /// (Table 1 row, ⟨A⟩ or None when the sweep has no A, mean fragments,
    /// mean M_lr/M_t, whole in every run) per matched point.
    pub points: Vec<(usize, Option<f64>, f64, f64, bool)>,
    pub whole_points: usize,
    /// Range of ⟨A⟩ over the points not whole in every run.
    pub broken_range: Option<(f64, f64)>,
    /// Mean |⟨A⟩ − ⟨A⟩_paper| over the matched points.
    pub distance: Option<f64>,
    pub spearman: Option<f64>,
    /// (A, M_lr/M_t, fragments) of the best run.
    pub best: Option<(f64, f64, f64)>,
    pub mean_fragments: f64,
    pub mean_largest: f64,
    /// Per point: the spread over its runs (an aim ensemble's distribution).
    pub ensembles: Vec<PointEnsemble>,
}

/// The runs of one reading at one Table 1 point.
#[derive(Debug, Clone)]
pub struct PointEnsemble {
    pub point: usize,
    pub runs: usize,
    /// (mean, sample standard deviation).
    pub fragments: (f64, Option<f64>),
    pub largest: (f64, Option<f64>),
    pub a: Option<(f64, Option<f64>)>,
    /// Fraction of the runs that left the target whole.
    pub whole_fraction: f64,
}

/// Per-point distributions are shown for sweeps of at most this many points
/// (aim ensembles); Table-1-wide sweeps are summarised per reading.
const ENSEMBLE_POINTS: usize = 4;

/// One reading's Brazilian run at one plate speed.
#[derive(Debug, Clone)]
pub struct ReadingPlate {
    pub reading: String,
    /// Closing speed of the plates (both together) [m/s].
    pub speed: f64,
    pub sigma_t: f64,
    /// Plate closing at the peak [m].
    pub closing_at_peak: f64,
    pub status: String,
    pub fragments: Option<f64>,
    pub largest: Option<f64>,
    pub breaks: Vec<(String, usize)>,
}

#[derive(Debug, Clone, Default)]
pub struct DiscriminationReport {
    pub dir: PathBuf,
    /// (sweep folder name, sweep title, readings) per impact sweep.
    pub impacts: Vec<(String, String, Vec<ReadingImpact>)>,
    /// (sweep folder name, sweep title, runs) per Brazilian sweep.
    pub plates: Vec<(String, String, Vec<ReadingPlate>)>,
    pub notes: Vec<String>,
}

fn reading_of(sweep: &SweepDir, row: usize, col: Option<usize>) -> String {
    col.map_or_else(
        || set_name(sweep).unwrap_or_else(|| "base scene".to_string()),
        |c| {
            sweep.csv.rows[row].1[c]
                .trim()
                .trim_matches('"')
                .to_string()
        },
    )
}

/// The reading's label of a sweep that studies one reading and names it in
/// its `set` list (`name="…"`) rather than as a parameter.
fn set_name(sweep: &SweepDir) -> Option<String> {
    sweep.record.as_ref()?["set"]
        .as_array()?
        .iter()
        .filter_map(|v| v.as_str())
        .find_map(|e| e.trim().strip_prefix("name="))
        .map(|v| v.trim().trim_matches('"').to_string())
}

/// Readings in first-appearance order, so tables follow the sweep file.
fn order(names: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

fn impact_sweep(sweep: &SweepDir) -> Result<Vec<ReadingImpact>, ReportError> {
    let csv = &sweep.csv;
    let cname = csv.col("name");
    let ca = csv.col("fidelity_A");
    let cfrag = csv.require("fragments")?;
    let clr = csv.require("largest_remnant_fraction")?;
    let (aim, _, _) = find_aim(csv)?;
    let readings = order(sweep.runs.iter().map(|r| reading_of(sweep, r.row, cname)));
    let mut out = Vec::new();
    for reading in readings {
        // Per Table 1 row: A values, fragments, M_lr.
        let mut per: BTreeMap<usize, PointRuns> = BTreeMap::new();
        let (mut runs, mut left_out) = (0, 0);
        let mut best: Option<(f64, f64, f64)> = None;
        for run in sweep
            .runs
            .iter()
            .filter(|r| reading_of(sweep, r.row, cname) == reading)
        {
            runs += 1;
            if run.status != "completed" {
                left_out += 1;
                continue;
            }
            let (x, y) = read_aim(csv, run.row, &aim)?;
            let Some(k) = paper_point(x, y) else {
                left_out += 1;
                continue;
            };
            let a = match ca {
                Some(c) => csv.number(run.row, c)?,
                None => None,
            };
            let f = csv.number(run.row, cfrag)?.unwrap_or(f64::NAN);
            let m = csv.number(run.row, clr)?.unwrap_or(f64::NAN);
            let e = per.entry(k).or_default();
            if let Some(a) = a {
                e.a.push(a);
                if best.is_none_or(|b| a < b.0) {
                    best = Some((a, m, f));
                }
            }
            e.fragments.push(f);
            e.largest.push(m);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let points: Vec<_> = per
            .iter()
            .map(|(&k, p)| {
                let whole = p.fragments.iter().all(|&f| f == 1.0);
                let ma = (!p.a.is_empty()).then(|| mean(&p.a));
                (k, ma, mean(&p.fragments), mean(&p.largest), whole)
            })
            .collect();
        let ensembles = per
            .iter()
            .map(|(&k, p)| PointEnsemble {
                point: k,
                runs: p.fragments.len(),
                fragments: (mean(&p.fragments), sample_sd(&p.fragments)),
                largest: (mean(&p.largest), sample_sd(&p.largest)),
                a: (!p.a.is_empty()).then(|| (mean(&p.a), sample_sd(&p.a))),
                whole_fraction: p.fragments.iter().filter(|&&f| f == 1.0).count() as f64
                    / p.fragments.len() as f64,
            })
            .collect();
        let whole_points = points.iter().filter(|p| p.4).count();
        let broken: Vec<f64> = points.iter().filter(|p| !p.4).filter_map(|p| p.1).collect();
        let broken_range = (!broken.is_empty()).then(|| {
            (
                broken.iter().copied().fold(f64::INFINITY, f64::min),
                broken.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        });
        let with_a: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| p.1.map(|a| (a, PAPER_TABLE1[p.0].mean_a)))
            .collect();
        let distance = (!with_a.is_empty())
            .then(|| with_a.iter().map(|(a, b)| (a - b).abs()).sum::<f64>() / with_a.len() as f64);
        let (ours, theirs): (Vec<f64>, Vec<f64>) = with_a.iter().copied().unzip();
        let all_f: Vec<f64> = per
            .values()
            .flat_map(|v| v.fragments.iter().copied())
            .collect();
        let all_m: Vec<f64> = per
            .values()
            .flat_map(|v| v.largest.iter().copied())
            .collect();
        out.push(ReadingImpact {
            reading,
            runs,
            left_out,
            whole_points,
            broken_range,
            distance,
            spearman: spearman(&ours, &theirs),
            best,
            mean_fragments: if all_f.is_empty() {
                f64::NAN
            } else {
                mean(&all_f)
            },
            mean_largest: if all_m.is_empty() {
                f64::NAN
            } else {
                mean(&all_m)
            },
            points,
            ensembles,
        });
    }
    Ok(out)
}

#[derive(Default)]
struct PointRuns {
    a: Vec<f64>,
    fragments: Vec<f64>,
    largest: Vec<f64>,
}

fn plate_sweep(sweep: &SweepDir) -> Result<Vec<ReadingPlate>, ReportError> {
    let csv = &sweep.csv;
    let cname = csv.col("name");
    let cfrag = csv.col("fragments");
    let clr = csv.col("largest_remnant_fraction");
    let mut out = Vec::new();
    for run in &sweep.runs {
        if run.status == "pending" {
            continue;
        }
        let folder = sweep.dir.join("runs").join(&run.folder);
        let wpath = folder.join("walls.csv");
        if !wpath.is_file() {
            continue;
        }
        let hist = WallHistory::read(&wpath)?;
        let (mut f_max, mut at) = (0.0f64, 0.0);
        for &(_, closing, top, _) in &hist.rows {
            if top > f_max {
                f_max = top;
                at = closing;
            }
        }
        // The closing rate the log shows, rounded to 3 figures so that
        // equal-speed runs read alike.
        let speed = match (hist.rows.first(), hist.rows.last()) {
            (Some(&(t0, c0, _, _)), Some(&(t, c, _, _))) if t > t0 => {
                let v = (c - c0) / (t - t0);
                let scale = 10f64.powf(v.abs().log10().floor() - 2.0);
                (v / scale).round() * scale
            }
            _ => f64::NAN,
        };
        let num = |c: Option<usize>| -> Result<Option<f64>, ReportError> {
            Ok(match c {
                Some(c) => csv.number(run.row, c)?,
                None => None,
            })
        };
        out.push(ReadingPlate {
            reading: reading_of(sweep, run.row, cname),
            speed,
            sigma_t: tensile_strength(f_max, DEFAULT_DIAMETER, DEFAULT_THICKNESS),
            closing_at_peak: at,
            status: run.status.clone(),
            fragments: num(cfrag)?,
            largest: num(clr)?,
            breaks: break_modes(&folder.join("bonds_broken.csv"))?.unwrap_or_default(),
        });
    }
    out.sort_by(|a, b| a.speed.total_cmp(&b.speed));
    Ok(out)
}

/// Read every sweep folder under `dir`.
pub fn discrimination(dir: &Path) -> Result<DiscriminationReport, ReportError> {
    if !dir.is_dir() {
        return Err(input(
            dir,
            None,
            "not a directory; give the folder holding the discrimination sweeps' output folders",
        ));
    }
    let mut subs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| input(dir, None, e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("sweep.csv").is_file())
        .collect();
    subs.sort();
    if subs.is_empty() {
        return Err(input(
            dir,
            None,
            "holds no sweep folder (a folder with a sweep.csv); run the sweeps of scenes/discrimination/ with --out DIR/<name>",
        ));
    }
    let mut r = DiscriminationReport {
        dir: dir.to_path_buf(),
        ..Default::default()
    };
    for sub in subs {
        let sweep = SweepDir::open(&sub)?;
        let label = sub
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if sweep.csv.col("name").is_none() && set_name(&sweep).is_none() {
            r.notes.push(format!(
                "{label}: no `name` parameter, so all its runs count as one reading"
            ));
        }
        let aimed = sweep
            .csv
            .header
            .iter()
            .any(|h| h.starts_with("projectiles[0].aim"));
        if aimed {
            r.impacts.push((label, sweep.name(), impact_sweep(&sweep)?));
        } else {
            let plates = plate_sweep(&sweep)?;
            if plates.is_empty() {
                r.notes.push(format!(
                    "{label}: neither an impact sweep (no projectile aim) nor a Brazilian one (no run with walls.csv); left out"
                ));
            } else {
                r.plates.push((label, sweep.name(), plates));
            }
        }
    }
    Ok(r)
}

fn f3(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "—".into()
    }
}

fn breaks_text(b: &[(String, usize)]) -> String {
    if b.is_empty() {
        return "none".into();
    }
    b.iter()
        .map(|(m, n)| format!("{n} {m}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn discrimination_markdown(r: &DiscriminationReport) -> String {
    let mut s = String::new();
    s.push_str("# Discrimination study: readings of the bond model against the paper\n\n");
    s.push_str(&format!(
        "Generated by `sinter report discrimination {}`. The paper (Schwartz, Michel & Richardson 2013): impact 1 leaves {PAPER_WHOLE} of its 28 Table 1 points whole in every run (⟨A⟩ = {WHOLE_A}) and breaks the other 20 (⟨A⟩ {:.3}–{:.3}), best run A = {PAPER_BEST_A}; the Brazilian test gives σ_t ≈ {:.1} MPa with the disk split at its centre.\n\n",
        r.dir.display(),
        PAPER_BROKEN_RANGE.0,
        PAPER_BROKEN_RANGE.1,
        MEASURED_STRENGTH * 1e-6
    ));
    for (label, title, rows) in &r.impacts {
        s.push_str(&format!("## {title} (`{label}`)\n\n"));
        let header: Vec<String> = [
            "reading",
            "runs (left out)",
            "whole points (paper 8)",
            "⟨A⟩ of broken points (paper 0.110–0.286)",
            "mean |⟨A⟩ − paper|",
            "Spearman ρ vs Table 1",
            "best run A (M_lr/M_t, fragments)",
            "fragments mean",
            "M_lr/M_t mean",
        ]
        .map(String::from)
        .to_vec();
        let body: Vec<Vec<String>> = rows
            .iter()
            .map(|x| {
                vec![
                    format!("`{}`", x.reading),
                    format!("{} ({})", x.runs, x.left_out),
                    format!("{} of {}", x.whole_points, x.points.len()),
                    x.broken_range
                        .map_or("—".into(), |(a, b)| format!("{a:.3}–{b:.3}")),
                    x.distance.map_or("—".into(), f3),
                    x.spearman.map_or("—".into(), |v| format!("{v:.2}")),
                    x.best.map_or("—".into(), |(a, m, f)| {
                        format!("{} ({m:.2}, {f:.0})", sig(a, 3))
                    }),
                    format!("{:.1}", x.mean_fragments),
                    f3(x.mean_largest),
                ]
            })
            .collect();
        s.push_str(&md_table(&header, &body));
        s.push('\n');
        if rows.iter().all(|x| x.ensembles.len() <= ENSEMBLE_POINTS) {
            let header: Vec<String> = [
                "reading",
                "point (X, Y) mm",
                "paper ⟨A⟩",
                "runs",
                "A mean ± sd",
                "fragments mean ± sd",
                "M_lr/M_t mean ± sd",
                "whole",
            ]
            .map(String::from)
            .to_vec();
            let pm = |(m, sd): (f64, Option<f64>), d: usize| match sd {
                Some(sd) => format!("{m:.d$} ± {sd:.d$}"),
                None => format!("{m:.d$}"),
            };
            let mut body = Vec::new();
            for x in rows {
                for e in &x.ensembles {
                    let p = &PAPER_TABLE1[e.point];
                    body.push(vec![
                        format!("`{}`", x.reading),
                        format!("({}, {})", p.x_mm, p.y_mm),
                        format!("{}", p.mean_a),
                        e.runs.to_string(),
                        e.a.map_or("—".into(), |a| pm(a, 3)),
                        pm(e.fragments, 1),
                        pm(e.largest, 3),
                        format!("{:.0} %", 100.0 * e.whole_fraction),
                    ]);
                }
            }
            s.push_str(&md_table(&header, &body));
            s.push('\n');
        }
    }
    for (label, title, rows) in &r.plates {
        s.push_str(&format!("## {title} (`{label}`)\n\n"));
        s.push_str(&format!(
            "σ_t = 2F/(πDL) with D = {:.2} mm, L = {:.2} mm. A run stopped by a numerical guard (the disk crushed until overlaps ran away) gives a lower bound (≥).\n\n",
            DEFAULT_DIAMETER * 1e3,
            DEFAULT_THICKNESS * 1e3
        ));
        let header: Vec<String> = [
            "reading",
            "closing speed [mm/s]",
            "σ_t [kPa] (paper ~500)",
            "closing at peak [mm]",
            "status",
            "fragments",
            "M_lr/M_t",
            "bonds broken",
        ]
        .map(String::from)
        .to_vec();
        let body: Vec<Vec<String>> = rows
            .iter()
            .map(|p| {
                let bound = if p.status == "completed" { "" } else { "≥ " };
                vec![
                    format!("`{}`", p.reading),
                    format!("{:.3}", p.speed * 1e3),
                    format!("{bound}{:.0}", p.sigma_t * 1e-3),
                    format!("{:.2}", p.closing_at_peak * 1e3),
                    p.status.clone(),
                    p.fragments.map_or("—".into(), |f| format!("{f:.0}")),
                    p.largest.map_or("—".into(), f3),
                    breaks_text(&p.breaks),
                ]
            })
            .collect();
        s.push_str(&md_table(&header, &body));
        s.push('\n');
    }
    if !r.notes.is_empty() {
        s.push_str("## Notes\n\n");
        for n in &r.notes {
            s.push_str(&format!("- {n}\n"));
        }
    }
    s
}

/// Write `discrimination.md` and, per impact sweep with A, a figure of
/// each reading's ⟨A⟩ per point against the paper's.
pub fn write_discrimination(
    r: &DiscriminationReport,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    ensure_out(out)?;
    let md = out.join("discrimination.md");
    write_file(&md, discrimination_markdown(r).as_bytes())?;
    let mut files = vec![md];
    for (label, title, rows) in &r.impacts {
        let series: Vec<Series> = rows
            .iter()
            .filter(|x| x.distance.is_some())
            .map(|x| {
                Series::new(
                    x.reading.clone(),
                    x.points
                        .iter()
                        .filter_map(|p| p.1.map(|a| (PAPER_TABLE1[p.0].mean_a, a)))
                        .collect(),
                    Style::Points,
                )
            })
            .chain(std::iter::once(Series::new(
                "paper = ours",
                vec![(0.0, 0.0), (0.75, 0.75)],
                Style::Line,
            )))
            .collect();
        if series.len() < 2 {
            continue;
        }
        let stem = out.join(format!("{label}_A"));
        plot_xy(
            &stem,
            title,
            "paper ⟨A⟩ (Table 1)",
            "our ⟨A⟩",
            &series,
            &AxisOpts {
                x_range: Some((0.0, 0.75)),
                y_range: Some((0.0, 0.75)),
                ..Default::default()
            },
        )
        .map_err(|source| ReportError::Plot {
            path: stem.clone(),
            source,
        })?;
        files.push(stem.with_extension("png"));
        files.push(stem.with_extension("svg"));
    }
    Ok(files)
}
