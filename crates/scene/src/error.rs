//! The one error type of the `grasper` crate.
//!
//! Errors are raised only while validating inputs (scene parameters, grip-test
//! requests). Stepping a valid scene never fails: non-finite commands are
//! treated as "hold" and out-of-range commands are clamped.

/// Everything that can be refused by this crate. Each variant names the
/// offending parameter and its value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrasperError {
    /// A numeric parameter is non-finite or outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as spelled in the API (for example `object_mass_kg`).
        name: &'static str,
        /// The refused value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A count parameter is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidCount {
        /// Parameter name as spelled in the API.
        name: &'static str,
        /// The refused value.
        value: usize,
        /// What the value must satisfy.
        reason: &'static str,
    },
}

/// Refuses `value` for `name` unless it is finite and `ok(value)` holds.
pub fn check(
    name: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    reason: &'static str,
) -> Result<(), GrasperError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(GrasperError::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}
