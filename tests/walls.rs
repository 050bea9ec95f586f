//! Wall primitives in play: a sphere at rest on each at the closed-form
//! overlap, tangential history across a rectangle's edge and a cylinder's
//! cap-to-side seam, a rotating drum's surface speed, the work of a turning
//! wall in the energy ledger, and determinism across threads and restarts.

mod common;

use glam::DVec3;
use sinter::engine::sim::Simulation;

const R: f64 = 2.4e-3;
const KN: f64 = 5.91e4;

fn mass() -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// One glass sphere at `pos` and the given walls, under gravity `g`;
/// `extra`: more slots of the glass material (e.g. a rolling law).
fn one_sphere(pos: DVec3, walls: &str, g: DVec3, extra: &str) -> Simulation {
    common::sim(&format!(
        r#"(
    run: (duration: Time(1.0), dt: Auto(steps_per_collision: 50)),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: {KN}), damping: Restitution(0.3),
                  tangential: Spring(mu_s: 0.5), {extra}),
    }},
    effects: [WallContact, Gravity(g: ({}, {}, {}))],
    bodies: [(name: "b", material: "glass",
              source: Spheres([(position: ({}, {}, {}), radius: {R})]))],
    walls: [{walls}],
)"#,
        g.x, g.y, g.z, pos.x, pos.y, pos.z
    ))
}

fn run_for(s: &mut Simulation, t: f64) {
    let end = s.res.clock.time + t;
    while s.res.clock.time < end {
        s.step().unwrap();
    }
}

/// The sphere's overlap with wall 0 now.
fn overlap(s: &Simulation) -> f64 {
    let x = s.res.state.dy[0].pos;
    R - s.res.walls.nearest(0, x).dist
}

fn assert_rests_at(walls: &str, pos: DVec3, expect: f64, what: &str) {
    let mut s = one_sphere(pos, walls, DVec3::new(0.0, 0.0, -9.81), "");
    s.prime().unwrap();
    run_for(&mut s, 0.05);
    let x = overlap(&s);
    let v = s.res.state.dy[0].vel.length();
    assert!(
        (x / expect - 1.0).abs() < 1e-3 && v < 1e-5,
        "{what}: overlap {x:e} m, expected {expect:e} (speed {v:e} m/s)"
    );
}

#[test]
fn a_sphere_rests_on_each_primitive_at_mg_over_kn() {
    let mg_k = mass() * 9.81 / KN;
    assert_rests_at(
        r#"(material: "glass", shape: Rectangle(center: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0),
              u: (1.0, 1.0, 0.0), half_u: 0.01, half_v: 0.005))"#,
        DVec3::new(0.002, 0.001, R),
        mg_k,
        "rectangle",
    );
    assert_rests_at(
        r#"(material: "glass", shape: Disk(center: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0),
              radius: 0.02, inner_radius: 0.005))"#,
        DVec3::new(0.01, 0.0, R),
        mg_k,
        "annulus",
    );
    // On top of a horizontal post, and at the bottom of a horizontal drum.
    assert_rests_at(
        r#"(material: "glass", shape: Cylinder(axis_point: (-0.02, 0.0, 0.0), axis: (1.0, 0.0, 0.0),
              radius: 0.01, length: 0.04, side: Outer))"#,
        DVec3::new(0.0, 0.0, 0.01 + R),
        mg_k,
        "cylinder, outer side",
    );
    assert_rests_at(
        r#"(material: "glass", shape: Cylinder(axis_point: (-0.02, 0.0, 0.0), axis: (1.0, 0.0, 0.0),
              radius: 0.01, length: 0.04, side: Inner, caps: Both))"#,
        DVec3::new(0.0, 0.0, -0.01 + R),
        mg_k,
        "cylinder, inner side",
    );
    // On a cone lying on its flank: tilted by its half-angle β so that its
    // top generator runs level along x through the origin.
    let (r0, r1, len) = (0.012f64, 0.004f64, 0.03f64);
    let beta = ((r0 - r1) / len).atan();
    let b = r0 * DVec3::new(beta.sin(), 0.0, -beta.cos());
    let a = DVec3::new(beta.cos(), 0.0, beta.sin());
    let generator = len.hypot(r0 - r1);
    assert_rests_at(
        &format!(
            r#"(material: "glass", shape: Cone(axis_point: ({}, 0.0, {}), axis: ({}, 0.0, {}),
              radius_start: {r0}, radius_end: {r1}, length: {len}, side: Outer))"#,
            b.x, b.z, a.x, a.z
        ),
        DVec3::new(0.5 * generator, 0.0, R),
        mg_k,
        "cone flank",
    );
    // On the top face of the shipped cube mesh, 2 cm across.
    assert_rests_at(
        r#"(material: "glass", shape: Mesh(file: "scenes/meshes/cube.stl", scale: 0.02,
              offset: (-0.01, -0.01, -0.02)))"#,
        DVec3::new(0.003, -0.002, R),
        mg_k,
        "mesh (cube top)",
    );
}

