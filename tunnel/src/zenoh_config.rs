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
