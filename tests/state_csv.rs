//! `source: Csv("state.csv")`: a body's spheres from a CSV table (the form
//! for large explicit states). The same spheres as a RON `Spheres([...])`
//! list and as a CSV give bit-identical runs; sinter's own `particles.csv`
//! loads as it is; bad tables are refused at file:line:column, naming the
//! column and what is valid, with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn tmp(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("state-csv-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sinter(args: &[&str], dir: &Path) -> Output {
    Command::new(exe())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn scene(source: &str) -> String {
    format!(
        r#"(
    run: (duration: Steps(300), dt: Auto(steps_per_collision: 50), seed: 1),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.5, c_t: 1.16)),
        "steel": (density: 7800.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16)),
    }},
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [(name: "bed", material: "glass", source: {source})],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
)"#
    )
}

/// 27 touching, moving, spinning beads with exactly representable and
/// awkward numbers; the middle one steel with its mass given.
fn spheres() -> Vec<[f64; 11]> {
    let mut v = Vec::new();
    for k in 0..27 {
        let (x, y, z) = ((k % 3) as f64, ((k / 3) % 3) as f64, (k / 9) as f64);
        let r = 2.4e-3 * (1.0 + 0.01 * (k as f64).sin());
        v.push([
            x * 4.7e-3 + 1e-17 * k as f64,
            y * 4.7e-3,
            2.5e-3 + z * 4.7e-3,
            0.01 * (k as f64).cos(),
            -0.02,
            0.0,
            1.0 / 3.0,
            0.0,
            -(k as f64) * 0.1,
            r,
            if k == 13 { 4.4e-4 } else { f64::NAN },
        ]);
    }
    v
}

#[test]
fn the_same_spheres_as_a_list_and_as_a_table_run_bit_identically() {
    let d = tmp("same");
    let mut list = String::from("Spheres([\n");
    let mut csv = String::from("x,y,z,vx,vy,vz,wx,wy,wz,radius,mass,material,note\n");
    for (k, s) in spheres().iter().enumerate() {
        let mat = if k == 13 { "steel" } else { "" };
        let mass = if s[10].is_nan() {
            String::new()
        } else {
            format!("{}", s[10])
        };
        list.push_str(&format!(
            "(position: ({:?}, {:?}, {:?}), velocity: ({:?}, {:?}, {:?}), angular_velocity: ({:?}, {:?}, {:?}), radius: {:?}{}{}),\n",
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9],
            if mass.is_empty() { String::new() } else { format!(", mass: {mass}") },
            if mat.is_empty() { String::new() } else { format!(", material: \"{mat}\"") },
        ));
        csv.push_str(&format!(
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{mass},{mat},\"a, b\"\n",
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9]
        ));
    }
    list.push_str("])");
    std::fs::write(d.join("list.ron"), scene(&list)).unwrap();
    std::fs::create_dir_all(d.join("data")).unwrap();
    std::fs::write(d.join("data/state.csv"), &csv).unwrap();
    std::fs::write(d.join("table.ron"), scene(r#"Csv("data/state.csv")"#)).unwrap();
    for s in ["list", "table"] {
        let o = sinter(&["run", &format!("{s}.ron"), "--out", s, "--quiet"], &d);
        assert!(o.status.success(), "{s}: {}", text(&o));
    }
    for f in ["particles.csv", "energy.csv"] {
        let a = std::fs::read(d.join("list").join(f)).unwrap();
        let b = std::fs::read(d.join("table").join(f)).unwrap();
        assert!(a == b, "{f} differs between the list and the table");
    }
    // sinter's own final state loads as a table (its id, body, fragment …
    // columns are ignored) and is the state the next run starts from.
    std::fs::write(
        d.join("again.ron"),
        scene(r#"Csv("table/particles.csv")"#)
            .replace("Steps(300)", "Steps(1)")
            .replace("seed: 1)", "seed: 1, output_interval: Steps(1))"),
    )
    .unwrap();
    let o = sinter(&["run", "again.ron", "--out", "again", "--quiet"], &d);
    assert!(o.status.success(), "{}", text(&o));
    let rows = |p: &Path| -> Vec<Vec<String>> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let before = rows(&d.join("table/particles.csv"));
    let start = rows(&d.join("again/particles-000000.csv"));
    assert_eq!(before.len(), start.len());
    for (a, b) in before.iter().zip(&start) {
        // v, ω, radius, mass, material: the same text, so the same bits.
        assert_eq!(a[4..13], b[4..13]);
        // Positions pass through the body transform about the centre of
        // mass: within a few rounding units of 1e-2 m.
        for c in 1..4 {
            let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
            assert!((x - y).abs() <= 1e-17, "{x} vs {y}");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_table_is_refused_at_its_cell_with_nothing_written() {
    let d = tmp("bad");
    let cases: [(&str, &str, &[&str]); 7] = [
        (
            "x,y,radius\n0,0,1e-3\n",
            "state.csv:1:1",
            &["no column z", "x, y, z and radius", "x, y, radius"],
        ),
        (
            "x,y,z,radius\n0,0,0,1e-3\n0, 0,abc,1e-3\n",
            "state.csv:3:6",
            &["`z`", "`abc` is not a finite number"],
        ),
        (
            "x,y,z,radius\n0,0,0,-1e-3\n",
            "state.csv:2:7",
            &["`radius`", "`-1e-3` is not a positive, finite number"],
        ),
        (
            "x,y,z,radius,material\n0,0,0,1e-3,gold\n",
            "state.csv:2:12",
            &["`material`", "unknown material \"gold\"", "glass, steel"],
        ),
        (
            "x,y,z,vx,vy,radius\n0,0,0,1,1,1e-3\n",
            "state.csv:1:1",
            &["vx, vy, vz come together", "only vx, vy"],
        ),
        (
            "x,y,z,radius\n0,0,,1e-3\n",
            "state.csv:2:5",
            &["`z`", "x, y and z must all be given"],
        ),
        ("x,y,z,radius\n", "state.csv", &["no spheres"]),
    ];
    std::fs::write(d.join("s.ron"), scene(r#"Csv("state.csv")"#)).unwrap();
    for (csv, at, says) in cases {
        std::fs::write(d.join("state.csv"), csv).unwrap();
        for args in [vec!["check", "s.ron"], vec!["run", "s.ron", "--out", "out"]] {
            let o = sinter(&args, &d);
            let e = text(&o);
            assert_eq!(o.status.code(), Some(2), "{csv:?}: {e}");
            assert!(e.contains(at), "{csv:?}: want {at}: {e}");
            for s in says {
                assert!(e.contains(s), "{csv:?}: want {s:?}: {e}");
            }
            assert!(!e.contains("panicked"), "{e}");
            assert!(!d.join("out").exists() && !d.join("runs").exists(), "{e}");
        }
    }
    std::fs::remove_file(d.join("state.csv")).unwrap();
    let o = sinter(&["check", "s.ron"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("state.csv") && text(&o).contains("file not found"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}
