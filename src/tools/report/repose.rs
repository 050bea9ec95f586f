//! `sinter report repose`: the static angle of repose of poured piles.
//!
//! Per run, the last snapshot's pile is the first body's beads between the
//! floor and the funnel's throat (beads that rolled off the floor, or are
//! still in the funnel, are counted and left out). The floor's top is the
//! mean top of every other body's beads (a layer of fixed beads), or
//! `--floor`. About the pile's axis (the centroid of its upper half), the
//! plan is cut into azimuthal sectors and each sector into radial bins one
//! bead diameter wide; a bin's surface point is its highest bead top. The
//! flank is the run of surface points from the outermost one above `hi` of
//! the pile's height out to the first one below `lo`, which leaves out the
//! top cap (flattened by the stream, or cut by the funnel) and the foot (a
//! scatter of loose beads); a least-squares line of
//! height against radius per sector gives that sector's angle and its fit
//! error. The pile's angle is the mean over the sectors, ± the standard
//! error of that mean. Whether the pile is at rest is read from the same
//! snapshot: the pile's kinetic energy (translation and spin) per bead
//! against m g d — the beads that rolled away onto a catch plane may roll
//! on for ever without the pile moving, so they are not counted.

use std::path::{Path, PathBuf};

use super::hopper::line_fit;
use super::sweep::{short_names, status_problem};
use super::{Csv, GeometryError, ReportError, SweepDir, input, run_scene};
use crate::engine::walls::WallShape;
use crate::tools::plot::{AxisOpts, Series, Style, plot_xy};

/// A bead: centre (x, y, z) and radius, in metres.
pub type Bead = [f64; 4];

/// Why an angle cannot be measured on a set of beads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AngleError {
    #[error("only {0} beads: too few for a surface")]
    TooFewBeads(usize),
    #[error("only {found} of {sectors} sectors have 3 or more surface points on the flank")]
    TooFewSectors { found: usize, sectors: usize },
    #[error("the surface has fewer than 3 points in the fit window")]
    TooFewPoints,
    #[error("the drum's axis is vertical: no free-surface slope to measure")]
    VerticalAxis,
}

#[derive(Debug, Clone, Copy)]
pub struct PileOpts {
    /// Azimuthal sectors averaged over.
    pub sectors: usize,
    /// The flank: surface points between these fractions of the pile's height.
    pub lo: f64,
    pub hi: f64,
    /// Kinetic energy per bead below this fraction of m g d counts as at rest.
    pub rest: f64,
    /// The floor's top \[m\]; None: the mean top of the other bodies' beads.
    pub floor: Option<f64>,
}

impl Default for PileOpts {
    fn default() -> Self {
        PileOpts {
            sectors: 8,
            lo: 0.2,
            hi: 0.8,
            rest: 1e-3,
            floor: None,
        }
    }
}

/// One sector's flank fit (degrees).
#[derive(Debug, Clone, Copy)]
pub struct SectorFit {
    pub angle: f64,
    pub err: f64,
    pub points: usize,
}

/// A pile's measured angle of repose.
#[derive(Debug, Clone)]
pub struct PileAngle {
    /// Mean over the sectors, its standard error and the sectors' standard
    /// deviation \[deg\].
    pub angle: f64,
    pub err: f64,
    pub spread: f64,
    /// Root mean square of the sectors' fit errors \[deg\].
    pub fit_err: f64,
    pub sectors: Vec<SectorFit>,
    /// Height above the floor and the radius where the flank meets `lo` \[m\].
    pub height: f64,
    pub foot: f64,
    /// Mean bead diameter \[m\].
    pub d: f64,
    /// (radius, height) of every flank point of every sector \[m\].
    pub flank: Vec<(f64, f64)>,
}

/// Sample mean, standard deviation and standard error of the mean.
pub(super) fn mean_sd(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd, sd / n.sqrt())
}

/// A least-squares line through surface points: (slope angle, its error)
/// in degrees; the slope's sign is kept.
pub(super) fn slope_angle(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let ((a, _), cov) = line_fit(x, y, None)?;
    // d(atan a)/da = 1/(1 + a²).
    Some((
        a.atan().to_degrees(),
        (cov[0].sqrt() / (1.0 + a * a)).to_degrees(),
    ))
}

