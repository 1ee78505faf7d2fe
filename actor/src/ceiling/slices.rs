//! The ceiling's verdicts cut by what was drawn: for each drawn range of
//! `[randomisation]`, its four quarters (by the range, not by the sample),
//! and each path direction; per slice the draws in it, how many were
//! pickable (the ceiling there) and how many the judged policy picked.

use serde::Serialize;

use grasp_protocol::config::{Config, RandomisationConfig};

use super::DrawVerdict;
use crate::env::nominal_vertex;

/// One slice of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SliceRow {
    /// The drawn quantity (`[randomisation]`'s key, or `path_direction`).
    pub parameter: String,
    /// The slice's range in the key's units (a direction: [d, d]).
    pub range: [f64; 2],
    /// Draws that fell in it.
    pub draws: u64,
    /// Of those, how many something picked.
    pub pickable: u64,
    /// Of those, how many the judged policy picked (`None`: none was judged).
    pub judged: Option<u64>,
}

impl SliceRow {
    /// The ceiling in the slice: pickable / draws.
    pub fn ceiling(&self) -> f64 {
        self.pickable as f64 / self.draws.max(1) as f64
    }

    /// What the judged policy picked of what can be picked there.
    pub fn judged_of_pickable(&self) -> Option<f64> {
        self.judged.map(|j| j as f64 / self.pickable.max(1) as f64)
    }
}

/// A drawn quantity: its key, its range, and its value in a draw.
struct Quantity {
    key: &'static str,
    range: [f64; 2],
    value: Box<dyn Fn(&DrawVerdict) -> f64>,
}

/// The quantities `r` draws, as slices can read them back from a verdict.
fn quantities(config: &Config, r: &RandomisationConfig) -> Vec<Quantity> {
    let nominal = nominal_vertex(config);
    let (nx, ny) = (nominal.x, nominal.y);
    vec![
        Quantity {
            key: "end_effector_friction",
            range: r.end_effector_friction,
            value: Box::new(|v| v.draw.end_effector_friction),
        },
        Quantity { key: "desk_friction", range: r.desk_friction, value: Box::new(|v| v.draw.desk_friction) },
        Quantity { key: "cuboid_side_m", range: r.cuboid_side_m, value: Box::new(|v| v.draw.cuboid_size_m[0]) },
        Quantity { key: "cuboid_length_m", range: r.cuboid_length_m, value: Box::new(|v| v.draw.cuboid_size_m[2]) },
        Quantity { key: "cuboid_mass_kg", range: r.cuboid_mass_kg, value: Box::new(|v| v.draw.cuboid_mass_kg) },
        Quantity {
            key: "start_offset_x_m",
            range: r.start_offset_x_m,
            value: Box::new(move |v| v.draw.path.vertex_m[0] - nx),
        },
        Quantity {
            key: "start_offset_y_m",
            range: r.start_offset_y_m,
            value: Box::new(move |v| v.draw.path.vertex_m[1] - ny),
        },
        Quantity {
            key: "start_yaw_deg",
            range: r.start_yaw_deg,
            value: Box::new(|v| v.draw.path.yaw_rad.to_degrees()),
        },
        Quantity {
            key: "path_curvature_per_m",
            range: r.path_curvature_per_m,
            value: Box::new(|v| v.draw.path.curvature_per_m),
        },
    ]
}

/// The slices of `verdicts` (drawn from `config`'s `[randomisation]`; empty
/// without one): four quarters of every drawn range that is not a single
/// value, then each path direction that occurs.
pub fn slices(config: &Config, verdicts: &[DrawVerdict]) -> Vec<SliceRow> {
    let Some(r) = &config.randomisation else { return Vec::new() };
    let mut rows = Vec::new();
    let count = |parameter: String, range: [f64; 2], inside: &dyn Fn(&DrawVerdict) -> bool| {
        let in_slice: Vec<&DrawVerdict> = verdicts.iter().filter(|v| inside(v)).collect();
        let judged = in_slice.iter().map(|v| v.judged).collect::<Option<Vec<bool>>>();
        SliceRow {
            parameter,
            range,
            draws: in_slice.len() as u64,
            pickable: in_slice.iter().filter(|v| v.picked_by.is_some()).count() as u64,
            judged: judged.map(|j| j.iter().filter(|&&p| p).count() as u64),
        }
    };
    for q in quantities(config, r) {
        let [lo, hi] = q.range;
        if hi <= lo {
            continue;
        }
        let width = (hi - lo) / 4.0;
        for k in 0..4 {
            let (a, b) = (lo + width * k as f64, if k == 3 { hi } else { lo + width * (k + 1) as f64 });
            // Quarters are [a, b), the last [a, b]; a draw is never in two.
            let inside = |v: &DrawVerdict| {
                let x = (q.value)(v);
                x >= a && (x < b || (k == 3 && x <= b))
            };
            rows.push(count(q.key.to_owned(), [a, b], &inside));
        }
    }
    for direction in [1.0, -1.0] {
        let row = count("path_direction".to_owned(), [direction, direction], &|v| v.draw.path.direction == direction);
        if row.draws > 0 {
            rows.push(row);
        }
    }
    rows
}

