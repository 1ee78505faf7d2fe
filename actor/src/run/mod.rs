//! `actor run`: one actor of a distributed training run.
//!
//! The actor joins the run's iceoryx2 services, waits for weights, then
//! repeats: between fragments it takes in control messages and the newest
//! weights; while it has a collect quota it runs one fragment
//! (`transport.transitions_per_batch` control steps) with the current
//! policy's *sampled* actions, writing each step (observation, unclipped
//! sample, its behaviour log-probability, reward, how the step ended) in
//! place into shared memory, and publishes it. Episodes continue across
//! fragments. With no quota it sleeps until the learner sends something.
//!
//! - `Collect {version, batches}` sets the quota (`u64::MAX`: no end, the
//!   asynchronous lag policy). Newer weights end a finite quota of older
//!   weights: the learner asks again for the new version.
//! - `Evaluate` runs the requested episodes with the deterministic policy
//!   (the Gaussian's mean) in a second environment, so the training
//!   episodes in progress are untouched, and answers with the totals.
//! - `Render` draws the requested episodes the same way (deterministic
//!   policy, second environment) as an animated GIF ([`crate::render`]) and
//!   sends it on `renders`; a failure is logged and the actor goes on (the
//!   learner ends its run without the animation).
//! - `Stop` ends the actor ([`RunEnd::Stopped`]); so does SIGINT/SIGTERM
//!   ([`RunEnd::Terminated`]) and a learner absent for
//!   `training.learner_gone_timeout_s` ([`RunEnd::LearnerGone`]).
//!
//! Where the steps come from is a [`StepSource`]: the physics
//! ([`physics::Physics`], with its sampling seeds; one actor with the same
//! seed and the synchronous lag policy produces the same samples run after
//! run) or a recording (`actor replay`, [`crate::replay`]). Everything
//! above, the protocol, is this file's and the same for both.
//!
//! One concern a file: the protocol loop here, the error in `error.rs`,
//! the source's contract in `source.rs`, the physics in `physics.rs`.

mod error;
pub mod failed_draws;
pub mod physics;
pub mod source;

use std::path::Path;
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::evaluation::EvaluationRequest;
use grasp_protocol::policy::{PolicyBuildError, PolicySnapshot};
use grasp_protocol::transport::{
    ActorPort, Control, EvalResult, HostName, PublishBatchError, ReceivedWeights, RunId, Wake,
};

pub use error::ActorRunError;
use failed_draws::ReplayedDraws;
use physics::Physics;
use source::StepSource;

use crate::env::UnservableDraws;
use crate::recording::RecordingWriter;

/// Who this actor is in the run.
#[derive(Debug, Clone)]
pub struct ActorSettings {
    /// The run to join (the learner's `--run-id`).
    pub run: RunId,
    /// This actor's id, `0..transport.max_actors`, unique in the run.
    pub actor_id: u32,
    /// Seed of the sampling noise and the training episodes.
    pub seed: u64,
    /// The host name its batches carry (`None`: this machine's).
    pub host: Option<HostName>,
}

/// Why the actor ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunEnd {
    /// The learner sent stop.
    Stopped,
    /// SIGINT or SIGTERM arrived.
    Terminated,
    /// No learner was connected for `training.learner_gone_timeout_s`.
    LearnerGone,
    /// No learner was connected and the run had been told to stop before
    /// (its end mark, `grasp_protocol::transport::namespace::RunEndMark`):
    /// this actor joined after the run ended. Exits 0, as a stop does.
    RunEnded,
}