/// The angle of repose of a pile standing on a floor whose top is at
/// height `floor` (z up), from its beads.
pub fn pile_angle(beads: &[Bead], floor: f64, opts: &PileOpts) -> Result<PileAngle, AngleError> {
    if beads.len() < 10 {
        return Err(AngleError::TooFewBeads(beads.len()));
    }
    let d = 2.0 * beads.iter().map(|b| b[3]).sum::<f64>() / beads.len() as f64;
    let top = |b: &Bead| b[2] + b[3] - floor;
    let h0 = beads.iter().map(top).fold(0.0, f64::max);
    // The axis: the upper half of a pile is centred on it even when the foot
    // spilled more to one side.
    let upper: Vec<&Bead> = beads.iter().filter(|b| top(b) > 0.5 * h0).collect();
    let n_up = upper.len() as f64;
    let (cx, cy) = (
        upper.iter().map(|b| b[0]).sum::<f64>() / n_up,
        upper.iter().map(|b| b[1]).sum::<f64>() / n_up,
    );
    let ns = opts.sectors.max(1);
    // Per sector, per radial bin: the highest bead top (radius, height).
    let mut bins: Vec<std::collections::BTreeMap<i64, (f64, f64)>> = vec![Default::default(); ns];
    for b in beads {
        let (dx, dy) = (b[0] - cx, b[1] - cy);
        let rho = dx.hypot(dy);
        let phi = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let s = ((phi / std::f64::consts::TAU * ns as f64) as usize).min(ns - 1);
        let h = top(b);
        let e = bins[s].entry((rho / d) as i64).or_insert((rho, h));
        if h > e.1 {
            *e = (rho, h);
        }
    }
    let height = bins
        .iter()
        .flat_map(|m| m.values().map(|p| p.1))
        .fold(0.0, f64::max);
    let (lo, hi) = (opts.lo * height, opts.hi * height);
    let mut sectors = Vec::new();
    let mut flank = Vec::new();
    let mut foot: f64 = 0.0;
    for m in &bins {
        // The flank runs outwards from the last point above `hi` (near the
        // axis a thin sector's bins can hold only low beads, which are not
        // the surface) to the first point below `lo` beyond it.
        let all: Vec<(f64, f64)> = m.values().copied().collect();
        let r_in = all
            .iter()
            .filter(|p| p.1 > hi)
            .map(|p| p.0)
            .reduce(f64::max)
            .or_else(|| {
                all.iter()
                    .copied()
                    .reduce(|a, b| if b.1 > a.1 { b } else { a })
                    .map(|p| p.0)
            })
            .unwrap_or(0.0);
        let r_out = all
            .iter()
            .filter(|p| p.0 > r_in && p.1 < lo)
            .map(|p| p.0)
            .fold(f64::INFINITY, f64::min);
        let pts: Vec<(f64, f64)> = all
            .into_iter()
            .filter(|&(r, _)| r > r_in && r < r_out)
            .collect();
        if pts.len() < 3 {
            continue;
        }
        let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
        let Some((a, err)) = slope_angle(&x, &y) else {
            continue;
        };
        // Height falls with radius on a flank: the angle is the slope's negative.
        sectors.push(SectorFit {
            angle: -a,
            err,
            points: pts.len(),
        });
        foot = foot.max(x.iter().copied().fold(0.0, f64::max));
        flank.extend(pts);
    }
    if sectors.len() < 3.min(ns) {
        return Err(AngleError::TooFewSectors {
            found: sectors.len(),
            sectors: ns,
        });
    }
    let angles: Vec<f64> = sectors.iter().map(|s| s.angle).collect();
    let (angle, spread, err) = mean_sd(&angles);
    let fit_err =
        (sectors.iter().map(|s| s.err * s.err).sum::<f64>() / sectors.len() as f64).sqrt();
    Ok(PileAngle {
        angle,
        err,
        spread,
        fit_err,
        sectors,
        height,
        foot,
        d,
        flank,
    })
}

/// One pile.
#[derive(Debug, Clone)]
pub struct ReposeRun {
    pub folder: String,
    /// The run's sweep parameters (short name, value as written).
    pub params: Vec<(String, String)>,
    pub pile: PileAngle,
    /// Beads in the pile, off the floor, and above the funnel's throat.
    pub beads: usize,
    pub off_floor: usize,
    pub in_funnel: usize,
    /// The pile's kinetic energy per bead over m g d, and whether that is rest.
    pub ke_ratio: f64,
    pub at_rest: bool,
}

