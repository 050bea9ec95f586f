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

//!
//! Layout: this file holds the public glyphs, options, palettes and
//! [`render`]; `camera` the view bases, `raycast` the per-sample work,
//! `image` the output buffer, PNG and bitmap font.

use glam::DVec3;
use rayon::prelude::*;

mod camera;
mod image;
mod raycast;
#[cfg(test)]
mod tests;

pub(crate) use camera::{plane_axes, screen_axes};
pub use image::Image;
pub(crate) use image::draw_text;
use image::{draw_text_halo, text_width};
use raycast::Scene;

/// Scene length units per millimetre: positions and radii are in metres.
pub const UNITS_PER_MM: f64 = 1e-3;

/// Supersamples per pixel along each axis.
pub(super) const SS: usize = 2;
/// Tile edge in samples for the screen-space primitive buckets.
pub(super) const TILE: usize = 32;
/// Output rows per parallel work item (fixed, so output does not depend on
/// how many threads run).
const BAND_ROWS: usize = 16;
/// Thinnest drawn capsule radius in samples: bonds thinner than a pixel would
/// flicker in and out between samples.
pub(super) const MIN_LINE_RADIUS: f64 = 1.5;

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
    ui_scale_for(img.width, img.height)
}

/// [`ui_scale`] of an image of this size, for overlays drawn elsewhere that
/// must match the renderer's own.
pub(crate) fn ui_scale_for(width: u32, height: u32) -> i64 {
    ((width.min(height) as f64 / 400.0).round() as i64).max(1)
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
