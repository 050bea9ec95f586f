//! Reading a run directory: which snapshots exist and when they were
//! taken, the final step, one frame's particles and intact bonds, and the
//! walls' positions and normals over time. Everything `sinter render` knows
//! about a run comes from here, and every CSV goes through `io::csv`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::layout::fmt_time;
use super::{ColorArg, RenderArgs, RenderError};
use crate::engine::walls::WallShape;
use crate::io::csv::{Csv, Options};

/// One row of `snapshots.csv`.
#[derive(Debug, Clone, Copy)]
pub(super) struct SnapRow {
    pub(super) index: u64,
    pub(super) step: u64,
    pub(super) time: f64,
}

/// A state to draw: a snapshot or the final state, with its step and time
/// where the run's files say.
#[derive(Debug, Clone, Copy)]
pub(super) struct FrameRef {
    /// `None` is the final state.
    pub(super) index: Option<u64>,
    pub(super) step: Option<u64>,
    pub(super) time: Option<f64>,
}

impl FrameRef {
    fn suffix(&self) -> String {
        self.index.map_or(String::new(), |k| format!("-{k:06}"))
    }
    pub(super) fn particles(&self, dir: &Path) -> PathBuf {
        dir.join(format!("particles{}.csv", self.suffix()))
    }
    fn bonds(&self, dir: &Path) -> PathBuf {
        dir.join(format!("bonds{}.csv", self.suffix()))
    }
    pub(super) fn describe(&self) -> String {
        let what = match self.index {
            Some(k) => format!("snapshot {k}"),
            None => "the final state".to_string(),
        };
        match (self.step, self.time) {
            (Some(s), Some(t)) => format!("{what} (step {s}, t = {})", fmt_time(t)),
            _ => what,
        }
    }
}

pub(super) struct RunFiles {
    pub(super) dir: PathBuf,
    /// Sorted by index.
    snapshots: Vec<SnapRow>,
    /// Step and time of the final state, when known.
    end: Option<(u64, f64)>,
    has_final: bool,
}

impl RunFiles {
    pub(super) fn open(dir: &Path) -> Result<RunFiles, RenderError> {
        if !dir.is_dir() {
            return Err(RenderError::NotADirectory(dir.to_path_buf()));
        }
        let snapshots = read_snapshots(&dir.join("snapshots.csv"))?;
        let has_final = dir.join("particles.csv").is_file();
        let end = final_step(dir);
        if snapshots.is_empty() && !has_final {
            return Err(RenderError::NotARun(dir.to_path_buf()));
        }
        Ok(RunFiles {
            dir: dir.to_path_buf(),
            snapshots,
            end,
            has_final,
        })
    }

    fn final_ref(&self) -> FrameRef {
        FrameRef {
            index: None,
            step: self.end.map(|e| e.0),
            time: self.end.map(|e| e.1),
        }
    }

    fn snap_ref(row: &SnapRow) -> FrameRef {
        FrameRef {
            index: Some(row.index),
            step: Some(row.step),
            time: Some(row.time),
        }
    }

    /// The frame the flags ask for.
    pub(super) fn select(&self, args: &RenderArgs) -> Result<FrameRef, RenderError> {
        let frame = if let Some(k) = args.index {
            match self.snapshots.iter().find(|r| r.index == k) {
                Some(r) => Self::snap_ref(r),
                None if self.dir.join(format!("particles-{k:06}.csv")).is_file() => FrameRef {
                    index: Some(k),
                    step: None,
                    time: None,
                },
                None => {
                    return Err(RenderError::NoSnapshot {
                        dir: self.dir.clone(),
                        index: k,
                        listed: self.snapshot_range(),
                    });
                }
            }
        } else if let Some(n) = args.step {
            self.nearest(n)?
        } else if args.final_state || self.has_final {
            if !self.has_final {
                return Err(RenderError::NoFinalState(self.dir.clone()));
            }
            self.final_ref()
        } else {
            let last = self.snapshots.last().expect("open() checked");
            eprintln!(
                "note: {} has no final state yet (no particles.csv); using the last snapshot",
                self.dir.display()
            );
            Self::snap_ref(last)
        };
        let p = frame.particles(&self.dir);
        if !p.is_file() {
            return Err(RenderError::NoSuchFile(p));
        }
        Ok(frame)
    }

    fn snapshot_range(&self) -> String {
        match (self.snapshots.first(), self.snapshots.last()) {
            (Some(a), Some(b)) => format!(" (snapshots.csv lists {} to {})", a.index, b.index),
            _ => " (no snapshots.csv)".to_string(),
        }
    }

