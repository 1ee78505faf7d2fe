//! Why an actor of a run fails ([`ActorRunError`]).

use grasp_protocol::transport::{
    ConnectError, LoanBatchError, PublishBatchError, PublishEvalResultError, ReceiveMessageError, WaitError,
    WriteBatchError,
};

use crate::env::EnvError;
use crate::recording::RecordingError;

/// The actor failed.
#[derive(Debug, thiserror::Error)]
pub enum ActorRunError {
    /// Joining the run failed.
    #[error("cannot join the run: {0}")]
    Connect(#[from] ConnectError),
    /// The environment could not be built.
    #[error("cannot build the environment: {0}")]
    Environment(#[from] EnvError),
    /// The recording could not be written (`--record`) or read (`actor replay`).
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// Receiving weights or control failed.
    #[error(transparent)]
    Receive(#[from] ReceiveMessageError),
    /// Waiting failed.
    #[error(transparent)]
    Wait(#[from] WaitError),
    /// The shared memory for a batch could not be loaned.
    #[error(transparent)]
    Loan(#[from] LoanBatchError),
    /// A step could not be written into the batch.
    #[error(transparent)]
    Write(#[from] WriteBatchError),
    /// A batch could not be published for a reason other than an absent learner.
    #[error(transparent)]
    Publish(PublishBatchError),
    /// An evaluation result could not be sent.
    #[error(transparent)]
    EvalResult(#[from] PublishEvalResultError),
    /// Received weights do not fit this actor's config.
    #[error(
        "weights version {version} do not fit this actor's policy layout ({reason}); start the actor with the \
         learner's config file"
    )]
    Weights {
        /// The version received.
        version: u64,
        /// Why.
        reason: String,
    },
}
