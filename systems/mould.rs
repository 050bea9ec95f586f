//! `mould`: a frictionless soft cylindrical confinement — the mould the
//! random 90-bead targets are poured into (`docs/target.md`, "Random
//! targets"). A builder effect, not a wall: the engine's walls are infinite
//! planes, and a real cylinder wall primitive (with the contact laws,
//! friction and damping of `wall_contact`) will replace this.
//!
//! A particle of radius s whose surface crosses the mould's inner radius R,
//! i.e. r + s > R with r its distance from the axis, feels the linear normal
//! force F = −k (r + s − R) r̂, r̂ the unit vector from the axis to its centre,
//! perpendicular to the axis. No friction, no damping: the force derives from
//! the potential ½ k (r + s − R)², booked as stored energy (`elastic_other`),
//! so the energy ledger closes without a work line (the mould does not move).
//! The force acts through the centre, so it exerts no torque.
//!
//! Only freely translating particles are confined: a fixed or prescribed one
//! would absorb the force (the rule of `gravity` and `tether`).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::error::SimError;
use crate::engine::resources::Resources;
use crate::engine::schedule::{Stage, System};

/// `Mould(radius: 0.0138, k_n: 5.91e4, axis: (0, 0, 1), centre: (0, 0, 0))`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Inner radius R of the mould \[m\], > 0.
    pub radius: f64,
    /// Normal stiffness k \[N/m\], > 0.
    pub k_n: f64,
    /// Direction of the mould's axis (any length but zero). Default `(0, 0, 1)`.
    #[serde(default = "z_axis")]
    pub axis: DVec3,
    /// A point on the axis \[m\]. Default the origin.
    #[serde(default)]
    pub centre: DVec3,
}

fn z_axis() -> DVec3 {
    DVec3::Z
}

impl Spec {
    /// Unit axis (validated non-zero).
    pub fn unit_axis(&self) -> DVec3 {
        self.axis.normalize()
    }

    /// Penetration r + s − R of a sphere at `pos` of radius `s`, and the
    /// outward radial unit vector (zero on the axis).
    pub fn penetration(&self, pos: DVec3, s: f64) -> (f64, DVec3) {
        let a = self.unit_axis();
        let q = pos - self.centre;
        let radial = q - q.dot(a) * a;
        let r = radial.length();
        let n = if r > 0.0 { radial / r } else { DVec3::ZERO };
        (r + s - self.radius, n)
    }
}

/// Steps per period of a particle bouncing on the mould's spring below which
/// the run is refused (the tether's rule: 2π/(ω h) ≥ 20 keeps the explicit
/// spring's frequency error under 1 %).
const MIN_STEPS_PER_PERIOD: f64 = 20.0;

pub fn build(spec: &Spec, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    if !(spec.radius.is_finite() && spec.radius > 0.0) {
        return Err(format!(
            "`radius` must be the mould's inner radius, finite and > 0 m, got {}",
            spec.radius
        ).into());
    }
    if !(spec.k_n.is_finite() && spec.k_n > 0.0) {
        return Err(format!(
            "`k_n` must be a finite stiffness > 0 N/m, got {}",
            spec.k_n
        ).into());
    }
    if !(spec.axis.is_finite() && spec.axis.length() > 0.0) {
        return Err(format!(
            "`axis` must be a non-zero finite direction such as (0.0, 0.0, 1.0), got {:?}",
            spec.axis
        ).into());
    }
    if !spec.centre.is_finite() {
        return Err(format!(
            "`centre` must be a finite point on the axis, got {:?}",
            spec.centre
        ).into());
    }
    let h_max = ctx.dt.coarse_dt.unwrap_or(0.0).max(ctx.dt.dt);
    Ok(Box::new(Mould {
        spec: spec.clone(),
        h_max,
        checked: false,
    }))
}

pub struct Mould {
    pub spec: Spec,
    /// Longest step the run takes \[s\].
    h_max: f64,
    /// Resolution and fit checked (at the first evaluation, when masses are known).
    checked: bool,
}

