//! `sinter bench --gravity`: what the self-gravity tree's accuracy costs.
//!
//! For 10³–10⁵ particles in two distributions — a uniform ball (a rubble
//! pile) and a Plummer sphere (centrally concentrated, like a collapsed or
//! colliding aggregate) — and opening angles θ from 0.2 to 1.0, it measures
//! the force error of the tree against the direct sum (median and 99th
//! percentile of |a_tree − a_direct| / |a_direct| over an evenly strided
//! sample of targets), the error of the total potential energy where the
//! direct sum is affordable, the interactions per particle (a cost that does
//! not depend on the machine) and the time per step (tree build plus walk
//! over every particle, on one thread, in that thread's CPU time, best of
//! the repeats: the machine may be shared, and waiting for a core is not
//! the code's cost). Then how the cost grows with N at fixed θ,
//! against the direct sum's N². It writes a markdown report and log-log
//! plots (`OUT/accuracy-cost-gravity.md`, `OUT/accuracy-cost-gravity/`).
//!
//! Softening ε = 0.05 N^(−1/3) (a twentieth of the mean spacing in a unit
//! ball) keeps the random points' chance close pairs from dominating the
//! force, as the contact law does for real spheres; the direct sum uses the
//! same kernel, so the errors are the tree's alone.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use crate::laws::gravity::direct::direct_one;
use crate::laws::gravity::{Field, Kernel, Octree, direct};
use crate::tools::plot::{AxisOpts, Series, Style, plot_xy};

/// Folder (beside the report) for the plots and `results.json`.
const PLOT_DIR: &str = "accuracy-cost-gravity";

#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("plot {path}: {source}")]
    Plot {
        path: PathBuf,
        source: crate::tools::plot::PlotError,
    },
}

/// The particle distributions of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Dist {
    UniformBall,
    Plummer,
}

impl Dist {
    fn name(self) -> &'static str {
        match self {
            Dist::UniformBall => "uniform ball",
            Dist::Plummer => "Plummer sphere",
        }
    }
}

/// `n` equal masses (total 1) drawn from `dist`, seeded.
pub fn sample(dist: Dist, n: usize, seed: u64) -> (Vec<DVec3>, Vec<f64>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut unit = || loop {
        let p = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l2 = p.length_squared();
        if l2 <= 1.0 && l2 > 1e-12 {
            break p;
        }
    };
    let pos = (0..n)
        .map(|_| match dist {
            Dist::UniformBall => unit(),
            Dist::Plummer => {
                // Inverse of the cumulative mass M(r) = r³/(1 + r²)^(3/2) (scale
                // radius 1), truncated at 20 scale radii; the direction from a
                // uniform point of the unit ball.
                loop {
                    let d = unit();
                    let u = d.length().powi(3).clamp(1e-12, 1.0 - 1e-12);
                    let r = 1.0 / (u.powf(-2.0 / 3.0) - 1.0).sqrt();
                    if r < 20.0 {
                        break d.normalize() * r;
                    }
                }
            }
        })
        .collect();
    (pos, vec![1.0 / n as f64; n])
}

/// The softening the study uses for `n` particles.
pub fn softening(n: usize) -> f64 {
    0.05 * (n as f64).powf(-1.0 / 3.0)
}

/// One (distribution, N, θ) measurement.
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    pub dist: Dist,
    pub n: usize,
    pub theta: f64,
    pub nodes: usize,
    /// Node–particle and particle–particle interactions per particle.
    pub m2p_per_particle: f64,
    pub p2p_per_particle: f64,
    pub build_s: f64,
    pub walk_s: f64,
    pub median_err: f64,
    pub p99_err: f64,
    pub max_err: f64,
    /// |W_tree − W_direct| / |W_direct| (None where the full direct sum was not run).
    pub energy_err: Option<f64>,
}

/// The cost of the direct sum at one N.
#[derive(Debug, Clone, Serialize)]
pub struct DirectCost {
    pub n: usize,
    /// Seconds for every particle (measured, or from a sample × N when `estimated`).
    pub seconds: f64,
    pub estimated: bool,
}

/// CPU time this thread has run \[s\] (Linux: /proc/thread-self/schedstat,
/// in ns), None elsewhere. On a shared machine a thread's CPU time is what
/// the work costs; wall time also counts the waits for a core.
fn thread_cpu() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// A timing covers at least this much CPU time \[s\]: the kernel's CPU clock
/// may tick as coarsely as 4 ms.
const MIN_TIMED: f64 = 0.25;

