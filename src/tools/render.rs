//! Self-contained software renderer for DEM snapshots: spheres (beads),
//! capsules (bonds) and translucent squares (walls/plates), written to PNG.
//!
//! Design choices, and why:
//! * Orthographic camera, one analytic ray per sample: figures of granular
//!   targets are read as maps (top/side views), so perspective would only
//!   distort sizes; analytic hits keep silhouettes exact at any zoom.
//! * Scene lengths are SI metres (the simulator's unit); [`UNITS_PER_MM`]
//!   converts for the scale bar.
//! * Screen-space tiles holding depth-sorted primitive lists: each sample
//!   visits only the few primitives whose bounding square covers its tile and
//!   stops at the first one that starts behind the current best hit, so 10^5
//!   beads cost about as much as 10^2.
//! * 2×2 supersampling, shading and averaging in linear light, then sRGB
//!   encoding: edges anti-alias without dark fringes.
//! * Work is split into fixed bands of output rows; every value depends only
//!   on the inputs and the pixel position, so the bytes are identical for any
//!   rayon thread count.

use std::ffi::OsString;
use std::fs;
use std::io::{self, Write};
use std::path::Path;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use rayon::prelude::*;

/// Scene length units per millimetre: positions and radii are in metres.
pub const UNITS_PER_MM: f64 = 1e-3;

/// Supersamples per pixel along each axis.
const SS: usize = 2;
/// Tile edge in samples for the screen-space primitive buckets.
const TILE: usize = 32;
/// Output rows per parallel work item (fixed, so output does not depend on
/// how many threads run).
const BAND_ROWS: usize = 16;
/// Thinnest drawn capsule radius in samples: bonds thinner than a pixel would
/// flicker in and out between samples.
const MIN_LINE_RADIUS: f64 = 1.5;

/// A bead.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereGlyph {
    pub center: DVec3,
    pub radius: f64,
    pub color: [u8; 3],
}

/// A bond, drawn as a capsule (cylinder with rounded ends) between `a` and
/// `b`. Pass an empty slice to [`render`] to switch bonds off.
#[derive(Clone, Debug, PartialEq)]
pub struct LineGlyph {
    pub a: DVec3,
    pub b: DVec3,
    pub radius: f64,
    pub color: [u8; 3],
}

/// A wall or plate, drawn as a translucent square of side `2 * half_size`
/// centred on `point`, with an outline so it stays visible edge-on.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneGlyph {
    pub point: DVec3,
    pub normal: DVec3,
    pub half_size: f64,
    pub color: [u8; 3],
    pub alpha: f32,
}

/// Viewing direction.
#[derive(Clone, Debug, PartialEq)]
pub enum View {
    /// Look down −z; x right, y up.
    Top,
    /// Look along +y; x right, z up.
    Side,
    /// Look from (1, −1, 1) towards the origin, z up.
    Iso,
    /// Look along `dir` with `up` (made orthogonal to `dir`) pointing up.
    Custom { dir: DVec3, up: DVec3 },
}

/// Rendering options.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOpts {
    pub width: u32,
    pub height: u32,
    pub view: View,
    pub background: [u8; 3],
    /// Empty border on every side, as a fraction of the image size (clamped
    /// to 0..0.45).
    pub margin: f64,
    /// Fixed world-space box to frame (for animations, so the camera does
    /// not breathe with the scene); `None` fits all glyphs.
    pub bounds: Option<(DVec3, DVec3)>,
    /// Text drawn at the top-left, e.g. "t = 1.20 ms".
    pub label: Option<String>,
    /// Length of a scale bar at the bottom-left, in millimetres.
    pub scale_bar_mm: Option<f64>,
}

impl Default for RenderOpts {
    fn default() -> Self {
        RenderOpts {
            width: 1600,
            height: 1200,
            view: View::Top,
            background: [255, 255, 255],
            margin: 0.06,
            bounds: None,
            label: None,
            scale_bar_mm: None,
        }
    }
}

