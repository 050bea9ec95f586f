//! Drawing a [`Figure`] with plotters on any backend: axes and grid, error
//! bars, clipped lines and markers, and a legend whose glyphs show each
//! series' line and marker. Generic over the backend so the SVG and the PNG
//! come from the same code.

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::figure::{Figure, LineKind, Marker, MarkerKind, clip_polyline, legend_position};
use super::ticks::{LogAxis, tick_formatter};
use super::write::{DrawError, Drawing};
use super::{DESC_PX, FONT_FAMILY, LEGEND_PX, TICK_PX, TITLE_PX};

impl Drawing for Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static,
    {
        render(root, self)
    }
}

fn render<DB>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), DrawError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(DrawError::area)?;
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(&fig.title, (FONT_FAMILY, TITLE_PX))
        .margin(20)
        .margin_right(45)
        .x_label_area_size(88)
        .y_label_area_size(125);
    let (x, y) = (fig.x, fig.y);
    let err = DrawError::area::<DB::ErrorType>;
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

pub(super) fn draw_chart<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    fig: &Figure,
) -> Result<(), DrawError>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = DrawError::area::<DB::ErrorType>;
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

pub(super) type LegendStroke = DashedPathElement<std::vec::IntoIter<(i32, i32)>, i32>;

/// The legend's line sample, in pixel offsets from the legend anchor. Solid
/// lines are one long "dash" so dashed and solid share a type.
pub(super) fn legend_stroke(color: RGBColor, line: LineKind) -> LegendStroke {
    let (dash, gap) = if line.dashed { (9, 5) } else { (1000, 0) };
    DashedPathElement::new(
        vec![(0, 0), (44, 0)],
        dash,
        gap,
        color.stroke_width(line.width),
    )
}

/// Filled body and outline of a legend marker.
pub(super) type LegendMarker = (Polygon<(i32, i32)>, PathElement<(i32, i32)>);

/// The legend's marker sample as a filled body plus an outline, so every
/// shape, filled or hollow, has the same type.
pub(super) fn legend_marker(color: RGBColor, m: MarkerKind) -> LegendMarker {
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
pub(super) fn attach_legend<'a, DB: DrawingBackend + 'a>(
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
