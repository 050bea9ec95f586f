//! Heap per particle of a dense bed, counted by a global allocator: the
//! peak from loading the scene through the first steps, and what a
//! neighbour rebuild adds on top of the pair list it replaces
//! (docs/performance.md, "The 10⁶ bed").

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use sinter::engine::sim::{RunOptions, Simulation};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// One measurement at a time: the counters are process-wide.
static LOCK: Mutex<()> = Mutex::new(());

fn grew(n: usize) {
    let now = LIVE.fetch_add(n, Ordering::SeqCst) + n;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::SeqCst);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new > l.size() {
                grew(new - l.size());
            } else {
                LIVE.fetch_sub(l.size() - new, Ordering::SeqCst);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// A simple-cubic block of touching beads on a floor: 3 listed pairs a
/// particle inside, like the settled bed's 3.4.
const BED: &str = r#"(
    name: "memory bed",
    run: (duration: Steps(10), dt: Fixed(1e-6), energy_ledger: false),
    materials: {
        "glass": (density: 2500.0, normal: Linear(k_n: 59100.0), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.5, k_t: 16885.7, c_t: 1.16)),
    },
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    neighbour: (skin: 0.2),
    bodies: [(name: "bed", material: "glass",
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 2.4e-3), counts: (24, 24, 20),
                              spacing: 4.79e-3))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
)"#;

struct Measured {
    particles: usize,
    pairs: usize,
    /// Peak heap from loading the scene through 3 steps, per particle.
    peak_per_particle: f64,
    /// Heap a forced neighbour rebuild adds over what was live before it, per listed pair.
    rebuild_extra_per_pair: f64,
    /// Heap live between steps, per particle.
    live_per_particle: f64,
}

fn measure(threads: usize) -> Measured {
    let _one = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let base = LIVE.load(Ordering::SeqCst);
        PEAK.store(base, Ordering::SeqCst);
        let loaded = sinter::scene::load_str(Path::new("memory.ron"), BED, &[]).unwrap();
        let mut sim = Simulation::new(loaded, &RunOptions::default()).unwrap();
        // The entities hold the particles; the built list is not kept beside them.
        assert_eq!(sim.loaded.built.particles.capacity(), 0);
        for _ in 0..3 {
            sim.step().unwrap();
        }
        let n = sim.res.state.len();
        let peak = PEAK.load(Ordering::SeqCst) - base;
        let live = LIVE.load(Ordering::SeqCst) - base;
        let before = LIVE.load(Ordering::SeqCst);
        PEAK.store(before, Ordering::SeqCst);
        sim.res.flags.rebuild_neighbours = true;
        sim.step().unwrap();
        let extra = PEAK.load(Ordering::SeqCst) - before;
        let pairs = sim.res.contacts.pairs.len();
        Measured {
            particles: n,
            pairs,
            peak_per_particle: peak as f64 / n as f64,
            rebuild_extra_per_pair: extra as f64 / pairs as f64,
            live_per_particle: live as f64 / n as f64,
        }
    })
}

#[test]
fn a_dense_bed_stays_within_its_memory_per_particle() {
    for threads in [1, 2] {
        let m = measure(threads);
        eprintln!(
            "{threads} thread(s): {} particles, {} pairs; peak {:.0} B, live {:.0} B a particle; a rebuild adds {:.0} B a pair",
            m.particles,
            m.pairs,
            m.peak_per_particle,
            m.live_per_particle,
            m.rebuild_extra_per_pair
        );
        assert!(m.pairs > 2 * m.particles, "{} pairs", m.pairs);
        // A pair list costs 88 bytes a pair serially (168 with the parallel
        // kernel's force slots and incidence) in a scene without rolling or
        // twisting laws or contact radii of its own; a rebuild that built
        // the new list beside the old one added all of that and more.
        let per_pair = if threads == 1 { 88.0 } else { 168.0 };
        // ~960 B serially at this size (docs/performance.md has the
        // breakdown); a 56-byte Motion kept for every free particle, in the
        // dense state and on the entity, added ~110 B, a radii column
        // repeating the spheres' radii ~55 B, the rolling/twisting
        // history and μ kept without those laws ~160 B, the built particle
        // list kept for the whole run and hecs's doubling archetype storage
        // ~300 B more.
        let limit = if threads == 1 { 1040.0 } else { 1280.0 };
        assert!(
            m.peak_per_particle < limit,
            "{threads} thread(s): peak {:.0} B a particle",
            m.peak_per_particle
        );
        assert!(
            m.rebuild_extra_per_pair < 0.3 * per_pair,
            "{threads} thread(s): a rebuild adds {:.0} B a pair",
            m.rebuild_extra_per_pair
        );
    }
}