/// What an actor did, reported when it ends.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ActorReport {
    /// Why it ended.
    pub end: RunEnd,
    /// Batches published.
    pub batches: u64,
    /// Environment steps taken for training.
    pub env_steps: u64,
    /// Training episodes finished.
    pub episodes: u64,
    /// Evaluation episodes run.
    pub eval_episodes: u64,
    /// Animations sent to the learner.
    pub renders: u64,
    /// Weights versions taken in.
    pub weights_received: u64,
    /// Wall-clock seconds stepping the environment for training.
    pub collect_s: f64,
    /// Wall-clock seconds evaluating.
    pub eval_s: f64,
    /// Wall-clock seconds asleep, waiting for the learner.
    pub wait_s: f64,
    /// Seconds from the start of [`run`] (before joining the run's services)
    /// until the first weights were taken in: how long a (re)started actor
    /// takes to rejoin; null if none arrived.
    pub first_weights_after_s: Option<f64>,
    /// Drawn starts the arm could not serve, in training and evaluation
    /// episodes (drawn again, or the fixed scene: counted, never a crash).
    pub unservable_draws: UnservableDraws,
    /// Training episodes that replayed a failed draw
    /// (`randomisation.training_failed_draw_share`), and their successes.
    pub replayed_draws: ReplayedDraws,
}

/// How long a sleeping actor waits before it checks on the learner again.
const IDLE_WAIT: Duration = Duration::from_millis(500);

/// The current collect quota.
#[derive(Debug, Clone, Copy)]
struct Quota {
    version: u64,
    remaining: u64,
}

/// Runs the actor until stop, a signal or the learner's absence; with
/// `record`, every fragment it makes is also appended to that recording
/// ([`crate::recording`]).
pub fn run(config: &Config, settings: &ActorSettings, record: Option<&Path>) -> Result<ActorReport, ActorRunError> {
    let started = Instant::now();
    let record = record.map(|path| RecordingWriter::create(path, config)).transpose()?;
    let source = Physics::new(config, settings.actor_id, settings.seed, record)?;
    run_with(config, settings, source, started)
}

/// Runs an actor whose steps come from `source`, as [`run`] does; `started`
/// is when the process began (for [`ActorReport::first_weights_after_s`]).
pub fn run_with<S: StepSource>(
    config: &Config,
    settings: &ActorSettings,
    source: S,
    started: Instant,
) -> Result<ActorReport, ActorRunError> {
    let mut actor = Actor::new(config, settings, source, started)?;
    actor.main_loop()
}

struct Actor<S> {
    config: Config,
    id: u32,
    port: ActorPort,
    source: S,
    policy: Option<PolicySnapshot>,
    quota: Quota,
    pending_collect: Option<Quota>,
    started: Instant,
    report: ActorReport,
}

impl<S: StepSource> Actor<S> {
    fn new(config: &Config, settings: &ActorSettings, source: S, started: Instant) -> Result<Self, ActorRunError> {
        let mut port = match settings.host {
            Some(host) => ActorPort::connect_on(config, &settings.run, settings.actor_id, host)?,
            None => ActorPort::connect(config, &settings.run, settings.actor_id)?,
        };
        if source.replayed() {
            port.mark_replayed();
        }
        Ok(Self {
            config: config.clone(),
            id: settings.actor_id,
            port,
            source,
            policy: None,
            quota: Quota { version: 0, remaining: 0 },
            pending_collect: None,
            started,
            report: ActorReport {
                end: RunEnd::Stopped,
                batches: 0,
                env_steps: 0,
                episodes: 0,
                eval_episodes: 0,
                renders: 0,
                weights_received: 0,
                collect_s: 0.0,
                eval_s: 0.0,
                wait_s: 0.0,
                first_weights_after_s: None,
                unservable_draws: UnservableDraws::default(),
                replayed_draws: ReplayedDraws::default(),
            },
        })
    }

