//! Random fill: a recipe stage that pours beads into a mould. Before its
//! scene runs, the stage scatters `count` beads at seeded random,
//! non-overlapping positions in a cylinder above whatever the scene already
//! holds, writes them to a body file the scene loads, and the scene lets
//! them fall (gravity, a floor, the `Mould` effect) like beads poured into a
//! real mould.
//!
//! ```ron
//! (scene: "02_pour2.ron", fill: (count: 30, radius: 2.4e-3, height: 0.03, file: "fill2.body.ron"))
//! ```
//!
//! The cylinder is the scene's `Mould`: its axis, and its radius less the
//! bead radius for the centres, so every bead starts inside without touching
//! the wall. Along the axis the region starts at the highest bead surface
//! the scene loads from earlier products, or at the floor (a scene wall
//! whose normal points along the axis) when it loads none, and is `height`
//! long. Positions are drawn by random sequential addition: uniform in the
//! region, a draw that would overlap an earlier bead rejected. The draws come
//! from a generator keyed by (recipe seed, stage index), so the same seed
//! gives the same beads bit for bit on any machine and thread count, and
//! every fill stage of a recipe draws its own sequence. They are drawn
//! relative to the region's base, which is only known once earlier stages
//! have run; drawing them when the recipe is checked tells at once whether
//! they fit.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::scene::body_file::{BodyFile, BodyParticle};
use crate::scene::schema::Scene;
use crate::systems::Effect;
use crate::systems::mould::Spec as MouldSpec;

/// `fill: (count: 30, radius: 2.4e-3, height: 0.03, file: "fill1.body.ron")`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FillSpec {
    /// Beads to pour, ≥ 1.
    pub count: u64,
    /// Their radius \[m\], > 0 and smaller than the mould's.
    pub radius: f64,
    /// Length along the mould axis of the region they are scattered in \[m\], ≥ 2 radius.
    pub height: f64,
    /// Body file the stage writes for its scene to load: a plain
    /// `*.body.ron` name, loaded by exactly one of the scene's bodies.
    pub file: String,
}

/// Draws allowed per bead before the fill gives up: at the packing
/// fractions a pour region holds (≲ 30 %) a free spot is found within a few
/// dozen draws, so running out means the region is too small.
const TRIES_PER_BEAD: u32 = 100_000;

/// Purpose key of the fill's generators (`keyed_rng`), distinct from the
/// scene builder's purposes.
const PURPOSE_FILL: u64 = 0x6d6f_756c_645f_6669; // "mould_fi"

#[derive(Debug, Error, PartialEq)]
pub enum FillError {
    #[error("`count` must be at least 1")]
    NoBeads,
    #[error("`radius` must be finite and > 0 m, got {0}")]
    BadRadius(f64),
    #[error("`height` must be finite and at least one bead diameter ({min:e} m), got {got}")]
    BadHeight { got: f64, min: f64 },
    #[error(
        "beads of radius {radius:e} m do not fit in the mould of radius {mould:e} m: make the mould wider or the beads smaller"
    )]
    TooWide { radius: f64, mould: f64 },
    #[error(
        "placed only {placed} of {count} beads in a region {height:e} m long and {diameter:e} m across ({tries} draws for the next one failed): make `height` larger (about {suggest:.3e} m holds them at a loose 25 % packing)"
    )]
    NoRoom {
        placed: u64,
        count: u64,
        height: f64,
        diameter: f64,
        tries: u32,
        suggest: f64,
    },
}

/// A bead of the fill in the mould's frame: across the axis (x, y) and
/// along it, above the region's base (h).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    pub x: f64,
    pub y: f64,
    pub h: f64,
}

