//! Controller configuration: gains, limits, guidance and altitude-law parameters, MPC settings.
//!
//! Every struct is plain data, deserialised with `deny_unknown_fields`, has no `Default` (a silent
//! default would be a wrong physical value) and a `validate()` that names the field, the value,
//! the allowed range and its unit. The thesis values come from named constructors:
//!
//! | constructor | source |
//! | --- | --- |
//! | [`ControllerConfig::thesis_uhi`] | Table C.1, C.2, B.1, 4.1, 4.3 (UHI cases, PID pitch reference) |
//! | [`ControllerConfig::thesis_sensor`] | as above with depth hold at 15 m (section 3.1, sensor cases) |
//! | [`UhiLawConfig::general`], [`UhiLawConfig::conservative`], [`UhiLawConfig::risk_willing`] | Table 4.1, 4.2 |
//! | [`MpcConfig::thesis`] | Table 4.3 |
//!
//! Units: SI inside, radians for angles; the constructors show the degree values they convert.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Table B.1: the 13 survey waypoints [N, E] in metres.
pub const THESIS_WAYPOINTS_NE_M: [[f64; 2]; 13] = [
    [225.0, 250.0],
    [195.0, 250.0],
    [195.0, 40.0],
    [165.0, 40.0],
    [165.0, 250.0],
    [135.0, 250.0],
    [135.0, 40.0],
    [105.0, 40.0],
    [105.0, 250.0],
    [75.0, 250.0],
    [75.0, 40.0],
    [45.0, 40.0],
    [45.0, 250.0],
];

/// Where the vertical reference comes from in the survey phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AltitudeSource {
    /// The UHI altitude law, eq. 3.10 (section 3.3).
    Uhi,
    /// Hold [`VerticalConfig::desired_depth_m`] (the sensor cases of section 3.1: 15 m).
    Depth,
    /// Hold [`VerticalConfig::fixed_altitude_m`] below the ice ("the desired altitude under the
    /// ice is held constant", section 2.6.5).
    FixedAltitude,
}

/// Which law turns the vertical reference into a desired pitch θ_d.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PitchController {
    /// The altitude/depth PI of eq. 2.42 (section 2.6.4).
    Pid,
    /// The altitude MPC of section 3.4 (eq. 3.11, Table 4.3), draft held over the horizon.
    Mpc,
    /// The MPC with the ice draft ahead previewed from the look-ahead sensor (beyond the thesis,
    /// section 4.5 "more information about the terrain ahead"), horizon
    /// [`MpcConfig::preview_horizon_steps`].
    PreviewMpc,
}

/// How the MPC's first move q*_0 becomes θ_d between solves (θ_d(k) = θ_d(k−1) + q*_0·Δt in all
/// modes; they differ in the pitch the MPC starts from and where θ_d is anchored).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThetaDMode {
    /// Thesis (section 3.4): the MPC starts from the measured pitch; θ_d is the running integral
    /// of q, continuous across solves. θ_d can run away from a pitch loop that lags.
    Integrate,
    /// The MPC starts from the measured pitch; θ_d is reset to the measured pitch at each solve.
    Reanchor,
    /// The MPC treats θ_d as its pitch state: it starts from the current θ_d (a reference
    /// generator that the pitch loop tracks); the altitude feedback closes the loop.
    ReferenceState,
}

/// Gains of a PID law `u = kp·e + ki·∫e dt + kd·rate` (units per loop, see the field owner).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (per second).
    pub ki: f64,
    /// Derivative gain, multiplying the measured rate (seconds).
    pub kd: f64,
}

/// Gains of a PI law `u = kp·e + ki·∫e dt`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (per second).
    pub ki: f64,
}

/// Speed autopilot, section 2.6.2, Table C.1 row "Speed controller" (300, 100, 1).
///
/// Units note: Table C.1's gains only make sense with the shaft speed in **rpm** (the REMUS 100
/// shaft is rated in rpm): with the plant's thrust 0.979·n|n| N (n in rev/s) a gain of 300 rev/s per
/// m/s would saturate the propeller for a 1 cm/s error, while 300 rpm per m/s (= 5 rev/s per m/s)
/// gives a well-damped loop (closed-loop poles of 31.4 kg·s² + 19.9 N·s/m·s + 5.2 N/m: ζ ≈ 0.78,
/// ω_n ≈ 0.41 rad/s around 1.3 m/s). So the law is evaluated in rpm and divided by 60.
/// The third value of the row is read as a derivative gain on the measured speed rate dU/dt
/// (backward difference of U over one tick, "derivative on measurement"), in rpm per m/s².
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedConfig {
    /// Desired speed U_d [m/s] (section 3.1: 1.3 m/s).
    pub desired_speed_mps: f64,
    /// Proportional gain [rpm per m/s].
    pub kp_rpm_per_mps: f64,
    /// Integral gain [rpm per m] (rpm per (m/s · s)).
    pub ki_rpm_per_m: f64,
    /// Derivative gain on the measured dU/dt [rpm per m/s²].
    pub kd_rpm_per_mps2: f64,
}

