//! The figure around the rendered scene: the time label's text, the scale
//! bar's length, the legend boxes in their own column to the right, and the
//! image size fitted to the scene's shape. Legends are drawn in the
//! renderer's own bitmap font at the scale it uses for the label, so both
//! match.

use glam::DVec3;

use super::RenderArgs;
use super::files::FrameRef;
use super::glyphs::{BACKGROUND, FrameGlyphs, LegendSpec, MARGIN, PROJECTILE, screen_extent};
use crate::tools::render::{self, Image, PlaneGlyph, RenderOpts, UNITS_PER_MM};

/// The largest 1, 2 or 5 × 10^k not above `x`.
pub(super) fn nice_floor(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let f = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    f * p
}

/// A time with a unit that keeps 3–4 significant digits.
pub(super) fn fmt_time(t: f64) -> String {
    let a = t.abs();
    let (v, unit) = if a == 0.0 {
        return "0 s".to_string();
    } else if a < 1e-3 {
        (t * 1e6, "\u{b5}s")
    } else if a < 1.0 {
        (t * 1e3, "ms")
    } else {
        (t, "s")
    };
    let digits = if v.abs() >= 100.0 {
        1
    } else if v.abs() >= 10.0 {
        2
    } else {
        3
    };
    format!("{v:.digits$} {unit}")
}

/// Time and step, or what is known of them: a figure's caption says
/// when, the file name says which snapshot.
fn label_text(frame: &FrameRef) -> String {
    match (frame.time, frame.step, frame.index) {
        (Some(t), Some(st), _) => format!("t = {}, step {st}", fmt_time(t)),
        (None, Some(st), _) => format!("step {st}"),
        (Some(t), None, _) => format!("t = {}", fmt_time(t)),
        (None, None, Some(k)) => format!("snapshot {k}"),
        (None, None, None) => "final state".to_string(),
    }
}

// ---------------------------------------------------------------------------
// Legends, in the renderer's bitmap font at the scale it uses for the label.

/// Ink of the legend text: what the renderer uses on a light background.
const INK: [u8; 3] = [20, 20, 20];

/// A rectangle of pixels with a mask of those to paste.
struct Patch {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    mask: Vec<bool>,
}

impl Patch {
    /// The box of `img` around every pixel that differs from `bg`.
    fn lift(img: &Image, bg: [u8; 3]) -> Option<Patch> {
        let (w, h) = (img.width as usize, img.height as usize);
        let inked = |x: usize, y: usize| img.rgb[(y * w + x) * 3..][..3] != bg;
        let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
        for y in 0..h {
            for x in 0..w {
                if inked(x, y) {
                    (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                }
            }
        }
        (x0 <= x1).then(|| {
            let (pw, ph) = (x1 + 1 - x0, y1 + 1 - y0);
            let mut rgb = Vec::with_capacity(pw * ph * 3);
            let mut mask = Vec::with_capacity(pw * ph);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let px = &img.rgb[(y * w + x) * 3..][..3];
                    rgb.extend_from_slice(px);
                    mask.push(px != bg);
                }
            }
            Patch {
                w: pw,
                h: ph,
                rgb,
                mask,
            }
        })
    }

    /// Every pixel pasted (boxes that carry their own background).
    fn opaque(img: Image) -> Patch {
        let n = img.width as usize * img.height as usize;
        Patch {
            w: img.width as usize,
            h: img.height as usize,
            rgb: img.rgb,
            mask: vec![true; n],
        }
    }

    fn paste(&self, dst: &mut Image, x: i64, y: i64) {
        let (dw, dh) = (dst.width as i64, dst.height as i64);
        for py in 0..self.h {
            for px in 0..self.w {
                let (tx, ty) = (x + px as i64, y + py as i64);
                if !self.mask[py * self.w + px] || tx < 0 || ty < 0 || tx >= dw || ty >= dh {
                    continue;
                }
                let d = (ty as usize * dw as usize + tx as usize) * 3;
                let s = (py * self.w + px) * 3;
                dst.rgb[d..d + 3].copy_from_slice(&self.rgb[s..s + 3]);
            }
        }
    }
}

