//! `sinter report hopper`: a hopper-discharge sweep against Beverloo's law.
//!
//! Per run, the discharged mass M(t) is the mass of the particles whose
//! centres are below the floor by `below` in each snapshot; the steady flow
//! rate W is the slope of a least-squares line through M(t) over the steady
//! window (from `skip` of the run on, while at least a third of the fill is
//! still above the floor), with the slope's standard error. The orifice
//! diameter D, the floor's height and the silo radius come from the run's
//! scene (the `Disk` wall with an `inner_radius`, and the `Cylinder`); the
//! bead diameter d and the bulk density ρ_b are measured on the first
//! snapshot (ρ_b as the solid fraction of the bed's core times the beads'
//! density). Beverloo, W = C ρ_b √g (D − k d)^{5/2}, is linear in D as
//! W^{2/5} = a D + b with a = (C ρ_b √g)^{2/5} and b = −a k d: a weighted
//! straight-line fit gives C and k and, through the fit's covariance,
//! their uncertainties.

use std::path::{Path, PathBuf};

use super::{Csv, GeometryError, ReportError, SweepDir, input, run_scene};
use crate::engine::walls::WallShape;
use crate::tools::plot::{AxisOpts, Series, Style, plot_xy};

#[derive(Debug, Clone, Copy)]
pub struct HopperOpts {
    /// Below the floor by this much a particle counts as discharged \[m\].
    pub below: f64,
    /// Fraction of each run's duration left out as the start-up transient.
    pub skip: f64,
}

impl Default for HopperOpts {
    fn default() -> Self {
        HopperOpts {
            below: 5e-3,
            skip: 0.25,
        }
    }
}

/// One orifice.
#[derive(Debug, Clone)]
pub struct HopperRun {
    pub folder: String,
    /// Orifice diameter \[m\].
    pub d_orifice: f64,
    /// Mean bead diameter \[m\].
    pub d_bead: f64,
    /// Bulk density \[kg/m³\].
    pub rho_b: f64,
    /// Steady mass flow rate and its standard error \[kg/s\].
    pub w: f64,
    pub w_err: f64,
    /// Points in the fit, and its window \[s\].
    pub points: usize,
    pub window: (f64, f64),
    /// (time, discharged mass) of every snapshot.
    pub series: Vec<(f64, f64)>,
}

#[derive(Debug, Clone)]
pub struct HopperReport {
    pub runs: Vec<HopperRun>,
    /// Beverloo's C and k with their standard errors (None below 3 runs).
    pub fit: Option<((f64, f64), (f64, f64))>,
    pub g: f64,
    pub notes: Vec<String>,
}

/// Weighted least-squares line y = a x + b: ((a, b), covariance
/// [[σ_a², c], [c, σ_b²]]). With `sigma` None the weights are equal and the
/// covariance is scaled by the residuals' variance (the slope's standard
/// error of an ordinary fit).
pub(super) fn line_fit(
    x: &[f64],
    y: &[f64],
    sigma: Option<&[f64]>,
) -> Option<((f64, f64), [f64; 3])> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let w: Vec<f64> = match sigma {
        Some(s) => s.iter().map(|s| 1.0 / (s * s)).collect(),
        None => vec![1.0; n],
    };
    let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        sw += w[i];
        sx += w[i] * x[i];
        sy += w[i] * y[i];
        sxx += w[i] * x[i] * x[i];
        sxy += w[i] * x[i] * y[i];
    }
    let det = sw * sxx - sx * sx;
    if det <= 0.0 {
        return None;
    }
    let a = (sw * sxy - sx * sy) / det;
    let b = (sxx * sy - sx * sxy) / det;
    let scale = if sigma.is_none() {
        if n < 3 {
            return None;
        }
        let rss: f64 = (0..n).map(|i| (y[i] - a * x[i] - b).powi(2)).sum();
        rss / (n - 2) as f64
    } else {
        1.0
    };
    Some((
        (a, b),
        [scale * sw / det, -scale * sx / det, scale * sxx / det],
    ))
}

