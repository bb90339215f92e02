//! Configuration of the estimator: the thesis' EKF tuning (section 3.2.4, Table 3.1) and the
//! options added beside it. No `Default`: [`EstimatorConfig::thesis`] states every thesis
//! value and where it comes from; scenario files carry them explicitly.

use crate::aided::AidedConfig;
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// Which filter runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The thesis' 9-state EKF (eq. 3.7–3.9): unaided dead reckoning with depth, heading and
    /// DVL updates. Position fixes are not fused (they are counted in
    /// [`crate::Estimate::ignored_position_fixes`]).
    Thesis,
    /// 15 states (the 9 plus gyro and accelerometer biases) and USBL/GPS position fixes
    /// (thesis Fig. 4.27), 20 with the coloured DVL, compass and depth errors as states;
    /// parameters in [`EstimatorConfig::aided`].
    Aided,
}

/// How the error covariance is linearised at the current estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Linearisation {
    /// The thesis (section 3.2.4, "Linearization"): `R(Θ̂)` and `T(Θ̂)` are evaluated at the
    /// estimate and held, which makes eq. 3.7 an LTI system `ẋ = A x + B u`; `Φ` is its exact
    /// discretisation. `A` has the single block `R` (and, in aided mode, the bias couplings),
    /// so `A² = 0` and the closed form of [`crate::discretise::closed_form_nilpotent`]
    /// applies. It omits the attitude sensitivities `∂(R v)/∂Θ` and `∂(T ω)/∂Θ`: a heading or
    /// pitch error does not correlate with position, and roll/pitch are never corrected by
    /// the depth or DVL updates.
    Frozen,
    /// The full EKF Jacobian `F = ∂f/∂x` at the estimate, including `∂(R v)/∂Θ`,
    /// `∂(T ω)/∂Θ` (and `∂(Rᵀ g)/∂Θ`, `−[ω×]` with the specific-force model). `F` is not
    /// nilpotent (`F²` has the blocks `(∂(Rv)/∂Θ)(∂(Tω)/∂Θ)` and `(∂(Tω)/∂Θ)²`), so `Φ` and
    /// `Q_d` come from [`crate::discretise::series`].
    Jacobian,
}

/// What the accelerometer input means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelModel {
    /// The thesis (eq. 3.7): the accelerometer gives `a = v̇`, the rate of change of the
    /// body-frame velocity components, so `v̇ = a`.
    BodyLinear,
    /// A physical accelerometer: specific force `f = v̇ + ω × v − R(Θ)ᵀ g_n`,
    /// `g_n = [0, 0, g]`; the filter integrates `v̇ = f − ω × v + R(Θ)ᵀ g_n`.
    SpecificForce,
}

/// Measurement standard deviations: `R = diag(σ²)` (Table 2.1's `R`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementNoise {
    /// Pressure-gauge depth σ \[m\].
    pub depth_sigma_m: f64,
    /// Magnetic-compass heading σ \[rad\].
    pub heading_sigma_rad: f64,
    /// DVL velocity σ per axis [m/s].
    pub dvl_sigma_mps: f64,
}

/// White IMU noise as a continuous-time density, mapped into the states through the input
/// matrix `B(Θ)` of eq. 3.7 (`Θ̇ = T ω`, `v̇ = a`). A white per-sample standard deviation σ at
/// sample rate `f_s` has density `σ / √f_s` (e.g. 0.0012 rad/s at 100 Hz → 1.2e-4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuNoise {
    /// Gyro white-noise density [(rad/s)/√Hz].
    pub gyro_density_radps_per_sqrt_hz: f64,
    /// Accelerometer white-noise density [(m/s²)/√Hz].
    pub accel_density_mps2_per_sqrt_hz: f64,
}