/// An 8-bit RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    /// A `width × height` image filled with `color`.
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Image {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&color);
        }
        Image { width, height, rgb }
    }

    /// The pixel at (`x`, `y`), `y` counted from the top.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Blends `color` over the pixel with opacity `a`; off-image is ignored
    /// so overlays can be clipped for free.
    fn blend(&mut self, x: i64, y: i64, color: [u8; 3], a: f32) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || a <= 0.0 {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        let a = a.min(1.0);
        for (k, &c) in color.iter().enumerate() {
            let old = self.rgb[i + k] as f32;
            self.rgb[i + k] = (old + (c as f32 - old) * a).round() as u8;
        }
    }

    fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.blend(xx, yy, color, 1.0);
            }
        }
    }

    /// Anti-aliased filled disc with an outline ring (legend swatches).
    fn disc(&mut self, cx: f64, cy: f64, r: f64, fill: [u8; 3], ring: [u8; 3], ring_w: f64) {
        let x0 = (cx - r - 1.0).floor() as i64;
        let x1 = (cx + r + 1.0).ceil() as i64;
        let y0 = (cy - r - 1.0).floor() as i64;
        let y1 = (cy + r + 1.0).ceil() as i64;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                let outer = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                let inner = (r - ring_w + 0.5 - d).clamp(0.0, 1.0) as f32;
                self.blend(x, y, ring, outer);
                self.blend(x, y, fill, inner);
            }
        }
    }

    /// PNG bytes (8-bit RGB, no metadata, so equal images give equal bytes).
    ///
    /// # Panics
    /// If `rgb.len() != width * height * 3` or a dimension is zero: such an
    /// image cannot be represented as a PNG.
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Fast (fdeflate) keeps animation export cheap; figures are mostly
        // flat colour, which it compresses well anyway.
        enc.set_compression(png::Compression::Fast);
        let mut w = enc
            .write_header()
            .expect("PNG header: image dimensions must be non-zero");
        w.write_image_data(&self.rgb)
            .expect("PNG data: rgb must hold width * height * 3 bytes");
        w.finish().expect("PNG finish into memory cannot fail");
        out
    }

    /// Writes the PNG via a temporary file in the same directory and a
    /// rename, so a viewer or a concurrent reader never sees a half-written
    /// frame.
    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let bytes = self.encode_png();
        let name = path.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "PNG path has no file name")
        })?;
        // Process id + counter: two threads or processes writing the same
        // frame must not share a temporary file.
        let mut tmp_name = OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(
            ".{}.{}.tmp",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let tmp = path.with_file_name(tmp_name);
        let result = fs::File::create(&tmp)
            .and_then(|mut f| f.write_all(&bytes))
            .and_then(|()| fs::rename(&tmp, path));
        if result.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        result
    }
}

/// Colour by bonds per particle, as in the paper's Fig. 4: ≥3 green,
/// 2 yellow, 1 orange, 0 red.
pub fn bond_count_color(n: u32) -> [u8; 3] {
    match n {
        0 => [214, 39, 40],
        1 => [245, 130, 32],
        2 => [240, 200, 30],
        _ => [44, 160, 70],
    }
}

