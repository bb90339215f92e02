//! # floe-estimator — the navigation filter (pure core)
//!
//! The sensor-based EKF of the thesis, section 3.2.4 ("Extended Kalman filter
//! implementation"), and an aided variant beyond it (Fig. 4.27).
//!
//! * **State** `x = [p, Θ, v]`: NED position `p = [N, E, D]` \[m\], Euler angles
//!   `Θ = [φ, θ, ψ]` \[rad\] (ZYX), body velocity `v = [u, v, w]` [m/s] (eq. 3.7). Aided mode
//!   appends the gyro and accelerometer biases `b_g` [rad/s], `b_a` [m/s²] ([`aided`]), and
//!   optionally the coloured DVL, compass and pressure-gauge errors (20 states).
//! * **Inputs** (per tick, [`EstimatorInputs`]): the IMU samples of the tick (gyro `ω`
//!   [rad/s] and accelerometer `a` [m/s²], body frame, 100 Hz, batched 4 per 0.04 s tick) are
//!   the *inputs* of the model (`ṗ = R(Θ) v`, `Θ̇ = T(Θ) ω`, `v̇ = a`); depth \[m\], magnetic
//!   heading \[rad\] and DVL body velocity [m/s] are the measurements of eq. 3.9; USBL/GPS
//!   position fixes \[m\] are measurements in aided mode.
//! * **Multi-rate**: every sample carries its own time. Within a step the filter predicts to
//!   each IMU sample and applies each measurement at its own time, all in time order (an IMU
//!   sample before a measurement at the same time); over a step the IMU input is linearly
//!   interpolated between consecutive samples (held after the last one).
//! * **Output** ([`Estimate`]): the 12 states of "Signal syntheses": `η̂ = [N, E, D, φ, θ, ψ]`
//!   and `ν̂ = [u, v, w, p, q, r]` with `p, q, r` the latest gyro sample (bias-corrected in
//!   aided mode), the covariance diagonal, and the innovation and NIS of each update.
//! * **Numerics**: [`discretise`] (closed form for the thesis' nilpotent `A`, Van Loan by
//!   Padé expm as the reference, scaled series otherwise), [`ekf`] (Table 2.1 with Joseph
//!   form, symmetrisation and Cholesky checks), [`kinematics`] (eq. 2.25–2.29 and Jacobian
//!   blocks). Fixed-size `nalgebra` matrices, no heap allocation per predict or update.
//!
//! ## Choices and deviations from the thesis
//!
//! * **Initial state**: the given (true) initial state plus the optional
//!   [`EstimatorConfig::initial_error`]; the thesis starts the filter at waypoint 1 while the
//!   vehicle starts at N = 225, E = 50 (an unmodelled initial error).
//! * **Q** (`10⁻³ I`) is read as a continuous-time PSD and discretised by Van Loan (Table 2.1's
//!   `Γ Q Γᵀ` would scale it by `h²`); an optional IMU white-noise term maps gyro and
//!   accelerometer noise through `B(Θ)`.
//! * **Linearisation**: [`Linearisation::Frozen`] (default, the thesis: `R(Θ̂)`, `T(Θ̂)` held,
//!   `A² = 0`, closed form) or [`Linearisation::Jacobian`] (full EKF Jacobian, not nilpotent;
//!   needed for a statistically consistent filter). State propagation is the midpoint rule,
//!   i.e. eq. 3.7 frozen at the midpoint attitude rather than at `Θ̂` (second instead of
//!   first order).
//! * **Position fixes** are fused only in aided mode; the thesis filter counts and ignores
//!   them. Aided mode with the frozen linearisation and the specific-force accelerometer is
//!   rejected by validation (it diverges).
//! * **Output rates** `p, q, r` are the latest gyro sample, minus `b̂_g` in aided mode.
//! * **Coloured measurement errors** (aided mode, optional): the thesis' `R` treats every
//!   measurement error as white, while its sensors carry Gauss–Markov errors (Table 3.2) far
//!   larger than `R` (DVL 0.3 m/s against 0.003 m/s). [`AidedConfig::measurement_errors`]
//!   makes them filter states, so that USBL fixes correct the DVL error and the covariance
//!   stays honest ([`aided`]).
//!
//! **Architecture invariant:** this crate knows nothing about the bus; the optional `shell`
//! feature is the only part that does. It depends on no other service crate: its input types
//! are its own and the lead maps the bus schemas onto them.

