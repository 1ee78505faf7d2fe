//! Why a link to another host's tunnel does not come up. zenoh retries a
//! `--connect` endpoint in the background and only logs why each try
//! failed, in its own words; when no peer is connected, the bridge asks
//! here instead: one TCP connection to the endpoint and, for a `tls/` one,
//! one TLS handshake with this host's certificates, whose typed failure
//! (rustls's) becomes a [`Refusal`] with a stable cause name.

use std::io::{ErrorKind, Read};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::time::Duration;

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer, ServerName};

use crate::settings::TlsFiles;

/// How long a probe's connection and handshake may take.
pub const PROBE_TIMEOUT: Duration = Duration::from_secs(2);

/// Why the endpoint refused the link.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Refusal {
    /// The endpoint probed.
    pub endpoint: String,
    /// The cause's stable name ([`Cause::name`]).
    pub cause: &'static str,
    /// The underlying error, for people.
    pub detail: String,
    /// How far the probe got ([`Cause::depth`]): a later probe that gets
    /// less far (the other host has gone meanwhile) does not hide this one.
    #[serde(skip)]
    pub depth: u8,
}

/// The causes a probe tells apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// The address does not resolve.
    Unresolved,
    /// Nothing listens there (connection refused).
    TcpRefused,
    /// No answer in time (a cut link, a firewall that drops).
    TcpTimeout,
    /// Another TCP failure (no route, reset).
    Tcp,
    /// The other host's certificate failed this host's checks (another CA,
    /// a name or address it is not for, expired).
    TlsPeerCertificate,
    /// The other host refused this host's certificate (a TLS alert).
    TlsRefusedByPeer,
    /// Another TLS failure (no common version or cipher suite, a broken
    /// handshake).
    TlsHandshake,
    /// This host's own certificate files do not load.
    TlsOwnFiles,
}

impl Cause {
    /// How far a probe got before this refusal: 0 not even an address, 1 no
    /// TCP connection, 2 a TCP connection and no TLS session (this host's
    /// own files, which fail before any connection, count as 2: they are
    /// the cause to fix whatever else happens).
    pub fn depth(self) -> u8 {
        match self {
            Self::Unresolved => 0,
            Self::TcpRefused | Self::TcpTimeout | Self::Tcp => 1,
            Self::TlsPeerCertificate | Self::TlsRefusedByPeer | Self::TlsHandshake | Self::TlsOwnFiles => 2,
        }
    }

    /// The name in logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unresolved => "unresolved",
            Self::TcpRefused => "tcp_refused",
            Self::TcpTimeout => "tcp_timeout",
            Self::Tcp => "tcp",
            Self::TlsPeerCertificate => "tls_peer_certificate",
            Self::TlsRefusedByPeer => "tls_refused_by_peer",
            Self::TlsHandshake => "tls_handshake",
            Self::TlsOwnFiles => "tls_own_files",
        }
    }
}

