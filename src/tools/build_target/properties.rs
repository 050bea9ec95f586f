//! What a built target is: caliper diameter and thickness, porosity from
//! the exact union volume of its spheres, bonds and their statistics,
//! computed from its body file alone.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::scene::body_file::BodyFile;

/// Properties of a built target, computed from its body file alone.
///
/// Geometry: the target's axis is vertical (it was built on a horizontal
/// plane) through its centre of mass. `diameter` is twice the largest
/// horizontal reach of a bead surface from the axis, `thickness` the
/// vertical extent of the bead surfaces: what calipers would read.
///
/// Porosity: `porosity = 1 − V_solid / (π D² L / 4)`, the bulk volume of a
/// cylinder of the caliper dimensions, as for a measured lab target; the
/// solid volume is the exact union of the spheres (sphere volumes minus
/// each overlapping pair's lens, exact when no three spheres share a point,
/// which `solid_volume_exact` confirms). Because the numerical target's
/// centres were moved closer by the contraction while its spheres kept their
/// size, it is denser than the touching-bead packing it models;
/// `porosity_as_packed` is the same measure on that packing (every centre
/// moved back out by 1/(1 − contraction)), the number to compare with a
/// lab target of touching sintered beads.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TargetProperties {
    pub particles: usize,
    /// Intact bonds.
    pub bonds: usize,
    /// 2 × bonds / particles.
    pub mean_coordination: f64,
    pub diameter: f64,
    pub thickness: f64,
    /// Mean bead diameter / target diameter (the paper: 0.19).
    pub bead_to_target_ratio: f64,
    /// Diameter of the sphere with the cylinder's volume, and the bead ratio against it.
    pub equivalent_sphere_diameter: f64,
    pub bead_to_equivalent_sphere_ratio: f64,
    pub mass: f64,
    pub solid_volume: f64,
    pub solid_volume_exact: bool,
    pub porosity: f64,
    /// Contraction assumed for `porosity_as_packed`.
    pub contraction: f64,
    pub porosity_as_packed: f64,
    pub diameter_as_packed: f64,
    pub thickness_as_packed: f64,
    /// Mean of x / s_eff over bonded pairs, x = s_a + s_b − ρ₀ (contraction alone gives ≈ 0.2).
    pub mean_overlap_over_radius: f64,
    pub min_overlap_over_radius: f64,
    pub max_overlap_over_radius: f64,
    /// Mean ρ₀ / s_eff (the paper: "typically 1.8").
    pub mean_rho0_over_seff: f64,
    pub youngs_mean: f64,
    pub youngs_min: f64,
    pub youngs_max: f64,
    /// "strain" or "stress" (or "mixed"), and the mean, min, max of the limits.
    pub limit_kind: String,
    pub limit_mean: f64,
    pub limit_min: f64,
    pub limit_max: f64,
    /// Particles with no intact bond (should be 0 for a sound target).
    pub unbonded_particles: usize,
    /// Connected pieces under intact bonds (1 for a sound target).
    pub pieces: usize,
}

/// Volume of the intersection of two spheres of radii a, b at centre distance d.
fn lens_volume(a: f64, b: f64, d: f64) -> f64 {
    if d >= a + b {
        return 0.0;
    }
    if d <= (a - b).abs() {
        let r = a.min(b);
        return 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    }
    let x = a + b - d;
    std::f64::consts::PI * x * x * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b) * (a - b))
        / (12.0 * d)
}

