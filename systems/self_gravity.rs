//! `self_gravity`: Newtonian gravity between every pair of particles, by a
//! Barnes–Hut octree with quadrupole moments (`method: Tree`, the default)
//! or by exact pairwise summation (`method: Direct`, for checks); the
//! kernels are in `src/laws/gravity/`.
//!
//! Every particle feels and exerts gravity, driven ones included: the
//! potential energy is booked as stored energy (`potential_gravity`), so the
//! force on a prescribed particle must be part of the work the kick books
//! for it, or the ledger would not close.
//!
//! The tree is rebuilt from the positions at every force evaluation: a
//! resumed run rebuilds exactly the tree the uninterrupted run built at that
//! step (the build depends on positions and masses alone).
//!
//! With `dt: Auto` (or `Staged`) the step adapts to the field: every force
//! evaluation leaves the limit η √(ℓ / max|a|) on the next step, ℓ the
//! softening (the radius of each particle when ε = 0) and a the
//! gravitational acceleration alone (contacts have their own collision-time
//! rows). The initial-state rows cannot see a collapse concentrating the
//! mass inside a few ε; the acceleration can. The engine turns the limit
//! into a power-of-two rung of the Auto step (`engine::timestep::rung`);
//! the limit is the one piece of state a checkpoint must carry, because a
//! resumed run takes its first step before any force evaluation of its own.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::error::SimError;
use crate::engine::resources::Resources;
use crate::engine::schedule::{Stage, StateError, System};
use crate::engine::timestep::{PairReport, RowKind};
use crate::laws::gravity::{self, Field, Kernel, Octree};

/// `SelfGravity(theta: 0.5, softening: 0.0, g_const: 1.0)` (tree) or
/// `SelfGravity(method: Direct, softening: 0.0)` (exact pairwise sum).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// `Tree` (Barnes–Hut, quadrupole) or `Direct` (O(N²)). Default `Tree`.
    #[serde(default)]
    pub method: Method,
    /// Opening angle θ ∈ (0, 1] of the tree: a node of side s is used whole
    /// when the target is farther than s/θ + δ from its centre of mass.
    /// Default 0.5. Only with `method: Tree`.
    #[serde(default)]
    pub theta: Option<f64>,
    /// Plummer softening length ε \[m\]: the pair potential is −G m m' / √(r² + ε²).
    pub softening: f64,
    /// Gravitational constant G \[m³ kg⁻¹ s⁻²\]. Default 6.674e-11; scaled lab
    /// scenes raise it to make gravity matter on lab scales.
    #[serde(default = "g_si")]
    pub g_const: f64,
    /// η of the adaptive step dt ≤ η √(ℓ / max|a|). Default 0.1 with `dt:
    /// Auto`/`Staged`; refused with `dt: Fixed`, whose step never changes.
    #[serde(default)]
    pub eta: Option<f64>,
}

fn g_si() -> f64 {
    gravity::G_SI
}

/// How the field is summed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    #[default]
    Tree,
    Direct,
}

/// θ when the scene gives none.
pub const DEFAULT_THETA: f64 = 0.5;
/// η when the scene gives none (docs/gravity.md §5 measures the choice).
pub const DEFAULT_ETA: f64 = 0.1;

/// η of the adaptive step, if this scene's step adapts: it has
/// `SelfGravity` and a step the engine chooses (`Auto` or `Staged`).
pub fn adaptive_eta(scene: &crate::scene::schema::Scene) -> Option<f64> {
    use crate::scene::schema::DtSpec;
    if matches!(scene.run.dt, DtSpec::Fixed(_)) {
        return None;
    }
    scene.effects.iter().find_map(|e| match e {
        crate::systems::Effect::SelfGravity(s) => Some(s.eta.unwrap_or(DEFAULT_ETA)),
        _ => None,
    })
}

impl Spec {
    pub fn theta(&self) -> f64 {
        self.theta.unwrap_or(DEFAULT_THETA)
    }
    pub fn kernel(&self) -> Kernel {
        Kernel::new(self.g_const, self.softening)
    }
}

/// Why a `SelfGravity` spec is refused.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error(transparent)]
    Param(#[from] gravity::GravityError),
    #[error("`theta` applies to `method: Tree` only; remove it or use the tree")]
    ThetaWithDirect,
    #[error("`eta` must be in (0, 1], got {0}")]
    Eta(f64),
    #[error(
        "`eta` sets how the step adapts, and `run.dt: Fixed` never changes it; remove `eta`, or use `dt: Auto` to let the step adapt"
    )]
    EtaWithFixed,
}

