//! `ipc-bench`: latency of the actor–learner transport, iceoryx2 against a
//! Unix-domain-socket + postcard baseline, with real processes (this binary
//! starts itself in child roles). Prints one JSON line per number:
//!
//! - `ipc_batch_latency_us_p50`, `ipc_batch_latency_us_p99`: a
//!   `transport.transitions_per_batch` (256) transition batch, from the
//!   actor's loan through writing it in place, publish and the learner's
//!   event wake-up to the learner holding it, checked;
//! - `uds_batch_latency_us_p50`: the same batch written into the actor's
//!   memory, postcard-encoded, sent over a Unix socket, decoded and checked;
//! - `ipc_weights_1mib_us_p50`, `uds_weights_1mib_us_p50`: 1 MiB of f32
//!   weights from the learner to 4 subscribers, until the last of them
//!   holds them, checked (p50 over versions of the slowest subscriber).
//!
//! Both sides of each pair run the same checks ([`check_batch`],
//! [`check_weights`]: the weights header; the learner checks the weights
//! themselves once before publishing, on both paths). Latencies use `CLOCK_MONOTONIC`, which all processes
//! share. Each run uses its own iceoryx2 prefix and socket folder.

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Duration;

use anyhow::{bail, ensure, Context, Result};
use clap::{Parser, Subcommand};
use grasp_protocol::config::{Config, ACTION_DIM, PRIVILEGED_DIM};
use grasp_protocol::transport::cleanup::remove_run_leftovers;
use grasp_protocol::transport::services::Contract;
use grasp_protocol::transport::validate::{all_finite, check_batch, check_weights};
use grasp_protocol::transport::{
    monotonic_ns, ActorPort, BatchHeader, Control, HostName, LearnerPort, NormaliserStats, RunId, StepEnd, Transition,
    Wake, WeightsHeader,
};
use serde::{Deserialize, Serialize};

/// 1 MiB of f32.
const WEIGHTS_1MIB: usize = 1024 * 1024 / 4;
/// [`BatchHeader::port_id`] of the socket baseline's batches (never 0: 0 is refused).
const SOCKET_PORT_ID: u64 = 1;
/// Subscribers of the weights benchmark.
const WEIGHT_SUBSCRIBERS: usize = 4;
/// How much each measurement takes: the benchmark's counts, or `--short`'s
/// (the test command's: every line runs once, its number is not one to quote).
#[derive(Debug, Clone, Copy)]
struct Counts {
    /// Batches measured (after the warm-up ones).
    batches: usize,
    /// Batches sent first and not measured.
    warmup_batches: usize,
    /// Weight versions measured (after the warm-up ones).
    weight_versions: usize,
    /// Weight versions published first and not measured.
    warmup_versions: usize,
}

/// The benchmark's counts.
const FULL: Counts = Counts { batches: 2000, warmup_batches: 100, weight_versions: 100, warmup_versions: 10 };
/// `--short`'s counts.
const SHORT: Counts = Counts { batches: 40, warmup_batches: 5, weight_versions: 10, warmup_versions: 2 };
/// Whether this process runs `--short` (set once in `main`; the coordinator
/// passes it on to its children).
static SHORT_RUN: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

/// This process's counts: [`SHORT`] under `--short`, else [`FULL`].
fn counts() -> Counts {
    if SHORT_RUN.get().copied().unwrap_or(false) {
        SHORT
    } else {
        FULL
    }
}
/// Pause between batches, so the learner is asleep when each arrives.
const BATCH_PAUSE: Duration = Duration::from_micros(500);
const WEIGHTS_PAUSE: Duration = Duration::from_millis(10);
/// A child that waits longer than this for its peer gives up.
const PEER_TIMEOUT: Duration = Duration::from_secs(20);

#[derive(Parser)]
#[command(about = "Latency of grasp's actor-learner transport: iceoryx2 vs. Unix socket + postcard")]
struct Args {
    /// The config whose [transport] and [observation] sections are used.
    #[arg(long, default_value = "assets/config/report.toml")]
    config: PathBuf,
    /// A few batches and weight versions instead of thousands: that every
    /// line runs (the test command), not a number to quote.
    #[arg(long, global = true)]
    short: bool,
    #[command(subcommand)]
    role: Option<Role>,
}

