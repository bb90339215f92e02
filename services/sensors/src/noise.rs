//! Sensor error models, thesis section 3.2.1 and eq. 3.2.
//!
//! Every scalar measurement channel (one axis of one sensor) is
//!
//! ```text
//! γ_measured = γ_true + ε_Markov + ε_Gaussian                                  (eq. 3.2)
//! ```
//!
//! * `ε_Gaussian ~ N(0, σ_G²)`, white, drawn afresh at every sample;
//! * `ε_Markov = v`, a first-order Gauss–Markov process `v̇ + μ v = w` (eq. 3.1), discretised
//!   **exactly** over the channel's sample interval `h` (the solution of the SDE over `h`):
//!
//! ```text
//! v[k+1] = e^{−μ h} v[k] + w_d,      w_d ~ N(0, σ_M² (1 − e^{−2 μ h}))
//! ```
//!
//! # Interpretation of Table 3.2
//!
//! The thesis calls σ_M "the standard deviation of `w`" and μ_M "the time constant" with unit
//! "[-]". floe reads them as follows (a documented choice, the thesis' Simulink values being
//! unavailable):
//!
//! * `markov_std` = σ_M is the **stationary** standard deviation of `v` (so Table 3.2's 0.2 m
//!   for the pressure gauge is the size of the slowly varying depth error one sees in
//!   Fig. 4.1, independent of the sample rate);
//! * `markov_mu_per_s` = μ_M is the inverse correlation time `1/τ` in 1/s (Table 3.2's 0.1
//!   means τ = 10 s); the lag-1 autocorrelation of the sampled process is `e^{−μ h}`.
//!
//! With this reading the continuous driving noise has intensity `q = 2 μ σ_M²`.
//! The process starts in its stationary distribution, `v[0] ~ N(0, σ_M²)`, so the error
//! statistics are the same at t = 0 and at t = 1000 s.
//!
//! The Markov part and the white part of each channel draw from two separate
//! [`NormalStream`]s (`"<channel>/markov"` and `"<channel>/white"`), so setting one σ to zero
//! does not change the other part's numbers.

use serde::{Deserialize, Serialize};

use crate::config::ConfigError;
use crate::seed::NormalStream;

/// The error parameters of one channel (Table 3.2 row), in the unit of the measured quantity
/// (m, rad, m/s, rad/s or m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseParams {
    /// σ_G: standard deviation of the white Gaussian noise (Table 3.2), ≥ 0.
    pub white_std: f64,
    /// σ_M: stationary standard deviation of the Gauss–Markov process (Table 3.2, read as
    /// stationary; see the module doc), ≥ 0.
    pub markov_std: f64,
    /// μ_M: inverse correlation time of the Gauss–Markov process in 1/s (Table 3.2), > 0.
    pub markov_mu_per_s: f64,
}

impl NoiseParams {
    /// A channel with no error at all (μ is irrelevant then; 1/s keeps it valid).
    pub const ZERO: NoiseParams = NoiseParams {
        white_std: 0.0,
        markov_std: 0.0,
        markov_mu_per_s: 1.0,
    };

    /// `σ_G`, `σ_M`, `μ_M` in Table 3.2's column order.
    pub const fn new(white_std: f64, markov_std: f64, markov_mu_per_s: f64) -> Self {
        Self {
            white_std,
            markov_std,
            markov_mu_per_s,
        }
    }

    /// Checks every field; `path` is the config path of this struct (e.g. `sensors.dvl.noise`).
    pub fn validate(&self, path: &str, unit: &str) -> Result<(), ConfigError> {
        ConfigError::check_non_negative(&format!("{path}.white_std"), self.white_std, unit)?;
        ConfigError::check_non_negative(&format!("{path}.markov_std"), self.markov_std, unit)?;
        ConfigError::check_positive(
            &format!("{path}.markov_mu_per_s"),
            self.markov_mu_per_s,
            "1/s",
        )
    }
}

/// A first-order Gauss–Markov process (eq. 3.1) sampled every `h` seconds, discretised exactly.
#[derive(Debug, Clone)]
pub struct GaussMarkov {
    /// `e^{−μ h}`: the one-step (lag-1) autocorrelation.
    phi: f64,
    /// `σ_M sqrt(1 − e^{−2 μ h})`: the std of the discrete driving noise w_d.
    drive_std: f64,
    /// Current value `v[k]`.
    v: f64,
    stream: NormalStream,
}