#[derive(Debug, Clone)]
pub struct ReposeReport {
    pub runs: Vec<ReposeRun>,
    pub notes: Vec<String>,
}

/// The run's last particle file: the last row of `snapshots.csv`, else
/// `particles.csv`.
pub(super) fn last_particles(dir: &Path) -> Result<Csv, ReportError> {
    let snaps = dir.join("snapshots.csv");
    if snaps.is_file() {
        let s = Csv::read(&snaps)?;
        let ci = s.require("index")?;
        if let Some(r) = s.rows.len().checked_sub(1) {
            let index = s.u64(r, ci)?;
            return Ok(Csv::read(&dir.join(format!("particles-{index:06}.csv")))?);
        }
    }
    Ok(Csv::read(&dir.join("particles.csv"))?)
}

/// The funnel's throat: the lower end of the scene's first cone wall.
fn throat(sweep: &SweepDir, index: usize) -> Result<Option<f64>, GeometryError> {
    let Some(base) = sweep.base_scene() else {
        return Ok(None);
    };
    let loaded = run_scene(sweep, &base, index)?;
    Ok(loaded.built.walls.iter().find_map(|w| match &w.shape {
        WallShape::Revolved {
            b, a, r0, r1, len, ..
        } if r0 != r1 => {
            let (z0, z1) = ((w.point + *b).z, (w.point + *b + *len * *a).z);
            Some(z0.min(z1))
        }
        _ => None,
    }))
}

/// The sweep's parameters of one run, by short name.
pub(super) fn run_params(sweep: &SweepDir, run: &super::SweepRun) -> Vec<(String, String)> {
    let paths: Vec<String> = sweep
        .params
        .iter()
        .map(|&c| sweep.csv.header[c].clone())
        .collect();
    short_names(&paths)
        .into_iter()
        .zip(sweep.params.iter().map(|&c| sweep.cell(run, c).to_string()))
        .collect()
}

pub fn repose(sweep_dir: &Path, opts: &PileOpts) -> Result<ReposeReport, ReportError> {
    let sweep = SweepDir::open(sweep_dir)?;
    let (mut runs, mut notes) = (Vec::new(), Vec::new());
    for run in &sweep.runs {
        if let Some(why) = status_problem(run) {
            notes.push(format!("{}: left out: {why}", run.folder));
            continue;
        }
        let dir = sweep.dir.join("runs").join(&run.folder);
        let throat = throat(&sweep, run.index)
            .map_err(|m| input(&dir.join("summary.json"), None, m.to_string()))?;
        let p = last_particles(&dir)?;
        let (x, y, z, r, m, body) = (
            p.f64_column("x")?,
            p.f64_column("y")?,
            p.f64_column("z")?,
            p.f64_column("radius")?,
            p.f64_column("mass")?,
            p.f64_column("body")?,
        );
        let v: Vec<Vec<f64>> = ["vx", "vy", "vz", "wx", "wy", "wz"]
            .iter()
            .map(|c| p.f64_column(c))
            .collect::<Result<_, _>>()?;
        let first = body.iter().copied().fold(f64::INFINITY, f64::min);
        let (pile_i, floor_i): (Vec<usize>, Vec<usize>) =
            (0..x.len()).partition(|&i| body[i] == first);
        let floor = match opts.floor {
            Some(f) => f,
            None if !floor_i.is_empty() => {
                floor_i.iter().map(|&i| z[i] + r[i]).sum::<f64>() / floor_i.len() as f64
            }
            None => {
                return Err(input(
                    &dir,
                    None,
                    "the run has one body only: give the floor's height with --floor Z \
                     (the pile is the first body, the floor every other body)",
                ));
            }
        };
        let mut beads = Vec::new();
        let (mut off_floor, mut in_funnel) = (0, 0);
        let (mut ke, mut mass) = (0.0, 0.0);
        for &i in &pile_i {
            if z[i] < floor - r[i] {
                off_floor += 1;
            } else if throat.is_some_and(|t| z[i] > t) {
                in_funnel += 1;
            } else {
                beads.push([x[i], y[i], z[i], r[i]]);
                let sq = |a: usize| {
                    v[a][i] * v[a][i] + v[a + 1][i] * v[a + 1][i] + v[a + 2][i] * v[a + 2][i]
                };
                ke += 0.5 * m[i] * (sq(0) + 0.4 * r[i] * r[i] * sq(3));
                mass += m[i];
            }
        }
        let pile = pile_angle(&beads, floor, opts)
            .map_err(|e| input(&dir, None, format!("the pile's angle: {e}")))?;
        // Per bead: (Σ ½mv² + ½Iω²) / N over m̄ g d = Σ KE / (Σ m g d).
        let ke_ratio = ke / (mass * 9.81 * pile.d);
        let at_rest = ke_ratio < opts.rest;
        if !at_rest {
            notes.push(format!(
                "{}: not at rest: kinetic energy per bead {ke_ratio:.2e} m g d (rest: < {:.0e})",
                run.folder, opts.rest
            ));
        }
        runs.push(ReposeRun {
            folder: run.folder.clone(),
            params: run_params(&sweep, run),
            beads: beads.len(),
            pile,
            off_floor,
            in_funnel,
            ke_ratio,
            at_rest,
        });
    }
    if runs.is_empty() {
        notes.push("no completed run to measure".into());
    }
    Ok(ReposeReport { runs, notes })
}

