//! Writing a figure to disk: the embedded font registered once, the SVG
//! drawn into memory and the PNG encoded by plotters, each put in place by
//! `io::output`'s atomic writers so a crash or a concurrent reader never
//! sees half a figure. `sinter report` writes the figures it draws itself
//! (Fig. 7, the force–displacement panels) through [`write_drawing`] too.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{FIGURE_SIZE, FONT_BYTES, FONT_FAMILY, PlotError};
use crate::io::atomic::write_via_path;
use crate::io::output::atomic_write;

/// A drawing backend's failure, as text: plotters' error types are generic
/// over the backend, and a figure is drawn on two of them.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(pub String);

impl DrawError {
    /// For `map_err` on plotters' drawing calls.
    pub fn area<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> DrawError {
        DrawError(e.to_string())
    }
}

/// A figure that draws itself on any plotters backend, so one description
/// gives both the SVG and the PNG.
pub trait Drawing {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static;
}

/// Registers the embedded font under [`FONT_FAMILY`] (once per process), so
/// text never depends on the machine's fonts.
pub fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

pub(super) fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    // Appending rather than `Path::with_extension`, which would eat a dotted
    // stem such as `run.v2`.
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Draw `fig` into `stem.svg` and `stem.png`.
pub fn write_drawing(stem: &Path, fig: &impl Drawing) -> Result<(), PlotError> {
    ensure_font()?;
    write_svg(&with_extension(stem, "svg"), fig)?;
    write_png(&with_extension(stem, "png"), fig)
}

fn write_svg(path: &Path, fig: &impl Drawing) -> Result<(), PlotError> {
    let render_err = |message| PlotError::Render {
        path: path.to_path_buf(),
        message,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, FIGURE_SIZE).into_drawing_area();
        fig.draw(&root).map_err(|e| render_err(e.0))?;
        root.present().map_err(|e| render_err(e.to_string()))?;
    }
    atomic_write(path, svg.as_bytes()).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// What can go wrong inside the PNG's temporary file.
enum PngFail {
    Draw(String),
    Io(std::io::Error),
}

impl From<std::io::Error> for PngFail {
    fn from(e: std::io::Error) -> Self {
        PngFail::Io(e)
    }
}

fn write_png(path: &Path, fig: &impl Drawing) -> Result<(), PlotError> {
    // plotters encodes PNGs only to a path (picking the format from its
    // extension), so the PNG is drawn straight into the temporary file.
    write_via_path(path, |tmp: &Path| {
        let root = BitMapBackend::new(tmp, FIGURE_SIZE).into_drawing_area();
        fig.draw(&root).map_err(|e| PngFail::Draw(e.0))?;
        root.present().map_err(|e| PngFail::Draw(e.to_string()))?;
        Ok(())
    })
    .map_err(|f| match f {
        PngFail::Draw(message) => PlotError::Render {
            path: path.to_path_buf(),
            message,
        },
        PngFail::Io(source) => PlotError::Io {
            path: path.to_path_buf(),
            source,
        },
    })
}
