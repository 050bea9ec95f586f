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
//!
//! This file holds the public types and the two entry points, which turn
//! series into a [`figure::Figure`]; `figure` describes a chart without a
//! backend, `ticks` labels its axes, `draw` renders it with plotters and
//! `write` puts the SVG and PNG on disk.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use thiserror::Error;

use crate::analysis::fidelity::{FractionError, cumulative_steps};

mod draw;
mod figure;
#[cfg(test)]
mod tests;
mod ticks;
mod write;

use figure::{
    AxisSpec, Corner, Draw, Figure, LineKind, MARKERS, Marker, MarkerKind, PALETTE, auto_range,
    check_range, cumulative_path, pick_legend_corner, step_path,
};
use ticks::format_sig;
pub use write::{DrawError, Drawing, ensure_font, write_drawing};

/// Pixel size of every figure (the SVG uses the same nominal size).
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// The family the embedded font is registered under; figures drawn outside
/// this module (`sinter report`'s) name it too.
pub const FONT_FAMILY: &str = "sans-serif";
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
    write_drawing(stem, &figure)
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
    write_drawing(stem, &figure)
}
