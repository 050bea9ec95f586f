//! `tether`: temporary elastic springs holding particles near where they
//! started — the paper's "elastic springs attached to all these 46
//! particles" while the inner 14 beads of the target's second layer drop in
//! (Schwartz et al. 2013, §4.1). Each particle of the named bodies feels
//! F = −k (x − a) − c v, with its anchor a taken at the start of the run.
//!
//! Why anchors are captured in the priming pass rather than at load: the
//! dense state (slots, ids, positions after body transforms) only exists
//! once `drift` has gathered it, and the priming pass is the first time this
//! system sees it, with nothing moved yet (h = 0). A resumed run restores the
//! anchors from the checkpoint instead (`save`/`load`), so they do not jump
//! to wherever the particles were when the run stopped.
//!
//! Ledger: the springs store ½ k |x − a|² (`elastic_other`) and the dashpots
//! dissipate c |v|² (`dissipated_other`, from the predicted velocity like
//! every other dashpot), so the energy balance still closes with tethers on.
//!
//! Only freely translating particles are tethered: a fixed or prescribed one
//! would absorb the force and only add noise to the driven-work line (the
//! same rule as `gravity`). `stiffness: 0` with `damping > 0` is a plain
//! viscous drag, handy for calming a pile without holding it in place.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::error::SimError;
use crate::engine::resources::Resources;
use crate::engine::schedule::{Stage, StateError, System};

/// `Tether(stiffness: 20.0, damping: 0.02, bodies: ["layer1", "ring2"])`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Spring constant k \[N/m\], ≥ 0.
    pub stiffness: f64,
    /// Dashpot coefficient c \[kg/s\], ≥ 0. Default 0.
    #[serde(default)]
    pub damping: f64,
    /// Names of the bodies whose particles are tethered (default names `body<i>`).
    pub bodies: Vec<String>,
}

/// Steps per tether period below which the explicit integration of the
/// spring is refused: 2π/(ω h) ≥ 20 keeps its frequency error under 1 %,
/// and far from the leapfrog's stability limit ω h = 2.
const MIN_STEPS_PER_PERIOD: f64 = 20.0;

pub fn build(spec: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    if !(spec.stiffness.is_finite() && spec.stiffness >= 0.0) {
        return Err(format!(
            "`stiffness` must be a finite spring constant ≥ 0 N/m, got {}",
            spec.stiffness
        ).into());
    }
    if !(spec.damping.is_finite() && spec.damping >= 0.0) {
        return Err(format!(
            "`damping` must be a finite dashpot coefficient ≥ 0 kg/s, got {}",
            spec.damping
        ).into());
    }
    if spec.stiffness == 0.0 && spec.damping == 0.0 {
        return Err(
            "`stiffness` and `damping` are both 0: the tether would do nothing; give k > 0 (a spring), c > 0 (a drag), or both".into(),
        );
    }
    if spec.bodies.is_empty() {
        return Err("`bodies` is empty: name the bodies to tether".into());
    }
    let names: Vec<String> = ctx
        .scene
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| b.name.clone().unwrap_or_else(|| format!("body{i}")))
        .collect();
    let mut members = Vec::new();
    for (k, want) in spec.bodies.iter().enumerate() {
        if spec.bodies[..k].contains(want) {
            return Err(format!("`bodies[{k}]`: body \"{want}\" is named twice").into());
        }
        match names.iter().position(|n| n == want) {
            Some(i) => members.push(i as u32),
            None => {
                return Err(format!(
                    "`bodies[{k}]`: no body named \"{want}\"; the scene's bodies are: {}",
                    if names.is_empty() {
                        "(none)".to_string()
                    } else {
                        names.join(", ")
                    }
                ).into());
            }
        }
    }
    members.sort_unstable();
    // A staged run alternates a fine and a coarse step: the spring must be
    // resolved by the longer one.
    let h_max = ctx.dt.coarse_dt.unwrap_or(0.0).max(ctx.dt.dt);
    Ok(Box::new(Tether {
        spec: spec.clone(),
        members,
        h_max,
        anchors: None,
        slots: Vec::new(),
    }))
}

pub struct Tether {
    pub spec: Spec,
    /// Body indices of the tethered bodies, sorted.
    members: Vec<u32>,
    /// Longest step the run takes \[s\].
    h_max: f64,
    /// (particle id, anchor) in id order; None until the first evaluation.
    anchors: Option<Vec<(u64, DVec3)>>,
    /// Slot of each anchor in the dense state (re-derived when slots change).
    slots: Vec<u32>,
}

impl Tether {
    /// The anchors, once captured (tests and tools).
    pub fn anchors(&self) -> Option<&[(u64, DVec3)]> {
        self.anchors.as_deref()
    }

