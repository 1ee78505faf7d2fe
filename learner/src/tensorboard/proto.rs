//! The two protobuf messages of a scalar event file, encoded by hand in the
//! protobuf wire format (proto3). Only the fields scalars need, with the
//! field numbers of TensorBoard's `tensorboard/compat/proto/event.proto` and
//! `summary.proto`:
//!
//! ```text
//! message Event {
//!   double wall_time = 1;                 // s since the Unix epoch
//!   int64 step = 2;
//!   oneof what {
//!     string file_version = 3;            // "brain.Event:2", the file's first event
//!     Summary summary = 5;
//!   }
//! }
//! message Summary { repeated Value value = 1; }
//! message Summary.Value { string tag = 1; float simple_value = 2; }
//! ```
//!
//! The wire format's encoding is [`crate::protobuf`]'s.

/// What an event carries.
#[derive(Debug, Clone, Copy)]
pub enum What<'a> {
    /// The file's first event: the format version.
    FileVersion(&'a str),
    /// Scalars: (tag, value) pairs, one `Summary.Value` each.
    Scalars(&'a [(String, f32)]),
}

use crate::protobuf::{bytes, key, varint, FIXED32, FIXED64, LENGTH_DELIMITED, VARINT};

/// Appends the serialised `Event { wall_time, step, what }` to `out`.
pub fn encode_event(wall_time_s: f64, step: i64, what: What<'_>, out: &mut Vec<u8>) {
    key(1, FIXED64, out);
    out.extend_from_slice(&wall_time_s.to_le_bytes());
    key(2, VARINT, out);
    varint(step as u64, out);
    match what {
        What::FileVersion(version) => bytes(3, version.as_bytes(), out),
        What::Scalars(values) => {
            let mut summary = Vec::new();
            let mut value = Vec::new();
            for (tag, v) in values {
                value.clear();
                bytes(1, tag.as_bytes(), &mut value);
                key(2, FIXED32, &mut value);
                value.extend_from_slice(&v.to_le_bytes());
                bytes(1, &value, &mut summary);
            }
            bytes(5, &summary, out);
        }
    }
}

/// A serialised event that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not a protobuf Event: {0}")]
pub struct DecodeError(&'static str);

fn read_varint(b: &[u8], at: &mut usize) -> Result<u64, DecodeError> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *b.get(*at).ok_or(DecodeError("a varint runs past the end"))?;
        *at += 1;
        v |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(DecodeError("a varint longer than 10 bytes"))
}

/// The `step` of a serialised event (0 when absent, as proto3 reads it);
/// every other field is skipped by its wire type.
pub fn event_step(b: &[u8]) -> Result<i64, DecodeError> {
    let mut at = 0;
    let mut step = 0;
    while at < b.len() {
        let key = read_varint(b, &mut at)?;
        let skip = match (key >> 3, (key & 7) as u8) {
            (2, VARINT) => {
                step = read_varint(b, &mut at)? as i64;
                0
            }
            (_, VARINT) => {
                read_varint(b, &mut at)?;
                0
            }
            (_, FIXED64) => 8,
            (_, FIXED32) => 4,
            (_, LENGTH_DELIMITED) => {
                usize::try_from(read_varint(b, &mut at)?).map_err(|_| DecodeError("a length beyond memory"))?
            }
            _ => return Err(DecodeError("an unknown wire type")),
        };
        at = at.checked_add(skip).filter(|&end| end <= b.len()).ok_or(DecodeError("a field runs past the end"))?;
    }
    Ok(step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_are_little_endian_groups_of_seven_bits() {
        let enc = |v| {
            let mut out = Vec::new();
            varint(v, &mut out);
            out
        };
        assert_eq!(enc(0), [0]);
        assert_eq!(enc(1), [1]);
        // The protobuf documentation's example: 150 is 96 01.
        assert_eq!(enc(150), [0x96, 0x01]);
        assert_eq!(enc(u64::MAX).len(), 10);
        for v in [0, 1, 127, 128, 150, 1 << 35, u64::MAX] {
            let mut at = 0;
            assert_eq!(read_varint(&enc(v), &mut at), Ok(v));
        }
    }

    #[test]
    fn a_scalar_event_has_the_wire_layout_of_event_proto() {
        let mut out = Vec::new();
        encode_event(0.5, 300, What::Scalars(&[("a/b".to_owned(), 1.0)]), &mut out);
        let mut expected = vec![0x09];
        expected.extend_from_slice(&0.5f64.to_le_bytes());
        expected.extend_from_slice(&[0x10, 0xac, 0x02]); // step 300
                                                         // summary (field 5): value (field 1) { tag (1) "a/b", simple_value (2) 1.0f }
        expected.extend_from_slice(&[0x2a, 12, 0x0a, 10, 0x0a, 3, b'a', b'/', b'b', 0x15]);
        expected.extend_from_slice(&1.0f32.to_le_bytes());
        assert_eq!(out, expected);
        assert_eq!(event_step(&out), Ok(300));

        let mut version = Vec::new();
        encode_event(1.0, 0, What::FileVersion("brain.Event:2"), &mut version);
        assert_eq!(event_step(&version), Ok(0));
        assert_eq!(&version[11..13], &[0x1a, 13]);
        assert!(event_step(&out[..out.len() - 1]).is_err(), "a cut event does not parse");
    }
}
