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
//!
//! ## Other readings, and which one the thesis' results support
//!
//! Any first-order Gauss–Markov error is a (stationary σ, μ) pair, so another reading of
//! Table 3.2 needs no other code, only other numbers in the scenario. If `σ_M` is the standard
//! deviation of a *discrete* driving sequence `w_k`, held over the sample interval `h`
//! (Simulink's Random Number block feeding eq. 3.1), and the pole is `1/τ`, the stationary
//! standard deviation is
//!
//! ```text
//! σ_stationary = σ_M τ √tanh(h / 2τ)
//! ```
//!
//! (exact discretisation: `v[k+1] = φ v[k] + τ (1 − φ) w_k`, `φ = e^{−h/τ}`, variance
//! `τ² σ_M² (1 − φ)/(1 + φ)`). Measured on `sensors-ekf` (seed 1, 1000 s; issue 4), thesis
//! Fig. 4.6 shows roll/pitch errors of about 0.2° and about 10 m of horizontal drift:
//!
//! | reading | gyro σ, τ | DVL σ, τ | frozen EKF (thesis) | Jacobian EKF |
//! |---|---|---|---|---|
//! | A (this module): σ_M stationary, μ_M = 1/τ | 0.035 rad/s, 10 s | 0.3 m/s, 10 s | pitch diverges at 69 s | drift 5.2 m at 1000 s, max 41 m; roll/pitch RMS 50°/13° |
//! | B: σ_M stationary, τ = μ_M = 0.1 s | 0.035, 0.1 s | 0.3, 0.1 s | the vehicle, steered by the estimate, passes ±85° pitch at 888 s | pitch diverges at 0.8 s |
//! | C: σ_M discrete driving std, τ = μ_M = 0.1 s | 7.8e-4, 0.1 s | 0.026, 0.1 s | drift 1.5 m (max 1.5 m); roll/pitch RMS 1.1°/0.4° | drift 4.5 m; roll wanders to 172° (RMS 21°) |
//! | D: σ_M discrete driving std, μ_M = 1/τ | 7.8e-3, 10 s | 0.30, 10 s | the vehicle passes ±85° pitch at 593 s | drift 2.6 m, max 46 m; roll/pitch RMS 17°/12° |
//!
//! (C at the sensors' own rates: IMU h = 0.01 s, pressure and compass 0.04 s, DVL 0.2 s.) On
//! seeds 2–4 reading C with the frozen filter gives final drifts of 0.6, 1.2, 0.4 m and
//! roll/pitch RMS of 0.3–0.5°/0.2–0.4°; reading A with the Jacobian filter gives 61 m and 78 m
//! on seeds 3 and 5, and on seeds 2 and 4 the vehicle, steered by the estimate, leaves the ice
//! map or hits the ice. So reading C is the only one under
//! which the thesis' own (frozen) filter survives the 1000 s mission, with attitude errors of
//! the thesis' order (0.2–1°), but its drift is ten times smaller than the thesis' 10 m and its
//! Gauss–Markov errors are not "slowly varying" (τ = 0.1 s) as the thesis describes them;
//! readings A and D give the slowly varying errors and the drift's order (tens of metres:
//! σ ≈ 0.3 √(2 · 10 · 1000) = 42 m per axis for A), but no filter that leaves roll to the gyro
//! keeps 0.2° against a 0.035 rad/s or 0.0078 rad/s error with τ = 10 s. No single reading
//! reproduces both magnitudes of Fig. 4.6, so reading A stays the default (the thesis text:
//! "standard deviation" and a "slowly varying" process) and the presets use the Jacobian
//! linearisation; reading C is reachable by writing its σ and μ = 10 s⁻¹ into the scenario.
//!
//! **Update (thesis presets):** the thesis presets now use reading C
//! ([`NoiseParams::table_3_2_literal`], `SensorsConfig::thesis_literal`) with the thesis' own
//! frozen linearisation. Reading C is the literal text of Table 3.2 (σ_M "the standard deviation
//! of `w`", μ_M "the time constant"), and under reading A the unmeasured roll and pitch of the
//! 9-state filter wander by tens of degrees (roll RMS 50°), which steers the UHI cases into the
//! ice (uhi-general hit a keel at 737 s; thesis section 4.4.1 completes). With reading C every
//! thesis case completes, roll/pitch errors are of Fig. 4.6b's order, and the drift is smaller
//! than the thesis' (1.5 m against about 10 m at 1000 s, seed 1). `SensorsConfig::thesis`
//! keeps reading A, the one with the slowly varying errors, for the aided filter's harder test
//! and for anyone who wants it.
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

    /// Table 3.2 read literally (reading C of the module doc): `sigma_m` is the standard
    /// deviation of the discrete driving sequence `w_k` of eq. 3.1, held over the sample
    /// interval `h_s`, and `mu_m_s` is the time constant τ in seconds. Returns the equivalent
    /// (stationary σ, 1/τ) pair that [`GaussMarkov`] takes: `σ = σ_M τ √tanh(h / 2τ)`,
    /// `μ = 1/τ`. The white part `sigma_g` is unchanged.
    pub fn table_3_2_literal(sigma_g: f64, sigma_m: f64, mu_m_s: f64, h_s: f64) -> Self {
        let tau = mu_m_s;
        Self {
            white_std: sigma_g,
            markov_std: sigma_m * tau * (h_s / (2.0 * tau)).tanh().sqrt(),
            markov_mu_per_s: 1.0 / tau,
        }
    }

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