/// Colour for a fragment label. Hues follow the golden-ratio sequence
/// (label × φ mod 1, computed exactly in 64-bit fixed point), so consecutive
/// labels land far apart on the colour wheel and a label keeps its colour
/// from frame to frame; saturation/value cycle in three steps to separate
/// labels whose hues happen to fall close. The largest remnant is a fixed
/// neutral grey so the eye goes to the debris.
pub fn fragment_color(label: u64, largest: bool) -> [u8; 3] {
    if largest {
        return [178, 178, 172];
    }
    // 2^64 / φ: multiplying by it and keeping the top 53 bits is frac(label/φ)
    // = frac(label·φ), without floating-point loss for large labels.
    let frac = (label.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
    let (s, v) = match label % 3 {
        0 => (0.72, 0.90),
        1 => (0.50, 0.98),
        _ => (0.85, 0.72),
    };
    hsv_to_rgb(frac, s, v)
}

fn hsv_to_rgb(h: f64, s: f64, v: f64) -> [u8; 3] {
    let h6 = (h.rem_euclid(1.0)) * 6.0;
    let i = (h6.floor() as i64).rem_euclid(6);
    let f = h6 - h6.floor();
    let p = v * (1.0 - s);
    let q = v * (1.0 - s * f);
    let t = v * (1.0 - s * (1.0 - f));
    let (r, g, b) = match i {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    let c = |x: f64| (x * 255.0).round().clamp(0.0, 255.0) as u8;
    [c(r), c(g), c(b)]
}

/// Draws a legend for [`bond_count_color`] in the top-right corner.
pub fn legend_bonds(img: &mut Image) {
    let s = ui_scale(img);
    let entries: [(&str, u32); 4] = [("\u{2265}3", 3), ("2", 2), ("1", 1), ("0", 0)];
    let title = "bonds";
    let pad = 4 * s;
    let sw = 8 * s; // swatch diameter
    let row_h = sw + 3 * s;
    let label_w = entries
        .iter()
        .map(|(t, _)| text_width(t, s))
        .max()
        .unwrap_or(0);
    let box_w = (pad * 2 + sw + 3 * s + label_w).max(pad * 2 + text_width(title, s));
    let box_h = pad * 2 + 7 * s + 3 * s + row_h * entries.len() as i64 - 3 * s;
    let x0 = img.width as i64 - box_w - pad;
    let y0 = pad;
    let border = [120, 120, 120];
    img.fill_rect(
        x0 - s.max(1),
        y0 - s.max(1),
        box_w + 2 * s,
        box_h + 2 * s,
        border,
    );
    img.fill_rect(x0, y0, box_w, box_h, [252, 252, 252]);
    let ink = [30, 30, 30];
    draw_text(img, x0 + pad, y0 + pad, title, s, ink);
    let mut y = y0 + pad + 7 * s + 3 * s;
    for (t, n) in entries {
        let r = sw as f64 / 2.0;
        img.disc(
            (x0 + pad) as f64 + r,
            y as f64 + r,
            r,
            bond_count_color(n),
            [60, 60, 60],
            s as f64 * 0.6,
        );
        draw_text(img, x0 + pad + sw + 3 * s, y + (sw - 7 * s) / 2, t, s, ink);
        y += row_h;
    }
}

/// Integer pixel size of overlay text: 7 px glyphs stay legible but small
/// from thumbnails up to print-size images.
fn ui_scale(img: &Image) -> i64 {
    ((img.width.min(img.height) as f64 / 400.0).round() as i64).max(1)
}

/// Renders the scene.
pub fn render(
    spheres: &[SphereGlyph],
    lines: &[LineGlyph],
    planes: &[PlaneGlyph],
    opts: &RenderOpts,
) -> Image {
    let width = opts.width.max(1);
    let height = opts.height.max(1);
    let mut img = Image::new(width, height, opts.background);
    let scene = Scene::build(
        spheres,
        lines,
        planes,
        opts,
        width as usize,
        height as usize,
    );
    if let Some(scene) = &scene {
        let row_bytes = width as usize * 3;
        img.rgb
            .par_chunks_mut(row_bytes * BAND_ROWS)
            .enumerate()
            .for_each(|(band, out)| scene.render_band(band * BAND_ROWS, out));
    }
    let ink = if luminance(opts.background) > 0.5 {
        [20, 20, 20]
    } else {
        [235, 235, 235]
    };
    let s = ui_scale(&img);
    if let (Some(mm), Some(scene)) = (opts.scale_bar_mm, &scene) {
        // Samples per unit → pixels per millimetre.
        let px = mm * UNITS_PER_MM * scene.pps / SS as f64;
        if px.is_finite() && px >= 1.0 {
            draw_scale_bar(&mut img, px, mm, s, ink, opts.background);
        }
    }
    if let Some(label) = &opts.label {
        let pad = 4 * s;
        draw_text_halo(&mut img, pad, pad, label, s, ink, opts.background);
    }
    img
}

fn luminance(c: [u8; 3]) -> f64 {
    (0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64) / 255.0
}

fn draw_scale_bar(img: &mut Image, px: f64, mm: f64, s: i64, ink: [u8; 3], bg: [u8; 3]) {
    let pad = 4 * s;
    let len = px.round() as i64;
    let thick = 2 * s;
    let x0 = pad;
    let y_bar = img.height as i64 - pad - thick;
    img.fill_rect(x0, y_bar, len, thick, ink);
    // End ticks make the exact extent readable when the bar sits on beads.
    img.fill_rect(x0, y_bar - 2 * s, s, thick + 2 * s, ink);
    img.fill_rect(x0 + len - s, y_bar - 2 * s, s, thick + 2 * s, ink);
    let text = if (mm - mm.round()).abs() < 1e-9 {
        format!("{mm:.0} mm")
    } else {
        format!("{mm} mm")
    };
    let tw = text_width(&text, s);
    let tx = (x0 + (len - tw) / 2).max(x0);
    draw_text_halo(img, tx, y_bar - 3 * s - 7 * s, &text, s, ink, bg);
}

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
// Camera

struct Basis {
    right: DVec3,
    up: DVec3,
    dir: DVec3,
}

impl View {
    fn basis(&self) -> Basis {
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

struct Scene {
    sw: usize,
    sh: usize,
    width: usize,
    /// Samples per scene unit.
    pps: f64,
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

/// Two unit vectors spanning the plane with normal `n`, derived from the
/// world axis least aligned with `n`, so an axis-aligned wall gets an
/// axis-aligned square.
fn plane_axes(n: DVec3) -> (DVec3, DVec3) {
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

impl Scene {
    fn build(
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
    fn render_band(&self, y_out0: usize, out: &mut [u8]) {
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

// ---------------------------------------------------------------------------
// Text: a built-in 5×7 bitmap font (rows top to bottom, bit 4 = left column).

/// Rows 0–6 are the cell; rows 7–8 hold descenders (g, j, p, q, y), which
/// would otherwise have to be squashed above the baseline and misread
/// (g as 9, p as P).
fn glyph(c: char) -> [u8; 9] {
    let base: [u8; 7] = match c {
        'g' => return [0x00, 0x00, 0x0F, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'j' => return [0x02, 0x00, 0x06, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'p' => return [0x00, 0x00, 0x1E, 0x11, 0x11, 0x11, 0x1E, 0x10, 0x10],
        'q' => return [0x00, 0x00, 0x0F, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x01],
        'y' => return [0x00, 0x00, 0x11, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        '\u{b5}' | '\u{3bc}' => return [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x1D, 0x10, 0x10], // µ
        '\u{2265}' => [0x08, 0x04, 0x02, 0x04, 0x08, 0x00, 0x1F],                              // ≥
        '\u{2264}' => [0x02, 0x04, 0x08, 0x04, 0x02, 0x00, 0x1F],                              // ≤
        '\u{b0}' => [0x0C, 0x12, 0x12, 0x0C, 0x00, 0x00, 0x00],                                // °
        '\u{d7}' => [0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x00],                                // ×
        ' '..='~' => FONT[c as usize - 32],
        _ => [0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F], // unknown: box
    };
    let mut g = [0u8; 9];
    g[..7].copy_from_slice(&base);
    g
}

#[rustfmt::skip]
const FONT: [[u8; 7]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04], // !
    [0x0A, 0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00], // "
    [0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A], // #
    [0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04], // $
    [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03], // %
    [0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D], // &
    [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00], // '
    [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02], // (
    [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08], // )
    [0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00], // *
    [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00], // +
    [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08], // ,
    [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00], // -
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C], // .
    [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00], // /
    [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E], // 0
    [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E], // 1
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F], // 2
    [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E], // 3
    [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02], // 4
    [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E], // 5
    [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E], // 6
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08], // 7
    [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E], // 8
    [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C], // 9
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00], // :
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x04, 0x08], // ;
    [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02], // <
    [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00], // =
    [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08], // >
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04], // ?
    [0x0E, 0x11, 0x01, 0x0D, 0x15, 0x15, 0x0E], // @
    [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11], // A
    [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E], // B
    [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E], // C
    [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C], // D
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F], // E
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10], // F
    [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F], // G
    [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11], // H
    [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E], // I
    [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C], // J
    [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11], // K
    [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F], // L
    [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11], // M
    [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11], // N
    [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], // O
    [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10], // P
    [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D], // Q
    [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11], // R
    [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E], // S
    [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04], // T
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], // U
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04], // V
    [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A], // W
    [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11], // X
    [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04], // Y
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F], // Z
    [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E], // [
    [0x00, 0x10, 0x08, 0x04, 0x02, 0x01, 0x00], // backslash
    [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E], // ]
    [0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00], // ^
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F], // _
    [0x08, 0x04, 0x02, 0x00, 0x00, 0x00, 0x00], // `
    [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F], // a
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E], // b
    [0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E], // c
    [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F], // d
    [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E], // e
    [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08], // f
    [0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E], // g
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11], // h
    [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E], // i
    [0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C], // j
    [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12], // k
    [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E], // l
    [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11], // m
    [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11], // n
    [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E], // o
    [0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10], // p
    [0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01], // q
    [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10], // r
    [0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E], // s
    [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06], // t
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D], // u
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04], // v
    [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A], // w
    [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11], // x
    [0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E], // y
    [0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F], // z
    [0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02], // {
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04], // |
    [0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08], // }
    [0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00], // ~
];

