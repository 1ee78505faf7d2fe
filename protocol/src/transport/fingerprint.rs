//! The protocol fingerprint: a hash of every message layout (sizes,
//! alignments, field offsets), the fixed dimensions and the observation
//! preset. Two processes talk only if their fingerprints are equal.

use core::mem::{align_of, offset_of, size_of};

use crate::config::{ObservationPreset, ACTION_DIM, MAX_OBSERVATION_DIM, PRIVILEGED_DIM, PRIVILEGED_FIELDS};
use crate::evaluation::{EndCounts, EvaluationTotals};
use crate::hash::Fnv1a64;

#[cfg(test)]
use super::messages::HOST_NAME_BYTES;
use super::messages::{
    BatchHeader, ControlKind, ControlMessage, EpisodeStats, EvalResult, NormaliserStats, RenderHeader, Transition,
    WeightsHeader, GIF_SIGNATURE, MAX_TRUNCATIONS_PER_BATCH,
};

/// Bumped by hand when a field's meaning changes without its layout changing.
pub const PROTOCOL_VERSION: u64 = 6;

/// The fingerprint of this build's message layouts for `preset`.
pub fn protocol_fingerprint(preset: ObservationPreset) -> u64 {
    let mut h = Fnv1a64::new();
    h.write_u64_field(PROTOCOL_VERSION);
    h.write_u64_field(MAX_OBSERVATION_DIM as u64);
    h.write_u64_field(ACTION_DIM as u64);
    h.write_u64_field(MAX_TRUNCATIONS_PER_BATCH as u64);
    // What each privileged entry means, in order.
    h.write_u64_field(PRIVILEGED_DIM as u64);
    for (name, _) in PRIVILEGED_FIELDS {
        h.write_field(name.as_bytes());
    }
    h.write_field(preset.name().as_bytes());
    h.write_u64_field(preset.dim() as u64);
    // The entries' order is part of what the policy reads.
    for field in preset.fields() {
        h.write_field(field.name().as_bytes());
    }
    macro_rules! layout {
        ($t:ty; $($field:ident),*) => {
            h.write_field(stringify!($t).as_bytes());
            h.write_u64_field(size_of::<$t>() as u64);
            h.write_u64_field(align_of::<$t>() as u64);
            $( h.write_field(stringify!($field).as_bytes()); h.write_u64_field(offset_of!($t, $field) as u64); )*
        };
    }
    layout!(Transition; observation, action, log_prob, reward, terminal, truncated, reserved, privileged);
    layout!(EpisodeStats; episodes, successes, return_sum, length_sum_steps);
    layout!(BatchHeader; fingerprint, actor_id, observation_dim, sequence, policy_version, transitions, truncations,
        episodes, final_observation, loan_time_ns, truncated_next_observations, send_time_ns, port_id, host, replayed,
        reserved);
    layout!(NormaliserStats; count, clip, epsilon, enabled, reserved, mean, var);
    layout!(WeightsHeader; fingerprint, policy_version, weight_layout, weight_count, normaliser, loan_time_ns);
    layout!(ControlMessage; fingerprint, sequence, kind, actor_id, policy_version, count, request_id, first_episode,
        seed_base, seed_stream, seed_purpose, scene, end_effector_friction);
    layout!(EndCounts; success, fell, time_limit, physics_blow_up, invalid_action);
    layout!(EvaluationTotals; episodes, return_sum, length_sum_steps, ends);
    layout!(EvalResult; fingerprint, request_id, policy_version, actor_id, reserved, totals);
    layout!(RenderHeader; fingerprint, request_id, policy_version, byte_count, actor_id, frames);
    h.write_field(GIF_SIGNATURE);
    // What each control kind's wire value means is part of the protocol too.
    for kind in ControlKind::ALL {
        h.write_field(format!("{kind:?}").as_bytes());
        h.write_u64_field(u64::from(kind.wire()));
    }
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_different_fingerprints() {
        assert_ne!(protocol_fingerprint(ObservationPreset::Report), protocol_fingerprint(ObservationPreset::Full));
    }

    /// This build's fingerprints, pinned by hand: a change of layout,
    /// dimension or [`PROTOCOL_VERSION`] fails here until the pin is
    /// updated, so none goes unnoticed.
    const PINNED: [(ObservationPreset, u64); 6] = [
        (ObservationPreset::Report, 0x10dd_021f_cc71_378a),
        (ObservationPreset::Full, 0x625c_24eb_14a3_87dd),
        (ObservationPreset::Robust, 0xc691_4e36_b2ef_bd7a),
        (ObservationPreset::RobustMotion, 0x8bd3_e455_3ed3_19b9),
        (ObservationPreset::RobustMirrored, 0xd2ac_aec9_ba11_2688),
        (ObservationPreset::RobustHistory, 0x942d_2b70_9dfc_e666),
    ];

    #[test]
    fn fingerprints_match_their_pinned_values() {
        let wrong: Vec<String> = PINNED
            .iter()
            .filter(|(preset, pinned)| protocol_fingerprint(*preset) != *pinned)
            .map(|(preset, pinned)| {
                format!("{preset:?} is {:#018x}, pinned {pinned:#018x}", protocol_fingerprint(*preset))
            })
            .collect();
        assert!(
            wrong.is_empty(),
            "protocol fingerprints changed ({}): a message layout, a fixed dimension or PROTOCOL_VERSION changed. If \
             that was meant, pin the new values here (processes of the old and new build now refuse each other); a \
             field whose meaning changed without its layout needs a PROTOCOL_VERSION bump as well",
            wrong.join("; ")
        );
        assert_eq!(PINNED.len(), ObservationPreset::ALL.len(), "every preset is pinned");
    }

    #[test]
    fn layouts_have_no_implicit_padding() {
        // Every byte of a message is a named field: nothing uninitialised
        // crosses the process boundary.
        assert_eq!(size_of::<Transition>(), 4 * (MAX_OBSERVATION_DIM + ACTION_DIM + 2) + 4 + 4 * PRIVILEGED_DIM);
        assert_eq!(size_of::<Transition>(), 164);
        assert_eq!(size_of::<EpisodeStats>(), 24);
        assert_eq!(
            size_of::<BatchHeader>(),
            40 + 24
                + 4 * MAX_OBSERVATION_DIM
                + 8
                + 4 * MAX_OBSERVATION_DIM * MAX_TRUNCATIONS_PER_BATCH
                + 8
                + 8
                + HOST_NAME_BYTES
                + 8
        );
        assert_eq!(size_of::<NormaliserStats>(), 32 + 8 * MAX_OBSERVATION_DIM);
        assert_eq!(size_of::<WeightsHeader>(), 32 + size_of::<NormaliserStats>() + 8);
        assert_eq!(size_of::<ControlMessage>(), 88);
        assert_eq!(size_of::<EndCounts>(), 40);
        assert_eq!(size_of::<EvaluationTotals>(), 64);
        assert_eq!(size_of::<EvalResult>(), 32 + 64);
        assert_eq!(size_of::<RenderHeader>(), 40);
    }
}
