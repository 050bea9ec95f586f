//! Command-line interface.
//!
//! Exit codes: 0 success; 2 bad input (scene, flags, files); 3 the run
//! stopped on a numerical guard; 4 an I/O error while running; 130 stopped
//! by SIGINT/SIGTERM after checkpointing.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::engine::error::{SceneError, SimError};
use crate::engine::sim::{RunOptions, Simulation};

#[derive(Parser, Debug)]
#[command(name = "sinter", version, about = "Soft-sphere DEM with cohesive bonds", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene.
    Run {
        /// Scene file (RON).
        scene: PathBuf,
        /// Output directory. Default: runs/<scene name>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (results are identical for any count). Default: all cores.
        #[arg(long)]
        threads: Option<usize>,
        /// Override a scene field: --set run.seed=3 --set materials.glass.tangential.mu_s=0.2
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Continue a run from its checkpoint (bit-identical to an uninterrupted run).
    Resume {
        /// A checkpoint written by `run.checkpoint_every` or on SIGINT/SIGTERM.
        checkpoint: PathBuf,
        /// Output directory. Default: the checkpoint's directory.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scene and print its schedule and time-step analysis.
    Check {
        scene: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// Recompute fragments, M_lr/M_t and the fidelity A of a finished run from its files.
    Analyze {
        /// A run's output directory (holding particles.csv and bonds.csv).
        run_dir: PathBuf,
        /// Experimental fragment list (CSV with a `mass_fraction` column), e.g. data/experiment1_fragments.csv.
        #[arg(long)]
        experiment: Option<PathBuf>,
        /// Also join touching particles: centre distance ≤ L (s_i + s_j).
        #[arg(long, value_name = "L")]
        touching: Option<f64>,
    },
    /// Run a parameter sweep: a base scene and lists of field values (see docs/sweeps.md).
    Sweep {
        /// Sweep file (RON).
        sweep: PathBuf,
        /// Output directory. Default: runs/<sweep name>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs in parallel (each run on one thread). Default: all cores.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Build a bonded target from a recipe of stages (see docs/target.md).
    BuildTarget {
        /// Recipe file (RON).
        recipe: PathBuf,
        /// Output directory for the stages and the final body file.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        quiet: bool,
    },
    /// Render a snapshot of a run as a PNG (or every snapshot, for an animation).
    Render(crate::tools::render_cli::RenderArgs),
    /// Tables and figures of a finished sweep, like the paper's (see docs/report.md).
    Report(crate::tools::report::ReportArgs),
    /// Accuracy against cost: reference problems at a range of settings; writes docs/accuracy-cost.md.
    Accuracy(crate::tools::accuracy::AccuracyArgs),
    /// Throughput benchmarks (particle-steps per second); see docs/performance.md.
    Bench {
        /// Smaller sizes and shorter runs.
        #[arg(long)]
        quick: bool,
        /// Write the results as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Instead: the self-gravity tree's accuracy against cost (writes OUT/accuracy-cost-gravity.md).
        #[arg(long)]
        gravity: bool,
        /// Output directory of `--gravity`.
        #[arg(long, default_value = "docs", requires = "gravity")]
        out: PathBuf,
    },
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scene,
            out,
            threads,
            sets,
            quiet,
        } => run(&scene, out, threads, &sets, quiet),
        Command::Check { scene, sets } => check(&scene, &sets),
        Command::Resume {
            checkpoint,
            out,
            threads,
            quiet,
        } => resume(&checkpoint, out, threads, quiet),
        Command::Analyze {
            run_dir,
            experiment,
            touching,
        } => analyze(&run_dir, experiment.as_deref(), touching),
        Command::Sweep {
            sweep,
            out,
            threads,
            quiet,
        } => crate::tools::sweep::main(&sweep, out, threads, quiet),
        Command::BuildTarget { recipe, out, quiet } => {
            crate::tools::build_target::main(&recipe, out, quiet)
        }
        Command::Render(args) => crate::tools::render_cli::main(&args),
        Command::Report(args) => crate::tools::report::main(&args),
        Command::Accuracy(args) => crate::tools::accuracy::main(&args),
        Command::Bench {
            quick,
            json,
            gravity,
            out,
        } => match gravity {
            true => crate::tools::gravity_study::main(quick, &out, json.as_deref()),
            false => crate::tools::bench::main(quick, json.as_deref()),
        },
    }
}

fn scene_error(e: &SceneError) -> ExitCode {
    eprintln!("{e}");
    ExitCode::from(2)
}

/// Run `f` inside a pool of `threads` workers (or the default pool).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, String> {
    match threads {
        None => Ok(f()),
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("cannot start {n} threads: {e}"))
            .map(|p| p.install(f)),
    }
}

fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    PathBuf::from("runs").join(stem)
}

fn run(
    scene: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    sets: &[String],
    quiet: bool,
) -> ExitCode {
    let loaded = match crate::scene::load(scene, sets) {
        Ok(l) => l,
        Err(e) => return scene_error(&e),
    };
    let out = out.unwrap_or_else(|| default_out(scene));
    if out.exists() && !out.is_dir() {
        eprintln!(
            "error: --out {}: exists and is not a directory",
            out.display()
        );
        return ExitCode::from(2);
    }
    let opts = RunOptions {
        out_dir: Some(out.clone()),
    };
    drive(threads, quiet, &out, move || {
        Simulation::new(loaded, &opts).map_err(|e| scene_error(&e))
    })
}

fn resume(
    checkpoint: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
) -> ExitCode {
    let out = out.unwrap_or_else(|| checkpoint.parent().unwrap_or(Path::new(".")).to_path_buf());
    let cp = checkpoint.to_path_buf();
    let dir = out.clone();
    drive(threads, quiet, &out, move || {
        crate::engine::checkpoint::restore(&cp, Some(dir)).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(2)
        })
    })
}

/// Build (inside the thread pool), run with a progress bar, then write
/// `summary.json` and the analysis. Shared by `run` and `resume`.
fn drive(
    threads: Option<usize>,
    quiet: bool,
    out: &Path,
    make: impl FnOnce() -> Result<Simulation, ExitCode> + Send,
) -> ExitCode {
    let nthreads = threads.unwrap_or_else(rayon::current_num_threads);
    let result = with_threads(threads, || {
        let mut sim = make()?;
        for w in &sim.dt.warnings {
            eprintln!("warning: {w}");
        }
        crate::engine::signals::install();
        // A staged run's end is a time; show progress in thousandths of it.
        let end_time = sim.end_time;
        let len = if end_time.is_some() {
            1000
        } else {
            sim.end_step
        };
        let pos = move |s: &Simulation| match end_time {
            Some(t) => (1000.0 * s.res.time / t) as u64,
            None => s.res.step,
        };
        let bar = progress_bar(len, quiet);
        bar.set_position(pos(&sim));
        let r = sim.run(|s| {
            bar.set_position(pos(s));
            bar.set_message(format!("step {}, t = {:.4e} s", s.res.step, s.res.time));
        });
        bar.finish_and_clear();
        Ok((sim, r))
    });
    let (mut sim, r) = match result {
        Ok(Ok(v)) => v,
        Ok(Err(code)) => return code,
        Err(msg) => {
            eprintln!("error: {msg}");
            return ExitCode::from(2);
        }
    };
    let (status, code) = match &r {
        Ok(()) => ("completed".to_string(), ExitCode::SUCCESS),
        Err(SimError::Numerical { .. }) => (
            format!("stopped: {}", r.as_ref().unwrap_err()),
            ExitCode::from(3),
        ),
        Err(SimError::Interrupted { .. }) => ("interrupted".to_string(), ExitCode::from(130)),
        Err(e) => (format!("failed: {e}"), ExitCode::from(4)),
    };
    let mut doc = crate::io::summary::summary(&mut sim, &status, nthreads);
    if sim.resumed {
        doc["resumed"] = serde_json::json!(true);
    }
    if let Some(exp) = &sim.loaded.scene.output.experiment {
        let path = crate::tools::analyze::scene_relative(&sim.loaded.source.path, exp);
        match crate::tools::analyze::analyze(out, Some(&path), None) {
            Ok(a) => {
                doc["fidelity_A"] = serde_json::json!(a.fidelity);
                doc["experiment"] = serde_json::json!(path.display().to_string());
            }
            Err(e) => eprintln!("warning: analysis against {}: {e}", path.display()),
        }
    }
    let text = serde_json::to_string_pretty(&doc).expect("summary serialises");
    if let Err(e) = crate::io::output::atomic_write(&out.join("summary.json"), text.as_bytes()) {
        eprintln!("error: writing {}: {e}", out.join("summary.json").display());
        return ExitCode::from(4);
    }
    if let Err(e) = &r {
        eprintln!("error: {e}");
    } else if !quiet {
        eprintln!(
            "{} steps, {:.4e} s simulated in {:.2} s wall ({:.0} steps/s); outputs in {}",
            sim.res.step,
            sim.res.time,
            sim.wall_seconds,
            sim.res.step as f64 / sim.wall_seconds.max(1e-12),
            out.display()
        );
    }
    code
}

