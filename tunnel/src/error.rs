//! What can go wrong in the tunnel, one enum per step.

use std::path::PathBuf;

use grasp_protocol::config::ConfigLoadError;
use grasp_protocol::transport::{NodeOpenError, RunIdError, ServiceOpenError};

/// The flags or the config are wrong (exit status 2).
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// The config file did not load.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// A `--set KEY=VALUE` is refused by the config's rules.
    #[error(transparent)]
    Setting(#[from] grasp_protocol::config::OverrideError),
    /// `--run-id` is not a valid run id.
    #[error("--run-id: {0}")]
    RunId(#[from] RunIdError),
    /// A `--listen` or `--connect` endpoint is malformed.
    #[error("{flag} {endpoint}: {message}")]
    Endpoint {
        /// The flag.
        flag: &'static str,
        /// The endpoint given.
        endpoint: String,
        /// What is wrong with it.
        message: String,
    },
    /// `--poll-period-ms` is out of range.
    #[error("--poll-period-ms {ms}: must be an integer in [1, 600000]")]
    PollPeriod {
        /// The value given.
        ms: u64,
    },
    /// A TLS file does not exist.
    #[error("{path}: no such file (a TLS certificate or key)", path = .path.display())]
    TlsFile {
        /// The file.
        path: PathBuf,
    },
    /// TLS certificates were given with a plain endpoint.
    #[error("{endpoint}: with TLS certificates every endpoint must be tls/HOST:PORT")]
    PlainWithTls {
        /// The endpoint.
        endpoint: String,
    },
    /// A `tls/` endpoint without certificates.
    #[error("{endpoint}: a tls/ endpoint needs --tls-root-ca, --tls-cert and --tls-key")]
    TlsWithoutCertificates {
        /// The endpoint.
        endpoint: String,
    },
}

/// A zenoh config key was refused.
#[derive(Debug, thiserror::Error)]
#[error("zenoh config {key} = {value}: {cause}")]
pub struct ZenohConfigError {
    /// The key.
    pub key: &'static str,
    /// The value.
    pub value: String,
    /// zenoh's reason.
    pub cause: String,
}

/// Starting the tunnel failed.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The tunnel's node of the run could not be opened.
    #[error(transparent)]
    Node(#[from] NodeOpenError),
    /// The run's services could not be opened with the run's attributes
    /// (a process with another protocol made them, for instance).
    #[error("run {run}: {source}")]
    Services {
        /// The run.
        run: String,
        /// What went wrong.
        #[source]
        source: ServiceOpenError,
    },
    /// The tunnel's own discovery service (which names the run's services
    /// to iceoryx2's tunnel) could not be made.
    #[error("run {run}: the tunnel's discovery service: {cause}")]
    Discovery {
        /// The run.
        run: String,
        /// What went wrong.
        cause: String,
    },
    /// A wake-up of the bridge (a listener on one of the run's event
    /// services, or the socket pair zenoh's callbacks write to) could not
    /// be made.
    #[error("the tunnel's wake-up on {service}: {cause}")]
    Wakeup {
        /// The event service, or `zenoh`.
        service: &'static str,
        /// What went wrong.
        cause: String,
    },
    /// A run service was not listed by iceoryx2 after it was opened.
    #[error("run {run}: service {service} is not listed by iceoryx2")]
    Unlisted {
        /// The run.
        run: String,
        /// The service.
        service: &'static str,
    },
    /// zenoh's config was refused.
    #[error(transparent)]
    ZenohConfig(#[from] ZenohConfigError),
    /// iceoryx2's tunnel (with the zenoh session) could not be created:
    /// an endpoint that cannot be listened on, a bad certificate.
    #[error("cannot create the tunnel ({cause}); zenoh's reason is logged above (an endpoint that cannot be bound, an unreadable certificate)")]
    Tunnel {
        /// iceoryx2's reason.
        cause: iceoryx2_services_tunnel::CreationError,
    },
}

/// The bridge's loop could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The WaitSet could not be made.
    #[error("cannot create the tunnel's WaitSet: {0}")]
    WaitSet(String),
    /// A wake-up could not be attached to the WaitSet.
    #[error("cannot attach the wake-up on {what} to the tunnel's WaitSet: {cause}")]
    Attach {
        /// The event service, or `zenoh`.
        what: &'static str,
        /// What went wrong.
        cause: String,
    },
}

/// The readiness file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("--ready-file {path}: {cause}", path = .path.display())]
pub struct ReadyFileError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub cause: std::io::Error,
}
