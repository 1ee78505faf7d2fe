//! `learner train`'s artefacts: metrics.jsonl (one line per iteration),
//! checkpoints (last K + best), PNG plots; `--resume` continues from the
//! newest checkpoint; a used run directory is refused without `--resume`.

mod common;

use grasp_learner::checkpoint;
use grasp_learner::metrics;
use grasp_learner::run::{train, TrainError};
use grasp_learner::run_dir::RunDir;
use grasp_learner::toy::PointReachSource;

#[test]
fn a_run_writes_its_artefacts_and_resumes_from_its_newest_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::report_config();
    config.ppo.total_iterations = 7;
    config.ppo.run.checkpoint_every_iterations = 2;
    config.ppo.run.keep_last_checkpoints = 2;
    config.ppo.run.plot_every_iterations = 3;
    let mut source = PointReachSource::new(4, 1, 3);

    // The whole run; resuming is checked below by removing its newest checkpoint.
    let clock = std::time::Instant::now();
    let summary = train(&config, dir.path(), false, &mut source, |_| {}).unwrap();
    let mut wall_s = clock.elapsed().as_secs_f64();
    assert_eq!(summary.learner.iteration, 7);
    let run = RunDir::new(dir.path());
    let records = metrics::read_all(&run.metrics()).unwrap();
    assert_eq!(records.iter().map(|m| m.iteration).collect::<Vec<_>>(), (1..=7).collect::<Vec<_>>());

    // Checkpoints at 2, 4, 6, 7: the last two kept, plus the best if older.
    let kept: Vec<u64> = checkpoint::list(&run.checkpoints()).iter().map(|c| c.0).collect();
    assert!(kept.ends_with(&[6, 7]), "{kept:?}");
    assert!(kept.len() <= 3, "{kept:?}");
    for n in &kept {
        assert!(run.checkpoints().join(format!("{}.safetensors", checkpoint::stem(*n))).exists());
    }

    for png in ["return.png", "success_rate.png", "losses.png", "throughput.png"] {
        let bytes = std::fs::read(run.plots().join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png} is a PNG");
        assert!(bytes.len() > 2000, "{png} has content");
    }

    // A fresh start in a used directory is refused.
    let err = train(&config, dir.path(), false, &mut source, |_| {}).unwrap_err();
    assert!(matches!(err, TrainError::RunDir { .. }), "{err}");

    // Resume: drop the newest checkpoint so the run continues from 6 and redoes 7.
    std::fs::remove_file(run.checkpoints().join(format!("{}.json", checkpoint::stem(7)))).unwrap();
    let mut seen = Vec::new();
    let clock = std::time::Instant::now();
    let summary = train(&config, dir.path(), true, &mut source, |m| seen.push(m.iteration)).unwrap();
    wall_s += clock.elapsed().as_secs_f64();
    assert_eq!(seen, vec![7]);
    assert_eq!(summary.learner.iteration, 7);
    assert_eq!(summary.learner.policy_version, 7);
    let records = metrics::read_all(&run.metrics()).unwrap();
    assert_eq!(records.iter().map(|m| m.iteration).collect::<Vec<_>>(), (1..=7).collect::<Vec<_>>());
    for m in &records {
        assert!(m.losses.policy_loss.is_finite() && m.losses.value_loss.is_finite());
        assert!(m.losses.grad_norm > 0.0 && m.charts.step_size > 0.0);
        // Both parts are measured, and the iteration's sample count is the config's.
        let t = &m.time;
        assert!(t.collect_s > 0.0 && t.update_s > 0.0, "iteration {}: {t:?}", m.iteration);
        assert!(m.samples >= config.ppo.samples_per_iteration, "iteration {}: {} samples", m.iteration, m.samples);
        assert!(t.samples_per_s.is_finite() && t.samples_per_s > 0.0, "iteration {}: {t:?}", m.iteration);
    }
    // The iterations' own clocks against the test's: together they took no
    // longer than the two runs did, as seen from outside.
    let iterations_s: f64 = records.iter().map(|m| m.time.iteration_s).sum();
    assert!(iterations_s <= wall_s, "the iterations took {iterations_s} s of runs that took {wall_s} s");
}

#[test]
fn resume_without_a_checkpoint_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::report_config();
    let mut source = PointReachSource::new(2, 1, 3);
    let err = train(&config, dir.path(), true, &mut source, |_| {}).unwrap_err();
    assert!(err.to_string().contains("no checkpoint found"), "{err}");
}
