//! Visual output end to end: the VTK frames a run writes (read back with the
//! real VTK library and checked value by value against the run's own CSV
//! snapshots), `sinter render` on those files, and a resumed run ending
//! with the same VTK files as an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use sha2::Digest as _;

const OUTPUT_EVERY: u64 = 500;
const STEPS: u64 = 2000;
/// Not a snapshot step, so the resumed run restarts between snapshots.
const CHECKPOINT_AT: u64 = 1250;

/// The checkpoint test's bonded 6 × 5 × 3 block on a floor, hit hard enough
/// to break bonds within the run, with fragments labelled at every snapshot.
fn scene_text() -> String {
    format!(
        r#"(
    run: (duration: Steps({STEPS}), dt: Auto(steps_per_collision: 50), output_interval: Steps({OUTPUT_EVERY}),
          log_interval: Steps(50), checkpoint_every: Steps({CHECKPOINT_AT})),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.14, c_t: 1.3), rolling: ConstantTorque(mu_r: 0.1), twisting: Beta(mu_t: 0.05)),
        "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),
    }},
    pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4),
             tangential: Spring(mu_s: 0.14, c_t: 1.3))],
    effects: [Contact, WallContact, Cohesion, Gravity(g: (0.0, 0.0, -9.81)), FragmentLabel()],
    bodies: [(name: "block", material: "glass", contract: 0.1, bonds: (youngs: Gaussian(mean: 4e6, std: 1e6, min: 2e6, max: 6e6)),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 2.4e-3), counts: (6, 5, 3)))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    projectiles: [(material: "hard", radius: 1.535e-3, speed: 78.0, target: "block", aim: (1e-3, -2e-3))],
    output: (vtk: true),
)"#
    )
}

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

