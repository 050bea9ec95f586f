//! Hostile-input tests: the real `sinter` binary on every malformed scene in
//! `tests/data/bad/`, through both `sinter check` and `sinter run --out DIR`.
//!
//! The promise under test: bad input gets a clear error naming the file,
//! line:column and field and saying what would be valid; exit code 2; never a
//! panic or a hang; nothing written (no output directory, no `runs/`).
//!
//! Each run is spawned with a wall-clock timeout (killed and failed if it
//! hangs) and, on Unix, under `ulimit -v` so that a scene which makes the
//! loader try to allocate terabytes fails here instead of eating the machine.
//!
//! Tests marked `#[ignore = "BUG: ..."]` describe what the loader should do
//! and fail today; run them with `cargo test --release --test bad_input -- --ignored`.

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A bad scene must be rejected well within this.
const TIMEOUT: Duration = Duration::from_secs(10);
/// Address-space cap for every spawned run (KiB): 4 GiB.
const MEMORY_LIMIT_KIB: u64 = 4 << 20;

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad")
}

fn bad(name: &str) -> PathBuf {
    bad_dir().join(name)
}

fn good_scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/two_beads.ron")
}

/// A fresh, empty directory to run in, so that anything written shows up.
fn scratch(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "bad_input-{}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed),
        tag.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

struct Outcome {
    cmdline: String,
    code: Option<i32>,
    stdout: String,
    stderr: String,
    timed_out: bool,
    elapsed: Duration,
}

impl Outcome {
    fn context(&self) -> String {
        format!(
            "command: {}\nexit: {:?}{}\nelapsed: {:.2?}\n--- stderr ---\n{}\n--- stdout ---\n{}",
            self.cmdline,
            self.code,
            if self.timed_out {
                " (killed: timed out)"
            } else {
                ""
            },
            self.elapsed,
            self.stderr,
            self.stdout
        )
    }
}

/// Run the binary with `args` in `cwd`, under the timeout and memory cap.
fn sinter(args: &[OsString], cwd: &Path) -> Outcome {
    sinter_limited(args, cwd, MEMORY_LIMIT_KIB)
}

/// [`sinter`] under an address-space cap of `limit_kib`.
fn sinter_limited(args: &[OsString], cwd: &Path, limit_kib: u64) -> Outcome {
    let bin = env!("CARGO_BIN_EXE_sinter");
    let mut cmd = if cfg!(unix) && Path::new("/bin/sh").exists() {
        // `exec` keeps the pid, so killing the child kills sinter itself.
        let mut c = Command::new("/bin/sh");
        c.arg("-c")
            .arg(format!(
                "ulimit -v {limit_kib} 2>/dev/null; exec \"$0\" \"$@\""
            ))
            .arg(bin);
        c
    } else {
        Command::new(bin)
    };
    cmd.args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let cmdline = format!(
        "sinter {}",
        args.iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(" ")
    );
    let start = Instant::now();
    let mut child = cmd.spawn().expect("spawn sinter");
    // Drain the pipes on threads so a chatty child cannot block on a full pipe.
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = out.read_to_end(&mut b);
        b
    });
    let t_err = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = err.read_to_end(&mut b);
        b
    });
    let mut timed_out = false;
    let status = loop {
        if let Some(s) = child.try_wait().expect("poll sinter") {
            break s;
        }
        if start.elapsed() > TIMEOUT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().expect("reap sinter");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let elapsed = start.elapsed();
    let stdout = String::from_utf8_lossy(&t_out.join().unwrap()).into_owned();
    let stderr = String::from_utf8_lossy(&t_err.join().unwrap()).into_owned();
    Outcome {
        cmdline,
        code: status.code(),
        stdout,
        stderr,
        timed_out,
        elapsed,
    }
}

/// Where the error must point.
#[derive(Clone, Copy, Debug)]
enum At {
    /// `FILE:LINE:COL`, COL allowed one column early (ron reports some
    /// errors at the whitespace just before the value).
    Exact(usize, usize),
    /// Some `FILE:LINE:COL` position, wherever it is.
    Any,
    /// No position makes sense (missing file, `--set` syntax).
    NoPosition,
}

/// What a rejection must look like.
struct Expect<'a> {
    /// A name the message must contain: the scene's or body file's file name, or `--set`.
    file: &'a str,
    at: At,
    /// Every one of these: the offending field path and/or token.
    mentions: &'a [&'a str],
    /// At least one of these: the part that says what would be valid.
    valid: &'a [&'a str],
}

/// All `file:line:col` positions following `file` in `text`.
fn positions_after(text: &str, file: &str) -> Vec<(usize, usize)> {
    let mut found = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(file) {
        rest = &rest[i + file.len()..];
        let mut parts = rest.splitn(3, ':');
        let _ = parts.next(); // the empty piece before the first ':'
        if !rest.starts_with(':') {
            continue;
        }
        let line = parts.next().and_then(|s| s.parse::<usize>().ok());
        let col = parts.next().and_then(|s| {
            let digits: String = s.chars().take_while(|c| c.is_ascii_digit()).collect();
            digits.parse::<usize>().ok()
        });
        if let (Some(l), Some(c)) = (line, col) {
            found.push((l, c));
        }
    }
    found
}

