//! Building a [`Simulation`] from a loaded scene: spawn the entities, turn
//! the scene's effects into systems through the registry, and add the
//! engine systems those effects need (`System::requires`):
//!
//! - `drift` and `kick` always;
//! - `neighbour_search` when a system needs the pair list ([`Need::Pairs`],
//!   e.g. `contact`, `van_der_waals`) or the wall pair list
//!   ([`Need::WallPairs`], `wall_contact`);
//! - `bond_break` when a system needs the scene's bonds ([`Need::Bonds`],
//!   `cohesion`);
//! - `stop_when` when the run has a stop rule (`run.stop_when`): every
//!   rule is judged there, after the step's analyses;
//! - `output` last.
//!
//! This lives with the systems, not in the engine, so the engine never
//! imports a system: `engine::sim` runs whatever schedule it is given.

use std::collections::BTreeMap;

use crate::engine::components::*;
use crate::engine::error::SceneError;
use crate::engine::resources::*;
use crate::engine::schedule::{Need, Schedule, System};
use crate::engine::sim::{
    Cadence, MAX_STEPS, RunOptions, Simulation, log_cadence, span_steps, spawn_particle,
};
use crate::scene::Loaded;
use crate::scene::schema::Span;
use crate::systems::BuildCtx;

impl Simulation {
    /// Spawn the scene and build its schedule.
    pub fn new(mut loaded: Loaded, opts: &RunOptions) -> Result<Simulation, SceneError> {
        let dt = crate::systems::timestep::analyse(&loaded.scene, &loaded.built);
        if !(dt.dt.is_finite() && dt.dt > 0.0) {
            return Err(SceneError::single(crate::scene::Locator::new(&loaded.source).issue(
                "run.dt",
                format!("the resolved time step {:e} s is not a positive finite number; check the stiffnesses and masses", dt.dt),
            )));
        }
        if !dt.errors.is_empty() {
            return Err(SceneError {
                issues: dt
                    .errors
                    .iter()
                    .map(|e| crate::scene::Locator::new(&loaded.source).issue("run.dt", e.clone()))
                    .collect(),
            });
        }
        let scene = &loaded.scene;
        let built = &loaded.built;
        let mut world = hecs::World::new();
        // Walls first: hecs reserves entity records relative to those that
        // exist, so spawning a wall after exactly reserving the particles'
        // would double the particles' entity records.
        for w in &built.walls {
            world.spawn((
                Wall {
                    name: w.name.clone(),
                    point: w.point,
                    normal: w.normal,
                    velocity: w.velocity,
                    material: MaterialId(w.material),
                    shape: w.shape.clone(),
                    spin: w.spin,
                    angle: 0.0,
                },
                WallForce::default(),
                WallTorque::default(),
            ));
        }
        crate::engine::sim::reserve_particles(&mut world, &built.particles);
        let mut entity_of = BTreeMap::new();
        for p in &built.particles {
            let e = spawn_particle(&mut world, p);
            entity_of.insert(p.id, e);
        }
        // Exactly, like the particles (entity records included: they are
        // reserved past the particles' now).
        world.reserve::<(Bond,)>(u32::try_from(built.bonds.len()).unwrap_or(u32::MAX));
        for b in &built.bonds {
            world.spawn((Bond {
                a: entity_of[&b.a],
                b: entity_of[&b.b],
                id_a: ParticleId(b.a),
                id_b: ParticleId(b.b),
                z: b.z,
                rho0: b.rho0,
                youngs: b.youngs,
                area: b.area,
                damping: b.damping,
                limit: b.limit,
                repulsive: b.repulsive,
                intact: b.intact,
            },));
        }
        let r_min = built
            .particles
            .iter()
            .map(|p| p.radius)
            .fold(f64::INFINITY, f64::min);
        let materials = built.materials.clone();
        let friction_orders = materials.any(|p| p.needs_impulses());
        let mut res = Resources::new(Params {
            dt: dt.dt,
            materials,
            guards: scene.guards,
            skin: scene.neighbour.skin * if r_min.is_finite() { r_min } else { 1.0 },
            extra_range: 0.0,
            energy_ledger: scene.run.energy_ledger,
            exact_onset: scene.run.contact_onset == crate::scene::schema::ContactOnset::Exact,
            seed: scene.run.seed,
            parallel: crate::engine::par::parallel_pays(built.particles.len()),
        });
        res.contacts.friction_orders = friction_orders;
        if scene.neighbour.order.sorts(built.particles.len()) {
            res.state.order = Some(std::sync::Arc::new(crate::engine::order::ranks(
                built.particles.iter().map(|p| (p.id, p.position, p.radius)),
            )));
        }
        // Effects become systems; their needs decide the engine systems.
        let mut effects: Vec<&crate::systems::Effect> = scene.effects.iter().collect();
        effects.sort_by_key(|e| e.order());
        let mut list: Vec<Box<dyn System>> = Vec::new();
        let mut issues = Vec::new();
        for e in effects {
            let ctx = BuildCtx {
                scene,
                res: &res,
                dt: &dt,
            };
            match e.build(&ctx) {
                Ok(s) => list.push(s),
                Err(msg) => {
                    let i = scene
                        .effects
                        .iter()
                        .position(|x| std::ptr::eq(x, e))
                        .unwrap_or(0);
                    issues.push(
                        crate::scene::Locator::new(&loaded.source)
                            .issue(&format!("effects[{i}]"), msg.0),
                    );
                }
            }
        }
        if !built.bonds.is_empty() && !Schedule::needs(&list, Need::Bonds) {
            issues.push(crate::scene::Locator::new(&loaded.source).issue(
                "effects",
                format!(
                    "the scene's bodies carry {} bonds (from a body file) but `effects` does not name `Cohesion`: add it, or the bonds would have no effect",
                    built.bonds.len()
                ),
            ));
        }
        if !issues.is_empty() {
            return Err(SceneError { issues });
        }
        let pairs = Schedule::needs(&list, Need::Pairs);
        let walls = Schedule::needs(&list, Need::WallPairs);
        res.params.extra_range = list
            .iter()
            .filter_map(|s| s.neighbour_range())
            .fold(0.0, f64::max);
        if res.params.extra_range > 0.0 {
            crate::scene::memory::check_neighbours(built, res.params.skin + res.params.extra_range)
                .map_err(|m| {
                    SceneError::single(
                        crate::scene::Locator::new(&loaded.source).issue("effects", m.to_string()),
                    )
                })?;
        }
        list.push(Box::new(crate::systems::drift::Drift));
        if pairs || walls {
            list.push(Box::new(
                crate::systems::neighbour_search::NeighbourSearch::new(pairs, walls),
            ));
        }
        if Schedule::needs(&list, Need::Bonds) {
            list.push(Box::new(crate::systems::bond_break::BondBreak::default()));
        }
        list.push(Box::new(crate::systems::kick::Kick::default()));
        let log_every = log_cadence(scene, &dt);
        let output_every = scene
            .run
            .output_interval
            .as_ref()
            .map(|s| Cadence::new(s, &dt));
        let mut output =
            crate::systems::output::Output::new(opts.out_dir.clone(), output_every, log_every);
        output.body_file = scene.output.body_file.clone();
        output.keep = opts.keep;
        output.scene = Some(crate::io::run_dir::SceneId::of(&loaded.source));
        if scene.output.vtk && opts.keep.extras() {
            output.vtk = Some(crate::io::vtk_output::write_snapshot);
        }
        if let Some(rule) = &scene.run.stop_when {
            list.push(Box::new(crate::systems::stop_when::StopWhen::new(
                rule.clone(),
                log_every,
            )));
        }
        list.push(Box::new(output));
        let schedule = Schedule::new(list);
        let loc = crate::scene::Locator::new(&loaded.source);
        // Step counts must be finite and sane before anything is allocated or written.
        for (path, span) in [
            ("run.duration", Some(&scene.run.duration)),
            ("run.output_interval", scene.run.output_interval.as_ref()),
            ("run.log_interval", scene.run.log_interval.as_ref()),
            ("run.checkpoint_every", scene.run.checkpoint_every.as_ref()),
        ] {
            let n = match span {
                Some(Span::Time(t)) => t / dt.dt,
                Some(Span::Steps(n)) => *n as f64,
                None => continue,
            };
            if !(n.is_finite() && n <= MAX_STEPS as f64) {
                return Err(SceneError::single(loc.issue(
                    path,
                    format!(
                        "this is {n:.3e} steps at dt = {:.3e} s; at most {MAX_STEPS:.0e} steps are allowed",
                        dt.dt
                    ),
                )));
            }
        }
        let (end_step, end_time) = match (scene.run.duration, dt.coarse_dt) {
            (Span::Time(t), Some(_)) => (MAX_STEPS, Some(t)),
            _ => (span_steps(&scene.run.duration, dt.dt), None),
        };
        let checkpoint_every = scene
            .run
            .checkpoint_every
            .as_ref()
            .map(|s| span_steps(s, dt.dt));
        let built_hash = crate::engine::checkpoint::built_hash(&loaded.built);
        // The entities hold the particles from here on (see `Simulation::loaded`).
        loaded.built.particles = Vec::new();
        Ok(Simulation {
            world,
            res,
            schedule,
            loaded,
            built_hash,
            dt,
            end_step,
            primed: false,
            resumed: false,
            initialised: false,
            checkpoint_every,
            out_dir: opts.out_dir.clone(),
            wall_seconds: 0.0,
            end_time,
            fine_steps: 0,
            coarse_steps: 0,
            ticks: 0,
            flush_anchor: None,
        })
    }
}