fn progress_bar(len: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} steps {msg} {per_sec} ETA {eta}",
        )
        .expect("valid template"),
    );
    bar
}

/// Print to stdout, ignoring a closed pipe (`sinter check … | head`).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

fn check(scene: &Path, sets: &[String]) -> ExitCode {
    let loaded = match crate::scene::load(scene, sets) {
        Ok(l) => l,
        Err(e) => return scene_error(&e),
    };
    let dt = crate::engine::timestep::analyse(&loaded.scene, &loaded.built);
    say!("scene: {}", scene.display());
    say!(
        "particles: {} ({} projectiles), bonds: {}, walls: {}",
        loaded.built.particles.len(),
        loaded
            .built
            .particles
            .iter()
            .filter(|p| p.projectile)
            .count(),
        loaded.built.bonds.len(),
        loaded.built.walls.len()
    );
    say!("time step: {:.4e} s", dt.dt);
    say!();
    say!(
        "{:<28} {:>10} {:>10} {:>10} {:>8} {:>9} {:>10} {:>9} {:>8}",
        "pair",
        "k [N/m]",
        "mu [kg]",
        "tau [s]",
        "steps",
        "v [m/s]",
        "x_v [m]",
        "F [N]",
        "x/r"
    );
    for r in &dt.rows {
        say!(
            "{:<28} {:>10.3e} {:>10.3e} {:>10.3e} {:>8.1} {:>9.3} {:>10.3e} {:>9.3e} {:>7.2}%",
            r.pair,
            r.k,
            r.mu,
            r.tau,
            r.steps_per_collision,
            r.approach_speed,
            r.overlap_kinetic,
            r.load,
            100.0 * r.overlap_fraction
        );
    }
    say!();
    say!(
        "overlap guards: warn {:.0} %, severe {:.0} %, stop {:.0} % of the smaller radius",
        100.0 * loaded.scene.guards.warn,
        100.0 * loaded.scene.guards.severe,
        100.0 * loaded.scene.guards.stop
    );
    for w in &dt.warnings {
        say!("warning: {w}");
    }
    // Building the simulation re-checks the step (with located errors) and the schedule.
    match Simulation::new(loaded, &RunOptions::default()) {
        Ok(sim) => {
            say!("schedule: {}", sim.schedule.names().join(" → "));
            match (sim.end_time, sim.dt.coarse_dt) {
                (Some(t), Some(c)) => say!(
                    "staged step: fine {:.4e} s near projectiles, coarse {c:.4e} s otherwise; run to t = {t} s",
                    sim.res.params.dt
                ),
                _ => say!("steps to run: {}", sim.end_step),
            }
            ExitCode::SUCCESS
        }
        Err(e) => scene_error(&e),
    }
}

fn analyze(dir: &Path, experiment: Option<&Path>, touching: Option<f64>) -> ExitCode {
    if !dir.join("particles.csv").is_file() {
        eprintln!(
            "error: {}: no particles.csv here; give the output directory of a finished run",
            dir.display()
        );
        return ExitCode::from(2);
    }
    if let Some(l) = touching
        && !(l.is_finite() && (1.0..=3.0).contains(&l))
    {
        eprintln!("error: --touching must be in [1, 3], got {l}");
        return ExitCode::from(2);
    }
    match crate::tools::analyze::analyze(dir, experiment, touching) {
        Ok(a) => {
            say!(
                "fragments: {} ({} single particles)",
                a.summary.fragment_count,
                a.summary.single_particle_count
            );
            say!(
                "largest remnant M_lr/M_t: {:.4}",
                a.summary.largest_fraction
            );
            if let Some(f) = a.fidelity {
                say!("fidelity A: {f:.5}");
            }
            say!(
                "wrote {}/fragments.csv and analysis.json{}",
                dir.display(),
                if a.fidelity.is_some() {
                    ", cumulative.png/svg"
                } else {
                    ""
                }
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
