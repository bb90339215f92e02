//! The sensor suite: plant truth at tick k in, noisy measurements (and the error each sensor
//! added) out.
//!
//! Inputs ([`SensorInputs`]): the plant truth at tick k — sample time `t_s`, `η = [N, E, D, φ,
//! θ, ψ]` (m, rad; NED; ZYX Euler angles), `ν = [u, v, w, p, q, r]` (m/s, rad/s; body x
//! forward, y starboard, z down), `ν̇`, the ice draft at the vehicle (m, 0 = open water), the
//! altitude under the ice (m), the draft a fixed distance ahead (look-ahead sensor), the ice
//! drift velocity (NED, m/s), and the truth at every plant sub-step for the IMU.
//!
//! Outputs ([`SensorOutputs`]): per sensor an `Option` of its sample this tick (the IMU a
//! `Vec`, one per sub-step), each stamped with its sample time, and [`SensorErrors`]: the same
//! samples holding `measurement − truth` field by field (thesis section 4.1,
//! `γ_ε = γ_measured − γ_true`, Figs. 4.1–4.5).
//!
//! What each sensor measures (its truth before the error of eq. 3.2 is added):
//!
//! | sensor | truth | error reference (`errors`) |
//! |---|---|---|
//! | IMU gyro | `[p, q, r]` at each sub-step | same |
//! | IMU accel | `[u̇, v̇, ẇ]` (default) or `v̇ + ω×v − Rᵀ g_n` (see [`AccelOutput`]) | same |
//! | pressure gauge | depth `D = η[2]` | same |
//! | compass | magnetic heading `wrap(ψ − decl)`, reported wrapped to [−π, π) | **true** heading ψ, so the errors show the declination bias `−decl` as in Fig. 4.2 |
//! | DVL | `[u, v, w] − Rᵀ v_ice` (ice track) or `[u, v, w]` (ground) | same (the ice drift is not an error, it is what the DVL measures) |
//! | UHI | radiance eq. 3.5 at the true altitude and draft (no noise, saturated); altitude `a` (eq. 3.6 adds `a_e`) | same |
//! | GPS | `[N, E]`, only when `D < max_depth_m` and the ice draft at the vehicle is 0 | same |
//! | USBL | `[N, E, D]`; per-axis white σ = σ0 + k·|p − p_transponder| | same |
//! | look-ahead | `draft_ahead_m` from the plant | same |
//!
//! Sampling: a sensor with period `n` ticks samples at ticks `k` with `k % n == 0`; its error
//! processes advance once per sample (also while faulted, or while the GPS has no fix), with
//! `h = n Δt` (the IMU: `h = 1/rate`). Ticks must come in order, one after the other. The IMU
//! samples the plant sub-steps of the interval ending at tick k; at tick 0 the plant has no
//! interval yet and may send no sub-steps, and the IMU then emits nothing at tick 0.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{
    period_ticks, samples_per_tick, AccelOutput, ConfigError, DvlTrack, SensorsConfig,
};
use crate::faults::{FaultHook, Sample};
use crate::noise::{ChannelNoise, VectorNoise};
use crate::uhi::{radiance, RadianceParams};

/// The plant truth at the end of one plant sub-step (the IMU samples these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubstepTruth {
    /// Time at the end of the sub-step, s.
    pub t_s: f64,
    /// `η = [N, E, D, φ, θ, ψ]`, m and rad.
    pub eta: [f64; 6],
    /// `ν = [u, v, w, p, q, r]`, m/s and rad/s.
    pub nu: [f64; 6],
    /// `ν̇`, m/s² and rad/s².
    pub nu_dot: [f64; 6],
}

/// The plant truth the sensors see at tick k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorInputs {
    /// Sim time of this truth, s.
    pub t_s: f64,
    /// `η = [N, E, D, φ, θ, ψ]`, m and rad.
    pub eta: [f64; 6],
    /// `ν = [u, v, w, p, q, r]`, m/s and rad/s.
    pub nu: [f64; 6],
    /// `ν̇`, m/s² and rad/s².
    pub nu_dot: [f64; 6],
    /// Ice draft at the vehicle (t of eq. 3.4), m; 0 = open water.
    pub ice_draft_m: f64,
    /// True altitude under the ice (a of eq. 3.4), m.
    pub altitude_m: f64,
    /// Ice draft the look-ahead distance ahead (plant's `draft_ahead_m`), m.
    pub draft_ahead_m: Option<f64>,
    /// Ice drift velocity, NED, m/s.
    pub ice_drift_ned_mps: [f64; 3],
    /// Truth at each plant sub-step of this tick, in time order (IMU).
    pub substeps: Vec<SubstepTruth>,
}