/// Scatter the beads (random sequential addition) in a cylinder of radius
/// `mould_radius` and length `spec.height`; deterministic in (seed, key).
pub fn scatter(
    spec: &FillSpec,
    mould_radius: f64,
    seed: u64,
    key: u64,
) -> Result<Vec<Placed>, FillError> {
    use rand::RngExt;
    let s = spec.radius;
    if spec.count == 0 {
        return Err(FillError::NoBeads);
    }
    if !(s.is_finite() && s > 0.0) {
        return Err(FillError::BadRadius(s));
    }
    if s >= mould_radius {
        return Err(FillError::TooWide {
            radius: s,
            mould: mould_radius,
        });
    }
    if !(spec.height.is_finite() && spec.height >= 2.0 * s) {
        return Err(FillError::BadHeight {
            got: spec.height,
            min: 2.0 * s,
        });
    }
    let mut rng = crate::scene::build::keyed_rng(seed, PURPOSE_FILL, key);
    let r_max = mould_radius - s;
    let (h_lo, h_hi) = (s, spec.height - s);
    let mut list: Vec<Placed> = Vec::with_capacity(spec.count as usize);
    let min_d2 = 4.0 * s * s;
    for _ in 0..spec.count {
        let mut found = None;
        for _ in 0..TRIES_PER_BEAD {
            // Uniform over the disc: the radius goes as the square root.
            let r = r_max * rng.random::<f64>().sqrt();
            let t = std::f64::consts::TAU * rng.random::<f64>();
            let h = h_lo + (h_hi - h_lo) * rng.random::<f64>();
            let p = Placed {
                x: r * t.cos(),
                y: r * t.sin(),
                h,
            };
            let clear = list.iter().all(|q| {
                let (dx, dy, dh) = (p.x - q.x, p.y - q.y, p.h - q.h);
                dx * dx + dy * dy + dh * dh >= min_d2
            });
            if clear {
                found = Some(p);
                break;
            }
        }
        match found {
            Some(p) => list.push(p),
            None => {
                let bead = 4.0 / 3.0 * std::f64::consts::PI * s * s * s;
                let area = std::f64::consts::PI * mould_radius * mould_radius;
                return Err(FillError::NoRoom {
                    placed: list.len() as u64,
                    count: spec.count,
                    height: spec.height,
                    diameter: 2.0 * mould_radius,
                    tries: TRIES_PER_BEAD,
                    suggest: spec.count as f64 * bead / (0.25 * area) + 2.0 * s,
                });
            }
        }
    }
    Ok(list)
}

/// The scene's mould, if it has one.
pub fn mould_of(scene: &Scene) -> Option<&MouldSpec> {
    scene.effects.iter().find_map(|e| match e {
        Effect::Mould(m) => Some(m),
        _ => None,
    })
}

/// Where the fill region starts, along the mould axis from its centre
/// point: above the highest of the loaded beads' surfaces and the floors
/// (walls facing along the axis). None when there is neither.
pub fn base(mould: &MouldSpec, scene: &Scene, loaded: &[&BodyFile]) -> Option<f64> {
    let a = mould.unit_axis();
    let mut top: Option<f64> = None;
    let mut raise = |h: f64| top = Some(top.map_or(h, |t: f64| t.max(h)));
    for (point, n) in scene.walls.iter().filter_map(|w| w.plane()) {
        // A floor faces up the axis; a tilted or side wall is not something to pour onto.
        if n.dot(a) > 1.0 - 1e-9 {
            raise((point - mould.centre).dot(a));
        }
    }
    for b in loaded {
        for p in &b.particles {
            raise((p.position - mould.centre).dot(a) + p.radius);
        }
    }
    top
}