    fn main_loop(&mut self) -> Result<ActorReport, ActorRunError> {
        let gone_after = Duration::from_secs_f64(self.config.training.learner_gone_timeout_s);
        let ended_grace = Duration::from_secs_f64(self.config.training.run_ended_grace_s);
        let mut learner_last_seen = Instant::now();
        let mut learner_was_connected = false;
        // Idle with weights this long: tell the learner again that this
        // actor is here (a learner on another host cannot see its node).
        // The first time as soon as weights are here and no request is.
        let announce_after = Duration::from_secs_f64(self.config.tunnel.remote_actor_timeout_s / 4.0);
        let mut idle_since = Instant::now().checked_sub(announce_after).unwrap_or_else(Instant::now);
        tracing::info!(actor_id = self.id, "waiting for the learner's weights");
        loop {
            if self.port.termination_requested() {
                return Ok(self.end(RunEnd::Terminated));
            }
            self.take_weights()?;
            while let Some(control) = self.port.poll_control()? {
                match control {
                    Control::Stop => return Ok(self.end(RunEnd::Stopped)),
                    Control::Collect { policy_version, batches } => {
                        self.take_weights()?;
                        self.pending_collect = Some(Quota { version: policy_version, remaining: batches });
                    }
                    Control::Evaluate { request_id, policy_version, request } => {
                        self.take_weights()?;
                        self.evaluate(request_id, policy_version, &request)?;
                    }
                    Control::Render { request_id, policy_version, request } => {
                        self.take_weights()?;
                        self.render(request_id, policy_version, &request)?;
                    }
                    Control::Unknown { .. } => {}
                }
                self.apply_pending_collect();
            }
            self.apply_pending_collect();
            // A learner killed while this actor collects is noticed here
            // (its subscriber is cleaned), not after the whole quota.
            self.port.maintain();
            let learner = self.port.learner_connected();
            if learner != learner_was_connected {
                if learner {
                    tracing::info!(actor_id = self.id, "a learner is connected");
                } else {
                    tracing::warn!(
                        actor_id = self.id,
                        timeout_s = gone_after.as_secs_f64(),
                        "the learner is gone; waiting for one (no collecting meanwhile)"
                    );
                }
                learner_was_connected = learner;
            }
            if learner {
                learner_last_seen = Instant::now();
            } else if learner_last_seen.elapsed() > ended_grace && self.port.run_ended() {
                tracing::info!(
                    actor_id = self.id,
                    grace_s = ended_grace.as_secs_f64(),
                    "the run was told to stop before this actor joined and no learner came; exiting"
                );
                return Ok(self.end(RunEnd::RunEnded));
            } else if learner_last_seen.elapsed() > gone_after {
                tracing::warn!(actor_id = self.id, timeout_s = gone_after.as_secs_f64(), "no learner; exiting");
                return Ok(self.end(RunEnd::LearnerGone));
            }
            if self.quota.remaining > 0 && self.policy.is_some() && learner {
                let due_in = self.source.next_fragment_in();
                if due_in.is_zero() {
                    self.collect_fragment()?;
                } else if self.sleep(due_in.min(IDLE_WAIT))? == Wake::TerminationRequest {
                    // A replay at a chosen rate sleeps until its next
                    // fragment is due, awake for control messages.
                    return Ok(self.end(RunEnd::Terminated));
                }
                idle_since = Instant::now();
                continue;
            }
            if self.policy.is_some() && learner && idle_since.elapsed() >= announce_after {
                tracing::debug!(
                    actor_id = self.id,
                    idle_s = idle_since.elapsed().as_secs_f64(),
                    "idle; telling the learner"
                );
                self.port.announce();
                idle_since = Instant::now();
            }
            if self.sleep(IDLE_WAIT)? == Wake::TerminationRequest {
                return Ok(self.end(RunEnd::Terminated));
            }
        }
    }

    /// Waits on the port for at most `timeout` (counted in `wait_s`).
    fn sleep(&mut self, timeout: Duration) -> Result<Wake, ActorRunError> {
        let start = Instant::now();
        let wake = self.port.wait(timeout)?;
        self.report.wait_s += start.elapsed().as_secs_f64();
        Ok(wake)
    }

