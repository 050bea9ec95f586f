//! Writing each report's files: `report.md`, Fig. 7 (impact points shaded
//! by ⟨A⟩ with a colour bar and the target's top layer), σ_t against plate
//! speed (through `plot_xy`) and the force–displacement panels. The two
//! custom figures draw with plotters directly and are written by `plot`'s
//! writer, with its embedded font.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::ReportError;
use super::brazilian::{BrazilianReport, PlateGroup};
use super::impact::ImpactReport;
use super::paper::MEASURED_STRENGTH;
use super::tables::{brazilian_markdown, ensure_out, impact_markdown, sig, write_file};
use crate::tools::plot::{
    AxisOpts, DrawError, Drawing, FONT_FAMILY as FONT, Series, Style, plot_xy, write_drawing,
};

/// Write `report.md` and `fig7.png`/`.svg` into `out`; returns the files written.
pub fn write_impact(r: &ImpactReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    ensure_out(out)?;
    let md = out.join("report.md");
    write_file(&md, impact_markdown(r).as_bytes())?;
    let stem = out.join("fig7");
    let marked = r.shared_best().map(|(_, p)| p).unwrap_or(0);
    write_custom_figure(&stem, &Fig7 { report: r, marked })?;
    Ok(vec![
        md,
        stem.with_extension("png"),
        stem.with_extension("svg"),
    ])
}

/// Write `report.md`, `strength_vs_speed.png`/`.svg` and
/// `force_displacement.png`/`.svg` into `out`; returns the files written.
pub fn write_brazilian(r: &BrazilianReport, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    ensure_out(out)?;
    let md = out.join("report.md");
    write_file(&md, brazilian_markdown(r).as_bytes())?;

    let criteria = criteria_of(r);
    let mut series = Vec::new();
    for (k, c) in criteria.iter().enumerate() {
        let g: Vec<&PlateGroup> = r.groups.iter().filter(|g| g.criterion == *c).collect();
        let color = CRITERION_COLOURS[k % CRITERION_COLOURS.len()];
        series.push(
            Series::new(
                format!("{c} rule, mean ± σ"),
                g.iter()
                    .map(|g| (g.speed * 1e3, g.sigma_mean * 1e-3))
                    .collect(),
                Style::LinePoints,
            )
            .with_y_err(g.iter().map(|g| g.sigma_sd.unwrap_or(0.0) * 1e-3).collect())
            .with_color(color),
        );
    }
    for (k, c) in criteria.iter().enumerate() {
        let (r0, g0, b0) = CRITERION_COLOURS[k % CRITERION_COLOURS.len()];
        let light = |v: u8| (u16::from(v) + (255 - u16::from(v)) / 2) as u8;
        series.push(
            Series::new(
                format!("{c} rule, runs"),
                r.runs
                    .iter()
                    .filter(|p| p.criterion == *c)
                    .map(|p| (p.speed * 1e3, p.sigma_t * 1e-3))
                    .collect(),
                Style::Points,
            )
            .with_color((light(r0), light(g0), light(b0))),
        );
    }
    let (lo, hi) = r.runs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.speed), hi.max(p.speed))
    });
    let (x_lo, x_hi) = (lo * 1e3 / 2.0, hi * 1e3 * 2.0);
    series.push(
        Series::new(
            "Machii & Nakamura, ~0.5 MPa",
            vec![
                (x_lo, MEASURED_STRENGTH * 1e-3),
                (x_hi, MEASURED_STRENGTH * 1e-3),
            ],
            Style::Line,
        )
        .with_color((120, 120, 120)),
    );
    let y_hi = r
        .runs
        .iter()
        .map(|p| p.sigma_t * 1e-3)
        .fold(MEASURED_STRENGTH * 1e-3, f64::max)
        * 1.15;
    let stem = out.join("strength_vs_speed");
    plot_xy(
        &stem,
        "Brazilian test: tensile strength against plate speed",
        "plate closing speed (mm/s)",
        "tensile strength σ_t (kPa)",
        &series,
        &AxisOpts {
            log_x: true,
            x_range: (x_lo > 0.0 && x_hi > x_lo).then_some((x_lo, x_hi)),
            y_range: Some((0.0, y_hi)),
            ..AxisOpts::default()
        },
    )
    .map_err(|source| ReportError::Plot {
        path: stem.with_extension("png"),
        source,
    })?;
    let stem2 = out.join("force_displacement");
    write_custom_figure(&stem2, &ForceDisplacement(r))?;
    Ok(vec![
        md,
        stem.with_extension("png"),
        stem.with_extension("svg"),
        stem2.with_extension("png"),
        stem2.with_extension("svg"),
    ])
}