pub fn repose_markdown(r: &ReposeReport) -> String {
    let cols = [
        "angle [°]",
        "±σ [°]",
        "sector sd [°]",
        "fit σ [°]",
        "sectors",
        "H/d",
        "foot/d",
        "beads (off floor, in funnel)",
        "KE/(N m g d)",
        "at rest",
    ];
    let rows = r.runs.iter().map(|run| {
        let p = &run.pile;
        (
            run.folder.as_str(),
            &run.params[..],
            vec![
                format!("{:.1}", p.angle),
                format!("{:.1}", p.err),
                format!("{:.1}", p.spread),
                format!("{:.1}", p.fit_err),
                p.sectors.len().to_string(),
                format!("{:.1}", p.height / p.d),
                format!("{:.1}", p.foot / p.d),
                format!("{} ({}, {})", run.beads, run.off_floor, run.in_funnel),
                format!("{:.1e}", run.ke_ratio),
                (if run.at_rest { "yes" } else { "no" }).to_string(),
            ],
        )
    });
    run_table(&cols, rows)
}

/// A per-run table: the run's folder, its parameter values (named after
/// the first run's), then `cols`.
pub(super) fn run_table<'a>(
    cols: &[&str],
    rows: impl Iterator<Item = (&'a str, &'a [(String, String)], Vec<String>)>,
) -> String {
    let rows: Vec<_> = rows.collect();
    let mut header = vec!["run".to_string()];
    if let Some((_, params, _)) = rows.first() {
        header.extend(params.iter().map(|p| p.0.clone()));
    }
    header.extend(cols.iter().map(|c| c.to_string()));
    let body: Vec<Vec<String>> = rows
        .into_iter()
        .map(|(folder, params, cells)| {
            let mut r = vec![folder.to_string()];
            r.extend(params.iter().map(|p| p.1.clone()));
            r.extend(cells);
            r
        })
        .collect();
    super::tables::md_table(&header, &body)
}

/// One run's point on the plot: its parameters (short name, value), the
/// angle and its error \[deg\].
pub(super) type AnglePoint = (Vec<(String, String)>, f64, f64);

/// One line of the plot: its label, points and error bars.
type AngleLine = (String, Vec<(f64, f64)>, Vec<f64>);

/// Angle ± σ against the sweep's last parameter, one series per value of
/// the others (against the run's position when the sweep has none).
pub(super) fn angle_series(rows: &[AnglePoint]) -> (String, Vec<Series>) {
    let mut groups: Vec<AngleLine> = Vec::new();
    let mut x_name = "run".to_string();
    for (k, (params, a, e)) in rows.iter().enumerate() {
        let (label, x) = match params.split_last() {
            Some(((n, v), rest)) if v.trim().parse::<f64>().is_ok() => {
                x_name = n.clone();
                let label: Vec<String> = rest.iter().map(|(n, v)| format!("{n} = {v}")).collect();
                (label.join(", "), v.trim().parse::<f64>().unwrap_or(0.0))
            }
            _ => (String::new(), k as f64),
        };
        match groups.iter_mut().find(|g| g.0 == label) {
            Some(g) => {
                g.1.push((x, *a));
                g.2.push(*e);
            }
            None => groups.push((label, vec![(x, *a)], vec![*e])),
        }
    }
    let series = groups
        .into_iter()
        .map(|(label, pts, errs)| {
            let label = if label.is_empty() {
                "measured".into()
            } else {
                label
            };
            Series::new(label, pts, Style::LinePoints).with_y_err(errs)
        })
        .collect();
    (x_name, series)
}