/// Actuator limits (the plant's saturations).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLimits {
    /// Fin angle limit for rudder and stern fins \[rad\] (±30°).
    pub fin_limit_rad: f64,
    /// Lowest shaft speed the controller commands [rev/s].
    pub shaft_min_rev_s: f64,
    /// Highest shaft speed the controller commands [rev/s] (REMUS 100: 1525 rpm = 25.42 rev/s).
    pub shaft_max_rev_s: f64,
}

/// LOS guidance, section 2.6.5, Table C.2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LosConfig {
    /// Look-ahead distance Δ \[m\] (Table C.2: 20 m).
    pub look_ahead_m: f64,
    /// Acceptance radius R_acc \[m\] (Table C.2: 10 m).
    pub acceptance_radius_m: f64,
    /// Subtract the crab angle β = asin(v/U) from the desired course (eq. 2.47). `false` steers
    /// the course directly as heading (for comparison).
    pub crab_compensation: bool,
    /// Below this speed U [m/s] β is taken as 0 (asin(v/U) is ill-conditioned near U = 0).
    pub crab_min_speed_mps: f64,
    /// Time constant \[s\] of a first-order low-pass on β (0 = eq. 2.47 as printed). The raw
    /// β = asin(v/U) includes the sway of the vehicle's own turning, which feeds the rudder back
    /// into ψ_d and erodes the heading loop's damping (a ±1° heading limit cycle with the thesis
    /// gains on the thesis plant); a current's crab angle is slow, so filtering it loses nothing.
    pub crab_filter_s: f64,
    /// The survey route [N, E] in metres (Table B.1). The first segment runs from the start
    /// position to the first waypoint.
    pub waypoints_ne_m: Vec<[f64; 2]>,
}

/// Vertical (altitude/depth) reference selection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalConfig {
    /// Reference source in the survey phase.
    pub altitude_source: AltitudeSource,
    /// Law producing θ_d in the survey phase.
    pub pitch_controller: PitchController,
    /// Desired depth for `altitude_source = "depth"` \[m\] (sensor cases: 15 m).
    pub desired_depth_m: f64,
    /// Desired altitude for `altitude_source = "fixed_altitude"` \[m\] (not given by the thesis).
    pub fixed_altitude_m: f64,
    /// Saturation of the desired pitch θ_d from the altitude/depth PI \[rad\] (±15°, the pitch
    /// limit of Table 4.3).
    pub pitch_ref_limit_rad: f64,
}

/// The UHI altitude law, eq. 3.10, Table 4.1/4.2, plus the pitch-dependent margin of section 4.5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UhiLawConfig {
    /// Radiance threshold L_min [W m⁻² sr⁻¹ nm⁻¹].
    pub radiance_threshold: f64,
    /// Reaction coefficient r [m per W m⁻² sr⁻¹ nm⁻¹].
    pub reaction_coefficient: f64,
    /// Minimum desired altitude a_des^min \[m\].
    pub min_desired_altitude_m: f64,
    /// Pitch margin k_θ [m/rad]: a_min,eff = a_des^min + k_θ·max(0, θ) (section 4.5: the more the
    /// nose points up at the ice, the stricter the minimum). 0 = the thesis law.
    pub pitch_margin_m_per_rad: f64,
}

