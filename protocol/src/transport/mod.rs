//! The zero-copy actor–learner protocol over iceoryx2 shared memory.
//!
//! - **Batches**, actor → learner: [`BatchHeader`] + `[`[`Transition`]`]`,
//!   loaned from shared memory and written in place ([`ActorPort::begin_batch`],
//!   [`BatchWriter::push`], [`BatchWriter::publish`]); the learner receives
//!   them zero-copy and checked ([`LearnerPort::receive`]).
//! - **Weights**, learner → every actor: [`WeightsHeader`] + `[f32]`
//!   ([`LearnerPort::publish_weights`], [`ActorPort::latest_weights`]);
//!   history 1, so a late or restarted actor gets the newest at once.
//! - **Control**, learner → every actor: [`ControlMessage`]
//!   ([`LearnerPort::send_stop`], [`LearnerPort::send_collect`],
//!   [`LearnerPort::send_evaluate`], [`ActorPort::poll_control`]).
//! - **Evaluation results**, actor → learner: [`EvalResult`]
//!   ([`ActorPort::publish_eval_result`], [`LearnerPort::receive_eval_result`]).
//! - **Renders**, actor → learner: a GIF's bytes + [`RenderHeader`], the
//!   answer to [`LearnerPort::send_render`] ([`ActorPort::publish_render`],
//!   [`LearnerPort::receive_render`]).
//! - **Waiting**: [`ActorPort::wait`], [`LearnerPort::wait`] sleep on an
//!   iceoryx2 listener in a WaitSet; nothing spins. They return
//!   [`Wake::TerminationRequest`] on SIGINT/SIGTERM.
//! - **Isolation**: each run has its own iceoryx2 prefix
//!   (`transport.iceoryx2_prefix` + [`RunId`]), see [`namespace`].
//! - **Safety**: every received message is checked ([`validate`]); bad
//!   ones are rejected with a logged reason and counted, never a panic. A
//!   process with another layout or preset is refused on connect
//!   ([`ServiceOpenError::ForeignProtocol`], [`ServiceOpenError::ForeignLayout`]).
//! - **Crashes**: ports remove dead processes' resources while they wait
//!   ([`cleanup`]); restarted processes reconnect with no manual clean-up;
//!   [`LearnerPort::live_actor_ids`] tells which actors are alive now.
//! - **Nothing left behind**: each port holds its node as a
//!   [`node::RunNode`]; the run's last one to be dropped removes the run's
//!   last file in `/dev/shm`.
//!
//! # Example
//! A learner and an actor of run `demo` (in one process here for brevity;
//! in grasp they are separate processes, see `tests/tests/ipc_*.rs`):
//! ```
//! use std::time::Duration;
//! use grasp_protocol::config::Config;
//! use grasp_protocol::transport::validate::RejectKind;
//! use grasp_protocol::transport::{ActorPort, Control, LearnerPort, NormaliserStats, RunId, StepEnd, Wake};
//!
//! let config = Config::load("../assets/config/report.toml".as_ref()).unwrap();
//! let run = RunId::new(&format!("doc{}", std::process::id())).unwrap();
//! let mut learner = LearnerPort::connect(&config, &run).unwrap();
//! let mut actor = ActorPort::connect(&config, &run, 0).unwrap();
//!
//! // The learner publishes weights version 1; the actor picks them up.
//! learner.publish_weights(1, 0xabc, &NormaliserStats::default(), &[0.5; 17]).unwrap();
//! let weights = actor.latest_weights().unwrap().expect("weights arrived");
//! assert_eq!((weights.policy_version(), weights.weights().len()), (1, 17));
//!
//! // The actor writes a batch in place and publishes it.
//! let mut batch = actor.begin_batch(weights.policy_version()).unwrap();
//! while !batch.is_full() {
//!     batch.push(&[0.1], [0.0; grasp_protocol::config::PRIVILEGED_DIM], [0.2, -0.3], -1.2, -1.0, StepEnd::Continues).unwrap();
//! }
//! batch.publish(&[0.1]).unwrap();
//!
//! // The learner wakes and receives it, checked.
//! assert_eq!(learner.wait(Duration::from_secs(5)).unwrap(), Wake::Events);
//! let received = learner.receive().unwrap().expect("a valid batch");
//! assert_eq!(received.transitions().len(), 256);
//! assert_eq!(received.header().sequence, 0);
//! drop(received); // returns the shared memory
//!
//! // Batches from weights the learner has not published are rejected
//! // and counted, not returned.
//! let mut batch = actor.begin_batch(7).unwrap();
//! batch.push(&[0.1], [0.0; grasp_protocol::config::PRIVILEGED_DIM], [0.0, 0.0], -1.0, -1.0, StepEnd::Continues).unwrap();
//! batch.publish(&[0.1]).unwrap();
//! assert!(learner.receive().unwrap().is_none());
//! assert_eq!(learner.stats().rejected.get(RejectKind::FuturePolicy), 1);
//!
//! // Weights with a NaN are refused before they reach any actor.
//! assert!(learner.publish_weights(2, 0xabc, &NormaliserStats::default(), &[f32::NAN]).is_err());
//!
//! // Stop reaches every actor (and actors that connect later).
//! learner.send_stop().unwrap();
//! assert_eq!(actor.poll_control().unwrap(), Some(Control::Stop));
//! ```
//!
//! # As separate processes
//! `tests/src/bin/ipc-peer.rs` has one role per process kind; e.g.
//! ```text
//! # Terminal 1: a learner of run demo, publishing weights version 1
//! target/debug/ipc-peer --config assets/config/report.toml --run demo learner --events
//! # Terminal 2: actor 0 sends 10 batches, then waits for the stop
//! target/debug/ipc-peer --config assets/config/report.toml --run demo actor --id 0 --batches 10
//! # Terminal 3: the run's nodes
//! target/debug/ipc-peer --config assets/config/report.toml --run demo census
//! ```
//! Type `stop` into terminal 1: the learner sends stop and the actor exits.
//! `ipc-bench` (`tests/ipc-bench/`) measures the latencies.

mod actor;
pub mod cleanup;
mod clock;
mod error;
mod fingerprint;
mod learner;
pub mod messages;
pub mod namespace;
pub mod node;
mod run_id;
pub mod services;
pub mod validate;
mod wait;

pub use actor::{ActorPort, ActorStats, BatchWriter, Control, EpisodeSummary, ReceivedWeights, StepEnd};
pub use clock::{monotonic_ns, realtime_ns};
pub use error::{
    ConnectError, LoanBatchError, NodeOpenError, PortCreateError, PublishBatchError, PublishEvalResultError,
    PublishRenderError, PublishWeightsError, ReceiveMessageError, SendControlError, ServiceOpenError, WaitError,
    WriteBatchError,
};
pub use fingerprint::{protocol_fingerprint, PROTOCOL_VERSION};
pub use learner::{LearnerPort, LearnerStats, ReceivedBatch, ReceivedRender};
pub use messages::{
    BatchHeader, ControlKind, ControlMessage, EpisodeStats, EvalResult, HostName, HostNameError, NormaliserStats,
    RenderHeader, Transition, WeightsHeader, GIF_SIGNATURE, HOST_NAME_BYTES, MAX_TRUNCATIONS_PER_BATCH,
};
pub use run_id::{RunId, RunIdError, MAX_RUN_ID_LEN};
pub use wait::Wake;
