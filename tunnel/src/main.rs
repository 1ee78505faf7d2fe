//! `grasp-tunnel`: one per host, it carries a run's iceoryx2 services
//! (batches, weights, control, evaluation results, renders and their
//! wake-ups) to and from the other hosts' tunnels over zenoh, with
//! iceoryx2's own tunnel (`iceoryx2-services-tunnel`, zenoh backend).
//! Samples are copied across hosts (no zero-copy between machines).
//!
//! ```text
//! # host A (learner, some actors): listen on its address
//! grasp-tunnel --config assets/config/fast.toml --run-id r1 --listen tcp/10.0.0.1:7447
//! # host B (actors only): connect to A
//! grasp-tunnel --config assets/config/fast.toml --run-id r1 --connect tcp/10.0.0.1:7447
//! ```
//!
//! Samples and events cross as soon as they are sent: the tunnel sleeps
//! until a local process's notification or an arrival from zenoh wakes it
//! (see `bridge.rs`); every `tunnel.poll_period_ms` it also keeps house.
//!
//! Logs (`--log-format json`) carry a stable `event` field where scripts or
//! operators act on them: `started`, `link` (with `link` = `no_peer`,
//! `no_shared_namespace` or `connected`) and `link_refused` (with `cause`,
//! e.g. `tls_peer_certificate`). At its end the tunnel prints its report on
//! standard output, one JSON line (what the link got to, its wake-ups).
//!
//! Exit status: 0 after SIGINT/SIGTERM, 2 for bad flags or config, 1 when
//! the tunnel cannot start.

mod backend;
mod bridge;
mod error;
mod link;
mod probe;
mod relays;
mod settings;
mod wake;
mod watch;
mod zenoh_config;

use std::process::ExitCode;

use clap::Parser;
use grasp_protocol::logging::{self, LogArgs};
use grasp_protocol::process::{ExitWithParentError, ProcessArgs};

use crate::bridge::Bridge;
use crate::error::ReadyFileError;
use crate::settings::{Settings, TunnelArgs};

/// Carries a grasp run's services between hosts over zenoh.
#[derive(Debug, Parser)]
#[command(name = "grasp-tunnel", version)]
struct Cli {
    #[command(flatten)]
    log: LogArgs,
    #[command(flatten)]
    process: ProcessArgs,
    #[command(flatten)]
    tunnel: TunnelArgs,
    /// Print the end-of-run report as `key value` lines (strings bare, a
    /// missing value as `none`) for scripts, instead of one JSON line.
    #[arg(long)]
    report_lines: bool,
}

fn main() -> ExitCode {
    grasp_protocol::process::restrict_new_files_to_owner();
    let cli = Cli::parse();
    logging::init(cli.log.log_format);
    if let Err(e) = cli.process.apply() {
        eprintln!("grasp-tunnel: {e}");
        return ExitCode::from(if matches!(e, ExitWithParentError::ParentGone) { 0 } else { 2 });
    }
    let settings = match Settings::from_args(cli.tunnel) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("grasp-tunnel: error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&settings, cli.report_lines) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("grasp-tunnel: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(settings: &Settings, report_lines: bool) -> anyhow::Result<()> {
    let mut bridge = Bridge::start(settings)?;
    if let Some(path) = &settings.ready_file {
        write_ready_file(path, settings)?;
    }
    let report = bridge.run()?;
    drop(bridge);
    let value = serde_json::to_value(&report)?;
    if !report_lines {
        println!("{value}");
        return Ok(());
    }
    for (key, v) in value.as_object().expect("a struct serialises to an object") {
        match v {
            serde_json::Value::Null => println!("{key} none"),
            serde_json::Value::String(s) => println!("{key} {s}"),
            other => println!("{key} {other}"),
        }
    }
    Ok(())
}

/// `--ready-file`: written to a temporary file beside it, then renamed.
fn write_ready_file(path: &std::path::Path, settings: &Settings) -> Result<(), ReadyFileError> {
    let line = serde_json::json!({
        "pid": std::process::id(),
        "listen": settings.listen,
        "connect": settings.connect,
    });
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".tmp");
    std::fs::write(&temporary, format!("{line}\n"))
        .and_then(|()| std::fs::rename(&temporary, path))
        .map_err(|cause| ReadyFileError { path: path.to_owned(), cause })
}
