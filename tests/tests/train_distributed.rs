//! Distributed training with real processes: `learner train --source ipc`
//! and `actor run`, each test in its own folder with its own run id (so its
//! own iceoryx2 prefix), a watchdog on every process, no timing assertions.
//! The config is report.toml made tiny: short episodes, few iterations, a
//! larger step size so that a few iterations move the return.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use grasp_protocol::evaluation::{EvaluationRequest, EvaluationScene};
use grasp_protocol::run_dir::RunDir;
use grasp_protocol::seeds::SeedSet;
use grasp_protocol::transport::namespace::RunEndMark;
use grasp_protocol::transport::RunId;
use grasp_tests::{
    assert_no_shared_memory, binary, run_with_watchdog, tiny_training_config, unique_run_id, wait_with_watchdog,
};
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// A tiny training config in `dir`.
fn tiny_config(dir: &Path, iterations: u64) -> PathBuf {
    tiny_training_config(dir, &[("ppo.total_iterations", &iterations.to_string())])
}

fn learner(config: &Path, run: &str, run_dir: &Path) -> Child {
    Command::new(binary("learner"))
        .args(["train", "--progress", "json", "--run-id", run, "--config"])
        .arg(config)
        .arg("--run-dir")
        .arg(run_dir)
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the learner starts")
}

fn actor(config: &Path, run: &str, id: u32) -> Child {
    Command::new(binary("actor"))
        .args(["run", "--run-id", run, "--actor-id", &id.to_string(), "--config"])
        .arg(config)
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the actor starts")
}

