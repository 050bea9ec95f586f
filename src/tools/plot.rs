//! Publication-style line/scatter plots written as PNG (1200×800) and SVG.
//!
//! Two entry points:
//! - [`plot_cumulative`]: simulated vs experimental cumulative fragment-mass
//!   distributions, styled after Fig. 6 of Schwartz, Michel & Richardson
//!   (2013);
//! - [`plot_xy`]: general x–y series (lines, points, steps, error bars) on
//!   linear or logarithmic axes, for force–displacement curves, strength vs
//!   plate speed, error vs cost and the like.
//!
//! Text is rendered with an embedded DejaVu Sans through `ab_glyph`, so the
//! output does not depend on which fonts (or fontconfig) the machine has.
//! Each file is produced under a temporary sibling name and renamed into
//! place, so a crash or a concurrent reader never sees a half-written figure.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged, ValueFormatter};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use thiserror::Error;

use crate::analysis::fidelity::{FractionError, cumulative_steps};

/// Pixel size of every figure (the SVG uses the same nominal size).
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

const FONT_FAMILY: &str = "sans-serif";
const FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/DejaVuSans.ttf"
));

const TITLE_PX: u32 = 36;
const DESC_PX: u32 = 30;
const TICK_PX: u32 = 26;
const LEGEND_PX: u32 = 26;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// Straight segments joining the points in the given order.
    #[default]
    Line,
    /// Markers only.
    Points,
    /// Segments and markers.
    LinePoints,
    /// Right-continuous staircase: each point's y holds until the next x.
    Step,
}

/// One named data series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// Data points `(x, y)`. Non-finite points, and on a log axis
    /// non-positive ones, are skipped.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Optional symmetric y error (± half-width) per point.
    pub y_err: Option<Vec<f64>>,
    /// Optional RGB colour; by default a colour is taken from a fixed palette
    /// by series position.
    pub color: Option<(u8, u8, u8)>,
}

impl Series {
    /// A series with no error bars and a palette colour.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            y_err: None,
            color: None,
        }
    }

    /// Adds symmetric y error bars, one per point.
    pub fn with_y_err(mut self, y_err: Vec<f64>) -> Self {
        self.y_err = Some(y_err);
        self
    }

    /// Sets the colour.
    pub fn with_color(mut self, rgb: (u8, u8, u8)) -> Self {
        self.color = Some(rgb);
        self
    }
}

/// Axis scaling and limits. A `None` range is chosen from the data with a
/// small margin (on a log axis it is widened to include at least one power of
/// ten, so the axis always has labelled ticks).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisOpts {
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Fixed x limits `(min, max)`.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y limits `(min, max)`.
    pub y_range: Option<(f64, f64)>,
}