#[derive(Subcommand)]
enum Role {
    /// (internal) iceoryx2 learner of the batch benchmark.
    IpcBatchLearner { run: String },
    /// (internal) iceoryx2 actor of the batch benchmark.
    IpcBatchActor { run: String },
    /// (internal) socket learner of the batch benchmark.
    UdsBatchLearner { socket: PathBuf },
    /// (internal) socket actor of the batch benchmark.
    UdsBatchActor { socket: PathBuf },
    /// (internal) iceoryx2 weights publisher.
    IpcWeightsLearner { run: String },
    /// (internal) iceoryx2 weights subscriber.
    IpcWeightsActor { run: String, actor_id: u32 },
    /// (internal) socket weights publisher.
    UdsWeightsLearner { socket: PathBuf },
    /// (internal) socket weights subscriber.
    UdsWeightsActor { socket: PathBuf },
    /// (internal) receiver of the wake-up floor measurement.
    WakeFloorLearner { socket: PathBuf },
    /// (internal) sender of the wake-up floor measurement.
    WakeFloorActor { socket: PathBuf },
}

/// What a measuring child prints last: latencies, and for weights the
/// version each belongs to; `parts`: named per-batch diagnostics (ns),
/// indexed like the batches, for where the time goes.
#[derive(Serialize, Deserialize)]
struct Measured {
    versions: Vec<u64>,
    latencies_ns: Vec<u64>,
    #[serde(default)]
    parts: std::collections::BTreeMap<String, Vec<u64>>,
}

impl Measured {
    fn new(versions: Vec<u64>, latencies_ns: Vec<u64>) -> Self {
        Self { versions, latencies_ns, parts: Default::default() }
    }

    fn part(&self, name: &str) -> Result<&[u64]> {
        self.parts.get(name).map(Vec::as_slice).with_context(|| format!("no {name:?} in a result line"))
    }
}

#[derive(Serialize, Deserialize)]
struct WireBatch {
    header: BatchHeader,
    transitions: Vec<Transition>,
}

#[derive(Serialize)]
struct WireWeightsRef<'a> {
    header: WeightsHeader,
    weights: &'a [f32],
}

#[derive(Deserialize)]
struct WireWeights {
    header: WeightsHeader,
    weights: Vec<f32>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    grasp_protocol::process::restrict_new_files_to_owner();
    grasp_protocol::logging::init(grasp_protocol::logging::LogFormat::Text);
    let config = Config::load(&args.config)?;
    SHORT_RUN.set(args.short).expect("set once, here");
    match args.role {
        None => coordinate(&args.config, &config),
        Some(role) => run_role(role, &config),
    }
}

fn run_role(role: Role, config: &Config) -> Result<()> {
    match role {
        Role::IpcBatchLearner { run } => ipc_batch_learner(config, &RunId::new(&run)?),
        Role::IpcBatchActor { run } => ipc_batch_actor(config, &RunId::new(&run)?),
        Role::UdsBatchLearner { socket } => uds_batch_learner(config, &socket),
        Role::UdsBatchActor { socket } => uds_batch_actor(config, &socket),
        Role::IpcWeightsLearner { run } => ipc_weights_learner(config, &RunId::new(&run)?),
        Role::IpcWeightsActor { run, actor_id } => ipc_weights_actor(config, &RunId::new(&run)?, actor_id),
        Role::UdsWeightsLearner { socket } => uds_weights_learner(config, &socket),
        Role::UdsWeightsActor { socket } => uds_weights_actor(config, &socket),
        Role::WakeFloorLearner { socket } => wake_floor_learner(&socket),
        Role::WakeFloorActor { socket } => wake_floor_actor(&socket),
    }
}

// ---------------------------------------------------------------- coordinator

/// A started child whose stdout we read line by line.
struct Peer {
    child: Child,
    out: BufReader<ChildStdout>,
    role: String,
}

