//! `spin_up`: a slow, YORP-like spin ramp. Every freely moving particle
//! within `radius` of the body's centre of mass c gets the force and torque
//! that give the whole set a rigid angular acceleration α about the axis â:
//!
//! F_k = m_k α â × (x_k − c),  τ_k = I_k α â,
//!
//! so a body rotating rigidly at ω gains α per second, whatever its shape,
//! and the forces sum to zero (c is the centre of mass of the same set), so
//! momentum is untouched. Particles farther than `radius` have left the
//! body and feel nothing. The work done is booked as `work_external`.
//!
//! A particle counts as *shed* when it is farther than `radius`, or when it
//! is outside the body's initial extent R₀ and touches nothing (with
//! `Contact`): a sphere lifted off the equator loses its contacts at once,
//! while reaching a distant sphere would take it a good part of an orbit,
//! during which the ramp goes on. `stop_at_shed` ends the run once the shed
//! mass fraction reaches it (the body has failed).
//!
//! The system also measures the body's actual spin ω = L·â / I_â of the
//! same set (which lags α t when the body deforms or slips), and records
//! the spin at the first mass loss and at the stop; `summary.json` reports
//! them under `spin_up`.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::error::SimError;
use crate::engine::resources::Resources;
use crate::engine::schedule::{Stage, StateError, System};

/// `SpinUp(rate: 1e-3, axis: (0, 0, 1))`, optionally `radius: 0.5, stop_at_shed: 0.01`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Angular acceleration α of the ramp \[rad/s²\] (> 0).
    pub rate: f64,
    /// Spin axis (normalised at load). Default (0, 0, 1).
    #[serde(default = "z_axis")]
    pub axis: DVec3,
    /// Particles farther than this from the centre of mass have left the
    /// body and feel no torque \[m\]. Default: 1.5 × the body's initial
    /// extent R₀ (largest centre distance from the centre of mass plus that
    /// particle's radius).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Stop the run once this fraction of the free particles' mass is shed
    /// (see above), in (0, 1). Default: never.
    #[serde(default)]
    pub stop_at_shed: Option<f64>,
}

fn z_axis() -> DVec3 {
    DVec3::Z
}

/// The default `radius` in units of the initial extent.
pub const DEFAULT_RADIUS_FACTOR: f64 = 1.5;

#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("`rate` must be a finite angular acceleration > 0 rad/s², got {0}")]
    Rate(f64),
    #[error("`axis` must be a non-zero finite vector")]
    Axis,
    #[error("`radius` must be a finite length > 0 m, got {0}")]
    Radius(f64),
    #[error("`stop_at_shed` must be a mass fraction in (0, 1), got {0}")]
    Shed(f64),
}

pub fn check(spec: &Spec) -> Result<(), SpecError> {
    if !(spec.rate.is_finite() && spec.rate > 0.0) {
        return Err(SpecError::Rate(spec.rate));
    }
    if !(spec.axis.is_finite() && spec.axis.length() > 0.0) {
        return Err(SpecError::Axis);
    }
    if let Some(r) = spec.radius
        && !(r.is_finite() && r > 0.0)
    {
        return Err(SpecError::Radius(r));
    }
    if let Some(f) = spec.stop_at_shed
        && !(f.is_finite() && f > 0.0 && f < 1.0)
    {
        return Err(SpecError::Shed(f));
    }
    Ok(())
}

pub fn build(spec: &Spec, _: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    check(spec).map_err(|e| e.to_string())?;
    Ok(Box::new(SpinUp {
        axis: spec.axis.normalize(),
        spec: spec.clone(),
        rec: Record {
            radius: spec.radius,
            ..Default::default()
        },
    }))
}

/// The spin at one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SpinAt {
    /// Simulated time \[s\].
    pub time: f64,
    /// Body spin L·â / I_â \[rad/s\].
    pub omega: f64,
    /// The ramp's nominal spin α t \[rad/s\].
    pub omega_ramp: f64,
    /// Shed mass fraction.
    pub shed: f64,
}

/// What the system remembers (saved in checkpoints, reported in `summary.json`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// `radius`, resolved at the first evaluation when defaulted.
    pub radius: Option<f64>,
    /// The initial extent R₀, measured at the first evaluation.
    pub extent: Option<f64>,
    /// The latest evaluation.
    pub now: SpinAt,
    /// Largest body spin seen.
    pub omega_max: f64,
    /// The first evaluation with any shed mass.
    pub first_loss: Option<SpinAt>,
    /// The evaluation that reached `stop_at_shed`.
    pub failure: Option<SpinAt>,
}

