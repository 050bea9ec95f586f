//! The ray caster: glyphs turned into sample-space primitives, bucketed by
//! screen tile, hit analytically one orthographic ray per sample, shaded,
//! outlined and averaged in linear light, then encoded to sRGB. This is the
//! whole per-pixel cost of a render, kept apart from the overlays and the
//! public API.

use std::sync::OnceLock;

use glam::DVec3;

use super::camera::plane_axes;
use super::{LineGlyph, MIN_LINE_RADIUS, PlaneGlyph, RenderOpts, SS, SphereGlyph, TILE};

// ---------------------------------------------------------------------------
// Colour space

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f64 / 255.0;
    let l = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    l as f32
}

/// Entries in the linear→sRGB table: fine enough that the worst rounding
/// error (in the darkest, steepest part of the curve) stays under half a
/// level, and a table lookup is ~20× cheaper than `powf` per channel.
const SRGB_LUT_N: usize = 8192;

fn srgb_lut() -> &'static [u8; SRGB_LUT_N] {
    static LUT: OnceLock<[u8; SRGB_LUT_N]> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut t = [0u8; SRGB_LUT_N];
        for (i, v) in t.iter_mut().enumerate() {
            *v = linear_to_srgb_exact(i as f64 / (SRGB_LUT_N - 1) as f64);
        }
        t
    })
}

fn linear_to_srgb(l: f32, lut: &[u8; SRGB_LUT_N]) -> u8 {
    let i = (l.clamp(0.0, 1.0) * (SRGB_LUT_N - 1) as f32).round() as usize;
    lut[i]
}

fn linear_to_srgb_exact(l: f64) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.0031308 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round().clamp(0.0, 255.0) as u8
}

fn lin(c: [u8; 3]) -> [f32; 3] {
    [
        srgb_to_linear(c[0]),
        srgb_to_linear(c[1]),
        srgb_to_linear(c[2]),
    ]
}

// ---------------------------------------------------------------------------
// Prepared scene, in sample space: x right and y down in samples from the
// top-left corner, z along the view direction (larger = farther), all scaled
// by the same samples-per-unit factor so spheres stay spheres.

struct Sphere {
    c: DVec3,
    r: f64,
    col: [f32; 3],
}

struct Capsule {
    a: DVec3,
    b: DVec3,
    r: f64,
    col: [f32; 3],
}

struct Plane {
    p: DVec3,
    n: DVec3,
    u: DVec3,
    v: DVec3,
    h: f64,
    fill: [f32; 3],
    edge: [f32; 3],
    alpha: f32,
    edge_alpha: f32,
    corners: [DVec3; 4],
    /// Outline half-width in samples.
    half_w: f64,
}

pub(super) struct Scene {
    sw: usize,
    sh: usize,
    width: usize,
    /// Samples per scene unit.
    pub(super) pps: f64,
    spheres: Vec<Sphere>,
    capsules: Vec<Capsule>,
    /// Far to near, so compositing in order approximates back-to-front.
    planes: Vec<Plane>,
    /// Front-most depth of each primitive (spheres then capsules).
    zfront: Vec<f64>,
    /// Screen radius of each primitive, for outline strength.
    prim_r: Vec<f32>,
    tiles_x: usize,
    tile_start: Vec<u32>,
    tile_items: Vec<u32>,
    /// Ray origin depth, in front of everything.
    z0: f64,
    bg: [f32; 3],
}

#[derive(Clone, Copy)]
struct Sample {
    z: f64,
    id: u32,
    col: [f32; 3],
}

const NO_HIT: u32 = u32::MAX;

fn finite(v: DVec3) -> bool {
    v.is_finite()
}

