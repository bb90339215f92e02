//! The sensor-suite configuration: one struct per sensor, its rate, error model and fault hook.
//!
//! [`SensorsConfig::thesis`] returns the thesis' values (Table 3.2 error parameters, Table 4.1
//! UHI constants) and floe's documented choices where the thesis is silent (rates, GPS, USBL,
//! look-ahead sensor). No struct here implements `Default`: a scenario file states every value.
//!
//! # Rates (defaults of [`SensorsConfig::thesis`] and why)
//!
//! Every rate except the IMU's is a whole fraction of the tick rate (25 Hz at Δt = 0.04 s):
//! the sensor samples at ticks `k` with `k % period_ticks == 0`, `period_ticks = 1/(rate·Δt)`.
//! The IMU rate must be a whole multiple of the tick rate: it samples at every plant sub-step.
//!
//! | sensor | rate | period | why |
//! |---|---|---|---|
//! | IMU (gyro + accelerometer) | 100 Hz | every plant sub-step (4 per tick) | a MEMS/FOG IMU delivers ≥ 100 Hz; the EKF prediction (eq. 3.7) integrates it |
//! | pressure gauge | 25 Hz | 1 tick | strain/quartz gauges sample at tens of Hz; the depth loop sees a fresh depth every tick |
//! | magnetic compass | 25 Hz | 1 tick | fluxgate compasses/AHRS output 10–50 Hz; the heading autopilot runs every tick |
//! | DVL | 5 Hz | 5 ticks | DVL ping rates are 1–10 Hz at ranges of tens of metres; 0.2 s is also the MPC step |
//! | UHI | 25 Hz | 1 tick | the UHI line rate is far higher; the altitude law (eq. 3.10) runs every tick |
//! | GPS | 1 Hz | 25 ticks | the usual receiver output rate |
//! | USBL | 0.25 Hz | 100 ticks | one interrogation cycle every few seconds (two-way travel time plus topside processing); off in the thesis |
//! | look-ahead ice sensor | 5 Hz | 5 ticks | an acoustic beam pinging like the DVL; off by default |

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::faults::FaultConfig;
use crate::noise::NoiseParams;
use crate::uhi::RadianceParams;

/// A configuration value outside its allowed range: names the field, the value, the range and
/// its unit, e.g. `sensors.dvl.rate_hz = -1: expected > 0 Hz`.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// Config path of the field, e.g. `sensors.dvl.rate_hz`.
    pub field: String,
    /// The offending value as written.
    pub value: String,
    /// The allowed range with its unit.
    pub expected: String,
}

impl ConfigError {
    fn new(field: &str, value: f64, expected: String) -> Self {
        Self {
            field: field.to_string(),
            value: format!("{value}"),
            expected,
        }
    }

    /// `value` finite and > 0.
    pub fn check_positive(field: &str, value: f64, unit: &str) -> Result<(), ConfigError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(Self::new(field, value, format!("> 0 {unit}")))
        }
    }

    /// `value` finite and ≥ 0.
    pub fn check_non_negative(field: &str, value: f64, unit: &str) -> Result<(), ConfigError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(Self::new(field, value, format!(">= 0 {unit}")))
        }
    }

    /// `value` finite.
    pub fn check_finite(field: &str, value: f64, unit: &str) -> Result<(), ConfigError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(Self::new(field, value, format!("a finite value in {unit}")))
        }
    }
}

/// Relative tolerance when checking that a rate is a whole fraction/multiple of the tick rate.
const RATE_REL_TOL: f64 = 1e-9;

/// The sample period in ticks of a sensor at `rate_hz` with tick `dt_s`: `1/(rate·Δt)` must be
/// a whole number ≥ 1.
pub fn period_ticks(field: &str, rate_hz: f64, dt_s: f64) -> Result<u64, ConfigError> {
    ConfigError::check_positive(field, rate_hz, "Hz")?;
    let ticks = 1.0 / (rate_hz * dt_s);
    let n = ticks.round();
    if n >= 1.0 && (ticks - n).abs() <= RATE_REL_TOL * n {
        Ok(n as u64)
    } else {
        Err(ConfigError::new(
            field,
            rate_hz,
            format!(
                "a whole fraction of the tick rate {} Hz (tick rate / n, n = 1, 2, ...)",
                1.0 / dt_s
            ),
        ))
    }
}