impl GaussMarkov {
    /// A process with stationary std `markov_std`, inverse correlation time `mu_per_s`, sample
    /// interval `h_s`, started in its stationary distribution (first draw of `stream`).
    pub fn new(markov_std: f64, mu_per_s: f64, h_s: f64, mut stream: NormalStream) -> Self {
        let phi = (-mu_per_s * h_s).exp();
        // 1 − e^{−2μh} computed as −expm1(−2μh) to keep precision when μh is small
        // (IMU: μh = 0.1 · 0.01 = 1e-3).
        let drive_std = markov_std * (-(-2.0 * mu_per_s * h_s).exp_m1()).sqrt();
        let v = markov_std * stream.next_std_normal();
        Self {
            phi,
            drive_std,
            v,
            stream,
        }
    }

    /// The current value `v[k]`, then advances to `v[k+1]`.
    pub fn sample(&mut self) -> f64 {
        let out = self.v;
        self.v = self.phi * self.v + self.drive_std * self.stream.next_std_normal();
        out
    }
}

/// One measured scalar channel: Gauss–Markov plus white noise (eq. 3.2).
#[derive(Debug, Clone)]
pub struct ChannelNoise {
    markov: GaussMarkov,
    white_std: f64,
    white: NormalStream,
}

impl ChannelNoise {
    /// The channel `name` (e.g. `"dvl/u"`) of the scenario `seed`, sampled every `h_s` seconds.
    pub fn new(params: &NoiseParams, h_s: f64, seed: u64, name: &str) -> Self {
        Self {
            markov: GaussMarkov::new(
                params.markov_std,
                params.markov_mu_per_s,
                h_s,
                NormalStream::new(seed, &format!("{name}/markov")),
            ),
            white_std: params.white_std,
            white: NormalStream::new(seed, &format!("{name}/white")),
        }
    }

    /// The total error ε_Markov + ε_Gaussian of the next sample.
    pub fn sample(&mut self) -> f64 {
        self.sample_scaled_white(self.white_std)
    }

    /// As [`ChannelNoise::sample`] but with the white std given for this sample (the USBL's
    /// range-dependent σ).
    pub fn sample_scaled_white(&mut self, white_std: f64) -> f64 {
        let m = self.markov.sample();
        m + white_std * self.white.next_std_normal()
    }
}

/// `N` independent channels `"<name>/<axis>"`, one per axis name.
#[derive(Debug, Clone)]
pub struct VectorNoise<const N: usize> {
    channels: [ChannelNoise; N],
}

impl<const N: usize> VectorNoise<N> {
    /// Independent channels for `axes` (e.g. `["u", "v", "w"]`), same parameters on each.
    pub fn new(params: &NoiseParams, h_s: f64, seed: u64, name: &str, axes: [&str; N]) -> Self {
        Self {
            channels: axes.map(|a| ChannelNoise::new(params, h_s, seed, &format!("{name}/{a}"))),
        }
    }

    /// The next error vector.
    pub fn sample(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        for (o, c) in out.iter_mut().zip(self.channels.iter_mut()) {
            *o = c.sample();
        }
        out
    }

    /// The next error vector with a given white std on every axis.
    pub fn sample_scaled_white(&mut self, white_std: f64) -> [f64; N] {
        let mut out = [0.0; N];
        for (o, c) in out.iter_mut().zip(self.channels.iter_mut()) {
            *o = c.sample_scaled_white(white_std);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With μh → the sample interval, the exact discretisation must keep the variance at σ_M²
    /// step after step: Var v[k+1] = φ² σ² + σ²(1 − φ²) = σ². Checked on the coefficients.
    #[test]
    fn exact_discretisation_preserves_stationary_variance() {
        for (std, mu, h) in [(0.2, 0.1, 0.04), (0.035, 0.1, 0.01), (1.5, 0.01, 1.0)] {
            let gm = GaussMarkov::new(std, mu, h, NormalStream::new(0, "t"));
            let var_next = gm.phi * gm.phi * std * std + gm.drive_std * gm.drive_std;
            assert!((var_next - std * std).abs() < 1e-15 * (1.0 + std * std));
            assert!((gm.phi - (-mu * h).exp()).abs() < 1e-15);
        }
    }

    #[test]
    fn zero_params_give_zero_error() {
        let mut c = ChannelNoise::new(&NoiseParams::ZERO, 0.04, 7, "x");
        for _ in 0..100 {
            assert_eq!(c.sample(), 0.0);
        }
    }
}