/// Roll a sphere along +x under gravity tilted by 10° over the edge of
/// wall 0, where its closest feature passes from a face to an edge or rim:
/// the contact's tangential spring must carry on through that switch (not
/// restart empty, which would drop the friction force to zero in one
/// step), and the friction force must change there no faster than it does
/// on the face.
fn rolls_over_seam_smoothly(walls: &str, start: DVec3, seam_x: f64, what: &str) {
    let tilt = 10f64.to_radians();
    let g = 9.81 * DVec3::new(tilt.sin(), 0.0, -tilt.cos());
    let mut s = one_sphere(start, walls, g, "");
    s.prime().unwrap();
    let mg = mass() * 9.81;
    // (x, |S|, friction force) per step while in contact.
    let mut rows: Vec<(f64, f64, f64)> = Vec::new();
    for _ in 0..400_000 {
        s.step().unwrap();
        let x = s.res.state.dy[0].pos;
        let wl = &s.res.contacts.wall_pairs;
        let Some(k) = wl.hist.iter().position(|h| h.active) else {
            if x.x > seam_x {
                break;
            }
            continue;
        };
        let f = wl.out[k].f;
        let n = s.res.walls.nearest(0, x).n;
        rows.push((x.x, wl.hist[k].s.length(), (f - f.dot(n) * n).length()));
    }
    let at = rows
        .iter()
        .position(|r| r.0 > seam_x)
        .unwrap_or_else(|| panic!("{what}: the sphere must reach the seam in contact"));
    assert!(
        rows.len() > at + 50,
        "{what}: the contact must last past the seam"
    );
    let jump = |k: usize| (rows[k].2 - rows[k - 1].2).abs();
    let on_face = (at - 20..at).map(jump).fold(0.0, f64::max);
    let at_seam = (at..at + 3).map(jump).fold(0.0, f64::max);
    let (s_before, s_after) = (rows[at - 1].1, rows[at].1);
    assert!(
        rows[at - 1].2 > 0.01 * mg,
        "{what}: friction must act as it rolls ({:e} N)",
        rows[at - 1].2
    );
    assert!(
        (s_after - s_before).abs() < 0.02 * s_before,
        "{what}: the tangential spring goes from {s_before:e} to {s_after:e} m at the seam"
    );
    assert!(
        at_seam < 2.0 * on_face + 1e-3 * mg,
        "{what}: friction changes by {at_seam:e} N a step at the seam, {on_face:e} on the face"
    );
}

#[test]
fn tangential_history_continues_over_a_rectangle_edge() {
    rolls_over_seam_smoothly(
        r#"(material: "glass", shape: Rectangle(center: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0),
              u: (1.0, 0.0, 0.0), half_u: 0.01, half_v: 0.01))"#,
        DVec3::new(0.005, 0.0, R - 1e-8),
        0.01,
        "rectangle edge",
    );
}

