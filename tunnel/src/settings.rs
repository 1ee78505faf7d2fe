//! The tunnel's settings: the command line (raw flags) turned into checked
//! [`Settings`] with the run's config, so every later step works on values
//! that hold together.

use std::path::PathBuf;
use std::time::Duration;

use grasp_protocol::config::{check_endpoint, Config};
use grasp_protocol::transport::RunId;

use crate::error::SettingsError;

/// `grasp-tunnel`'s flags.
#[derive(Debug, clap::Args)]
pub struct TunnelArgs {
    /// The run's config file (the same one the learner and actors read).
    #[arg(long)]
    pub config: PathBuf,
    /// The run id (the same one the learner and actors were given).
    #[arg(long)]
    pub run_id: String,
    /// `KEY=VALUE` (repeatable): replaces the config's value at the dotted
    /// KEY by the TOML VALUE, as the learner's and actors' `--set` (they
    /// must agree: the services' limits come from the config).
    #[arg(long, value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A zenoh endpoint to listen on (`tcp/10.0.0.1:7447`); repeatable.
    /// Without --listen and --connect: `tunnel.listen` of the config
    /// (loopback in the presets).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A zenoh endpoint of another host's tunnel to connect to; repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// How often the tunnel does its housekeeping (ms): discovery, the
    /// link's status, and a move of anything no wake-up announced; replaces
    /// `tunnel.poll_period_ms`. Samples and events cross on their wake-ups.
    #[arg(long, value_name = "MS")]
    pub poll_period_ms: Option<u64>,
    /// Once the tunnel runs (its zenoh session listens and its services are
    /// named), this file is written (atomically) with one JSON line: its
    /// pid, listen and connect endpoints. For scripts that wait for it.
    #[arg(long, value_name = "FILE")]
    pub ready_file: Option<PathBuf>,
    /// PEM file of the certificate authority both hosts' certificates are
    /// signed by; with --tls-cert and --tls-key every endpoint must be `tls/…`.
    #[arg(long, value_name = "FILE", requires_all = ["tls_cert", "tls_key"])]
    pub tls_root_ca: Option<PathBuf>,
    /// PEM file of this host's certificate (shown to the other side, which
    /// checks it against the CA and the endpoint's name or address).
    #[arg(long, value_name = "FILE", requires_all = ["tls_root_ca", "tls_key"])]
    pub tls_cert: Option<PathBuf>,
    /// PEM file of this host's private key.
    #[arg(long, value_name = "FILE", requires_all = ["tls_root_ca", "tls_cert"])]
    pub tls_key: Option<PathBuf>,
}

/// Certificates for zenoh's TLS links (mutual: each side shows its own).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// The certificate authority.
    pub root_ca: PathBuf,
    /// This host's certificate.
    pub cert: PathBuf,
    /// This host's private key.
    pub key: PathBuf,
}

/// Checked settings of one tunnel process.
#[derive(Debug)]
pub struct Settings {
    /// The run's config.
    pub config: Config,
    /// The run.
    pub run: RunId,
    /// Endpoints to listen on (none on a host that only connects).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// The housekeeping period.
    pub poll_period: Duration,
    /// Where to say that the tunnel runs.
    pub ready_file: Option<PathBuf>,
    /// TLS certificates, if the links are TLS.
    pub tls: Option<TlsFiles>,
}

impl Settings {
    /// Loads the config and checks the flags against it.
    pub fn from_args(args: TunnelArgs) -> Result<Self, SettingsError> {
        let config = Config::load(&args.config)?
            .with_overrides(&grasp_protocol::config::Overrides { set: args.set, ..Default::default() })?;
        let run = RunId::new(&args.run_id)?;
        let (listen, connect) = if args.listen.is_empty() && args.connect.is_empty() {
            (config.tunnel.listen.clone(), Vec::new())
        } else {
            (args.listen, args.connect)
        };
        for (flag, endpoint) in listen.iter().map(|e| ("--listen", e)).chain(connect.iter().map(|e| ("--connect", e))) {
            check_endpoint(endpoint).map_err(|message| SettingsError::Endpoint {
                flag,
                endpoint: endpoint.clone(),
                message,
            })?;
        }
        let poll_ms = args.poll_period_ms.unwrap_or(config.tunnel.poll_period_ms);
        if !(1..=600_000).contains(&poll_ms) {
            return Err(SettingsError::PollPeriod { ms: poll_ms });
        }
        let tls = match (args.tls_root_ca, args.tls_cert, args.tls_key) {
            (Some(root_ca), Some(cert), Some(key)) => Some(TlsFiles { root_ca, cert, key }),
            _ => None,
        };
        if let Some(files) = &tls {
            for path in [&files.root_ca, &files.cert, &files.key] {
                if !path.is_file() {
                    return Err(SettingsError::TlsFile { path: path.clone() });
                }
            }
            if let Some(plain) = listen.iter().chain(&connect).find(|e| !e.starts_with("tls/")) {
                return Err(SettingsError::PlainWithTls { endpoint: plain.clone() });
            }
        } else if let Some(tls_endpoint) = listen.iter().chain(&connect).find(|e| e.starts_with("tls/")) {
            return Err(SettingsError::TlsWithoutCertificates { endpoint: tls_endpoint.clone() });
        }
        Ok(Self {
            config,
            run,
            listen,
            connect,
            poll_period: Duration::from_millis(poll_ms),
            tls,
            ready_file: args.ready_file,
        })
    }

    /// The zenoh namespace of this run: every key the tunnel uses lives
    /// under it, so runs (and builds with other protocols) never meet.
    pub fn namespace(&self) -> String {
        let fingerprint = grasp_protocol::transport::protocol_fingerprint(self.config.observation.preset);
        format!("grasp/{}/{fingerprint:016x}", self.run)
    }
}