pub mod aided;
pub mod config;
pub mod discretise;
pub mod ekf;
pub mod error;
pub mod kinematics;

pub use aided::{AidedConfig, BiasModel, ColouredError, MeasurementErrorStates};
pub use config::{AccelModel, EstimatorConfig, ImuNoise, Linearisation, MeasurementNoise, Mode};
pub use error::{ConfigError, EstimatorError, Stage};

use ekf::{
    BiasParams, ErrorStateParams, Filter, ImuInput, Model, BA_IDX, BG_IDX, DEPTH_ERR_IDX,
    DVL_ERR_IDX, HEADING_ERR_IDX, P_IDX, THETA_IDX, V_IDX,
};
use kinematics::wrap_angle;
use nalgebra::{DMatrix, SMatrix, SVector, Vector1, Vector3};
use serde::{Deserialize, Serialize};

/// One IMU sample (body frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Sample time \[s\].
    pub t_s: f64,
    /// Angular rate `[p, q, r]` [rad/s].
    pub gyro_radps: [f64; 3],
    /// `v̇` (body-linear model) or specific force (specific-force model) [m/s²].
    pub accel_mps2: [f64; 3],
}

/// A time-stamped measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timed<T> {
    /// Sample time \[s\].
    pub t_s: f64,
    pub value: T,
}

/// A USBL or GPS position fix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PositionFix {
    /// Sample time \[s\].
    pub t_s: f64,
    /// Position `[N, E, D]` \[m\].
    pub ned_m: [f64; 3],
    /// Standard deviation of each component \[m\] (> 0).
    pub sigma_m: [f64; 3],
}

/// Everything the estimator receives in one tick.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimatorInputs {
    /// IMU samples of the tick, strictly increasing in time.
    pub imu: Vec<ImuSample>,
    /// Pressure-gauge depth \[m\].
    pub depth: Option<Timed<f64>>,
    /// Magnetic-compass heading `ψ_m = ψ − D` \[rad\] (any 2π branch).
    pub heading: Option<Timed<f64>>,
    /// DVL velocity `[u, v, w]` [m/s], body frame.
    pub dvl: Option<Timed<[f64; 3]>>,
    /// USBL/GPS fix (fused in aided mode only).
    pub position_fix: Option<PositionFix>,
}

/// The initial state: the vehicle's true start (see [`EstimatorConfig::thesis`] for why not
/// waypoint 1); [`EstimatorConfig::initial_error`] is added to it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InitialEstimate {
    /// Time of the initial state \[s\].
    pub t_s: f64,
    /// `η₀ = [N, E, D, φ, θ, ψ]` [m, rad].
    pub eta: [f64; 6],
    /// `v₀ = [u, v, w]` [m/s], body frame.
    pub v_body_mps: [f64; 3],
}

/// Which measurement an [`UpdateReport`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementKind {
    Depth,
    Heading,
    Dvl,
    PositionFix,
}

/// The innovation of one update, for consistency checks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpdateReport {
    pub kind: MeasurementKind,
    /// Measurement time \[s\].
    pub t_s: f64,
    /// Degrees of freedom (1 or 3).
    pub dof: u8,
    /// Innovation `ν = y − H x̄` (heading wrapped to `(−π, π]`); unused entries are 0.
    pub innovation: [f64; 3],
    /// Normalised innovation squared `νᵀ S⁻¹ ν`, χ²(dof) for a consistent filter.
    pub nis: f64,
}

/// The estimator output of one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub tick: u64,
    /// Time of the estimate \[s\] (the latest sample processed).
    pub t_s: f64,
    /// `η̂ = [N, E, D, φ, θ, ψ]` [m, rad], angles in `(−π, π]`.
    pub eta: [f64; 6],
    /// `ν̂ = [u, v, w, p, q, r]` [m/s, rad/s]; `p, q, r` are the latest gyro sample minus the
    /// estimated gyro bias (0 before the first IMU sample).
    pub nu: [f64; 6],
    /// Diagonal of `P̂` in state order (9, 15 or 20 values), units squared.
    pub cov_diag: Vec<f64>,
    /// The updates of this step, in the order applied.
    pub updates: Vec<UpdateReport>,
    /// `b̂_g` [rad/s] (aided mode).
    pub gyro_bias_radps: Option<[f64; 3]>,
    /// `b̂_a` [m/s²] (aided mode).
    pub accel_bias_mps2: Option<[f64; 3]>,
    /// Position fixes received but not fused this step (thesis mode has no position state
    /// aiding).
    pub ignored_position_fixes: u32,
}

