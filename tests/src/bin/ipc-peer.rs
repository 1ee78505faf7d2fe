//! `ipc-peer`: the processes of the transport tests (`tests/tests/ipc_*.rs`).
//! Each role is a small real process on the public transport API; it
//! prints one JSON object per line on stdout (events and a final summary)
//! so a test can follow it, and exits 0 when its role is done.

use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, ensure, Result};
use clap::{Parser, Subcommand};
use grasp_protocol::config::{Config, MAX_OBSERVATION_DIM, PRIVILEGED_DIM};
use grasp_protocol::transport::cleanup::{node_census, remove_run_leftovers};
use grasp_protocol::transport::namespace::iceoryx2_config;
use grasp_protocol::transport::services::{self, Contract};
use grasp_protocol::transport::{
    ActorPort, BatchHeader, Control, EpisodeSummary, HostName, LearnerPort, NormaliserStats, RunId, StepEnd,
    Transition, Wake, HOST_NAME_BYTES,
};
use serde_json::json;

/// A peer gives up (exit 1) when nothing happens for this long: a hang
/// guard, never a timing assertion.
const IDLE_LIMIT: Duration = Duration::from_secs(30);

#[derive(Parser)]
struct Args {
    /// The config file.
    #[arg(long)]
    config: PathBuf,
    /// The run id.
    #[arg(long)]
    run: String,
    #[command(subcommand)]
    role: Role,
}

#[derive(Subcommand)]
enum Role {
    /// Publishes weights `--versions` times, then receives batches until
    /// `--accepted` were accepted and `--rejected` rejected (or `stop` on
    /// stdin), sends stop, prints a summary.
    Learner {
        #[arg(long, default_value_t = 1)]
        versions: u64,
        #[arg(long, default_value_t = u64::MAX)]
        accepted: u64,
        #[arg(long, default_value_t = 0)]
        rejected: u64,
        /// Print every accepted batch as an event.
        #[arg(long)]
        events: bool,
        /// Receive nothing for this long after `ready` (queues fill up).
        #[arg(long, default_value_t = 0)]
        busy_ms: u64,
    },
    /// Waits for weights, publishes `--batches` valid batches (`--pause-ms`
    /// apart), then waits for stop.
    Actor {
        #[arg(long)]
        id: u32,
        #[arg(long)]
        batches: u64,
        #[arg(long, default_value_t = 0)]
        pause_ms: u64,
    },
    /// Waits for weights and prints the version it got first, then exits.
    Watcher {
        #[arg(long)]
        id: u32,
    },
    /// Publishes one bad batch per `--kind` through the raw batch service
    /// (bypassing the ActorPort's own checks), then exits.
    Forger {
        #[arg(long)]
        id: u32,
        #[arg(long, value_delimiter = ',')]
        kinds: Vec<String>,
    },
    /// Prints the run's node census.
    Census,
    /// Removes the run's dead nodes' resources and prints how many (and,
    /// with no node left, the run's last file).
    Cleanup,
}

