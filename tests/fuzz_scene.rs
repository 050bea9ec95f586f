//! Property-based fuzzing of the scene loader (needs the dev-dependency
//! `proptest = "1"`).
//!
//! Random mutations of valid scenes — byte flips, deletions, insertions of
//! RON tokens, duplicated spans, truncations, and number literals replaced by
//! extreme values (1e308, -0.0, NaN, inf, 0, 5e-324, u64::MAX, ...) — go
//! straight to `sinter::scene::load_str`. Whatever the text, loading must not
//! panic, and a load error must have a non-empty Display that names the file.
//! When a mutant loads, it is also turned into a `Simulation` and stepped a
//! few times, all under `catch_unwind`.
//!
//! The default case count (256 per property) runs in a few seconds in
//! `cargo test --release`; `PROPTEST_CASES=10000` fuzzes harder.

use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Once;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed};

use sinter::engine::sim::{RunOptions, Simulation};

const FILE: &str = "fuzz.ron";
/// Mutants with more particles than this are loaded but not stepped (a
/// mutated count may legitimately ask for millions of particles).
const MAX_STEPPED_PARTICLES: usize = 5_000;
const STEPS: usize = 3;

const TWO_BEADS: &str = include_str!("../scenes/two_beads.ron");

/// A lattice on a floor, a projectile, gravity, two materials.
const PILE: &str = r#"(
    name: "pile",
    run: (
        duration: Time(1e-4),
        dt: Auto(steps_per_collision: 50),
        log_interval: Steps(2),
        seed: 7,
    ),
    materials: {
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Restitution(0.5)),
        "steel": (density: 7800.0, normal: LinearClamped(k_n: 1e5), damping: Restitution(0.5)),
    },
    pairs: [(materials: ("glass", "steel"), normal: LinearClamped(k_n: 7e4))],
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    neighbour: (skin: 0.3),
    guards: (warn: 0.03, severe: 0.15, stop: 0.5),
    bodies: [
        (
            name: "pile",
            material: "glass",
            source: Lattice(radius: 1e-3, origin: (0.0, 0.0, 1e-3), counts: (2, 2, 2), jitter: 0.05),
            rotate: ((0.0, 0.0, 1.0), 0.3),
            offset: (0.0, 0.0, 1e-4),
        ),
    ],
    walls: [
        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "steel", load: 1.0),
    ],
    projectiles: [
        (material: "steel", radius: 1e-3, speed: 1.0, target: "pile", aim: (1e-4, 0.0), gap: 1e-5),
    ],
    output: (vtk: false),
)"#;

/// Friction, rolling, twisting, a pair override, prescribed and fixed motion.
const FRICTION: &str = r#"(
    name: "friction",
    run: (duration: Steps(10), dt: Fixed(1e-7), stop_when: FragmentsSeparated(quiet: 1e-3, min_time: 0.0)),
    materials: {
        "a": (
            density: 2000.0,
            normal: Linear(k_n: 1e4),
            damping: Coefficient(0.1),
            tangential: Spring(mu_s: 0.5, k_t: 3e3, slip_reset: 0.2, frame: Project),
            rolling: Beta(mu_r: 0.1, beta: 0.4),
            twisting: ConstantTorque(mu_t: 0.05),
        ),
        "b": (density: 3000.0, normal: Linear(k_n: 2e4), damping: Coefficient(0.2)),
    },
    pairs: [
        (materials: ("a", "b"), tangential: Spring(mu_s: 0.3), rolling: ConstantTorque(mu_r: 0.02)),
    ],
    effects: [Contact],
    bodies: [
        (
            name: "duo",
            source: Spheres([
                (position: (0.0, 0.0, 0.0), radius: 1e-3, material: "a", velocity: (0.1, 0.0, 0.0)),
                (position: (1.99e-3, 0.0, 0.0), radius: 1e-3, material: "b", angular_velocity: (0.0, 0.0, 5.0)),
                (position: (0.0, 3e-3, 0.0), radius: 5e-4, material: "a", mass: 1e-6, motion: Fixed(spin_free: true)),
            ]),
        ),
        (
            name: "mover",
            material: "b",
            motion: Prescribed(velocity: (0.0, -0.01, 0.0), spin: (0.0, 0.0, 0.0)),
            source: Spheres([(position: (0.0, 6e-3, 0.0), radius: 1e-3)]),
        ),
    ],
)"#;

