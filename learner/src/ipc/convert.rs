//! A received batch as a [`Fragment`]: its transitions unpacked up to the
//! preset's observation size, and the observations to bootstrap from at
//! truncations and at the batch's end.

use grasp_protocol::config::PRIVILEGED_DIM;
use grasp_protocol::transport::{BatchHeader, EpisodeStats, Transition};

use crate::rollout::{needs_bootstrap, Bootstrap, Fragment};

/// One received batch as a fragment (its `continues_previous` is decided by
/// the caller), with the sums of the episodes that ended in it.
pub(super) fn fragment_of(header: &BatchHeader, transitions: &[Transition], dim: usize) -> (Fragment, EpisodeStats) {
    let n = header.transitions as usize;
    let used = &transitions[..n];
    let mut f = Fragment {
        actor_id: header.actor_id,
        continues_previous: false,
        observations: Vec::with_capacity(n * dim),
        privileged: Vec::with_capacity(n * PRIVILEGED_DIM),
        actions: Vec::with_capacity(n * 2),
        log_probs: Vec::with_capacity(n),
        rewards: Vec::with_capacity(n),
        terminated: Vec::with_capacity(n),
        truncated: Vec::with_capacity(n),
        policy_versions: vec![header.policy_version; n],
        bootstraps: Vec::new(),
    };
    // The k-th truncated transition's next observation is the header's entry k.
    let mut truncated_next = header.truncated_next_observations[..header.truncations as usize].iter();
    for (t, tr) in used.iter().enumerate() {
        let (terminated, truncated) = (tr.terminal == 1, tr.truncated == 1);
        f.observations.extend_from_slice(&tr.observation[..dim]);
        f.privileged.extend_from_slice(&tr.privileged);
        f.actions.extend_from_slice(&tr.action);
        f.log_probs.push(tr.log_prob);
        f.rewards.push(tr.reward);
        f.terminated.push(terminated);
        f.truncated.push(truncated);
        if needs_bootstrap(terminated, truncated, t + 1 == n) {
            let next = if truncated {
                truncated_next.next().expect("the batch check matched truncations to the header's table")
            } else {
                &header.final_observation
            };
            f.bootstraps.push(Bootstrap { step: t, observation: next[..dim].to_vec() });
        }
    }
    (f, header.episodes)
}
