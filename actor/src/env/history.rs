//! Entries of the previous control step (`robust_history`): each
//! [`ObservationField::previous_of`] entry repeats its base entry of the
//! last observation, as the policy saw it (noise and mirroring included).

use grasp_protocol::config::{ObservationField, ObservationPreset, MAX_OBSERVATION_DIM};

/// Fills the repeated entries of `out`, an observation of `preset` whose
/// own entries are complete (noise applied): from `previous`, the
/// observation one control step earlier, or from `out` itself at an
/// episode's start (`previous` is `None`), when there is no earlier step.
pub fn repeat_previous(
    preset: ObservationPreset,
    previous: Option<&[f32; MAX_OBSERVATION_DIM]>,
    out: &mut [f32; MAX_OBSERVATION_DIM],
) {
    let fields = preset.fields();
    for (i, field) in fields.iter().enumerate() {
        let Some(base) = field.previous_of() else { continue };
        let j = index_of(fields, base);
        out[i] = previous.map_or(out[j], |p| p[j]);
    }
}

/// Where `base` sits in `fields` (a preset has the base of every entry it
/// repeats: `protocol::config::observation`'s tests).
fn index_of(fields: &[ObservationField], base: ObservationField) -> usize {
    fields.iter().position(|f| *f == base).expect("a preset holds the base of every entry it repeats")
}