fn assert_rejected(o: &Outcome, e: &Expect) {
    let ctx = o.context();
    assert!(!o.timed_out, "did not finish within {TIMEOUT:?}\n{ctx}");
    for bad in ["panicked", "RUST_BACKTRACE", "stack backtrace"] {
        assert!(
            !o.stderr.contains(bad),
            "panic text {bad:?} in stderr\n{ctx}"
        );
    }
    assert_eq!(o.code, Some(2), "exit code must be 2 for bad input\n{ctx}");
    let err = &o.stderr;
    assert!(err.contains("error"), "stderr must say `error`\n{ctx}");
    assert!(err.contains(e.file), "stderr must name {:?}\n{ctx}", e.file);
    let pos = positions_after(err, e.file);
    match e.at {
        At::Exact(l, c) => assert!(
            pos.iter()
                .any(|&(pl, pc)| pl == l && (pc == c || pc + 1 == c)),
            "stderr must point at {}:{l}:{c}; positions found: {pos:?}\n{ctx}",
            e.file
        ),
        At::Any => assert!(
            !pos.is_empty(),
            "stderr must give a line:col position after {:?}\n{ctx}",
            e.file
        ),
        At::NoPosition => {}
    }
    for m in e.mentions {
        assert!(err.contains(m), "stderr must mention {m:?}\n{ctx}");
    }
    // File names do not count as saying what is valid (`..._integer.ron`).
    let words: String = err
        .split_inclusive(char::is_whitespace)
        .filter(|w| !w.contains(".ron"))
        .collect();
    assert!(
        e.valid.is_empty() || e.valid.iter().any(|v| words.contains(v)),
        "stderr must say what is valid (one of {:?})\n{ctx}",
        e.valid
    );
}

fn os(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    args.iter().map(|a| a.as_ref().to_os_string()).collect()
}

fn set_args(sets: &[&str]) -> Vec<OsString> {
    sets.iter()
        .flat_map(|s| [OsString::from("--set"), OsString::from(s)])
        .collect()
}

/// `sinter check SCENE [--set ..]` must reject the scene as `e` says.
fn expect_check(scene: &Path, sets: &[&str], e: &Expect) {
    let cwd = scratch("check");
    let mut args = os(&[&"check", &scene]);
    args.extend(set_args(sets));
    let o = sinter(&args, &cwd);
    assert_rejected(&o, e);
    assert_nothing_written(&cwd, None, &o);
}

/// `sinter run SCENE --out DIR [--set ..]` must reject the scene as `e` says
/// and leave no DIR (nor a default `runs/`) behind.
fn expect_run(scene: &Path, sets: &[&str], e: &Expect) {
    let cwd = scratch("run");
    let out = cwd.join("out");
    let mut args = os(&[&"run", &scene, &"--out", &out, &"--quiet"]);
    args.extend(set_args(sets));
    let o = sinter(&args, &cwd);
    assert_rejected(&o, e);
    assert_nothing_written(&cwd, Some(&out), &o);
}

fn assert_nothing_written(cwd: &Path, out: Option<&Path>, o: &Outcome) {
    if let Some(out) = out {
        assert!(
            !out.exists(),
            "--out {} was created for a bad scene\n{}",
            out.display(),
            o.context()
        );
    }
    let left: Vec<_> = std::fs::read_dir(cwd)
        .expect("read scratch dir")
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        left.is_empty(),
        "files written in the working directory for a bad scene: {left:?}\n{}",
        o.context()
    );
    let _ = std::fs::remove_dir_all(cwd);
}

/// Both `check` and `run` on a corpus file.
fn expect_bad(name: &str, e: Expect) {
    expect_check(&bad(name), &[], &e);
    expect_run(&bad(name), &[], &e);
}

/// Shorthand for the usual case: the message names the scene file itself.
fn scene_case(name: &str, at: At, mentions: &[&str], valid: &[&str]) {
    expect_bad(
        name,
        Expect {
            file: name,
            at,
            mentions,
            valid,
        },
    );
}

use At::*;

// ---------------------------------------------------------------- syntax

#[test]
fn truncated_mid_struct() {
    scene_case(
        "truncated.ron",
        Exact(16, 31),
        &["end of file"],
        &["closing bracket missing"],
    );
}

#[test]
fn empty_file() {
    scene_case(
        "empty.ron",
        Exact(1, 1),
        &["Scene"],
        &["Expected opening `(`"],
    );
}

#[test]
fn binary_non_utf8_file() {
    scene_case("binary.ron", Exact(2, 15), &["UTF-8"], &["not valid UTF-8"]);
}

#[test]
fn deep_nesting_closed() {
    // 10000 nested `[`: must not overflow the stack (in ron or in the CST).
    scene_case("deep_nesting.ron", Exact(2, 7), &[], &["Expected string"]);
}

#[test]
fn deep_nesting_unclosed() {
    scene_case(
        "deep_nesting_unclosed.ron",
        Exact(2, 2),
        &[],
        &["Expected identifier"],
    );
}

#[test]
fn deep_nesting_in_field() {
    scene_case(
        "deep_nesting_in_field.ron",
        Exact(5, 19),
        &[],
        &["Expected"],
    );
}

