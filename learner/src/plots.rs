//! PNG plots of a run in `RUN_DIR/plots/`, redrawn from the run directory's
//! records every `ppo.run.plot_every_iterations`, at the last iteration and,
//! for a distributed run, once more after the final evaluation:
//!
//! | file | shows |
//! |---|---|
//! | `success_rate.png` | the evaluations' success rate (deterministic policy, the Gaussian's mean; `evaluations.jsonl`) as the main line, the training episodes' (sampled policy; `metrics.jsonl`) beside it, and the final evaluation on held-out starts as a marked point |
//! | `return.png` | the same for the mean undiscounted episode return |
//! | `losses.png` | one panel each: policy loss, value loss, entropy, approx. KL, clip fraction, explained variance |
//! | `throughput.png` | samples per second of iteration time, and the policy lag of the samples used (mean and max) |
//!
//! The x axis is the iteration; `success_rate.png` and `return.png` also
//! carry the environment steps on a top axis (from `metrics.jsonl`, exact at
//! every iteration), rather than a second panel that would repeat the same
//! lines: both counts grow together, and one chart keeps the evaluation and
//! training lines side by side. Text uses the DejaVu Sans font embedded in
//! the binary (`assets/fonts`, shared with the actor's animations), so no system font is looked up.

use std::path::{Path, PathBuf};
use std::sync::Once;

use grasp_protocol::evaluation::EvaluationTotals;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use crate::distributed::EvaluationRecord;
use crate::metrics::{self, IterationMetrics};
use crate::run_dir::RunDir;

pub mod sweep;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
pub(crate) const FONT_NAME: &str = "sans-serif";
/// Size of a one-chart plot (pixels).
const CHART_SIZE: (u32, u32) = (1000, 620);
/// Size of `losses.png` (pixels).
const LOSSES_SIZE: (u32, u32) = (1200, 1000);
/// Size of `throughput.png` (pixels).
const THROUGHPUT_SIZE: (u32, u32) = (1000, 760);
/// Legend rows below a chart (pixels each).
const LEGEND_ROW: u32 = 24;

const EVALUATION: RGBColor = RGBColor(31, 119, 180);
const TRAINING: RGBColor = RGBColor(255, 127, 14);
const FINAL: RGBColor = RGBColor(214, 39, 40);
const PANEL: RGBColor = RGBColor(44, 110, 73);
const SECOND: RGBColor = RGBColor(148, 103, 189);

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

/// The final evaluation of a run (the held-out episodes of `summary.json`),
/// drawn as a marked point at the run's last iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalEvaluation {
    /// The run's last iteration.
    pub iteration: u64,
    /// Environment steps trained on by then.
    pub env_steps: u64,
    /// What the episodes gave.
    pub result: EvaluationTotals,
}

/// What the plots are drawn from.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Every iteration's metrics (`metrics.jsonl`).
    pub iterations: Vec<IterationMetrics>,
    /// Every evaluation during training (`evaluations.jsonl`).
    pub evaluations: Vec<EvaluationRecord>,
    /// The final evaluation, once it ran.
    pub final_eval: Option<FinalEvaluation>,
}

pub(crate) fn register() {
    REGISTER.call_once(|| {
        // The embedded font is a valid TrueType file; a failure here would be
        // a build defect, caught by the plot tests.
        let _ = register_font(FONT_NAME, FontStyle::Normal, FONT);
    });
}

/// Draws every plot of the run in `dir` from its `metrics.jsonl` and
/// `evaluations.jsonl`, with `final_eval` when the run has one.
pub fn draw_run(dir: &RunDir, final_eval: Option<&FinalEvaluation>) -> Result<(), PlotError> {
    let read_error = |path: PathBuf| move |e: metrics::MetricsError| PlotError { path, message: e.to_string() };
    let data = PlotData {
        iterations: metrics::read_all(&dir.metrics()).map_err(read_error(dir.metrics()))?,
        evaluations: metrics::read_lines(&dir.evaluations()).map_err(read_error(dir.evaluations()))?,
        final_eval: final_eval.copied(),
    };
    draw_all(&data, &dir.plots())
}

