//! Closest points and normals of each primitive against hand-computed cases.

use std::sync::Arc;

use glam::DVec3;

use super::mesh::{Tri, TriMesh, closest_on_triangle};
use super::shape::{Side, WallShape};

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-12
}

fn rect() -> WallShape {
    WallShape::Rect {
        c: DVec3::ZERO,
        n: DVec3::Z,
        u: DVec3::X,
        v: DVec3::Y,
        hu: 1.0,
        hv: 0.5,
    }
}

fn drum(side: Side, caps: bool) -> WallShape {
    WallShape::Revolved {
        b: DVec3::ZERO,
        a: DVec3::Z,
        r0: 1.0,
        r1: 1.0,
        len: 2.0,
        side,
        cap0: caps,
        cap1: caps,
    }
}

#[test]
fn rectangle_face_edge_and_corner() {
    let s = rect();
    // Above the face: the exact normal, the foot of the perpendicular.
    let h = s.nearest(DVec3::new(0.3, -0.2, 0.25), DVec3::Z);
    assert_eq!(h.dist, 0.25);
    assert_eq!(h.n, DVec3::Z);
    assert!(close(h.q, DVec3::new(0.3, -0.2, 0.0)));
    // Below: pushed down (two-sided).
    let h = s.nearest(DVec3::new(0.3, 0.2, -0.1), DVec3::Z);
    assert!((h.dist - 0.1).abs() < 1e-15 && h.n == -DVec3::Z);
    // Past the +x edge, level with the plate: along +x from the edge.
    let h = s.nearest(DVec3::new(1.3, 0.1, 0.0), DVec3::Z);
    assert!((h.dist - 0.3).abs() < 1e-12 && close(h.n, DVec3::X));
    assert!(close(h.q, DVec3::new(1.0, 0.1, 0.0)));
    // Past the (+x, +y) corner and above: the 3-4-5 triangle from the corner.
    let h = s.nearest(DVec3::new(1.3, 0.5, 0.4), DVec3::Z);
    assert!((h.dist - 0.5).abs() < 1e-12);
    assert!(close(h.n, DVec3::new(0.6, 0.0, 0.8)));
    assert!(close(h.q, DVec3::new(1.0, 0.5, 0.0)));
    assert!(!h.one_sided);
}

#[test]
fn annulus_face_hole_and_rims() {
    let s = WallShape::Disk {
        c: DVec3::new(0.0, 0.0, 1.0),
        n: DVec3::Z,
        r_in: 0.5,
        r_out: 2.0,
    };
    let h = s.nearest(DVec3::new(1.0, 0.0, 1.2), DVec3::Z);
    assert!((h.dist - 0.2).abs() < 1e-12 && h.n == DVec3::Z);
    // Over the hole at ρ = 0.2, 0.4 up: the inner rim at ρ = 0.5, 0.3 across.
    let h = s.nearest(DVec3::new(0.0, 0.2, 1.4), DVec3::Z);
    assert!((h.dist - 0.5).abs() < 1e-12, "{h:?}");
    assert!(close(h.n, DVec3::new(0.0, -0.6, 0.8)));
    assert!(close(h.q, DVec3::new(0.0, 0.5, 1.0)));
    // Beyond the outer rim, in the plane.
    let h = s.nearest(DVec3::new(-2.5, 0.0, 1.0), DVec3::Z);
    assert!((h.dist - 0.5).abs() < 1e-12 && close(h.n, -DVec3::X));
    // A full disk: over the centre, the face.
    let d = WallShape::Disk {
        c: DVec3::ZERO,
        n: DVec3::Z,
        r_in: 0.0,
        r_out: 1.0,
    };
    let h = d.nearest(DVec3::new(0.0, 0.0, 0.3), DVec3::Z);
    assert!((h.dist - 0.3).abs() < 1e-15 && h.n == DVec3::Z);
}

#[test]
fn cylinder_inner_outer_rims_and_caps() {
    let p = DVec3::new(0.6, 0.0, 1.0);
    // Inside a drum: 0.4 to the wall, pushed towards the axis.
    let h = drum(Side::Inner, false).nearest(p, DVec3::Z);
    assert!((h.dist - 0.4).abs() < 1e-12 && close(h.n, -DVec3::X) && h.one_sided);
    assert!(close(h.q, DVec3::new(1.0, 0.0, 1.0)));
    // Just outside an Inner drum (centre crossed): negative, still inwards.
    let h = drum(Side::Inner, false).nearest(DVec3::new(0.0, 1.1, 1.0), DVec3::Z);
    assert!((h.dist + 0.1).abs() < 1e-12 && close(h.n, -DVec3::Y));
    assert!(h.within(0.2) && !h.within(0.05));
    // An Outer post: outwards.
    let h = drum(Side::Outer, false).nearest(DVec3::new(0.0, 1.1, 1.0), DVec3::Z);
    assert!((h.dist - 0.1).abs() < 1e-12 && close(h.n, DVec3::Y));
    // Above the open top, inside the radius: the rim, along (−0.3, 0, 0.4).
    let h = drum(Side::Inner, false).nearest(DVec3::new(0.7, 0.0, 2.4), DVec3::Z);
    assert!((h.dist - 0.5).abs() < 1e-12, "{h:?}");
    assert!(close(h.n, DVec3::new(-0.6, 0.0, 0.8)) && !h.one_sided);
    // Capped: near the bottom the cap is closer than the side.
    let h = drum(Side::Inner, true).nearest(DVec3::new(0.2, 0.0, 0.1), DVec3::Z);
    assert!((h.dist - 0.1).abs() < 1e-12 && h.n == DVec3::Z, "{h:?}");
    // … and near the side, the side.
    let h = drum(Side::Inner, true).nearest(DVec3::new(0.9, 0.0, 0.5), DVec3::Z);
    assert!((h.dist - 0.1).abs() < 1e-12 && close(h.n, -DVec3::X));
    // On the axis every direction is as close: a fixed one, at the radius.
    let h = drum(Side::Inner, false).nearest(DVec3::new(0.0, 0.0, 1.0), DVec3::Z);
    assert!((h.dist - 1.0).abs() < 1e-12 && h.n.z.abs() < 1e-12);
}

