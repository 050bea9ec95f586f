//! Fragments end to end: the in-run labelling, `sinter analyze` recomputing
//! from the files, the fidelity A against the shipped experiment file, and
//! the cumulative-distribution plots.

use std::path::Path;
use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn experiment() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/experiment1_fragments.csv")
}

fn scene(dir: &Path, speed: f64) -> std::path::PathBuf {
    let text = format!(
        r#"(
    run: (duration: Steps(3000), dt: Auto(steps_per_collision: 50), output_interval: Steps(1000)),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.14, c_t: 1.3), rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)),
        "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),
    }},
    pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4))],
    effects: [Contact, Cohesion, FragmentLabel()],
    bodies: [(name: "block", material: "glass", contract: 0.1, bonds: (youngs: Fixed(4e6)),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 0.0), counts: (6, 5, 3)))],
    projectiles: [(material: "hard", radius: 1.535e-3, speed: {speed}, target: "block")],
    output: (experiment: "{}"),
)"#,
        experiment().display()
    );
    let p = dir.join("scene.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(dir: &Path, speed: f64) -> serde_json::Value {
    run_with(dir, speed, &[])
}

/// `sinter run` of the scene with `--set` overrides.
fn run_with(dir: &Path, speed: f64, sets: &[&str]) -> serde_json::Value {
    let out = dir.join("out");
    let s = scene(dir, speed);
    let mut cmd = Command::new(exe());
    cmd.args(["run", "--quiet", "--out"]).arg(&out).arg(&s);
    for v in sets {
        cmd.args(["--set", v]);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sinter-frag-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn an_unbroken_target_scores_the_closed_form_fidelity() {
    let d = tmp("whole");
    // A projectile too slow to break anything.
    let s = run(&d, 0.5);
    assert_eq!(s["fragments"]["count"], 1);
    assert_eq!(s["fragments"]["largest_remnant_fraction"], 1.0);
    // A = Σg − Σg² of the experiment (docs/physics.md §6).
    let g = sinter::analysis::read_experiment_fragments(&experiment()).unwrap();
    let want = g.iter().sum::<f64>() - g.iter().map(|x| x * x).sum::<f64>();
    let a = s["fidelity_A"].as_f64().unwrap();
    eprintln!("unbroken target: A = {a:.9}, closed form sum(g) - sum(g^2) = {want:.9}");
    assert!((a - want).abs() < 1e-12, "A = {a}, closed form {want}");
    // The file's fractions are rounded to 6 digits and sum to 0.999997, so
    // Σg − Σg² = 0.719503 (its header quotes 1 − Σg² = 0.719506).
    assert!((want - 0.7195034).abs() < 1e-6, "{want}");
    let out = d.join("out");
    for f in [
        "fragments.csv",
        "fragments-000000.csv",
        "cumulative.png",
        "cumulative.svg",
        "analysis.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn analyze_recomputes_the_run_s_own_fragments() {
    analyze_recomputes(&[]);
}

/// With the particles sorted by cell the run sums each fragment over its
/// slots, which are not in id order; analyze sums over particles.csv's
/// rows: the two must still agree to the last digit.
#[test]
fn analyze_recomputes_the_fragments_of_a_run_sorted_by_cell() {
    analyze_recomputes(&["neighbour.order=Cells"]);
}

fn analyze_recomputes(sets: &[&str]) {
    let d = tmp(&format!("broken{}", sets.len()));
    let s = run_with(&d, 78.0, sets);
    let out = d.join("out");
    let in_run = std::fs::read_to_string(out.join("fragments.csv")).unwrap();
    assert!(
        s["bonds"]["broken"].as_u64().unwrap() > 0,
        "the 78 m/s shot must break bonds"
    );
    // Recompute from particles.csv + bonds.csv only.
    std::fs::remove_file(out.join("fragments.csv")).unwrap();
    let o = Command::new(exe())
        .arg("analyze")
        .arg(&out)
        .arg("--experiment")
        .arg(experiment())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = std::fs::read_to_string(out.join("fragments.csv")).unwrap();
    assert_eq!(
        in_run, again,
        "analyze must reproduce the in-run labelling exactly"
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("fidelity A"), "{text}");
    // The particles' fragment column matches the fragment list.
    let p = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let labels: std::collections::BTreeSet<&str> = p
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(14) == Some("0"))
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    let frags: std::collections::BTreeSet<&str> = again
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(labels, frags);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn analyze_rejects_a_directory_without_a_run() {
    let d = tmp("empty");
    let o = Command::new(exe()).arg("analyze").arg(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("particles.csv"));
    let _ = std::fs::remove_dir_all(&d);
}
