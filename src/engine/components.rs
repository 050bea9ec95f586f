//! Plain-data ECS components. SI units throughout; every field says its unit.
//!
//! Entities are the truth between steps: the `drift` system gathers these
//! components into the dense [`crate::engine::resources::ParticleState`] at the start of a
//! step and the `kick` system writes them back at its end, so a test (or a
//! user system) that edits a component between steps is always seen.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Stable particle identity, allocated monotonically by the scene builder.
/// hecs recycles `Entity` ids, so anything that must be reproducible
/// (pair keys, fragment labels, random draws, output order) uses this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ParticleId(pub u64);

/// Centre position \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Position(pub DVec3);

/// Centre-of-mass velocity \[m/s\], synchronised with the position (full step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Velocity(pub DVec3);

/// Angular velocity \[rad/s\], synchronised with the position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AngularVelocity(pub DVec3);

/// Net force of the last force evaluation \[N\]; the leapfrog's first half-kick
/// of the next step needs it, so it is state, not scratch.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Force(pub DVec3);

/// Net torque of the last force evaluation \[N m\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Torque(pub DVec3);

/// Sphere radius \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Radius(pub f64);

/// Mass \[kg\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mass(pub f64);

/// Moment of inertia about any axis through the centre \[kg m²\]; (2/5) m s² for a solid sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inertia(pub f64);

/// Index into the scene's material table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MaterialId(pub u16);

/// Index of the scene body a particle came from (for per-body statistics and aiming).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BodyId(pub u32);

/// Marker: this particle is a projectile (excluded from target statistics).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Projectile;

/// How a particle moves. Free particles follow Newton; the others are driven
/// and absorb whatever force acts on them (the energy ledger books that work).
/// Only driven particles carry this component: an entity without it is free.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Integrated from forces and torques.
    Free,
    /// Position held. `spin_free`: torques still spin it (a pinned but rotating sphere).
    Fixed { spin_free: bool },
    /// Moves at a constant velocity \[m/s\] and constant spin \[rad/s\] whatever the forces.
    Prescribed { velocity: DVec3, spin: DVec3 },
}

impl Motion {
    pub fn translates_freely(&self) -> bool {
        matches!(self, Motion::Free)
    }
    pub fn rotates_freely(&self) -> bool {
        matches!(self, Motion::Free | Motion::Fixed { spin_free: true })
    }
}

/// Position of a particle in the dense per-step arrays. Maintained by the
/// engine (rewritten whenever the particle set changes); never set it yourself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot(pub u32);

/// A wall: an infinite plane (particles on the side the normal points to
/// are outside it; contact happens when a sphere crosses the plane) or one
/// of the finite primitives of `crate::engine::walls`, moving rigidly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Name from the scene (used in `walls.csv`).
    pub name: String,
    /// The anchor \[m\]: a point on the plane, or the origin of the
    /// primitive's frame (its rotation centre); moves with `velocity`.
    pub point: DVec3,
    /// A plane's unit normal at angle 0, pointing into the region where
    /// particles live (for other shapes, their axis or normal, for outputs).
    pub normal: DVec3,
    /// Prescribed velocity \[m/s\].
    pub velocity: DVec3,
    /// Material of the wall surface.
    pub material: MaterialId,
    /// The geometry in the wall's frame. Default: the plane.
    #[serde(default)]
    pub shape: crate::engine::walls::WallShape,
    /// Prescribed angular velocity about the anchor \[rad/s\].
    #[serde(default)]
    pub spin: DVec3,
    /// Angle turned so far about `spin` \[rad\].
    #[serde(default)]
    pub angle: f64,
}

/// Net force the particles exert on a wall during the last force evaluation \[N\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WallForce(pub DVec3);

/// Net torque the particles exert on a wall about its anchor during the
/// last force evaluation \[N m\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WallTorque(pub DVec3);

/// How a bond fails in tension.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TensileLimit {
    /// Breaks when the strain ρ/z − 1 exceeds this value (dimensionless).
    Strain(f64),
    /// Breaks when the net tensile force across the bond (bond force plus the
    /// SSDEM normal force) divided by A_eff exceeds this stress \[Pa\].
    Stress(f64),
}

/// A cohesive bond between two particles (paper Eqs. 1–2): a damped Hooke
/// spring along the centre line with its own zero-strain length and strength.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// The two particles (their `Entity` handles) …
    #[serde(skip, default = "dangling")]
    pub a: hecs::Entity,
    #[serde(skip, default = "dangling")]
    pub b: hecs::Entity,
    /// … and their stable ids (a < b), which define the pair key.
    pub id_a: ParticleId,
    pub id_b: ParticleId,
    /// Zero-strain length z \[m\].
    pub z: f64,
    /// Separation at which the bond was made, ρ₀ \[m\] (the overlap guard measures ρ₀ − ρ).
    pub rho0: f64,
    /// Young's modulus Y \[Pa\].
    pub youngs: f64,
    /// Effective area A_eff \[m²\].
    pub area: f64,
    /// Damping coefficient γ \[kg/s\] (force γ z ε̇ = γ u_n).
    pub damping: f64,
    /// Tensile failure rule.
    pub limit: TensileLimit,
    /// Whether the bond also pushes when compressed below z (ε < 0).
    pub repulsive: bool,
    /// False once broken; broken bonds stay as entities so outputs can list them.
    pub intact: bool,
}

fn dangling() -> hecs::Entity {
    hecs::Entity::DANGLING
}

impl Bond {
    /// Bond spring stiffness Y A_eff / z \[N/m\].
    pub fn stiffness(&self) -> f64 {
        self.youngs * self.area / self.z
    }
}

/// Fragment label of a particle: the smallest `ParticleId` in its bonded cluster.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fragment(pub u64);
