//! Control, learner → every actor, and the evaluation results coming back. A fixed-size message whose `kind` says
//! what it is; actors ignore (and log) kinds they do not know, so new kinds
//! can be added without changing the layout.

use iceoryx2::prelude::ZeroCopySend;

use crate::evaluation::{EvaluationScene, EvaluationTotals};
use crate::seeds::{SeedPurpose, SeedSet};

/// What a [`ControlMessage`] asks for. Values are stable on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControlKind {
    /// End the run: finish the current step, drop the ports, exit 0.
    Stop,
    /// Run `count` evaluation episodes, indices `first_episode..first_episode + count`
    /// of the seed set (`seed_purpose`, `seed_base`, `seed_stream`) in the
    /// scene `scene` (and `end_effector_friction`), with the deterministic
    /// policy of the weights `policy_version`, and answer with an
    /// [`EvalResult`] carrying `request_id`.
    Evaluate,
    /// Collect `count` batches with the weights `policy_version` (then wait
    /// for newer weights); `u64::MAX` = keep collecting. Replaces any earlier
    /// quota.
    Collect,
    /// Draw `count` episodes, indices `first_episode..first_episode + count`
    /// of the seed set (`seed_purpose`, `seed_base`, `seed_stream`), with the
    /// deterministic policy of the weights `policy_version`, as one animated
    /// GIF (`[render]`), and answer on `renders` with a
    /// [`RenderHeader`](super::RenderHeader) carrying `request_id`.
    Render,
}

impl ControlKind {
    /// Every kind, in wire order.
    pub const ALL: [ControlKind; 4] = [Self::Stop, Self::Evaluate, Self::Collect, Self::Render];

    /// The value in [`ControlMessage::kind`].
    pub const fn wire(self) -> u32 {
        match self {
            Self::Stop => 1,
            Self::Evaluate => 2,
            Self::Collect => 3,
            Self::Render => 4,
        }
    }

    /// The kind for a wire value, if known.
    pub const fn from_wire(value: u32) -> Option<Self> {
        match value {
            1 => Some(Self::Stop),
            2 => Some(Self::Evaluate),
            3 => Some(Self::Collect),
            4 => Some(Self::Render),
            _ => None,
        }
    }
}

/// [`ControlMessage::scene`]'s value for drawn episodes ([`EvaluationScene::Drawn`]).
pub const SCENE_DRAWN: u32 = 0;
/// [`ControlMessage::scene`]'s value for the report's scene at
/// [`ControlMessage::end_effector_friction`] ([`EvaluationScene::FixedScene`]).
pub const SCENE_FIXED: u32 = 1;

/// One control message.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("grasp::ControlMessage")]
#[repr(C)]
pub struct ControlMessage {
    /// [`crate::transport::protocol_fingerprint`] of the writer.
    pub fingerprint: u64,
    /// Counts the learner's control messages from 1.
    pub sequence: u64,
    /// A [`ControlKind::wire`] value.
    pub kind: u32,
    /// The addressed actor, or `u32::MAX` for every actor.
    pub actor_id: u32,
    /// Kind-specific: the policy version an evaluation uses.
    pub policy_version: u64,
    /// Kind-specific: how many evaluation episodes or batches.
    pub count: u64,
    /// Kind-specific: a request id the answer will carry.
    pub request_id: u64,
    /// Kind-specific: the index of the first evaluation episode in its seed set.
    pub first_episode: u64,
    /// Kind-specific: the evaluation's [`SeedSet::base_seed`].
    pub seed_base: u64,
    /// Kind-specific: the evaluation's [`SeedSet::stream`].
    pub seed_stream: u64,
    /// Kind-specific: the evaluation's [`SeedPurpose::wire`] value.
    pub seed_purpose: u32,
    /// Kind-specific: where the evaluation's episodes stand, [`SCENE_DRAWN`]
    /// or [`SCENE_FIXED`].
    pub scene: u32,
    /// Kind-specific: the cuboid–collar friction coefficient of a
    /// [`SCENE_FIXED`] evaluation (dimensionless; 0 otherwise).
    pub end_effector_friction: f64,
}

