//! `sweep.png` (and one PNG per other knob): a sweep of `deploy/sweep.sh`
//! (`learner plot-sweep`), drawn from the JSON lines of `actor sweep`
//! ([`SweepPoint`]).
//!
//! Three panels against the swept [`Knob`] (the cuboid–end-effector
//! friction μ, the joint acceleration limit, the action delay), one line per
//! series: the success rate; the tool point's progress along the planned
//! path before the cuboid left the desk (median of the successful episodes,
//! with their 10th–90th percentile as a bar); the end effector's peak
//! angular speed (the same). A point without successful episodes has no
//! mark in the lower two panels.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

use grasp_protocol::sweep::{Knob, Spread, SweepPoint};
use plotters::prelude::*;

use super::axes::draw_legend;
use super::canvas::{register, text, write_png, Area, DrawResult, PlotError, FONT_NAME};

/// Size of `sweep.png` (pixels).
const SWEEP_SIZE: (u32, u32) = (1000, 1150);
/// One color per series, in the order they first appear.
const PALETTE: [RGBColor; 6] = [
    RGBColor(127, 127, 127),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];

/// Reading the sweep's JSON lines failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadSweepError {
    /// The file cannot be read.
    #[error("{path}: cannot read the sweep: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A line is not a sweep point.
    #[error("{path}:{line}: not a sweep point of `actor sweep`: {message}")]
    Line {
        /// The file.
        path: PathBuf,
        /// The line number (from 1).
        line: usize,
        /// What the JSON parser said.
        message: String,
    },
    /// The file mixes the points of two knobs (one plot draws one knob).
    #[error(
        "{path}:{line}: a point of the {} sweep after points of the {} sweep: one file, one knob (deploy/sweep.sh \
         writes one file per knob)",
        found.name(),
        first.name()
    )]
    MixedKnobs {
        /// The file.
        path: PathBuf,
        /// The line number (from 1) of the first point of another knob.
        line: usize,
        /// The knob of the file's first point.
        first: Knob,
        /// The knob of that line.
        found: Knob,
    },
    /// The file holds no point.
    #[error("{path}: the sweep holds no point (run deploy/sweep.sh, or `actor sweep`, first)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Reads the sweep points of `path`, one JSON object per line (blank lines
/// skipped), all of one knob.
pub fn read(path: &Path) -> Result<Vec<SweepPoint>, ReadSweepError> {
    let io = |source| ReadSweepError::Io { path: path.to_owned(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut points: Vec<SweepPoint> = Vec::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io)?;
        if line.trim().is_empty() {
            continue;
        }
        let point: SweepPoint = serde_json::from_str(&line).map_err(|e| ReadSweepError::Line {
            path: path.to_owned(),
            line: i + 1,
            message: e.to_string(),
        })?;
        if let Some(first) = points.first().map(|p| p.knob) {
            if point.knob != first {
                return Err(ReadSweepError::MixedKnobs {
                    path: path.to_owned(),
                    line: i + 1,
                    first,
                    found: point.knob,
                });
            }
        }
        points.push(point);
    }
    if points.is_empty() {
        return Err(ReadSweepError::Empty { path: path.to_owned() });
    }
    Ok(points)
}

/// The series of `points` by label, in the order each label first appears,
/// each sorted by the knob's value.
fn series(points: &[SweepPoint]) -> Vec<(String, Vec<&SweepPoint>)> {
    let mut order: Vec<String> = Vec::new();
    let mut by_label: BTreeMap<&str, Vec<&SweepPoint>> = BTreeMap::new();
    for p in points {
        if !by_label.contains_key(p.label.as_str()) {
            order.push(p.label.clone());
        }
        by_label.entry(&p.label).or_default().push(p);
    }
    order
        .into_iter()
        .map(|label| {
            let mut s = by_label.remove(label.as_str()).unwrap_or_default();
            s.sort_by(|a, b| a.value.total_cmp(&b.value));
            (label, s)
        })
        .collect()
}