pub struct SpinUp {
    pub spec: Spec,
    axis: DVec3,
    pub rec: Record,
}

impl System for SpinUp {
    fn name(&self) -> &'static str {
        "spin_up"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let st = &mut res.state;
        let free = |k: usize| st.inv_mass[k] > 0.0;
        let (mut m_all, mut c_all) = (0.0, DVec3::ZERO);
        for k in (0..st.len()).filter(|&k| free(k)) {
            m_all += st.mass[k];
            c_all += st.dy[k].pos * st.mass[k];
        }
        if m_all == 0.0 {
            return Ok(());
        }
        c_all /= m_all;
        let extent = *self.rec.extent.get_or_insert_with(|| {
            (0..st.len())
                .filter(|&k| free(k))
                .map(|k| (st.dy[k].pos - c_all).length() + st.radius[k])
                .fold(0.0, f64::max)
        });
        let radius = *self
            .rec
            .radius
            .get_or_insert(DEFAULT_RADIUS_FACTOR * extent);
        let r2 = radius * radius;
        let inside: Vec<usize> = (0..st.len())
            .filter(|&k| free(k) && (st.dy[k].pos - c_all).length_squared() <= r2)
            .collect();
        // Touching anything? (Only pairs the contact law found overlapping.)
        let mut touching = vec![false; st.len()];
        let pl = &res.contacts.pairs;
        for k in (0..pl.len()).filter(|&k| pl.hist[k].active) {
            touching[pl.i[k] as usize] = true;
            touching[pl.j[k] as usize] = true;
        }
        let loose: f64 = inside
            .iter()
            .filter(|&&k| !touching[k] && (st.dy[k].pos - c_all).length() > extent)
            .map(|&k| st.mass[k])
            .sum();
        let (mut m, mut c, mut v) = (0.0, DVec3::ZERO, DVec3::ZERO);
        for &k in &inside {
            m += st.mass[k];
            c += st.dy[k].pos * st.mass[k];
            v += st.dy[k].vel_pred * st.mass[k];
        }
        let a = self.axis;
        let alpha = self.spec.rate;
        let (mut l, mut i_a, mut power) = (0.0, 0.0, 0.0);
        if m > 0.0 {
            c /= m;
            v /= m;
            for &k in &inside {
                let d = &mut st.dy[k];
                let arm = a.cross(d.pos - c);
                let f = arm * (st.mass[k] * alpha);
                let t = a * (st.inertia[k] * alpha);
                d.force += f;
                d.torque += t;
                power += f.dot(d.vel_pred) + t.dot(d.omega_pred);
                // L·â = Σ m (â × r)·v + I ω·â.
                l += st.mass[k] * arm.dot(d.vel_pred - v) + st.inertia[k] * d.omega_pred.dot(a);
                i_a += st.mass[k] * arm.length_squared() + st.inertia[k];
            }
        }
        res.energy.powers.external += power;
        let now = SpinAt {
            time: res.clock.time,
            omega: if i_a > 0.0 { l / i_a } else { 0.0 },
            omega_ramp: alpha * res.clock.time,
            shed: (m_all - m + loose) / m_all,
        };
        let rec = &mut self.rec;
        rec.now = now;
        rec.omega_max = rec.omega_max.max(now.omega);
        if now.shed > 0.0 && rec.first_loss.is_none() {
            rec.first_loss = Some(now);
        }
        if let Some(f) = self.spec.stop_at_shed
            && now.shed >= f
            && !res.clock.priming
        {
            rec.failure.get_or_insert(now);
            res.flags.stop_requested = true;
        }
        Ok(())
    }
    fn save(&self) -> Option<Vec<u8>> {
        Some(postcard::to_stdvec(&self.rec).expect("a record serialises"))
    }
    fn load(&mut self, state: &[u8]) -> Result<(), StateError> {
        self.rec = postcard::from_bytes(state).map_err(StateError::decode(""))?;
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    /// Its `summary.json` section.
    fn summary(&self) -> Option<serde_json::Value> {
        let s = self;
        Some(serde_json::json!({
            "rate": s.spec.rate,
            "axis": s.axis.to_array(),
            "radius": s.rec.radius,
            "omega": s.rec.now.omega,
            "omega_ramp": s.rec.now.omega_ramp,
            "shed_fraction": s.rec.now.shed,
            "omega_max": s.rec.omega_max,
            "first_loss": s.rec.first_loss,
            "failure": s.rec.failure,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::testkit;
    use crate::systems::drift::Drift;
    use crate::systems::kick::Kick;

    /// Free particles with no other force: the ramp spins them up as a rigid body.
    #[test]
    fn an_unconstrained_ring_spins_up_rigidly_at_the_ramp_rate() {
        let beads: Vec<_> = (0..6)
            .map(|i| {
                let a = i as f64 * std::f64::consts::PI / 3.0;
                testkit::bead(i, DVec3::new(a.cos(), a.sin(), 0.0) * 0.05, DVec3::ZERO)
            })
            .collect();
        let mut world = testkit::world(&beads);
        let h = 1e-3;
        let mut res = testkit::resources(testkit::glass(None), h);
        let spec = Spec {
            rate: 2.0,
            axis: DVec3::new(0.0, 0.0, 3.0),
            radius: Some(1.0),
            stop_at_shed: Some(0.5),
        };
        let mut s = SpinUp {
            axis: spec.axis.normalize(),
            spec,
            rec: Record { radius: Some(1.0), ..Default::default() },
        };
        res.clock.priming = true;
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        s.run(&mut world, &mut res).unwrap();
        Kick::default().run(&mut world, &mut res).unwrap();
        res.clock.priming = false;
        res.clock.h = h;
        for _ in 0..100 {
            Drift.run(&mut world, &mut res).unwrap();
            s.run(&mut world, &mut res).unwrap();
            Kick::default().run(&mut world, &mut res).unwrap();
        }
        // After 0.1 s at 2 rad/s²: ω = 0.2 rad/s (the centripetal pull is
        // missing, so the ring expands slightly; the spin still follows).
        assert!((s.rec.now.omega - 0.2).abs() < 2e-3, "{:?}", s.rec.now);
        let p: DVec3 = res.state.dy.iter().map(|d| d.vel).sum();
        assert!(p.length() < 1e-15, "momentum {p:?}");
        for d in &res.state.dy {
            assert!((d.omega.z - 0.2).abs() < 1e-12);
        }
        let l = crate::engine::ledger::report(&mut res);
        assert!(l.work_external > 0.0);
        assert!(l.relative_residual.abs() < 1e-3, "{l:?}");
        assert!(s.rec.failure.is_none() && !res.flags.stop_requested);
        assert_eq!(s.rec.now.shed, 0.0);
        // Two opposite beads lifted well outside the initial extent (but
        // within `radius`) touch nothing: they are shed, a third of the mass.
        for k in [0, 3] {
            let p = res.state.dy[k].pos;
            res.state.dy[k].pos = p * 4.0;
        }
        Drift.run(&mut world, &mut res).unwrap();
        s.run(&mut world, &mut res).unwrap();
        Kick::default().run(&mut world, &mut res).unwrap();
        assert!((s.rec.now.shed - 1.0 / 3.0).abs() < 1e-12, "{:?}", s.rec.now);
        assert!(s.rec.first_loss.is_some() && !res.flags.stop_requested);
        // Shrink the body's sphere: every particle has left it; the run stops.
        s.rec.radius = Some(1e-3);
        Drift.run(&mut world, &mut res).unwrap();
        s.run(&mut world, &mut res).unwrap();
        assert!(res.flags.stop_requested);
        assert_eq!(s.rec.failure.unwrap().shed, 1.0);
        // The record survives a save/load round trip.
        let saved = s.save().unwrap();
        let mut t = SpinUp { axis: DVec3::Z, spec: s.spec.clone(), rec: Record::default() };
        t.load(&saved).unwrap();
        assert_eq!(t.rec, s.rec);
    }

    #[test]
    fn specs_outside_their_range_are_refused() {
        let ok = Spec { rate: 1.0, axis: DVec3::Z, radius: None, stop_at_shed: None };
        assert!(check(&ok).is_ok());
        assert!(check(&Spec { rate: 0.0, ..ok.clone() }).unwrap_err().to_string().contains("`rate`"));
        assert!(check(&Spec { axis: DVec3::ZERO, ..ok.clone() }).is_err());
        assert!(check(&Spec { radius: Some(-1.0), ..ok.clone() }).is_err());
        assert!(check(&Spec { stop_at_shed: Some(1.0), ..ok }).unwrap_err().to_string().contains("(0, 1)"));
    }
}
