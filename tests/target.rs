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
            sim.res.bonds.table.len(),
            sim.res.bonds.breaks.len()
        );
        assert!(
            v < 1e-9,
            "{file}: a bead reached {v:e} m/s; every bond should sit at equilibrium"
        );
        assert!(
            sim.res.bonds.breaks.is_empty(),
            "{file}: {} bonds broke at rest",
            sim.res.bonds.breaks.len()
        );
        assert_eq!(sim.res.bonds.table.len(), target(file).bonds);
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
    // Likewise random/design.py for the random targets' recipe and stages.
    for f in [
        "recipe.ron",
        "01_pour1.ron",
        "02_pour2.ron",
        "03_pour3.ron",
        "04_settle.ron",
        "05_bond.ron",
        "06_bond_stress.ron",
    ] {
        let text = std::fs::read_to_string(random_dir().join(f)).unwrap();
        assert!(text.contains("Written by design.py"), "random/{f}");
    }
}

// ---------------------------------------------------------------------------
// Random targets: beads poured into a mould (docs/target.md, "Random targets").

fn random_dir() -> PathBuf {
    root().join("scenes/target/random")
}

/// The shipped random targets, strain-limit ones first, each list in seed order.
fn shipped_random() -> (Vec<String>, Vec<String>) {
    let mut strain = Vec::new();
    let mut stress = Vec::new();
    for e in std::fs::read_dir(random_dir()).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with("target_stress_") && name.ends_with(".body.ron") {
            stress.push(name);
        } else if name.starts_with("target_") && name.ends_with(".body.ron") {
            strain.push(name);
        }
    }
    strain.sort();
    stress.sort();
    (strain, stress)
}

fn read_body(path: &Path) -> sinter::scene::body_file::BodyFile {
    sinter::scene::parse(path, &std::fs::read_to_string(path).unwrap())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A fresh build of the shipped random recipe for seed 1, shared by the tests below.
fn built_random() -> &'static (BuildReport, PathBuf) {
    static BUILD: OnceLock<(BuildReport, PathBuf)> = OnceLock::new();
    BUILD.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("random_build");
        let _ = std::fs::remove_dir_all(&out);
        let t0 = std::time::Instant::now();
        let report = sinter::tools::build_target::build_with(
            &random_dir().join("recipe.ron"),
            &["seed=1".to_string()],
            &out,
            true,
        )
        .unwrap_or_else(|e| panic!("the random recipe does not build:\n{e}"));
        let secs = t0.elapsed().as_secs_f64();
        eprintln!("random recipe, seed 1: built in {secs:.1} s");
        assert!(secs < 90.0, "the build took {secs:.1} s");
        (report, out)
    })
}

/// Positions, radii and bonds, bit for bit (provenance names the commit and
/// paths, so it is left out).
fn assert_same_body(
    a: &sinter::scene::body_file::BodyFile,
    b: &sinter::scene::body_file::BodyFile,
    what: &str,
) {
    assert_eq!(a.particles.len(), b.particles.len(), "{what}");
    for (p, q) in a.particles.iter().zip(&b.particles) {
        assert!(
            p.id == q.id
                && p.position == q.position
                && p.radius == q.radius
                && p.mass == q.mass
                && p.velocity == q.velocity
                && p.angular_velocity == q.angular_velocity,
            "{what}: particle {} differs: {:?} vs {:?}",
            p.id,
            p.position,
            q.position
        );
    }
    assert_eq!(a.bonds.len(), b.bonds.len(), "{what}");
    for (x, y) in a.bonds.iter().zip(&b.bonds) {
        assert!(
            (x.a, x.b, x.z, x.rho0, x.youngs, x.area, x.limit, x.intact)
                == (y.a, y.b, y.z, y.rho0, y.youngs, y.area, y.limit, y.intact),
            "{what}: bond {}-{} differs",
            x.a,
            x.b
        );
    }
}

