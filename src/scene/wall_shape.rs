//! The `shape` of a wall in a scene (`walls[i].shape`), its value checks and
//! its conversion to the engine's primitive in the wall's own frame.

use std::path::Path;
use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::schema::WallSpec;
use super::validate::Checks;
use crate::engine::walls::{Side, TriMesh, WallShape};

/// Geometry of a wall. Default: `Plane` (the wall's `point` and `normal`).
#[derive(Debug, Clone, Deserialize, Serialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum WallShapeSpec {
    /// An infinite plane through `point` with `normal` (both on the wall).
    #[default]
    Plane,
    /// A finite rectangle, contact on both faces and along its edges.
    Rectangle {
        center: DVec3,
        /// Face normal (normalised at load).
        normal: DVec3,
        /// Direction of the first edge (its part ⟂ `normal` is used).
        u: DVec3,
        /// Half-lengths along `u` and along `normal × u` \[m\].
        half_u: f64,
        half_v: f64,
    },
    /// A disk, or an annulus when `inner_radius` > 0 (a silo's floor with its
    /// orifice), contact on both faces and at both rims.
    Disk {
        center: DVec3,
        normal: DVec3,
        radius: f64,
        #[serde(default)]
        inner_radius: f64,
    },
    /// A cylinder from `axis_point` along `axis` over `length`.
    Cylinder {
        axis_point: DVec3,
        axis: DVec3,
        radius: f64,
        length: f64,
        side: SideSpec,
        #[serde(default)]
        caps: Caps,
    },
    /// A frustum of a cone (a funnel): radius `radius_start` at `axis_point`,
    /// `radius_end` at `axis_point + length · axis`.
    Cone {
        axis_point: DVec3,
        axis: DVec3,
        radius_start: f64,
        radius_end: f64,
        length: f64,
        side: SideSpec,
        #[serde(default)]
        caps: Caps,
    },
    /// A triangle mesh from an STL file (ASCII or binary), relative to the
    /// scene file, each vertex scaled by `scale` then moved by `offset` \[m\].
    Mesh {
        file: String,
        #[serde(default = "one")]
        scale: f64,
        #[serde(default)]
        offset: DVec3,
    },
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
pub enum SideSpec {
    Inner,
    Outer,
    Both,
}

/// Which ends of a cylinder or cone are closed by a disk.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
pub enum Caps {
    #[default]
    None,
    Start,
    End,
    Both,
}

impl WallShapeSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            WallShapeSpec::Plane => "Plane",
            WallShapeSpec::Rectangle { .. } => "Rectangle",
            WallShapeSpec::Disk { .. } => "Disk",
            WallShapeSpec::Cylinder { .. } => "Cylinder",
            WallShapeSpec::Cone { .. } => "Cone",
            WallShapeSpec::Mesh { .. } => "Mesh",
        }
    }
}

impl WallSpec {
    /// (point, unit normal) of a plane wall.
    pub fn plane(&self) -> Option<(DVec3, DVec3)> {
        match (&self.shape, self.point, self.normal) {
            (WallShapeSpec::Plane, Some(p), Some(n)) => Some((p, n.normalize_or_zero())),
            _ => None,
        }
    }
}

fn not_parallel(a: DVec3, b: DVec3) -> bool {
    a.cross(b).length() > 1e-9 * a.length() * b.length()
}

/// The checks of `walls[i]` (`p`) that serde cannot make.
pub fn check(c: &mut Checks, p: &str, w: &WallSpec) {
    c.vec(&format!("{p}.velocity"), w.velocity);
    c.vec(&format!("{p}.angular_velocity"), w.angular_velocity);
    if let Some(rc) = w.rotation_center {
        c.vec(&format!("{p}.rotation_center"), rc);
    }
    let s = format!("{p}.shape");
    let kind = w.shape.kind();
    if w.shape == WallShapeSpec::Plane {
        match w.point {
            Some(pt) => {
                c.vec(&format!("{p}.point"), pt);
            }
            None => c.fail(
                p,
                "a Plane wall needs `point: (x, y, z)` (a point on the plane)",
            ),
        }
        match w.normal {
            Some(n) => c.nonzero_vec(&format!("{p}.normal"), n),
            None => c.fail(
                p,
                "a Plane wall needs `normal: (x, y, z)` (pointing towards the particles)",
            ),
        }
        if w.rotation_center.is_some() {
            c.fail(
                format!("{p}.rotation_center"),
                "a Plane turns about an axis through its `point`: leave `rotation_center` out and put `point` on the axis",
            );
        }
        return;
    }
    for (field, given) in [("point", w.point.is_some()), ("normal", w.normal.is_some())] {
        if given {
            c.fail(
                format!("{p}.{field}"),
                format!("a {kind} wall takes its geometry from `shape`; `point` and `normal` belong to a Plane wall only: remove `{field}`"),
            );
        }
    }
    match &w.shape {
        WallShapeSpec::Plane => {}
        WallShapeSpec::Rectangle {
            center,
            normal,
            u,
            half_u,
            half_v,
        } => {
            c.vec(&format!("{s}.center"), *center);
            c.nonzero_vec(&format!("{s}.normal"), *normal);
            c.nonzero_vec(&format!("{s}.u"), *u);
            if u.is_finite() && normal.is_finite() && !not_parallel(*u, *normal) {
                c.fail(
                    format!("{s}.u"),
                    "must not be parallel to `normal`: it gives the rectangle's first edge, in its plane",
                );
            }
            c.length(&format!("{s}.half_u"), *half_u);
            c.length(&format!("{s}.half_v"), *half_v);
        }
        WallShapeSpec::Disk {
            center,
            normal,
            radius,
            inner_radius,
        } => {
            c.vec(&format!("{s}.center"), *center);
            c.nonzero_vec(&format!("{s}.normal"), *normal);
            c.length(&format!("{s}.radius"), *radius);
            c.non_negative(&format!("{s}.inner_radius"), *inner_radius, "m");
            if inner_radius.is_finite() && radius.is_finite() && *inner_radius >= *radius {
                c.fail(
                    format!("{s}.inner_radius"),
                    format!("must be below `radius` ({radius} m): it is the annulus' hole"),
                );
            }
        }
        WallShapeSpec::Cylinder {
            axis_point,
            axis,
            radius,
            length,
            ..
        } => {
            c.vec(&format!("{s}.axis_point"), *axis_point);
            c.nonzero_vec(&format!("{s}.axis"), *axis);
            c.length(&format!("{s}.radius"), *radius);
            c.length(&format!("{s}.length"), *length);
        }
        WallShapeSpec::Cone {
            axis_point,
            axis,
            radius_start,
            radius_end,
            length,
            ..
        } => {
            c.vec(&format!("{s}.axis_point"), *axis_point);
            c.nonzero_vec(&format!("{s}.axis"), *axis);
            c.non_negative(&format!("{s}.radius_start"), *radius_start, "m");
            c.non_negative(&format!("{s}.radius_end"), *radius_end, "m");
            if *radius_start == 0.0 && *radius_end == 0.0 {
                c.fail(
                    format!("{s}.radius_end"),
                    "`radius_start` and `radius_end` cannot both be 0: at least one end needs a radius > 0",
                );
            }
            c.length(&format!("{s}.length"), *length);
        }
        WallShapeSpec::Mesh {
            file,
            scale,
            offset,
        } => {
            if file.trim().is_empty() {
                c.fail(
                    format!("{s}.file"),
                    "must name an STL file (relative to the scene file)",
                );
            }
            c.positive(&format!("{s}.scale"), *scale, "");
            c.vec(&format!("{s}.offset"), *offset);
        }
    }
}