/// The answer to an [`ControlKind::Evaluate`] request, actor → learner:
/// the totals over the episodes the actor ran with the deterministic policy.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("grasp::EvalResult")]
#[repr(C)]
pub struct EvalResult {
    /// [`crate::transport::protocol_fingerprint`] of the writer.
    pub fingerprint: u64,
    /// The request's id.
    pub request_id: u64,
    /// The weights version evaluated.
    pub policy_version: u64,
    /// The answering actor.
    pub actor_id: u32,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: u32,
    /// What the episodes gave.
    pub totals: EvaluationTotals,
}

impl ControlMessage {
    /// `actor_id` of a message for every actor.
    pub const EVERY_ACTOR: u32 = u32::MAX;

    /// The seed set of an evaluation or render request (`None` for an unknown purpose).
    pub fn seed_set(&self) -> Option<SeedSet> {
        let purpose = SeedPurpose::from_wire(self.seed_purpose)?;
        Some(SeedSet { purpose, base_seed: self.seed_base, stream: self.seed_stream })
    }

    /// The scene of an evaluation or render request (`None` for an unknown
    /// scene value, or a fixed scene whose friction is not a finite number ≥ 0).
    pub fn evaluation_scene(&self) -> Option<EvaluationScene> {
        match self.scene {
            SCENE_DRAWN => Some(EvaluationScene::Drawn),
            SCENE_FIXED if self.end_effector_friction.is_finite() && self.end_effector_friction >= 0.0 => {
                Some(EvaluationScene::FixedScene { end_effector_friction: self.end_effector_friction })
            }
            _ => None,
        }
    }

    /// Writes `scene` into the message's `scene` and `end_effector_friction`.
    pub fn set_evaluation_scene(&mut self, scene: EvaluationScene) {
        (self.scene, self.end_effector_friction) = match scene {
            EvaluationScene::Drawn => (SCENE_DRAWN, 0.0),
            EvaluationScene::FixedScene { end_effector_friction } => (SCENE_FIXED, end_effector_friction),
        };
    }

    /// True if the message is addressed to `actor_id` (or to everyone).
    pub fn is_for(&self, actor_id: u32) -> bool {
        self.actor_id == Self::EVERY_ACTOR || self.actor_id == actor_id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wire values are the protocol: pinned here, so none changes
    /// unnoticed (an actor of another build would misread the kind).
    #[test]
    fn control_kinds_keep_their_wire_values() {
        let pinned =
            [(ControlKind::Stop, 1), (ControlKind::Evaluate, 2), (ControlKind::Collect, 3), (ControlKind::Render, 4)];
        assert_eq!(
            ControlKind::ALL.map(ControlKind::wire),
            pinned.map(|(_, w)| w),
            "ALL lists every kind in wire order"
        );
        for (kind, wire) in pinned {
            assert_eq!(kind.wire(), wire, "{kind:?}");
            assert_eq!(ControlKind::from_wire(wire), Some(kind), "{wire}");
        }
        assert_eq!(ControlKind::from_wire(0), None);
        assert_eq!(ControlKind::from_wire(5), None, "the next free value is unknown to this build");
    }

    /// A request's scene survives the wire, and a scene value the actor
    /// does not know, or a fixed scene without a usable friction, is no scene.
    #[test]
    fn an_evaluation_scene_round_trips_and_an_unknown_or_invalid_one_is_refused() {
        for scene in [EvaluationScene::Drawn, EvaluationScene::FixedScene { end_effector_friction: 0.9 }] {
            let mut m = ControlMessage::default();
            m.set_evaluation_scene(scene);
            assert_eq!(m.evaluation_scene(), Some(scene));
        }
        let unknown = ControlMessage { scene: 7, ..Default::default() };
        assert_eq!(unknown.evaluation_scene(), None, "scene value 7 is no scene");
        for friction in [f64::NAN, f64::INFINITY, -0.1] {
            let m = ControlMessage { scene: SCENE_FIXED, end_effector_friction: friction, ..Default::default() };
            assert_eq!(m.evaluation_scene(), None, "a fixed scene at μ {friction}");
        }
    }
}
