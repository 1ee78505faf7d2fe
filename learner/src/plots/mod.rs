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

use crate::metrics::{self, IterationMetrics};
use crate::records::{EvaluationRecord, FinalEvaluation};
use crate::run_dir::RunDir;

mod axes;
mod canvas;
mod panels;
mod progress;
pub mod sweep;

pub use canvas::PlotError;
use canvas::{register, write_png};
use panels::{losses_chart, throughput_chart};
use progress::{progress_chart, Measure, StepAxis};

/// Size of a one-chart plot (pixels).
const CHART_SIZE: (u32, u32) = (1000, 620);
/// Size of `losses.png` (pixels).
const LOSSES_SIZE: (u32, u32) = (1200, 1000);
/// Size of `throughput.png` (pixels).
const THROUGHPUT_SIZE: (u32, u32) = (1000, 760);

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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use grasp_protocol::evaluation::EvaluationTotals;
    use plotters::style::RGBColor;

    use super::axes::{short_number, steps_label};
    use super::canvas::{EVALUATION, FINAL, PANEL, TRAINING};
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
