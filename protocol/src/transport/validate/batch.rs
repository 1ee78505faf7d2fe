//! The checks of a batch: its header against the run's rules, every
//! transition in use, the truncations table and the episode counts.

use crate::config::MAX_OBSERVATION_DIM;
use crate::transport::messages::{BatchHeader, Transition, MAX_TRUNCATIONS_PER_BATCH};

use super::reject::{Reject, RejectKind};
use super::values::finite;

/// What a batch must satisfy, from the run's contract
/// ([`Contract::batch_rules`](super::services::Contract::batch_rules)).
#[derive(Debug, Clone, PartialEq)]
pub struct BatchRules {
    /// The run's protocol fingerprint.
    pub fingerprint: u64,
    /// The preset's observation dimension.
    pub observation_dim: usize,
    /// `transport.transitions_per_batch`: the slice length.
    pub transitions_per_batch: usize,
    /// `transport.max_actors`.
    pub max_actors: u64,
    /// `transport.max_abs_action`.
    pub max_abs_action: f32,
    /// `transport.reject_older_than_versions`.
    pub reject_older_than_versions: u64,
}

/// Checks one batch against `rules`, with `current_version` the learner's
/// newest published policy version (`None` before the first). `slice` is
/// the whole received slice; only `header.transitions` of it are in use.
pub fn check_batch(
    header: &BatchHeader,
    slice: &[Transition],
    rules: &BatchRules,
    current_version: Option<u64>,
) -> Result<(), Reject> {
    use RejectKind as K;
    if header.fingerprint != rules.fingerprint {
        return Err(Reject::new(
            K::Fingerprint,
            format!(
                "fingerprint {:016x} from actor {}, the run's is {:016x} (another build or observation preset)",
                header.fingerprint, header.actor_id, rules.fingerprint
            ),
        ));
    }
    if header.port_id == 0 {
        return Err(Reject::new(K::Origin, format!("port id 0 from actor {}", header.actor_id)));
    }
    if let Err(e) = crate::transport::messages::HostName::from_bytes(*header.host.bytes()) {
        return Err(Reject::new(K::Origin, format!("actor {}: {e}", header.actor_id)));
    }
    if header.replayed > 1 || header.reserved != 0 {
        return Err(Reject::new(
            K::Malformed,
            format!(
                "actor {}: replayed {} reserved {} (0 or 1, and 0)",
                header.actor_id, header.replayed, header.reserved
            ),
        ));
    }
    if u64::from(header.actor_id) >= rules.max_actors {
        return Err(Reject::new(
            K::ActorId,
            format!("actor id {} >= max_actors {}", header.actor_id, rules.max_actors),
        ));
    }
    if header.observation_dim as usize != rules.observation_dim {
        return Err(Reject::new(
            K::Size,
            format!("observation_dim {}, the preset's is {}", header.observation_dim, rules.observation_dim),
        ));
    }
    if slice.len() != rules.transitions_per_batch {
        return Err(Reject::new(
            K::Size,
            format!("slice of {} transitions, transitions_per_batch is {}", slice.len(), rules.transitions_per_batch),
        ));
    }
    let n = header.transitions as usize;
    if n == 0 || n > slice.len() {
        return Err(Reject::new(K::Size, format!("header says {n} transitions in a slice of {}", slice.len())));
    }
    let truncations = header.truncations as usize;
    if truncations > MAX_TRUNCATIONS_PER_BATCH {
        return Err(Reject::new(
            K::Malformed,
            format!("header says {truncations} truncations, a header holds at most {MAX_TRUNCATIONS_PER_BATCH}"),
        ));
    }
    check_policy_version(header.policy_version, rules.reject_older_than_versions, current_version)?;
    let dim = rules.observation_dim;
    check_observation(&header.final_observation, dim).map_err(|e| e.at("final_observation"))?;
    let (used_table, unused_table) = header.truncated_next_observations.split_at(truncations);
    for (k, obs) in used_table.iter().enumerate() {
        check_observation(obs, dim).map_err(|e| e.at(&format!("truncated_next_observations[{k}]")))?;
    }
    if unused_table.iter().flatten().any(|v| *v != 0.0) {
        return Err(Reject::new(
            K::Malformed,
            format!("truncated_next_observations is set beyond the {truncations} truncations"),
        ));
    }
    let used = &slice[..n];
    if used.iter().all(|t| transition_ok(t, dim, rules.max_abs_action)) {
        // The fast path: every transition is fine; only the counts are left.
        let (flagged, truncated) =
            used.iter().fold((0, 0), |(f, t), x| (f + u32::from(x.ends_episode()), t + u32::from(x.truncated)));
        check_truncations(header, truncated)?;
        return check_episodes(header, flagged);
    }
    // Something is wrong: find the first fault and say what it is.
    let (mut flagged, mut truncated) = (0u32, 0u32);
    for (i, t) in used.iter().enumerate() {
        check_observation(&t.observation, dim).map_err(|e| e.at(&format!("transition {i}: observation")))?;
        if !t.log_prob.is_finite() || !t.reward.is_finite() || !t.action.iter().all(|a| a.is_finite()) {
            return Err(Reject::new(K::NotFinite, format!("transition {i}: action, log_prob or reward is not finite")));
        }
        if let Some(a) = t.action.iter().find(|a| a.abs() > rules.max_abs_action) {
            return Err(Reject::new(
                K::ActionRange,
                format!("transition {i}: action entry {a} beyond max_abs_action {}", rules.max_abs_action),
            ));
        }
        if t.terminal > 1 || t.truncated > 1 || (t.terminal == 1 && t.truncated == 1) || t.reserved != [0; 2] {
            return Err(Reject::new(
                K::Malformed,
                format!("transition {i}: terminal {} truncated {} reserved {:?}", t.terminal, t.truncated, t.reserved),
            ));
        }
        flagged += u32::from(t.ends_episode());
        truncated += u32::from(t.truncated);
    }
    check_truncations(header, truncated)?;
    check_episodes(header, flagged)
}