#[test]
fn tangential_history_continues_over_a_cylinder_cap_seam() {
    // A standing post with a closed top: from the cap over its rim.
    rolls_over_seam_smoothly(
        r#"(material: "glass", shape: Cylinder(axis_point: (0.0, 0.0, -0.02), axis: (0.0, 0.0, 1.0),
              radius: 0.01, length: 0.02, side: Outer, caps: End))"#,
        DVec3::new(0.005, 0.0, R - 1e-8),
        0.01,
        "cylinder cap rim",
    );
}

fn drum_carries_at_surface_speed(rolling: &str) {
    // A drum of radius 2 cm about y at 5 rad/s; the sphere starts at rest at
    // the bottom and friction brings its contact point to the wall's speed.
    let (rd, w) = (0.02, 5.0);
    let mut s = one_sphere(
        DVec3::new(0.0, 0.0, -rd + R),
        &format!(
            r#"(material: "glass", angular_velocity: (0.0, {w}, 0.0),
              shape: Cylinder(axis_point: (0.0, -0.01, 0.0), axis: (0.0, 1.0, 0.0),
              radius: {rd}, length: 0.02, side: Inner))"#
        ),
        DVec3::new(0.0, 0.0, -9.81),
        rolling,
    );
    s.prime().unwrap();
    run_for(&mut s, 0.5);
    let d = &s.res.state.dy[0];
    let h = s.res.walls.nearest(0, d.pos);
    let contact = d.vel + d.omega.cross(h.q - d.pos);
    let wall = s.res.walls.velocity_at(0, h.q);
    assert!(
        (wall.length() - w * rd).abs() < 1e-9 * w * rd,
        "the wall's surface speed is ω R"
    );
    assert!(
        (contact - wall).length() < 1e-3 * w * rd,
        "contact point {contact:?} vs wall surface {wall:?}"
    );
    // The sphere spins with the drum: r ω_p = R ω for rolling without slip.
    assert!(d.omega.y > 0.9 * w * rd / R, "spin {:?}", d.omega);
    assert!(s.res.walls.angle[0] > 0.99 * w * 0.5);
}

#[test]
fn a_rotating_drum_carries_a_sphere_at_its_surface_speed() {
    drum_carries_at_surface_speed("");
}

fn ledger_closes_with_a_turning_wall(rolling: &str) {
    // Spinning up a sphere in a drum takes energy from the drum: the wall
    // work must pay for the kinetic energy plus what friction dissipated.
    let mut s = one_sphere(
        DVec3::new(0.0, 0.0, -0.02 + R),
        r#"(material: "glass", angular_velocity: (0.0, 5.0, 0.0),
          shape: Cylinder(axis_point: (0.0, -0.01, 0.0), axis: (0.0, 1.0, 0.0),
          radius: 0.02, length: 0.02, side: Inner))"#,
        DVec3::new(0.0, 0.0, -9.81),
        rolling,
    );
    s.prime().unwrap();
    run_for(&mut s, 0.3);
    let l = sinter::engine::ledger::report(&mut s.res);
    assert!(l.work_walls > 1e-7, "the drum did work: {}", l.work_walls);
    assert!(
        l.residual_in_play.abs() < 1e-3,
        "ledger closes to {:e} (wall work {:e} J)",
        l.residual_in_play,
        l.work_walls
    );
}

#[test]
fn the_ledger_counts_the_work_of_a_turning_wall() {
    ledger_closes_with_a_turning_wall("");
    ledger_closes_with_a_turning_wall("rolling: Beta(mu_r: 0.1)");
    ledger_closes_with_a_turning_wall("rolling: ConstantTorque(mu_r: 0.1)");
}