/// The JSON lines a process printed on stdout.
fn json_lines(stdout: &[u8]) -> Vec<Value> {
    String::from_utf8_lossy(stdout).lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

/// Waits for a process; panics with its stderr if it failed.
fn finish(name: &str, child: Child) -> Vec<Value> {
    let out = wait_with_watchdog(child, LIMIT);
    assert!(
        out.status.success(),
        "{name} failed with {:?}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    json_lines(&out.stdout)
}

fn summary(run_dir: &Path) -> Value {
    let text = std::fs::read_to_string(RunDir::new(&run_dir).summary()).expect("summary.json was written");
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// A GIF's size and the delays of its frames (10 ms units).
fn decode_gif(bytes: &[u8]) -> ((u16, u16), Vec<u16>) {
    let mut decoder = gif::DecodeOptions::new().read_info(bytes).expect("the GIF's header decodes");
    let size = (decoder.width(), decoder.height());
    let mut delays = Vec::new();
    while let Some(frame) = decoder.read_next_frame().expect("every frame decodes") {
        delays.push(frame.delay);
    }
    (size, delays)
}

fn iterations(lines: &[Value]) -> Vec<&Value> {
    lines.iter().filter(|v| v["event"] == "iteration").collect()
}

#[test]
fn two_actors_train_to_the_end_raise_the_return_and_advance_the_policy_version() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_config(dir.path(), 24);
    let run = unique_run_id("train2");
    let run_dir = dir.path().join("run");
    let l = learner(&config, &run, &run_dir);
    let a0 = actor(&config, &run, 0);
    let a1 = actor(&config, &run, 1);
    let lines = finish("learner", l);
    let reports = [finish("actor 0", a0), finish("actor 1", a1)];

    let its = iterations(&lines);
    assert_eq!(its.len(), 24, "one progress line per iteration");
    // Policy versions advance by one per iteration.
    let versions: Vec<u64> = its.iter().map(|v| v["policy_version"].as_u64().unwrap()).collect();
    assert_eq!(versions, (1..=24).collect::<Vec<u64>>());
    // The return rises: the last four iterations against the first four.
    let returns: Vec<f64> = its.iter().map(|v| v["return_mean"].as_f64().expect("episodes ended")).collect();
    let first = returns[..4].iter().sum::<f64>() / 4.0;
    let last = returns[returns.len() - 4..].iter().sum::<f64>() / 4.0;
    assert!(last > first, "the mean return must rise: first iterations {first:.1}, last {last:.1} ({returns:?})");
    // Synchronous: every sample comes from the current version.
    assert!(its.iter().all(|v| v["policy_lag_max"] == 0), "lag policy 0 means no old samples");

    let s = summary(&run_dir);
    let mut keys: Vec<&str> = s.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "actors",
            "config",
            "env_steps",
            "final_eval",
            "iterations",
            "learner_peak_rss_kb",
            "overrides",
            "seeds",
            "stop_reason",
            "stopping_eval",
            "time_to_target_s",
            "transport",
            "wall_s"
        ]
    );
    assert_eq!((s["actors"].as_u64(), s["iterations"].as_u64()), (Some(2), Some(24)));
    assert_eq!(s["stop_reason"], "max_iterations");
    assert!(s["learner_peak_rss_kb"].as_u64().is_some_and(|kb| kb > 1000), "the learner's peak RSS: {s}");
    assert_eq!(s["final_eval"]["episodes"], 6);
    assert!(s["env_steps"].as_u64().unwrap() >= 24 * 512);
    // Both actors worked and were stopped by the learner.
    for (i, r) in reports.iter().enumerate() {
        let report = r.last().expect("the actor prints its report");
        assert_eq!(report["end"], "stopped", "actor {i}: {report}");
        assert!(report["batches"].as_u64().unwrap() > 0, "actor {i} delivered batches: {report}");
        assert!(report["eval_episodes"].as_u64().unwrap() > 0, "actor {i} evaluated: {report}");
    }
    let evaluations = std::fs::read_to_string(RunDir::new(&run_dir).evaluations()).unwrap();
    assert_eq!(evaluations.lines().count(), 12, "an evaluation every 2 iterations");
    // The stopping evaluation beside the final one: the last whole one of evaluations.jsonl.
    let last_whole = evaluations
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|e| e["result"]["episodes"] == e["request"]["episodes"])
        .last()
        .map(|e| e["result"].clone());
    assert_eq!(Some(s["stopping_eval"].clone()).filter(|v| !v.is_null()), last_whole, "{s}");
    assert!(RunDir::new(&run_dir).metrics().exists() && RunDir::new(&run_dir).checkpoints().exists());
    // plots/final.gif: the final evaluation's first episode drawn by one
    // actor, 480 × 360 (report.toml's [render]), its start and one frame per
    // control step of a 2 s episode at most, the last held.
    let gif = std::fs::read(RunDir::new(&run_dir).final_animation()).expect("plots/final.gif was written");
    let ((w, h), delays) = decode_gif(&gif);
    assert_eq!((w, h), (480, 360));
    assert!((2..=41).contains(&delays.len()), "{} frames", delays.len());
    assert!(delays[..delays.len() - 1].iter().all(|d| *d == 5) && delays[delays.len() - 1] > 5, "{delays:?}");
    let renders: u64 = reports.iter().map(|r| r.last().unwrap()["renders"].as_u64().unwrap()).sum();
    assert_eq!(renders, 1, "one actor drew it");
    assert_no_training_or_stopping_seed_judged_the_run(&s, &reports);
    assert_no_shared_memory(&config, &run);
}

