//! Helpers for grasp's end-to-end tests: paths to the built binaries and
//! the repository, a temporary folder per test, and a watchdog instead of
//! timing assertions.
#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

use grasp_protocol::config::Config;
use grasp_protocol::run_dir::RunDir;
use grasp_protocol::transport::namespace::{run_prefix, RunFiles};
use grasp_protocol::transport::RunId;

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

/// A config file parsed as TOML, edited by dotted key
/// (`ppo.policy_network.hidden_sizes`) and written back: a key names one
/// place whatever other section holds the same name.
#[derive(Debug, Clone)]
pub struct ConfigEdit {
    table: toml::Table,
}

impl ConfigEdit {
    /// `assets/config/report.toml` with `scene.robot_urdf` and
    /// `scene.end_effector_urdf` made absolute, so that a copy in any folder
    /// finds the URDF files.
    pub fn report() -> Self {
        Self::preset("report.toml")
    }

    /// `assets/config/<name>` with its URDF paths made absolute (see [`report`](Self::report)).
    pub fn preset(name: &str) -> Self {
        let mut edit = Self::load(&config_path(name));
        for key in ["scene.robot_urdf", "scene.end_effector_urdf"] {
            let urdf = edit.value(key).as_str().unwrap_or_else(|| panic!("{key} is a string")).to_owned();
            edit.put(key, toml::Value::String(config_path("").join(urdf).display().to_string()));
        }
        edit
    }

    /// The config file at `path`, parsed.
    pub fn load(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let table = text.parse().unwrap_or_else(|e| panic!("{}: not TOML: {e}", path.display()));
        Self { table }
    }

    /// Sets the dotted `key`, which must exist, to `value` (TOML: `2.0`,
    /// `"full"`, `[32]`). Panics naming the key when the file has no such key.
    pub fn set(mut self, key: &str, value: &str) -> Self {
        self.put(key, parse_value(key, value));
        self
    }

    /// Adds the dotted `key`, which must not exist, as `value` (an unknown
    /// key, for tests of config errors). Its section must exist.
    pub fn add(mut self, key: &str, value: &str) -> Self {
        let (section, name) = self.section_of(key);
        let old = section.insert(name.to_owned(), parse_value(key, value));
        assert!(old.is_none(), "ConfigEdit::add: the config already has `{key}`");
        self
    }

    /// The value at the dotted `key`; panics naming it if it does not exist.
    pub fn value(&self, key: &str) -> &toml::Value {
        let missing = || -> &toml::Value { panic!("ConfigEdit: the config has no key `{key}`") };
        let mut parts = key.split('.');
        let first = self.table.get(parts.next().unwrap_or_default()).unwrap_or_else(missing);
        parts.fold(first, |at, part| at.get(part).unwrap_or_else(missing))
    }

    /// Writes the config to `path` and returns it.
    pub fn write(&self, path: &Path) -> PathBuf {
        let text = toml::to_string(&self.table).expect("a TOML table serialises");
        std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        path.to_owned()
    }

    /// Replaces the existing dotted `key`'s value; panics naming it if it does not exist.
    fn put(&mut self, key: &str, value: toml::Value) {
        let (section, name) = self.section_of(key);
        let slot = section.get_mut(name).unwrap_or_else(|| panic!("ConfigEdit::set: the config has no key `{key}`"));
        *slot = value;
    }

    /// The table holding the dotted `key`'s last part, and that part.
    fn section_of<'k>(&mut self, key: &'k str) -> (&mut toml::Table, &'k str) {
        let (path, name) = key.rsplit_once('.').unwrap_or(("", key));
        let mut table = &mut self.table;
        for part in path.split('.').filter(|p| !p.is_empty()) {
            table = table
                .get_mut(part)
                .and_then(toml::Value::as_table_mut)
                .unwrap_or_else(|| panic!("ConfigEdit: the config has no section `{path}` (for `{key}`)"));
        }
        (table, name)
    }
}

/// `value` (TOML text) as a TOML value; panics naming `key` if it is not TOML.
fn parse_value(key: &str, value: &str) -> toml::Value {
    let mut one: toml::Table =
        format!("v = {value}").parse().unwrap_or_else(|e| panic!("`{key} = {value}` is not TOML: {e}"));
    one.remove("v").expect("the value just parsed")
}

