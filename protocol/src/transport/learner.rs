//! The learner's side: receive validated batches, publish weights, send
//! control messages, count what was rejected or lost, wait without spinning.

use std::collections::{BTreeSet, HashMap};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::config::Config;
use crate::evaluation::EvaluationRequest;

use super::cleanup::{node_census, Cleaner};
use super::clock::{monotonic_ns, realtime_ns};
use super::error::{
    ConnectError, PortCreateError, PublishWeightsError, ReceiveMessageError, SendControlError, WaitError,
};
use super::messages::{
    BatchHeader, ControlKind, ControlMessage, EvalResult, NormaliserStats, RenderHeader, Transition, WeightsHeader,
};
use super::node::{actor_id_of_node, iceoryx2_config, open_node, RunId, RunNode, LEARNER_NODE_NAME, TUNNEL_NODE_NAME};
use super::services::{event, name, Contract, RunServices};
use super::validate::{check_batch, check_render, copy_finite, BatchRules, Reject, RejectCounts, RejectKind};
use super::wait::{Wake, WakeupListener};

/// A batch that passed every check, held zero-copy in shared memory until
/// dropped (at most `transport.learner_max_held_batches` at once).
#[derive(Debug)]
pub struct ReceivedBatch {
    sample: Sample<ipc::Service, [Transition], BatchHeader>,
}

impl ReceivedBatch {
    /// The header.
    pub fn header(&self) -> &BatchHeader {
        self.sample.user_header()
    }

    /// The transitions in use (`header().transitions` of them).
    pub fn transitions(&self) -> &[Transition] {
        &self.sample.payload()[..self.header().transitions as usize]
    }

    /// The sending actor port ([`BatchHeader::port_id`], hex): unique per
    /// actor process, also through a tunnel, so (port id,
    /// [`BatchHeader::sequence`]) names a batch across actor restarts (a
    /// restarted actor starts its sequence over).
    pub fn port_id(&self) -> String {
        format!("{:016x}", self.header().port_id)
    }

    /// Milliseconds from the actor's send to now ([`BatchHeader::send_time_ns`]).
    pub fn latency_ms(&self) -> f64 {
        realtime_ns().saturating_sub(self.header().send_time_ns) as f64 / 1e6
    }

    /// The actor's host (checked on arrival).
    pub fn host(&self) -> &str {
        self.header().host.as_str()
    }

    /// Nanoseconds since the actor loaned the batch (same-host monotonic clock).
    pub fn age_ns(&self) -> u64 {
        monotonic_ns().saturating_sub(self.header().loan_time_ns)
    }
}

/// A subscriber made by `make` on a service that allows one: if the slot
/// is taken (a crashed predecessor's, until cleaned), dead processes'
/// resources are removed once and `make` is tried again.
fn sole_subscriber<S>(
    cleaner: &mut Cleaner,
    make: impl Fn() -> Result<S, SubscriberCreateError>,
) -> Result<S, SubscriberCreateError> {
    match make() {
        Err(SubscriberCreateError::ExceedsMaxSupportedSubscribers) => {
            cleaner.run_now();
            make()
        }
        other => other,
    }
}

/// A request of `kind` (an evaluation or a render) for `request`'s
/// episodes with the weights `policy_version`, to actor `actor_id`,
/// answered under `request_id`.
fn episodes_request(
    kind: ControlKind,
    actor_id: u32,
    request_id: u64,
    policy_version: u64,
    request: &EvaluationRequest,
) -> ControlMessage {
    ControlMessage {
        kind: kind.wire(),
        actor_id,
        policy_version,
        count: request.episodes,
        request_id,
        first_episode: request.first_episode,
        seed_base: request.seeds.base_seed,
        seed_stream: request.seeds.stream,
        seed_purpose: request.seeds.purpose.wire(),
        ..Default::default()
    }
}