impl Peer {
    fn start(config_path: &Path, role: &[&str]) -> Result<Self> {
        let mut child = Command::new(std::env::current_exe()?)
            .arg("--config")
            .arg(config_path)
            .args(SHORT_RUN.get().copied().unwrap_or(false).then_some("--short"))
            .args(role)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("cannot start ipc-bench {}", role.join(" ")))?;
        let out = BufReader::new(child.stdout.take().expect("stdout is piped"));
        Ok(Self { child, out, role: role.join(" ") })
    }

    fn line(&mut self) -> Result<String> {
        let mut line = String::new();
        let n = self.out.read_line(&mut line)?;
        ensure!(n > 0, "ipc-bench {} ended without an answer", self.role);
        Ok(line.trim().to_owned())
    }

    fn expect(&mut self, word: &str) -> Result<()> {
        let line = self.line()?;
        ensure!(line == word, "ipc-bench {}: expected {word:?}, got {line:?}", self.role);
        Ok(())
    }

    fn say(&mut self, word: &str) -> Result<()> {
        let stdin = self.child.stdin.as_mut().expect("stdin is piped");
        writeln!(stdin, "{word}")?;
        stdin.flush()?;
        Ok(())
    }

    fn measured(&mut self) -> Result<Measured> {
        let line = self.line()?;
        serde_json::from_str(&line).with_context(|| format!("ipc-bench {}: bad result line {line:?}", self.role))
    }

    fn finish(mut self) -> Result<()> {
        let status = self.child.wait()?;
        ensure!(status.success(), "ipc-bench {} failed: {status}", self.role);
        Ok(())
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        // Only if still running (an error path): never leave children behind.
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn coordinate(config_path: &Path, config: &Config) -> Result<()> {
    let t = &config.transport;
    ensure!(
        t.transitions_per_batch == 256,
        "{}: transport.transitions_per_batch is {}; the benchmark is defined for 256-transition batches",
        config_path.display(),
        t.transitions_per_batch
    );
    ensure!(
        t.max_weights as usize >= WEIGHTS_1MIB,
        "{}: transport.max_weights = {} is below 1 MiB of f32 ({WEIGHTS_1MIB})",
        config_path.display(),
        t.max_weights
    );
    ensure!(t.max_actors as usize >= WEIGHT_SUBSCRIBERS, "transport.max_actors must be at least {WEIGHT_SUBSCRIBERS}");
    let pid = std::process::id();
    let dir = tempfile::Builder::new().prefix("ipc-bench").tempdir()?;
    let runs = [RunId::new(&format!("bench{pid}b"))?, RunId::new(&format!("bench{pid}w"))?];
    let result = measure(config_path, dir.path(), &runs);
    // Children killed on an error path leave dead nodes under prefixes
    // nobody reuses: remove them here, and the runs' last files with them.
    for run in &runs {
        remove_run_leftovers(t, run);
    }
    result
}

fn measure(config_path: &Path, dir: &Path, runs: &[RunId; 2]) -> Result<()> {
    // Batches over iceoryx2.
    let run = runs[0].to_string();
    let mut learner = Peer::start(config_path, &["ipc-batch-learner", &run])?;
    learner.expect("ready")?;
    let mut actor = Peer::start(config_path, &["ipc-batch-actor", &run])?;
    let ipc_batch = learner.measured()?;
    let ipc_batch_actor = actor.measured()?;
    actor.finish()?;
    learner.finish()?;
    print_batch_parts(&ipc_batch, &ipc_batch_actor)?;

    // Batches over a Unix socket.
    let uds_batch = socket_pair(config_path, &dir.join("batch.sock"), ["uds-batch-learner", "uds-batch-actor"])?;

    // The kernel's wake-up alone, under both batch paths.
    let wake_floor = socket_pair(config_path, &dir.join("wake.sock"), ["wake-floor-learner", "wake-floor-actor"])?;

    // Weights over iceoryx2.
    let run = runs[1].to_string();
    let mut learner = Peer::start(config_path, &["ipc-weights-learner", &run])?;
    learner.expect("ready")?;
    let mut actors = (0..WEIGHT_SUBSCRIBERS)
        .map(|i| Peer::start(config_path, &["ipc-weights-actor", &run, &i.to_string()]))
        .collect::<Result<Vec<_>>>()?;
    for a in &mut actors {
        a.expect("ready")?;
    }
    learner.say("go")?;
    let ipc_weights = actors.iter_mut().map(Peer::measured).collect::<Result<Vec<_>>>()?;
    learner.finish()?;
    for a in actors {
        a.finish()?;
    }

    // Weights over Unix sockets.
    let socket = dir.join("weights.sock");
    let socket_arg = socket.to_str().context("socket path is not UTF-8")?;
    let mut learner = Peer::start(config_path, &["uds-weights-learner", socket_arg])?;
    learner.expect("ready")?;
    let mut actors = (0..WEIGHT_SUBSCRIBERS)
        .map(|_| Peer::start(config_path, &["uds-weights-actor", socket_arg]))
        .collect::<Result<Vec<_>>>()?;
    let uds_weights = actors.iter_mut().map(Peer::measured).collect::<Result<Vec<_>>>()?;
    learner.finish()?;
    for a in actors {
        a.finish()?;
    }

    let ipc_w = slowest_per_version(&ipc_weights)?;
    let uds_w = slowest_per_version(&uds_weights)?;
    eprintln!(
        "ipc-bench: {} batches each way; weight versions that reached all {WEIGHT_SUBSCRIBERS} subscribers: {} of \
         {} over iceoryx2, {} over sockets",
        ipc_batch.latencies_ns.len(),
        ipc_w.len(),
        counts().weight_versions,
        uds_w.len()
    );
    emit("ipc_batch_latency_us_p50", percentile_us(&ipc_batch.latencies_ns, 0.50));
    emit("ipc_batch_latency_us_p99", percentile_us(&ipc_batch.latencies_ns, 0.99));
    emit("uds_batch_latency_us_p50", percentile_us(&uds_batch.latencies_ns, 0.50));
    emit("wakeup_floor_us_p50", percentile_us(&wake_floor.latencies_ns, 0.50));
    emit("ipc_weights_1mib_us_p50", percentile_us(&ipc_w, 0.50));
    emit("uds_weights_1mib_us_p50", percentile_us(&uds_w, 0.50));
    Ok(())
}

/// Runs a receiving and a sending role on the socket `socket`; returns
/// what the receiver measured.
fn socket_pair(config_path: &Path, socket: &Path, [receiver, sender]: [&str; 2]) -> Result<Measured> {
    let socket_arg = socket.to_str().context("socket path is not UTF-8")?;
    let mut learner = Peer::start(config_path, &[receiver, socket_arg])?;
    learner.expect("ready")?;
    let actor = Peer::start(config_path, &[sender, socket_arg])?;
    let measured = learner.measured()?;
    actor.finish()?;
    learner.finish()?;
    Ok(measured)
}

/// For every version all subscribers received, the latest arrival.
fn slowest_per_version(per_subscriber: &[Measured]) -> Result<Vec<u64>> {
    let mut slowest = std::collections::BTreeMap::<u64, (usize, u64)>::new();
    for m in per_subscriber {
        for (v, l) in m.versions.iter().zip(&m.latencies_ns) {
            let e = slowest.entry(*v).or_insert((0, 0));
            e.0 += 1;
            e.1 = e.1.max(*l);
        }
    }
    let all: Vec<u64> = slowest.values().filter(|(n, _)| *n == per_subscriber.len()).map(|(_, l)| *l).collect();
    // A subscriber keeps only the newest weights (by design), so a busy one
    // skips versions; the p50 is over the versions every subscriber got.
    ensure!(
        all.len() * 2 >= counts().weight_versions,
        "only {} of {} weight versions reached every subscriber (is the machine overloaded?)",
        all.len(),
        counts().weight_versions
    );
    Ok(all)
}

fn percentile_us(values: &[u64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_unstable();
    let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i] as f64 / 1000.0
}

fn emit(name: &str, value_us: f64) {
    println!("{}", serde_json::json!({"name": name, "value": (value_us * 100.0).round() / 100.0, "unit": "us"}));
}

fn say(word: &str) {
    println!("{word}");
    let _ = std::io::stdout().flush();
}

fn report(m: &Measured) -> Result<()> {
    println!("{}", serde_json::to_string(m)?);
    std::io::stdout().flush()?;
    Ok(())
}

fn wait_for_stdin_line() -> Result<()> {
    let mut line = String::new();
    std::io::stdin().read_line(&mut line)?;
    Ok(())
}

// ---------------------------------------------------------------- batches

/// The steps every batch benchmark writes: deterministic, valid.
fn steps(config: &Config) -> Vec<(Vec<f32>, [f32; ACTION_DIM], f32, f32)> {
    let dim = config.observation.preset.dim();
    (0..config.transport.transitions_per_batch as usize)
        .map(|i| {
            let x = i as f32 * 0.01;
            ((0..dim).map(|j| x + j as f32).collect(), [x.sin(), x.cos()], -1.3 - x, -1.0)
        })
        .collect()
}

fn ipc_batch_learner(config: &Config, run: &RunId) -> Result<()> {
    let mut port = LearnerPort::connect(config, run)?;
    port.publish_weights(1, 0, &NormaliserStats::default(), &[0.0; 16])?;
    say("ready");
    let mut latencies = Vec::with_capacity(counts().batches + counts().warmup_batches);
    // Diagnostics per batch: when the learner woke for it (0: it was
    // already there) and when it held it, checked (CLOCK_MONOTONIC, ns).
    let (mut awake, mut holding) = (Vec::new(), Vec::new());
    let mut woke_at = 0;
    while latencies.len() < counts().batches + counts().warmup_batches {
        if let Some(batch) = port.receive()? {
            latencies.push(batch.age_ns());
            holding.push(monotonic_ns());
            awake.push(std::mem::take(&mut woke_at));
            continue;
        }
        if port.wait(PEER_TIMEOUT)? != Wake::Events {
            bail!("no batch for {PEER_TIMEOUT:?} after {} batches", latencies.len());
        }
        woke_at = monotonic_ns();
    }
    ensure!(port.stats().rejected.total() == 0 && port.stats().lost == 0, "batches were lost or rejected");
    port.send_stop()?;
    let mut m = Measured::new(vec![], latencies[counts().warmup_batches..].to_vec());
    m.parts.insert("awake".into(), awake[counts().warmup_batches..].to_vec());
    m.parts.insert("holding".into(), holding[counts().warmup_batches..].to_vec());
    report(&m)
}

/// Where the iceoryx2 batch latency goes (stderr): the actor's loan and
/// writes, its publish until the learner is awake (header, send, notify,
/// the kernel's wake-up, the WaitSet), and the learner's receive and check.
fn print_batch_parts(learner: &Measured, actor: &Measured) -> Result<()> {
    let (awake, holding) = (learner.part("awake")?, learner.part("holding")?);
    let (written, published) = (actor.part("written")?, actor.part("publish_start")?);
    ensure!(awake.len() == written.len(), "learner and actor measured different numbers of batches");
    let mut to_awake = Vec::new();
    let mut to_holding = Vec::new();
    for i in 0..awake.len() {
        // Batches found without a wake-up have no wake-up to split.
        if awake[i] > published[i] {
            to_awake.push(awake[i] - published[i]);
            to_holding.push(holding[i] - awake[i]);
        }
    }
    ensure!(!to_awake.is_empty(), "no batch woke the learner");
    eprintln!(
        "ipc-bench: iceoryx2 batch, p50 of each part: loan and write {:.2} us; publish until the learner is awake \
         (header, send, notify, kernel wake-up, WaitSet) {:.2} us; receive and check {:.2} us ({} of {} batches woke it)",
        percentile_us(written, 0.5),
        percentile_us(&to_awake, 0.5),
        percentile_us(&to_holding, 0.5),
        to_awake.len(),
        awake.len()
    );
    Ok(())
}

fn ipc_batch_actor(config: &Config, run: &RunId) -> Result<()> {
    let mut port = ActorPort::connect(config, run, 0)?;
    let version = wait_for_weights(&mut port)?;
    let steps = steps(config);
    let dim = config.observation.preset.dim();
    let final_observation = vec![0.5; dim];
    // Diagnostics per batch: loan and writes (ns), and when publish began.
    let (mut written, mut publish_start) = (Vec::new(), Vec::new());
    for _ in 0..counts().batches + counts().warmup_batches {
        let t0 = monotonic_ns();
        let mut batch = port.begin_batch(version)?;
        for (obs, action, log_prob, reward) in &steps {
            batch.push(obs, [0.0; PRIVILEGED_DIM], *action, *log_prob, *reward, StepEnd::Continues)?;
        }
        let t1 = monotonic_ns();
        batch.publish(&final_observation)?;
        written.push(t1 - t0);
        publish_start.push(t1);
        std::thread::sleep(BATCH_PAUSE);
    }
    wait_for_stop(&mut port)?;
    let mut m = Measured::new(vec![], vec![]);
    m.parts.insert("written".into(), written[counts().warmup_batches..].to_vec());
    m.parts.insert("publish_start".into(), publish_start[counts().warmup_batches..].to_vec());
    report(&m)
}

fn wait_for_weights(port: &mut ActorPort) -> Result<u64> {
    loop {
        if let Some(w) = port.latest_weights()? {
            return Ok(w.policy_version());
        }
        ensure!(port.wait(PEER_TIMEOUT)? == Wake::Events, "no weights within {PEER_TIMEOUT:?}");
    }
}

fn wait_for_stop(port: &mut ActorPort) -> Result<()> {
    loop {
        while let Some(c) = port.poll_control()? {
            if c == Control::Stop {
                return Ok(());
            }
        }
        let _ = port.latest_weights()?;
        ensure!(port.wait(PEER_TIMEOUT)? == Wake::Events, "no stop within {PEER_TIMEOUT:?}");
    }
}

/// A frame in `buf` (reused): an 8-byte little-endian length, then
/// `value` postcard-encoded, so one `write` sends it (one wake-up of the reader).
fn encode_frame<T: Serialize>(value: &T, mut buf: Vec<u8>) -> Result<Vec<u8>> {
    buf.clear();
    buf.extend_from_slice(&[0; 8]);
    let mut buf = postcard::to_extend(value, buf)?;
    let len = (buf.len() - 8) as u64;
    buf[..8].copy_from_slice(&len.to_le_bytes());
    Ok(buf)
}

fn read_frame(stream: &mut UnixStream, buf: &mut Vec<u8>) -> Result<bool> {
    let mut len = [0u8; 8];
    match stream.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(false),
        Err(e) => return Err(e.into()),
    }
    buf.resize(u64::from_le_bytes(len) as usize, 0);
    stream.read_exact(buf)?;
    Ok(true)
}