    fn end(&mut self, end: RunEnd) -> ActorReport {
        self.report.end = end;
        self.report.weights_received = self.port.stats().weights_received;
        let unservable = self.source.unservable_draws();
        self.report.unservable_draws = unservable;
        let replayed = self.source.replayed_draws();
        self.report.replayed_draws = replayed;
        tracing::info!(
            actor_id = self.id,
            ?end,
            batches = self.report.batches,
            env_steps = self.report.env_steps,
            redraws = unservable.redraws,
            fixed_scene_fallbacks = unservable.fixed_scene_fallbacks,
            replayed_draws = replayed.episodes,
            replayed_draw_successes = replayed.successes,
            "actor ends"
        );
        self.report.clone()
    }

    /// Takes in the newest weights, if any arrived.
    fn take_weights(&mut self) -> Result<(), ActorRunError> {
        let Some(weights) = self.port.latest_weights()? else { return Ok(()) };
        let snapshot = snapshot_of(&self.config, &weights)
            .map_err(|e| ActorRunError::Weights { version: weights.policy_version(), reason: e.to_string() })?;
        drop(weights);
        let version = snapshot.policy_version();
        match self.policy.as_ref().map(PolicySnapshot::policy_version) {
            None => {
                let after_s = self.started.elapsed().as_secs_f64();
                self.report.first_weights_after_s = Some(after_s);
                tracing::info!(
                    actor_id = self.id,
                    event = crate::process_log::FIRST_WEIGHTS,
                    policy_version = version,
                    after_start_ms = after_s * 1e3,
                    "first weights arrived"
                );
            }
            Some(held) if version <= held => {
                // Versions only grow within one learner: this is a restarted
                // learner resuming from a checkpoint. What the old one asked
                // for is void; the new one asks again.
                tracing::info!(
                    actor_id = self.id,
                    event = crate::process_log::RESTARTED_LEARNER,
                    policy_version = version,
                    held,
                    "a restarted learner's weights arrived; dropping the old learner's requests"
                );
                self.quota.remaining = 0;
                self.pending_collect = None;
            }
            Some(_) => tracing::debug!(actor_id = self.id, policy_version = version, "new weights"),
        }
        // A finite quota belongs to its version: newer weights end it.
        if version > self.quota.version && self.quota.remaining != u64::MAX {
            self.quota.remaining = 0;
        }
        self.policy = Some(snapshot);
        Ok(())
    }

    /// Makes a received collect request the quota once its weights are here.
    fn apply_pending_collect(&mut self) {
        let Some(request) = self.pending_collect else { return };
        let Some(version) = self.policy.as_ref().map(PolicySnapshot::policy_version) else { return };
        if version == request.version || (request.remaining == u64::MAX && version >= request.version) {
            self.quota = Quota { version, remaining: request.remaining };
            self.pending_collect = None;
        } else if version > request.version {
            // Outdated: the learner has moved on and will ask again.
            self.pending_collect = None;
        }
    }

    /// One fragment with the current policy, published as one batch.
    fn collect_fragment(&mut self) -> Result<(), ActorRunError> {
        let start = Instant::now();
        let policy = self.policy.as_ref().expect("collect_fragment runs with a policy");
        let version = policy.policy_version();
        let mut batch = self.port.begin_batch(version)?;
        let filled = self.source.fill(&mut batch, policy)?;
        self.report.env_steps += filled.steps;
        self.report.episodes += filled.episodes;
        let published = batch.publish(self.source.final_observation());
        self.report.collect_s += start.elapsed().as_secs_f64();
        match published {
            Ok(sequence) => {
                self.report.batches += 1;
                if self.quota.remaining != u64::MAX {
                    self.quota.remaining -= 1;
                }
                tracing::debug!(actor_id = self.id, sequence, policy_version = version, "batch published");
                Ok(())
            }
            // The learner is absent or restarting: the fragment is lost, the
            // quota stays, and the next one goes when it is back.
            Err(e @ (PublishBatchError::NoLearner { .. } | PublishBatchError::Send { .. })) => {
                tracing::warn!(actor_id = self.id, error = %e, "batch not delivered; retrying later");
                Ok(())
            }
            Err(e) => Err(ActorRunError::Publish(e)),
        }
    }

