//! `sinter sweep --shard K/N`: job-array tasks that split one sweep between
//! them, run at the same time into one output folder, and leave it for a
//! plain sweep to find finished, with the single-process table.

mod sweep_util;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use sweep_util::*;

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(exe())
        .args(["sweep", "--quiet", "--threads", "1", "--out"])
        .arg(out)
        .args(extra)
        .arg(file)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn two_shards_at_once_then_a_plain_sweep_give_the_single_process_table() {
    let d = tmp("shard-pair");
    let file = six_run_sweep(&d, "Steps(1500)");
    let alone = d.join("alone");
    let o = sweep(&file, &alone, &[]);
    assert!(o.status.success(), "{}", text(&o));

    let out = d.join("out");
    let start = |shard: &str| {
        Command::new(exe())
            .args([
                "sweep",
                "--quiet",
                "--threads",
                "1",
                "--shard",
                shard,
                "--out",
            ])
            .arg(&out)
            .arg(&file)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start("1/2"), start("2/2"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", text(&a));
    assert!(b.status.success(), "{}", text(&b));
    // Each shard ran its own three runs and nothing else.
    for o in [&a, &b] {
        assert!(
            text(o).contains("3 runs: 3 run now, 0 skipped"),
            "{}",
            text(o)
        );
    }
    assert!(
        !out.join("sweep.csv").exists(),
        "a shard wrote the sweep's own table"
    );
    let full = results(&alone.join("sweep.csv"));
    for (k, want) in [(1, ["0", "2", "4"]), (2, ["1", "3", "5"])] {
        let t = results(&out.join(format!("sweep.shard-{k}-of-2.csv")));
        assert_eq!(t[0], full[0], "shard {k} header");
        let idx: Vec<&str> = t[1..].iter().map(|r| r[0].as_str()).collect();
        assert_eq!(idx, want, "shard {k} rows");
        for row in &t[1..] {
            let i: usize = row[0].parse().unwrap();
            assert_eq!(row, &full[i + 1], "shard {k} run {i}");
        }
    }
    for dir in run_dirs(&out) {
        assert!(dir.join("summary.json").is_file(), "{}", dir.display());
    }

    // Afterwards a plain sweep finds every run finished and writes the table.
    let o = sweep(&file, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("6 runs: 0 run now, 6 skipped"),
        "{}",
        text(&o)
    );
    assert_eq!(results(&out.join("sweep.csv")), full);
    // The same outputs, byte for byte, as the single-process sweep's.
    for dir in run_dirs(&alone) {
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
fn a_shard_resumes_its_own_runs_only() {
    let d = tmp("shard-resume");
    let file = six_run_sweep(&d, "Steps(300)");
    let out = d.join("out");
    let o = sweep(&file, &out, &["--shard", "3/3"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("2 runs: 2 run now, 0 skipped"),
        "{}",
        text(&o)
    );
    let names: Vec<String> = run_dirs(&out)
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy()[..4].to_string())
        .collect();
    assert_eq!(names, ["0002", "0005"]);
    // Again: both found finished; shard 1 of 3 then runs only its own.
    let o = sweep(&file, &out, &["--shard", "3/3"]);
    assert!(
        text(&o).contains("2 runs: 0 run now, 2 skipped"),
        "{}",
        text(&o)
    );
    let o = sweep(&file, &out, &["--shard", "1/3"]);
    assert!(
        text(&o).contains("2 runs: 2 run now, 0 skipped"),
        "{}",
        text(&o)
    );
    // The plain sweep runs the remaining shard's two.
    let o = sweep(&file, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("6 runs: 2 run now, 4 skipped"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn more_shards_than_runs_leaves_the_extra_tasks_nothing_to_do() {
    let d = tmp("shard-empty");
    let file = six_run_sweep(&d, "Steps(300)");
    let out = d.join("out");
    let o = sweep(&file, &out, &["--shard", "8/8"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("holds no runs"), "{}", text(&o));
    let t = table(&out.join("sweep.shard-8-of-8.csv"));
    assert_eq!(t.len(), 1, "only the header: {t:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_shards_are_refused_before_anything_is_written() {
    let d = tmp("shard-bad");
    let file = six_run_sweep(&d, "Steps(300)");
    let out = d.join("out");
    for (bad, says) in [
        ("0/4", "K must be between 1 and N = 4"),
        ("5/4", "K must be between 1 and N = 4"),
        ("1/0", "must be at least 1"),
        ("two/4", "is not of the form K/N"),
        ("3", "is not of the form K/N"),
        ("-1/4", "is not of the form K/N"),
    ] {
        let o = sweep(&file, &out, &["--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", text(&o));
        assert!(text(&o).contains(says), "{bad}: {}", text(&o));
        assert!(text(&o).contains("--shard"), "{bad}: {}", text(&o));
        assert!(!out.exists(), "{bad}: wrote {}", out.display());
    }
    let o = sweep(&file, &out, &["--shard", "1/2", "--mpi"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cannot be combined"), "{}", text(&o));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Without the feature, `--mpi` says how to get it (exit 2, nothing written).
#[cfg(not(feature = "mpi"))]
#[test]
fn mpi_without_the_feature_says_how_to_build_it() {
    let d = tmp("shard-nompi");
    let file = six_run_sweep(&d, "Steps(300)");
    let out = d.join("out");
    let o = Command::new(exe())
        .args(["sweep", "--quiet", "--mpi", "--out"])
        .arg(&out)
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--features mpi"), "{}", text(&o));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Two shards started at once each probe `--out` for writability while the
/// other may be setting it up; the one setting up saw the other's probe
/// file and refused the folder as "not empty" (a race the pair test above
/// met about one run in ten). A probe is not content; a stranger's file is.
#[test]
fn another_process_write_probe_does_not_make_out_foreign() {
    let d = tmp("shard-probe");
    let file = six_run_sweep(&d, "Steps(300)");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // Not a number after the prefix: the probe of the sinter spawned here
    // (named by its pid) must not collide with it.
    std::fs::write(
        out.join(format!("{}other", sinter::io::paths::WRITE_PROBE)),
        b"",
    )
    .unwrap();
    let o = sweep(&file, &out, &["--shard", "1/2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("sweep.json").is_file());

    let stranger = d.join("stranger");
    std::fs::create_dir_all(&stranger).unwrap();
    std::fs::write(stranger.join("notes.txt"), b"mine").unwrap();
    let o = sweep(&file, &stranger, &["--shard", "1/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("holds no sweep.json"), "{}", text(&o));
    assert!(!stranger.join("sweep.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}