/// The altitude MPC, section 3.4, eq. 3.11, Table 4.3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcConfig {
    /// Sample time T \[s\] (0.2 s); a whole multiple of the controller tick.
    pub dt_s: f64,
    /// Horizon N for `pitch_controller = "mpc"` (10).
    pub horizon_steps: usize,
    /// Horizon N for `pitch_controller = "preview_mpc"` (beyond the thesis; e.g. 25–50).
    pub preview_horizon_steps: usize,
    /// Pitch-rate limit q_lim [rad/s] (15°/s).
    pub q_limit_rad_s: f64,
    /// Pitch limit θ_lim \[rad\] (±15°), a hard constraint.
    pub theta_limit_rad: f64,
    /// Lower depth limit \[m\] (0 m), a soft constraint.
    pub depth_min_m: f64,
    /// Upper depth limit \[m\] (15 m), a soft constraint.
    pub depth_max_m: f64,
    /// Surge penalty Q_x (0). Surge has no reference (section 3.4), so it must be 0.
    pub q_x: f64,
    /// Altitude penalty Q_a [1/m²] (5).
    pub q_a: f64,
    /// Pitch penalty Q_θ [1/rad²] (0).
    pub q_theta: f64,
    /// Pitch-rate penalty R_q [s²/rad²] (1).
    pub r_q: f64,
    /// Linear penalty on each depth/altitude slack [1/m] (exact-penalty part).
    pub slack_linear_weight: f64,
    /// Quadratic penalty on each depth/altitude slack [1/m²].
    pub slack_quadratic_weight: f64,
    /// Also keep the predicted altitude above the (pitch-dependent) minimum altitude of the UHI
    /// law, as a soft constraint (beyond the thesis; Table 4.3 has depth limits only).
    pub altitude_floor: bool,
    /// Cap on sequential-QP iterations per solve (linearise, solve, repeat).
    pub sqp_max_iterations: u32,
    /// SQP stops when the linearised model used by the last QP predicts the depth of the exact
    /// rollout under its solution within this \[m\] (the next linearisation would change nothing
    /// that matters), or when max |Δq| between iterates is below 1e-9 rad/s.
    pub sqp_tolerance_m: f64,
    /// Clarabel's `max_iter` per QP (the QPs the MPC's direct path leaves to it: a soft depth
    /// bound binds); reaching it is a failed solve (fallback).
    pub solver_max_iterations: u32,
    /// How the MPC's pitch rate becomes the desired pitch θ_d (see [`ThetaDMode`]).
    pub theta_d_mode: ThetaDMode,
    /// Time constant \[s\] of the low-pass estimate of the heave part of the depth rate that the
    /// MPC model lacks (δ = ḋ − (−u sin θ) = v sin φ cos θ + w cos φ cos θ, from the estimate),
    /// added to the model as a constant over the horizon (offset-free MPC, beyond the thesis).
    /// 0 = off: eq. 3.11 as printed.
    pub heave_filter_s: f64,
}

/// The whole controller configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Controller tick Δt \[s\] (0.04 s).
    pub dt_s: f64,
    /// Speed autopilot (Table C.1).
    pub speed: SpeedConfig,
    /// Heading PID gains (Table C.1: 1.6, 0.2, 1.5) on ψ−ψ_d \[rad\], r [rad/s] → δ_r \[rad\].
    pub heading: PidGains,
    /// Pitch PID gains (Table C.1: 1.5, 0.15, 1.9) on θ−θ_d \[rad\], q [rad/s] → δ_s \[rad\].
    pub pitch: PidGains,
    /// Altitude/depth PI gains (Table C.1: 0.05, 0.001) on a−a_d \[m\] → θ_d \[rad\].
    pub altitude: PiGains,
    /// Actuator limits.
    pub actuators: ActuatorLimits,
    /// LOS guidance.
    pub los: LosConfig,
    /// Vertical reference selection.
    pub vertical: VerticalConfig,
    /// UHI altitude law.
    pub uhi_law: UhiLawConfig,
    /// Altitude MPC.
    pub mpc: MpcConfig,
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

impl SpeedConfig {
    /// Table C.1 speed controller (300, 100, 1) in rpm units, U_d = 1.3 m/s (section 3.1).
    pub fn thesis() -> Self {
        Self {
            desired_speed_mps: 1.3,
            kp_rpm_per_mps: 300.0,
            ki_rpm_per_m: 100.0,
            kd_rpm_per_mps2: 1.0,
        }
    }
}

impl ActuatorLimits {
    /// Fins ±30°, shaft 0…1525 rpm (REMUS 100; Fossen's remus100.py `n_max = 1525` rpm).
    pub fn remus100() -> Self {
        Self {
            fin_limit_rad: deg(30.0),
            shaft_min_rev_s: 0.0,
            shaft_max_rev_s: 1525.0 / 60.0,
        }
    }
}

