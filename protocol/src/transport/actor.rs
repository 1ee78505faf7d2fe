//! The actor's side: publish batches (loaned, written in place), receive
//! the newest weights and control messages, wait without spinning.

use core::mem::MaybeUninit;
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::BackpressureAction;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2_bb_posix::signal::SignalHandler;

use crate::config::{Config, ACTION_DIM, MAX_OBSERVATION_DIM};
use crate::evaluation::EvaluationRequest;

use super::cleanup::Cleaner;
use super::clock::{monotonic_ns, realtime_ns};
use super::error::{
    ConnectError, LoanBatchError, PortCreateError, PublishBatchError, PublishEvalResultError, PublishRenderError,
    ReceiveMessageError, WaitError, WriteBatchError,
};
use super::messages::{
    BatchHeader, ControlKind, ControlMessage, EpisodeStats, EvalResult, HostName, NormaliserStats, RenderHeader,
    Transition, WeightsHeader, MAX_TRUNCATIONS_PER_BATCH,
};
use super::node::{actor_node_name, iceoryx2_config, open_node, RunId, RunNode};
use super::services::{event, name, Contract, RunServices};
use super::validate::{check_weights, RejectCounts};
use super::wait::{Wake, WakeupListener};

/// How long a publish blocked on a full queue retries without sleeping,
/// and how long it sleeps between retries after that.
const BACKPRESSURE_SPIN: Duration = Duration::from_millis(1);

/// How an episode that ended at a step went (for the batch's statistics).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Undiscounted return of the whole episode.
    pub episode_return: f64,
    /// Its length in control steps.
    pub length_steps: u64,
    /// Whether it ended in success.
    pub success: bool,
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEnd<'a> {
    /// The episode goes on.
    Continues,
    /// The episode ended in a terminal state (bootstrap from 0).
    Terminal(EpisodeSummary),
    /// The time limit cut the episode off; `next_observation` is the
    /// observation the step led to (bootstrap from its value).
    Truncated {
        /// The observation after the step (the preset's dimension).
        next_observation: &'a [f32],
        /// The episode.
        episode: EpisodeSummary,
    },
}

/// A control message for this actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// End the run: finish, drop the port, exit 0.
    Stop,
    /// Run evaluation episodes with the deterministic policy and answer
    /// with [`ActorPort::publish_eval_result`].
    Evaluate {
        /// Id the answer carries.
        request_id: u64,
        /// The weights version to evaluate.
        policy_version: u64,
        /// Which episodes: a range of a seed set.
        request: EvaluationRequest,
    },
    /// Collect `batches` batches with the weights `policy_version`, then
    /// wait for newer weights (`u64::MAX`: without end); replaces any
    /// earlier quota.
    Collect {
        /// The weights version the batches must come from.
        policy_version: u64,
        /// How many batches.
        batches: u64,
    },
    /// Draw episodes with the deterministic policy as one animated GIF and
    /// send it with [`ActorPort::publish_render`].
    Render {
        /// Id the answer carries.
        request_id: u64,
        /// The weights version to draw.
        policy_version: u64,
        /// Which episodes: a range of a seed set.
        request: EvaluationRequest,
    },
    /// A kind this build does not know (a newer learner); ignore it.
    Unknown {
        /// The wire value.
        kind: u32,
    },
}

/// Counters of an actor port.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ActorStats {
    /// Batches handed to the learner.
    pub batches_published: u64,
    /// Weights messages accepted.
    pub weights_received: u64,
    /// Weights and control messages rejected, by reason.
    pub rejected: RejectCounts,
    /// Dead processes' resources this port removed.
    pub dead_nodes_cleaned: u64,
}

/// Weights as received: held zero-copy in shared memory until dropped.
/// At most two may be held at once; copy them into the policy and drop.
#[derive(Debug)]
pub struct ReceivedWeights {
    sample: Sample<ipc::Service, [f32], WeightsHeader>,
}

impl ReceivedWeights {
    /// The header.
    pub fn header(&self) -> &WeightsHeader {
        self.sample.user_header()
    }

    /// The weights version.
    pub fn policy_version(&self) -> u64 {
        self.header().policy_version
    }

    /// The weight-layout fingerprint; compare it with the policy's own
    /// before loading the weights.
    pub fn weight_layout(&self) -> u64 {
        self.header().weight_layout
    }

    /// The observation normaliser that goes with the weights.
    pub fn normaliser(&self) -> &NormaliserStats {
        &self.header().normaliser
    }