/// Draws `points` (of one knob, as [`read`] returns them) into the PNG `output`.
pub fn draw(points: &[SweepPoint], output: &Path) -> Result<(), PlotError> {
    register();
    let knob = points.first().map_or(Knob::Friction, |p| p.knob);
    let (name, axis, scale) = knob_axis(knob);
    let x_of = |p: &SweepPoint| p.value * scale;
    let series = series(points);
    let x_max = points.iter().map(x_of).fold(0.0, f64::max).max(0.1) * 1.05;
    let episodes = points.iter().map(|p| p.totals.episodes).max().unwrap_or(0);
    write_png(output, SWEEP_SIZE, |root| {
        let (title, panels) = root.split_vertically(44);
        title
            .titled(
                &format!("{name} sweep: {episodes} episodes per point, the same seeds at every value"),
                (FONT_NAME, 24),
            )
            .map_err(text)?;
        let panels = panels.split_evenly((3, 1));
        let success: Vec<(String, Vec<(f64, Spread)>)> = series
            .iter()
            .map(|(label, s)| {
                let rate = |p: &SweepPoint| {
                    let r = p.totals.success_rate();
                    Spread { mean: r, p10: r, p50: r, p90: r }
                };
                (label.clone(), s.iter().map(|p| (x_of(p), rate(p))).collect())
            })
            .collect();
        let x = (axis, x_max);
        sweep_panel(&panels[0], "success rate", "success rate", x, (0.0, 1.02), &success, true)?;
        let measure = |f: fn(&SweepPoint) -> Option<Spread>| -> Vec<(String, Vec<(f64, Spread)>)> {
            series
                .iter()
                .map(|(label, s)| (label.clone(), s.iter().filter_map(|p| f(p).map(|v| (x_of(p), v))).collect()))
                .collect()
        };
        let progress = measure(|p| p.path_progress_before_lift_off_m);
        sweep_panel(
            &panels[1],
            "tool's progress along the path before the cuboid left the desk (successes: median, 10–90 %)",
            "m",
            x,
            extent(&progress),
            &progress,
            false,
        )?;
        let speed = measure(|p| p.peak_angular_speed_rad_s);
        sweep_panel(
            &panels[2],
            "end effector's peak angular speed (successes: median, 10–90 %)",
            "rad/s",
            x,
            extent(&speed),
            &speed,
            false,
        )
    })
}

/// How a plot names `knob`: its title's name, its axis (with the unit),
/// and the factor from a point's value to its axis position (the delay is
/// drawn in ms, the others as they are).
fn knob_axis(knob: Knob) -> (&'static str, &'static str, f64) {
    match knob {
        Knob::Friction => ("Friction", "friction μ of the cuboid–end-effector pair", 1.0),
        Knob::JointAccelerationLimit => {
            ("Joint acceleration limit", "joint acceleration limit (rad/s², speedj's a)", 1.0)
        }
        Knob::ActionDelay => ("Action delay", "action delay (ms, observation to effect)", 1000.0),
    }
}

