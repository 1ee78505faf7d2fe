//! The TensorBoard event files, read back by TensorBoard's own reader
//! (`EventAccumulator` from the `tensorboard` package that
//! `deploy/tensorboard.sh` pins, not our code): a tiny `learner train` run
//! and its resume leave exactly the scalars of `metrics.jsonl`, each point
//! once, at step = env steps, and evaluations' scalars read back as their
//! JSON records say. The expected tags come from the JSON by the documented
//! rule (`group/name`, top-level fields as `charts/name`), computed here,
//! not by the writer's code.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use grasp_learner::records::EvaluationRecord;
use grasp_learner::run_dir::RunDir;
use grasp_learner::tensorboard::{self, TensorBoard};
use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationRequest, EvaluationTotals};
use grasp_protocol::seeds::SeedSet;
use serde_json::Value;

use common::{short_config, train_demo};

/// Prints, as JSON, the file version and every scalar series TensorBoard
/// reads from the folder `sys.argv[1]`.
const READER: &str = r#"
import json, sys
from tensorboard.backend.event_processing import event_accumulator as ea
acc = ea.EventAccumulator(sys.argv[1], size_guidance={ea.SCALARS: 0})
acc.Reload()
print(json.dumps({
    "file_version": acc.file_version,
    "scalars": {t: [[e.step, e.value] for e in acc.Scalars(t)] for t in acc.Tags()["scalars"]},
}))
"#;

/// tag → [(step, value)], values rounded to f32 as TensorBoard stores them.
type Series = BTreeMap<String, Vec<(u64, f64)>>;

