//! `losses.png` and `throughput.png`: one small panel per quantity, since
//! their scales differ.

use plotters::prelude::*;

use super::axes::{draw_axes, draw_legend, x_extent, y_extent};
use super::canvas::{text, Area, DrawResult, FONT_NAME, PANEL, SECOND};
use super::progress::{Mark, Series};
use crate::metrics::IterationMetrics;

/// A quantity of `losses.png` or `throughput.png`.
struct Quantity {
    title: &'static str,
    y_desc: &'static str,
    value: fn(&IterationMetrics) -> Option<f64>,
    /// Values below are drawn at this bound (a few early outliers would
    /// otherwise flatten the rest).
    floor: Option<f64>,
    /// Never negative: the axis starts at 0.
    non_negative: bool,
}

const LOSSES: [Quantity; 6] = [
    Quantity {
        title: "policy loss (clipped surrogate, minimised)",
        y_desc: "loss",
        value: |m| Some(m.losses.policy_loss),
        floor: None,
        non_negative: false,
    },
    Quantity {
        title: "value loss (coefficient × MSE of the value)",
        y_desc: "loss",
        value: |m| Some(m.losses.value_loss),
        floor: None,
        non_negative: true,
    },
    Quantity {
        title: "entropy of the policy",
        y_desc: "nats",
        value: |m| Some(m.losses.entropy),
        floor: None,
        non_negative: false,
    },
    Quantity {
        title: "approx. KL, old → new policy",
        y_desc: "nats",
        value: |m| Some(m.losses.approx_kl),
        floor: None,
        non_negative: true,
    },
    Quantity {
        title: "clip fraction (ratios outside 1 ± ε)",
        y_desc: "fraction of samples",
        value: |m| Some(m.losses.clip_fraction),
        floor: None,
        non_negative: true,
    },
    Quantity {
        title: "explained variance (1 = perfect; below −1 drawn at −1)",
        y_desc: "1 − Var(return − V) / Var(return)",
        value: |m| m.losses.explained_variance,
        floor: Some(-1.0),
        non_negative: false,
    },
];

/// `losses.png`: one panel per quantity, since their scales differ.
pub(crate) fn losses_chart(root: &Area<'_>, history: &[IterationMetrics]) -> DrawResult {
    let (title, panels) = root.split_vertically(44);
    title
        .titled("PPO update diagnostics, per iteration (averages over its minibatches)", (FONT_NAME, 24))
        .map_err(text)?;
    for (area, q) in panels.split_evenly((3, 2)).iter().zip(&LOSSES) {
        let points: Vec<(f64, f64)> = history
            .iter()
            .filter_map(|m| (q.value)(m).map(|v| (m.iteration as f64, q.floor.map_or(v, |f| v.max(f)))))
            .collect();
        let series = [Series { label: String::new(), points, color: PANEL, mark: Mark::Line }];
        panel(area, q.title, q.y_desc, q.non_negative, history, &series)?;
    }
    Ok(())
}

/// `throughput.png`: samples per second, and the policy lag.
pub(crate) fn throughput_chart(root: &Area<'_>, history: &[IterationMetrics]) -> DrawResult {
    let (title, panels) = root.split_vertically(44);
    title.titled("Throughput and policy lag, per iteration", (FONT_NAME, 24)).map_err(text)?;
    let panels = panels.split_evenly((2, 1));
    let rate = [Series {
        label: String::new(),
        points: history.iter().map(|m| (m.iteration as f64, m.time.samples_per_s)).collect(),
        color: PANEL,
        mark: Mark::Line,
    }];
    panel(&panels[0], "samples trained on per second of iteration time", "samples/s", true, history, &rate)?;
    let lag = [
        Series {
            label: "mean".to_owned(),
            points: history.iter().map(|m| (m.iteration as f64, m.charts.policy_lag_mean)).collect(),
            color: PANEL,
            mark: Mark::Line,
        },
        Series {
            label: "max".to_owned(),
            points: history.iter().map(|m| (m.iteration as f64, m.charts.policy_lag_max as f64)).collect(),
            color: SECOND,
            mark: Mark::Line,
        },
    ];
    let mut lag_title = "policy lag of the samples used (current version − sample's version)".to_owned();
    if history.iter().all(|m| m.charts.policy_lag_max == 0) {
        lag_title.push_str(": 0 throughout");
    }
    panel(&panels[1], &lag_title, "versions", true, history, &lag)
}

/// One panel: `series` against the iteration, from 0 up if `non_negative`;
/// labelled series get a legend.
fn panel(
    area: &Area<'_>,
    title: &str,
    y_desc: &str,
    non_negative: bool,
    history: &[IterationMetrics],
    series: &[Series],
) -> DrawResult {
    let x_max = x_extent(history.last().map_or(0, |m| m.iteration));
    let values = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let y = if non_negative {
        let hi = values.fold(0.0, f64::max);
        (0.0, if hi > 0.0 { 1.05 * hi } else { 1.0 })
    } else {
        y_extent(values)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT_NAME, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(76)
        .build_cartesian_2d(0.0..x_max, y.0..y.1)
        .map_err(text)?;
    draw_axes(&mut chart, y_desc, 13)?;
    for s in series {
        let drawn = chart
            .draw_series(std::iter::once(PathElement::new(s.points.clone(), s.color.stroke_width(2))))
            .map_err(text)?;
        if !s.label.is_empty() {
            let color = s.color;
            drawn
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2)));
        }
    }
    if series.iter().any(|s| !s.label.is_empty()) {
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}
