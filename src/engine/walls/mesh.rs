//! Triangle-mesh walls read from STL files (`stl_io`), and the closest point
//! of a triangle soup to a sphere centre.
//!
//! A mesh is one wall: its contact with a particle is the closest point over
//! all triangles, so a sphere on an edge or a vertex shared by several
//! triangles gets one contact, not one per triangle, and its history is
//! carried from triangle to triangle.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::shape::Hit;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tri {
    pub p: [DVec3; 3],
    /// Unit normal by the vertex order (a face hit uses its sign only).
    pub n: DVec3,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    pub tris: Vec<Tri>,
}

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error(
        "cannot read STL file {path}: {source} (an ASCII or binary STL; `file` is relative to the scene file's folder)"
    )]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("STL file {path} has no triangles")]
    Empty { path: PathBuf },
    #[error(
        "STL file {path}: triangle {index} is degenerate (its vertices are collinear or coincide); remove it from the mesh"
    )]
    Degenerate { path: PathBuf, index: usize },
    #[error("STL file {path}: triangle {index} has a non-finite vertex")]
    NonFinite { path: PathBuf, index: usize },
}

impl TriMesh {
    /// Read an ASCII or binary STL, scale it and move it by `offset`, in the
    /// frame whose origin is `anchor` (world coordinates minus `anchor`).
    pub fn load(path: &Path, scale: f64, offset: DVec3) -> Result<TriMesh, MeshError> {
        let mut f = std::fs::File::open(path).map_err(|source| MeshError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let m = stl_io::read_stl(&mut f).map_err(|source| MeshError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let v = |i: usize| {
            let p = m.vertices[i];
            DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * scale + offset
        };
        let mut tris = Vec::with_capacity(m.faces.len());
        for (index, f) in m.faces.iter().enumerate() {
            let p = [v(f.vertices[0]), v(f.vertices[1]), v(f.vertices[2])];
            if !p.iter().all(|x| x.is_finite()) {
                return Err(MeshError::NonFinite {
                    path: path.to_path_buf(),
                    index,
                });
            }
            let c = (p[1] - p[0]).cross(p[2] - p[0]);
            let scale_sq = (p[1] - p[0])
                .length_squared()
                .max((p[2] - p[0]).length_squared());
            if c.length_squared() <= 1e-24 * scale_sq * scale_sq || scale_sq == 0.0 {
                return Err(MeshError::Degenerate {
                    path: path.to_path_buf(),
                    index,
                });
            }
            tris.push(Tri {
                p,
                n: c.normalize(),
            });
        }
        if tris.is_empty() {
            return Err(MeshError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(TriMesh { tris })
    }

    /// The same mesh with every vertex moved by `-anchor`.
    pub fn relative_to(mut self, anchor: DVec3) -> TriMesh {
        for t in &mut self.tris {
            for p in &mut t.p {
                *p -= anchor;
            }
        }
        self
    }

    /// Centre of the vertices' bounding box.
    pub fn centre(&self) -> DVec3 {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for t in &self.tris {
            for p in t.p {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        0.5 * (lo + hi)
    }

    pub fn bound(&self) -> f64 {
        self.tris
            .iter()
            .flat_map(|t| t.p)
            .map(|p| p.length())
            .fold(0.0, f64::max)
    }

    /// The closest point over all triangles; the first triangle wins a tie,
    /// so the answer does not depend on anything but the file's order.
    pub fn nearest(&self, p: DVec3) -> Hit {
        let mut best = (f64::INFINITY, DVec3::ZERO, 0usize, false);
        for (k, t) in self.tris.iter().enumerate() {
            let (q, inside) = closest_on_triangle(p, t.p);
            let d2 = (p - q).length_squared();
            if d2 < best.0 {
                best = (d2, q, k, inside);
            }
        }
        let (_, q, k, inside) = best;
        let n = self.tris[k].n;
        let h = (p - q).dot(n);
        let side = if h >= 0.0 { n } else { -n };
        if inside {
            // Interior of a face: its exact normal, as a plane would give.
            Hit {
                dist: h.abs(),
                n: side,
                q,
                one_sided: false,
            }
        } else {
            let d = p - q;
            let l = d.length();
            Hit {
                dist: l,
                n: if l > 0.0 { d / l } else { side },
                q,
                one_sided: false,
            }
        }
    }
}

/// Closest point of triangle `t` to `p` by its Voronoi regions (vertex,
/// edge, face), and whether it lies in the face's interior.
pub fn closest_on_triangle(p: DVec3, t: [DVec3; 3]) -> (DVec3, bool) {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, false);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, false);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + d1 / (d1 - d3) * ab, false);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, false);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + d2 / (d2 - d6) * ac, false);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b), false);
    }
    let den = 1.0 / (va + vb + vc);
    (a + ab * (vb * den) + ac * (vc * den), true)
}