#[test]
fn deep_nesting_generated_100k() {
    // Far past any recursion limit, generated so the corpus stays small.
    let dir = scratch("deep100k");
    let path = dir.join("deep100k.ron");
    let text = format!(
        "(run: (duration: Steps(1)), materials: {{}}, effects: [{}{}])",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    std::fs::write(&path, text).unwrap();
    let e = Expect {
        file: "deep100k.ron",
        at: Any,
        mentions: &[],
        valid: &["Expected"],
    };
    expect_check(&path, &[], &e);
    expect_run(&path, &[], &e);
    let _ = std::fs::remove_dir_all(&dir);
}

// ----------------------------------------------------------------- types

#[test]
fn wrong_type_string_for_number() {
    scene_case(
        "wrong_type_string_for_number.ron",
        Exact(9, 28),
        &["`materials.glass.density`"],
        &["float"],
    );
}

#[test]
fn wrong_type_list_for_struct() {
    scene_case(
        "wrong_type_list_for_struct.ron",
        Exact(4, 10),
        &["`run`"],
        &["Expected opening `(`"],
    );
}

#[test]
fn misspelt_field_inside_a_variant() {
    scene_case(
        "misspelt_variant_field.ron",
        Exact(5, 95),
        &["k_tt", "materials.glass.tangential"],
        &["expected one of `mu_s`, `k_t`"],
    );
}

#[test]
fn wrong_type_list_for_string() {
    scene_case(
        "wrong_type_list_for_string.ron",
        Exact(16, 23),
        &["`bodies[0].material`"],
        &["Expected string"],
    );
}

#[test]

fn wrong_type_float_for_integer() {
    scene_case(
        "wrong_type_float_for_integer.ron",
        Exact(17, 82),
        &["counts"],
        &["integer", "whole number"],
    );
}

#[test]

fn negative_count() {
    scene_case(
        "negative_count.ron",
        Exact(17, 82),
        &["counts"],
        &[
            "≥ 0",
            ">= 0",
            "non-negative",
            "unsigned",
            "0 to ",
            "at least 0",
            "u64",
        ],
    );
}

#[test]
fn wrong_tuple_arity() {
    scene_case("wrong_tuple_arity.ron", Any, &["counts"], &["size 3"]);
}

#[test]
fn huge_packing_float_count() {
    // `count: 1e12`: counts are integers.
    scene_case(
        "huge_packing_float_count.ron",
        Exact(17, 42),
        &["`bodies[0].source.count`"],
        &["integer"],
    );
}

// ---------------------------------------------------------- names, fields

#[test]
fn unknown_field() {
    scene_case(
        "unknown_field.ron",
        Exact(17, 29),
        &["radus"],
        &["`radius`"],
    );
}

#[test]
fn misplaced_field() {
    scene_case(
        "misplaced_field.ron",
        Exact(4, 5),
        &["`seed`"],
        &["expected one of `name`, `run`"],
    );
}

#[test]
fn duplicate_field() {
    scene_case(
        "duplicate_field.ron",
        Exact(8, 5),
        &["`run`", "duplicate"],
        &["duplicate field"],
    );
}

#[test]
fn missing_required_field() {
    scene_case(
        "missing_required_field.ron",
        Any,
        &["`effects`"],
        &["missing field"],
    );
}

#[test]
fn misspelt_enum_variant() {
    scene_case(
        "misspelt_enum_variant.ron",
        Exact(9, 44),
        &["Lineer", "`materials.glass.normal`"],
        &["`Linear`, `LinearClamped`"],
    );
}

#[test]
fn unknown_effect() {
    scene_case(
        "unknown_effect.ron",
        Exact(12, 24),
        &["WallContacts", "`effects[1]`"],
        &["expected one of `Contact`, `WallContact`"],
    );
}

#[test]
fn unknown_material() {
    scene_case(
        "unknown_material.ron",
        Exact(16, 23),
        &["\"glas\"", "`bodies[0].material`"],
        &["materials are: glass, steel"],
    );
}

#[test]

fn material_name_with_space() {
    scene_case(
        "material_name_with_space.ron",
        Exact(9, 34),
        &["density", "glass beads"],
        &["must be > 0"],
    );
}

#[test]
fn duplicate_pair_override() {
    scene_case(
        "duplicate_pair_override.ron",
        Exact(14, 21),
        &["`pairs[1].materials`"],
        &["already given by pairs[0]"],
    );
}

// ----------------------------------------------------------------- sizes

#[test]
fn huge_lattice_refused_up_front() {
    // Under the 4 GiB address-space cap: any attempt to allocate would abort.
    scene_case(
        "huge_lattice.ron",
        Exact(17, 77),
        &[
            "`bodies[0].source.counts`",
            "1000000000000000 particles",
            "GiB",
        ],
        &["available"],
    );
}

#[test]
fn huge_packing_refused_up_front() {
    scene_case(
        "huge_packing.ron",
        Exact(17, 42),
        &["`bodies[0].source.count`", "1000000000000 particles", "GiB"],
        &["available"],
    );
}

/// Sparse scenes that once broke the packing grid are valid: the grid only
/// holds occupied cells, so they load at once.
#[test]
fn sparse_packings_load_quickly() {
    for name in ["packing_grid_huge.ron", "packing_grid_overflow.ron"] {
        let scene = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/edge")
            .join(name);
        let cwd = scratch("sparse");
        let o = sinter(&os(&[&"check", &scene]), &cwd);
        assert_eq!(o.code, Some(0), "{name}: {}", o.stderr);
        assert!(
            o.elapsed < Duration::from_secs(5),
            "{name}: took {:?}",
            o.elapsed
        );
    }
}

#[test]

fn packing_box_overflow() {
    scene_case(
        "packing_box_overflow.ron",
        Any,
        &["bodies[0].source"],
        &["finite", "too large", "GiB", "memory"],
    );
}

#[test]

fn absurd_duration() {
    scene_case("absurd_duration.ron", Any, &["run.duration"], &["steps"]);
}

// -------------------------------------------------------- non-finite values

#[test]
fn nan_radius() {
    scene_case(
        "nan_radius.ron",
        Exact(17, 37),
        &["`bodies[0].source.radius`", "NaN"],
        &["must be a finite number"],
    );
}

#[test]
fn inf_radius() {
    scene_case(
        "inf_radius.ron",
        Exact(17, 37),
        &["`bodies[0].source.radius`", "inf"],
        &["must be a finite number"],
    );
}

#[test]
fn nan_dt() {
    scene_case(
        "nan_dt.ron",
        Exact(6, 13),
        &["`run.dt`", "NaN"],
        &["must be a finite number"],
    );
}

#[test]
fn inf_dt() {
    scene_case(
        "inf_dt.ron",
        Exact(6, 13),
        &["`run.dt`", "inf"],
        &["must be a finite number"],
    );
}

#[test]
fn nan_velocity() {
    scene_case(
        "nan_velocity.ron",
        Exact(16, 23),
        &["`bodies[0].velocity`", "NaN"],
        &["must be finite"],
    );
}

#[test]
fn inf_velocity() {
    scene_case(
        "inf_velocity.ron",
        Exact(16, 23),
        &["`bodies[0].velocity`", "-inf"],
        &["must be finite"],
    );
}

#[test]

fn position_offset_overflow() {
    scene_case(
        "position_offset_overflow.ron",
        Any,
        &["bodies[0]"],
        &["finite"],
    );
}

#[test]
fn wall_cylinder_negative_radius() {
    scene_case(
        "wall_cylinder_radius.ron",
        Exact(22, 86),
        &["`walls[0].shape.radius`"],
        &["> 0 m"],
    );
}

#[test]
fn wall_mesh_file_missing() {
    scene_case(
        "wall_mesh_missing.ron",
        Exact(21, 63),
        &["`walls[0].shape.file`", "no_such_funnel.stl"],
        &["relative to the scene file"],
    );
}

#[test]
fn wall_shape_with_a_planes_normal() {
    scene_case(
        "wall_shape_with_normal.ron",
        Exact(21, 53),
        &["`walls[0].normal`", "`walls[0].shape.inner_radius`"],
        &["belong to a Plane wall only", "must be below `radius`"],
    );
}

#[test]

fn wall_normal_overflow() {
    scene_case(
        "wall_normal_overflow.ron",
        Exact(21, 57),
        &["`walls[0].normal`"],
        &["finite", "too large", "non-zero"],
    );
}

#[test]

fn rotate_axis_overflow() {
    scene_case(
        "rotate_axis_overflow.ron",
        Any,
        &["`bodies[0].rotate`"],
        &["finite", "too large", "non-zero"],
    );
}

#[test]

fn projectile_direction_overflow() {
    scene_case(
        "projectile_direction_overflow.ron",
        Any,
        &["`projectiles[0].direction`"],
        &["finite", "too large", "non-zero"],
    );
}

#[test]

fn far_apart_particles() {
    scene_case(
        "far_apart_particles.ron",
        Any,
        &["bodies[0]"],
        &["finite", "too large", "too far", "extent"],
    );
}

#[test]

fn projectile_radius_huge() {
    scene_case(
        "projectile_radius_huge.ron",
        Exact(24, 37),
        &["`projectiles[0].radius`"],
        &["finite", "too large", "at most"],
    );
}

#[test]

fn stiffness_tiny_velocity_huge() {
    scene_case(
        "stiffness_tiny_velocity_huge.ron",
        Any,
        &["run.dt"],
        &["finite", "too large", "overlap"],
    );
}

// ---------------------------------------------------------------- ranges

#[test]
fn radius_negative() {
    scene_case(
        "radius_negative.ron",
        Exact(17, 37),
        &["`bodies[0].source.radius`", "-0.001"],
        &["must be > 0 m"],
    );
}

#[test]
fn radius_zero() {
    scene_case(
        "radius_zero.ron",
        Exact(17, 37),
        &["`bodies[0].source.radius`"],
        &["must be > 0 m"],
    );
}

#[test]
fn sphere_radius_negative() {
    scene_case(
        "sphere_radius_negative.ron",
        Exact(17, 112),
        &["`bodies[0].source[1].radius`"],
        &["must be > 0 m"],
    );
}

#[test]
fn density_negative() {
    scene_case(
        "density_negative.ron",
        Exact(9, 28),
        &["`materials.glass.density`", "-2500"],
        &["must be > 0 kg/m³"],
    );
}

#[test]
fn density_zero() {
    scene_case(
        "density_zero.ron",
        Exact(9, 28),
        &["`materials.glass.density`"],
        &["must be > 0 kg/m³"],
    );
}

#[test]
fn kn_negative() {
    scene_case(
        "kn_negative.ron",
        Exact(9, 56),
        &["`materials.glass.normal.k_n`", "-59100"],
        &["must be > 0 N/m"],
    );
}

#[test]
fn kn_zero() {
    scene_case(
        "kn_zero.ron",
        Exact(9, 56),
        &["`materials.glass.normal.k_n`"],
        &["must be > 0 N/m"],
    );
}

#[test]
fn restitution_zero() {
    scene_case(
        "restitution_zero.ron",
        Exact(9, 74),
        &["`materials.glass.damping`"],
        &["must be in (0, 1]"],
    );
}

#[test]
fn restitution_one_and_a_half() {
    scene_case(
        "restitution_1_5.ron",
        Exact(9, 74),
        &["`materials.glass.damping`", "1.5"],
        &["must be in (0, 1]"],
    );
}

#[test]
fn dt_zero() {
    scene_case(
        "dt_zero.ron",
        Exact(6, 13),
        &["`run.dt`"],
        &["must be > 0 s"],
    );
}

#[test]
fn dt_negative() {
    scene_case(
        "dt_negative.ron",
        Exact(6, 13),
        // Shortest round-trip, in scientific notation below 1e-5.
        &["`run.dt`", "-1e-6"],
        &["must be > 0 s"],
    );
}

const COARSE: Expect<'static> = Expect {
    file: "dt_too_coarse.ron",
    at: Exact(6, 13),
    mentions: &["`run.dt`", "steps per collision"],
    valid: &["at least 5 are needed"],
};

