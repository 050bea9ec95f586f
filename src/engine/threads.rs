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
    let mut b = rayon::ThreadPoolBuilder::new();
    match threads {
        Some(0) => return Err(ThreadsError::Zero),
        Some(n) => b = b.num_threads(n),
        None => {}
    }
    b.build()
        .map_err(|source| ThreadsError::Pool {
            n: threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            source,
        })
        .map(|p| p.install(f))
}
