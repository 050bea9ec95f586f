//! `sinter sweep` end to end: the run list a sweep file expands to, results
//! identical to single `sinter run --set` runs and to any thread count,
//! resuming after SIGKILL, refusing a changed sweep, located errors that
//! write nothing, and the jitter generator.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch folder per test.
fn tmp(tag: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A bonded 3 × 3 × 2 block hit by a bead: fragments and A in every summary.
fn base_scene(duration: &str) -> String {
    format!(
        r#"(
    run: (duration: {duration}, dt: Auto(steps_per_collision: 50)),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.14, c_t: 1.3),
                  rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)),
        "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),
    }},
    pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4))],
    effects: [Contact, Cohesion, FragmentLabel()],
    bodies: [(name: "block", material: "glass", contract: 0.1, bonds: (youngs: Fixed(4e6)),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 0.0), counts: (3, 3, 2)))],
    projectiles: [(material: "hard", radius: 1.535e-3, speed: 78.0, target: "block", aim: (0.0, 0.0))],
)"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sinter(args: &[&str], extra: &[&Path]) -> Output {
    let mut c = Command::new(exe());
    c.args(args);
    for p in extra {
        c.arg(p);
    }
    c.stdin(Stdio::null()).output().unwrap()
}

fn sweep(file: &Path, out: &Path, threads: &str) -> Output {
    Command::new(exe())
        .args(["sweep", "--quiet", "--threads", threads, "--out"])
        .arg(out)
        .arg(file)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// sweep.csv as rows of fields (a small CSV reader: quoted fields may hold commas).
fn csv(path: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(path).unwrap();
    t.lines()
        .map(|line| {
            let mut fields = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match c {
                    '"' if quoted && chars.peek() == Some(&'"') => {
                        cur.push('"');
                        chars.next();
                    }
                    '"' => quoted = !quoted,
                    ',' if !quoted => fields.push(std::mem::take(&mut cur)),
                    _ => cur.push(c),
                }
            }
            fields.push(cur);
            fields
        })
        .collect()
}

/// sweep.csv without the wall-time column (the one thing allowed to differ).
fn results(path: &Path) -> Vec<Vec<String>> {
    let rows = csv(path);
    let wall = rows[0].iter().position(|h| h == "wall_seconds").unwrap();
    rows.into_iter()
        .map(|mut r| {
            r.remove(wall);
            r
        })
        .collect()
}