/// The estimator configuration. State order everywhere: `[N, E, D, φ, θ, ψ, u, v, w]`
/// (+ `[b_gx, b_gy, b_gz, b_ax, b_ay, b_az]` in aided mode).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    pub mode: Mode,
    pub linearisation: Linearisation,
    pub accel_model: AccelModel,
    /// Gravity `g` in `g_n = [0, 0, g]` [m/s²] (used by the specific-force model only).
    pub gravity_mps2: f64,
    /// Diagonal of `P₀` for the 9 navigation states [m², rad², (m/s)²].
    pub p0_diag: [f64; 9],
    /// Diagonal of the continuous-time process-noise PSD `Q` on the 9 navigation states
    /// [m²/s, rad²/s, (m/s)²/s], discretised by Van Loan. See [`EstimatorConfig::thesis`].
    pub q_psd_diag: [f64; 9],
    /// IMU white noise, added to `Q` through the input matrix (0 in the thesis).
    pub imu_noise: ImuNoise,
    pub measurement_noise: MeasurementNoise,
    /// Add `declination_rad` to the magnetic heading before the update (section 3.2.2,
    /// "Compensation for magnetic compass declination"). False reproduces the constant
    /// heading bias of thesis Fig. 4.2.
    pub compensate_declination: bool,
    /// Magnetic declination `D` \[rad\], east positive: the compass measures `ψ_m = ψ − D`.
    /// Resolved by the caller from a geomagnetic model at the mission's position and date.
    pub declination_rad: f64,
    /// Error added to the initial state `[N, E, D, φ, θ, ψ, u, v, w]` [m, rad, m/s]; `None`
    /// starts the filter at the given (true) initial state.
    pub initial_error: Option<[f64; 9]>,
    /// Aided-mode parameters: required when `mode = "aided"`, ignored (may be present) when
    /// `mode = "thesis"` so a scenario can switch modes with one line.
    pub aided: Option<AidedConfig>,
}

impl EstimatorConfig {
    /// The thesis' EKF (section 3.2.4):
    ///
    /// * `P₀ = I₉` ("was set to I_{9×9}");
    /// * `Q = 10⁻³ I₉` ("was set to I_{9×9} × 10⁻³"), read as the continuous-time PSD of a
    ///   white noise on every state (`G = I`) and discretised by Van Loan, so
    ///   `Q_d ≈ 10⁻³ h` per step. (Table 2.1's `Γ Q Γᵀ` with `Γ = ∫ e^{As} ds ≈ h I` would read
    ///   it as the covariance of a held noise sample: `10⁻³ h²`, a filter 1/h = 100 times more
    ///   confident in its model at h = 0.01 s.)
    /// * `R = diag(σ²)` with σ of Table 3.1: pressure gauge 0.001 m, compass 0.062 rad,
    ///   DVL 0.003 m/s;
    /// * no IMU noise term (the thesis has only `Q`), accelerometer as `v̇` (eq. 3.7),
    ///   `R`, `T` frozen at the estimate (the "Linearization" paragraph), `g = 9.81 m/s²`;
    /// * declination compensation on (section 3.2.2) with the caller's `declination_rad`;
    /// * initial state: the given one. The thesis initialises at waypoint 1 of Table B.1
    ///   while the vehicle starts at N = 225, E = 50, i.e. with a large, unmodelled initial
    ///   position error; we start at the true initial state and expose that error as
    ///   `initial_error` instead, so the initial error is explicit and `P₀` describes it.
    pub fn thesis(declination_rad: f64) -> Self {
        Self {
            mode: Mode::Thesis,
            linearisation: Linearisation::Frozen,
            accel_model: AccelModel::BodyLinear,
            gravity_mps2: 9.81,
            p0_diag: [1.0; 9],
            q_psd_diag: [1e-3; 9],
            imu_noise: ImuNoise {
                gyro_density_radps_per_sqrt_hz: 0.0,
                accel_density_mps2_per_sqrt_hz: 0.0,
            },
            measurement_noise: MeasurementNoise {
                depth_sigma_m: 0.001,
                heading_sigma_rad: 0.062,
                dvl_sigma_mps: 0.003,
            },
            compensate_declination: true,
            declination_rad,
            initial_error: None,
            aided: None,
        }
    }

    /// The aided filter (beyond the thesis): [`EstimatorConfig::thesis`] plus `mode = aided`,
    /// the Jacobian linearisation, [`AidedConfig::typical_mems`] biases, and IMU white noise
    /// of Table 3.1 at 100 Hz (gyro 0.0012 rad/s → 1.2e-4 (rad/s)/√Hz, accelerometer
    /// 0.007 m/s² → 7e-4 (m/s²)/√Hz).
    pub fn thesis_aided(declination_rad: f64) -> Self {
        Self {
            mode: Mode::Aided,
            linearisation: Linearisation::Jacobian,
            imu_noise: ImuNoise {
                // σ / √f_s = 0.0012 / √100 and 0.007 / √100.
                gyro_density_radps_per_sqrt_hz: 1.2e-4,
                accel_density_mps2_per_sqrt_hz: 7e-4,
            },
            aided: Some(AidedConfig::typical_mems()),
            ..Self::thesis(declination_rad)
        }
    }

