//! The fixed layouts that cross process boundaries. Every type is
//! `#[repr(C)]`, [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend) and has an
//! explicit `type_name`, so iceoryx2 matches them by name, size and
//! alignment; [`super::protocol_fingerprint`] also hashes every field offset.

mod batch;
mod control;
mod host;
mod render;
mod weights;

pub use batch::{BatchHeader, EpisodeStats, Transition, MAX_TRUNCATIONS_PER_BATCH};
pub use control::{ControlKind, ControlMessage, EvalResult};
pub use host::{HostName, HostNameError, HOST_NAME_BYTES};
pub use render::{RenderHeader, GIF_SIGNATURE};
pub use weights::{NormaliserStats, WeightsHeader};