/// The seeds summary.json records: the training episodes the actors ran,
/// the stopping evaluations' and the final one's, enumerated with the
/// protocol's own seed function: no two of them are the same episode start.
fn assert_no_training_or_stopping_seed_judged_the_run(summary: &Value, reports: &[Vec<Value>]) {
    let seeds = &summary["seeds"];
    let request =
        |v: &Value| -> EvaluationRequest { serde_json::from_value(v.clone()).expect("an evaluation request") };
    let (evaluations, final_eval) = (request(&seeds["evaluations"]), request(&seeds["final_eval"]));
    assert_eq!(final_eval.episodes, summary["final_eval"]["episodes"].as_u64().unwrap());
    let base = seeds["training_base_seed"].as_u64().unwrap();
    let mut all = std::collections::HashMap::new();
    let mut add = |what: String, seed: u64| {
        if let Some(other) = all.insert(seed, what.clone()) {
            panic!("{what} and {other} share the seed {seed:#x}");
        }
    };
    for (actor, r) in reports.iter().enumerate() {
        let report = r.last().expect("the actor prints its report");
        // Every episode it started: those that ended, and the one in progress.
        let started = report["episodes"].as_u64().unwrap() + 1;
        let set = SeedSet::training(base, actor as u32);
        for i in 0..started {
            add(format!("actor {actor}'s training episode {i}"), set.episode_seed(i));
        }
    }
    for i in 0..evaluations.episodes {
        add(format!("stopping evaluation episode {i}"), evaluations.episode_seed(i));
    }
    for i in 0..final_eval.episodes {
        add(format!("final evaluation episode {i}"), final_eval.episode_seed(i));
    }
}

#[test]
fn an_actor_started_late_joins_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_config(dir.path(), 10);
    let run = unique_run_id("late");
    let run_dir = dir.path().join("run");
    let mut l = learner(&config, &run, &run_dir);
    let a0 = actor(&config, &run, 0);
    // Start actor 1 once the learner has done two iterations.
    let stdout = l.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    loop {
        let line = rx.recv_timeout(LIMIT).expect("watchdog: the learner printed no progress line in time");
        let v: Value = serde_json::from_str(&line).unwrap_or(Value::Null);
        let started = v["event"] == "iteration" && v["iteration"].as_u64() >= Some(2);
        lines.push(v);
        if started {
            break;
        }
    }
    let a1 = actor(&config, &run, 1);
    let out = wait_with_watchdog(l, LIMIT);
    assert!(out.status.success(), "learner: {}", String::from_utf8_lossy(&out.stderr));
    let late = finish("late actor 1", a1);
    finish("actor 0", a0);
    let report = late.last().expect("the late actor prints its report");
    assert_eq!(report["end"], "stopped");
    assert!(report["batches"].as_u64().unwrap() > 0, "the late actor delivered batches: {report}");
    assert_eq!(summary(&run_dir)["actors"], 2);
    assert_no_shared_memory(&config, &run);
}