#[derive(Debug, Clone, PartialEq)]
// One long-lived value per estimator, never moved in the hot path: the size difference
// (3.7 kB against 0.9 kB) costs nothing, while a Box would add an indirection per step.
#[allow(clippy::large_enum_variant)]
enum Core {
    Thesis(Filter<9>),
    Aided(Filter<15>),
    /// Aided with the coloured measurement errors as states ([`aided`]).
    AidedErrors(Filter<20>),
}

macro_rules! with_filter {
    ($self:expr, $f:ident => $body:expr) => {
        match &mut $self.core {
            Core::Thesis($f) => $body,
            Core::Aided($f) => $body,
            Core::AidedErrors($f) => $body,
        }
    };
}

macro_rules! with_filter_ref {
    ($self:expr, $f:ident => $body:expr) => {
        match &$self.core {
            Core::Thesis($f) => $body,
            Core::Aided($f) => $body,
            Core::AidedErrors($f) => $body,
        }
    };
}

/// A time difference below this is "the same time" \[s\] (far below any sample period, far
/// above the round-off of `tick · Δt`).
const TIME_EPS_S: f64 = 1e-9;

/// The navigation estimator (see the crate documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimator {
    core: Core,
    compensate_declination: bool,
    declination_rad: f64,
    r_depth: f64,
    r_heading: f64,
    r_dvl: f64,
}

enum Event {
    Depth(Timed<f64>),
    Heading(Timed<f64>),
    Dvl(Timed<[f64; 3]>),
    Fix(PositionFix),
}

