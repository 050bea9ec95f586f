//! The impact report's numbers: runs scored against the experiment, grouped
//! by impact point (Table 1), ranked (Table 2), by friction set and by chaos
//! ensemble, set beside the paper's with a rank correlation, plus the
//! target's outline for Fig. 7.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::paper::{PAPER_TABLE1, POINT_TOLERANCE, paper_point};
use super::sweep::{LeftOut, SweepDir, parse_tuple, status_problem};
use super::tables::{mean, sample_sd, spearman};
use super::{Csv, ReportError, input};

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
pub(super) enum AimSource {
    Tuple(usize),
    Pair(usize, usize),
}

pub(super) fn find_aim(csv: &Csv) -> Result<(AimSource, String, Option<usize>), ReportError> {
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

pub(super) fn read_aim(csv: &Csv, row: usize, src: &AimSource) -> Result<(f64, f64), ReportError> {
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

/// Why a report could not look something up in the sweep's base scene: the
/// report then goes on without it (a note says why).
#[derive(Debug, thiserror::Error)]
pub(super) enum SceneLookup {
    #[error("the sweep's base scene (sweep.json `base`) was not found")]
    NoBaseScene,
    #[error("sweep.json does not list this run's overrides")]
    NoOverrides,
    #[error(transparent)]
    Scene(#[from] crate::engine::error::SceneError),
    #[error("the base scene has no projectile")]
    NoProjectile,
    #[error("the projectile's target body is not in the scene")]
    NoTarget,
    #[error("the target body has no particles")]
    EmptyTarget,
    #[error("the scene has no body")]
    NoBody,
    #[error("bodies[0] is not read from a body file")]
    NotABodyFile,
    #[error("{}: includes other body files; measure it with --diameter/--thickness", .0.display())]
    Includes(PathBuf),
}

/// The target's top-layer beads as the projectile sees them: projected on
/// the aim plane, offsets from the centre of mass, as scene/build.rs aims.
fn top_layer_outline(sweep: &SweepDir) -> Result<Vec<(f64, f64, f64)>, SceneLookup> {
    let base = sweep.base_scene().ok_or(SceneLookup::NoBaseScene)?;
    let loaded = crate::scene::load(&base, &sweep.fixed_sets())?;
    let pr = loaded
        .scene
        .projectiles
        .first()
        .ok_or(SceneLookup::NoProjectile)?;
    let bi = loaded
        .built
        .body_names
        .iter()
        .position(|n| *n == pr.target)
        .ok_or(SceneLookup::NoTarget)?;
    let members: Vec<_> = loaded
        .built
        .particles
        .iter()
        .filter(|q| q.body == bi as u32 && !q.projectile)
        .collect();
    if members.is_empty() {
        return Err(SceneLookup::EmptyTarget);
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