fn criteria_of(r: &BrazilianReport) -> Vec<String> {
    let mut c: Vec<String> = Vec::new();
    for g in &r.groups {
        if !c.contains(&g.criterion) {
            c.push(g.criterion.clone());
        }
    }
    c.sort();
    c
}

const CRITERION_COLOURS: [(u8, u8, u8); 4] =
    [(0, 114, 178), (213, 94, 0), (0, 158, 115), (204, 121, 167)];

// ---------------------------------------------------------------------------
// Figures drawn here: plot_xy draws one x–y chart, while Fig. 7 needs
// per-point shading with a colour bar and the Brazilian curves one panel per
// criterion.

struct Fig7<'a> {
    report: &'a ImpactReport,
    marked: usize,
}

impl Drawing for Fig7<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static,
    {
        draw_fig7(root, self.report, self.marked)
    }
}

struct ForceDisplacement<'a>(&'a BrazilianReport);

impl Drawing for ForceDisplacement<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static,
    {
        draw_force_displacement(root, self.0)
    }
}

/// Draw `fig` into `stem.svg` and `stem.png`, each written atomically.
fn write_custom_figure(stem: &Path, fig: &impl Drawing) -> Result<(), ReportError> {
    write_drawing(stem, fig).map_err(|source| ReportError::Plot {
        path: stem.with_extension("png"),
        source,
    })
}

/// Grey for a normalised badness t ∈ [0, 1]: light = best, as in the paper.
fn shade(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let v = (240.0 - t * 215.0).round() as u8;
    RGBColor(v, v, v)
}

/// Keep the parts of a polyline whose points all lie inside the box;
/// plotters would otherwise clamp stray points onto the frame.
fn clip_inside(path: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for p in path {
        if inside(p) {
            cur.push(*p);
        } else if cur.len() > 1 {
            out.push(std::mem::take(&mut cur));
        } else {
            cur.clear();
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

fn draw_fig7<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &ImpactReport,
    marked: usize,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let err = DrawError::area::<DB::ErrorType>;
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let (main, bar_area) = root.split_horizontally(w - 230);
    let pts: Vec<(f64, f64, f64)> = r
        .points
        .iter()
        .map(|p| (p.x * 1e3, p.y * 1e3, p.mean_a))
        .collect();
    let (a_lo, a_hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.2), hi.max(p.2))
        });
    let span = if a_hi > a_lo { a_hi - a_lo } else { 1.0 };
    let badness = |a: f64| (a - a_lo) / span;

    // Range: the points with a margin, widened to equal scales on both axes.
    let (mut x0, mut x1, mut y0, mut y1) = pts.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    );
    let pad = 0.08 * (x1 - x0).max(y1 - y0).max(1.0);
    x0 -= pad;
    x1 += pad;
    y0 -= pad;
    y1 += pad;
    let (pw, ph) = (f64::from(w - 230 - 40 - 110), f64::from(h - 40 - 70 - 50));
    let (sx, sy) = ((x1 - x0) / pw, (y1 - y0) / ph);
    if sx > sy {
        let grow = (sx * ph - (y1 - y0)) / 2.0;
        y0 -= grow;
        y1 += grow;
    } else {
        let grow = (sy * pw - (x1 - x0)) / 2.0;
        x0 -= grow;
        x1 += grow;
    }

    let mut chart = ChartBuilder::on(&main)
        .caption("Impact points shaded by ⟨A⟩ (light = best)", (FONT, 34))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(110)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("X offset (mm)")
        .y_desc("Y offset (mm)")
        .axis_desc_style((FONT, 28))
        .label_style((FONT, 24))
        .x_label_formatter(&|v| sig(*v, 3))
        .y_label_formatter(&|v| sig(*v, 3))
        .max_light_lines(4)
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
        .light_line_style(RGBColor(240, 240, 240).stroke_width(1))
        .axis_style(BLACK.stroke_width(2))
        .draw()
        .map_err(err)?;

    let bead = RGBColor(120, 160, 210).stroke_width(2);
    for &(bx, by, br) in &r.outline {
        let circle: Vec<(f64, f64)> = (0..=72)
            .map(|k| {
                let t = f64::from(k) * std::f64::consts::TAU / 72.0;
                (bx * 1e3 + br * 1e3 * t.cos(), by * 1e3 + br * 1e3 * t.sin())
            })
            .collect();
        for piece in clip_inside(&circle, (x0, x1), (y0, y1)) {
            chart
                .draw_series(std::iter::once(PathElement::new(piece, bead)))
                .map_err(err)?;
        }
    }
    // Worst first, so the light (best) markers sit on top where points crowd.
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.reverse();
    for k in order {
        let (x, y, a) = pts[k];
        let fill = shade(badness(a)).filled();
        let edge = BLACK.stroke_width(2);
        if k == marked {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x, y))
                        + Rectangle::new([(-14, -14), (14, 14)], fill)
                        + Rectangle::new(
                            [(-14, -14), (14, 14)],
                            RGBColor(200, 0, 0).stroke_width(3),
                        ),
                ))
                .map_err(err)?;
        } else {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x, y))
                        + Circle::new((0, 0), 11, fill)
                        + Circle::new((0, 0), 11, edge),
                ))
                .map_err(err)?;
        }
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, y))
                    + Text::new(
                        (k + 1).to_string(),
                        (13, -9),
                        (FONT, 20)
                            .into_font()
                            .color(&RGBColor(40, 40, 40))
                            .pos(Pos::new(HPos::Left, VPos::Bottom)),
                    ),
            ))
            .map_err(err)?;
    }

    // Colour bar: ⟨A⟩ from best (bottom, light) to worst (top, dark).
    bar_area
        .draw(&Text::new("⟨A⟩", (30, 60), (FONT, 28).into_font()))
        .map_err(err)?;
    let bar = bar_area.margin(100, 150, 30, 0);
    let mut cb = ChartBuilder::on(&bar)
        .y_label_area_size(0)
        .right_y_label_area_size(110)
        .build_cartesian_2d(0.0..1.0, a_lo..(a_lo + span))
        .map_err(err)?;
    cb.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style((FONT, 22))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(err)?;
    let n = 100;
    cb.draw_series((0..n).map(|k| {
        let t0 = f64::from(k) / f64::from(n);
        let t1 = f64::from(k + 1) / f64::from(n);
        Rectangle::new(
            [(0.0, a_lo + t0 * span), (1.0, a_lo + t1 * span)],
            shade(t0).filled(),
        )
    }))
    .map_err(err)?;
    Ok(())
}

