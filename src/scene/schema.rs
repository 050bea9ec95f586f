//! The RON scene schema. Every field documents its unit and default; the
//! same text is in `docs/scene-format.md`. Unknown fields are rejected
//! (`deny_unknown_fields`) so a typo is an error with its position, never a
//! silently ignored setting.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use super::wall_shape::{Caps, SideSpec, WallShapeSpec};

/// A whole scene file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-text title, copied to `summary.json`.
    #[serde(default)]
    pub name: String,
    /// Run control: duration, time step, output cadence, seed.
    pub run: RunSpec,
    /// Named materials. Material ids follow the alphabetical order of the names.
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Explicit parameters for unlike (or like) material pairs; a slot given
    /// here replaces the mixed value.
    #[serde(default)]
    pub pairs: Vec<PairOverride>,
    /// The effects this scene needs; each one becomes a scheduled system and
    /// nothing else runs (no `Gravity` here means no gravity system).
    pub effects: Vec<Effect>,
    /// Neighbour-search settings.
    #[serde(default)]
    pub neighbour: NeighbourSpec,
    /// Overlap guard thresholds.
    #[serde(default)]
    pub guards: GuardSpec,
    /// Groups of particles.
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// Walls: planes and finite primitives.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Projectiles aimed at bodies.
    #[serde(default)]
    pub projectiles: Vec<ProjectileSpec>,
    /// What files to write besides the defaults.
    #[serde(default)]
    pub output: OutputSpec,
}

/// Run control.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// How long to run: `Time(seconds)` or `Steps(n)`.
    pub duration: Span,
    /// Time step: `Fixed(seconds)` or `Auto(steps_per_collision: N)`. Default `Auto(steps_per_collision: 50)`.
    #[serde(default)]
    pub dt: DtSpec,
    /// Accept fewer than 5 steps per collision (otherwise an error). Default false.
    #[serde(default)]
    pub allow_coarse_dt: bool,
    /// Snapshot cadence (`particles-NNNNNN.csv`, VTK). Default: none, only the final state.
    #[serde(default)]
    pub output_interval: Option<Span>,
    /// Cadence of the streamed rows in `energy.csv` and `walls.csv`. Default: 1/1000 of the run.
    #[serde(default)]
    pub log_interval: Option<Span>,
    /// Checkpoint cadence. Default: none.
    #[serde(default)]
    pub checkpoint_every: Option<Span>,
    /// Seed for every random draw of the scene (packings, bond strengths). Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Keep the energy ledger (a few % of the step cost). Default true.
    #[serde(default = "yes")]
    pub energy_ledger: bool,
    /// Stop early when a condition holds (checked at log intervals). Default: none.
    #[serde(default)]
    pub stop_when: Option<StopRule>,
    /// How a contact that starts or ends inside a step is integrated. Default `Exact`.
    #[serde(default)]
    pub contact_onset: ContactOnset,
}

/// How the kick applies a contact force whose overlap begins or ends
/// inside the step (docs/physics.md §4).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum ContactOnset {
    /// The force at the evaluated overlap acts over the whole kick (zero if
    /// the surfaces are apart): a first-order error in ε_n at onset and release.
    Step,
    /// The impulse is integrated over only the part of the kick in which the
    /// pair overlaps, the overlap taken linear in time: second order. The
    /// default: the same worst-case restitution error at a fifth of the steps
    /// per collision for about 5 % more work per step (docs/accuracy-cost.md).
    #[default]
    Exact,
}

fn yes() -> bool {
    true
}

fn one() -> f64 {
    1.0
}

/// An amount of simulated time or a number of steps.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
pub enum Span {
    /// Seconds of simulated time.
    Time(f64),
    /// Number of steps.
    Steps(u64),
}

/// Time-step choice.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum DtSpec {
    /// A fixed step \[s\].
    Fixed(f64),
    /// The shortest collision time over the pairs that can meet, divided by `steps_per_collision`.
    Auto { steps_per_collision: f64 },
    /// Two steps, each `steps_per_collision` of its own collision time: a fine
    /// one (all pairs) while any projectile is in contact or about to be, and
    /// a coarse one (the pairs without projectiles) otherwise. A stiff
    /// projectile pair then costs fine steps only while it matters
    /// (docs/accuracy-cost.md). Output cadences given as `Time` are then
    /// honoured in simulated time.
    Staged { steps_per_collision: f64 },
}

