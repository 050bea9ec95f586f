//! The 78 m/s impact as the impact parts run it: the scene and what they
//! need to know about it, one run to its stop rule with its cost and
//! outcome, jittered-aim ensembles (cached per invocation), their
//! statistics, and the tables and facts that compare ensembles.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use serde_json::{Value, json};

use super::report::{mean, pm, std_dev, table};
use super::runs::{Timing, build, fastest_per_step, neighbour_seconds, set_path, state_bits};
use super::*;
use crate::engine::sim::Simulation;
use crate::systems::fragment_label::{Link, label};
use crate::tools::plot::{Series, Style};

/// The impact scene and what the parts need to know about it.
pub(super) struct Impact {
    pub(super) path: PathBuf,
    pub(super) text: String,
    pub(super) aim: (f64, f64),
    pub(super) experiment: Vec<f64>,
    pub(super) r_proj: f64,
    pub(super) m_proj: f64,
    pub(super) m_bead: f64,
    pub(super) speed: f64,
    /// Half-width of the ensembles' aim jitter per axis [m].
    pub(super) jitter: f64,
}

impl Impact {
    pub(super) fn load(path: &Path) -> Res<Impact> {
        let text = crate::scene::read_text(path)?;
        let loaded = crate::scene::load_str(path, &text, &[])?;
        let sc = &loaded.scene;
        let p = sc
            .projectiles
            .first()
            .ok_or_else(|| AccuracyError::NoProjectile(path.to_path_buf()))?;
        let exp = sc
            .output
            .experiment
            .as_ref()
            .ok_or_else(|| AccuracyError::NoExperiment(path.to_path_buf()))?;
        let exp_path = crate::io::paths::scene_relative(path, exp);
        let experiment =
            crate::analysis::read_experiment_fragments(&exp_path).map_err(|source| {
                AccuracyError::Experiment {
                    path: exp_path.clone(),
                    source,
                }
            })?;
        let proj = loaded
            .built
            .particles
            .iter()
            .find(|q| q.projectile)
            .ok_or(AccuracyError::ProjectileNotBuilt)?;
        let m_bead = loaded
            .built
            .particles
            .iter()
            .filter(|q| !q.projectile)
            .map(|q| q.mass)
            .fold(f64::INFINITY, f64::min);
        Ok(Impact {
            path: path.to_path_buf(),
            aim: p.aim,
            experiment,
            r_proj: proj.radius,
            m_proj: proj.mass,
            m_bead,
            speed: p.speed,
            text,
            jitter: 1e-6,
        })
    }

    /// Reduced mass of the projectile–bead pair.
    pub(super) fn mu(&self) -> f64 {
        self.m_proj * self.m_bead / (self.m_proj + self.m_bead)
    }

    /// The scene with `edits` (path, RON value) applied.
    pub(super) fn variant(&self, edits: &[(&str, String)]) -> Res<String> {
        let mut t = self.text.clone();
        for (p, v) in edits {
            t = set_path(&t, p, v)?;
        }
        Ok(t)
    }
}

/// One impact run's cost and outcome.
#[derive(Debug, Clone)]
pub(super) struct ImpactRun {
    pub(super) wall: f64,
    pub(super) steps: u64,
    pub(super) fine: u64,
    pub(super) coarse: u64,
    pub(super) time: f64,
    pub(super) dt_fine: f64,
    pub(super) dt_coarse: Option<f64>,
    /// Largest projectile–bead overlap / the smaller radius.
    pub(super) overlap: f64,
    /// Largest overlap over all pairs as the guards measure it.
    pub(super) guard: f64,
    pub(super) lr: f64,
    pub(super) count: usize,
    pub(super) a: f64,
    pub(super) broken: usize,
    pub(super) v_out: f64,
    pub(super) stop: Option<String>,
    /// Fragment sizes (bead counts, largest first): runs with equal keys broke the same way.
    pub(super) key: String,
    pub(super) bits: Vec<u64>,
    pub(super) rebuilds: u64,
    pub(super) ns_seconds: f64,
    pub(super) pairs: usize,
    pub(super) particles: usize,
}

