//! Checkpoint and restart: a resumed run is bit-identical to an
//! uninterrupted one; SIGKILL leaves the last checkpoint valid and no
//! half-written outputs; SIGTERM finishes the step, checkpoints, exits 130.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A bonded block hit by a projectile, with walls, gravity, rolling and
/// twisting friction, fragments and every output, so every piece of state
/// must survive the checkpoint.
fn scene(dir: &Path, steps: u64, checkpoint: u64) -> PathBuf {
    scene_with(dir, steps, checkpoint, "Step", "Auto")
}

fn scene_with(dir: &Path, steps: u64, checkpoint: u64, onset: &str, order: &str) -> PathBuf {
    let text = format!(
        r#"(
    run: (duration: Steps({steps}), dt: Auto(steps_per_collision: 50), output_interval: Steps(500),
          log_interval: Steps(50), checkpoint_every: Steps({checkpoint}), contact_onset: {onset}),
    neighbour: (order: {order}),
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
    projectiles: [(material: "hard", radius: 1.535e-3, speed: 60.0, target: "block", aim: (1e-3, -2e-3))],
)"#
    );
    let p = dir.join("scene.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinter-ck-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const COMPARED: &[&str] = &[
    "particles.csv",
    "bonds.csv",
    "fragments.csv",
    "energy.csv",
    "walls.csv",
    "bonds_broken.csv",
    "particles-000002.csv",
];

