//! What a crash or a bad file leaves and what resuming makes of it: a run
//! that fails mid-way leaves a checkpoint of its last complete iteration; a
//! save cut off by a kill leaves no half checkpoint (and its debris is
//! removed); a corrupt newest checkpoint is refused naming the newest good
//! one; `verify` finds gaps, repeats, reused and partial batches.

mod common;

use grasp_learner::checkpoint::{self, CheckpointLoadError};
use grasp_learner::metrics::{self, BatchesRecord};
use grasp_learner::rollout::{BatchId, RolloutBatch, RolloutSource, SourceError};
use grasp_learner::run::{train, TrainError};
use grasp_learner::run_dir::RunDir;
use grasp_learner::toy::PointReachSource;
use grasp_learner::verify::{verify_run, VerifyError};
use grasp_protocol::policy::PolicySnapshot;

/// The toy source, failing from its `fail_at`-th collect on (like an
/// interrupted IPC source), and naming its fragments as received batches.
struct FailingSource {
    inner: PointReachSource,
    collects: u64,
    fail_at: u64,
    ids: Vec<BatchId>,
}

impl RolloutSource for FailingSource {
    fn name(&self) -> &str {
        "failing"
    }
    fn publish_policy(&mut self, policy: &PolicySnapshot) -> Result<(), SourceError> {
        self.inner.publish_policy(policy)
    }
    fn collect(&mut self, min_steps: usize) -> Result<RolloutBatch, SourceError> {
        self.collects += 1;
        if self.collects >= self.fail_at {
            return Err(SourceError { source_name: "failing".into(), message: "interrupted".into() });
        }
        let batch = self.inner.collect(min_steps)?;
        self.ids = batch
            .fragments
            .iter()
            .enumerate()
            .map(|(i, f)| BatchId {
                actor_id: f.actor_id,
                port: format!("port-{}", f.actor_id),
                host: "test".into(),
                latency_ms: 0.0,
                sequence: self.collects * 100 + i as u64,
                policy_version: f.policy_versions[0],
                transitions: f.log_probs.len() as u64,
                replayed: false,
            })
            .collect();
        Ok(batch)
    }
    fn collected_batches(&self) -> &[BatchId] {
        &self.ids
    }
}

fn source(fail_at: u64) -> FailingSource {
    FailingSource { inner: PointReachSource::new(4, 1, 3), collects: 0, fail_at, ids: Vec::new() }
}

fn config() -> grasp_protocol::config::Config {
    let mut config = common::report_config();
    config.ppo.total_iterations = 6;
    config.ppo.run.checkpoint_every_iterations = 2;
    config.ppo.run.keep_last_checkpoints = 3;
    config.ppo.run.plot_every_iterations = 100;
    config
}

#[test]
fn a_run_that_fails_mid_way_leaves_a_checkpoint_of_its_last_complete_iteration() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = config();
    config.ppo.run.checkpoint_every_iterations = 100;
    let err = train(&config, dir.path(), false, &mut source(4), |_| {}).unwrap_err();
    assert!(matches!(err, TrainError::Iteration { iteration: 4, .. }), "{err}");
    let run = RunDir::new(dir.path());
    let kept: Vec<u64> = checkpoint::list(&run.checkpoints()).iter().map(|c| c.0).collect();
    assert_eq!(kept, vec![3], "the final checkpoint is the last complete iteration");
    // Resuming redoes nothing and loses nothing.
    let mut seen = Vec::new();
    train(&config, dir.path(), true, &mut source(100), |m| seen.push(m.iteration)).unwrap();
    assert_eq!(seen, vec![4, 5, 6]);
}

