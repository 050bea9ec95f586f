//! Running one stage of a recipe, and turning its output into the product
//! later stages load.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;

use glam::DVec3;

use super::{BuildError, FillReport, PreparedFill, Stage, StageReport, StageSpec, fill, io_err};
use crate::engine::error::{SceneError, SimError};
use crate::engine::sim::{RunOptions, Simulation};
use crate::scene::body_file::BodyFile;
use crate::scene::schema::Scene;

/// The product as later stages see it: at rest and/or centred as the stage
/// asks, its provenance naming the recipe and stage and what was done.
pub(super) fn finish_product(
    path: &Path,
    text: &str,
    spec: &StageSpec,
    stage: &str,
    command: &str,
) -> Result<String, BuildError> {
    let mut body: BodyFile = crate::scene::parse(path, text)?;
    body.provenance
        .push_str(&format!("; stage {stage} of `{command}`"));
    if spec.at_rest {
        for p in &mut body.particles {
            p.velocity = DVec3::ZERO;
            p.angular_velocity = DVec3::ZERO;
        }
        body.provenance
            .push_str("; velocities and spins zeroed (at_rest)");
    }
    if spec.centre {
        let pos: Vec<DVec3> = body.particles.iter().map(|p| p.position).collect();
        let mass: Vec<f64> = body
            .particles
            .iter()
            .map(|p| p.mass.unwrap_or(p.radius.powi(3)))
            .collect();
        let c = crate::engine::geom::centre_of_mass(&pos, &mass);
        for p in &mut body.particles {
            p.position -= c;
        }
        body.provenance.push_str(&format!(
            "; moved by ({:e}, {:e}, {:e}) m to put its centre of mass at the origin (centre)",
            -c.x, -c.y, -c.z
        ));
    }
    Ok(body_text(&body))
}

/// Body-file text in the layout `output::body_file_text` writes.
pub(super) fn body_text(body: &BodyFile) -> String {
    let cfg = ron::ser::PrettyConfig::new()
        .depth_limit(3)
        .struct_names(true);
    ron::ser::to_string_pretty(body, cfg).expect("a body file serialises")
}

fn max_speed(path: &Path, text: &str) -> Result<f64, BuildError> {
    let body: BodyFile = crate::scene::parse(path, text)?;
    Ok(body
        .particles
        .iter()
        .map(|p| p.velocity.length())
        .fold(0.0, f64::max))
}

/// Rewrite issues about the stage's copy of a scene to name the recipe's original.
fn blame_original(mut e: SceneError, copy: &Path, original: &Path) -> SceneError {
    for i in &mut e.issues {
        if i.file == copy {
            i.file = original.to_path_buf();
        }
    }
    e
}

/// Write a fill stage's beads where its scene loads them: the region's
/// base is the top of what the scene already holds, known only now.
fn pour(
    pf: &PreparedFill,
    st: &Stage,
    dir: &Path,
    carried: &BTreeMap<String, String>,
    command: &str,
) -> Result<FillReport, BuildError> {
    let scene: Scene = crate::scene::parse(&st.path, &st.text)?;
    let mut loaded = Vec::new();
    for name in &st.inputs {
        loaded.push(crate::scene::parse::<BodyFile>(
            &dir.join(name),
            &carried[name],
        )?);
    }
    let base = fill::base(&pf.mould, &scene, &loaded.iter().collect::<Vec<_>>())
        .expect("checked: a fill stage has a floor or loads beads");
    let f = &pf.spec;
    let body = fill::body(
        f,
        &pf.mould,
        base,
        &pf.placed,
        format!(
            "random fill of stage {} of `{}`: {} beads of radius {:e} m scattered in the mould (radius {:e} m) over {:e} m above {:e} m along its axis, seed {}, key {}",
            st.stem, command, f.count, f.radius, pf.mould.radius, f.height, base, pf.seed, pf.key
        ),
    );
    let p = dir.join(&f.file);
    crate::io::output::atomic_write(&p, body_text(&body).as_bytes()).map_err(|e| io_err(&p, e))?;
    Ok(FillReport {
        file: f.file.clone(),
        count: f.count,
        radius: f.radius,
        seed: pf.seed,
        key: pf.key,
        base,
        height: f.height,
    })
}