/// Orifice diameter, floor height and silo radius from a run's scene.
fn geometry(sweep: &SweepDir, index: usize) -> Result<(f64, f64, Option<f64>), GeometryError> {
    let base = sweep.base_scene().ok_or(GeometryError::NoBaseScene)?;
    let loaded = run_scene(sweep, &base, index)?;
    let (mut orifice, mut silo) = (None, None);
    for w in &loaded.built.walls {
        match &w.shape {
            WallShape::Disk { c, n, r_in, .. } if *r_in > 0.0 => {
                orifice = Some((2.0 * r_in, (w.point + *c).dot(*n)));
            }
            WallShape::Revolved { r0, r1, .. } if r0 == r1 => silo = Some(*r0),
            _ => {}
        }
    }
    let (d, floor) = orifice.ok_or(GeometryError::NoWall(
        "orifice: a `Disk` wall with `inner_radius` > 0, the silo's floor",
    ))?;
    Ok((d, floor, silo))
}

/// What the snapshots of one run say.
struct Discharge {
    /// (time, discharged mass) per snapshot.
    series: Vec<(f64, f64)>,
    /// Mean bead diameter and the solid fraction of the bed's core, at the start.
    d_bead: f64,
    phi: f64,
    /// Mass of all the beads.
    total: f64,
}

fn discharge(
    dir: &Path,
    floor: f64,
    below: f64,
    silo: Option<f64>,
) -> Result<Discharge, ReportError> {
    let snaps = super::snapshots_of(dir)?;
    let (ci, ct) = (snaps.require("index")?, snaps.require("time")?);
    let mut series = Vec::new();
    let (mut d_bead, mut phi, mut total) = (f64::NAN, f64::NAN, 0.0);
    for r in 0..snaps.rows.len() {
        let index = snaps.u64(r, ci)?;
        let t = snaps.f64(r, ct)?;
        let path = dir.join(format!("particles-{index:06}.csv"));
        let p = Csv::read(&path)?;
        let (z, m, rad) = (
            p.f64_column("z")?,
            p.f64_column("mass")?,
            p.f64_column("radius")?,
        );
        let out: f64 = (0..z.len())
            .filter(|&i| z[i] < floor - below)
            .map(|i| m[i])
            .sum();
        if r == 0 {
            total = m.iter().sum();
            d_bead = 2.0 * rad.iter().sum::<f64>() / rad.len().max(1) as f64;
            // The core of the bed: 2 d from the floor and the silo's wall,
            // 3 d below the top, where the walls do not order the packing.
            let (x, y) = (p.f64_column("x")?, p.f64_column("y")?);
            let mut zs: Vec<f64> = z.iter().copied().filter(|&v| v > floor).collect();
            zs.sort_by(f64::total_cmp);
            if let (Some(rs), Some(&top)) = (silo, zs.get(zs.len() * 95 / 100)) {
                let (r_core, z0, z1) =
                    (rs - 2.0 * d_bead, floor + 2.0 * d_bead, top - 3.0 * d_bead);
                if r_core > 0.0 && z1 > z0 {
                    let vol: f64 = (0..z.len())
                        .filter(|&i| x[i].hypot(y[i]) < r_core && z[i] > z0 && z[i] < z1)
                        .map(|i| 4.0 / 3.0 * std::f64::consts::PI * rad[i].powi(3))
                        .sum();
                    phi = vol / (std::f64::consts::PI * r_core * r_core * (z1 - z0));
                }
            }
        }
        series.push((t, out));
    }
    Ok(Discharge {
        series,
        d_bead,
        phi,
        total,
    })
}

