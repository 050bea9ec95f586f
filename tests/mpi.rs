//! `sinter sweep --mpi` under a real `mpiexec -n 3` (feature `mpi`; run by
//! `.ci/mpi`). Rank 0 hands the runs to ranks 1 and 2; the table must be the
//! single-process sweep's, and a sweep killed mid-way resumes like any other.
#![cfg(feature = "mpi")]

mod sweep_util;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use sweep_util::*;

/// Debian's OpenMPI launcher, named in full: a PyPI mpich earlier on PATH
/// (bench/lammps/install.sh puts one there) would start every rank as a
/// world of one. SINTER_MPIEXEC overrides it.
fn mpiexec() -> Command {
    let exe = std::env::var("SINTER_MPIEXEC").unwrap_or_else(|_| "/usr/bin/mpiexec".into());
    let version = Command::new(&exe)
        .arg("--version")
        .output()
        .unwrap_or_else(|e| panic!("{exe}: {e} (install openmpi-bin, or run .ci/mpi)"));
    let mut c = Command::new(&exe);
    let says = String::from_utf8_lossy(&version.stdout);
    // OpenMPI 4's launcher calls itself "mpiexec (OpenRTE) 4.1.4", 5's "(Open MPI)".
    if says.contains("OpenRTE") || says.contains("Open MPI") {
        // Root in CI, and 3 ranks on a 2-core machine.
        c.args(["--allow-run-as-root", "--oversubscribe"]);
    }
    c.args(["-n", "3"]);
    c
}

fn mpi_sweep(file: &Path, out: &Path) -> Command {
    let mut c = mpiexec();
    c.arg(exe())
        .args(["sweep", "--quiet", "--mpi", "--out"])
        .arg(out)
        .arg(file)
        .stdin(Stdio::null());
    c
}

fn plain_sweep(file: &Path, out: &Path) -> Output {
    Command::new(exe())
        .args(["sweep", "--quiet", "--threads", "2", "--out"])
        .arg(out)
        .arg(file)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// The runs each worker rank ran, from rank 0's closing lines.
fn per_rank(o: &Output) -> Vec<usize> {
    let t = text(o);
    let line = t
        .lines()
        .find(|l| l.starts_with("runs run per worker rank:"))
        .unwrap_or_else(|| panic!("no per-rank line: {t}"));
    line.split(", ")
        .map(|p| p.rsplit(' ').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn three_ranks_give_the_single_process_table() {
    let d = tmp("mpi-three");
    let file = six_run_sweep(&d, "Steps(600)");
    let alone = d.join("alone");
    let o = plain_sweep(&file, &alone);
    assert!(o.status.success(), "{}", text(&o));
    let out = d.join("out");
    let o = mpi_sweep(&file, &out).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("over 3 MPI ranks: 6 runs: 6 run now"),
        "{}",
        text(&o)
    );
    let counts = per_rank(&o);
    assert_eq!(counts.len(), 2, "{}", text(&o));
    assert_eq!(counts.iter().sum::<usize>(), 6, "{}", text(&o));
    assert_eq!(
        results(&out.join("sweep.csv")),
        results(&alone.join("sweep.csv"))
    );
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
    // A bad sweep stops every rank with rank 0's located error, nothing written.
    std::fs::write(
        d.join("bad.ron"),
        "Sweep(base: \"base.ron\", parms: Seeds(count: 2))",
    )
    .unwrap();
    let bad_out = d.join("bad-out");
    let o = mpi_sweep(&d.join("bad.ron"), &bad_out).output().unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("bad.ron:1:"), "{}", text(&o));
    assert!(!bad_out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

fn summaries(out: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(out.join("runs"))
        .map(|r| {
            r.filter_map(|e| {
                let p = e.ok()?.path().join("summary.json");
                p.is_file().then_some(p)
            })
            .collect()
        })
        .unwrap_or_default()
}

/// (pid, parent pid, state) of every process, from /proc.
fn processes() -> Vec<(u32, u32, char)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // After the command name's closing parenthesis: state, then ppid.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r.trim()) else {
            continue;
        };
        let mut f = rest.split_whitespace();
        let state = f.next().and_then(|s| s.chars().next()).unwrap_or('?');
        if let Some(ppid) = f.next().and_then(|p| p.parse().ok()) {
            v.push((pid, ppid, state));
        }
    }
    v
}

fn descendants(root: u32) -> Vec<u32> {
    let all = processes();
    let mut out = Vec::new();
    let mut frontier = vec![root];
    while let Some(p) = frontier.pop() {
        for &(c, pp, _) in &all {
            if pp == p {
                out.push(c);
                frontier.push(c);
            }
        }
    }
    out
}

fn alive(pid: u32) -> bool {
    processes()
        .iter()
        .any(|&(p, _, st)| p == pid && st != 'Z' && st != 'X')
}

#[test]
fn a_killed_mpi_sweep_resumes() {
    let d = tmp("mpi-kill");
    // Six runs of about half a second each on two worker ranks.
    let file = six_run_sweep(&d, "Time(1e-2)");
    let out = d.join("out");
    let mut child = mpi_sweep(&file, &out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while summaries(&out).is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no run finished");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(Duration::from_millis(5));
    }
    // The launcher and every rank at once, as a batch system's kill does.
    // OpenMPI puts each rank in a process group of its own, so they are
    // found as the launcher's descendants rather than by group.
    let ranks = descendants(child.id());
    assert!(!ranks.is_empty(), "no rank processes under mpiexec");
    for pid in ranks.iter().copied().chain([child.id()]) {
        // SAFETY: kill(2) on processes this test started; no memory is touched.
        unsafe {
            libc::kill(pid as i32, libc::SIGKILL);
        }
    }
    child.wait().unwrap();
    // The ranks are not this process's children: wait until they are gone
    // (or zombies), so that none finishes a run after the snapshot below.
    let t1 = Instant::now();
    while ranks.iter().any(|&p| alive(p)) {
        assert!(
            t1.elapsed() < Duration::from_secs(30),
            "ranks survived SIGKILL"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let kept: Vec<(PathBuf, Vec<u8>)> = summaries(&out)
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    assert!(
        kept.len() < 6,
        "every run finished before the kill; make them longer"
    );

    let o = mpi_sweep(&file, &out).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!(
            "{} run now, {} skipped",
            6 - kept.len(),
            kept.len()
        )),
        "{}",
        text(&o)
    );
    for (p, b) in &kept {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} was redone", p.display());
    }
    let alone = d.join("alone");
    let o = plain_sweep(&file, &alone);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        results(&out.join("sweep.csv")),
        results(&alone.join("sweep.csv"))
    );
    let _ = std::fs::remove_dir_all(&d);
}
