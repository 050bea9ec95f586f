//! Keeping a history vector (the tangential spring S, the β rolling angle)
//! in the tangent plane as the contact normal turns.
//!
//! Both methods keep |S|. They differ only in which in-plane direction S
//! ends up pointing: rotation carries S rigidly with the frame, projection
//! drops the normal component and rescales. For a normal turned by an angle
//! θ the two results differ by at most 2 sin(θ/2)|S| ≤ θ|S| (both are unit
//! rescalings of vectors within θ of each other), so at the per-step turn of
//! a resolved contact the choice is a second-order effect; it matters when
//! S is loaded out of the plane the normal turns in.

use glam::DVec3;

use crate::scene::schema::FrameMethod;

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
