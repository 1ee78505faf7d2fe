//! `deploy/run_local.sh` with real processes (the debug binaries, `--bin`):
//! it restarts a `kill -9`ed actor after its systemd unit's `RestartSec`
//! and the run finishes, never restarts an actor that exited with its
//! unit's `RestartPreventExitStatus` (bad input), and refuses more actors
//! than `transport.max_actors` before anything starts; when the script itself is `kill -9`ed, the learner and actors
//! follow it (`--exit-with-parent`): they stop cleanly within seconds and
//! leave no shared memory. Each test has its own folder and run id;
//! watchdogs, no timing assertions (the measured times are printed).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use grasp_protocol::run_dir::RunDir;
use grasp_tests::{
    assert_no_shared_memory, binary, recorded_iterations, repo_root, tiny_training_config, verify_run, LoggedProcess,
};
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// `deploy/run_local.sh --bin <debug binaries> --actors 2` on `config`, run
/// directory `dir/run`; its output in `dir/run_local.{out,err}`.
fn run_local(dir: &Path, config: &Path) -> LoggedProcess {
    let bin = binary("learner").parent().expect("the binaries' folder").to_owned();
    LoggedProcess::spawn(
        "run_local",
        dir,
        Command::new("bash")
            .arg(repo_root().join("deploy/run_local.sh"))
            .arg("--bin")
            .arg(bin)
            .args(["--actors", "2", "--config"])
            .arg(config)
            .arg("--run-dir")
            .arg(dir.join("run")),
    )
}

/// A process's command line, or `None` once it is gone.
fn command_line(pid: u32) -> Option<Vec<String>> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    Some(raw.split(|b| *b == 0).filter(|a| !a.is_empty()).map(|a| String::from_utf8_lossy(a).into_owned()).collect())
}

/// `/proc/PID/stat`'s state and parent pid, or `None` once it is gone.
fn state_and_parent(pid: u32) -> Option<(char, u32)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let mut fields = stat[stat.rfind(')')? + 2..].split_whitespace();
    let state = fields.next()?.chars().next()?;
    Some((state, fields.next()?.parse().ok()?))
}

/// True while `pid` runs (a zombie has ended).
fn running(pid: u32) -> bool {
    state_and_parent(pid).is_some_and(|(state, _)| state != 'Z')
}

/// The running processes whose parent is `parent`, with their command lines.
fn children(parent: u32) -> Vec<(u32, Vec<String>)> {
    let entries = std::fs::read_dir("/proc").expect("/proc is readable");
    let pids = entries.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok());
    pids.filter(|pid| state_and_parent(*pid).is_some_and(|(state, p)| p == parent && state != 'Z'))
        .filter_map(|pid| Some((pid, command_line(pid)?)))
        .collect()
}

/// The value after `flag` in a command line.
fn flag<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).map(String::as_str)
}

/// The pid of the script's child running `program` (`learner`, `actor`),
/// for an actor the one with `--actor-id id`.
fn child_running(script: &LoggedProcess, program: &str, id: Option<&str>) -> Option<u32> {
    children(script.pid()).into_iter().find_map(|(pid, args)| {
        let is_program = args.first().is_some_and(|a| Path::new(a).file_name().is_some_and(|n| n == program));
        (is_program && (id.is_none() || flag(&args, "--actor-id") == id)).then_some(pid)
    })
}

