//! `sinter accuracy --quick` end to end: it writes the report, every plot it
//! links (PNG and SVG) and results.json, the numbers in them are physically
//! sane, and `--only` reruns one part and keeps the others.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn sinter(args: &[&str], out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sinter"))
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("sinter runs")
}

fn temp_out(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinter-accuracy-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The linked plots of the report: `](accuracy-cost/NAME.png)`.
fn linked_plots(md: &str) -> Vec<String> {
    md.match_indices("](accuracy-cost/")
        .filter_map(|(i, m)| {
            let rest = &md[i + m.len()..];
            let stem = &rest[..rest.find('.')?];
            rest[stem.len()..]
                .starts_with(".png)")
                .then(|| stem.to_string())
        })
        .collect()
}

#[test]
fn quick_study_writes_a_sane_report_and_its_plots() {
    let out = temp_out("quick");
    let o = sinter(&["accuracy", "--quick"], &out);
    assert!(
        o.status.success(),
        "sinter accuracy --quick failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );

    let md = std::fs::read_to_string(out.join("accuracy-cost.md")).expect("report written");
    for (name, title) in sinter::tools::accuracy::PARTS {
        assert!(
            md.contains(&format!("## {title}")),
            "section {title} missing"
        );
        assert!(
            md.contains(&format!("sinter accuracy --only {name}")),
            "no regenerate command for {name}"
        );
    }
    assert!(md.contains("## 5. Recommended settings"));
    assert!(md.contains("Quick mode"), "quick results must say so");
    assert!(
        !md.contains("NaN") && !md.contains("inf s"),
        "non-finite numbers in the report"
    );
    let plots = linked_plots(&md);
    assert!(plots.len() >= 10, "only {} plots linked", plots.len());
    for p in &plots {
        let png = std::fs::read(out.join("accuracy-cost").join(format!("{p}.png")))
            .unwrap_or_else(|e| panic!("{p}.png: {e}"));
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
            "{p}.png is not a drawn PNG"
        );
        let svg = std::fs::read_to_string(out.join("accuracy-cost").join(format!("{p}.svg")))
            .unwrap_or_else(|e| panic!("{p}.svg: {e}"));
        assert!(
            svg.contains("<svg") && svg.contains("</svg>"),
            "{p}.svg is not an SVG"
        );
    }

    let doc: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("accuracy-cost/results.json")).expect("results.json"),
    )
    .expect("results.json parses");
    let parts = &doc["parts"];
    for (name, _) in sinter::tools::accuracy::PARTS {
        assert!(
            num(&parts[name]["wall_seconds"]) > 0.0,
            "{name}: no wall time"
        );
        assert_eq!(parts[name]["quick"], Value::Bool(true));
    }

    // 1. Restitution, duration, bond period and gas energy against closed forms.
    let rows = parts["steps"]["facts"]["rows"].as_array().expect("rows");
    let at = |n: f64| {
        rows.iter()
            .find(|r| num(&r["nominal"]) == n)
            .unwrap_or_else(|| panic!("no row at {n} steps per collision"))
    };
    let r50 = at(50.0);
    assert!(
        num(&r50["eps_mean"]).abs() < 5e-3,
        "mean ε_n error {}",
        r50["eps_mean"]
    );
    assert!(
        num(&r50["eps_worst"]) < 1.2 * num(&r50["bound_2ah"]),
        "worst ε_n error {} vs ±2αh {}",
        r50["eps_worst"],
        r50["bound_2ah"]
    );
    assert!(
        num(&r50["tau_worst"]) < 1e-3,
        "τ error {}",
        r50["tau_worst"]
    );
    assert!(num(&r50["bond_err"]).abs() < 1e-3);
    assert!(
        (num(&r50["bond_err"]) / num(&r50["bond_predicted"]) - 1.0).abs() < 0.05,
        "bond period error {} is not the leapfrog's {}",
        r50["bond_err"],
        r50["bond_predicted"]
    );
    assert!(
        num(&r50["gas_err"]) < 1e-3,
        "gas energy error {}",
        r50["gas_err"]
    );
    let (lo, hi) = (&rows[0], &rows[rows.len() - 1]);
    for key in ["eps_worst", "bond_err", "gas_err"] {
        assert!(
            num(&hi[key]).abs() < num(&lo[key]).abs(),
            "{key} must shrink with more steps per collision: {} → {}",
            lo[key],
            hi[key]
        );
    }
    for r in rows {
        for key in ["cost_pair", "cost_bond", "cost_gas"] {
            let c = num(&r[key]);
            assert!(c.is_finite() && c > 0.0, "{key} = {c}");
        }
    }
    assert!(
        num(&hi["cost_gas"]) > num(&lo["cost_gas"]),
        "finer steps must cost more"
    );

    // 2. Stiffness: overlap falls with k_n; outcomes are fractions; the raw C_n row is ε_n ≈ 0.84.
    let cases = parts["stiffness"]["facts"]["cases"]
        .as_array()
        .expect("cases");
    let mut restitution: Vec<(f64, f64)> = cases
        .iter()
        .filter(|c| c["setting"]["c_n"].is_null())
        .map(|c| (num(&c["setting"]["k_n"]), num(&c["stats"]["overlap_max"])))
        .collect();
    restitution.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(restitution.len() >= 3);
    for w in restitution.windows(2) {
        assert!(
            w[1].1 < w[0].1,
            "overlap must fall as k_n rises: {restitution:?}"
        );
    }
    let at_ref = restitution
        .iter()
        .find(|r| r.0 == 3.5e6)
        .expect("3.5e6 row");
    assert!(
        at_ref.1 > 0.0 && at_ref.1 < 0.15,
        "overlap at 3.5e6: {}",
        at_ref.1
    );
    for c in cases {
        let s = &c["stats"];
        assert_eq!(s["n"], 8);
        assert_eq!(s["stopped"], 0, "{}: a run stopped on a guard", c["label"]);
        let (a, lr) = (num(&s["a"][0]), num(&s["lr"][0]));
        assert!(
            (0.0..=1.0).contains(&a) && lr > 0.0 && lr <= 1.0,
            "{}",
            c["label"]
        );
        if !c["setting"]["c_n"].is_null() {
            let e = num(&c["setting"]["eps_n"]);
            assert!(
                (0.80..0.88).contains(&e),
                "C_n = 1.16 at 3.5e6 gives ε_n {e}"
            );
        }
    }

    // 3–4. The knobs.
    let steps = parts["impact-steps"]["facts"]["cases"]
        .as_array()
        .expect("cases");
    assert!(steps.iter().all(|c| num(&c["stats"]["wall_ms"][0]) > 0.0));
    assert_eq!(
        parts["skin"]["facts"]["all_identical"],
        Value::Bool(true),
        "the skin must not change results"
    );
    let frame = &parts["frame"]["facts"];
    for r in frame["rows"].as_array().expect("rows") {
        assert!(
            num(&r["diff_max"]) < 1e-4,
            "Rotate vs Project differ by {}",
            r["diff_max"]
        );
    }
    // Staged must take far fewer steps than Auto; wall-time ratios are reported, not asserted.
    let dt_cases = parts["dt-mode"]["facts"]["cases"]
        .as_array()
        .expect("dt-mode cases");
    let (staged, auto) = (&dt_cases[0], &dt_cases[1]);
    assert!(
        num(&staged["stats"]["steps"]) * 2.0 < num(&auto["stats"]["steps"]),
        "staged {} steps vs auto {}",
        staged["stats"]["steps"],
        auto["stats"]["steps"]
    );
    let ledger = &parts["ledger"]["facts"];
    assert_eq!(ledger["impact"]["identical"], Value::Bool(true));
    assert_eq!(ledger["gas"]["identical"], Value::Bool(true));
    assert_eq!(ledger["ensemble_identical"], ledger["ensemble"]);

    // `--only` reruns one part and keeps the others.
    let before = num(&parts["steps"]["wall_seconds"]);
    let o = sinter(&["accuracy", "--quick", "--only", "ledger"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("accuracy-cost/results.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(num(&doc["parts"]["steps"]["wall_seconds"]), before);
    let md = std::fs::read_to_string(out.join("accuracy-cost.md")).unwrap();
    for (_, title) in sinter::tools::accuracy::PARTS {
        assert!(md.contains(&format!("## {title}")));
    }
    assert!(
        !md.contains("Not run yet"),
        "--only dropped the stored parts"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_arguments_exit_2_and_write_nothing() {
    let out = temp_out("bad");
    let o = sinter(&["accuracy", "--quick", "--ensemble", "1"], &out);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = sinter(
        &["accuracy", "--quick", "--scene", "no/such/scene.ron"],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    let o = sinter(&["accuracy", "--only", "nonsense"], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists(), "bad arguments must not write anything");
}