    /// The policy to evaluate or draw for `requested_version`: the weights
    /// at hand (warned about when they are another version); `None` before
    /// any weights arrived.
    fn policy_for(&self, what: &str, request_id: u64, requested_version: u64) -> Option<PolicySnapshot> {
        let Some(policy) = self.policy.clone() else {
            tracing::warn!(actor_id = self.id, request_id, "{what} requested before any weights; ignored");
            return None;
        };
        if policy.policy_version() != requested_version {
            tracing::warn!(
                actor_id = self.id,
                requested_version,
                have = policy.policy_version(),
                "{what}: using the weights at hand, not the requested version"
            );
        }
        Some(policy)
    }

    /// Draws the requested episodes as an animation and sends it. Failures
    /// to draw or send are logged, not fatal: the learner goes without it.
    fn render(
        &mut self,
        request_id: u64,
        requested_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), ActorRunError> {
        let Some(policy) = self.policy_for("render", request_id, requested_version) else { return Ok(()) };
        let start = Instant::now();
        let version = policy.policy_version();
        let animation = self.source.render(policy, request)?;
        self.report.eval_s += start.elapsed().as_secs_f64();
        let Some(animation) = animation else { return Ok(()) };
        match self.port.publish_render(request_id, version, animation.frames, &animation.gif) {
            Ok(()) => {
                self.report.renders += 1;
                tracing::info!(
                    actor_id = self.id,
                    request_id,
                    policy_version = version,
                    frames = animation.frames,
                    bytes = animation.gif.len(),
                    render_s = start.elapsed().as_secs_f64(),
                    "animation sent"
                );
            }
            Err(e) => tracing::warn!(actor_id = self.id, request_id, error = %e, "animation not sent"),
        }
        Ok(())
    }

    /// Runs the requested evaluation episodes and answers.
    fn evaluate(
        &mut self,
        request_id: u64,
        requested_version: u64,
        request: &EvaluationRequest,
    ) -> Result<(), ActorRunError> {
        let Some(policy) = self.policy_for("evaluation", request_id, requested_version) else { return Ok(()) };
        let start = Instant::now();
        let version = policy.policy_version();
        let totals = self.source.evaluate(policy, request)?;
        self.report.eval_episodes += totals.episodes;
        self.report.eval_s += start.elapsed().as_secs_f64();
        tracing::info!(
            actor_id = self.id,
            request_id,
            policy_version = version,
            seeds = ?request.seeds,
            scene = ?request.scene,
            first_episode = request.first_episode,
            episodes = totals.episodes,
            success_rate = totals.success_rate(),
            "evaluated"
        );
        self.port.publish_eval_result(EvalResult {
            request_id,
            policy_version: version,
            totals,
            ..EvalResult::default()
        })?;
        Ok(())
    }
}

/// The policy snapshot for received weights under `config`'s layout.
fn snapshot_of(config: &Config, weights: &ReceivedWeights) -> Result<PolicySnapshot, PolicyBuildError> {
    let dim = config.observation.preset.dim();
    let layout = config.ppo.policy_layout(dim);
    if weights.weight_layout() != layout.fingerprint() {
        return Err(PolicyBuildError::InvalidLayout(format!(
            "layout fingerprint {:016x}, this config's is {:016x}",
            weights.weight_layout(),
            layout.fingerprint()
        )));
    }
    // The normaliser's settings come with the weights: the learner's, whatever this actor's config says.
    let normaliser = weights.normaliser().to_normaliser(dim);
    PolicySnapshot::from_parts(layout, weights.weights().to_vec(), normaliser, weights.policy_version())
}