/// Anti-aliased disc with a ring, as the renderer's legend draws its
/// swatches, but blended in f64 where `Image::disc` blends in f32: kept so
/// the swatches' pixels stay exactly what they have always been.
fn disc(img: &mut Image, cx: f64, cy: f64, r: f64, fill: [u8; 3], ring: [u8; 3], ring_w: f64) {
    let (w, h) = (img.width as i64, img.height as i64);
    let (x0, x1) = ((cx - r - 1.0).floor() as i64, (cx + r + 1.0).ceil() as i64);
    let (y0, y1) = ((cy - r - 1.0).floor() as i64, (cy + r + 1.0).ceil() as i64);
    for y in y0.max(0)..=y1.min(h - 1) {
        for x in x0.max(0)..=x1.min(w - 1) {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            let outer = (r + 0.5 - d).clamp(0.0, 1.0);
            let inner = (r - ring_w + 0.5 - d).clamp(0.0, 1.0);
            let i = (y as usize * w as usize + x as usize) * 3;
            for (c, a) in [(ring, outer), (fill, inner)] {
                for (dst, &src) in img.rgb[i..i + 3].iter_mut().zip(&c) {
                    let old = *dst as f64;
                    *dst = (old + (src as f64 - old) * a).round() as u8;
                }
            }
        }
    }
}

/// Legend box in the style of `render::legend_bonds`: grey frame, title,
/// one swatch and label per row.
fn legend_box(s: i64, title: Option<&str>, entries: &[([u8; 3], String)]) -> Patch {
    let (pad, sw) = (4 * s, 8 * s);
    let row_h = sw + 3 * s;
    let tw = |t: &str| (6 * t.chars().count() as i64 - 1) * s;
    let label_w = entries.iter().map(|e| tw(&e.1)).max().unwrap_or(0);
    let title_h = if title.is_some() { 10 * s } else { 0 };
    let box_w = (pad * 2 + sw + 3 * s + label_w).max(pad * 2 + title.map_or(0, tw));
    let box_h = pad * 2 + title_h + row_h * entries.len() as i64 - 3 * s;
    let b = s.max(1);
    let mut img = Image::new((box_w + 2 * b) as u32, (box_h + 2 * b) as u32, [120; 3]);
    img.fill_rect(b, b, box_w, box_h, [252; 3]);
    if let Some(t) = title {
        render::draw_text(&mut img, b + pad, b + pad, t, s, INK);
    }
    let mut y = b + pad + title_h;
    for (color, text) in entries {
        let r = sw as f64 / 2.0;
        disc(
            &mut img,
            (b + pad) as f64 + r,
            y as f64 + r,
            r,
            *color,
            [60; 3],
            s as f64 * 0.6,
        );
        render::draw_text(
            &mut img,
            b + pad + sw + 3 * s,
            y + (sw - 7 * s) / 2,
            text,
            s,
            INK,
        );
        y += row_h;
    }
    Patch::opaque(img)
}

/// The legend column's boxes, top to bottom, for a scene image of `dims`
/// (which sets the text scale).
fn legend_patches(dims: (u32, u32), g: &FrameGlyphs) -> Vec<Patch> {
    let s = render::ui_scale_for(dims.0, dims.1);
    let mut out = Vec::new();
    match &g.legend {
        LegendSpec::Bonds => {
            let mut img = Image::new(dims.0, dims.1, BACKGROUND);
            render::legend_bonds(&mut img);
            out.extend(Patch::lift(&img, BACKGROUND));
        }
        LegendSpec::Entries { title, entries } => {
            out.push(legend_box(s, Some(title), entries));
        }
    }
    if g.projectiles {
        out.push(legend_box(
            s,
            None,
            &[(PROJECTILE, "projectile".to_string())],
        ));
    }
    out
}

/// Image size and the scene's share of its width, given the legend boxes.
#[derive(Clone, Copy)]
pub(super) struct Layout {
    width: u32,
    height: u32,
    scene_width: u32,
    pad: i64,
}

/// Fit the layout: the scene on the left at the requested width minus the
/// legend column, its height following the scene's shape unless given.
/// The legend's text scale depends on the image size and the size on the
/// legend, so the legend is measured once at a first guess and once at the
/// result; one correction is enough because the scale moves in whole steps
/// of 400 px.
fn layout(
    args: &RenderArgs,
    extent: (f64, f64),
    legend: &mut dyn FnMut((u32, u32)) -> (i64, i64),
) -> Layout {
    let w = args.width;
    let aspect = extent.1 / extent.0;
    let fit_h = |sw: u32| -> u32 {
        args.height.unwrap_or_else(|| {
            let h = (sw as f64 * aspect).round();
            // Not flatter than 2:1: the renderer sizes its text by the
            // shorter side, and a wide strip would get unreadably small text.
            h.clamp(w as f64 * 0.5, w as f64 * 2.0).max(16.0) as u32
        })
    };
    let guess = (w, fit_h((w as f64 * 0.88) as u32));
    let (col, _) = legend(guess);
    let scene_w = (w as i64 - col).max(16) as u32;
    let h = fit_h(scene_w);
    let (col, pad) = legend((scene_w, h));
    Layout {
        width: w,
        height: h,
        scene_width: (w as i64 - col).max(16) as u32,
        pad,
    }
}

