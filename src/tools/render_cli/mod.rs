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

//!
//! Layout: this file holds the command line, the errors and the two
//! drivers (one image, `--frames`); `files` reads the run directory,
//! `glyphs` turns a frame into coloured spheres, sticks and walls, `layout`
//! sizes the figure and draws its legends around the rendered scene.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use glam::DVec3;

use crate::io::csv::CsvError;
use crate::tools::render::View;

mod files;
mod glyphs;
mod layout;

use files::{RunFiles, Walls, load_frame, read_particles};
use glyphs::{
    BACKGROUND, FrameGlyphs, LegendSpec, build_glyphs, frame_box, outline_glyphs, plane_box,
    target_materials, union, wall_glyphs,
};
use layout::Figure;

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
    /// Screen right and up directions, exactly as the renderer orients the
    /// view, to fit the image to the scene.
    fn screen_axes(self) -> (DVec3, DVec3) {
        crate::tools::render::screen_axes(&self.view())
    }
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorArg {
    Bonds,
    Fragment,
    Material,
}

/// Why nothing (or not everything) was drawn. Exit code 2 for bad input
/// (flags, missing or malformed files), 4 when an output cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{flag} must be 16..=16384 pixels, got {value}")]
    Size { flag: &'static str, value: u32 },
    #[error("{}: not a directory; give a run's output directory", .0.display())]
    NotADirectory(PathBuf),
    #[error("{}: neither particles.csv nor snapshots.csv here; is this a run's output directory?", .0.display())]
    NotARun(PathBuf),
    #[error("{}: no snapshot {index}{listed}", dir.display())]
    NoSnapshot {
        dir: PathBuf,
        index: u64,
        /// What snapshots.csv does list.
        listed: String,
    },
    #[error("{}: no particles.csv (the final state is written when the run ends)", .0.display())]
    NoFinalState(PathBuf),
    #[error("{}: no such file", .0.display())]
    NoSuchFile(PathBuf),
    #[error("{}: no such file (listed in snapshots.csv)", .0.display())]
    ListedFileMissing(PathBuf),
    #[error("{}: no snapshots.csv and no known final step, so --step cannot be resolved; use --final", .0.display())]
    StepUnknown(PathBuf),
    #[error("--step {step} is past the end of the run (last step {end})")]
    StepPastEnd { step: u64, end: u64 },
    #[error("{}: no snapshots to animate (snapshots.csv is missing or empty; set run.output_interval)", .0.display())]
    NothingToAnimate(PathBuf),
    #[error("{}: particle ids are not in ascending order", .0.display())]
    UnsortedIds(PathBuf),
    #[error("{}:{line}: bond {a}-{b} names a particle that is not in the particle file", path.display())]
    BondToNowhere {
        path: PathBuf,
        line: usize,
        a: u64,
        b: u64,
    },
    #[error("{}: no particles to draw", .0.display())]
    NoParticles(PathBuf),
    #[error("no particles in any frame")]
    NoParticlesInAnyFrame,
    #[error(transparent)]
    Csv(#[from] CsvError),
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl RenderError {
    /// The CLI's convention: 2 bad input, 4 I/O while writing.
    pub fn exit_code(&self) -> u8 {
        match self {
            RenderError::Write { .. } => 4,
            _ => 2,
        }
    }
}

fn write_fail(path: &Path, source: std::io::Error) -> RenderError {
    RenderError::Write {
        path: path.to_path_buf(),
        source,
    }
}

pub fn main(args: &RenderArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn run(args: &RenderArgs) -> Result<(), RenderError> {
    if !(16..=16384).contains(&args.width) {
        return Err(RenderError::Size {
            flag: "--width",
            value: args.width,
        });
    }
    if let Some(h) = args.height
        && !(16..=16384).contains(&h)
    {
        return Err(RenderError::Size {
            flag: "--height",
            value: h,
        });
    }
    let run = RunFiles::open(&args.run_dir)?;
    if args.frames {
        render_frames(&run, args)
    } else {
        render_one(&run, args)
    }
}

fn render_one(run: &RunFiles, args: &RenderArgs) -> Result<(), RenderError> {
    let frame = run.select(args)?;
    let walls = Walls::load(&run.dir)?;
    let f = load_frame(run, &frame, walls.as_ref(), args)?;
    let (pbox, left_out) = frame_box(&f.particles);
    let pbox = pbox.ok_or_else(|| RenderError::NoParticles(frame.particles(&run.dir)))?;
    if left_out > 0 {
        println!("note: {left_out} projectile(s) far from the target are outside the frame");
    }
    let planes = wall_glyphs(&f.walls, pbox);
    let bounds = union(Some(pbox), plane_box(&planes)).expect("particles exist");
    let fig = Figure::new(args, bounds);
    let materials: Vec<String> = target_materials(&f.particles).into_iter().collect();
    let g = build_glyphs(
        &f.particles,
        f.bonds.as_deref(),
        args.color,
        args.bonds,
        &materials,
    );
    let mut g = g;
    g.lines.extend(outline_glyphs(&f.outlines, pbox));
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

fn render_frames(run: &RunFiles, args: &RenderArgs) -> Result<(), RenderError> {
    let frames = run.all_frames();
    if frames.is_empty() {
        return Err(RenderError::NothingToAnimate(run.dir.clone()));
    }
    let walls = Walls::load(&run.dir)?;
    // Pass 1: the box over every frame, so the camera stays put. Frames are
    // read twice rather than held, to keep memory at one frame.
    let mut pbox = None;
    let (mut most, mut materials, mut projectiles) = (0, BTreeSet::new(), false);
    for fr in &frames {
        let p = fr.particles(&run.dir);
        if !p.is_file() {
            return Err(RenderError::ListedFileMissing(p));
        }
        let p = read_particles(&p)?;
        pbox = union(pbox, frame_box(&p).0);
        most = most.max(p.id.len());
        materials.extend(target_materials(&p));
        projectiles |= p.projectile.iter().any(|&b| b);
    }
    let materials: Vec<String> = materials.into_iter().collect();
    let pbox = pbox.ok_or(RenderError::NoParticlesInAnyFrame)?;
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
        let mut g = g;
        g.lines.extend(outline_glyphs(&f.outlines, pbox));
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
    fn view_axes_match_the_renderer_conventions() {
        let (r, u) = ViewArg::Top.screen_axes();
        assert!((r - DVec3::X).length() < 1e-12 && (u - DVec3::Y).length() < 1e-12);
        let (r, u) = ViewArg::Side.screen_axes();
        assert!((r - DVec3::X).length() < 1e-12 && (u - DVec3::Z).length() < 1e-12);
        let (r, u) = ViewArg::Iso.screen_axes();
        assert!(r.dot(u).abs() < 1e-12 && u.z > 0.0);
    }
}