/// Regression (issue 20): an actor that joins after the learner's stop (a
/// restart once the run has ended) learns that the run ended from its end
/// mark and exits 0 at once, instead of waiting
/// `training.learner_gone_timeout_s` for a learner that will not come and
/// exiting 3 (which a supervisor would restart for ever). The timeout is an
/// hour here: only the mark can end the late actor within the watchdog.
#[test]
fn an_actor_that_joins_after_the_learners_stop_learns_that_the_run_ended() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[("ppo.total_iterations", "2"), ("training.learner_gone_timeout_s", "3600.0")],
    );
    let run = unique_run_id("ended");
    let run_dir = dir.path().join("run");
    let l = learner(&config, &run, &run_dir);
    let a0 = actor(&config, &run, 0);
    finish("learner", l);
    assert_eq!(finish("actor 0", a0).last().expect("actor 0 reports")["end"], "stopped");
    // The learner has exited: nobody is left to send the stop again.
    let late = finish("actor 1, after the stop", actor(&config, &run, 1));
    let report = late.last().expect("the late actor prints its report");
    assert_eq!(report["end"], "run_ended", "the late actor saw the run's end mark: {report}");
    let transport = grasp_protocol::config::Config::load(&config).expect("the test config loads").transport;
    let mark = RunEndMark::of(&transport, &RunId::new(&run).unwrap());
    assert!(mark.is_set(), "the stopped run's mark is at {}", mark.path().display());
    assert_eq!(report["batches"], 0, "it collected nothing for a learner that is gone: {report}");
    assert_no_shared_memory(&config, &run);
    // A learner that serves the run again clears the mark: a fresh actor then waits for it, not for the mark.
    let resumed = Command::new(binary("learner"))
        .args(["train", "--progress", "json", "--resume", "--iterations", "3", "--run-id", &run, "--config"])
        .arg(&config)
        .arg("--run-dir")
        .arg(&run_dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the learner starts again");
    let watchdog = std::time::Instant::now() + LIMIT;
    while mark.is_set() {
        assert!(
            std::time::Instant::now() < watchdog,
            "watchdog: the resumed learner never cleared {}",
            mark.path().display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let a2 = actor(&config, &run, 2);
    finish("resumed learner", resumed);
    let report = finish("actor 2", a2).last().cloned().expect("actor 2 reports");
    assert_eq!(report["end"], "stopped", "with a learner back the mark is gone: {report}");
    assert!(report["batches"].as_u64().unwrap() > 0, "actor 2 trained the resumed run: {report}");
    mark.clear().unwrap();
}

/// An animation that cannot reach the learner (larger than
/// `transport.max_render_bytes`) leaves the run as it was: it ends normally,
/// with a warning naming plots/final.gif, after `training.render_timeout_s`.
#[test]
fn a_run_without_its_animation_still_ends_normally_and_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(
        dir.path(),
        &[("ppo.total_iterations", "2"), ("transport.max_render_bytes", "1024"), ("training.render_timeout_s", "2.0")],
    );
    let run = unique_run_id("norender");
    let run_dir = dir.path().join("run");
    let l = learner(&config, &run, &run_dir);
    let a = actor(&config, &run, 0);
    let out = wait_with_watchdog(l, LIMIT);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the learner ends normally: {stderr}");
    assert!(stderr.contains("plots/final.gif") && stderr.contains("render_timeout_s"), "{stderr}");
    assert!(!RunDir::new(&run_dir).final_animation().exists());
    assert_eq!(summary(&run_dir)["stop_reason"], "max_iterations");
    let actor_out = wait_with_watchdog(a, LIMIT);
    let actor_err = String::from_utf8_lossy(&actor_out.stderr);
    assert!(actor_out.status.success(), "{actor_err}");
    assert!(actor_err.contains("transport.max_render_bytes"), "the actor says why: {actor_err}");
    assert_no_shared_memory(&config, &run);
}

/// metrics.jsonl without the timings, evaluations.jsonl without wall time,
/// and the final evaluation, of 5 iterations.
fn run_once(dir: &Path, name: &str) -> (Vec<Value>, Vec<Value>, Value) {
    let (metrics, evaluations, summary) = run_with(dir, name, &[("ppo.total_iterations", "5")]);
    (metrics, evaluations, summary["final_eval"].clone())
}

#[test]
fn one_actor_with_fixed_seeds_gives_the_same_metrics_twice() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let first = run_once(a.path(), "det-a");
    let second = run_once(b.path(), "det-b");
    assert_eq!(first.0.len(), 5);
    assert_eq!(first.0, second.0, "metrics.jsonl must be the same");
    assert_eq!(first.1, second.1, "evaluations.jsonl must be the same");
    assert_eq!(first.2, second.2, "the final evaluation must be the same");
}

/// A learner and actor 0 train run `name` of `config` to its end in
/// `dir/run`; returns it and the learner's JSON progress lines.
fn train_with_one_actor(dir: &Path, name: &str, config: &Path) -> (PathBuf, Vec<Value>) {
    let run = unique_run_id(name);
    let run_dir = dir.join("run");
    let l = learner(config, &run, &run_dir);
    let a = actor(config, &run, 0);
    let lines = finish("learner", l);
    finish("actor", a);
    (run_dir, lines)
}