fn uds_batch_learner(config: &Config, socket: &Path) -> Result<()> {
    let listener = UnixListener::bind(socket)?;
    say("ready");
    let (mut stream, _) = listener.accept()?;
    stream.set_read_timeout(Some(PEER_TIMEOUT))?;
    let rules = Contract::new(config).batch_rules();
    let mut buf = Vec::new();
    let mut latencies = Vec::with_capacity(counts().batches + counts().warmup_batches);
    while read_frame(&mut stream, &mut buf)? {
        let batch: WireBatch = postcard::from_bytes(&buf)?;
        if let Err(reject) = check_batch(&batch.header, &batch.transitions, &rules, Some(1)) {
            bail!("socket batch rejected: {reject}");
        }
        latencies.push(monotonic_ns() - batch.header.loan_time_ns);
    }
    ensure!(latencies.len() == counts().batches + counts().warmup_batches, "only {} batches arrived", latencies.len());
    report(&Measured::new(vec![], latencies[counts().warmup_batches..].to_vec()))
}

fn uds_batch_actor(config: &Config, socket: &Path) -> Result<()> {
    let mut stream = UnixStream::connect(socket)?;
    let c = Contract::new(config);
    let steps = steps(config);
    let mut batch = WireBatch { header: BatchHeader::default(), transitions: Vec::with_capacity(steps.len()) };
    let mut buf = Vec::new();
    let host = HostName::this_host()?;
    let mut sender_side_ns = Vec::with_capacity(counts().batches + counts().warmup_batches);
    for sequence in 0..(counts().batches + counts().warmup_batches) as u64 {
        let loan_time_ns = monotonic_ns();
        batch.transitions.clear();
        for (obs, action, log_prob, reward) in &steps {
            let mut t = Transition { action: *action, log_prob: *log_prob, reward: *reward, ..Transition::ZERO };
            t.observation[..obs.len()].copy_from_slice(obs);
            batch.transitions.push(t);
        }
        let mut final_observation = [0.0; grasp_protocol::config::MAX_OBSERVATION_DIM];
        final_observation[..c.observation_dim].fill(0.5);
        batch.header = BatchHeader {
            fingerprint: c.fingerprint,
            actor_id: 0,
            // A socket has no iceoryx2 publisher: one fixed, valid port id
            // and this host's name, as the checks require of every batch.
            port_id: SOCKET_PORT_ID,
            host,
            observation_dim: c.observation_dim as u32,
            sequence,
            policy_version: 1,
            transitions: steps.len() as u32,
            final_observation,
            loan_time_ns,
            ..Default::default()
        };
        buf = encode_frame(&batch, buf)?;
        stream.write_all(&buf)?;
        sender_side_ns.push(monotonic_ns() - loan_time_ns);
        std::thread::sleep(BATCH_PAUSE);
    }
    eprintln!(
        "ipc-bench: socket batch, actor side (write, encode {} bytes, send): p50 {:.2} us",
        buf.len(),
        percentile_us(&sender_side_ns[counts().warmup_batches..], 0.5)
    );
    Ok(())
}