pub fn hopper(sweep_dir: &Path, opts: &HopperOpts) -> Result<HopperReport, ReportError> {
    let sweep = SweepDir::open(sweep_dir)?;
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    let g = 9.81;
    for run in &sweep.runs {
        if let Some(why) = super::sweep::status_problem(run) {
            notes.push(format!("{}: left out: {why}", run.folder));
            continue;
        }
        let dir = sweep.dir.join("runs").join(&run.folder);
        let (d_orifice, floor, silo) = geometry(&sweep, run.index)
            .map_err(|m| input(&dir.join("summary.json"), None, m.to_string()))?;
        let Discharge {
            series,
            d_bead,
            phi,
            total,
        } = discharge(&dir, floor, opts.below, silo)?;
        let density = {
            // Bead density from the first snapshot's masses and radii.
            let p = Csv::read(&dir.join("particles-000000.csv"))?;
            let (m, r) = (p.f64_column("mass")?, p.f64_column("radius")?);
            m.iter().sum::<f64>()
                / r.iter()
                    .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
                    .sum::<f64>()
        };
        let t_end = series.last().map_or(0.0, |s| s.0);
        let t0 = opts.skip * t_end;
        let steady: Vec<(f64, f64)> = series
            .iter()
            .copied()
            .filter(|&(t, m)| t >= t0 && m <= 2.0 / 3.0 * total)
            .collect();
        let (x, y): (Vec<f64>, Vec<f64>) = steady.iter().copied().unzip();
        let Some(((w, _), cov)) = line_fit(&x, &y, None) else {
            notes.push(format!(
                "{}: left out: fewer than 3 snapshots in the steady window",
                run.folder
            ));
            continue;
        };
        runs.push(HopperRun {
            folder: run.folder.clone(),
            d_orifice,
            d_bead,
            rho_b: phi * density,
            w,
            w_err: cov[0].sqrt(),
            points: steady.len(),
            window: (x[0], x[x.len() - 1]),
            series,
        });
    }
    runs.sort_by(|a, b| a.d_orifice.total_cmp(&b.d_orifice));
    let fit = beverloo(&runs, g);
    if fit.is_none() {
        notes.push("Beverloo's C and k need at least 3 orifices with a flow".to_string());
    }
    Ok(HopperReport {
        runs,
        fit,
        g,
        notes,
    })
}

/// C and k, each with its standard error, from W^{2/5} = a D + b.
fn beverloo(runs: &[HopperRun], g: f64) -> Option<((f64, f64), (f64, f64))> {
    let ok: Vec<&HopperRun> = runs.iter().filter(|r| r.w > 0.0).collect();
    if ok.len() < 3 {
        return None;
    }
    let x: Vec<f64> = ok.iter().map(|r| r.d_orifice).collect();
    let y: Vec<f64> = ok.iter().map(|r| r.w.powf(0.4)).collect();
    // σ(W^{2/5}) = (2/5) W^{-3/5} σ_W; a zero σ_W (an exact line) gets a tiny floor.
    let s: Vec<f64> = ok
        .iter()
        .map(|r| (0.4 * r.w.powf(-0.6) * r.w_err).max(1e-12))
        .collect();
    // Scale by the reduced χ² when the points scatter more than their
    // errors say (a W^{2/5} linear in D is Beverloo's claim, not a given).
    let ((a, b), cov) = line_fit(&x, &y, Some(&s))?;
    let chi2: f64 = (0..x.len())
        .map(|i| ((y[i] - a * x[i] - b) / s[i]).powi(2))
        .sum::<f64>()
        / (x.len() - 2).max(1) as f64;
    let f = chi2.max(1.0);
    let (vaa, vab, vbb) = (cov[0] * f, cov[1] * f, cov[2] * f);
    let d = ok.iter().map(|r| r.d_bead).sum::<f64>() / ok.len() as f64;
    let rho = ok.iter().map(|r| r.rho_b).sum::<f64>() / ok.len() as f64;
    let c = a.powf(2.5) / (rho * g.sqrt());
    let k = -b / (a * d);
    // Propagation: ∂C/∂a = 2.5 C / a; ∂k/∂a = b/(a² d), ∂k/∂b = −1/(a d).
    let dc = 2.5 * c / a * vaa.sqrt();
    let (ka, kb) = (b / (a * a * d), -1.0 / (a * d));
    let dk = (ka * ka * vaa + 2.0 * ka * kb * vab + kb * kb * vbb).sqrt();
    Some(((c, dc), (k, dk)))
}

pub fn hopper_markdown(r: &HopperReport) -> String {
    let mut s = String::from(
        "| run | D [mm] | D/d | ρ_b [kg/m³] | W [g/s] | ±σ_W [g/s] | points | window [s] |\n|---|---|---|---|---|---|---|---|\n",
    );
    for run in &r.runs {
        s.push_str(&format!(
            "| {} | {:.2} | {:.2} | {:.0} | {:.3} | {:.3} | {} | {:.3}–{:.3} |\n",
            run.folder,
            run.d_orifice * 1e3,
            run.d_orifice / run.d_bead,
            run.rho_b,
            run.w * 1e3,
            run.w_err * 1e3,
            run.points,
            run.window.0,
            run.window.1
        ));
    }
    if let Some(((c, dc), (k, dk))) = r.fit {
        s.push_str(&format!(
            "\nBeverloo fit W = C ρ_b √g (D − k d)^(5/2): C = {c:.3} ± {dc:.3}, k = {k:.2} ± {dk:.2} (typical: C ≈ 0.55–0.65, k ≈ 1.3–2)\n"
        ));
    }
    s
}

