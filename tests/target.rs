//! The 90-bead target: the recipe builds, the result is physically sound,
//! it sits at equilibrium, and the shipped copies load (docs/target.md).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use sinter::engine::sim::{RunOptions, Simulation};
use sinter::tools::build_target::{BuildReport, TargetProperties};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One build shared by the tests of this file (tests run in parallel; the
/// build takes a few seconds and is deterministic, so once is enough).
fn built() -> &'static (BuildReport, PathBuf) {
    static BUILD: OnceLock<(BuildReport, PathBuf)> = OnceLock::new();
    BUILD.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("target_build");
        let _ = std::fs::remove_dir_all(&out);
        let t0 = std::time::Instant::now();
        let report = sinter::tools::build_target::build(
            &root().join("scenes/target/recipe.ron"),
            &out,
            true,
        )
        .unwrap_or_else(|e| panic!("the recipe does not build:\n{e}"));
        let secs = t0.elapsed().as_secs_f64();
        assert!(
            secs < 60.0,
            "the build took {secs:.1} s; keep it well under a minute"
        );
        (report, out)
    })
}

fn target(file: &str) -> &'static TargetProperties {
    let (rep, _) = built();
    &rep.targets
        .iter()
        .find(|t| t.file == file)
        .unwrap_or_else(|| {
            panic!(
                "no {file} among {:?}",
                rep.targets.iter().map(|t| &t.file).collect::<Vec<_>>()
            )
        })
        .properties
}

#[test]
fn the_recipe_builds_both_variants_and_reports_them() {
    let (rep, out) = built();
    assert_eq!(rep.stages.len(), 6);
    assert_eq!(rep.targets.len(), 2);
    for f in [
        "target.body.ron",
        "target_stress.body.ron",
        "target.json",
        "layer1.body.ron",
        "settled.body.ron",
    ] {
        assert!(out.join(f).is_file(), "{f} missing from {}", out.display());
    }
    let json: BuildReport =
        serde_json::from_str(&std::fs::read_to_string(out.join("target.json")).unwrap()).unwrap();
    assert_eq!(json.targets.len(), 2);
    // Every stage ran and left its own directory with the inputs it loaded.
    for s in &rep.stages {
        assert!(s.steps > 0, "{s:?}");
        assert!(Path::new(&s.dir).join(&s.product).is_file(), "{s:?}");
    }
    assert!(out.join("02_layer2/layer1.body.ron").is_file());
}

#[test]
fn the_target_has_the_papers_make_up_and_physical_numbers() {
    for file in ["target.body.ron", "target_stress.body.ron"] {
        let p = target(file);
        assert_eq!(p.particles, 90, "{file}");
        assert!(
            (p.mass - 13.03e-3).abs() < 0.01e-3,
            "90 glass beads weigh 13.03 g: {}",
            p.mass
        );
        assert!(
            (20e-3..30e-3).contains(&p.diameter),
            "{file}: D = {}",
            p.diameter
        );
        // Three layers of 4.8 mm beads, nested, then contracted by 10 %.
        assert!(
            (10e-3..14.4e-3).contains(&p.thickness),
            "{file}: L = {}",
            p.thickness
        );
        assert!(
            (0.30..0.50).contains(&p.porosity),
            "{file}: porosity {}",
            p.porosity
        );
        assert!(
            (0.30..0.50).contains(&p.porosity_as_packed),
            "{file}: porosity as packed {}",
            p.porosity_as_packed
        );
        assert!(p.solid_volume_exact, "no three beads share a point");
        assert!(
            (3.0..=6.0).contains(&p.mean_coordination),
            "{file}: coordination {}",
            p.mean_coordination
        );
        assert_eq!(p.bonds as f64, p.mean_coordination * 45.0);
        // The contraction moves touching centres from 2 s to 1.8 s: overlap
        // 0.2 s = 10 % of the diameter; pairs that had a gap get less.
        assert!(
            (p.max_overlap_over_radius - 0.2).abs() < 2e-3,
            "{file}: largest overlap {} s",
            p.max_overlap_over_radius
        );
        assert!(
            (0.10..=0.2).contains(&p.mean_overlap_over_radius),
            "{file}: mean overlap {} s",
            p.mean_overlap_over_radius
        );
        assert!(p.min_overlap_over_radius > 0.0);
        assert!(
            (p.mean_rho0_over_seff - 1.8).abs() < 0.1,
            "paper: ρ₀ typically 1.8 s_eff"
        );
        assert_eq!(p.pieces, 1, "{file}: one connected body");
        assert_eq!(p.unbonded_particles, 0, "{file}");
        // Y ~ 4 ± 1 MPa truncated at ±2σ.
        assert!(p.youngs_min >= 2e6 && p.youngs_max <= 6e6, "{p:?}");
        assert!((p.youngs_mean - 4e6).abs() < 0.3e6, "{p:?}");
    }
    let strain = target("target.body.ron");
    assert_eq!(strain.limit_kind, "strain");
    let stress = target("target_stress.body.ron");
    assert_eq!(stress.limit_kind, "stress");
    assert!(
        stress.limit_min >= 1.47e6 && stress.limit_max <= 1.71e6,
        "{stress:?}"
    );
    assert!((stress.limit_mean - 1.59e6).abs() < 0.02e6, "{stress:?}");
    // Same seed, same pairs: the two variants differ only in their limits.
    assert_eq!(strain.bonds, stress.bonds);
    assert_eq!(strain.youngs_mean, stress.youngs_mean);
}