impl Scene {
    pub(super) fn build(
        spheres: &[SphereGlyph],
        lines: &[LineGlyph],
        planes: &[PlaneGlyph],
        opts: &RenderOpts,
        width: usize,
        height: usize,
    ) -> Option<Scene> {
        let basis = opts.view.basis();
        let spheres: Vec<&SphereGlyph> = spheres
            .iter()
            .filter(|s| finite(s.center) && s.radius.is_finite() && s.radius > 0.0)
            .collect();
        let lines: Vec<&LineGlyph> = lines
            .iter()
            .filter(|l| finite(l.a) && finite(l.b) && l.radius.is_finite() && l.radius >= 0.0)
            .collect();
        let planes: Vec<(&PlaneGlyph, DVec3, DVec3, DVec3)> = planes
            .iter()
            .filter(|p| {
                finite(p.point) && p.half_size.is_finite() && p.half_size > 0.0 && p.alpha > 0.0
            })
            .filter_map(|p| {
                let n = p.normal.try_normalize()?;
                let (u, v) = plane_axes(n);
                Some((p, n, u, v))
            })
            .collect();

        // World-space points (with padding radius) that must be in frame.
        let mut pts: Vec<(DVec3, f64)> = Vec::new();
        if let Some((a, b)) = opts.bounds {
            let (lo, hi) = (a.min(b), a.max(b));
            for i in 0..8 {
                let pick = |bit: usize, l: f64, h: f64| if i & bit == 0 { l } else { h };
                pts.push((
                    DVec3::new(
                        pick(1, lo.x, hi.x),
                        pick(2, lo.y, hi.y),
                        pick(4, lo.z, hi.z),
                    ),
                    0.0,
                ));
            }
        } else {
            pts.extend(spheres.iter().map(|s| (s.center, s.radius)));
            for l in &lines {
                pts.push((l.a, l.radius));
                pts.push((l.b, l.radius));
            }
            for (p, _, u, v) in &planes {
                for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    pts.push((p.point + (*u * su + *v * sv) * p.half_size, 0.0));
                }
            }
        }
        if pts.is_empty() || !pts.iter().all(|(p, _)| finite(*p)) {
            return None;
        }
        // Centre coordinates on the scene so depths stay small numbers.
        let (mut wlo, mut whi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for (p, _) in &pts {
            wlo = wlo.min(*p);
            whi = whi.max(*p);
        }
        let origin = (wlo + whi) * 0.5;
        let (mut xlo, mut xhi, mut ylo, mut yhi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (p, r) in &pts {
            let q = *p - origin;
            let (x, y) = (q.dot(basis.right), q.dot(basis.up));
            xlo = xlo.min(x - r);
            xhi = xhi.max(x + r);
            ylo = ylo.min(y - r);
            yhi = yhi.max(y + r);
        }
        let sw = width * SS;
        let sh = height * SS;
        let m = if opts.margin.is_finite() {
            opts.margin.clamp(0.0, 0.45)
        } else {
            0.0
        };
        let avail_w = sw as f64 * (1.0 - 2.0 * m);
        let avail_h = sh as f64 * (1.0 - 2.0 * m);
        // A degenerate extent (e.g. bounds that are a single point) would
        // give an infinite zoom; fall back on the other axis or on 1 unit.
        let ext_x = xhi - xlo;
        let ext_y = yhi - ylo;
        let ext = |e: f64, other: f64| {
            if e > 1e-300 {
                e
            } else if other > 1e-300 {
                other
            } else {
                1.0
            }
        };
        let pps = (avail_w / ext(ext_x, ext_y)).min(avail_h / ext(ext_y, ext_x));
        if !(pps.is_finite() && pps > 0.0) {
            return None;
        }
        let xc = 0.5 * (xlo + xhi);
        let yc = 0.5 * (ylo + yhi);
        let to_s = |p: DVec3| {
            let q = p - origin;
            DVec3::new(
                sw as f64 * 0.5 + (q.dot(basis.right) - xc) * pps,
                sh as f64 * 0.5 - (q.dot(basis.up) - yc) * pps,
                q.dot(basis.dir) * pps,
            )
        };
        // Directions: same rotation and y flip, no scale.
        let dir_s = |v: DVec3| DVec3::new(v.dot(basis.right), -v.dot(basis.up), v.dot(basis.dir));

        let ps: Vec<Sphere> = spheres
            .iter()
            .map(|s| Sphere {
                c: to_s(s.center),
                r: s.radius * pps,
                col: lin(s.color),
            })
            .collect();
        let pc: Vec<Capsule> = lines
            .iter()
            .map(|l| Capsule {
                a: to_s(l.a),
                b: to_s(l.b),
                r: (l.radius * pps).max(MIN_LINE_RADIUS),
                col: lin(l.color),
            })
            .collect();
        // A hairline of ~1 px per 800 px of image keeps edge-on plates
        // visible in large figures without turning thumbnails into blocks.
        let line_half_w = SS as f64 * 0.5 * (width.min(height) as f64 / 800.0).max(1.0);
        let mut pp: Vec<(f64, Plane)> = planes
            .iter()
            .map(|(p, n, u, v)| {
                let h = p.half_size;
                let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(a, b)| to_s(p.point + (*u * a + *v * b) * h));
                let fill = lin(p.color);
                let alpha = p.alpha.clamp(0.0, 1.0);
                let plane = Plane {
                    p: to_s(p.point),
                    n: dir_s(*n),
                    u: dir_s(*u),
                    v: dir_s(*v),
                    h: h * pps,
                    fill,
                    // Darker, more opaque rim: the square's extent stays
                    // readable even when it is nearly transparent or edge-on.
                    edge: fill.map(|c| c * 0.3),
                    alpha,
                    edge_alpha: (alpha * 2.5).clamp(0.65, 0.95),
                    corners,
                    half_w: line_half_w,
                };
                (plane.p.z, plane)
            })
            .collect();
        pp.sort_by(|a, b| b.0.total_cmp(&a.0));
        let pp: Vec<Plane> = pp.into_iter().map(|(_, p)| p).collect();

        // Screen bounding boxes and front depths of opaque primitives.
        let n_prim = ps.len() + pc.len();
        let mut boxes: Vec<[f64; 4]> = Vec::with_capacity(n_prim);
        let mut zfront = Vec::with_capacity(n_prim);
        let mut prim_r = Vec::with_capacity(n_prim);
        for s in &ps {
            boxes.push([s.c.x - s.r, s.c.x + s.r, s.c.y - s.r, s.c.y + s.r]);
            zfront.push(s.c.z - s.r);
            prim_r.push(s.r as f32);
        }
        for c in &pc {
            let lo = c.a.min(c.b) - DVec3::splat(c.r);
            let hi = c.a.max(c.b) + DVec3::splat(c.r);
            boxes.push([lo.x, hi.x, lo.y, hi.y]);
            zfront.push(lo.z);
            prim_r.push(c.r as f32);
        }
        let mut z0 = zfront.iter().copied().fold(0.0_f64, f64::min);
        for p in &pp {
            for c in &p.corners {
                z0 = z0.min(c.z);
            }
        }
        z0 -= 1.0;

        let tiles_x = sw.div_ceil(TILE);
        let tiles_y = sh.div_ceil(TILE);
        let tile_range = |b: &[f64; 4]| -> Option<(usize, usize, usize, usize)> {
            if b[1] < 0.0 || b[3] < 0.0 || b[0] >= sw as f64 || b[2] >= sh as f64 {
                return None;
            }
            let t = |v: f64, n: usize| ((v.max(0.0) as usize) / TILE).min(n - 1);
            Some((
                t(b[0], tiles_x),
                t(b[1], tiles_x),
                t(b[2], tiles_y),
                t(b[3], tiles_y),
            ))
        };
        // Counting sort into a compact per-tile index (CSR layout): no
        // per-tile allocations, and the order is fully determined.
        let mut count = vec![0u32; tiles_x * tiles_y + 1];
        for b in &boxes {
            if let Some((x0, x1, y0, y1)) = tile_range(b) {
                for ty in y0..=y1 {
                    for tx in x0..=x1 {
                        count[ty * tiles_x + tx + 1] += 1;
                    }
                }
            }
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let tile_start = count;
        let mut fill = tile_start.clone();
        let mut tile_items = vec![0u32; *tile_start.last().unwrap_or(&0) as usize];
        for (id, b) in boxes.iter().enumerate() {
            if let Some((x0, x1, y0, y1)) = tile_range(b) {
                for ty in y0..=y1 {
                    for tx in x0..=x1 {
                        let t = ty * tiles_x + tx;
                        tile_items[fill[t] as usize] = id as u32;
                        fill[t] += 1;
                    }
                }
            }
        }
        // Front-to-back per tile lets a sample stop at the first primitive
        // that starts behind its current hit.
        for t in 0..tiles_x * tiles_y {
            let slice = &mut tile_items[tile_start[t] as usize..tile_start[t + 1] as usize];
            slice.sort_unstable_by(|&a, &b| {
                zfront[a as usize]
                    .total_cmp(&zfront[b as usize])
                    .then(a.cmp(&b))
            });
        }

        Some(Scene {
            sw,
            sh,
            width,
            pps,
            spheres: ps,
            capsules: pc,
            planes: pp,
            zfront,
            prim_r,
            tiles_x,
            tile_start,
            tile_items,
            z0,
            bg: lin(opts.background),
        })
    }

    /// Nearest opaque hit at sample-space (`x`, `y`).
    fn trace(&self, x: f64, y: f64, sx: usize, sy: usize) -> Sample {
        let t = (sy / TILE) * self.tiles_x + sx / TILE;
        let items = &self.tile_items[self.tile_start[t] as usize..self.tile_start[t + 1] as usize];
        let mut best = Sample {
            z: f64::INFINITY,
            id: NO_HIT,
            col: self.bg,
        };
        let mut normal = DVec3::NEG_Z;
        let ns = self.spheres.len();
        for &id in items {
            if self.zfront[id as usize] >= best.z {
                break;
            }
            let i = id as usize;
            if i < ns {
                let s = &self.spheres[i];
                let (dx, dy) = (x - s.c.x, y - s.c.y);
                let h2 = s.r * s.r - dx * dx - dy * dy;
                if h2 > 0.0 {
                    let h = h2.sqrt();
                    let z = s.c.z - h;
                    if z < best.z {
                        best.z = z;
                        best.id = id;
                        best.col = s.col;
                        normal = DVec3::new(dx, dy, -h) / s.r;
                    }
                }
            } else {
                let c = &self.capsules[i - ns];
                if let Some((z, n)) = capsule_hit(DVec3::new(x, y, self.z0), c)
                    && z < best.z
                {
                    best.z = z;
                    best.id = id;
                    best.col = c.col;
                    normal = n;
                }
            }
        }
        if best.id != NO_HIT {
            best.col = shade(best.col, normal);
        }
        best
    }

    /// Renders output rows `y_out0..` into `out` (whole rows, RGB).
    pub(super) fn render_band(&self, y_out0: usize, out: &mut [u8]) {
        let w = self.width;
        let rows = out.len() / (w * 3);
        // Sample rows of this band plus one halo row either side, needed by
        // the outline test.
        let sy_lo = (y_out0 * SS).saturating_sub(1);
        let sy_hi = ((y_out0 + rows) * SS + 1).min(self.sh);
        let sw = self.sw;
        let mut buf = Vec::with_capacity((sy_hi - sy_lo) * sw);
        for sy in sy_lo..sy_hi {
            let y = sy as f64 + 0.5;
            for sx in 0..sw {
                buf.push(self.trace(sx as f64 + 0.5, y, sx, sy));
            }
        }
        let at = |sx: usize, sy: usize| &buf[(sy - sy_lo) * sw + sx];
        let inv = 1.0 / (SS * SS) as f32;
        let lut = srgb_lut();
        for row in 0..rows {
            let py = y_out0 + row;
            for px in 0..w {
                let mut acc = [0.0f32; 3];
                let mut touched = false;
                for j in 0..SS {
                    for i in 0..SS {
                        let (sx, sy) = (px * SS + i, py * SS + j);
                        let s = at(sx, sy);
                        let mut col = s.col;
                        let mut hit = s.id != NO_HIT;
                        // Outline: a sample just behind a different, nearer
                        // primitive is darkened. This draws a thin line
                        // around every silhouette and along the crease where
                        // overlapping beads meet, so touching beads read as
                        // separate. Strength fades for beads only a few
                        // samples wide, where outlines would swamp colour.
                        let mut edge = 0.0f32;
                        let mut consider = |n: &Sample| {
                            if n.id != s.id && n.id != NO_HIT && n.z < s.z {
                                let r = self.prim_r[n.id as usize];
                                edge = edge.max(((r - 1.5) / 5.0).clamp(0.0, 1.0));
                            }
                        };
                        if sx > 0 {
                            consider(at(sx - 1, sy));
                        }
                        if sx + 1 < sw {
                            consider(at(sx + 1, sy));
                        }
                        if sy > sy_lo {
                            consider(at(sx, sy - 1));
                        }
                        if sy + 1 < sy_hi {
                            consider(at(sx, sy + 1));
                        }
                        if edge > 0.0 {
                            let k = 1.0 - 0.75 * edge;
                            col = col.map(|c| c * k);
                            hit = true;
                        }
                        let x = sx as f64 + 0.5;
                        let y = sy as f64 + 0.5;
                        for p in &self.planes {
                            hit |= composite_plane(p, x, y, s.z, &mut col);
                        }
                        touched |= hit;
                        for k in 0..3 {
                            acc[k] += col[k];
                        }
                    }
                }
                let o = (row * w + px) * 3;
                if touched {
                    for k in 0..3 {
                        out[o + k] = linear_to_srgb(acc[k] * inv, lut);
                    }
                }
                // Untouched pixels keep the exact background bytes that
                // `Image::new` wrote.
            }
        }
    }
}

/// Blends plane `p` over `col` at sample (`x`, `y`) if it lies in front of
/// the opaque depth `z_opaque`; returns whether anything was drawn.
fn composite_plane(p: &Plane, x: f64, y: f64, z_opaque: f64, col: &mut [f32; 3]) -> bool {
    let mut drew = false;
    if p.n.z.abs() > 1e-9 {
        let z = p.p.z - ((x - p.p.x) * p.n.x + (y - p.p.y) * p.n.y) / p.n.z;
        if z < z_opaque {
            let q = DVec3::new(x, y, z) - p.p;
            if q.dot(p.u).abs() <= p.h && q.dot(p.v).abs() <= p.h {
                blend_lin(col, p.fill, p.alpha);
                drew = true;
            }
        }
    }
    // Outline in screen space.
    let half_w = p.half_w;
    let mut best: Option<f64> = None;
    for k in 0..4 {
        let (a, b) = (p.corners[k], p.corners[(k + 1) % 4]);
        let (ex, ey) = (b.x - a.x, b.y - a.y);
        let l2 = ex * ex + ey * ey;
        let t = if l2 > 0.0 {
            (((x - a.x) * ex + (y - a.y) * ey) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (dx, dy) = (a.x + ex * t - x, a.y + ey * t - y);
        if dx * dx + dy * dy <= half_w * half_w {
            let z = a.z + (b.z - a.z) * t;
            // Half a sample of slack so an outline lying on a bead's
            // surface is not lost to round-off.
            if z <= z_opaque + 0.5 {
                best = Some(best.map_or(z, |bz: f64| bz.min(z)));
            }
        }
    }
    if best.is_some() {
        blend_lin(col, p.edge, p.edge_alpha);
        drew = true;
    }
    drew
}

fn blend_lin(col: &mut [f32; 3], over: [f32; 3], a: f32) {
    for k in 0..3 {
        col[k] += (over[k] - col[k]) * a;
    }
}

/// Ray (from `ro` along +z) against a capsule; returns depth and normal.
/// Follows the standard closed-form ray–capsule test (cylinder body, then
/// the hemispherical caps).
fn capsule_hit(ro: DVec3, c: &Capsule) -> Option<(f64, DVec3)> {
    let rd = DVec3::Z;
    let ba = c.b - c.a;
    let oa = ro - c.a;
    let baba = ba.dot(ba);
    let bard = ba.z;
    let baoa = ba.dot(oa);
    let rdoa = oa.z;
    let oaoa = oa.dot(oa);
    let a = baba - bard * bard;
    let sphere = |center: DVec3| -> Option<f64> {
        let oc = ro - center;
        let b = oc.z;
        let cc = oc.dot(oc) - c.r * c.r;
        let h = b * b - cc;
        (h > 0.0).then(|| -b - h.sqrt())
    };
    let t = if a <= 1e-9 * baba.max(1e-300) {
        // Seen end-on (or zero length): the near cap is all that shows.
        match (sphere(c.a), sphere(c.b)) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        }
    } else {
        let b = baba * rdoa - baoa * bard;
        let cc = baba * oaoa - baoa * baoa - c.r * c.r * baba;
        let h = b * b - a * cc;
        if h < 0.0 {
            None
        } else {
            let t = (-b - h.sqrt()) / a;
            let y = baoa + t * bard;
            if y > 0.0 && y < baba {
                Some(t)
            } else {
                sphere(if y <= 0.0 { c.a } else { c.b })
            }
        }
    }?;
    let pos = ro + rd * t;
    let pa = pos - c.a;
    let k = if baba > 0.0 {
        (pa.dot(ba) / baba).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let n = ((pa - ba * k) / c.r)
        .try_normalize()
        .unwrap_or(DVec3::NEG_Z);
    Some((pos.z, n))
}

/// Lighting in sample space (x right, y down, z away from the viewer).
/// Key light from up-left-front, a soft Blinn highlight, and a rim falloff
/// that darkens surfaces as they turn away from the viewer so each bead's
/// round silhouette reads even against a bead of the same colour.
fn shade(col: [f32; 3], n: DVec3) -> [f32; 3] {
    const AMBIENT: f64 = 0.28;
    const DIFFUSE: f64 = 0.78;
    const SPECULAR: f64 = 0.22;
    let l = DVec3::new(-0.45, -0.55, -0.70).normalize();
    let h = (l + DVec3::NEG_Z).normalize();
    let ndl = n.dot(l).max(0.0);
    let spec = n.dot(h).max(0.0).powi(40) * SPECULAR;
    let facing = (-n.z).clamp(0.0, 1.0);
    let rim = 0.62 + 0.38 * facing.sqrt();
    let k = (AMBIENT + DIFFUSE * ndl) * rim;
    col.map(|c| (c as f64 * k + spec) as f32)
}