/// An animation as received, checked ([`check_render`]): held zero-copy in
/// shared memory until dropped (one at a time).
#[derive(Debug)]
pub struct ReceivedRender {
    sample: Sample<ipc::Service, [u8], RenderHeader>,
}

impl ReceivedRender {
    /// The header: request id, weights version, byte count, frames, actor.
    pub fn header(&self) -> &RenderHeader {
        self.sample.user_header()
    }

    /// The GIF file's bytes.
    pub fn gif(&self) -> &[u8] {
        self.sample.payload()
    }
}

/// Counters of a learner port, for the metrics.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LearnerStats {
    /// Batches accepted.
    pub accepted: u64,
    /// Batches rejected, by reason.
    pub rejected: RejectCounts,
    /// Batches missing from the sequence numbers (lost on the way, e.g.
    /// an actor's publish timed out).
    pub lost: u64,
    /// Actor ports seen to start over (a restarted actor process).
    pub actor_restarts: u64,
    /// Dead processes' resources this port removed.
    pub dead_nodes_cleaned: u64,
}

#[derive(Debug, Clone, Copy)]
struct ActorTrack {
    origin: u64,
    next_sequence: u64,
}

/// The learner's connection to its run. Build one with [`LearnerPort::connect`].
#[derive(Debug)]
pub struct LearnerPort {
    contract: Contract,
    rules: BatchRules,
    run: RunId,
    batches: Subscriber<ipc::Service, [Transition], BatchHeader>,
    wakeup: WakeupListener,
    weights: Publisher<ipc::Service, [f32], WeightsHeader>,
    control: Publisher<ipc::Service, ControlMessage, ()>,
    actor_notifier: Notifier<ipc::Service>,
    eval_results: Subscriber<ipc::Service, EvalResult, ()>,
    renders: Subscriber<ipc::Service, [u8], RenderHeader>,
    cleaner: Cleaner,
    current_version: Option<u64>,
    control_sequence: u64,
    actors: HashMap<u32, ActorTrack>,
    stats: LearnerStats,
    /// Join wake-ups seen ([`event::PEER_JOINED`]).
    joins: u64,
    // Fields drop in declaration order: the ports above, then the services
    // they were made from, then the node (iceoryx2 needs that order; the
    // node, if the run's last, takes the run's last file in /dev/shm along).
    services: RunServices,
    node: RunNode,
}

