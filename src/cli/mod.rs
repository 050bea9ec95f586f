//! Command-line interface.
//!
//! Exit codes: 0 success; 2 bad input (scene, flags, files; nothing
//! written); 3 the run stopped on a numerical guard (the last good state is
//! written); 4 an I/O error (the message names the file); 130 stopped by
//! SIGINT/SIGTERM after checkpointing.

/// Print to stdout, ignoring a closed pipe (`sinter check … | head`).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

mod check;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::engine::error::{SceneError, SimError};
use crate::engine::sim::{RunOptions, Simulation};
use crate::io::run_dir::{RunDir, SceneId};

// Kept here too: `cli::with_threads` is how tests and scripts have always
// reached it; tools call it from the engine, below them.
pub use crate::engine::threads::{ThreadsError, with_threads};

#[derive(Parser, Debug)]
#[command(name = "sinter", version, about = "Soft-sphere DEM with cohesive bonds", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene: writes particles.csv, energy.csv, summary.json, … into the output directory.
    Run {
        /// Scene file (RON; docs/scene-format.md).
        scene: PathBuf,
        /// Output directory. Default: runs/<scene file name without .ron>, e.g. runs/impact78 for scenes/impact78.ron.
        /// A directory holding another scene's run (its manifest.json) is refused; a rerun of the same scene replaces its files.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads (results are identical for any count). Default: all cores.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Override a scene field, repeatable: --set run.seed=3 --set materials.glass.tangential.mu_s=0.2.
        /// Missing optional blocks are created (--set output.vtk=true).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// No progress bar and no final line (errors and warnings still print).
        #[arg(long)]
        quiet: bool,
    },
    /// Continue a run from its checkpoint (bit-identical to an uninterrupted run).
    Resume {
        /// A checkpoint written by `run.checkpoint_every` or on SIGINT/SIGTERM (e.g. runs/impact78/checkpoint.bin).
        checkpoint: PathBuf,
        /// The run's output directory (it must hold that run's manifest.json and files). Default: the checkpoint's directory.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads (results are identical for any count). Default: all cores.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// No progress bar and no final line.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a file and say what it would do: a scene (schedule, particles,
    /// time-step analysis), a sweep (every run validated, the plan), a
    /// build-target recipe (its stages) or a body file.
    Check {
        /// The file to check: scene, sweep, recipe or body file (RON); the kind is read from the file.
        file: PathBuf,
        /// Override a scene field before checking (scenes only), as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// Recompute fragments, M_lr/M_t and the fidelity A of a finished run from its files.
    Analyze {
        /// A run's output directory (holding particles.csv and bonds.csv).
        run_dir: PathBuf,
        /// Experimental fragment list (CSV with a `mass_fraction` column), e.g. data/experiment1_fragments.csv. Default: none (no A).
        #[arg(long, value_name = "FILE")]
        experiment: Option<PathBuf>,
        /// Also join touching particles: centre distance ≤ L (s_i + s_j), L in [1, 3]. Default: bonds only.
        #[arg(long, value_name = "L")]
        touching: Option<f64>,
    },
    /// Run a parameter sweep: a base scene and lists of field values (see docs/sweeps.md).
    Sweep {
        /// Sweep file (RON).
        sweep: PathBuf,
        /// Output directory. Default: runs/<sweep file name without .ron>. Rerunning resumes; several processes may share it.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Runs in parallel (each run on one thread). Default: all cores.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Run only shard K of N (K = 1..N, as Slurm's --array=1-N): the runs whose index i has i mod N = K - 1.
        /// Shards may run at once into one --out; each writes sweep.shard-K-of-N.csv, and a plain sweep afterwards writes sweep.csv (docs/cluster.md).
        // Hyphen values reach the parser, so `--shard -1/4` gets the K/N rule, not "unexpected argument".
        #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
        shard: Option<crate::tools::sweep::Shard>,
        /// Which files each run keeps: final (the final state, summary, walls.csv, bonds_broken.csv: what the
        /// reports read), snapshots (also the numbered snapshots) or all (also energy.csv, VTK, plots).
        /// Default: the sweep file's `keep`, else final.
        #[arg(long, value_name = "LEVEL", value_parser = clap::value_parser!(crate::engine::sim::Keep))]
        keep: Option<crate::engine::sim::Keep>,
        /// Hand the runs out over MPI ranks (under mpiexec; needs a build with `--features mpi`; docs/cluster.md).
        #[arg(long)]
        mpi: bool,
    },
    /// Build a bonded target from a recipe of stages (see docs/target.md).
    BuildTarget {
        /// Recipe file (RON).
        recipe: PathBuf,
        /// Override a recipe field: --set seed=3 (a random target's seed)
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Output directory for the stages and the final body file. Default: runs/<recipe stem>, or runs/<folder> for a file named recipe.ron.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress bars.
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
        /// Write the results as JSON here. Default: print only.
        #[arg(long, value_name = "FILE")]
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
    crate::engine::signals::ignore_file_size_limit_signal();
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scene,
            out,
            threads,
            sets,
            quiet,
        } => run(&scene, out, threads, &sets, quiet),
        Command::Check { file, sets } => check::main(&file, &sets),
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
            shard,
            keep,
            mpi,
        } => crate::tools::sweep::main(
            &sweep,
            &crate::tools::sweep::Options {
                out,
                threads,
                quiet,
                shard,
                mpi,
                keep,
            },
        ),
        Command::BuildTarget {
            recipe,
            sets,
            out,
            quiet,
        } => crate::tools::build_target::main(&recipe, &sets, out, quiet),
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

/// `with_threads` for a command: a bad `--threads` is exit 2.
fn in_pool(threads: Option<usize>, f: impl FnOnce() -> ExitCode + Send) -> ExitCode {
    with_threads(threads, f).unwrap_or_else(|msg| {
        eprintln!("error: {msg}");
        ExitCode::from(2)
    })
}

fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    PathBuf::from("runs").join(stem)
}

