//! FNV-1a, 64 bit: the one small hash of the crate, stable across builds
//! and platforms, for the protocol and policy-layout fingerprints and the
//! policy files' content checks (detects corruption, not tampering), and
//! the tests' hashes of episodes (`actor/tests/fixed_scene.rs`).

const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0000_0100_0000_01b3;
/// Fed after each field by [`Fnv1a64::write_field`].
const FIELD_SEPARATOR: u8 = 0xff;

/// An FNV-1a hasher fed byte by byte.
#[derive(Debug, Clone, Copy)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv1a64 {
    /// A hasher with nothing fed yet.
    pub fn new() -> Self {
        Self(OFFSET_BASIS)
    }

    /// Feeds `bytes`.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(PRIME);
        }
    }

    /// Feeds `bytes`, then the separator byte `0xff`, so a sequence of
    /// fields hashes apart from the same bytes split otherwise (`"ab", "c"`
    /// and `"a", "bc"` differ).
    pub fn write_field(&mut self, bytes: &[u8]) {
        self.write(bytes);
        self.write(&[FIELD_SEPARATOR]);
    }

    /// Feeds `value` as one field of 8 little-endian bytes.
    pub fn write_u64_field(&mut self, value: u64) {
        self.write_field(&value.to_le_bytes());
    }

    /// The hash of everything fed so far.
    pub fn finish(self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_published_test_vectors() {
        // FNV-1a 64 of "" and "a" (from the FNV reference page).
        assert_eq!(Fnv1a64::new().finish(), 0xcbf29ce484222325);
        let mut h = Fnv1a64::new();
        h.write(b"a");
        assert_eq!(h.finish(), 0xaf63dc4c8601ec8c);
    }

    #[test]
    fn a_field_is_its_bytes_then_the_separator() {
        let mut fields = Fnv1a64::new();
        fields.write_field(b"ab");
        fields.write_u64_field(7);
        let mut bytes = Fnv1a64::new();
        bytes.write(b"ab\xff");
        bytes.write(&7u64.to_le_bytes());
        bytes.write(&[0xff]);
        assert_eq!(fields.finish(), bytes.finish());
        let mut split_otherwise = Fnv1a64::new();
        split_otherwise.write_field(b"a");
        split_otherwise.write_field(b"b");
        split_otherwise.write_u64_field(7);
        assert_ne!(split_otherwise.finish(), fields.finish());
    }
}
