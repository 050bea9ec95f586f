//! The reports' text: statistics (mean, sample σ, Spearman's ρ with ties),
//! number formatting as the paper prints it, Markdown tables, and the two
//! `report.md` files. Separate from the computations so the numbers and
//! their presentation can be read (and changed) apart.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::impact::{BEST_RUNS, ImpactReport, PointStats};
use super::paper::{
    EXPERIMENT_LARGEST, MEASURED_STRENGTH, PAPER_TABLE1, PAPER_TABLE2, POINT_TOLERANCE, paper_rank,
    paper_shared_best,
};
use super::sweep::{LeftOut, short_names};
use super::{BrazilianReport, ReportError, input};

// ---------------------------------------------------------------------------
// Statistics.

pub fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Sample standard deviation (n − 1): the spread an ensemble of n runs
/// estimates. None below two values.
pub fn sample_sd(v: &[f64]) -> Option<f64> {
    if v.len() < 2 {
        return None;
    }
    let m = mean(v)?;
    let ss: f64 = v.iter().map(|x| (x - m) * (x - m)).sum();
    Some((ss / (v.len() - 1) as f64).sqrt())
}

/// 1-based ranks, ties sharing the mean of the ranks they span.
pub fn fractional_ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut ranks = vec![0.0; v.len()];
    let mut k = 0;
    while k < order.len() {
        let mut j = k;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[k]] {
            j += 1;
        }
        let r = (k + j) as f64 / 2.0 + 1.0;
        for &i in &order[k..=j] {
            ranks[i] = r;
        }
        k = j + 1;
    }
    ranks
}

/// Spearman's ρ: the Pearson correlation of the fractional ranks (exact with
/// ties). None for fewer than three pairs or when either side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let (ra, rb) = (fractional_ranks(a), fractional_ranks(b));
    let (ma, mb) = (mean(&ra)?, mean(&rb)?);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

// ---------------------------------------------------------------------------
// Formatting.

/// `v` to `sig` significant figures, trailing zeros dropped.
pub(super) fn sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i64;
    let decimals = (sig as i64 - 1 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// Offset [m] as the paper prints it: mm, six significant figures.
pub(super) fn mm(v: f64) -> String {
    sig(v * 1e3, 6)
}

pub(super) fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "—".into(), f)
}

pub(super) fn pm(m: f64, s: Option<f64>, f: impl Fn(f64) -> String) -> String {
    match s {
        Some(s) => format!("{} ± {}", f(m), f(s)),
        None => f(m),
    }
}

pub(super) fn md_table(header: &[String], rows: &[Vec<String>]) -> String {
    let esc = |s: &str| s.replace('|', "\\|");
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {} |",
        header
            .iter()
            .map(|h| esc(h))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        s,
        "|{}|",
        header.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} |",
            r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
        );
    }
    s
}

pub(super) fn left_out_section(s: &mut String, left: &[LeftOut]) {
    if left.is_empty() {
        return;
    }
    let mut by_status: BTreeMap<&str, usize> = BTreeMap::new();
    for l in left {
        *by_status.entry(l.status.as_str()).or_default() += 1;
    }
    let counts: Vec<String> = by_status.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let _ = writeln!(
        s,
        "## Runs left out\n\n{} run(s) are not in the statistics above ({}):\n",
        left.len(),
        counts.join(", ")
    );
    let rows: Vec<Vec<String>> = left
        .iter()
        .map(|l| {
            let reason: String = l.reason.chars().take(160).collect();
            vec![
                l.index.to_string(),
                format!("`{}`", l.folder),
                l.status.clone(),
                reason,
            ]
        })
        .collect();
    s.push_str(&md_table(
        &[
            "index".into(),
            "folder".into(),
            "status".into(),
            "why".into(),
        ],
        &rows,
    ));
    s.push('\n');
}

pub(super) fn ensure_out(out: &Path) -> Result<(), ReportError> {
    if out.exists() && !out.is_dir() {
        return Err(input(out, None, "--out exists and is not a directory"));
    }
    std::fs::create_dir_all(out).map_err(|source| ReportError::Write {
        path: out.to_path_buf(),
        source,
    })
}

pub(super) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::io::output::atomic_write(path, bytes).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

pub(super) fn point_label(p: &PointStats) -> String {
    format!("({}, {})", mm(p.x), mm(p.y))
}

pub(super) fn paper_rank_text(k: usize) -> String {
    match paper_rank(k) {
        (lo, hi) if lo == hi => lo.to_string(),
        (lo, hi) => format!("{lo}–{hi}"),
    }
}