/// This test binary's scratch directory.
fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("sinter-visual-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

fn write_scene(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("scene.ron");
    std::fs::write(&p, scene_text()).unwrap();
    p
}

/// One uninterrupted run through the binary, shared by the tests.
fn full_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let d = root().join("full");
        let scene = write_scene(&d);
        let out = d.join("out");
        let o = Command::new(exe())
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(&scene)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

fn sinter(args: &[&str]) -> Output {
    Command::new(exe()).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// ---- The run's CSVs --------------------------------------------------------

/// Columns of a CSV by header name, as text.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn column<T: std::str::FromStr>(t: &(Vec<String>, Vec<Vec<String>>), name: &str) -> Vec<T>
where
    T::Err: std::fmt::Debug,
{
    let c = t.0.iter().position(|h| h == name).expect(name);
    t.1.iter().map(|r| r[c].parse().unwrap()).collect()
}

/// `snapshots.csv` as (index, step, time).
fn snapshots(dir: &Path) -> Vec<(u64, u64, f64)> {
    let t = csv(&dir.join("snapshots.csv"));
    let (i, st, tm) = (
        column::<u64>(&t, "index"),
        column::<u64>(&t, "step"),
        column::<f64>(&t, "time"),
    );
    (0..i.len()).map(|k| (i[k], st[k], tm[k])).collect()
}

fn sha<I: IntoIterator<Item = B>, B: AsRef<[u8]>>(chunks: I) -> String {
    let mut h = sha2::Sha256::new();
    for c in chunks {
        h.update(c.as_ref());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn sha_f64(v: &[f64]) -> String {
    sha(v.iter().map(|x| x.to_le_bytes()))
}

fn sha_i64(v: &[i64]) -> String {
    sha(v.iter().map(|x| x.to_le_bytes()))
}

fn sha_i32(v: &[i32]) -> String {
    sha(v.iter().map(|x| x.to_le_bytes()))
}

/// The read-back summary `tests/vtk_readback.py` must print for snapshot
/// `k`'s particle frame, computed from `particles-k.csv` and `bonds-k.csv`
/// alone (CSV numbers are printed in shortest round-trip form, so they
/// parse back to the very bits the frame holds).
fn expected_particles(dir: &Path, k: u64, step: u64, time: f64) -> serde_json::Value {
    let p = csv(&dir.join(format!("particles-{k:06}.csv")));
    let b = csv(&dir.join(format!("bonds-{k:06}.csv")));
    let ids: Vec<i64> = column(&p, "id");
    let n = ids.len();
    let f = |name: &str| column::<f64>(&p, name);
    let (x, y, z) = (f("x"), f("y"), f("z"));
    let xyz: Vec<f64> = (0..n).flat_map(|i| [x[i], y[i], z[i]]).collect();
    let triple = |a: &str, b: &str, c: &str| -> Vec<f64> {
        let (a, b, c) = (f(a), f(b), f(c));
        (0..n).flat_map(|i| [a[i], b[i], c[i]]).collect()
    };
    let bonds: Vec<i32> = column(&p, "bonds");
    let fragment: Vec<i64> = column(&p, "fragment");
    let projectile: Vec<i32> = column(&p, "projectile");
    let slot = |id: i64| ids.binary_search(&id).unwrap() as i64;
    let (a, bb, intact, strain): (Vec<i64>, Vec<i64>, Vec<u8>, Vec<f64>) = (
        column(&b, "a"),
        column(&b, "b"),
        column(&b, "intact"),
        column(&b, "strain"),
    );
    let mut conn = Vec::new();
    let mut cell_strain = vec![f64::NAN; n];
    for e in 0..a.len() {
        if intact[e] == 1 {
            conn.extend([slot(a[e]), slot(bb[e])]);
            cell_strain.push(strain[e]);
        }
    }
    let lines = conn.len() / 2;
    assert_eq!(
        bonds.iter().map(|&c| c as usize).sum::<usize>(),
        2 * lines,
        "snapshot {k}: the bonds column counts each intact bond at both ends"
    );
    serde_json::json!({
        "points": n,
        "verts": n,
        "lines": lines,
        "polys": 0,
        "strips": 0,
        "points_sha256": sha_f64(&xyz),
        "topology": {"lines": {"connectivity_sha256": sha_i64(&conn)}},
        "point_data": [
            {"name": "radius", "type": "Float64", "components": 1, "tuples": n, "sha256": sha_f64(&f("radius"))},
            {"name": "velocity", "type": "Float64", "components": 3, "tuples": n, "sha256": sha_f64(&triple("vx", "vy", "vz"))},
            {"name": "angular_velocity", "type": "Float64", "components": 3, "sha256": sha_f64(&triple("wx", "wy", "wz"))},
            {"name": "fragment", "type": "Int64", "components": 1, "sha256": sha_i64(&fragment)},
            {"name": "bonds", "type": "Int32", "components": 1, "sha256": sha_i32(&bonds)},
            // Indices into the scene's two-material table, both in use.
            {"name": "material", "type": "Int32", "components": 1, "min": 0, "max": 1},
            {"name": "id", "type": "Int64", "components": 1, "sha256": sha_i64(&ids), "first": [ids[0]]},
            {"name": "projectile", "type": "Int32", "components": 1, "sha256": sha_i32(&projectile), "max": 1},
        ],
        // Vertex cells first (NaN), then one value per intact bond.
        "cell_data": [
            {"name": "strain", "type": "Float64", "components": 1, "tuples": n + lines, "sha256": sha_f64(&cell_strain)},
        ],
        "field_data": [
            {"name": "TimeValue", "first": [time]},
            {"name": "step", "first": [step as f64]},
        ],
        "time_steps": [time],
    })
}

/// `/usr/bin/python3` if it imports vtk; otherwise `None` after a notice,
/// or a failure when `SINTER_REQUIRE_VTK` says the reader must be there.
fn vtk_python() -> Option<&'static str> {
    let python = "/usr/bin/python3";
    let ok = Command::new(python)
        .args(["-c", "import vtk"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(python);
    }
    assert!(
        std::env::var_os("SINTER_REQUIRE_VTK").is_none(),
        "SINTER_REQUIRE_VTK is set but {python} cannot import vtk (apt-get install python3-vtk9)"
    );
    // Straight to the process's stderr: the test harness captures `eprintln!`
    // of a passing test, so a skip would otherwise read as a plain "ok".
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr().lock(),
        "\nSKIPPED the real-VTK read-back (tests/vtk_readback.py): {python} cannot import vtk; \
         install python3-vtk9, or set SINTER_REQUIRE_VTK=1 to make this a failure (CI does)"
    );
    None
}

fn check_with_vtk(python: &str, file: &Path, expected: &serde_json::Value, tag: &str) {
    let exp = root().join(format!("expected-{tag}.json"));
    std::fs::write(&exp, expected.to_string()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_readback.py");
    let o = Command::new(python)
        .arg(&script)
        .arg("--check")
        .arg(&exp)
        .arg(file)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}: {}\n{}",
        file.display(),
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
}

// ---- (a) VTK frames ---------------------------------------------------------

#[test]
fn vtk_frames_hold_the_csv_snapshots_exactly() {
    let dir = full_run();
    let snaps = snapshots(dir);
    let want: Vec<u64> = (0..=STEPS / OUTPUT_EVERY)
        .map(|k| k * OUTPUT_EVERY)
        .collect();
    assert_eq!(snaps.iter().map(|r| r.1).collect::<Vec<_>>(), want);

    // Without VTK at hand, at least the frames exist with the right counts.
    let mut lines_per_frame = Vec::new();
    for &(k, step, time) in &snaps {
        let exp = expected_particles(dir, k, step, time);
        let vtp = std::fs::read_to_string(dir.join(format!("vtk/particles_{k:06}.vtp"))).unwrap();
        let head = format!(
            "NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\"",
            exp["points"], exp["points"], exp["lines"]
        );
        assert!(vtp.contains(&head), "snapshot {k}: no `{head}`");
        assert!(dir.join(format!("vtk/walls_{k:06}.vtp")).is_file());
        lines_per_frame.push(exp["lines"].as_u64().unwrap());
    }
    assert!(
        lines_per_frame.last() < lines_per_frame.first(),
        "bonds should break during the run: intact {lines_per_frame:?}"
    );
    let labelled = csv(&dir.join(format!("particles-{:06}.csv", snaps.len() - 1)));
    assert!(
        column::<i64>(&labelled, "fragment")
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len()
            > 2,
        "the last snapshot should hold several fragments"
    );

    let Some(python) = vtk_python() else { return };
    for &(k, step, time) in &snaps {
        let exp = expected_particles(dir, k, step, time);
        let file = dir.join(format!("vtk/particles_{k:06}.vtp"));
        check_with_vtk(python, &file, &exp, &format!("p{k}"));
        // The floor: one square of 4 corners on z = 0, its force as logged.
        let walls = serde_json::json!({
            "points": 4, "verts": 0, "lines": 0, "polys": 1,
            "cell_data": [
                {"name": "wall", "type": "Int32", "first": [0]},
                {"name": "normal", "type": "Float64", "components": 3, "first": [0.0, 0.0, 1.0]},
                {"name": "force", "type": "Float64", "components": 3},
                {"name": "torque", "type": "Float64", "components": 3},
            ],
            "time_steps": [time],
        });
        let file = dir.join(format!("vtk/walls_{k:06}.vtp"));
        check_with_vtk(python, &file, &walls, &format!("w{k}"));
    }
    for (pvd, stem) in [("particles.pvd", "particles"), ("walls.pvd", "walls")] {
        let collection: Vec<_> = snaps
            .iter()
            .map(|&(k, _, t)| serde_json::json!({"timestep": t, "file": format!("vtk/{stem}_{k:06}.vtp")}))
            .collect();
        let exp = serde_json::json!({ "collection": collection });
        check_with_vtk(python, &dir.join(pvd), &exp, stem);
    }
}

// ---- (b) sinter render --------------------------------------------------------

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{path:?} is not a PNG");
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn render_draws_every_view_and_colouring_at_the_requested_size() {
    let dir = full_run();
    let out = root().join("renders");
    std::fs::create_dir_all(&out).unwrap();
    for view in ["top", "side", "iso"] {
        for color in ["bonds", "fragment", "material"] {
            let png = out.join(format!("{view}-{color}.png"));
            let mut args = vec![
                "render",
                s(dir),
                "--view",
                view,
                "--color",
                color,
                "--width",
                "320",
                "--out",
                s(&png),
            ];
            // Half with a fixed height, half fitted to the scene.
            let fixed = color != "material";
            if fixed {
                args.extend(["--height", "200"]);
            }
            if view == "iso" {
                args.push("--bonds");
            }
            let o = sinter(&args);
            assert!(
                o.status.success(),
                "{args:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let (w, h) = png_size(&png);
            assert_eq!(w, 320, "{png:?}");
            if fixed {
                assert_eq!(h, 200, "{png:?}");
            } else {
                assert!((96..=640).contains(&h), "{png:?}: height {h}");
            }
        }
    }
    // Default output name, and snapshots picked by index and by step.
    let o = sinter(&["render", s(dir), "--view", "side", "--width", "200"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&dir.join("render_side.png")).0, 200);
    let png = out.join("by-index.png");
    let o = sinter(&[
        "render",
        s(dir),
        "--index",
        "1",
        "--width",
        "200",
        "--out",
        s(&png),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = out.join("by-step.png");
    let o = sinter(&[
        "render",
        s(dir),
        "--step",
        "740",
        "--width",
        "200",
        "--out",
        s(&png),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("snapshot 1 (step 500"),
        "--step 740 should pick snapshot 1 and say so: {said}"
    );
    assert!(png_size(&png).0 == 200);
}

#[test]
fn render_rejects_bad_requests_with_exit_2() {
    let dir = full_run();
    let png = root().join("never.png");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", s(dir), "--step", "999999"], "past the end"),
        (vec!["render", s(dir), "--index", "99"], "no snapshot 99"),
        (vec!["render", s(dir), "--step", "-3"], ""),
        (vec!["render", s(dir), "--width", "3"], "--width"),
        (vec!["render", s(dir), "--step", "5", "--index", "1"], ""),
        (vec!["render", "/nonexistent/sinter-run"], "not a directory"),
    ];
    for (mut args, msg) in cases {
        args.extend(["--out", s(&png)]);
        let o = sinter(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: `{msg}` not in {err}");
    }
    // A directory with snapshots but no final state: --final must say so.
    let partial = root().join("no-final");
    std::fs::create_dir_all(&partial).unwrap();
    for f in ["snapshots.csv", "particles-000000.csv"] {
        std::fs::copy(dir.join(f), partial.join(f)).unwrap();
    }
    let o = sinter(&["render", s(&partial), "--final", "--out", s(&png)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("particles.csv"));
    assert!(!png.exists());
}

#[test]
fn frames_render_one_fixed_size_image_per_snapshot() {
    let dir = full_run();
    let frames = root().join("frames");
    // A frame left from a longer animation must not survive into this one.
    std::fs::create_dir_all(&frames).unwrap();
    std::fs::write(frames.join("frame_000099.png"), b"stale").unwrap();
    let o = sinter(&[
        "render",
        s(dir),
        "--frames",
        "--color",
        "fragment",
        "--width",
        "240",
        "--out",
        s(&frames),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("ffmpeg"));
    let mut names: Vec<String> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let n = snapshots(dir).len();
    let want: Vec<String> = (0..n).map(|k| format!("frame_{k:06}.png")).collect();
    assert_eq!(names, want, "one frame per snapshot (the run ends on one)");
    let sizes: Vec<(u32, u32)> = names.iter().map(|f| png_size(&frames.join(f))).collect();
    assert!(
        sizes.iter().all(|&sz| sz == sizes[0] && sz.0 == 240),
        "{sizes:?}"
    );
}

// ---- (c) resume --------------------------------------------------------------

/// Every file under `dir/vtk` and the collections, by name, with contents.
fn vtk_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("vtk"))
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                format!("vtk/{}", e.file_name().to_string_lossy()),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    for f in ["particles.pvd", "walls.pvd", "snapshots.csv"] {
        v.push((f.to_string(), std::fs::read(dir.join(f)).unwrap()));
    }
    v.sort();
    v
}

#[test]
fn a_resumed_run_ends_with_the_same_vtk_files() {
    let full = full_run();
    let d = root().join("resumed");
    let scene = write_scene(&d);
    let out = d.join("out");
    let loaded = sinter::scene::load(&scene, &[]).unwrap();
    let mut sim = sinter::engine::sim::Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(out.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    // Stop at the checkpoint step: the step loop writes checkpoint.bin
    // there, before the end-of-run outputs, as a killed run would leave it.
    sim.end_step = CHECKPOINT_AT;
    sim.run(|_| {}).unwrap();
    drop(sim);
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(out.join("checkpoint.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (vtk_files(full), vtk_files(&out));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(
            x == y,
            "{name} differs between the uninterrupted and the resumed run"
        );
    }
}