/// A seeded random packing (kept apart: see `packing_mutations_never_panic`).
const PACKING: &str = r#"(
    run: (duration: Steps(5), seed: 3),
    materials: {"m": (density: 1000.0, normal: Linear(k_n: 1e3))},
    effects: [Contact, WallContact],
    bodies: [
        (
            name: "cloud",
            material: "m",
            source: RandomPacking(count: 20, radius: Uniform(1e-3, 2e-3), min: (0.0, 0.0, 0.0), max: (0.03, 0.03, 0.03), speed: 0.1),
        ),
    ],
    walls: [(point: (0.0, 0.0, -0.01), normal: (0.0, 0.0, 1.0), material: "m")],
)"#;

const SEEDS: &[&str] = &[TWO_BEADS, PILE, FRICTION];

/// RON tokens and fragments worth splicing in.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "'",
    "//",
    "/*",
    "*/",
    "\n",
    " ",
    "..",
    "#",
    "#![enable(implicit_some)]",
    "Some(",
    "None",
    "true",
    "false",
    "()",
    "[]",
    "{}",
    "r#\"x\"#",
    "b\"x\"",
    "'x'",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-0.0",
    "0",
    "1e-320",
    "18446744073709551615",
    "-1",
    "0x10",
    "1_000",
    "Time(",
    "Steps(",
    "Fixed(",
    "Auto(",
    "Spheres([",
    "Lattice(",
    "RandomPacking(",
    "File(\"\")",
    "File(\"fuzz.ron\")",
    "radius: ",
    "position: ",
    "material: \"glass\"",
    "name: \"x\", ",
    "bodies: [], ",
    "Gravity(g: (0.0, 0.0, 1e308))",
    "WallContact",
    "Contact",
    "\u{feff}",
    "é",
    "\u{0}",
];

/// Replacement values for number literals.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "-0.0",
    "0",
    "0.0",
    "NaN",
    "inf",
    "-inf",
    "1e-308",
    "5e-324",
    "-1",
    "-1e-3",
    "1",
    "2.5",
    "1e12",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "1e-9",
    "1e9",
    "0.5",
];

/// Replacement values of ordinary size.
const MODERATE: &[&str] = &[
    "0", "1", "-1", "0.5", "2", "3", "0.25", "1e-3", "2.4e-3", "-2.5e-3", "1e-6", "5e-4", "100",
    "1e4", "0.0",
];

