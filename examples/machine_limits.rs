//! This machine's limits, for setting a kernel's measured cost against what
//! the hardware could do (docs/performance.md, "Against the machine's
//! limits"):
//!
//! ```sh
//! cargo run --release --example machine_limits
//! ```
//!
//! Prints, best of several repeats (3 to 8): double-precision add + multiply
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

/// `x = x * a + b` over 96 independent chains, which the compiler packs
/// into vectors (12 of 8 lanes with AVX-512): 2 flops an element an
/// iteration.
#[inline(never)]
fn vector_chains(iters: u64) -> f64 {
    let a = black_box(0.999_999_9);
    let b = black_box(1e-9);
    let mut x = black_box([1.0f64; 96]);
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = *v * a + b;
        }
    }
    x.iter().sum()
}

/// The same over 12 scalar chains (the arithmetic of sinter's kernels),
/// pinned to their own registers each iteration by an empty `asm!`, so
/// that the compiler cannot pack them into vectors: 12 × 2 flops over the
/// 6-cycle multiply–add latency covers the two multiply and two add pipes.
#[inline(never)]
fn scalar_chains(iters: u64) -> f64 {
    let a = black_box(0.999_999_9);
    let b = black_box(1e-9);
    let mut x = [
        1.0f64, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1,
    ];
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = *v * a + b;
        }
        let [x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11] = &mut x;
        // SAFETY: an empty instruction string; it only claims to read and
        // write the twelve registers, which keeps each chain scalar.
        unsafe {
            std::arch::asm!(
                "/* {0} {1} {2} {3} {4} {5} {6} {7} {8} {9} {10} {11} */",
                inout(xmm_reg) * x0,
                inout(xmm_reg) * x1,
                inout(xmm_reg) * x2,
                inout(xmm_reg) * x3,
                inout(xmm_reg) * x4,
                inout(xmm_reg) * x5,
                inout(xmm_reg) * x6,
                inout(xmm_reg) * x7,
                inout(xmm_reg) * x8,
                inout(xmm_reg) * x9,
                inout(xmm_reg) * x10,
                inout(xmm_reg) * x11,
                options(nomem, nostack, pure)
            );
        }
    }
    x.iter().sum()
}

/// 8 independent square roots (or divisions) an iteration, kept scalar as
/// [`scalar_chains`] keeps its chains; or one dependent chain.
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
        let [x0, x1, x2, x3, x4, x5, x6, x7] = &mut x;
        // SAFETY: as in `scalar_chains`.
        unsafe {
            std::arch::asm!(
                "/* {0} {1} {2} {3} {4} {5} {6} {7} */",
                inout(xmm_reg) * x0,
                inout(xmm_reg) * x1,
                inout(xmm_reg) * x2,
                inout(xmm_reg) * x3,
                inout(xmm_reg) * x4,
                inout(xmm_reg) * x5,
                inout(xmm_reg) * x6,
                inout(xmm_reg) * x7,
                options(nomem, nostack, pure)
            );
        }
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
    let f = 2.0 * 12.0 * it as f64 / t;
    println!(
        "| scalar f64 multiply + add, 12 chains | {:.2} Gflop/s | {:.2} flops |",
        f / 1e9,
        f / 1e9 / ghz
    );
    let t = best(5, || {
        black_box(vector_chains(black_box(it / 4)));
    });
    let f = 2.0 * 96.0 * (it / 4) as f64 / t;
    println!(
        "| vector f64 multiply + add (96 chains, packed by the compiler) | {:.2} Gflop/s | {:.2} flops |",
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
        ("16 KiB (L1)", 16usize << 10),
        ("512 KiB (L2)", 512 << 10),
        ("8 MiB (L3)", 8 << 20),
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
