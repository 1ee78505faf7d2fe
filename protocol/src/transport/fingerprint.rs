//! The protocol fingerprint: a hash of every message layout (sizes,
//! alignments, field offsets), the fixed dimensions and the observation
//! preset. Two processes talk only if their fingerprints are equal.

use core::mem::{align_of, offset_of, size_of};

use crate::config::{ObservationPreset, ACTION_DIM, MAX_OBSERVATION_DIM};

use super::messages::{
    BatchHeader, ControlMessage, EpisodeStats, EvalResult, NormaliserStats, Transition, WeightsHeader,
    MAX_TRUNCATIONS_PER_BATCH,
};

/// Bumped by hand when a field's meaning changes without its layout changing.
pub const PROTOCOL_VERSION: u64 = 3;

/// The fingerprint of this build's message layouts for `preset`.
pub fn protocol_fingerprint(preset: ObservationPreset) -> u64 {
    let mut h = Fnv1a::new();
    h.u64(PROTOCOL_VERSION);
    h.u64(MAX_OBSERVATION_DIM as u64);
    h.u64(ACTION_DIM as u64);
    h.u64(MAX_TRUNCATIONS_PER_BATCH as u64);
    h.bytes(preset.name().as_bytes());
    h.u64(preset.dim() as u64);
    macro_rules! layout {
        ($t:ty; $($field:ident),*) => {
            h.bytes(stringify!($t).as_bytes());
            h.u64(size_of::<$t>() as u64);
            h.u64(align_of::<$t>() as u64);
            $( h.bytes(stringify!($field).as_bytes()); h.u64(offset_of!($t, $field) as u64); )*
        };
    }
    layout!(Transition; observation, action, log_prob, reward, terminal, truncated, reserved);
    layout!(EpisodeStats; episodes, successes, return_sum, length_sum_steps);
    layout!(BatchHeader; fingerprint, actor_id, observation_dim, sequence, policy_version, transitions, truncations,
        episodes, final_observation, loan_time_ns, truncated_next_observations);
    layout!(NormaliserStats; count, mean, var);
    layout!(WeightsHeader; fingerprint, policy_version, weight_layout, weight_count, normaliser, loan_time_ns);
    layout!(ControlMessage; fingerprint, sequence, kind, actor_id, policy_version, count, request_id, first_episode);
    layout!(EvalResult; fingerprint, request_id, policy_version, actor_id, reserved, episodes, successes, return_sum,
        length_sum_steps);
    h.finish()
}

/// 64-bit FNV-1a: small, stable across builds and platforms.
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // A separator, so ("ab", "c") and ("a", "bc") differ.
        self.0 ^= 0xff;
        self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
    }

    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_different_fingerprints() {
        assert_ne!(protocol_fingerprint(ObservationPreset::Report), protocol_fingerprint(ObservationPreset::Full));
    }

    #[test]
    fn fingerprint_is_deterministic() {
        assert_eq!(protocol_fingerprint(ObservationPreset::Report), protocol_fingerprint(ObservationPreset::Report));
    }

    #[test]
    fn layouts_have_no_implicit_padding() {
        // Every byte of a message is a named field: nothing uninitialised
        // crosses the process boundary.
        assert_eq!(size_of::<Transition>(), 4 * (MAX_OBSERVATION_DIM + ACTION_DIM + 2) + 4);
        assert_eq!(size_of::<Transition>(), 84);
        assert_eq!(size_of::<EpisodeStats>(), 24);
        assert_eq!(
            size_of::<BatchHeader>(),
            40 + 24 + 4 * MAX_OBSERVATION_DIM + 8 + 4 * MAX_OBSERVATION_DIM * MAX_TRUNCATIONS_PER_BATCH
        );
        assert_eq!(size_of::<NormaliserStats>(), 8 + 8 * MAX_OBSERVATION_DIM);
        assert_eq!(size_of::<WeightsHeader>(), 32 + size_of::<NormaliserStats>() + 8);
        assert_eq!(size_of::<ControlMessage>(), 56);
        assert_eq!(size_of::<super::super::messages::EvalResult>(), 64);
    }
}
