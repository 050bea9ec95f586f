//! `sinter report drum`: the dynamic angle of repose in a rotating drum.
//!
//! The drum is the scene's turning cylinder wall (else its first cylinder);
//! z is up. In each snapshot from `skip` of the run on, the beads are
//! projected on the drum's cross-section (u horizontal, across the axis; w
//! up), cut into bins one bead diameter wide along u, and each bin's surface
//! point is its highest bead top. A least-squares line through the surface
//! points over the central `core` fraction of the bed's chord (leaving out
//! the corners where the surface meets the drum) gives that snapshot's
//! free-surface angle. The run's angle is the mean over the snapshots, ±
//! the standard error of that mean (snapshots a rotation apart are close to
//! independent; closer ones are correlated, so read it as a lower bound).

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::repose::{AngleError, Bead, angle_series, mean_sd, run_params, slope_angle};
use super::repose::{run_table, write_md, write_plot};
use super::sweep::status_problem;
use super::{Csv, GeometryError, ReportError, SweepDir, input, run_scene};
use crate::engine::walls::WallShape;

#[derive(Debug, Clone, Copy)]
pub struct DrumOpts {
    /// Fraction of each run's duration left out as the spin-up transient.
    pub skip: f64,
    /// Central fraction of the bed's chord fitted.
    pub core: f64,
}

impl Default for DrumOpts {
    fn default() -> Self {
        DrumOpts {
            skip: 0.4,
            core: 0.6,
        }
    }
}

/// One snapshot's free surface.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceFit {
    /// Signed slope angle along u = (up × axis) and its fit error \[deg\].
    pub angle: f64,
    pub err: f64,
    pub points: usize,
}

/// The free-surface angle of a bed in a drum whose axis passes through
/// `centre` along `axis`, with z up.
pub fn surface_angle(
    beads: &[Bead],
    centre: DVec3,
    axis: DVec3,
    core: f64,
) -> Result<SurfaceFit, AngleError> {
    if beads.len() < 10 {
        return Err(AngleError::TooFewBeads(beads.len()));
    }
    let up = DVec3::Z;
    let e = up.cross(axis.normalize_or_zero());
    if e.length() < 1e-6 {
        return Err(AngleError::VerticalAxis);
    }
    let e = e.normalize();
    let d = 2.0 * beads.iter().map(|b| b[3]).sum::<f64>() / beads.len() as f64;
    let mut bins: std::collections::BTreeMap<i64, (f64, f64)> = Default::default();
    for b in beads {
        let p = DVec3::new(b[0], b[1], b[2]) - centre;
        let (u, w) = (p.dot(e), p.dot(up) + b[3]);
        let s = bins.entry((u / d).floor() as i64).or_insert((u, w));
        if w > s.1 {
            *s = (u, w);
        }
    }
    let (u_min, u_max) = (
        bins.values().map(|p| p.0).fold(f64::INFINITY, f64::min),
        bins.values().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
    );
    let (mid, half) = (0.5 * (u_min + u_max), 0.5 * core * (u_max - u_min));
    let (x, y): (Vec<f64>, Vec<f64>) = bins
        .values()
        .copied()
        .filter(|&(u, _)| (u - mid).abs() <= half)
        .unzip();
    if x.len() < 3 {
        return Err(AngleError::TooFewPoints);
    }
    let (angle, err) = slope_angle(&x, &y).ok_or(AngleError::TooFewPoints)?;
    Ok(SurfaceFit {
        angle,
        err,
        points: x.len(),
    })
}

/// One drum run.
#[derive(Debug, Clone)]
pub struct DrumRun {
    pub folder: String,
    pub params: Vec<(String, String)>,
    /// |mean angle|, its standard error and the snapshots' sd \[deg\].
    pub angle: f64,
    pub err: f64,
    pub spread: f64,
    /// Mean fit error of one snapshot \[deg\].
    pub fit_err: f64,
    pub snapshots: usize,
    pub window: (f64, f64),
    /// Froude number ω²R/g, and the fill: the beads' volume over 0.6 of
    /// the drum's (a fill fraction at random close packing).
    pub froude: f64,
    pub fill: f64,
    /// (time, signed angle) per snapshot.
    pub series: Vec<(f64, f64)>,
}

#[derive(Debug, Clone)]
pub struct DrumReport {
    pub runs: Vec<DrumRun>,
    pub notes: Vec<String>,
}

/// The drum: (axis point, unit axis, radius, length, |ω|).
fn drum_geometry(
    sweep: &SweepDir,
    index: usize,
) -> Result<(DVec3, DVec3, f64, f64, f64), GeometryError> {
    let base = sweep.base_scene().ok_or(GeometryError::NoBaseScene)?;
    let loaded = run_scene(sweep, &base, index)?;
    let cyl = |turning: bool| {
        loaded.built.walls.iter().find_map(|w| match &w.shape {
            WallShape::Revolved {
                b, a, r0, r1, len, ..
            } if r0 == r1 && (!turning || w.spin.length() > 0.0) => Some((
                w.point + *b,
                a.normalize(),
                *r0,
                *len,
                w.spin.dot(a.normalize()).abs(),
            )),
            _ => None,
        })
    };
    cyl(true)
        .or_else(|| cyl(false))
        .ok_or(GeometryError::NoWall(
            "drum: a `Cylinder` wall, turning about its axis",
        ))
}