// ---------------------------------------------------------------- wake-up floor

/// The receiver sleeps in a blocking `recv` on a Unix datagram socket; the
/// sender sends its clock (8 bytes) every [`BATCH_PAUSE`]: the kernel's
/// cross-process wake-up with no payload and no library, which both batch
/// paths pay once per batch.
fn wake_floor_learner(socket: &Path) -> Result<()> {
    let receiver = std::os::unix::net::UnixDatagram::bind(socket)?;
    receiver.set_read_timeout(Some(PEER_TIMEOUT))?;
    say("ready");
    let mut latencies = Vec::with_capacity(counts().batches + counts().warmup_batches);
    let mut sent = [0u8; 8];
    while latencies.len() < counts().batches + counts().warmup_batches {
        let n = receiver.recv(&mut sent).context("no wake-up within the peer timeout")?;
        ensure!(n == 8, "a wake-up datagram of {n} bytes");
        latencies.push(monotonic_ns().saturating_sub(u64::from_le_bytes(sent)));
    }
    report(&Measured::new(vec![], latencies[counts().warmup_batches..].to_vec()))
}

fn wake_floor_actor(socket: &Path) -> Result<()> {
    let sender = std::os::unix::net::UnixDatagram::unbound()?;
    sender.connect(socket)?;
    for _ in 0..counts().batches + counts().warmup_batches {
        sender.send(&monotonic_ns().to_le_bytes())?;
        std::thread::sleep(BATCH_PAUSE);
    }
    Ok(())
}