/// Union volume of spheres by inclusion–exclusion to pairs, and whether that
/// is exact (no point lies in three spheres).
fn union_volume(pos: &[DVec3], rad: &[f64]) -> (f64, bool) {
    let mut v: f64 = rad
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let pairs = crate::engine::geom::pairs_within(pos, rad, 0.0);
    let mut nbr: Vec<Vec<usize>> = vec![Vec::new(); pos.len()];
    for &(i, j) in &pairs {
        nbr[i].push(j);
        nbr[j].push(i);
    }
    let mut exact = true;
    for &(i, j) in &pairs {
        let d = (pos[j] - pos[i]).length();
        v -= lens_volume(rad[i], rad[j], d);
        // The lens lies inside the ball on its contact circle (centre m,
        // radius r_c) when both centres are on opposite sides of the circle's
        // plane; a third sphere missing that ball cannot share a point with it.
        let li = (rad[i] * rad[i] - rad[j] * rad[j] + d * d) / (2.0 * d);
        let lj = d - li;
        let rc = (rad[i] * rad[i] - li * li).max(0.0).sqrt();
        let m = pos[i] + (pos[j] - pos[i]) * (li / d);
        for &k in &nbr[i] {
            if k != j
                && nbr[j].contains(&k)
                && ((pos[k] - m).length() < rad[k] + rc || li < 0.0 || lj < 0.0)
            {
                exact = false;
            }
        }
    }
    (v, exact)
}

/// (diameter, thickness, bulk cylinder volume) about a vertical axis through `c`.
fn caliper(pos: &[DVec3], rad: &[f64], c: DVec3) -> (f64, f64, f64) {
    let mut reach: f64 = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, r) in pos.iter().zip(rad) {
        let q = *p - c;
        reach = reach.max((q.x * q.x + q.y * q.y).sqrt() + r);
        lo = lo.min(p.z - r);
        hi = hi.max(p.z + r);
    }
    let d = 2.0 * reach;
    let l = hi - lo;
    (d, l, std::f64::consts::PI * d * d * l / 4.0)
}