impl Event {
    fn t_s(&self) -> f64 {
        match self {
            Event::Depth(m) | Event::Heading(m) => m.t_s,
            Event::Dvl(m) => m.t_s,
            Event::Fix(m) => m.t_s,
        }
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Estimator {
    /// Builds the filter at `initial` (+ `config.initial_error`) with `P₀` of the config.
    pub fn new(config: &EstimatorConfig, initial: InitialEstimate) -> Result<Self, EstimatorError> {
        config.validate()?;
        let mut x9 = [0.0; 9];
        x9[..6].copy_from_slice(&initial.eta);
        x9[6..].copy_from_slice(&initial.v_body_mps);
        if !initial.t_s.is_finite() || !x9.iter().all(|v| v.is_finite()) {
            return Err(EstimatorError::NonFinite {
                tick: 0,
                what: format!("initial estimate {initial:?}"),
            });
        }
        if let Some(e) = &config.initial_error {
            for (x, e) in x9.iter_mut().zip(e) {
                *x += e;
            }
        }
        let model = |bias, errors| Model {
            accel: config.accel_model,
            linearisation: config.linearisation,
            g: config.gravity_mps2,
            q_nav: config.q_psd_diag,
            q_gyro: config.imu_noise.gyro_density_radps_per_sqrt_hz.powi(2),
            q_accel: config.imu_noise.accel_density_mps2_per_sqrt_hz.powi(2),
            bias,
            errors,
        };
        let core = match (config.mode, &config.aided) {
            (Mode::Aided, Some(a)) => {
                let bias = BiasParams {
                    beta: a.bias_model.beta_per_s(),
                    q_bg: a.gyro_bias_density_radps_per_sqrt_s.powi(2),
                    q_ba: a.accel_bias_density_mps2_per_sqrt_s.powi(2),
                };
                // x₀ = [x9, 0 …] and P₀ = diag(p0_diag, σ_bg², σ_ba², σ_ε²) in N states.
                fn start<const N: usize>(
                    x9: &[f64; 9],
                    config: &EstimatorConfig,
                    a: &AidedConfig,
                ) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
                    let mut x = SVector::<f64, N>::zeros();
                    let mut p0 = SMatrix::<f64, N, N>::zeros();
                    for i in 0..9 {
                        x[i] = x9[i];
                        p0[(i, i)] = config.p0_diag[i];
                    }
                    for i in 0..3 {
                        p0[(BG_IDX + i, BG_IDX + i)] = a.gyro_bias_p0_sigma_radps.powi(2);
                        p0[(BA_IDX + i, BA_IDX + i)] = a.accel_bias_p0_sigma_mps2.powi(2);
                    }
                    if let (Some(m), true) = (&a.measurement_errors, N > DVL_ERR_IDX) {
                        for (j, e) in m.states().iter().enumerate() {
                            p0[(DVL_ERR_IDX + j, DVL_ERR_IDX + j)] = e.stationary_std.powi(2);
                        }
                    }
                    (x, p0)
                }
                match &a.measurement_errors {
                    None => {
                        let (x, p0) = start::<15>(&x9, config, a);
                        Core::Aided(Filter::new(x, p0, initial.t_s, model(Some(bias), None))?)
                    }
                    Some(m) => {
                        let states = m.states();
                        let errors = ErrorStateParams {
                            beta: states.map(|e| e.beta_per_s()),
                            q: states.map(|e| e.psd()),
                        };
                        let (x, p0) = start::<20>(&x9, config, a);
                        let model = model(Some(bias), Some(errors));
                        Core::AidedErrors(Filter::new(x, p0, initial.t_s, model)?)
                    }
                }
            }
            _ => {
                let x = SVector::<f64, 9>::from_column_slice(&x9);
                let p0 = SMatrix::<f64, 9, 9>::from_diagonal(&SVector::from(config.p0_diag));
                Core::Thesis(Filter::new(x, p0, initial.t_s, model(None, None))?)
            }
        };
        let m = &config.measurement_noise;
        Ok(Self {
            core,
            compensate_declination: config.compensate_declination,
            declination_rad: config.declination_rad,
            r_depth: m.depth_sigma_m.powi(2),
            r_heading: m.heading_sigma_rad.powi(2),
            r_dvl: m.dvl_sigma_mps.powi(2),
        })
    }

    /// One tick: all IMU samples and measurements of `inputs`, in time order.
    pub fn step(
        &mut self,
        tick: u64,
        inputs: &EstimatorInputs,
    ) -> Result<Estimate, EstimatorError> {
        for (i, s) in inputs.imu.iter().enumerate() {
            check_imu(tick, i, s)?;
            if i > 0 && s.t_s <= inputs.imu[i - 1].t_s {
                return Err(EstimatorError::InvalidInput {
                    tick,
                    what: format!("imu[{i}].t_s"),
                    reason: format!(
                        "{} s is not after imu[{}].t_s = {} s",
                        s.t_s,
                        i - 1,
                        inputs.imu[i - 1].t_s
                    ),
                });
            }
        }
        // Measurements of the step, sorted by time; ties keep the order depth, heading, DVL,
        // fix (a stable insertion sort of at most four events, no allocation).
        let mut events: [Option<Event>; 4] = [
            inputs.depth.map(Event::Depth),
            inputs.heading.map(Event::Heading),
            inputs.dvl.map(Event::Dvl),
            inputs.position_fix.map(Event::Fix),
        ];
        for e in events.iter().flatten() {
            check_event(tick, e)?;
        }
        for i in 1..events.len() {
            let mut j = i;
            while j > 0 {
                let key = |e: &Option<Event>| e.as_ref().map_or(f64::INFINITY, Event::t_s);
                if key(&events[j - 1]) > key(&events[j]) {
                    events.swap(j - 1, j);
                    j -= 1;
                } else {
                    break;
                }
            }
        }
        let mut updates = Vec::with_capacity(4);
        let mut ignored = 0_u32;
        let mut imu_iter = inputs.imu.iter().peekable();
        let mut ev_iter = events.iter().flatten().peekable();
        loop {
            let take_imu = match (imu_iter.peek(), ev_iter.peek()) {
                (Some(s), Some(e)) => s.t_s <= e.t_s() + TIME_EPS_S,
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if take_imu {
                if let Some(s) = imu_iter.next() {
                    self.predict_checked(tick, s)?;
                }
            } else if let Some(e) = ev_iter.next() {
                let next = imu_iter.peek().copied();
                match self.apply(tick, e, next)? {
                    Some(r) => updates.push(r),
                    None => ignored += 1,
                }
            }
        }
        Ok(self.estimate(tick, updates, ignored))
    }

    fn predict_checked(&mut self, tick: u64, s: &ImuSample) -> Result<(), EstimatorError> {
        self.propagate_to(tick, s.t_s, "IMU sample", Some(s))?;
        let u = imu_input(s);
        with_filter!(self, f => f.last_imu = Some((s.t_s, u)));
        Ok(())
    }

    /// Predicts to the time of one IMU sample (input interpolated from the previous sample),
    /// then holds it as the latest input.
    pub fn predict(&mut self, tick: u64, imu: &ImuSample) -> Result<(), EstimatorError> {
        check_imu(tick, 0, imu)?;
        self.predict_checked(tick, imu)
    }

    /// Propagates to `t_s`; `next` is the following IMU sample if known (interpolation),
    /// otherwise the latest sample is held.
    fn propagate_to(
        &mut self,
        tick: u64,
        t_s: f64,
        what: &'static str,
        next: Option<&ImuSample>,
    ) -> Result<(), EstimatorError> {
        with_filter!(self, f => {
            let h = t_s - f.t_s;
            if h < -TIME_EPS_S {
                return Err(EstimatorError::OutOfOrder { tick, what, t_s, filter_t_s: f.t_s });
            }
            if h <= TIME_EPS_S {
                return Ok(());
            }
            let t_mid = f.t_s + 0.5 * h;
            let u = match (f.last_imu, next) {
                (Some((ta, ua)), Some(b)) if b.t_s > ta => {
                    let s = ((t_mid - ta) / (b.t_s - ta)).clamp(0.0, 1.0);
                    ua.lerp(&imu_input(b), s)
                }
                (Some((_, ua)), _) => ua,
                (None, Some(b)) => imu_input(b),
                (None, None) => ImuInput::ZERO,
            };
            f.propagate(tick, h, &u)?;
            // Land exactly on the sample time (no drift of a float sum of steps).
            f.t_s = t_s;
            Ok(())
        })
    }

    fn apply(
        &mut self,
        tick: u64,
        e: &Event,
        next: Option<&ImuSample>,
    ) -> Result<Option<UpdateReport>, EstimatorError> {
        match e {
            Event::Depth(m) => self.depth_update(tick, m, next).map(Some),
            Event::Heading(m) => self.heading_update(tick, m, next).map(Some),
            Event::Dvl(m) => self.dvl_update(tick, m, next).map(Some),
            Event::Fix(m) => self.fix_update(tick, m, next),
        }
    }

    fn depth_update(
        &mut self,
        tick: u64,
        m: &Timed<f64>,
        next: Option<&ImuSample>,
    ) -> Result<UpdateReport, EstimatorError> {
        self.propagate_to(tick, m.t_s, "depth", next)?;
        let r = self.r_depth;
        with_filter!(self, f => {
            let nu = m.value - f.x[P_IDX + 2] - f.measurement_error(DEPTH_ERR_IDX);
            let (idx, err) = ([P_IDX + 2], [DEPTH_ERR_IDX]);
            let nis = f.update_measurement(tick, Stage::DepthUpdate, idx, err, Vector1::new(nu), Vector1::new(r))?;
            Ok(report(MeasurementKind::Depth, m.t_s, &[nu], nis))
        })
    }

    fn heading_update(
        &mut self,
        tick: u64,
        m: &Timed<f64>,
        next: Option<&ImuSample>,
    ) -> Result<UpdateReport, EstimatorError> {
        self.propagate_to(tick, m.t_s, "heading", next)?;
        let r = self.r_heading;
        // ψ = ψ_m + D when compensating (section 3.2.2); ψ_m otherwise (Fig. 4.2's bias).
        let y = if self.compensate_declination {
            m.value + self.declination_rad
        } else {
            m.value
        };
        with_filter!(self, f => {
            let nu = wrap_angle(y - f.x[THETA_IDX + 2] - f.measurement_error(HEADING_ERR_IDX));
            let (idx, err) = ([THETA_IDX + 2], [HEADING_ERR_IDX]);
            let nis = f.update_measurement(tick, Stage::HeadingUpdate, idx, err, Vector1::new(nu), Vector1::new(r))?;
            Ok(report(MeasurementKind::Heading, m.t_s, &[nu], nis))
        })
    }

    fn dvl_update(
        &mut self,
        tick: u64,
        m: &Timed<[f64; 3]>,
        next: Option<&ImuSample>,
    ) -> Result<UpdateReport, EstimatorError> {
        self.propagate_to(tick, m.t_s, "DVL", next)?;
        let r = Vector3::repeat(self.r_dvl);
        with_filter!(self, f => {
            let e = |i: usize| f.measurement_error(DVL_ERR_IDX + i);
            let nu = Vector3::from(m.value)
                - Vector3::new(f.x[V_IDX] + e(0), f.x[V_IDX + 1] + e(1), f.x[V_IDX + 2] + e(2));
            let idx = [V_IDX, V_IDX + 1, V_IDX + 2];
            let err = [DVL_ERR_IDX, DVL_ERR_IDX + 1, DVL_ERR_IDX + 2];
            let nis = f.update_measurement(tick, Stage::DvlUpdate, idx, err, nu, r)?;
            Ok(report(MeasurementKind::Dvl, m.t_s, nu.as_slice(), nis))
        })
    }

    fn fix_update(
        &mut self,
        tick: u64,
        m: &PositionFix,
        next: Option<&ImuSample>,
    ) -> Result<Option<UpdateReport>, EstimatorError> {
        if let Core::Thesis(_) = self.core {
            return Ok(None);
        }
        self.propagate_to(tick, m.t_s, "position fix", next)?;
        let r = Vector3::from(m.sigma_m.map(|s| s * s));
        with_filter!(self, f => {
            let nu = Vector3::from(m.ned_m) - Vector3::new(f.x[P_IDX], f.x[P_IDX + 1], f.x[P_IDX + 2]);
            let nis = f.update(tick, Stage::PositionFixUpdate, [P_IDX, P_IDX + 1, P_IDX + 2], nu, r)?;
            Ok(Some(report(MeasurementKind::PositionFix, m.t_s, nu.as_slice(), nis)))
        })
    }

    /// Pressure-gauge update at `m.t_s` (predicting there with the latest IMU sample held).
    pub fn update_depth(
        &mut self,
        tick: u64,
        m: &Timed<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        check_event(tick, &Event::Depth(*m))?;
        self.depth_update(tick, m, None)
    }

    /// Compass update with the magnetic heading `m.value` \[rad\].
    pub fn update_heading(
        &mut self,
        tick: u64,
        m: &Timed<f64>,
    ) -> Result<UpdateReport, EstimatorError> {
        check_event(tick, &Event::Heading(*m))?;
        self.heading_update(tick, m, None)
    }

    /// DVL update with the body velocity `m.value` [m/s].
    pub fn update_dvl(
        &mut self,
        tick: u64,
        m: &Timed<[f64; 3]>,
    ) -> Result<UpdateReport, EstimatorError> {
        check_event(tick, &Event::Dvl(*m))?;
        self.dvl_update(tick, m, None)
    }

    /// Position-fix update; `Ok(None)` in thesis mode (not fused).
    pub fn update_position_fix(
        &mut self,
        tick: u64,
        m: &PositionFix,
    ) -> Result<Option<UpdateReport>, EstimatorError> {
        check_event(tick, &Event::Fix(*m))?;
        self.fix_update(tick, m, None)
    }

    /// Time of the estimate \[s\].
    pub fn time_s(&self) -> f64 {
        with_filter_ref!(self, f => f.t_s)
    }

    /// The state vector (9, 15 or 20 values, state order).
    pub fn state(&self) -> Vec<f64> {
        with_filter_ref!(self, f => f.x.as_slice().to_vec())
    }

    /// The full covariance `P̂` (9×9, 15×15 or 20×20).
    pub fn covariance(&self) -> DMatrix<f64> {
        with_filter_ref!(self, f => DMatrix::from_column_slice(f.p.nrows(), f.p.ncols(), f.p.as_slice()))
    }

    /// The current estimate as an [`Estimate`] (no updates listed).
    pub fn current(&self, tick: u64) -> Estimate {
        self.estimate(tick, Vec::new(), 0)
    }

    fn estimate(&self, tick: u64, updates: Vec<UpdateReport>, ignored: u32) -> Estimate {
        with_filter_ref!(self, f => {
            let rates = f.last_imu.map_or(Vector3::zeros(), |(_, u)| u.gyro - f.gyro_bias());
            let x = &f.x;
            let bias = |i: usize| [x[i], x[i + 1], x[i + 2]];
            let aided = !matches!(self.core, Core::Thesis(_));
            Estimate {
                tick,
                t_s: f.t_s,
                eta: [x[0], x[1], x[2], x[3], x[4], x[5]],
                nu: [x[6], x[7], x[8], rates.x, rates.y, rates.z],
                cov_diag: f.p.diagonal().as_slice().to_vec(),
                updates,
                gyro_bias_radps: aided.then(|| bias(BG_IDX)),
                accel_bias_mps2: aided.then(|| bias(BA_IDX)),
                ignored_position_fixes: ignored,
            }
        })
    }
}

fn imu_input(s: &ImuSample) -> ImuInput {
    ImuInput {
        gyro: Vector3::from(s.gyro_radps),
        accel: Vector3::from(s.accel_mps2),
    }
}

fn report(kind: MeasurementKind, t_s: f64, nu: &[f64], nis: f64) -> UpdateReport {
    let mut innovation = [0.0; 3];
    innovation[..nu.len()].copy_from_slice(nu);
    UpdateReport {
        kind,
        t_s,
        dof: nu.len() as u8,
        innovation,
        nis,
    }
}

fn check_imu(tick: u64, i: usize, s: &ImuSample) -> Result<(), EstimatorError> {
    if !s.t_s.is_finite() || !finite3(&s.gyro_radps) || !finite3(&s.accel_mps2) {
        return Err(EstimatorError::NonFinite {
            tick,
            what: format!("imu[{i}] sample {s:?}"),
        });
    }
    Ok(())
}

fn check_event(tick: u64, e: &Event) -> Result<(), EstimatorError> {
    let (what, ok) = match e {
        Event::Depth(m) => ("depth", m.t_s.is_finite() && m.value.is_finite()),
        Event::Heading(m) => ("heading", m.t_s.is_finite() && m.value.is_finite()),
        Event::Dvl(m) => ("DVL", m.t_s.is_finite() && finite3(&m.value)),
        Event::Fix(m) => (
            "position fix",
            m.t_s.is_finite() && finite3(&m.ned_m) && finite3(&m.sigma_m),
        ),
    };
    if !ok {
        return Err(EstimatorError::NonFinite {
            tick,
            what: format!("{what} measurement at t = {} s", e.t_s()),
        });
    }
    if let Event::Fix(m) = e {
        if let Some(i) = m.sigma_m.iter().position(|&s| s <= 0.0) {
            return Err(EstimatorError::InvalidInput {
                tick,
                what: format!("position fix sigma_m[{i}]"),
                reason: format!("{} m: expected > 0 m", m.sigma_m[i]),
            });
        }
    }
    Ok(())
}

/// Runs `n` predict+update cycles of the filter configured by `config` on a synthetic
/// straight run (one 0.01 s IMU predict, then one of depth / heading / DVL in turn) and
/// returns a checksum of the final estimate. For the lead's `floe bench`; it does no timing.
pub fn bench_predict_update(config: &EstimatorConfig, n: u64) -> Result<f64, EstimatorError> {
    let mut est = Estimator::new(
        config,
        InitialEstimate {
            t_s: 0.0,
            eta: [225.0, 50.0, 15.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2],
            v_body_mps: [1.3, 0.0, 0.0],
        },
    )?;
    for k in 1..=n {
        let t_s = k as f64 * 0.01;
        let wobble = (t_s * 0.5).sin();
        est.predict(
            k,
            &ImuSample {
                t_s,
                gyro_radps: [0.0, 0.01 * wobble, 0.02],
                accel_mps2: [0.01 * wobble, 0.0, 0.0],
            },
        )?;
        match k % 3 {
            0 => est.update_depth(k, &Timed { t_s, value: 15.0 })?,
            1 => est.update_heading(k, &Timed { t_s, value: 1.5 })?,
            _ => est.update_dvl(
                k,
                &Timed {
                    t_s,
                    value: [1.3, 0.0, 0.0],
                },
            )?,
        };
    }
    Ok(est.state().iter().sum())
}

#[cfg(feature = "shell")]
pub mod shell;