/// Why a figure could not be produced.
#[derive(Debug, Error)]
pub enum PlotError {
    /// No series has a drawable point.
    #[error("nothing to plot: no series has a finite point that fits the axes")]
    NothingToPlot,
    /// A fixed axis range that cannot be drawn.
    #[error("invalid {axis} range ({min}, {max}): {reason}")]
    InvalidRange {
        /// "x" or "y".
        axis: &'static str,
        /// Lower limit given.
        min: f64,
        /// Upper limit given.
        max: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// `y_err` does not have one entry per point.
    #[error("series `{series}` has {points} points but {errors} error-bar values")]
    ErrorBarLength {
        /// Series label.
        series: String,
        /// Number of points.
        points: usize,
        /// Number of error values.
        errors: usize,
    },
    /// A negative or non-finite error-bar half-width.
    #[error("series `{series}` error bar #{index} is {value} (must be finite and ≥ 0)")]
    InvalidErrorBar {
        /// Series label.
        series: String,
        /// Point index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Mass fractions that cannot form a cumulative distribution.
    #[error(transparent)]
    Fractions(#[from] FractionError),
    /// The embedded font could not be loaded.
    #[error("embedded font could not be parsed")]
    Font,
    /// The plotting library failed while drawing.
    #[error("{path}: drawing failed: {message}")]
    Render {
        /// Output file.
        path: PathBuf,
        /// Error text from the backend.
        message: String,
    },
    /// Writing or renaming the output failed.
    #[error("{path}: {source}")]
    Io {
        /// Output file.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Plots simulated and experimental cumulative mass distributions
/// G(m) = Σ_{g_i ≤ m} g_i on 0 ≤ m, G ≤ 1, writing `stem.png` and `stem.svg`.
/// `a_value`, the fidelity parameter, is shown in the title when given.
/// An empty list draws nothing for that side; both empty is
/// [`PlotError::NothingToPlot`].
pub fn plot_cumulative(
    stem: &Path,
    title: &str,
    sim: &[f64],
    exp: &[f64],
    sim_label: &str,
    exp_label: &str,
    a_value: Option<f64>,
) -> Result<(), PlotError> {
    let exp_steps = cumulative_steps(exp)?;
    let sim_steps = cumulative_steps(sim)?;
    if exp_steps.is_empty() && sim_steps.is_empty() {
        return Err(PlotError::NothingToPlot);
    }

    let mut draws = Vec::new();
    // The experiment goes first so the simulation's big circles sit on top.
    if !exp_steps.is_empty() {
        draws.push(Draw {
            label: exp_label.to_string(),
            color: RGBColor(200, 30, 30),
            line: Some(LineKind {
                width: 3,
                dashed: true,
            }),
            marker: Some(MarkerKind {
                shape: Marker::Square,
                size: 5,
                filled: true,
            }),
            path: cumulative_path(&exp_steps),
            markers: exp_steps.clone(),
            error_bars: Vec::new(),
        });
    }
    if !sim_steps.is_empty() {
        draws.push(Draw {
            label: sim_label.to_string(),
            color: RGBColor(230, 150, 0),
            line: Some(LineKind {
                width: 3,
                dashed: false,
            }),
            marker: Some(MarkerKind {
                shape: Marker::Circle,
                size: 11,
                filled: false,
            }),
            path: cumulative_path(&sim_steps),
            markers: sim_steps.clone(),
            error_bars: Vec::new(),
        });
    }

    let title = match a_value {
        Some(a) => format!("{title}  (A = {})", format_sig(a, 3)),
        None => title.to_string(),
    };
    let mut figure = Figure {
        title,
        x_label: "fragment mass fraction m (of target mass)".to_string(),
        y_label: "cumulative mass fraction G(m)".to_string(),
        // A touch beyond [0, 1] so markers at 0 and 1 are not cut in half.
        x: AxisSpec {
            lo: -0.02,
            hi: 1.02,
            log: false,
        },
        y: AxisSpec {
            lo: -0.02,
            hi: 1.04,
            log: false,
        },
        draws,
        legend: Corner::UpperLeft,
    };
    figure.legend = pick_legend_corner(&figure);
    write_figure(stem, &figure)
}

/// Plots general x–y series, writing `stem.png` and `stem.svg`.
///
/// Series with no drawable point are left out; if none remain the result is
/// [`PlotError::NothingToPlot`]. A single point is fine: the axis range is
/// padded around it.
pub fn plot_xy(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    opts: &AxisOpts,
) -> Result<(), PlotError> {
    let x_fixed = check_range("x", opts.x_range, opts.log_x)?;
    let y_fixed = check_range("y", opts.y_range, opts.log_y)?;

    let drawable = |x: f64, y: f64| {
        x.is_finite() && y.is_finite() && (!opts.log_x || x > 0.0) && (!opts.log_y || y > 0.0)
    };

    let mut draws = Vec::new();
    let mut style_index = 0;
    for s in series {
        let errs = match &s.y_err {
            Some(e) if e.len() != s.points.len() => {
                return Err(PlotError::ErrorBarLength {
                    series: s.label.clone(),
                    points: s.points.len(),
                    errors: e.len(),
                });
            }
            Some(e) => e.clone(),
            None => vec![0.0; s.points.len()],
        };
        if let Some((index, &value)) = errs
            .iter()
            .enumerate()
            .find(|(_, e)| !(e.is_finite() && **e >= 0.0))
        {
            return Err(PlotError::InvalidErrorBar {
                series: s.label.clone(),
                index,
                value,
            });
        }

        let kept: Vec<((f64, f64), f64)> = s
            .points
            .iter()
            .zip(&errs)
            .filter(|((x, y), _)| drawable(*x, *y))
            .map(|(&p, &e)| (p, e))
            .collect();
        if kept.is_empty() {
            continue;
        }
        let points: Vec<(f64, f64)> = kept.iter().map(|&(p, _)| p).collect();
        let error_bars = if s.y_err.is_some() {
            kept.iter()
                .filter(|&&(_, e)| e > 0.0)
                .map(|&((x, y), e)| (x, y - e, y + e))
                .collect()
        } else {
            Vec::new()
        };

        let color = match s.color {
            Some((r, g, b)) => RGBColor(r, g, b),
            None => PALETTE[style_index % PALETTE.len()],
        };
        let marker = MarkerKind {
            shape: MARKERS[style_index % MARKERS.len()],
            size: 7,
            filled: true,
        };
        style_index += 1;

        let line = Some(LineKind {
            width: 3,
            dashed: false,
        });
        let (line, marker, path, markers) = match s.style {
            Style::Line => (line, None, points, Vec::new()),
            Style::Points => (None, Some(marker), Vec::new(), points),
            Style::LinePoints => (line, Some(marker), points.clone(), points),
            Style::Step => (line, None, step_path(&points), Vec::new()),
        };
        draws.push(Draw {
            label: s.label.clone(),
            color,
            line,
            marker,
            path,
            markers,
            error_bars,
        });
    }
    if draws.is_empty() {
        return Err(PlotError::NothingToPlot);
    }

    let xs = draws
        .iter()
        .flat_map(|d| d.path.iter().chain(&d.markers).map(|p| p.0));
    let ys = draws.iter().flat_map(|d| {
        let bars = d.error_bars.iter().flat_map(|&(_, lo, hi)| [lo, hi]);
        d.path
            .iter()
            .chain(&d.markers)
            .map(|p| p.1)
            .chain(bars)
            // A lower error-bar end at or below zero cannot set a log range.
            .filter(|&v| !opts.log_y || v > 0.0)
    });
    let (x_lo, x_hi) = match x_fixed {
        Some(r) => r,
        None => auto_range(xs, opts.log_x).ok_or(PlotError::NothingToPlot)?,
    };
    let (y_lo, y_hi) = match y_fixed {
        Some(r) => r,
        None => auto_range(ys, opts.log_y).ok_or(PlotError::NothingToPlot)?,
    };

    let mut figure = Figure {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        x: AxisSpec {
            lo: x_lo,
            hi: x_hi,
            log: opts.log_x,
        },
        y: AxisSpec {
            lo: y_lo,
            hi: y_hi,
            log: opts.log_y,
        },
        draws,
        legend: Corner::UpperRight,
    };
    figure.legend = pick_legend_corner(&figure);
    write_figure(stem, &figure)
}

// ---------------------------------------------------------------------------
// Figure description, independent of backend and axis type.

/// Colour-blind-friendly defaults (Okabe–Ito, most distinct first).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
    RGBColor(120, 120, 120),
];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

const MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
];

#[derive(Debug, Clone, Copy)]
struct LineKind {
    width: u32,
    dashed: bool,
}

#[derive(Debug, Clone, Copy)]
struct MarkerKind {
    shape: Marker,
    /// Radius in pixels.
    size: i32,
    filled: bool,
}

struct Draw {
    label: String,
    color: RGBColor,
    line: Option<LineKind>,
    marker: Option<MarkerKind>,
    /// Polyline vertices (already expanded for steps).
    path: Vec<(f64, f64)>,
    markers: Vec<(f64, f64)>,
    /// `(x, y_low, y_high)`.
    error_bars: Vec<(f64, f64, f64)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

fn legend_position(corner: Corner) -> SeriesLabelPosition {
    match corner {
        Corner::UpperRight => SeriesLabelPosition::UpperRight,
        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        Corner::LowerRight => SeriesLabelPosition::LowerRight,
        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
    }
}

#[derive(Debug, Clone, Copy)]
struct AxisSpec {
    lo: f64,
    hi: f64,
    log: bool,
}

impl AxisSpec {
    /// Coordinate in which the axis is linear.
    fn scaled(self, v: f64) -> f64 {
        if self.log { v.log10() } else { v }
    }

    fn unscaled(self, v: f64) -> f64 {
        if self.log { 10f64.powf(v) } else { v }
    }

    /// Inside the axis range, with a hair of slack for rounding.
    fn contains(self, v: f64) -> bool {
        let (a, b) = (self.scaled(self.lo), self.scaled(self.hi));
        let slack = 1e-9 * (b - a);
        let t = self.scaled(v);
        t >= a - slack && t <= b + slack
    }
}

/// Cuts a polyline to the chart rectangle (in the axes' linear coordinates,
/// so a log axis clips correctly), returning the visible runs.
fn clip_polyline(path: &[(f64, f64)], x: AxisSpec, y: AxisSpec) -> Vec<Vec<(f64, f64)>> {
    let bounds = [
        (x.scaled(x.lo), x.scaled(x.hi)),
        (y.scaled(y.lo), y.scaled(y.hi)),
    ];
    let lin: Vec<[f64; 2]> = path
        .iter()
        .map(|&(px, py)| [x.scaled(px), y.scaled(py)])
        .collect();
    let back = |p: [f64; 2]| (x.unscaled(p[0]), y.unscaled(p[1]));

    let mut pieces = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for w in lin.windows(2) {
        let (p, q) = (w[0], w[1]);
        let Some((t0, t1)) = clip_segment(p, q, bounds) else {
            if current.len() > 1 {
                pieces.push(std::mem::take(&mut current));
            }
            current.clear();
            continue;
        };
        let at = |t: f64| [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
        if t0 > 0.0 || current.is_empty() {
            // Entering from outside starts a new run.
            if current.len() > 1 {
                pieces.push(std::mem::take(&mut current));
            }
            current.clear();
            current.push(back(at(t0)));
        }
        current.push(back(at(t1)));
        if t1 < 1.0 {
            pieces.push(std::mem::take(&mut current));
        }
    }
    if current.len() > 1 {
        pieces.push(current);
    }
    pieces
}

/// Liang–Barsky: the parameter interval of segment p→q inside `bounds`.
fn clip_segment(p: [f64; 2], q: [f64; 2], bounds: [(f64, f64); 2]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for axis in 0..2 {
        let d = q[axis] - p[axis];
        let (lo, hi) = bounds[axis];
        for (num, den) in [(p[axis] - lo, -d), (hi - p[axis], d)] {
            if den == 0.0 {
                if num < 0.0 {
                    return None;
                }
            } else {
                let t = num / den;
                if den < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

struct Figure {
    title: String,
    x_label: String,
    y_label: String,
    x: AxisSpec,
    y: AxisSpec,
    draws: Vec<Draw>,
    legend: Corner,
}

/// Staircase through the jumps `(m_k, G_k)` from G = 0 at m = 0 to m = 1.
fn cumulative_path(steps: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut path = vec![(0.0, 0.0)];
    let mut level = 0.0;
    for &(m, g) in steps {
        path.push((m, level));
        path.push((m, g));
        level = g;
    }
    path.push((1.0, level));
    path
}

/// Right-continuous staircase through the points in their given order.
fn step_path(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut path = Vec::with_capacity(2 * points.len());
    for (k, &(x, y)) in points.iter().enumerate() {
        if k > 0 {
            path.push((x, points[k - 1].1));
        }
        path.push((x, y));
    }
    path
}

fn check_range(
    axis: &'static str,
    range: Option<(f64, f64)>,
    log: bool,
) -> Result<Option<(f64, f64)>, PlotError> {
    let Some((min, max)) = range else {
        return Ok(None);
    };
    let reason = if !(min.is_finite() && max.is_finite()) {
        "limits must be finite"
    } else if min >= max {
        "min must be below max"
    } else if log && min <= 0.0 {
        "a log axis needs positive limits"
    } else {
        return Ok(Some((min, max)));
    };
    Err(PlotError::InvalidRange {
        axis,
        min,
        max,
        reason,
    })
}

/// Data range plus a 5 % margin; a degenerate (single-value) range is opened
/// up around the value. Log ranges get the margin in decades and are widened
/// to whole decades if they would otherwise contain no power of ten (the log
/// axis labels only decades and their multiples).
fn auto_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        let v = if log { v.log10() } else { v };
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if log {
        0.5
    } else if lo != 0.0 {
        0.1 * lo.abs()
    } else {
        1.0
    };
    let (mut lo, mut hi) = (lo - pad, hi + pad);
    if log {
        if hi.floor() < lo.ceil() {
            lo = lo.floor();
            hi = hi.ceil();
        }
        Some((10f64.powf(lo), 10f64.powf(hi)))
    } else {
        Some((lo, hi))
    }
}

/// Puts the legend in the corner that the data crosses least, so it hides
/// as little as possible.
fn pick_legend_corner(fig: &Figure) -> Corner {
    let norm = |v: f64, a: AxisSpec| {
        if a.log {
            (v.log10() - a.lo.log10()) / (a.hi.log10() - a.lo.log10())
        } else {
            (v - a.lo) / (a.hi - a.lo)
        }
    };
    let mut samples = Vec::new();
    for d in &fig.draws {
        for w in d.path.windows(2) {
            // Sample along segments so long lines count, not just vertices.
            let (a, b) = (w[0], w[1]);
            let (ax, ay, bx, by) = (
                norm(a.0, fig.x),
                norm(a.1, fig.y),
                norm(b.0, fig.x),
                norm(b.1, fig.y),
            );
            for k in 0..=16 {
                let t = f64::from(k) / 16.0;
                samples.push((ax + t * (bx - ax), ay + t * (by - ay)));
            }
        }
        for &(x, y) in &d.markers {
            samples.push((norm(x, fig.x), norm(y, fig.y)));
        }
    }
    let corners = [
        (Corner::UpperRight, 0.55, 1.0, 0.65, 1.0),
        (Corner::UpperLeft, 0.0, 0.45, 0.65, 1.0),
        (Corner::LowerRight, 0.55, 1.0, 0.0, 0.35),
        (Corner::LowerLeft, 0.0, 0.45, 0.0, 0.35),
    ];
    let mut best = (usize::MAX, Corner::UpperRight);
    for (pos, x0, x1, y0, y1) in corners {
        let hits = samples
            .iter()
            .filter(|(x, y)| (x0..=x1).contains(x) && (y0..=y1).contains(y))
            .count();
        if hits < best.0 {
            best = (hits, pos);
        }
    }
    best.1
}

/// Compact tick label: up to 6 significant digits, no float noise, and
/// exponent notation for very large or small magnitudes.
fn format_tick(v: f64, zero_below: f64) -> String {
    if v.abs() < zero_below || v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        format_sig(v, 6)
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => {
                let mantissa = trim_zeros(mantissa);
                format!("{mantissa}e{exp}")
            }
            None => s,
        }
    }
}

/// Fixed-point rendering of `v` with `sig` significant digits, trailing
/// zeros removed.
fn format_sig(v: f64, sig: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - magnitude).clamp(0, 17) as usize;
    trim_zeros(&format!("{v:.decimals$}")).to_string()
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// Log-axis tick label: with three or more decades visible only decades are
/// ticked (see [`log_ticks`]) and shown as 10ⁿ; narrower axes carry 1-2-5
/// multiples, shown as plain numbers.
fn format_log_tick(v: f64, decades_visible: usize) -> String {
    if decades_visible >= 3 && v > 0.0 {
        let k = v.log10().round();
        if (v / 10f64.powf(k) - 1.0).abs() < 1e-9 {
            return format!("10{}", superscript(k as i64));
        }
    }
    format_tick(v, 0.0)
}

/// Number of powers of ten within `[lo, hi]`.
fn decades_in(lo: f64, hi: f64) -> usize {
    let first = lo.log10().ceil();
    let last = hi.log10().floor();
    if last >= first {
        (last - first) as usize + 1
    } else {
        0
    }
}

fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s: String = n
        .unsigned_abs()
        .to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect();
    if n < 0 {
        s.insert(0, '⁻');
    }
    s
}

// ---------------------------------------------------------------------------
// Rendering.

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    // Appending rather than `Path::with_extension`, which would eat a dotted
    // stem such as `run.v2`.
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A unique hidden sibling of `path` ending in `.ext` (the PNG encoder picks
/// the format from the extension). Same directory, so the final rename is
/// atomic.
fn temp_sibling(path: &Path, ext: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}-{n}.{ext}", std::process::id()))
}

fn write_figure(stem: &Path, fig: &Figure) -> Result<(), PlotError> {
    ensure_font()?;
    write_svg(&with_extension(stem, "svg"), fig)?;
    write_png(&with_extension(stem, "png"), fig)
}

fn write_svg(path: &Path, fig: &Figure) -> Result<(), PlotError> {
    let render_err = |message| PlotError::Render {
        path: path.to_path_buf(),
        message,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, FIGURE_SIZE).into_drawing_area();
        render(&root, fig).map_err(render_err)?;
        root.present().map_err(|e| render_err(e.to_string()))?;
    }
    let tmp = temp_sibling(path, "svg");
    let io_err = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, svg.as_bytes())
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io_err(e)
        })
}

fn write_png(path: &Path, fig: &Figure) -> Result<(), PlotError> {
    // plotters encodes PNGs only to a path, so the in-memory step of the SVG
    // route is replaced by encoding to the temporary sibling.
    let tmp = temp_sibling(path, "png");
    let result = (|| {
        let root = BitMapBackend::new(&tmp, FIGURE_SIZE).into_drawing_area();
        render(&root, fig).map_err(|message| PlotError::Render {
            path: path.to_path_buf(),
            message,
        })?;
        root.present().map_err(|e| PlotError::Render {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        drop(root);
        std::fs::rename(&tmp, path).map_err(|source| PlotError::Io {
            path: path.to_path_buf(),
            source,
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn render<DB>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(&fig.title, (FONT_FAMILY, TITLE_PX))
        .margin(20)
        .margin_right(45)
        .x_label_area_size(88)
        .y_label_area_size(125);
    let (x, y) = (fig.x, fig.y);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    match (x.log, y.log) {
        (false, false) => {
            let chart = builder
                .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)
                .map_err(err)?;
            draw_chart(chart, fig)
        }
        (true, false) => {
            let chart = builder
                .build_cartesian_2d(LogAxis::new(x), y.lo..y.hi)
                .map_err(err)?;
            draw_chart(chart, fig)
        }
        (false, true) => {
            let chart = builder
                .build_cartesian_2d(x.lo..x.hi, LogAxis::new(y))
                .map_err(err)?;
            draw_chart(chart, fig)
        }
        (true, true) => {
            let chart = builder
                .build_cartesian_2d(LogAxis::new(x), LogAxis::new(y))
                .map_err(err)?;
            draw_chart(chart, fig)
        }
    }
}

/// Logarithmic axis with our own tick choice. plotters' log coordinate labels
/// every 1…9 multiple on narrow ranges, repeats the decade that closes each
/// run of multiples (drawing its label twice), and has no ticks at all on a
/// range without a power of ten.
struct LogAxis {
    lo: f64,
    hi: f64,
}

impl LogAxis {
    fn new(axis: AxisSpec) -> Self {
        Self {
            lo: axis.lo,
            hi: axis.hi,
        }
    }
}

impl Ranged for LogAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.lo.log10(), self.hi.log10());
        // Non-positive values (clipped error bars) go to the bottom edge.
        let t = (value.max(f64::MIN_POSITIVE).log10() - a) / (b - a);
        let pixels = f64::from(limit.1 - limit.0) * t;
        // Far off-chart values are clamped so the i32 cast cannot wrap.
        limit.0 + pixels.clamp(-1e6, 1e6).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        log_ticks(
            self.lo,
            self.hi,
            hint.weight().allow_light_points(),
            hint.max_num_points(),
        )
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Tick values on a log axis over `[lo, hi]`, ascending and unique.
/// Labelled (bold) ticks: decades when at least three are visible, else the
/// 1-2-5 multiples; decades are thinned to at most `max_points`. Light ticks
/// (grid only): every 1…9 multiple while that stays below 120 lines.
fn log_ticks(lo: f64, hi: f64, light: bool, max_points: usize) -> Vec<f64> {
    let multiples = |set: &[u32]| -> Vec<f64> {
        let first = lo.log10().floor() as i32;
        let last = hi.log10().ceil() as i32;
        let mut out = Vec::new();
        for k in first..=last {
            for &m in set {
                // Dividing by an exact power of ten keeps 0.3 from coming
                // out as 0.30000000000000004.
                let v = if k >= 0 {
                    f64::from(m) * 10f64.powi(k)
                } else {
                    f64::from(m) / 10f64.powi(-k)
                };
                if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                    out.push(v);
                }
            }
        }
        out
    };
    if light {
        let all = multiples(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
        if all.len() <= 120 {
            return all;
        }
    }
    if decades_in(lo, hi) >= 3 {
        let decades = multiples(&[1]);
        let stride = decades.len().div_ceil(max_points.max(1)).max(1);
        decades.into_iter().step_by(stride).collect()
    } else {
        multiples(&[1, 2, 5])
    }
}

fn tick_formatter(axis: AxisSpec) -> impl Fn(&f64) -> String {
    // Ticks computed as multiples of a step can land at ±1e-17 instead of 0.
    let zero_below = 1e-9 * (axis.hi - axis.lo).abs();
    let decades = if axis.log {
        decades_in(axis.lo, axis.hi)
    } else {
        0
    };
    move |v: &f64| {
        if axis.log {
            format_log_tick(*v, decades)
        } else {
            format_tick(*v, zero_below)
        }
    }
}

fn draw_chart<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    fig: &Figure,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let fmt_x = tick_formatter(fig.x);
    let fmt_y = tick_formatter(fig.y);
    chart
        .configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .axis_desc_style((FONT_FAMILY, DESC_PX))
        .label_style((FONT_FAMILY, TICK_PX))
        .x_label_formatter(&fmt_x)
        .y_label_formatter(&fmt_y)
        .x_labels(11)
        .y_labels(11)
        .max_light_lines(4)
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(235, 235, 235).stroke_width(1))
        .axis_style(BLACK.stroke_width(2))
        .draw()
        .map_err(err)?;

    let mut any_label = false;
    for d in &fig.draws {
        let color = d.color;
        let bar_style = color.stroke_width(2);
        // plotters clamps off-chart coordinates onto the frame, which would
        // bend lines and pile markers up at the edges when a fixed range
        // cuts the data, so everything is clipped here first.
        for &(x, lo, hi) in &d.error_bars {
            if !fig.x.contains(x) {
                continue;
            }
            let (a, b) = (lo.max(fig.y.lo), hi.min(fig.y.hi));
            if a > b {
                continue;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, a), (x, b)],
                    bar_style,
                )))
                .map_err(err)?;
            // A cap only where the bar really ends, not where it was cut.
            let caps = [(lo, a), (hi, b)]
                .into_iter()
                .filter(|&(end, shown)| end == shown)
                .map(|(_, shown)| shown);
            chart
                .draw_series(caps.map(|yy| {
                    EmptyElement::at((x, yy)) + PathElement::new(vec![(-6, 0), (6, 0)], bar_style)
                }))
                .map_err(err)?;
        }