/// Writes `assets/config/report.toml` into `dir/config.toml` with
/// `scene.robot_urdf` made absolute and each dotted key of `edits` set to
/// its value (TOML text); panics on a key report.toml does not have.
/// Returns its path.
pub fn write_test_config(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let edit = edits.iter().fold(ConfigEdit::report(), |edit, (key, value)| edit.set(key, value));
    edit.write(&dir.join("config.toml"))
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
pub fn ipc_peer(name: &str, config: &Path, run: &str, args: &[&str]) -> JsonPeer {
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
/// observation, 2 s episodes, 512 samples per iteration, 32-unit policy
/// and value networks, an evaluation every 2 iterations, no success
/// target: the run goes to its last iteration), with `overrides` (dotted
/// keys) replacing any of those or setting other keys. Returns its path.
pub fn tiny_training_config(dir: &Path, overrides: &[(&str, &str)]) -> PathBuf {
    let base: [(&str, &str); 15] = [
        ("observation.preset", "\"full\""),
        ("episode.time_limit_s", "2.0"),
        ("ppo.total_iterations", "10"),
        ("ppo.samples_per_iteration", "512"),
        ("ppo.minibatch_size", "128"),
        ("ppo.discount", "0.95"),
        ("ppo.step_size", "1e-3"),
        ("ppo.policy_network.hidden_sizes", "[32]"),
        ("ppo.policy_network.initial_log_std", "[-1.6, 0.0]"),
        ("ppo.value_network.hidden_sizes", "[32]"),
        ("training.eval_every_iterations", "2"),
        ("training.eval_episodes", "4"),
        ("training.final_eval_episodes", "6"),
        ("training.learner_gone_timeout_s", "30.0"),
        ("training.target_success_rate", "1.5"),
    ];
    let overridden = |key: &str| overrides.iter().any(|(o, _)| *o == key);
    let all: Vec<(&str, &str)> = base.iter().filter(|(k, _)| !overridden(k)).chain(overrides.iter()).copied().collect();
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
    pub fn spawn(name: &str, dir: &Path, command: &mut Command) -> Self {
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
    pub fn wait_for_stdout(&mut self, limit: Duration, what: &str, done: impl FnMut(&str) -> bool) {
        self.wait_for(limit, what, Self::stdout, done)
    }

    /// As [`wait_for_stdout`](Self::wait_for_stdout), on its stderr (its log).
    pub fn wait_for_stderr(&mut self, limit: Duration, what: &str, done: impl FnMut(&str) -> bool) {
        self.wait_for(limit, what, Self::stderr, done)
    }

    fn wait_for(
        &mut self,
        limit: Duration,
        what: &str,
        output: fn(&Self) -> String,
        mut done: impl FnMut(&str) -> bool,
    ) {
        let start = Instant::now();
        loop {
            if done(&output(self)) {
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
/// `/proc/PID/stat` (in clock ticks of `sysconf(_SC_CLK_TCK)` per second).
pub fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("the process's stat is readable");
    // The command name may hold spaces: fields count from after its ')'.
    let after = &stat[stat.rfind(')').expect("stat has the command in parentheses") + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    ticks as f64 / clock_ticks_per_s()
}

/// The kernel's clock ticks per second (`sysconf(_SC_CLK_TCK)`), the unit of `/proc/PID/stat`'s times.
pub fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf reads a system constant.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    assert!(ticks > 0, "sysconf(_SC_CLK_TCK) failed");
    ticks as f64
}

/// The start of the names of run `run`'s iceoryx2 files (in `/dev/shm`
/// and `/tmp/iceoryx2`), by the protocol's own rule
/// (`grasp_protocol::transport::namespace::run_prefix`).
pub fn run_file_prefix(config: &Path, run: &str) -> String {
    let config = Config::load(config).expect("the test config loads");
    run_prefix(&config.transport, &RunId::new(run).expect("a valid run id"))
}

/// The names of the files of run `run` in `/dev/shm`, as the protocol
/// lists them ([`RunFiles`]).
pub fn run_shm_files(config: &Path, run: &str) -> Vec<String> {
    let config = Config::load(config).expect("the test config loads");
    let files = RunFiles::of(&config.transport, &RunId::new(run).expect("a valid run id"));
    files.shared_memory.iter().filter_map(|p| Some(p.file_name()?.to_string_lossy().into_owned())).collect()
}

/// Panics if run `run` left files in `/dev/shm` (the last process of a run
/// to end removes iceoryx2's node-counter segment too).
pub fn assert_no_shared_memory(config: &Path, run: &str) {
    let left = run_shm_files(config, run);
    assert!(left.is_empty(), "shared memory of run {run} left behind: {left:?}");
}

/// `learner train --source ipc --progress json` of run `run` in `run_dir`
/// with `extra` arguments; output in `log_dir/<name>.{out,err}`.
pub fn start_learner(
    name: &str,
    log_dir: &Path,
    config: &Path,
    run: &str,
    run_dir: &Path,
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
pub fn start_actor(name: &str, log_dir: &Path, config: &Path, run: &str, id: u32) -> LoggedProcess {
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

/// Lines of `run_dir`'s `metrics.jsonl`: the complete iterations recorded so far.
pub fn recorded_iterations(run_dir: &Path) -> u64 {
    std::fs::read_to_string(RunDir::new(&run_dir).metrics()).map_or(0, |t| t.lines().count() as u64)
}

/// `learner verify-run` on `run_dir`: its `key value` lines, or a panic with its message.
pub fn verify_run(config: &Path, run_dir: &Path) -> std::collections::BTreeMap<String, String> {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: configs were edited by bare key name, so `hidden_sizes`
    /// changed whichever section came first (the policy network) and a key
    /// of two sections depended on the file's order.
    #[test]
    fn regression_config_edits_name_one_dotted_key_and_a_bare_or_unknown_key_fails() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_test_config(dir.path(), &[("ppo.value_network.hidden_sizes", "[7, 3]")]);
        let config = Config::load(&path).unwrap();
        assert_eq!(config.ppo.value_network.hidden_sizes, [7, 3]);
        assert_eq!(config.ppo.policy_network.hidden_sizes, [5], "the policy network keeps report.toml's");
        let config = Config::load(&tiny_training_config(dir.path(), &[])).unwrap();
        assert_eq!(config.ppo.policy_network.hidden_sizes, [32], "the tiny config shrinks both networks");
        assert_eq!(config.ppo.value_network.hidden_sizes, [32], "the tiny config shrinks both networks");
        for key in ["hidden_sizes", "ppo.no_such_key", "no_section.key"] {
            let failed = std::panic::catch_unwind(|| ConfigEdit::report().set(key, "1"));
            assert!(failed.is_err(), "`{key}` is not a key of report.toml: setting it must fail");
        }
    }
}
