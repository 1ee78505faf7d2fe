//! Axes, legends and tick labels shared by the charts.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::canvas::{text, DrawResult, FONT_NAME};

/// The legend of a chart's labelled series, boxed, at `position`.
pub(crate) fn draw_legend<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT_NAME, 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(text)
}

/// The iteration axis below, `y_desc` on the left, a grid at the labelled
/// ticks; tick labels of `font_px`, axis titles one pixel larger.
pub(crate) fn draw_axes(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    y_desc: &str,
    font_px: u32,
) -> DrawResult {
    chart
        .configure_mesh()
        .x_desc("iteration")
        .y_desc(y_desc)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|v| short_number(*v))
        .label_style((FONT_NAME, font_px))
        .axis_desc_style((FONT_NAME, font_px + 1))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(text)
}

/// The x range for iterations `0..=last`, with room for the last point's mark.
pub(crate) fn x_extent(last: u64) -> f64 {
    let last = last.max(1) as f64;
    last + (0.03 * last).max(0.5)
}

/// A y range holding `values` with 5 % to spare; (0, 1) when there are none.
pub(crate) fn y_extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let pad = (0.1 * lo.abs()).max(0.5);
        (lo - pad, hi + pad)
    }
}

/// A tick label with as many digits as its size needs.
pub(crate) fn short_number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".to_owned()
    } else if !(1e-3..1e6).contains(&a) {
        format!("{v:.1e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 4) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    }
}

/// Environment steps as `51.2k` or `1.02M`.
pub(crate) fn steps_label(v: f64) -> String {
    if v >= 1e6 {
        format!("{:.2}M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.1}k", v / 1e3)
    } else {
        format!("{v:.0}")
    }
}
