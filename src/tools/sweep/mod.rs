//! `sinter sweep SWEEP.ron`: one base scene run over many combinations of
//! field values, in parallel, resumable (docs/sweeps.md).
//!
//! Why it is built the way it is:
//! - A run's values are cut from the sweep file's own text (through the CST),
//!   never re-printed from parsed numbers, so `0.141` reaches the scene exactly
//!   as written and run k is the same scene as `sinter run BASE --set ...`.
//! - The whole run list is expanded and every combination loaded before the
//!   output folder is touched: a typo in run 900 must not cost 899 runs.
//! - `summary.json` is the last file a run writes, atomically; resume trusts
//!   it and nothing else, so a SIGKILL at any moment leaves either a finished
//!   run or a folder that is cleared and redone.
//! - Runs are independent and each is serial, so the results cannot depend on
//!   the pool size; only the wall times do.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::RngExt;
use rayon::prelude::*;
use serde::Deserialize;
use serde::de::IgnoredAny;
use serde_json::{Value, json};

use crate::engine::error::{SceneError, SceneIssue, SimError};
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::Locator;
use crate::scene::ron_cst::{self, Node, NodeKind, PathSeg};

/// Most runs one sweep may expand to (a guard against a product typo).
pub const MAX_RUNS: usize = 1_000_000;

/// Longest readable tag in a run folder's name (after the index).
const TAG_CHARS: usize = 64;

/// Fewest seconds between two rewrites of `sweep.csv` while runs finish:
/// thousands of millisecond runs must not each pay for an fsynced rewrite.
const CSV_EVERY: Duration = Duration::from_secs(1);

/// Purpose key of the jitter generators (see `scene::build::keyed_rng`).
const JITTER_PURPOSE: u64 = 0x5357_4545_505f_4a49;

/// Issues listed before the rest are only counted.
const MAX_ISSUES: usize = 20;

/// Runs failing only in their combination that are listed one by one.
const MAX_COMBO_RUNS: usize = 10;

#[cfg(feature = "mpi")]
mod mpi;
mod plan;
mod run;
mod shard;
mod tally;
mod validate;

use plan::*;
pub use plan::{Column, Noise, Plan, Run, jitter, plan, plan_str};
use run::*;
pub use run::{RESULT_COLUMNS, default_out};
pub use shard::{Shard, ShardError};
use tally::*;
pub use validate::Checked;

/// How `sinter sweep` was asked to run.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub out: Option<PathBuf>,
    pub threads: Option<usize>,
    pub quiet: bool,
    /// Run only this shard's runs (a job-array task).
    pub shard: Option<Shard>,
    /// Hand the runs out over MPI ranks (feature `mpi`).
    pub mpi: bool,
    /// Which files each run keeps, over the sweep file's `keep`.
    pub keep: Option<crate::engine::sim::Keep>,
}

/// `sinter sweep`. Exit codes: 0 every run completed; 2 bad input (nothing
/// run or written); 3 every run finished but some stopped on a numerical
/// guard; 4 some runs could not be set up or written; 130 interrupted.
pub fn main(sweep: &Path, opts: &Options) -> ExitCode {
    if opts.mpi {
        if opts.shard.is_some() {
            eprintln!(
                "error: --shard and --mpi cannot be combined: under MPI, rank 0 hands every run out itself (docs/cluster.md)"
            );
            return ExitCode::from(2);
        }
        if opts.threads.is_some() {
            eprintln!(
                "error: --threads does not apply with --mpi: each worker rank runs one run at a time; start one rank per core, plus one for rank 0 (docs/cluster.md)"
            );
            return ExitCode::from(2);
        }
        #[cfg(feature = "mpi")]
        return mpi::main(sweep, opts);
        #[cfg(not(feature = "mpi"))]
        {
            eprintln!(
                "error: --mpi: this sinter was built without MPI support; rebuild it with `cargo build --release --features mpi` (needs a system MPI and libclang; docs/cluster.md)"
            );
            return ExitCode::from(2);
        }
    }
    local(sweep, opts)
}

/// A sweep whose plan is checked and whose output folder is open.
struct Prepared {
    plan: Plan,
    out: PathBuf,
    /// Runs finished before this invocation are `Done` already.
    states: Vec<State>,
    /// Runs to do (this shard's, unfinished), in index order.
    todo: Vec<usize>,
    /// Runs this invocation answers for (the shard's, or all).
    owned: usize,
}