/// A y range holding every bar of `series`, from 0 if all are positive.
fn extent(series: &[(String, Vec<(f64, Spread)>)]) -> (f64, f64) {
    let values = series.iter().flat_map(|(_, s)| s.iter().flat_map(|(_, v)| [v.p10, v.p90]));
    let (lo, hi) = values.fold((0.0_f64, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.05 * (hi - lo).max(1e-3);
    (if lo < 0.0 { lo - pad } else { 0.0 }, hi + pad)
}

/// One panel: each series' medians as a line with dots, its 10–90 % as bars
/// (none for `rates`), against the knob's axis `x` (its name, its end); a
/// legend naming every series.
fn sweep_panel(
    area: &Area<'_>,
    title: &str,
    y_desc: &str,
    (x_desc, x_max): (&str, f64),
    y: (f64, f64),
    series: &[(String, Vec<(f64, Spread)>)],
    rates: bool,
) -> DrawResult {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT_NAME, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_max, y.0..y.1)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT_NAME, 13))
        .axis_desc_style((FONT_NAME, 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(text)?;
    for (i, (label, points)) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        // Series sharing a value are nudged apart so their bars stay visible.
        let dx = x_max * 0.004 * (i as f64 - 0.5 * (series.len() as f64 - 1.0));
        let line: Vec<(f64, f64)> = points.iter().map(|(x, v)| (x + dx, v.p50)).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(line.clone(), color.stroke_width(2))))
            .map_err(text)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
        chart.draw_series(line.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(text)?;
        if !rates {
            chart
                .draw_series(
                    points.iter().map(|(x, v)| PathElement::new(vec![(x + dx, v.p10), (x + dx, v.p90)], color)),
                )
                .map_err(text)?;
        }
    }
    draw_legend(&mut chart, if rates { SeriesLabelPosition::LowerRight } else { SeriesLabelPosition::UpperRight })
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationTotals};

    fn point(label: &str, friction: f64, successes: u64) -> SweepPoint {
        point_of(Knob::Friction, label, friction, successes)
    }

    fn point_of(knob: Knob, label: &str, value: f64, successes: u64) -> SweepPoint {
        let mut totals = EvaluationTotals::default();
        for i in 0..10 {
            totals.record(if i < successes { EpisodeOutcome::Success } else { EpisodeOutcome::Fell }, 1.0, 20);
        }
        let spread = (successes > 0).then_some(Spread { mean: 0.05, p10: 0.01, p50: 0.04, p90: 0.1 });
        SweepPoint {
            label: label.to_owned(),
            knob,
            value,
            seed: 0,
            totals,
            path_progress_before_lift_off_m: spread,
            tool_travel_before_lift_off_m: spread,
            peak_angular_speed_rad_s: spread.map(|_| Spread { mean: 3.0, p10: 2.0, p50: 3.0, p90: 4.0 }),
        }
    }

    #[test]
    fn a_sweep_round_trips_through_its_lines_and_draws_with_points_without_successes() {
        let dir = tempfile::tempdir().unwrap();
        let lines = dir.path().join("sweep.jsonl");
        let points = vec![point("fast", 0.7, 9), point("fast", 0.1, 0), point("robust", 0.1, 5)];
        let text: String = points.iter().map(|p| serde_json::to_string(p).unwrap() + "\n").collect();
        std::fs::write(&lines, text).unwrap();
        let read_back = read(&lines).unwrap();
        assert_eq!(read_back, points);
        let by_label = series(&read_back);
        assert_eq!(
            by_label.iter().map(|(l, s)| (l.as_str(), s.len())).collect::<Vec<_>>(),
            [("fast", 2), ("robust", 1)]
        );
        assert_eq!(by_label[0].1[0].value, 0.1, "each series is sorted by the knob's value");
        let png = dir.path().join("sweep.png");
        draw(&read_back, &png).unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
        let info = decoder.read_info().unwrap().info().clone();
        assert_eq!((info.width, info.height), SWEEP_SIZE);
    }

    #[test]
    fn a_line_that_is_not_a_sweep_point_is_named_by_its_number() {
        let dir = tempfile::tempdir().unwrap();
        let lines = dir.path().join("sweep.jsonl");
        std::fs::write(
            &lines,
            format!("{}\n\n{{\"label\": 3}}\n", serde_json::to_string(&point("a", 0.5, 1)).unwrap()),
        )
        .unwrap();
        let e = read(&lines).unwrap_err().to_string();
        assert!(e.contains("sweep.jsonl:3:"), "{e}");
        std::fs::write(&lines, "\n").unwrap();
        assert!(matches!(read(&lines), Err(ReadSweepError::Empty { .. })));
    }

    #[test]
    fn a_delay_sweep_draws_and_a_file_mixing_knobs_is_refused_at_the_first_stranger() {
        let dir = tempfile::tempdir().unwrap();
        let lines = dir.path().join("sweep_action_delay.jsonl");
        let delays = [point_of(Knob::ActionDelay, "robust", 0.0, 9), point_of(Knob::ActionDelay, "robust", 0.025, 4)];
        let text: String = delays.iter().map(|p| serde_json::to_string(p).unwrap() + "\n").collect();
        std::fs::write(&lines, &text).unwrap();
        draw(&read(&lines).unwrap(), &dir.path().join("delay.png")).unwrap();
        let mixed = text + &serde_json::to_string(&point("robust", 0.3, 1)).unwrap();
        std::fs::write(&lines, mixed).unwrap();
        match read(&lines) {
            Err(ReadSweepError::MixedKnobs { line: 3, first: Knob::ActionDelay, found: Knob::Friction, .. }) => {}
            other => panic!("expected the mixed knobs at line 3, got {other:?}"),
        }
    }
}
