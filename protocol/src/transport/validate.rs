//! Checks of what is received. A message that fails is rejected with a
//! [`Reject`] (logged by the port and counted per [`RejectKind`]), never a
//! panic: the learner goes on with the next one.

use core::fmt;
use core::mem::MaybeUninit;

use crate::config::MAX_OBSERVATION_DIM;

use super::messages::{BatchHeader, RenderHeader, Transition, WeightsHeader, GIF_SIGNATURE, MAX_TRUNCATIONS_PER_BATCH};

/// Why a message was rejected, for counting (one metric per kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RejectKind {
    /// Another protocol fingerprint: another build or preset.
    Fingerprint,
    /// Actor id outside `0..max_actors`.
    ActorId,
    /// Observation dimension, transition count or slice length wrong.
    Size,
    /// A NaN or infinity.
    NotFinite,
    /// |action| above `transport.max_abs_action`.
    ActionRange,
    /// Flags not 0/1, both set, reserved bytes or unused observation entries
    /// not zero, or the truncations and their next observations disagree.
    Malformed,
    /// The episode statistics disagree with the transitions.
    EpisodeStats,
    /// Made by a policy version the learner has not published yet.
    FuturePolicy,
    /// Made by weights more than `transport.reject_older_than_versions` versions older than the
    /// newest the learner published.
    StalePolicy,
    /// A sequence number this actor port already sent.
    Duplicate,
    /// The host name field breaks its rules, or the port id is 0.
    Origin,
}

impl RejectKind {
    /// Every kind, in counting order.
    pub const ALL: [RejectKind; 11] = [
        Self::Fingerprint,
        Self::ActorId,
        Self::Size,
        Self::NotFinite,
        Self::ActionRange,
        Self::Malformed,
        Self::EpisodeStats,
        Self::FuturePolicy,
        Self::StalePolicy,
        Self::Duplicate,
        Self::Origin,
    ];

    /// The metric name (`transport/rejected_<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Fingerprint => "fingerprint",
            Self::ActorId => "actor_id",
            Self::Size => "size",
            Self::NotFinite => "not_finite",
            Self::ActionRange => "action_range",
            Self::Malformed => "malformed",
            Self::EpisodeStats => "episode_stats",
            Self::FuturePolicy => "future_policy",
            Self::StalePolicy => "stale_policy",
            Self::Duplicate => "duplicate",
            Self::Origin => "origin",
        }
    }

    fn index(self) -> usize {
        Self::ALL.iter().position(|k| *k == self).expect("ALL lists every kind")
    }
}

/// A rejection: its kind and a sentence saying what was wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Reject {
    /// For counting.
    pub kind: RejectKind,
    /// For the log.
    pub detail: String,
}

impl Reject {
    fn new(kind: RejectKind, detail: impl Into<String>) -> Self {
        Self { kind, detail: detail.into() }
    }
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.kind.name(), self.detail)
    }
}

/// Rejections counted per kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RejectCounts([u64; RejectKind::ALL.len()]);

impl RejectCounts {
    /// Counts one.
    pub fn add(&mut self, kind: RejectKind) {
        self.0[kind.index()] += 1;
    }