pub fn drum(sweep_dir: &Path, opts: &DrumOpts) -> Result<DrumReport, ReportError> {
    let sweep = SweepDir::open(sweep_dir)?;
    let (mut runs, mut notes) = (Vec::new(), Vec::new());
    for run in &sweep.runs {
        if let Some(why) = status_problem(run) {
            notes.push(format!("{}: left out: {why}", run.folder));
            continue;
        }
        let dir = sweep.dir.join("runs").join(&run.folder);
        let (c, a, radius, len, omega) = drum_geometry(&sweep, run.index)
            .map_err(|m| input(&dir.join("summary.json"), None, m.to_string()))?;
        let snaps_path = dir.join("snapshots.csv");
        let snaps = super::snapshots_of(&dir)?;
        let (ci, ct) = (snaps.require("index")?, snaps.require("time")?);
        let t_end = match snaps.rows.len().checked_sub(1) {
            Some(r) => snaps.f64(r, ct)?,
            None => return Err(input(&snaps_path, None, "no snapshots")),
        };
        let (mut series, mut errs, mut fill) = (Vec::new(), Vec::new(), f64::NAN);
        for r in 0..snaps.rows.len() {
            let t = snaps.f64(r, ct)?;
            if t < opts.skip * t_end {
                continue;
            }
            let index = snaps.u64(r, ci)?;
            let path = dir.join(format!("particles-{index:06}.csv"));
            let p = Csv::read(&path)?;
            let (x, y, z, rad) = (
                p.f64_column("x")?,
                p.f64_column("y")?,
                p.f64_column("z")?,
                p.f64_column("radius")?,
            );
            let beads: Vec<Bead> = (0..x.len()).map(|i| [x[i], y[i], z[i], rad[i]]).collect();
            if fill.is_nan() {
                let v: f64 = rad
                    .iter()
                    .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
                    .sum();
                fill = v / 0.6 / (std::f64::consts::PI * radius * radius * len);
            }
            let s = surface_angle(&beads, c, a, opts.core)
                .map_err(|e| input(&path, None, format!("the free surface: {e}")))?;
            series.push((t, s.angle));
            errs.push(s.err);
        }
        if series.len() < 2 {
            notes.push(format!(
                "{}: left out: fewer than 2 snapshots after {:.0} % of the run",
                run.folder,
                100.0 * opts.skip
            ));
            continue;
        }
        let angles: Vec<f64> = series.iter().map(|s| s.1).collect();
        let (m, spread, err) = mean_sd(&angles);
        runs.push(DrumRun {
            folder: run.folder.clone(),
            params: run_params(&sweep, run),
            angle: m.abs(),
            err,
            spread,
            fit_err: errs.iter().sum::<f64>() / errs.len() as f64,
            snapshots: series.len(),
            window: (series[0].0, series[series.len() - 1].0),
            froude: omega * omega * radius / 9.81,
            fill,
            series,
        });
    }
    if runs.is_empty() {
        notes.push("no completed run to measure".into());
    }
    Ok(DrumReport { runs, notes })
}

pub fn drum_markdown(r: &DrumReport) -> String {
    let cols = [
        "angle [°]",
        "±σ [°]",
        "snapshot sd [°]",
        "fit σ [°]",
        "snapshots",
        "window [s]",
        "Fr",
        "fill",
    ];
    let rows = r.runs.iter().map(|run| {
        (
            run.folder.as_str(),
            &run.params[..],
            vec![
                format!("{:.1}", run.angle),
                format!("{:.1}", run.err),
                format!("{:.1}", run.spread),
                format!("{:.1}", run.fit_err),
                run.snapshots.to_string(),
                format!("{:.2}–{:.2}", run.window.0, run.window.1),
                format!("{:.1e}", run.froude),
                format!("{:.0} %", 100.0 * run.fill),
            ],
        )
    });
    run_table(&cols, rows)
}

/// `drum.md`, and `drum.png`/`.svg`: the angle against the sweep's parameters.
pub fn write_drum(r: &DrumReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let md = write_md(out, "drum.md", &drum_markdown(r))?;
    let rows: Vec<_> = r
        .runs
        .iter()
        .map(|x| (x.params.clone(), x.angle, x.err))
        .collect();
    let (x_name, series) = angle_series(&rows);
    let [png, svg] = write_plot(
        &out.join("drum"),
        "Dynamic angle of repose (rotating drum)",
        &x_name,
        &series,
    )?;
    Ok(vec![md, png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bed in a drum of radius 20 mm about y, below a surface tilted by
    /// `deg` (rising towards +u; for the axis +y, u = z × y = −x). Columns
    /// sit mid-bin so that mirroring the axis mirrors the bins.
    fn bed(deg: f64) -> Vec<Bead> {
        let (r, big_r, t) = (1e-3, 0.02, deg.to_radians().tan());
        let mut v = Vec::new();
        for i in -12..=12 {
            for k in -12..=12 {
                for j in 0..5 {
                    let (x, z) = ((i as f64 + 0.5) * 2.0 * r, k as f64 * 2.0 * r);
                    // u = −x for axis +y.
                    let u = -x;
                    if x.hypot(z) <= big_r - r && z + r <= u * t + 0.002 {
                        v.push([x, j as f64 * 2.0 * r, z, r]);
                    }
                }
            }
        }
        v
    }

    #[test]
    fn surface_angle_recovers_a_tilted_bed() {
        for deg in [20.0, 30.0, 40.0] {
            let s = surface_angle(&bed(deg), DVec3::ZERO, DVec3::Y, 0.6).unwrap();
            assert!((s.angle - deg).abs() < 2.0, "{deg}°: {s:?}");
            // Turning the axis round flips the sign, not the size.
            let f = surface_angle(&bed(deg), DVec3::ZERO, -DVec3::Y, 0.6).unwrap();
            assert!((f.angle + s.angle).abs() < 1e-9, "{f:?} {s:?}");
        }
    }

    #[test]
    fn a_vertical_drum_axis_is_an_error() {
        assert_eq!(
            surface_angle(&bed(30.0), DVec3::ZERO, DVec3::Z, 0.6).unwrap_err(),
            AngleError::VerticalAxis
        );
    }
}