pub(super) fn write_md(out: &Path, name: &str, text: &str) -> Result<PathBuf, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let md = out.join(name);
    std::fs::write(&md, text).map_err(|source| ReportError::Write {
        path: md.clone(),
        source,
    })?;
    Ok(md)
}

pub(super) fn write_plot(
    stem: &Path,
    title: &str,
    x_label: &str,
    series: &[Series],
) -> Result<[PathBuf; 2], ReportError> {
    plot_xy(
        stem,
        title,
        x_label,
        "angle of repose [°]",
        series,
        &AxisOpts::default(),
    )
    .map_err(|source| ReportError::Plot {
        path: stem.to_path_buf(),
        source,
    })?;
    Ok([stem.with_extension("png"), stem.with_extension("svg")])
}

/// `repose.md`, and `repose.png`/`.svg`: the angle against the sweep's parameters.
pub fn write_repose(r: &ReposeReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let md = write_md(out, "repose.md", &repose_markdown(r))?;
    let rows: Vec<_> = r
        .runs
        .iter()
        .map(|x| (x.params.clone(), x.pile.angle, x.pile.err))
        .collect();
    let (x_name, series) = angle_series(&rows);
    let [png, svg] = write_plot(
        &out.join("repose"),
        "Static angle of repose",
        &x_name,
        &series,
    )?;
    Ok(vec![md, png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Beads on a jittered cubic lattice (±0.1 r) filling a cone of slope
    /// `deg` and apex height `h` on a floor at z = 0, truncated by a flat cap.
    fn cone(deg: f64, h: f64) -> Vec<Bead> {
        let (r, t) = (1e-3, deg.to_radians().tan());
        let mut v = Vec::new();
        let n = (h / t / (2.0 * r)) as i64 + 2;
        let mut s = 12345u64;
        let mut jit = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * r
        };
        for i in -n..=n {
            for j in -n..=n {
                for k in 0..(h / (2.0 * r)) as i64 {
                    let (x, y, z) = (
                        i as f64 * 2.0 * r,
                        j as f64 * 2.0 * r,
                        r + k as f64 * 2.0 * r,
                    );
                    let surf = (h - x.hypot(y) * t).min(0.9 * h);
                    if z + r <= surf {
                        v.push([x + jit(), y + jit(), z, r]);
                    }
                }
            }
        }
        v
    }

    #[test]
    fn pile_angle_recovers_the_slope_of_a_cone_of_beads() {
        for deg in [22.0, 30.0, 38.0] {
            let p = pile_angle(&cone(deg, 0.03), 0.0, &PileOpts::default()).unwrap();
            assert!(
                (p.angle - deg).abs() < 1.0,
                "{deg}°: measured {:.2} ± {:.2}",
                p.angle,
                p.err
            );
            assert_eq!(p.sectors.len(), 8);
            assert!(p.err > 0.0 && p.err < 1.0 && p.fit_err > 0.0, "{p:?}");
        }
    }

    #[test]
    fn a_raised_floor_or_a_loose_foot_does_not_move_the_angle() {
        let mut beads = cone(30.0, 0.03);
        let base = pile_angle(&beads, 0.0, &PileOpts::default()).unwrap().angle;
        // A scatter of single beads on the floor around the foot.
        for k in 0..40 {
            let phi = k as f64 * 0.7;
            beads.push([0.07 * phi.cos(), 0.07 * phi.sin(), 1e-3, 1e-3]);
        }
        let lifted: Vec<Bead> = beads
            .iter()
            .map(|b| [b[0], b[1], b[2] + 0.5, b[3]])
            .collect();
        let p = pile_angle(&lifted, 0.5, &PileOpts::default()).unwrap();
        assert!((p.angle - base).abs() < 0.3, "{} vs {base}", p.angle);
    }

    #[test]
    fn too_few_beads_is_an_error() {
        assert_eq!(
            pile_angle(&[[0.0; 4]; 3], 0.0, &PileOpts::default()).unwrap_err(),
            AngleError::TooFewBeads(3)
        );
    }
}
