//! The Brazilian report's numbers: each run's plate forces and closing from
//! `walls.csv`, its peak and σ_t = 2F/(πDL) with D and L measured on the
//! body file, broken bonds by mode, and the runs grouped by plate speed and
//! bond criterion (the paper's Fig. 5).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::impact::SceneLookup;
use super::paper::{DEFAULT_DIAMETER, DEFAULT_THICKNESS};
use super::sweep::{LeftOut, SweepDir, SweepRun, parse_tuple, status_problem};
use super::tables::{mean, sample_sd, sig};
use super::{Csv, ReportError, input};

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
            let step = csv.value::<u64>(r, cols[1], "a step number")?;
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
pub(super) fn break_modes(path: &Path) -> Result<Option<Vec<(String, usize)>>, ReportError> {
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

fn body_dims(sweep: &SweepDir, index: usize) -> Result<Dims, SceneLookup> {
    let base = sweep.base_scene().ok_or(SceneLookup::NoBaseScene)?;
    let sets = sweep.sets_of(index).ok_or(SceneLookup::NoOverrides)?;
    let loaded = crate::scene::load(&base, &sets)?;
    let body = loaded.scene.bodies.first().ok_or(SceneLookup::NoBody)?;
    let crate::scene::schema::BodySource::File(file) = &body.source else {
        return Err(SceneLookup::NotABodyFile);
    };
    let path = crate::io::paths::scene_relative(&base, file);
    let text = crate::scene::read_text(&path)?;
    let bf: crate::scene::body_file::BodyFile = crate::scene::parse(&path, &text)?;
    if !bf.include.is_empty() || bf.particles.is_empty() {
        return Err(SceneLookup::Includes(path));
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
    let mut dims_cache: BTreeMap<String, Result<Dims, SceneLookup>> = BTreeMap::new();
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
