//! `sinter report`: the closed forms it rests on (σ_t = 2F/(πDL), Spearman's
//! ρ), the paper's tables as embedded, and both reports end to end on real
//! sweeps run by the binary: small ones, so the numbers are checked against
//! the sweep's own `sweep.csv` and `walls.csv`, not against constants.

use std::path::{Path, PathBuf};
use std::process::Command;

use sinter::tools::report::{
    self, PAPER_TABLE1, PAPER_TABLE2, WallHistory, fractional_ranks, paper_point, spearman,
    tensile_strength,
};

fn sinter(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sinter"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("sinter runs")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinter-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

fn ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "exit {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 10_000)
}

#[test]
fn tensile_strength_is_the_brazilian_closed_form() {
    // 2F/(πDL) for F = 250 N, D = 25 mm, L = 10 mm: 636.6198 kPa.
    let s = tensile_strength(250.0, 25e-3, 10e-3);
    assert!((s - 636_619.772_367_581_4).abs() < 1e-6, "{s}");
    // Linear in F, inverse in D and L.
    assert!((tensile_strength(500.0, 25e-3, 10e-3) / s - 2.0).abs() < 1e-14);
    assert!((tensile_strength(250.0, 50e-3, 10e-3) / s - 0.5).abs() < 1e-14);
}