    fn capture(&mut self, res: &Resources) -> Result<(), SimError> {
        let st = &res.state;
        let mut list = Vec::new();
        let mut light = f64::INFINITY;
        for k in 0..st.len() {
            if st.inv_mass[k] > 0.0 && self.members.binary_search(&st.body[k]).is_ok() {
                list.push((st.id[k], st.dy[k].pos));
                light = light.min(st.mass[k]);
            }
        }
        // The scene's time step does not know about the tether, so check here,
        // where the masses are known, that the spring and dashpot stay well resolved.
        let h = self.h_max;
        if light.is_finite() {
            let omega = (self.spec.stiffness / light).sqrt();
            if omega * h * MIN_STEPS_PER_PERIOD > 2.0 * std::f64::consts::PI {
                return Err(SimError::Other(format!(
                    "tether: stiffness {} N/m on a {light:.3e} kg particle oscillates with period {:.3e} s, only {:.1} steps of {h:.3e} s; use k ≤ {:.3e} N/m (at least {MIN_STEPS_PER_PERIOD} steps per period)",
                    self.spec.stiffness,
                    2.0 * std::f64::consts::PI / omega,
                    2.0 * std::f64::consts::PI / (omega * h),
                    light * (2.0 * std::f64::consts::PI / (MIN_STEPS_PER_PERIOD * h)).powi(2)
                )));
            }
            // An explicit dashpot overshoots (reverses the velocity) once c h / m > 1.
            if self.spec.damping * h / light > 1.0 {
                return Err(SimError::Other(format!(
                    "tether: damping {} kg/s on a {light:.3e} kg particle reverses its velocity within one step of {h:.3e} s (c h / m = {:.2} > 1); use c ≤ {:.3e} kg/s",
                    self.spec.damping,
                    self.spec.damping * h / light,
                    light / h
                )));
            }
        }
        // In id order, whatever order the slots are in.
        list.sort_unstable_by_key(|a| a.0);
        self.anchors = Some(list);
        self.slots.clear();
        Ok(())
    }

    /// Map anchors to slots; a check of the ids is enough to know the
    /// cached map still holds.
    fn align(&mut self, res: &Resources) {
        let st = &res.state;
        let anchors = self.anchors.as_deref().unwrap_or(&[]);
        let fresh = self.slots.len() == anchors.len()
            && self
                .slots
                .iter()
                .zip(anchors)
                .all(|(&s, a)| st.id.get(s as usize) == Some(&a.0));
        if fresh {
            return;
        }
        // A particle that left the simulation simply loses its tether; the
        // anchor list keeps it so a later re-entry would not be re-anchored.
        self.slots = anchors
            .iter()
            .map(|a| st.slot_of_id(a.0).map_or(u32::MAX, |s| s as u32))
            .collect();
    }
}