fn main() {
    grasp_protocol::process::restrict_new_files_to_owner();
    grasp_protocol::logging::init(grasp_protocol::logging::LogFormat::Text);
    if let Err(e) = run() {
        eprintln!("ipc-peer: error: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let config = Config::load(&args.config)?;
    let run = RunId::new(&args.run)?;
    match args.role {
        Role::Learner { versions, accepted, rejected, events, busy_ms } => {
            learner(&config, &run, versions, accepted, rejected, events, Duration::from_millis(busy_ms))
        }
        Role::Actor { id, batches, pause_ms } => actor(&config, &run, id, batches, Duration::from_millis(pause_ms)),
        Role::Watcher { id } => watcher(&config, &run, id),
        Role::Forger { id, kinds } => forger(&config, &run, id, &kinds),
        Role::Census => {
            let c = node_census(&iceoryx2_config(&config.transport, &run));
            emit(json!({"event": "census", "alive": c.alive, "dead": c.dead}));
            Ok(())
        }
        Role::Cleanup => {
            let mut cleaner = grasp_protocol::transport::cleanup::Cleaner::new(
                iceoryx2_config(&config.transport, &run),
                Duration::ZERO,
            );
            let removed = cleaner.run_now();
            let files_removed = remove_run_leftovers(&config.transport, &run);
            emit(json!({"event": "cleanup", "removed": removed, "files_removed": files_removed}));
            Ok(())
        }
    }
}

fn emit(value: serde_json::Value) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{value}");
    let _ = out.flush();
}

fn learner(
    config: &Config,
    run: &RunId,
    versions: u64,
    accepted: u64,
    rejected: u64,
    events: bool,
    busy: Duration,
) -> Result<()> {
    let mut port = LearnerPort::connect(config, run)?;
    for v in 1..=versions {
        port.publish_weights(v, 0x5eed, &NormaliserStats::default(), &vec![v as f32; 64])?;
    }
    // `stop` on stdin ends the run early (a thread, so waiting stays on the WaitSet).
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            if line.map(|l| l.trim() == "stop").unwrap_or(true) {
                break;
            }
        }
        flag.store(true, Ordering::SeqCst);
    });
    emit(json!({"event": "ready"}));
    if !busy.is_zero() {
        // Like a learner in a long update: it serves late joiners but
        // receives no batch, so the actors' queues fill up and they wait.
        let until = std::time::Instant::now() + busy;
        while std::time::Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
            port.poll();
        }
    }
    let mut seen: BTreeMap<u32, Vec<u64>> = BTreeMap::new();
    let mut last_cleaned = 0;
    let mut idle = Duration::ZERO;
    loop {
        while let Some(batch) = port.receive()? {
            let h = batch.header();
            seen.entry(h.actor_id).or_default().push(h.sequence);
            if events {
                emit(json!({"event": "batch", "actor": h.actor_id, "sequence": h.sequence}));
            }
        }
        let stats = port.stats();
        if stats.dead_nodes_cleaned != last_cleaned {
            last_cleaned = stats.dead_nodes_cleaned;
            emit(json!({"event": "cleaned", "dead_nodes_cleaned": last_cleaned}));
        }
        let done_counting = accepted != u64::MAX && stats.accepted >= accepted && stats.rejected.total() >= rejected;
        if done_counting || stop.load(Ordering::SeqCst) {
            break;
        }
        // Short slices only so the stdin flag is seen; the wait itself sleeps.
        match port.wait(Duration::from_millis(100))? {
            Wake::Events => idle = Duration::ZERO,
            Wake::Timeout => {
                idle += Duration::from_millis(100);
                ensure!(idle < IDLE_LIMIT, "learner: nothing arrived for {IDLE_LIMIT:?}");
            }
            Wake::TerminationRequest => {
                emit(json!({"event": "terminated"}));
                break;
            }
        }
    }
    port.send_stop()?;
    let stats = port.stats();
    let rejected: BTreeMap<&str, u64> = stats.rejected.iter().map(|(k, n)| (k.name(), n)).collect();
    emit(json!({
        "event": "summary",
        "accepted": stats.accepted,
        "rejected": rejected,
        "rejected_total": stats.rejected.total(),
        "lost": stats.lost,
        "actor_restarts": stats.actor_restarts,
        "dead_nodes_cleaned": stats.dead_nodes_cleaned,
        "sequences": seen,
    }));
    Ok(())
}

fn wait_for_weights(port: &mut ActorPort) -> Result<u64> {
    loop {
        if let Some(w) = port.latest_weights()? {
            return Ok(w.policy_version());
        }
        ensure!(port.wait(IDLE_LIMIT)? == Wake::Events, "actor: no weights within {IDLE_LIMIT:?}");
    }
}

fn actor(config: &Config, run: &RunId, id: u32, batches: u64, pause: Duration) -> Result<()> {
    let mut port = ActorPort::connect(config, run, id)?;
    let version = wait_for_weights(&mut port)?;
    emit(json!({"event": "weights", "version": version}));
    let dim = config.observation.preset.dim();
    let obs = vec![0.25; dim];
    let mut step_in_episode = 0u64;
    for b in 0..batches {
        if port.termination_requested() || matches!(port.poll_control()?, Some(Control::Stop)) {
            emit(json!({"event": "stopped_early", "published": b}));
            return Ok(());
        }
        let mut batch = port.begin_batch(version)?;
        while !batch.is_full() {
            step_in_episode += 1;
            // An episode of 100 steps, cut by the time limit.
            let end = if step_in_episode == 100 {
                step_in_episode = 0;
                let e = EpisodeSummary { episode_return: -100.0, length_steps: 100, success: false };
                StepEnd::Truncated { next_observation: &obs, episode: e }
            } else {
                StepEnd::Continues
            };
            batch.push(&obs, [0.0; PRIVILEGED_DIM], [0.1, -0.2], -1.5, -1.0, end)?;
        }
        let sequence = batch.publish(&obs)?;
        emit(json!({"event": "published", "sequence": sequence}));
        if !pause.is_zero() {
            std::thread::sleep(pause);
        }
    }
    loop {
        while let Some(c) = port.poll_control()? {
            if c == Control::Stop {
                emit(json!({"event": "stopped"}));
                return Ok(());
            }
        }
        let _ = port.latest_weights()?;
        match port.wait(IDLE_LIMIT)? {
            Wake::Events => {}
            Wake::Timeout => bail!("actor {id}: no stop within {IDLE_LIMIT:?}"),
            Wake::TerminationRequest => {
                emit(json!({"event": "terminated"}));
                return Ok(());
            }
        }
    }
}