pub fn check(spec: &Spec) -> Result<(), SpecError> {
    if spec.method == Method::Direct && spec.theta.is_some() {
        return Err(SpecError::ThetaWithDirect);
    }
    if let Some(eta) = spec.eta
        && !(eta > 0.0 && eta <= 1.0)
    {
        return Err(SpecError::Eta(eta));
    }
    gravity::check_params(Some(spec.theta()), spec.softening, spec.g_const)?;
    Ok(())
}

pub fn build(spec: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    check(spec).map_err(|e| e.to_string())?;
    if spec.eta.is_some() && ctx.dt.adaptive.is_none() {
        return Err(SpecError::EtaWithFixed.to_string().into());
    }
    Ok(Box::new(SelfGravity::new(spec.clone(), ctx.dt.adaptive)))
}

pub struct SelfGravity {
    pub spec: Spec,
    tree: Octree,
    /// Positions gathered from the dense state (scratch).
    pos: Vec<DVec3>,
    /// η when the step adapts.
    eta: Option<f64>,
    pub adapt: AdaptRecord,
}

/// What the adaptive step carries through a checkpoint and reports.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct AdaptRecord {
    /// The longest next step the last force evaluation allows \[s\].
    pub limit: f64,
    /// Steps taken shorter than the Auto step.
    pub shortened: u64,
    /// The shortest step taken \[s\] (∞ before the first).
    pub shortest: f64,
}

impl SelfGravity {
    pub fn new(spec: Spec, eta: Option<f64>) -> SelfGravity {
        SelfGravity {
            spec,
            tree: Octree::new(),
            pos: Vec::new(),
            eta,
            adapt: AdaptRecord {
                limit: f64::INFINITY,
                shortened: 0,
                shortest: f64::INFINITY,
            },
        }
    }

    /// The field of the current positions in `res` (also used by tools).
    pub fn field(&mut self, res: &Resources) -> Field {
        let st = &res.state;
        self.pos.clear();
        self.pos.extend(st.dy.iter().map(|d| d.pos));
        let k = self.spec.kernel();
        // Per-target sums never cross threads, so parallel evaluation gives
        // the same numbers; it pays from a few hundred particles.
        let parallel = st.len() >= 256;
        match self.spec.method {
            Method::Direct => {
                gravity::direct(&self.pos, &st.mass, k, parallel).expect("dense arrays agree")
            }
            Method::Tree => {
                self.tree
                    .build(&self.pos, &st.mass, self.spec.theta())
                    .expect("θ checked at build");
                self.tree.field(k, parallel)
            }
        }
    }
}

impl System for SelfGravity {
    fn name(&self) -> &'static str {
        "self_gravity"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let f = self.field(res);
        let st = &mut res.state;
        for k in 0..st.len() {
            st.dy[k].force += f.acc[k] * st.mass[k];
        }
        res.energy.elastic.gravity += f.potential_energy(&st.mass);
        if let Some(eta) = self.eta {
            // The minimum of ℓ/|a| (a min, so the same for any order of
            // evaluation); prescribed particles' steps are not integrated.
            let eps = self.spec.softening;
            let mut q = f64::INFINITY;
            for k in 0..st.len() {
                let a = f.acc[k].length();
                if st.inv_mass[k] > 0.0 && a > 0.0 {
                    let l = if eps > 0.0 { eps } else { st.radius[k] };
                    q = q.min(l / a);
                }
            }
            self.adapt.limit = eta * q.sqrt();
            if !res.clock.priming {
                let a = &mut self.adapt;
                a.shortest = a.shortest.min(res.clock.h);
                if res.clock.h < res.params.dt {
                    a.shortened += 1;
                }
            }
        }
        Ok(())
    }
    fn max_step(&self) -> Option<f64> {
        self.eta.map(|_| self.adapt.limit)
    }
    fn save(&self) -> Option<Vec<u8>> {
        self.eta
            .map(|_| postcard::to_stdvec(&self.adapt).expect("a record serialises"))
    }
    fn load(&mut self, state: &[u8]) -> Result<(), StateError> {
        self.adapt = postcard::from_bytes(state).map_err(StateError::decode(""))?;
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    /// Its `summary.json` section.
    fn summary(&self) -> Option<serde_json::Value> {
        let s = self;
        let a = &s.adapt;
        Some(serde_json::json!({
            "eta": s.eta,
            "steps_shortened": a.shortened,
            "shortest_step": if a.shortest.is_finite() { Some(a.shortest) } else { None },
        }))
    }
}