    /// The flat weights.
    pub fn weights(&self) -> &[f32] {
        self.sample.payload()
    }
}

/// An actor's connection to its run. Build one per actor process with
/// [`ActorPort::connect`].
#[derive(Debug)]
pub struct ActorPort {
    actor_id: u32,
    contract: Contract,
    run: RunId,
    publisher: Publisher<ipc::Service, [Transition], BatchHeader>,
    learner_notifier: Notifier<ipc::Service>,
    weights: Subscriber<ipc::Service, [f32], WeightsHeader>,
    control: Subscriber<ipc::Service, ControlMessage, ()>,
    wakeup: WakeupListener,
    eval_results: Publisher<ipc::Service, EvalResult, ()>,
    renders: Publisher<ipc::Service, [u8], RenderHeader>,
    cleaner: Cleaner,
    next_sequence: u64,
    /// [`BatchHeader::port_id`] of this port's batches.
    port_id: u64,
    /// [`BatchHeader::host`] of this port's batches.
    host: HostName,
    stats: ActorStats,
    // Fields drop in declaration order: the ports above, then the services
    // they were made from, then the node (iceoryx2 needs that order; the
    // node, if the run's last, takes the run's last file in /dev/shm along).
    services: RunServices,
    node: RunNode,
}

impl ActorPort {
    /// Connects actor `actor_id` (`0..transport.max_actors`) to run `run`.
    /// Fails with [`ServiceOpenError::ForeignProtocol`](super::ServiceOpenError)
    /// if the run's services were made by a process with another protocol.
    /// Its batches name this machine's host name ([`HostName::this_host`]).
    pub fn connect(config: &Config, run: &RunId, actor_id: u32) -> Result<Self, ConnectError> {
        let host = HostName::this_host().map_err(ConnectError::Host)?;
        Self::connect_on(config, run, actor_id, host)
    }