/// Check `--out` before anything is written: not a file, and writable.
fn check_out(out: &Path) -> Result<(), ExitCode> {
    if out.exists() && !out.is_dir() {
        eprintln!(
            "error: --out {}: exists and is not a directory",
            out.display()
        );
        return Err(ExitCode::from(2));
    }
    crate::io::paths::check_writable(out).map_err(|e| {
        eprintln!("error: --out {}: {e}", out.display());
        ExitCode::from(4)
    })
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
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let out = out.unwrap_or_else(|| default_out(scene));
    if out.exists() && !out.is_dir() {
        eprintln!(
            "error: --out {}: exists and is not a directory",
            out.display()
        );
        return ExitCode::from(2);
    }
    let id = SceneId::of(&loaded.source);
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    in_pool(threads, move || {
        // Built (every check done) before the directory is touched.
        let sim = match Simulation::new(loaded, &opts) {
            Ok(s) => s,
            Err(e) => return scene_error(&e),
        };
        if let Err(code) = check_out(&out) {
            return code;
        }
        let dir = match RunDir::fresh(&out, &id) {
            Ok(d) => d,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(e.exit_code());
            }
        };
        drive(sim, &dir, quiet)
    })
}

fn resume(
    checkpoint: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
) -> ExitCode {
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    };
    let c = match crate::engine::checkpoint::read(checkpoint) {
        Ok(c) => c,
        Err(e) => return fail(&e),
    };
    let out = out.unwrap_or_else(|| checkpoint.parent().unwrap_or(Path::new(".")).to_path_buf());
    let dir = match RunDir::resume(&out, &c.run_id, checkpoint) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    if let Err(e) = crate::engine::checkpoint::verify_streams(&c, &out, checkpoint) {
        return fail(&e);
    }
    let cp = checkpoint.to_path_buf();
    in_pool(
        threads,
        move || match crate::engine::checkpoint::restore_from(c, &cp, Some(out)) {
            Ok(sim) => drive(sim, &dir, quiet),
            Err(e) => fail(&e),
        },
    )
}

/// Files a finished run has beside what the output system wrote.
const AFTER_RUN: [&str; 6] = [
    "summary.json",
    "checkpoint.bin",
    "fragments.csv",
    "analysis.json",
    "cumulative.png",
    "cumulative.svg",
];

/// Run with a progress bar, then write `summary.json` and the analysis, and
/// say how it ended. Shared by `run` and `resume`.
fn drive(mut sim: Simulation, dir: &RunDir, quiet: bool) -> ExitCode {
    let nthreads = rayon::current_num_threads();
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
        Some(t) => (1000.0 * s.res.clock.time / t) as u64,
        None => s.progress_steps(),
    };
    let step0 = sim.res.clock.step;
    // The run's new files skip their own flushes while little unwritten data
    // is about (the 90-bead impact's snapshots and final files were ~60
    // device flushes, a third of its wall time). Each checkpoint, and at the
    // end the summary, is a marker: everything written before it is made
    // durable, by one flush of the file system through the lock file (open
    // since before the first write), just before it is named, so a
    // checkpoint or summary that survives a crash never names an output, or
    // a stream length, that did not (`io::atomic::deferred_resumable`).
    let go = move |mut sim: Simulation| {
        let bar = crate::io::progress::StepBar::new(len, quiet, step0);
        bar.update(pos(&sim), sim.res.clock.step, sim.res.clock.time);
        let r = sim.run_steps(|s| bar.update(pos(s), s.res.clock.step, s.res.clock.time));
        bar.finish();
        finish(sim, r, dir, quiet, step0, nthreads)
    };
    match dir.anchor().try_clone() {
        Ok(anchor) => {
            sim.flush_anchor = Some(anchor);
            crate::io::atomic::deferred_resumable(dir.anchor(), || go(sim))
        }
        Err(_) => go(sim),
    }
}

