//! `sinter render RUN_DIR`: pictures of a finished (or running) run, drawn
//! from its files alone, never by re-running it.
//!
//! What it reads, all in the run directory:
//! * `particles-NNNNNN.csv` / `bonds-NNNNNN.csv` (snapshot NNNNNN) or
//!   `particles.csv` / `bonds.csv` (the final state);
//! * `snapshots.csv` (index, step, time) to find a snapshot by step and to
//!   label it;
//! * `summary.json`, else the last row of `energy.csv`, for the final step
//!   and time;
//! * `walls.csv` for wall positions (the row nearest the frame's step), and
//!   the wall normals from the columns `nx,ny,nz` when present, otherwise
//!   from the scene file named in `summary.json` (walls.csv has positions
//!   only).
//!
//! Colours: by bonds per particle as in the paper's Fig. 4 (≥3 green, 2
//! yellow, 1 orange, 0 red), by fragment (a fixed colour per label, the
//! largest remnant grey), or by material; projectiles are always charcoal,
//! which none of those palettes uses. Overlays: time and step at the top
//! left, a scale bar in millimetres at the bottom left, the legend in a
//! column of its own on the right so it never covers a bead.
//!
//! `--frames` renders every snapshot (and the final state, when the run did
//! not end on a snapshot) with one fixed camera, the bounding box of all
//! frames, so an animation does not zoom and pan with the debris.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use glam::DVec3;

use crate::tools::render::{
    self, Image, LineGlyph, PlaneGlyph, RenderOpts, SphereGlyph, UNITS_PER_MM, View,
};

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("which").args(["step", "index", "final_state", "frames"])))]
pub struct RenderArgs {
    /// A run's output directory.
    pub run_dir: PathBuf,
    /// Render the snapshot nearest this step (snapshots.csv maps steps to snapshots).
    #[arg(long, value_name = "N")]
    pub step: Option<u64>,
    /// Render snapshot K (particles-K.csv).
    #[arg(long, value_name = "K")]
    pub index: Option<u64>,
    /// Render the final state (particles.csv). The default, or the last snapshot if the run has not finished.
    #[arg(long = "final")]
    pub final_state: bool,
    /// Viewing direction: top (down −z), side (along +y), iso (from (1, −1, 1)).
    #[arg(long, value_enum, default_value_t = ViewArg::Iso)]
    pub view: ViewArg,
    /// Colour particles by intact bonds (paper's Fig. 4), fragment label, or material.
    #[arg(long, value_enum, default_value_t = ColorArg::Bonds)]
    pub color: ColorArg,
    /// Draw intact bonds as sticks (beads shrink to half their radius so the network shows).
    #[arg(long)]
    pub bonds: bool,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1600, value_name = "W")]
    pub width: u32,
    /// Image height in pixels. Default: fitted to the scene's shape.
    #[arg(long, value_name = "H")]
    pub height: Option<u32>,
    /// Output PNG (default RUN_DIR/render_<view>.png); with --frames, the frames directory (default RUN_DIR/frames).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// Render every snapshot to frame_NNNNNN.png with fixed framing, for an animation.
    #[arg(long)]
    pub frames: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewArg {
    Top,
    Side,
    Iso,
}

impl ViewArg {
    fn name(self) -> &'static str {
        match self {
            ViewArg::Top => "top",
            ViewArg::Side => "side",
            ViewArg::Iso => "iso",
        }
    }
    fn view(self) -> View {
        match self {
            ViewArg::Top => View::Top,
            ViewArg::Side => View::Side,
            ViewArg::Iso => View::Iso,
        }
    }
    /// Screen right and up directions, as the renderer derives them from
    /// its view (see `render::View`), to fit the image to the scene.
    fn screen_axes(self) -> (DVec3, DVec3) {
        let (dir, up) = match self {
            ViewArg::Top => (DVec3::NEG_Z, DVec3::Y),
            ViewArg::Side => (DVec3::Y, DVec3::Z),
            ViewArg::Iso => (DVec3::new(-1.0, 1.0, -1.0), DVec3::Z),
        };
        let d = dir.normalize();
        let up = (up - d * up.dot(d)).normalize();
        (d.cross(up), up)
    }
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorArg {
    Bonds,
    Fragment,
    Material,
}

/// A failure with its exit code: 2 for bad input (flags, missing or
/// malformed files), 4 when an output cannot be written.
struct Fail {
    code: u8,
    msg: String,
}

fn bad(msg: impl Into<String>) -> Fail {
    Fail {
        code: 2,
        msg: msg.into(),
    }
}

fn write_fail(path: &Path, e: std::io::Error) -> Fail {
    Fail {
        code: 4,
        msg: format!("writing {}: {e}", path.display()),
    }
}

pub fn main(args: &RenderArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.msg);
            ExitCode::from(f.code)
        }
    }
}

fn run(args: &RenderArgs) -> Result<(), Fail> {
    if !(16..=16384).contains(&args.width) {
        return Err(bad(format!(
            "--width must be 16..=16384 pixels, got {}",
            args.width
        )));
    }
    if let Some(h) = args.height
        && !(16..=16384).contains(&h)
    {
        return Err(bad(format!("--height must be 16..=16384 pixels, got {h}")));
    }
    let run = RunFiles::open(&args.run_dir)?;
    if args.frames {
        render_frames(&run, args)
    } else {
        render_one(&run, args)
    }
}

// ---------------------------------------------------------------------------
// The run's files

/// One row of `snapshots.csv`.
#[derive(Debug, Clone, Copy)]
struct SnapRow {
    index: u64,
    step: u64,
    time: f64,
}

/// A state to draw: a snapshot or the final state, with its step and time
/// where the run's files say.
#[derive(Debug, Clone, Copy)]
struct FrameRef {
    /// `None` is the final state.
    index: Option<u64>,
    step: Option<u64>,
    time: Option<f64>,
}