impl Default for DtSpec {
    fn default() -> Self {
        DtSpec::Auto {
            steps_per_collision: 50.0,
        }
    }
}

/// Early stop conditions.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum StopRule {
    /// Stop when no bond has broken for `quiet` seconds, no two target
    /// fragments are in contact, and at least `min_time` has passed.
    FragmentsSeparated { quiet: f64, min_time: f64 },
    /// Stop once the force on wall `wall` has exceeded `min_force` \[N\] and then
    /// fallen below `fraction` of its peak (a specimen that has failed).
    WallForceDrop {
        wall: String,
        min_force: f64,
        fraction: f64,
    },
}

// A material is the laws' input: it lives with them (`crate::laws::materials`).
pub use crate::laws::materials::MaterialSpec;

// The slot enums live with their laws (`crate::laws::<slot>`); re-exported
// here because they are part of the scene schema.
pub use crate::laws::damping::DampingSpec;
pub use crate::laws::frame::FrameMethod;
pub use crate::laws::normal::NormalSpec;
pub use crate::laws::rolling::RollingSpec;
pub use crate::laws::tangential::TangentialSpec;
pub use crate::laws::twisting::TwistingSpec;
/// The effects a scene can name: one per entry of the registry in
/// `systems/mod.rs` (a plug-in system adds its own).
pub use crate::systems::Effect;

pub use crate::laws::materials::PairOverride;

/// Neighbour search.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NeighbourSpec {
    /// Verlet skin as a fraction of the smallest radius. Default 0.3.
    #[serde(default = "default_skin")]
    pub skin: f64,
    /// The order particles sit in memory: `Auto` (sorted in space from 4096
    /// particles on), `Id` or `Cells`. Only speed and round-off depend on it:
    /// the outputs list particles by id either way.
    #[serde(default)]
    pub order: crate::engine::order::ParticleOrder,
}

fn default_skin() -> f64 {
    0.3
}

impl Default for NeighbourSpec {
    fn default() -> Self {
        NeighbourSpec {
            skin: default_skin(),
            order: Default::default(),
        }
    }
}

// The overlap guards are the engine's (`crate::engine::guards`).
pub use crate::engine::guards::GuardSpec;

/// A group of particles.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Name used by projectiles and outputs. Default `body<i>`.
    #[serde(default)]
    pub name: Option<String>,
    /// Where the particles come from.
    pub source: BodySource,
    /// Material of particles that do not name their own.
    #[serde(default)]
    pub material: Option<String>,
    /// Translation added to every position \[m\]. Default 0.
    #[serde(default)]
    pub offset: DVec3,
    /// Rotation applied about the body's centre before the offset: axis and angle \[rad\]. Default none.
    #[serde(default)]
    pub rotate: Option<(DVec3, f64)>,
    /// Velocity added to every particle \[m/s\]. Default 0.
    #[serde(default)]
    pub velocity: DVec3,
    /// Spin given to every particle \[rad/s\]. Default 0.
    #[serde(default)]
    pub angular_velocity: DVec3,
    /// How the particles move. Default `Free`.
    #[serde(default)]
    pub motion: MotionSpec,
    /// Bond the body's particles together at load. Default none (a body file may carry its own bonds).
    #[serde(default)]
    pub bonds: Option<BondSpec>,
    /// Move every centre this fraction closer to the body's centroid before bonding (the paper uses 0.1). Default 0.
    #[serde(default)]
    pub contract: f64,
    /// Multiply every mass (and moment of inertia) by this factor. Mass
    /// scaling for quasi-static tests: collision times grow by its square
    /// root, so a slow loading needs that many fewer steps; valid while the
    /// loading stays far slower than the (scaled) wave speed — check by
    /// comparing against an unscaled run at the fastest rate. Default 1.
    #[serde(default = "one")]
    pub mass_scale: f64,
}