/// One actor, fixed seeds, the tiny config with `overrides`: metrics.jsonl
/// without timings, evaluations.jsonl without wall time, and summary.json.
fn run_with(dir: &Path, name: &str, overrides: &[(&str, &str)]) -> (Vec<Value>, Vec<Value>, Value) {
    let config = tiny_training_config(dir, overrides);
    let (run_dir, _) = train_with_one_actor(dir, name, &config);
    let read = |file: std::path::PathBuf, drop: &str| -> Vec<Value> {
        std::fs::read_to_string(file)
            .unwrap()
            .lines()
            .map(|l| {
                let mut v: Value = serde_json::from_str(l).unwrap();
                v.as_object_mut().unwrap().remove(drop);
                v
            })
            .collect()
    };
    (
        read(RunDir::new(&run_dir).metrics(), "time"),
        read(RunDir::new(&run_dir).evaluations(), "wall_s"),
        summary(&run_dir),
    )
}

#[test]
fn an_evaluation_that_cannot_reach_the_target_ends_early_and_the_run_goes_on_as_if_it_had_run_whole() {
    // 0.9 of 8 episodes allows no failure: the first failed part decides.
    let common = [
        ("ppo.total_iterations", "4"),
        ("training.eval_episodes", "8"),
        ("training.eval_part_episodes", "2"),
        ("training.target_success_rate", "0.9"),
    ];
    let with = |stop: &'static str| -> Vec<(&'static str, &'static str)> {
        let mut o = common.to_vec();
        o.push(("training.eval_stop_once_target_unreachable", stop));
        o
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let whole = run_with(a.path(), "evalstop-off", &with("false"));
    let early = run_with(b.path(), "evalstop-on", &with("true"));
    assert_eq!(whole.0.len(), 4, "no evaluation of the tiny policy reaches 0.9");
    assert_eq!(whole.0, early.0, "training must not change: metrics.jsonl");
    assert_eq!(whole.2["final_eval"], early.2["final_eval"], "the final evaluation always runs whole");
    assert_eq!(whole.2["final_eval"]["episodes"], 6);
    assert_eq!(whole.2["stop_reason"], early.2["stop_reason"]);
    assert_eq!(whole.1.len(), 2);
    assert_eq!(early.1.len(), 2);
    for (w, e) in whole.1.iter().zip(&early.1) {
        assert_eq!(w["iteration"], e["iteration"]);
        assert_eq!(w["request"], e["request"], "the same episodes were asked for");
        assert_eq!(w["result"]["episodes"], 8, "without the stop every episode runs: {w}");
        let ran = e["result"]["episodes"].as_u64().unwrap();
        let successes = e["result"]["successes"].as_u64().unwrap();
        assert!(ran < 8 && ran % 2 == 0, "the stop ends the evaluation after a part: {e}");
        assert!(successes < ran, "it ended because an episode failed: {e}");
    }
}

#[test]
fn with_the_early_stop_on_a_whole_evaluation_still_reaches_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let (metrics, evaluations, summary) = run_with(
        dir.path(),
        "evalstop-reach",
        &[
            ("ppo.total_iterations", "6"),
            ("training.eval_episodes", "8"),
            ("training.eval_part_episodes", "3"),
            ("training.target_success_rate", "0.0"),
            ("training.eval_stop_once_target_unreachable", "true"),
        ],
    );
    assert_eq!(summary["stop_reason"], "target_reached");
    assert_eq!(metrics.len(), 2, "the first evaluation (after iteration 2) reaches 0.0");
    assert_eq!(evaluations.len(), 1);
    assert_eq!(evaluations[0]["result"]["episodes"], 8, "parts of 3, 3 and 2 make the whole");
}

