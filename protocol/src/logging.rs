//! The one tracing set-up every grasp binary uses.
//!
//! - The filter comes from `RUST_LOG` (`info` when unset), e.g.
//!   `RUST_LOG=grasp_actor=debug,info`.
//! - `--log-format text` (the default) is human-readable, coloured on a terminal;
//!   `--log-format json` writes one JSON object per line, for journald and log shippers.
//! - Logs go to standard error, so standard output stays free for results.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines, coloured when standard error is a terminal.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

/// The logging flags every binary accepts.
#[derive(Debug, Clone, clap::Args)]
pub struct LogArgs {
    /// Log line format: `text` for people, `json` for journald.
    #[arg(long, value_enum, default_value_t = LogFormat::Text, global = true)]
    pub log_format: LogFormat,
}

/// Installs the global subscriber. Call once, first thing in `main`.
/// A second call does nothing (tests may call it more than once).
pub fn init(format: LogFormat) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr);
    let result = match format {
        LogFormat::Text => builder.with_ansi(std::io::stderr().is_terminal()).try_init(),
        LogFormat::Json => builder.json().flatten_event(true).with_current_span(false).try_init(),
    };
    // An earlier subscriber stays in place; that is what a second call means.
    drop(result);
}
