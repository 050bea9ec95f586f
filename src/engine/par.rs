//! Determinism helpers.
//!
//! How work is split depends on the scene alone, never on the thread-pool
//! size: chunks have a constant length, results are collected in order, and
//! floating-point sums over chunks are combined sequentially in chunk order.
//! Per-particle force sums never cross threads at all (see `Incidence`).

use rayon::prelude::*;

/// Items per parallel chunk. A constant, so the split never depends on the
/// pool; the serial kernels sum over the same chunks in the same order, so
/// serial and parallel paths give the same bits.
pub const CHUNK: usize = 1024;

/// Scenes with fewer particles than this run the serial kernels: a step of
/// 10³ particles (~0.1–0.2 ms) is not much longer than the ~10 wake-ups of
/// rayon's sleeping workers it needs (with 512 here and 256-item chunks, 2
/// threads ran a settled 10³ bed 3× slower than 1 on this 2-vCPU VM).
pub const PARALLEL_MIN_PARTICLES: usize = 4096;

/// Whether a scene of `n` particles runs the parallel kernels in the
/// current thread pool: only with more than one thread (on one, the
/// parallel kernels' per-pair slots and gather are pure overhead) and from
/// [`PARALLEL_MIN_PARTICLES`]. Either path gives bit-identical results, so
/// this is a choice of speed alone.
pub fn parallel_pays(n: usize) -> bool {
    n >= PARALLEL_MIN_PARTICLES && rayon::current_num_threads() > 1
}

/// Map fixed chunks of `0..n` to partial results in parallel and fold them in chunk order.
pub fn chunked_fold<T, F, G>(n: usize, parallel: bool, map: F, mut fold: G, init: T) -> T
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> T + Sync + Send,
    G: FnMut(T, T) -> T,
{
    let chunks = n.div_ceil(CHUNK);
    let parts: Vec<T> = if parallel {
        (0..chunks)
            .into_par_iter()
            .map(|c| map(c * CHUNK..((c + 1) * CHUNK).min(n)))
            .collect()
    } else {
        (0..chunks)
            .map(|c| map(c * CHUNK..((c + 1) * CHUNK).min(n)))
            .collect()
    };
    let mut acc = init;
    for p in parts {
        acc = fold(acc, p);
    }
    acc
}

/// Per-particle sum of pair outputs over a CSR incidence, continuing from
/// whatever the particle already holds, so the additions are exactly those
/// of a serial scatter in pair order.
pub fn gather(
    dy: &mut [crate::engine::resources::Dyn],
    inc: &crate::engine::resources::Incidence,
    outs: &[crate::engine::resources::PairOut],
) {
    dy.par_chunks_mut(CHUNK).enumerate().for_each(|(c, dys)| {
        for (q, d) in dys.iter_mut().enumerate() {
            let p = c * CHUNK + q;
            let (a, b) = (inc.start[p] as usize, inc.start[p + 1] as usize);
            let mut f = d.force;
            let mut m = d.torque;
            for &e in &inc.entries[a..b] {
                let o = &outs[(e >> 1) as usize];
                if e & 1 == 0 {
                    f += o.f;
                    m += o.m_i;
                } else {
                    f -= o.f;
                    m += o.m_j;
                }
            }
            d.force = f;
            d.torque = m;
        }
    });
}