#[test]
fn at_least_ten_random_targets_ship_with_both_limits() {
    let (strain, stress) = shipped_random();
    assert!(strain.len() >= 10, "{strain:?}");
    assert_eq!(strain.len(), stress.len(), "{strain:?} / {stress:?}");
    for (a, b) in strain.iter().zip(&stress) {
        assert_eq!(a.replace("target_", "target_stress_"), *b);
    }
}

#[test]
fn a_fresh_build_reproduces_the_shipped_random_target_bit_for_bit() {
    let (rep, out) = built_random();
    assert_eq!(rep.seed, 1);
    for (fresh, shipped) in [
        ("target.body.ron", "target_01.body.ron"),
        ("target_stress.body.ron", "target_stress_01.body.ron"),
    ] {
        let a = read_body(&out.join(fresh));
        let b = read_body(&random_dir().join(shipped));
        assert_same_body(
            &a,
            &b,
            &format!(
                "{shipped} is not what `sinter build-target scenes/target/random/recipe.ron --set seed=1` builds now: regenerate the random targets (docs/target.md)"
            ),
        );
    }
}

#[test]
fn random_targets_are_centred_90_bead_bodies_with_the_reported_geometry() {
    let (rep, _) = built_random();
    let p = &rep
        .targets
        .iter()
        .find(|t| t.file == "target.body.ron")
        .unwrap()
        .properties;
    // target.json reports what the body file is.
    let again = sinter::tools::build_target::properties(
        &read_body(&random_dir().join("target_01.body.ron")),
        0.1,
    );
    assert_eq!(p.diameter, again.diameter);
    assert_eq!(p.porosity, again.porosity);
    assert_eq!(p.bonds, again.bonds);
    let (strain, stress) = shipped_random();
    for f in strain.iter().chain(&stress) {
        let body = read_body(&random_dir().join(f));
        assert_eq!(body.particles.len(), 90, "{f}");
        let ids: Vec<u64> = body.particles.iter().map(|p| p.id).collect();
        assert_eq!(ids, (0..90).collect::<Vec<u64>>(), "{f}: ids 0..89");
        let c: glam::DVec3 = body
            .particles
            .iter()
            .map(|p| p.position)
            .sum::<glam::DVec3>()
            / 90.0;
        assert!(c.length() < 1e-9, "{f} is centred: {c:?}");
        let q = sinter::tools::build_target::properties(&body, 0.1);
        // Poured into a 27.2 mm mould and contracted by 10 %: 0.9 (27.2 − 4.8) + 4.8
        // = 24.96 mm across the mould's axis, a little more across the axis
        // through the centre of mass.
        assert!(
            (24.9e-3..26.5e-3).contains(&q.diameter),
            "{f}: D = {}",
            q.diameter
        );
        assert!(
            (14e-3..24e-3).contains(&q.thickness),
            "{f}: L = {}",
            q.thickness
        );
        assert!((0.30..0.60).contains(&q.porosity), "{f}: {}", q.porosity);
        assert_eq!(q.pieces, 1, "{f}: one connected body");
        assert_eq!(q.unbonded_particles, 0, "{f}");
        assert!(q.solid_volume_exact, "{f}");
        assert!(
            (q.max_overlap_over_radius - 0.2).abs() < 2e-3,
            "{f}: touching pairs end 10 % of d into each other: {}",
            q.max_overlap_over_radius
        );
        assert!(q.min_overlap_over_radius > 0.0, "{f}");
    }
}