/// The number of IMU samples per tick at `rate_hz` with tick `dt_s`: `rate·Δt` must be a whole
/// number ≥ 1 (it must equal the plant's sub-steps per tick).
pub fn samples_per_tick(field: &str, rate_hz: f64, dt_s: f64) -> Result<usize, ConfigError> {
    ConfigError::check_positive(field, rate_hz, "Hz")?;
    let per = rate_hz * dt_s;
    let n = per.round();
    if n >= 1.0 && (per - n).abs() <= RATE_REL_TOL * n {
        Ok(n as usize)
    } else {
        Err(ConfigError::new(
            field,
            rate_hz,
            format!(
                "a whole multiple of the tick rate {} Hz (the plant sub-step rate)",
                1.0 / dt_s
            ),
        ))
    }
}

/// What the accelerometer reports (its "truth" before noise).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelOutput {
    /// The body-frame linear acceleration `a = ν̇_1 = [u̇, v̇, ẇ]` that the thesis' EKF takes as
    /// its input `a` in eq. 3.7 (thesis default: no gravity, no transport term).
    LinearAcceleration,
    /// The physical specific force a strapdown accelerometer senses, in body axes:
    /// `f = v̇ + ω × v − Rᵀ(Θ) g_n`, with `v = [u, v, w]`, `ω = [p, q, r]`,
    /// `g_n = [0, 0, g]` (NED, z down) and `R(Θ)` the ZYX body-to-NED rotation, so that
    /// `Rᵀ g_n = g [−sin θ, cos θ sin φ, cos θ cos φ]` and a vehicle at rest and level reads
    /// `f = [0, 0, −g]`. The estimator recovers `v̇ = f − ω × v + Rᵀ g_n`.
    SpecificForce,
}

/// What the DVL's velocity is relative to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DvlTrack {
    /// Looking up, locked on the ice underside: `v_body − Rᵀ(Θ) v_ice_ned`, so a drifting
    /// floe biases it (the under-ice case).
    Ice,
    /// Bottom or water track: the velocity over ground, `v_body` (no current in the plant).
    Ground,
}

/// IMU: gyroscope (p, q, r) and accelerometer, one device with one fault hook.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Whether the IMU produces samples.
    pub enabled: bool,
    /// Sample rate in Hz; a whole multiple of the tick rate equal to the plant's sub-step rate.
    pub rate_hz: f64,
    /// Gyroscope error per axis, rad/s (Table 3.2).
    pub gyro: NoiseParams,
    /// Accelerometer error per axis, m/s² (Table 3.2).
    pub accel: NoiseParams,
    /// What the accelerometer reports.
    pub accel_output: AccelOutput,
    /// g in m/s² for [`AccelOutput::SpecificForce`].
    pub gravity_mps2: f64,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// A scalar sensor: the pressure gauge (depth, m) or the magnetic compass (heading, rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarSensorConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// Error model (Table 3.2 row).
    pub noise: NoiseParams,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// Doppler velocity log (body-frame velocity, m/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DvlConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// Error per axis, m/s (Table 3.2).
    pub noise: NoiseParams,
    /// What the velocity is relative to.
    pub track: DvlTrack,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// Underwater hyperspectral imager (section 3.2.3): radiance (eq. 3.5) and altitude (eq. 3.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UhiConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// Radiance law and constants (eq. 3.5, Table 4.1).
    pub radiance: RadianceParams,
    /// Altitude error a_e of eq. 3.6, m.
    pub altitude_noise: NoiseParams,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// GPS: north/east position fix, only at the surface in open water.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// Error per horizontal axis, m.
    pub noise: NoiseParams,
    /// A fix needs true depth < this (the antenna out of the water), m.
    pub max_depth_m: f64,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// USBL / acoustic position fix of the vehicle (N, E, D) from a transponder at a known place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UsblConfig {
    /// Whether the sensor produces samples.
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// NED position of the topside transceiver, m.
    pub transponder_ned_m: [f64; 3],
    /// Error per axis, m. Its white part is range-dependent:
    /// `σ = noise.white_std + white_std_per_range · range` with `range` the true slant range.
    pub noise: NoiseParams,
    /// k in `σ = σ0 + k·range`, metres of error per metre of slant range (dimensionless).
    pub white_std_per_range: f64,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// Forward-tilted look-ahead ice sensor: the ice draft a fixed distance ahead.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LookaheadConfig {
    /// Whether the sensor produces samples (it then needs the plant's `draft_ahead_m`).
    pub enabled: bool,
    /// Sample rate in Hz, a whole fraction of the tick rate.
    pub rate_hz: f64,
    /// Horizontal look-ahead distance, m; must equal the plant's look-ahead distance (the
    /// truth `draft_ahead_m` comes from the plant); reported with each sample.
    pub distance_m: f64,
    /// Error of the reported draft, m.
    pub noise: NoiseParams,
    /// Optional fault.
    pub fault: Option<FaultConfig>,
}