/// Run one stage; returns its report and its product's text (as written).
pub(super) fn run_stage(
    st: &Stage,
    index: usize,
    count: usize,
    out: &Path,
    carried: &BTreeMap<String, String>,
    command: &str,
    quiet: bool,
) -> Result<(StageReport, String), BuildError> {
    let dir = out.join(&st.stem);
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    for name in &st.inputs {
        let p = dir.join(name);
        crate::io::output::atomic_write(&p, carried[name].as_bytes()).map_err(|e| io_err(&p, e))?;
    }
    let fill = match &st.fill {
        Some(pf) => Some(pour(pf, st, &dir, carried, command)?),
        None => None,
    };
    let file_name = st.path.file_name().expect("checked: a .ron file name");
    let copy = dir.join(file_name);
    crate::io::output::atomic_write(&copy, st.text.as_bytes()).map_err(|e| io_err(&copy, e))?;
    let loaded = crate::scene::load_str(&copy, &st.text, &[])
        .map_err(|e| blame_original(e, &copy, &st.path))?;
    let mut sim = Simulation::new(
        loaded,
        &RunOptions {
            out_dir: Some(dir.clone()),
            ..Default::default()
        },
    )
    .map_err(|e| blame_original(e, &copy, &st.path))?;
    if !quiet {
        for w in &sim.dt.warnings {
            eprintln!("warning: {}: {w}", st.path.display());
        }
    }
    let bar = if quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(sim.end_step);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} {bar:30.cyan/blue} {pos}/{len} steps",
            )
            .expect("valid template"),
        );
        b.set_prefix(format!("[{}/{count}] {}", index + 1, st.stem));
        b
    };
    let r = sim.run(|s| bar.set_position(s.res.clock.step));
    bar.finish_and_clear();
    let status = match &r {
        Ok(()) => "completed".to_string(),
        Err(e) => format!("stopped: {e}"),
    };
    let doc = crate::io::summary::summary(&mut sim, &status, rayon::current_num_threads());
    let summary_path = dir.join("summary.json");
    crate::io::output::atomic_write(
        &summary_path,
        serde_json::to_string_pretty(&doc)
            .expect("summary serialises")
            .as_bytes(),
    )
    .map_err(|e| io_err(&summary_path, e))?;
    if let Err(e) = r {
        let msg = format!("error: stage {} ({}): {e}", index + 1, st.path.display());
        return Err(match e {
            SimError::Numerical { .. } => BuildError::Numerical(msg),
            SimError::Interrupted { .. } => BuildError::Interrupted(msg),
            SimError::Io(_) => BuildError::Io(msg),
            // Raised by systems that can only check their parameters once
            // the masses are known (the tether's stiffness against the step):
            // the scene asks for something that cannot run.
            SimError::Other(_) => BuildError::Input(msg),
        });
    }
    let product_path = dir.join(&st.product);
    let text = std::fs::read_to_string(&product_path).map_err(|e| io_err(&product_path, e))?;
    let report = StageReport {
        scene: st.path.display().to_string(),
        dir: dir.display().to_string(),
        product: st.product.clone(),
        particles: sim.res.state.len(),
        bonds: sim.res.bonds.table.intact.iter().filter(|b| **b).count(),
        steps: sim.res.clock.step,
        dt: sim.res.params.dt,
        simulated_seconds: sim.res.clock.time,
        wall_seconds: sim.wall_seconds,
        max_speed_at_end: max_speed(&product_path, &text)?,
        max_overlap_fraction: sim.res.diag.guards.max_fraction,
        fill,
    };
    if !quiet {
        eprintln!(
            "[{}/{count}] {}: {} particles, {} bonds, {} steps ({:.3e} s simulated) in {:.2} s; fastest particle at the end {:.2e} m/s",
            index + 1,
            st.stem,
            report.particles,
            report.bonds,
            report.steps,
            report.simulated_seconds,
            report.wall_seconds,
            report.max_speed_at_end
        );
    }
    Ok((report, text))
}