/// The whole search in one line: draws, how many were pickable and by what.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CeilingSummary {
    /// Draws searched.
    pub draws: u64,
    /// Draws something picked.
    pub pickable: u64,
    /// pickable / draws: C.
    pub ceiling: f64,
    /// Draws the scripted controller of `[scripted]` picked.
    pub by_scripted: u64,
    /// Draws a given policy picked (the scripted controller did not).
    pub by_policy: u64,
    /// Draws only a searched schedule picked.
    pub by_search: u64,
    /// Episodes run in all (the search's cost).
    pub episodes_run: u64,
    /// Draws the judged policy picked (`None`: none judged).
    pub judged: Option<u64>,
}

/// [`CeilingSummary`] of `verdicts`.
pub fn summary(verdicts: &[DrawVerdict]) -> CeilingSummary {
    use super::Picker;
    let by =
        |f: &dyn Fn(&Picker) -> bool| verdicts.iter().filter(|v| v.picked_by.as_ref().is_some_and(f)).count() as u64;
    let pickable = verdicts.iter().filter(|v| v.picked_by.is_some()).count() as u64;
    let judged = verdicts.iter().map(|v| v.judged).collect::<Option<Vec<bool>>>();
    CeilingSummary {
        draws: verdicts.len() as u64,
        pickable,
        ceiling: pickable as f64 / verdicts.len().max(1) as f64,
        by_scripted: by(&|p| matches!(p, Picker::Scripted)),
        by_policy: by(&|p| matches!(p, Picker::Policy { .. })),
        by_search: by(&|p| matches!(p, Picker::Search { .. })),
        episodes_run: verdicts.iter().map(|v| u64::from(v.episodes_run)).sum(),
        judged: judged.map(|j| j.iter().filter(|&&p| p).count() as u64),
    }
}

/// The table as Markdown: one row per slice, the ceiling there and, when a
/// policy was judged, what it picked and its share of the pickable draws.
pub fn markdown(summary: &CeilingSummary, rows: &[SliceRow]) -> String {
    let mut out = String::new();
    let judged = summary.judged.is_some();
    out.push_str(&format!(
        "ceiling C = {:.3}: {} of {} draws pickable (scripted {}, a given policy {}, the search {}; {} episodes run)\n",
        summary.ceiling,
        summary.pickable,
        summary.draws,
        summary.by_scripted,
        summary.by_policy,
        summary.by_search,
        summary.episodes_run
    ));
    if let Some(j) = summary.judged {
        out.push_str(&format!(
            "judged policy: {} of {} draws ({:.3}), {:.3} of the pickable\n",
            j,
            summary.draws,
            j as f64 / summary.draws.max(1) as f64,
            j as f64 / summary.pickable.max(1) as f64
        ));
    }
    out.push('\n');
    if judged {
        out.push_str("| drawn | slice | draws | pickable (ceiling) | policy picks | policy / pickable |\n|---|---|---|---|---|---|\n");
    } else {
        out.push_str("| drawn | slice | draws | pickable (ceiling) |\n|---|---|---|---|\n");
    }
    for r in rows {
        let slice = if r.parameter == "path_direction" {
            if r.range[0] > 0.0 {
                "+s".to_owned()
            } else {
                "−s".to_owned()
            }
        } else {
            format!("{:.3}–{:.3}", r.range[0], r.range[1])
        };
        out.push_str(&format!("| `{}` | {slice} | {} | {} ({:.3}) |", r.parameter, r.draws, r.pickable, r.ceiling()));
        if let (Some(j), Some(share)) = (r.judged, r.judged_of_pickable()) {
            out.push_str(&format!(" {j} | {share:.3} |"));
        }
        out.push('\n');
    }
    out
}