impl LosConfig {
    /// Table C.2 (Δ = 20 m, R_acc = 10 m) with the Table B.1 route.
    pub fn thesis() -> Self {
        Self {
            look_ahead_m: 20.0,
            acceptance_radius_m: 10.0,
            crab_compensation: true,
            crab_min_speed_mps: 0.1,
            crab_filter_s: 0.0,
            waypoints_ne_m: THESIS_WAYPOINTS_NE_M.to_vec(),
        }
    }
}

impl UhiLawConfig {
    /// Table 4.1, general case: L_min = 35, r = 1/35, a_des^min = 4 m.
    pub fn general() -> Self {
        Self {
            radiance_threshold: 35.0,
            reaction_coefficient: 1.0 / 35.0,
            min_desired_altitude_m: 4.0,
            pitch_margin_m_per_rad: 0.0,
        }
    }
    /// Table 4.2, conservative case: L_min = 25, r = 1/70, a_des^min = 5 m.
    pub fn conservative() -> Self {
        Self {
            radiance_threshold: 25.0,
            reaction_coefficient: 1.0 / 70.0,
            min_desired_altitude_m: 5.0,
            pitch_margin_m_per_rad: 0.0,
        }
    }
    /// Table 4.2, risk-willing case: L_min = 50, r = 1/17.5, a_des^min = 3 m.
    pub fn risk_willing() -> Self {
        Self {
            radiance_threshold: 50.0,
            reaction_coefficient: 1.0 / 17.5,
            min_desired_altitude_m: 3.0,
            pitch_margin_m_per_rad: 0.0,
        }
    }
}

impl MpcConfig {
    /// Table 4.3: T = 0.2 s, N = 10, q_lim = 15°/s, θ within ±15°, depth within 0–15 m,
    /// Q = diag(0, 5, 0), R = 1. The slack weights, SQP cap, solver cap and the preview horizon
    /// (25) are this crate's choices (the thesis' Casadi settings are not printed).
    pub fn thesis() -> Self {
        Self {
            dt_s: 0.2,
            horizon_steps: 10,
            preview_horizon_steps: 25,
            q_limit_rad_s: deg(15.0),
            theta_limit_rad: deg(15.0),
            depth_min_m: 0.0,
            depth_max_m: 15.0,
            q_x: 0.0,
            q_a: 5.0,
            q_theta: 0.0,
            r_q: 1.0,
            slack_linear_weight: 1.0e3,
            slack_quadratic_weight: 1.0e3,
            altitude_floor: false,
            sqp_max_iterations: 3,
            sqp_tolerance_m: 1.0e-4,
            solver_max_iterations: 50,
            theta_d_mode: ThetaDMode::Integrate,
            heave_filter_s: 0.0,
        }
    }
}

impl ControllerConfig {
    /// The UHI cases (sections 4.4.1, 4.4.2): UHI law of Table 4.1, PID pitch reference,
    /// Table C.1 gains, Table C.2 guidance, Table B.1 route, Δt = 0.04 s.
    pub fn thesis_uhi() -> Self {
        Self {
            dt_s: 0.04,
            speed: SpeedConfig::thesis(),
            heading: PidGains {
                kp: 1.6,
                ki: 0.2,
                kd: 1.5,
            },
            pitch: PidGains {
                kp: 1.5,
                ki: 0.15,
                kd: 1.9,
            },
            altitude: PiGains {
                kp: 0.05,
                ki: 0.001,
            },
            actuators: ActuatorLimits::remus100(),
            los: LosConfig::thesis(),
            vertical: VerticalConfig {
                altitude_source: AltitudeSource::Uhi,
                pitch_controller: PitchController::Pid,
                desired_depth_m: 15.0,
                fixed_altitude_m: 5.0,
                pitch_ref_limit_rad: deg(15.0),
            },
            uhi_law: UhiLawConfig::general(),
            mpc: MpcConfig::thesis(),
        }
    }

    /// The sensor/observer cases (section 3.1): hold 15 m depth.
    pub fn thesis_sensor() -> Self {
        let mut c = Self::thesis_uhi();
        c.vertical.altitude_source = AltitudeSource::Depth;
        c
    }

    /// The MPC case of section 4.4.4: UHI law (Table 4.1) with the MPC of Table 4.3.
    pub fn thesis_uhi_mpc() -> Self {
        let mut c = Self::thesis_uhi();
        c.vertical.pitch_controller = PitchController::Mpc;
        c
    }