/// The header's truncation count against the `truncated` transitions.
fn check_truncations(header: &BatchHeader, truncated: u32) -> Result<(), Reject> {
    if header.truncations != truncated {
        return Err(Reject::new(
            RejectKind::Malformed,
            format!(
                "{truncated} transitions are truncated but the header carries {} next observations",
                header.truncations
            ),
        ));
    }
    Ok(())
}

/// The episode statistics against the `flagged` transitions that end an episode.
fn check_episodes(header: &BatchHeader, flagged: u32) -> Result<(), Reject> {
    use RejectKind as K;
    let e = &header.episodes;
    if e.episodes != flagged || e.successes > e.episodes || !e.return_sum.is_finite() {
        return Err(Reject::new(
            K::EpisodeStats,
            format!(
                "{} episodes ({} successes, return sum {}) but {flagged} transitions end an episode",
                e.episodes, e.successes, e.return_sum
            ),
        ));
    }
    if e.length_sum_steps < u64::from(e.episodes) {
        return Err(Reject::new(
            K::EpisodeStats,
            format!("{} episodes of total length {}", e.episodes, e.length_sum_steps),
        ));
    }
    Ok(())
}

/// Accepts `version` if the learner has published it and it is at most
/// `max_versions_behind` versions behind `current`.
pub fn check_policy_version(version: u64, max_versions_behind: u64, current: Option<u64>) -> Result<(), Reject> {
    let Some(current) = current else {
        return Err(Reject::new(
            RejectKind::FuturePolicy,
            format!("policy version {version}, but the learner has published no weights yet"),
        ));
    };
    if version > current {
        return Err(Reject::new(
            RejectKind::FuturePolicy,
            format!("policy version {version} is newer than the learner's {current}"),
        ));
    }
    if current - version > max_versions_behind {
        return Err(Reject::new(
            RejectKind::StalePolicy,
            format!(
                "policy version {version} is {} behind {current}, transport.reject_older_than_versions is {max_versions_behind}",
                current - version
            ),
        ));
    }
    Ok(())
}

/// Every check of one transition at once, without early exits.
#[inline]
fn transition_ok(t: &Transition, dim: usize, max_abs_action: f32) -> bool {
    let mut ok = true;
    for (i, o) in t.observation.iter().enumerate() {
        ok &= finite(*o) & ((i < dim) | (*o == 0.0));
    }
    for a in t.action {
        ok &= finite(a) & (a.abs() <= max_abs_action);
    }
    ok &= finite(t.log_prob) & finite(t.reward);
    ok &= (t.terminal <= 1) & (t.truncated <= 1) & ((t.terminal & t.truncated) == 0) & (t.reserved == [0; 2]);
    ok
}

/// Observation check: finite, and zero from `dim` on.
fn check_observation(obs: &[f32; MAX_OBSERVATION_DIM], dim: usize) -> Result<(), Reject> {
    if !obs.iter().all(|v| v.is_finite()) {
        return Err(Reject::new(RejectKind::NotFinite, "an entry is not finite"));
    }
    if obs[dim..].iter().any(|v| *v != 0.0) {
        return Err(Reject::new(
            RejectKind::Malformed,
            format!("entries from the preset's dimension {dim} on are not zero"),
        ));
    }
    Ok(())
}