/// The fill as a body file: beads at rest, of the loading body's material.
pub fn body(
    spec: &FillSpec,
    mould: &MouldSpec,
    base: f64,
    placed: &[Placed],
    provenance: String,
) -> BodyFile {
    let a = mould.unit_axis();
    let (u, v) = a.any_orthonormal_pair();
    let particles = placed
        .iter()
        .enumerate()
        .map(|(k, p)| BodyParticle {
            id: k as u64,
            position: mould.centre + p.x * u + p.y * v + (base + p.h) * a,
            radius: spec.radius,
            material: None,
            mass: None,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
        })
        .collect();
    BodyFile {
        name: spec.file.trim_end_matches(".body.ron").to_string(),
        provenance,
        include: Vec::new(),
        particles,
        bonds: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(count: u64, height: f64) -> FillSpec {
        FillSpec {
            count,
            radius: 2.4e-3,
            height,
            file: "fill.body.ron".into(),
        }
    }

    #[test]
    fn the_same_seed_scatters_the_same_beads_and_another_seed_others() {
        let a = scatter(&spec(30, 0.03), 13.8e-3, 7, 0).unwrap();
        let b = scatter(&spec(30, 0.03), 13.8e-3, 7, 0).unwrap();
        assert_eq!(a, b);
        let c = scatter(&spec(30, 0.03), 13.8e-3, 8, 0).unwrap();
        let d = scatter(&spec(30, 0.03), 13.8e-3, 7, 1).unwrap();
        assert_ne!(a[0], c[0], "another seed");
        assert_ne!(a[0], d[0], "another stage of the same recipe");
    }

    #[test]
    fn beads_lie_inside_the_region_and_apart() {
        let (r_m, s, height) = (13.8e-3, 2.4e-3, 0.03);
        let list = scatter(&spec(30, height), r_m, 3, 2).unwrap();
        assert_eq!(list.len(), 30);
        for (i, p) in list.iter().enumerate() {
            assert!((p.x * p.x + p.y * p.y).sqrt() + s <= r_m * (1.0 + 1e-12));
            assert!(p.h >= s && p.h <= height - s, "{p:?}");
            for q in &list[..i] {
                let d = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.h - q.h).powi(2)).sqrt();
                assert!(d >= 2.0 * s, "{p:?} and {q:?} overlap");
            }
        }
        // Spread over the region, not bunched at the bottom.
        let top = list.iter().map(|p| p.h).fold(0.0, f64::max);
        assert!(top > 0.8 * height, "highest centre {top}");
    }

    #[test]
    fn impossible_fills_are_refused_with_a_reason() {
        let e = scatter(&spec(30, 0.006), 13.8e-3, 1, 0).unwrap_err();
        assert!(
            matches!(e, FillError::NoRoom { placed, .. } if placed < 30),
            "{e}"
        );
        assert!(e.to_string().contains("make `height` larger"), "{e}");
        assert_eq!(
            scatter(&spec(0, 0.03), 13.8e-3, 1, 0),
            Err(FillError::NoBeads)
        );
        assert!(matches!(
            scatter(&spec(3, 0.003), 13.8e-3, 1, 0),
            Err(FillError::BadHeight { .. })
        ));
        assert!(matches!(
            scatter(&spec(3, 0.03), 2e-3, 1, 0),
            Err(FillError::TooWide { .. })
        ));
        let mut bad = spec(3, 0.03);
        bad.radius = f64::NAN;
        assert!(matches!(
            scatter(&bad, 13.8e-3, 1, 0),
            Err(FillError::BadRadius(_))
        ));
    }

    #[test]
    fn the_body_sits_in_the_mould_frame_above_the_base() {
        let m = MouldSpec {
            radius: 10e-3,
            k_n: 5.91e4,
            axis: DVec3::new(0.0, 0.0, 2.0),
            centre: DVec3::new(1e-3, 2e-3, -5e-3),
        };
        let list = scatter(&spec(5, 0.02), m.radius, 1, 0).unwrap();
        let b = body(&spec(5, 0.02), &m, 4e-3, &list, String::new());
        for (p, q) in b.particles.iter().zip(&list) {
            let rel = p.position - m.centre;
            assert!((rel.z - (4e-3 + q.h)).abs() < 1e-15);
            let r = (rel.x * rel.x + rel.y * rel.y).sqrt();
            assert!((r - (q.x * q.x + q.y * q.y).sqrt()).abs() < 1e-15);
            assert!(m.penetration(p.position, p.radius).0 <= 1e-15);
        }
        assert_eq!(b.name, "fill");
    }
}