/// Properties of a built target (see [`TargetProperties`]); `contraction` is
/// the fraction by which its centres were moved towards the centroid.
pub fn properties(body: &BodyFile, contraction: f64) -> TargetProperties {
    let n = body.particles.len();
    let pos: Vec<DVec3> = body.particles.iter().map(|p| p.position).collect();
    let rad: Vec<f64> = body.particles.iter().map(|p| p.radius).collect();
    // Masses only weight the centre; a file without them has equal beads of one material.
    let mass: Vec<f64> = body
        .particles
        .iter()
        .map(|p| p.mass.unwrap_or(p.radius.powi(3)))
        .collect();
    let c = crate::engine::geom::centre_of_mass(&pos, &mass);
    let (diameter, thickness, bulk) = caliper(&pos, &rad, c);
    let (solid, exact) = union_volume(&pos, &rad);
    // A contraction outside [0, 1) cannot have been applied (the scene checks); treat it as none.
    let keep = if (0.0..1.0).contains(&contraction) {
        1.0 - contraction
    } else {
        1.0
    };
    let packed: Vec<DVec3> = pos.iter().map(|p| c + (*p - c) / keep).collect();
    let (d0, l0, bulk0) = caliper(&packed, &rad, c);
    let (solid0, _) = union_volume(&packed, &rad);
    let slot: BTreeMap<u64, usize> = body
        .particles
        .iter()
        .enumerate()
        .map(|(k, p)| (p.id, k))
        .collect();
    let intact: Vec<_> = body
        .bonds
        .iter()
        .filter(|b| b.intact && slot.contains_key(&b.a) && slot.contains_key(&b.b))
        .collect();
    let nb = intact.len();
    let mut overlaps = Vec::with_capacity(nb);
    let mut rho_ratio = 0.0;
    let (mut ys, mut lims) = (Vec::with_capacity(nb), Vec::with_capacity(nb));
    let (mut strain, mut stress) = (0usize, 0usize);
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut bonded = vec![false; n];
    for b in &intact {
        let (i, j) = (slot[&b.a], slot[&b.b]);
        let s_eff = 0.5 * (rad[i] + rad[j]);
        overlaps.push((rad[i] + rad[j] - b.rho0) / s_eff);
        rho_ratio += b.rho0 / s_eff;
        ys.push(b.youngs);
        match b.limit {
            crate::engine::components::TensileLimit::Strain(v) => {
                strain += 1;
                lims.push(v);
            }
            crate::engine::components::TensileLimit::Stress(v) => {
                stress += 1;
                lims.push(v);
            }
        }
        bonded[i] = true;
        bonded[j] = true;
        let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
        parent[ri] = rj;
    }
    let pieces = (0..n).filter(|&i| root(&mut parent, i) == i).count();
    let stats = |v: &[f64]| -> (f64, f64, f64) {
        if v.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        (
            v.iter().sum::<f64>() / v.len() as f64,
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (ov, ov_min, ov_max) = stats(&overlaps);
    let (y, y_min, y_max) = stats(&ys);
    let (lim, lim_min, lim_max) = stats(&lims);
    let mean_d = 2.0 * rad.iter().sum::<f64>() / n.max(1) as f64;
    let d_eq = (6.0 * bulk / std::f64::consts::PI).cbrt();
    TargetProperties {
        particles: n,
        bonds: nb,
        mean_coordination: if n > 0 {
            2.0 * nb as f64 / n as f64
        } else {
            0.0
        },
        diameter,
        thickness,
        bead_to_target_ratio: mean_d / diameter,
        equivalent_sphere_diameter: d_eq,
        bead_to_equivalent_sphere_ratio: mean_d / d_eq,
        mass: body.particles.iter().filter_map(|p| p.mass).sum(),
        solid_volume: solid,
        solid_volume_exact: exact,
        porosity: 1.0 - solid / bulk,
        contraction,
        porosity_as_packed: 1.0 - solid0 / bulk0,
        diameter_as_packed: d0,
        thickness_as_packed: l0,
        mean_overlap_over_radius: ov,
        min_overlap_over_radius: ov_min,
        max_overlap_over_radius: ov_max,
        mean_rho0_over_seff: if nb > 0 { rho_ratio / nb as f64 } else { 0.0 },
        youngs_mean: y,
        youngs_min: y_min,
        youngs_max: y_max,
        limit_kind: match (strain, stress) {
            (_, 0) => "strain",
            (0, _) => "stress",
            _ => "mixed",
        }
        .to_string(),
        limit_mean: lim,
        limit_min: lim_min,
        limit_max: lim_max,
        unbonded_particles: bonded.iter().filter(|b| !**b).count(),
        pieces,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lens_volume_matches_its_limits() {
        let r = 2.4e-3;
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert_eq!(lens_volume(r, r, 2.0 * r), 0.0);
        assert!((lens_volume(r, r, 0.0) - sphere).abs() < 1e-18);
        // Two caps of height x/2: 2 π h² (3r − h) / 3.
        let d = 1.8 * r;
        let h = (2.0 * r - d) / 2.0;
        let caps = 2.0 * std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
        assert!((lens_volume(r, r, d) / caps - 1.0).abs() < 1e-12);
        // Unequal spheres: continuous at internal tangency.
        let (a, b) = (2e-3, 1e-3);
        assert!((lens_volume(a, b, a - b + 1e-12) / lens_volume(a, b, a - b) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn union_volume_flags_triple_overlaps() {
        let r = 1.0;
        let pos = [DVec3::ZERO, DVec3::new(1.8, 0.0, 0.0)];
        let (v, exact) = union_volume(&pos, &[r, r]);
        assert!(exact);
        let sphere = 4.0 / 3.0 * std::f64::consts::PI;
        assert!((v - (2.0 * sphere - lens_volume(r, r, 1.8))).abs() < 1e-12);
        // Three spheres around a point closer than their radius all share it.
        let tight = [
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(-0.25, 0.433, 0.0),
            DVec3::new(-0.25, -0.433, 0.0),
        ];
        assert!(!union_volume(&tight, &[r, r, r]).1);
        // An equilateral triangle of side 1.8 r: pairwise lenses, no common point.
        let h = 1.8 / 3f64.sqrt();
        let loose: Vec<DVec3> = (0..3)
            .map(|k| {
                let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
                DVec3::new(h * a.cos(), h * a.sin(), 0.0)
            })
            .collect();
        assert!(union_volume(&loose, &[r, r, r]).1);
    }
}