    /// MPC ticks per solve (T / Δt), valid after [`ControllerConfig::validate`].
    pub fn mpc_period_ticks(&self) -> u64 {
        (self.mpc.dt_s / self.dt_s).round() as u64
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        pos("controller.dt_s", self.dt_s, "s")?;
        self.speed.validate("controller.speed")?;
        gains("controller.heading", &self.heading)?;
        gains("controller.pitch", &self.pitch)?;
        nonneg("controller.altitude.kp", self.altitude.kp, "rad/m")?;
        nonneg("controller.altitude.ki", self.altitude.ki, "rad/(m s)")?;
        self.actuators.validate("controller.actuators")?;
        self.los.validate("controller.los")?;
        self.vertical.validate("controller.vertical")?;
        self.uhi_law.validate("controller.uhi_law")?;
        self.mpc.validate("controller.mpc")?;
        let ratio = self.mpc.dt_s / self.dt_s;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio.round() < 1.0 {
            return Err(ConfigError::new(
                "controller.mpc.dt_s",
                self.mpc.dt_s,
                &format!(
                    "a whole multiple (>= 1) of controller.dt_s = {} s",
                    self.dt_s
                ),
            ));
        }
        Ok(())
    }
}

fn finite(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            v,
            &format!("a finite value in {unit}"),
        ))
    }
}
fn pos(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, &format!("> 0 {unit}")))
    }
}
fn nonneg(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, &format!(">= 0 {unit}")))
    }
}
fn gains(field: &str, g: &PidGains) -> Result<(), ConfigError> {
    nonneg(&format!("{field}.kp"), g.kp, "rad/rad")?;
    nonneg(&format!("{field}.ki"), g.ki, "1/s")?;
    nonneg(&format!("{field}.kd"), g.kd, "s")
}

impl SpeedConfig {
    fn validate(&self, f: &str) -> Result<(), ConfigError> {
        pos(
            &format!("{f}.desired_speed_mps"),
            self.desired_speed_mps,
            "m/s",
        )?;
        nonneg(
            &format!("{f}.kp_rpm_per_mps"),
            self.kp_rpm_per_mps,
            "rpm/(m/s)",
        )?;
        nonneg(&format!("{f}.ki_rpm_per_m"), self.ki_rpm_per_m, "rpm/m")?;
        nonneg(
            &format!("{f}.kd_rpm_per_mps2"),
            self.kd_rpm_per_mps2,
            "rpm/(m/s^2)",
        )
    }
}

impl ActuatorLimits {
    fn validate(&self, f: &str) -> Result<(), ConfigError> {
        let fl = self.fin_limit_rad;
        if !(fl.is_finite() && fl > 0.0 && fl < std::f64::consts::FRAC_PI_2) {
            return Err(ConfigError::new(
                &format!("{f}.fin_limit_rad"),
                fl,
                "in (0, pi/2) rad",
            ));
        }
        finite(
            &format!("{f}.shaft_min_rev_s"),
            self.shaft_min_rev_s,
            "rev/s",
        )?;
        finite(
            &format!("{f}.shaft_max_rev_s"),
            self.shaft_max_rev_s,
            "rev/s",
        )?;
        if self.shaft_max_rev_s <= self.shaft_min_rev_s {
            return Err(ConfigError::new(
                &format!("{f}.shaft_max_rev_s"),
                self.shaft_max_rev_s,
                &format!("> shaft_min_rev_s = {} rev/s", self.shaft_min_rev_s),
            ));
        }
        Ok(())
    }
}

impl LosConfig {
    fn validate(&self, f: &str) -> Result<(), ConfigError> {
        pos(&format!("{f}.look_ahead_m"), self.look_ahead_m, "m")?;
        pos(
            &format!("{f}.acceptance_radius_m"),
            self.acceptance_radius_m,
            "m",
        )?;
        pos(
            &format!("{f}.crab_min_speed_mps"),
            self.crab_min_speed_mps,
            "m/s",
        )?;
        nonneg(&format!("{f}.crab_filter_s"), self.crab_filter_s, "s")?;
        if self.waypoints_ne_m.is_empty() {
            return Err(ConfigError::new(
                &format!("{f}.waypoints_ne_m"),
                "[]",
                "at least one waypoint [N, E] in m",
            ));
        }
        for (i, wp) in self.waypoints_ne_m.iter().enumerate() {
            finite(&format!("{f}.waypoints_ne_m[{i}][0]"), wp[0], "m")?;
            finite(&format!("{f}.waypoints_ne_m[{i}][1]"), wp[1], "m")?;
        }
        Ok(())
    }
}

