//! `gravity`: a uniform field acting on freely translating particles,
//! optionally turning about an axis over time (a tilt ramp, for incline tests).

use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{BuildCtx, BuildError};
use crate::engine::error::SimError;
use crate::engine::par::CHUNK;
use crate::engine::resources::{Dyn, Resources};
use crate::engine::schedule::{Stage, System};

/// `Gravity(g: (0.0, 0.0, -9.81))`, optionally `tilt: (axis: (0, 1, 0), angle: 0.3, duration: 0.01)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Acceleration \[m/s²\].
    pub g: DVec3,
    /// Rotate `g` about `axis` by `angle` \[rad\], linearly in time over `duration` \[s\], then hold.
    #[serde(default)]
    pub tilt: Option<Tilt>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tilt {
    pub axis: DVec3,
    pub angle: f64,
    pub duration: f64,
}

impl Spec {
    /// The field at time t.
    pub fn at(&self, t: f64) -> DVec3 {
        match self.tilt {
            None => self.g,
            Some(tl) => {
                let frac = if tl.duration > 0.0 {
                    (t / tl.duration).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                DQuat::from_axis_angle(tl.axis.normalize(), tl.angle * frac) * self.g
            }
        }
    }
}

pub fn build(spec: &Spec, _: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
    if !spec.g.is_finite() {
        return Err("`g` must be finite".into());
    }
    if let Some(t) = spec.tilt {
        if !(t.axis.is_finite() && t.axis.length() > 0.0) {
            return Err("`tilt.axis` must be a non-zero finite vector".into());
        }
        if !(t.angle.is_finite() && t.duration.is_finite() && t.duration >= 0.0) {
            return Err("`tilt.angle` must be finite and `tilt.duration` ≥ 0".into());
        }
    }
    Ok(Box::new(Gravity { spec: spec.clone() }))
}

pub struct Gravity {
    pub spec: Spec,
}

impl System for Gravity {
    fn name(&self) -> &'static str {
        "gravity"
    }
    fn stage(&self) -> Stage {
        Stage::Force
    }
    fn run(&mut self, _world: &mut hecs::World, res: &mut Resources) -> Result<(), SimError> {
        let g = self.spec.at(res.clock.time);
        let st = &mut res.state;
        let chunk = |d: &mut [Dyn], m: &[f64], im: &[f64]| -> f64 {
            let mut power = 0.0;
            for k in 0..d.len() {
                // Driven particles absorb any force; gravity on them would only
                // pollute the work they do on the others.
                if im[k] > 0.0 {
                    let f = g * m[k];
                    d[k].force += f;
                    power += f.dot(d[k].vel_pred);
                }
            }
            power
        };
        // The power is summed per CHUNK and folded in chunk order on both
        // paths, so the thread count cannot change its bits.
        let power = if res.params.parallel {
            let parts: Vec<f64> = st
                .dy
                .par_chunks_mut(CHUNK)
                .zip(st.mass.par_chunks(CHUNK))
                .zip(st.inv_mass.par_chunks(CHUNK))
                .map(|((d, m), im)| chunk(d, m, im))
                .collect();
            parts.into_iter().fold(0.0, |a, b| a + b)
        } else {
            st.dy
                .chunks_mut(CHUNK)
                .zip(st.mass.chunks(CHUNK))
                .zip(st.inv_mass.chunks(CHUNK))
                .fold(0.0, |a, ((d, m), im)| a + chunk(d, m, im))
        };
        res.energy.powers.gravity += power;
        Ok(())
    }
}