#[test]
fn dt_too_coarse_run() {
    expect_run(&bad("dt_too_coarse.ron"), &[], &COARSE);
}

#[test]

fn dt_too_coarse_check() {
    expect_check(&bad("dt_too_coarse.ron"), &[], &COARSE);
}

// ------------------------------------------------------ geometry, references

#[test]
fn particle_behind_wall() {
    scene_case(
        "particle_behind_wall.ron",
        Exact(21, 9),
        &["`walls[0]`", "behind wall \"floor\""],
        &["flip its normal"],
    );
}

#[test]

fn coincident_particles() {
    scene_case(
        "coincident_particles.ron",
        Any,
        &["bodies[0]"],
        &["overlap", "same position", "same centre", "coincide"],
    );
}

#[test]
fn empty_spheres() {
    scene_case(
        "empty_spheres.ron",
        Exact(17, 21),
        &["`bodies[0].source`"],
        &["give at least one sphere"],
    );
}

#[test]
fn lattice_zero_count() {
    scene_case(
        "lattice_zero_count.ron",
        Exact(17, 77),
        &["`bodies[0].source.counts`"],
        &["every count must be at least 1"],
    );
}

#[test]
fn projectile_unknown_target() {
    scene_case(
        "projectile_unknown_target.ron",
        Exact(24, 63),
        &["\"heap\"", "`projectiles[0].target`"],
        &["bodies are: pile"],
    );
}

