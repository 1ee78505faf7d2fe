//! Entries of the previous control step (`robust_history`): each
//! [`ObservationField::previous_of`] entry repeats its base entry of the
//! last observation, as the policy saw it (noise and mirroring included).

use grasp_protocol::config::{ObservationField, ObservationPreset, MAX_OBSERVATION_DIM};

/// The entries of `preset` that repeat one of the previous step, each as
/// (its index, its base's index) in the observation; empty for a preset
/// without history. Found once per environment, not per step.
pub fn repeated_entries(preset: ObservationPreset) -> Vec<(usize, usize)> {
    let fields = preset.fields();
    fields.iter().enumerate().filter_map(|(i, f)| f.previous_of().map(|base| (i, index_of(fields, base)))).collect()
}

/// Fills the `repeated` entries ([`repeated_entries`]) of `out`, an
/// observation whose own entries are complete (noise applied): from
/// `previous`, the observation one control step earlier, or from `out`
/// itself at an episode's start (`previous` is `None`), when there is no
/// earlier step.
pub fn repeat_previous(
    repeated: &[(usize, usize)],
    previous: Option<&[f32; MAX_OBSERVATION_DIM]>,
    out: &mut [f32; MAX_OBSERVATION_DIM],
) {
    for &(i, base) in repeated {
        out[i] = previous.map_or(out[base], |p| p[base]);
    }
}

/// Where `base` sits in `fields` (a preset has the base of every entry it
/// repeats: `protocol::config::observation`'s tests).
fn index_of(fields: &[ObservationField], base: ObservationField) -> usize {
    fields.iter().position(|f| *f == base).expect("a preset holds the base of every entry it repeats")
}
