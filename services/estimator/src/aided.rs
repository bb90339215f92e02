//! The aided mode: beyond the thesis, the design its Fig. 4.27 proposes (IMU processed and
//! aided by other sensors for drift compensation), realised as an *augmented* EKF.
//!
//! State (15): `x = [p (NED) [m], Θ [rad], v (body) [m/s], b_g [rad/s], b_a [m/s²]]`. The IMU
//! stays an input, corrected by the estimated biases:
//! `ω = ω_m − b_g`, `a = a_m − b_a` (body-linear model) or `f = f_m − b_a` (specific-force
//! model). Each bias is either
//!
//! * a random walk, `ḃ = w_b` (the usual model of in-run bias instability over a mission), or
//! * a first-order Gauss–Markov process, `ḃ = −b/τ + w_b` (thesis eq. 3.1 with `μ = 1/τ`),
//!   stationary standard deviation `σ_b = n_b √(τ/2)` for a driving-noise density `n_b`.
//!
//! `w_b` is white with density `n_b` (PSD `n_b²`). USBL/GPS position fixes are measurements of
//! `p` with the standard deviation the fix carries; the depth, heading and DVL updates are the
//! thesis' (eq. 3.9). The biases are observable through the heading (gyro z), the depth and
//! DVL coupling (gyro x/y, with the Jacobian linearisation) and the DVL (accelerometer).

use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// Bias process model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BiasModel {
    /// `ḃ = w_b`.
    RandomWalk,
    /// `ḃ = −b/τ + w_b`, correlation time `tau_s` \[s\].
    GaussMarkov { tau_s: f64 },
}

impl BiasModel {
    /// The pole `β = 1/τ` [1/s] (0 for the random walk).
    pub fn beta_per_s(&self) -> f64 {
        match *self {
            BiasModel::RandomWalk => 0.0,
            BiasModel::GaussMarkov { tau_s } => 1.0 / tau_s,
        }
    }
}

/// Parameters of the aided mode (`mode = "aided"`). None of these come from the thesis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AidedConfig {
    pub bias_model: BiasModel,
    /// Gyro-bias driving-noise density `n_bg` [(rad/s)/√s].
    pub gyro_bias_density_radps_per_sqrt_s: f64,
    /// Accelerometer-bias driving-noise density `n_ba` [(m/s²)/√s].
    pub accel_bias_density_mps2_per_sqrt_s: f64,
    /// Initial gyro-bias standard deviation [rad/s] (the bias estimate starts at zero).
    pub gyro_bias_p0_sigma_radps: f64,
    /// Initial accelerometer-bias standard deviation [m/s²] (the estimate starts at zero).
    pub accel_bias_p0_sigma_mps2: f64,
}

impl AidedConfig {
    /// Typical values for a MEMS IMU of the grade of thesis Table 3.1 (not thesis values):
    /// random-walk biases with `n_bg = 1e-5 (rad/s)/√s` (the bias wanders by
    /// `1e-5 · √3600 = 6e-4 rad/s` in an hour) and `n_ba = 1e-4 (m/s²)/√s`
    /// (`6e-3 m/s²` in an hour), and initial bias uncertainties of 0.01 rad/s and 0.05 m/s².
    pub fn typical_mems() -> Self {
        Self {
            bias_model: BiasModel::RandomWalk,
            gyro_bias_density_radps_per_sqrt_s: 1e-5,
            accel_bias_density_mps2_per_sqrt_s: 1e-4,
            gyro_bias_p0_sigma_radps: 0.01,
            accel_bias_p0_sigma_mps2: 0.05,
        }
    }

    pub(crate) fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        if let BiasModel::GaussMarkov { tau_s } = self.bias_model {
            if !(tau_s.is_finite() && tau_s > 0.0) {
                return Err(ConfigError::new(
                    format!("{prefix}.bias_model.gauss_markov.tau_s"),
                    tau_s,
                    "finite and > 0 s",
                ));
            }
        }
        for (name, v, unit) in [
            (
                "gyro_bias_density_radps_per_sqrt_s",
                self.gyro_bias_density_radps_per_sqrt_s,
                "(rad/s)/√s",
            ),
            (
                "accel_bias_density_mps2_per_sqrt_s",
                self.accel_bias_density_mps2_per_sqrt_s,
                "(m/s²)/√s",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(
                    format!("{prefix}.{name}"),
                    v,
                    &format!("finite and ≥ 0 {unit}"),
                ));
            }
        }
        for (name, v, unit) in [
            (
                "gyro_bias_p0_sigma_radps",
                self.gyro_bias_p0_sigma_radps,
                "rad/s",
            ),
            (
                "accel_bias_p0_sigma_mps2",
                self.accel_bias_p0_sigma_mps2,
                "m/s²",
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(
                    format!("{prefix}.{name}"),
                    v,
                    &format!("finite and > 0 {unit}"),
                ));
            }
        }
        Ok(())
    }
}