fn run_dirs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn product_sweep_matches_single_runs_for_any_thread_count() {
    let d = tmp("product");
    write(&d, "base.ron", &base_scene("Steps(400)"));
    let file = write(
        &d,
        "product.ron",
        r#"Sweep(
    base: "base.ron",
    experiment: "exp.csv",
    params: Product([
        Param(path: "projectiles[0].aim", values: [(0.0, 0.0), (1e-3, -5e-4)]),
        Param(path: "materials.glass.tangential.mu_s", values: [0.1, "0.141", 0.2]),
    ]),
)"#,
    );
    std::fs::copy(
        root().join("data/experiment1_fragments.csv"),
        d.join("exp.csv"),
    )
    .unwrap();
    let (one, two) = (d.join("t1"), d.join("t2"));
    let o = sweep(&file, &one, "1");
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("6 run now, 0 skipped"), "{}", text(&o));
    let o = sweep(&file, &two, "2");
    assert!(o.status.success(), "{}", text(&o));

    let dirs = run_dirs(&one);
    let names: Vec<String> = dirs
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "0000-aim=0.0_0.0+mu_s=0.1",
            "0001-aim=0.0_0.0+mu_s=0.141",
            "0002-aim=0.0_0.0+mu_s=0.2",
            "0003-aim=1e-3_-5e-4+mu_s=0.1",
            "0004-aim=1e-3_-5e-4+mu_s=0.141",
            "0005-aim=1e-3_-5e-4+mu_s=0.2",
        ]
    );
    let rows = csv(&one.join("sweep.csv"));
    assert_eq!(
        rows[0],
        [
            "index",
            "folder",
            "projectiles[0].aim",
            "materials.glass.tangential.mu_s",
            "status",
            "steps",
            "simulated_time",
            "wall_seconds",
            "fragments",
            "largest_remnant_fraction",
            "fidelity_A",
            "detail"
        ]
    );
    assert_eq!(rows.len(), 7);
    let aims = ["(0.0, 0.0)", "(1e-3, -5e-4)"];
    let mus = ["0.1", "0.141", "0.2"];
    for (k, row) in rows[1..].iter().enumerate() {
        assert_eq!(row[0], k.to_string());
        assert_eq!(row[1], names[k]);
        assert_eq!(row[2], aims[k / 3], "the first entry varies slowest");
        assert_eq!(row[3], mus[k % 3]);
        assert_eq!(row[4], "completed");
        assert_eq!(row[5], "400");
        // Fragments, M_lr/M_t and A come from the run's own summary.
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dirs[k].join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(row[8], s["fragments"]["count"].to_string());
        assert_eq!(
            row[9],
            s["fragments"]["largest_remnant_fraction"].to_string()
        );
        assert!(s["fidelity_A"].as_f64().is_some(), "{s}");
        assert_eq!(row[10], s["fidelity_A"].to_string());
        assert_eq!(s["provenance"]["threads"], 1);
    }
    assert_eq!(
        results(&one.join("sweep.csv")),
        results(&two.join("sweep.csv")),
        "results must not depend on the pool size"
    );
    // Each combination alone, through `sinter run --set`, bit for bit.
    for (k, dir) in dirs.iter().enumerate() {
        let single = d.join(format!("single{k}"));
        let aim = format!("projectiles[0].aim={}", aims[k / 3]);
        let mu = format!("materials.glass.tangential.mu_s={}", mus[k % 3]);
        let o = sinter(
            &["run", "--quiet", "--set", &aim, "--set", &mu, "--out"],
            &[&single, &d.join("base.ron")],
        );
        assert!(o.status.success(), "{}", text(&o));
        let a = std::fs::read(single.join("particles.csv")).unwrap();
        assert_eq!(
            a,
            std::fs::read(dir.join("particles.csv")).unwrap(),
            "run {k}"
        );
        let other = two.join("runs").join(dir.file_name().unwrap());
        assert_eq!(
            a,
            std::fs::read(other.join("particles.csv")).unwrap(),
            "run {k}, 2 threads"
        );
    }

    // Rerun: nothing to do. A changed sweep in the same folder: refused, untouched.
    let o = sweep(&file, &one, "2");
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("0 run now, 6 skipped"), "{}", text(&o));
    let before = std::fs::read(one.join("sweep.csv")).unwrap();
    let t = std::fs::read_to_string(&file)
        .unwrap()
        .replace("0.2]", "0.25]");
    std::fs::write(&file, t).unwrap();
    let o = sweep(&file, &one, "2");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("holds the results of a different sweep"),
        "{}",
        text(&o)
    );
    assert_eq!(before, std::fs::read(one.join("sweep.csv")).unwrap());
    assert_eq!(run_dirs(&one).len(), 6);
    let _ = std::fs::remove_dir_all(&d);
}