/// One IMU sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Angular rate `[p, q, r]`, rad/s.
    pub gyro_radps: [f64; 3],
    /// Acceleration (see [`AccelOutput`]), body axes, m/s².
    pub accel_mps2: [f64; 3],
}

/// Pressure-gauge depth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Depth (positive down), m.
    pub depth_m: f64,
}

/// Compass heading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Magnetic heading in [−π, π), rad (in `errors`: measured − true heading, wrapped).
    pub heading_rad: f64,
}

/// DVL velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DvlSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Body-frame velocity relative to the tracked surface, m/s.
    pub v_body_mps: [f64; 3],
}

/// UHI radiance and altitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UhiSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Total radiance, saturated at the sensor maximum, W m⁻² sr⁻¹ nm⁻¹.
    pub radiance: f64,
    /// Sunlight term of eq. 3.5, W m⁻² sr⁻¹ nm⁻¹.
    pub sun: f64,
    /// Lamp term of eq. 3.5, W m⁻² sr⁻¹ nm⁻¹.
    pub lamp: f64,
    /// Backscatter β, W m⁻² sr⁻¹ nm⁻¹.
    pub backscatter: f64,
    /// Measured altitude under the ice (eq. 3.6), m.
    pub altitude_m: f64,
}

/// GPS fix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GpsSample {
    /// Sample time, s.
    pub t_s: f64,
    /// `[N, E]`, m.
    pub position_ne_m: [f64; 2],
}

/// USBL fix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UsblSample {
    /// Sample time, s.
    pub t_s: f64,
    /// `[N, E, D]`, m.
    pub position_ned_m: [f64; 3],
    /// The white std of this fix per axis, σ0 + k·range, m (what a USBL reports as quality).
    pub std_m: f64,
}

/// Look-ahead ice sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LookaheadSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Horizontal distance ahead, m (configured).
    pub distance_m: f64,
    /// Ice draft that far ahead, m.
    pub draft_m: f64,
}

/// `measurement − truth` of every sample produced this tick (same types; fields that are not
/// measured, like the look-ahead distance, are 0 unless a fault changed them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorErrors {
    /// IMU errors, one per IMU sample.
    pub imu: Vec<ImuSample>,
    /// Depth error.
    pub depth: Option<DepthSample>,
    /// Heading error against the TRUE heading (includes −declination).
    pub heading: Option<HeadingSample>,
    /// DVL error.
    pub dvl: Option<DvlSample>,
    /// UHI error.
    pub uhi: Option<UhiSample>,
    /// GPS error.
    pub gps: Option<GpsSample>,
    /// USBL error.
    pub usbl: Option<UsblSample>,
    /// Look-ahead error.
    pub lookahead: Option<LookaheadSample>,
}

/// Everything the sensors produce at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorOutputs {
    /// The tick these samples belong to.
    pub tick: u64,
    /// IMU samples of this tick (one per plant sub-step), empty when off or silent.
    pub imu: Vec<ImuSample>,
    /// Pressure-gauge depth.
    pub depth: Option<DepthSample>,
    /// Compass magnetic heading.
    pub heading: Option<HeadingSample>,
    /// DVL velocity.
    pub dvl: Option<DvlSample>,
    /// UHI radiance and altitude.
    pub uhi: Option<UhiSample>,
    /// GPS fix.
    pub gps: Option<GpsSample>,
    /// USBL fix.
    pub usbl: Option<UsblSample>,
    /// Look-ahead ice draft.
    pub lookahead: Option<LookaheadSample>,
    /// What each sensor added: measurement − truth.
    pub errors: SensorErrors,
}

