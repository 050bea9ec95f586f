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

/// Run `f` inside a pool of `threads` workers (or the default pool).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, ThreadsError> {
    match threads {
        None => Ok(f()),
        Some(0) => Err(ThreadsError::Zero),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|source| ThreadsError::Pool { n, source })
            .map(|p| p.install(f)),
    }
}