fn assert_same_outputs(a: &Path, b: &Path) {
    for f in COMPARED {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between the uninterrupted and the resumed run"
        );
    }
}

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn run_to_end(scene: &Path, out: &Path) {
    let o = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(out)
        .arg(scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn resumed_run_is_bit_identical_to_an_uninterrupted_one() {
    resumed_run_is_bit_identical("Step", "Auto");
}

#[test]
fn resumed_run_is_bit_identical_with_exact_contact_onset() {
    resumed_run_is_bit_identical("Exact", "Auto");
}

/// The particles sorted by cell (slots and pair keys
/// by rank, not id): the resumed run must recompute the same ranks, or the
/// restored contacts and bonds would not find their keys.
#[test]
fn resumed_run_is_bit_identical_with_particles_sorted_by_cell() {
    resumed_run_is_bit_identical("Exact", "Cells");
}

fn resumed_run_is_bit_identical(onset: &str, order: &str) {
    let d = tmp(&format!("api-{onset}-{order}"));
    let s = scene_with(&d, 3000, 1000, onset, order);
    let full = d.join("full");
    run_to_end(&s, &full);
    // Run the first 1500 steps, checkpoint there, drop everything, resume.
    let part = d.join("part");
    let loaded = sinter::scene::load(&s, &[]).unwrap();
    let mut sim = sinter::engine::sim::Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(part.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    sim.end_step = 1500;
    sim.run(|_| {}).unwrap();
    assert!(
        !sim.res.bonds.breaks.is_empty(),
        "the checkpoint should fall after bonds broke"
    );
    sinter::engine::checkpoint::write(&mut sim, &part.join("at1500.bin")).unwrap();
    drop(sim);
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(part.join("at1500.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_outputs(&full, &part);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 3000);
    assert_eq!(summary["resumed"], true);
    let _ = std::fs::remove_dir_all(&d);
}

/// Start a run and wait until its first checkpoint exists.
fn start_and_wait_for_checkpoint(scene: &Path, out: &Path) -> std::process::Child {
    let child = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(out)
        .arg(scene)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.join("checkpoint.bin").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

#[test]
fn sigkill_leaves_a_valid_checkpoint_and_no_half_written_outputs() {
    let d = tmp("kill");
    // Long enough that the kill lands mid-run, well after the first checkpoint.
    let s = scene(&d, 60_000, 2000);
    let out = d.join("out");
    let mut child = start_and_wait_for_checkpoint(&s, &out);
    std::thread::sleep(Duration::from_millis(150));
    unsafe_kill(child.id(), 9);
    let status = child.wait().unwrap();
    assert!(!status.success());
    // Every snapshot present parses completely (written whole or not at all).
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("particles-") {
            let t = std::fs::read_to_string(&p).unwrap();
            assert!(
                t.ends_with('\n') && t.lines().count() == 91 + 1,
                "{name} is incomplete"
            );
        }
    }
    // The checkpoint decodes and the run resumes to completion.
    let bytes = std::fs::read(out.join("checkpoint.bin")).unwrap();
    let c = sinter::engine::checkpoint::decode(&out.join("checkpoint.bin"), &bytes).unwrap();
    assert!(c.step >= 2000 && c.step.is_multiple_of(2000));
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(out.join("checkpoint.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // No temporary files are left behind.
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.ends_with(".tmp"), "leftover {name}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigterm_checkpoints_and_exits_cleanly_and_resume_matches() {
    let d = tmp("term");
    let s = scene(&d, 20_000, 100_000);
    // The uninterrupted reference.
    let full = d.join("full");
    run_to_end(&s, &full);
    let out = d.join("out");
    let child = Command::new(exe())
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&s)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.join("energy.csv").exists() {
        assert!(t0.elapsed() < Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    unsafe_kill(child.id(), 15);
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "SIGTERM must exit 130 after checkpointing"
    );
    // The message says where the checkpoint is and how to continue.
    let e = String::from_utf8_lossy(&o.stderr);
    let cp = out.join("checkpoint.bin");
    assert!(
        e.contains(&format!("sinter resume {}", cp.display())),
        "no resume command in: {e}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 20_000, "interrupted at step {steps}");
    let o = Command::new(exe())
        .args(["resume", "--quiet"])
        .arg(out.join("checkpoint.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "particles.csv",
        "energy.csv",
        "walls.csv",
        "bonds_broken.csv",
        "fragments.csv",
    ] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_checkpoint_of_another_format_version_is_refused() {
    let d = tmp("ver");
    let p = d.join("old.bin");
    let mut bytes = b"SINTERCK".to_vec();
    bytes.extend_from_slice(&999u32.to_le_bytes());
    bytes.extend_from_slice(&[0; 32]);
    std::fs::write(&p, &bytes).unwrap();
    let o = Command::new(exe()).arg("resume").arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("version 999")
            && e.contains(&format!(
                "reads version {}",
                sinter::engine::checkpoint::VERSION
            )),
        "{e}"
    );
    std::fs::write(&p, b"not a checkpoint at all").unwrap();
    let o = Command::new(exe()).arg("resume").arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a sinter checkpoint"));
    let _ = std::fs::remove_dir_all(&d);
}

fn unsafe_kill(pid: u32, sig: i32) {
    let s = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(pid.to_string())
        .status()
        .unwrap();
    assert!(s.success());
}

/// A JKR pair checkpointed while its neck holds it past touching resumes
/// bit-identically: the contact's "held" state (its history, active) must
/// survive, or the resumed run would release the pair at once.
#[test]
fn resumed_jkr_pair_mid_neck_is_bit_identical() {
    // Glass beads, R = 1.5 mm, w = 0.1 J/m², approaching at about three
    // times the sticking speed (3.4e-4 m/s), slightly oblique so the
    // tangential spring carries history too.
    let (r, v, h) = (1.5e-3, 1.0e-3, 1.9e-8);
    let x0 = r + 0.5 * 5.37 * h * v;
    let text = format!(
        r#"(
        run: (duration: Steps(1000000), dt: Fixed({h:e}), energy_ledger: true),
        materials: {{ "glass": (density: 2500.0, normal: Jkr(youngs: 6.3e10, poisson: 0.2, work_of_adhesion: 0.1),
                               tangential: Mindlin(mu_s: 0.3)) }},
        effects: [Contact],
        bodies: [(material: "glass", source: Spheres([
            (position: (-{x0:e}, 0.0, 0.0), radius: {r:e}, velocity: ({hv:e}, 2e-5, 0.0)),
            (position: ({x0:e}, 1e-6, 0.0), radius: {r:e}, velocity: (-{hv:e}, -2e-5, 0.0)),
        ]))],
    )"#,
        hv = 0.5 * v
    );
    let build = || {
        let loaded =
            sinter::scene::load_str(Path::new("jkr-neck.ron"), &text, &[]).expect("scene loads");
        sinter::engine::sim::Simulation::new(loaded, &Default::default()).expect("scene builds")
    };
    let gap = |s: &sinter::engine::sim::Simulation| {
        (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length() - 2.0 * r
    };
    // Step until the pair has been in contact and is 1 nm past touching on
    // the way out (δ_c is −3.1 nm): the neck holds it.
    let mut a = build();
    a.prime().unwrap();
    let mut touched = false;
    while !(touched && gap(&a) > 1e-9) {
        a.step().unwrap();
        touched |= gap(&a) < 0.0;
        assert!(
            a.res.clock.step < 200_000,
            "the pair never got past touching"
        );
    }
    assert!(
        a.res.contacts.pairs.hist.iter().any(|h| h.active),
        "not held at the checkpoint"
    );
    assert!(a.res.state.dy[0].force.x > 0.0, "the neck does not pull");
    let d = tmp("jkr");
    let ck = d.join("neck.bin");
    sinter::engine::checkpoint::write(&mut a, &ck).unwrap();
    // On until the neck has failed and the pair has flown apart a while.
    let mut more = 0;
    while gap(&a) <= 1e-8 {
        a.step().unwrap();
        more += 1;
        assert!(more < 200_000, "the neck never failed");
    }
    for _ in 0..100 {
        a.step().unwrap();
        more += 1;
    }
    let la = sinter::engine::ledger::report(&mut a.res);
    assert!(
        la.dissipated_snap_off > 0.0,
        "no snap-off after the checkpoint"
    );
    let mut b = sinter::engine::checkpoint::restore(&ck, None).unwrap();
    for _ in 0..more {
        b.step().unwrap();
    }
    let lb = sinter::engine::ledger::report(&mut b.res);
    let bits = |s: &sinter::engine::sim::Simulation| -> Vec<u64> {
        s.res
            .state
            .dy
            .iter()
            .flat_map(|d| [d.pos, d.vel, d.omega, d.force, d.torque])
            .flat_map(|v| v.to_array())
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(a.res.clock.step, b.res.clock.step);
    assert_eq!(bits(&a), bits(&b), "the resumed pair moves differently");
    for ((n, x), (_, y)) in la.columns().iter().zip(lb.columns().iter()) {
        assert_eq!(
            x.to_bits(),
            y.to_bits(),
            "ledger `{n}` differs: {x:e} vs {y:e}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
