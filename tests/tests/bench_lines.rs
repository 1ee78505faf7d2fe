//! Every line of `deploy/bench.sh` runs, in its short mode, on the test
//! build's binaries: no benchmark can rot unseen. The numbers are not
//! asserted (a short run's are not ones to quote); that each named line
//! comes out once, as a finite number with its unit, is. The names come
//! from `deploy/bench.sh --list`, the script's own table.

use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

use grasp_tests::{binary, repo_root, run_with_watchdog};

/// The whole short run's watchdog (a two-host training is one of the lines).
const WATCHDOG: Duration = Duration::from_secs(1200);

fn bench_sh() -> Command {
    let mut command = Command::new("bash");
    command.arg(repo_root().join("deploy/bench.sh"));
    command
}

#[test]
fn every_benchmark_line_runs_in_short_mode_and_prints_a_number() {
    let list = run_with_watchdog(bench_sh().arg("--list"), Duration::from_secs(30));
    assert!(list.status.success(), "bench.sh --list: {}", String::from_utf8_lossy(&list.stderr));
    let names: Vec<String> = String::from_utf8_lossy(&list.stdout).lines().map(str::to_owned).collect();
    assert!(names.len() >= 20, "bench.sh --list names only {names:?}");

    let dir = tempfile::tempdir().expect("a temporary folder");
    let bin = binary("ipc-bench").parent().expect("the binaries' folder").to_owned();
    let out = run_with_watchdog(bench_sh().arg("--short").arg("--bin").arg(&bin).env("TMPDIR", dir.path()), WATCHDOG);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench.sh --short failed ({}):\n{stdout}\n{stderr}", out.status);

    let mut seen = BTreeMap::<String, usize>::new();
    for line in stdout.lines() {
        let v: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("not a benchmark line ({e}): {line}"));
        let name = v["name"].as_str().unwrap_or_else(|| panic!("a line without a name: {line}"));
        let value = v["value"].as_f64().unwrap_or_else(|| panic!("{name}: no number in {line}"));
        assert!(value.is_finite() && value >= 0.0, "{name}: value {value} in {line}");
        assert!(v["unit"].as_str().is_some_and(|u| !u.is_empty()), "{name}: no unit in {line}");
        *seen.entry(name.to_owned()).or_default() += 1;
    }
    for name in &names {
        assert_eq!(seen.get(name), Some(&1), "{name}: printed {:?} times\n{stdout}\n{stderr}", seen.get(name));
    }
    assert_eq!(seen.len(), names.len(), "lines not in bench.sh --list: {seen:?}");
}

#[test]
fn an_unknown_line_or_flag_is_refused_naming_it() {
    let out = run_with_watchdog(bench_sh().arg("no_such_line"), Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("unknown benchmark line 'no_such_line'") && stderr.contains("physics_step_us"), "{stderr}");
    let out = run_with_watchdog(bench_sh().arg("--fast"), Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown flag '--fast'"));
}
