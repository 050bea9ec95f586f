//! `sinter sweep --mpi`: the runs handed out over MPI ranks (feature `mpi`).
//!
//! Rank 0 plans and checks the sweep, opens `--out`, writes `sweep.csv` and
//! hands out run indices one at a time to whichever rank asks: runs differ
//! in cost by orders of magnitude (a miss against a shattered target), so a
//! static split would leave ranks idle. Every other rank reads the sweep
//! file itself (cheap next to validation) and proves it read the same one by
//! sending the plan's hash; it runs one run at a time, in its own folder
//! under the run lock, exactly as `execute` does for a thread, so results,
//! resume and sharing `--out` with other sweeps are those of any sweep.
//! Reports travel as JSON; the table is rebuilt from them, not from the
//! shared file system, which a cluster may show rank 0 late.

use std::collections::VecDeque;

use ::mpi::Threading;
use ::mpi::traits::*;
use serde::Serialize;

use super::*;

/// A worker's message to rank 0.
#[derive(Debug, Serialize, Deserialize)]
enum Report {
    /// Plan read; the hash shows it is rank 0's.
    Ready {
        hash: String,
    },
    /// This rank cannot take part (it could not read the sweep).
    Fatal {
        why: String,
    },
    Ran {
        index: usize,
        state: Sent,
    },
    /// Another process finished it meanwhile.
    Elsewhere {
        index: usize,
        state: Sent,
    },
    /// Another process holds it: hand it out again later.
    Busy {
        index: usize,
    },
    /// Stopped by SIGINT/SIGTERM; redone on resume.
    Interrupted {
        index: usize,
    },
}

/// A run's outcome as sent.
#[derive(Debug, Serialize, Deserialize)]
enum Sent {
    Done(Vec<String>),
    Failed(String),
}

impl From<State> for Sent {
    fn from(s: State) -> Sent {
        match s {
            State::Done(r) => Sent::Done(r.cells),
            State::Failed(m) => Sent::Failed(m),
            State::Pending => Sent::Failed("not run".into()),
        }
    }
}

impl From<Sent> for State {
    fn from(s: Sent) -> State {
        match s {
            Sent::Done(cells) => State::Done(Row::from_cells(cells)),
            Sent::Failed(m) => State::Failed(m),
        }
    }
}

/// Rank 0's nap between probes: far below any run's cost.
const POLL: Duration = Duration::from_millis(2);

/// Rank 0's reply: the next run index, or this (no more work: exit).
const NO_MORE: i64 = -1;

/// The rank count the launcher meant, from the variables OpenMPI, MPICH's
/// Hydra and PMIx set in every rank's environment.
fn launched_size() -> Option<i64> {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_SIZE",
        "MPI_LOCALNRANKS",
    ]
    .iter()
    .find_map(|v| std::env::var(v).ok()?.trim().parse().ok())
}

pub(super) fn main(sweep: &Path, opts: &Options) -> ExitCode {
    let Some((universe, _)) = ::mpi::initialize_with_threading(Threading::Funneled) else {
        eprintln!("error: --mpi: MPI could not be initialised");
        return ExitCode::from(4);
    };
    let world = universe.world();
    if world.size() == 1 {
        // An mpiexec of another MPI than the one sinter was linked with
        // starts every rank as a world of one: N full sweeps, not one.
        if let Some(n) = launched_size().filter(|&n| n > 1) {
            eprintln!(
                "error: --mpi: the launcher started {n} ranks but this process sees a world of 1: the mpiexec on PATH belongs to another MPI than the one sinter was built with. Call that MPI's own launcher explicitly (Debian's OpenMPI: /usr/bin/mpiexec; docs/cluster.md)"
            );
            return ExitCode::from(2);
        }
        return local(sweep, opts);
    }
    if world.rank() == 0 {
        coordinate(&world, sweep, opts)
    } else {
        work(&world, sweep, opts)
    }
}