#[test]
fn projectile_misses_located() {
    scene_case(
        "projectile_misses.ron",
        Exact(24, 76),
        &["`projectiles[0].aim`", "misses body \"pile\""],
        &[],
    );
}

#[test]

fn projectile_misses_says_what_hits() {
    scene_case(
        "projectile_misses.ron",
        Exact(24, 76),
        &["`projectiles[0].aim`"],
        &["within", "extent", "spans", "±", "at most"],
    );
}

// ------------------------------------------------------------ body files

#[test]
fn missing_body_file() {
    scene_case(
        "missing_body_file.ron",
        Exact(17, 21),
        &["`bodies[0].source`", "no_such_body.ron"],
        &["body file not found"],
    );
}

#[test]
fn body_file_is_directory() {
    scene_case(
        "body_file_is_directory.ron",
        Exact(17, 21),
        &["`bodies[0].source`"],
        &["is a directory"],
    );
}

#[test]
fn body_file_includes_itself() {
    scene_case(
        "body_include_self.ron",
        Exact(17, 21),
        &["`bodies[0].source`", "self_include.ron"],
        &["cycle"],
    );
}

#[test]
fn body_file_include_cycle() {
    scene_case(
        "body_include_cycle.ron",
        Exact(17, 21),
        &["`bodies[0].source`", "cycle_a.ron", "cycle_b.ron"],
        &["cycle"],
    );
}

#[test]
fn body_file_bond_to_missing_particle() {
    expect_bad(
        "body_bond_missing_particle.ron",
        Expect {
            file: "bond_to_missing.ron",
            at: Exact(10, 9),
            mentions: &["`bonds[1]`", "(0, 7)"],
            valid: &["must join two different particles of this file"],
        },
    );
}

#[test]
fn body_file_syntax_error() {
    expect_bad(
        "body_file_syntax_error.ron",
        Expect {
            file: "syntax_error.ron",
            at: Exact(6, 9),
            mentions: &["body_file_syntax_error.ron"],
            valid: &["comma"],
        },
    );
}

#[test]
fn body_file_deep_nesting() {
    expect_bad(
        "body_file_deep_nesting.ron",
        Expect {
            file: "bodies/deep_nesting.ron",
            at: Any,
            mentions: &[],
            valid: &["Expected"],
        },
    );
}

#[test]
fn body_file_binary() {
    expect_bad(
        "body_file_binary.ron",
        Expect {
            file: "bodies/binary.ron",
            at: Exact(2, 12),
            mentions: &["`bodies[0].source`"],
            valid: &["not valid UTF-8"],
        },
    );
}

#[test]

fn body_include_bomb() {
    scene_case(
        "body_include_bomb.ron",
        Any,
        &["bomb_"],
        &["included more than once", "more than", "particles", "GiB"],
    );
}

#[test]

fn body_file_dev_zero() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    scene_case(
        "body_file_dev_zero.ron",
        Exact(17, 21),
        &["/dev/zero"],
        &["regular file", "MiB"],
    );
}

// ------------------------------------------------------------ scene paths

#[test]
fn scene_path_is_a_directory() {
    let e = Expect {
        file: "tests/data/bad",
        at: NoPosition,
        mentions: &[],
        valid: &["is a directory; expected a RON scene file"],
    };
    expect_check(&bad_dir(), &[], &e);
    expect_run(&bad_dir(), &[], &e);
}

