//! Why a message was rejected ([`Reject`], one [`RejectKind`] each) and
//! the counts per kind that the ports keep.

use core::fmt;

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
    pub(super) fn new(kind: RejectKind, detail: impl Into<String>) -> Self {
        Self { kind, detail: detail.into() }
    }
}

impl Reject {
    pub(super) fn at(mut self, place: &str) -> Self {
        self.detail = format!("{place}: {}", self.detail);
        self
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
