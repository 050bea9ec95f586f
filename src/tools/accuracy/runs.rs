//! The machinery every part shares: editing a scene's RON text at a path
//! (adding fields the scene leaves implicit), building the small generated
//! runs on one thread, timing their step loops (the fastest of several
//! repeats, step by step) and comparing final states bit for bit.

use std::path::Path;
use std::time::Instant;

use super::steps::gas_text;
use super::*;
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::ron_cst::{self, NodeKind, PathSeg};

// ------------------------------------------------------------ scene editing

/// Set `path` (e.g. `guards.stop`, `materials.glass.tangential.frame`) to
/// `value` (RON text). A field the scene lacks is added to its parent struct,
/// creating missing parent structs on the way: `--set` only replaces fields
/// that exist, and these edits need defaults the scene leaves implicit.
pub(super) fn set_path(text: &str, path: &str, value: &str) -> Res<String> {
    let segs = ron_cst::parse_path(path).map_err(|message| AccuracyError::EditPath {
        path: path.to_string(),
        message: message.to_string(),
    })?;
    set_segs(text, &segs, value).map_err(|source| AccuracyError::Edit {
        path: path.to_string(),
        source,
    })
}

/// Why a scene edit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error(transparent)]
    Parse(#[from] ron_cst::CstError),
    #[error(transparent)]
    Set(#[from] ron_cst::SetError),
    #[error("empty path")]
    EmptyPath,
    #[error("only missing struct fields can be added")]
    NotAField,
    #[error("the parent of `{0}` is not a struct")]
    ParentNotAStruct(String),
    #[error("the parent struct has no closing parenthesis")]
    NoClosingParenthesis,
}

pub(super) fn set_segs(text: &str, segs: &[PathSeg], value: &str) -> Result<String, EditError> {
    let root = ron_cst::parse(text)?;
    if root.find(segs).is_some() {
        return Ok(ron_cst::set_value(text, segs, value)?);
    }
    let (last, parent) = segs.split_last().ok_or(EditError::EmptyPath)?;
    let PathSeg::Field(name) = last else {
        return Err(EditError::NotAField);
    };
    let node = if parent.is_empty() {
        Some(&root)
    } else {
        root.find(parent)
    };
    match node {
        Some(n) => {
            if !matches!(n.kind, NodeKind::Struct { .. }) {
                return Err(EditError::ParentNotAStruct(name.clone()));
            }
            let close = text[..n.span.end]
                .rfind(')')
                .ok_or(EditError::NoClosingParenthesis)?;
            let before = text[..close].trim_end();
            let sep = if before.ends_with(',') || before.ends_with('(') {
                ""
            } else {
                ","
            };
            Ok(format!("{before}{sep} {name}: {value}{}", &text[close..]))
        }
        None => set_segs(text, parent, &format!("({name}: {value})")),
    }
}

// ------------------------------------------------------------ small runs

pub(super) fn build(path: &Path, text: &str) -> Res<Simulation> {
    let loaded = crate::scene::load_str(path, text, &[]).map_err(AccuracyError::GeneratedLoad)?;
    let mut sim =
        Simulation::new(loaded, &RunOptions::default()).map_err(AccuracyError::GeneratedBuild)?;
    // One thread: the timings are per-core costs (these scenes are below the
    // parallel threshold anyway; results do not depend on it).
    sim.res.params.parallel = false;
    sim.prime().map_err(AccuracyError::Priming)?;
    Ok(sim)
}

pub(super) fn gen_path() -> &'static Path {
    Path::new("<accuracy>.ron")
}

/// One step, recording its wall time.
pub(super) fn timed_step(sim: &mut Simulation, times: &mut Vec<f64>) -> Res<()> {
    let t0 = Instant::now();
    let r = sim.step();
    times.push(t0.elapsed().as_secs_f64());
    r.map_err(AccuracyError::RunStopped)
}

/// The cost of a deterministic run measured `reps` times: the sum over steps
/// of each step's fastest time. Another process taking the core lands on
/// different steps in each repeat, so this removes the time stolen on a
/// shared machine and leaves what the run costs on a free core; with one
/// repeat it is the plain wall time.
pub(super) fn fastest_per_step(runs: &[Vec<f64>]) -> f64 {
    let Some(first) = runs.first() else {
        return 0.0;
    };
    if runs.iter().any(|r| r.len() != first.len()) {
        // Not the same run (cannot happen for deterministic runs): the fastest total.
        return runs
            .iter()
            .map(|r| r.iter().sum::<f64>())
            .fold(f64::INFINITY, f64::min);
    }
    (0..first.len())
        .map(|k| runs.iter().map(|r| r[k]).fold(f64::INFINITY, f64::min))
        .sum()
}