    /// The snapshot (or final state) whose step is nearest `n`, the earlier
    /// on a tie, and a snapshot before an equal-step final state (it has
    /// its own numbered files). Steps past the end of the run are an error,
    /// not silently the last frame.
    fn nearest(&self, n: u64) -> Result<FrameRef, RenderError> {
        let mut cands: Vec<FrameRef> = self.snapshots.iter().map(Self::snap_ref).collect();
        if self.has_final
            && let Some((s, _)) = self.end
            && self.snapshots.last().is_none_or(|r| r.step < s)
        {
            cands.push(self.final_ref());
        }
        if cands.is_empty() {
            return Err(RenderError::StepUnknown(self.dir.clone()));
        }
        let last = cands.iter().filter_map(|c| c.step).max().unwrap_or(0);
        let end = self.end.map_or(last, |e| e.0.max(last));
        if n > end {
            return Err(RenderError::StepPastEnd { step: n, end });
        }
        let best = *cands
            .iter()
            .min_by_key(|c| (c.step.unwrap_or(0).abs_diff(n), c.step))
            .expect("non-empty");
        let note = if best.step == Some(n) {
            String::new()
        } else {
            " (nearest)".to_string()
        };
        println!("--step {n}: using {}{note}", best.describe());
        Ok(best)
    }

    /// Every snapshot, then the final state if the run did not end on one.
    pub(super) fn all_frames(&self) -> Vec<FrameRef> {
        let mut v: Vec<FrameRef> = self.snapshots.iter().map(Self::snap_ref).collect();
        if self.has_final
            && let Some((s, _)) = self.end
            && self.snapshots.last().is_none_or(|r| r.step < s)
        {
            v.push(self.final_ref());
        }
        v
    }
}

fn read_snapshots(path: &Path) -> Result<Vec<SnapRow>, RenderError> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let t = Csv::read_with(path, Options::default())?;
    let (ci, cs, ct) = (t.require("index")?, t.require("step")?, t.require("time")?);
    let mut rows = Vec::new();
    for r in 0..t.rows.len() {
        rows.push(SnapRow {
            index: t.u64(r, ci)?,
            step: t.u64(r, cs)?,
            time: t.f64(r, ct)?,
        });
    }
    rows.sort_by_key(|r| r.index);
    rows.dedup_by_key(|r| r.index);
    Ok(rows)
}

/// Final step and time: `summary.json` (written by `sinter run`), else the
/// last row of `energy.csv`, which the output system always closes with
/// the final step.
fn final_step(dir: &Path) -> Option<(u64, f64)> {
    let from_summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| Some((v["steps"].as_u64()?, v["simulated_time"].as_f64()?)));
    from_summary.or_else(|| {
        let t = Csv::read_with(&dir.join("energy.csv"), Options::default()).ok()?;
        let last = t.rows.len().checked_sub(1)?;
        let time = t.f64(last, t.col("time")?).ok()?;
        let step = t.u64(last, t.col("step")?).ok()?;
        Some((step, time))
    })
}

/// One frame's particles, in file (id) order.
pub(super) struct Particles {
    pub(super) id: Vec<u64>,
    pub(super) pos: Vec<DVec3>,
    pub(super) radius: Vec<f64>,
    pub(super) mass: Vec<f64>,
    pub(super) material: Vec<String>,
    pub(super) projectile: Vec<bool>,
    pub(super) bonds: Vec<u32>,
    /// -1 where the file has no label.
    pub(super) fragment: Vec<i64>,
}

pub(super) fn read_particles(path: &Path) -> Result<Particles, RenderError> {
    let t = Csv::read_with(path, Options::default())?;
    let c = |n: &str| t.require(n);
    let (cid, cx, cy, cz, cr) = (c("id")?, c("x")?, c("y")?, c("z")?, c("radius")?);
    let (cm, cmat, cproj) = (t.col("mass"), t.col("material"), t.col("projectile"));
    let (cb, cf) = (t.col("bonds"), t.col("fragment"));
    let mut p = Particles {
        id: Vec::new(),
        pos: Vec::new(),
        radius: Vec::new(),
        mass: Vec::new(),
        material: Vec::new(),
        projectile: Vec::new(),
        bonds: Vec::new(),
        fragment: Vec::new(),
    };
    for r in 0..t.rows.len() {
        p.id.push(t.u64(r, cid)?);
        p.pos
            .push(DVec3::new(t.f64(r, cx)?, t.f64(r, cy)?, t.f64(r, cz)?));
        let radius = t.f64(r, cr)?;
        p.radius.push(radius);
        // Without a mass column, fragments are ranked by volume instead.
        p.mass.push(match cm {
            Some(k) => t.f64(r, k)?,
            None => radius * radius * radius,
        });
        p.material.push(
            cmat.and_then(|k| t.rows[r].1.get(k))
                .cloned()
                .unwrap_or_default(),
        );
        p.projectile.push(match cproj {
            Some(k) => t.value::<u8>(r, k, "0 or 1")? != 0,
            None => false,
        });
        p.bonds.push(match cb {
            Some(k) => t.value(r, k, "a bond count")?,
            None => 0,
        });
        p.fragment.push(match cf {
            Some(k) => t.value(r, k, "a fragment label")?,
            None => -1,
        });
    }
    if p.id.windows(2).any(|w| w[0] >= w[1]) {
        return Err(RenderError::UnsortedIds(path.to_path_buf()));
    }
    Ok(p)
}

