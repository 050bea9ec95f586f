//! Wall primitives as triangles (VTK output) and as outline segments
//! (`sinter render`), in the wall's frame.

use std::f64::consts::TAU;

use glam::DVec3;

use super::shape::WallShape;

/// Segments around a circle: fine enough that a drawn drum looks round.
const ROUND: usize = 48;

fn circle(c: DVec3, axis: DVec3, r: f64) -> Vec<DVec3> {
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    (0..ROUND)
        .map(|k| {
            let t = TAU * k as f64 / ROUND as f64;
            c + r * (t.cos() * u + t.sin() * v)
        })
        .collect()
}

/// Triangles covering the surface (none for a plane, which has no edges:
/// the outputs draw it as a square framing the particles).
pub fn triangles(shape: &WallShape) -> Vec<[DVec3; 3]> {
    let mut out = Vec::new();
    // A ring between two circles (same sampling), as two triangles a segment.
    let ring = |out: &mut Vec<[DVec3; 3]>, a: &[DVec3], b: &[DVec3]| {
        for k in 0..ROUND {
            let k1 = (k + 1) % ROUND;
            out.push([a[k], a[k1], b[k1]]);
            out.push([a[k], b[k1], b[k]]);
        }
    };
    match shape {
        WallShape::Plane => {}
        WallShape::Rect {
            c, u, v, hu, hv, ..
        } => {
            let p = |su: f64, sv: f64| *c + su * hu * *u + sv * hv * *v;
            out.push([p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0)]);
            out.push([p(-1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)]);
        }
        WallShape::Disk { c, n, r_in, r_out } => {
            let o = circle(*c, *n, *r_out);
            if *r_in > 0.0 {
                ring(&mut out, &circle(*c, *n, *r_in), &o);
            } else {
                for k in 0..ROUND {
                    out.push([*c, o[k], o[(k + 1) % ROUND]]);
                }
            }
        }
        WallShape::Revolved {
            b,
            a,
            r0,
            r1,
            len,
            cap0,
            cap1,
            ..
        } => {
            let e = *b + *len * *a;
            let (c0, c1) = (circle(*b, *a, *r0), circle(e, *a, *r1));
            ring(&mut out, &c0, &c1);
            for (on, c, pts) in [(*cap0, *b, &c0), (*cap1, e, &c1)] {
                if on {
                    for k in 0..ROUND {
                        out.push([c, pts[k], pts[(k + 1) % ROUND]]);
                    }
                }
            }
        }
        WallShape::Mesh(m) => out.extend(m.tris.iter().map(|t| t.p)),
    }
    out
}

/// Line segments outlining the primitive: its edges and rims, and a few
/// generators of a cylinder or cone so its sides show.
pub fn outline(shape: &WallShape) -> Vec<[DVec3; 2]> {
    let loop_of = |pts: &[DVec3]| -> Vec<[DVec3; 2]> {
        (0..pts.len())
            .map(|k| [pts[k], pts[(k + 1) % pts.len()]])
            .collect()
    };
    match shape {
        WallShape::Plane => Vec::new(),
        WallShape::Rect {
            c, u, v, hu, hv, ..
        } => {
            let p = |su: f64, sv: f64| *c + su * hu * *u + sv * hv * *v;
            loop_of(&[p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)])
        }
        WallShape::Disk { c, n, r_in, r_out } => {
            let mut s = loop_of(&circle(*c, *n, *r_out));
            if *r_in > 0.0 {
                s.extend(loop_of(&circle(*c, *n, *r_in)));
            }
            s
        }
        WallShape::Revolved {
            b, a, r0, r1, len, ..
        } => {
            let e = *b + *len * *a;
            let (c0, c1) = (circle(*b, *a, *r0), circle(e, *a, *r1));
            let mut s = loop_of(&c0);
            s.extend(loop_of(&c1));
            s.extend((0..ROUND).step_by(ROUND / 8).map(|k| [c0[k], c1[k]]));
            s
        }
        WallShape::Mesh(m) => m
            .tris
            .iter()
            .flat_map(|t| [[t.p[0], t.p[1]], [t.p[1], t.p[2]], [t.p[2], t.p[0]]])
            .collect(),
    }
}