        // The legend entry goes on the last element drawn for the series; its
        // glyph shows both line and marker anyway.
        let label = (!d.label.is_empty()).then_some(d.label.as_str());
        let (line, marker) = (d.line, d.marker);
        if let Some(l) = line {
            let style = color.stroke_width(l.width);
            let pieces = clip_polyline(&d.path, fig.x, fig.y);
            let anno = if l.dashed {
                chart.draw_series(
                    pieces
                        .into_iter()
                        .map(|p| DashedPathElement::new(p, 12, 7, style)),
                )
            } else {
                chart.draw_series(pieces.into_iter().map(|p| PathElement::new(p, style)))
            }
            .map_err(err)?;
            if let (Some(text), None) = (label, marker) {
                attach_legend(anno, text, color, line, marker);
                any_label = true;
            }
        }
        if let Some(m) = marker {
            let style = if m.filled {
                color.filled()
            } else {
                color.stroke_width(3)
            };
            let s = m.size;
            let pts = d
                .markers
                .iter()
                .copied()
                .filter(|&(x, y)| fig.x.contains(x) && fig.y.contains(y));
            let anno = match m.shape {
                Marker::Circle => chart.draw_series(pts.map(|p| Circle::new(p, s, style))),
                Marker::Square => chart.draw_series(
                    pts.map(|p| EmptyElement::at(p) + Rectangle::new([(-s, -s), (s, s)], style)),
                ),
                Marker::Triangle => {
                    chart.draw_series(pts.map(|p| TriangleMarker::new(p, s + 2, style)))
                }
                Marker::Diamond => chart.draw_series(pts.map(|p| {
                    EmptyElement::at(p)
                        + Polygon::new(vec![(0, -s), (s, 0), (0, s), (-s, 0)], style)
                })),
            }
            .map_err(err)?;
            if let Some(text) = label {
                attach_legend(anno, text, color, line, marker);
                any_label = true;
            }
        }
    }

    if any_label {
        chart
            .configure_series_labels()
            .position(legend_position(fig.legend))
            .margin(18)
            .legend_area_size(52)
            .label_font((FONT_FAMILY, LEGEND_PX))
            .background_style(WHITE.mix(0.92))
            .border_style(BLACK.stroke_width(1))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

type LegendStroke = DashedPathElement<std::vec::IntoIter<(i32, i32)>, i32>;

/// The legend's line sample, in pixel offsets from the legend anchor. Solid
/// lines are one long "dash" so dashed and solid share a type.
fn legend_stroke(color: RGBColor, line: LineKind) -> LegendStroke {
    let (dash, gap) = if line.dashed { (9, 5) } else { (1000, 0) };
    DashedPathElement::new(
        vec![(0, 0), (44, 0)],
        dash,
        gap,
        color.stroke_width(line.width),
    )
}

/// Filled body and outline of a legend marker.
type LegendMarker = (Polygon<(i32, i32)>, PathElement<(i32, i32)>);

/// The legend's marker sample as a filled body plus an outline, so every
/// shape, filled or hollow, has the same type.
fn legend_marker(color: RGBColor, m: MarkerKind) -> LegendMarker {
    // Large markers are shrunk to fit the legend row.
    let s = f64::from(m.size.min(9));
    let c = 22.0;
    let corners: Vec<(f64, f64)> = match m.shape {
        Marker::Circle => (0..24)
            .map(|k| {
                let t = f64::from(k) * std::f64::consts::TAU / 24.0;
                (c + s * t.cos(), s * t.sin())
            })
            .collect(),
        Marker::Square => vec![(c - s, -s), (c + s, -s), (c + s, s), (c - s, s)],
        Marker::Triangle => vec![(c, -s - 2.0), (c + s + 1.0, s), (c - s - 1.0, s)],
        Marker::Diamond => vec![(c, -s), (c + s, 0.0), (c, s), (c - s, 0.0)],
    };
    let pts: Vec<(i32, i32)> = corners
        .iter()
        .map(|&(x, y)| (x.round() as i32, y.round() as i32))
        .collect();
    let mut outline = pts.clone();
    outline.extend(pts.first().copied());
    // A hollow marker is drawn as white-filled so the legend line does not
    // show through it.
    let (fill, edge) = if m.filled {
        (color.filled(), color.stroke_width(1))
    } else {
        (WHITE.filled(), color.stroke_width(3))
    };
    (Polygon::new(pts, fill), PathElement::new(outline, edge))
}

/// Attaches the legend entry. The glyph's element type depends on which
/// parts it has, and plotters composes elements statically, hence one
/// closure per combination.
fn attach_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    text: &str,
    color: RGBColor,
    line: Option<LineKind>,
    marker: Option<MarkerKind>,
) {
    anno.label(text);
    match (line, marker) {
        (Some(l), Some(m)) => {
            anno.legend(move |p| {
                let (body, edge) = legend_marker(color, m);
                EmptyElement::at(p) + legend_stroke(color, l) + body + edge
            });
        }
        (Some(l), None) => {
            anno.legend(move |p| EmptyElement::at(p) + legend_stroke(color, l));
        }
        (None, Some(m)) => {
            anno.legend(move |p| {
                let (body, edge) = legend_marker(color, m);
                EmptyElement::at(p) + body + edge
            });
        }
        (None, None) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory per test so parallel tests do not collide; removed
    /// again when the test ends.
    struct ScratchDir(PathBuf);

    impl ScratchDir {
        fn join(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }
    }

    impl Drop for ScratchDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn scratch_dir(name: &str) -> ScratchDir {
        let dir = std::env::temp_dir().join(format!(
            "sinter-analysis-plot-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        ScratchDir(dir)
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert!(bytes.len() > 24, "PNG too short");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        // The first chunk must be IHDR: length (4), type (4), width, height.
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    fn check_outputs(stem: &Path) {
        let png = std::fs::read(with_extension(stem, "png")).unwrap();
        assert_eq!(png_size(&png), FIGURE_SIZE);
        let svg = std::fs::read_to_string(with_extension(stem, "svg")).unwrap();
        let head = svg.trim_start();
        assert!(head.starts_with("<svg") || head.starts_with("<?xml"));
        assert!(svg.trim_end().ends_with("</svg>"));
        let open_tag = &head[..head.find('>').unwrap()];
        assert!(open_tag.contains(r#"width="1200""#), "{open_tag}");
        assert!(open_tag.contains(r#"height="800""#), "{open_tag}");
        // Temporary files must have been renamed away.
        let dir = stem.parent().unwrap();
        for entry in std::fs::read_dir(dir).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp-"), "leftover temporary {name}");
        }
    }

    #[test]
    fn cumulative_plot_writes_png_and_svg() {
        let dir = scratch_dir("cumulative");
        let stem = dir.join("fig6.run1");
        let exp = [0.511111, 0.1, 0.077778, 0.055556, 0.044444, 0.011111];
        let sim = [0.6, 0.2, 0.1, 0.05, 0.05];
        let a = crate::analysis::fidelity::fidelity(&sim, &exp).unwrap();
        plot_cumulative(&stem, "Experiment 1", &sim, &exp, "sim", "exp", Some(a)).unwrap();
        // A dotted stem keeps its dot: files are fig6.run1.png / .svg.
        check_outputs(&stem);
        let svg = std::fs::read_to_string(with_extension(&stem, "svg")).unwrap();
        assert!(svg.contains("A = "), "A value in the title");
        assert!(svg.contains("cumulative mass fraction G(m)"));
        // Overwriting an existing figure works.
        plot_cumulative(&stem, "again", &sim, &[], "sim", "exp", None).unwrap();
        check_outputs(&stem);
    }

    #[test]
    fn cumulative_plot_rejects_bad_input() {
        let dir = scratch_dir("cumulative-bad");
        let stem = dir.join("x");
        assert!(matches!(
            plot_cumulative(&stem, "t", &[], &[], "s", "e", None),
            Err(PlotError::NothingToPlot)
        ));
        assert!(matches!(
            plot_cumulative(&stem, "t", &[1.5], &[], "s", "e", None),
            Err(PlotError::Fractions(_))
        ));
        assert!(!with_extension(&stem, "png").exists());
    }

    #[test]
    fn xy_plots_on_all_axis_kinds() {
        let dir = scratch_dir("xy");
        let pts: Vec<(f64, f64)> = (1..=20)
            .map(|i| (f64::from(i), 1.0 / f64::from(i)))
            .collect();
        let errs: Vec<f64> = pts.iter().map(|p| 0.1 * p.1).collect();
        let series = [
            Series::new("line", pts.clone(), Style::Line),
            Series::new("points", pts.clone(), Style::Points).with_y_err(errs),
            Series::new(
                "both",
                pts.iter().map(|&(x, y)| (x, 2.0 * y)).collect(),
                Style::LinePoints,
            )
            .with_color((10, 20, 30)),
            Series::new(
                "step",
                pts.iter().map(|&(x, y)| (x, 3.0 * y)).collect(),
                Style::Step,
            ),
            Series::new("", vec![(2.0, 0.7)], Style::Points),
            // An error bar reaching below zero, which a log y axis must clip.
            Series::new("wide", vec![(5.0, 0.5)], Style::Points).with_y_err(vec![0.8]),
        ];
        for (name, log_x, log_y) in [
            ("lin", false, false),
            ("logx", true, false),
            ("logy", false, true),
            ("loglog", true, true),
        ] {
            let stem = dir.join(name);
            let opts = AxisOpts {
                log_x,
                log_y,
                ..Default::default()
            };
            plot_xy(&stem, name, "x (m)", "y (N)", &series, &opts).unwrap();
            check_outputs(&stem);
        }
    }

    #[test]
    fn xy_single_point_fixed_ranges_and_skipped_points() {
        let dir = scratch_dir("xy-edge");
        let one = [Series::new("p", vec![(3.0, 5.0)], Style::Points)];
        plot_xy(&dir.join("one"), "t", "x", "y", &one, &AxisOpts::default()).unwrap();
        check_outputs(&dir.join("one"));
        let at_zero = [Series::new("p", vec![(0.0, 0.0)], Style::LinePoints)];
        plot_xy(
            &dir.join("zero"),
            "t",
            "x",
            "y",
            &at_zero,
            &AxisOpts::default(),
        )
        .unwrap();
        let log_one = AxisOpts {
            log_x: true,
            log_y: true,
            ..Default::default()
        };
        plot_xy(&dir.join("logone"), "t", "x", "y", &one, &log_one).unwrap();
        check_outputs(&dir.join("logone"));

        // Non-finite and (on log axes) non-positive points are skipped.
        let messy = [Series::new(
            "m",
            vec![
                (f64::NAN, 1.0),
                (-1.0, 2.0),
                (1.0, 0.0),
                (2.0, 3.0),
                (4.0, f64::INFINITY),
            ],
            Style::Line,
        )];
        plot_xy(&dir.join("messy"), "t", "x", "y", &messy, &log_one).unwrap();

        let fixed = AxisOpts {
            x_range: Some((0.0, 10.0)),
            y_range: Some((-1.0, 1.0)),
            ..Default::default()
        };
        plot_xy(&dir.join("fixed"), "t", "x", "y", &one, &fixed).unwrap();
        check_outputs(&dir.join("fixed"));
    }

    #[test]
    fn xy_errors() {
        let dir = scratch_dir("xy-errors");
        let stem = dir.join("e");
        let ok = AxisOpts::default();
        let nothing = |series: &[Series], opts: &AxisOpts| {
            matches!(
                plot_xy(&stem, "t", "x", "y", series, opts),
                Err(PlotError::NothingToPlot)
            )
        };
        assert!(nothing(&[], &ok));
        assert!(nothing(&[Series::new("e", vec![], Style::Line)], &ok));
        let negative = [Series::new(
            "n",
            vec![(-1.0, -2.0), (0.0, 1.0)],
            Style::Points,
        )];
        let log = AxisOpts {
            log_x: true,
            ..Default::default()
        };
        assert!(nothing(&negative, &log));

        let bad_ranges = [
            (Some((1.0, 1.0)), false),
            (Some((2.0, 1.0)), false),
            (Some((f64::NAN, 1.0)), false),
            (Some((0.0, 1.0)), true),
        ];
        let one = [Series::new("p", vec![(1.0, 1.0)], Style::Points)];
        for (x_range, log_x) in bad_ranges {
            let opts = AxisOpts {
                log_x,
                x_range,
                ..Default::default()
            };
            let err = plot_xy(&stem, "t", "x", "y", &one, &opts).unwrap_err();
            assert!(
                matches!(err, PlotError::InvalidRange { axis: "x", .. }),
                "{err}"
            );
        }

        let short =
            [Series::new("s", vec![(1.0, 1.0), (2.0, 2.0)], Style::Points).with_y_err(vec![0.1])];
        assert!(matches!(
            plot_xy(&stem, "t", "x", "y", &short, &ok),
            Err(PlotError::ErrorBarLength {
                points: 2,
                errors: 1,
                ..
            })
        ));
        let neg = [Series::new("s", vec![(1.0, 1.0)], Style::Points).with_y_err(vec![-0.1])];
        assert!(matches!(
            plot_xy(&stem, "t", "x", "y", &neg, &ok),
            Err(PlotError::InvalidErrorBar { index: 0, .. })
        ));

        // A missing directory is an I/O error naming the file, not a panic.
        let missing = dir.join("no/such/dir/f");
        let err = plot_xy(&missing, "t", "x", "y", &one, &ok).unwrap_err();
        assert!(
            matches!(err, PlotError::Io { .. } | PlotError::Render { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("no/such/dir"), "{err}");
    }

    #[test]
    fn step_and_cumulative_paths() {
        assert_eq!(
            step_path(&[(0.0, 1.0), (1.0, 2.0), (3.0, 0.5)]),
            vec![(0.0, 1.0), (1.0, 1.0), (1.0, 2.0), (3.0, 2.0), (3.0, 0.5)]
        );
        assert_eq!(
            cumulative_path(&[(0.2, 0.2), (0.5, 0.7)]),
            vec![
                (0.0, 0.0),
                (0.2, 0.0),
                (0.2, 0.2),
                (0.5, 0.2),
                (0.5, 0.7),
                (1.0, 0.7)
            ]
        );
    }

    #[test]
    fn clipping_to_the_chart() {
        let ax = AxisSpec {
            lo: 0.0,
            hi: 10.0,
            log: false,
        };
        let ay = AxisSpec {
            lo: 0.0,
            hi: 1.0,
            log: false,
        };
        // In, out, back in: two runs, cut exactly at the frame.
        let pieces = clip_polyline(&[(0.0, 0.5), (10.0, 1.5), (10.0, 0.5), (5.0, 0.5)], ax, ay);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.5), (5.0, 1.0)]);
        assert_eq!(pieces[1], vec![(10.0, 1.0), (10.0, 0.5), (5.0, 0.5)]);
        // Entirely outside: nothing.
        assert!(clip_polyline(&[(20.0, 0.5), (30.0, 0.5)], ax, ay).is_empty());
        // Crossing the whole box.
        let cross = clip_polyline(&[(-5.0, 0.5), (15.0, 0.5)], ax, ay);
        assert_eq!(cross, vec![vec![(0.0, 0.5), (10.0, 0.5)]]);
        // On a log axis the cut is at the right place in log space.
        let lx = AxisSpec {
            lo: 1.0,
            hi: 100.0,
            log: true,
        };
        let cut = clip_polyline(&[(10.0, 0.5), (1000.0, 0.5)], lx, ay);
        assert!((cut[0][1].0 - 100.0).abs() < 1e-9, "{cut:?}");
        assert!(lx.contains(50.0) && !lx.contains(200.0) && !lx.contains(0.5));
    }

    #[test]
    fn automatic_ranges() {
        let (lo, hi) = auto_range([0.0, 10.0].into_iter(), false).unwrap();
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        let (lo, hi) = auto_range([4.0].into_iter(), false).unwrap();
        assert!(lo < 4.0 && hi > 4.0);
        let (lo, hi) = auto_range([0.0].into_iter(), false).unwrap();
        assert_eq!((lo, hi), (-1.0, 1.0));
        // A narrow log range is widened to whole decades.
        let (lo, hi) = auto_range([2.0, 8.0].into_iter(), true).unwrap();
        assert!((lo - 1.0).abs() < 1e-12 && (hi - 10.0).abs() < 1e-9);
        assert_eq!(auto_range([f64::NAN].into_iter(), false), None);
        assert_eq!(auto_range(std::iter::empty(), true), None);
    }

    #[test]
    fn tick_labels() {
        assert_eq!(format_tick(0.30000000000000004, 0.0), "0.3");
        assert_eq!(format_tick(-2.7e-17, 1e-9), "0");
        assert_eq!(format_tick(1250.0, 0.0), "1250");
        assert_eq!(format_tick(2.5e-5, 0.0), "2.5e-5");
        assert_eq!(format_tick(3e6, 0.0), "3e6");
        assert_eq!(format_log_tick(1e-3, 4), "10⁻³");
        assert_eq!(format_log_tick(100.0, 4), "10²");
        assert_eq!(format_log_tick(0.999_999_999_9, 4), "10⁰");
        assert_eq!(format_log_tick(20.0, 1), "20");
        assert_eq!(format_log_tick(0.05, 2), "0.05");
        assert_eq!(format_log_tick(1.0, 2), "1");
        assert_eq!(decades_in(0.9, 110.0), 3);
        assert_eq!(decades_in(2.0, 8.0), 0);
        assert_eq!(format_sig(0.069382716, 3), "0.0694");
    }

    #[test]
    fn log_tick_choice() {
        // Narrow: 1-2-5 multiples, no duplicates, exact decimal values.
        assert_eq!(log_ticks(0.15, 3.0, false, 11), vec![0.2, 0.5, 1.0, 2.0]);
        // No power of ten inside: still ticked.
        assert_eq!(log_ticks(2.5, 8.0, false, 11), vec![5.0]);
        // Wide: decades only, thinned to the hint.
        assert_eq!(
            log_ticks(1e-3, 10.0, false, 11),
            vec![1e-3, 1e-2, 0.1, 1.0, 10.0]
        );
        let wide = log_ticks(1e-20, 1e20, false, 11);
        assert!(wide.len() <= 11 && wide.len() >= 8, "{wide:?}");
        // Light grid: every multiple, ascending and unique.
        let light = log_ticks(1.0, 100.0, true, 44);
        assert_eq!(light.len(), 19);
        assert!(light.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(light[2], 3.0);
        // Mapping is monotone and hits the ends.
        let axis = LogAxis { lo: 1.0, hi: 100.0 };
        assert_eq!(axis.map(&1.0, (0, 200)), 0);
        assert_eq!(axis.map(&10.0, (0, 200)), 100);
        assert_eq!(axis.map(&100.0, (0, 200)), 200);
        assert!(
            axis.map(&0.0, (0, 200)) < -10_000,
            "zero maps far off-chart"
        );
    }

    #[test]
    fn output_names_append_extensions() {
        assert_eq!(
            with_extension(Path::new("out/run.v2"), "png"),
            PathBuf::from("out/run.v2.png")
        );
        let tmp = temp_sibling(Path::new("out/a.png"), "png");
        assert_eq!(tmp.parent(), Some(Path::new("out")));
        assert!(tmp.to_string_lossy().ends_with(".png"));
    }
}
