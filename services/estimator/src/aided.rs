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
//! DVL coupling (gyro x/y, with the Jacobian linearisation, or through gravity with the
//! specific-force model) and the DVL (accelerometer).
//!
//! ## Coloured measurement errors as states (optional)
//!
//! Thesis Table 3.2 gives every navigation sensor a slowly varying Gauss–Markov error
//! (eq. 3.1, 3.2) beside its white noise — for the DVL 0.3 m/s with μ = 0.1 s⁻¹, sixty times
//! its white σ. A filter that treats such an error as white (`R = σ²` of Table 3.1) is
//! certain of a velocity that is wrong by tenths of m/s for tens of seconds; it dead-reckons
//! on it and weighs a position fix as if the fix were the only uncertain quantity. With
//! [`AidedConfig::measurement_errors`] the aided filter carries these errors as five more
//! states (20 in all), each `ε̇ = −ε/τ + w`, `E[w w] = 2σ²/τ` (stationary standard deviation
//! σ), and the measurements become
//!
//! ```text
//! y_DVL = v + ε_DVL + white,   y_compass + D = ψ + ε_ψ + white,   y_PG = D + ε_D + white
//! ```
//!
//! with `R` the white part only. A USBL fix then corrects the DVL error that caused the
//! drift, not only the position. The error states are decoupled from the navigation states in
//! the dynamics, so their transition `e^{−h/τ}` and noise `σ² (1 − e^{−2h/τ})` are exact
//! and cost nothing; only the updates couple them.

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

/// A first-order Gauss–Markov measurement error (thesis eq. 3.1) carried as a filter state,
/// in the unit of its measurement (m/s, rad, m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColouredError {
    /// Stationary standard deviation σ (also the initial standard deviation of the state; the
    /// estimate starts at zero).
    pub stationary_std: f64,
    /// Correlation time τ \[s\] (thesis eq. 3.1 with μ = 1/τ).
    pub tau_s: f64,
}

impl ColouredError {
    /// The pole `β = 1/τ` \[1/s\].
    pub fn beta_per_s(&self) -> f64 {
        1.0 / self.tau_s
    }

    /// The driving-noise PSD `2σ²/τ` that keeps the stationary variance at σ².
    pub fn psd(&self) -> f64 {
        2.0 * self.stationary_std * self.stationary_std / self.tau_s
    }

    fn validate(&self, path: &str, unit: &str) -> Result<(), ConfigError> {
        let s = self.stationary_std;
        if !(s.is_finite() && s > 0.0) {
            return Err(ConfigError::new(
                format!("{path}.stationary_std"),
                s,
                &format!("finite and > 0 {unit}"),
            ));
        }
        let t = self.tau_s;
        if !(t.is_finite() && t > 0.0) {
            return Err(ConfigError::new(
                format!("{path}.tau_s"),
                t,
                "finite and > 0 s",
            ));
        }
        Ok(())
    }
}

/// The coloured errors of the DVL (per axis, body frame), the compass and the pressure gauge
/// as filter states (see the module documentation). State order after the biases:
/// `[ε_u, ε_v, ε_w, ε_ψ, ε_D]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementErrorStates {
    /// DVL velocity error, each body axis [m/s].
    pub dvl: ColouredError,
    /// Compass heading error \[rad\].
    pub heading: ColouredError,
    /// Pressure-gauge depth error \[m\].
    pub depth: ColouredError,
}

impl MeasurementErrorStates {
    /// The five error states in state order `[u, v, w, ψ, D]`.
    pub fn states(&self) -> [ColouredError; 5] {
        [self.dvl, self.dvl, self.dvl, self.heading, self.depth]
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
    /// The sensors' coloured errors as states (20-state filter); `None` (absent from the
    /// scenario file) keeps the 15-state filter, whose depth, heading and DVL errors are white
    /// with the σ of `measurement_noise`.
    pub measurement_errors: Option<MeasurementErrorStates>,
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
            measurement_errors: None,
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
        if let Some(m) = &self.measurement_errors {
            let p = format!("{prefix}.measurement_errors");
            m.dvl.validate(&format!("{p}.dvl"), "m/s")?;
            m.heading.validate(&format!("{p}.heading"), "rad")?;
            m.depth.validate(&format!("{p}.depth"), "m")?;
        }
        Ok(())
    }
}