    /// [`connect`](Self::connect), naming `host` as the actor's host in its batches.
    pub fn connect_on(config: &Config, run: &RunId, actor_id: u32, host: HostName) -> Result<Self, ConnectError> {
        let contract = Contract::new(config);
        let t = &contract.transport;
        if u64::from(actor_id) >= t.max_actors {
            return Err(ConnectError::ActorId { actor_id, max_actors: t.max_actors });
        }
        let node = open_node(t, run, &actor_node_name(actor_id))?;
        let mut cleaner = Cleaner::new(iceoryx2_config(t, run), Duration::from_millis(t.cleanup_interval_ms));
        let service_err = |source| ConnectError::Service { run: run.to_string(), source };
        let port_err = |source| ConnectError::Port { run: run.to_string(), source };
        let services = RunServices::open(&node, &contract).map_err(service_err)?;

        let timeout = Duration::from_millis(t.batch_send_timeout_ms);
        let make_publisher = || {
            services
                .batches
                .publisher_builder()
                .initial_max_slice_len(t.transitions_per_batch as usize)
                .allocation_strategy(AllocationStrategy::Static)
                .max_loaned_samples(1)
                // Wait for room while the learner is busy, but not past the
                // timeout (a dead learner) nor past Ctrl-C. iceoryx2 calls
                // this in a loop: after the first millisecond each retry
                // sleeps one, so a queue that stays full (a learner busy
                // with an update, a host's tunnel gone until it is cleaned)
                // costs about 1 % of a core, not a spinning one.
                .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                    if info.elapsed_time < timeout && !SignalHandler::termination_requested() {
                        if info.elapsed_time >= BACKPRESSURE_SPIN {
                            std::thread::sleep(BACKPRESSURE_SPIN);
                        }
                        BackpressureAction::Retry
                    } else {
                        BackpressureAction::DiscardDataAndFail
                    }
                })
                .create()
        };
        // A crashed predecessor's publisher holds a slot until it is cleaned.
        let publisher = match make_publisher() {
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                cleaner.run_now();
                make_publisher()
            }
            other => other,
        }
        .map_err(|cause| port_err(PortCreateError::Publisher { service: name::BATCHES, cause }))?;
        let learner_notifier = services
            .learner_wakeup
            .notifier_builder()
            .default_event_id(event::BATCH)
            .create()
            .map_err(|cause| port_err(PortCreateError::Notifier { service: name::LEARNER_WAKEUP, cause }))?;
        // The publisher exists before anything can deliver weights to this
        // actor: the learner connects to an actor's publisher before it
        // serves it weights, so the first batches never meet an unconnected
        // subscriber (iceoryx2 drops those when the queue is full).
        let weights = services
            .weights
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::WEIGHTS, cause }))?;
        let control = services
            .control
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::CONTROL, cause }))?;
        let wakeup = services
            .actor_wakeup
            .listener_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Listener { service: name::ACTOR_WAKEUP, cause }))?;
        let wakeup = WakeupListener::new(wakeup, name::ACTOR_WAKEUP).map_err(port_err)?;
        let eval_results = services
            .eval_results
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::EVAL_RESULTS, cause }))?;
        let renders = services
            .renders
            .publisher_builder()
            .initial_max_slice_len(t.max_render_bytes as usize)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::RENDERS, cause }))?;
        // Now tell the learner to connect and serve the newest weights.
        if let Err(e) = learner_notifier.notify_with_custom_event_id(event::PEER_JOINED) {
            tracing::warn!(actor_id, error = ?e, "cannot tell the learner this actor joined");
        }
        let port_id = port_id_of(&publisher.id().to_string());
        tracing::info!(
            run = %run,
            actor_id,
            %host,
            port_id = format_args!("{port_id:016x}"),
            fingerprint = format_args!("{:016x}", contract.fingerprint),
            "actor connected"
        );
        Ok(Self {
            actor_id,
            contract,
            run: run.clone(),
            publisher,
            learner_notifier,
            weights,
            control,
            wakeup,
            eval_results,
            renders,
            cleaner,
            next_sequence: 0,
            port_id,
            host,
            stats: ActorStats::default(),
            services,
            node,
        })
    }

    /// This actor's id.
    pub fn actor_id(&self) -> u32 {
        self.actor_id
    }

    /// The run.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// The counters.
    pub fn stats(&self) -> ActorStats {
        ActorStats { dead_nodes_cleaned: self.cleaner.cleaned(), ..self.stats.clone() }
    }

    /// Starts a batch made by weights `policy_version`: loans shared memory
    /// for `transport.transitions_per_batch` transitions, which
    /// [`BatchWriter::push`] writes in place.
    pub fn begin_batch(&mut self, policy_version: u64) -> Result<BatchWriter<'_>, LoanBatchError> {
        let loan_time_ns = monotonic_ns();
        let n = self.contract.transport.transitions_per_batch as usize;
        let sample = self.publisher.loan_slice_uninit(n).map_err(|cause| LoanBatchError::Loan {
            actor_id: self.actor_id,
            transitions: n as u64,
            cause,
        })?;
        let mut sample = sample;
        let slots = sample.payload_mut().as_mut_ptr();
        Ok(BatchWriter {
            port: self,
            sample,
            slots,
            capacity: n,
            len: 0,
            truncations: 0,
            episodes: EpisodeStats::default(),
            policy_version,
            loan_time_ns,
        })
    }

    /// The newest weights that arrived since the last call, if any,
    /// validated (fingerprint, sizes, finite numbers); rejected ones are
    /// logged and counted. Non-blocking.
    pub fn latest_weights(&mut self) -> Result<Option<ReceivedWeights>, ReceiveMessageError> {
        let mut newest = None;
        loop {
            let sample = self.weights.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::WEIGHTS,
                limit_hint: "two ReceivedWeights",
                cause,
            })?;
            let Some(sample) = sample else { break };
            let c = &self.contract;
            match check_weights(
                sample.user_header(),
                sample.payload(),
                c.fingerprint,
                c.observation_dim,
                c.transport.max_weights,
            ) {
                Ok(()) => {
                    self.stats.weights_received += 1;
                    newest = Some(ReceivedWeights { sample });
                }
                Err(reject) => {
                    tracing::warn!(actor_id = self.actor_id, %reject, "rejected weights");
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
        Ok(newest)
    }

    /// The next control message for this actor, if any. Non-blocking.
    pub fn poll_control(&mut self) -> Result<Option<Control>, ReceiveMessageError> {
        loop {
            let sample = self.control.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::CONTROL,
                limit_hint: "one control sample",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let m = *sample.payload();
            if m.fingerprint != self.contract.fingerprint {
                tracing::warn!(
                    actor_id = self.actor_id,
                    fingerprint = m.fingerprint,
                    "rejected a foreign control message"
                );
                self.stats.rejected.add(super::validate::RejectKind::Fingerprint);
                continue;
            }
            if !m.is_for(self.actor_id) {
                continue;
            }
            return Ok(Some(match ControlKind::from_wire(m.kind) {
                Some(ControlKind::Stop) => Control::Stop,
                Some(kind @ (ControlKind::Evaluate | ControlKind::Render)) => {
                    let Some(seeds) = m.seed_set() else {
                        tracing::warn!(
                            actor_id = self.actor_id,
                            ?kind,
                            seed_purpose = m.seed_purpose,
                            "rejected a request of unknown seed purpose"
                        );
                        self.stats.rejected.add(super::validate::RejectKind::Malformed);
                        continue;
                    };
                    let request = EvaluationRequest { seeds, first_episode: m.first_episode, episodes: m.count };
                    let (request_id, policy_version) = (m.request_id, m.policy_version);
                    if kind == ControlKind::Render {
                        Control::Render { request_id, policy_version, request }
                    } else {
                        Control::Evaluate { request_id, policy_version, request }
                    }
                }
                Some(ControlKind::Collect) => Control::Collect { policy_version: m.policy_version, batches: m.count },
                None => {
                    tracing::warn!(
                        actor_id = self.actor_id,
                        kind = m.kind,
                        "ignoring a control message of unknown kind"
                    );
                    Control::Unknown { kind: m.kind }
                }
            }));
        }
    }

    /// Sleeps until weights or a control message arrive, `timeout` passes,
    /// or SIGINT/SIGTERM arrives; removes dead processes' resources every
    /// `transport.cleanup_interval_ms` meanwhile. Then call
    /// [`latest_weights`](Self::latest_weights) and
    /// [`poll_control`](Self::poll_control).
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, WaitError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            // Wake-ups of messages already taken must not end the next
            // block at once; messages already here (their wake-up may have
            // been drained by `publish`) end the wait now.
            self.drain_wakeups()?;
            if self.has_messages() {
                return Ok(Wake::Events);
            }
            self.cleaner.run_if_due();
            let left = deadline.map_or(Duration::MAX, |d| d.saturating_duration_since(Instant::now()));
            let slice = left.min(self.cleaner.time_until_due());
            match self.wakeup.wait(slice)? {
                // The messages are read before the events: the events are
                // drained by the next wait (or `publish`).
                Wake::Events if self.has_messages() => return Ok(Wake::Events),
                Wake::Events => continue,
                Wake::Timeout if !left.is_zero() && slice < left => continue,
                wake => return Ok(wake),
            }
        }
    }

    fn has_messages(&self) -> bool {
        self.weights.has_samples().unwrap_or(false) || self.control.has_samples().unwrap_or(false)
    }

    /// Sends the answer to an evaluation request (its `fingerprint` and
    /// `actor_id` are filled in) and wakes the learner.
    pub fn publish_eval_result(&mut self, mut result: EvalResult) -> Result<(), PublishEvalResultError> {
        result.fingerprint = self.contract.fingerprint;
        result.actor_id = self.actor_id;
        result.reserved = 0;
        if let Err(e) = self.eval_results.update_connections() {
            tracing::debug!(actor_id = self.actor_id, error = ?e, "connecting to the learner's result subscriber failed");
        }
        self.eval_results.send_copy(result).map_err(|cause| PublishEvalResultError::Send {
            actor_id: self.actor_id,
            request_id: result.request_id,
            cause,
        })?;
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::EVAL_RESULT) {
            tracing::warn!(actor_id = self.actor_id, error = ?e, "evaluation result sent but the learner's wake-up failed");
        }
        Ok(())
    }

    /// Sends the animation answering render request `request_id`: `gif`
    /// (a GIF89a file of `frames` frames, at most `transport.max_render_bytes`)
    /// drawn with the weights `policy_version`, copied into shared memory
    /// once; then wakes the learner.
    pub fn publish_render(
        &mut self,
        request_id: u64,
        policy_version: u64,
        frames: u32,
        gif: &[u8],
    ) -> Result<(), PublishRenderError> {
        let actor_id = self.actor_id;
        let max = self.contract.transport.max_render_bytes;
        if gif.len() as u64 > max {
            return Err(PublishRenderError::TooLarge { actor_id, request_id, bytes: gif.len(), max });
        }
        if let Err(e) = self.renders.update_connections() {
            tracing::debug!(actor_id, error = ?e, "connecting to the learner's render subscriber failed");
        }
        let mut sample = self.renders.loan_slice_uninit(gif.len()).map_err(|cause| PublishRenderError::Loan {
            actor_id,
            bytes: gif.len(),
            cause,
        })?;
        *sample.user_header_mut() = RenderHeader {
            fingerprint: self.contract.fingerprint,
            request_id,
            policy_version,
            byte_count: gif.len() as u64,
            actor_id,
            frames,
        };
        let sample = sample.write_from_slice(gif);
        let delivered = sample.send().map_err(|cause| PublishRenderError::Send { actor_id, request_id, cause })?;
        if delivered == 0 {
            return Err(PublishRenderError::NoLearner { actor_id, request_id });
        }
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::RENDER) {
            tracing::warn!(actor_id, error = ?e, "animation sent but the learner's wake-up failed");
        }
        Ok(())
    }

    /// Tells the learner this actor is here and idle (the join wake-up,
    /// [`event::PEER_JOINED`]). A learner on another host cannot see this
    /// actor's node; an actor that no request reached for a while says so
    /// again, and the learner's next request then goes to every actor.
    pub fn announce(&self) {
        if let Err(e) = self.learner_notifier.notify_with_custom_event_id(event::PEER_JOINED) {
            tracing::debug!(actor_id = self.actor_id, error = ?e, "cannot tell the learner this actor is idle");
        }
    }

    /// True once SIGINT or SIGTERM arrived (iceoryx2 catches them). Check
    /// it between steps; cheap.
    pub fn termination_requested(&self) -> bool {
        self.node.wait(Duration::ZERO).is_err()
    }

    /// Removes dead processes' resources if `transport.cleanup_interval_ms`
    /// has passed since the last time (a `kill -9`ed learner's subscriber
    /// goes, so [`learner_connected`](Self::learner_connected) turns false);
    /// returns the dead nodes removed. [`wait`](Self::wait) does this too; an
    /// actor busy collecting calls it between fragments. Non-blocking.
    pub fn maintain(&mut self) -> u64 {
        self.cleaner.run_if_due()
    }

    /// True if a learner is subscribed to the batches (a crashed one counts
    /// until it is cleaned, see [`maintain`](Self::maintain)).
    pub fn learner_connected(&self) -> bool {
        self.services.batches.dynamic_config().number_of_subscribers() > 0
    }

    fn drain_wakeups(&mut self) -> Result<(), WaitError> {
        self.wakeup.drain(&mut |_| {})
    }
}

