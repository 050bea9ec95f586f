//! `sinter report`: turn a sweep's results into the tables and figures of
//! Schwartz, Michel & Richardson (2013) — Table 1 (⟨A⟩ per impact point),
//! Table 2 (the 17 best runs), Fig. 7 (impact points shaded by ⟨A⟩) and
//! Fig. 5 (Brazilian-test tensile strength against plate speed).
//!
//! Everything is read from the sweep folder (`sweep.csv`, `sweep.json`, the
//! runs' `walls.csv`); the paper's numbers are embedded (`paper`), so a
//! report never depends on files outside the project. See docs/report.md.
//!
//! Layout: this file holds the command line and the errors; `sweep` reads
//! the sweep folder, `impact` and `brazilian` compute the two reports,
//! `tables` formats them as Markdown, `figures` draws and writes them.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::io::csv::CsvError;
use crate::tools::plot::PlotError;

mod brazilian;
mod discrimination;
mod drum;
mod figures;
mod hopper;
mod impact;
mod paper;
mod repose;
mod sweep;
mod tables;

pub use crate::io::csv::Csv;
pub use brazilian::{
    BrazilianOpts, BrazilianReport, PlateGroup, PlateRun, WallHistory, brazilian, tensile_strength,
};
pub use discrimination::{
    DiscriminationReport, ReadingImpact, ReadingPlate, discrimination, discrimination_markdown,
    write_discrimination,
};
pub use drum::{
    DrumOpts, DrumReport, DrumRun, SurfaceFit, drum, drum_markdown, surface_angle, write_drum,
};
pub use figures::{write_brazilian, write_impact};
pub use hopper::{HopperOpts, HopperReport, HopperRun, hopper, hopper_markdown, write_hopper};
pub use impact::{BEST_RUNS, EnsembleStats, ImpactReport, PointStats, ScoredRun, SetStats, impact};
pub use paper::{
    DEFAULT_DIAMETER, DEFAULT_THICKNESS, EXPERIMENT_LARGEST, MEASURED_STRENGTH, PAPER_TABLE1,
    PAPER_TABLE2, POINT_TOLERANCE, PaperBest, PaperPoint, paper_point,
};
pub use repose::{
    AngleError, Bead, PileAngle, PileOpts, ReposeReport, ReposeRun, SectorFit, pile_angle, repose,
    repose_markdown, write_repose,
};
pub use sweep::{LeftOut, SweepDir, SweepRun, parse_tuple};
pub use tables::{
    brazilian_markdown, fractional_ranks, impact_markdown, mean, sample_sd, spearman,
};

// ---------------------------------------------------------------------------
// Command line.

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    #[command(subcommand)]
    pub kind: ReportKind,
}