/// Intact bonds as pairs of particle rows.
fn read_bonds(path: &Path, p: &Particles) -> Result<Vec<(usize, usize)>, RenderError> {
    let t = Csv::read_with(path, Options::default())?;
    let (ca, cb, ci) = (t.require("a")?, t.require("b")?, t.require("intact")?);
    let row = |id: u64| p.id.binary_search(&id).ok();
    let mut out = Vec::new();
    for r in 0..t.rows.len() {
        if t.value::<u8>(r, ci, "0 or 1")? == 0 {
            continue;
        }
        let (a, b) = (t.u64(r, ca)?, t.u64(r, cb)?);
        match (row(a), row(b)) {
            (Some(i), Some(j)) => out.push((i, j)),
            _ => {
                return Err(RenderError::BondToNowhere {
                    path: path.to_path_buf(),
                    line: t.line(r),
                    a,
                    b,
                });
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Walls

/// One logged step of `walls.csv`: each wall's anchor and angle by name.
type WallRow = BTreeMap<String, (DVec3, f64)>;

/// Wall positions over time from `walls.csv`, with their normals.
pub(super) struct Walls {
    /// Per logged step (ascending), the position (anchor) and angle turned of each wall by name.
    rows: Vec<(u64, WallRow)>,
    normals: BTreeMap<String, DVec3>,
    /// Finite walls from the run's scene: shape in the wall's frame and spin.
    shapes: BTreeMap<String, (WallShape, DVec3)>,
}

impl Walls {
    /// `None` when the run has no walls, or their normals cannot be found
    /// (then a note says why nothing is drawn).
    pub(super) fn load(dir: &Path) -> Result<Option<Walls>, RenderError> {
        let path = dir.join("walls.csv");
        if !path.is_file() {
            return Ok(None);
        }
        let t = Csv::read_with(&path, Options::default())?;
        let (cs, cw) = (t.require("step")?, t.require("wall")?);
        let (cx, cy, cz) = (t.require("px")?, t.require("py")?, t.require("pz")?);
        let cn = match (t.col("nx"), t.col("ny"), t.col("nz")) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let ca = t.col("angle");
        let mut rows: Vec<(u64, WallRow)> = Vec::new();
        let mut normals = BTreeMap::new();
        for r in 0..t.rows.len() {
            let step = t.u64(r, cs)?;
            let name = t.rows[r].1.get(cw).cloned().unwrap_or_default();
            let p = DVec3::new(t.f64(r, cx)?, t.f64(r, cy)?, t.f64(r, cz)?);
            let angle = match ca {
                Some(c) => t.f64(r, c)?,
                None => 0.0,
            };
            let p = (p, angle);
            if let Some([a, b, c]) = cn {
                let n = DVec3::new(t.f64(r, a)?, t.f64(r, b)?, t.f64(r, c)?);
                normals.insert(name.clone(), n);
            }
            match rows.last_mut() {
                Some((s, m)) if *s == step => {
                    m.insert(name, p);
                }
                _ => rows.push((step, BTreeMap::from([(name, p)]))),
            }
        }
        if rows.is_empty() {
            return Ok(None);
        }
        // A resumed run appends after cutting back, so steps only grow; sort
        // anyway so the nearest-row search below can rely on it.
        rows.sort_by_key(|r| r.0);
        // A file with angles may hold finite walls, whose shapes only the scene has.
        let mut shapes = BTreeMap::new();
        if cn.is_none() || ca.is_some() {
            match scene_walls(dir) {
                Ok(w) => {
                    for (name, n, shape, spin) in w {
                        if cn.is_none() {
                            normals.insert(name.clone(), n);
                        }
                        if !matches!(shape, WallShape::Plane) {
                            shapes.insert(name, (shape, spin));
                        }
                    }
                }
                Err(why) if cn.is_none() => {
                    eprintln!("note: walls not drawn: {why}");
                    return Ok(None);
                }
                Err(why) => eprintln!("note: walls drawn as planes: {why}"),
            }
        }
        Ok(Some(Walls {
            rows,
            normals,
            shapes,
        }))
    }

    /// The outline segments of every finite wall at the logged step
    /// nearest `step`, where its anchor and angle were then.
    pub(super) fn outlines_at(&self, step: Option<u64>) -> Vec<[DVec3; 2]> {
        let Some(row) = self.nearest(step) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (name, (shape, spin)) in &self.shapes {
            let Some(&(p, angle)) = row.get(name) else {
                continue;
            };
            let rot = match spin.try_normalize() {
                Some(axis) => glam::DQuat::from_axis_angle(axis, angle),
                None => glam::DQuat::IDENTITY,
            };
            out.extend(
                crate::engine::walls::draw::outline(shape)
                    .into_iter()
                    .map(|[a, b]| [rot * a + p, rot * b + p]),
            );
        }
        out
    }

    fn nearest(&self, step: Option<u64>) -> Option<&WallRow> {
        let step = step.unwrap_or(u64::MAX);
        let k = self.rows.partition_point(|r| r.0 < step);
        let pick = match (k.checked_sub(1), self.rows.get(k)) {
            (Some(a), Some(b)) if step - self.rows[a].0 <= b.0 - step => a,
            (_, Some(_)) => k,
            (Some(a), None) => a,
            (None, None) => return None,
        };
        Some(&self.rows[pick].1)
    }

    /// `(point, normal)` of every plane wall at the logged step nearest `step`.
    pub(super) fn at(&self, step: Option<u64>) -> Vec<(DVec3, DVec3)> {
        let Some(row) = self.nearest(step) else {
            return Vec::new();
        };
        row.iter()
            .filter(|(name, _)| !self.shapes.contains_key(*name))
            .filter_map(|(name, p)| Some((p.0, *self.normals.get(name)?)))
            .collect()
    }
}

/// Why the walls' normals could not be found.
#[derive(Debug, thiserror::Error)]
enum NormalsError {
    #[error("walls.csv has no normals and there is no summary.json naming the scene")]
    NoSummary,
    #[error("summary.json: {0}")]
    Summary(#[from] serde_json::Error),
    #[error("summary.json names no scene")]
    NoScene,
    #[error("cannot load the scene {scene} for the wall normals: {source}")]
    Scene {
        scene: String,
        #[source]
        source: crate::engine::error::SceneError,
    },
}

/// Wall normals by name from the scene the run was started from, as
/// `summary.json` records it (path and `--set` overrides).
fn scene_walls(dir: &Path) -> Result<Vec<(String, DVec3, WallShape, DVec3)>, NormalsError> {
    let text =
        std::fs::read_to_string(dir.join("summary.json")).map_err(|_| NormalsError::NoSummary)?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    let scene = v["provenance"]["scene"]
        .as_str()
        .ok_or(NormalsError::NoScene)?;
    let sets: Vec<String> = v["provenance"]["overrides"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let loaded =
        crate::scene::load(Path::new(scene), &sets).map_err(|source| NormalsError::Scene {
            scene: scene.to_string(),
            source,
        })?;
    if let Some(want) = v["provenance"]["scene_sha256"].as_str()
        && crate::io::summary::content_hash(&loaded.source.text) != want
    {
        eprintln!(
            "note: {scene} changed since the run; wall normals are taken from it as it is now"
        );
    }
    Ok(loaded
        .built
        .walls
        .iter()
        .map(|w| (w.name.clone(), w.normal, w.shape.clone(), w.spin))
        .collect())
}

/// Particles, intact bonds and walls of one frame.
pub(super) struct Loaded {
    pub(super) particles: Particles,
    pub(super) bonds: Option<Vec<(usize, usize)>>,
    pub(super) walls: Vec<(DVec3, DVec3)>,
    /// Outline segments of the finite walls.
    pub(super) outlines: Vec<[DVec3; 2]>,
}

pub(super) fn load_frame(
    run: &RunFiles,
    frame: &FrameRef,
    walls: Option<&Walls>,
    args: &RenderArgs,
) -> Result<Loaded, RenderError> {
    let particles = read_particles(&frame.particles(&run.dir))?;
    // Bonds are needed to draw them and to label unlabelled fragments.
    let want = args.bonds
        || (args.color == ColorArg::Fragment && particles.fragment.iter().any(|&f| f < 0));
    let bp = frame.bonds(&run.dir);
    let bonds = if want && bp.is_file() {
        Some(read_bonds(&bp, &particles)?)
    } else {
        None
    };
    if args.bonds && bonds.is_none() {
        eprintln!("note: no {}; no bonds drawn", bp.display());
    }
    let outlines = walls.map_or(Vec::new(), |w| w.outlines_at(frame.step));
    let walls = walls.map_or(Vec::new(), |w| w.at(frame.step));
    Ok(Loaded {
        particles,
        bonds,
        walls,
        outlines,
    })
}