/// A batch being written in place into shared memory. Push exactly the
/// fragment's steps, then [`publish`](Self::publish). Dropping it unsent
/// returns the memory.
pub struct BatchWriter<'a> {
    port: &'a mut ActorPort,
    sample: SampleMutUninit<ipc::Service, [MaybeUninit<Transition>], BatchHeader>,
    /// The loaned slice's start: shared memory stays put while loaned.
    slots: *mut MaybeUninit<Transition>,
    capacity: usize,
    len: usize,
    /// Truncated transitions so far: entries of the header's table in use.
    truncations: usize,
    episodes: EpisodeStats,
    policy_version: u64,
    loan_time_ns: u64,
}

impl BatchWriter<'_> {
    /// Transitions written so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if none was written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `transport.transitions_per_batch`.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// True when no more fit.
    pub fn is_full(&self) -> bool {
        self.len == self.capacity()
    }

    /// Writes one step in place: the observation it was chosen from (the
    /// preset's dimension), the unclipped action sample, its log-probability
    /// under the batch's policy, the reward, and how the step ended.
    pub fn push(
        &mut self,
        observation: &[f32],
        action: [f32; ACTION_DIM],
        log_prob: f32,
        reward: f32,
        end: StepEnd<'_>,
    ) -> Result<(), WriteBatchError> {
        if self.is_full() {
            return Err(WriteBatchError::Full { capacity: self.capacity() });
        }
        let dim = self.port.contract.observation_dim;
        check_dim(observation, dim)?;
        let (mut terminal, mut truncated) = (0, 0);
        match end {
            StepEnd::Continues => {}
            StepEnd::Terminal(e) => {
                terminal = 1;
                self.episodes.record(e.episode_return, e.length_steps, e.success);
            }
            StepEnd::Truncated { next_observation, episode: e } => {
                if self.truncations == MAX_TRUNCATIONS_PER_BATCH {
                    return Err(WriteBatchError::TooManyTruncations { max: MAX_TRUNCATIONS_PER_BATCH });
                }
                let slot = pad(next_observation, dim)?;
                self.sample.user_header_mut().truncated_next_observations[self.truncations] = slot;
                self.truncations += 1;
                truncated = 1;
                self.episodes.record(e.episode_return, e.length_steps, e.success);
            }
        }
        // Written field by field straight into shared memory: no
        // intermediate copy of the transition.
        // SAFETY: `len < capacity` (checked above) and `slots` points at the
        // loaned slice of `capacity` elements, which this writer owns; every
        // field (and so every byte: the layout has no padding) is written
        // before `publish` assumes the slot initialised.
        unsafe {
            let t = (*self.slots.add(self.len)).as_mut_ptr();
            let obs = &mut (*t).observation;
            obs[..dim].copy_from_slice(observation);
            obs[dim..].fill(0.0);
            (*t).action = action;
            (*t).log_prob = log_prob;
            (*t).reward = reward;
            (*t).terminal = terminal;
            (*t).truncated = truncated;
            (*t).reserved = [0; 2];
        }
        self.len += 1;
        Ok(())
    }

    /// Sends the batch to the learner and wakes it; `final_observation` is
    /// the observation after the last pushed step. Returns the batch's
    /// sequence number. Waits while the learner's queue for this actor is
    /// full, at most `transport.batch_send_timeout_ms`.
    pub fn publish(self, final_observation: &[f32]) -> Result<u64, PublishBatchError> {
        let Self { port, mut sample, len, truncations, episodes, policy_version, loan_time_ns, .. } = self;
        let actor_id = port.actor_id;
        if len == 0 {
            return Err(PublishBatchError::Empty { actor_id });
        }
        let dim = port.contract.observation_dim;
        let final_observation =
            pad(final_observation, dim).map_err(|source| PublishBatchError::FinalObservation { actor_id, source })?;
        for slot in &mut sample.payload_mut()[len..] {
            slot.write(Transition::ZERO);
        }
        let sequence = port.next_sequence;
        port.next_sequence += 1;
        let header = sample.user_header_mut();
        // `push` wrote the first `truncations` entries in place.
        header.truncated_next_observations[truncations..].fill([0.0; MAX_OBSERVATION_DIM]);
        header.fingerprint = port.contract.fingerprint;
        header.actor_id = actor_id;
        header.observation_dim = dim as u32;
        header.sequence = sequence;
        header.policy_version = policy_version;
        header.transitions = len as u32;
        header.truncations = truncations as u32;
        header.episodes = episodes;
        header.final_observation = final_observation;
        header.loan_time_ns = loan_time_ns;
        header.port_id = port.port_id;
        header.host = port.host;
        header.send_time_ns = realtime_ns();
        // SAFETY: slots 0..len were written by `push`, the rest just above.
        let sample = unsafe { sample.assume_init() };
        let delivered = sample.send().map_err(|cause| PublishBatchError::Send { actor_id, sequence, cause })?;
        if delivered == 0 {
            return Err(PublishBatchError::NoLearner { actor_id, sequence });
        }
        port.stats.batches_published += 1;
        if let Err(e) = port.learner_notifier.notify() {
            tracing::warn!(actor_id, error = ?e, "batch sent but the learner's wake-up failed");
        }
        // Wake-ups for weights and control are consumed by `wait`; an actor
        // that never waits must not let them pile up.
        if let Err(e) = port.drain_wakeups() {
            tracing::debug!(actor_id, error = %e, "draining wake-ups failed");
        }
        Ok(sequence)
    }
}

/// [`BatchHeader::port_id`] of the publisher whose iceoryx2 id reads `id`: a hash, never 0.
fn port_id_of(id: &str) -> u64 {
    let mut h = crate::hash::Fnv1a64::new();
    h.write_field(id.as_bytes());
    h.finish().max(1)
}

/// `values` (the preset's dimension) padded with zeros.
fn pad(values: &[f32], dim: usize) -> Result<[f32; MAX_OBSERVATION_DIM], WriteBatchError> {
    check_dim(values, dim)?;
    let mut out = [0.0; MAX_OBSERVATION_DIM];
    out[..dim].copy_from_slice(values);
    Ok(out)
}

/// An observation must have the preset's dimension.
fn check_dim(values: &[f32], dim: usize) -> Result<(), WriteBatchError> {
    if values.len() != dim {
        return Err(WriteBatchError::ObservationDim { got: values.len(), dim });
    }
    Ok(())
}