#[test]
fn cone_funnel_face_and_outlet_rim() {
    // A 45° funnel: radius 0.5 at z = 0 widening to 1.5 at z = 1.
    let s = WallShape::Revolved {
        b: DVec3::ZERO,
        a: DVec3::Z,
        r0: 0.5,
        r1: 1.5,
        len: 1.0,
        side: Side::Inner,
        cap0: false,
        cap1: false,
    };
    // At z = 0.5 the wall is at ρ = 1; a centre at ρ = 0.8 is 0.2/√2 from it.
    let h = s.nearest(DVec3::new(0.8, 0.0, 0.5), DVec3::Z);
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    assert!((h.dist - 0.2 * r2).abs() < 1e-12, "{h:?}");
    assert!(close(h.n, DVec3::new(-r2, 0.0, r2)) && h.one_sided);
    assert!(close(h.q, DVec3::new(0.9, 0.0, 0.4)));
    // Below the outlet, off the axis: the outlet rim.
    let h = s.nearest(DVec3::new(0.2, 0.0, -0.4), DVec3::Z);
    assert!((h.dist - 0.5).abs() < 1e-12 && close(h.n, DVec3::new(-0.6, 0.0, -0.8)));
}

#[test]
fn triangle_regions() {
    let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
    let (q, inside) = closest_on_triangle(DVec3::new(0.2, 0.2, 1.0), t);
    assert!(inside && close(q, DVec3::new(0.2, 0.2, 0.0)));
    let (q, inside) = closest_on_triangle(DVec3::new(-1.0, -1.0, 0.0), t);
    assert!(!inside && q == DVec3::ZERO);
    let (q, _) = closest_on_triangle(DVec3::new(2.0, -0.5, 0.0), t);
    assert!(close(q, DVec3::X));
    let (q, _) = closest_on_triangle(DVec3::new(0.5, -1.0, 0.3), t);
    assert!(close(q, DVec3::new(0.5, 0.0, 0.0)));
    // Beyond the hypotenuse.
    let (q, inside) = closest_on_triangle(DVec3::new(1.0, 1.0, 0.0), t);
    assert!(!inside && close(q, DVec3::new(0.5, 0.5, 0.0)));
}

#[test]
fn mesh_shared_edge_gives_one_contact_along_the_bisector() {
    // Two faces of a unit cube meeting at the edge y = 1, z = 1.
    let tri = |a: DVec3, b: DVec3, c: DVec3| Tri {
        p: [a, b, c],
        n: (b - a).cross(c - a).normalize(),
    };
    let v = |x, y, z| DVec3::new(x, y, z);
    let m = TriMesh {
        tris: vec![
            tri(v(0., 0., 1.), v(1., 0., 1.), v(1., 1., 1.)),
            tri(v(0., 0., 1.), v(1., 1., 1.), v(0., 1., 1.)),
            tri(v(0., 1., 0.), v(0., 1., 1.), v(1., 1., 1.)),
            tri(v(0., 1., 0.), v(1., 1., 1.), v(1., 1., 0.)),
        ],
    };
    let s = WallShape::Mesh(Arc::new(m));
    let h = s.nearest(v(0.5, 1.3, 1.3), DVec3::Z);
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    assert!((h.dist - 0.3 * 2f64.sqrt()).abs() < 1e-12);
    assert!(close(h.n, v(0.0, r2, r2)) && close(h.q, v(0.5, 1.0, 1.0)));
    // Over the top face, the face's normal exactly.
    let h = s.nearest(v(0.3, 0.6, 1.2), DVec3::Z);
    assert!((h.dist - 0.2).abs() < 1e-12 && h.n == DVec3::Z);
}

#[test]
fn symmetry_and_bounds() {
    assert!(drum(Side::Inner, true).symmetric_about(DVec3::Z, DVec3::Z));
    assert!(!drum(Side::Inner, true).symmetric_about(DVec3::X, DVec3::Z));
    assert!(!rect().symmetric_about(DVec3::Z, DVec3::Z));
    assert!((drum(Side::Inner, false).bound() - 5f64.sqrt()).abs() < 1e-12);
}
