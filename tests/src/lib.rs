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