#[test]
fn scene_path_does_not_exist() {
    let p = bad("no_such_scene.ron");
    let e = Expect {
        file: "no_such_scene.ron",
        at: NoPosition,
        mentions: &[],
        valid: &["file not found"],
    };
    expect_check(&p, &[], &e);
    expect_run(&p, &[], &e);
}

#[test]

fn scene_path_is_dev_zero() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let e = Expect {
        file: "/dev/zero",
        at: NoPosition,
        mentions: &[],
        valid: &["regular file", "MiB"],
    };
    expect_check(Path::new("/dev/zero"), &[], &e);
    expect_run(Path::new("/dev/zero"), &[], &e);
}

#[test]

fn scene_path_is_a_fifo() {
    let dir = scratch("fifo-holder");
    let fifo = dir.join("pipe.ron");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !matches!(made, Ok(s) if s.success()) {
        return; // no mkfifo here
    }
    let e = Expect {
        file: "pipe.ron",
        at: NoPosition,
        mentions: &[],
        valid: &["regular file"],
    };
    expect_check(&fifo, &[], &e);
    let _ = std::fs::remove_dir_all(&dir);
}

// ------------------------------------------------------------------ --set

fn set_case(sets: &[&str], e: Expect) {
    expect_check(&good_scene(), sets, &e);
    expect_run(&good_scene(), sets, &e);
}

#[test]
fn set_path_unknown_top_level() {
    set_case(
        &["nosuch.field=1"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["`nosuch.field`", "two_beads.ron"],
            valid: &["fields are: name, run, materials, effects, bodies"],
        },
    );
}

#[test]
fn set_path_index_out_of_range() {
    set_case(
        &["bodies[5].name=\"x\""],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["`bodies[5].name`"],
            valid: &["the list has 1 item"],
        },
    );
}

#[test]
fn set_path_unknown_map_key() {
    set_case(
        &["materials.glas.density=1"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["\"glas\""],
            valid: &["keys are: \"glass\""],
        },
    );
}

#[test]
fn set_path_malformed() {
    set_case(
        &["run..seed=3"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["run..seed"],
            valid: &["empty segment"],
        },
    );
}

#[test]
fn set_without_equals() {
    set_case(
        &["run.seed"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["run.seed"],
            valid: &["path.to.field=VALUE"],
        },
    );
}

#[test]
fn set_empty_path() {
    set_case(
        &["=3"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &[],
            valid: &["empty path"],
        },
    );
}

#[test]

fn set_path_unknown_field_names_set() {
    set_case(
        &["run.sede=3"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["sede"],
            valid: &["`seed`"],
        },
    );
}

#[test]
fn set_value_not_ron() {
    set_case(
        &["run.seed=[1,"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["`run.seed`", "[1,"],
            valid: &["not a single RON value"],
        },
    );
}

#[test]

fn set_value_wrong_type_names_set() {
    // The field exists in the file, so the error keeps its position there and names the override.
    set_case(
        &["run.seed=abc"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["--set run.seed=abc"],
            valid: &["integer"],
        },
    );
}

#[test]
fn set_value_wrong_type_still_rejected() {
    // Whatever the wording, a bad value is a clean exit-2 error naming the field.
    set_case(
        &["run.seed=abc"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["`run.seed`"],
            valid: &["integer"],
        },
    );
}

#[test]
fn set_value_out_of_range() {
    set_case(
        &["materials.glass.density=-1"],
        Expect {
            file: "two_beads.ron",
            at: Exact(12, 22),
            mentions: &["`materials.glass.density`", "-1"],
            valid: &["must be > 0 kg/m³"],
        },
    );
}

#[test]
fn set_value_nan() {
    set_case(
        &["materials.glass.normal.k_n=NaN"],
        Expect {
            file: "two_beads.ron",
            at: Any,
            mentions: &["`materials.glass.normal.k_n`", "NaN"],
            valid: &["must be a finite number"],
        },
    );
}

#[test]
fn set_value_deeply_nested() {
    let v = format!("name={}{}", "[".repeat(10_000), "]".repeat(10_000));
    set_case(
        &[&v],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["`name`"],
            valid: &["deep", "nest", "not a single RON value", "Expected"],
        },
    );
}

#[test]
fn set_several_bad_reports_each() {
    set_case(
        &["bodies[9].name=1", "run..x=2"],
        Expect {
            file: "--set",
            at: NoPosition,
            mentions: &["bodies[9].name", "run..x"],
            valid: &["empty segment"],
        },
    );
}

// ------------------------------------------------ duplicates, numbers, effects

#[test]
fn duplicate_map_key() {
    scene_case(
        "duplicate_map_key.ron",
        Exact(7, 9),
        &["materials.glass", "given twice", "first at 5:9"],
        &["each key may appear once"],
    );
}

#[test]
fn gravity_inf_names_the_field_not_the_time_step() {
    scene_case(
        "gravity_inf.ron",
        Exact(7, 46),
        &["`effects[1].g[2]`", "inf"],
        &["must be a finite number"],
    );
    let o = sinter(&os(&[&"check", &bad("gravity_inf.ron")]), &scratch("inf"));
    assert!(!o.stderr.contains("run.dt"), "{}", o.context());
}