#[derive(Debug, Clone)]
enum Mutation {
    FlipBit(Index, u8),
    Delete(Index, usize),
    Insert(Index, &'static str),
    Duplicate(Index, usize, Index),
    Truncate(Index),
    ReplaceNumber(Index, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::FlipBit(i, b)),
        1 => (any::<Index>(), 1usize..40).prop_map(|(i, n)| Mutation::Delete(i, n)),
        2 => (any::<Index>(), prop::sample::select(TOKENS)).prop_map(|(i, t)| Mutation::Insert(i, t)),
        1 => (any::<Index>(), 1usize..80, any::<Index>())
            .prop_map(|(i, n, j)| Mutation::Duplicate(i, n, j)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        4 => (any::<Index>(), prop::sample::select(EXTREMES))
            .prop_map(|(i, v)| Mutation::ReplaceNumber(i, v)),
    ]
}

/// Byte spans of the number literals in `text` (rough: good enough to aim at).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit());
        let after_ident = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_ident {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || matches!(b[i], b'.' | b'e' | b'E' | b'_')
                    || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for m in muts {
        let len = bytes.len();
        match m {
            Mutation::FlipBit(i, bit) => {
                if len > 0 {
                    let k = i.index(len);
                    bytes[k] ^= 1 << bit;
                }
            }
            Mutation::Delete(i, n) => {
                if len > 0 {
                    let k = i.index(len);
                    let e = (k + n).min(len);
                    bytes.drain(k..e);
                }
            }
            Mutation::Insert(i, tok) => {
                let k = i.index(len + 1);
                bytes.splice(k..k, tok.bytes());
            }
            Mutation::Duplicate(i, n, j) => {
                if len > 0 {
                    let k = i.index(len);
                    let chunk = bytes[k..(k + n).min(len)].to_vec();
                    let at = j.index(len + 1);
                    bytes.splice(at..at, chunk);
                }
            }
            Mutation::Truncate(i) => {
                let k = i.index(len + 1);
                bytes.truncate(k);
            }
            Mutation::ReplaceNumber(i, v) => {
                let s = String::from_utf8_lossy(&bytes).into_owned();
                let nums = numbers(&s);
                if !nums.is_empty() {
                    let (a, e) = nums[i.index(nums.len())];
                    let mut t = s;
                    t.replace_range(a..e, v);
                    bytes = t.into_bytes();
                }
            }
        }
    }
    // `load_str` takes text; non-UTF-8 files are `read_text`'s job (tested in bad_input.rs).
    String::from_utf8_lossy(&bytes).into_owned()
}

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Run `f`, catching a panic and keeping its message and location instead of
/// printing it (shrinking would otherwise print hundreds of them).
fn quietly<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if QUIET.with(Cell::get) {
                LAST_PANIC.with(|l| *l.borrow_mut() = info.to_string());
            } else {
                previous(info);
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let r = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    r.map_err(|_| LAST_PANIC.with(|l| l.borrow().clone()))
}

/// The property: no panic anywhere, and errors that say where. With `step`,
/// a scene that loads is also built into a `Simulation` and stepped.
fn check_text(text: &str, sets: &[String], step: bool) -> Result<(), TestCaseError> {
    let path = Path::new(FILE);
    let loaded = match quietly(|| sinter::scene::load_str(path, text, sets)) {
        Err(p) => {
            return Err(TestCaseError::fail(format!(
                "load_str {p}\n--- sets: {sets:?}\n--- scene ---\n{text}"
            )));
        }
        Ok(Err(e)) => {
            let shown = e.to_string();
            prop_assert!(!shown.trim().is_empty(), "empty error for:\n{}", text);
            prop_assert!(
                !e.issues.is_empty(),
                "an error without issues for:\n{}",
                text
            );
            for i in &e.issues {
                prop_assert!(
                    !i.message.trim().is_empty(),
                    "issue without a message: {:?}",
                    i
                );
            }
            let set_issue = e.issues.iter().any(|i| i.file == Path::new("--set"));
            prop_assert!(
                shown.contains(FILE) || (set_issue && shown.contains("--set")),
                "the error does not name the file:\n{}\n--- scene ---\n{}",
                shown,
                text
            );
            return Ok(());
        }
        Ok(Ok(l)) => l,
    };
    if !step || loaded.built.particles.len() > MAX_STEPPED_PARTICLES {
        return Ok(());
    }
    let stepped = quietly(|| -> Result<(), String> {
        match Simulation::new(loaded, &RunOptions::default()) {
            Err(e) => {
                let shown = e.to_string();
                if shown.trim().is_empty() || !shown.contains(FILE) {
                    return Err(format!(
                        "Simulation::new error without the file name: {shown:?}"
                    ));
                }
                Ok(())
            }
            Ok(mut sim) => {
                for _ in 0..STEPS {
                    if sim.step().is_err() {
                        break;
                    }
                }
                Ok(())
            }
        }
    });
    match stepped {
        Err(p) => Err(TestCaseError::fail(format!(
            "Simulation::new/step {p}\n--- sets: {sets:?}\n--- scene ---\n{text}"
        ))),
        Ok(Err(msg)) => Err(TestCaseError::fail(format!("{msg}\n--- scene ---\n{text}"))),
        Ok(Ok(())) => Ok(()),
    }
}

fn config() -> Config {
    // Default case count (PROPTEST_CASES overrides it). A fixed seed unless
    // PROPTEST_RNG_SEED is set, so that `cargo test` is repeatable; failures
    // are printed (shrunk), not written to a regressions file by the sources.
    let base = Config::default();
    let rng_seed = match base.rng_seed {
        RngSeed::Random => RngSeed::Fixed(0x51_4e_7e_25),
        s => s,
    };
    Config {
        failure_persistence: None,
        rng_seed,
        ..base
    }
}

#[test]
fn seeds_are_valid() {
    for s in SEEDS.iter().chain([&PACKING]) {
        let loaded = sinter::scene::load_str(Path::new(FILE), s, &[])
            .unwrap_or_else(|e| panic!("seed scene does not load:\n{e}\n{s}"));
        let mut sim = Simulation::new(loaded, &RunOptions::default())
            .unwrap_or_else(|e| panic!("seed scene does not build:\n{e}"));
        sim.step().expect("a seed scene steps");
    }
}

fn extremes(picks: Vec<(Index, &'static str)>) -> Vec<Mutation> {
    picks
        .into_iter()
        .map(|(i, v)| Mutation::ReplaceNumber(i, v))
        .collect()
}

proptest! {
    #![proptest_config(config())]

    /// Structural damage: flips, deletions, insertions, duplications,
    /// truncation, extreme numbers. The loader alone.
    #[test]
    fn mutated_scenes_load_without_panic(
        seed in prop::sample::select(SEEDS),
        muts in prop::collection::vec(mutation(), 1..5),
    ) {
        check_text(&apply(seed, &muts), &[], false)?;
    }

    /// The same mutants, and those that load are stepped.
    #[test]
    fn mutated_scenes_step_without_panic(
        seed in prop::sample::select(SEEDS),
        muts in prop::collection::vec(mutation(), 1..5),
    ) {
        check_text(&apply(seed, &muts), &[], true)?;
    }

    /// Ordinary-sized numbers anywhere (zero, negative, a different scale):
    /// whatever loads must also step.
    #[test]
    fn moderate_numbers_step_without_panic(
        seed in prop::sample::select(SEEDS),
        picks in prop::collection::vec((any::<Index>(), prop::sample::select(MODERATE)), 1..5),
    ) {
        check_text(&apply(seed, &extremes(picks)), &[], true)?;
    }

    /// Extreme values in any number literal: the loader alone.
    #[test]
    fn extreme_numbers_load_without_panic(
        seed in prop::sample::select(SEEDS),
        picks in prop::collection::vec((any::<Index>(), prop::sample::select(EXTREMES)), 1..4),
    ) {
        check_text(&apply(seed, &extremes(picks)), &[], false)?;
    }

    /// Extreme values in any number literal, and the loaded scene stepped.
    #[test]
    fn extreme_numbers_step_without_panic(
        seed in prop::sample::select(SEEDS),
        picks in prop::collection::vec((any::<Index>(), prop::sample::select(EXTREMES)), 1..4),
    ) {
        check_text(&apply(seed, &extremes(picks)), &[], true)?;
    }

    /// `--set` with hostile paths and values on a valid scene.
    #[test]
    fn set_overrides_never_panic(
        seed in prop::sample::select(SEEDS),
        path in prop::sample::select(&[
            "run.seed", "run.dt", "run.duration", "run.log_interval", "name", "neighbour.skin",
            "guards.stop", "bodies[0].offset", "bodies[0].velocity", "bodies[0].name",
            "bodies[0].source", "bodies[0].source[0].radius", "bodies.0.material",
            "materials.glass.density", "materials[\"glass\"].damping", "walls[0].normal",
            "effects[0]", "effects", "run", "bodies[9].name", "bodies[99999999999999999999]",
            "", ".", "[", "a..b", "r#run.seed", "run.seed.x", "pairs[0].materials",
        ][..]),
        value in prop_oneof![
            prop::sample::select(EXTREMES).prop_map(str::to_string),
            prop::sample::select(&[
                "3", "Steps(3)", "Time(1e-6)", "Fixed(1e-9)", "Fixed(1e300)", "(1.0, 0.0, 0.0)",
                "(1e308, 1e308, 0.0)", "\"x\"", "[Contact]", "Spheres([])", "Time(NaN)",
            ][..]).prop_map(str::to_string),
            prop::sample::select(TOKENS).prop_map(str::to_string),
            "[a-z0-9(),:\\[\\]\". -]{0,12}",
        ],
    ) {
        check_text(seed, &[format!("{path}={value}")], true)?;
    }

    /// Random packings with extreme radius, box and count: the loader alone.
    #[test]
    fn packing_mutations_never_panic(
        picks in prop::collection::vec((any::<Index>(), prop::sample::select(EXTREMES)), 1..4),
    ) {
        check_text(&apply(PACKING, &extremes(picks)), &[], true)?;
    }
}

/// Inputs the fuzzer found, kept as plain regressions.
#[test]

fn fuzz_findings_step_without_panic() {
    for text in [
        include_str!("data/bad/stiffness_tiny_velocity_huge.ron"),
        include_str!("data/bad/projectile_radius_huge.ron"),
    ] {
        if let Err(e) = check_text(text, &[], true) {
            panic!("{e}");
        }
    }
}