/// Polls `done` until it holds; panics (watchdog) after `limit` or once the script ended.
fn wait_until(script: &mut LoggedProcess, limit: Duration, what: &str, mut done: impl FnMut(&LoggedProcess) -> bool) {
    let start = Instant::now();
    while !done(script) {
        assert!(script.alive(), "run_local.sh ended before {what}\nstderr:\n{}", script.stderr());
        assert!(start.elapsed() < limit, "watchdog: no {what} within {limit:?}\nstderr:\n{}", script.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn kill9(pid: u32) {
    let status = Command::new("kill").args(["-KILL", &pid.to_string()]).status().expect("kill runs");
    assert!(status.success(), "kill -9 {pid} failed");
}

/// The JSON lines of a log file.
fn json_lines(path: &PathBuf) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

/// `KEY=`'s value in `deploy/systemd/UNIT`: the launcher's restart policy has its one owner there.
fn unit_setting(unit: &str, key: &str) -> String {
    let text = std::fs::read_to_string(repo_root().join("deploy/systemd").join(unit)).expect("the unit file");
    let prefix = format!("{key}=");
    text.lines()
        .filter_map(|l| l.strip_prefix(&prefix))
        .last()
        .unwrap_or_else(|| panic!("{unit}: no {key}="))
        .to_owned()
}

#[test]
fn run_local_restarts_a_killed_actor_after_its_units_restart_sec_and_the_run_finishes() {
    let restart_sec = unit_setting("grasp-actor@.service", "RestartSec");
    let restarting = format!("restarting it in {restart_sec} s (RestartSec, grasp-actor@.service)");
    let dir = tempfile::tempdir().unwrap();
    // Long enough that the run outlasts both restarts: the live actor
    // carries the dead one's share meanwhile, so it goes on fast.
    let config = tiny_training_config(
        dir.path(),
        &[
            ("ppo.total_iterations", "80"),
            ("training.collect_retry_s", "1.0"),
            ("transport.cleanup_interval_ms", "100"),
        ],
    );
    let run_dir = dir.path().join("run");
    let mut script = run_local(dir.path(), &config);
    wait_until(&mut script, LIMIT, "iteration 3", |_| recorded_iterations(&run_dir) >= 3);
    let first = child_running(&script, "actor", Some("0")).expect("actor 0 runs");
    let learner = child_running(&script, "learner", None).expect("the learner runs");
    let run_id = flag(&command_line(learner).unwrap(), "--run-id").expect("the learner has --run-id").to_owned();

    // kill -9: restarted after the unit's RestartSec.
    kill9(first);
    let restarted = format!("actor 0 (pid {first}) exited with status 137 after");
    wait_until(&mut script, LIMIT, "the first restart", |s| s.stderr().contains("actor 0 restarted"));
    assert!(script.stderr().contains(&restarted), "{}", script.stderr());
    assert!(script.stderr().contains(&restarting), "{}", script.stderr());
    // The script logs the restart once it forked; the new process may not have exec'd yet.
    let mut second = None;
    wait_until(&mut script, LIMIT, "the restarted actor 0 running", |s| {
        second = child_running(s, "actor", Some("0")).filter(|pid| *pid != first);
        second.is_some()
    });
    let second = second.expect("found above");

    // Killed again at once: the same delay (systemd's RestartSec has no backoff).
    kill9(second);
    wait_until(&mut script, LIMIT, "the second restart", |s| s.stderr().matches("actor 0 restarted").count() >= 2);
    assert!(script.stderr().contains(&format!("actor 0 (pid {second}) exited with status 137")));
    assert_eq!(script.stderr().matches(&restarting).count(), 2, "{}", script.stderr());

    assert_eq!(script.wait(LIMIT), Some(0), "the run finishes\n{}", script.stderr());
    eprintln!("run_local.sh stderr:\n{}", script.stderr());
    // The run's end: a few lines, not summary.json (which stays in the run directory).
    let out = script.stdout();
    let summary = RunDir::new(&run_dir).summary();
    assert!(out.contains("final evaluation: ") && out.contains("held-out episodes succeeded"), "{out}");
    assert!(out.contains(&format!("summary:     {}", summary.display())), "{out}");
    assert!(out.contains("tensorboard: tensorboard --logdir "), "{out}");
    assert!(!out.contains("\"stop_reason\""), "no raw summary.json on the terminal: {out}");
    // Each restart is in the actor's log too, as a JSON line.
    let log = json_lines(&run_dir.join("logs/actor-0.log"));
    let restarts: Vec<&Value> = log.iter().filter(|v| v["target"] == "run_local.sh").collect();
    assert_eq!(restarts.len(), 4, "two exits and two restarts logged in actor-0.log: {restarts:?}");
    let check = verify_run(&config, &run_dir);
    assert_eq!(check["iterations"], "80", "{check:?}");
    assert!(check["actor_ports"].parse::<u64>().unwrap() >= 3, "the restarted actors delivered batches: {check:?}");
    assert_no_shared_memory(&config, &run_id);
}

#[test]
fn when_run_local_is_killed_its_learner_and_actors_stop_cleanly_within_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[("ppo.total_iterations", "1000")]);
    let run_dir = dir.path().join("run");
    let mut script = run_local(dir.path(), &config);
    wait_until(&mut script, LIMIT, "iteration 1", |_| recorded_iterations(&run_dir) >= 1);
    let learner = child_running(&script, "learner", None).expect("the learner runs");
    let run_id = flag(&command_line(learner).unwrap(), "--run-id").expect("the learner has --run-id").to_owned();
    // Every process the script started: the learner, the actors, anything else.
    let started: Vec<(u32, Vec<String>)> = children(script.pid());
    assert!(started.iter().filter(|(_, args)| args.iter().any(|a| a.ends_with("/actor"))).count() >= 2, "{started:?}");

    script.kill9();
    let killed = Instant::now();
    let watchdog = Duration::from_secs(30);
    while started.iter().any(|(pid, _)| running(*pid)) {
        if killed.elapsed() > watchdog {
            let left: Vec<_> = started.iter().filter(|(pid, _)| running(*pid)).collect();
            left.iter().for_each(|(pid, _)| kill9(*pid));
            panic!("watchdog: still running {watchdog:?} after the script's kill -9 (now killed): {left:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    eprintln!("after_launcher_kill_all_stopped_s {:.2}", killed.elapsed().as_secs_f64());

    // A clean stop: the learner's SIGTERM path (final checkpoint, summary), the actors' reports.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(RunDir::new(&run_dir).summary()).unwrap()).unwrap();
    assert_eq!(summary["stop_reason"], "interrupted", "{summary}");
    let n = recorded_iterations(&run_dir);
    assert!(run_dir.join(format!("checkpoints/iteration-{n:08}.json")).exists(), "the final checkpoint at {n}");
    for i in 0..2 {
        let reports = json_lines(&run_dir.join(format!("logs/actor-{i}.json")));
        let end = reports.last().map(|r| r["end"].clone());
        assert!(
            end.as_ref().is_some_and(|e| e == "stopped" || e == "terminated"),
            "actor {i} ended cleanly: {reports:?}"
        );
    }
    assert_no_shared_memory(&config, &run_id);
}

/// A folder of stand-ins for the binaries: `learner train` "trains" for
/// `train_s` seconds, every other learner command is the real one's; `actor`
/// exits with status `actor_status` at once, as an actor given bad input does.
fn stand_in_binaries(dir: &Path, train_s: u32, actor_status: i32) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let real_learner = binary("learner");
    let write = |name: &str, body: String| {
        let path = bin.join(name);
        std::fs::write(&path, body).unwrap();
        std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o700)).unwrap();
    };
    write(
        "learner",
        format!(
            "#!/usr/bin/env bash\ncase \" $* \" in *\" train \"*) sleep {train_s} ;; *) exec {} \"$@\" ;; esac\n",
            real_learner.display(),
        ),
    );
    write("actor", format!("#!/usr/bin/env bash\necho \"actor: bad input (stand-in)\" >&2\nexit {actor_status}\n"));
    bin
}

#[test]
fn an_actor_that_exits_with_bad_input_is_not_restarted() {
    let no_restart = unit_setting("grasp-actor@.service", "RestartPreventExitStatus");
    assert_eq!(no_restart, "2", "the units never restart bad input");
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[]);
    let bin = stand_in_binaries(dir.path(), 4, 2);
    let out = grasp_tests::run_with_watchdog(
        Command::new("bash")
            .arg(repo_root().join("deploy/run_local.sh"))
            .arg("--bin")
            .arg(&bin)
            .args(["--actors", "2", "--config"])
            .arg(&config)
            .arg("--run-dir")
            .arg(dir.path().join("run")),
        LIMIT,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "the learner's status\n{stderr}");
    for id in 0..2 {
        assert!(
            stderr.contains(&format!("actor {id} (pid ")) && stderr.contains("exited with status 2 (bad input)"),
            "{stderr}"
        );
        assert!(!stderr.contains(&format!("actor {id} restarted")), "restarted an actor with bad input:\n{stderr}");
    }
    assert_eq!(stderr.matches("not restarting it (RestartPreventExitStatus=2, grasp-actor@.service)").count(), 2);
}

