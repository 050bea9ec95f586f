//! The run directory: nothing lost, nothing mixed. Resuming a checkpoint of
//! the last step keeps the results; damaged, edited, stale or foreign
//! checkpoints are refused before anything is touched; two runs cannot write
//! one directory; a rerun cleans what the previous run of its scene left;
//! scene output names stay inside the directory; I/O errors name their file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("run_dir-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sinter(args: &[&dyn AsRef<std::ffi::OsStr>], cwd: &Path) -> Output {
    let mut c = Command::new(exe());
    for a in args {
        c.arg(a);
    }
    c.current_dir(cwd).stdin(Stdio::null()).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\n{}",
        o.status.code(),
        stderr(o)
    );
}

fn refused(o: &Output, code: i32, words: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for w in words {
        assert!(e.contains(w), "stderr must mention {w:?}:\n{e}");
    }
}

/// A bonded block hit by a projectile, on a floor, labelling fragments:
/// every kind of output and state.
fn block_scene(steps: u64, checkpoint: u64, snapshots: u64) -> String {
    format!(
        r#"(
    run: (duration: Steps({steps}), dt: Auto(steps_per_collision: 50), output_interval: Steps({snapshots}),
          log_interval: Steps(50), checkpoint_every: Steps({checkpoint})),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.14, c_t: 1.3)),
        "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),
    }},
    pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4))],
    effects: [Contact, WallContact, Cohesion, Gravity(g: (0.0, 0.0, -9.81)), FragmentLabel()],
    bodies: [(name: "block", material: "glass", contract: 0.1, bonds: (youngs: Fixed(4e6)),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 2.4e-3), counts: (4, 3, 2)))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    projectiles: [(material: "hard", radius: 1.535e-3, speed: 60.0, target: "block", aim: (1e-3, -2e-3))],
)"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Outputs that describe results (not timings or the manifest's state).
fn results(dir: &Path) -> Vec<(String, Vec<u8>)> {
    files(dir)
        .into_iter()
        .filter(|(n, _)| n.ends_with(".csv"))
        .collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn resuming_a_checkpoint_of_the_last_step_keeps_every_result() {
    let d = tmp("last");
    // Checkpoints at 300 and 600; 600 is the last step.
    let scene = write(&d, "scene.ron", &block_scene(600, 300, 200));
    let out = d.join("out");
    ok(&sinter(&[&"run", &"--quiet", &"--out", &out, &scene], &d));
    let before = results(&out);
    let s0 = summary(&out);
    assert!(s0["particles"].as_u64().unwrap() > 20);
    ok(&sinter(
        &[&"resume", &"--quiet", &out.join("checkpoint.bin")],
        &d,
    ));
    let after = results(&out);
    assert_eq!(
        before.iter().map(|f| &f.0).collect::<Vec<_>>(),
        after.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, a), (_, b)) in before.iter().zip(&after) {
        assert!(a == b, "{name} changed on resuming the final checkpoint");
    }
    let s1 = summary(&out);
    assert_eq!(s1["status"], "completed");
    assert_eq!(s1["particles"], s0["particles"]);
    assert_eq!(s1["fragments"], s0["fragments"]);
    assert_eq!(s1["bonds"], s0["bonds"]);
    assert_eq!(s1["steps"], 600);
    let _ = std::fs::remove_dir_all(&d);
}

/// Runs the block scene to its end with checkpoints; returns (dir, checkpoint).
fn checkpointed_run(d: &Path, tag: &str, steps: u64) -> (PathBuf, PathBuf) {
    let scene = write(d, &format!("{tag}.ron"), &block_scene(steps, 400, 200));
    let out = d.join(tag);
    ok(&sinter(&[&"run", &"--quiet", &"--out", &out, &scene], d));
    (out.clone(), out.join("checkpoint.bin"))
}

