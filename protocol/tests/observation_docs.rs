//! The observation table of docs/simulation.md is the presets' field list
//! (`ObservationPreset::fields`, the one definition of the order), written
//! out: this test fails when the two disagree and prints the table to paste.

use std::path::Path;

use grasp_protocol::config::{ObservationField, ObservationPreset};

const BEGIN: &str = "<!-- observation table: generated from protocol::config::ObservationPreset::fields -->";
const END: &str = "<!-- end of observation table -->";

/// The table as docs/simulation.md must hold it.
fn expected_table() -> String {
    let mut out = String::from("| name | meaning |");
    for preset in ObservationPreset::ALL {
        out.push_str(&format!(" `{}` |", preset.name()));
    }
    out.push_str("\n|---|---|");
    out.push_str(&"---|".repeat(ObservationPreset::ALL.len()));
    out.push('\n');
    // Fields in the order of the widest preset that has them, then the rest.
    let mut order: Vec<ObservationField> = Vec::new();
    for preset in ObservationPreset::ALL.iter().rev() {
        for f in preset.fields() {
            if !order.contains(f) {
                order.push(*f);
            }
        }
    }
    for f in ObservationField::ALL {
        if !order.contains(f) {
            order.push(*f);
        }
    }
    for f in order {
        out.push_str(&format!("| `{}` | {} |", f.name(), f.meaning()));
        for preset in ObservationPreset::ALL {
            let cell = preset.fields().iter().position(|g| *g == f).map_or(String::new(), |i| i.to_string());
            out.push_str(&format!(" {cell} |"));
        }
        out.push('\n');
    }
    out
}

#[test]
fn the_simulation_doc_lists_every_observation_entry_in_the_presets_order() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/simulation.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let start = doc
        .find(BEGIN)
        .map(|i| i + BEGIN.len() + 1)
        .expect("docs/simulation.md has the observation table's opening marker");
    let end = doc[start..].find(END).map(|i| start + i).expect("docs/simulation.md closes the observation table");
    let found = &doc[start..end];
    let expected = expected_table();
    assert_eq!(found, expected, "docs/simulation.md's observation table is out of date; replace it by:\n{expected}");
}