/// Motion of a body's particles.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub enum MotionSpec {
    #[default]
    Free,
    /// Position held; `spin_free: true` lets torques spin the particles.
    Fixed {
        #[serde(default)]
        spin_free: bool,
    },
    /// Constant velocity \[m/s\] and spin \[rad/s\], whatever the forces.
    Prescribed {
        velocity: DVec3,
        #[serde(default)]
        spin: DVec3,
    },
}

/// Particle sources.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub enum BodySource {
    /// Explicit spheres.
    Spheres(Vec<SphereSpec>),
    /// A simple-cubic lattice of equal spheres.
    Lattice(LatticeSpec),
    /// Seeded random non-overlapping spheres in a box.
    RandomPacking(PackingSpec),
    /// A body file (RON, see docs/scene-format.md), path relative to the scene file.
    File(String),
    /// A CSV table of spheres (columns x, y, z, radius; optional vx, vy, vz,
    /// wx, wy, wz, mass, material), e.g. a `particles.csv` sinter wrote;
    /// relative to the scene file. Read as a stream: the form for large states.
    Csv(String),
}

/// One explicit sphere.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// Centre \[m\].
    pub position: DVec3,
    /// Radius \[m\].
    pub radius: f64,
    /// Velocity \[m/s\]. Default 0.
    #[serde(default)]
    pub velocity: DVec3,
    /// Spin \[rad/s\]. Default 0.
    #[serde(default)]
    pub angular_velocity: DVec3,
    /// Material; default the body's.
    #[serde(default)]
    pub material: Option<String>,
    /// Mass \[kg\]; default density × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Overrides the body's motion for this sphere.
    #[serde(default)]
    pub motion: Option<MotionSpec>,
}

/// Simple-cubic lattice.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    /// Sphere radius \[m\].
    pub radius: f64,
    /// Centre of the first sphere \[m\].
    pub origin: DVec3,
    /// Spheres along x, y, z.
    pub counts: (u64, u64, u64),
    /// Centre spacing \[m\]. Default 2 × radius (touching).
    #[serde(default)]
    pub spacing: Option<f64>,
    /// Random displacement of each centre, as a fraction of the radius (seeded). Default 0.
    #[serde(default)]
    pub jitter: f64,
}

/// Random packing by sequential placement with rejection.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PackingSpec {
    /// Number of spheres.
    pub count: u64,
    /// Radius \[m\]: `Fixed(r)` or `Uniform(min, max)`.
    pub radius: RadiusDist,
    /// Box corners \[m\]; spheres lie entirely inside.
    pub min: DVec3,
    pub max: DVec3,
    /// Velocity drawn uniformly in a ball of this speed \[m/s\]. Default 0.
    #[serde(default)]
    pub speed: f64,
}

/// A radius distribution.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
pub enum RadiusDist {
    Fixed(f64),
    Uniform(f64, f64),
}

/// How to bond a body at load.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BondSpec {
    /// Which pairs get a bond. Default `Overlapping`.
    #[serde(default)]
    pub rule: BondRule,
    /// Young's modulus Y \[Pa\].
    pub youngs: Dist,
    /// Tensile failure. Default `DefaultStrain` (ε_max = 2 s_eff/z − 1: breaks when the spheres stop touching).
    #[serde(default)]
    pub limit: LimitSpec,
    /// Bond damping. Default `Coefficient(0.0)`.
    #[serde(default)]
    pub damping: BondDampingSpec,
    /// Also push when compressed below z. Default false.
    #[serde(default)]
    pub repulsive: bool,
}

/// Which pairs are bonded.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
pub enum BondRule {
    /// Every overlapping pair, with z from the equilibrium rule (the body starts at rest).
    #[default]
    Overlapping,
    /// Every pair whose surfaces are closer than this gap \[m\]; non-overlapping
    /// pairs get z = ρ₀ and need an explicit `limit`.
    WithinGap(f64),
}

/// A value, or a truncated Gaussian drawn per bond from a generator keyed by
/// (pair ids, scene seed).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum Dist {
    Fixed(f64),
    Gaussian {
        mean: f64,
        std: f64,
        min: f64,
        max: f64,
    },
}