impl Mould {
    /// The scene's time step does not know about the mould, so check here,
    /// once the masses are known, that its spring is resolved and every bead fits.
    fn check(&self, res: &Resources) -> Result<(), SimError> {
        let st = &res.state;
        let mut light = f64::INFINITY;
        for k in 0..st.len() {
            if st.inv_mass[k] <= 0.0 {
                continue;
            }
            light = light.min(st.mass[k]);
            if st.radius[k] >= self.spec.radius {
                return Err(SimError::Other(format!(
                    "mould: particle {} of radius {:e} m does not fit in a mould of radius {:e} m",
                    st.id[k], st.radius[k], self.spec.radius
                )));
            }
        }
        if light.is_finite() {
            let omega = (self.spec.k_n / light).sqrt();
            let h = self.h_max;
            if omega * h * MIN_STEPS_PER_PERIOD > 2.0 * std::f64::consts::PI {
                return Err(SimError::Other(format!(
                    "mould: k_n = {} N/m on a {light:.3e} kg particle oscillates with period {:.3e} s, only {:.1} steps of {h:.3e} s; use k_n ≤ {:.3e} N/m (at least {MIN_STEPS_PER_PERIOD} steps per period)",
                    self.spec.k_n,
                    2.0 * std::f64::consts::PI / omega,
                    2.0 * std::f64::consts::PI / (omega * h),
                    light * (2.0 * std::f64::consts::PI / (MIN_STEPS_PER_PERIOD * h)).powi(2)
                )));
            }
        }
        Ok(())
    }
}

impl System for Mould {
    fn name(&self) -> &'static str {
        "mould"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        if !self.checked {
            self.check(res)?;
            self.checked = true;
        }
        let k = self.spec.k_n;
        let st = &mut res.state;
        let mut energy = 0.0;
        for i in 0..st.len() {
            if st.inv_mass[i] <= 0.0 {
                continue;
            }
            let d = &mut st.dy[i];
            let (pen, n) = self.spec.penetration(d.pos, st.radius[i]);
            if pen > 0.0 {
                d.force -= k * pen * n;
                energy += 0.5 * k * pen * pen;
            }
        }
        res.energy.elastic.other += energy;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::engine::testkit;
    use crate::engine::timestep::DtAnalysis;
    use crate::scene::schema::Scene;
    use crate::systems::drift::Drift;

