//! Helpers for grasp's end-to-end tests: paths to the built binaries and
//! the repository, a temporary folder per test, and a watchdog instead of
//! timing assertions.
#![warn(missing_docs)]

use std::path::PathBuf;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The repository's root folder.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_owned()
}

/// A file in `assets/config/`.
pub fn config_path(name: &str) -> PathBuf {
    repo_root().join("assets/config").join(name)
}

/// The path of a workspace binary (`actor`, `learner`) in the profile the
/// tests were built with. Build it first with `cargo build --bins`; the
/// README's test command does.
pub fn binary(name: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| repo_root().join("target"));
    let profile = if cfg!(debug_assertions) { "debug" } else { "release" };
    let path = target.join(profile).join(name);
    assert!(path.exists(), "{} is not built: run `cargo build --bins` first", path.display());
    path
}

/// Runs `command` to completion, killing it if it outlives `limit`: a
/// watchdog against hangs, not a timing assertion.
pub fn run_with_watchdog(command: &mut Command, limit: Duration) -> Output {
    let child = command
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the command starts");
    wait_with_watchdog(child, limit)
}

/// Waits for `child`, killing it if it outlives `limit`.
pub fn wait_with_watchdog(mut child: Child, limit: Duration) -> Output {
    let start = Instant::now();
    loop {
        match child.try_wait().expect("the child can be waited on") {
            Some(_) => return child.wait_with_output().expect("its output can be read"),
            None if start.elapsed() > limit => {
                let _ = child.kill();
                let out = child.wait_with_output().expect("its output can be read");
                panic!(
                    "watchdog: the process ran longer than {limit:?} and was killed\nstdout:\n{}\nstderr:\n{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// Writes a copy of `assets/config/report.toml` into `dir` with the
/// `key = value` lines named in `replacements` replaced (the first line
/// starting with `key =`), and `scene.robot_urdf` made absolute. Returns
/// its path.
pub fn write_test_config(dir: &std::path::Path, replacements: &[(&str, &str)]) -> PathBuf {
    let original = config_path("report.toml");
    let text = std::fs::read_to_string(&original).expect("report.toml is readable");
    let mut done = vec![false; replacements.len()];
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        let mut written = false;
        if key == "robot_urdf" {
            let value = line.split('=').nth(1).expect("robot_urdf has a value").trim().trim_matches('"');
            let absolute = config_path("").join(value);
            out.push_str(&format!("robot_urdf = {:?}\n", absolute.display().to_string()));
            written = true;
        }
        for (i, (k, v)) in replacements.iter().enumerate() {
            if !done[i] && !written && key == *k {
                out.push_str(&format!("{k} = {v}\n"));
                done[i] = true;
                written = true;
            }
        }
        if !written {
            out.push_str(line);
            out.push('\n');
        }
    }
    for (i, (k, _)) in replacements.iter().enumerate() {
        assert!(done[i], "write_test_config: no line `{k} = ...` in report.toml");
    }
    let path = dir.join("config.toml");
    std::fs::write(&path, out).expect("the test config can be written");
    path
}

/// A run id (and so an iceoryx2 prefix) no other test or test process uses.
pub fn unique_run_id(name: &str) -> String {
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.subsec_nanos()).unwrap_or(0);
    format!("{name}-{}-{nanos:x}", std::process::id())
}

/// A child process that prints one JSON object per line on stdout; a
/// thread reads them, another collects stderr. Killed on drop.
pub struct JsonPeer {
    name: String,
    child: Child,
    lines: std::sync::mpsc::Receiver<serde_json::Value>,
    stderr: std::sync::Arc<std::sync::Mutex<String>>,
}

impl JsonPeer {
    /// Starts `command` (stdin, stdout and stderr piped); `name` labels it in failures.
    pub fn spawn(name: &str, command: &mut Command) -> Self {
        use std::io::{BufRead, Read};
        use std::process::Stdio;
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{name}: cannot start: {e}"));
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Ok(v) = serde_json::from_str(&line) {
                    if tx.send(v).is_err() {
                        break;
                    }
                }
            }
        });
        let mut err = child.stderr.take().expect("stderr is piped");
        let stderr = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let sink = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                sink.lock().expect("stderr lock").push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        Self { name: name.to_owned(), child, lines, stderr }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What the process wrote on stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr lock").clone()
    }

    /// The next line whose `"event"` is `event` (earlier lines are
    /// skipped). Watchdog: panics if none comes within `limit`.
    pub fn next_event(&mut self, event: &str, limit: Duration) -> serde_json::Value {
        self.next_matching(limit, &format!("event {event:?}"), |v| v["event"] == event)
    }

    /// The next line satisfying `accept`. Watchdog: panics if none comes within `limit`.
    pub fn next_matching(
        &mut self,
        limit: Duration,
        what: &str,
        mut accept: impl FnMut(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let deadline = Instant::now() + limit;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(v) if accept(&v) => return v,
                Ok(_) => continue,
                Err(_) => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    panic!("watchdog: {} gave no {what} within {limit:?}\nstderr:\n{}", self.name, self.stderr());
                }
            }
        }
    }

    /// Writes `line` to the process's stdin.
    pub fn say(&mut self, line: &str) {
        use std::io::Write;
        let stdin = self.child.stdin.as_mut().expect("stdin is piped");
        writeln!(stdin, "{line}").unwrap_or_else(|e| panic!("{}: cannot write to stdin: {e}", self.name));
        stdin.flush().expect("stdin flushes");
    }

    /// `kill -9`, then reaps it (an unreaped zombie would still count as alive).
    pub fn kill9(&mut self) {
        self.child.kill().unwrap_or_else(|e| panic!("{}: cannot kill: {e}", self.name));
        self.child.wait().expect("the killed process can be reaped");
    }

    /// Waits for the exit (watchdog: killed and panics after `limit`);
    /// returns the exit code (`None` if killed by a signal).
    pub fn wait(&mut self, limit: Duration) -> Option<i32> {
        let stderr = self.stderr.clone();
        wait_or_kill(&mut self.child, &self.name, limit, &|| stderr.lock().expect("stderr lock").clone())
    }
}

