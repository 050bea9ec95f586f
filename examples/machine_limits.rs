//! This machine's limits, for setting a kernel's measured cost against what
//! the hardware could do (docs/performance.md, "Against the machine's
//! limits"):
//!
//! ```sh
//! cargo run --release --example machine_limits
//! ```
//!
//! Prints, best of several repeats: double-precision add + multiply
//! throughput (scalar and in the widest vectors the build allows),
//! square-root and division throughput and latency, streaming memory
//! bandwidth on 1 and 2 threads, and the latency of a dependent load from
//! L1, L2, L3 and DRAM. Everything here is the kernel's own kind of
//! arithmetic: separate multiplies and adds (Rust never contracts them into
//! FMAs), IEEE division and square root.
use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;

/// Best wall time of `reps` runs of `f` [s].
fn best(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// `x = x * a + b` over 12 independent chains of 8-wide arrays, which the
/// compiler keeps in vector registers: 2 flops an element an iteration,
/// enough chains to cover the multiply and add latencies.
#[inline(never)]
fn vector_chains(iters: u64) -> f64 {
    #[inline(always)]
    fn step(v: [f64; 8], a: f64, b: f64) -> [f64; 8] {
        v.map(|x| x * a + b)
    }
    let a = black_box(0.999_999_9);
    let b = black_box(1e-9);
    let mut x: [[f64; 8]; 12] = black_box([[1.0; 8]; 12]);
    for _ in 0..iters {
        let [x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11] = x;
        x = [
            step(x0, a, b),
            step(x1, a, b),
            step(x2, a, b),
            step(x3, a, b),
            step(x4, a, b),
            step(x5, a, b),
            step(x6, a, b),
            step(x7, a, b),
            step(x8, a, b),
            step(x9, a, b),
            step(x10, a, b),
            step(x11, a, b),
        ];
    }
    x.iter().flatten().sum()
}

/// The same over 16 scalar chains (the arithmetic of sinter's kernels),
/// passed through `black_box` every 8 iterations so that the compiler
/// cannot pack them into vectors.
#[inline(never)]
fn scalar_chains(iters: u64) -> f64 {
    let a = black_box(0.999_999_9);
    let b = black_box(1e-9);
    let (mut x0, mut x1, mut x2, mut x3, mut x4, mut x5, mut x6, mut x7) =
        (1.0f64, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7);
    let (mut y0, mut y1, mut y2, mut y3, mut y4, mut y5, mut y6, mut y7) =
        (2.0f64, 2.1, 2.2, 2.3, 2.4, 2.5, 2.6, 2.7);
    for _ in 0..iters / 8 {
        for _ in 0..8 {
            x0 = x0 * a + b;
            x1 = x1 * a + b;
            x2 = x2 * a + b;
            x3 = x3 * a + b;
            x4 = x4 * a + b;
            x5 = x5 * a + b;
            x6 = x6 * a + b;
            x7 = x7 * a + b;
            y0 = y0 * a + b;
            y1 = y1 * a + b;
            y2 = y2 * a + b;
            y3 = y3 * a + b;
            y4 = y4 * a + b;
            y5 = y5 * a + b;
            y6 = y6 * a + b;
            y7 = y7 * a + b;
        }
        (x0, x1, x2, x3, x4, x5, x6, x7) = black_box((x0, x1, x2, x3, x4, x5, x6, x7));
        (y0, y1, y2, y3, y4, y5, y6, y7) = black_box((y0, y1, y2, y3, y4, y5, y6, y7));
    }
    x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7 + y0 + y1 + y2 + y3 + y4 + y5 + y6 + y7
}

/// 8 independent square roots (or divisions) an iteration, or one chain.
#[inline(never)]
fn sqrt_div(iters: u64, div: bool, independent: bool) -> f64 {
    let d = black_box(1.000_000_1);
    let mut x = [1.5f64, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2];
    for _ in 0..iters {
        if independent {
            for v in x.iter_mut() {
                *v = if div { *v / d } else { (*v).sqrt() + 1.0 };
            }
        } else {
            x[0] = if div { x[0] / d } else { x[0].sqrt() + 1.0 };
        }
        x = black_box(x);
    }
    x.iter().sum()
}

/// a = b + s c, in whatever vectors the build allows.
fn triad(a: &mut [f64], b: &[f64], c: &[f64], s: f64) {
    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}

fn main() {
    let mhz = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("cpu MHz"))
                .and_then(|l| l.split(':').nth(1))
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .unwrap_or(f64::NAN);
    println!("nominal clock (/proc/cpuinfo): {mhz:.0} MHz");
    let ghz = mhz / 1000.0;
    println!("| what | rate | per cycle at the nominal clock |");
    println!("|---|---|---|");

    let it = 20_000_000u64;
    let t = best(5, || {
        black_box(scalar_chains(black_box(it)));
    });
    let f = 2.0 * 16.0 * it as f64 / t;
    println!(
        "| scalar f64 multiply + add, 16 chains | {:.2} Gflop/s | {:.2} flops |",
        f / 1e9,
        f / 1e9 / ghz
    );
    let t = best(5, || {
        black_box(vector_chains(black_box(it / 4)));
    });
    let f = 2.0 * 12.0 * 8.0 * (it / 4) as f64 / t;
    println!(
        "| vector f64 multiply + add (12 chains × 8 lanes) | {:.2} Gflop/s | {:.2} flops |",
        f / 1e9,
        f / 1e9 / ghz
    );
    for (name, div) in [("square root", false), ("division", true)] {
        let n = 5_000_000u64;
        let t = best(5, || {
            black_box(sqrt_div(black_box(n), div, true));
        });
        let per = t / (8.0 * n as f64);
        println!(
            "| scalar {name}, 8 independent | {:.2} ns each | {:.1} cycles each |",
            per * 1e9,
            per * 1e9 * ghz
        );
        let t = best(5, || {
            black_box(sqrt_div(black_box(n), div, false));
        });
        let per = t / n as f64;
        println!(
            "| scalar {name}, one dependent chain (with its add) | {:.2} ns each | {:.1} cycles each |",
            per * 1e9,
            per * 1e9 * ghz
        );
    }

    // Triad bandwidth from the cache levels: 3 arrays of 96 KiB (in L2)
    // and of 2 MiB (in L3), one thread, many passes.
    for (name, n) in [
        ("L2 (3 × 96 KiB)", 12usize << 10),
        ("L3 (3 × 2 MiB)", 256 << 10),
    ] {
        let mut a = vec![0.0f64; n];
        let b = vec![1.0f64; n];
        let c = vec![2.0f64; n];
        let s = black_box(3.0);
        let passes = (64usize << 20) / n;
        let t = best(5, || {
            for _ in 0..passes {
                triad(&mut a, &b, &c, s);
                black_box(&mut a);
            }
        });
        println!(
            "| triad a = b + s c, 1 thread, {name} | {:.1} GB/s (24 B an element) | {:.1} B |",
            24.0 * (n * passes) as f64 / t / 1e9,
            24.0 * (n * passes) as f64 / t / 1e9 / ghz
        );
    }

    // Streaming bandwidth: 3 arrays of 64 MiB, far beyond the 32 MiB L3.
    let n = 8 << 20;
    let mut a = vec![0.0f64; n];
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        let chunk = n / threads;
        let s = black_box(3.0);
        let t = best(8, || {
            pool.install(|| {
                a.par_chunks_mut(chunk)
                    .zip(b.par_chunks(chunk))
                    .zip(c.par_chunks(chunk))
                    .for_each(|((a, b), c)| triad(a, b, c, s))
            })
        });
        // 24 bytes an element moved by the program; the write also reads its
        // line first (write-allocate), so the memory system moves 32.
        println!(
            "| triad a = b + s c, {threads} thread(s), 3 × 64 MiB | {:.1} GB/s (24 B an element; {:.1} GB/s with the write-allocate) | |",
            24.0 * n as f64 / t / 1e9,
            32.0 * n as f64 / t / 1e9
        );
        let t = best(8, || {
            let sum: f64 =
                pool.install(|| b.par_chunks(chunk).map(|b| b.iter().sum::<f64>()).sum());
            black_box(sum);
        });
        println!(
            "| read-only sum, {threads} thread(s), 64 MiB | {:.1} GB/s | |",
            8.0 * n as f64 / t / 1e9
        );
    }
    black_box(&a);

    // Dependent loads over a random cycle (a single-cycle permutation), one
    // 64-byte line a hop: the latency of a cache miss at each level.
    for (name, bytes) in [
        ("32 KiB (L1)", 32usize << 10),
        ("1 MiB (L2)", 1 << 20),
        ("16 MiB (L3)", 16 << 20),
        ("512 MiB (DRAM)", 512 << 20),
    ] {
        let lines = bytes / 64;
        let mut next = vec![0usize; lines * 8];
        // Sattolo's shuffle with a fixed LCG: one cycle through every line.
        let mut order: Vec<usize> = (0..lines).collect();
        let mut r = 0x2545_f491_4f6c_dd1du64;
        for i in (1..lines).rev() {
            r = r.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            let j = (r >> 33) as usize % i;
            order.swap(i, j);
        }
        for k in 0..lines {
            next[order[k] * 8] = order[(k + 1) % lines] * 8;
        }
        let hops = 4_000_000usize;
        let t = best(3, || {
            let mut p = 0usize;
            for _ in 0..hops {
                p = next[p];
            }
            black_box(p);
        });
        println!(
            "| dependent load, random lines in {name} | {:.1} ns | {:.0} cycles |",
            t / hops as f64 * 1e9,
            t / hops as f64 * 1e9 * ghz
        );
    }
}