/// Plan, check every run, open `--out` and see what is finished. Err: the
/// exit code (the message is printed; a number, to be broadcast over MPI).
fn prepare(sweep: &Path, opts: &Options, pool: &rayon::ThreadPool) -> Result<Prepared, u8> {
    let mut plan = plan(sweep).map_err(|e| {
        eprintln!("{e}");
        2
    })?;
    if let Some(k) = opts.keep {
        plan.keep = k;
    }
    // Every run, also in a shard: a bad run fails every task of an array
    // alike, before any of them writes.
    let checked = pool.install(|| plan.validate()).map_err(|e| {
        eprintln!("{e}");
        2
    })?;
    let n = plan.runs.len();
    for (w, k) in &checked.warnings {
        eprintln!("warning: {w} ({k} of {n} runs)");
    }
    let out = opts.out.clone().unwrap_or_else(|| default_out(sweep));
    if let Err((msg, code)) = open_out(&out, &plan) {
        eprintln!("{msg}");
        return Err(code);
    }
    let mut states = vec![State::Pending; n];
    let mut todo = Vec::new();
    let mut owned = 0;
    for (k, run) in plan.runs.iter().enumerate() {
        if opts.shard.is_some_and(|s| !s.owns(k)) {
            continue;
        }
        owned += 1;
        match finished(&out.join("runs").join(&run.folder), &plan.hash) {
            Some(doc) => states[k] = State::Done(Row::of(&doc)),
            None => todo.push(k),
        }
    }
    if let Some(s) = opts.shard
        && owned == 0
    {
        eprintln!("warning: shard {s} holds no runs: this sweep has only {n}");
    }
    Ok(Prepared {
        plan,
        out,
        states,
        todo,
        owned,
    })
}

/// The sweep in this process, one run per worker thread.
fn local(sweep: &Path, opts: &Options) -> ExitCode {
    let t0 = Instant::now();
    let nthreads = match opts.threads {
        Some(0) => {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(nthreads)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start {nthreads} threads: {e}");
            return ExitCode::from(2);
        }
    };
    let p = match prepare(sweep, opts, &pool) {
        Ok(p) => p,
        Err(code) => return ExitCode::from(code),
    };
    let Prepared {
        plan,
        out,
        states,
        todo,
        owned,
    } = p;
    let tally = match Tally::start(&plan, &out, states, opts, owned, owned - todo.len()) {
        Ok(t) => t,
        Err(code) => return ExitCode::from(code),
    };
    let next = AtomicUsize::new(0);
    // Runs another process (a second sweep on this --out) holds: done last,
    // by waiting for its lock, so every process ends with the whole table.
    let deferred = Mutex::new(Vec::new());
    // A shared counter hands out runs in index order, so a killed sweep has
    // finished a prefix of the list, give or take the runs in flight.
    pool.scope(|s| {
        for _ in 0..nthreads.min(todo.len()) {
            s.spawn(|_| {
                while !crate::engine::signals::stop_requested() {
                    let Some(&i) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    match execute(&plan, i, &out) {
                        Attempt::Ran(state) => tally.record(i, state, true),
                        Attempt::Elsewhere(state) => tally.record(i, state, false),
                        Attempt::Busy => deferred.lock().expect("lock").push(i),
                        Attempt::Interrupted => break,
                    }
                }
                // Then the runs others held: poll their locks (a blocking
                // wait could not see SIGINT).
                loop {
                    let Some(i) = deferred.lock().expect("lock").pop() else {
                        break;
                    };
                    loop {
                        if crate::engine::signals::stop_requested() {
                            return;
                        }
                        match execute(&plan, i, &out) {
                            Attempt::Ran(state) => tally.record(i, state, true),
                            Attempt::Elsewhere(state) => tally.record(i, state, false),
                            Attempt::Busy => {
                                std::thread::sleep(Duration::from_millis(100));
                                continue;
                            }
                            Attempt::Interrupted => return,
                        }
                        break;
                    }
                }
            });
        }
    });
    let label = opts
        .shard
        .map(|s| format!(" shard {s}"))
        .unwrap_or_default();
    tally.finish(t0, &label, false)
}