/// Two actors under the lag policy `training.max_policy_lag = 2` (the
/// transport rejecting batches more than 2 versions old), with
/// `ppo.off_policy_correction` = `correction`: the run ends normally, some
/// iteration trains on samples of older weights and none on samples more than
/// 2 versions old (metrics.jsonl's `charts.policy_lag_max`), and
/// `learner verify-run` finds the run directory consistent.
fn lagged_run_ends_normally_and_holds_together(name: &str, correction: &str) {
    let dir = tempfile::tempdir().unwrap();
    let correction = format!("\"{correction}\"");
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "8"),
            ("ppo.off_policy_correction", &correction),
            ("training.max_policy_lag", "2"),
            ("transport.reject_older_than_versions", "2"),
        ],
    );
    let run = unique_run_id(name);
    let run_dir = dir.path().join("run");
    let l = learner(&config, &run, &run_dir);
    let a0 = actor(&config, &run, 0);
    let a1 = actor(&config, &run, 1);
    finish("learner", l);
    finish("actor 0", a0);
    finish("actor 1", a1);

    assert_eq!(summary(&run_dir)["stop_reason"], "max_iterations");
    let metrics: Vec<Value> = std::fs::read_to_string(RunDir::new(&run_dir).metrics())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(metrics.len(), 8);
    let lags: Vec<u64> = metrics.iter().map(|m| m["charts"]["policy_lag_max"].as_u64().unwrap()).collect();
    assert!(lags.iter().any(|&l| l > 0), "some iteration trains on samples of older weights: {lags:?}");
    assert!(lags.iter().all(|&l| l <= 2), "no sample is more than 2 versions old: {lags:?}");
    // What only V-trace does: weigh every sample by π/μ, the learner's
    // weights against the behaviour log-probability the actor stored.
    // Samples of the current weights give |log π/μ| ≈ 0 (two forward passes
    // of the same weights), older ones far more; without the correction
    // no ratio is computed at all.
    let log_ratios: Vec<(u64, Option<f64>)> = metrics
        .iter()
        .map(|m| (m["charts"]["policy_lag_max"].as_u64().unwrap(), m["losses"]["vtrace_log_ratio_abs_mean"].as_f64()))
        .collect();
    if correction == "\"vtrace\"" {
        for &(lag, r) in &log_ratios {
            let r = r.unwrap_or_else(|| panic!("V-trace reports its ratios every iteration: {log_ratios:?}"));
            if lag == 0 {
                assert!(r < 1e-3, "on-policy samples have π = μ: {log_ratios:?}");
            }
        }
        assert!(
            log_ratios.iter().any(|&(lag, r)| lag > 0 && r.unwrap() > 1e-3),
            "older samples are weighed by a ratio away from 1: {log_ratios:?}"
        );
    } else {
        assert!(log_ratios.iter().all(|(_, r)| r.is_none()), "no correction, no ratios: {log_ratios:?}");
    }
    let verify = run_with_watchdog(
        Command::new(binary("learner")).arg("verify-run").arg("--config").arg(&config).arg("--run-dir").arg(&run_dir),
        LIMIT,
    );
    assert!(
        verify.status.success(),
        "verify-run: {:?}\nstdout:\n{}\nstderr:\n{}",
        verify.status,
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );
    assert_no_shared_memory(&config, &run);
}

#[test]
fn two_actors_with_policy_lag_2_and_no_correction_train_on_older_samples_and_the_run_holds_together() {
    lagged_run_ends_normally_and_holds_together("lag2-none", "none");
}

#[test]
fn two_actors_with_policy_lag_2_and_vtrace_train_on_older_samples_and_the_run_holds_together() {
    lagged_run_ends_normally_and_holds_together("lag2-vtrace", "vtrace");
}

