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

mod plan;
mod run;
mod validate;

use plan::*;
pub use plan::{Column, Noise, Plan, Run, jitter, plan, plan_str};
use run::*;
pub use run::{RESULT_COLUMNS, default_out};
pub use validate::Checked;

/// `sinter sweep`. Exit codes: 0 every run completed; 2 bad input (nothing
/// run or written); 3 every run finished but some stopped on a numerical
/// guard; 4 some runs could not be set up or written; 130 interrupted.
pub fn main(sweep: &Path, out: Option<PathBuf>, threads: Option<usize>, quiet: bool) -> ExitCode {
    let t0 = Instant::now();
    let nthreads = match threads {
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
    let plan = match plan(sweep) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let checked = match pool.install(|| plan.validate()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let n = plan.runs.len();
    for (w, k) in &checked.warnings {
        eprintln!("warning: {w} ({k} of {n} runs)");
    }
    let out = out.unwrap_or_else(|| default_out(sweep));
    if let Err((msg, code)) = open_out(&out, &plan) {
        eprintln!("{msg}");
        return ExitCode::from(code);
    }
    let mut states = vec![State::Pending; n];
    let mut todo = Vec::new();
    for (k, run) in plan.runs.iter().enumerate() {
        match finished(&out.join("runs").join(&run.folder), &plan.hash) {
            Some(doc) => states[k] = State::Done(Row::of(&doc)),
            None => todo.push(k),
        }
    }
    let skipped = n - todo.len();
    let book = Mutex::new(Book {
        states,
        written: None,
    });
    if let Err(e) = book.lock().expect("lock").write(&plan, &out, true) {
        eprintln!("error: writing {}: {e}", out.join("sweep.csv").display());
        return ExitCode::from(4);
    }
    crate::engine::signals::install();
    let bar = crate::io::progress::runs_bar(n as u64, quiet);
    bar.set_position(skipped as u64);
    bar.reset_eta();
    let ran = AtomicUsize::new(0);
    let elsewhere = AtomicUsize::new(0);
    let bad = AtomicUsize::new(0);
    let next = AtomicUsize::new(0);
    // Runs another process (a second sweep on this --out) holds: done last,
    // by waiting for its lock, so every process ends with the whole table.
    let deferred = Mutex::new(Vec::new());
    let t_run = Instant::now();
    let record = |i: usize, state: State, here: bool| {
        if here {
            ran.fetch_add(1, Ordering::Relaxed);
        } else {
            elsewhere.fetch_add(1, Ordering::Relaxed);
        }
        let problem = match &state {
            State::Done(r) if here && r.word != "completed" => Some(r.cells[7].clone()),
            State::Failed(m) => Some(format!("failed: {m}")),
            _ => None,
        };
        if let Some(p) = problem {
            let k = bad.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_message(format!("({k} not completed)"));
            bar.suspend(|| eprintln!("run {i} ({}): {p}", plan.runs[i].folder));
        }
        let mut b = book.lock().expect("lock");
        b.states[i] = state;
        if let Err(e) = b.write(&plan, &out, false) {
            bar.suspend(|| eprintln!("warning: writing sweep.csv: {e}"));
        }
        drop(b);
        bar.inc(1);
    };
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
                        Attempt::Ran(state) => record(i, state, true),
                        Attempt::Elsewhere(state) => record(i, state, false),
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
                            Attempt::Ran(state) => record(i, state, true),
                            Attempt::Elsewhere(state) => record(i, state, false),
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
    bar.finish_and_clear();
    let mut b = book.into_inner().expect("lock");
    if let Err(e) = b.write(&plan, &out, true) {
        eprintln!("error: writing {}: {e}", out.join("sweep.csv").display());
        return ExitCode::from(4);
    }
    let (mut stopped, mut failed, mut pending) = (0, 0, 0);
    for st in &b.states {
        match st {
            State::Pending => pending += 1,
            State::Failed(_) => failed += 1,
            State::Done(r) => match r.word {
                "stopped" => stopped += 1,
                "failed" => failed += 1,
                _ => {}
            },
        }
    }
    let ran = ran.into_inner();
    let skipped = skipped + elsewhere.into_inner();
    let minutes = t_run.elapsed().as_secs_f64() / 60.0;
    eprintln!(
        "sweep{}: {n} runs: {ran} run now, {skipped} skipped (finished before), {stopped} stopped on a numerical guard, {failed} failed{}; {:.2} s wall, {:.1} runs/min; table: {}",
        if plan.name.is_empty() {
            String::new()
        } else {
            format!(" \"{}\"", plan.name)
        },
        if pending > 0 {
            format!(", {pending} not run")
        } else {
            String::new()
        },
        t0.elapsed().as_secs_f64(),
        if minutes > 0.0 {
            ran as f64 / minutes
        } else {
            0.0
        },
        out.join("sweep.csv").display()
    );
    if pending > 0 {
        eprintln!("interrupted: rerun the same command to resume (finished runs are kept)");
        return ExitCode::from(130);
    }
    if failed > 0 {
        ExitCode::from(4)
    } else if stopped > 0 {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    }
}
