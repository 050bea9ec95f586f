//! Wall primitives and their motion: the geometry of finite rectangles,
//! disks and annuli, cylinders, cones and STL meshes beside the original
//! infinite plane, and the rigid motion every wall can have — a prescribed
//! translation of its anchor plus a rotation about an axis through it.
//!
//! A wall's shape lives in its own frame (anchor at the origin). At time t
//! the frame is the reference frame turned by θ(t) = |ω| t about ω̂ and
//! moved to the anchor's current position; a world point x maps into it as
//! R(−θ)(x − anchor). θ is accumulated by `drift` step by step (as the
//! anchor is), and checkpointed, so a resumed run continues bit-identically.

pub mod draw;
pub mod mesh;
pub mod shape;
#[cfg(test)]
mod tests;

use glam::{DQuat, DVec3};

pub use mesh::TriMesh;
pub use shape::{Hit, Side, WallShape};

use crate::engine::components::Wall;
use crate::engine::resources::WallState;

/// Fill the dense wall arrays from the wall entities, in name order (as
/// `drift` and the outputs index them), with each wall's last force and torque.
pub fn fill(ws: &mut WallState, mut walls: Vec<(hecs::Entity, Wall, DVec3, DVec3)>) {
    walls.sort_by(|a, b| a.1.name.cmp(&b.1.name));
    *ws = WallState::default();
    for (e, w, f, t) in walls {
        let normal0 = w.normal.normalize();
        let rate = w.spin.length();
        let axis = if rate > 0.0 { w.spin / rate } else { DVec3::Z };
        let rot = if rate > 0.0 {
            DQuat::from_axis_angle(axis, w.angle)
        } else {
            DQuat::IDENTITY
        };
        ws.entity.push(e);
        ws.name.push(w.name.clone());
        ws.point.push(w.point);
        ws.normal
            .push(if rate > 0.0 { rot * normal0 } else { normal0 });
        ws.velocity.push(w.velocity);
        ws.material.push(w.material.0);
        ws.force.push(f);
        ws.torque.push(t);
        ws.normal0.push(normal0);
        ws.spin.push(w.spin);
        ws.angle.push(w.angle);
        ws.rot.push(rot);
        ws.rot_inv.push(rot.inverse());
        ws.bound.push(w.shape.bound());
        ws.symmetric
            .push(rate == 0.0 || w.shape.symmetric_about(axis, normal0));
        ws.shape.push(w.shape);
    }
}

impl WallState {
    /// Whether wall `k` rotates.
    #[inline]
    pub fn spins(&self, k: usize) -> bool {
        self.spin[k] != DVec3::ZERO
    }

    /// Move every wall over one step of `h`: the anchor by its velocity, the
    /// frame by its spin; clears the force and torque sums.
    pub fn advance(&mut self, h: f64) {
        for k in 0..self.len() {
            self.point[k] += self.velocity[k] * h;
            self.force[k] = DVec3::ZERO;
            self.torque[k] = DVec3::ZERO;
            if self.spins(k) {
                let rate = self.spin[k].length();
                self.angle[k] += rate * h;
                let rot = DQuat::from_axis_angle(self.spin[k] / rate, self.angle[k]);
                self.rot[k] = rot;
                self.rot_inv[k] = rot.inverse();
                self.normal[k] = rot * self.normal0[k];
            }
        }
    }

    /// The closest feature of wall `k` (not a plane) to the world point
    /// `x`, in world coordinates.
    #[inline]
    pub fn nearest(&self, k: usize, x: DVec3) -> Hit {
        let anchor = self.point[k];
        if self.spins(k) {
            let h = self.shape[k].nearest(self.rot_inv[k] * (x - anchor), self.normal0[k]);
            Hit {
                n: self.rot[k] * h.n,
                q: self.rot[k] * h.q + anchor,
                ..h
            }
        } else {
            let h = self.shape[k].nearest(x - anchor, self.normal0[k]);
            Hit {
                q: h.q + anchor,
                ..h
            }
        }
    }

    /// A point of wall `k`'s frame in world coordinates.
    #[inline]
    pub fn to_world(&self, k: usize, q: DVec3) -> DVec3 {
        if self.spins(k) {
            self.rot[k] * q + self.point[k]
        } else {
            q + self.point[k]
        }
    }

    /// Velocity of wall `k`'s surface at the world point `x`.
    #[inline]
    pub fn velocity_at(&self, k: usize, x: DVec3) -> DVec3 {
        self.velocity[k] + self.spin[k].cross(x - self.point[k])
    }

    /// The signed distance, normal (towards the particle) and contact point
    /// of a sphere of radius `r` centred at `x` with wall `k`, when they
    /// could touch within `reach` beyond contact (0: touching now). A plane
    /// keeps its original arithmetic: (x − point)·n̂, any depth behind it.
    #[inline]
    pub fn contact(&self, k: usize, x: DVec3, r: f64, reach: f64) -> Option<Hit> {
        if matches!(self.shape[k], WallShape::Plane) {
            let n = self.normal[k];
            let dist = (x - self.point[k]).dot(n);
            return (dist - r < reach).then_some(Hit {
                dist,
                n,
                q: x - dist * n,
                one_sided: true,
            });
        }
        let h = self.nearest(k, x);
        h.within(r + reach).then_some(h)
    }
}
