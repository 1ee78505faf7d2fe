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
//! Exit status: 0 after SIGINT/SIGTERM, 2 for bad flags or config, 1 when
//! the tunnel cannot start.

mod bridge;
mod error;
mod settings;
mod zenoh_config;

use std::process::ExitCode;

use clap::Parser;
use grasp_protocol::logging::{self, LogArgs};
use grasp_protocol::process::{ExitWithParentError, ProcessArgs};

use crate::bridge::Bridge;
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
    match run(&settings) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("grasp-tunnel: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(settings: &Settings) -> anyhow::Result<()> {
    let mut bridge = Bridge::start(settings)?;
    bridge.run(settings.poll_period);
    Ok(())
}
