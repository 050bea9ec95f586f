//! Body files: a built (usually bonded) body written once and loaded by
//! other scenes, e.g. the 90-bead target. RON, same conventions as scenes.
//!
//! ```ron
//! Body(
//!     name: "target",
//!     provenance: "built by scenes/target/build.ron, sinter 0.1.0",
//!     particles: [ (id: 0, position: (0.0, 0.0, 2.4e-3), radius: 2.4e-3, material: "glass"), ... ],
//!     bonds: [ (a: 0, b: 1, z: 3.1e-3, rho0: 4.32e-3, youngs: 4.0e6, area: 1.81e-5,
//!               damping: 0.0, limit: Strain(0.55), repulsive: false, intact: true), ... ],
//! )
//! ```
//! Particle ids are local to the file; loading gives them fresh scene ids.
//! `include: ["other.body.ron"]` merges other body files (paths relative to
//! this one); include cycles are an error.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::engine::components::TensileLimit;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename = "Body", deny_unknown_fields)]
pub struct BodyFile {
    #[serde(default)]
    pub name: String,
    /// Free text: how this body was made.
    #[serde(default)]
    pub provenance: String,
    /// Other body files merged into this one.
    #[serde(default)]
    pub include: Vec<String>,
    #[serde(default)]
    pub particles: Vec<BodyParticle>,
    #[serde(default)]
    pub bonds: Vec<BodyBond>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParticle {
    /// Local id, unique in this file.
    pub id: u64,
    /// Centre \[m\].
    pub position: DVec3,
    /// Radius \[m\].
    pub radius: f64,
    /// Material name; default the body's.
    #[serde(default)]
    pub material: Option<String>,
    /// Mass \[kg\]; default density × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    #[serde(default)]
    pub velocity: DVec3,
    #[serde(default)]
    pub angular_velocity: DVec3,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BodyBond {
    /// Local ids of the two particles.
    pub a: u64,
    pub b: u64,
    /// Zero-strain length \[m\].
    pub z: f64,
    /// Separation when bonded \[m\].
    pub rho0: f64,
    /// Young's modulus \[Pa\].
    pub youngs: f64,
    /// Effective area \[m²\].
    pub area: f64,
    /// γ \[kg/s\].
    #[serde(default)]
    pub damping: f64,
    pub limit: TensileLimit,
    #[serde(default)]
    pub repulsive: bool,
    #[serde(default = "yes")]
    pub intact: bool,
}

fn yes() -> bool {
    true
}