/// The final state's bits (positions, velocities, spins, bond states), to
/// tell bit-identical runs from merely close ones.
pub(super) fn state_bits(sim: &Simulation) -> Vec<u64> {
    let st = &sim.res.state;
    let mut v = Vec::with_capacity(st.len() * 9 + sim.res.bonds.table.len());
    for d in &st.dy {
        for x in [d.pos, d.vel, d.omega] {
            v.extend(x.to_array().map(f64::to_bits));
        }
    }
    v.extend(sim.res.bonds.table.intact.iter().map(|&b| b as u64));
    v
}

/// Largest |Δx| between two states' positions \[m\] (for non-identical runs).
pub(super) fn max_position_diff(a: &[u64], b: &[u64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    let n = a.len().min(b.len());
    let mut worst = 0.0f64;
    // Positions are the first 3 of every 9 words.
    for k in (0..n).step_by(9) {
        if k + 3 > n {
            break;
        }
        for c in 0..3 {
            let d = (f64::from_bits(a[k + c]) - f64::from_bits(b[k + c])).abs();
            worst = worst.max(d);
        }
    }
    worst
}

pub(super) fn neighbour_seconds(sim: &Simulation) -> f64 {
    let t = &sim.res.diag.timers;
    t.names
        .iter()
        .zip(&t.nanos)
        .filter(|(n, _)| **n == "neighbour_search")
        .map(|(_, ns)| *ns as f64 * 1e-9)
        .sum()
}

#[derive(Clone)]
pub(super) struct Timing {
    pub(super) wall: f64,
    pub(super) steps: u64,
    pub(super) rebuilds: u64,
    pub(super) ns_seconds: f64,
    pub(super) pairs: usize,
    pub(super) particles: usize,
    pub(super) bits: Vec<u64>,
}

/// The gas for `steps` steps, its cost over `repeats` runs (`fastest_per_step`).
pub(super) fn gas_timing(
    n: usize,
    steps: u64,
    skin: f64,
    ledger: bool,
    repeats: usize,
) -> Res<Timing> {
    let mut all = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut s = build(gen_path(), &gas_text(n, 50.0 * SPC_SCALE, skin, ledger))?;
        let mut times = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            timed_step(&mut s, &mut times)?;
        }
        all.push(times);
        last = Some(s);
    }
    let s = last.expect("at least one repeat");
    Ok(Timing {
        wall: fastest_per_step(&all),
        steps,
        rebuilds: s.res.diag.neighbour_rebuilds,
        ns_seconds: neighbour_seconds(&s),
        pairs: s.res.contacts.pairs.len(),
        particles: s.res.state.len(),
        bits: state_bits(&s),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_path_replaces_adds_and_creates_fields() {
        let text = "(\n    run: (duration: Time(1.0)),\n    materials: { \"g\": (density: 1.0, tangential: Spring(mu_s: 0.1)) },\n)";
        let t = set_path(text, "run.duration", "Steps(3)").unwrap();
        assert!(t.contains("duration: Steps(3)"), "{t}");
        let t = set_path(text, "run.energy_ledger", "false").unwrap();
        assert!(t.contains("energy_ledger: false"), "{t}");
        let t = set_path(text, "guards.stop", "3.0").unwrap();
        assert!(t.contains("guards: (stop: 3.0)"), "{t}");
        let t = set_path(text, "materials.g.tangential.frame", "Project").unwrap();
        assert!(t.contains("Spring(mu_s: 0.1, frame: Project)"), "{t}");
        assert!(ron_cst::parse(&t).is_ok());
    }

    #[test]
    fn edit_errors_name_the_path() {
        let text = "(run: (duration: Time(1.0)))";
        let e = set_path(text, "run.duration.x", "1").unwrap_err();
        assert!(matches!(e, AccuracyError::Edit { .. }), "{e}");
        assert_eq!(e.exit_code(), 2);
        assert!(
            e.to_string().ends_with(
                "editing the scene at `run.duration.x`: the parent of `x` is not a struct"
            ),
            "{e}"
        );
    }
}