/// One actor, the tiny config with the stop's check of the report's scene
/// at μ 0.5 and 0.9 (3 episodes each, in parts of 1; the drawn rule met
/// by any evaluation)
/// and the check's bar `bar`: the run's `stop_checks.jsonl` and
/// `summary.json`, after `learner verify-run` found the directory consistent.
fn run_with_stop_check(dir: &Path, name: &str, bar: &str) -> (Vec<Value>, Value) {
    let config = tiny_training_config(
        dir,
        &[
            ("ppo.total_iterations", "4"),
            ("training.target_success_rate", "0.0"),
            ("training.stop_fixed_scene_frictions", "[0.5, 0.9]"),
            ("training.stop_fixed_scene_episodes", "3"),
            ("training.stop_fixed_scene_success_rate", bar),
            // One episode per part: a point can end after any episode.
            ("training.eval_part_episodes", "1"),
        ],
    );
    let (run_dir, progress) = train_with_one_actor(dir, name, &config);
    let verify = run_with_watchdog(
        Command::new(binary("learner")).arg("verify-run").arg("--config").arg(&config).arg("--run-dir").arg(&run_dir),
        LIMIT,
    );
    let stdout = String::from_utf8_lossy(&verify.stdout);
    assert!(verify.status.success(), "verify-run: {stdout}\n{}", String::from_utf8_lossy(&verify.stderr));
    let text = std::fs::read_to_string(RunDir::new(&run_dir).stop_checks()).expect("stop_checks.jsonl was written");
    let checks: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("a check record")).collect();
    // The progress line of each iteration with a check carries it.
    let shown: Vec<&Value> = iterations(&progress).into_iter().filter(|l| !l["stop_check"].is_null()).collect();
    assert_eq!(shown.len(), checks.len(), "{progress:?}");
    for (line, check) in shown.iter().zip(&checks) {
        assert_eq!(line["stop_check"], *check);
    }
    (checks, summary(&run_dir))
}

/// The seeds and scene of a check's point `p`: the report's scene at `mu`,
/// the check's own seed set (report.toml's `eval_seed` 1000; never a drawn
/// evaluation's).
fn assert_point_is_the_report_scene_at(p: &Value, mu: f64) {
    let request: EvaluationRequest = serde_json::from_value(p["request"].clone()).expect("a request");
    assert_eq!(request.scene, EvaluationScene::FixedScene { end_effector_friction: mu }, "{p}");
    assert_eq!(request.seeds, SeedSet::fixed_scene_stopping(1000), "{p}");
    assert_ne!(request.seeds, SeedSet::evaluation(1000), "{p}");
}

#[test]
fn a_stop_whose_check_of_the_report_scene_fails_trains_on_and_each_check_ends_at_its_first_miss() {
    let dir = tempfile::tempdir().unwrap();
    let (checks, summary) = run_with_stop_check(dir.path(), "stopcheck-fail", "1.0");
    // The tiny policy picks nothing: every evaluation meets the drawn rule
    // (0.0) and every check fails at its first point's first episode.
    assert_eq!(summary["stop_reason"], "max_iterations", "{summary}");
    assert_eq!(summary["iterations"], 4);
    assert_eq!(checks.len(), 2, "one check after each evaluation (iterations 2 and 4): {checks:?}");
    for (c, iteration) in checks.iter().zip([2, 4]) {
        assert_eq!(c["iteration"], iteration, "{c}");
        assert_eq!(c["passed"], false, "{c}");
        let points = c["points"].as_array().unwrap();
        assert_eq!(points.len(), 1, "the check ends at the first point that fails: {c}");
        assert_eq!(points[0]["passed"], false, "{c}");
        assert_eq!(points[0]["result"]["episodes"], 1, "the point ends at its first miss: {c}");
        assert_point_is_the_report_scene_at(&points[0], 0.5);
    }
    assert_eq!(summary["stop_check"], checks[1], "the summary keeps the last check");
}

#[test]
fn a_stop_whose_check_of_the_report_scene_passes_stops_the_run_after_every_point_ran_whole() {
    let dir = tempfile::tempdir().unwrap();
    let (checks, summary) = run_with_stop_check(dir.path(), "stopcheck-pass", "0.0");
    assert_eq!(summary["stop_reason"], "target_reached", "{summary}");
    assert_eq!(summary["iterations"], 2, "the first evaluation and its check stop the run");
    assert_eq!(checks.len(), 1, "{checks:?}");
    let c = &checks[0];
    assert_eq!(c["passed"], true, "{c}");
    let points = c["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{c}");
    for (p, mu) in points.iter().zip([0.5, 0.9]) {
        assert_eq!(p["result"]["episodes"], 3, "every episode runs: {p}");
        assert_point_is_the_report_scene_at(p, mu);
    }
    assert_eq!(summary["stop_check"], *c);
}