/// Width in pixels of `text` at integer scale `s` (6 px advance per char).
fn text_width(text: &str, s: i64) -> i64 {
    let n = text.chars().count() as i64;
    if n == 0 { 0 } else { (6 * n - 1) * s }
}

fn draw_text(img: &mut Image, x: i64, y: i64, text: &str, s: i64, color: [u8; 3]) {
    for (i, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        let cx = x + i as i64 * 6 * s;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    img.fill_rect(cx + col * s, y + row as i64 * s, s, s, color);
                }
            }
        }
    }
}

/// Text with a background-coloured halo, so it stays legible where it
/// overlaps beads.
fn draw_text_halo(
    img: &mut Image,
    x: i64,
    y: i64,
    text: &str,
    s: i64,
    color: [u8; 3],
    halo: [u8; 3],
) {
    for (dx, dy) in [
        (-1, 0),
        (1, 0),
        (0, -1),
        (0, 1),
        (-1, -1),
        (1, 1),
        (-1, 1),
        (1, -1),
    ] {
        draw_text(img, x + dx * s, y + dy * s, text, s, halo);
    }
    draw_text(img, x, y, text, s, color);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(w: u32, h: u32, view: View) -> RenderOpts {
        RenderOpts {
            width: w,
            height: h,
            view,
            ..RenderOpts::default()
        }
    }

    fn sphere(x: f64, y: f64, z: f64, r: f64, color: [u8; 3]) -> SphereGlyph {
        SphereGlyph {
            center: DVec3::new(x, y, z),
            radius: r,
            color,
        }
    }

    #[test]
    fn png_signature_and_ihdr() {
        let img = Image::new(37, 21, [1, 2, 3]);
        let png = img.encode_png();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&png[12..16], b"IHDR");
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 37);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 21);
        assert_eq!(png[24], 8, "bit depth");
        assert_eq!(png[25], 2, "colour type RGB");
    }

    #[test]
    fn single_sphere_top_view() {
        let red = [220, 30, 30];
        let img = render(
            &[sphere(0.0, 0.0, 0.0, 2.4e-3, red)],
            &[],
            &[],
            &opts(101, 81, View::Top),
        );
        let c = img.pixel(50, 40);
        assert!(c[0] > 120 && c[0] > 2 * c[1] && c[0] > 2 * c[2], "{c:?}");
        for (x, y) in [(0, 0), (100, 0), (0, 80), (100, 80)] {
            assert_eq!(img.pixel(x, y), [255, 255, 255]);
        }
    }

    #[test]
    fn nearer_sphere_wins_overlap() {
        let red = [220, 30, 30];
        let blue = [30, 30, 220];
        // Top view looks down −z, so larger z is nearer.
        let s = [
            sphere(-0.5, 0.0, 0.0, 1.0, blue),
            sphere(0.5, 0.0, 1.0, 1.0, red),
        ];
        for order in [[0, 1], [1, 0]] {
            let scene = [s[order[0]].clone(), s[order[1]].clone()];
            let img = render(&scene, &[], &[], &opts(120, 80, View::Top));
            // Scene spans x in [-1.5, 1.5]; x = 0 is the image centre.
            let c = img.pixel(60, 40);
            assert!(c[0] > 2 * c[2], "overlap should be red, got {c:?}");
        }
        // Seen from below (looking up +z) the blue one is nearer.
        let up = View::Custom {
            dir: DVec3::Z,
            up: DVec3::Y,
        };
        let img = render(&s, &[], &[], &opts(120, 80, up));
        let c = img.pixel(60, 40);
        assert!(
            c[2] > 2 * c[0],
            "overlap from below should be blue, got {c:?}"
        );
    }

    #[test]
    fn side_differs_from_top_for_elongated_scene() {
        let col = bond_count_color(3);
        let scene: Vec<_> = (0..6)
            .map(|i| sphere(0.0, 0.0, i as f64 * 1.8, 1.0, col))
            .collect();
        let top = render(&scene, &[], &[], &opts(64, 64, View::Top));
        let side = render(&scene, &[], &[], &opts(64, 64, View::Side));
        assert_ne!(top.rgb, side.rgb);
        // From above the column is one large disc; from the side it is a
        // narrow vertical strip, so a point left of centre differs.
        assert_ne!(top.pixel(8, 32), [255, 255, 255]);
        assert_eq!(side.pixel(8, 32), [255, 255, 255]);
    }

    #[test]
    fn empty_scene_is_background() {
        let bg = [12, 34, 56];
        let o = RenderOpts {
            background: bg,
            scale_bar_mm: Some(5.0),
            ..opts(40, 30, View::Iso)
        };
        let img = render(&[], &[], &[], &o);
        assert_eq!((img.width, img.height), (40, 30));
        assert!(img.rgb.chunks(3).all(|p| p == bg));
        // Zero size is clamped rather than producing an unencodable image.
        let img = render(&[], &[], &[], &opts(0, 0, View::Top));
        assert_eq!((img.width, img.height), (1, 1));
        assert!(!img.encode_png().is_empty());
    }

    fn busy_scene() -> (Vec<SphereGlyph>, Vec<LineGlyph>, Vec<PlaneGlyph>) {
        let mut s = Vec::new();
        let mut l = Vec::new();
        for i in 0..40u32 {
            let a = i as f64 * 0.7;
            let c = DVec3::new(a.cos() * 5.0, a.sin() * 5.0, (i % 3) as f64);
            s.push(SphereGlyph {
                center: c,
                radius: 1.0,
                color: fragment_color(i as u64, i == 0),
            });
            if i > 0 {
                l.push(LineGlyph {
                    a: s[i as usize - 1].center,
                    b: c,
                    radius: 0.2,
                    color: [90, 90, 90],
                });
            }
        }
        let p = vec![PlaneGlyph {
            point: DVec3::new(0.0, 0.0, -1.0),
            normal: DVec3::Z,
            half_size: 7.0,
            color: [80, 120, 200],
            alpha: 0.3,
        }];
        (s, l, p)
    }

    #[test]
    fn deterministic_bytes() {
        let (s, l, p) = busy_scene();
        let o = RenderOpts {
            label: Some("t = 1.20 ms".into()),
            scale_bar_mm: Some(2000.0),
            ..opts(160, 120, View::Iso)
        };
        let a = render(&s, &l, &p, &o).encode_png();
        let b = render(&s, &l, &p, &o).encode_png();
        assert_eq!(a, b);
        // Thread count must not matter either.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let c = pool.install(|| render(&s, &l, &p, &o).encode_png());
        assert_eq!(a, c);
    }

    #[test]
    fn edge_on_plane_still_visible() {
        let plate = PlaneGlyph {
            point: DVec3::ZERO,
            normal: DVec3::Z,
            half_size: 1.0,
            color: [0, 0, 200],
            alpha: 0.3,
        };
        let o = RenderOpts {
            bounds: Some((DVec3::splat(-1.5), DVec3::splat(1.5))),
            ..opts(60, 60, View::Side)
        };
        let img = render(&[], &[], &[plate], &o);
        assert_ne!(img.pixel(30, 30), [255, 255, 255]);
        assert_eq!(img.pixel(30, 10), [255, 255, 255]);
    }

    #[test]
    fn bond_line_drawn_between_spheres() {
        let s = [
            sphere(-3.0, 0.0, 0.0, 1.0, [200, 0, 0]),
            sphere(3.0, 0.0, 0.0, 1.0, [200, 0, 0]),
        ];
        let l = [LineGlyph {
            a: s[0].center,
            b: s[1].center,
            radius: 0.2,
            color: [0, 160, 0],
        }];
        let o = opts(100, 40, View::Top);
        let img = render(&s, &l, &[], &o);
        let c = img.pixel(50, 20);
        assert!(c[1] > c[0] && c[1] > c[2], "{c:?}");
        let img = render(&s, &[], &[], &o);
        assert_eq!(img.pixel(50, 20), [255, 255, 255]);
    }

    #[test]
    fn palettes() {
        assert_eq!(bond_count_color(7), bond_count_color(3));
        let all: Vec<_> = (0..4).map(bond_count_color).collect();
        for i in 0..4 {
            for j in i + 1..4 {
                assert_ne!(all[i], all[j]);
            }
        }
        assert_eq!(fragment_color(5, false), fragment_color(5, false));
        assert_ne!(fragment_color(1, false), fragment_color(2, false));
        assert_eq!(fragment_color(1, true), fragment_color(99, true));
    }

    #[test]
    fn legend_and_label_draw_ink() {
        let mut img = Image::new(400, 300, [255, 255, 255]);
        legend_bonds(&mut img);
        let green = bond_count_color(3);
        assert!(img.rgb.chunks(3).any(|p| p == green));
        let o = RenderOpts {
            label: Some("t = 1.20 ms".into()),
            ..opts(200, 100, View::Top)
        };
        let img = render(&[], &[], &[], &o);
        assert!(img.rgb.chunks(3).any(|p| p[0] < 100));
    }

    #[test]
    fn write_png_roundtrip_file() {
        let dir = std::env::temp_dir().join(format!("sinter_render_{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("frame.png");
        let img = Image::new(8, 4, [9, 9, 9]);
        img.write_png(&path).unwrap();
        assert_eq!(fs::read(&path).unwrap(), img.encode_png());
        // No temporary file left behind.
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }
}