/// The whole sensor suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsConfig {
    /// The simulation tick Δt, s (0.04 s by default).
    pub dt_s: f64,
    /// Gyroscope + accelerometer.
    pub imu: ImuConfig,
    /// Pressure gauge (depth, m).
    pub pressure: ScalarSensorConfig,
    /// Magnetic compass (magnetic heading, rad).
    pub compass: ScalarSensorConfig,
    /// Doppler velocity log.
    pub dvl: DvlConfig,
    /// Underwater hyperspectral imager.
    pub uhi: UhiConfig,
    /// GPS.
    pub gps: GpsConfig,
    /// USBL position fix.
    pub usbl: UsblConfig,
    /// Look-ahead ice sensor.
    pub lookahead: LookaheadConfig,
}

impl SensorsConfig {
    /// The thesis' sensor suite.
    ///
    /// * Error parameters: Table 3.2 (σ_G, σ_M, μ_M) for the pressure gauge, compass, DVL,
    ///   gyroscope and accelerometer, read as documented in [`crate::noise`].
    /// * UHI: Table 4.1 constants, eq. 3.5 as printed, saturation at 100 (section 4.4.2);
    ///   altitude error (eq. 3.6) Gauss–Markov only, σ_M = 0.2 m and μ = 0.1 1/s, the pressure
    ///   gauge's Markov row (the thesis gives no numbers; "at least as well as a traditional
    ///   altimeter").
    /// * Rates: see the module doc.
    /// * Accelerometer: [`AccelOutput::LinearAcceleration`] (the thesis' EKF input, eq. 3.7).
    /// * DVL: [`DvlTrack::Ice`] (looking up at the ice; no drift in the thesis scenarios).
    /// * GPS (not in the thesis; floe's choice): σ_G = 1.0 m, σ_M = 1.5 m, μ = 0.01 1/s
    ///   (τ = 100 s: a single-frequency receiver's few-metre error that wanders over minutes),
    ///   1 Hz, fix only at true depth < 0.5 m in open water.
    /// * USBL (off in the thesis): transceiver at the NED origin, σ = 0.1 m + 1 % of slant
    ///   range (a compact USBL), no Markov part, every 4 s.
    /// * Look-ahead ice sensor (off): 10 m ahead, σ_G = 0.1 m, σ_M = 0.1 m, μ = 0.1 1/s, 5 Hz.
    ///
    /// This constructor reads the Table 3.2 Gauss–Markov columns literally (reading C of
    /// [`crate::noise`], [`NoiseParams::table_3_2_literal`] at each sensor's own sample interval):
    /// gyro σ = 7.8e-4 rad/s, accelerometer 1.1e-3 m/s², pressure 8.9 mm, compass 2.8 mrad,
    /// DVL 0.026 m/s, UHI altitude 8.9 mm, all with τ = 0.1 s. The thesis presets use it.
    /// GPS, USBL and the look-ahead sensor are not in Table 3.2 and keep the values above.
    pub fn thesis_literal() -> Self {
        let mut c = Self::thesis();
        let lit = |n: NoiseParams, rate_hz: f64| {
            NoiseParams::table_3_2_literal(
                n.white_std,
                n.markov_std,
                n.markov_mu_per_s,
                1.0 / rate_hz,
            )
        };
        c.imu.gyro = lit(c.imu.gyro, c.imu.rate_hz);
        c.imu.accel = lit(c.imu.accel, c.imu.rate_hz);
        c.pressure.noise = lit(c.pressure.noise, c.pressure.rate_hz);
        c.compass.noise = lit(c.compass.noise, c.compass.rate_hz);
        c.dvl.noise = lit(c.dvl.noise, c.dvl.rate_hz);
        c.uhi.altitude_noise = lit(c.uhi.altitude_noise, c.uhi.rate_hz);
        c
    }