    fn scene() -> Scene {
        let text = r#"(run: (duration: Steps(1)), materials: {"glass": (density: 2500.0, normal: Linear(k_n: 5.91e4))},
            effects: [], bodies: [(material: "glass", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 2.4e-3)]))])"#;
        crate::scene::parse(std::path::Path::new("t.ron"), text).expect("test scene parses")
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

    fn try_mould(spec: &Spec, h: f64) -> Result<Box<dyn System>, BuildError> {
        let sc = scene();
        let res = testkit::resources(testkit::glass(None), h);
        build(
            spec,
            &BuildCtx {
                scene: &sc,
                res: &res,
                dt: &steps(h),
            },
        )
    }

    fn spec(radius: f64) -> Spec {
        Spec {
            radius,
            k_n: 5.91e4,
            axis: DVec3::Z,
            centre: DVec3::ZERO,
        }
    }

    use crate::systems::testkit::run_between_drift_and_kick as run;

    #[test]
    fn a_bead_thrown_at_the_wall_bounces_back_elastically_and_the_ledger_closes() {
        // A tilted axis through an offset point: the geometry must not assume z.
        let axis = DVec3::new(1.0, 2.0, 2.0);
        let centre = DVec3::new(3e-3, -1e-3, 2e-3);
        let a = axis.normalize();
        let out = a.any_orthonormal_vector();
        let x0 = centre + 4e-3 * a + 5e-3 * out;
        // Moving outwards and along the axis: only the radial part reverses.
        let v0 = 0.3 * out + 0.05 * a;
        let mut world = testkit::world(&[testkit::bead(0, x0, v0)]);
        let h = 1e-6;
        let mut res = testkit::resources(testkit::glass(None), h);
        let m_spec = Spec {
            radius: 8e-3,
            k_n: 5.91e4,
            axis,
            centre,
        };
        let mut m = try_mould(&m_spec, h).unwrap();
        let mass = testkit::bead(0, x0, v0).mass;
        let e0 = 0.5 * mass * v0.length_squared();
        let (mut max_pen, mut max_el, mut worst) = (0.0f64, 0.0f64, 0.0f64);
        // 0.6 mm to the wall at 0.3 m/s, a contact of π sqrt(m/k) ≈ 0.16 ms, then back.
        run(&mut world, &mut res, m.as_mut(), 8000, |r| {
            let (pen, _) = m_spec.penetration(r.state.dy[0].pos, 2.4e-3);
            max_pen = max_pen.max(pen);
            max_el = max_el.max(r.energy.elastic.other);
            let (kt, _) = crate::engine::ledger::kinetic(r);
            worst = worst.max((kt + r.energy.elastic.other - e0).abs() / e0);
        });
        let v = res.state.dy[0].vel;
        // Leapfrog through a contact of ~150 steps: exit speed within O((ω h)²).
        assert!(
            (v.dot(out) + 0.3).abs() < 1e-3 * 0.3,
            "radial velocity reversed: {v:?}, along the push {}",
            v.dot(out)
        );
        assert!((v.dot(a) - 0.05).abs() < 1e-12, "axial velocity untouched");
        // All of the radial kinetic energy is stored at the deepest point.
        let want = 0.3 * (mass / 5.91e4).sqrt();
        assert!((max_pen / want - 1.0).abs() < 1e-2, "{max_pen:e} vs {want:e}");
        assert!(
            (max_el / (0.5 * mass * 0.09) - 1.0).abs() < 1e-3,
            "{max_el:e}"
        );
        assert!(worst < 1e-4, "energy error {worst:e}");
        let l = crate::engine::ledger::report(&mut res);
        assert!(l.relative_residual.abs() < 1e-4, "{l:?}");
        assert!(res.energy.elastic.other == 0.0, "off the wall again: nothing stored");
    }

    #[test]
    fn a_bead_inside_feels_nothing() {
        // One just clear of the wall, one on the axis far along it.
        let mut world = testkit::world(&[
            testkit::bead(0, DVec3::new(5e-3, 0.0, 0.0), DVec3::ZERO),
            testkit::bead(1, DVec3::new(0.0, 0.0, 9.0), DVec3::ZERO),
        ]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        let mut m = try_mould(&spec(7.4e-3 + 1e-9), 1e-6).unwrap();
        run(&mut world, &mut res, m.as_mut(), 100, |r| {
            assert_eq!(r.energy.elastic.other, 0.0)
        });
        assert_eq!(res.state.dy[0].pos, DVec3::new(5e-3, 0.0, 0.0));
        assert_eq!(res.state.dy[1].pos, DVec3::new(0.0, 0.0, 9.0));
    }

    #[test]
    fn the_force_is_linear_in_the_penetration() {
        let r0 = 10e-3;
        let pen = 1e-5;
        let x = DVec3::new(0.6, 0.8, 0.0) * (r0 - 2.4e-3 + pen);
        let mut world = testkit::world(&[testkit::bead(0, x, DVec3::ZERO)]);
        let mut res = testkit::resources(testkit::glass(None), 1e-6);
        let mut m = try_mould(&spec(r0), 1e-6).unwrap();
        res.clock.priming = true;
        res.clock.h = 0.0;
        Drift.run(&mut world, &mut res).unwrap();
        m.run(&mut world, &mut res).unwrap();
        let f = res.state.dy[0].force;
        let want = -5.91e4 * pen * DVec3::new(0.6, 0.8, 0.0);
        assert!((f - want).length() < 1e-9 * want.length(), "{f:?}");
        assert!((res.energy.elastic.other - 0.5 * 5.91e4 * pen * pen).abs() < 1e-18);
    }

    #[test]
    fn bad_parameters_are_refused_with_a_reason() {
        let err = |s: Spec| try_mould(&s, 1e-6).err().map(|e| e.0).unwrap_or_default();
        assert!(err(spec(0.0)).contains("`radius`"));
        assert!(err(spec(f64::NAN)).contains("`radius`"));
        assert!(
            err(Spec {
                k_n: -1.0,
                ..spec(1e-2)
            })
            .contains("`k_n`")
        );
        assert!(
            err(Spec {
                axis: DVec3::ZERO,
                ..spec(1e-2)
            })
            .contains("`axis`")
        );
        assert!(
            err(Spec {
                centre: DVec3::new(f64::INFINITY, 0.0, 0.0),
                ..spec(1e-2)
            })
            .contains("`centre`")
        );
        assert_eq!(err(spec(1e-2)), "");
    }

    #[test]
    fn a_spring_too_stiff_for_the_step_or_a_bead_too_big_stops_the_first_evaluation() {
        let first = |s: Spec, h: f64| {
            let mut world = testkit::world(&[testkit::bead(0, DVec3::ZERO, DVec3::ZERO)]);
            let mut res = testkit::resources(testkit::glass(None), h);
            let mut m = try_mould(&s, h).unwrap();
            res.clock.priming = true;
            res.clock.h = 0.0;
            Drift.run(&mut world, &mut res).unwrap();
            m.run(&mut world, &mut res)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        assert!(first(spec(1e-2), 1e-4).contains("steps per period"));
        assert!(first(spec(2e-3), 1e-6).contains("does not fit"));
        assert_eq!(first(spec(1e-2), 1e-6), "");
    }
}