#[test]
fn the_stages_settle_and_the_tethered_ones_keep_the_ledger_closed() {
    let (rep, _) = built();
    let settle = rep
        .stages
        .iter()
        .find(|s| s.product == "settled.body.ron")
        .unwrap();
    assert!(settle.max_speed_at_end < 1e-2, "{settle:?}");
    for s in &rep.stages {
        assert!(
            s.max_overlap_fraction < 0.03,
            "no stage squeezes beads: {s:?}"
        );
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&s.dir).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(summary["status"], "completed", "{}", s.scene);
        if s.product == "layer2.body.ron" || s.product == "layer3.body.ron" {
            let e = &summary["energy"];
            assert!(
                e["elastic_other"].as_f64().unwrap() > 0.0,
                "the tethers stored energy: {e}"
            );
            let rel = e["relative_residual"].as_f64().unwrap();
            eprintln!(
                "{}: ledger relative residual {rel:.2e} (bound 1e-2), max overlap {:.4} (bound 0.03)",
                s.scene, s.max_overlap_fraction
            );
            assert!(rel.abs() < 1e-2, "{}: ledger residual {rel}", s.scene);
        }
    }
}

/// A scene holding `file` (relative to scenes/target) and nothing else: no
/// gravity, no walls, the paper's contact parameters.
fn at_rest_scene(file: &str, steps: u64) -> Simulation {
    let text = format!(
        r#"(
    run: (duration: Steps({steps}), dt: Auto(steps_per_collision: 50)),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.144, k_t: 1.69e4, c_t: 1.30),
                  rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.02)),
    }},
    effects: [Contact, Cohesion],
    bodies: [(name: "target", material: "glass", source: File("{file}"))],
)"#
    );
    let path = root().join("scenes/target/at_rest_probe.ron");
    let loaded = sinter::scene::load_str(&path, &text, &[])
        .unwrap_or_else(|e| panic!("{file} does not load:\n{e}"));
    Simulation::new(loaded, &RunOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn max_speed_over(sim: &mut Simulation) -> f64 {
    sim.prime().unwrap();
    let mut worst = 0.0f64;
    while !sim.finished() {
        sim.step().unwrap();
        for d in &sim.res.state.dy {
            worst = worst.max(d.vel.length());
        }
    }
    worst
}

#[test]
fn the_built_target_sits_at_rest_without_gravity() {
    let (_, out) = built();
    for file in ["target.body.ron", "target_stress.body.ron"] {
        // An absolute path: body files resolve relative to the scene only when relative.
        let mut sim = at_rest_scene(&out.join(file).to_string_lossy(), 10_000);
        let v = max_speed_over(&mut sim);
        eprintln!(
            "{file}: max speed over 10^4 steps {v:.2e} m/s (bound 1e-9), {} bonds, {} breaks",
            sim.res.bonds.len(),
            sim.res.breaks.len()
        );
        assert!(
            v < 1e-9,
            "{file}: a bead reached {v:e} m/s; every bond should sit at equilibrium"
        );
        assert!(
            sim.res.breaks.is_empty(),
            "{file}: {} bonds broke at rest",
            sim.res.breaks.len()
        );
        assert_eq!(sim.res.bonds.len(), target(file).bonds);
    }
}

#[test]
fn the_shipped_targets_load_and_match_the_recipe() {
    for file in ["target.body.ron", "target_stress.body.ron"] {
        let mut sim = at_rest_scene(file, 1000);
        let v = max_speed_over(&mut sim);
        eprintln!("shipped {file}: max speed over 10^3 steps {v:.2e} m/s (bound 1e-9)");
        assert!(v < 1e-9, "shipped {file}: {v:e} m/s");
        assert_eq!(sim.res.state.len(), 90);
        let body: sinter::scene::body_file::BodyFile = sinter::scene::parse(
            &root().join("scenes/target").join(file),
            &std::fs::read_to_string(root().join("scenes/target").join(file)).unwrap(),
        )
        .unwrap();
        let shipped = sinter::tools::build_target::properties(&body, 0.1);
        // Not bit for bit (an engine change moves beads by micrometres and
        // the shipped file is not rebuilt by CI), but the same target.
        let fresh = target(file);
        assert_eq!(shipped.particles, fresh.particles);
        assert!(
            (shipped.bonds as f64 - fresh.bonds as f64).abs() <= 0.05 * fresh.bonds as f64,
            "shipped {file} has {} bonds, the recipe builds {}: regenerate it (docs/target.md)",
            shipped.bonds,
            fresh.bonds
        );
        assert!((shipped.diameter / fresh.diameter - 1.0).abs() < 0.01);
        assert!((shipped.thickness / fresh.thickness - 1.0).abs() < 0.01);
        // Centred: other scenes place it with an offset from the origin.
        let c: glam::DVec3 = body
            .particles
            .iter()
            .map(|p| p.position)
            .sum::<glam::DVec3>()
            / 90.0;
        assert!(c.length() < 1e-9, "shipped {file} is centred: {c:?}");
    }
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join(name), text).unwrap();
}