#[test]
fn huge_numbers_print_short() {
    scene_case(
        "radius_1e300.ron",
        Exact(9, 45),
        &["1e300 m is too large"],
        &["at most 1e100 m"],
    );
    let o = sinter(&os(&[&"check", &bad("radius_1e300.ron")]), &scratch("e300"));
    assert!(!o.stderr.contains("0000000000"), "{}", o.context());
}

#[test]
fn body_file_outside_the_run_directory() {
    scene_case(
        "body_file_escapes.ron",
        Exact(11, 25),
        &["`output.body_file`", "../../escaped.body.ron"],
        &["inside the run's output directory"],
    );
}

// ------------------------------------------ quadratic growth, memory limits

#[test]
fn coincident_particles_refused_with_an_estimate() {
    scene_case(
        "coincident_64k.ron",
        Exact(9, 13),
        &["64000 particles", "overlapping pairs"],
        &["GiB"],
    );
}

#[test]
fn bonds_within_a_huge_gap_refused() {
    scene_case(
        "bonds_within_huge_gap.ron",
        Exact(9, 22),
        &["`bodies[0].bonds`", "20000 particles"],
        &["GiB"],
    );
}

#[test]
fn overlapping_bonds_on_coincident_particles_refused() {
    scene_case(
        "bonds_overlapping_coincident.ron",
        Exact(8, 55),
        &["`bodies[0].bonds`", "64000 particles"],
        &["GiB"],
    );
}

#[test]
fn van_der_waals_with_a_huge_range_refused() {
    scene_case(
        "vdw_huge_range.ron",
        Exact(7, 14),
        &["`effects`", "neighbour pairs"],
        &["GiB"],
    );
}

#[test]
fn bodies_that_fit_alone_but_not_together_refused() {
    scene_case(
        "bodies_too_big_together.ron",
        Exact(9, 13),
        &["`bodies`", "2400000 particles"],
        &["GiB", "ulimit -v"],
    );
}