/// The end of [`drive`]: final outputs, summary, analysis, manifest.
fn finish(
    mut sim: Simulation,
    r: Result<(), SimError>,
    dir: &RunDir,
    quiet: bool,
    step0: u64,
    nthreads: usize,
) -> ExitCode {
    let out = dir.path.clone();
    let r = sim.finish_run(r);
    let walls = sim.res.walls.name.clone();
    let (status, code) = match &r {
        Ok(()) => ("completed".to_string(), ExitCode::SUCCESS),
        Err(e @ SimError::Numerical { .. }) => (
            format!("stopped: {}", e.describe(&walls)),
            ExitCode::from(3),
        ),
        Err(SimError::Interrupted { .. }) => ("interrupted".to_string(), ExitCode::from(130)),
        Err(e) => (format!("failed: {e}"), ExitCode::from(4)),
    };
    // The run's own error first: if it was an I/O error, the summary may fail too.
    match &r {
        Err(SimError::Interrupted { step }) => {
            match sim.checkpoint_path().filter(|p| p.is_file()) {
                Some(cp) => eprintln!(
                    "interrupted by signal at step {step}; checkpoint written to {}. Continue with:\n  sinter resume {}",
                    cp.display(),
                    shell_word(&cp.display().to_string())
                ),
                None => eprintln!(
                    "interrupted by signal at step {step}; no checkpoint could be written"
                ),
            }
        }
        Err(e) => eprintln!("error: {}", e.describe(&walls)),
        Ok(()) => {}
    }
    let mut doc = crate::io::summary::summary(&mut sim, &status, nthreads);
    if sim.resumed {
        doc["resumed"] = serde_json::json!(true);
    }
    if let Some(exp) = &sim.loaded.scene.output.experiment {
        let path = crate::io::paths::scene_relative(&sim.loaded.source.path, exp);
        match crate::tools::analyze::analyze(&out, Some(&path), None, true) {
            Ok(a) => {
                doc["fidelity_A"] = serde_json::json!(a.fidelity);
                doc["experiment"] = serde_json::json!(path.display().to_string());
            }
            Err(e) => eprintln!("warning: analysis against {}: {e}", path.display()),
        }
    }
    let text = serde_json::to_string_pretty(&doc).expect("summary serialises");
    // The manifest lists the summary before it exists, so that the summary
    // stays the last file the run writes (the one flush covers the manifest).
    let word = status.split(':').next().unwrap_or("finished");
    if let Err(e) = dir.record(&AFTER_RUN, &[("summary.json", text.len() as u64)], word) {
        eprintln!("error: {e}");
        return ExitCode::from(4);
    }
    if let Err(e) = crate::io::atomic::write_last(
        &out.join("summary.json"),
        text.as_bytes(),
        sim.flush_anchor.as_ref(),
    ) {
        eprintln!("error: {e}");
        return ExitCode::from(4);
    }
    if r.is_ok() && !quiet {
        eprintln!("{}", final_line(&sim, &out, step0));
    }
    code
}

/// `word` quoted for a POSIX shell when it needs it.
fn shell_word(word: &str) -> String {
    if word
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "/._-+:=,@".contains(c))
    {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// What a finished run did: steps, time, rate, overlap events, how it ended.
/// `step0`: where this invocation started (a resumed run did not take the steps before it).
fn final_line(sim: &Simulation, out: &Path, step0: u64) -> String {
    use crate::io::num::Num;
    let res = &sim.res;
    let g = &res.diag.guards;
    let walls = &res.walls.name;
    let mut s = format!(
        "{} steps, {} s simulated in {:.2} s wall ({})",
        res.clock.step,
        Num(res.clock.time),
        sim.wall_seconds,
        crate::io::progress::rate(
            res.clock.step.saturating_sub(step0) as f64 / sim.wall_seconds.max(1e-12),
            "steps"
        )
    );
    let guards = &res.params.guards;
    s.push_str(&format!(
        "; {} severe-overlap events (> {:.0} % of the smaller radius), {} above {:.0} %",
        g.severe_events,
        100.0 * guards.severe,
        g.warn_events,
        100.0 * guards.warn
    ));
    if g.max_fraction > 0.0 {
        s.push_str(&format!(
            ", largest {:.2} % ({}, step {})",
            100.0 * g.max_fraction,
            crate::engine::error::describe_ids(&[g.max_ids.0, g.max_ids.1], walls),
            g.max_at_step
        ));
    }
    if let Some(rule) = &sim.loaded.scene.run.stop_when
        && res.flags.stop_requested
    {
        let planned = match sim.end_time {
            Some(t) => format!("{} s", Num(t)),
            None => format!("{} steps", sim.end_step),
        };
        s.push_str(&format!(
            "; ended early by run.stop_when ({}) at t = {} s (planned: {planned})",
            crate::io::summary::stop_rule_name(rule),
            Num(res.clock.time)
        ));
    }
    s.push_str(&format!("; outputs in {}", out.display()));
    s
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
    match crate::tools::analyze::analyze(dir, experiment, touching, true) {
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