pub(super) fn projectile_overlap(sim: &Simulation, proj: &[usize]) -> f64 {
    let st = &sim.res.state;
    let mut worst = 0.0f64;
    for &p in proj {
        for q in 0..st.len() {
            if st.projectile[q] {
                continue;
            }
            let x = st.radius[p] + st.radius[q] - (st.dy[q].pos - st.dy[p].pos).length();
            if x > 0.0 {
                worst = worst.max(x / st.radius[p].min(st.radius[q]));
            }
        }
    }
    worst
}

/// Run one impact to its stop rule (or end), timing the step loop. A run
/// stopped by a numerical guard is recorded as such, with its last good state.
pub(super) fn run_impact(imp: &Impact, text: &str) -> Res<(ImpactRun, Vec<f64>)> {
    let mut sim = build(&imp.path, text)?;
    let proj: Vec<usize> = (0..sim.res.state.len())
        .filter(|&k| sim.res.state.projectile[k])
        .collect();
    let mut times = Vec::new();
    let mut overlap = 0.0f64;
    let mut stop = None;
    while !sim.finished() {
        let t0 = Instant::now();
        let r = sim.step();
        times.push(t0.elapsed().as_secs_f64());
        if let Err(e) = r {
            stop = Some(e.to_string());
            break;
        }
        overlap = overlap.max(projectile_overlap(&sim, &proj));
        if sim.res.flags.stop_requested {
            break;
        }
    }
    let frag = label(&sim.res, Link::Bonds);
    let fractions = crate::analysis::mass_fractions(&frag.list);
    let a =
        crate::analysis::fidelity(&fractions, &imp.experiment).map_err(AccuracyError::Fidelity)?;
    let broken = sim.res.bonds.breaks.len();
    let sizes: Vec<String> = frag.list.iter().map(|f| f.count.to_string()).collect();
    let v_out = proj
        .first()
        .map_or(0.0, |&p| sim.res.state.dy[p].vel.length());
    let run = ImpactRun {
        wall: times.iter().sum(),
        steps: sim.res.clock.step,
        fine: sim.fine_steps,
        coarse: sim.coarse_steps,
        time: sim.res.clock.time,
        dt_fine: sim.res.params.dt,
        dt_coarse: sim.dt.coarse_dt,
        overlap,
        guard: sim.res.diag.guards.max_fraction,
        lr: frag.summary.largest_fraction,
        count: frag.summary.fragment_count,
        a,
        broken,
        v_out,
        stop,
        key: sizes.join("+"),
        bits: state_bits(&sim),
        rebuilds: sim.res.diag.neighbour_rebuilds,
        ns_seconds: neighbour_seconds(&sim),
        pairs: sim.res.contacts.pairs.len(),
        particles: sim.res.state.len(),
    };
    Ok((run, times))
}

impl Ctx {
    /// The ensemble of `text` over the jittered aim points, and the cost of
    /// one run at the nominal aim [s] (cached per invocation).
    pub(super) fn ensemble_of(&mut self, text: &str) -> Res<(Vec<ImpactRun>, f64)> {
        self.ensemble_jittered(text, self.imp.jitter)
    }

    /// [`Ctx::ensemble_of`] with an aim jitter of its own (half-width per axis [m]).
    pub(super) fn ensemble_jittered(
        &mut self,
        text: &str,
        jitter: f64,
    ) -> Res<(Vec<ImpactRun>, f64)> {
        // The jitter is part of the key: the same scene at another jitter is another ensemble.
        let key = format!("{jitter:e}\n{text}");
        if let Some(r) = self.cache.get(&key) {
            return Ok(r.clone());
        }
        let (ax, ay) = self.imp.aim;
        let aims = crate::tools::sweep::jitter(
            &[ax, ay],
            &[jitter, jitter],
            crate::tools::sweep::Noise::Uniform,
            self.ensemble,
            JITTER_SEED,
            0,
        );
        let mut runs = Vec::with_capacity(aims.len());
        for a in aims {
            let t = set_path(
                text,
                "projectiles[0].aim",
                &format!("({:?}, {:?})", a[0], a[1]),
            )?;
            runs.push(run_impact(&self.imp, &t)?.0);
        }
        let cost = impact_timing(&self.imp, text, self.reps)?.0.wall;
        self.cache.insert(key, (runs.clone(), cost));
        Ok((runs, cost))
    }
}