#[derive(clap::Subcommand, Debug)]
pub enum ReportKind {
    /// Impact sweep: ⟨A⟩ per impact point (Table 1), the 17 best runs (Table 2), Fig. 7.
    Impact {
        /// A sweep's output folder (holding sweep.csv).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set the paper's Table 1 and Table 2 beside ours, with a rank correlation.
        #[arg(long)]
        paper: bool,
    },
    /// Brazilian-disk sweep: peak plate force and tensile strength per plate speed and bond criterion (Fig. 5).
    Brazilian {
        /// A sweep's output folder (holding sweep.csv and runs/*/walls.csv).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Target diameter D [m] for σ_t = 2F/(πDL). Default: measured from the run's body file, else 28.34e-3.
        #[arg(long, value_name = "M")]
        diameter: Option<f64>,
        /// Target thickness L [m]. Default: measured from the run's body file, else 12.13e-3.
        #[arg(long, value_name = "M")]
        thickness: Option<f64>,
    },
    /// Hopper-discharge sweep: steady mass flow rate per orifice and Beverloo's C and k (docs/validation.md).
    Hopper {
        /// A sweep's output folder (a sweep of scenes/hopper.ron over the orifice).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// A particle counts as discharged once its centre is this far below the floor [m].
        #[arg(long, value_name = "M", default_value_t = 5e-3)]
        below: f64,
        /// Fraction of each run left out as the start-up transient.
        #[arg(long, value_name = "F", default_value_t = 0.25)]
        skip: f64,
    },
    /// Static angle of repose of poured piles: the flank's slope per run, averaged over azimuth (docs/validation.md).
    Repose {
        /// A sweep's output folder (e.g. of scenes/repose_sweep.ron).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Azimuthal sectors averaged over.
        #[arg(long, value_name = "N", default_value_t = 8)]
        sectors: usize,
        /// The flank's lower end, as a fraction of the pile's height (leaves out the foot).
        #[arg(long, value_name = "F", default_value_t = 0.2)]
        lo: f64,
        /// The flank's upper end, as a fraction of the pile's height (leaves out the top cap).
        #[arg(long, value_name = "F", default_value_t = 0.8)]
        hi: f64,
        /// At rest: the final kinetic energy per bead below this fraction of m g d.
        #[arg(long, value_name = "F", default_value_t = 1e-3)]
        rest: f64,
        /// The floor's top [m]. Default: the mean top of the beads of every body but the first.
        #[arg(long, value_name = "Z", allow_negative_numbers = true)]
        floor: Option<f64>,
    },
    /// Rotating drum: the time-averaged free-surface angle per run (docs/validation.md).
    Drum {
        /// A sweep's output folder (e.g. of scenes/drum_sweep.ron).
        sweep_dir: PathBuf,
        /// Output folder. Default: SWEEP_DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Fraction of each run left out as the spin-up transient.
        #[arg(long, value_name = "F", default_value_t = 0.4)]
        skip: f64,
        /// Central fraction of the bed's chord the surface line is fitted over.
        #[arg(long, value_name = "F", default_value_t = 0.6)]
        core: f64,
    },
    /// Discrimination study: every reading of the bond model (the sweeps' `name` column) against the paper's impact and Brazilian results (docs/discrimination.md).
    Discrimination {
        /// A folder holding one `sinter sweep` output folder per experiment (impact sweeps and Brazilian sweeps).
        dir: PathBuf,
        /// Output folder. Default: DIR/report.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

pub fn main(args: &ReportArgs) -> ExitCode {
    let result = match &args.kind {
        ReportKind::Impact {
            sweep_dir,
            out,
            paper,
        } => impact(sweep_dir, *paper).and_then(|r| {
            let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
            write_impact(&r, &out).map(|files| (files, r.notes.clone()))
        }),
        ReportKind::Brazilian {
            sweep_dir,
            out,
            diameter,
            thickness,
        } => {
            let opts = BrazilianOpts {
                diameter: *diameter,
                thickness: *thickness,
            };
            brazilian(sweep_dir, &opts).and_then(|r| {
                let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
                write_brazilian(&r, &out).map(|files| (files, r.notes.clone()))
            })
        }
        ReportKind::Hopper {
            sweep_dir,
            out,
            below,
            skip,
        } => hopper(
            sweep_dir,
            &HopperOpts {
                below: *below,
                skip: *skip,
            },
        )
        .and_then(|r| {
            print!("{}", hopper_markdown(&r));
            let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
            write_hopper(&r, &out).map(|files| (files, r.notes.clone()))
        }),
        ReportKind::Repose {
            sweep_dir,
            out,
            sectors,
            lo,
            hi,
            rest,
            floor,
        } => check_opts(
            sweep_dir,
            *sectors >= 1 && 0.0 <= *lo && lo < hi && *hi <= 1.0 && *rest > 0.0,
            "--sectors must be ≥ 1, 0 ≤ --lo < --hi ≤ 1 and --rest > 0",
        )
        .and_then(|()| {
            repose(
                sweep_dir,
                &PileOpts {
                    sectors: *sectors,
                    lo: *lo,
                    hi: *hi,
                    rest: *rest,
                    floor: *floor,
                },
            )
        })
        .and_then(|r| {
            print!("{}", repose_markdown(&r));
            let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
            write_repose(&r, &out).map(|files| (files, r.notes.clone()))
        }),
        ReportKind::Drum {
            sweep_dir,
            out,
            skip,
            core,
        } => check_opts(
            sweep_dir,
            (0.0..1.0).contains(skip) && *core > 0.0 && *core <= 1.0,
            "--skip must be in [0, 1) and --core in (0, 1]",
        )
        .and_then(|()| {
            drum(
                sweep_dir,
                &DrumOpts {
                    skip: *skip,
                    core: *core,
                },
            )
        })
        .and_then(|r| {
            print!("{}", drum_markdown(&r));
            let out = out.clone().unwrap_or_else(|| sweep_dir.join("report"));
            write_drum(&r, &out).map(|files| (files, r.notes.clone()))
        }),
        ReportKind::Discrimination { dir, out } => discrimination(dir).and_then(|r| {
            let out = out.clone().unwrap_or_else(|| dir.join("report"));
            write_discrimination(&r, &out).map(|files| (files, r.notes.clone()))
        }),
    };
    match result {
        Ok((files, notes)) => {
            for n in notes {
                eprintln!("note: {n}");
            }
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            eprintln!("wrote {}", names.join(", "));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

// ---------------------------------------------------------------------------
// Errors.

/// Why a report could not be made. Input problems name the file (and line).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Csv(#[from] CsvError),
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("drawing {}: {source}", path.display())]
    Plot {
        path: PathBuf,
        #[source]
        source: PlotError,
    },
}

impl ReportError {
    /// The CLI's convention: 2 bad input, 4 I/O while writing.
    pub fn exit_code(&self) -> u8 {
        match self {
            ReportError::Input { .. } | ReportError::Csv(_) => 2,
            ReportError::Write { .. } | ReportError::Plot { .. } => 4,
        }
    }
}

/// A report option out of its range is bad input, like a broken sweep.
fn check_opts(dir: &Path, ok: bool, what: &str) -> Result<(), ReportError> {
    if ok {
        Ok(())
    } else {
        Err(input(dir, None, format!("bad option: {what}")))
    }
}

/// `snapshots.csv` of a run folder, for the reports that read every
/// snapshot: a sweep's runs keep only their final state unless asked.
fn snapshots_of(dir: &Path) -> Result<Csv, ReportError> {
    let path = dir.join("snapshots.csv");
    if !path.is_file() {
        return Err(input(
            &path,
            None,
            "no snapshots: this report reads every particle snapshot of a run, which a sweep keeps only when asked (`keep: Snapshots` in the sweep file, or `sinter sweep --keep snapshots`)",
        ));
    }
    Ok(Csv::read(&path)?)
}

/// Why a run's scene does not give the geometry a report measures.
#[derive(Debug, thiserror::Error)]
pub(super) enum GeometryError {
    #[error("the sweep's base scene cannot be found (sweep.json names it)")]
    NoBaseScene,
    #[error(transparent)]
    Scene(#[from] crate::engine::error::SceneError),
    /// The scene lacks the wall the report measures; the text says which.
    #[error("the scene has no {0}")]
    NoWall(&'static str),
}

/// Run `index`'s scene as the sweep ran it: the base scene with the fixed
/// and the run's own `--set`s.
pub(super) fn run_scene(
    sweep: &SweepDir,
    base: &Path,
    index: usize,
) -> Result<crate::scene::Loaded, GeometryError> {
    let mut sets = sweep.fixed_sets();
    sets.extend(sweep.sets_of(index).unwrap_or_default());
    Ok(crate::scene::load(base, &sets)?)
}

fn input(path: &Path, line: Option<usize>, message: impl Into<String>) -> ReportError {
    ReportError::Input {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}