fn watcher(config: &Config, run: &RunId, id: u32) -> Result<()> {
    let mut port = ActorPort::connect(config, run, id)?;
    let version = wait_for_weights(&mut port)?;
    emit(json!({"event": "weights", "version": version}));
    Ok(())
}

fn forger(config: &Config, run: &RunId, id: u32, kinds: &[String]) -> Result<()> {
    let contract = Contract::new(config);
    let node = grasp_protocol::transport::node::open_node(&config.transport, run, &format!("forger-{id}"))?;
    let batches = services::batch_service(&node, &contract)?;
    let wakeup = services::learner_wakeup_service(&node, &contract)?;
    let n = config.transport.transitions_per_batch as usize;
    let publisher =
        batches.publisher_builder().initial_max_slice_len(n).create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let notifier = wakeup.notifier_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    // Like an ActorPort: announce the publisher and wait until the learner
    // serves weights, which it does only after connecting to the publisher
    // (before that, iceoryx2 drops batches beyond the queue).
    let weights = services::weights_service(&node, &contract)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    notifier.notify_with_custom_event_id(services::event::PEER_JOINED).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let start = std::time::Instant::now();
    while weights.receive().map_err(|e| anyhow::anyhow!("{e:?}"))?.is_none() {
        ensure!(start.elapsed() < IDLE_LIMIT, "forger: no weights within {IDLE_LIMIT:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    let dim = contract.observation_dim;
    let mut sequence = 0;
    for kind in kinds {
        let mut header = BatchHeader {
            fingerprint: contract.fingerprint,
            actor_id: id,
            observation_dim: dim as u32,
            sequence,
            policy_version: 1,
            transitions: n as u32,
            port_id: 0xf0_0000 + u64::from(id),
            host: HostName::new("forger").expect("a valid host name"),
            ..Default::default()
        };
        let mut t = Transition { action: [0.1, 0.1], log_prob: -1.0, reward: -1.0, ..Transition::ZERO };
        t.observation[0] = 0.3;
        let mut slice = vec![t; n];
        let mut slice_len = n;
        match kind.as_str() {
            "valid" => {}
            "fingerprint" => header.fingerprint ^= 1,
            "nan" => slice[3].reward = f32::NAN,
            "infinite" => slice[5].observation[0] = f32::INFINITY,
            "action" => slice[7].action[1] = 1e6,
            "dim" => slice[1].observation[MAX_OBSERVATION_DIM - 1] = 1.0,
            "count" => header.transitions = n as u32 + 1,
            "short" => slice_len = n - 1,
            "flags" => slice[2].terminal = 7,
            "episodes" => header.episodes.episodes = 3,
            "future" => header.policy_version = 1000,
            "actor_id" => header.actor_id = 10_000,
            // A host name field with a space in it (bytes as another process may send them).
            "host" => {
                let mut bytes = vec![0u8; HOST_NAME_BYTES];
                bytes[..3].copy_from_slice(b"a b");
                header.host = serde_json::from_value(json!(bytes))?;
            }
            "port0" => header.port_id = 0,
            // The same sequence number as the previous (valid) batch.
            "duplicate" => header.sequence = sequence.saturating_sub(1),
            other => bail!("forger: unknown kind {other:?}"),
        }
        let sample = publisher.loan_slice_uninit(slice_len).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let mut sample = sample.write_from_slice(&slice[..slice_len]);
        *sample.user_header_mut() = header;
        let delivered = sample.send().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        ensure!(delivered == 1, "forger: batch {kind} reached {delivered} learners");
        notifier.notify().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        emit(json!({"event": "forged", "kind": kind, "sequence": header.sequence}));
        if kind != "duplicate" {
            sequence += 1;
        }
    }
    // Stay until told: a publisher that exits at once can take undelivered
    // samples with it.
    let mut line = String::new();
    std::io::stdin().read_line(&mut line)?;
    Ok(())
}