#[test]
fn random_targets_bond_exactly_the_overlapping_pairs() {
    let (strain, stress) = shipped_random();
    for f in strain.iter().chain(&stress) {
        let body = read_body(&random_dir().join(f));
        let pos: Vec<glam::DVec3> = body.particles.iter().map(|p| p.position).collect();
        let rad: Vec<f64> = body.particles.iter().map(|p| p.radius).collect();
        let mut overlapping = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[j] - pos[i]).length() < rad[i] + rad[j] {
                    overlapping.push((i as u64, j as u64));
                }
            }
        }
        let mut bonded: Vec<(u64, u64)> = body
            .bonds
            .iter()
            .map(|b| (b.a.min(b.b), b.a.max(b.b)))
            .collect();
        bonded.sort();
        assert_eq!(bonded, overlapping, "{f}: bonds = overlapping pairs");
        for b in &body.bonds {
            let d = (pos[b.b as usize] - pos[b.a as usize]).length();
            assert!(
                (b.rho0 / d - 1.0).abs() < 1e-9,
                "{f}: bond {}-{} was made at its current separation",
                b.a,
                b.b
            );
        }
    }
}

#[test]
fn every_shipped_random_target_sits_at_rest_without_gravity() {
    let (strain, stress) = shipped_random();
    for f in strain.iter().chain(&stress) {
        let mut sim = at_rest_scene(&format!("random/{f}"), 500);
        let v = max_speed_over(&mut sim);
        assert!(
            v < 1e-9,
            "{f}: a bead reached {v:e} m/s; every bond should sit at equilibrium"
        );
        assert!(sim.res.bonds.breaks.is_empty(), "{f}: bonds broke at rest");
        assert_eq!(
            sim.res.bonds.table.len(),
            read_body(&random_dir().join(f)).bonds.len()
        );
    }
}

#[test]
fn the_pours_settle_in_the_mould_and_keep_the_ledger_closed() {
    let (rep, _) = built_random();
    let names: Vec<&str> = rep.stages.iter().map(|s| s.product.as_str()).collect();
    assert_eq!(
        names,
        [
            "pile1.body.ron",
            "pile2.body.ron",
            "pile3.body.ron",
            "settled.body.ron",
            "target.body.ron",
            "target_stress.body.ron"
        ]
    );
    for (k, s) in rep.stages.iter().take(3).enumerate() {
        let f = s.fill.as_ref().expect("the pours are fill stages");
        assert_eq!((f.count, f.seed, f.key), (30, 1, k as u64));
        assert_eq!(s.particles, 30 * (k + 1));
        // Each pour lands on the one before: the region starts above its top.
        assert!(f.base >= 2.4e-3 * k as f64 * 1.5, "{f:?}");
    }
    let settle = &rep.stages[3];
    assert!(settle.max_speed_at_end < 1e-3, "{settle:?}");
    for s in rep.stages.iter().take(4) {
        assert!(
            s.max_overlap_fraction < 0.03,
            "no pour squeezes beads: {s:?}"
        );
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&s.dir).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(summary["status"], "completed", "{}", s.scene);
        let rel = summary["energy"]["relative_residual"].as_f64().unwrap();
        assert!(rel.abs() < 1e-2, "{}: ledger residual {rel}", s.scene);
    }
    // Every bead ended inside the mould (radius 13.6 mm) with at most a
    // bead-spring's worth of squeeze against its wall.
    let settled = read_body(&built_random().1.join("settled.body.ron"));
    for p in &settled.particles {
        let r = (p.position.x.powi(2) + p.position.y.powi(2)).sqrt() + p.radius;
        assert!(r < 13.6e-3 + 1e-5, "bead {} reaches {r:e} m", p.id);
        assert!(
            p.position.z >= p.radius * 0.99,
            "bead {} above the floor",
            p.id
        );
    }
}