    /// Rejections of `kind`.
    pub fn get(&self, kind: RejectKind) -> u64 {
        self.0[kind.index()]
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// (kind, count) for every kind.
    pub fn iter(&self) -> impl Iterator<Item = (RejectKind, u64)> + '_ {
        RejectKind::ALL.iter().map(|k| (*k, self.get(*k)))
    }
}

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
    if let Err(e) = super::messages::HostName::from_bytes(*header.host.bytes()) {
        return Err(Reject::new(K::Origin, format!("actor {}: {e}", header.actor_id)));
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

/// Checks a weights message's header against its slice: fingerprint,
/// sizes, finite normaliser statistics, a non-negative variance and count.
/// The weights themselves are checked once, by the learner before it
/// publishes them ([`all_finite`]), not again by every actor: that would
/// read every weight once per subscriber.
pub fn check_weights(
    header: &WeightsHeader,
    weights: &[f32],
    fingerprint: u64,
    observation_dim: usize,
    max_weights: u64,
) -> Result<(), Reject> {
    use RejectKind as K;
    if header.fingerprint != fingerprint {
        return Err(Reject::new(
            K::Fingerprint,
            format!("weights fingerprint {:016x}, the run's is {fingerprint:016x}", header.fingerprint),
        ));
    }
    if header.weight_count != weights.len() as u64 || header.weight_count > max_weights {
        return Err(Reject::new(
            K::Size,
            format!(
                "header says {} weights, slice has {}, max_weights {max_weights}",
                header.weight_count,
                weights.len()
            ),
        ));
    }
    let n = &header.normaliser;
    let stats_ok = n.count.is_finite()
        && n.count >= 0.0
        && n.mean.iter().all(|v| v.is_finite())
        && n.var.iter().all(|v| v.is_finite() && *v >= 0.0);
    if !stats_ok {
        return Err(Reject::new(K::NotFinite, "normaliser statistics are not finite, or a variance or count < 0"));
    }
    if n.mean[observation_dim.min(MAX_OBSERVATION_DIM)..].iter().any(|v| *v != 0.0) {
        return Err(Reject::new(K::Malformed, "normaliser mean is set beyond the observation dimension"));
    }
    let settings_ok = match n.enabled {
        0 => n.count == 0.0 && n.clip == 0.0 && n.epsilon == 0.0,
        1 => n.clip.is_finite() && n.clip > 0.0 && n.epsilon.is_finite() && n.epsilon > 0.0,
        _ => false,
    };
    if !settings_ok || n.reserved != 0 {
        return Err(Reject::new(
            K::Malformed,
            format!(
                "normaliser settings enabled = {}, clip = {}, epsilon = {}, reserved = {} are not a normaliser",
                n.enabled, n.clip, n.epsilon, n.reserved
            ),
        ));
    }
    Ok(())
}

/// Checks a rendered animation's header against its bytes: fingerprint,
/// actor id, the byte count (the slice's length, 1 to `max_render_bytes`)
/// and the GIF89a signature. The GIF itself is not decoded here: the
/// learner only stores it.
pub fn check_render(
    header: &RenderHeader,
    gif: &[u8],
    fingerprint: u64,
    max_actors: u64,
    max_render_bytes: u64,
) -> Result<(), Reject> {
    use RejectKind as K;
    if header.fingerprint != fingerprint {
        return Err(Reject::new(
            K::Fingerprint,
            format!("render fingerprint {:016x}, the run's is {fingerprint:016x}", header.fingerprint),
        ));
    }
    if u64::from(header.actor_id) >= max_actors {
        return Err(Reject::new(K::ActorId, format!("actor id {} >= max_actors {max_actors}", header.actor_id)));
    }
    if header.byte_count != gif.len() as u64 || header.byte_count == 0 || header.byte_count > max_render_bytes {
        return Err(Reject::new(
            K::Size,
            format!(
                "header says {} bytes, slice has {}, transport.max_render_bytes is {max_render_bytes}",
                header.byte_count,
                gif.len()
            ),
        ));
    }
    if !gif.starts_with(GIF_SIGNATURE) || header.frames == 0 {
        return Err(Reject::new(
            K::Malformed,
            format!("not a GIF89a animation (starts {:02x?}, {} frames)", &gif[..gif.len().min(6)], header.frames),
        ));
    }
    Ok(())
}

/// True if `x` is neither NaN nor infinite (branch-free, so loops vectorise).
#[inline(always)]
fn finite(x: f32) -> bool {
    x.to_bits() & 0x7f80_0000 != 0x7f80_0000
}

/// True if every value of `values` is finite (no NaN, no infinity),
/// scanning in blocks without branches inside a block.
pub fn all_finite(values: &[f32]) -> bool {
    values.chunks(1024).all(|block| block.iter().fold(true, |ok, x| ok & finite(*x)))
}

/// Copies `src` into `dst` (of the same length) and returns true if every
/// value is finite: [`all_finite`] and the copy in one pass over memory.
///
/// # Panics
/// If the lengths differ.
pub fn copy_finite(dst: &mut [MaybeUninit<f32>], src: &[f32]) -> bool {
    assert_eq!(dst.len(), src.len(), "copy_finite: destination and source lengths differ");
    let mut ok = true;
    for (d, s) in dst.chunks_mut(1024).zip(src.chunks(1024)) {
        let mut block_ok = true;
        for (d, s) in d.iter_mut().zip(s) {
            d.write(*s);
            block_ok &= finite(*s);
        }
        ok &= block_ok;
    }
    ok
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

impl Reject {
    fn at(mut self, place: &str) -> Self {
        self.detail = format!("{place}: {}", self.detail);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
