//! The zenoh session's config: a peer that listens only where it is told,
//! finds peers only through `--connect` (no multicast or gossip scouting),
//! keeps its keys under the run's namespace, and uses TLS when given
//! certificates.

use crate::error::ZenohConfigError;
use crate::settings::Settings;

/// zenoh's config for `settings`.
pub fn zenoh_config(settings: &Settings) -> Result<zenoh::Config, ZenohConfigError> {
    let mut config = zenoh::Config::default();
    let mut set = |key: &'static str, value: String| {
        config.insert_json5(key, &value).map_err(|cause| ZenohConfigError { key, value, cause: cause.to_string() })
    };
    set("mode", json(&"peer"))?;
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/enabled", "false".into())?;
    // zenoh's own default listens on every interface: only the endpoints given.
    set("listen/endpoints", json(&settings.listen))?;
    set("connect/endpoints", json(&settings.connect))?;
    // Open at once and keep trying in the background (zenoh's retry, from
    // 1 s to 4 s apart): the other host's tunnel may start later, or be
    // restarted. (A connect timeout of 0 would mean one try, no retry.)
    set("connect/timeout_ms", "-1".into())?;
    set("connect/exit_on_failure", "false".into())?;
    set("namespace", json(&settings.namespace()))?;
    if let Some(tls) = &settings.tls {
        let path = |p: &std::path::Path| json(&p.display().to_string());
        set("transport/link/tls/root_ca_certificate", path(&tls.root_ca))?;
        set("transport/link/tls/listen_certificate", path(&tls.cert))?;
        set("transport/link/tls/listen_private_key", path(&tls.key))?;
        set("transport/link/tls/connect_certificate", path(&tls.cert))?;
        set("transport/link/tls/connect_private_key", path(&tls.key))?;
        set("transport/link/tls/enable_mtls", "true".into())?;
    }
    Ok(config)
}

/// `value` as JSON text, for zenoh's `insert_json5`.
fn json<T: serde::Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_string(value).expect("strings and lists of strings serialise")
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use clap::Parser;

    use super::*;
    use crate::settings::TunnelArgs;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        tunnel: TunnelArgs,
    }

    fn settings(flags: &[&str]) -> Settings {
        let config = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/fast.toml");
        let config = config.display().to_string();
        let args = [&["grasp-tunnel", "--config", &config, "--run-id", "r1"], flags].concat();
        Settings::from_args(Cli::parse_from(args).tunnel).unwrap()
    }

    fn get(config: &zenoh::Config, key: &str) -> serde_json::Value {
        serde_json::from_str(&config.get_json(key).unwrap()).unwrap()
    }

    /// Without flags the tunnel listens on the config's loopback endpoint
    /// only, connects nowhere, and finds no peer by scouting.
    #[test]
    fn by_default_it_listens_on_loopback_only_and_does_not_scout() {
        let settings = settings(&[]);
        assert!(settings.config.tunnel.listen.iter().all(|e| e.starts_with("tcp/127.0.0.1:")), "{settings:?}");
        let config = zenoh_config(&settings).unwrap();
        assert_eq!(get(&config, "listen/endpoints"), serde_json::json!(settings.config.tunnel.listen));
        assert_eq!(get(&config, "connect/endpoints"), serde_json::json!([]));
        assert_eq!(get(&config, "scouting/multicast/enabled"), serde_json::json!(false));
        assert_eq!(get(&config, "scouting/gossip/enabled"), serde_json::json!(false));
        assert_eq!(get(&config, "mode"), serde_json::json!("peer"));
    }

    /// A host that only connects listens nowhere; keys live under the run's
    /// namespace, which names the run and the protocol fingerprint.
    #[test]
    fn a_connecting_host_listens_nowhere_and_keys_are_the_runs() {
        let settings = settings(&["--connect", "tcp/10.0.0.1:7447"]);
        let config = zenoh_config(&settings).unwrap();
        assert_eq!(get(&config, "listen/endpoints"), serde_json::json!([]));
        assert_eq!(get(&config, "connect/endpoints"), serde_json::json!(["tcp/10.0.0.1:7447"]));
        let namespace = get(&config, "namespace");
        let fingerprint = grasp_protocol::transport::protocol_fingerprint(settings.config.observation.preset);
        assert_eq!(namespace, serde_json::json!(format!("grasp/r1/{fingerprint:016x}")));
    }
}
