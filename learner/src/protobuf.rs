//! The protobuf wire format's encoding side, by hand: what the learner's
//! two protobuf files need (TensorBoard's event files,
//! [`crate::tensorboard`], and ONNX models, [`crate::onnx`]).
//!
//! Each field is a key varint `field_number << 3 | wire_type` and its
//! value: wire type 0 a varint (7 bits a byte, low group first, high bit
//! set on all but the last byte), 1 eight bytes little-endian (double), 2 a
//! varint length and that many bytes (string, bytes, message, packed
//! repeated scalars), 5 four bytes little-endian (float).

/// Wire type 0: int32, int64, bool, enum.
pub const VARINT: u8 = 0;
/// Wire type 1: double, fixed64.
pub const FIXED64: u8 = 1;
/// Wire type 2: string, bytes, messages, packed repeated fields.
pub const LENGTH_DELIMITED: u8 = 2;
/// Wire type 5: float, fixed32.
pub const FIXED32: u8 = 5;

/// Appends a field's key.
pub fn key(field: u32, wire_type: u8, out: &mut Vec<u8>) {
    varint(u64::from(field) << 3 | u64::from(wire_type), out);
}

/// Appends `v` as a varint.
pub fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Appends a length-delimited field (a string, bytes or an encoded message).
pub fn bytes(field: u32, b: &[u8], out: &mut Vec<u8>) {
    key(field, LENGTH_DELIMITED, out);
    varint(b.len() as u64, out);
    out.extend_from_slice(b);
}

/// Appends an integer field (int32, int64, enum: negative values as ten
/// bytes, as protobuf encodes them).
pub fn int(field: u32, v: i64, out: &mut Vec<u8>) {
    key(field, VARINT, out);
    varint(v as u64, out);
}

/// Appends a float field.
pub fn float(field: u32, v: f32, out: &mut Vec<u8>) {
    key(field, FIXED32, out);
    out.extend_from_slice(&v.to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_of_field_numbers_past_15_take_two_bytes() {
        let mut out = Vec::new();
        key(1, LENGTH_DELIMITED, &mut out);
        key(20, VARINT, &mut out);
        assert_eq!(out, [0x0a, 0xa0, 0x01]);
    }

    #[test]
    fn negative_integers_take_ten_bytes() {
        let mut out = Vec::new();
        int(3, -1, &mut out);
        assert_eq!(out.len(), 11);
        assert_eq!(out[0], 3 << 3);
        assert!(out[1..10].iter().all(|&b| b == 0xff) && out[10] == 0x01);
    }
}
