//! Control, learner → every actor. A fixed-size message whose `kind` says
//! what it is; actors ignore (and log) kinds they do not know, so new kinds
//! can be added without changing the layout.

use iceoryx2::prelude::ZeroCopySend;

/// What a [`ControlMessage`] asks for. Values are stable on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControlKind {
    /// End the run: finish the current step, drop the ports, exit 0.
    Stop,
    /// Run `count` evaluation episodes with the weights of `policy_version`
    /// (reserved for the evaluation issue; no actor answers it yet).
    Evaluate,
}

impl ControlKind {
    /// The value in [`ControlMessage::kind`].
    pub const fn wire(self) -> u32 {
        match self {
            Self::Stop => 1,
            Self::Evaluate => 2,
        }
    }

    /// The kind for a wire value, if known.
    pub const fn from_wire(value: u32) -> Option<Self> {
        match value {
            1 => Some(Self::Stop),
            2 => Some(Self::Evaluate),
            _ => None,
        }
    }
}

/// One control message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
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
    /// Kind-specific: how many evaluation episodes.
    pub count: u64,
    /// Kind-specific: a request id the answer will carry.
    pub request_id: u64,
}

impl ControlMessage {
    /// `actor_id` of a message for every actor.
    pub const EVERY_ACTOR: u32 = u32::MAX;

    /// True if the message is addressed to `actor_id` (or to everyone).
    pub fn is_for(&self, actor_id: u32) -> bool {
        self.actor_id == Self::EVERY_ACTOR || self.actor_id == actor_id
    }
}
