//! Typed errors of the supervisor core.
//!
//! A wrong configuration or mission plan names the field, the value, the allowed range and its
//! unit; a bad input names what, the tick and the value. A non-finite input is always an error
//! and is never propagated into the state, with one exception: a NaN inside a sensor sample
//! ([`crate::SensorArrivals`]) or the UHI radiance is the hardware-failure signal the supervisor
//! watches for (see [`crate::health`]), not an error.

use thiserror::Error;

/// A configuration or mission-plan field outside its allowed range.
///
/// Displayed as `supervisor.battery.capacity_wh = -1: expected > 0 Wh`.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `supervisor.battery.capacity_wh`.
    pub field: String,
    /// The offending value as text.
    pub value: String,
    /// The allowed range with its unit, e.g. `> 0 Wh`.
    pub expected: String,
}

impl ConfigError {
    pub(crate) fn new(
        field: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Everything that can go wrong in [`crate::Supervisor::new`] and [`crate::Supervisor::step`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SupervisorError {
    /// The supervisor configuration is invalid.
    #[error("invalid supervisor config: {0}")]
    Config(ConfigError),
    /// The mission plan is invalid.
    #[error("invalid mission plan: {0}")]
    Mission(ConfigError),
    /// An input value is NaN or infinite.
    #[error("supervisor tick {tick}: input {what} = {value} is not finite")]
    NonFinite {
        /// The tick of the offending input.
        tick: u64,
        /// Which input, e.g. `truth.position_ned_m[1]`.
        what: String,
        /// The value.
        value: f64,
    },
    /// An input value is finite but outside its allowed range.
    #[error("supervisor tick {tick}: input {what} = {value}: expected {expected}")]
    InvalidInput {
        /// The tick of the offending input.
        tick: u64,
        /// Which input.
        what: String,
        /// The value as text.
        value: String,
        /// The allowed range with its unit.
        expected: String,
    },
    /// `step` was called with a tick other than the next one (the supervisor runs every tick from 0).
    #[error("supervisor got tick {got}, expected tick {expected}: the supervisor must be stepped every tick, starting at 0")]
    TickOutOfOrder {
        /// The tick that was expected.
        expected: u64,
        /// The tick that was given.
        got: u64,
    },
    /// `step` was called after the run ended.
    #[error("supervisor tick {tick}: the run already ended at tick {ended_at}; stop the clock at end_of_run")]
    RunEnded {
        /// The tick of the call.
        tick: u64,
        /// The tick at which `end_of_run` was raised.
        ended_at: u64,
    },
    /// The plant's time stamp does not match the clock `t = tick·dt_s`.
    #[error("supervisor tick {tick}: truth.t_s = {t_s} s does not match tick·dt_s = {expected_t_s} s (tolerance one tick): is mission.dt_s the scenario's tick?")]
    ClockMismatch {
        /// The tick.
        tick: u64,
        /// The plant's time stamp.
        t_s: f64,
        /// `tick · dt_s`.
        expected_t_s: f64,
    },
}

/// Check that `value` is finite, naming it and the tick otherwise.
pub(crate) fn finite(
    tick: u64,
    what: impl FnOnce() -> String,
    value: f64,
) -> Result<f64, SupervisorError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SupervisorError::NonFinite {
            tick,
            what: what(),
            value,
        })
    }
}

/// Check that every component of a vector is finite.
pub(crate) fn finite3(tick: u64, what: &str, v: &[f64; 3]) -> Result<(), SupervisorError> {
    for (i, x) in v.iter().enumerate() {
        finite(tick, || format!("{what}[{i}]"), *x)?;
    }
    Ok(())
}