/// Draws every plot of `data` into `folder` (created if missing).
pub fn draw_all(data: &PlotData, folder: &Path) -> Result<(), PlotError> {
    register();
    std::fs::create_dir_all(folder).map_err(|e| PlotError { path: folder.to_owned(), message: e.to_string() })?;
    let axis = StepAxis::of(&data.iterations);
    for kind in [Measure::SuccessRate, Measure::Return] {
        let path = folder.join(kind.file());
        write_png(&path, CHART_SIZE, |root| progress_chart(root, data, kind, &axis))?;
    }
    write_png(&folder.join("losses.png"), LOSSES_SIZE, |root| losses_chart(root, &data.iterations))?;
    write_png(&folder.join("throughput.png"), THROUGHPUT_SIZE, |root| throughput_chart(root, &data.iterations))
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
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

pub(crate) fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Environment steps at an iteration, interpolated between the recorded
/// iterations (exact at each), for the top axis.
struct StepAxis {
    /// (iteration, env steps), from (0, 0).
    points: Vec<(f64, f64)>,
}

impl StepAxis {
    fn of(history: &[IterationMetrics]) -> Self {
        let mut points = vec![(0.0, 0.0)];
        points.extend(history.iter().map(|m| (m.iteration as f64, m.env_steps as f64)));
        Self { points }
    }

    fn at(&self, iteration: f64) -> f64 {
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
enum Measure {
    SuccessRate,
    Return,
}

impl Measure {
    fn file(self) -> &'static str {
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
enum Mark {
    /// A thick line with a dot at every point: the main result.
    MainLine,
    /// A thin line.
    Line,
    /// One large ring.
    Point,
}

struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    mark: Mark,
}

/// `success_rate.png` or `return.png`.
fn progress_chart(root: &Area<'_>, data: &PlotData, kind: Measure, axis: &StepAxis) -> DrawResult {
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
fn losses_chart(root: &Area<'_>, history: &[IterationMetrics]) -> DrawResult {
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
fn throughput_chart(root: &Area<'_>, history: &[IterationMetrics]) -> DrawResult {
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
fn draw_axes(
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
fn x_extent(last: u64) -> f64 {
    let last = last.max(1) as f64;
    last + (0.03 * last).max(0.5)
}

/// A y range holding `values` with 5 % to spare; (0, 1) when there are none.
fn y_extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
fn short_number(v: f64) -> String {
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
fn steps_label(v: f64) -> String {
    if v >= 1e6 {
        format!("{:.2}M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.1}k", v / 1e3)
    } else {
        format!("{v:.0}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_axis_is_exact_at_recorded_iterations_and_linear_between() {
        let history: Vec<IterationMetrics> = (1..=3).map(|i| sample_metrics(i, i * 100 + i * i)).collect();
        let axis = StepAxis::of(&history);
        assert_eq!(axis.at(0.0), 0.0);
        assert_eq!(axis.at(2.0), 204.0);
        assert_eq!(axis.at(2.5), 204.0 + 0.5 * (309.0 - 204.0));
        assert_eq!(axis.at(3.0), 309.0);
        assert_eq!(StepAxis::of(&[]).at(5.0), 0.0);
        assert_eq!(steps_label(51_200.0), "51.2k");
        assert_eq!(steps_label(1_024_000.0), "1.02M");
        assert_eq!(short_number(0.0003), "3.0e-4");
        assert_eq!(short_number(0.25), "0.25");
        assert_eq!(short_number(3288.0), "3288");
    }

    /// Pixels of `png` exactly of `color`.
    fn pixels_of(png: &Path, color: RGBColor) -> usize {
        let mut reader =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png).unwrap())).read_info().unwrap();
        let mut buffer = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut buffer).unwrap();
        assert_eq!(frame.color_type, png::ColorType::Rgb, "{}", png.display());
        buffer[..frame.buffer_size()].chunks(3).filter(|p| p == &[color.0, color.1, color.2]).count()
    }

    #[test]
    fn evaluations_are_the_main_line_the_final_one_a_marked_point_and_a_run_without_them_still_draws() {
        let dir = tempfile::tempdir().unwrap();
        let iterations: Vec<IterationMetrics> = (1..=20).map(|i| sample_metrics(i, i * 1024)).collect();
        let mut totals = EvaluationTotals::default();
        totals.record(grasp_protocol::evaluation::EpisodeOutcome::Success, 2000.0, 26);
        totals.record(grasp_protocol::evaluation::EpisodeOutcome::Fell, -30.0, 10);
        let request =
            grasp_protocol::evaluation::EvaluationRequest::first(grasp_protocol::seeds::SeedSet::evaluation(1), 2);
        let evaluations = (1..=4)
            .map(|k| EvaluationRecord {
                iteration: 5 * k,
                env_steps: 5 * k * 1024,
                wall_s: k as f64,
                policy_version: 5 * k,
                request,
                result: totals,
            })
            .collect();
        let final_eval = Some(FinalEvaluation { iteration: 20, env_steps: 20 * 1024, result: totals });

        let without = dir.path().join("without");
        draw_all(&PlotData { iterations: iterations.clone(), ..PlotData::default() }, &without).unwrap();
        let with = dir.path().join("with");
        draw_all(&PlotData { iterations, evaluations, final_eval }, &with).unwrap();
        for name in ["success_rate.png", "return.png"] {
            let (before, after) = (without.join(name), with.join(name));
            assert!(pixels_of(&before, TRAINING) > 500, "{name}: the training line is drawn");
            assert_eq!(pixels_of(&before, EVALUATION), 0, "{name}: no evaluation line without evaluations");
            assert_eq!(pixels_of(&before, FINAL), 0, "{name}: no final point before the final evaluation");
            assert!(pixels_of(&after, EVALUATION) > 500, "{name}: the evaluation line");
            assert!(pixels_of(&after, FINAL) > 100, "{name}: the final point");
            assert!(pixels_of(&after, TRAINING) > 500, "{name}: the training line beside it");
        }
        for name in ["losses.png", "throughput.png"] {
            assert!(pixels_of(&with.join(name), PANEL) > 1000, "{name} has its lines");
        }
    }

    fn sample_metrics(iteration: u64, env_steps: u64) -> IterationMetrics {
        serde_json::from_value(serde_json::json!({
            "iteration": iteration, "policy_version": iteration, "env_steps": env_steps, "samples": 100,
            "charts": {"episodes": 2, "episode_return_mean": iteration as f64, "episode_length_mean": 10.0,
                       "success_rate": 0.25, "step_size": 0.0003, "policy_lag_mean": 0.5, "policy_lag_max": 1},
            "losses": {"policy_loss": -0.01, "value_loss": 2.5, "entropy": 1.4, "approx_kl": 0.002,
                       "clip_fraction": 0.1, "explained_variance": -5.0, "grad_norm": 0.7, "minibatches": 40},
            "time": {"collect_s": 0.1, "update_s": 0.2, "iteration_s": 0.3, "samples_per_s": 333.3}
        }))
        .unwrap()
    }
}
