//! Helpers shared by the sweep tests that run several processes on one
//! output folder (tests/shard.rs, tests/mpi.rs).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

pub fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

/// A fresh scratch folder per test.
pub fn tmp(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A bonded 3 × 3 × 2 block hit by a bead: fragments in every summary.
pub fn base_scene(duration: &str) -> String {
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

/// Six runs (3 friction values × 2 impact points) of the block, `duration` each.
pub fn six_run_sweep(d: &Path, duration: &str) -> PathBuf {
    std::fs::write(d.join("base.ron"), base_scene(duration)).unwrap();
    let p = d.join("six.ron");
    std::fs::write(
        &p,
        r#"Sweep(
    base: "base.ron",
    params: Product([
        Param(path: "materials.glass.tangential.mu_s", values: [0.05, 0.1, 0.2]),
        Param(path: "projectiles[0].aim", values: [(0.0, 0.0), (5e-4, 0.0)]),
    ]),
)"#,
    )
    .unwrap();
    p
}

pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A results table as rows of fields, the header first.
pub fn table(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    r.records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect()
}

/// A table without its wall-time column (the one thing allowed to differ).
pub fn results(path: &Path) -> Vec<Vec<String>> {
    let rows = table(path);
    let wall = rows[0].iter().position(|h| h == "wall_seconds").unwrap();
    rows.into_iter()
        .map(|mut r| {
            r.remove(wall);
            r
        })
        .collect()
}

/// The run folders under OUT/runs, sorted.
pub fn run_dirs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}