/// `report.md` of an impact sweep.
pub fn impact_markdown(r: &ImpactReport) -> String {
    let mut s = String::new();
    let scored = r.scored.len();
    let _ = writeln!(s, "# Impact sweep report: {}\n", r.name);
    let _ = writeln!(
        s,
        "Sweep folder `{}`: {} runs, {} scored, {} left out; {} impact points (from `{}`), {} friction set(s).\n",
        r.dir.display(),
        scored + r.left_out.len(),
        scored,
        r.left_out.len(),
        r.points.len(),
        r.aim_column,
        r.sets.len()
    );
    let _ = writeln!(
        s,
        "A is the fidelity parameter (Eq. 6: area between the simulated and experimental cumulative mass distributions; lower is better). σ is the sample standard deviation (n − 1). Offsets X, Y are in mm from the target's centre of mass in the aim plane.\n"
    );

    // Table 1.
    let _ = writeln!(
        s,
        "## Table 1 analogue: ⟨A⟩ per impact point\n\nSorted by ⟨A⟩, best first (the paper's Table 1; shading of `fig7.png`). *unbroken* is the fraction of runs that left the target in one piece.\n"
    );
    let mut head: Vec<String> = [
        "rank",
        "X (mm)",
        "Y (mm)",
        "runs",
        "⟨A⟩",
        "σ_A",
        "min A",
        "fragments",
        "M_lr/M_t",
        "unbroken",
    ]
    .map(String::from)
    .to_vec();
    if r.paper {
        head.extend(["paper ⟨A⟩".to_string(), "paper rank".to_string()]);
    }
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut row = vec![
                (k + 1).to_string(),
                mm(p.x),
                mm(p.y),
                p.runs.to_string(),
                format!("{:.4}", p.mean_a),
                opt(p.sd_a, |v| format!("{v:.4}")),
                format!("{:.4}", p.min_a),
                opt(p.mean_fragments, |v| format!("{v:.1}")),
                opt(p.mean_largest, |v| format!("{v:.3}")),
                format!("{:.2}", p.unbroken),
            ];
            if r.paper {
                match p.paper {
                    Some(i) => {
                        row.push(format!("{}", PAPER_TABLE1[i].mean_a));
                        row.push(paper_rank_text(i));
                    }
                    None => row.extend(["not in Table 1".to_string(), "—".to_string()]),
                }
            }
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');
    if r.paper {
        let _ = writeln!(
            s,
            "{} of {} points match a Table 1 point (within {} µm per offset). Spearman rank correlation of our ⟨A⟩ with the paper's over the matched points: {}{}.\n",
            r.matched,
            r.points.len(),
            POINT_TOLERANCE * 1e6,
            opt(r.spearman, |v| format!("ρ = {v:.3}")),
            if r.spearman.is_none() {
                " (needs ≥ 3 matched points with varying ⟨A⟩)"
            } else {
                " (ties share ranks; ρ = 1 would mean the same ordering)"
            }
        );
    }

    // Table 2.
    let best = r.best();
    let shorts = short_names(&r.run_params);
    let jittered = best.iter().any(|b| b.aim_jitter.is_some());
    let _ = writeln!(
        s,
        "## Table 2 analogue: the {} best runs\n\nOrdered by A.{}\n",
        best.len(),
        if r.paper {
            format!(
                " Right of ‖: the paper's Table 2 row of the same rank (its largest remnant in the experiment: {EXPERIMENT_LARGEST}). The paper's row 15 prints (4.47548, 2.53149), not a Table 1 point; it is read as (−4.47548, 2.53149)."
            )
        } else {
            String::new()
        }
    );
    let mut head: Vec<String> = vec!["#".into(), "run".into(), "X (mm)".into(), "Y (mm)".into()];
    if jittered {
        head.push("aim − centre (nm)".into());
    }
    head.extend(shorts.iter().cloned());
    head.extend(["A".into(), "fragments".into(), "M_lr/M_t".into()]);
    if r.paper {
        head.extend(["‖ X (mm)", "Y (mm)", "μ_s", "μ_r", "μ_t", "M_lr/M_t", "A"].map(String::from));
    }
    // With --paper, all 17 of the paper's rows are shown even when we have fewer runs.
    let n_rows = if r.paper {
        best.len().max(BEST_RUNS)
    } else {
        best.len()
    };
    let ours_width = head.len() - if r.paper { 7 } else { 0 };
    let rows: Vec<Vec<String>> = (0..n_rows)
        .map(|k| {
            let mut row = match best.get(k) {
                Some(b) => {
                    let p = &r.points[b.point];
                    let mut row = vec![(k + 1).to_string(), b.index.to_string(), mm(p.x), mm(p.y)];
                    if jittered {
                        row.push(match b.aim_jitter {
                            Some((dx, dy)) => {
                                format!("({}, {})", sig(dx * 1e9, 3), sig(dy * 1e9, 3))
                            }
                            None => "—".into(),
                        });
                    }
                    row.extend(b.values.iter().cloned());
                    row.extend([
                        format!("{:.5}", b.a),
                        opt(b.fragments, |v| format!("{v}")),
                        opt(b.largest, |v| format!("{v:.3}")),
                    ]);
                    row
                }
                None => {
                    let mut row = vec![(k + 1).to_string()];
                    row.resize(ours_width, String::new());
                    row
                }
            };
            if let Some(q) = PAPER_TABLE2.get(k).filter(|_| r.paper) {
                row.extend([
                    format!("‖ {}", q.x_mm),
                    q.y_mm.to_string(),
                    q.mu_s.to_string(),
                    q.mu_r.to_string(),
                    q.mu_t.to_string(),
                    q.largest.to_string(),
                    format!("{:.5}", q.a),
                ]);
            } else if r.paper {
                row.resize(ours_width + 7, String::new());
            }
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');
    if let Some((n, p)) = r.shared_best() {
        let _ = write!(
            s,
            "{n} of our best {} runs share one impact point, {} (rank {} in our Table 1).",
            best.len(),
            point_label(&r.points[p]),
            p + 1
        );
        if r.paper {
            let (pn, px, py) = paper_shared_best();
            let _ = write!(s, " The paper: {pn} of {BEST_RUNS} at ({px}, {py}).");
        }
        s.push_str("\n\n");
    }

    // Friction sets.
    let _ = writeln!(
        s,
        "## ⟨A⟩ per friction set\n\nA friction set is one combination of the non-aim parameters (jittered ones by their centre; `run.seed` left out). ⟨A⟩ is the mean over impact points of each point's mean A; σ its spread over points; fragments and M_lr/M_t are means over the set's runs.\n"
    );
    let set_shorts = short_names(&r.set_params);
    let mut head: Vec<String> = vec!["#".into()];
    head.extend(set_shorts.iter().cloned());
    head.extend(
        [
            "points",
            "runs",
            "⟨A⟩",
            "σ over points",
            "fragments",
            "M_lr/M_t",
            "best point",
            "its ⟨A⟩",
        ]
        .map(String::from),
    );
    let rows: Vec<Vec<String>> = r
        .sets
        .iter()
        .enumerate()
        .map(|(k, st)| {
            let mut row = vec![(k + 1).to_string()];
            row.extend(st.key.iter().cloned());
            row.extend([
                st.points.to_string(),
                st.runs.to_string(),
                format!("{:.4}", st.mean_a),
                opt(st.sd_a, |v| format!("{v:.4}")),
                opt(st.mean_fragments, |v| format!("{v:.1}")),
                opt(st.mean_largest, |v| format!("{v:.3}")),
                point_label(&r.points[st.best_point]),
                format!("{:.4}", st.best_a),
            ]);
            row
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    s.push('\n');

    // Ensembles.
    if !r.ensembles.is_empty() {
        let _ = writeln!(
            s,
            "## Chaos ensembles\n\nRuns with the same nominal impact point and friction set, differing only by jitter or seed: ⟨A⟩ ± σ is the spread that chaos alone produces (docs/physics.md §6).\n"
        );
        let mut head: Vec<String> = vec!["X (mm)".into(), "Y (mm)".into()];
        head.extend(set_shorts.iter().cloned());
        head.extend(
            [
                "runs",
                "⟨A⟩ ± σ",
                "min A",
                "max A",
                "fragments ± σ",
                "M_lr/M_t ± σ",
                "unbroken",
            ]
            .map(String::from),
        );
        let rows: Vec<Vec<String>> = r
            .ensembles
            .iter()
            .map(|e| {
                let p = &r.points[e.point];
                let mut row = vec![mm(p.x), mm(p.y)];
                row.extend(r.sets[e.set].key.iter().cloned());
                row.extend([
                    e.runs.to_string(),
                    pm(e.mean_a, e.sd_a, |v| format!("{v:.4}")),
                    format!("{:.4}", e.min_a),
                    format!("{:.4}", e.max_a),
                    e.mean_fragments.map_or("—".into(), |m| {
                        pm(m, e.sd_fragments, |v| format!("{v:.1}"))
                    }),
                    e.mean_largest
                        .map_or("—".into(), |m| pm(m, e.sd_largest, |v| format!("{v:.3}"))),
                    format!("{:.2}", e.unbroken),
                ]);
                row
            })
            .collect();
        s.push_str(&md_table(&head, &rows));
        s.push('\n');
    }

    let _ = writeln!(
        s,
        "## Figure\n\n`fig7.png` (and `.svg`): the impact points in the aim plane, shaded by ⟨A⟩ from light (best) to dark (worst), like the paper's Fig. 7; numbers are the ranks above, the square marks the point most of the best runs share{}.\n",
        if r.outline.is_empty() {
            ""
        } else {
            "; circles are the target's top-layer beads"
        }
    );
    left_out_section(&mut s, &r.left_out);
    for n in &r.notes {
        let _ = writeln!(s, "Note: {n}.\n");
    }
    s
}

/// `report.md` of a Brazilian sweep.
pub fn brazilian_markdown(r: &BrazilianReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Brazilian disk test report: {}\n", r.name);
    let _ = writeln!(
        s,
        "Sweep folder `{}`: {} runs reported, {} left out.\n",
        r.dir.display(),
        r.runs.len(),
        r.left_out.len()
    );
    let _ = writeln!(
        s,
        "F is the normal force on the top plate, F_max its peak; the closing δ is how far the plates have approached since t = 0; σ_t = 2 F_max / (π D L), the tensile strength of the paper's Fig. 5. Speed is the closing speed of the two plates. σ is the sample standard deviation (n − 1) over the runs of a row.\n"
    );
    for d in &r.dims {
        let _ = writeln!(s, "- {d}");
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "## Tensile strength per plate speed and bond criterion\n"
    );
    let head: Vec<String> = [
        "speed (mm/s)",
        "criterion",
        "runs",
        "F_max (N)",
        "σ_t (kPa)",
        "δ at F_max (mm)",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = r
        .groups
        .iter()
        .map(|g| {
            vec![
                sig(g.speed * 1e3, 3),
                g.criterion.clone(),
                g.runs.to_string(),
                pm(g.f_mean, g.f_sd, |v| format!("{v:.1}")),
                pm(g.sigma_mean * 1e-3, g.sigma_sd.map(|v| v * 1e-3), |v| {
                    format!("{v:.1}")
                }),
                pm(g.disp_mean * 1e3, g.disp_sd.map(|v| v * 1e3), |v| {
                    format!("{v:.3}")
                }),
            ]
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    let _ = writeln!(
        s,
        "\nThe real targets: {} kPa (Machii & Nakamura 2011, \"significant variance around about 0.5 MPa\").\n",
        MEASURED_STRENGTH * 1e-3
    );
    let _ = writeln!(s, "## Runs\n");
    let head: Vec<String> = [
        "run",
        "speed (mm/s)",
        "criterion",
        "F_max top (N)",
        "F_max bottom (N)",
        "δ at F_max (mm)",
        "F_end/F_max",
        "σ_t (kPa)",
        "bonds broken",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = r
        .runs
        .iter()
        .map(|p| {
            vec![
                p.index.to_string(),
                sig(p.speed * 1e3, 3),
                p.criterion.clone(),
                format!("{:.2}", p.f_max),
                format!("{:.2}", p.f_max_bottom),
                format!("{:.3}", p.disp_at_f_max * 1e3),
                format!("{:.2}", p.f_end_over_max),
                format!("{:.1}", p.sigma_t * 1e-3),
                match &p.breaks {
                    None => "—".into(),
                    Some(b) if b.is_empty() => "0".into(),
                    Some(b) => b
                        .iter()
                        .map(|(m, n)| format!("{n} {m}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                },
            ]
        })
        .collect();
    s.push_str(&md_table(&head, &rows));
    let _ = writeln!(
        s,
        "\nF_max bottom is the check on the other plate: the same peak plus the target's weight when gravity is on. F_end/F_max well below 1 shows the target failed. *bonds broken* counts failures by mode (`bonds_broken.csv`): the tensile criterion only matters where bonds fail in tension.\n"
    );
    let _ = writeln!(
        s,
        "## Figures\n\n- `strength_vs_speed.png` (and `.svg`): σ_t against plate speed, mean ± σ per criterion and every run, with the measured ~0.5 MPa — the paper's Fig. 5.\n- `force_displacement.png` (and `.svg`): F against δ for every run, coloured by speed, one panel per criterion.\n"
    );
    left_out_section(&mut s, &r.left_out);
    for n in &r.notes {
        let _ = writeln!(s, "Note: {n}.\n");
    }
    s
}
