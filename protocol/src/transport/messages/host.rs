//! The name of the host an actor runs on, as batches carry it: a fixed
//! [`HOST_NAME_BYTES`]-byte field of the `#[repr(C)]` layout, NUL-padded,
//! checked on arrival like every other field.

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Bytes of a host name field (Linux's `HOST_NAME_MAX` is 64).
pub const HOST_NAME_BYTES: usize = 64;

/// A host name: 1 to [`HOST_NAME_BYTES`] ASCII letters, digits, `-`, `.`
/// or `_`, then NUL bytes to the end of the field.
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("grasp::HostName")]
#[repr(C)]
pub struct HostName([u8; HOST_NAME_BYTES]);

/// A host name that breaks the rules of [`HostName`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("host name {shown}: {reason}")]
pub struct HostNameError {
    /// The bytes, shown escaped.
    pub shown: String,
    /// What is wrong.
    pub reason: &'static str,
}

impl HostName {
    /// Checks `name`.
    pub fn new(name: &str) -> Result<Self, HostNameError> {
        if name.len() > HOST_NAME_BYTES {
            return Err(HostNameError { shown: format!("{name:?}"), reason: "longer than 64 bytes" });
        }
        let mut bytes = [0; HOST_NAME_BYTES];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        Self::from_bytes(bytes)
    }

    /// This machine's host name (`gethostname`), checked.
    pub fn this_host() -> Result<Self, HostNameError> {
        let mut buffer = [0u8; HOST_NAME_BYTES + 1];
        // SAFETY: the buffer is valid for its length; gethostname writes at most that.
        let status = unsafe { libc::gethostname(buffer.as_mut_ptr().cast(), buffer.len()) };
        let end = buffer.iter().position(|b| *b == 0).unwrap_or(buffer.len());
        if status != 0 || end > HOST_NAME_BYTES {
            return Err(HostNameError { shown: "(gethostname)".into(), reason: "cannot be read or is too long" });
        }
        let mut bytes = [0; HOST_NAME_BYTES];
        bytes[..end].copy_from_slice(&buffer[..end]);
        Self::from_bytes(bytes)
    }

    /// Checks a received field.
    pub fn from_bytes(bytes: [u8; HOST_NAME_BYTES]) -> Result<Self, HostNameError> {
        let len = bytes.iter().position(|b| *b == 0).unwrap_or(HOST_NAME_BYTES);
        let shown = || bytes[..len].escape_ascii().to_string();
        if len == 0 {
            return Err(HostNameError { shown: "\"\"".into(), reason: "is empty" });
        }
        if !bytes[..len].iter().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_')) {
            return Err(HostNameError {
                shown: shown(),
                reason: "has bytes other than letters, digits, '-', '.', '_'",
            });
        }
        if bytes[len..].iter().any(|b| *b != 0) {
            return Err(HostNameError { shown: shown(), reason: "has bytes after its end (not NUL-padded)" });
        }
        Ok(Self(bytes))
    }

    /// The field's bytes.
    pub fn bytes(&self) -> &[u8; HOST_NAME_BYTES] {
        &self.0
    }

    /// The name. A `HostName` made by [`HostName::new`] or
    /// [`HostName::from_bytes`] is valid; a received field is checked first
    /// ([`crate::transport::validate`]), so unchecked bytes show as `?`.
    pub fn as_str(&self) -> &str {
        let len = self.0.iter().position(|b| *b == 0).unwrap_or(HOST_NAME_BYTES);
        core::str::from_utf8(&self.0[..len]).unwrap_or("?")
    }
}

impl Default for HostName {
    /// All zeros: no host (invalid on the wire; a header under construction).
    fn default() -> Self {
        Self([0; HOST_NAME_BYTES])
    }
}

impl fmt::Debug for HostName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "HostName({:?})", self.0.escape_ascii().to_string().trim_end_matches("\\x00"))
    }
}

impl fmt::Display for HostName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for HostName {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_bytes(&self.0)
    }
}

impl<'de> Deserialize<'de> for HostName {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let bytes: Vec<u8> = serde::de::Deserialize::deserialize(deserializer)?;
        let bytes: [u8; HOST_NAME_BYTES] =
            bytes.try_into().map_err(|_| serde::de::Error::custom("a host name field has 64 bytes"))?;
        // Raw, like every other field: checked where it is received.
        Ok(Self(bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_names_round_trip() {
        for name in ["a", "host-b", "node7.cluster.example", "x_y", &"h".repeat(64)] {
            let host = HostName::new(name).unwrap();
            assert_eq!(host.as_str(), name);
            assert_eq!(HostName::from_bytes(*host.bytes()).unwrap(), host);
        }
    }

    /// Regression guard for the wire field: every bad byte pattern is refused
    /// with its reason, none is shown as a name.
    #[test]
    fn bad_bytes_are_refused() {
        let mut cases: Vec<([u8; HOST_NAME_BYTES], &str)> = Vec::new();
        cases.push(([0; HOST_NAME_BYTES], "is empty"));
        let mut space = [0; HOST_NAME_BYTES];
        space[..3].copy_from_slice(b"a b");
        cases.push((space, "has bytes other than"));
        let mut utf8 = [0; HOST_NAME_BYTES];
        utf8[..3].copy_from_slice("ä.".as_bytes());
        cases.push((utf8, "has bytes other than"));
        let mut tail = [0; HOST_NAME_BYTES];
        tail[..2].copy_from_slice(b"ok");
        tail[10] = b'x';
        cases.push((tail, "has bytes after its end"));
        let mut control = [0; HOST_NAME_BYTES];
        control[..2].copy_from_slice(b"a\n");
        cases.push((control, "has bytes other than"));
        for (bytes, reason) in cases {
            let err = HostName::from_bytes(bytes).unwrap_err();
            assert!(err.reason.starts_with(reason), "{err}");
        }
        assert!(HostName::new(&"h".repeat(65)).is_err());
    }

    #[test]
    fn this_host_is_a_valid_name_here() {
        let host = HostName::this_host().unwrap();
        assert!(!host.as_str().is_empty());
    }
}