fn build_cli(recipe: &Path, out: &Path) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_sinter"))
        .arg("build-target")
        .arg(recipe)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const ONE_BEAD: &str = r#"(
    run: (duration: Steps(10)),
    materials: { "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4)) },
    effects: [Contact],
    bodies: [(name: "b", material: "glass", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)]))],
    output: (body_file: "one.body.ron"),
)"#;

#[test]
fn bad_recipes_are_refused_with_located_errors_before_anything_runs() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("target_bad");
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("out");
    // A missing scene, named at its line in the recipe.
    write(
        &dir,
        "missing.ron",
        "Recipe(stages: [\n    (scene: \"nope.ron\", result: true),\n])\n",
    );
    let (code, err) = build_cli(&dir.join("missing.ron"), &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("missing.ron:2:")
            && err.contains("stages[0].scene")
            && err.contains("not found"),
        "{err}"
    );
    // A stage loading a file no earlier stage wrote.
    write(&dir, "one.ron", ONE_BEAD);
    write(
        &dir,
        "two.ron",
        &ONE_BEAD
            .replace(
                r#"Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)])"#,
                r#"File("elsewhere.body.ron")"#,
            )
            .replace("one.body.ron", "two.body.ron"),
    );
    write(
        &dir,
        "orphan.ron",
        "Recipe(stages: [(scene: \"one.ron\"), (scene: \"two.ron\", result: true)])",
    );
    let (code, err) = build_cli(&dir.join("orphan.ron"), &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("two.ron:")
            && err.contains("bodies[0].source")
            && err.contains("one.body.ron"),
        "{err}"
    );
    // A stage without a product; a typo in a field; no result stage.
    write(
        &dir,
        "noproduct.ron",
        &ONE_BEAD.replace("    output: (body_file: \"one.body.ron\"),\n", ""),
    );
    write(
        &dir,
        "np.ron",
        "Recipe(stages: [(scene: \"noproduct.ron\", result: true)])",
    );
    let (code, err) = build_cli(&dir.join("np.ron"), &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("noproduct.ron") && err.contains("body_file"),
        "{err}"
    );
    write(
        &dir,
        "typo.ron",
        "Recipe(stages: [(scene: \"one.ron\", reslt: true)])",
    );
    let (code, err) = build_cli(&dir.join("typo.ron"), &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("typo.ron:1:") && err.contains("reslt"),
        "{err}"
    );
    write(
        &dir,
        "noresult.ron",
        "Recipe(stages: [(scene: \"one.ron\")])",
    );
    let (code, err) = build_cli(&dir.join("noresult.ron"), &out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("result: true"), "{err}");
    assert!(!out.exists(), "nothing ran, nothing was written");
    // A good two-stage recipe passes through the file and reports it.
    write(
        &dir,
        "two.ron",
        &ONE_BEAD
            .replace(
                r#"Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)])"#,
                r#"File("one.body.ron")"#,
            )
            .replace("body_file: \"one.body.ron\"", "body_file: \"two.body.ron\""),
    );
    let (code, err) = build_cli(&dir.join("orphan.ron"), &out);
    assert_eq!(code, 0, "{err}");
    let rep: BuildReport =
        serde_json::from_str(&std::fs::read_to_string(out.join("target.json")).unwrap()).unwrap();
    assert_eq!(rep.targets[0].properties.particles, 1);
    assert_eq!(rep.targets[0].properties.bonds, 0);
}

