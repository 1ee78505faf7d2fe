//! What can go wrong, one enum per operation. Every message says what
//! failed, where (service, run, actor) and, where there is one, the fix.

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::NotifierCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};

/// Opening this process's iceoryx2 node failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeOpenError {
    /// The node name is not a valid iceoryx2 node name.
    #[error("run {run}: {name:?} is not a valid iceoryx2 node name")]
    Name {
        /// The name asked for.
        name: String,
        /// The run.
        run: String,
    },
    /// iceoryx2 could not create the node.
    #[error(
        "run {run}: cannot create the iceoryx2 node (prefix {prefix}): {cause:?}; check that /dev/shm and /tmp/iceoryx2 \
         are writable by this user"
    )]
    Create {
        /// The run.
        run: String,
        /// The run's iceoryx2 file prefix.
        prefix: String,
        /// iceoryx2's reason.
        cause: NodeCreationFailure,
    },
}

/// Opening (or creating) one of the run's services failed.
#[derive(Debug, thiserror::Error)]
pub enum ServiceOpenError {
    /// The service exists with another protocol: another message layout,
    /// observation preset or transport size. This process is refused.
    #[error(
        "service {service}: refused: the run's service was created by a process with another protocol ({theirs}); \
         this process has ({ours}). Every process of a run must be built from the same grasp version and read the \
         same [observation] preset and [transport] sizes; start it with the run's config, or use another run id"
    )]
    ForeignProtocol {
        /// The service's name.
        service: &'static str,
        /// This process's protocol attributes.
        ours: String,
        /// The service's protocol attributes, as far as they could be read.
        theirs: String,
    },
    /// The service carries other message types (size, alignment or type name).
    #[error(
        "service {service}: refused: the run's service carries another message layout than this build \
         ({ours}); rebuild every process of the run from the same grasp version"
    )]
    ForeignLayout {
        /// The service's name.
        service: &'static str,
        /// This process's protocol attributes.
        ours: String,
    },
    /// Another publish-subscribe failure (sizes not supported, too many nodes, ...).
    #[error("service {service}: cannot open or create it: {cause:?}")]
    PublishSubscribe {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: PublishSubscribeOpenOrCreateError,
    },
    /// Another event-service failure.
    #[error("service {service}: cannot open or create it: {cause:?}")]
    Event {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: EventOpenOrCreateError,
    },
}

/// Creating a port (publisher, subscriber, notifier, listener) failed.
#[derive(Debug, thiserror::Error)]
pub enum PortCreateError {
    /// No publisher slot (all `transport.max_actors` in use, even after
    /// removing dead processes' ports).
    #[error("service {service}: cannot create a publisher: {cause:?}; is another process using this actor id or run?")]
    Publisher {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: PublisherCreateError,
    },
    /// No subscriber slot.
    #[error("service {service}: cannot create a subscriber: {cause:?}; is another learner running with this run id?")]
    Subscriber {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: SubscriberCreateError,
    },
    /// No notifier slot.
    #[error("service {service}: cannot create a notifier: {cause:?}")]
    Notifier {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: NotifierCreateError,
    },
    /// No listener slot.
    #[error("service {service}: cannot create a listener: {cause:?}")]
    Listener {
        /// The service's name.
        service: &'static str,
        /// iceoryx2's reason.
        cause: ListenerCreateError,
    },
    /// The WaitSet could not be created.
    #[error("cannot create a WaitSet: {cause:?}")]
    WaitSet {
        /// iceoryx2's reason.
        cause: WaitSetCreateError,
    },
    /// The wake-up listener could not be attached to its WaitSet.
    #[error("cannot attach the {service} listener to its WaitSet: {cause:?}")]
    Attach {
        /// The event service.
        service: &'static str,
        /// iceoryx2's reason.
        cause: WaitSetAttachmentError,
    },
}