impl Drop for JsonPeer {
    fn drop(&mut self) {
        kill_if_running(&mut self.child);
    }
}

/// Waits for `child`'s exit; kills it and panics (with `stderr()`) once it
/// outlives `limit`. Returns the exit code (`None` if ended by a signal).
fn wait_or_kill(child: &mut Child, name: &str, limit: Duration, stderr: &dyn Fn() -> String) -> Option<i32> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("the child can be waited on") {
            return status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("watchdog: {name} ran longer than {limit:?}\nstderr:\n{}", stderr());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Kills and reaps `child` if it still runs.
fn kill_if_running(child: &mut Child) {
    if let Ok(None) = child.try_wait() {
        let _ = child.kill();
        let _ = child.wait();
    }
}

/// Starts `ipc-peer --config <config> --run <run> <args>` (the transport
/// tests' peer program, `tests/src/bin/ipc-peer.rs`), logging at `info`
/// whatever `RUST_LOG` says (tests read its log).
pub fn ipc_peer(name: &str, config: &std::path::Path, run: &str, args: &[&str]) -> JsonPeer {
    JsonPeer::spawn(
        name,
        Command::new(binary("ipc-peer"))
            .env("RUST_LOG", "info")
            .env_remove("IOX2_LOG_LEVEL")
            .arg("--config")
            .arg(config)
            .arg("--run")
            .arg(run)
            .args(args),
    )
}

/// A tiny training config in `dir` (report.toml made small: the full
/// observation, 2 s episodes, 512 samples per iteration, a 32-unit
/// network, an evaluation every 2 iterations, no success target: the run
/// goes to its last iteration), with `overrides` replacing
/// any of those or other `key = value` lines. Returns its path.
pub fn tiny_training_config(dir: &std::path::Path, overrides: &[(&str, &str)]) -> PathBuf {
    let base: [(&str, &str); 14] = [
        ("preset", "\"full\""),
        ("time_limit_s", "2.0"),
        ("total_iterations", "10"),
        ("samples_per_iteration", "512"),
        ("minibatch_size", "128"),
        ("discount", "0.95"),
        ("step_size", "1e-3"),
        ("hidden_sizes", "[32]"),
        ("initial_log_std", "[-1.6, 0.0]"),
        ("eval_every_iterations", "2"),
        ("eval_episodes", "4"),
        ("final_eval_episodes", "6"),
        ("learner_gone_timeout_s", "30.0"),
        ("target_success_rate", "1.5"),
    ];
    let mut all: Vec<(&str, &str)> =
        base.iter().map(|(k, v)| (*k, overrides.iter().find(|(o, _)| o == k).map_or(*v, |(_, v)| *v))).collect();
    all.extend(overrides.iter().filter(|(o, _)| !base.iter().any(|(k, _)| k == o)));
    write_test_config(dir, &all)
}

/// A process whose stdout and stderr go to files (`<dir>/<name>.out`,
/// `<dir>/<name>.err`, appended), so a test reads its log while it runs.
/// Killed on drop.
pub struct LoggedProcess {
    name: String,
    child: Child,
    stdout: PathBuf,
    stderr: PathBuf,
}

impl LoggedProcess {
    /// Starts `command` with its output going to files in `dir` named after `name`.
    pub fn spawn(name: &str, dir: &std::path::Path, command: &mut Command) -> Self {
        let stdout = dir.join(format!("{name}.out"));
        let stderr = dir.join(format!("{name}.err"));
        let open =
            |p: &PathBuf| std::fs::OpenOptions::new().create(true).append(true).open(p).expect("a log file opens");
        let child = command
            .stdin(std::process::Stdio::null())
            .stdout(open(&stdout))
            .stderr(open(&stderr))
            .spawn()
            .unwrap_or_else(|e| panic!("{name}: cannot start: {e}"));
        Self { name: name.to_owned(), child, stdout, stderr }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What it wrote on stdout so far.
    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    /// What it wrote on stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// True while it runs.
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// `kill -9`, then reaps it (an unreaped zombie would still count as alive).
    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        self.child.wait().expect("the killed process can be reaped");
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        let status = Command::new("kill").args(["-TERM", &self.pid().to_string()]).status().expect("kill runs");
        assert!(status.success(), "{}: SIGTERM could not be sent", self.name);
    }

    /// Waits for the exit (watchdog: killed and panics after `limit`);
    /// returns the exit code (`None` if ended by a signal).
    pub fn wait(&mut self, limit: Duration) -> Option<i32> {
        let path = self.stderr.clone();
        wait_or_kill(&mut self.child, &self.name, limit, &|| std::fs::read_to_string(&path).unwrap_or_default())
    }

    /// Polls `done` on this process's stdout until it holds (watchdog:
    /// panics after `limit`, or when the process ends first).
    pub fn wait_for_stdout(&mut self, limit: Duration, what: &str, mut done: impl FnMut(&str) -> bool) {
        let start = Instant::now();
        loop {
            if done(&self.stdout()) {
                return;
            }
            assert!(self.alive(), "{} ended before {what}\nstderr:\n{}", self.name, self.stderr());
            assert!(start.elapsed() < limit, "watchdog: {} gave no {what} within {limit:?}", self.name);
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for LoggedProcess {
    fn drop(&mut self) {
        kill_if_running(&mut self.child);
    }
}

/// CPU time (user + system) a process has used, in seconds, from
/// `/proc/PID/stat` (Linux's clock ticks are 1/100 s).
pub fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("the process's stat is readable");
    // The command name may hold spaces: fields count from after its ')'.
    let after = &stat[stat.rfind(')').expect("stat has the command in parentheses") + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    ticks as f64 / 100.0
}

/// The names of the files of run `run` in `/dev/shm` (prefix `grasp_`, as in report.toml).
pub fn run_shm_files(run: &str) -> Vec<String> {
    let prefix = format!("grasp_{run}_");
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// `learner train --source ipc --progress json` of run `run` in `run_dir`
/// with `extra` arguments; output in `log_dir/<name>.{out,err}`.
pub fn start_learner(
    name: &str,
    log_dir: &std::path::Path,
    config: &std::path::Path,
    run: &str,
    run_dir: &std::path::Path,
    extra: &[&str],
) -> LoggedProcess {
    LoggedProcess::spawn(
        name,
        log_dir,
        Command::new(binary("learner"))
            .args(["--log-format", "json", "train", "--progress", "json", "--run-id", run, "--config"])
            .arg(config)
            .arg("--run-dir")
            .arg(run_dir)
            .args(extra)
            .env("RUST_LOG", "info"),
    )
}

/// `actor run` as actor `id` of run `run`; output in `log_dir/<name>.{out,err}`.
pub fn start_actor(
    name: &str,
    log_dir: &std::path::Path,
    config: &std::path::Path,
    run: &str,
    id: u32,
) -> LoggedProcess {
    LoggedProcess::spawn(
        name,
        log_dir,
        Command::new(binary("actor"))
            .args(["--log-format", "json", "run", "--run-id", run, "--actor-id", &id.to_string(), "--config"])
            .arg(config)
            .env("RUST_LOG", "info"),
    )
}

/// The iterations the learner reported on stdout so far (`--progress json`).
pub fn iterations_done(stdout: &str) -> u64 {
    stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["event"] == "iteration")
        .filter_map(|v| v["iteration"].as_u64())
        .max()
        .unwrap_or(0)
}

/// `learner verify-run` on `run_dir`: its `key value` lines, or a panic with its message.
pub fn verify_run(config: &std::path::Path, run_dir: &std::path::Path) -> std::collections::BTreeMap<String, String> {
    let out = run_with_watchdog(
        Command::new(binary("learner")).arg("verify-run").arg("--config").arg(config).arg("--run-dir").arg(run_dir),
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "verify-run: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_once(' ').map(|(k, v)| (k.to_owned(), v.to_owned())))
        .collect()
}