/// Probes `endpoint` (`tcp/HOST:PORT` or `tls/HOST:PORT`; other protocols
/// are not probed): `None` if a TCP connection (and the TLS handshake)
/// succeeds, else why not.
pub fn probe(endpoint: &str, tls: Option<&TlsFiles>) -> Option<Refusal> {
    let refusal = |cause: Cause, detail: String| {
        Some(Refusal { endpoint: endpoint.to_owned(), cause: cause.name(), detail, depth: cause.depth() })
    };
    let (protocol, address) = endpoint.split_once('/')?;
    if protocol != "tcp" && protocol != "tls" {
        return None;
    }
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let addr: SocketAddr = match address.to_socket_addrs().map(|mut a| a.next()) {
        Ok(Some(a)) => a,
        Ok(None) => return refusal(Cause::Unresolved, format!("{address} has no address")),
        Err(e) => return refusal(Cause::Unresolved, e.to_string()),
    };
    let mut stream = match TcpStream::connect_timeout(&addr, PROBE_TIMEOUT) {
        Ok(s) => s,
        Err(e) => {
            let cause = match e.kind() {
                ErrorKind::ConnectionRefused => Cause::TcpRefused,
                ErrorKind::TimedOut | ErrorKind::WouldBlock => Cause::TcpTimeout,
                _ => Cause::Tcp,
            };
            return refusal(cause, e.to_string());
        }
    };
    let (Some(files), "tls") = (tls, protocol) else { return None };
    let _ = stream.set_read_timeout(Some(PROBE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(PROBE_TIMEOUT));
    let host = host.trim_start_matches('[').trim_end_matches(']').to_owned();
    match handshake(&mut stream, host, files) {
        Ok(()) => None,
        Err((cause, detail)) => refusal(cause, detail),
    }
}

/// A TLS handshake as zenoh's TLS link makes it (this host's CA, its
/// certificate shown to the other side), then a short read: a server that
/// refuses the client's certificate says so with an alert right after.
fn handshake(stream: &mut TcpStream, host: String, files: &TlsFiles) -> Result<(), (Cause, String)> {
    let own = |e: String| (Cause::TlsOwnFiles, e);
    let mut roots = rustls::RootCertStore::empty();
    for cert in
        CertificateDer::pem_file_iter(&files.root_ca).map_err(|e| own(format!("{}: {e}", files.root_ca.display())))?
    {
        let cert = cert.map_err(|e| own(format!("{}: {e}", files.root_ca.display())))?;
        roots.add(cert).map_err(|e| own(format!("{}: {e}", files.root_ca.display())))?;
    }
    let chain = CertificateDer::pem_file_iter(&files.cert)
        .and_then(|certs| certs.collect::<Result<Vec<_>, _>>())
        .map_err(|e| own(format!("{}: {e}", files.cert.display())))?;
    let key = PrivateKeyDer::from_pem_file(&files.key).map_err(|e| own(format!("{}: {e}", files.key.display())))?;
    // The provider zenoh's TLS links use (ring), so the probe's handshake is
    // the one zenoh makes.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| own(e.to_string()))?
        .with_root_certificates(roots)
        .with_client_auth_cert(chain, key)
        .map_err(|e| own(e.to_string()))?;
    let name = ServerName::try_from(host.clone()).map_err(|e| (Cause::TlsHandshake, format!("{host}: {e}")))?;
    let connection = rustls::ClientConnection::new(Arc::new(config), name).map_err(|e| classify(&e))?;
    let mut tls = rustls::StreamOwned::new(connection, stream.try_clone().map_err(|e| (Cause::Tcp, e.to_string()))?);
    while tls.conn.is_handshaking() {
        tls.conn.complete_io(&mut tls.sock).map_err(|e| classify_io(&e))?;
    }
    let _ = tls.sock.set_read_timeout(Some(Duration::from_millis(300)));
    let mut byte = [0u8; 1];
    match tls.read(&mut byte) {
        Err(e) if !matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => Err(classify_io(&e)),
        _ => Ok(()),
    }
}

fn classify_io(e: &std::io::Error) -> (Cause, String) {
    match e.get_ref().and_then(|inner| inner.downcast_ref::<rustls::Error>()) {
        Some(tls) => classify(tls),
        None if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => (Cause::TcpTimeout, e.to_string()),
        None => (Cause::TlsHandshake, e.to_string()),
    }
}

fn classify(e: &rustls::Error) -> (Cause, String) {
    let cause = match e {
        rustls::Error::InvalidCertificate(_) => Cause::TlsPeerCertificate,
        rustls::Error::AlertReceived(_) => Cause::TlsRefusedByPeer,
        _ => Cause::TlsHandshake,
    };
    (cause, e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_port_nobody_listens_on_is_refused_and_other_protocols_are_not_probed() {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        // The listener is dropped: nothing listens there now.
        let refusal = probe(&format!("tcp/127.0.0.1:{port}"), None).expect("refused");
        assert_eq!(refusal.cause, "tcp_refused", "{refusal:?}");
        assert_eq!(probe("quic/127.0.0.1:1", None), None);
    }

    #[test]
    fn a_listening_tcp_port_is_not_a_refusal() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let endpoint = format!("tcp/{}", listener.local_addr().unwrap());
        assert_eq!(probe(&endpoint, None), None);
    }

    #[test]
    fn rustls_errors_get_their_cause() {
        let cert = rustls::Error::InvalidCertificate(rustls::CertificateError::UnknownIssuer);
        assert_eq!(classify(&cert).0, Cause::TlsPeerCertificate);
        let alert = rustls::Error::AlertReceived(rustls::AlertDescription::UnknownCA);
        assert_eq!(classify(&alert).0, Cause::TlsRefusedByPeer);
        assert_eq!(classify(&rustls::Error::HandshakeNotComplete).0, Cause::TlsHandshake);
    }
}