impl System for Tether {
    fn name(&self) -> &'static str {
        "tether"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if self.anchors.is_none() {
            if !res.clock.priming {
                // Stepping without a priming pass only happens on resume, and
                // `load` has restored the anchors then; anything else is a bug.
                return Err(SimError::Other(
                    "tether: first evaluation outside the priming pass and no saved anchors".into(),
                ));
            }
            self.capture(res)?;
        }
        self.align(res);
        let (k_s, c) = (self.spec.stiffness, self.spec.damping);
        let anchors = self.anchors.as_deref().unwrap_or(&[]);
        let st = &mut res.state;
        let (mut energy, mut power) = (0.0, 0.0);
        for (a, &s) in anchors.iter().zip(&self.slots) {
            if s == u32::MAX {
                continue;
            }
            let d = &mut st.dy[s as usize];
            let stretch = d.pos - a.1;
            d.force += -k_s * stretch - c * d.vel_pred;
            energy += 0.5 * k_s * stretch.length_squared();
            power += c * d.vel_pred.length_squared();
        }
        res.energy.elastic.other += energy;
        res.energy.powers.other_total += power;
        Ok(())
    }
    fn save(&self) -> Option<Vec<u8>> {
        Some(postcard::to_stdvec(&self.anchors).expect("anchors serialise"))
    }
    fn load(&mut self, state: &[u8]) -> Result<(), StateError> {
        self.anchors = postcard::from_bytes(state).map_err(StateError::decode("tether anchors: "))?;
        self.slots.clear();
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::scene::schema::Scene;
    use crate::systems::drift::Drift;
    use crate::engine::testkit;
    use crate::engine::timestep::DtAnalysis;

    fn scene(bodies: &str) -> Scene {
        let text = format!(
            r#"(run: (duration: Steps(1)), materials: {{"glass": (density: 2500.0, normal: Linear(k_n: 5.91e4))}},
                effects: [], bodies: [{bodies}])"#
        );
        crate::scene::parse(std::path::Path::new("t.ron"), &text).expect("test scene parses")
    }

    fn one_body() -> Scene {
        scene(
            r#"(name: "held", material: "glass", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)]))"#,
        )
    }

    fn steps(h: f64) -> DtAnalysis {
        DtAnalysis {
            dt: h,
            coarse_dt: None,
            adaptive: None,
            rows: Vec::new(),
            warnings: Vec::new(),
            errors: Vec::new(),
        }
    }

    fn tether(spec: Spec, sc: &Scene, res: &Resources) -> Box<dyn System> {
        let dt = steps(res.params.dt);
        build(
            &spec,
            &BuildCtx {
                scene: sc,
                res,
                dt: &dt,
            },
        )
        .expect("valid tether")
    }

    use crate::systems::testkit::run_between_drift_and_kick as run;

    #[test]
    fn a_bead_pushed_off_its_anchor_oscillates_at_sqrt_k_over_m() {
        let x0 = DVec3::new(1e-3, -2e-3, 5e-3);
        let v0 = DVec3::new(0.01, 0.0, 0.0);
        let mut world = testkit::world(&[testkit::bead(0, x0, v0)]);
        let h = 1e-5;
        let mut res = testkit::resources(testkit::glass(None), h);
        let k = 10.0;
        let sc = one_body();
        let mut t = tether(
            Spec {
                stiffness: k,
                damping: 0.0,
                bodies: vec!["held".into()],
            },
            &sc,
            &res,
        );
        let m = testkit::bead(0, x0, v0).mass;
        let omega = (k / m).sqrt();
        // x − x0 = (v0/ω) sin ωt: it crosses the anchor every π/ω.
        let mut crossings = Vec::new();
        let mut prev = 0.0f64;
        let mut amp = 0.0f64;
        let steps = (3.2 * std::f64::consts::PI / omega / h) as usize;
        run(&mut world, &mut res, t.as_mut(), steps, |r| {
            let u = r.state.dy[0].pos.x - x0.x;
            amp = amp.max(u.abs());
            if prev != 0.0 && u.signum() != prev.signum() {
                crossings.push(r.clock.time - h * u / (u - prev));
            }
            prev = u;
        });
        let anchors = t
            .as_any()
            .unwrap()
            .downcast_ref::<Tether>()
            .unwrap()
            .anchors()
            .unwrap();
        assert_eq!(anchors, &[(0, x0)], "anchor = start position");
        assert_eq!(crossings.len(), 3, "{crossings:?}");
        let half_period = (crossings[2] - crossings[0]) / 2.0;
        let want = std::f64::consts::PI / omega;
        assert!(
            (half_period / want - 1.0).abs() < 1e-5,
            "half period {half_period:e} s vs π sqrt(m/k) = {want:e} s"
        );
        assert!(
            (amp / (v0.x / omega) - 1.0).abs() < 1e-3,
            "amplitude {amp:e}"
        );
        // Motion stays along the push: the other coordinates never move.
        let p = res.state.dy[0].pos;
        assert!((p.y - x0.y).abs() < 1e-18 && (p.z - x0.z).abs() < 1e-18);
    }

    #[test]
    fn undamped_tether_conserves_energy_and_the_ledger_books_it() {
        let x0 = DVec3::new(0.0, 0.0, 0.0);
        let v0 = DVec3::new(0.02, -0.01, 0.015);
        let mut world = testkit::world(&[testkit::bead(0, x0, v0)]);
        let mut res = testkit::resources(testkit::glass(None), 2e-5);
        let sc = one_body();
        let mut t = tether(
            Spec {
                stiffness: 25.0,
                damping: 0.0,
                bodies: vec!["held".into()],
            },
            &sc,
            &res,
        );
        let e0 = 0.5 * testkit::bead(0, x0, v0).mass * v0.length_squared();
        let mut worst = 0.0f64;
        let mut max_el = 0.0f64;
        run(&mut world, &mut res, t.as_mut(), 20_000, |r| {
            let (kt, _) = crate::engine::ledger::kinetic(r);
            worst = worst.max((kt + r.energy.elastic.other - e0).abs() / e0);
            max_el = max_el.max(r.energy.elastic.other);
        });
        // Leapfrog: the energy error is bounded, O((ω h)²), never drifting.
        assert!(worst < 1e-4, "relative energy error {worst:e}");
        assert!(
            max_el > 0.9 * e0,
            "the spring did store the energy: {max_el:e} of {e0:e}"
        );
        let l = crate::engine::ledger::report(&mut res);
        assert!(l.relative_residual.abs() < 1e-4, "{l:?}");
        assert_eq!(l.dissipated_other, 0.0);
    }

    #[test]
    fn damped_tether_dissipates_what_the_ledger_says() {
        let v0 = DVec3::new(0.05, 0.0, 0.0);
        let mut world = testkit::world(&[testkit::bead(0, DVec3::ZERO, v0)]);
        let mut res = testkit::resources(testkit::glass(None), 2e-5);
        let sc = one_body();
        let mut t = tether(
            Spec {
                stiffness: 25.0,
                damping: 5e-3,
                bodies: vec!["held".into()],
            },
            &sc,
            &res,
        );
        run(&mut world, &mut res, t.as_mut(), 20_000, |_| {});
        let l = crate::engine::ledger::report(&mut res);
        let e0 = l.initial_total;
        // c/2m ≈ 17 /s over 0.4 s: the motion has decayed by e^-7.
        assert!(l.total() < 1e-2 * e0, "{l:?}");
        assert!((l.dissipated_other / e0 - 1.0).abs() < 1e-2, "{l:?}");
        assert!(l.relative_residual.abs() < 1e-3, "{l:?}");
    }

    #[test]
    fn only_the_named_bodies_are_tethered() {
        let v = DVec3::new(0.01, 0.0, 0.0);
        let mut free = testkit::bead(1, DVec3::new(0.0, 0.01, 0.0), v);
        free.body = 1;
        let mut world = testkit::world(&[testkit::bead(0, DVec3::ZERO, v), free]);
        let h = 1e-5;
        let mut res = testkit::resources(testkit::glass(None), h);
        let sc = scene(
            r#"(name: "held", material: "glass", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)])),
               (material: "glass", source: Spheres([(position: (0.0, 0.01, 0.0), radius: 2.4e-3)]))"#,
        );
        let mut t = tether(
            Spec {
                stiffness: 10.0,
                damping: 0.0,
                bodies: vec!["held".into()],
            },
            &sc,
            &res,
        );
        run(&mut world, &mut res, t.as_mut(), 1000, |_| {});
        let t_end = 1000.0 * h;
        assert!(
            (res.state.dy[1].pos.x - v.x * t_end).abs() < 1e-15,
            "body1 flies free"
        );
        assert!(
            res.state.dy[0].pos.x < 0.99 * v.x * t_end,
            "held is pulled back"
        );
    }

    #[test]
    fn bad_parameters_are_refused_with_a_reason() {
        let sc = scene(
            r#"(name: "held", material: "glass", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)])),
               (material: "glass", source: Spheres([(position: (0.0, 0.01, 0.0), radius: 2.4e-3)]))"#,
        );
        let res = testkit::resources(testkit::glass(None), 1e-6);
        let err = |stiffness: f64, damping: f64, bodies: &[&str]| {
            let spec = Spec {
                stiffness,
                damping,
                bodies: bodies.iter().map(|s| s.to_string()).collect(),
            };
            match build(
                &spec,
                &BuildCtx {
                    scene: &sc,
                    res: &res,
                    dt: &steps(1e-6),
                },
            ) {
                Ok(_) => String::new(),
                Err(e) => e.0,
            }
        };
        assert!(err(-1.0, 0.0, &["held"]).contains("`stiffness`"));
        assert!(err(f64::NAN, 0.0, &["held"]).contains("`stiffness`"));
        assert!(err(1.0, -0.1, &["held"]).contains("`damping`"));
        assert!(err(0.0, 0.0, &["held"]).contains("do nothing"));
        assert!(err(1.0, 0.0, &[]).contains("empty"));
        let e = err(1.0, 0.0, &["held", "ring"]);
        assert!(
            e.contains("`bodies[1]`") && e.contains("held, body1"),
            "{e}"
        );
        assert!(err(1.0, 0.0, &["held", "held"]).contains("twice"));
        assert_eq!(err(1.0, 0.0, &["body1"]), "", "default names resolve");
        assert_eq!(err(0.0, 0.1, &["held"]), "", "a pure drag is allowed");
    }

    #[test]
    fn a_spring_too_stiff_for_the_step_stops_at_the_first_evaluation() {
        let mut world = testkit::world(&[testkit::bead(0, DVec3::ZERO, DVec3::ZERO)]);
        let mut res = testkit::resources(testkit::glass(None), 1e-3);
        let sc = one_body();
        let mut t = tether(
            Spec {
                stiffness: 1e3,
                damping: 0.0,
                bodies: vec!["held".into()],
            },
            &sc,
            &res,
        );
        res.clock.priming = true;
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        let e = t.run(&mut world, &mut res).unwrap_err().to_string();
        assert!(e.contains("steps per period"), "{e}");
    }
}