/// A fatal sensor-suite error.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SensorError {
    /// A configuration value out of range.
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// The declination passed to the suite is not a finite angle in [−π, π].
    #[error("sensors declination_rad = {0}: expected a finite angle in [-pi, pi] rad")]
    InvalidDeclination(f64),
    /// A truth input is NaN or infinite.
    #[error("sensors tick {tick}: input {field} = {value} is not finite")]
    NonFiniteInput {
        /// Tick.
        tick: u64,
        /// Input field, e.g. `eta[2]` or `substeps[1].nu[3]`.
        field: String,
        /// The value.
        value: f64,
    },
    /// The plant sent a different number of sub-step truths than the IMU rate needs.
    #[error(
        "sensors tick {tick}: the IMU at imu.rate_hz needs {expected} sub-step truths per tick, \
         got {got}; make the plant's sub-step rate equal sensors.imu.rate_hz"
    )]
    ImuSubsteps {
        /// Tick.
        tick: u64,
        /// Samples per tick the IMU rate implies.
        expected: usize,
        /// Sub-steps received.
        got: usize,
    },
    /// An input an enabled sensor needs is absent.
    #[error("sensors tick {tick}: input {field} is missing; the enabled {sensor} needs it")]
    MissingInput {
        /// Tick.
        tick: u64,
        /// Input field.
        field: &'static str,
        /// Sensor that needs it.
        sensor: &'static str,
    },
    /// `step` was called with a tick other than the one after the previous call.
    #[error("sensors: step called with tick {got}, expected tick {expected}")]
    TickOutOfOrder {
        /// The tick that should have come.
        expected: u64,
        /// The tick that came.
        got: u64,
    },
}

/// Wraps an angle to [−π, π).
pub fn wrap_pi(x: f64) -> f64 {
    use std::f64::consts::PI;
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// `Rᵀ(Θ) v_n`: a NED vector in body axes; `R` is the ZYX body-to-NED rotation (Fossen
/// eq. 2.18, thesis section 2.5) for `Θ = [φ, θ, ψ]`.
pub fn ned_to_body(phi: f64, theta: f64, psi: f64, v_n: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let r = [
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ];
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        *o = r[0][i] * v_n[0] + r[1][i] * v_n[1] + r[2][i] * v_n[2];
    }
    out
}

/// The accelerometer's truth for `output` (see [`AccelOutput`]).
pub fn accel_truth(
    output: AccelOutput,
    eta: &[f64; 6],
    nu: &[f64; 6],
    nu_dot: &[f64; 6],
    g: f64,
) -> [f64; 3] {
    let vdot = [nu_dot[0], nu_dot[1], nu_dot[2]];
    match output {
        AccelOutput::LinearAcceleration => vdot,
        AccelOutput::SpecificForce => {
            let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
            // ω × v = [q w − r v, r u − p w, p v − q u]
            let wxv = [q * w - r * v, r * u - p * w, p * v - q * u];
            let g_b = ned_to_body(eta[3], eta[4], eta[5], [0.0, 0.0, g]);
            [
                vdot[0] + wxv[0] - g_b[0],
                vdot[1] + wxv[1] - g_b[1],
                vdot[2] + wxv[2] - g_b[2],
            ]
        }
    }
}

fn add<const N: usize>(a: [f64; N], b: [f64; N]) -> [f64; N] {
    std::array::from_fn(|i| a[i] + b[i])
}

fn sub<const N: usize>(a: [f64; N], b: [f64; N]) -> [f64; N] {
    std::array::from_fn(|i| a[i] - b[i])
}

/// `measurement − truth`, field by field (time kept).
trait Measured: Sample {
    fn error(&self, truth: &Self) -> Self;
}

macro_rules! impl_sample {
    ($t:ty, scalars: [$($s:ident),*], arrays: [$($a:ident),*]) => {
        impl Sample for $t {
            fn set_t_s(&mut self, t_s: f64) {
                self.t_s = t_s;
            }
            fn fill_nan(&mut self) {
                $(self.$s = f64::NAN;)*
                $(self.$a.iter_mut().for_each(|x| *x = f64::NAN);)*
            }
        }
        impl Measured for $t {
            fn error(&self, truth: &Self) -> Self {
                Self {
                    t_s: self.t_s,
                    $($s: self.$s - truth.$s,)*
                    $($a: sub(self.$a, truth.$a),)*
                }
            }
        }
    };
}

