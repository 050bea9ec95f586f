//! Unit tests of the plots: files written, inputs refused, and the
//! arithmetic of clipping, ranges and ticks.

use super::figure::clip_polyline;
use super::ticks::{LogAxis, decades_in, format_log_tick, format_tick, log_ticks};
use super::write::with_extension;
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
}
