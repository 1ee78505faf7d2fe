//! Small checks shared by every section's `validate`.

use super::error::InvalidValue;

/// Range checks that name the key they check.
pub trait Validate {
    /// Checks every value of this section; `prefix` is the section's dotted
    /// name (`physics`), used to name the key in the error.
    fn validate(&self, prefix: &str) -> Result<(), InvalidValue>;
}

/// `value` must lie in the closed interval `[lo, hi]` and be finite.
pub fn in_range(prefix: &str, key: &str, value: f64, lo: f64, hi: f64) -> Result<(), InvalidValue> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(InvalidValue::new(join(prefix, key), value, format!("must be in [{lo}, {hi}]")))
    }
}

/// `value` must be finite and strictly positive.
pub fn positive(prefix: &str, key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidValue::new(join(prefix, key), value, "must be a finite number > 0"))
    }
}

/// An integer in `[lo, hi]`.
pub fn int_in_range(prefix: &str, key: &str, value: u64, lo: u64, hi: u64) -> Result<(), InvalidValue> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(InvalidValue::new(join(prefix, key), value, format!("must be an integer in [{lo}, {hi}]")))
    }
}

/// Every element must be finite.
pub fn finite(prefix: &str, key: &str, values: &[f64]) -> Result<(), InvalidValue> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(InvalidValue::new(join(prefix, key), values, "must be finite numbers"))
    }
}

/// `prefix.key`, or `key` alone at the top level.
pub fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}
