//! Wall primitives in their own frame (the wall's anchor at the origin) and
//! the closest point of each to a sphere centre.
//!
//! Every query returns one [`Hit`]: the closest feature of the whole
//! primitive (a face, an edge, a rim, a vertex), so a particle meets a wall
//! in one contact, and its tangential history (kept per particle–wall pair)
//! follows the normal continuously across the seams between faces.

use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::mesh::TriMesh;

/// Which side of a surface of revolution the particles live on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    /// Inside (a silo, a drum, a funnel): the face pushes towards the axis.
    Inner,
    /// Outside (a post, a roller): the face pushes away from the axis.
    Outer,
    /// Either: the face pushes a sphere away from the side its centre is on.
    Both,
}

/// A wall's geometry, in the wall's frame: positions relative to its anchor
/// (the rotation centre), directions unit length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub enum WallShape {
    /// An infinite plane through the anchor, given by the wall's normal
    /// (the original wall, evaluated by its own fast path).
    #[default]
    Plane,
    /// A finite rectangle (two-sided): centre, unit normal, orthonormal
    /// in-plane edges `u`, `v` with half-lengths.
    Rect {
        c: DVec3,
        n: DVec3,
        u: DVec3,
        v: DVec3,
        hu: f64,
        hv: f64,
    },
    /// A disk, or an annulus when `r_in` > 0 (two-sided).
    Disk {
        c: DVec3,
        n: DVec3,
        r_in: f64,
        r_out: f64,
    },
    /// A frustum of a cone from `b` along `a` over `len`, radius `r0` at `b`
    /// and `r1` at the far end (a cylinder when they are equal), optionally
    /// closed by disks at either end.
    Revolved {
        b: DVec3,
        a: DVec3,
        r0: f64,
        r1: f64,
        len: f64,
        side: Side,
        cap0: bool,
        cap1: bool,
    },
    /// A triangle mesh (two-sided).
    Mesh(Arc<TriMesh>),
}

/// The closest feature of a primitive to a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance from the centre to the contact point along `n` \[m\]; may be
    /// negative on a one-sided face whose plane the centre has crossed.
    pub dist: f64,
    /// Unit normal from the surface towards the centre (the side it is pushed to).
    pub n: DVec3,
    /// The closest point on the surface.
    pub q: DVec3,
    /// The feature pushes one way only (a face of a revolved surface with
    /// `Side::Inner`/`Outer`): it acts while the sphere straddles it,
    /// |dist| < r, rather than only while dist < r.
    pub one_sided: bool,
}

impl Hit {
    /// Whether a sphere of radius `reach` around the centre meets the feature.
    #[inline]
    pub fn within(&self, reach: f64) -> bool {
        self.dist < reach && (!self.one_sided || self.dist > -reach)
    }
}

/// The two-sided contact with the surface point `q`: along p − q, or
/// `fallback` when the centre lies in the surface.
#[inline]
fn towards(p: DVec3, q: DVec3, fallback: DVec3) -> Hit {
    let d = p - q;
    let l = d.length();
    Hit {
        dist: l,
        n: if l > 0.0 { d / l } else { fallback },
        q,
        one_sided: false,
    }
}

/// Radial unit vector of `w` (a vector ⟂ `axis`), or a fixed perpendicular
/// on the axis itself, where every direction is as close.
#[inline]
fn radial(w: DVec3, rho: f64, axis: DVec3) -> DVec3 {
    if rho > 0.0 {
        w / rho
    } else {
        axis.any_orthonormal_vector()
    }
}

/// A flat face through `c` with normal `n`: the face hit when the centre
/// projects inside it (the exact normal, so a sphere at rest on it feels
/// exactly ±n), else the two-sided hit on the boundary point `edge`.
#[inline]
fn face(p: DVec3, c: DVec3, n: DVec3, inside: bool, edge: DVec3) -> Hit {
    let h = (p - c).dot(n);
    let side = if h >= 0.0 { n } else { -n };
    if inside {
        Hit {
            dist: h.abs(),
            n: side,
            q: p - h * n,
            one_sided: false,
        }
    } else {
        towards(p, edge, side)
    }
}

pub fn disk(p: DVec3, c: DVec3, n: DVec3, r_in: f64, r_out: f64) -> Hit {
    let rel = p - c;
    let w = rel - rel.dot(n) * n;
    let rho = w.length();
    let e = radial(w, rho, n);
    let inside = rho >= r_in && rho <= r_out;
    face(p, c, n, inside, c + rho.clamp(r_in, r_out) * e)
}

pub fn rect(p: DVec3, c: DVec3, n: DVec3, u: DVec3, v: DVec3, hu: f64, hv: f64) -> Hit {
    let rel = p - c;
    let (a, b) = (rel.dot(u), rel.dot(v));
    let inside = a.abs() <= hu && b.abs() <= hv;
    face(
        p,
        c,
        n,
        inside,
        c + a.clamp(-hu, hu) * u + b.clamp(-hv, hv) * v,
    )
}