#[test]
fn damaged_or_edited_checkpoints_are_refused_and_nothing_changes() {
    let d = tmp("flip");
    let (out, cp) = checkpointed_run(&d, "a", 800);
    let good = std::fs::read(&cp).unwrap();
    let before = files(&out);
    // Single-bit flips spread over the whole file, header to checksum.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for k in 0..60 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let at = if k < 4 {
            k * 3
        } else {
            (state as usize) % good.len()
        };
        let mut bad = good.clone();
        bad[at] ^= 1 << (state % 8);
        std::fs::write(&cp, &bad).unwrap();
        let o = sinter(&[&"resume", &"--quiet", &cp], &d);
        assert_eq!(
            o.status.code(),
            Some(2),
            "a flip of byte {at} resumed:\n{}",
            stderr(&o)
        );
        assert!(stderr(&o).contains("checkpoint"), "{}", stderr(&o));
    }
    // An edit of the embedded scene, with the checksum fixed up: the scene hash catches it.
    let mut c = sinter::engine::checkpoint::decode(&cp, &good).unwrap();
    c.scene_text = c.scene_text.replace("mu_s: 0.14", "mu_s: 0.41");
    std::fs::write(&cp, sinter::engine::checkpoint::encode(&c)).unwrap();
    refused(
        &sinter(&[&"resume", &"--quiet", &cp], &d),
        2,
        &["scene text", "edited"],
    );
    // Nothing in the directory was touched by any refused resume.
    std::fs::write(&cp, &good).unwrap();
    assert!(
        files(&out) == before,
        "a refused resume changed the outputs"
    );
    ok(&sinter(&[&"resume", &"--quiet", &cp], &d));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_foreign_or_stale_checkpoint_is_refused_before_anything_is_written() {
    let d = tmp("foreign");
    let (a, cp_a) = checkpointed_run(&d, "a", 800);
    let (b, _) = checkpointed_run(&d, "b", 1200);
    // A's checkpoint into B's directory: another run's manifest.
    let before = files(&b);
    refused(
        &sinter(&[&"resume", &"--quiet", &"--out", &b, &cp_a], &d),
        2,
        &["belongs to run", "mix two runs"],
    );
    assert!(files(&b) == before, "B's directory changed");
    // A streamed file cut short after the checkpoint (or rewritten by another run).
    let energy = std::fs::read(a.join("energy.csv")).unwrap();
    std::fs::write(a.join("energy.csv"), &energy[..200]).unwrap();
    refused(
        &sinter(&[&"resume", &"--quiet", &cp_a], &d),
        2,
        &["energy.csv", "does not begin with"],
    );
    assert_eq!(
        std::fs::read(a.join("energy.csv")).unwrap(),
        &energy[..200],
        "no padding, no rows added"
    );
    // No manifest at all: not this run's directory.
    let c = d.join("empty");
    std::fs::create_dir_all(&c).unwrap();
    refused(
        &sinter(&[&"resume", &"--quiet", &"--out", &c, &cp_a], &d),
        2,
        &["manifest.json"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn two_runs_cannot_share_an_output_directory() {
    let d = tmp("lock");
    let scene = write(&d, "long.ron", &block_scene(400_000, 1_000_000, 1_000_000));
    let out = d.join("out");
    let mut first = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&scene)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.join("energy.csv").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the first run never started"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let energy = std::fs::read(out.join("manifest.json")).unwrap();
    let second = sinter(&[&"run", &"--quiet", &"--out", &out, &scene], &d);
    let _ = first.kill();
    let _ = first.wait();
    refused(&second, 2, &["another sinter process", ".sinter.lock"]);
    assert_eq!(
        std::fs::read(out.join("manifest.json")).unwrap(),
        energy,
        "the refused run wrote into the directory"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_rerun_cleans_its_own_stale_files_and_refuses_another_scene_s_directory() {
    let d = tmp("stale");
    let long = write(&d, "scene.ron", &block_scene(1000, 100_000, 100));
    let out = d.join("out");
    ok(&sinter(&[&"run", &"--quiet", &"--out", &out, &long], &d));
    assert!(out.join("particles-000010.csv").is_file());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    // The same scene file, shorter: snapshots 4..=10 of the first run go.
    write(&d, "scene.ron", &block_scene(300, 100_000, 100));
    ok(&sinter(&[&"run", &"--quiet", &"--out", &out, &long], &d));
    for k in 0..=3 {
        assert!(out.join(format!("particles-{k:06}.csv")).is_file(), "{k}");
    }
    for k in 4..=10 {
        assert!(
            !out.join(format!("particles-{k:06}.csv")).exists(),
            "stale snapshot {k} left behind"
        );
    }
    assert!(
        out.join("notes.txt").is_file(),
        "a file of no run was removed"
    );
    // Another scene file into this directory: refused, nothing changed.
    let other = write(&d, "other.ron", &block_scene(300, 100_000, 100));
    let before = files(&out);
    refused(
        &sinter(&[&"run", &"--quiet", &"--out", &out, &other], &d),
        2,
        &["another scene", "scene.ron", "manifest.json"],
    );
    assert!(files(&out) == before);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_path_the_run_cannot_write_is_an_io_error_naming_it() {
    let d = tmp("isdir");
    let scene = write(&d, "scene.ron", &block_scene(600, 100_000, 100));
    let out = d.join("out");
    std::fs::create_dir_all(out.join("particles-000003.csv")).unwrap();
    let o = sinter(&[&"run", &"--quiet", &"--out", &out, &scene], &d);
    refused(&o, 4, &["particles-000003.csv"]);
    assert!(
        !stderr(&o).contains("error: Is a directory"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn scene_output_names_stay_inside_the_run_directory() {
    let d = tmp("names");
    let scene = root().join("scenes/two_beads.ron");
    for (name, words) in [
        ("\"../../x.body.ron\"", &["output.body_file", "inside"][..]),
        ("\"/tmp/x.body.ron\"", &["output.body_file", "absolute"][..]),
        ("\"particles.csv\"", &["output.body_file", "overwrite"][..]),
        ("\"summary.json\"", &["output.body_file", "overwrite"][..]),
    ] {
        let out = d.join("out");
        let o = sinter(
            &[
                &"run",
                &"--quiet",
                &"--out",
                &out,
                &scene,
                &"--set",
                &format!("output.body_file={name}"),
            ],
            &d,
        );
        refused(&o, 2, words);
        assert!(!out.exists(), "{name}: output written");
    }
    // Inside is fine, sub-folders included.
    let out = d.join("ok");
    ok(&sinter(
        &[
            &"run",
            &"--quiet",
            &"--out",
            &out,
            &scene,
            &"--set",
            &"output.body_file=\"bodies/pair.body.ron\"",
        ],
        &d,
    ));
    assert!(out.join("bodies/pair.body.ron").is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn resume_works_from_any_working_directory() {
    let d = tmp("cwd");
    // The scene loads a body file and an experiment next to it, by relative names.
    let sdir = d.join("scenes");
    std::fs::create_dir_all(&sdir).unwrap();
    std::fs::copy(
        root().join("scenes/target/target.body.ron"),
        sdir.join("target.body.ron"),
    )
    .unwrap();
    std::fs::copy(
        root().join("data/experiment1_fragments.csv"),
        sdir.join("exp.csv"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root().join("scenes/impact78.ron"))
        .unwrap()
        .replace("target/target.body.ron", "target.body.ron")
        .replace("../data/experiment1_fragments.csv", "exp.csv");
    std::fs::write(sdir.join("impact.ron"), text).unwrap();
    let out = d.join("out");
    // Started from `d` with relative paths; the last checkpoint is the last step.
    ok(&sinter(
        &[
            &"run",
            &"--quiet",
            &"--out",
            &"out",
            &"scenes/impact.ron",
            &"--set",
            &"run.duration=Steps(1000)",
            &"--set",
            &"run.checkpoint_every=Steps(500)",
        ],
        &d,
    ));
    let before = results(&out);
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    ok(&sinter(
        &[&"resume", &"--quiet", &out.join("checkpoint.bin")],
        &elsewhere,
    ));
    assert!(results(&out) == before);
    assert!(summary(&out)["fidelity_A"].is_number());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_wall_is_named_in_the_summary_not_shown_as_a_huge_id() {
    let d = tmp("wall");
    let scene = write(
        &d,
        "drop.ron",
        r#"(
    run: (duration: Steps(3000), dt: Auto(steps_per_collision: 50)),
    materials: { "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16)) },
    effects: [WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [(name: "bead", material: "glass", source: Spheres([
        (position: (0.0, 0.0, 2.5e-3), radius: 2.4e-3, velocity: (0.0, 0.0, -0.5)),
    ]))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
)"#,
    );
    let out = d.join("out");
    let o = sinter(&[&"run", &"--out", &out, &scene], &d);
    ok(&o);
    let s = summary(&out);
    let pair = &s["guards"]["max_overlap_pair"];
    assert_eq!(pair[0], 0, "{pair}");
    assert_eq!(pair[1], "wall \"floor\"", "{pair}");
    assert_eq!(
        s["guards"]["max_overlap_between"],
        "particle 0 and wall \"floor\""
    );
    assert!(
        !stderr(&o).contains("18446744073709551615"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_final_line_reports_overlap_events_and_an_early_stop() {
    let d = tmp("final");
    let scene = root().join("scenes/impact78.ron");
    let out = d.join("out");
    let o = sinter(&[&"run", &"--out", &out, &scene], &d);
    ok(&o);
    let e = stderr(&o);
    let line = e.lines().last().unwrap_or("");
    assert!(line.contains("severe-overlap events"), "{e}");
    // The rate reads like "44.7k steps/s": three digits and a prefix, no grouping commas.
    let rate = line
        .split(" steps/s")
        .next()
        .and_then(|h| h.rsplit('(').next())
        .unwrap_or("");
    assert!(
        !rate.is_empty()
            && rate
                .trim_end_matches(['k', 'M', 'G'])
                .parse::<f64>()
                .is_ok()
            && rate.trim_end_matches(['k', 'M', 'G']).len() <= 4,
        "rate {rate:?} in: {line}"
    );
    let s = summary(&out);
    if s["stopped_early_by"].is_string() {
        assert!(line.contains("ended early by run.stop_when"), "{e}");
    } else {
        panic!(
            "impact78 should end on its stop rule: {}",
            s["stopped_early_by"]
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_file_size_limit_is_an_io_error_naming_the_file() {
    if !Path::new("/bin/sh").exists() {
        return;
    }
    let d = tmp("fsize");
    let scene = write(&d, "scene.ron", &block_scene(4000, 100_000, 10));
    let out = d.join("out");
    // 64 blocks of 1 KiB: the snapshots outgrow it within the run.
    let o = Command::new("/bin/sh")
        .arg("-c")
        .arg("ulimit -f 64 && exec \"$0\" \"$@\"")
        .arg(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&scene)
        .current_dir(&d)
        .output()
        .unwrap();
    refused(&o, 4, &["size limit", "ulimit -f"]);
    assert!(
        stderr(&o).contains(&out.display().to_string()),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_unwritable_output_directory_is_named_before_the_run() {
    let d = tmp("ro");
    let ro = d.join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).unwrap();
    // Root writes anywhere; a read-only file system would be needed then.
    let probe = ro.join("probe");
    let writable = std::fs::write(&probe, "x").is_ok();
    let _ = std::fs::remove_file(&probe);
    let target = if writable {
        PathBuf::from("/proc/sinter-test-out")
    } else {
        ro.join("out")
    };
    let o = sinter(
        &[
            &"run",
            &"--quiet",
            &"--out",
            &target,
            &root().join("scenes/two_beads.ron"),
        ],
        &d,
    );
    refused(&o, 4, &["cannot write into the output directory"]);
    assert!(!stderr(&o).contains("summary.json"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// A finished run's directory is what its manifest says, with no
/// temporaries, and the summary is the last file named: the final outputs
/// skip their own flushes and one flush before the summary stands for them,
/// which is only sound if nothing is written after it.
#[test]
fn a_finished_run_names_its_summary_last_and_its_manifest_lists_every_file() {
    let d = tmp("last-named");
    let scene = write(&d, "scene.ron", &block_scene(400, 200, 100));
    let out = d.join("out");
    ok(&sinter(&[&"run", &"--quiet", &"--out", &out, &scene], &d));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["state"], "completed");
    let listed = m["files"].as_object().unwrap();
    for (name, len) in listed {
        let meta = std::fs::metadata(out.join(name))
            .unwrap_or_else(|e| panic!("the manifest lists {name}, which is not there: {e}"));
        assert_eq!(Some(meta.len()), len.as_u64(), "{name}'s length");
    }
    let summary_time = std::fs::metadata(out.join("summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    let mut seen = 0;
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name == ".sinter.lock" || !e.file_type().unwrap().is_file() {
            continue;
        }
        assert!(!name.starts_with('.'), "a temporary is left: {name}");
        if name != "manifest.json" {
            assert!(listed.contains_key(&name), "{name} is not in the manifest");
            seen += 1;
        }
        let t = e.metadata().unwrap().modified().unwrap();
        assert!(t <= summary_time, "{name} was written after summary.json");
    }
    assert!(seen >= 8, "only {seen} files");
    let _ = std::fs::remove_dir_all(&d);
}
