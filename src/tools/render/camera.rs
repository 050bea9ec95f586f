//! The orthographic camera: an orthonormal screen basis for each view, and
//! the edge directions of a wall's square. Shared with `sinter render`'s
//! layout code, which must frame and size a figure exactly as the ray caster
//! will see it.

use glam::DVec3;

use super::View;

pub(super) struct Basis {
    pub(super) right: DVec3,
    pub(super) up: DVec3,
    pub(super) dir: DVec3,
}

impl View {
    pub(super) fn basis(&self) -> Basis {
        match self {
            View::Top => make_basis(DVec3::NEG_Z, DVec3::Y),
            View::Side => make_basis(DVec3::Y, DVec3::Z),
            View::Iso => make_basis(DVec3::new(-1.0, 1.0, -1.0), DVec3::Z),
            View::Custom { dir, up } => make_basis(*dir, *up),
        }
    }
}

fn make_basis(dir: DVec3, up: DVec3) -> Basis {
    let d = dir.try_normalize().unwrap_or(DVec3::NEG_Z);
    let mut u = up - d * up.dot(d);
    let l2 = u.length_squared();
    if l2.is_nan() || l2 <= 1e-18 {
        // `up` parallel to (or missing from) the view: any perpendicular will
        // do, chosen deterministically.
        let alt = if d.z.abs() < 0.9 { DVec3::Z } else { DVec3::Y };
        u = alt - d * alt.dot(d);
    }
    let up = u.normalize();
    Basis {
        right: d.cross(up),
        up,
        dir: d,
    }
}

/// Two unit vectors spanning the plane with normal `n`, derived from the
/// world axis least aligned with `n`, so an axis-aligned wall gets an
/// axis-aligned square.
pub(crate) fn plane_axes(n: DVec3) -> (DVec3, DVec3) {
    let a = n.abs();
    let helper = if a.x <= a.y && a.x <= a.z {
        DVec3::X
    } else if a.y <= a.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let u = n.cross(helper).normalize();
    (u, n.cross(u))
}

/// Screen right and up of `view`, as the renderer orients its images: for
/// callers that size a figure to the scene before rendering it.
pub(crate) fn screen_axes(view: &View) -> (DVec3, DVec3) {
    let b = view.basis();
    (b.right, b.up)
}