// ---------------------------------------------------------------- weights

fn weights(version: u64) -> Vec<f32> {
    (0..WEIGHTS_1MIB).map(|i| ((i as u64 + version) % 1000) as f32 * 1e-3).collect()
}

fn ipc_weights_learner(config: &Config, run: &RunId) -> Result<()> {
    let mut port = LearnerPort::connect(config, run)?;
    let w = weights(0);
    port.publish_weights(1, 7, &NormaliserStats::default(), &w)?;
    say("ready");
    // Serve the joining subscribers (the publisher must act for a late
    // subscriber to get the history), then wait for the start signal.
    while port.weights_subscribers() < WEIGHT_SUBSCRIBERS {
        port.wait(Duration::from_millis(10))?;
    }
    port.serve_late_joiners();
    wait_for_stdin_line()?;
    let mut publish_ns = Vec::with_capacity(counts().warmup_versions + counts().weight_versions);
    for v in 0..(counts().warmup_versions + counts().weight_versions) as u64 {
        let t0 = monotonic_ns();
        // The weights are in the learner's memory; publishing copies them in.
        port.publish_weights(v + 2, 7, &NormaliserStats::default(), &w)?;
        publish_ns.push(monotonic_ns() - t0);
        std::thread::sleep(WEIGHTS_PAUSE);
    }
    eprintln!(
        "ipc-bench: iceoryx2 weights, learner side (loan, copy, check, send, notify): p50 {:.2} us",
        percentile_us(&publish_ns[counts().warmup_versions..], 0.5)
    );
    port.send_stop()?;
    Ok(())
}