/// An ensemble's summary.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Stats {
    pub(super) n: usize,
    pub(super) stopped: usize,
    /// Cost of one run at the nominal aim, fastest per step over the repeats \[ms\].
    pub(super) cost_ms: f64,
    /// Wall time of the ensemble's runs as measured (mean, std) \[ms\].
    pub(super) wall_ms: [f64; 2],
    pub(super) steps: f64,
    pub(super) fine: f64,
    pub(super) coarse: f64,
    pub(super) dt_fine: f64,
    pub(super) dt_coarse: Option<f64>,
    pub(super) sim_time_ms: f64,
    pub(super) overlap_max: f64,
    pub(super) overlap_mean: f64,
    pub(super) guard_max: f64,
    pub(super) lr: [f64; 2],
    pub(super) count: [f64; 2],
    pub(super) a: [f64; 2],
    pub(super) broken: [f64; 2],
    pub(super) v_out: [f64; 2],
    pub(super) distinct: usize,
    /// The most common outcome and how many runs had it.
    pub(super) mode: String,
    pub(super) mode_runs: usize,
}

pub(super) fn stats(runs: &[ImpactRun]) -> Stats {
    let f = |g: &dyn Fn(&ImpactRun) -> f64| -> [f64; 2] {
        let v: Vec<f64> = runs.iter().map(g).collect();
        [mean(&v), std_dev(&v)]
    };
    let mut modes: BTreeMap<&str, usize> = BTreeMap::new();
    for r in runs {
        *modes.entry(r.key.as_str()).or_default() += 1;
    }
    let (mode, mode_runs) = modes
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(k, n)| (k.to_string(), *n))
        .unwrap_or_default();
    Stats {
        n: runs.len(),
        stopped: runs.iter().filter(|r| r.stop.is_some()).count(),
        cost_ms: f64::NAN,
        wall_ms: f(&|r| 1e3 * r.wall),
        steps: f(&|r| r.steps as f64)[0],
        fine: f(&|r| r.fine as f64)[0],
        coarse: f(&|r| r.coarse as f64)[0],
        dt_fine: runs.first().map_or(0.0, |r| r.dt_fine),
        dt_coarse: runs.first().and_then(|r| r.dt_coarse),
        sim_time_ms: f(&|r| 1e3 * r.time)[0],
        overlap_max: runs.iter().map(|r| r.overlap).fold(0.0, f64::max),
        overlap_mean: f(&|r| r.overlap)[0],
        guard_max: runs.iter().map(|r| r.guard).fold(0.0, f64::max),
        lr: f(&|r| r.lr),
        count: f(&|r| r.count as f64),
        a: f(&|r| r.a),
        broken: f(&|r| r.broken as f64),
        v_out: f(&|r| r.v_out),
        distinct: modes.len(),
        mode,
        mode_runs,
    }
}

/// One labelled ensemble in a comparison.
pub(super) struct Case {
    pub(super) label: String,
    pub(super) runs: Vec<ImpactRun>,
    pub(super) stats: Stats,
}

impl Case {
    pub(super) fn new(label: impl Into<String>, (runs, cost): (Vec<ImpactRun>, f64)) -> Case {
        let mut stats = stats(&runs);
        stats.cost_ms = 1e3 * cost;
        Case {
            label: label.into(),
            runs,
            stats,
        }
    }
}

/// (mean₁ − mean₂) in units of the standard error of the difference.
/// A spread below round-off (identical outcomes summed in a different order)
/// counts as none, so it cannot turn a real difference into a huge ratio.
pub(super) fn delta_se(a: [f64; 2], na: usize, b: [f64; 2], nb: usize) -> f64 {
    let d = a[0] - b[0];
    let se = (a[1] * a[1] / na as f64 + b[1] * b[1] / nb as f64).sqrt();
    let tiny = 1e-9 * a[0].abs().max(b[0].abs());
    if se > tiny {
        d / se
    } else if d.abs() <= tiny {
        0.0
    } else {
        d.signum() * f64::INFINITY
    }
}