/// The reader's folder: `GRASP_TENSORBOARD_READER` (`deploy/test.sh` sets
/// it), or what `deploy/tensorboard.sh` provides (installing it on first use).
fn reader_folder() -> PathBuf {
    if let Some(folder) = std::env::var_os("GRASP_TENSORBOARD_READER") {
        return folder.into();
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/tensorboard.sh");
    let out = Command::new(&script).output().expect("deploy/tensorboard.sh starts");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{} failed", script.display());
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

/// What TensorBoard reads from `folder`: (file version, series).
fn read_with_tensorboard(folder: &Path) -> (f64, Series) {
    let out = Command::new("python3")
        .arg("-S")
        .args(["-c", READER])
        .arg(folder)
        .env("PYTHONPATH", reader_folder())
        .output()
        .expect("python3 starts");
    assert!(out.status.success(), "TensorBoard's reader failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let read: Value = serde_json::from_slice(&out.stdout).unwrap();
    let series = read["scalars"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(tag, points)| {
            // The values are f32 printed as decimals; serde_json's default
            // parsing may miss the nearest f64 by an ulp, never the f32.
            let point = |p: &Value| (p[0].as_u64().unwrap(), p[1].as_f64().unwrap() as f32 as f64);
            let points = points.as_array().unwrap().iter().map(point);
            (tag.clone(), points.collect())
        })
        .collect();
    (read["file_version"].as_f64().unwrap(), series)
}

/// Adds every number under `v` as a point (step, value as f32) of the tag
/// `prefix/path`.
fn add_numbers(series: &mut Series, prefix: &str, v: &Value, step: u64) {
    match v {
        Value::Number(n) => {
            series.entry(prefix.to_owned()).or_default().push((step, n.as_f64().unwrap() as f32 as f64));
        }
        Value::Object(fields) => {
            for (name, v) in fields {
                add_numbers(series, &format!("{prefix}/{name}"), v, step);
            }
        }
        _ => {}
    }
}

/// The series `metrics.jsonl` says TensorBoard must show.
fn expected_from_metrics(metrics: &Path) -> Series {
    let mut series = Series::new();
    for line in std::fs::read_to_string(metrics).unwrap().lines() {
        let record: Value = serde_json::from_str(line).unwrap();
        let step = record["env_steps"].as_u64().unwrap();
        for (name, v) in record.as_object().unwrap() {
            let prefix = if v.is_object() { name.clone() } else { format!("charts/{name}") };
            add_numbers(&mut series, &prefix, v, step);
        }
    }
    series
}

fn assert_same(seen: &Series, expected: &Series) {
    let tags = |s: &Series| s.keys().cloned().collect::<Vec<_>>();
    assert_eq!(tags(seen), tags(expected), "TensorBoard's tags");
    for (tag, points) in expected {
        assert_eq!(&seen[tag], points, "{tag}: (step, value) as TensorBoard reads them");
    }
}

#[test]
fn tensorboards_reader_sees_the_scalars_of_metrics_jsonl_once_each_after_a_resume_and_a_torn_record() {
    let dir = tempfile::tempdir().unwrap();
    let config = short_config(
        dir.path(),
        &[
            ("ppo.total_iterations", toml::Value::Integer(7)),
            ("ppo.run.checkpoint_every_iterations", toml::Value::Integer(3)),
            ("ppo.run.plot_every_iterations", toml::Value::Integer(2)),
        ],
    );
    let run_dir = dir.path().join("run");
    let train = |resume: bool| {
        assert!(train_demo(&config, &run_dir, resume).status.success(), "learner train (resume: {resume})");
    };
    train(false);
    let run_dir_files = RunDir::new(&run_dir);
    let (version, seen) = read_with_tensorboard(&run_dir_files.tensorboard());
    assert_eq!(version, 2.0, "the file_version event brain.Event:2");
    let expected = expected_from_metrics(&run_dir_files.metrics());
    assert_eq!(expected["charts/iteration"].len(), 7);
    assert!(expected.len() > 20, "every field of the records: {:?}", expected.keys());
    assert_same(&seen, &expected);

    // A crash after iteration 7 that lost the checkpoints of 6 and 7 (their
    // JSON marks them complete) and left half a record at the end of the
    // event file: --resume continues from 3 and redoes 4..7.
    for n in [6, 7] {
        std::fs::remove_file(run_dir_files.checkpoints().join(format!("iteration-{n:08}.json"))).unwrap();
    }
    let files = tensorboard::event_files(&run_dir_files.tensorboard()).unwrap();
    assert_eq!(files.len(), 1);
    let mut bytes = std::fs::read(&files[0]).unwrap();
    let cut = bytes[bytes.len() - 40..bytes.len() - 15].to_vec();
    bytes.extend_from_slice(&cut);
    std::fs::write(&files[0], &bytes).unwrap();
    train(true);

    let files = tensorboard::event_files(&run_dir_files.tensorboard()).unwrap();
    assert_eq!(files.len(), 2, "one event file per process that trained: {files:?}");
    let first = std::fs::read(&files[0]).unwrap();
    assert_eq!(tensorboard::record::read(&first).1, tensorboard::record::Tail::Clean, "the torn record was dropped");
    let (_, seen) = read_with_tensorboard(&run_dir_files.tensorboard());
    let expected = expected_from_metrics(&run_dir_files.metrics());
    assert_eq!(expected["charts/iteration"].iter().map(|p| p.1).collect::<Vec<_>>(), [1., 2., 3., 4., 5., 6., 7.]);
    assert_same(&seen, &expected);

    // The tiny run's plots, all four, whole PNGs.
    for name in ["success_rate.png", "return.png", "losses.png", "throughput.png"] {
        let file = std::fs::File::open(run_dir_files.plots().join(name)).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut pixels).unwrap();
        assert!(frame.width >= 800 && frame.height >= 600, "{name}: {}×{}", frame.width, frame.height);
    }
}

#[test]
fn tensorboards_reader_sees_evaluations_and_the_final_evaluation_as_their_records_say() {
    let dir = tempfile::tempdir().unwrap();
    let mut totals = EvaluationTotals::default();
    totals.record(EpisodeOutcome::Success, 2010.5, 26);
    totals.record(EpisodeOutcome::Fell, -31.25, 12);
    totals.record(EpisodeOutcome::TimeLimit, -60.0, 60);
    let request = EvaluationRequest::first(SeedSet::evaluation(11), 3);
    let records = [
        EvaluationRecord { iteration: 5, env_steps: 5120, wall_s: 4.5, policy_version: 5, request, result: totals },
        EvaluationRecord { iteration: 10, env_steps: 10240, wall_s: 9.25, policy_version: 10, request, result: totals },
    ];
    let mut final_eval = totals;
    final_eval.record(EpisodeOutcome::Success, 1990.0, 25);
    {
        let mut tb = TensorBoard::create(dir.path()).unwrap();
        for r in &records {
            tb.write_evaluation(r).unwrap();
        }
        tb.write_final_evaluation(12288, &final_eval).unwrap();
    }

    let mut expected = Series::new();
    for r in &records {
        let json = serde_json::to_value(r).unwrap();
        for (name, v) in json.as_object().unwrap() {
            match name.as_str() {
                "request" => {}
                "result" => add_numbers(&mut expected, "eval", v, r.env_steps),
                _ => add_numbers(&mut expected, &format!("eval/{name}"), v, r.env_steps),
            }
        }
    }
    add_numbers(&mut expected, "final_eval", &serde_json::to_value(final_eval).unwrap(), 12288);
    let (_, seen) = read_with_tensorboard(dir.path());
    assert_same(&seen, &expected);
    assert_eq!(seen["eval/success_rate"], [(5120, (1.0f32 / 3.0) as f64), (10240, (1.0f32 / 3.0) as f64)]);
    assert_eq!(seen["final_eval/success_rate"], [(12288, 0.5)]);
    assert_eq!(seen["eval/ends/fell"], [(5120, 1.0), (10240, 1.0)]);
}