impl LearnerPort {
    /// Connects the learner to run `run`. Fails with
    /// [`ServiceOpenError::ForeignProtocol`](super::ServiceOpenError) if the
    /// run's services were made by a process with another protocol, and
    /// with a subscriber error if another learner serves the run.
    pub fn connect(config: &Config, run: &RunId) -> Result<Self, ConnectError> {
        let contract = Contract::new(config);
        let t = &contract.transport;
        let node = open_node(t, run, LEARNER_NODE_NAME)?;
        if node_census(node.config()).alive.iter().filter(|n| *n == LEARNER_NODE_NAME).count() > 1 {
            return Err(ConnectError::LearnerRunning { run: run.to_string() });
        }
        let mut cleaner = Cleaner::new(iceoryx2_config(t, run), Duration::from_millis(t.cleanup_interval_ms));
        let service_err = |source| ConnectError::Service { run: run.to_string(), source };
        let port_err = |source| ConnectError::Port { run: run.to_string(), source };
        let services = RunServices::open(&node, &contract).map_err(service_err)?;

        let wakeup = services
            .learner_wakeup
            .listener_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Listener { service: name::LEARNER_WAKEUP, cause }))?;
        let wakeup = WakeupListener::new(wakeup, name::LEARNER_WAKEUP).map_err(port_err)?;
        // A crashed predecessor's subscriber holds the one slot until cleaned.
        let batches = sole_subscriber(&mut cleaner, || services.batches.subscriber_builder().create())
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::BATCHES, cause }))?;
        let weights = services
            .weights
            .publisher_builder()
            .initial_max_slice_len(t.max_weights as usize)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::WEIGHTS, cause }))?;
        let control = services
            .control
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|cause| port_err(PortCreateError::Publisher { service: name::CONTROL, cause }))?;
        let actor_notifier = services
            .actor_wakeup
            .notifier_builder()
            .default_event_id(event::WEIGHTS)
            .create()
            .map_err(|cause| port_err(PortCreateError::Notifier { service: name::ACTOR_WAKEUP, cause }))?;
        let eval_results = services
            .eval_results
            .subscriber_builder()
            .create()
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::EVAL_RESULTS, cause }))?;
        let renders = sole_subscriber(&mut cleaner, || services.renders.subscriber_builder().create())
            .map_err(|cause| port_err(PortCreateError::Subscriber { service: name::RENDERS, cause }))?;
        let rules = contract.batch_rules();
        tracing::info!(run = %run, fingerprint = format_args!("{:016x}", contract.fingerprint), "learner connected");
        Ok(Self {
            contract,
            rules,
            run: run.clone(),
            batches,
            wakeup,
            weights,
            control,
            actor_notifier,
            eval_results,
            renders,
            cleaner,
            current_version: None,
            control_sequence: 0,
            actors: HashMap::new(),
            stats: LearnerStats::default(),
            joins: 0,
            services,
            node,
        })
    }

    /// The run.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// The counters.
    pub fn stats(&self) -> LearnerStats {
        LearnerStats { dead_nodes_cleaned: self.cleaner.cleaned(), ..self.stats.clone() }
    }

    /// The newest published policy version (`None` before the first).
    pub fn current_policy_version(&self) -> Option<u64> {
        self.current_version
    }

    /// Actor ports currently connected (publishers on `batches`; a crashed
    /// one counts until it is cleaned).
    pub fn connected_actors(&self) -> usize {
        self.services.batches.dynamic_config().number_of_publishers()
    }

    /// The ids of this run's actors whose processes are alive now, from
    /// iceoryx2's node list (actor nodes are named `actor-<id>`). A
    /// `kill -9`ed actor drops out as soon as its process is gone (iceoryx2
    /// then lists its node as dead), before its resources are cleaned; a
    /// restarted one is back once it connected. Unlike
    /// [`connected_actors`](Self::connected_actors) this is not a read of
    /// shared memory: it scans iceoryx2's node folder and opens each of the
    /// run's nodes' small files (0.3 ms with three nodes, measured by
    /// `tests/tests/ipc_live_actors.rs`), so call it once per collection
    /// round, not per batch.
    pub fn live_actor_ids(&self) -> BTreeSet<u32> {
        node_census(self.node.config()).alive.iter().filter_map(|name| actor_id_of_node(name)).collect()
    }

    /// The next batch that passes every check, if any; rejected ones are
    /// logged with their reason and counted in [`stats`](Self::stats).
    /// Non-blocking.
    pub fn receive(&mut self) -> Result<Option<ReceivedBatch>, ReceiveMessageError> {
        loop {
            let sample = self.batches.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::BATCHES,
                limit_hint: "transport.learner_max_held_batches",
                cause,
            })?;
            let Some(sample) = sample else {
                // All taken: now the wake-ups (joins), off the path from an
                // actor's notify to the learner holding its batch.
                self.handle_events();
                return Ok(None);
            };
            match self.check(&sample) {
                Ok(()) => {
                    self.stats.accepted += 1;
                    return Ok(Some(ReceivedBatch { sample }));
                }
                Err(reject) => {
                    let h = sample.user_header();
                    tracing::warn!(
                        actor_id = h.actor_id,
                        sequence = h.sequence,
                        publisher = %sample.origin(),
                        %reject,
                        "rejected a batch"
                    );
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
    }

    fn check(&mut self, sample: &Sample<ipc::Service, [Transition], BatchHeader>) -> Result<(), Reject> {
        let header = sample.user_header();
        check_batch(header, sample.payload(), &self.rules, self.current_version)?;
        self.track_sequence(header)
    }

    /// Sequence numbers per actor port: a repeat is rejected, a gap counted
    /// as lost; a new publisher for an actor id (a restart) starts over.
    fn track_sequence(&mut self, header: &BatchHeader) -> Result<(), Reject> {
        let origin = header.port_id;
        let track = self.actors.entry(header.actor_id).or_insert(ActorTrack { origin, next_sequence: 0 });
        if track.origin != origin {
            tracing::info!(actor_id = header.actor_id, host = %header.host, "actor restarted: a new port publishes under its id");
            self.stats.actor_restarts += 1;
            *track = ActorTrack { origin, next_sequence: 0 };
        }
        if header.sequence < track.next_sequence {
            return Err(Reject {
                kind: RejectKind::Duplicate,
                detail: format!("sequence {} again (expected {})", header.sequence, track.next_sequence),
            });
        }
        if header.sequence > track.next_sequence {
            let missing = header.sequence - track.next_sequence;
            tracing::warn!(actor_id = header.actor_id, missing, "batches missing from the sequence");
            self.stats.lost += missing;
        }
        track.next_sequence = header.sequence + 1;
        Ok(())
    }

    /// Publishes weights `version` (strictly increasing) with their layout
    /// fingerprint and normaliser; every actor, also one that connects
    /// later, gets them. Batches are then checked against this version.
    /// Weights with a NaN or infinity are refused
    /// ([`PublishWeightsError::NotFinite`]).
    pub fn publish_weights(
        &mut self,
        version: u64,
        weight_layout: u64,
        normaliser: &NormaliserStats,
        weights: &[f32],
    ) -> Result<(), PublishWeightsError> {
        let count = weights.len();
        let max = self.contract.transport.max_weights;
        if count as u64 > max {
            return Err(PublishWeightsError::TooMany { count, max });
        }
        if let Some(last) = self.current_version.filter(|last| version <= *last) {
            return Err(PublishWeightsError::VersionNotNewer { version, last });
        }
        // Actors that get these weights may publish at once: be connected.
        self.connect_publishers();
        let loan_time_ns = monotonic_ns();
        let mut sample =
            self.weights.loan_slice_uninit(count).map_err(|cause| PublishWeightsError::Loan { count, cause })?;
        *sample.user_header_mut() = WeightsHeader {
            fingerprint: self.contract.fingerprint,
            policy_version: version,
            weight_layout,
            weight_count: count as u64,
            normaliser: *normaliser,
            loan_time_ns,
        };
        // One pass over the weights: copied in and checked together, once
        // here, so actors need not scan every weight again.
        let finite = copy_finite(sample.payload_mut(), weights);
        // SAFETY: `copy_finite` wrote every element (the loan has `weights.len()`).
        let sample = unsafe { sample.assume_init() };
        if !finite {
            return Err(PublishWeightsError::NotFinite { version });
        }
        sample.send().map_err(|cause| PublishWeightsError::Send { version, cause })?;
        self.current_version = Some(version);
        self.notify_actors(event::WEIGHTS);
        Ok(())
    }

    /// Tells every actor to stop (also actors that connect later).
    pub fn send_stop(&mut self) -> Result<(), SendControlError> {
        self.send_control(ControlMessage {
            kind: ControlKind::Stop.wire(),
            actor_id: ControlMessage::EVERY_ACTOR,
            ..Default::default()
        })
    }

    /// Asks actor `actor_id` ([`ControlMessage::EVERY_ACTOR`]: every actor)
    /// to collect `batches` batches with the weights `policy_version`
    /// (`u64::MAX`: without end), replacing its earlier quota.
    pub fn send_collect(&mut self, actor_id: u32, policy_version: u64, batches: u64) -> Result<(), SendControlError> {
        self.send_control(ControlMessage {
            kind: ControlKind::Collect.wire(),
            actor_id,
            policy_version,
            count: batches,
            ..Default::default()
        })
    }

    /// Asks actor `actor_id` to run `request`'s evaluation episodes with
    /// the deterministic policy of `policy_version`; it answers with an
    /// [`EvalResult`] carrying `request_id`
    /// ([`receive_eval_result`](Self::receive_eval_result)).
    pub fn send_evaluate(
        &mut self,
        actor_id: u32,
        request_id: u64,
        policy_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), SendControlError> {
        self.send_control(episodes_request(ControlKind::Evaluate, actor_id, request_id, policy_version, request))
    }

    /// Asks actor `actor_id` ([`ControlMessage::EVERY_ACTOR`]: every actor)
    /// to draw `request`'s episodes with the deterministic policy of
    /// `policy_version` as one animated GIF; it answers on `renders` with a
    /// [`RenderHeader`] carrying `request_id` ([`receive_render`](Self::receive_render)).
    pub fn send_render(
        &mut self,
        actor_id: u32,
        request_id: u64,
        policy_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), SendControlError> {
        self.send_control(episodes_request(ControlKind::Render, actor_id, request_id, policy_version, request))
    }

    /// The next animation from any actor that passes [`check_render`], if
    /// one arrived; rejected ones are logged with their reason and counted
    /// in [`stats`](Self::stats). Drop it before the next call. Non-blocking.
    pub fn receive_render(&mut self) -> Result<Option<ReceivedRender>, ReceiveMessageError> {
        loop {
            let sample = self.renders.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::RENDERS,
                limit_hint: "one ReceivedRender",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let t = &self.contract.transport;
            match check_render(
                sample.user_header(),
                sample.payload(),
                self.contract.fingerprint,
                t.max_actors,
                t.max_render_bytes,
            ) {
                Ok(()) => return Ok(Some(ReceivedRender { sample })),
                Err(reject) => {
                    let h = sample.user_header();
                    tracing::warn!(actor_id = h.actor_id, request_id = h.request_id, %reject, "rejected an animation");
                    self.stats.rejected.add(reject.kind);
                }
            }
        }
    }

    /// The next evaluation result from any actor, if one arrived. Results
    /// of another protocol are dropped and counted. Non-blocking.
    pub fn receive_eval_result(&mut self) -> Result<Option<EvalResult>, ReceiveMessageError> {
        loop {
            let sample = self.eval_results.receive().map_err(|cause| ReceiveMessageError::Receive {
                service: name::EVAL_RESULTS,
                limit_hint: "one evaluation result",
                cause,
            })?;
            let Some(sample) = sample else { return Ok(None) };
            let r = *sample.payload();
            if r.fingerprint != self.contract.fingerprint {
                tracing::warn!(actor_id = r.actor_id, "rejected a foreign evaluation result");
                self.stats.rejected.add(RejectKind::Fingerprint);
                continue;
            }
            if !r.totals.is_consistent() || r.reserved != 0 {
                tracing::warn!(actor_id = r.actor_id, totals = ?r.totals, "rejected a malformed evaluation result");
                self.stats.rejected.add(RejectKind::Malformed);
                continue;
            }
            return Ok(Some(r));
        }
    }

    /// Sends a control message; its `fingerprint` and `sequence` are filled in.
    pub fn send_control(&mut self, mut message: ControlMessage) -> Result<(), SendControlError> {
        self.control_sequence += 1;
        message.fingerprint = self.contract.fingerprint;
        message.sequence = self.control_sequence;
        self.control.send_copy(message).map_err(|cause| SendControlError::Send { kind: message.kind, cause })?;
        self.notify_actors(event::CONTROL);
        Ok(())
    }

    fn notify_actors(&self, id: iceoryx2::port::event_id::EventId) {
        if let Err(e) = self.actor_notifier.notify_with_custom_event_id(id) {
            tracing::warn!(error = ?e, "waking the actors failed");
        }
    }

    /// Sleeps until a batch, an evaluation result or an animation arrives, `timeout` passes, or SIGINT/SIGTERM
    /// arrives; meanwhile removes dead processes' resources every
    /// `transport.cleanup_interval_ms` and serves the newest weights to
    /// actors that join. Then call [`receive`](Self::receive) until `None`.
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, WaitError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            // Joins first, and no stale wake-up may end the block below at once.
            self.handle_events();
            if self.has_messages() {
                return Ok(Wake::Events);
            }
            if self.cleaner.run_if_due() > 0 {
                self.serve_late_joiners();
            }
            let left = deadline.map_or(Duration::MAX, |d| d.saturating_duration_since(Instant::now()));
            let slice = left.min(self.cleaner.time_until_due());
            match self.wakeup.wait(slice)? {
                // Straight to the batch: its wake-up is drained by the
                // `receive` that finds nothing more, or the next wait.
                Wake::Events if self.has_messages() => return Ok(Wake::Events),
                Wake::Events => continue,
                Wake::Timeout if !left.is_zero() && slice < left => continue,
                wake => return Ok(wake),
            }
        }
    }

    fn has_messages(&self) -> bool {
        self.batches.has_samples().unwrap_or(false)
            || self.eval_results.has_samples().unwrap_or(false)
            || self.renders.has_samples().unwrap_or(false)
    }

    /// True if a tunnel to other hosts is alive on this host (its node is
    /// listed): actors may then be remote, out of the node list's sight.
    pub fn tunnel_present(&self) -> bool {
        node_census(self.node.config()).alive.iter().any(|n| n == TUNNEL_NODE_NAME)
    }

    /// How many times actors joined (wake-ups that a process joined, also
    /// from other hosts through a tunnel, where the node list cannot show
    /// them); a process that joined may not have been asked for anything yet.
    pub fn joins(&self) -> u64 {
        self.joins
    }

    /// Serves actors that joined since the last call (they get the newest
    /// weights and control history), connects to their batch publishers,
    /// and removes dead processes' resources when due. Non-blocking. [`wait`](Self::wait) and
    /// [`receive`](Self::receive) do this too; a learner busy elsewhere
    /// (a long PPO update) should call it every
    /// `transport.cleanup_interval_ms` or so, since iceoryx2 hands a late
    /// subscriber its history only when the publisher acts.
    pub fn poll(&mut self) {
        if self.cleaner.run_if_due() > 0 {
            self.serve_late_joiners();
        }
        self.handle_events();
        self.connect_publishers();
    }

    /// Connects to new actors' batch publishers. Until the subscriber has
    /// connected, an actor whose queue is full cannot wait for room:
    /// iceoryx2 drops the batch instead, to avoid a deadlock.
    fn connect_publishers(&self) {
        if let Err(e) = self.batches.update_connections() {
            tracing::warn!(error = ?e, "connecting to new batch publishers failed");
        }
    }

    /// Subscribers of the weights (actors and others; a crashed one counts
    /// until it is cleaned).
    pub fn weights_subscribers(&self) -> usize {
        self.services.weights.dynamic_config().number_of_subscribers()
    }

    /// Handles pending wake-ups without blocking (joins).
    fn handle_events(&mut self) {
        let mut joined = false;
        if let Err(e) = self.wakeup.drain(&mut |id| joined |= id == event::PEER_JOINED) {
            tracing::debug!(error = %e, "draining wake-ups failed");
        }
        if joined {
            self.joins += 1;
            self.serve_late_joiners();
        }
    }

    /// Connects to actors that joined since the last call, delivers the
    /// newest weights and control message to them now, and wakes them.
    pub fn serve_late_joiners(&self) {
        // First connect to their batch publishers: once served, they publish.
        self.connect_publishers();
        if let Err(e) = self.weights.update_connections() {
            tracing::warn!(error = ?e, "connecting new weights subscribers failed");
        }
        if let Err(e) = self.control.update_connections() {
            tracing::warn!(error = ?e, "connecting new control subscribers failed");
        }
        self.notify_actors(event::WEIGHTS);
    }
}