pub(super) fn fmt_delta(x: f64) -> String {
    if x.is_infinite() {
        // Both ensembles without spread, and different: the distributions do not overlap.
        if x > 0.0 { "+∞" } else { "−∞" }.to_string()
    } else if x.is_nan() {
        "—".to_string()
    } else {
        format!("{x:+.1}")
    }
}

/// Runs whose fragment sizes equal those of the reference run with the same aim.
pub(super) fn same_as(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x.key == y.key).count()
}

/// Runs that broke as many bonds as the reference run with the same aim.
pub(super) fn same_broken(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.broken == y.broken)
        .count()
}

pub(super) fn bit_identical_runs(a: &[ImpactRun], b: &[ImpactRun]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x.bits == y.bits).count()
}

/// The cost and outcome tables of a list of ensembles, compared with `cases[reference]`.
pub(super) fn ensemble_tables(cases: &[Case], reference: usize, imp: &Impact) -> String {
    ensemble_tables_at(cases, reference, imp, imp.jitter)
}

/// [`ensemble_tables`] for ensembles drawn with their own aim `jitter` [m].
pub(super) fn ensemble_tables_at(
    cases: &[Case],
    reference: usize,
    imp: &Impact,
    jitter: f64,
) -> String {
    let mut md = String::new();
    let rf = &cases[reference];
    md.push_str("**Cost** (wall per run: the run at the nominal aim, repeated and each step's fastest time kept, i.e. the cost on a free core; the ensemble's own wall times, mean ± std, include whatever else the machine was doing; step counts are ensemble means; the fine step is used while the projectile is in or near contact)\n\n");
    let head = [
        "setting",
        "fine h [s]",
        "coarse h [s]",
        "fine + coarse steps",
        "simulated [ms]",
        "wall per run [ms]",
        "wall vs reference",
        "ensemble wall per run, as measured [ms]",
        "max projectile overlap",
        "max guard overlap",
    ];
    let body: Vec<Vec<String>> = cases
        .iter()
        .map(|c| {
            let s = &c.stats;
            vec![
                c.label.clone(),
                format!("{:.3e}", s.dt_fine),
                s.dt_coarse.map_or("—".into(), |d| format!("{d:.3e}")),
                format!("{:.0} + {:.0}", s.fine, s.coarse),
                format!("{:.2}", s.sim_time_ms),
                format!("{:.1}", s.cost_ms),
                format!("{:.2}×", s.cost_ms / rf.stats.cost_ms),
                format!("{:.0} ± {:.0}", s.wall_ms[0], s.wall_ms[1]),
                format!("{:.1} %", 100.0 * s.overlap_max),
                format!("{:.1} %", 100.0 * s.guard_max),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let _ = writeln!(
        md,
        "\n**Outcome** (mean ± std over {} runs, aim jittered uniformly by ±{} on each axis, the same draws for every setting; \
         reference: {}; ΔA is ⟨A⟩ minus the reference's, ΔA/SE the same in units of the standard error of the difference (±∞: neither ensemble has any spread); \
         “same fragments” and “same bonds broken” count runs that match the reference run at the same aim)\n",
        rf.stats.n,
        length_text(jitter),
        rf.label
    );
    let head = [
        "setting",
        "M_lr/M_t",
        "fragments",
        "A",
        "bonds broken",
        "projectile v_out [m/s]",
        "distinct fragment sets",
        "most common fragments (runs)",
        "same fragments as reference",
        "same bonds broken",
        "ΔA",
        "ΔA/SE",
        "stopped by a guard",
    ];
    let body: Vec<Vec<String>> = cases
        .iter()
        .map(|c| {
            let s = &c.stats;
            vec![
                c.label.clone(),
                pm(s.lr, 3),
                pm(s.count, 2),
                pm(s.a, 4),
                pm(s.broken, 1),
                pm(s.v_out, 2),
                format!("{} of {}", s.distinct, s.n),
                format!("{} ({})", s.mode, s.mode_runs),
                format!("{} of {}", same_as(&c.runs, &rf.runs), s.n),
                format!("{} of {}", same_broken(&c.runs, &rf.runs), s.n),
                format!("{:+.4}", s.a[0] - rf.stats.a[0]),
                fmt_delta(delta_se(s.a, s.n, rf.stats.a, rf.stats.n)),
                format!("{}", s.stopped),
            ]
        })
        .collect();
    md.push_str(&table(&head, &body));
    let _ = writeln!(
        md,
        "\nThe projectile comes in at {:.0} m/s; v_out is its speed when the run ends. Fragment sizes are bead counts, largest first.",
        imp.speed
    );
    md.push_str(&spread_note(cases, jitter));
    md
}

/// Say how much the jitter moved the outcome: whether the ensembles show
/// the chaos the paper warns of, or a robust outcome at this aim point.
/// A short length for prose: 1 µm, 0.1 mm.
pub(super) fn length_text(m: f64) -> String {
    if m >= 1e-4 {
        format!("{} mm", m * 1e3)
    } else if m >= 1e-7 {
        format!("{} µm", m * 1e6)
    } else {
        format!("{} nm", m * 1e9)
    }
}

pub(super) fn spread_note(cases: &[Case], jitter: f64) -> String {
    let fixed: Vec<&str> = cases
        .iter()
        .filter(|c| c.stats.distinct == 1)
        .map(|c| c.label.as_str())
        .collect();
    let vmax = cases
        .iter()
        .map(|c| c.stats.v_out[1] / c.stats.v_out[0])
        .fold(0.0, f64::max);
    let bmax = cases.iter().map(|c| c.stats.broken[1]).fold(0.0, f64::max);
    let mut s = String::new();
    if fixed.len() == cases.len() {
        let _ = writeln!(
            s,
            "\nEvery run of every setting here broke into the same fragments as the other runs of its setting: at this aim point a {} jitter does not change the fragments. \
             It does move the continuous outcomes (relative spread of v_out up to {:.1e}, of the broken-bond count up to ±{bmax:.1}), so the ensembles still separate what a setting changes from what the jitter changes.",
            length_text(jitter),
            vmax
        );
    } else {
        let _ = writeln!(
            s,
            "\nThe jitter changes the fragments in {} of {} settings (those with more than one distinct fragment set): there, single runs are not a reference and only the distributions compare.",
            cases.len() - fixed.len(),
            cases.len()
        );
    }
    s
}

/// Outcome means ± std against a numeric setting, as plot series.
pub(super) fn outcome_series(cases: &[Case], xs: &[f64], v_in: f64) -> Vec<Series> {
    let mk = |label: &str, g: &dyn Fn(&Stats) -> [f64; 2], scale: f64| {
        let pts: Vec<(f64, f64)> = cases
            .iter()
            .zip(xs)
            .map(|(c, &x)| (x, g(&c.stats)[0] / scale))
            .collect();
        let err: Vec<f64> = cases.iter().map(|c| g(&c.stats)[1] / scale).collect();
        Series::new(label, pts, Style::LinePoints).with_y_err(err)
    };
    vec![
        mk("fidelity A", &|s| s.a, 1.0),
        mk("M_lr/M_t", &|s| s.lr, 1.0),
        mk("projectile v_out / v_in", &|s| s.v_out, v_in),
    ]
}

pub(super) fn ensemble_facts(cases: &[Case], reference: usize) -> Value {
    let rf = &cases[reference];
    Value::Array(
        cases
            .iter()
            .map(|c| {
                json!({
                    "label": c.label,
                    "stats": c.stats,
                    "same_as_reference": same_as(&c.runs, &rf.runs),
                    "same_broken_as_reference": same_broken(&c.runs, &rf.runs),
                    "bit_identical_to_reference": bit_identical_runs(&c.runs, &rf.runs),
                    "delta_a_se": delta_se(c.stats.a, c.stats.n, rf.stats.a, rf.stats.n),
                })
            })
            .collect(),
    )
}

pub(super) fn impact_timing(imp: &Impact, text: &str, repeats: usize) -> Res<(Timing, ImpactRun)> {
    let mut all = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let (r, times) = run_impact(imp, text)?;
        all.push(times);
        last = Some(r);
    }
    let r = last.expect("at least one repeat");
    Ok((
        Timing {
            wall: fastest_per_step(&all),
            steps: r.steps,
            rebuilds: r.rebuilds,
            ns_seconds: r.ns_seconds,
            pairs: r.pairs,
            particles: r.particles,
            bits: r.bits.clone(),
        },
        r,
    ))
}