#[test]
fn a_lattice_over_the_address_space_limit_is_refused() {
    // 10^6 particles (~2 GB) under a 1 GiB cap, however much memory is free.
    let dir = scratch("ulimit");
    let scene = dir.join("lattice.ron");
    std::fs::write(
        &scene,
        r#"(
    run: (duration: Time(1e-4)),
    materials: { "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Restitution(0.5)) },
    effects: [Contact],
    bodies: [(name: "block", material: "glass",
              source: Lattice(radius: 1e-3, origin: (0.0, 0.0, 0.0), counts: (100, 100, 100)))],
)"#,
    )
    .unwrap();
    let cwd = scratch("ulimit-cwd");
    let o = sinter_limited(&os(&[&"check", &scene]), &cwd, 1 << 20);
    assert_rejected(
        &o,
        &Expect {
            file: "lattice.ron",
            at: Exact(6, 78),
            mentions: &["1000000 particles"],
            valid: &["the address-space limit (ulimit -v)"],
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ------------------------------------------------------- BOM, special files

#[test]
fn a_byte_order_mark_is_accepted_and_positions_stay_right() {
    let dir = scratch("bom");
    let good = std::fs::read_to_string(good_scene()).unwrap();
    let p = dir.join("bom.ron");
    std::fs::write(&p, format!("\u{feff}{good}")).unwrap();
    let o = sinter(&os(&[&"check", &p]), &dir);
    assert_eq!(o.code, Some(0), "{}", o.context());
    // An error on a later line keeps its line:column.
    let badp = dir.join("bom_bad.ron");
    std::fs::write(
        &badp,
        format!(
            "\u{feff}{}",
            good.replace("density: 2500.0", "density: -1.0")
        ),
    )
    .unwrap();
    let line = good
        .lines()
        .position(|l| l.contains("density: 2500.0"))
        .unwrap()
        + 1;
    let col = good.lines().nth(line - 1).unwrap().find("2500").unwrap() + 1;
    let o = sinter(&os(&[&"check", &badp]), &dir);
    assert_rejected(
        &o,
        &Expect {
            file: "bom_bad.ron",
            at: Exact(line, col),
            mentions: &["density"],
            valid: &["must be > 0"],
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A FIFO in a fresh folder, or None where mkfifo is missing.
fn fifo(dir: &Path, name: &str) -> Option<PathBuf> {
    let p = dir.join(name);
    let made = Command::new("mkfifo").arg(&p).status();
    matches!(made, Ok(s) if s.success()).then_some(p)
}

#[test]
fn special_files_are_refused_everywhere_without_blocking() {
    let dir = scratch("fifos");
    let Some(pipe) = fifo(&dir, "pipe") else {
        return;
    };
    let cwd = scratch("fifo-cwd");
    // A checkpoint.
    let o = sinter(&os(&[&"resume", &pipe]), &cwd);
    assert!(!o.timed_out, "resume blocked on a FIFO\n{}", o.context());
    assert_eq!(o.code, Some(2), "{}", o.context());
    assert!(o.stderr.contains("named pipe"), "{}", o.context());
    // A sweep file, a recipe, a body file (through a scene), an experiment.
    for args in [
        os(&[&"sweep", &pipe]),
        os(&[&"build-target", &pipe]),
        os(&[&"check", &pipe]),
    ] {
        let o = sinter(&args, &cwd);
        assert!(!o.timed_out, "blocked on a FIFO\n{}", o.context());
        assert_eq!(o.code, Some(2), "{}", o.context());
        assert!(o.stderr.contains("regular file"), "{}", o.context());
    }
    let good = std::fs::read_to_string(good_scene()).unwrap();
    let body = dir.join("body_fifo.ron");
    std::fs::write(
        &body,
        good.replace(
            "source: Spheres([",
            "source: File(\"pipe\")), (name: \"more\", material: \"glass\", source: Spheres([",
        ),
    )
    .unwrap();
    let exp = dir.join("exp_fifo.ron");
    std::fs::write(
        &exp,
        good.replacen(
            "    effects:",
            "    output: (experiment: \"pipe\"),\n    effects:",
            1,
        ),
    )
    .unwrap();
    for scene in [&body, &exp] {
        let out = cwd.join("out");
        let o = sinter(&os(&[&"run", scene, &"--out", &out, &"--quiet"]), &cwd);
        assert!(!o.timed_out, "blocked on a FIFO\n{}", o.context());
        assert_eq!(o.code, Some(2), "{}", o.context());
        assert!(o.stderr.contains("named pipe"), "{}", o.context());
        assert!(!out.exists(), "{}", o.context());
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&cwd);
}

// ------------------------------------------------------------- the corpus

/// Every corpus file has a test above; a new file without one fails here.
#[test]
fn corpus_is_covered() {
    const COVERED: &[&str] = &[
        "absurd_duration.ron",
        "bodies_too_big_together.ron",
        "body_file_escapes.ron",
        "bonds_overlapping_coincident.ron",
        "bonds_within_huge_gap.ron",
        "coincident_64k.ron",
        "duplicate_map_key.ron",
        "gravity_inf.ron",
        "radius_1e300.ron",
        "vdw_huge_range.ron",
        "misspelt_variant_field.ron",
        "binary.ron",
        "body_bond_missing_particle.ron",
        "body_file_binary.ron",
        "body_file_deep_nesting.ron",
        "body_file_dev_zero.ron",
        "body_file_is_directory.ron",
        "body_file_syntax_error.ron",
        "body_include_bomb.ron",
        "body_include_cycle.ron",
        "body_include_self.ron",
        "coincident_particles.ron",
        "deep_nesting.ron",
        "deep_nesting_in_field.ron",
        "deep_nesting_unclosed.ron",
        "density_negative.ron",
        "density_zero.ron",
        "dt_negative.ron",
        "dt_too_coarse.ron",
        "dt_zero.ron",
        "duplicate_field.ron",
        "duplicate_pair_override.ron",
        "empty.ron",
        "empty_spheres.ron",
        "far_apart_particles.ron",
        "huge_lattice.ron",
        "huge_packing.ron",
        "huge_packing_float_count.ron",
        "inf_dt.ron",
        "inf_radius.ron",
        "inf_velocity.ron",
        "kn_negative.ron",
        "kn_zero.ron",
        "lattice_zero_count.ron",
        "material_name_with_space.ron",
        "misplaced_field.ron",
        "missing_body_file.ron",
        "missing_required_field.ron",
        "misspelt_enum_variant.ron",
        "nan_dt.ron",
        "nan_radius.ron",
        "nan_velocity.ron",
        "negative_count.ron",
        "packing_box_overflow.ron",
        "particle_behind_wall.ron",
        "position_offset_overflow.ron",
        "projectile_direction_overflow.ron",
        "projectile_misses.ron",
        "projectile_radius_huge.ron",
        "projectile_unknown_target.ron",
        "radius_negative.ron",
        "radius_zero.ron",
        "restitution_1_5.ron",
        "restitution_zero.ron",
        "rotate_axis_overflow.ron",
        "sphere_radius_negative.ron",
        "stiffness_tiny_velocity_huge.ron",
        "truncated.ron",
        "unknown_effect.ron",
        "unknown_field.ron",
        "unknown_material.ron",
        "wall_cylinder_radius.ron",
        "wall_mesh_missing.ron",
        "wall_normal_overflow.ron",
        "wall_shape_with_normal.ron",
        "wrong_tuple_arity.ron",
        "wrong_type_float_for_integer.ron",
        "wrong_type_list_for_string.ron",
        "wrong_type_list_for_struct.ron",
        "wrong_type_string_for_number.ron",
    ];
    let mut files: Vec<String> = std::fs::read_dir(bad_dir())
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron"))
        .collect();
    files.sort();
    let missing: Vec<_> = files
        .iter()
        .filter(|f| !COVERED.contains(&f.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "corpus files without a test: {missing:?}"
    );
    let stale: Vec<_> = COVERED
        .iter()
        .filter(|c| !files.iter().any(|f| f == *c))
        .collect();
    assert!(
        stale.is_empty(),
        "tests name corpus files that are gone: {stale:?}"
    );
}

#[test]
fn every_malformed_set_is_reported_before_an_error_an_earlier_one_causes() {
    // The first is well formed but gives the wrong type; the other two are
    // malformed. All malformed ones come back together, the type error not.
    let sets = ["run.seed=abc", "run.seed", "run..seed=3"].map(String::from);
    let e = sinter::scene::load(&good_scene(), &sets).unwrap_err();
    let text = e.to_string();
    assert_eq!(e.issues.len(), 2, "{text}");
    assert!(text.contains("path.to.field=VALUE"), "{text}");
    assert!(text.contains("empty segment"), "{text}");
    assert!(!text.contains("integer"), "{text}");
    // Alone, the well-formed one is blamed for its error.
    let e = sinter::scene::load(&good_scene(), &sets[..1]).unwrap_err();
    assert!(e.to_string().contains("integer"), "{e}");
}