#[allow(clippy::too_many_arguments)]
pub fn revolved(
    p: DVec3,
    b: DVec3,
    a: DVec3,
    r0: f64,
    r1: f64,
    len: f64,
    side: Side,
    caps: (bool, bool),
) -> Hit {
    let rel = p - b;
    let t = rel.dot(a);
    let w = rel - t * a;
    let rho = w.length();
    let e = radial(w, rho, a);
    // The generator, (0, r0) → (len, r1) in the meridian half-plane (t, ρ).
    let dr = r1 - r0;
    let l2 = len * len + dr * dr;
    let lam = (t * len + (rho - r0) * dr) / l2;
    let lc = lam.clamp(0.0, 1.0);
    let (tq, rq) = (lc * len, r0 + lc * dr);
    let q = b + tq * a + rq * e;
    let inv = 1.0 / l2.sqrt();
    // Outward normal of the generator (towards larger ρ).
    let (nt, nr) = (-dr * inv, len * inv);
    let out = nt * a + nr * e;
    let mut best = if lam > 0.0 && lam < 1.0 {
        let s = (t - tq) * nt + (rho - rq) * nr;
        match side {
            Side::Outer => Hit {
                dist: s,
                n: out,
                q,
                one_sided: true,
            },
            Side::Inner => Hit {
                dist: -s,
                n: -out,
                q,
                one_sided: true,
            },
            Side::Both => towards(p, q, if s >= 0.0 { out } else { -out }),
        }
    } else {
        // A rim: where the generator ends (the seam with a cap, if any).
        towards(p, q, if side == Side::Inner { -out } else { out })
    };
    // Caps are disks at the ends; a strictly closer cap wins, so at a rim,
    // where both give the same point, the lateral face's hit stands.
    for (on, c, r) in [(caps.0, b, r0), (caps.1, b + len * a, r1)] {
        if on {
            let h = disk(p, c, a, 0.0, r);
            if h.dist.abs() < best.dist.abs() {
                best = h;
            }
        }
    }
    best
}

impl WallShape {
    /// The closest feature to `p` (wall frame). `Plane` has its own path in
    /// the contact kernel and is answered here only for completeness, with
    /// `normal` its unit normal.
    pub fn nearest(&self, p: DVec3, normal: DVec3) -> Hit {
        match self {
            WallShape::Plane => {
                let d = p.dot(normal);
                Hit {
                    dist: d,
                    n: normal,
                    q: p - d * normal,
                    one_sided: false,
                }
            }
            WallShape::Rect { c, n, u, v, hu, hv } => rect(p, *c, *n, *u, *v, *hu, *hv),
            WallShape::Disk { c, n, r_in, r_out } => disk(p, *c, *n, *r_in, *r_out),
            WallShape::Revolved {
                b,
                a,
                r0,
                r1,
                len,
                side,
                cap0,
                cap1,
            } => revolved(p, *b, *a, *r0, *r1, *len, *side, (*cap0, *cap1)),
            WallShape::Mesh(m) => m.nearest(p),
        }
    }

    /// Largest distance of the primitive from the anchor \[m\] (how far a
    /// rotation by θ can move its surface: θ times this); infinite for a plane.
    pub fn bound(&self) -> f64 {
        match self {
            WallShape::Plane => f64::INFINITY,
            WallShape::Rect { c, hu, hv, .. } => c.length() + hu.hypot(*hv),
            WallShape::Disk { c, r_out, .. } => c.length() + r_out,
            WallShape::Revolved { b, r0, r1, len, .. } => b.length() + len.hypot(r0.max(*r1)),
            WallShape::Mesh(m) => m.bound(),
        }
    }

    /// Whether a rotation about `axis` through the anchor leaves the surface
    /// where it is (a drum turning about its own axis): then turning never
    /// moves it towards a particle, and the neighbour lists stand.
    pub fn symmetric_about(&self, axis: DVec3, plane_normal: DVec3) -> bool {
        let on_axis = |c: DVec3, a: DVec3| {
            a.cross(axis).length() < 1e-12
                && (c - c.dot(axis) * axis).length() <= 1e-12 * (1.0 + c.length())
        };
        match self {
            WallShape::Plane => plane_normal.cross(axis).length() < 1e-12,
            WallShape::Disk { c, n, .. } => on_axis(*c, *n),
            WallShape::Revolved { b, a, .. } => on_axis(*b, *a),
            WallShape::Rect { .. } | WallShape::Mesh(_) => false,
        }
    }

    /// A short name for messages and `walls.csv` readers.
    pub fn kind(&self) -> &'static str {
        match self {
            WallShape::Plane => "Plane",
            WallShape::Rect { .. } => "Rectangle",
            WallShape::Disk { .. } => "Disk",
            WallShape::Revolved { r0, r1, .. } if r0 == r1 => "Cylinder",
            WallShape::Revolved { .. } => "Cone",
            WallShape::Mesh(_) => "Mesh",
        }
    }
}
