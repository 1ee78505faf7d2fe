//! `success_rate.png` and `return.png`: the evaluations as the main line,
//! the training episodes beside them, the final evaluation as a ring, with
//! the environment steps on a top axis.

use grasp_protocol::evaluation::EvaluationTotals;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{draw_axes, steps_label, x_extent, y_extent};
use super::canvas::{text, Area, DrawResult, EVALUATION, FINAL, FONT_NAME, TRAINING};
use super::PlotData;
use crate::metrics::IterationMetrics;

/// Legend rows below a chart (pixels each).
const LEGEND_ROW: u32 = 24;

/// Environment steps at an iteration, interpolated between the recorded
/// iterations (exact at each), for the top axis.
pub(crate) struct StepAxis {
    /// (iteration, env steps), from (0, 0).
    points: Vec<(f64, f64)>,
}

impl StepAxis {
    pub(crate) fn of(history: &[IterationMetrics]) -> Self {
        let mut points = vec![(0.0, 0.0)];
        points.extend(history.iter().map(|m| (m.iteration as f64, m.env_steps as f64)));
        Self { points }
    }

    pub(crate) fn at(&self, iteration: f64) -> f64 {
        let p = &self.points;
        let i = p.partition_point(|q| q.0 < iteration).clamp(1, p.len().max(2) - 1);
        let (Some(a), Some(b)) = (p.get(i - 1), p.get(i)) else {
            return 0.0;
        };
        if b.0 <= a.0 {
            return b.1;
        }
        a.1 + (iteration - a.0) * (b.1 - a.1) / (b.0 - a.0)
    }
}

/// What a progress chart shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Measure {
    /// `success_rate.png`.
    SuccessRate,
    /// `return.png`.
    Return,
}

impl Measure {
    /// The PNG file.
    pub(crate) fn file(self) -> &'static str {
        match self {
            Self::SuccessRate => "success_rate.png",
            Self::Return => "return.png",
        }
    }

    fn title(self) -> &'static str {
        match self {
            Self::SuccessRate => "Success rate",
            Self::Return => "Mean episode return",
        }
    }

    fn y_desc(self) -> &'static str {
        match self {
            Self::SuccessRate => "success rate (fraction of episodes)",
            Self::Return => "mean return (reward units, undiscounted)",
        }
    }

    fn of_training(self, m: &IterationMetrics) -> Option<f64> {
        match self {
            Self::SuccessRate => m.charts.success_rate,
            Self::Return => m.charts.episode_return_mean,
        }
    }

    fn of_evaluation(self, e: &EvaluationTotals) -> f64 {
        match self {
            Self::SuccessRate => e.success_rate(),
            Self::Return => e.mean_return(),
        }
    }

    fn value_label(self, v: f64) -> String {
        match self {
            Self::SuccessRate => format!("{v:.3}"),
            Self::Return => format!("{v:.1}"),
        }
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mark {
    /// A thick line with a dot at every point: the main result.
    MainLine,
    /// A thin line.
    Line,
    /// One large ring.
    Point,
}

/// One line or mark of a chart.
pub(crate) struct Series {
    /// Its legend text (none when empty).
    pub(crate) label: String,
    /// (x, y) points.
    pub(crate) points: Vec<(f64, f64)>,
    /// Its colour.
    pub(crate) color: RGBColor,
    /// How it is drawn.
    pub(crate) mark: Mark,
}

/// `success_rate.png` or `return.png`.
pub(crate) fn progress_chart(root: &Area<'_>, data: &PlotData, kind: Measure, axis: &StepAxis) -> DrawResult {
    let mut series = Vec::new();
    if let Some(last) = data.evaluations.last() {
        let asked = last.request.episodes;
        let ended_early = data.evaluations.iter().filter(|e| e.result.episodes < e.request.episodes).count();
        let early = if ended_early > 0 { format!("; {ended_early} ended once out of reach") } else { String::new() };
        series.push(Series {
            label: format!("evaluation: deterministic policy (the Gaussian's mean), {asked} episodes each{early}"),
            points: data.evaluations.iter().map(|e| (e.iteration as f64, kind.of_evaluation(&e.result))).collect(),
            color: EVALUATION,
            mark: Mark::MainLine,
        });
    }
    let training: Vec<(f64, f64)> =
        data.iterations.iter().filter_map(|m| kind.of_training(m).map(|v| (m.iteration as f64, v))).collect();
    let mut training_label = "training episodes: sampled policy, the episodes that ended in each iteration".to_owned();
    if data.evaluations.is_empty() {
        training_label.push_str(" (no evaluation yet)");
    }
    series.push(Series { label: training_label, points: training, color: TRAINING, mark: Mark::Line });
    if let Some(f) = &data.final_eval {
        let v = kind.of_evaluation(&f.result);
        series.push(Series {
            label: format!(
                "final evaluation, held-out: deterministic policy, {} episodes on unseen starts: {}",
                f.result.episodes,
                kind.value_label(v)
            ),
            points: vec![(f.iteration as f64, v)],
            color: FINAL,
            mark: Mark::Point,
        });
    }
    let legend_height = LEGEND_ROW * series.len() as u32 + 16;
    let (chart_area, legend_area) = root.split_vertically(root.dim_in_pixel().1 - legend_height);
    let x_max = x_extent(data.iterations.last().map_or(0, |m| m.iteration));
    let y = match kind {
        Measure::SuccessRate => (-0.02, 1.04),
        Measure::Return => y_extent(series.iter().flat_map(|s| s.points.iter().map(|p| p.1))),
    };
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(kind.title(), (FONT_NAME, 26))
        .margin(16)
        .x_label_area_size(48)
        .top_x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..x_max, y.0..y.1)
        .map_err(text)?
        .set_secondary_coord(0.0..x_max, y.0..y.1);
    draw_axes(&mut chart, kind.y_desc(), 15)?;
    let env_steps = |x: &f64| steps_label(axis.at(*x));
    chart
        .configure_secondary_axes()
        .x_desc("environment steps trained on")
        .x_label_formatter(&env_steps)
        .label_style((FONT_NAME, 15))
        .axis_desc_style((FONT_NAME, 16))
        .draw()
        .map_err(text)?;
    // The main line over the training line, the final point over both.
    for mark in [Mark::Line, Mark::MainLine, Mark::Point] {
        for s in series.iter().filter(|s| s.mark == mark) {
            draw_series(chart.plotting_area(), s)?;
        }
    }
    legend(&legend_area, &series)
}