/// `hopper.md`, and `hopper.png`/`.svg`: W against D with the fitted law.
pub fn write_hopper(r: &HopperReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let md = out.join("hopper.md");
    std::fs::write(&md, hopper_markdown(r)).map_err(|source| ReportError::Write {
        path: md.clone(),
        source,
    })?;
    let pts: Vec<(f64, f64)> = r
        .runs
        .iter()
        .map(|x| (x.d_orifice * 1e3, x.w * 1e3))
        .collect();
    let errs: Vec<f64> = r.runs.iter().map(|x| x.w_err * 1e3).collect();
    let mut series = vec![Series::new("measured W", pts, Style::Points).with_y_err(errs)];
    if let (Some(((c, _), (k, _))), Some(first), Some(last)) =
        (r.fit, r.runs.first(), r.runs.last())
    {
        let d = r.runs.iter().map(|x| x.d_bead).sum::<f64>() / r.runs.len() as f64;
        let rho = r.runs.iter().map(|x| x.rho_b).sum::<f64>() / r.runs.len() as f64;
        let (lo, hi) = (first.d_orifice.min(k * d * 1.05), last.d_orifice * 1.05);
        let curve = (0..=60)
            .map(|i| {
                let dd = lo + (hi - lo) * i as f64 / 60.0;
                let w = c * rho * r.g.sqrt() * (dd - k * d).max(0.0).powf(2.5);
                (dd * 1e3, w * 1e3)
            })
            .collect();
        series.push(Series::new(
            format!("Beverloo C = {c:.3}, k = {k:.2}"),
            curve,
            Style::Line,
        ));
    }
    let stem = out.join("hopper");
    plot_xy(
        &stem,
        "Hopper discharge against Beverloo",
        "orifice diameter D [mm]",
        "mass flow rate W [g/s]",
        &series,
        &AxisOpts::default(),
    )
    .map_err(|source| ReportError::Plot {
        path: stem.clone(),
        source,
    })?;
    Ok(vec![
        md,
        stem.with_extension("png"),
        stem.with_extension("svg"),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(d: f64, w: f64) -> HopperRun {
        HopperRun {
            folder: String::new(),
            d_orifice: d,
            d_bead: 2e-3,
            rho_b: 1500.0,
            w,
            w_err: 1e-3 * w,
            points: 10,
            window: (0.0, 1.0),
            series: Vec::new(),
        }
    }

    #[test]
    fn beverloo_fit_recovers_c_and_k_of_exact_flows() {
        let (c, k, g) = (0.58, 1.4, 9.81f64);
        let runs: Vec<HopperRun> = [10e-3, 12e-3, 14e-3, 16e-3]
            .iter()
            .map(|&d| run(d, c * 1500.0 * g.sqrt() * (d - k * 2e-3f64).powf(2.5)))
            .collect();
        let ((cf, dc), (kf, dk)) = beverloo(&runs, g).unwrap();
        assert!((cf - c).abs() < 1e-9 && (kf - k).abs() < 1e-9, "{cf} {kf}");
        assert!(dc > 0.0 && dk > 0.0 && dc < 0.01 && dk < 0.05);
    }

    #[test]
    fn line_fit_slope_error_matches_the_textbook_form() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [0.1, 0.9, 2.1, 2.9];
        let ((a, _), cov) = line_fit(&x, &y, None).unwrap();
        assert!((a - 0.96).abs() < 1e-12);
        // σ_a² = s² / Σ(x − x̄)², s² = RSS / (n − 2).
        let rss: f64 = [0.1 - 0.06f64, 0.9 - 1.02, 2.1 - 1.98, 2.9 - 2.94]
            .iter()
            .map(|r| r * r)
            .sum();
        assert!((cov[0] - rss / 2.0 / 5.0).abs() < 1e-12);
    }
}