fn ipc_weights_actor(config: &Config, run: &RunId, actor_id: u32) -> Result<()> {
    let mut port = ActorPort::connect(config, run, actor_id)?;
    wait_for_weights(&mut port)?;
    say("ready");
    let mut m = Measured::new(vec![], vec![]);
    loop {
        if let Some(w) = port.latest_weights()? {
            let latency = monotonic_ns() - w.header().loan_time_ns;
            if w.policy_version() >= 2 + counts().warmup_versions as u64 {
                m.versions.push(w.policy_version());
                m.latencies_ns.push(latency);
            }
        }
        if port.poll_control()? == Some(Control::Stop) {
            break;
        }
        ensure!(port.wait(PEER_TIMEOUT)? == Wake::Events, "no weights within {PEER_TIMEOUT:?}");
    }
    report(&m)
}

fn uds_weights_learner(config: &Config, socket: &Path) -> Result<()> {
    let c = Contract::new(config);
    let listener = UnixListener::bind(socket)?;
    say("ready");
    let mut streams =
        (0..WEIGHT_SUBSCRIBERS).map(|_| listener.accept().map(|(s, _)| s)).collect::<Result<Vec<_>, _>>()?;
    let w = weights(0);
    let mut buf = Vec::new();
    for v in 0..(counts().warmup_versions + counts().weight_versions) as u64 {
        let header = WeightsHeader {
            fingerprint: c.fingerprint,
            policy_version: v + 2,
            weight_layout: 7,
            weight_count: w.len() as u64,
            normaliser: NormaliserStats::default(),
            loan_time_ns: monotonic_ns(),
        };
        // The same check the iceoryx2 learner makes before publishing.
        ensure!(all_finite(&w), "weights are not finite");
        buf = encode_frame(&WireWeightsRef { header, weights: &w }, buf)?;
        for s in &mut streams {
            s.write_all(&buf)?;
        }
        std::thread::sleep(WEIGHTS_PAUSE);
    }
    Ok(())
}

fn uds_weights_actor(config: &Config, socket: &Path) -> Result<()> {
    let c = Contract::new(config);
    let mut stream = UnixStream::connect(socket)?;
    stream.set_read_timeout(Some(PEER_TIMEOUT))?;
    let mut buf = Vec::new();
    let mut m = Measured::new(vec![], vec![]);
    while read_frame(&mut stream, &mut buf)? {
        let w: WireWeights = postcard::from_bytes(&buf)?;
        if let Err(reject) =
            check_weights(&w.header, &w.weights, c.fingerprint, c.observation_dim, c.transport.max_weights)
        {
            bail!("socket weights rejected: {reject}");
        }
        let latency = monotonic_ns() - w.header.loan_time_ns;
        if w.header.policy_version >= 2 + counts().warmup_versions as u64 {
            m.versions.push(w.header.policy_version);
            m.latencies_ns.push(latency);
        }
    }
    report(&m)
}
