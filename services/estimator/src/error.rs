//! Typed errors of the estimator core. Configuration errors name the field, the value, the
//! allowed range and its unit; run-time errors name the tick, what was wrong and when.

use serde::{Deserialize, Serialize};
use std::fmt;
use thiserror::Error;

/// A configuration value outside its allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `estimator.measurement_noise.dvl_sigma_mps`.
    pub field: String,
    /// The offending value, as written.
    pub value: String,
    /// The allowed range with its unit, e.g. `> 0 m/s`.
    pub expected: String,
}

impl ConfigError {
    pub(crate) fn new(field: impl Into<String>, value: impl fmt::Display, expected: &str) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
}

/// Where in the filter recursion a check failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// `P̂(0) = P₀` at construction.
    Initialisation,
    /// Error covariance propagation (Table 2.1).
    Predict,
    /// Pressure-gauge depth update.
    DepthUpdate,
    /// Compass heading update.
    HeadingUpdate,
    /// DVL velocity update.
    DvlUpdate,
    /// USBL/GPS position-fix update (aided mode).
    PositionFixUpdate,
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stage::Initialisation => "initialisation",
            Stage::Predict => "predict",
            Stage::DepthUpdate => "depth update",
            Stage::HeadingUpdate => "heading update",
            Stage::DvlUpdate => "DVL update",
            Stage::PositionFixUpdate => "position-fix update",
        })
    }
}

/// Everything that can go wrong in [`crate::Estimator::new`] and [`crate::Estimator::step`].
/// All variants are fatal for the run: the filter state is not trustworthy afterwards.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EstimatorError {
    #[error("invalid estimator configuration: {0}")]
    Config(#[from] ConfigError),
    #[error("tick {tick}: non-finite {what}")]
    NonFinite { tick: u64, what: String },
    #[error("tick {tick}: invalid {what}: {reason}")]
    InvalidInput {
        tick: u64,
        what: String,
        reason: String,
    },
    #[error(
        "tick {tick}: {what} at t = {t_s} s is older than the filter time {filter_t_s} s; \
         samples must arrive in time order"
    )]
    OutOfOrder {
        tick: u64,
        what: &'static str,
        t_s: f64,
        filter_t_s: f64,
    },
    #[error(
        "tick {tick}: covariance is not symmetric positive definite after the {stage} at \
         t = {t_s} s (Cholesky failed)"
    )]
    NotPositiveDefinite { tick: u64, stage: Stage, t_s: f64 },
    #[error(
        "tick {tick}: estimated pitch {theta_rad} rad at t = {t_s} s is beyond ±89°, where \
         T(Θ) (eq. 2.29) is singular"
    )]
    PitchSingularity { tick: u64, theta_rad: f64, t_s: f64 },
}
