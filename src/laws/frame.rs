//! Keeping a history vector (the tangential spring S, the β rolling angle)
//! in the tangent plane as the contact normal turns.
//!
//! Both methods keep |S| and put S in the new tangent plane. They differ in
//! direction only: rotation carries S rigidly with the frame; projection
//! drops the normal component and rescales, which for S = a ŝ + b â (ŝ the
//! direction the normal turns towards, â the turning axis) shrinks the a
//! part by cos δ before rescaling. The angle between the two results of one
//! turn by δ is therefore atan(b/(a cos δ)) − atan(b/a) ≤ (1 − cos δ)/(2√cos δ)
//! ≈ δ²/4, and over a turn Θ made in N steps of δ = Θ/N it is at most N times
//! that, ≈ Θδ/4 — of order the rotation
//! angle times |S| at worst (one big jump), and far less for a resolved
//! contact. The two agree exactly when S lies in the plane the normal turns
//! in (b = 0) or along the axis (a = 0): only S loaded out of that plane tells
//! them apart.

use glam::DVec3;

use serde::{Deserialize, Serialize};

/// How a history vector follows a turning contact normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
pub enum FrameMethod {
    /// Rotate S by the minimal rotation taking the old normal to the new one.
    #[default]
    Rotate,
    /// Remove the normal component of S and rescale to the old length.
    Project,
}

/// Carry `s` from the tangent plane of `n_old` to that of `n_new`.
#[inline(always)]
pub fn follow(s: DVec3, n_old: DVec3, n_new: DVec3, method: FrameMethod) -> DVec3 {
    match method {
        FrameMethod::Rotate => rotate(s, n_old, n_new),
        FrameMethod::Project => project(s, n_new),
    }
}

/// Minimal rotation taking `a` to `b` (unit vectors) applied to `v`
/// (Rodrigues with the unnormalised axis a × b).
#[inline(always)]
pub fn rotate(v: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let c = a.dot(b);
    if c >= 1.0 {
        return v;
    }
    if c <= -1.0 + 1e-12 {
        // A half-turn has no unique minimal rotation; the contact has flipped
        // through the centre line, and only the projection is meaningful.
        return project(v, b);
    }
    let ax = a.cross(b);
    v * c + ax.cross(v) + ax * (ax.dot(v) / (1.0 + c))
}

/// Remove the component along `n` and rescale to the original length.
#[inline(always)]
pub fn project(v: DVec3, n: DVec3) -> DVec3 {
    let len2 = v.length_squared();
    if len2 == 0.0 {
        return v;
    }
    let p = v - v.dot(n) * n;
    let p2 = p.length_squared();
    if p2 == 0.0 {
        // S was entirely along the new normal: no in-plane direction survives.
        return DVec3::ZERO;
    }
    p * (len2 / p2).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(a: DVec3, b: DVec3) -> f64 {
        (a.dot(b) / (a.length() * b.length()))
            .clamp(-1.0, 1.0)
            .acos()
    }

    /// A normal turning about an axis tilted out of the plane that holds S.
    fn path(steps: usize, total: f64) -> Vec<DVec3> {
        let axis = DVec3::new(0.3, 0.2, 1.0).normalize();
        let n0 = axis.any_orthonormal_vector();
        (0..=steps)
            .map(|k| glam::DQuat::from_axis_angle(axis, total * k as f64 / steps as f64) * n0)
            .collect()
    }

    #[test]
    fn both_methods_keep_s_tangent_and_its_length_on_a_turning_contact() {
        let ns = path(100, 1.0);
        // Preload S with components both along the turning direction and the axis.
        let axis = DVec3::new(0.3, 0.2, 1.0).normalize();
        let s0 = (axis + 0.7 * axis.cross(ns[0])).normalize() * 2.5e-5;
        assert!(s0.dot(ns[0]).abs() < 1e-20);
        for m in [FrameMethod::Rotate, FrameMethod::Project] {
            let mut s = s0;
            for w in ns.windows(2) {
                s = follow(s, w[0], w[1], m);
                assert!(
                    s.dot(w[1]).abs() < 1e-12 * s.length(),
                    "{m:?}: S left the tangent plane"
                );
                assert!(
                    (s.length() - s0.length()).abs() < 1e-12 * s0.length(),
                    "{m:?}: |S| changed"
                );
            }
        }
    }

    #[test]
    fn the_methods_differ_by_the_stated_bound_and_only_out_of_plane() {
        let axis = DVec3::new(0.3, 0.2, 1.0).normalize();
        for (steps, total) in [(100usize, 1.0f64), (1, 0.5)] {
            let ns = path(steps, total);
            let delta = total / steps as f64;
            let s0 = (axis + axis.cross(ns[0])).normalize();
            let (mut r, mut p) = (s0, s0);
            for w in ns.windows(2) {
                r = follow(r, w[0], w[1], FrameMethod::Rotate);
                p = follow(p, w[0], w[1], FrameMethod::Project);
            }
            let diff = angle(r, p);
            let bound = steps as f64 * (1.0 - delta.cos()) / (2.0 * delta.cos().sqrt());
            assert!(
                diff <= bound * (1.0 + 1e-9),
                "turn {total} in {steps} steps: {diff} > {bound}"
            );
            // They do differ for S out of the turning plane (the test can fail).
            assert!(
                diff > 0.2 * bound,
                "turn {total} in {steps} steps: {diff} suspiciously small"
            );
            // In the turning plane they agree.
            let (mut r2, mut p2) = (axis.cross(ns[0]), axis.cross(ns[0]));
            for w in ns.windows(2) {
                r2 = follow(r2, w[0], w[1], FrameMethod::Rotate);
                p2 = follow(p2, w[0], w[1], FrameMethod::Project);
            }
            assert!(angle(r2, p2) < 1e-7);
        }
    }

    #[test]
    fn rotation_takes_normal_to_normal_and_keeps_length() {
        let a = DVec3::new(0.0, 0.0, 1.0);
        let b = DVec3::new(0.3, -0.2, 1.0).normalize();
        assert!((rotate(a, a, b) - b).length() < 1e-15);
        let s = DVec3::new(1.0, 2.0, 0.0);
        let r = rotate(s, a, b);
        assert!((r.length() - s.length()).abs() < 1e-14);
        assert!(r.dot(b).abs() < 1e-14);
    }
}
