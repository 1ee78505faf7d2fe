//! `[tunnel]`: the cross-host carrier (`grasp-tunnel`, one process per
//! host), which bridges a run's iceoryx2 services over zenoh, and how the
//! learner treats actors it hears of only through it.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, int_in_range, join, Validate};

/// zenoh link protocols a tunnel may listen on or connect over.
pub const TUNNEL_PROTOCOLS: [&str; 3] = ["tcp", "tls", "quic"];

/// Cross-host settings. The learner and actors read only
/// `remote_actor_timeout_s`; the rest is `grasp-tunnel`'s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TunnelConfig {
    /// zenoh endpoints (`tcp/127.0.0.1:7447`) a tunnel listens on when it is
    /// given neither `--listen` nor `--connect`: loopback in the presets, so
    /// nothing is reachable from another machine unless asked for.
    pub listen: Vec<String>,
    /// How often the tunnel does its housekeeping (ms): looks for new
    /// services, checks its link, and moves across anything no wake-up
    /// announced. Samples and events do not wait for it: a local send's
    /// notification or an arrival from zenoh wakes the tunnel at once.
    pub poll_period_ms: u64,
    /// An actor the learner hears of only through a tunnel (not in this
    /// host's iceoryx2 node list) counts as alive for this long after its
    /// last batch (s); then its owed share goes to the actors alive.
    pub remote_actor_timeout_s: f64,
}

impl Validate for TunnelConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        if self.listen.is_empty() {
            return Err(InvalidValue::new(join(p, "listen"), &self.listen, "must name at least one endpoint"));
        }
        for endpoint in &self.listen {
            check_endpoint(endpoint).map_err(|message| InvalidValue::new(join(p, "listen"), endpoint, message))?;
        }
        int_in_range(p, "poll_period_ms", self.poll_period_ms, 1, 600_000)?;
        in_range(p, "remote_actor_timeout_s", self.remote_actor_timeout_s, 0.1, 3600.0)?;
        Ok(())
    }
}

/// Checks a zenoh endpoint `PROTOCOL/HOST:PORT` (PROTOCOL one of
/// [`TUNNEL_PROTOCOLS`], PORT 1–65535; HOST a name, an IPv4 address or a
/// bracketed IPv6 one); the message says what is wrong.
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let expected = "must be PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447";
    let Some((protocol, address)) = endpoint.split_once('/') else {
        return Err(expected.into());
    };
    if !TUNNEL_PROTOCOLS.contains(&protocol) {
        return Err(format!("{expected}; PROTOCOL one of {}", TUNNEL_PROTOCOLS.join(", ")));
    }
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(expected.into());
    };
    let host_ok = if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
        v6.parse::<std::net::Ipv6Addr>().is_ok()
    } else {
        !host.is_empty() && host.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'-')
    };
    if !host_ok {
        return Err(format!("{expected}; {host:?} is not a host name or address"));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => Ok(()),
        _ => Err(format!("{expected}; {port:?} is not a port in 1-65535")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        for good in ["tcp/127.0.0.1:7447", "tls/grasp-a.example:7447", "quic/[::1]:1", "tcp/0.0.0.0:7447"] {
            assert_eq!(check_endpoint(good), Ok(()), "{good}");
        }
        for bad in ["127.0.0.1:7447", "udp/127.0.0.1:7447", "tcp/127.0.0.1", "tcp/:7447", "tcp/a b:1", "tcp/h:0"] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
    }
}