#[test]
fn more_actors_than_transport_max_actors_are_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[("transport.max_actors", "8")]);
    // Stand-ins that would show any start: the learner "trains" a minute.
    let bin = stand_in_binaries(dir.path(), 60, 1);
    let out = grasp_tests::run_with_watchdog(
        Command::new("bash")
            .arg(repo_root().join("deploy/run_local.sh"))
            .arg("--bin")
            .arg(&bin)
            .args(["--actors", "50", "--config"])
            .arg(&config)
            .arg("--run-dir")
            .arg(dir.path().join("run")),
        Duration::from_secs(30),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--actors 50") && stderr.contains("transport.max_actors = 8"), "{stderr}");
    assert!(!dir.path().join("run/logs/learner.log").exists(), "nothing started: {stderr}");
    assert!(!dir.path().join("run/logs/actor-0.log").exists(), "nothing started: {stderr}");
}

#[test]
fn a_set_reaches_the_scripts_own_reads_and_a_pace_without_a_replay_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_training_config(dir.path(), &[("transport.max_actors", "8")]);
    let bin = stand_in_binaries(dir.path(), 60, 1);
    let run_local = |args: &[&str]| {
        let out = grasp_tests::run_with_watchdog(
            Command::new("bash")
                .arg(repo_root().join("deploy/run_local.sh"))
                .arg("--bin")
                .arg(&bin)
                .arg("--config")
                .arg(&config)
                .arg("--run-dir")
                .arg(dir.path().join("run"))
                .args(args),
            Duration::from_secs(30),
        );
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    // 5 actors fit the file's 8, not the 4 the setting gives.
    let (code, stderr) = run_local(&["--actors", "5", "--set", "transport.max_actors=4"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("transport.max_actors = 4"), "{stderr}");
    let (code, stderr) = run_local(&["--actors", "2", "--steps-per-s", "100"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--steps-per-s paces replay actors: give --replay FILE too"), "{stderr}");
    let (code, stderr) = run_local(&["--actors", "2", "--replay", "/no/such.rec"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--replay /no/such.rec: no such recording"), "{stderr}");
    assert!(!dir.path().join("run/logs/learner.log").exists(), "nothing started: {stderr}");
}