/// Rank 0: plan, check, open, hand out, record, report.
fn coordinate(world: &impl Communicator, sweep: &Path, opts: &Options) -> ExitCode {
    let t0 = Instant::now();
    let size = world.size() as usize;
    let root = world.process_at_rank(0);
    // Validation is rank 0's alone; it may use the node's cores for it.
    let pool = match rayon::ThreadPoolBuilder::new().build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start threads: {e}");
            let mut go = 4i32;
            root.broadcast_into(&mut go);
            return ExitCode::from(4);
        }
    };
    let prepared = prepare(sweep, opts, &pool);
    let started = prepared.as_ref().map_err(|&c| c).and_then(|p| {
        Tally::start(
            &p.plan,
            &p.out,
            p.states.clone(),
            opts,
            p.owned,
            p.owned - p.todo.len(),
        )
    });
    let mut go: i32 = match &started {
        Ok(_) => 0,
        Err(code) => i32::from(*code),
    };
    // Every rank waits here for the verdict, so none runs a bad sweep.
    root.broadcast_into(&mut go);
    let (Ok(p), Ok(tally)) = (&prepared, started) else {
        return ExitCode::from(go as u8);
    };
    let mut queue: VecDeque<usize> = p.todo.iter().copied().collect();
    let mut live = size - 1;
    let mut per_rank = vec![0usize; size];
    let mut interrupted = false;
    while live > 0 {
        // Probe and nap rather than block: a blocking receive spins a core
        // in most MPIs, and rank 0 shares one with a worker.
        let Some(probed) = world.any_process().immediate_probe() else {
            std::thread::sleep(POLL);
            continue;
        };
        let src = probed.source_rank();
        let (bytes, _) = world.process_at_rank(src).receive_vec::<u8>();
        let report = serde_json::from_slice::<Report>(&bytes).unwrap_or_else(|e| Report::Fatal {
            why: format!("unreadable report ({e})"),
        });
        match report {
            Report::Ready { hash } if hash != p.plan.hash => {
                tally.say(&format!(
                    "error: rank {src} read a different sweep than rank 0 (its plan hash is {hash}, rank 0's {}); every rank must see the same sweep file, base scene and experiment. Rank {src} takes no runs",
                    p.plan.hash
                ));
                root_reply(world, src, NO_MORE);
                live -= 1;
                continue;
            }
            Report::Ready { .. } => {}
            Report::Fatal { why } => {
                tally.say(&format!("error: rank {src}: {why}; it takes no runs"));
                live -= 1;
                continue;
            }
            Report::Ran { index, state } => {
                per_rank[src as usize] += 1;
                tally.record(index, state.into(), true);
            }
            Report::Elsewhere { index, state } => tally.record(index, state.into(), false),
            Report::Busy { index } => queue.push_back(index),
            Report::Interrupted { .. } => interrupted = true,
        }
        let next = if interrupted || crate::engine::signals::stop_requested() {
            None
        } else {
            queue.pop_front()
        };
        root_reply(world, src, next.map_or(NO_MORE, |i| i as i64));
        if next.is_none() {
            live -= 1;
        }
    }
    let code = tally.finish(t0, &format!(" over {size} MPI ranks"), interrupted);
    let counts: Vec<String> = (1..size)
        .map(|r| format!("rank {r}: {}", per_rank[r]))
        .collect();
    eprintln!("runs run per worker rank: {}", counts.join(", "));
    code
}

fn root_reply(world: &impl Communicator, rank: i32, value: i64) {
    world.process_at_rank(rank).send(&value);
}

/// Ranks 1…: run what rank 0 hands out until it says there is no more.
fn work(world: &impl Communicator, sweep: &Path, opts: &Options) -> ExitCode {
    let rank = world.rank();
    let root = world.process_at_rank(0);
    let plan = plan(sweep);
    let mut go = 0i32;
    root.broadcast_into(&mut go);
    if go != 0 {
        // Rank 0 said why.
        return ExitCode::from(go as u8);
    }
    let send = |r: &Report| root.send(&serde_json::to_vec(r).expect("a report serialises")[..]);
    let plan = match plan {
        Ok(p) => p,
        Err(e) => {
            send(&Report::Fatal {
                why: format!("cannot read the sweep: {e}"),
            });
            // Rank 0 reports it and goes on with the other ranks; a non-zero
            // exit here would make mpiexec abort the whole job.
            return ExitCode::SUCCESS;
        }
    };
    let out = opts.out.clone().unwrap_or_else(|| default_out(sweep));
    // Rank 0 made it before it said go; flushes through it report every
    // write-back error from now on.
    let anchor = std::fs::OpenOptions::new()
        .write(true)
        .open(out.join(crate::io::run_dir::LOCK))
        .ok();
    crate::engine::signals::install();
    send(&Report::Ready {
        hash: plan.hash.clone(),
    });
    loop {
        let (next, _) = root.receive::<i64>();
        let Ok(i) = usize::try_from(next) else {
            break;
        };
        if i >= plan.runs.len() {
            eprintln!(
                "error: rank {rank}: rank 0 handed out run {i} of a {}-run sweep",
                plan.runs.len()
            );
            flush_own(rank, anchor.as_ref());
            return ExitCode::from(4);
        }
        let report = match execute(&plan, i, &out) {
            Attempt::Ran(s) => Report::Ran {
                index: i,
                state: s.into(),
            },
            Attempt::Elsewhere(s) => Report::Elsewhere {
                index: i,
                state: s.into(),
            },
            Attempt::Busy => {
                // Not at once: if it is the last run left, it comes straight back.
                std::thread::sleep(Duration::from_millis(100));
                Report::Busy { index: i }
            }
            Attempt::Interrupted => Report::Interrupted { index: i },
        };
        send(&report);
    }
    flush_own(rank, anchor.as_ref());
    ExitCode::SUCCESS
}

/// The names of this rank's last summaries were left to the next flush;
/// another node's file system is not rank 0's to flush.
fn flush_own(rank: i32, anchor: Option<&std::fs::File>) {
    if let Some(a) = anchor.filter(|a| crate::io::atomic::whole_flush_reliable(a))
        && let Err(e) = crate::io::atomic::flush_through(a)
    {
        eprintln!("warning: rank {rank}: flushing the sweep's folder: {e}");
    }
}