impl_sample!(ImuSample, scalars: [], arrays: [gyro_radps, accel_mps2]);
impl_sample!(DepthSample, scalars: [depth_m], arrays: []);
impl_sample!(DvlSample, scalars: [], arrays: [v_body_mps]);
impl_sample!(UhiSample, scalars: [radiance, sun, lamp, backscatter, altitude_m], arrays: []);
impl_sample!(GpsSample, scalars: [], arrays: [position_ne_m]);
impl_sample!(UsblSample, scalars: [std_m], arrays: [position_ned_m]);
impl_sample!(LookaheadSample, scalars: [distance_m, draft_m], arrays: []);

impl Sample for HeadingSample {
    fn set_t_s(&mut self, t_s: f64) {
        self.t_s = t_s;
    }
    fn fill_nan(&mut self) {
        self.heading_rad = f64::NAN;
    }
}

impl Measured for HeadingSample {
    fn error(&self, truth: &Self) -> Self {
        Self {
            t_s: self.t_s,
            heading_rad: wrap_pi(self.heading_rad - truth.heading_rad),
        }
    }
}

/// Applies the fault to `measured`, returns (output, error) for a sensor's `Option` slots.
fn emit<T: Measured>(
    hook: &mut FaultHook<T>,
    t_s: f64,
    measured: T,
    truth: &T,
) -> (Option<T>, Option<T>) {
    let out = hook.apply(t_s, measured);
    let err = out.as_ref().map(|m| m.error(truth));
    (out, err)
}

#[derive(Debug, Clone)]
struct Imu {
    per_tick: usize,
    gyro: VectorNoise<3>,
    accel: VectorNoise<3>,
    output: AccelOutput,
    g: f64,
    hook: FaultHook<ImuSample>,
}

#[derive(Debug, Clone)]
struct Scalar<T: Sample> {
    period: u64,
    noise: ChannelNoise,
    hook: FaultHook<T>,
}

#[derive(Debug, Clone)]
struct Vector<T: Sample, const N: usize> {
    period: u64,
    noise: VectorNoise<N>,
    hook: FaultHook<T>,
}

#[derive(Debug, Clone)]
struct Uhi {
    period: u64,
    params: RadianceParams,
    altitude: ChannelNoise,
    hook: FaultHook<UhiSample>,
}

/// The sensor suite (pure core): seeded noise state of every enabled sensor.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    config: SensorsConfig,
    declination_rad: f64,
    next_tick: Option<u64>,
    imu: Option<Imu>,
    pressure: Option<Scalar<DepthSample>>,
    compass: Option<Scalar<HeadingSample>>,
    dvl: Option<Vector<DvlSample, 3>>,
    uhi: Option<Uhi>,
    gps: Option<Vector<GpsSample, 2>>,
    usbl: Option<Vector<UsblSample, 3>>,
    lookahead: Option<Scalar<LookaheadSample>>,
}