/// Eight frictionless, undamped beads thrown about in a mould on a floor.
fn mould_scene(steps: u64) -> Simulation {
    let text = format!(
        r#"(
    run: (duration: Steps({steps}), dt: Auto(steps_per_collision: 50), seed: 5),
    materials: {{ "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4)) }},
    effects: [Contact, WallContact, Mould(radius: 10e-3, k_n: 5.91e4), Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [(name: "b", material: "glass", source: RandomPacking(count: 8, radius: Fixed(2.4e-3),
        min: (-7e-3, -7e-3, 3e-3), max: (7e-3, 7e-3, 30e-3), speed: 0.3))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
)"#
    );
    let loaded = sinter::scene::load_str(&root().join("mould_probe.ron"), &text, &[])
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded, &RunOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_mould_force_is_booked_so_the_energy_ledger_closes() {
    // Elastic beads bouncing off each other, the floor and the mould for
    // 0.1 s: no dissipation anywhere, so stored + kinetic energy is what
    // gravity put in, and the mould's springs are part of "stored".
    let mut sim = mould_scene(45_000);
    sim.prime().unwrap();
    let (mut max_other, mut worst) = (0.0f64, 0.0f64);
    let mut outside = 0.0f64;
    while !sim.finished() {
        sim.step().unwrap();
        max_other = max_other.max(sim.res.energy.elastic.other);
        let l = sinter::engine::ledger::report(&mut sim.res);
        worst = worst.max(l.relative_residual.abs());
        for k in 0..sim.res.state.len() {
            let p = sim.res.state.dy[k].pos;
            outside = outside.max((p.x * p.x + p.y * p.y).sqrt() + sim.res.state.radius[k] - 10e-3);
        }
    }
    let l = sinter::engine::ledger::report(&mut sim.res);
    eprintln!(
        "mould: largest stored {max_other:e} J, worst relative residual {worst:e}, deepest {outside:e} m past the wall; {l:?}"
    );
    assert!(max_other > 0.0, "the beads did hit the mould");
    assert!(outside > 0.0 && outside < 1e-4, "{outside:e}");
    assert!(
        l.dissipated() < 1e-12 * l.scale,
        "nothing dissipates: {l:?}"
    );
    assert!(worst < 1e-3, "ledger residual {worst:e}");
}

/// A one-pour recipe in a temporary directory: the shipped first pour, cut
/// to 5 ms (the beads are still falling: enough to compare runs), as its result.
fn short_pour(dir: &Path) -> PathBuf {
    let pour = std::fs::read_to_string(random_dir().join("01_pour1.ron"))
        .unwrap()
        .replace("duration: Time(0.3)", "duration: Time(0.005)");
    assert!(pour.contains("Time(0.005)"), "the shipped pour changed");
    write(dir, "01_pour1.ron", &pour);
    write(
        dir,
        "recipe.ron",
        "Recipe(seed: 4, stages: [(scene: \"01_pour1.ron\", result: true,\n    fill: (count: 30, radius: 2.4e-3, height: 0.0247, file: \"fill1.body.ron\"))])\n",
    );
    dir.join("recipe.ron")
}

#[test]
fn the_fill_is_deterministic_per_seed_on_any_thread_count() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("random_fill");
    let _ = std::fs::remove_dir_all(&dir);
    let recipe = short_pour(&dir);
    let build = |threads: usize, sets: &[&str], out: &str| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let out = dir.join(out);
        pool.install(|| sinter::tools::build_target::build_with(&recipe, &sets, &out, true))
            .unwrap_or_else(|e| panic!("{e}"));
        (
            read_body(&out.join("01_pour1/fill1.body.ron")),
            read_body(&out.join("pile1.body.ron")),
        )
    };
    let (fill_a, pile_a) = build(1, &[], "a");
    let (fill_b, pile_b) = build(2, &[], "b");
    assert_same_body(&fill_a, &fill_b, "same seed, 1 and 2 threads: the fill");
    assert_same_body(&pile_a, &pile_b, "same seed, 1 and 2 threads: the pour");
    // The recipe says seed 4; `--set seed=4` is the same build, seed 5 another.
    let (fill_c, _) = build(1, &["seed=4"], "c");
    assert_same_body(&fill_a, &fill_c, "--set seed=4");
    let (fill_d, pile_d) = build(1, &["seed=5"], "d");
    let moved = fill_a
        .particles
        .iter()
        .zip(&fill_d.particles)
        .filter(|(p, q)| p.position != q.position)
        .count();
    assert_eq!(moved, 30, "another seed, other beads");
    assert_ne!(pile_a.particles[0].position, pile_d.particles[0].position);
    // The fill lies in the mould (radius 13.6 mm), above the floor, apart.
    for (i, p) in fill_a.particles.iter().enumerate() {
        let r = (p.position.x.powi(2) + p.position.y.powi(2)).sqrt();
        assert!(r + p.radius <= 13.6e-3 * (1.0 + 1e-12), "{p:?}");
        assert!(p.position.z >= p.radius && p.position.z <= 0.0247 - p.radius);
        for q in &fill_a.particles[..i] {
            assert!((p.position - q.position).length() >= 2.0 * p.radius);
        }
    }
    // The CLI takes the same override.
    let o = Command::new(env!("CARGO_BIN_EXE_sinter"))
        .arg("build-target")
        .arg(&recipe)
        .args(["--set", "seed=5", "--quiet", "--out"])
        .arg(dir.join("e"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_body(
        &fill_d,
        &read_body(&dir.join("e/01_pour1/fill1.body.ron")),
        "sinter build-target --set seed=5",
    );
    let rep: BuildReport =
        serde_json::from_str(&std::fs::read_to_string(dir.join("e/target.json")).unwrap()).unwrap();
    assert_eq!(
        (rep.seed, rep.sets.as_slice()),
        (5, &["seed=5".to_string()][..])
    );
}

#[test]
fn bad_fills_are_refused_with_located_errors_before_anything_runs() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("random_bad");
    let _ = std::fs::remove_dir_all(&dir);
    let recipe = short_pour(&dir);
    let good = std::fs::read_to_string(&recipe).unwrap();
    let pour = std::fs::read_to_string(dir.join("01_pour1.ron")).unwrap();
    let out = dir.join("out");
    let try_recipe = |name: &str, recipe_text: &str, scene_text: &str| {
        write(
            &dir,
            &format!("{name}.ron"),
            recipe_text
                .replace("01_pour1.ron", &format!("{name}_pour.ron"))
                .as_str(),
        );
        write(&dir, &format!("{name}_pour.ron"), scene_text);
        build_cli(&dir.join(format!("{name}.ron")), &out)
    };
    // Thirty beads cannot be scattered 6 mm deep.
    let (code, err) = try_recipe(
        "shallow",
        &good.replace("height: 0.0247", "height: 0.006"),
        &pour,
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("shallow.ron:2:")
            && err.contains("stages[0].fill.height")
            && err.contains("make `height` larger"),
        "{err}"
    );
    // No mould to pour into.
    let no_mould: String = pour
        .lines()
        .filter(|l| !l.contains("Mould("))
        .collect::<Vec<_>>()
        .join("\n");
    let (code, err) = try_recipe("nomould", &good, &no_mould);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("nomould_pour.ron") && err.contains("effects") && err.contains("Mould("),
        "{err}"
    );
    // The scene does not load the fill's file.
    let (code, err) = try_recipe(
        "unloaded",
        &good.replace("file: \"fill1.body.ron\"", "file: \"other.body.ron\""),
        &pour,
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("other.body.ron") && err.contains("exactly one body"),
        "{err}"
    );
    // A bead wider than the mould.
    let (code, err) = try_recipe(
        "wide",
        &good.replace("radius: 2.4e-3", "radius: 0.02"),
        &pour,
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("stages[0].fill.radius") && err.contains("do not fit"),
        "{err}"
    );
    // A typo in the fill, and an override of a field that does not exist.
    let (code, err) = try_recipe("typo", &good.replace("count:", "cont:"), &pour);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("typo.ron:2:") && err.contains("cont"), "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_sinter"))
        .arg("build-target")
        .arg(&recipe)
        .args(["--set", "sed=5", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--set") && err.contains("sed"), "{err}");
    assert!(!out.exists(), "nothing ran, nothing was written");
}
