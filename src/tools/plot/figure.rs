//! The backend-independent description of a chart: what is drawn (lines,
//! markers, error bars, in data coordinates), on which axes, with the
//! legend in which corner. Kept apart from the drawing code so clipping,
//! staircases, automatic ranges and legend placement are plain functions
//! of numbers that the unit tests check without rendering anything.

use plotters::prelude::*;

use super::PlotError;

/// Colour-blind-friendly defaults (Okabe–Ito, most distinct first).
pub(super) const PALETTE: [RGBColor; 8] = [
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
pub(super) enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

pub(super) const MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
];

#[derive(Debug, Clone, Copy)]
pub(super) struct LineKind {
    pub(super) width: u32,
    pub(super) dashed: bool,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct MarkerKind {
    pub(super) shape: Marker,
    /// Radius in pixels.
    pub(super) size: i32,
    pub(super) filled: bool,
}

pub(super) struct Draw {
    pub(super) label: String,
    pub(super) color: RGBColor,
    pub(super) line: Option<LineKind>,
    pub(super) marker: Option<MarkerKind>,
    /// Polyline vertices (already expanded for steps).
    pub(super) path: Vec<(f64, f64)>,
    pub(super) markers: Vec<(f64, f64)>,
    /// `(x, y_low, y_high)`.
    pub(super) error_bars: Vec<(f64, f64, f64)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

pub(super) fn legend_position(corner: Corner) -> SeriesLabelPosition {
    match corner {
        Corner::UpperRight => SeriesLabelPosition::UpperRight,
        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        Corner::LowerRight => SeriesLabelPosition::LowerRight,
        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
    }
}

#[derive(Debug, Clone, Copy)]
pub(super) struct AxisSpec {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) log: bool,
}

impl AxisSpec {
    /// Coordinate in which the axis is linear.
    pub(super) fn scaled(self, v: f64) -> f64 {
        if self.log { v.log10() } else { v }
    }

    pub(super) fn unscaled(self, v: f64) -> f64 {
        if self.log { 10f64.powf(v) } else { v }
    }

    /// Inside the axis range, with a hair of slack for rounding.
    pub(super) fn contains(self, v: f64) -> bool {
        let (a, b) = (self.scaled(self.lo), self.scaled(self.hi));
        let slack = 1e-9 * (b - a);
        let t = self.scaled(v);
        t >= a - slack && t <= b + slack
    }
}

/// Cuts a polyline to the chart rectangle (in the axes' linear coordinates,
/// so a log axis clips correctly), returning the visible runs.
pub(super) fn clip_polyline(path: &[(f64, f64)], x: AxisSpec, y: AxisSpec) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn clip_segment(
    p: [f64; 2],
    q: [f64; 2],
    bounds: [(f64, f64); 2],
) -> Option<(f64, f64)> {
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

pub(super) struct Figure {
    pub(super) title: String,
    pub(super) x_label: String,
    pub(super) y_label: String,
    pub(super) x: AxisSpec,
    pub(super) y: AxisSpec,
    pub(super) draws: Vec<Draw>,
    pub(super) legend: Corner,
}

/// Staircase through the jumps `(m_k, G_k)` from G = 0 at m = 0 to m = 1.
pub(super) fn cumulative_path(steps: &[(f64, f64)]) -> Vec<(f64, f64)> {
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
pub(super) fn step_path(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut path = Vec::with_capacity(2 * points.len());
    for (k, &(x, y)) in points.iter().enumerate() {
        if k > 0 {
            path.push((x, points[k - 1].1));
        }
        path.push((x, y));
    }
    path
}

pub(super) fn check_range(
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
pub(super) fn auto_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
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
pub(super) fn pick_legend_corner(fig: &Figure) -> Corner {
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