    /// The thesis sensor suite with Table 3.2 read as stationary σ_M and μ_M = 1/τ (reading A
    /// of [`crate::noise`]): the same numbers as printed, slowly varying (τ = 10 s) errors.
    pub fn thesis() -> Self {
        Self {
            dt_s: 0.04,
            imu: ImuConfig {
                enabled: true,
                rate_hz: 100.0,
                // Table 3.2, gyroscope: σ_G = 0.0012 rad/s, σ_M = 0.035 rad/s, μ_M = 0.1.
                gyro: NoiseParams::new(0.0012, 0.035, 0.1),
                // Table 3.2, accelerometer: σ_G = 0.007 m/s², σ_M = 0.05 m/s², μ_M = 0.1.
                accel: NoiseParams::new(0.007, 0.05, 0.1),
                accel_output: AccelOutput::LinearAcceleration,
                gravity_mps2: 9.81,
                fault: None,
            },
            pressure: ScalarSensorConfig {
                enabled: true,
                rate_hz: 25.0,
                // Table 3.2, pressure gauge: σ_G = 0.02 m, σ_M = 0.2 m, μ_M = 0.1.
                noise: NoiseParams::new(0.02, 0.2, 0.1),
                fault: None,
            },
            compass: ScalarSensorConfig {
                enabled: true,
                rate_hz: 25.0,
                // Table 3.2, magnetic compass: σ_G = 0.062 rad, σ_M = 0.062 rad, μ_M = 0.1.
                noise: NoiseParams::new(0.062, 0.062, 0.1),
                fault: None,
            },
            dvl: DvlConfig {
                enabled: true,
                rate_hz: 5.0,
                // Table 3.2, DVL: σ_G = 0.005 m/s, σ_M = 0.3 m/s, μ_M = 0.1.
                noise: NoiseParams::new(0.005, 0.3, 0.1),
                track: DvlTrack::Ice,
                fault: None,
            },
            uhi: UhiConfig {
                enabled: true,
                rate_hz: 25.0,
                radiance: RadianceParams::thesis(),
                altitude_noise: NoiseParams::new(0.0, 0.2, 0.1),
                fault: None,
            },
            gps: GpsConfig {
                enabled: true,
                rate_hz: 1.0,
                noise: NoiseParams::new(1.0, 1.5, 0.01),
                max_depth_m: 0.5,
                fault: None,
            },
            usbl: UsblConfig {
                enabled: false,
                rate_hz: 0.25,
                transponder_ned_m: [0.0, 0.0, 0.0],
                noise: NoiseParams::new(0.1, 0.0, 0.1),
                white_std_per_range: 0.01,
                fault: None,
            },
            lookahead: LookaheadConfig {
                enabled: false,
                rate_hz: 5.0,
                distance_m: 10.0,
                noise: NoiseParams::new(0.1, 0.1, 0.1),
                fault: None,
            },
        }
    }

    /// Checks every field (also of disabled sensors, so a scenario never carries a broken
    /// value that surfaces only when the sensor is switched on).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let dt = self.dt_s;
        ConfigError::check_positive("sensors.dt_s", dt, "s")?;

        let imu = &self.imu;
        samples_per_tick("sensors.imu.rate_hz", imu.rate_hz, dt)?;
        imu.gyro.validate("sensors.imu.gyro", "rad/s")?;
        imu.accel.validate("sensors.imu.accel", "m/s^2")?;
        ConfigError::check_positive("sensors.imu.gravity_mps2", imu.gravity_mps2, "m/s^2")?;
        check_fault("sensors.imu.fault", &imu.fault)?;

        for (name, s, unit) in [
            ("pressure", &self.pressure, "m"),
            ("compass", &self.compass, "rad"),
        ] {
            period_ticks(&format!("sensors.{name}.rate_hz"), s.rate_hz, dt)?;
            s.noise.validate(&format!("sensors.{name}.noise"), unit)?;
            check_fault(&format!("sensors.{name}.fault"), &s.fault)?;
        }

        period_ticks("sensors.dvl.rate_hz", self.dvl.rate_hz, dt)?;
        self.dvl.noise.validate("sensors.dvl.noise", "m/s")?;
        check_fault("sensors.dvl.fault", &self.dvl.fault)?;

        period_ticks("sensors.uhi.rate_hz", self.uhi.rate_hz, dt)?;
        self.uhi.radiance.validate("sensors.uhi.radiance")?;
        self.uhi
            .altitude_noise
            .validate("sensors.uhi.altitude_noise", "m")?;
        check_fault("sensors.uhi.fault", &self.uhi.fault)?;