/// Connecting an [`ActorPort`](super::ActorPort) or
/// [`LearnerPort`](super::LearnerPort) to its run failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// The actor id is outside `0..transport.max_actors`.
    #[error("actor id {actor_id} is out of range: transport.max_actors = {max_actors} allows 0..{max_actors}")]
    ActorId {
        /// The id given.
        actor_id: u32,
        /// `transport.max_actors`.
        max_actors: u64,
    },
    /// The node could not be opened.
    #[error(transparent)]
    Node(#[from] NodeOpenError),
    /// This machine's host name cannot go into a batch (give one, e.g. `actor run --host NAME`).
    #[error("{0}; give the actor a host name (actor run --host NAME)")]
    Host(#[source] super::messages::HostNameError),
    /// Another learner of the run is alive.
    #[error("run {run}: another learner serves this run (a node named learner is alive)")]
    LearnerRunning {
        /// The run.
        run: String,
    },
    /// The run's end mark could not be cleared (the learner serves the run again).
    #[error(
        "{path}: cannot remove the run's end mark: {source}; check that iceoryx2's folder is writable by this user"
    )]
    EndMark {
        /// The mark.
        path: std::path::PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A service could not be opened; a foreign protocol is refused here.
    #[error("run {run}: {source}")]
    Service {
        /// The run.
        run: String,
        /// What went wrong.
        #[source]
        source: ServiceOpenError,
    },
    /// A port could not be created.
    #[error("run {run}: {source}")]
    Port {
        /// The run.
        run: String,
        /// What went wrong.
        #[source]
        source: PortCreateError,
    },
}

/// Waiting for events failed.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// The WaitSet failed while waiting.
    #[error("waiting on the {service} events failed: {cause:?}")]
    Run {
        /// The event service.
        service: &'static str,
        /// iceoryx2's reason.
        cause: WaitSetRunError,
    },
    /// Reading the pending events failed.
    #[error("reading the {service} events failed: {cause}")]
    Drain {
        /// The event service.
        service: &'static str,
        /// iceoryx2's reason.
        cause: String,
    },
}

/// Starting a batch (the loan) failed.
#[derive(Debug, thiserror::Error)]
pub enum LoanBatchError {
    /// iceoryx2 could not loan a sample (all loaned, or out of shared memory).
    #[error("actor {actor_id}: cannot loan a batch of {transitions} transitions: {cause:?}")]
    Loan {
        /// The actor.
        actor_id: u32,
        /// `transport.transitions_per_batch`.
        transitions: u64,
        /// iceoryx2's reason.
        cause: LoanError,
    },
}

/// Writing into a batch failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WriteBatchError {
    /// The batch already holds `transport.transitions_per_batch` transitions.
    #[error("the batch is full ({capacity} transitions): publish it and begin another")]
    Full {
        /// The batch's capacity.
        capacity: usize,
    },
    /// An observation's length is not the preset's dimension.
    #[error("an observation has {got} entries but the observation preset has {dim}")]
    ObservationDim {
        /// Entries given.
        got: usize,
        /// The preset's dimension.
        dim: usize,
    },
    /// The batch already holds the most time-limit cut-offs a header can
    /// carry (the config's check makes this unreachable for its episodes).
    #[error(
        "the batch already holds {max} time-limit cut-offs, the most a batch header carries: \
         publish it and begin another, or use longer episodes (episode.time_limit_s)"
    )]
    TooManyTruncations {
        /// [`MAX_TRUNCATIONS_PER_BATCH`](super::MAX_TRUNCATIONS_PER_BATCH).
        max: usize,
    },
}

/// Publishing a batch failed; the batch is gone.
#[derive(Debug, thiserror::Error)]
pub enum PublishBatchError {
    /// The batch holds no transitions.
    #[error("actor {actor_id}: refusing to publish an empty batch")]
    Empty {
        /// The actor.
        actor_id: u32,
    },
    /// The final observation has the wrong size.
    #[error("actor {actor_id}: final observation: {source}")]
    FinalObservation {
        /// The actor.
        actor_id: u32,
        /// What is wrong.
        #[source]
        source: WriteBatchError,
    },
    /// The learner's queue for this actor stayed full for
    /// `transport.batch_send_timeout_ms` (or until SIGINT/SIGTERM), or
    /// delivery failed otherwise.
    #[error(
        "actor {actor_id}: batch {sequence} was not delivered: {cause:?}; the learner is not receiving (busy for \
         longer than transport.batch_send_timeout_ms, or gone)"
    )]
    Send {
        /// The actor.
        actor_id: u32,
        /// The lost batch's sequence number.
        sequence: u64,
        /// iceoryx2's reason.
        cause: SendError,
    },
    /// No learner is subscribed: nobody received the batch.
    #[error("actor {actor_id}: batch {sequence} was not delivered: no learner is connected to the run")]
    NoLearner {
        /// The actor.
        actor_id: u32,
        /// The lost batch's sequence number.
        sequence: u64,
    },
}