#[test]
fn a_stage_that_blows_up_exits_with_code_3() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("target_numerical");
    let _ = std::fs::remove_dir_all(&dir);
    // Two beads meeting at 20 m/s with a step far too long: the first step
    // drives them half through each other and the overlap guard stops the run.
    write(
        &dir,
        "crash.ron",
        r#"(
    run: (duration: Steps(100), dt: Fixed(1e-4), allow_coarse_dt: true),
    materials: { "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4)) },
    effects: [Contact],
    bodies: [(name: "b", material: "glass", source: Spheres([
        (position: (-2.45e-3, 0.0, 0.0), radius: 2.4e-3, velocity: (10.0, 0.0, 0.0)),
        (position: (2.45e-3, 0.0, 0.0), radius: 2.4e-3, velocity: (-10.0, 0.0, 0.0)),
    ]))],
    output: (body_file: "crash.body.ron"),
)"#,
    );
    write(
        &dir,
        "recipe.ron",
        "Recipe(stages: [(scene: \"crash.ron\", result: true)])",
    );
    let (code, err) = build_cli(&dir.join("recipe.ron"), &dir.join("out"));
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("stage 1") && err.contains("crash.ron"),
        "{err}"
    );
    assert!(
        !dir.join("out/crash.body.ron").exists(),
        "a failed stage's product is not carried"
    );
}

#[test]
fn the_shipped_stage_scenes_are_what_design_py_writes() {
    // design.py is the source of the stage scenes; a hand edit of a scene
    // would be lost the next time it runs. Check one fingerprint line each.
    for f in [
        "01_layer1.ron",
        "02_layer2.ron",
        "03_layer3.ron",
        "04_settle.ron",
        "05_bond.ron",
        "06_bond_stress.ron",
    ] {
        let text = std::fs::read_to_string(root().join("scenes/target").join(f)).unwrap();
        assert!(text.contains("Written by design.py"), "{f}");
        sinter::scene::parse::<sinter::scene::schema::Scene>(Path::new(f), &text).unwrap();
    }
}