impl SensorSuite {
    /// A suite for `config`, drawing all noise from the scenario `seed` (see [`crate::seed`]
    /// for the per-channel derivation), with the magnetic declination `declination_rad`
    /// (positive east, e.g. from [`crate::declination_rad`]) the compass is subject to.
    pub fn new(
        config: &SensorsConfig,
        seed: u64,
        declination_rad: f64,
    ) -> Result<Self, SensorError> {
        config.validate()?;
        if !declination_rad.is_finite() || declination_rad.abs() > std::f64::consts::PI {
            return Err(SensorError::InvalidDeclination(declination_rad));
        }
        let dt = config.dt_s;
        let c = config;

        let imu = if c.imu.enabled {
            let per_tick = samples_per_tick("sensors.imu.rate_hz", c.imu.rate_hz, dt)?;
            let h = 1.0 / c.imu.rate_hz;
            Some(Imu {
                per_tick,
                gyro: VectorNoise::new(&c.imu.gyro, h, seed, "imu/gyro", ["p", "q", "r"]),
                accel: VectorNoise::new(&c.imu.accel, h, seed, "imu/accel", ["x", "y", "z"]),
                output: c.imu.accel_output,
                g: c.imu.gravity_mps2,
                hook: FaultHook::new(c.imu.fault),
            })
        } else {
            None
        };

        let pressure = if c.pressure.enabled {
            let period = period_ticks("sensors.pressure.rate_hz", c.pressure.rate_hz, dt)?;
            Some(Scalar {
                period,
                noise: ChannelNoise::new(
                    &c.pressure.noise,
                    period as f64 * dt,
                    seed,
                    "pressure/depth",
                ),
                hook: FaultHook::new(c.pressure.fault),
            })
        } else {
            None
        };

        let compass = if c.compass.enabled {
            let period = period_ticks("sensors.compass.rate_hz", c.compass.rate_hz, dt)?;
            Some(Scalar {
                period,
                noise: ChannelNoise::new(
                    &c.compass.noise,
                    period as f64 * dt,
                    seed,
                    "compass/heading",
                ),
                hook: FaultHook::new(c.compass.fault),
            })
        } else {
            None
        };

        let dvl = if c.dvl.enabled {
            let period = period_ticks("sensors.dvl.rate_hz", c.dvl.rate_hz, dt)?;
            Some(Vector {
                period,
                noise: VectorNoise::new(
                    &c.dvl.noise,
                    period as f64 * dt,
                    seed,
                    "dvl",
                    ["u", "v", "w"],
                ),
                hook: FaultHook::new(c.dvl.fault),
            })
        } else {
            None
        };

        let uhi = if c.uhi.enabled {
            let period = period_ticks("sensors.uhi.rate_hz", c.uhi.rate_hz, dt)?;
            Some(Uhi {
                period,
                params: c.uhi.radiance,
                altitude: ChannelNoise::new(
                    &c.uhi.altitude_noise,
                    period as f64 * dt,
                    seed,
                    "uhi/altitude",
                ),
                hook: FaultHook::new(c.uhi.fault),
            })
        } else {
            None
        };

        let gps = if c.gps.enabled {
            let period = period_ticks("sensors.gps.rate_hz", c.gps.rate_hz, dt)?;
            Some(Vector {
                period,
                noise: VectorNoise::new(&c.gps.noise, period as f64 * dt, seed, "gps", ["n", "e"]),
                hook: FaultHook::new(c.gps.fault),
            })
        } else {
            None
        };

        let usbl = if c.usbl.enabled {
            let period = period_ticks("sensors.usbl.rate_hz", c.usbl.rate_hz, dt)?;
            Some(Vector {
                period,
                noise: VectorNoise::new(
                    &c.usbl.noise,
                    period as f64 * dt,
                    seed,
                    "usbl",
                    ["n", "e", "d"],
                ),
                hook: FaultHook::new(c.usbl.fault),
            })
        } else {
            None
        };

        let lookahead = if c.lookahead.enabled {
            let period = period_ticks("sensors.lookahead.rate_hz", c.lookahead.rate_hz, dt)?;
            Some(Scalar {
                period,
                noise: ChannelNoise::new(
                    &c.lookahead.noise,
                    period as f64 * dt,
                    seed,
                    "lookahead/draft",
                ),
                hook: FaultHook::new(c.lookahead.fault),
            })
        } else {
            None
        };

        Ok(Self {
            config: config.clone(),
            declination_rad,
            next_tick: None,
            imu,
            pressure,
            compass,
            dvl,
            uhi,
            gps,
            usbl,
            lookahead,
        })
    }

    /// The configuration the suite was built with.
    pub fn config(&self) -> &SensorsConfig {
        &self.config
    }

    /// The declination the compass is subject to, rad.
    pub fn declination_rad(&self) -> f64 {
        self.declination_rad
    }