    /// Checks every field; the error names the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const P: &str = "estimator";
        let g = self.gravity_mps2;
        if !(g.is_finite() && g > 0.0) {
            return Err(ConfigError::new(
                format!("{P}.gravity_mps2"),
                g,
                "finite and > 0 m/s²",
            ));
        }
        const UNITS: [&str; 9] = ["m", "m", "m", "rad", "rad", "rad", "m/s", "m/s", "m/s"];
        for (i, &v) in self.p0_diag.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(
                    format!("{P}.p0_diag[{i}]"),
                    v,
                    &format!("finite and > 0 {}²", UNITS[i]),
                ));
            }
        }
        for (i, &v) in self.q_psd_diag.iter().enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(
                    format!("{P}.q_psd_diag[{i}]"),
                    v,
                    &format!("finite and ≥ 0 {}²/s", UNITS[i]),
                ));
            }
        }
        for (name, v, unit) in [
            (
                "imu_noise.gyro_density_radps_per_sqrt_hz",
                self.imu_noise.gyro_density_radps_per_sqrt_hz,
                "(rad/s)/√Hz",
            ),
            (
                "imu_noise.accel_density_mps2_per_sqrt_hz",
                self.imu_noise.accel_density_mps2_per_sqrt_hz,
                "(m/s²)/√Hz",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(
                    format!("{P}.{name}"),
                    v,
                    &format!("finite and ≥ 0 {unit}"),
                ));
            }
        }
        let m = &self.measurement_noise;
        for (name, v, unit) in [
            ("depth_sigma_m", m.depth_sigma_m, "m"),
            ("heading_sigma_rad", m.heading_sigma_rad, "rad"),
            ("dvl_sigma_mps", m.dvl_sigma_mps, "m/s"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(
                    format!("{P}.measurement_noise.{name}"),
                    v,
                    &format!("finite and > 0 {unit}"),
                ));
            }
        }
        let d = self.declination_rad;
        if !(d.is_finite() && d.abs() <= std::f64::consts::PI) {
            return Err(ConfigError::new(
                format!("{P}.declination_rad"),
                d,
                "finite, in [−π, π] rad",
            ));
        }
        if let Some(e) = &self.initial_error {
            for (i, &v) in e.iter().enumerate() {
                if !v.is_finite() {
                    return Err(ConfigError::new(
                        format!("{P}.initial_error[{i}]"),
                        v,
                        &format!("finite {}", UNITS[i]),
                    ));
                }
            }
        }
        if self.mode == Mode::Aided
            && self.linearisation == Linearisation::Frozen
            && self.accel_model == AccelModel::SpecificForce
        {
            // The frozen model omits ∂(Rᵀ g)/∂Θ, the dominant tilt coupling of a specific-force
            // accelerometer: a tilt error is then explained by the gyro/accelerometer biases,
            // whose feedback on the attitude diverges (pitch reached 89° in 60 s in testing).
            return Err(ConfigError::new(
                format!("{P}.linearisation"),
                "\"frozen\"",
                "\"jacobian\" when mode = \"aided\" and accel_model = \"specific_force\"",
            ));
        }
        match (&self.mode, &self.aided) {
            (Mode::Aided, None) => {
                return Err(ConfigError::new(
                    format!("{P}.aided"),
                    "(missing)",
                    "an [estimator.aided] table when mode = \"aided\"",
                ))
            }
            (_, Some(a)) => a.validate(&format!("{P}.aided"))?,
            (Mode::Thesis, None) => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aided::{BiasModel, ColouredError, MeasurementErrorStates};

    #[test]
    fn thesis_values() {
        let c = EstimatorConfig::thesis(0.1);
        c.validate().unwrap();
        assert_eq!(c.p0_diag, [1.0; 9]);
        assert_eq!(c.q_psd_diag, [1e-3; 9]);
        assert_eq!(c.measurement_noise.depth_sigma_m, 0.001);
        assert_eq!(c.measurement_noise.heading_sigma_rad, 0.062);
        assert_eq!(c.measurement_noise.dvl_sigma_mps, 0.003);
        assert_eq!(c.declination_rad, 0.1);
        EstimatorConfig::thesis_aided(0.1).validate().unwrap();
    }

    /// Each bad value is reported with its field path.
    #[test]
    fn validation_names_the_field() {
        type Edit = fn(&mut EstimatorConfig);
        let cases: [(Edit, &str); 14] = [
            (|c| c.gravity_mps2 = 0.0, "estimator.gravity_mps2"),
            (|c| c.p0_diag[4] = 0.0, "estimator.p0_diag[4]"),
            (|c| c.q_psd_diag[8] = -1.0, "estimator.q_psd_diag[8]"),
            (|c| c.q_psd_diag[0] = f64::NAN, "estimator.q_psd_diag[0]"),
            (
                |c| c.imu_noise.gyro_density_radps_per_sqrt_hz = -1.0,
                "estimator.imu_noise.gyro_density_radps_per_sqrt_hz",
            ),
            (
                |c| c.measurement_noise.dvl_sigma_mps = -1.0,
                "estimator.measurement_noise.dvl_sigma_mps",
            ),
            (|c| c.declination_rad = 4.0, "estimator.declination_rad"),
            (
                |c| c.initial_error = Some([0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                "estimator.initial_error[1]",
            ),
            (|c| c.mode = Mode::Aided, "estimator.aided"),
            (
                |c| {
                    *c = EstimatorConfig::thesis_aided(0.0);
                    c.aided.as_mut().unwrap().bias_model = BiasModel::GaussMarkov { tau_s: 0.0 };
                },
                "estimator.aided.bias_model.gauss_markov.tau_s",
            ),
            (
                |c| {
                    *c = EstimatorConfig::thesis_aided(0.0);
                    c.aided.as_mut().unwrap().gyro_bias_p0_sigma_radps = 0.0;
                },
                "estimator.aided.gyro_bias_p0_sigma_radps",
            ),
            (
                |c| {
                    *c = EstimatorConfig::thesis_aided(0.0);
                    c.linearisation = Linearisation::Frozen;
                    c.accel_model = AccelModel::SpecificForce;
                },
                "estimator.linearisation",
            ),
            (
                |c| {
                    *c = EstimatorConfig::thesis_aided(0.0);
                    c.aided.as_mut().unwrap().measurement_errors = Some(errors(0.0, 10.0));
                },
                "estimator.aided.measurement_errors.dvl.stationary_std",
            ),
            (
                |c| {
                    *c = EstimatorConfig::thesis_aided(0.0);
                    let mut e = errors(0.3, 10.0);
                    e.depth.tau_s = f64::INFINITY;
                    c.aided.as_mut().unwrap().measurement_errors = Some(e);
                },
                "estimator.aided.measurement_errors.depth.tau_s",
            ),
        ];
        for (edit, field) in cases {
            let mut c = EstimatorConfig::thesis(0.0);
            edit(&mut c);
            let e = c.validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().starts_with(field));
        }
    }

    fn errors(std: f64, tau_s: f64) -> MeasurementErrorStates {
        let e = ColouredError {
            stationary_std: std,
            tau_s,
        };
        MeasurementErrorStates {
            dvl: e,
            heading: e,
            depth: e,
        }
    }

    #[test]
    fn serde_round_trip_and_unknown_fields() {
        let mut with_errors = EstimatorConfig::thesis_aided(0.05);
        with_errors.aided.as_mut().unwrap().measurement_errors = Some(errors(0.3, 10.0));
        let s = serde_json::to_string(&with_errors).unwrap();
        assert!(s.contains(r#""measurement_errors":{"dvl":{"stationary_std":0.3,"tau_s":10.0}"#));
        assert_eq!(
            serde_json::from_str::<EstimatorConfig>(&s).unwrap(),
            with_errors
        );
        let c = EstimatorConfig::thesis_aided(0.05);
        let s = serde_json::to_string(&c).unwrap();
        assert!(s.contains("\"mode\":\"aided\""));
        assert!(s.contains("\"linearisation\":\"jacobian\""));
        assert!(s.contains("\"accel_model\":\"body_linear\""));
        let back: EstimatorConfig = serde_json::from_str(&s).unwrap();
        assert_eq!(back, c);
        let bad = s.replacen("\"mode\"", "\"typo\":1,\"mode\"", 1);
        assert!(serde_json::from_str::<EstimatorConfig>(&bad).is_err());
        let gm = serde_json::to_string(&BiasModel::GaussMarkov { tau_s: 300.0 }).unwrap();
        assert_eq!(gm, r#"{"gauss_markov":{"tau_s":300.0}}"#);
    }
}