/// The time-step row of a scene with `SelfGravity`: the shortest of
/// - τ_dyn = √(R³/(G M)), R the largest extent of a particle from the centre
///   of mass (for a ball of bulk density ρ this is 1/√(4πGρ/3), the inverse of
///   the orbital spin rate at its surface);
/// - with `Contact`, the free-fall time of two touching spheres,
///   min_k √((2 s_k)³/(2 G m_k)), which bounds it when the particles are spread out;
/// - without `Contact` and with ε > 0, the period scale of the softened core,
///   √(ε³/(2 G m_max)), which bounds close encounters.
///
/// Its "steps" column is then steps per dynamical time.
pub fn dt_row(scene: &crate::scene::schema::Scene, built: &crate::scene::Built) -> Option<PairReport> {
    let spec = scene.effects.iter().find_map(|e| match e {
        crate::systems::Effect::SelfGravity(s) => Some(s),
        _ => None,
    })?;
    let ps = &built.particles;
    let g = spec.g_const;
    let m: f64 = ps.iter().map(|p| p.mass).sum();
    if ps.len() < 2 || !(m > 0.0 && g > 0.0) {
        return None;
    }
    let com = ps.iter().map(|p| p.position * p.mass).sum::<DVec3>() / m;
    let r = ps
        .iter()
        .map(|p| (p.position - com).length() + p.radius)
        .fold(0.0, f64::max);
    let mut best = ((r * r * r / (g * m)).sqrt(), "τ_dyn");
    let contact = scene
        .effects
        .iter()
        .any(|e| matches!(e, crate::systems::Effect::Contact));
    if contact {
        let t = ps
            .iter()
            .map(|p| ((2.0 * p.radius).powi(3) / (2.0 * g * p.mass)).sqrt())
            .fold(f64::INFINITY, f64::min);
        if t < best.0 {
            best = (t, "free fall");
        }
    } else if spec.softening > 0.0 {
        let m_max = ps.iter().map(|p| p.mass).fold(0.0, f64::max);
        let t = (spec.softening.powi(3) / (2.0 * g * m_max)).sqrt();
        if t < best.0 {
            best = (t, "ε core");
        }
    }
    Some(PairReport {
        pair: format!("self-gravity {}", best.1),
        k: 0.0,
        mu: m,
        tau: best.0,
        steps_per_collision: 0.0,
        approach_speed: 0.0,
        overlap_kinetic: 0.0,
        load: 0.0,
        overlap_load: 0.0,
        overlap_fraction: 0.0,
        // Warned on but never refused: see `RowKind::Dynamical`.
        kind: RowKind::Dynamical,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::testkit;
    use crate::systems::drift::Drift;

    #[test]
    fn the_system_applies_newton_s_law_and_books_the_potential() {
        let mut world = testkit::world(&[
            testkit::bead(0, DVec3::ZERO, DVec3::ZERO),
            testkit::bead(1, DVec3::new(0.1, 0.0, 0.0), DVec3::ZERO),
        ]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        let m = res.state.mass[0];
        for method in [Method::Tree, Method::Direct] {
            let spec = Spec {
                method,
                theta: None,
                softening: 0.0,
                g_const: 2.0,
                eta: None,
            };
            let mut s = SelfGravity::new(spec, None);
            res.energy.elastic = Default::default();
            for d in &mut res.state.dy {
                d.force = DVec3::ZERO;
            }
            s.run(&mut world, &mut res).unwrap();
            let f = 2.0 * m * m / 0.01;
            assert!((res.state.dy[0].force.x - f).abs() < 1e-12 * f);
            assert_eq!(res.state.dy[1].force, -res.state.dy[0].force);
            assert!((res.energy.elastic.gravity + 2.0 * m * m / 0.1).abs() < 1e-12 * f);
        }
    }

    #[test]
    fn specs_outside_their_range_are_refused_with_the_reason() {
        let ok = Spec {
            method: Method::Tree,
            theta: Some(0.5),
            softening: 0.0,
            g_const: 1.0,
            eta: None,
        };
        assert!(check(&ok).is_ok());
        let e = check(&Spec { theta: Some(2.0), ..ok.clone() }).unwrap_err().to_string();
        assert!(e.contains("`theta` must be in (0, 1]"), "{e}");
        let e = check(&Spec { method: Method::Direct, ..ok.clone() }).unwrap_err().to_string();
        assert!(e.contains("applies to `method: Tree` only"), "{e}");
        assert!(check(&Spec { method: Method::Direct, theta: None, ..ok.clone() }).is_ok());
        let e = check(&Spec { eta: Some(0.0), ..ok.clone() }).unwrap_err().to_string();
        assert!(e.contains("`eta` must be in (0, 1], got 0"), "{e}");
        assert!(check(&Spec { eta: Some(1.0), ..ok.clone() }).is_ok());
        let e = check(&Spec { g_const: -1.0, ..ok }).unwrap_err().to_string();
        assert!(e.contains("`g_const`"), "{e}");
    }
}