/// Beads tumbling in a closed drum turning about y, with a plate sliding
/// through it and a turning mesh: every moving primitive at once.
fn drum_scene(steps: u64, checkpoint: Option<u64>) -> String {
    let checkpoint = checkpoint.map_or(String::new(), |c| format!("checkpoint_every: Steps({c}),"));
    format!(
        r#"(
    run: (duration: Steps({steps}), dt: Auto(steps_per_collision: 30), output_interval: Steps(1000),
          log_interval: Steps(100), {checkpoint} seed: 5),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 2e4), damping: Restitution(0.5),
                  tangential: Spring(mu_s: 0.5), rolling: Beta(mu_r: 0.05)),
    }},
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [(name: "beads", material: "glass",
              source: RandomPacking(count: 300, radius: Uniform(1.3e-3, 1.6e-3),
                                    min: (-0.02, -0.0135, -0.012), max: (0.02, 0.0135, 0.02), speed: 1.0))],
    walls: [
        (name: "drum", material: "glass", angular_velocity: (0.0, 6.0, 0.0),
         shape: Cylinder(axis_point: (0.0, -0.015, 0.0), axis: (0.0, 1.0, 0.0), radius: 0.03,
                         length: 0.03, side: Inner, caps: Both)),
        (name: "paddle", material: "glass", velocity: (0.0, 0.0, 0.3),
         shape: Rectangle(center: (0.0, 0.0, -0.018), normal: (1.0, 0.0, 0.0), u: (0.0, 1.0, 0.0),
                          half_u: 0.01, half_v: 0.004)),
        (name: "cube", material: "glass", angular_velocity: (0.0, 0.0, 20.0),
         shape: Mesh(file: "{cube}", scale: 0.006, offset: (0.01, -0.003, -0.02))),
    ],
)"#,
        cube = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/meshes/cube.stl")
    )
}

fn run_drum(threads: usize, parallel: Option<bool>) -> (String, Vec<DVec3>) {
    sinter::cli::with_threads(Some(threads), || {
        let mut s = common::sim(&drum_scene(3000, None));
        if let Some(p) = parallel {
            s.res.params.parallel = p;
        }
        s.prime().unwrap();
        let mut touched = [0usize; 3];
        // Every step's wall forces and torques, summed in a fixed order.
        let mut w = vec![DVec3::ZERO; 6];
        for _ in 0..3000 {
            s.step().unwrap();
            for k in 0..3 {
                w[k] += s.res.walls.force[k];
                w[3 + k] += s.res.walls.torque[k];
            }
            let wl = &s.res.contacts.wall_pairs;
            for (k, h) in wl.hist.iter().enumerate() {
                if h.active {
                    touched[wl.wall[k] as usize] += 1;
                }
            }
        }
        assert!(
            touched.iter().all(|&t| t > 20),
            "beads must touch every wall (contact-steps, by name order: cube, drum, paddle): {touched:?}"
        );
        (
            sinter::io::output::particles_csv(&s.res, &Default::default()),
            w,
        )
    })
    .unwrap()
}

#[test]
fn moving_primitives_are_identical_for_any_thread_count() {
    let a = run_drum(1, None);
    let b = run_drum(2, None);
    let c = run_drum(2, Some(true));
    assert!(a == b, "1 and 2 threads differ");
    assert!(a == c, "the parallel kernel path differs");
    assert!(a.1.iter().all(|v| v.is_finite()) && a.1.iter().all(|v| *v != DVec3::ZERO));
}

#[test]
fn moving_primitives_resume_bit_identically() {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("walls-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("drum.ron");
    std::fs::write(&scene, drum_scene(3000, Some(1000))).unwrap();
    let exe = env!("CARGO_BIN_EXE_sinter");
    let full = d.join("full");
    let o = std::process::Command::new(exe)
        .args(["run", "--quiet", "--out"])
        .arg(&full)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let part = d.join("part");
    let loaded = sinter::scene::load(&scene, &[]).unwrap();
    let mut sim = Simulation::new(
        loaded,
        &sinter::engine::sim::RunOptions {
            out_dir: Some(part.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    sim.end_step = 1500;
    sim.run(|_| {}).unwrap();
    assert!(sim.res.walls.angle[0] > 0.0);
    sinter::engine::checkpoint::write(&mut sim, &part.join("at1500.bin")).unwrap();
    drop(sim);
    let o = std::process::Command::new(exe)
        .args(["resume", "--quiet"])
        .arg(part.join("at1500.bin"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["particles.csv", "walls.csv", "energy.csv"] {
        let (x, y) = (
            std::fs::read(full.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between the uninterrupted and the resumed run"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