#[test]
fn spearman_matches_hand_values_with_ties() {
    assert_eq!(
        fractional_ranks(&[10.0, 30.0, 20.0, 20.0]),
        vec![1.0, 4.0, 2.5, 2.5]
    );
    let rho = |a: &[f64], b: &[f64]| spearman(a, b).unwrap();
    assert!((rho(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 30.0, 40.0]) - 1.0).abs() < 1e-12);
    assert!((rho(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
    // d = (0, 1, -1, 0) without ties: ρ = 1 − 6·2/(4·15) = 0.8.
    assert!((rho(&[1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 2.0, 4.0]) - 0.8).abs() < 1e-12);
    // Constant data has no rank correlation.
    assert!(spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_none());
}

#[test]
fn embedded_paper_tables_are_consistent() {
    // Table 1 is printed best first; the eight unbroken points tie at the top.
    for w in PAPER_TABLE1.windows(2) {
        assert!(w[0].mean_a <= w[1].mean_a);
    }
    assert_eq!(
        PAPER_TABLE1.iter().filter(|p| p.mean_a == 0.714857).count(),
        8
    );
    // Every Table 2 run is at a Table 1 point, best first, within the paper's friction grid.
    for w in PAPER_TABLE2.windows(2) {
        assert!(w[0].a <= w[1].a);
    }
    for b in PAPER_TABLE2 {
        assert!(
            paper_point(b.x_mm * 1e-3, b.y_mm * 1e-3).is_some(),
            "{b:?} not in Table 1"
        );
        assert!((0.140..=0.148).contains(&b.mu_s));
    }
    // Lookup is by position within 1 µm, not by row order.
    assert_eq!(paper_point(-6.75735e-3, -2.75084e-3), Some(6));
    assert_eq!(paper_point(-6.75735e-3 + 2e-6, -2.75084e-3), None);
}

/// Two Table 1 points × two μ_s of the 78 m/s impact, shortened: a real sweep,
/// scored against the experiment by the sweep itself.
#[test]
fn impact_report_tables_agree_with_the_sweep() {
    let dir = temp_dir("impact");
    let sweep = dir.join("sweep.ron");
    std::fs::write(
        &sweep,
        format!(
            r#"Sweep(
    name: "report test",
    base: "{base}",
    experiment: "{exp}",
    params: Product([
        Param(path: "projectiles[0].aim", values: [(-6.75735e-3, -2.75084e-3), (-1.28281e-3, 0.0986582e-3)]),
        Param(path: "materials.glass.tangential.mu_s", values: [0.02, 0.141]),
    ]),
)"#,
            base = scenes().join("impact78.ron").display(),
            exp = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("data/experiment1_fragments.csv")
                .display(),
        ),
    )
    .unwrap();
    let out = dir.join("out");
    ok(&sinter(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let o = sinter(&["report", "impact", out.to_str().unwrap(), "--paper"]);
    ok(&o);
    let md = std::fs::read_to_string(out.join("report/report.md")).expect("report.md");
    assert!(is_png(&out.join("report/fig7.png")), "fig7.png");
    let svg = std::fs::read_to_string(out.join("report/fig7.svg")).expect("fig7.svg");
    assert!(svg.contains("<svg") && svg.contains("</svg>"));

    // The per-point mean of A in the report is the mean of sweep.csv's column.
    let r = report::impact(&out, true).expect("report");
    let csv = report::Csv::read(&out.join("sweep.csv")).expect("sweep.csv");
    let ca = csv.require("fidelity_A").unwrap();
    let a: Vec<f64> = (0..csv.rows.len())
        .map(|r| csv.number(r, ca).unwrap().expect("scored"))
        .collect();
    assert_eq!(a.len(), 4);
    for v in &a {
        assert!((0.0..=1.0).contains(v), "A = {v}");
    }
    let means: Vec<f64> = r.points.iter().map(|p| p.mean_a).collect();
    assert_eq!(means.len(), 2);
    let mut expected = [(a[0] + a[1]) / 2.0, (a[2] + a[3]) / 2.0];
    let mut got = [means[0], means[1]];
    expected.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    for (e, g) in expected.iter().zip(got) {
        assert!((e - g).abs() < 1e-12, "⟨A⟩ {g} vs sweep.csv {e}");
    }
    // Both points are paper points and the paper's values are set beside ours.
    assert!(md.contains("0.131877") && md.contains("0.714857"), "{md}");
    assert!(md.contains("Table 2"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Fast plate speeds of the Brazilian test with both tensile criteria: the
/// report's F_max is the peak of each run's walls.csv, σ_t its closed form.
#[test]
fn brazilian_report_reads_the_plate_forces() {
    let dir = temp_dir("brazilian");
    let sweep = dir.join("sweep.ron");
    let target = scenes().join("target");
    std::fs::write(
        &sweep,
        format!(
            r#"Sweep(
    name: "fast brazilian",
    base: "{base}",
    params: Product([
        List([
            Param(path: "walls[0].velocity", values: [(0.0, 0.0, -1e-2), (0.0, 0.0, -2e-2)]),
            Param(path: "walls[1].velocity", values: [(0.0, 0.0, 1e-2), (0.0, 0.0, 2e-2)]),
            Param(path: "run.duration", values: [Time(0.05), Time(0.025)]),
            Param(path: "run.log_interval", values: [Time(5e-5), Time(2.5e-5)]),
        ]),
        Param(path: "bodies[0].source",
              values: [File("{strain}"), File("{stress}")]),
    ]),
)"#,
            base = scenes().join("brazilian/brazilian.ron").display(),
            strain = target.join("target.body.ron").display(),
            stress = target.join("target_stress.body.ron").display(),
        ),
    )
    .unwrap();
    let out = dir.join("out");
    ok(&sinter(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    ok(&sinter(&["report", "brazilian", out.to_str().unwrap()]));
    let md = std::fs::read_to_string(out.join("report/report.md")).expect("report.md");
    for f in ["strength_vs_speed.png", "force_displacement.png"] {
        assert!(is_png(&out.join("report").join(f)), "{f}");
    }
    assert!(
        md.contains("| 20 | strain |") && md.contains("| 40 | stress |"),
        "{md}"
    );

    let r = report::brazilian(&out, &Default::default()).expect("report");
    assert_eq!(r.runs.len(), 4);
    for run in &r.runs {
        let walls = out.join("runs").join(&run.folder).join("walls.csv");
        let hist = WallHistory::read(&walls).expect("walls.csv");
        let peak = hist.rows.iter().map(|r| r.2).fold(0.0, f64::max);
        assert!(
            peak > 1.0,
            "{}: the plates never loaded the target",
            run.folder
        );
        assert!(
            (run.f_max - peak).abs() <= 1e-12 * peak,
            "{}: F_max {} vs walls.csv peak {peak}",
            run.folder,
            run.f_max
        );
        let d = run.diameter;
        let l = run.thickness;
        assert!((d - 28.34e-3).abs() < 0.05e-3 && (l - 12.13e-3).abs() < 0.05e-3);
        assert!((run.sigma_t - tensile_strength(peak, d, l)).abs() <= 1e-9 * run.sigma_t);
    }
    // Bad overrides are refused before anything is read.
    let o = sinter(&[
        "report",
        "brazilian",
        out.to_str().unwrap(),
        "--diameter",
        "-1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_on_a_missing_sweep_fails_cleanly() {
    let dir = temp_dir("missing");
    let o = sinter(&["report", "impact", dir.join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("nothing"), "{err}");
    assert!(!dir.join("nothing").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A broken `sweep.csv` is bad input (exit 2) named by file, line and
/// column, and nothing is written.
#[test]
fn report_names_the_line_and_column_of_a_broken_sweep_csv() {
    let dir = temp_dir("broken-csv");
    let header = "index,folder,projectiles[0].aim,status,steps,simulated_time,wall_seconds,fragments,largest_remnant_fraction,fidelity_A,detail";
    let good = "0,run0,\"(0.001, 0.002)\",completed,10,1e-3,0.1,3,0.5,0.25,";
    let cases = [
        (
            "0,run0,\"(0.001, 0.002)\",completed,10,1e-3,0.1,3,0.5,abc,",
            "sweep.csv:3: `fidelity_A` = `abc` is not a number",
        ),
        (
            "0,run0,completed,10",
            "sweep.csv:3: 4 fields, but the header has 11",
        ),
        (
            "x,run0,\"(0.001, 0.002)\",completed,10,1e-3,0.1,3,0.5,0.25,",
            "sweep.csv:3: `index` = `x` is not a run index",
        ),
    ];
    for (k, (row, expected)) in cases.iter().enumerate() {
        let sweep = dir.join(format!("s{k}"));
        std::fs::create_dir_all(&sweep).unwrap();
        std::fs::write(
            sweep.join("sweep.csv"),
            format!("{header}\n{good}\n{row}\n"),
        )
        .unwrap();
        let o = sinter(&["report", "impact", sweep.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(expected), "`{expected}` not in {err}");
        assert!(!sweep.join("report").exists());
    }
    let sweep = dir.join("nocol");
    std::fs::create_dir_all(&sweep).unwrap();
    std::fs::write(
        sweep.join("sweep.csv"),
        "index,folder,status\n0,run0,completed\n",
    )
    .unwrap();
    let o = sinter(&["report", "impact", sweep.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sweep.csv:1: no column `fidelity_A` (columns: index, folder, status)"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The discrimination report on two readings × two points of impact 1 and
/// a fast Brazilian test: its per-reading numbers are sweep.csv's, and the
/// two readings differ as the full study found (releasing a broken pair's
/// overlap shatters the target that the contact-radii rule leaves nearly whole).
#[test]
fn discrimination_report_sets_the_readings_side_by_side() {
    let dir = temp_dir("discrimination");
    let readings = r#"List([
            Param(path: "name", values: ["\"paper\"", "\"release\""]),
            Param(path: "materials.glass.bond", values: [(), (after_break: Release)]),
        ])"#;
    let impact = dir.join("impact.ron");
    std::fs::write(
        &impact,
        format!(
            r#"Sweep(
    name: "discrimination impact test",
    base: "{base}",
    experiment: "{exp}",
    params: Product([
        {readings},
        Param(path: "projectiles[0].aim", values: [(-6.75735e-3, -2.75084e-3), (-1.28281e-3, 0.0986582e-3)]),
    ]),
)"#,
            base = scenes().join("impact78.ron").display(),
            exp = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("data/experiment1_fragments.csv")
                .display(),
        ),
    )
    .unwrap();
    // Brazilian sweeps share the fast plate settings; `set` adds to them.
    let plate_sweep = |file: &str, name: &str, set: &str, params: &str| {
        let path = dir.join(file);
        std::fs::write(
            &path,
            format!(
                r#"Sweep(
    name: "{name}",
    base: "{base}",
    set: [{set}"walls[0].velocity=(0.0, 0.0, -2e-2)", "walls[1].velocity=(0.0, 0.0, 2e-2)",
          "run.duration=Time(0.025)", "run.log_interval=Time(2.5e-5)"],
    params: {params},
)"#,
                base = scenes().join("brazilian/brazilian.ron").display(),
            ),
        )
        .unwrap();
        path
    };
    let plates = plate_sweep(
        "plates.ron",
        "discrimination plates test",
        "",
        &format!("Product([{readings}])"),
    );
    // A sweep of one reading that names it in `set`, not as a parameter.
    let solo = plate_sweep(
        "solo.ron",
        "discrimination one named reading",
        r#""name=\"solo\"", "#,
        r#"Param(path: "run.seed", values: [7])"#,
    );
    let study = dir.join("study");
    for (file, sub) in [
        (&impact, "impact1"),
        (&plates, "brazilian"),
        (&solo, "solo"),
    ] {
        ok(&sinter(&[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            study.join(sub).to_str().unwrap(),
            "--quiet",
        ]));
    }
    ok(&sinter(&[
        "report",
        "discrimination",
        study.to_str().unwrap(),
    ]));
    let md = std::fs::read_to_string(study.join("report/discrimination.md")).expect("md");
    assert!(md.contains("`paper`") && md.contains("`release`"), "{md}");
    assert!(is_png(&study.join("report/impact1_A.png")));

    let r = report::discrimination(&study).expect("report");
    assert_eq!(r.impacts.len(), 1);
    assert_eq!(r.plates.len(), 2);
    let named: Vec<&str> = r.plates[1].2.iter().map(|x| x.reading.as_str()).collect();
    assert_eq!(named, ["solo"], "the reading named in the sweep's set");
    assert!(
        !md.contains("solo: no `name`"),
        "a reading named in `set` needs no note: {md}"
    );
    let csv = report::Csv::read(&study.join("impact1/sweep.csv")).expect("sweep.csv");
    let (cn, cf, ca) = (
        csv.require("name").unwrap(),
        csv.require("fragments").unwrap(),
        csv.require("fidelity_A").unwrap(),
    );
    let rows = &r.impacts[0].2;
    assert_eq!(rows.len(), 2);
    for x in rows {
        let mine: Vec<usize> = (0..csv.rows.len())
            .filter(|&k| csv.rows[k].1[cn].trim_matches('"') == x.reading)
            .collect();
        assert_eq!(x.runs, mine.len());
        let frags: Vec<f64> = mine
            .iter()
            .map(|&k| csv.number(k, cf).unwrap().unwrap())
            .collect();
        let whole = frags.iter().filter(|&&f| f == 1.0).count();
        assert_eq!(x.whole_points, whole, "{}", x.reading);
        let mean_f = frags.iter().sum::<f64>() / frags.len() as f64;
        assert!((x.mean_fragments - mean_f).abs() < 1e-12);
        let best = mine
            .iter()
            .map(|&k| csv.number(k, ca).unwrap().unwrap())
            .fold(f64::INFINITY, f64::min);
        assert_eq!(x.best.unwrap().0, best);
    }
    let (paper, release) = (&rows[0], &rows[1]);
    assert!(
        release.mean_fragments > 3.0 * paper.mean_fragments,
        "release {} vs paper {} fragments",
        release.mean_fragments,
        paper.mean_fragments
    );
    // Plates: one run per reading, σ_t from its own walls.csv peak.
    let p = &r.plates[0].2;
    assert_eq!(p.len(), 2);
    for run in p {
        assert!(
            run.sigma_t > 0.0 && (run.speed - 0.04).abs() < 1e-6,
            "{run:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny funnel pour: 150 beads onto 13 × 13 fixed ones, soft enough to
/// settle in a few seconds of wall time.
const TINY_PILE: &str = r#"(
    name: "tiny pile",
    run: (duration: Time(0.4), dt: Auto(steps_per_collision: 20), output_interval: Time(0.1), seed: 3),
    materials: {
        "glass": (density: 2500.0, normal: Linear(k_n: 1000.0), damping: Restitution(0.4),
                  tangential: Spring(mu_s: 0.5), rolling: ConstantTorque(mu_r: 0.1)),
    },
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [
        (name: "beads", material: "glass",
         source: RandomPacking(count: 150, radius: Uniform(0.9e-3, 1.1e-3),
                               min: (-0.007, -0.007, 0.03), max: (0.007, 0.007, 0.045))),
        (name: "floor", material: "glass", motion: Fixed(),
         source: Lattice(radius: 1.0e-3, origin: (-0.0126, -0.0126, -1.0e-3), counts: (13, 13, 1),
                         spacing: 2.1e-3, jitter: 0.1)),
    ],
    walls: [
        (name: "funnel", material: "glass",
         shape: Cone(axis_point: (0.0, 0.0, 0.012), axis: (0.0, 0.0, 1.0), radius_start: 0.005,
                     radius_end: 0.011, length: 0.012, side: Inner)),
        (name: "hold", material: "glass",
         shape: Cylinder(axis_point: (0.0, 0.0, 0.024), axis: (0.0, 0.0, 1.0), radius: 0.011,
                         length: 0.024, side: Inner)),
        (name: "catch", material: "glass", point: (0.0, 0.0, -0.02), normal: (0.0, 0.0, 1.0)),
    ],
)"#;

/// A tiny drum: 90 beads from a lattice, about a third of a drum of radius
/// 10 mm turning at 3 rad/s (Fr = 9.2e-3).
const TINY_DRUM: &str = r#"(
    name: "tiny drum",
    run: (duration: Time(0.6), dt: Auto(steps_per_collision: 20), output_interval: Time(0.05), seed: 3),
    materials: {
        "glass": (density: 2500.0, normal: Linear(k_n: 1000.0), damping: Restitution(0.4),
                  tangential: Spring(mu_s: 0.5), rolling: ConstantTorque(mu_r: 0.1)),
    },
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [
        (name: "beads", material: "glass",
         source: Lattice(radius: 1.0e-3, origin: (-0.00525, 0.00105, -0.007), counts: (6, 3, 5),
                         spacing: 2.1e-3, jitter: 0.05)),
    ],
    walls: [
        (name: "drum", material: "glass", angular_velocity: (0.0, 3.0, 0.0),
         shape: Cylinder(axis_point: (0.0, 0.0, 0.0), axis: (0.0, 1.0, 0.0), radius: 0.01,
                         length: 0.0062, side: Inner, caps: Both)),
    ],
)"#;

/// Writes `scene` and a one-run sweep of it into `dir`, runs the sweep and
/// returns its output folder.
fn tiny_sweep(dir: &Path, scene: &str) -> PathBuf {
    tiny_sweep_keeping(dir, scene, "Snapshots")
}

fn tiny_sweep_keeping(dir: &Path, scene: &str, keep: &str) -> PathBuf {
    std::fs::write(dir.join("scene.ron"), scene).unwrap();
    std::fs::write(
        dir.join("sweep.ron"),
        format!(
            r#"Sweep(name: "tiny", base: "scene.ron", keep: {keep}, params: Param(path: "run.seed", values: [3]))"#
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let o = sinter(&[
        "sweep",
        dir.join("sweep.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    ok(&o);
    out
}

#[test]
fn repose_report_measures_a_poured_pile() {
    let dir = temp_dir("repose");
    let out = tiny_sweep(&dir, TINY_PILE);
    let r = report::repose(&out, &report::PileOpts::default()).unwrap();
    assert_eq!(r.runs.len(), 1, "{:?}", r.notes);
    let run = &r.runs[0];
    // Every poured bead is in the pile, off the floor or still in the funnel.
    assert_eq!(run.beads + run.off_floor + run.in_funnel, 150);
    assert!(run.beads > 100, "{run:?}");
    let p = &run.pile;
    // A pile of frictional, rolling-resisted beads stands at some angle
    // well short of a vertical wall, and is wider than it is high.
    assert!(p.angle > 5.0 && p.angle < 45.0, "{p:?}");
    assert!(p.sectors.len() >= 3 && p.err > 0.0, "{p:?}");
    assert!(p.height > 2.0 * p.d && p.foot > p.height, "{p:?}");
    assert!(run.at_rest, "{run:?}");
    // The command writes the table (one row per run) and the plot.
    let o = sinter(&["report", "repose", out.to_str().unwrap()]);
    ok(&o);
    let md = std::fs::read_to_string(out.join("report/repose.md")).unwrap();
    assert_eq!(md.lines().filter(|l| l.starts_with("| 0000")).count(), 1);
    assert!(md.contains(&format!("{:.1}", p.angle)), "{md}");
    assert!(is_png(&out.join("report/repose.png")));
    // A bad option is bad input, and nothing is written.
    let o = sinter(&[
        "report",
        "repose",
        out.to_str().unwrap(),
        "--lo",
        "0.9",
        "--out",
        dir.join("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("bad").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn drum_report_averages_the_free_surface_angle() {
    let dir = temp_dir("drum");
    let out = tiny_sweep(&dir, TINY_DRUM);
    let r = report::drum(&out, &report::DrumOpts::default()).unwrap();
    assert_eq!(r.runs.len(), 1, "{:?}", r.notes);
    let run = &r.runs[0];
    // ω²R/g from the scene's drum.
    assert!((run.froude - 9.0 * 0.01 / 9.81).abs() < 1e-12, "{run:?}");
    // Snapshots every 50 ms from 40 % of 0.6 s: 0.25, 0.30, …, 0.60.
    assert_eq!(run.snapshots, 8, "{run:?}");
    assert!(run.window.0 >= 0.24 - 1e-9);
    // The bed is dragged up the rising side: a tilted surface, not a flat
    // one, and short of vertical.
    assert!(run.angle > 10.0 && run.angle < 60.0, "{run:?}");
    assert!(run.fill > 0.2 && run.fill < 0.45, "{run:?}");
    let o = sinter(&["report", "drum", out.to_str().unwrap()]);
    ok(&o);
    assert!(is_png(&out.join("report/drum.png")));
    let md = std::fs::read_to_string(out.join("report/drum.md")).unwrap();
    assert!(md.contains(&format!("{:.1}", run.angle)), "{md}");
    // A sweep that kept only the final states says what to keep instead.
    let lean = temp_dir("drum-lean");
    let out = tiny_sweep_keeping(&lean, TINY_DRUM, "Final");
    let o = sinter(&["report", "drum", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("snapshots.csv") && e.contains("keep: Snapshots"),
        "{e}"
    );
    assert!(!out.join("report").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&lean);
}