type Plot<'a> = DrawingArea<BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_series(area: &Plot<'_>, s: &Series) -> DrawResult {
    match s.mark {
        Mark::MainLine => {
            area.draw(&PathElement::new(s.points.clone(), s.color.stroke_width(3))).map_err(text)?;
            for p in &s.points {
                area.draw(&Circle::new(*p, 4, s.color.filled())).map_err(text)?;
            }
        }
        Mark::Line => area.draw(&PathElement::new(s.points.clone(), s.color.stroke_width(2))).map_err(text)?,
        // A ring, so the evaluation's dot at the same place stays visible.
        Mark::Point => {
            for p in &s.points {
                area.draw(&Circle::new(*p, 9, s.color.stroke_width(3))).map_err(text)?;
            }
        }
    }
    Ok(())
}

/// One row per series below the chart: a sample of its line or mark, and its label.
fn legend(area: &Area<'_>, series: &[Series]) -> DrawResult {
    let font = TextStyle::from((FONT_NAME, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, s) in series.iter().enumerate() {
        let y = (8 + LEGEND_ROW / 2 + LEGEND_ROW * i as u32) as i32;
        let (x0, x1) = (96, 136);
        match s.mark {
            Mark::MainLine => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], s.color.stroke_width(3))).map_err(text)?;
                area.draw(&Circle::new(((x0 + x1) / 2, y), 4, s.color.filled())).map_err(text)?;
            }
            Mark::Line => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], s.color.stroke_width(2))).map_err(text)?
            }
            Mark::Point => {
                area.draw(&Circle::new(((x0 + x1) / 2, y), 9, s.color.stroke_width(3))).map_err(text)?;
            }
        }
        area.draw(&Text::new(s.label.clone(), (x1 + 14, y), font.clone())).map_err(text)?;
    }
    Ok(())
}
