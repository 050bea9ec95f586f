//! The book-keeping of a sweep in progress: the results table, the progress
//! bar, the counts, and the closing line and exit code. Shared by the
//! in-process sweep and the MPI coordinator, so both report alike.

use super::*;

pub(super) struct Tally<'a> {
    plan: &'a Plan,
    book: Mutex<Book>,
    bar: indicatif::ProgressBar,
    /// Runs this invocation answers for, and those finished before it.
    owned: usize,
    skipped: usize,
    ran: AtomicUsize,
    elsewhere: AtomicUsize,
    bad: AtomicUsize,
    t_run: Instant,
}

impl<'a> Tally<'a> {
    /// Write the table as it stands (finished runs included), install the
    /// signal handlers and show the bar. Err: the exit code (printed).
    pub(super) fn start(
        plan: &'a Plan,
        out: &Path,
        states: Vec<State>,
        opts: &Options,
        owned: usize,
        skipped: usize,
    ) -> Result<Tally<'a>, u8> {
        let mut book = Book::new(states, out, opts.shard);
        if let Err(e) = book.write(plan, true) {
            eprintln!("error: writing {}: {e}", book.file.display());
            return Err(4);
        }
        crate::engine::signals::install();
        let bar = crate::io::progress::runs_bar(owned as u64, opts.quiet);
        bar.set_position(skipped as u64);
        bar.reset_eta();
        Ok(Tally {
            plan,
            book: Mutex::new(book),
            bar,
            owned,
            skipped,
            ran: AtomicUsize::new(0),
            elsewhere: AtomicUsize::new(0),
            bad: AtomicUsize::new(0),
            t_run: Instant::now(),
        })
    }

    /// Run `i` came to `state`; `here`: this invocation ran it (not another
    /// process on the same --out).
    pub(super) fn record(&self, i: usize, state: State, here: bool) {
        if here {
            self.ran.fetch_add(1, Ordering::Relaxed);
        } else {
            self.elsewhere.fetch_add(1, Ordering::Relaxed);
        }
        let problem = match &state {
            State::Done(r) if here && r.word != "completed" => Some(r.cells[7].clone()),
            State::Failed(m) => Some(format!("failed: {m}")),
            _ => None,
        };
        if let Some(p) = problem {
            let k = self.bad.fetch_add(1, Ordering::Relaxed) + 1;
            self.bar.set_message(format!("({k} not completed)"));
            self.bar
                .suspend(|| eprintln!("run {i} ({}): {p}", self.plan.runs[i].folder));
        }
        let mut b = self.book.lock().expect("lock");
        b.states[i] = state;
        if let Err(e) = b.write(self.plan, false) {
            self.bar
                .suspend(|| eprintln!("warning: writing {}: {e}", b.file.display()));
        }
        drop(b);
        self.bar.inc(1);
    }

    /// Print a line above the progress bar.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(super) fn say(&self, line: &str) {
        self.bar.suspend(|| eprintln!("{line}"));
    }

    /// Write the final table, print the closing line, and say how it ended.
    /// `label`: what ran (" shard 2/4", " over 3 MPI ranks"); `interrupted`:
    /// a signal stopped runs elsewhere (another MPI rank).
    pub(super) fn finish(self, t0: Instant, label: &str, interrupted: bool) -> ExitCode {
        self.bar.finish_and_clear();
        let mut b = self.book.into_inner().expect("lock");
        // Also the flush that makes the last runs' summaries durable.
        let unwritten = b.write(self.plan, true).err();
        let unflushed = b.flush_failed.take();
        let (mut stopped, mut failed, mut pending) = (0, 0, 0);
        for (i, st) in b.states.iter().enumerate() {
            if b.shard.is_some_and(|s| !s.owns(i)) {
                continue;
            }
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
        let ran = self.ran.into_inner();
        let skipped = self.skipped + self.elsewhere.into_inner();
        let minutes = self.t_run.elapsed().as_secs_f64() / 60.0;
        let plan = self.plan;
        eprintln!(
            "sweep{}{label}: {} runs: {ran} run now, {skipped} skipped (finished before), {stopped} stopped on a numerical guard, {failed} failed{}; {:.2} s wall, {:.1} runs/min; table: {}",
            if plan.name.is_empty() {
                String::new()
            } else {
                format!(" \"{}\"", plan.name)
            },
            self.owned,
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
            b.file.display()
        );
        if let Some(e) = &unwritten {
            eprintln!("error: writing {}: {e}", b.file.display());
        }
        if let Some(e) = &unflushed {
            eprintln!(
                "error: {e} (a write to disk failed during the sweep: check the disk, then rerun the same command)"
            );
        }
        if pending > 0 && (interrupted || crate::engine::signals::stop_requested()) {
            eprintln!("interrupted: rerun the same command to resume (finished runs are kept)");
            return ExitCode::from(130);
        }
        if unwritten.is_some() || unflushed.is_some() {
            return ExitCode::from(4);
        }
        if pending > 0 {
            // Only the MPI coordinator gets here unsignalled: no rank was left to run them.
            eprintln!("error: {pending} runs were not run; rerun the same command to resume");
            return ExitCode::from(4);
        }
        if failed > 0 {
            ExitCode::from(4)
        } else if stopped > 0 {
            ExitCode::from(3)
        } else {
            ExitCode::SUCCESS
        }
    }
}
