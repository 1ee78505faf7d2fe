//! Checks of what is received. A message that fails is rejected with a
//! [`Reject`] (logged by the port and counted per [`RejectKind`]), never a
//! panic: the learner goes on with the next one.
//!
//! One concern a file: the reasons and their counts (`reject.rs`), batches
//! (`batch.rs`), weights, animations and finite numbers (`values.rs`).

mod batch;
mod reject;
mod values;

pub use batch::{check_batch, check_policy_version, BatchRules};
pub use reject::{Reject, RejectCounts, RejectKind};
pub use values::{all_finite, check_render, check_weights, copy_finite};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::messages::{BatchHeader, RenderHeader, Transition, MAX_TRUNCATIONS_PER_BATCH};

    fn rules() -> BatchRules {
        BatchRules {
            fingerprint: 7,
            observation_dim: 1,
            transitions_per_batch: 4,
            max_actors: 2,
            max_abs_action: 10.0,
            reject_older_than_versions: 1,
        }
    }

    fn good() -> (BatchHeader, Vec<Transition>) {
        let mut header = BatchHeader {
            fingerprint: 7,
            observation_dim: 1,
            transitions: 4,
            policy_version: 3,
            port_id: 9,
            host: crate::transport::HostName::new("host-a").unwrap(),
            ..Default::default()
        };
        let mut slice = vec![Transition::ZERO; 4];
        for (i, t) in slice.iter_mut().enumerate() {
            t.observation[0] = i as f32;
            t.action = [0.5, -0.5];
            t.reward = -1.0;
        }
        slice[1].truncated = 1;
        header.truncations = 1;
        header.truncated_next_observations[0][0] = 2.5;
        header.episodes.record(-2.0, 2, false);
        (header, slice)
    }

    #[test]
    fn a_good_batch_passes() {
        let (h, s) = good();
        assert_eq!(check_batch(&h, &s, &rules(), Some(3)), Ok(()));
        assert_eq!(check_batch(&h, &s, &rules(), Some(4)), Ok(()));
    }

    fn kind(h: &BatchHeader, s: &[Transition], current: Option<u64>) -> RejectKind {
        check_batch(h, s, &rules(), current).expect_err("must be rejected").kind
    }

    #[test]
    fn each_fault_is_rejected_with_its_kind() {
        let (h, s) = good();
        assert_eq!(kind(&BatchHeader { fingerprint: 8, ..h }, &s, Some(3)), RejectKind::Fingerprint);
        assert_eq!(kind(&BatchHeader { actor_id: 2, ..h }, &s, Some(3)), RejectKind::ActorId);
        assert_eq!(kind(&BatchHeader { port_id: 0, ..h }, &s, Some(3)), RejectKind::Origin);
        assert_eq!(kind(&BatchHeader { host: Default::default(), ..h }, &s, Some(3)), RejectKind::Origin);
        assert_eq!(kind(&BatchHeader { replayed: 2, ..h }, &s, Some(3)), RejectKind::Malformed);
        assert_eq!(kind(&BatchHeader { reserved: 1, ..h }, &s, Some(3)), RejectKind::Malformed);
        assert!(
            check_batch(&BatchHeader { replayed: 1, ..h }, &s, &rules(), Some(3)).is_ok(),
            "a replay's batch passes"
        );
        assert_eq!(kind(&BatchHeader { transitions: 5, ..h }, &s, Some(3)), RejectKind::Size);
        assert_eq!(kind(&BatchHeader { observation_dim: 16, ..h }, &s, Some(3)), RejectKind::Size);
        assert_eq!(kind(&h, &s[..3], Some(3)), RejectKind::Size);
        assert_eq!(kind(&h, &s, Some(2)), RejectKind::FuturePolicy);
        assert_eq!(kind(&h, &s, None), RejectKind::FuturePolicy);
        assert_eq!(kind(&h, &s, Some(5)), RejectKind::StalePolicy);
        let mut bad = s.clone();
        bad[2].reward = f32::NAN;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::NotFinite);
        let mut bad = s.clone();
        bad[0].observation[0] = f32::INFINITY;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::NotFinite);
        let mut bad = s.clone();
        bad[0].action[1] = 11.0;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::ActionRange);
        let mut bad = s.clone();
        bad[0].observation[1] = 1.0;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::Malformed);
        let mut bad = s.clone();
        bad[1].terminal = 1;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::Malformed);
        let mut bad = s.clone();
        bad[3].terminal = 1;
        assert_eq!(kind(&h, &bad, Some(3)), RejectKind::EpisodeStats);
    }

    #[test]
    fn the_truncations_table_must_match_the_truncated_transitions() {
        let (h, s) = good();
        // More or fewer next observations than truncated transitions.
        assert_eq!(kind(&BatchHeader { truncations: 2, ..h }, &s, Some(3)), RejectKind::Malformed);
        assert_eq!(kind(&BatchHeader { truncations: 0, ..h }, &s, Some(3)), RejectKind::Malformed);
        let too_many = MAX_TRUNCATIONS_PER_BATCH as u32 + 1;
        assert_eq!(kind(&BatchHeader { truncations: too_many, ..h }, &s, Some(3)), RejectKind::Malformed);
        // An entry in use must be a valid observation.
        let mut bad = h;
        bad.truncated_next_observations[0][0] = f32::NAN;
        assert_eq!(kind(&bad, &s, Some(3)), RejectKind::NotFinite);
        let mut bad = h;
        bad.truncated_next_observations[0][1] = 1.0;
        assert_eq!(kind(&bad, &s, Some(3)), RejectKind::Malformed);
        // Entries not in use are zero.
        let mut bad = h;
        bad.truncated_next_observations[1][0] = 1.0;
        assert_eq!(kind(&bad, &s, Some(3)), RejectKind::Malformed);
    }

    #[test]
    fn a_render_is_checked_against_its_header() {
        let gif = b"GIF89a and the rest";
        let good = RenderHeader {
            fingerprint: 7,
            request_id: 1,
            policy_version: 3,
            byte_count: gif.len() as u64,
            actor_id: 1,
            frames: 20,
        };
        let check = |h: &RenderHeader, bytes: &[u8]| check_render(h, bytes, 7, 2, 64).map_err(|r| r.kind);
        assert_eq!(check(&good, gif), Ok(()));
        assert_eq!(check(&RenderHeader { fingerprint: 8, ..good }, gif), Err(RejectKind::Fingerprint));
        assert_eq!(check(&RenderHeader { actor_id: 2, ..good }, gif), Err(RejectKind::ActorId));
        assert_eq!(check(&RenderHeader { byte_count: 5, ..good }, gif), Err(RejectKind::Size));
        assert_eq!(check(&RenderHeader { byte_count: 0, ..good }, &[]), Err(RejectKind::Size));
        let big = [b'G'; 65];
        assert_eq!(check(&RenderHeader { byte_count: 65, ..good }, &big), Err(RejectKind::Size));
        assert_eq!(check(&good, b"PNG89a and the rest"), Err(RejectKind::Malformed));
        assert_eq!(check(&RenderHeader { frames: 0, ..good }, gif), Err(RejectKind::Malformed));
    }

    #[test]
    fn counts_add_up() {
        let mut c = RejectCounts::default();
        c.add(RejectKind::Size);
        c.add(RejectKind::Size);
        c.add(RejectKind::Duplicate);
        assert_eq!((c.get(RejectKind::Size), c.get(RejectKind::Duplicate), c.total()), (2, 1, 3));
    }

    /// Regression guard: a host field's bytes come from another process
    /// (through a tunnel, from another machine); bad ones are an `Origin`
    /// rejection, never a name in the logs.
    #[test]
    fn a_batch_with_bad_host_bytes_is_rejected() {
        use crate::transport::{HostName, HOST_NAME_BYTES};
        let (h, s) = good();
        for bad in [b"a\x00b".as_slice(), b"a b", b"\xff\xfe", b"host\n"] {
            let mut bytes = vec![0u8; HOST_NAME_BYTES];
            bytes[..bad.len()].copy_from_slice(bad);
            let host: HostName = serde_json::from_str(&serde_json::to_string(&bytes).unwrap()).unwrap();
            let reject = check_batch(&BatchHeader { host, ..h }, &s, &rules(), Some(3)).unwrap_err();
            assert_eq!(reject.kind, RejectKind::Origin, "{bad:?}: {reject}");
        }
    }
}