/// A wall's geometry in its own frame: the anchor (rotation centre, world
/// coordinates), the unit normal or axis reported in `walls.csv`, and the
/// primitive relative to the anchor. `dir`: the scene file's folder.
/// Err: (field path, message) — only a mesh file can fail here.
pub fn resolve(
    w: &WallSpec,
    p: &str,
    dir: &Path,
) -> Result<(DVec3, DVec3, WallShape), (String, String)> {
    let side = |s: SideSpec| match s {
        SideSpec::Inner => Side::Inner,
        SideSpec::Outer => Side::Outer,
        SideSpec::Both => Side::Both,
    };
    let caps = |c: Caps| match c {
        Caps::None => (false, false),
        Caps::Start => (true, false),
        Caps::End => (false, true),
        Caps::Both => (true, true),
    };
    let anchor_or = |d: DVec3| w.rotation_center.unwrap_or(d);
    Ok(match &w.shape {
        WallShapeSpec::Plane => {
            let (pt, n) = w.plane().expect("validated plane");
            (pt, n, WallShape::Plane)
        }
        WallShapeSpec::Rectangle {
            center,
            normal,
            u,
            half_u,
            half_v,
        } => {
            let n = normal.normalize();
            let uu = (*u - u.dot(n) * n).normalize();
            let a = anchor_or(*center);
            (
                a,
                n,
                WallShape::Rect {
                    c: *center - a,
                    n,
                    u: uu,
                    v: n.cross(uu),
                    hu: *half_u,
                    hv: *half_v,
                },
            )
        }
        WallShapeSpec::Disk {
            center,
            normal,
            radius,
            inner_radius,
        } => {
            let n = normal.normalize();
            let a = anchor_or(*center);
            (
                a,
                n,
                WallShape::Disk {
                    c: *center - a,
                    n,
                    r_in: *inner_radius,
                    r_out: *radius,
                },
            )
        }
        WallShapeSpec::Cylinder {
            axis_point,
            axis,
            radius,
            length,
            side: sd,
            caps: cp,
        } => revolved(
            anchor_or(*axis_point),
            *axis_point,
            *axis,
            (*radius, *radius),
            *length,
            side(*sd),
            caps(*cp),
        ),
        WallShapeSpec::Cone {
            axis_point,
            axis,
            radius_start,
            radius_end,
            length,
            side: sd,
            caps: cp,
        } => revolved(
            anchor_or(*axis_point),
            *axis_point,
            *axis,
            (*radius_start, *radius_end),
            *length,
            side(*sd),
            caps(*cp),
        ),
        WallShapeSpec::Mesh {
            file,
            scale,
            offset,
        } => {
            let path = dir.join(file);
            let m = TriMesh::load(&path, *scale, *offset)
                .map_err(|e| (format!("{p}.shape.file"), e.to_string()))?;
            let a = anchor_or(m.centre());
            (a, DVec3::Z, WallShape::Mesh(Arc::new(m.relative_to(a))))
        }
    })
}

fn revolved(
    anchor: DVec3,
    base: DVec3,
    axis: DVec3,
    (r0, r1): (f64, f64),
    len: f64,
    side: Side,
    (cap0, cap1): (bool, bool),
) -> (DVec3, DVec3, WallShape) {
    let a = axis.normalize();
    (
        anchor,
        a,
        WallShape::Revolved {
            b: base - anchor,
            a,
            r0,
            r1,
            len,
            side,
            cap0,
            cap1,
        },
    )
}
