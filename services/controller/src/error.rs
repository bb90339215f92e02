//! Errors of the controller core.
//!
//! Fatal errors only: a bad configuration or a non-finite input/state. Non-fatal events (a
//! saturated actuator, an MPC solve that fell back to the PID loop) are reported in
//! [`crate::ControllerOutputs`], counted, and never raised as errors.

use thiserror::Error;

/// A configuration value outside its allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `controller.los.look_ahead_m`.
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// The allowed range with its unit, e.g. `> 0 m`.
    pub expected: String,
}

impl ConfigError {
    pub(crate) fn new(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        Self {
            field: field.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
}

/// A fatal controller error.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControllerError {
    /// The configuration failed validation.
    #[error("invalid controller configuration: {0}")]
    Config(#[from] ConfigError),
    /// An input (or a value derived from the inputs) was NaN or infinite.
    #[error("controller tick {tick}: non-finite {what} = {value}")]
    NonFinite {
        /// The input or state that was not finite, e.g. `estimate.eta[2]`.
        what: String,
        /// Its value.
        value: f64,
        /// The tick at which it was seen.
        tick: u64,
    },
    /// An input that is finite but unusable (e.g. an abort with no usable reference).
    #[error("controller tick {tick}: invalid input {what}: {reason}")]
    InvalidInput {
        /// The input, e.g. `look_ahead.distance_m`.
        what: String,
        /// Why it was rejected.
        reason: String,
        /// The tick at which it was seen.
        tick: u64,
    },
}

/// Returns `Err(NonFinite)` when `value` is not finite.
pub(crate) fn check_finite(what: &str, value: f64, tick: u64) -> Result<(), ControllerError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ControllerError::NonFinite {
            what: what.to_string(),
            value,
            tick,
        })
    }
}