impl VerticalConfig {
    fn validate(&self, f: &str) -> Result<(), ConfigError> {
        finite(&format!("{f}.desired_depth_m"), self.desired_depth_m, "m")?;
        pos(&format!("{f}.fixed_altitude_m"), self.fixed_altitude_m, "m")?;
        let p = self.pitch_ref_limit_rad;
        if !(p.is_finite() && p > 0.0 && p < std::f64::consts::FRAC_PI_2) {
            return Err(ConfigError::new(
                &format!("{f}.pitch_ref_limit_rad"),
                p,
                "in (0, pi/2) rad",
            ));
        }
        Ok(())
    }
}

impl UhiLawConfig {
    /// Checks every field; `f` is the dotted prefix used in the error.
    pub fn validate(&self, f: &str) -> Result<(), ConfigError> {
        nonneg(
            &format!("{f}.radiance_threshold"),
            self.radiance_threshold,
            "W m^-2 sr^-1 nm^-1",
        )?;
        nonneg(
            &format!("{f}.reaction_coefficient"),
            self.reaction_coefficient,
            "m per W m^-2 sr^-1 nm^-1",
        )?;
        nonneg(
            &format!("{f}.min_desired_altitude_m"),
            self.min_desired_altitude_m,
            "m",
        )?;
        nonneg(
            &format!("{f}.pitch_margin_m_per_rad"),
            self.pitch_margin_m_per_rad,
            "m/rad",
        )
    }
}

impl MpcConfig {
    /// Checks every field; `f` is the dotted prefix used in the error.
    pub fn validate(&self, f: &str) -> Result<(), ConfigError> {
        pos(&format!("{f}.dt_s"), self.dt_s, "s")?;
        for (name, n) in [
            ("horizon_steps", self.horizon_steps),
            ("preview_horizon_steps", self.preview_horizon_steps),
        ] {
            if !(1..=200).contains(&n) {
                return Err(ConfigError::new(
                    &format!("{f}.{name}"),
                    n,
                    "in 1..=200 steps",
                ));
            }
        }
        pos(&format!("{f}.q_limit_rad_s"), self.q_limit_rad_s, "rad/s")?;
        let t = self.theta_limit_rad;
        if !(t.is_finite() && t > 0.0 && t < std::f64::consts::FRAC_PI_2) {
            return Err(ConfigError::new(
                &format!("{f}.theta_limit_rad"),
                t,
                "in (0, pi/2) rad",
            ));
        }
        finite(&format!("{f}.depth_min_m"), self.depth_min_m, "m")?;
        finite(&format!("{f}.depth_max_m"), self.depth_max_m, "m")?;
        if self.depth_max_m <= self.depth_min_m {
            return Err(ConfigError::new(
                &format!("{f}.depth_max_m"),
                self.depth_max_m,
                &format!("> depth_min_m = {} m", self.depth_min_m),
            ));
        }
        if self.q_x != 0.0 {
            return Err(ConfigError::new(
                &format!("{f}.q_x"),
                self.q_x,
                "0 (surge has no reference, section 3.4)",
            ));
        }
        nonneg(&format!("{f}.q_a"), self.q_a, "1/m^2")?;
        nonneg(&format!("{f}.q_theta"), self.q_theta, "1/rad^2")?;
        pos(&format!("{f}.r_q"), self.r_q, "s^2/rad^2")?;
        nonneg(
            &format!("{f}.slack_linear_weight"),
            self.slack_linear_weight,
            "1/m",
        )?;
        pos(
            &format!("{f}.slack_quadratic_weight"),
            self.slack_quadratic_weight,
            "1/m^2",
        )?;
        if !(1..=20).contains(&self.sqp_max_iterations) {
            return Err(ConfigError::new(
                &format!("{f}.sqp_max_iterations"),
                self.sqp_max_iterations,
                "in 1..=20",
            ));
        }
        pos(&format!("{f}.sqp_tolerance_m"), self.sqp_tolerance_m, "m")?;
        nonneg(&format!("{f}.heave_filter_s"), self.heave_filter_s, "s")?;
        if !(1..=10_000).contains(&self.solver_max_iterations) {
            return Err(ConfigError::new(
                &format!("{f}.solver_max_iterations"),
                self.solver_max_iterations,
                "in 1..=10000",
            ));
        }
        Ok(())
    }
}