#[test]
fn a_save_cut_off_by_a_kill_leaves_no_half_checkpoint_and_its_debris_goes() {
    let dir = tempfile::tempdir().unwrap();
    let config = config();
    train(&config, dir.path(), false, &mut source(100), |_| {}).unwrap();
    let folder = RunDir::new(dir.path()).checkpoints();
    // Killed after the weights were renamed into place, before the record;
    // and killed while writing a temporary file.
    let orphan = folder.join("iteration-00000005.safetensors");
    std::fs::copy(folder.join("iteration-00000006.safetensors"), &orphan).unwrap();
    let temporary = folder.join(".iteration-00000007.json.tmp.12345");
    std::fs::write(&temporary, b"{\"format\": \"grasp-lea").unwrap();
    let (path, learner) = checkpoint::load_latest(&folder, &config).unwrap();
    assert_eq!((path.file_name().unwrap().to_str(), learner.iteration), (Some("iteration-00000006.json"), 6));
    checkpoint::prune(&folder, 3).unwrap();
    assert!(!orphan.exists() && !temporary.exists(), "a kill's debris is removed by the next prune");
}

#[test]
fn a_corrupt_newest_checkpoint_is_refused_naming_the_newest_good_one() {
    let dir = tempfile::tempdir().unwrap();
    let config = config();
    train(&config, dir.path(), false, &mut source(100), |_| {}).unwrap();
    let folder = RunDir::new(dir.path()).checkpoints();
    let weights = folder.join("iteration-00000006.safetensors");
    let bytes = std::fs::read(&weights).unwrap();
    std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
    let err = train(&config, dir.path(), true, &mut source(100), |_| {}).unwrap_err();
    let TrainError::Resume(CheckpointLoadError::NewestUnusable { good, .. }) = &err else {
        panic!("expected the newest checkpoint refused: {err}")
    };
    assert_eq!(good.as_ref().and_then(|p| p.file_name()).and_then(|n| n.to_str()), Some("iteration-00000004.json"));
    let message = err.to_string();
    assert!(message.contains("iteration-00000006.json") && message.contains("iteration-00000004.json"), "{message}");
    assert!(message.contains("truncated"), "the cause is named: {message}");
}

#[test]
fn verify_finds_gaps_repeats_reused_and_partial_batches() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = config();
    // The toy's 4 fragments are all one length: make that the whole batch.
    config.transport.transitions_per_batch = config.ppo.samples_per_iteration.div_ceil(4);
    train(&config, dir.path(), false, &mut source(100), |_| {}).unwrap();
    let run = RunDir::new(dir.path());
    let records: Vec<BatchesRecord> = metrics::read_lines(&run.batches()).unwrap();
    let check = verify_run(dir.path(), &config).unwrap();
    assert_eq!((check.iterations, check.newest_checkpoint), (6, 6));

    let expect_error = |what: &str, edit: &dyn Fn(&mut Vec<BatchesRecord>), needle: &str| {
        let mut edited = records.clone();
        edit(&mut edited);
        let text: String = edited.iter().map(|r| serde_json::to_string(r).unwrap() + "\n").collect();
        std::fs::write(run.batches(), text).unwrap();
        let err = verify_run(dir.path(), &config).unwrap_err();
        assert!(matches!(err, VerifyError::Inconsistent { .. }) && err.to_string().contains(needle), "{what}: {err}");
    };
    let reuse = |r: &mut Vec<BatchesRecord>| {
        let again = BatchId { policy_version: r[3].batches[0].policy_version, ..r[1].batches[0].clone() };
        r[3].batches[0] = again;
    };
    expect_error("reused", &reuse, "already used in iteration 2");
    expect_error("too old", &|r| r[3].batches[0].policy_version -= 1, "lag at most 0");
    expect_error("partial", &|r| r[2].batches[0].transitions -= 1, "transitions");
    expect_error("missing", &|r| drop(r.pop()), "5 records for 6 iterations");
    std::fs::write(run.batches(), records.iter().map(|r| serde_json::to_string(r).unwrap() + "\n").collect::<String>())
        .unwrap();

    // A repeated iteration in metrics.jsonl.
    let text = std::fs::read_to_string(run.metrics()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let repeated = [&lines[..3], &lines[2..3], &lines[3..]].concat().join("\n") + "\n";
    std::fs::write(run.metrics(), repeated).unwrap();
    let err = verify_run(dir.path(), &config).unwrap_err();
    assert!(err.to_string().contains("a gap or a repeat"), "{err}");
}
