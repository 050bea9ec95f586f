//! Running work on a pool of a chosen size. Results never depend on the
//! size (`engine::par`); the size only decides the speed, which is why the
//! command line, the benchmarks and the determinism tests all pick it here.

/// Why a thread pool of the asked size cannot be had.
#[derive(Debug, thiserror::Error)]
pub enum ThreadsError {
    #[error("--threads must be at least 1")]
    Zero,
    #[error("cannot start {n} threads: {source}")]
    Pool {
        n: usize,
        source: rayon::ThreadPoolBuildError,
    },
}

/// Run `f` inside a pool of `threads` workers (None: rayon's default size,
/// one per core unless `RAYON_NUM_THREADS` says otherwise).
///
/// Always inside a pool, never on the calling thread with the global pool:
/// called from outside a pool, every parallel pass of a step is injected
/// into the pool's queue and the caller sleeps on a latch until a worker
/// wakes it. A settled 10⁴ bed on two threads made 19 context switches a
/// step that way against 3.8 from inside a pool (docs/performance.md).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, ThreadsError> {
    match threads {
        Some(0) => Err(ThreadsError::Zero),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|source| ThreadsError::Pool { n, source })
            .map(|p| p.install(f)),
        // Nobody asked for a size: a pool that cannot start is no error,
        // the run goes on the calling thread as it always could.
        None => Ok(match rayon::ThreadPoolBuilder::new().build() {
            Ok(p) => p.install(f),
            Err(_) => f(),
        }),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_run_without_a_thread_count_runs_inside_a_pool() {
        let inside = super::with_threads(None, || rayon::current_thread_index().is_some()).unwrap();
        assert!(inside);
        let n = super::with_threads(Some(3), rayon::current_num_threads).unwrap();
        assert_eq!(n, 3);
    }
}