        period_ticks("sensors.gps.rate_hz", self.gps.rate_hz, dt)?;
        self.gps.noise.validate("sensors.gps.noise", "m")?;
        ConfigError::check_non_negative("sensors.gps.max_depth_m", self.gps.max_depth_m, "m")?;
        check_fault("sensors.gps.fault", &self.gps.fault)?;

        let u = &self.usbl;
        period_ticks("sensors.usbl.rate_hz", u.rate_hz, dt)?;
        for (i, x) in u.transponder_ned_m.iter().enumerate() {
            ConfigError::check_finite(&format!("sensors.usbl.transponder_ned_m[{i}]"), *x, "m")?;
        }
        u.noise.validate("sensors.usbl.noise", "m")?;
        ConfigError::check_non_negative(
            "sensors.usbl.white_std_per_range",
            u.white_std_per_range,
            "m/m",
        )?;
        check_fault("sensors.usbl.fault", &u.fault)?;

        let l = &self.lookahead;
        period_ticks("sensors.lookahead.rate_hz", l.rate_hz, dt)?;
        ConfigError::check_positive("sensors.lookahead.distance_m", l.distance_m, "m")?;
        l.noise.validate("sensors.lookahead.noise", "m")?;
        check_fault("sensors.lookahead.fault", &l.fault)?;
        Ok(())
    }
}

fn check_fault(path: &str, fault: &Option<FaultConfig>) -> Result<(), ConfigError> {
    match fault {
        Some(f) => ConfigError::check_finite(&format!("{path}.from_s"), f.from_s, "s"),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_config_is_valid_and_round_trips_through_json() {
        let c = SensorsConfig::thesis();
        c.validate().unwrap();
        let s = serde_json::to_string(&c).unwrap();
        let back: SensorsConfig = serde_json::from_str(&s).unwrap();
        assert_eq!(back, c);
    }

    /// Each row: a mutation of the thesis config and the exact message it must produce.
    #[test]
    fn invalid_values_name_field_value_and_range() {
        type Mutation = fn(&mut SensorsConfig);
        let cases: [(Mutation, &str); 7] = [
            (
                |c| c.dvl.rate_hz = -1.0,
                "sensors.dvl.rate_hz = -1: expected > 0 Hz",
            ),
            (
                |c| c.dvl.rate_hz = 3.0,
                "sensors.dvl.rate_hz = 3: expected a whole fraction of the tick rate 25 Hz (tick rate / n, n = 1, 2, ...)",
            ),
            (
                |c| c.imu.rate_hz = 30.0,
                "sensors.imu.rate_hz = 30: expected a whole multiple of the tick rate 25 Hz (the plant sub-step rate)",
            ),
            (
                |c| c.pressure.noise.white_std = -0.1,
                "sensors.pressure.noise.white_std = -0.1: expected >= 0 m",
            ),
            (
                |c| c.compass.noise.markov_mu_per_s = 0.0,
                "sensors.compass.noise.markov_mu_per_s = 0: expected > 0 1/s",
            ),
            (
                |c| c.usbl.transponder_ned_m[2] = f64::NAN,
                "sensors.usbl.transponder_ned_m[2] = NaN: expected a finite value in m",
            ),
            (
                |c| c.uhi.radiance.max_radiance = 0.0,
                "sensors.uhi.radiance.max_radiance = 0: expected > 0 W m^-2 sr^-1 nm^-1",
            ),
        ];
        for (mutate, msg) in cases {
            let mut c = SensorsConfig::thesis();
            mutate(&mut c);
            assert_eq!(c.validate().unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn periods_of_thesis_rates() {
        let c = SensorsConfig::thesis();
        assert_eq!(period_ticks("x", c.dvl.rate_hz, c.dt_s).unwrap(), 5);
        assert_eq!(period_ticks("x", c.gps.rate_hz, c.dt_s).unwrap(), 25);
        assert_eq!(period_ticks("x", c.usbl.rate_hz, c.dt_s).unwrap(), 100);
        assert_eq!(samples_per_tick("x", c.imu.rate_hz, c.dt_s).unwrap(), 4);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let mut v = serde_json::to_value(SensorsConfig::thesis()).unwrap();
        v["dvl"]["rate"] = serde_json::json!(5.0);
        let e = serde_json::from_value::<SensorsConfig>(v).unwrap_err();
        assert!(e.to_string().contains("unknown field `rate`"), "{e}");
    }
}
