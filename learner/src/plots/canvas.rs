//! What every plot draws on: the embedded font, the colours, the PNG
//! writer (drawn to a temporary file and renamed), and the error.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
pub(crate) const FONT_NAME: &str = "sans-serif";

/// The evaluations' line.
pub(crate) const EVALUATION: RGBColor = RGBColor(31, 119, 180);
/// The training episodes' line.
pub(crate) const TRAINING: RGBColor = RGBColor(255, 127, 14);
/// The final evaluation's mark.
pub(crate) const FINAL: RGBColor = RGBColor(214, 39, 40);
/// A panel's first line.
pub(crate) const PANEL: RGBColor = RGBColor(44, 110, 73);
/// A panel's second line.
pub(crate) const SECOND: RGBColor = RGBColor(148, 103, 189);

static REGISTER: Once = Once::new();

/// Drawing a plot failed.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the plot: {message}")]
pub struct PlotError {
    /// The PNG file, or the record it was drawn from.
    pub path: PathBuf,
    /// Why.
    pub message: String,
}

/// Registers the embedded font (once per process).
pub(crate) fn register() {
    REGISTER.call_once(|| {
        // The embedded font is a valid TrueType file; a failure here would be
        // a build defect, caught by the plot tests.
        let _ = register_font(FONT_NAME, FontStyle::Normal, FONT);
    });
}

/// A whole PNG to draw on.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// What drawing gives: an error as text.
pub(crate) type DrawResult = Result<(), String>;

/// Draws into a temporary PNG and renames it over `path`, so a viewer never
/// sees half a plot.
pub(crate) fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<(), PlotError> {
    let err = |message: String| PlotError { path: path.to_owned(), message };
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

/// A drawing error as text.
pub(crate) fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}