impl FrameRef {
    fn suffix(&self) -> String {
        self.index.map_or(String::new(), |k| format!("-{k:06}"))
    }
    fn particles(&self, dir: &Path) -> PathBuf {
        dir.join(format!("particles{}.csv", self.suffix()))
    }
    fn bonds(&self, dir: &Path) -> PathBuf {
        dir.join(format!("bonds{}.csv", self.suffix()))
    }
    fn describe(&self) -> String {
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

struct RunFiles {
    dir: PathBuf,
    /// Sorted by index.
    snapshots: Vec<SnapRow>,
    /// Step and time of the final state, when known.
    end: Option<(u64, f64)>,
    has_final: bool,
}

impl RunFiles {
    fn open(dir: &Path) -> Result<RunFiles, Fail> {
        if !dir.is_dir() {
            return Err(bad(format!(
                "{}: not a directory; give a run's output directory",
                dir.display()
            )));
        }
        let snapshots = read_snapshots(&dir.join("snapshots.csv"))?;
        let has_final = dir.join("particles.csv").is_file();
        let end = final_step(dir);
        if snapshots.is_empty() && !has_final {
            return Err(bad(format!(
                "{}: neither particles.csv nor snapshots.csv here; is this a run's output directory?",
                dir.display()
            )));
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
    fn select(&self, args: &RenderArgs) -> Result<FrameRef, Fail> {
        let d = self.dir.display();
        let frame = if let Some(k) = args.index {
            match self.snapshots.iter().find(|r| r.index == k) {
                Some(r) => Self::snap_ref(r),
                None if self.dir.join(format!("particles-{k:06}.csv")).is_file() => FrameRef {
                    index: Some(k),
                    step: None,
                    time: None,
                },
                None => {
                    return Err(bad(format!(
                        "{d}: no snapshot {k}{}",
                        self.snapshot_range()
                    )));
                }
            }
        } else if let Some(n) = args.step {
            self.nearest(n)?
        } else if args.final_state || self.has_final {
            if !self.has_final {
                return Err(bad(format!(
                    "{d}: no particles.csv (the final state is written when the run ends)"
                )));
            }
            self.final_ref()
        } else {
            let last = self.snapshots.last().expect("open() checked");
            eprintln!(
                "note: {d} has no final state yet (no particles.csv); using the last snapshot"
            );
            Self::snap_ref(last)
        };
        let p = frame.particles(&self.dir);
        if !p.is_file() {
            return Err(bad(format!("{}: no such file", p.display())));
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
    fn nearest(&self, n: u64) -> Result<FrameRef, Fail> {
        let mut cands: Vec<FrameRef> = self.snapshots.iter().map(Self::snap_ref).collect();
        if self.has_final
            && let Some((s, _)) = self.end
            && self.snapshots.last().is_none_or(|r| r.step < s)
        {
            cands.push(self.final_ref());
        }
        if cands.is_empty() {
            return Err(bad(format!(
                "{}: no snapshots.csv and no known final step, so --step cannot be resolved; use --final",
                self.dir.display()
            )));
        }
        let last = cands.iter().filter_map(|c| c.step).max().unwrap_or(0);
        let end = self.end.map_or(last, |e| e.0.max(last));
        if n > end {
            return Err(bad(format!(
                "--step {n} is past the end of the run (last step {end})"
            )));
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
    fn all_frames(&self) -> Vec<FrameRef> {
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

fn read_snapshots(path: &Path) -> Result<Vec<SnapRow>, Fail> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let t = Csv::read(path)?;
    let (ci, cs, ct) = (t.col("index")?, t.col("step")?, t.col("time")?);
    let mut rows = Vec::new();
    for (line, f) in t.rows() {
        rows.push(SnapRow {
            index: t.parse(&f, ci, line)?,
            step: t.parse(&f, cs, line)?,
            time: t.parse(&f, ct, line)?,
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
        let text = std::fs::read_to_string(dir.join("energy.csv")).ok()?;
        let last = text
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty() && !l.starts_with("time"))?;
        let mut f = last.split(',');
        let t = f.next()?.trim().parse().ok()?;
        let s = f.next()?.trim().parse().ok()?;
        Some((s, t))
    })
}

/// A CSV file read whole, with columns found by header name.
struct Csv {
    path: PathBuf,
    text: String,
    header: Vec<String>,
}

impl Csv {
    fn read(path: &Path) -> Result<Csv, Fail> {
        let text =
            std::fs::read_to_string(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        let header = text
            .lines()
            .next()
            .ok_or_else(|| bad(format!("{}: empty file", path.display())))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        Ok(Csv {
            path: path.to_path_buf(),
            text,
            header,
        })
    }
    fn find(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
    fn col(&self, name: &str) -> Result<usize, Fail> {
        self.find(name).ok_or_else(|| {
            bad(format!(
                "{}: no column `{name}` (columns: {})",
                self.path.display(),
                self.header.join(",")
            ))
        })
    }
    /// Data rows with their 1-based line numbers.
    fn rows(&self) -> impl Iterator<Item = (usize, Vec<&str>)> {
        self.text
            .lines()
            .enumerate()
            .skip(1)
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(k, l)| (k + 1, l.split(',').map(str::trim).collect()))
    }
    fn parse<T: std::str::FromStr>(&self, f: &[&str], col: usize, line: usize) -> Result<T, Fail> {
        f.get(col).and_then(|v| v.parse().ok()).ok_or_else(|| {
            bad(format!(
                "{}: line {line}: `{}` is not a valid value",
                self.path.display(),
                self.header[col]
            ))
        })
    }
}

/// One frame's particles, in file (id) order.
struct Particles {
    id: Vec<u64>,
    pos: Vec<DVec3>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    material: Vec<String>,
    projectile: Vec<bool>,
    bonds: Vec<u32>,
    /// -1 where the file has no label.
    fragment: Vec<i64>,
}

fn read_particles(path: &Path) -> Result<Particles, Fail> {
    let t = Csv::read(path)?;
    let c = |n: &str| t.col(n);
    let (cid, cx, cy, cz, cr) = (c("id")?, c("x")?, c("y")?, c("z")?, c("radius")?);
    let (cm, cmat, cproj) = (t.find("mass"), t.find("material"), t.find("projectile"));
    let (cb, cf) = (t.find("bonds"), t.find("fragment"));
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
    for (line, f) in t.rows() {
        p.id.push(t.parse(&f, cid, line)?);
        p.pos.push(DVec3::new(
            t.parse(&f, cx, line)?,
            t.parse(&f, cy, line)?,
            t.parse(&f, cz, line)?,
        ));
        let r: f64 = t.parse(&f, cr, line)?;
        p.radius.push(r);
        // Without a mass column, fragments are ranked by volume instead.
        p.mass.push(match cm {
            Some(k) => t.parse(&f, k, line)?,
            None => r * r * r,
        });
        p.material
            .push(cmat.and_then(|k| f.get(k)).unwrap_or(&"").to_string());
        p.projectile.push(match cproj {
            Some(k) => t.parse::<u8>(&f, k, line)? != 0,
            None => false,
        });
        p.bonds.push(match cb {
            Some(k) => t.parse(&f, k, line)?,
            None => 0,
        });
        p.fragment.push(match cf {
            Some(k) => t.parse(&f, k, line)?,
            None => -1,
        });
    }
    if p.id.windows(2).any(|w| w[0] >= w[1]) {
        return Err(bad(format!(
            "{}: particle ids are not in ascending order",
            path.display()
        )));
    }
    Ok(p)
}

/// Intact bonds as pairs of particle rows.
fn read_bonds(path: &Path, p: &Particles) -> Result<Vec<(usize, usize)>, Fail> {
    let t = Csv::read(path)?;
    let (ca, cb, ci) = (t.col("a")?, t.col("b")?, t.col("intact")?);
    let row = |id: u64| p.id.binary_search(&id).ok();
    let mut out = Vec::new();
    for (line, f) in t.rows() {
        if t.parse::<u8>(&f, ci, line)? == 0 {
            continue;
        }
        let (a, b): (u64, u64) = (t.parse(&f, ca, line)?, t.parse(&f, cb, line)?);
        match (row(a), row(b)) {
            (Some(i), Some(j)) => out.push((i, j)),
            _ => {
                return Err(bad(format!(
                    "{}: line {line}: bond {a}-{b} names a particle that is not in the particle file",
                    t.path.display()
                )));
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Walls

/// Wall positions over time from `walls.csv`, with their normals.
struct Walls {
    /// Per logged step (ascending), the position of each wall by name.
    rows: Vec<(u64, BTreeMap<String, DVec3>)>,
    normals: BTreeMap<String, DVec3>,
}

impl Walls {
    /// `None` when the run has no walls, or their normals cannot be found
    /// (then a note says why nothing is drawn).
    fn load(dir: &Path) -> Result<Option<Walls>, Fail> {
        let path = dir.join("walls.csv");
        if !path.is_file() {
            return Ok(None);
        }
        let t = Csv::read(&path)?;
        let (cs, cw) = (t.col("step")?, t.col("wall")?);
        let (cx, cy, cz) = (t.col("px")?, t.col("py")?, t.col("pz")?);
        let cn = match (t.find("nx"), t.find("ny"), t.find("nz")) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let mut rows: Vec<(u64, BTreeMap<String, DVec3>)> = Vec::new();
        let mut normals = BTreeMap::new();
        for (line, f) in t.rows() {
            let step: u64 = t.parse(&f, cs, line)?;
            let name = f.get(cw).copied().unwrap_or("").to_string();
            let p = DVec3::new(
                t.parse(&f, cx, line)?,
                t.parse(&f, cy, line)?,
                t.parse(&f, cz, line)?,
            );
            if let Some([a, b, c]) = cn {
                let n = DVec3::new(
                    t.parse(&f, a, line)?,
                    t.parse(&f, b, line)?,
                    t.parse(&f, c, line)?,
                );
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
        if cn.is_none() {
            match normals_from_scene(dir) {
                Ok(n) => normals = n,
                Err(why) => {
                    eprintln!("note: walls not drawn: {why}");
                    return Ok(None);
                }
            }
        }
        Ok(Some(Walls { rows, normals }))
    }

    /// `(point, normal)` of every wall at the logged step nearest `step`.
    fn at(&self, step: Option<u64>) -> Vec<(DVec3, DVec3)> {
        let step = step.unwrap_or(u64::MAX);
        let k = self.rows.partition_point(|r| r.0 < step);
        let pick = match (k.checked_sub(1), self.rows.get(k)) {
            (Some(a), Some(b)) if step - self.rows[a].0 <= b.0 - step => a,
            (_, Some(_)) => k,
            (Some(a), None) => a,
            (None, None) => return Vec::new(),
        };
        self.rows[pick]
            .1
            .iter()
            .filter_map(|(name, p)| Some((*p, *self.normals.get(name)?)))
            .collect()
    }
}

/// Wall normals by name from the scene the run was started from, as
/// `summary.json` records it (path and `--set` overrides).
fn normals_from_scene(dir: &Path) -> Result<BTreeMap<String, DVec3>, String> {
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .map_err(|_| "walls.csv has no normals and there is no summary.json naming the scene")?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("summary.json: {e}"))?;
    let scene = v["provenance"]["scene"]
        .as_str()
        .ok_or("summary.json names no scene")?;
    let sets: Vec<String> = v["provenance"]["overrides"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let loaded = crate::scene::load(Path::new(scene), &sets)
        .map_err(|e| format!("cannot load the scene {scene} for the wall normals: {e}"))?;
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
        .map(|w| (w.name.clone(), w.normal))
        .collect())
}

// ---------------------------------------------------------------------------
// Drawing

/// Projectiles: charcoal, a colour none of the particle palettes uses.
const PROJECTILE: [u8; 3] = [52, 56, 66];
const STICK: [u8; 3] = [92, 94, 100];
const WALL: [u8; 3] = [118, 134, 160];
const BACKGROUND: [u8; 3] = [255, 255, 255];
/// Okabe–Ito colours (black left out: it is too close to the projectile's),
/// distinguishable with the common colour-vision deficiencies.
const MATERIAL: [[u8; 3]; 7] = [
    [0, 114, 178],
    [230, 159, 0],
    [0, 158, 115],
    [213, 94, 0],
    [86, 180, 233],
    [204, 121, 167],
    [240, 228, 66],
];
/// Empty border around the scene, as a fraction of the image: roomy enough
/// for the time label above and the scale bar below.
const MARGIN: f64 = 0.07;
/// Bead radius as a fraction of the true radius when bonds are drawn.
const BALL: f64 = 0.5;
/// Bond stick radius as a fraction of the smaller bead's radius.
const STICK_RADIUS: f64 = 0.16;

/// Fragment labels per particle: the file's, or, where the snapshot was not
/// labelled, the connected components of its intact bonds (the paper's
/// definition, as `sinter analyze` computes them).
fn fragment_labels(p: &Particles, bonds: Option<&[(usize, usize)]>) -> Vec<u64> {
    if p.fragment.iter().all(|&f| f >= 0) && !p.fragment.is_empty() {
        return p.fragment.iter().map(|&f| f as u64).collect();
    }
    let mut uf = crate::analysis::UnionFind::new(p.id.clone());
    for &(i, j) in bonds.unwrap_or(&[]) {
        let _ = uf.union(i, j);
    }
    uf.labels()
}

/// Per fragment label of the target (projectiles left out): its mass.
/// Returned with the largest first, ties to the smaller label, as the
/// engine ranks fragments.
fn rank_fragments(p: &Particles, labels: &[u64]) -> Vec<(u64, f64)> {
    let mut mass: BTreeMap<u64, f64> = BTreeMap::new();
    for (k, &l) in labels.iter().enumerate() {
        if !p.projectile[k] {
            *mass.entry(l).or_default() += p.mass[k];
        }
    }
    let mut v: Vec<(u64, f64)> = mass.into_iter().collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    v
}

/// What the legend column shows.
enum LegendSpec {
    Bonds,
    Entries {
        title: String,
        entries: Vec<([u8; 3], String)>,
    },
}

/// Everything drawn for one frame.
struct FrameGlyphs {
    spheres: Vec<SphereGlyph>,
    lines: Vec<LineGlyph>,
    legend: LegendSpec,
    projectiles: bool,
}

/// Materials of the target (projectiles have their own colour), sorted:
/// their order picks their colours.
fn target_materials(p: &Particles) -> BTreeSet<String> {
    (0..p.id.len())
        .filter(|&k| !p.projectile[k])
        .map(|k| p.material[k].clone())
        .collect()
}

/// Glyphs and legend of one frame. `materials` is the sorted list that
/// assigns material colours: the frame's own, or every frame's for an
/// animation, so a colour never changes meaning between frames.
fn build_glyphs(
    p: &Particles,
    bonds: Option<&[(usize, usize)]>,
    color: ColorArg,
    sticks: bool,
    materials: &[String],
) -> FrameGlyphs {
    let n = p.id.len();
    let projectiles = p.projectile.iter().any(|&b| b);
    let (colors, legend): (Vec<[u8; 3]>, LegendSpec) = match color {
        ColorArg::Bonds => (
            (0..n)
                .map(|k| render::bond_count_color(p.bonds[k]))
                .collect(),
            LegendSpec::Bonds,
        ),
        ColorArg::Fragment => {
            let labels = fragment_labels(p, bonds);
            let ranked = rank_fragments(p, &labels);
            let largest = ranked.first().map(|r| r.0);
            let total: f64 = ranked.iter().map(|r| r.1).sum();
            let cols = labels
                .iter()
                .map(|&l| render::fragment_color(l, Some(l) == largest))
                .collect();
            let mut entries = Vec::new();
            if let Some(&(l, m)) = ranked.first() {
                let pct = if total > 0.0 { 100.0 * m / total } else { 0.0 };
                entries.push((
                    render::fragment_color(l, true),
                    format!("largest {pct:.1}%"),
                ));
            }
            if let Some(&(l, _)) = ranked.get(1) {
                entries.push((
                    render::fragment_color(l, false),
                    format!("{} others", ranked.len() - 1),
                ));
            }
            let title = match ranked.len() {
                1 => "1 fragment".to_string(),
                k => format!("{k} fragments"),
            };
            (cols, LegendSpec::Entries { title, entries })
        }
        ColorArg::Material => {
            let col = |m: &String| {
                let k = materials.binary_search(m).unwrap_or(0);
                MATERIAL[k % MATERIAL.len()]
            };
            let entries = materials.iter().map(|m| (col(m), m.clone())).collect();
            (
                p.material.iter().map(col).collect(),
                LegendSpec::Entries {
                    title: "material".into(),
                    entries,
                },
            )
        }
    };
    let shrink = if sticks { BALL } else { 1.0 };
    let spheres = (0..n)
        .map(|k| SphereGlyph {
            center: p.pos[k],
            radius: p.radius[k] * shrink,
            color: if p.projectile[k] {
                PROJECTILE
            } else {
                colors[k]
            },
        })
        .collect();
    let lines = match (sticks, bonds) {
        (true, Some(b)) => b
            .iter()
            .map(|&(i, j)| LineGlyph {
                a: p.pos[i],
                b: p.pos[j],
                radius: STICK_RADIUS * p.radius[i].min(p.radius[j]),
                color: STICK,
            })
            .collect(),
        _ => Vec::new(),
    };
    FrameGlyphs {
        spheres,
        lines,
        legend,
        projectiles,
    }
}

/// The box to frame: the target's beads (spheres included), and the
/// projectiles only while they are near it, within half the target's size.
/// A rebounding projectile leaves at tens of m/s, and framing it would
/// shrink the target to a few pixels in every later frame. Also returns how
/// many projectiles are left out of the frame.
fn frame_box(p: &Particles) -> (Option<(DVec3, DVec3)>, usize) {
    let sphere = |k: usize| {
        let (c, r) = (p.pos[k], p.radius[k]);
        (c.is_finite() && r.is_finite()).then(|| (c - DVec3::splat(r), c + DVec3::splat(r)))
    };
    let n = p.id.len();
    let target = (0..n)
        .filter(|&k| !p.projectile[k])
        .fold(None, |b, k| union(b, sphere(k)));
    let Some(t) = target else {
        return ((0..n).fold(None, |b, k| union(b, sphere(k))), 0);
    };
    let reach = 0.5 * (t.1 - t.0).max_element();
    let mut b = t;
    let mut left_out = 0;
    for k in (0..n).filter(|&k| p.projectile[k]) {
        let gap = (t.0 - p.pos[k])
            .max(p.pos[k] - t.1)
            .max(DVec3::ZERO)
            .length();
        match sphere(k) {
            Some(s) if gap <= reach => b = (b.0.min(s.0), b.1.max(s.1)),
            _ => left_out += 1,
        }
    }
    (Some(b), left_out)
}

fn union(a: Option<(DVec3, DVec3)>, b: Option<(DVec3, DVec3)>) -> Option<(DVec3, DVec3)> {
    match (a, b) {
        (Some(x), Some(y)) => Some((x.0.min(y.0), x.1.max(y.1))),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Wall squares framing `frame` (the box to frame) as the VTK output
/// sizes them: centred on the box centre's foot on each plane, 1.2 times
/// the box's footprint across along the square's edges.
fn wall_glyphs(walls: &[(DVec3, DVec3)], frame: (DVec3, DVec3)) -> Vec<PlaneGlyph> {
    let centre = (frame.0 + frame.1) * 0.5;
    let e = frame.1 - frame.0;
    walls
        .iter()
        .filter_map(|&(point, normal)| {
            let n = normal.try_normalize()?;
            let (u, v) = any_axes(n);
            let half = 0.6 * e.dot(u.abs()).max(e.dot(v.abs()));
            Some(PlaneGlyph {
                point: centre - n * n.dot(centre - point),
                normal: n,
                half_size: if half > 0.0 { half } else { 0.5 },
                color: WALL,
                alpha: 0.22,
            })
        })
        .collect()
}

fn plane_box(planes: &[PlaneGlyph]) -> Option<(DVec3, DVec3)> {
    let mut b = None;
    for p in planes {
        let (u, v) = any_axes(p.normal);
        for (a, c) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let q = p.point + (u * a + v * c) * p.half_size;
            b = union(b, Some((q, q)));
        }
    }
    b
}

/// The edge directions the renderer gives a wall square of normal `n`
/// (`render`'s plane axes: from the world axis least aligned with `n`, so
/// an axis-aligned wall gets an axis-aligned square).
fn any_axes(n: DVec3) -> (DVec3, DVec3) {
    let a = n.abs();
    let helper = if a.x <= a.y && a.x <= a.z {
        DVec3::X
    } else if a.y <= a.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let u = n.cross(helper).normalize();
    (u, n.cross(u))
}

/// Projected width and height of a world box in the view.
fn screen_extent(b: (DVec3, DVec3), view: ViewArg) -> (f64, f64) {
    let (right, up) = view.screen_axes();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..8 {
        let c = DVec3::new(
            if i & 1 == 0 { b.0.x } else { b.1.x },
            if i & 2 == 0 { b.0.y } else { b.1.y },
            if i & 4 == 0 { b.0.z } else { b.1.z },
        );
        x0 = x0.min(c.dot(right));
        x1 = x1.max(c.dot(right));
        y0 = y0.min(c.dot(up));
        y1 = y1.max(c.dot(up));
    }
    let tiny = 1e-9 * (b.1 - b.0).max_element().max(1e-300);
    ((x1 - x0).max(tiny), (y1 - y0).max(tiny))
}

/// The largest 1, 2 or 5 × 10^k not above `x`.
fn nice_floor(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let f = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    f * p
}

/// A time with a unit that keeps 3–4 significant digits.
fn fmt_time(t: f64) -> String {
    let a = t.abs();
    let (v, unit) = if a == 0.0 {
        return "0 s".to_string();
    } else if a < 1e-3 {
        (t * 1e6, "\u{b5}s")
    } else if a < 1.0 {
        (t * 1e3, "ms")
    } else {
        (t, "s")
    };
    let digits = if v.abs() >= 100.0 {
        1
    } else if v.abs() >= 10.0 {
        2
    } else {
        3
    };
    format!("{v:.digits$} {unit}")
}

/// Time and step, or what is known of them: a figure's caption says
/// when, the file name says which snapshot.
fn label_text(frame: &FrameRef) -> String {
    match (frame.time, frame.step, frame.index) {
        (Some(t), Some(st), _) => format!("t = {}, step {st}", fmt_time(t)),
        (None, Some(st), _) => format!("step {st}"),
        (Some(t), None, _) => format!("t = {}", fmt_time(t)),
        (None, None, Some(k)) => format!("snapshot {k}"),
        (None, None, None) => "final state".to_string(),
    }
}

// ---------------------------------------------------------------------------
// Overlay text and legends. The renderer's bitmap font is private, so text
// is drawn by asking `render` for a label on an empty image of the size
// whose text scale is wanted, and lifting the inked pixels off it: legends
// then match the renderer's own label and scale bar exactly.

/// A rectangle of pixels with a mask of those to paste.
struct Patch {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    mask: Vec<bool>,
}

impl Patch {
    /// The box of `img` around every pixel that differs from `bg`.
    fn lift(img: &Image, bg: [u8; 3]) -> Option<Patch> {
        let (w, h) = (img.width as usize, img.height as usize);
        let inked = |x: usize, y: usize| img.rgb[(y * w + x) * 3..][..3] != bg;
        let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
        for y in 0..h {
            for x in 0..w {
                if inked(x, y) {
                    (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                }
            }
        }
        (x0 <= x1).then(|| Self::crop(img, bg, x0, y0, x1 + 1 - x0, y1 + 1 - y0))
    }

    fn crop(img: &Image, bg: [u8; 3], x0: usize, y0: usize, w: usize, h: usize) -> Patch {
        let iw = img.width as usize;
        let mut rgb = Vec::with_capacity(w * h * 3);
        let mut mask = Vec::with_capacity(w * h);
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                let px = if x < iw && y < img.height as usize {
                    &img.rgb[(y * iw + x) * 3..][..3]
                } else {
                    &bg[..]
                };
                rgb.extend_from_slice(px);
                mask.push(px != bg);
            }
        }
        Patch { w, h, rgb, mask }
    }

    /// Every pixel pasted (boxes that carry their own background).
    fn opaque(img: Image) -> Patch {
        let n = img.width as usize * img.height as usize;
        Patch {
            w: img.width as usize,
            h: img.height as usize,
            rgb: img.rgb,
            mask: vec![true; n],
        }
    }

    fn paste(&self, dst: &mut Image, x: i64, y: i64) {
        let (dw, dh) = (dst.width as i64, dst.height as i64);
        for py in 0..self.h {
            for px in 0..self.w {
                let (tx, ty) = (x + px as i64, y + py as i64);
                if !self.mask[py * self.w + px] || tx < 0 || ty < 0 || tx >= dw || ty >= dh {
                    continue;
                }
                let d = (ty as usize * dw as usize + tx as usize) * 3;
                let s = (py * self.w + px) * 3;
                dst.rgb[d..d + 3].copy_from_slice(&self.rgb[s..s + 3]);
            }
        }
    }
}

/// Text in the renderer's font at the scale it uses for images of a given
/// size, cached by string (frames repeat their legends).
struct TextKit {
    dims: (u32, u32),
    bg: [u8; 3],
    /// Integer pixel size of the font.
    s: i64,
    /// Where the renderer puts a label's top-left corner.
    origin: (usize, usize),
    cache: BTreeMap<String, Patch>,
}

impl TextKit {
    fn new(dims: (u32, u32), bg: [u8; 3]) -> TextKit {
        // "M" fills its 5 × 7 cell's corners: its inked box is the cell, so
        // it gives both the scale and the label origin.
        let img = Self::label_image("M", dims, bg);
        let p = Patch::lift(&img, bg);
        let w = img.width as usize;
        let mut first = None;
        'scan: for y in 0..img.height as usize {
            for x in 0..w {
                if img.rgb[(y * w + x) * 3..][..3] != bg {
                    first = Some((x, y));
                    break 'scan;
                }
            }
        }
        TextKit {
            dims,
            bg,
            s: p.map_or(1, |p| (p.h as i64 / 7).max(1)),
            origin: first.unwrap_or((4, 4)),
            cache: BTreeMap::new(),
        }
    }

    fn label_image(text: &str, dims: (u32, u32), bg: [u8; 3]) -> Image {
        render::render(
            &[],
            &[],
            &[],
            &RenderOpts {
                width: dims.0,
                height: dims.1,
                background: bg,
                label: Some(text.to_string()),
                ..RenderOpts::default()
            },
        )
    }

    /// The text's cell row (7 rows plus 2 for descenders), left-aligned.
    fn text(&mut self, text: &str) -> &Patch {
        if !self.cache.contains_key(text) {
            let s = self.s as usize;
            let n = text.chars().count().max(1);
            // Wide enough for the whole string at this scale.
            let w = (self.dims.0 as usize).max(self.origin.0 + 6 * s * n + 2 * s);
            let img = Self::label_image(text, (w as u32, self.dims.1), self.bg);
            let p = Patch::crop(
                &img,
                self.bg,
                self.origin.0,
                self.origin.1,
                (6 * n - 1) * s,
                9 * s,
            );
            self.cache.insert(text.to_string(), p);
        }
        &self.cache[text]
    }
}

/// Anti-aliased disc with a ring, as the renderer's legend draws its swatches.
fn disc(img: &mut Image, cx: f64, cy: f64, r: f64, fill: [u8; 3], ring: [u8; 3], ring_w: f64) {
    let (w, h) = (img.width as i64, img.height as i64);
    let (x0, x1) = ((cx - r - 1.0).floor() as i64, (cx + r + 1.0).ceil() as i64);
    let (y0, y1) = ((cy - r - 1.0).floor() as i64, (cy + r + 1.0).ceil() as i64);
    for y in y0.max(0)..=y1.min(h - 1) {
        for x in x0.max(0)..=x1.min(w - 1) {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            let outer = (r + 0.5 - d).clamp(0.0, 1.0);
            let inner = (r - ring_w + 0.5 - d).clamp(0.0, 1.0);
            let i = (y as usize * w as usize + x as usize) * 3;
            for (c, a) in [(ring, outer), (fill, inner)] {
                for (dst, &src) in img.rgb[i..i + 3].iter_mut().zip(&c) {
                    let old = *dst as f64;
                    *dst = (old + (src as f64 - old) * a).round() as u8;
                }
            }
        }
    }
}

fn fill_rect(img: &mut Image, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]) {
    for yy in y.max(0)..(y + h).min(img.height as i64) {
        for xx in x.max(0)..(x + w).min(img.width as i64) {
            let i = (yy as usize * img.width as usize + xx as usize) * 3;
            img.rgb[i..i + 3].copy_from_slice(&c);
        }
    }
}

/// Legend box in the style of `render::legend_bonds`: grey frame, title,
/// one swatch and label per row.
fn legend_box(kit: &mut TextKit, title: Option<&str>, entries: &[([u8; 3], String)]) -> Patch {
    let s = kit.s;
    let (pad, sw) = (4 * s, 8 * s);
    let row_h = sw + 3 * s;
    let tw = |t: &str| (6 * t.chars().count() as i64 - 1) * s;
    let label_w = entries.iter().map(|e| tw(&e.1)).max().unwrap_or(0);
    let title_h = if title.is_some() { 10 * s } else { 0 };
    let box_w = (pad * 2 + sw + 3 * s + label_w).max(pad * 2 + title.map_or(0, tw));
    let box_h = pad * 2 + title_h + row_h * entries.len() as i64 - 3 * s;
    let b = s.max(1);
    let mut img = Image::new((box_w + 2 * b) as u32, (box_h + 2 * b) as u32, [120; 3]);
    fill_rect(&mut img, b, b, box_w, box_h, [252; 3]);
    if let Some(t) = title {
        kit.text(t).paste(&mut img, b + pad, b + pad);
    }
    let mut y = b + pad + title_h;
    for (color, text) in entries {
        let r = sw as f64 / 2.0;
        disc(
            &mut img,
            (b + pad) as f64 + r,
            y as f64 + r,
            r,
            *color,
            [60; 3],
            s as f64 * 0.6,
        );
        kit.text(text)
            .paste(&mut img, b + pad + sw + 3 * s, y + (sw - 7 * s) / 2);
        y += row_h;
    }
    Patch::opaque(img)
}

/// The legend column's boxes, top to bottom.
fn legend_patches(kit: &mut TextKit, g: &FrameGlyphs) -> Vec<Patch> {
    let mut out = Vec::new();
    match &g.legend {
        LegendSpec::Bonds => {
            let mut img = Image::new(kit.dims.0, kit.dims.1, BACKGROUND);
            render::legend_bonds(&mut img);
            out.extend(Patch::lift(&img, BACKGROUND));
        }
        LegendSpec::Entries { title, entries } => {
            out.push(legend_box(kit, Some(title), entries));
        }
    }
    if g.projectiles {
        out.push(legend_box(
            kit,
            None,
            &[(PROJECTILE, "projectile".to_string())],
        ));
    }
    out
}

/// Image size and the scene's share of its width, given the legend boxes.
#[derive(Clone, Copy)]
struct Layout {
    width: u32,
    height: u32,
    scene_width: u32,
    pad: i64,
}

/// Fit the layout: the scene on the left at the requested width minus the
/// legend column, its height following the scene's shape unless given.
/// The legend's text scale depends on the image size and the size on the
/// legend, so the legend is measured once at a first guess and once at the
/// result; one correction is enough because the scale moves in whole steps
/// of 400 px.
fn layout(
    args: &RenderArgs,
    extent: (f64, f64),
    legend: &mut dyn FnMut((u32, u32)) -> (i64, i64),
) -> Layout {
    let w = args.width;
    let aspect = extent.1 / extent.0;
    let fit_h = |sw: u32| -> u32 {
        args.height.unwrap_or_else(|| {
            let h = (sw as f64 * aspect).round();
            // Not flatter than 2:1: the renderer sizes its text by the
            // shorter side, and a wide strip would get unreadably small text.
            h.clamp(w as f64 * 0.5, w as f64 * 2.0).max(16.0) as u32
        })
    };
    let guess = (w, fit_h((w as f64 * 0.88) as u32));
    let (col, _) = legend(guess);
    let scene_w = (w as i64 - col).max(16) as u32;
    let h = fit_h(scene_w);
    let (col, pad) = legend((scene_w, h));
    Layout {
        width: w,
        height: h,
        scene_width: (w as i64 - col).max(16) as u32,
        pad,
    }
}

/// The whole figure for one frame; one per run of frames, so the text
/// cache carries over.
struct Figure<'a> {
    args: &'a RenderArgs,
    bounds: (DVec3, DVec3),
    extent: (f64, f64),
    kits: BTreeMap<(u32, u32), TextKit>,
    /// Used for every frame when set (animations).
    fixed: Option<Layout>,
}

fn kit(kits: &mut BTreeMap<(u32, u32), TextKit>, dims: (u32, u32)) -> &mut TextKit {
    kits.entry(dims)
        .or_insert_with(|| TextKit::new(dims, [252; 3]))
}

impl Figure<'_> {
    fn new(args: &RenderArgs, bounds: (DVec3, DVec3)) -> Figure<'_> {
        Figure {
            args,
            bounds,
            extent: screen_extent(bounds, args.view),
            kits: BTreeMap::new(),
            fixed: None,
        }
    }

    fn layout(&mut self, g: &FrameGlyphs) -> Layout {
        let kits = &mut self.kits;
        let mut legend_size = |dims: (u32, u32)| {
            let kit = kit(kits, dims);
            let s = kit.s;
            let patches = legend_patches(kit, g);
            let w = patches.iter().map(|p| p.w as i64).max().unwrap_or(0);
            (w + 8 * s, 4 * s)
        };
        layout(self.args, self.extent, &mut legend_size)
    }

    fn draw(&mut self, frame: &FrameRef, g: &FrameGlyphs, walls: &[PlaneGlyph]) -> Image {
        let lay = match self.fixed {
            Some(l) => l,
            None => self.layout(g),
        };
        let patches = legend_patches(kit(&mut self.kits, (lay.scene_width, lay.height)), g);

        let (sw, h) = (lay.scene_width, lay.height);
        // Pixels per metre as the renderer will fit the bounds.
        let pps = (sw as f64 * (1.0 - 2.0 * MARGIN) / self.extent.0)
            .min(h as f64 * (1.0 - 2.0 * MARGIN) / self.extent.1);
        let bar_mm = nice_floor(0.2 * sw as f64 / pps / UNITS_PER_MM);
        let opts = RenderOpts {
            width: sw,
            height: h,
            view: self.args.view.view(),
            background: BACKGROUND,
            margin: MARGIN,
            bounds: Some(self.bounds),
            label: Some(label_text(frame)),
            scale_bar_mm: Some(bar_mm),
        };
        let scene = render::render(&g.spheres, &g.lines, walls, &opts);
        let mut canvas = Image::new(lay.width, h, BACKGROUND);
        let (cw, scw) = (lay.width as usize * 3, sw as usize * 3);
        for y in 0..h as usize {
            canvas.rgb[y * cw..y * cw + scw].copy_from_slice(&scene.rgb[y * scw..(y + 1) * scw]);
        }
        let mut y = lay.pad;
        for p in &patches {
            p.paste(&mut canvas, lay.width as i64 - lay.pad - p.w as i64, y);
            y += p.h as i64 + lay.pad;
        }
        canvas
    }
}

/// Particles, intact bonds and walls of one frame.
struct Loaded {
    particles: Particles,
    bonds: Option<Vec<(usize, usize)>>,
    walls: Vec<(DVec3, DVec3)>,
}

fn load_frame(
    run: &RunFiles,
    frame: &FrameRef,
    walls: Option<&Walls>,
    args: &RenderArgs,
) -> Result<Loaded, Fail> {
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
    let walls = walls.map_or(Vec::new(), |w| w.at(frame.step));
    Ok(Loaded {
        particles,
        bonds,
        walls,
    })
}

fn render_one(run: &RunFiles, args: &RenderArgs) -> Result<(), Fail> {
    let frame = run.select(args)?;
    let walls = Walls::load(&run.dir)?;
    let f = load_frame(run, &frame, walls.as_ref(), args)?;
    let (pbox, left_out) = frame_box(&f.particles);
    let pbox = pbox.ok_or_else(|| {
        bad(format!(
            "{}: no particles to draw",
            frame.particles(&run.dir).display()
        ))
    })?;
    if left_out > 0 {
        println!("note: {left_out} projectile(s) far from the target are outside the frame");
    }
    let planes = wall_glyphs(&f.walls, pbox);
    let bounds = union(Some(pbox), plane_box(&planes)).expect("particles exist");
    let mut fig = Figure::new(args, bounds);
    let materials: Vec<String> = target_materials(&f.particles).into_iter().collect();
    let g = build_glyphs(
        &f.particles,
        f.bonds.as_deref(),
        args.color,
        args.bonds,
        &materials,
    );
    let img = fig.draw(&frame, &g, &planes);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| run.dir.join(format!("render_{}.png", args.view.name())));
    img.write_png(&out).map_err(|e| write_fail(&out, e))?;
    println!(
        "wrote {} ({}x{}): {}",
        out.display(),
        img.width,
        img.height,
        frame.describe()
    );
    Ok(())
}

fn render_frames(run: &RunFiles, args: &RenderArgs) -> Result<(), Fail> {
    let frames = run.all_frames();
    if frames.is_empty() {
        return Err(bad(format!(
            "{}: no snapshots to animate (snapshots.csv is missing or empty; set run.output_interval)",
            run.dir.display()
        )));
    }
    let walls = Walls::load(&run.dir)?;
    // Pass 1: the box over every frame, so the camera stays put. Frames are
    // read twice rather than held, to keep memory at one frame.
    let mut pbox = None;
    let (mut most, mut materials, mut projectiles) = (0, BTreeSet::new(), false);
    for fr in &frames {
        let p = fr.particles(&run.dir);
        if !p.is_file() {
            return Err(bad(format!(
                "{}: no such file (listed in snapshots.csv)",
                p.display()
            )));
        }
        let p = read_particles(&p)?;
        pbox = union(pbox, frame_box(&p).0);
        most = most.max(p.id.len());
        materials.extend(target_materials(&p));
        projectiles |= p.projectile.iter().any(|&b| b);
    }
    let materials: Vec<String> = materials.into_iter().collect();
    let pbox = pbox.ok_or_else(|| bad("no particles in any frame"))?;
    let mut bounds = pbox;
    if let Some(w) = &walls {
        for fr in &frames {
            bounds = union(Some(bounds), plane_box(&wall_glyphs(&w.at(fr.step), pbox)))
                .expect("non-empty");
        }
    }
    let mut fig = Figure::new(args, bounds);
    // One layout for all frames, sized for the widest legend any frame
    // could need, so every frame has the same size and framing.
    let widest = FrameGlyphs {
        spheres: Vec::new(),
        lines: Vec::new(),
        legend: match args.color {
            ColorArg::Bonds => LegendSpec::Bonds,
            ColorArg::Fragment => LegendSpec::Entries {
                title: format!("{most} fragments"),
                entries: vec![
                    (BACKGROUND, "largest 100.0%".into()),
                    (BACKGROUND, format!("{most} others")),
                ],
            },
            ColorArg::Material => LegendSpec::Entries {
                title: "material".into(),
                entries: materials.iter().map(|m| (BACKGROUND, m.clone())).collect(),
            },
        },
        projectiles,
    };
    fig.fixed = Some(fig.layout(&widest));
    let out = args.out.clone().unwrap_or_else(|| run.dir.join("frames"));
    std::fs::create_dir_all(&out).map_err(|e| write_fail(&out, e))?;
    let mut size = (0, 0);
    for (k, fr) in frames.iter().enumerate() {
        let f = load_frame(run, fr, walls.as_ref(), args)?;
        let g = build_glyphs(
            &f.particles,
            f.bonds.as_deref(),
            args.color,
            args.bonds,
            &materials,
        );
        let img = fig.draw(fr, &g, &wall_glyphs(&f.walls, pbox));
        size = (img.width, img.height);
        let path = out.join(format!("frame_{k:06}.png"));
        img.write_png(&path).map_err(|e| write_fail(&path, e))?;
    }
    // Frames left from an earlier, longer animation would be picked up by
    // ffmpeg's numbered pattern.
    let stale = remove_frames_from(&out, frames.len());
    println!(
        "wrote {} frames ({}x{}) to {}{}",
        frames.len(),
        size.0,
        size.1,
        out.display(),
        if stale > 0 {
            format!(" (removed {stale} older frames past the last)")
        } else {
            String::new()
        }
    );
    // yuv420p needs even sizes; the pad filter rounds up instead of failing.
    println!(
        "assemble with: ffmpeg -framerate 10 -i '{}' -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white' -c:v libx264 -pix_fmt yuv420p '{}'",
        out.join("frame_%06d.png").display(),
        out.with_file_name(format!("animation_{}.mp4", args.view.name()))
            .display()
    );
    Ok(())
}

/// Delete `frame_NNNNNN.png` files numbered `from` or more; returns how many.
fn remove_frames_from(dir: &Path, from: usize) -> usize {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let num = name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".png"))
            .filter(|d| d.len() == 6 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok());
        if num.is_some_and(|k| k >= from) && std::fs::remove_file(e.path()).is_ok() {
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers_and_times() {
        assert_eq!(nice_floor(7.3), 5.0);
        assert_eq!(nice_floor(2.0), 2.0);
        assert_eq!(nice_floor(0.019), 0.01);
        assert_eq!(nice_floor(45.0), 20.0);
        assert_eq!(fmt_time(0.0), "0 s");
        assert_eq!(fmt_time(1.2e-3), "1.200 ms");
        assert_eq!(fmt_time(5e-4), "500.0 \u{b5}s");
        assert_eq!(fmt_time(12.5), "12.50 s");
    }

    #[test]
    fn text_kit_finds_the_renderer_font_scale() {
        let mut kit = TextKit::new((1600, 1200), [252; 3]);
        assert_eq!(kit.s, 3);
        let p = kit.text("ab");
        assert_eq!((p.w, p.h), (11 * 3, 27));
        assert!(p.mask.iter().any(|&m| m));
    }

    #[test]
    fn view_axes_match_the_renderer_conventions() {
        let (r, u) = ViewArg::Top.screen_axes();
        assert!((r - DVec3::X).length() < 1e-12 && (u - DVec3::Y).length() < 1e-12);
        let (r, u) = ViewArg::Side.screen_axes();
        assert!((r - DVec3::X).length() < 1e-12 && (u - DVec3::Z).length() < 1e-12);
        let (r, u) = ViewArg::Iso.screen_axes();
        assert!(r.dot(u).abs() < 1e-12 && u.z > 0.0);
    }
}
