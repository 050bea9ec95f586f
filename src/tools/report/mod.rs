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
mod figures;
mod hopper;
mod impact;
mod paper;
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
pub use figures::{write_brazilian, write_impact};
pub use hopper::{HopperOpts, HopperReport, HopperRun, hopper, hopper_markdown, write_hopper};
pub use impact::{BEST_RUNS, EnsembleStats, ImpactReport, PointStats, ScoredRun, SetStats, impact};
pub use paper::{
    DEFAULT_DIAMETER, DEFAULT_THICKNESS, EXPERIMENT_LARGEST, MEASURED_STRENGTH, PAPER_TABLE1,
    PAPER_TABLE2, POINT_TOLERANCE, PaperBest, PaperPoint, paper_point,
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

fn input(path: &Path, line: Option<usize>, message: impl Into<String>) -> ReportError {
    ReportError::Input {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}