    fn check_inputs(&self, tick: u64, inp: &SensorInputs) -> Result<(), SensorError> {
        let bad = |field: String, value: f64| SensorError::NonFiniteInput { tick, field, value };
        let check = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(name.to_string(), v))
            }
        };
        let check_arr = |prefix: &str, a: &[f64]| {
            for (i, v) in a.iter().enumerate() {
                if !v.is_finite() {
                    return Err(bad(format!("{prefix}[{i}]"), *v));
                }
            }
            Ok(())
        };
        check("t_s", inp.t_s)?;
        check_arr("eta", &inp.eta)?;
        check_arr("nu", &inp.nu)?;
        check_arr("nu_dot", &inp.nu_dot)?;
        check("ice_draft_m", inp.ice_draft_m)?;
        check("altitude_m", inp.altitude_m)?;
        if let Some(d) = inp.draft_ahead_m {
            check("draft_ahead_m", d)?;
        }
        check_arr("ice_drift_ned_mps", &inp.ice_drift_ned_mps)?;
        for (k, s) in inp.substeps.iter().enumerate() {
            // The field's name is formatted only when it is bad (this runs every tick).
            let all_finite = s.t_s.is_finite()
                && [&s.eta[..], &s.nu[..], &s.nu_dot[..]]
                    .iter()
                    .all(|a| a.iter().all(|v| v.is_finite()));
            if !all_finite {
                check(&format!("substeps[{k}].t_s"), s.t_s)?;
                check_arr(&format!("substeps[{k}].eta"), &s.eta)?;
                check_arr(&format!("substeps[{k}].nu"), &s.nu)?;
                check_arr(&format!("substeps[{k}].nu_dot"), &s.nu_dot)?;
            }
        }
        if let Some(imu) = &self.imu {
            // Tick 0 has no plant interval before it (the plant reports no sub-steps then): the
            // IMU emits no sample at tick 0 and its noise does not advance.
            let first_tick_without_interval = tick == 0 && inp.substeps.is_empty();
            if inp.substeps.len() != imu.per_tick && !first_tick_without_interval {
                return Err(SensorError::ImuSubsteps {
                    tick,
                    expected: imu.per_tick,
                    got: inp.substeps.len(),
                });
            }
        }
        if self.lookahead.is_some() && inp.draft_ahead_m.is_none() {
            return Err(SensorError::MissingInput {
                tick,
                field: "draft_ahead_m",
                sensor: "look-ahead ice sensor (sensors.lookahead)",
            });
        }
        Ok(())
    }

    /// Samples every sensor due at `tick` from the truth `inputs`. Ticks must be consecutive.
    /// On error the suite's state is unchanged.
    pub fn step(&mut self, tick: u64, inputs: &SensorInputs) -> Result<SensorOutputs, SensorError> {
        if let Some(expected) = self.next_tick {
            if tick != expected {
                return Err(SensorError::TickOutOfOrder {
                    expected,
                    got: tick,
                });
            }
        }
        self.check_inputs(tick, inputs)?;
        self.next_tick = Some(tick + 1);

        let inp = inputs;
        let t = inp.t_s;
        let eta = &inp.eta;
        let nu = &inp.nu;
        let mut errors = SensorErrors {
            imu: Vec::new(),
            depth: None,
            heading: None,
            dvl: None,
            uhi: None,
            gps: None,
            usbl: None,
            lookahead: None,
        };
        let mut out = SensorOutputs {
            tick,
            imu: Vec::new(),
            depth: None,
            heading: None,
            dvl: None,
            uhi: None,
            gps: None,
            usbl: None,
            lookahead: None,
            errors: errors.clone(),
        };

        if let Some(imu) = &mut self.imu {
            for s in &inp.substeps {
                let truth = ImuSample {
                    t_s: s.t_s,
                    gyro_radps: [s.nu[3], s.nu[4], s.nu[5]],
                    accel_mps2: accel_truth(imu.output, &s.eta, &s.nu, &s.nu_dot, imu.g),
                };
                let measured = ImuSample {
                    t_s: s.t_s,
                    gyro_radps: add(truth.gyro_radps, imu.gyro.sample()),
                    accel_mps2: add(truth.accel_mps2, imu.accel.sample()),
                };
                let (o, e) = emit(&mut imu.hook, s.t_s, measured, &truth);
                out.imu.extend(o);
                errors.imu.extend(e);
            }
        }

        if let Some(p) = self
            .pressure
            .as_mut()
            .filter(|p| tick.is_multiple_of(p.period))
        {
            let truth = DepthSample {
                t_s: t,
                depth_m: eta[2],
            };
            let measured = DepthSample {
                t_s: t,
                depth_m: eta[2] + p.noise.sample(),
            };
            (out.depth, errors.depth) = emit(&mut p.hook, t, measured, &truth);
        }

        if let Some(c) = self
            .compass
            .as_mut()
            .filter(|c| tick.is_multiple_of(c.period))
        {
            // Error reference: the TRUE heading (the declination shows as a bias, Fig. 4.2).
            let truth = HeadingSample {
                t_s: t,
                heading_rad: eta[5],
            };
            let measured = HeadingSample {
                t_s: t,
                heading_rad: wrap_pi(eta[5] - self.declination_rad + c.noise.sample()),
            };
            (out.heading, errors.heading) = emit(&mut c.hook, t, measured, &truth);
        }

        if let Some(d) = self.dvl.as_mut().filter(|d| tick.is_multiple_of(d.period)) {
            let v_body = [nu[0], nu[1], nu[2]];
            let v_true = match self.config.dvl.track {
                DvlTrack::Ice => sub(
                    v_body,
                    ned_to_body(eta[3], eta[4], eta[5], inp.ice_drift_ned_mps),
                ),
                DvlTrack::Ground => v_body,
            };
            let truth = DvlSample {
                t_s: t,
                v_body_mps: v_true,
            };
            let measured = DvlSample {
                t_s: t,
                v_body_mps: add(v_true, d.noise.sample()),
            };
            (out.dvl, errors.dvl) = emit(&mut d.hook, t, measured, &truth);
        }

        if let Some(u) = self.uhi.as_mut().filter(|u| tick.is_multiple_of(u.period)) {
            let r = radiance(&u.params, inp.altitude_m, inp.ice_draft_m);
            let truth = UhiSample {
                t_s: t,
                radiance: r.total,
                sun: r.sun,
                lamp: r.lamp,
                backscatter: r.backscatter,
                altitude_m: inp.altitude_m,
            };
            let measured = UhiSample {
                altitude_m: inp.altitude_m + u.altitude.sample(),
                ..truth.clone()
            };
            (out.uhi, errors.uhi) = emit(&mut u.hook, t, measured, &truth);
        }

        if let Some(g) = self.gps.as_mut().filter(|g| tick.is_multiple_of(g.period)) {
            let noise = g.noise.sample();
            let fix = eta[2] < self.config.gps.max_depth_m && inp.ice_draft_m <= 0.0;
            if fix {
                let truth = GpsSample {
                    t_s: t,
                    position_ne_m: [eta[0], eta[1]],
                };
                let measured = GpsSample {
                    t_s: t,
                    position_ne_m: add(truth.position_ne_m, noise),
                };
                (out.gps, errors.gps) = emit(&mut g.hook, t, measured, &truth);
            }
        }

        if let Some(u) = self.usbl.as_mut().filter(|u| tick.is_multiple_of(u.period)) {
            let c = &self.config.usbl;
            let p = [eta[0], eta[1], eta[2]];
            let d = sub(p, c.transponder_ned_m);
            let range = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let std_m = c.noise.white_std + c.white_std_per_range * range;
            let truth = UsblSample {
                t_s: t,
                position_ned_m: p,
                std_m,
            };
            let measured = UsblSample {
                position_ned_m: add(p, u.noise.sample_scaled_white(std_m)),
                ..truth.clone()
            };
            (out.usbl, errors.usbl) = emit(&mut u.hook, t, measured, &truth);
        }

        if let Some(l) = self
            .lookahead
            .as_mut()
            .filter(|l| tick.is_multiple_of(l.period))
        {
            // Present: check_inputs requires it while the sensor is enabled.
            let draft = inp.draft_ahead_m.unwrap_or(f64::NAN);
            let truth = LookaheadSample {
                t_s: t,
                distance_m: self.config.lookahead.distance_m,
                draft_m: draft,
            };
            let measured = LookaheadSample {
                draft_m: draft + l.noise.sample(),
                ..truth.clone()
            };
            (out.lookahead, errors.lookahead) = emit(&mut l.hook, t, measured, &truth);
        }

        out.errors = errors;
        Ok(out)
    }
}
