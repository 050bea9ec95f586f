//! Building blocks for system-level unit tests: a world of a few particles
//! and resources around it, without any scene file.

use glam::DVec3;

use crate::engine::components::Motion;
use crate::engine::guards::GuardSpec;
use crate::engine::resources::{Params, Resources};
use crate::laws::materials::MaterialSpec;
use crate::laws::materials::MaterialTable;
use crate::scene::BuiltParticle;

/// The paper's glass (k_n = 5.91e4 N/m, C_n = 1.16 kg/s), optionally frictional.
pub fn glass(mu_s: Option<f64>) -> MaterialTable {
    let tangential = match mu_s {
        Some(mu_s) => format!("Spring(mu_s: {mu_s:?}, c_t: 1.3)"),
        None => "Frictionless".into(),
    };
    let text = format!(
        "(density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16), tangential: {tangential})"
    );
    let spec: MaterialSpec = crate::scene::ron_options()
        .from_str(&text)
        .expect("the test material parses");
    MaterialTable::resolve(&[("glass".into(), spec)], &[]).expect("valid material")
}

/// Resources with step `dt` over `materials`.
pub fn resources(materials: MaterialTable, dt: f64) -> Resources {
    Resources::new(Params {
        dt,
        materials,
        guards: GuardSpec::default(),
        skin: 0.5e-3,
        extra_range: 0.0,
        energy_ledger: true,
        exact_onset: false,
        seed: 0,
        parallel: false,
    })
}

/// A free glass bead of radius 2.4 mm (material 0).
pub fn bead(id: u64, position: DVec3, velocity: DVec3) -> BuiltParticle {
    let r = 2.4e-3;
    BuiltParticle {
        id,
        position,
        velocity,
        angular_velocity: DVec3::ZERO,
        radius: r,
        mass: crate::scene::build::sphere_mass(2500.0, r),
        material: 0,
        motion: Motion::Free,
        projectile: false,
        body: 0,
    }
}

/// A world holding these particles.
pub fn world(particles: &[BuiltParticle]) -> hecs::World {
    let mut w = hecs::World::new();
    for p in particles {
        crate::engine::sim::spawn_particle(&mut w, p);
    }
    w
}