fn mtime(p: &Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn a_killed_sweep_resumes_without_redoing_finished_runs() {
    let d = tmp("kill");
    // 8 runs of ~65 000 steps: about half a second each.
    write(&d, "base.ron", &base_scene("Time(1e-2)"));
    let file = write(
        &d,
        "kill.ron",
        r#"Sweep(
    base: "base.ron",
    params: Product([
        Param(path: "materials.glass.tangential.mu_s", values: [0.1, 0.2]),
        Param(path: "projectiles[0].aim", values: [(0.0, 0.0), (5e-4, 0.0), (0.0, 5e-4), (-5e-4, -5e-4)]),
    ]),
)"#,
    );
    let out = d.join("out");
    let mut child = Command::new(exe())
        .args(["sweep", "--quiet", "--threads", "2", "--out"])
        .arg(&out)
        .arg(&file)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let done = |out: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(out.join("runs"))
            .map(|r| {
                r.filter_map(|e| {
                    let p = e.ok()?.path().join("summary.json");
                    p.is_file().then_some(p)
                })
                .collect()
            })
            .unwrap_or_default()
    };
    let half_done = |out: &Path| {
        std::fs::read_dir(out.join("runs"))
            .is_ok_and(|mut r| r.any(|e| e.is_ok_and(|e| !e.path().join("summary.json").exists())))
    };
    // Kill with at least one run finished and one in flight.
    let t0 = Instant::now();
    while done(&out).is_empty() || !half_done(&out) {
        assert!(t0.elapsed() < Duration::from_secs(60), "no run finished");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let finished: BTreeMap<PathBuf, (Vec<u8>, SystemTime)> = done(&out)
        .into_iter()
        .map(|p| {
            let v = (std::fs::read(&p).unwrap(), mtime(&p));
            (p, v)
        })
        .collect();
    assert!(
        finished.len() < 8,
        "all runs finished before the kill; make them longer"
    );
    // A folder without summary.json is a killed run: mark it to see it cleared.
    let unfinished: Vec<PathBuf> = run_dirs(&out)
        .into_iter()
        .filter(|p| !p.join("summary.json").exists())
        .collect();
    assert!(!unfinished.is_empty());
    for p in &unfinished {
        std::fs::write(p.join("stale-marker"), "left by the killed sweep").unwrap();
    }

    let o = sweep(&file, &out, "2");
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!(
            "{} run now, {} skipped",
            8 - finished.len(),
            finished.len()
        )),
        "{}",
        text(&o)
    );
    for (p, (bytes, t)) in &finished {
        assert_eq!(
            &std::fs::read(p).unwrap(),
            bytes,
            "{} was redone",
            p.display()
        );
        assert_eq!(mtime(p), *t, "{} was rewritten", p.display());
    }
    for p in &unfinished {
        assert!(
            !p.join("stale-marker").exists(),
            "{} was not cleared",
            p.display()
        );
        assert!(p.join("summary.json").is_file());
    }
    let rows = csv(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 9);
    let idx: Vec<String> = rows[1..].iter().map(|r| r[0].clone()).collect();
    assert_eq!(idx, ["0", "1", "2", "3", "4", "5", "6", "7"]);
    assert!(rows[1..].iter().all(|r| r[4] == "completed"), "{rows:?}");

    // The same as an uninterrupted sweep, file by file.
    let clean = d.join("clean");
    let o = sweep(&file, &clean, "2");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        results(&out.join("sweep.csv")),
        results(&clean.join("sweep.csv"))
    );
    for dir in run_dirs(&clean) {
        let other = out.join("runs").join(dir.file_name().unwrap());
        for f in ["particles.csv", "bonds.csv", "fragments.csv"] {
            assert_eq!(
                std::fs::read(dir.join(f)).unwrap(),
                std::fs::read(other.join(f)).unwrap(),
                "{} {f}",
                dir.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_run_stopped_by_a_guard_is_recorded_and_the_sweep_goes_on() {
    let d = tmp("guard");
    write(&d, "base.ron", &base_scene("Steps(400)"));
    // A soft projectile contact overlaps past the stop guard.
    let file = write(
        &d,
        "guard.ron",
        r#"Sweep(base: "base.ron", params: Param(path: "pairs[0].normal.k_n", values: [3.5e6, 3.5e3, 4e6]))"#,
    );
    let out = d.join("out");
    let o = sweep(&file, &out, "2");
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let rows = csv(&out.join("sweep.csv"));
    let status: Vec<&str> = rows[1..].iter().map(|r| r[3].as_str()).collect();
    assert_eq!(status, ["completed", "stopped", "completed"]);
    assert!(
        rows[2][10].contains("numerical instability"),
        "{:?}",
        rows[2]
    );
    assert!(
        text(&o).contains("1 stopped on a numerical guard"),
        "{}",
        text(&o)
    );
    // A stopped run is a result: a rerun keeps it.
    let o = sweep(&file, &out, "2");
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("0 run now, 3 skipped"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_sweep_files_fail_with_located_errors_and_write_nothing() {
    let d = tmp("bad");
    write(&d, "base.ron", &base_scene("Steps(400)"));
    let cases: [(&str, &str, &[&str]); 9] = [
        (
            "unknown field",
            "Sweep(\n    base: \"base.ron\",\n    parms: Param(path: \"run.seed\", values: [1]),\n)",
            &["sweep.ron:3:5: `parms`", "expected one of"],
        ),
        (
            "no such map key",
            "Sweep(\n    base: \"base.ron\",\n    params: Product([\n        Param(path: \"run.seed\", values: [1, 2]),\n        Param(path: \"materials.steel.density\", values: [2500.0, 7800.0]),\n    ]),\n)",
            &["sweep.ron:5:21: `params[1].path`", "no key \"steel\""],
        ),
        (
            "misspelt field the loader would ignore",
            "Sweep(\n    base: \"base.ron\",\n    params: Param(path: \"materials.glass.tangential.mu_x\", values: [0.1, 0.2]),\n)",
            // The loader rejects the field, or where it does not, the sweep does.
            &["sweep.ron:3:25: `params.path`", "mu_x"],
        ),
        (
            "one bad value",
            "Sweep(\n    base: \"base.ron\",\n    params: Product([\n        Param(path: \"materials.glass.tangential.mu_s\", values: [0.1, 0.2]),\n        Param(path: \"materials.glass.density\", values: [2500.0, -1.0, 2400.0]),\n    ]),\n)",
            &[
                "sweep.ron:5:65: `params[1].values[1]`",
                "materials.glass.density=-1.0",
                "base.ron:4:28",
                "must be > 0",
            ],
        ),
        (
            "bad only in one combination",
            // A one-bead target is fine, and so is the off-centre aim, but not both.
            "Sweep(\n    base: \"base.ron\",\n    params: Product([\n        Param(path: \"bodies[0].source.counts\", values: [(3, 3, 2), (1, 1, 1)]),\n        Param(path: \"projectiles[0].aim\", values: [(0.0, 0.0), (4e-3, 0.0)]),\n    ]),\n)",
            &[
                "sweep.ron:5:64: `params[1].values[1]`",
                "run 3 (bodies[0].source.counts=(1, 1, 1), projectiles[0].aim=(4e-3, 0.0)) fails in this combination",
                "misses body",
            ],
        ),
        (
            "zipped lists of unequal length",
            "Sweep(\n    base: \"base.ron\",\n    params: List([\n        Param(path: \"materials.glass.rolling.mu_r\", values: [0.1, 0.2]),\n        Param(path: \"materials.glass.twisting.mu_t\", values: [0.02]),\n    ]),\n)",
            &[
                "sweep.ron:3:13: `params`",
                "params[0] has 2, params[1] has 1",
            ],
        ),
        (
            "a field varied twice",
            "Sweep(\n    base: \"base.ron\",\n    set: [\"run.seed=4\"],\n    params: Seeds(count: 3),\n)",
            &[
                "sweep.ron:4:13: `params.path`",
                "already given a value by `set[0]`",
            ],
        ),
        (
            "a bad fixed override",
            "Sweep(\n    base: \"base.ron\",\n    set: [\"run.seed=1\", \"run.sed=3\"],\n    params: Param(path: \"materials.glass.tangential.mu_s\", values: [0.1, 0.2]),\n)",
            &[
                "sweep.ron:3:25: `set[1]`",
                "run.sed=3",
                "Unexpected field named `sed`",
            ],
        ),
        (
            "missing base scene",
            "Sweep(\n    base: \"nowhere.ron\",\n    params: Seeds(count: 3),\n)",
            &["sweep.ron:2:11: `base`", "file not found"],
        ),
    ];
    for (what, body, wants) in cases {
        let file = write(&d, "sweep.ron", body);
        let out = d.join("out");
        let o = sweep(&file, &out, "2");
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {msg}");
        for w in wants {
            assert!(msg.contains(w), "{what}: expected {w:?} in:\n{msg}");
        }
        assert!(!msg.contains("panicked"), "{what}: {msg}");
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Four short runs (fragments and a largest-remnant fraction in each).
fn small_sweep(d: &Path) -> PathBuf {
    write(d, "base.ron", &base_scene("Steps(600)"));
    write(
        d,
        "small.ron",
        r#"Sweep(
    base: "base.ron",
    params: Param(path: "materials.glass.tangential.mu_s", values: [0.05, 0.1, 0.2, 0.3]),
)"#,
    )
}

/// [`small_sweep`] run once on 2 threads into `out`: (folder, sweep file, out).
fn small_sweep_run(tag: &str) -> (PathBuf, PathBuf, PathBuf) {
    let d = tmp(tag);
    let file = small_sweep(&d);
    let out = d.join("out");
    let o = sweep(&file, &out, "2");
    assert!(o.status.success(), "{}", text(&o));
    (d, file, out)
}

#[test]
fn a_resumed_sweep_keeps_every_digit_of_its_runs() {
    let (d, file, out) = small_sweep_run("digits");
    // Values whose decimal text the fast float parser reads 1 ulp off.
    let tricky = [
        "0.9555555555555557",
        "0.30000000000000004",
        "2.2250738585072014e-308",
    ];
    let dirs = run_dirs(&out);
    for (dir, v) in dirs.iter().zip(tricky) {
        let p = dir.join("summary.json");
        let t = std::fs::read_to_string(&p).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&t).unwrap();
        let old = doc["fragments"]["largest_remnant_fraction"].to_string();
        let t = t.replacen(
            &format!("\"largest_remnant_fraction\": {old}"),
            &format!("\"largest_remnant_fraction\": {v}"),
            1,
        );
        assert!(t.contains(v), "edit failed in {}", p.display());
        std::fs::write(&p, t).unwrap();
    }
    // Every run is skipped now, its numbers re-read from its summary.
    let o = sweep(&file, &out, "2");
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("4 skipped"), "{}", text(&o));
    let rows = csv(&out.join("sweep.csv"));
    let col = rows[0]
        .iter()
        .position(|h| h == "largest_remnant_fraction")
        .unwrap();
    for (row, v) in rows[1..].iter().zip(tricky) {
        assert_eq!(row[col], v, "sweep.csv changed the digits of {v}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A finished run's folder as a resume or `sinter run` finds it: the summary
/// (written last, after the one flush) whole, the manifest already listing
/// it at its length, and no temporary left.
#[test]
fn a_finished_run_folder_lists_its_summary_and_holds_no_temporaries() {
    let (d, _, out) = small_sweep_run("folder");
    let dirs = run_dirs(&out);
    assert_eq!(dirs.len(), 4);
    for dir in dirs {
        let summary = std::fs::read(dir.join("summary.json")).unwrap();
        let doc: serde_json::Value = serde_json::from_slice(&summary).unwrap();
        assert_eq!(doc["status"], "completed", "{}", dir.display());
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(m["state"], "finished", "{}", dir.display());
        assert_eq!(
            m["files"]["summary.json"].as_u64(),
            Some(summary.len() as u64),
            "{}",
            dir.display()
        );
        for e in std::fs::read_dir(&dir).unwrap() {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(
                !n.ends_with(".tmp") && !n.starts_with(".tmp-"),
                "{n} left in {}",
                dir.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn two_sweeps_can_share_one_output_folder() {
    let d = tmp("shared");
    let file = small_sweep(&d);
    let alone = d.join("alone");
    let o = sweep(&file, &alone, "1");
    assert!(o.status.success(), "{}", text(&o));
    let out = d.join("out");
    let start = || {
        Command::new(exe())
            .args(["sweep", "--quiet", "--threads", "1", "--out"])
            .arg(&out)
            .arg(&file)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(), start());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", text(&a));
    assert!(b.status.success(), "{}", text(&b));
    // Both end with the whole table, the same as one process alone.
    assert_eq!(
        results(&out.join("sweep.csv")),
        results(&alone.join("sweep.csv"))
    );
    // Each run ran once: its folder has one summary and nothing half-written.
    for dir in run_dirs(&out) {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["status"], "completed", "{}", dir.display());
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64;
    (m, var.sqrt())
}

#[test]
fn jitter_is_deterministic_with_the_requested_spread() {
    use sinter::tools::sweep::{Noise, jitter};
    let n = 20_000;
    let c = [1e-3, -2e-3];
    let s = [1e-9, 3e-9];
    for noise in [Noise::Uniform, Noise::Normal] {
        let a = jitter(&c, &s, noise, n, 7, 0);
        assert_eq!(a, jitter(&c, &s, noise, n, 7, 0), "same seed, same draws");
        assert_ne!(a, jitter(&c, &s, noise, n, 8, 0), "another seed");
        assert_ne!(a, jitter(&c, &s, noise, n, 7, 1), "another centre's stream");
        for k in 0..2 {
            let x: Vec<f64> = a.iter().map(|v| v[k]).collect();
            let (m, sd) = mean_std(&x);
            // Uniform on [c − s, c + s): σ = s/√3; normal: σ = s.
            let want = match noise {
                Noise::Uniform => s[k] / 3f64.sqrt(),
                Noise::Normal => s[k],
            };
            assert!(
                (sd / want - 1.0).abs() < 0.03,
                "{noise:?} σ = {sd:e}, want {want:e}"
            );
            assert!(
                (m - c[k]).abs() < 4.0 * want / (n as f64).sqrt(),
                "{noise:?} mean {m:e}"
            );
            if noise == Noise::Uniform {
                assert!(x.iter().all(|v| (v - c[k]).abs() <= s[k]));
                let (lo, hi) = x
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
                assert!(
                    lo < c[k] - 0.99 * s[k] && hi > c[k] + 0.99 * s[k],
                    "fills the interval"
                );
            }
        }
    }
    // Through a sweep file: the same runs every time, the centres reported.
    let d = tmp("jitter");
    write(&d, "base.ron", &base_scene("Steps(400)"));
    let sweep_text = r#"Sweep(
    base: "base.ron",
    params: Product([
        Jitter(path: "projectiles[0].aim", around: [(0.0, 0.0), (1e-3, 0.0)], scale: 1e-9,
               dist: Normal, count: 5, seed: 42),
        Param(path: "materials.glass.tangential.mu_s", values: [0.1, 0.2]),
    ]),
)"#;
    let file = write(&d, "jitter.ron", sweep_text);
    let a = sinter::tools::sweep::plan(&file).unwrap_or_else(|e| panic!("{e}"));
    let b = sinter::tools::sweep::plan(&file).unwrap();
    assert_eq!(a.runs.len(), 20);
    assert_eq!(a.hash, b.hash);
    let names: Vec<&str> = a.columns.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "projectiles[0].aim",
            "projectiles[0].aim:centre",
            "materials.glass.tangential.mu_s"
        ]
    );
    for (ra, rb) in a.runs.iter().zip(&b.runs) {
        assert_eq!(ra.sets, rb.sets);
    }
    for r in &a.runs {
        let v: Vec<f64> = r.values[0]
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(|x| x.trim().parse().unwrap())
            .collect();
        let centre = if r.index < 10 {
            [0.0, 0.0]
        } else {
            [1e-3, 0.0]
        };
        assert_eq!(
            r.values[1],
            if r.index < 10 {
                "(0.0, 0.0)"
            } else {
                "(1e-3, 0.0)"
            }
        );
        assert!(
            (v[0] - centre[0]).abs() < 6e-9 && (v[1] - centre[1]).abs() < 6e-9,
            "{v:?}"
        );
        assert!(v[0] != centre[0] && v[1] != centre[1], "{v:?}");
    }
    // Every generated value loads.
    a.validate().unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_example_is_the_paper_s_1008_runs_and_every_one_loads() {
    let p = sinter::tools::sweep::plan(&root().join("scenes/sweep_example.ron"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(p.runs.len(), 28 * 9 * 4);
    let first = &p.runs[0];
    assert_eq!(
        first.sets,
        [
            "projectiles[0].aim=(0.506856e-3, 3.54584e-3)",
            "materials.glass.tangential.mu_s=0.140",
            "materials.glass.rolling.mu_r=0.1",
            "materials.glass.twisting.mu_t=0.02",
        ]
    );
    let last = &p.runs[1007];
    assert_eq!(
        last.values,
        ["(-0.347942e-3, -4.32904e-3)", "0.148", "0.2", "0.02"]
    );
    assert!(p.experiment.as_ref().is_some_and(|e| e.is_file()));
    p.validate().unwrap_or_else(|e| panic!("{e}"));
}

/// Every sweep in docs/sweeps.md (a ```ron block starting `Sweep(`) expands
/// and loads against the shipped base scene.
#[test]
fn the_documented_sweeps_expand() {
    let doc = std::fs::read_to_string(root().join("docs/sweeps.md")).unwrap();
    let mut count = 0;
    for block in doc.split("```ron\n").skip(1) {
        let body = block.split("```").next().unwrap();
        let trimmed: String = body
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        if !trimmed.trim_start().starts_with("Sweep(") {
            continue;
        }
        count += 1;
        let p = sinter::tools::sweep::plan_str(&root().join("scenes/doc_example.ron"), body)
            .unwrap_or_else(|e| panic!("{e}\n{body}"));
        assert!(!p.runs.is_empty());
        p.validate().unwrap_or_else(|e| panic!("{e}\n{body}"));
    }
    assert!(count >= 3, "only {count} sweep examples found");
}

/// Every sweep shipped in `scenes/` plans, and every one of its runs loads
/// and validates — with the run counts docs/reproduction.md quotes.
#[test]
fn every_shipped_sweep_plans_and_every_run_loads() {
    let expected = [
        ("scenes/paper_sweep.ron", 1008),
        ("scenes/recalibrated_sweep.ron", 1008),
        ("scenes/mu_s_scan.ron", 224),
        ("scenes/stiffness_sweep.ron", 140),
        ("scenes/chaos_paper.ron", 50),
        ("scenes/chaos_recalibrated.ron", 50),
        ("scenes/aim_spread_recalibrated.ron", 400),
        ("scenes/impact56_scan.ron", 56),
        ("scenes/brazilian/brazilian_sweep.ron", 20),
        ("scenes/brazilian/brazilian_mu_s.ron", 4),
        ("scenes/sweep_example.ron", 1008),
        ("scenes/discrimination/aim_spread_finalists.ron", 200),
        ("scenes/discrimination/impact2_finalists.ron", 56),
        ("scenes/discrimination/brazilian_finalists.ron", 2),
        ("scenes/discrimination/impact1_bond_mu_fine.ron", 672),
        ("scenes/discrimination/brazilian_bond_mu.ron", 6),
        ("scenes/discrimination/impact1_bond_mu.ron", 504),
        ("scenes/gravity/spinup_sweep.ron", 3),
        ("scenes/gravity/spinup_friction.ron", 3),
        ("scenes/hopper_sweep.ron", 4),
        ("scenes/repose_sweep.ron", 9),
        ("scenes/drum_sweep.ron", 3),
        ("scenes/discrimination/brazilian_screen.ron", 15),
        ("scenes/discrimination/impact1_screen.ron", 3780),
        ("scenes/discrimination/impact1_recheck.ron", 252),
        ("scenes/discrimination/random_targets.ron", 840),
        ("scenes/discrimination/impact2.ron", 420),
        ("scenes/discrimination/brazilian_slow.ron", 2),
        ("scenes/discrimination/finalists_grid.ron", 3024),
        ("scenes/brazilian/brazilian_onset.ron", 8),
    ];
    let mut seen = 0;
    for entry in walk_ron(&root().join("scenes")) {
        let text = std::fs::read_to_string(&entry).unwrap();
        let root_node = sinter::scene::ron_cst::parse(&text).unwrap();
        let is_sweep = matches!(
            &root_node.kind,
            sinter::scene::ron_cst::NodeKind::Struct { name: Some(n), .. } if n == "Sweep"
        );
        if !is_sweep {
            continue;
        }
        let rel = entry
            .strip_prefix(root())
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let p = sinter::tools::sweep::plan(&entry).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let want = expected
            .iter()
            .find(|(n, _)| *n == rel)
            .unwrap_or_else(|| panic!("{rel}: a shipped sweep without an expected run count here"));
        assert_eq!(p.runs.len(), want.1, "{rel}");
        p.validate().unwrap_or_else(|e| panic!("{rel}: {e}"));
        seen += 1;
    }
    assert_eq!(
        seen,
        expected.len(),
        "a listed sweep is missing from scenes/"
    );
}

fn walk_ron(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk_ron(&p));
        } else if p.extension().is_some_and(|x| x == "ron") {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn a_sweep_run_keeps_its_final_state_unless_asked_for_more() {
    let d = tmp("keep");
    write(&d, "base.ron", &base_scene("Steps(120)"));
    let sweep_file = |keep: &str| {
        format!(
            r#"Sweep(base: "base.ron", {keep} set: ["run.output_interval=Steps(50)"],
                params: Param(path: "run.seed", values: [1]))"#
        )
    };
    let files = |out: &Path| -> Vec<bool> {
        let run = &run_dirs(out)[0];
        [
            "summary.json",
            "particles.csv",
            "bonds.csv",
            "fragments.csv",
            "bonds_broken.csv",
            "particles-000000.csv",
            "snapshots.csv",
            "energy.csv",
        ]
        .iter()
        .map(|f| run.join(f).is_file())
        .collect()
    };
    let t = |v: [u8; 8]| v.map(|b| b == 1).to_vec();
    // Default: the final state and what the reports read, no snapshots or log.
    let file = write(&d, "default.ron", &sweep_file(""));
    let o = sweep(&file, &d.join("default"), "1");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files(&d.join("default")), t([1, 1, 1, 1, 1, 0, 0, 0]));
    let file = write(&d, "snap.ron", &sweep_file("keep: Snapshots,"));
    let o = sweep(&file, &d.join("snap"), "1");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files(&d.join("snap")), t([1, 1, 1, 1, 1, 1, 1, 0]));
    // The command line asks for more than the file.
    let o = Command::new(exe())
        .args([
            "sweep",
            "--quiet",
            "--threads",
            "1",
            "--keep",
            "all",
            "--out",
        ])
        .arg(d.join("all"))
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files(&d.join("all")), t([1, 1, 1, 1, 1, 1, 1, 1]));
    // The same final state whatever is kept.
    for f in ["particles.csv", "bonds.csv", "fragments.csv"] {
        let a = std::fs::read(run_dirs(&d.join("default"))[0].join(f)).unwrap();
        let b = std::fs::read(run_dirs(&d.join("all"))[0].join(f)).unwrap();
        assert_eq!(a, b, "{f}");
    }
    // Only `all` books the energy ledger (energy.csv reads it), and the
    // ledger never moves a particle: the files above are the same bits.
    let summary = |dir: &str| -> serde_json::Value {
        let t = std::fs::read_to_string(run_dirs(&d.join(dir))[0].join("summary.json")).unwrap();
        serde_json::from_str(&t).unwrap()
    };
    let (lean, all) = (summary("default"), summary("all"));
    assert_eq!(lean["energy_ledger"], false);
    assert!(lean["energy"].is_null(), "{}", lean["energy"]);
    assert_eq!(all["energy_ledger"], true);
    assert!(
        all["energy"]["kinetic_translational"].as_f64().unwrap() > 0.0,
        "{}",
        all["energy"]
    );
    assert_eq!(lean["bonds"], all["bonds"]);
    // A bad level: located, valid ones named, nothing written.
    let file = write(&d, "bad.ron", &sweep_file("keep: Everything,"));
    let o = sweep(&file, &d.join("bad"), "1");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = text(&o);
    assert!(e.contains("bad.ron:1:") && e.contains("keep"), "{e}");
    assert!(
        e.contains("Final") && e.contains("Snapshots") && e.contains("All"),
        "{e}"
    );
    assert!(!d.join("bad").exists());
    let o = Command::new(exe())
        .args(["sweep", "--keep", "some", "--out"])
        .arg(d.join("bad"))
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("final, snapshots or all"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}