/// Receiving from a subscriber failed (not a rejected message: those are
/// counted, not errors).
#[derive(Debug, thiserror::Error)]
pub enum ReceiveMessageError {
    /// iceoryx2 could not hand out the next sample.
    #[error(
        "service {service}: cannot receive: {cause:?}; drop held samples first (at most \
         {limit_hint} may be held at once)"
    )]
    Receive {
        /// The service.
        service: &'static str,
        /// Which setting bounds held samples.
        limit_hint: &'static str,
        /// iceoryx2's reason.
        cause: ReceiveError,
    },
}

/// Publishing weights failed.
#[derive(Debug, thiserror::Error)]
pub enum PublishWeightsError {
    /// More weights than `transport.max_weights`.
    #[error("{count} weights do not fit: transport.max_weights = {max}; raise it in the config of every process")]
    TooMany {
        /// Weights given.
        count: usize,
        /// `transport.max_weights`.
        max: u64,
    },
    /// A weight is NaN or infinite: nothing was published.
    #[error("weights version {version} hold a NaN or infinity; not published (is the training diverging?)")]
    NotFinite {
        /// The version.
        version: u64,
    },
    /// Versions must grow.
    #[error("policy version {version} is not newer than the last published one, {last}")]
    VersionNotNewer {
        /// The version given.
        version: u64,
        /// The last published version.
        last: u64,
    },
    /// iceoryx2 could not loan a sample.
    #[error("cannot loan a weights sample of {count} f32: {cause:?}")]
    Loan {
        /// Weights asked for.
        count: usize,
        /// iceoryx2's reason.
        cause: LoanError,
    },
    /// iceoryx2 could not send it.
    #[error("cannot send weights version {version}: {cause:?}")]
    Send {
        /// The version.
        version: u64,
        /// iceoryx2's reason.
        cause: SendError,
    },
}

/// Sending a control message failed.
#[derive(Debug, thiserror::Error)]
pub enum SendControlError {
    /// iceoryx2 could not send it.
    #[error("cannot send control message {kind:?}: {cause:?}")]
    Send {
        /// The message's kind.
        kind: u32,
        /// iceoryx2's reason.
        cause: SendError,
    },
}

/// Sending an evaluation result failed.
#[derive(Debug, thiserror::Error)]
pub enum PublishEvalResultError {
    /// iceoryx2 could not send it.
    #[error("actor {actor_id}: cannot send the result of evaluation request {request_id}: {cause:?}")]
    Send {
        /// The actor.
        actor_id: u32,
        /// The request answered.
        request_id: u64,
        /// iceoryx2's reason.
        cause: SendError,
    },
}

/// Sending a rendered animation failed; nothing reached the learner.
#[derive(Debug, thiserror::Error)]
pub enum PublishRenderError {
    /// The GIF is larger than one render sample holds.
    #[error(
        "actor {actor_id}: the animation of render request {request_id} has {bytes} bytes, more than \
         transport.max_render_bytes = {max}; raise it in the config of every process of the run, or make the \
         image smaller ([render] width_px, height_px)"
    )]
    TooLarge {
        /// The actor.
        actor_id: u32,
        /// The request answered.
        request_id: u64,
        /// The GIF's size (bytes).
        bytes: usize,
        /// `transport.max_render_bytes`.
        max: u64,
    },
    /// iceoryx2 could not loan a sample.
    #[error("actor {actor_id}: cannot loan a render sample of {bytes} bytes: {cause:?}")]
    Loan {
        /// The actor.
        actor_id: u32,
        /// The GIF's size (bytes).
        bytes: usize,
        /// iceoryx2's reason.
        cause: LoanError,
    },
    /// iceoryx2 could not send it (the learner's queue for this actor is
    /// full: it has not taken this actor's previous animation yet).
    #[error("actor {actor_id}: cannot send the animation of render request {request_id}: {cause:?}")]
    Send {
        /// The actor.
        actor_id: u32,
        /// The request answered.
        request_id: u64,
        /// iceoryx2's reason.
        cause: SendError,
    },
    /// No learner is subscribed: nobody received it.
    #[error(
        "actor {actor_id}: the animation of render request {request_id} was not delivered: no learner is connected"
    )]
    NoLearner {
        /// The actor.
        actor_id: u32,
        /// The request answered.
        request_id: u64,
    },
}