/// Tensile limit choice.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
pub enum LimitSpec {
    /// ε_max = 2 s_eff / z − 1 (the paper's default).
    #[default]
    DefaultStrain,
    /// ε_max drawn per bond.
    Strain(Dist),
    /// Stress limit \[Pa\] on the net tensile force over A_eff, drawn per bond.
    Stress(Dist),
}

/// Bond damping γ.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
pub enum BondDampingSpec {
    /// γ \[kg/s\].
    Coefficient(f64),
    /// γ as a fraction of γ_crit = sqrt(4 μ Y A_eff / z).
    CriticalFraction(f64),
}

impl Default for BondDampingSpec {
    fn default() -> Self {
        BondDampingSpec::Coefficient(0.0)
    }
}

/// A wall: an infinite plane (`point`, `normal`; the default shape) or a
/// finite primitive given by `shape`, translating at `velocity` and turning
/// at `angular_velocity` about its anchor.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Name in `walls.csv`. Default `wall<i>`.
    #[serde(default)]
    pub name: Option<String>,
    /// A plane's point \[m\] (Plane walls only, where it is required).
    #[serde(default)]
    pub point: Option<DVec3>,
    /// A plane's normal, pointing towards the particles (normalised at load;
    /// Plane walls only, where it is required).
    #[serde(default)]
    pub normal: Option<DVec3>,
    /// Geometry. Default `Plane`.
    #[serde(default)]
    pub shape: WallShapeSpec,
    /// Prescribed velocity \[m/s\]. Default 0.
    #[serde(default)]
    pub velocity: DVec3,
    /// Prescribed angular velocity \[rad/s\] about an axis through
    /// `rotation_center` (the vector's direction; right-handed). Default 0.
    #[serde(default)]
    pub angular_velocity: DVec3,
    /// The point the wall turns about \[m\]. Default: the shape's anchor —
    /// a plane's `point`, a rectangle's or disk's `center`, a cylinder's or
    /// cone's `axis_point`, the centre of a mesh's bounding box.
    #[serde(default)]
    pub rotation_center: Option<DVec3>,
    /// Surface material.
    pub material: String,
    /// Peak force this wall is expected to carry \[N\] (a loading plate), for
    /// `sinter check`'s predicted overlap F/k_n. Default: the weight estimate.
    #[serde(default)]
    pub load: Option<f64>,
}

/// A projectile fired at a body.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectileSpec {
    /// Name. Default `projectile<i>`.
    #[serde(default)]
    pub name: Option<String>,
    pub material: String,
    /// Radius \[m\].
    pub radius: f64,
    /// Mass \[kg\]; default density × volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Speed \[m/s\].
    pub speed: f64,
    /// Direction of flight (normalised at load). Default (0, 0, −1).
    #[serde(default = "down")]
    pub direction: DVec3,
    /// Name of the body aimed at.
    pub target: String,
    /// Aim point as (X, Y) offsets \[m\] from the body's centre of mass, in the
    /// plane normal to `direction`: X along `x_axis` projected on that plane, Y = X × direction.
    #[serde(default)]
    pub aim: (f64, f64),
    /// Reference for the X offset. Default (1, 0, 0) (for a downward shot X = +x, Y = +y).
    #[serde(default = "x_axis")]
    pub x_axis: DVec3,
    /// Surface gap to the first particle on the line of flight at t = 0 \[m\]. Default 0.05 × radius.
    #[serde(default)]
    pub gap: Option<f64>,
}

fn down() -> DVec3 {
    DVec3::new(0.0, 0.0, -1.0)
}
fn x_axis() -> DVec3 {
    DVec3::X
}

/// Optional outputs.
#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Write VTK PolyData snapshots at output intervals (`vtk/particles_NNNNNN.vtp`
    /// with bonds as lines, `vtk/walls_NNNNNN.vtp`, and `particles.pvd` / `walls.pvd`
    /// collections for ParaView). Needs `run.output_interval`. Default false.
    #[serde(default)]
    pub vtk: bool,
    /// Write the bonded body (positions, bonds) at the end as a body file with this name. Default none.
    #[serde(default)]
    pub body_file: Option<String>,
    /// Experimental fragment list to score the final state against (fidelity A), relative to the scene file.
    #[serde(default)]
    pub experiment: Option<String>,
}