/// The whole figure for one frame; one per run of frames.
pub(super) struct Figure<'a> {
    args: &'a RenderArgs,
    bounds: (DVec3, DVec3),
    extent: (f64, f64),
    /// Used for every frame when set (animations).
    pub(super) fixed: Option<Layout>,
}

impl Figure<'_> {
    pub(super) fn new(args: &RenderArgs, bounds: (DVec3, DVec3)) -> Figure<'_> {
        Figure {
            args,
            bounds,
            extent: screen_extent(bounds, args.view),
            fixed: None,
        }
    }

    pub(super) fn layout(&self, g: &FrameGlyphs) -> Layout {
        let mut legend_size = |dims: (u32, u32)| {
            let s = render::ui_scale_for(dims.0, dims.1);
            let patches = legend_patches(dims, g);
            let w = patches.iter().map(|p| p.w as i64).max().unwrap_or(0);
            (w + 8 * s, 4 * s)
        };
        layout(self.args, self.extent, &mut legend_size)
    }

    pub(super) fn draw(&self, frame: &FrameRef, g: &FrameGlyphs, walls: &[PlaneGlyph]) -> Image {
        let lay = match self.fixed {
            Some(l) => l,
            None => self.layout(g),
        };
        let patches = legend_patches((lay.scene_width, lay.height), g);

        let (sw, h) = (lay.scene_width, lay.height);
        // Pixels per metre as the renderer will fit the bounds.
        let pps = (sw as f64 * (1.0 - 2.0 * MARGIN) / self.extent.0)
            .min(h as f64 * (1.0 - 2.0 * MARGIN) / self.extent.1);
        let bar_mm = nice_floor(0.2 * sw as f64 / pps / UNITS_PER_MM);
        let opts = RenderOpts {
            width: sw,
            height: h,
            view: self.args.view.view(),
            background: BACKGROUND,
            margin: MARGIN,
            bounds: Some(self.bounds),
            label: Some(label_text(frame)),
            scale_bar_mm: Some(bar_mm),
        };
        let scene = render::render(&g.spheres, &g.lines, walls, &opts);
        let mut canvas = Image::new(lay.width, h, BACKGROUND);
        let (cw, scw) = (lay.width as usize * 3, sw as usize * 3);
        for y in 0..h as usize {
            canvas.rgb[y * cw..y * cw + scw].copy_from_slice(&scene.rgb[y * scw..(y + 1) * scw]);
        }
        let mut y = lay.pad;
        for p in &patches {
            p.paste(&mut canvas, lay.width as i64 - lay.pad - p.w as i64, y);
            y += p.h as i64 + lay.pad;
        }
        canvas
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers_and_times() {
        assert_eq!(nice_floor(7.3), 5.0);
        assert_eq!(nice_floor(2.0), 2.0);
        assert_eq!(nice_floor(0.019), 0.01);
        assert_eq!(nice_floor(45.0), 20.0);
        assert_eq!(fmt_time(0.0), "0 s");
        assert_eq!(fmt_time(1.2e-3), "1.200 ms");
        assert_eq!(fmt_time(5e-4), "500.0 \u{b5}s");
        assert_eq!(fmt_time(12.5), "12.50 s");
    }

    /// Legend text must be the renderer's label, pixel for pixel: same
    /// font, same scale for the image size, same ink.
    #[test]
    fn legend_text_is_the_renderers_label() {
        let (w, h) = (1600, 1200);
        let bg = [252; 3];
        let label = render::render(
            &[],
            &[],
            &[],
            &RenderOpts {
                width: w,
                height: h,
                background: bg,
                label: Some("t = 1.2 ms, µ ≥ 3".into()),
                ..RenderOpts::default()
            },
        );
        let s = render::ui_scale_for(w, h);
        assert_eq!(s, 3);
        let mut ours = Image::new(w, h, bg);
        render::draw_text(&mut ours, 4 * s, 4 * s, "t = 1.2 ms, µ ≥ 3", s, INK);
        assert!(ours.rgb.chunks(3).any(|p| p == INK));
        assert_eq!(ours, label);
    }
}