/// Sequential colours from slow (dark blue) to fast (red).
fn speed_colour(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (20, 30, 140),
        (0, 120, 200),
        (0, 160, 120),
        (230, 150, 0),
        (200, 20, 20),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn draw_force_displacement<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &BrazilianReport,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let err = DrawError::area::<DB::ErrorType>;
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            "Brazilian test: top-plate force against plate closing",
            (FONT, 34),
        )
        .map_err(err)?;
    let criteria = criteria_of(r);
    let panels = root.split_evenly((1, criteria.len().max(1)));
    let mut speeds: Vec<f64> = r.runs.iter().map(|p| p.speed).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let colour = |s: f64| {
        let k = speeds.iter().position(|&v| v == s).unwrap_or(0);
        speed_colour(if speeds.len() > 1 {
            k as f64 / (speeds.len() - 1) as f64
        } else {
            0.0
        })
    };
    let d_hi = r
        .runs
        .iter()
        .flat_map(|p| p.curve.iter().map(|c| c.0 * 1e3))
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.05;
    let f_hi = r
        .runs
        .iter()
        .map(|p| p.f_max)
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.1;
    let d_lo = r
        .runs
        .iter()
        .flat_map(|p| p.curve.iter().map(|c| c.0 * 1e3))
        .fold(0.0f64, f64::min);
    for (panel, c) in panels.iter().zip(&criteria) {
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{c} rule"), (FONT, 28))
            .margin(15)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(d_lo..d_hi, 0.0..f_hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("plate closing δ (mm)")
            .y_desc("force on the top plate F (N)")
            .axis_desc_style((FONT, 24))
            .label_style((FONT, 20))
            .x_label_formatter(&|v| sig(*v, 3))
            .y_label_formatter(&|v| sig(*v, 3))
            .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
            .light_line_style(RGBColor(240, 240, 240).stroke_width(1))
            .axis_style(BLACK.stroke_width(2))
            .draw()
            .map_err(err)?;
        let mut labelled: Vec<f64> = Vec::new();
        for p in r.runs.iter().filter(|p| p.criterion == *c) {
            let col = colour(p.speed);
            let pts: Vec<(f64, f64)> = p.curve.iter().map(|&(d, f)| (d * 1e3, f)).collect();
            let anno = chart
                .draw_series(std::iter::once(PathElement::new(pts, col.stroke_width(2))))
                .map_err(err)?;
            if !labelled.contains(&p.speed) {
                labelled.push(p.speed);
                anno.label(format!("{} mm/s", sig(p.speed * 1e3, 3)))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 32, y)], col.stroke_width(3))
                    });
            }
            chart
                .draw_series(std::iter::once(Circle::new(
                    (p.disp_at_f_max * 1e3, p.f_max),
                    5,
                    col.filled(),
                )))
                .map_err(err)?;
        }
        if !labelled.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .margin(12)
                .legend_area_size(44)
                .label_font((FONT, 20))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.stroke_width(1))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}
