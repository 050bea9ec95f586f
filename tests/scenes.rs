//! Every shipped scene passes `sinter check` and runs a short stretch.

use std::path::Path;
use std::process::Command;

/// Scene files: RON files whose top-level value is not a named non-scene
/// document (`Body(..)`, `Sweep(..)`, `Recipe(..)`).
fn scene_files() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = walk(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .as_path(),
    )
    .into_iter()
    .filter(|p| p.extension().is_some_and(|e| e == "ron"))
    .filter(|p| {
        let text = std::fs::read_to_string(p).unwrap();
        let root = sinter::scene::ron_cst::parse(&text).unwrap();
        match &root.kind {
            sinter::scene::ron_cst::NodeKind::Struct { name: Some(n), .. }
            | sinter::scene::ron_cst::NodeKind::Tuple { name: Some(n), .. } => n == "Scene",
            _ => true,
        }
    })
    .collect();
    v.sort();
    v
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn every_scene_passes_check() {
    let files = scene_files();
    assert!(!files.is_empty());
    for f in files {
        let out = Command::new(env!("CARGO_BIN_EXE_sinter"))
            .arg("check")
            .arg(&f)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "sinter check {} failed:\n{}{}",
            f.display(),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("schedule: drift"), "{text}");
    }
}

#[test]
fn every_scene_runs_a_short_stretch() {
    for f in scene_files() {
        let loaded = sinter::scene::load(&f, &[]).unwrap_or_else(|e| panic!("{e}"));
        let mut s = sinter::engine::sim::Simulation::new(
            loaded,
            &sinter::engine::sim::RunOptions::default(),
        )
        .unwrap();
        s.prime().unwrap();
        for _ in 0..200.min(s.end_step) {
            s.step().unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        }
    }
}