/// Seconds per call of `f` in thread CPU time (wall time where that is not
/// available): the fastest of `reps` timings, each repeating `f` until
/// [`MIN_TIMED`] has passed; with `f`'s last result.
fn fastest<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps.max(1) {
        let (c0, t0) = (thread_cpu(), Instant::now());
        let mut calls = 0u32;
        let dt = loop {
            out = Some(f());
            calls += 1;
            let dt = match (c0, thread_cpu()) {
                (Some(a), Some(b)) => b - a,
                _ => t0.elapsed().as_secs_f64(),
            };
            if dt >= MIN_TIMED {
                break dt;
            }
        };
        best = best.min(dt / calls as f64);
    }
    (best, out.expect("at least one call"))
}

/// Relative errors at the sampled targets, sorted.
fn errors(f: &Field, exact: &[(usize, DVec3)]) -> Vec<f64> {
    let mut e: Vec<f64> = exact
        .iter()
        .map(|(i, a)| (f.acc[*i] - *a).length() / a.length())
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The study's settings.
pub struct Settings {
    pub sizes: Vec<usize>,
    pub thetas: Vec<f64>,
    /// Sizes of the cost-growth series (at `growth_theta`).
    pub growth_sizes: Vec<usize>,
    pub growth_theta: f64,
    /// Targets compared against the direct sum.
    pub samples: usize,
    /// Largest N for which the full direct sum (and so the energy error) is run.
    pub full_direct_max: usize,
    pub reps: usize,
}

impl Settings {
    pub fn new(quick: bool) -> Settings {
        if quick {
            Settings {
                sizes: vec![1_000, 10_000],
                thetas: vec![0.3, 0.5, 0.8],
                growth_sizes: vec![1_000, 3_000, 10_000],
                growth_theta: 0.5,
                samples: 200,
                full_direct_max: 10_000,
                reps: 1,
            }
        } else {
            Settings {
                sizes: vec![1_000, 10_000, 100_000],
                thetas: vec![0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0],
                growth_sizes: vec![1_000, 3_000, 10_000, 30_000, 100_000],
                growth_theta: 0.5,
                samples: 1_000,
                full_direct_max: 10_000,
                reps: 3,
            }
        }
    }
}

/// Everything the study measured.
#[derive(Debug, Clone, Serialize)]
pub struct Results {
    pub points: Vec<Point>,
    /// (N, build + walk seconds) at `growth_theta`, uniform ball.
    pub growth: Vec<(usize, f64)>,
    pub growth_theta: f64,
    pub direct: Vec<DirectCost>,
    pub samples: usize,
}

/// Run the measurements (single-threaded kernels: the cost per particle-step).
pub fn measure(s: &Settings, log: &mut dyn FnMut(&str)) -> Results {
    let mut points = Vec::new();
    let mut direct_cost = Vec::new();
    let mut tree = Octree::new();
    for dist in [Dist::UniformBall, Dist::Plummer] {
        for &n in &s.sizes {
            let (pos, mass) = sample(dist, n, n as u64);
            let k = Kernel::new(1.0, softening(n));
            // Every (n / samples)-th particle: a deterministic, unbiased sample.
            let stride = (n / s.samples.min(n)).max(1);
            let targets: Vec<usize> = (0..n).step_by(stride).collect();
            let (w_exact, exact) = if n <= s.full_direct_max {
                let (secs, f) =
                    fastest(1, || direct(&pos, &mass, k, false).expect("lengths agree"));
                if dist == Dist::UniformBall {
                    direct_cost.push(DirectCost {
                        n,
                        seconds: secs,
                        estimated: false,
                    });
                }
                let ex = targets.iter().map(|&i| (i, f.acc[i])).collect::<Vec<_>>();
                (Some(f.potential_energy(&mass)), ex)
            } else {
                let (secs, ex) = fastest(1, || {
                    targets
                        .iter()
                        .map(|&i| (i, direct_one(&pos, &mass, k, i).0))
                        .collect::<Vec<_>>()
                });
                if dist == Dist::UniformBall {
                    direct_cost.push(DirectCost {
                        n,
                        seconds: secs * n as f64 / targets.len() as f64,
                        estimated: true,
                    });
                }
                (None, ex)
            };
            for &theta in &s.thetas {
                let (build_s, ()) = fastest(s.reps, || {
                    tree.build(&pos, &mass, theta).expect("valid θ");
                });
                let (walk_s, f) = fastest(s.reps, || tree.field(k, false));
                let e = errors(&f, &exact);
                let (m2p, p2p) = tree.interactions();
                let p = Point {
                    dist,
                    n,
                    theta,
                    nodes: tree.node_count(),
                    m2p_per_particle: m2p as f64 / n as f64,
                    p2p_per_particle: p2p as f64 / n as f64,
                    build_s,
                    walk_s,
                    median_err: quantile(&e, 0.5),
                    p99_err: quantile(&e, 0.99),
                    max_err: *e.last().expect("samples"),
                    energy_err: w_exact.map(|w| ((f.potential_energy(&mass) - w) / w).abs()),
                };
                log(&format!(
                    "{} N={n} θ={theta}: {:.2} ms/step, {:.0}+{:.0} interactions, median {:.2e}, p99 {:.2e}",
                    dist.name(),
                    1e3 * (p.build_s + p.walk_s),
                    p.m2p_per_particle,
                    p.p2p_per_particle,
                    p.median_err,
                    p.p99_err
                ));
                points.push(p);
            }
        }
    }
    let mut growth = Vec::new();
    for &n in &s.growth_sizes {
        let (pos, mass) = sample(Dist::UniformBall, n, n as u64);
        let k = Kernel::new(1.0, softening(n));
        let (secs, _) = fastest(s.reps, || {
            tree.build(&pos, &mass, s.growth_theta).expect("valid θ");
            tree.field(k, false)
        });
        log(&format!("growth N={n}: {:.2} ms/step", 1e3 * secs));
        growth.push((n, secs));
    }
    Results {
        points,
        growth,
        growth_theta: s.growth_theta,
        direct: direct_cost,
        samples: s.samples,
    }
}

/// Least-squares slope of log y against log x.
pub fn log_slope(pts: &[(f64, f64)]) -> f64 {
    let l: Vec<(f64, f64)> = pts.iter().map(|(x, y)| (x.ln(), y.ln())).collect();
    let n = l.len() as f64;
    let (mx, my) = (
        l.iter().map(|p| p.0).sum::<f64>() / n,
        l.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = l.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

/// Draw the plots into `dir` and return the markdown report.
pub fn report(r: &Results, dir: &Path, rel: &str, command: &str) -> Result<String, StudyError> {
    let plot = |stem: &str, title: &str, xl: &str, yl: &str, series: &[Series]| {
        let path = dir.join(stem);
        plot_xy(
            &path,
            title,
            xl,
            yl,
            series,
            &AxisOpts {
                log_x: true,
                log_y: true,
                ..Default::default()
            },
        )
        .map_err(|source| StudyError::Plot { path, source })
    };
    let mut err_series = Vec::new();
    let mut cost_series = Vec::new();
    let sizes: Vec<usize> = {
        let mut v: Vec<usize> = r.points.iter().map(|p| p.n).collect();
        v.dedup();
        v.sort();
        v.dedup();
        v
    };
    for dist in [Dist::UniformBall, Dist::Plummer] {
        for &n in &sizes {
            let pts: Vec<&Point> = r
                .points
                .iter()
                .filter(|p| p.dist == dist && p.n == n)
                .collect();
            if pts.is_empty() {
                continue;
            }
            let tag = format!("{}, N = {n:.0e}", dist.name());
            err_series.push(Series::new(
                format!("median, {tag}"),
                pts.iter().map(|p| (p.theta, p.median_err)).collect(),
                Style::LinePoints,
            ));
            if dist == Dist::UniformBall {
                err_series.push(Series::new(
                    format!("99th pct, {tag}"),
                    pts.iter().map(|p| (p.theta, p.p99_err)).collect(),
                    Style::Points,
                ));
            }
            cost_series.push(Series::new(
                tag,
                pts.iter()
                    .map(|p| (1e6 * (p.build_s + p.walk_s) / n as f64, p.median_err))
                    .collect(),
                Style::LinePoints,
            ));
        }
    }
    plot(
        "error-vs-theta",
        "Tree force error against the direct sum",
        "opening angle θ",
        "relative force error",
        &err_series,
    )?;
    plot(
        "error-vs-cost",
        "Median force error against cost",
        "µs per particle per step (1 thread)",
        "median relative force error",
        &cost_series,
    )?;
    let g: Vec<(f64, f64)> = r.growth.iter().map(|&(n, s)| (n as f64, s)).collect();
    let d: Vec<(f64, f64)> = r.direct.iter().map(|c| (c.n as f64, c.seconds)).collect();
    let nlogn: Vec<(f64, f64)> = match g.first() {
        Some(&(n0, t0)) => g
            .iter()
            .map(|&(n, _)| (n, t0 * n * n.log2() / (n0 * n0.log2())))
            .collect(),
        None => Vec::new(),
    };
    plot(
        "cost-vs-n",
        "Time per step against N (uniform ball, 1 thread)",
        "particles N",
        "seconds per step",
        &[
            Series::new(
                format!("tree θ = {}", r.growth_theta),
                g.clone(),
                Style::LinePoints,
            ),
            Series::new("direct sum", d.clone(), Style::LinePoints),
            Series::new(
                "∝ N log N (through the first tree point)",
                nlogn,
                Style::Line,
            ),
        ],
    )?;

    let mut md = String::new();
    let _ = writeln!(md, "# Self-gravity: accuracy against cost\n");
    let _ = writeln!(
        md,
        "Regenerate with `{command}` (writes this file and `{rel}/`). One thread, \
         G = 1, total mass 1, softening ε = 0.05 N^(−1/3) for tree and direct sum alike; \
         errors are |a_tree − a_direct| / |a_direct| over {} evenly strided targets; \
         times are the thread CPU time (fastest of the repeats) of a tree build plus a walk over every particle \
         (the self-gravity cost of one step); ΔW/W is the error of the total potential \
         energy where the full direct sum was run.\n",
        r.samples
    );
    let _ = writeln!(
        md,
        "| distribution | N | θ | nodes | node / particle interactions per particle | build [ms] | walk [ms] | µs/particle | median error | 99th pct | max | ΔW/W |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in &r.points {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.0} / {:.0} | {:.2} | {:.2} | {:.2} | {:.2e} | {:.2e} | {:.2e} | {} |",
            p.dist.name(),
            p.n,
            p.theta,
            p.nodes,
            p.m2p_per_particle,
            p.p2p_per_particle,
            1e3 * p.build_s,
            1e3 * p.walk_s,
            1e6 * (p.build_s + p.walk_s) / p.n as f64,
            p.median_err,
            p.p99_err,
            p.max_err,
            p.energy_err.map_or("—".to_string(), |e| format!("{e:.1e}"))
        );
    }
    let _ = writeln!(
        md,
        "\n![error against θ]({rel}/error-vs-theta.png)\n\n![error against cost]({rel}/error-vs-cost.png)\n"
    );
    let _ = writeln!(md, "## Cost against N\n");
    let _ = writeln!(
        md,
        "| N | tree θ = {} [ms/step] | tree / (N log₂ N) [ns] | direct [ms/step] | direct / tree |",
        r.growth_theta
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for &(n, s) in &r.growth {
        let dc = r.direct.iter().find(|c| c.n == n);
        let nf = n as f64;
        let _ = writeln!(
            md,
            "| {n} | {:.2} | {:.1} | {} | {} |",
            1e3 * s,
            1e9 * s / (nf * nf.log2()),
            dc.map_or("—".into(), |c| format!(
                "{:.1}{}",
                1e3 * c.seconds,
                if c.estimated { " (from a sample)" } else { "" }
            )),
            dc.map_or("—".into(), |c| format!("{:.0}", c.seconds / s)),
        );
    }
    if g.len() >= 2 {
        let _ = writeln!(
            md,
            "\nLog-log slope of the tree's time per step against N: {:.2} (N log N over this range: {:.2}); the direct sum's: {}.\n",
            log_slope(&g),
            log_slope(
                &g.iter()
                    .map(|&(n, _)| (n, n * n.log2()))
                    .collect::<Vec<_>>()
            ),
            if d.len() >= 2 {
                format!("{:.2}", log_slope(&d))
            } else {
                "—".into()
            }
        );
    }
    let _ = writeln!(md, "![cost against N]({rel}/cost-vs-n.png)\n");
    Ok(md)
}

/// The CLI entry point: measure, then write `OUT/accuracy-cost-gravity.md`,
/// its plots and `results.json` (and `json`, if given).
pub fn main(quick: bool, out: &Path, json: Option<&Path>) -> ExitCode {
    match run(quick, out, json) {
        Ok(md) => {
            eprintln!("gravity study: wrote {}", md.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(4)
        }
    }
}

fn run(quick: bool, out: &Path, json: Option<&Path>) -> Result<PathBuf, StudyError> {
    let dir = out.join(PLOT_DIR);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| StudyError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let t0 = Instant::now();
    let load = std::fs::read_to_string("/proc/loadavg").ok();
    let r = crate::engine::threads::with_threads(Some(1), || {
        measure(&Settings::new(quick), &mut |s| {
            eprintln!("gravity study: {s}")
        })
    })
    .map_err(|e| StudyError::Io {
        path: dir.clone(),
        source: std::io::Error::other(e),
    })?;
    let command = if quick {
        "sinter bench --gravity --quick"
    } else {
        "sinter bench --gravity"
    };
    let mut md = report(&r, &dir, PLOT_DIR, command)?;
    let _ = writeln!(
        md,
        "Measured in {:.0} s wall with sinter {} ({}){}.",
        t0.elapsed().as_secs_f64(),
        env!("CARGO_PKG_VERSION"),
        crate::io::summary::GIT_COMMIT,
        load.map_or(String::new(), |l| format!(
            "; load average at the start {} (a shared machine: CPU times count only this thread's time on a core, but cores shared with other work run slower)",
            l.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
        ))
    );
    let text = serde_json::to_string_pretty(&r).expect("results serialise");
    let results = dir.join("results.json");
    crate::io::output::atomic_write(&results, text.as_bytes()).map_err(io(&results))?;
    if let Some(j) = json {
        crate::io::output::atomic_write(j, text.as_bytes()).map_err(io(j))?;
    }
    let path = out.join("accuracy-cost-gravity.md");
    crate::io::output::atomic_write(&path, md.as_bytes()).map_err(io(&path))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_seeded_and_the_plummer_sphere_has_half_its_mass_inside_1_3_scale_radii() {
        let (a, _) = sample(Dist::Plummer, 4000, 1);
        let (b, m) = sample(Dist::Plummer, 4000, 1);
        assert_eq!(a, b);
        assert!((m.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Half-mass radius of a Plummer sphere: (2^(2/3) − 1)^(−1/2) ≈ 1.305.
        let inside = a.iter().filter(|p| p.length() < 1.305).count() as f64 / 4000.0;
        assert!((inside - 0.5).abs() < 0.03, "{inside}");
        let (u, _) = sample(Dist::UniformBall, 4000, 2);
        let inside = u.iter().filter(|p| p.length() < 0.5f64.cbrt()).count() as f64 / 4000.0;
        assert!((inside - 0.5).abs() < 0.03, "{inside}");
    }

    #[test]
    fn a_quick_study_reports_errors_that_fall_with_theta_and_writes_its_plots() {
        let s = Settings {
            sizes: vec![600],
            thetas: vec![0.3, 0.8],
            growth_sizes: vec![300, 600],
            growth_theta: 0.5,
            samples: 100,
            full_direct_max: 600,
            reps: 1,
        };
        let r = measure(&s, &mut |_| {});
        assert_eq!(r.points.len(), 4);
        for d in [Dist::UniformBall, Dist::Plummer] {
            let p: Vec<&Point> = r.points.iter().filter(|p| p.dist == d).collect();
            assert!(p[0].median_err < p[1].median_err, "{p:?}");
            assert!(
                p[1].median_err < 1e-2 && p[1].energy_err.unwrap() < 1e-3,
                "{p:?}"
            );
        }
        let dir = std::env::temp_dir().join(format!("sinter-gstudy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let md = report(&r, &dir, "x", "cmd").unwrap();
        assert!(md.contains("| uniform ball | 600 | 0.3 |"), "{md}");
        assert!(dir.join("cost-vs-n.png").is_file());
        let _ = std::fs::remove_dir_all(&dir);
        assert!((log_slope(&[(1.0, 2.0), (10.0, 200.0)]) - 2.0).abs() < 1e-12);
    }
}
