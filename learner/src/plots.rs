//! PNG plots of a run, redrawn as training goes:
//! `plots/return.png` (mean episode return against iteration, the report's
//! Fig. 7) and `plots/success_rate.png` (Fig. 8). Text uses the DejaVu Sans
//! font embedded in the binary (`learner/assets/fonts`), so no system font
//! is looked up.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::metrics::IterationMetrics;

const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
const FONT_NAME: &str = "sans-serif";
/// Image size (pixels).
const SIZE: (u32, u32) = (900, 540);

static REGISTER: Once = Once::new();

/// Drawing a plot failed.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the plot: {message}")]
pub struct PlotError {
    /// The PNG file.
    pub path: PathBuf,
    /// Why.
    pub message: String,
}

fn register() {
    REGISTER.call_once(|| {
        // The embedded font is a valid TrueType file; a failure here would be
        // a build defect, caught by the plot test.
        let _ = register_font(FONT_NAME, FontStyle::Normal, FONT);
    });
}

/// Draws both plots from `history` into `folder` (created if missing).
pub fn draw_all(history: &[IterationMetrics], folder: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(folder).map_err(|e| PlotError { path: folder.to_owned(), message: e.to_string() })?;
    let returns: Vec<(f64, f64)> =
        history.iter().filter_map(|m| m.charts.episode_return_mean.map(|r| (m.iteration as f64, r))).collect();
    let success: Vec<(f64, f64)> =
        history.iter().filter_map(|m| m.charts.success_rate.map(|r| (m.iteration as f64, r))).collect();
    draw_line(&folder.join("return.png"), "Mean episode return", "return", &returns, None)?;
    draw_line(&folder.join("success_rate.png"), "Success rate", "success rate", &success, Some((0.0, 1.0)))?;
    Ok(())
}

/// One line plot, written to a temporary PNG and renamed over `path`.
pub fn draw_line(
    path: &Path,
    title: &str,
    y_label: &str,
    points: &[(f64, f64)],
    y_range: Option<(f64, f64)>,
) -> Result<(), PlotError> {
    register();
    let err = |e: &dyn std::fmt::Display| PlotError { path: path.to_owned(), message: e.to_string() };
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let x_max = points.iter().map(|p| p.0).fold(1.0, f64::max);
        let (y_min, y_max) = y_range.unwrap_or_else(|| {
            let lo = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let hi = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi > lo {
                let pad = 0.05 * (hi - lo);
                (lo - pad, hi + pad)
            } else if lo.is_finite() {
                (lo - 1.0, lo + 1.0)
            } else {
                (0.0, 1.0)
            }
        });
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT_NAME, 24))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..x_max, y_min..y_max)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc(y_label)
            .label_style((FONT_NAME, 14))
            .draw()
            .map_err(|e| err(&e))?;
        chart.draw_series(LineSeries::new(points.iter().copied(), &BLUE)).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| err(&e))
}
