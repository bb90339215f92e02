//! Plant configuration: the REMUS 100 data sheet (thesis Appendix A, Table A.1), actuator
//! limits, environment (ocean current, ice drift), hull geometry for contact and the
//! propulsion power model.
//!
//! [`PlantConfig::remus100_thesis`] returns the thesis values; every number that is not in
//! the thesis says where it comes from. No `Default` impls: a silent default would be a
//! wrong physical value. [`PlantConfig::validate`] names the field, the value, the allowed
//! range and its unit.
//!
//! Units: SI, radians inside (degrees only in doc comments), NED earth frame, body frame x
//! forward / y starboard / z down.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A configuration value out of range: `"plant.dt_s = -1: expected > 0 s"`.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `plant.actuators.fin_max_rad`.
    pub field: String,
    /// The offending value as written.
    pub value: String,
    /// The allowed range with its unit.
    pub expected: String,
}

impl ConfigError {
    pub(crate) fn new(
        field: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Everything the plant needs besides the ice field and the initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Macro tick Δt \[s\] (the simulation clock's base step, 0.04 s = 25 Hz by default).
    pub dt_s: f64,
    /// RK4 sub-steps per tick (4 → 0.01 s sub-steps, the 100 Hz IMU rate).
    pub substeps: u32,
    /// Scenario seed; the ocean-current process is seeded with `derive_seed(seed, "plant/current")`.
    pub seed: u64,
    /// Vehicle model, thesis Appendix A.
    pub vehicle: VehicleConfig,
    /// Actuator saturation, rate limits and lags.
    pub actuators: ActuatorConfig,
    /// Ocean current and ice drift.
    pub environment: EnvironmentConfig,
    /// Hull geometry used for ice contact.
    pub hull: HullConfig,
    /// Largest |θ| \[rad\] accepted before the plant stops with a typed error: the Euler-angle
    /// kinematics T_Θ (eq. 2.29) are singular at θ = ±90°. Default 85° (1/cos 85° ≈ 11.5).
    pub max_pitch_rad: f64,
    /// Distance \[m\] ahead of the vehicle (along its heading, horizontal) at which the plant
    /// reports the ice draft for a look-ahead sensor; `None` = not reported.
    pub draft_ahead_distance_m: Option<f64>,
    /// How propulsion power is computed for the battery model.
    pub power: PowerModel,
}

/// The 6-DOF model of eq. 2.32 with the Appendix A matrices and Table A.1 parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Rigid-body mass matrix M_RB about the CO, eq. A.1 (printed as "C_RB" in the thesis;
    /// it is the mass matrix). Units kg, kg·m, kg·m². Its lower-right 3×3 block is used as
    /// the inertia tensor I_b about the CO in C_RB (eq. A.4).
    pub m_rb: [[f64; 6]; 6],
    /// Added-mass matrix M_A, eq. A.2 (A_ij blocks of eq. A.6 for C_A, eq. A.5).
    pub m_a: [[f64; 6]; 6],
    /// Quadratic damping, eq. A.3.
    pub damping: DampingConfig,
    /// Weight W \[N\], Table A.1.
    pub weight_n: f64,
    /// Buoyancy B \[N\], Table A.1.
    pub buoyancy_n: f64,
    /// Centre of gravity w.r.t. the CO, r_g^b \[m\], Table A.1.
    pub r_g_m: [f64; 3],
    /// Centre of buoyancy w.r.t. the CO, r_b^b \[m\], Table A.1.
    pub r_b_m: [f64; 3],
    /// Sea-water density ρ [kg/m³], Table A.1.
    pub rho_kg_m3: f64,
    /// Control fins, eq. 2.35-2.38.
    pub fins: FinConfig,
    /// Propeller, eq. 2.33-2.34.
    pub propeller: PropellerConfig,
}

/// Entries of D(ν_r), eq. A.3, with the signs as printed; each multiplies |·| of the
/// velocity named in the doc. Forces on the vehicle are −D(ν_r) ν_r (eq. 2.32 has D ν_r on
/// the left-hand side). Names are 1-based matrix indices (D_ij).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingConfig {
    /// D_11 / |u_r| [kg/m]: 1.62.
    pub d11: f64,
    /// D_22 / |v_r| [kg/m]: 1310.
    pub d22: f64,
    /// D_26 / |r| \[kg\]: −0.632.
    pub d26: f64,
    /// D_33 / |w_r| [kg/m]: 1310.
    pub d33: f64,
    /// D_35 / |q| \[kg\]: 0.632.
    pub d35: f64,
    /// D_44 / |p| [kg·m²]: 0.13.
    pub d44: f64,
    /// D_53 / |w_r| \[kg\]: −3.18.
    pub d53: f64,
    /// D_55 / |q| [kg·m²]: 188.
    pub d55: f64,
    /// D_62 / |v_r| \[kg\]: 3.18.
    pub d62: f64,
    /// D_66 / |r| [kg·m²]: 188 (as printed; Prestero 2001 has N_r|r| = −94).
    pub d66: f64,
}

/// Fin lift, eq. 2.35-2.38 (Prestero 2001).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinConfig {
    /// Fin lift coefficient c_L,α [-], Table A.1: 3.12.
    pub cl_alpha: f64,
    /// Fin surface area S_fin \[m²\], Table A.1: 6.65e-3.
    pub s_fin_m2: f64,
    /// Fin position w.r.t. the CO x_fin \[m\], Table A.1: −0.638.
    pub x_fin_m: f64,
}

/// Propeller thrust and torque, eq. 2.33-2.34 (coefficients from Allen et al. 2000, ref. \[1\]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropellerConfig {
    /// Thrust coefficient K_T [-], Table A.1: 2.5075.
    pub k_t: f64,
    /// Torque coefficient K_Q [-], Table A.1: 0.3203.
    pub k_q: f64,
    /// Propeller diameter D_prop \[m\], Table A.1: 0.1397.
    pub d_prop_m: f64,
}

/// Actuator limits. Each sub-step the applied value moves towards the saturated command:
/// first through the optional first-order lag (exact discretisation), then through the
/// rate limit; it is held constant during the RK4 sub-step (zero-order hold).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Fin angle saturation |δ_s|, |δ_r| ≤ this \[rad\]. Default 30°: the thesis' maximum
    /// design rudder angle (Fig. 4.16), equal to Fossen's remus100.py `deltaMax_r/s`.
    pub fin_max_rad: f64,
    /// Fin rate limit [rad/s]. Default 30°/s: not given by the thesis nor by Fossen's
    /// remus100.py (which uses a 1 s first-order lag instead); chosen as a typical small
    /// servo rate, a full-scale 0→30° swing takes 1 s.
    pub fin_rate_max_rad_s: f64,
    /// Optional first-order fin lag time constant \[s\] (Fossen's remus100.py: `T_delta = 1.0`).
    pub fin_lag_s: Option<f64>,
    /// Shaft speed saturation |n| ≤ this [rev/s]. Default 3.22 rev/s: the shaft speed at which
    /// eq. 2.33 balances the surge damping 1.62|u|u at 2.5 m/s, the REMUS 100 top speed in
    /// Fossen's remus100.py ("2.5 m/s at 1525 rpm"). Fossen's 1525 rpm = 25.4 rev/s cannot be
    /// used with the thesis' lumped K_T = 2.5075: it would give 19 m/s.
    pub shaft_max_rev_s: f64,
    /// Optional shaft acceleration limit [rev/s²]; `None` = none (thesis).
    pub shaft_rate_max_rev_s2: Option<f64>,
    /// Optional first-order shaft lag time constant \[s\] (Fossen's remus100.py: `T_n = 1.0`);
    /// `None` = none (thesis).
    pub shaft_lag_s: Option<f64>,
}

/// Ocean current and sea-ice drift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentConfig {
    /// Ocean current in NED; the relative velocity ν_r = ν − ν_c enters eq. 2.32.
    pub current: CurrentConfig,
    /// Horizontal ice drift velocity [m/s] in NED (north, east). The ice field moves with it:
    /// draft(N, E, t) = draft₀(N − v_N t, E − v_E t).
    pub ice_drift_ne_mps: [f64; 2],
}

/// Ocean current in NED, held constant within a tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CurrentConfig {
    /// A constant current [m/s] (north, east, down). The thesis runs have none: `[0, 0, 0]`.
    Constant {
        /// Current velocity in NED [m/s].
        v_ned_mps: [f64; 3],
    },
    /// Each NED component is its mean plus a first-order Gauss–Markov deviation
    /// (the thesis' Markov model, eq. 3.1), discretised exactly per tick:
    /// x_{k+1} = e^{−Δt/T} x_k + σ √(1 − e^{−2Δt/T}) w_k, w_k ~ N(0, 1), x_0 = 0; σ is the
    /// stationary standard deviation. Updated once per tick, constant within the tick.
    GaussMarkov {
        /// Mean current in NED [m/s].
        mean_ned_mps: [f64; 3],
        /// Stationary standard deviation per component [m/s].
        sigma_mps: [f64; 3],
        /// Correlation time T \[s\].
        time_constant_s: f64,
    },
}

/// Hull geometry for contact with the ice underside (REMUS 100: 1.6 m long, 0.19 m diameter).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HullConfig {
    /// Hull radius \[m\]: 0.095 (0.19 m diameter, Fossen's remus100.py).
    pub radius_m: f64,
    /// Hull length \[m\]: 1.6 (Fossen's remus100.py). Informative: the contact points are below.
    pub length_m: f64,
    /// Body-x positions \[m\] of the hull-axis points checked for contact: nose, CO and tail,
    /// `[0.8, 0.0, -0.8]` (the CO is assumed at mid-length; the thesis gives no hull drawing).
    /// A point at body x touches the ice when its depth − radius ≤ draft at its (N, E).
    pub contact_points_x_m: Vec<f64>,
    /// After a contact, the vehicle must clear the ice by more than this \[m\] before a new
    /// contact is reported (one event per entry, no chatter): 0.001.
    pub contact_exit_hysteresis_m: f64,
}

/// Propulsion power drawn from the battery.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PowerModel {
    /// Thesis form: shaft power P = 2π n Q with Q = K_Q ρ D⁵ n|n| (eq. 2.34), divided by a
    /// motor + drive efficiency. Note: with Table A.1's coefficients the open-water efficiency
    /// J K_T / (2π K_Q) is ≈ 6.9 at 1.3 m/s (shaft power 0.51 W against a towing power
    /// 1.62·1.3³ = 3.56 W), which is unphysical; this model therefore underestimates energy.
    ShaftTorque {
        /// Motor × gear × electronics efficiency [-], default 0.7 (assumed, typical small
        /// brushless DC drive; not from the thesis).
        drive_efficiency: f64,
    },
    /// Alternative: P = |X_p| |u_r| / η, the useful thrust power over an overall propulsive
    /// efficiency. Vanishes at zero speed (bollard pull); adequate for cruising.
    ThrustPower {
        /// Overall propulsive efficiency (propeller × motor × drive) [-], e.g. 0.35 (assumed).
        propulsive_efficiency: f64,
    },
}

impl PlantConfig {
    /// The thesis configuration: Appendix A, Table A.1, Δt = 0.04 s with 4 RK4 sub-steps,
    /// no ocean current, no ice drift, no look-ahead, shaft-torque power with drive efficiency 0.7.
    pub fn remus100_thesis() -> Self {
        Self {
            dt_s: 0.04,
            substeps: 4,
            seed: 0,
            vehicle: VehicleConfig::remus100_thesis(),
            actuators: ActuatorConfig::remus100_thesis(),
            environment: EnvironmentConfig {
                current: CurrentConfig::Constant {
                    v_ned_mps: [0.0, 0.0, 0.0],
                },
                ice_drift_ne_mps: [0.0, 0.0],
            },
            hull: HullConfig::remus100(),
            max_pitch_rad: 85f64.to_radians(),
            draft_ahead_distance_m: None,
            power: PowerModel::ShaftTorque {
                drive_efficiency: 0.7,
            },
        }
    }

    /// Sub-step length h = Δt / substeps \[s\].
    pub fn substep_s(&self) -> f64 {
        self.dt_s / f64::from(self.substeps)
    }

    /// Check every field; the first violation is returned, naming field, value, range and unit.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("plant.dt_s", self.dt_s, "s")?;
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(ConfigError::new(
                "plant.substeps",
                self.substeps,
                format!("an integer in 1..={MAX_SUBSTEPS}"),
            ));
        }
        self.vehicle.validate()?;
        self.actuators.validate()?;
        self.environment.validate()?;
        self.hull.validate()?;
        let lim = self.max_pitch_rad;
        if !(lim.is_finite() && lim > 0.0 && lim < 89f64.to_radians()) {
            return Err(ConfigError::new(
                "plant.max_pitch_rad",
                lim,
                "0 < value < 1.5533 rad (89 deg): T_Θ (eq. 2.29) is singular at 90 deg",
            ));
        }
        if let Some(d) = self.draft_ahead_distance_m {
            positive("plant.draft_ahead_distance_m", d, "m")?;
        }
        match self.power {
            PowerModel::ShaftTorque {
                drive_efficiency: e,
            } => unit_interval("plant.power.drive_efficiency", e)?,
            PowerModel::ThrustPower {
                propulsive_efficiency: e,
            } => unit_interval("plant.power.propulsive_efficiency", e)?,
        }
        Ok(())
    }
}

/// Upper bound on sub-steps per tick (keeps the per-tick truth list small).
pub const MAX_SUBSTEPS: u32 = 64;

impl VehicleConfig {
    /// Thesis Appendix A: M_RB (A.1), M_A (A.2), D (A.3) and Table A.1.
    pub fn remus100_thesis() -> Self {
        Self {
            m_rb: [
                [30.479, 0.0, 0.0, 0.0, 0.597, 0.0],
                [0.0, 30.479, 0.0, -0.597, 0.0, 0.0],
                [0.0, 0.0, 30.479, 0.0, 0.0, 0.0],
                [0.0, -0.597, 0.0, 0.189, 0.0, 0.0],
                [0.597, 0.0, 0.0, 0.0, 3.462, 0.0],
                [0.0, 0.0, 0.0, 0.0, 0.0, 3.45],
            ],
            m_a: [
                [0.93, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 35.5, 0.0, 0.0, 0.0, -1.93],
                [0.0, 0.0, 35.5, 0.0, 1.93, 0.0],
                [0.0, 0.0, 0.0, 0.07, 0.0, 0.0],
                [0.0, 0.0, 1.93, 0.0, 4.88, 0.0],
                [0.0, -1.93, 0.0, 0.0, 0.0, 4.88],
            ],
            damping: DampingConfig {
                d11: 1.62,
                d22: 1310.0,
                d26: -0.632,
                d33: 1310.0,
                d35: 0.632,
                d44: 0.13,
                d53: -3.18,
                d55: 188.0,
                d62: 3.18,
                d66: 188.0,
            },
            weight_n: 299.0,
            buoyancy_n: 306.0,
            r_g_m: [0.0, 0.0, 0.0196],
            r_b_m: [0.0, 0.0, 0.0],
            rho_kg_m3: 1025.0,
            fins: FinConfig {
                cl_alpha: 3.12,
                s_fin_m2: 6.65e-3,
                x_fin_m: -0.638,
            },
            propeller: PropellerConfig {
                k_t: 2.5075,
                k_q: 0.3203,
                d_prop_m: 0.1397,
            },
        }
    }

    /// Finite entries, positive mass, weight, buoyancy, density and propeller diameter.
    /// Symmetry and positive definiteness of M = M_RB + M_A are checked by
    /// [`crate::vehicle::VehicleModel::new`].
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, m) in [("m_rb", &self.m_rb), ("m_a", &self.m_a)] {
            for (i, row) in m.iter().enumerate() {
                for (j, x) in row.iter().enumerate() {
                    finite(
                        &format!("plant.vehicle.{name}[{i}][{j}]"),
                        *x,
                        "kg, kg m or kg m^2",
                    )?;
                }
            }
        }
        positive(
            "plant.vehicle.m_rb[0][0]",
            self.m_rb[0][0],
            "kg (vehicle mass)",
        )?;
        let d = &self.damping;
        for (name, x) in [
            ("d11", d.d11),
            ("d22", d.d22),
            ("d26", d.d26),
            ("d33", d.d33),
            ("d35", d.d35),
            ("d44", d.d44),
            ("d53", d.d53),
            ("d55", d.d55),
            ("d62", d.d62),
            ("d66", d.d66),
        ] {
            finite(&format!("plant.vehicle.damping.{name}"), x, "(SI, eq. A.3)")?;
        }
        positive("plant.vehicle.weight_n", self.weight_n, "N")?;
        positive("plant.vehicle.buoyancy_n", self.buoyancy_n, "N")?;
        for i in 0..3 {
            finite(&format!("plant.vehicle.r_g_m[{i}]"), self.r_g_m[i], "m")?;
            finite(&format!("plant.vehicle.r_b_m[{i}]"), self.r_b_m[i], "m")?;
        }
        positive("plant.vehicle.rho_kg_m3", self.rho_kg_m3, "kg/m^3")?;
        non_negative(
            "plant.vehicle.fins.cl_alpha",
            self.fins.cl_alpha,
            "(per rad)",
        )?;
        non_negative("plant.vehicle.fins.s_fin_m2", self.fins.s_fin_m2, "m^2")?;
        finite("plant.vehicle.fins.x_fin_m", self.fins.x_fin_m, "m")?;
        non_negative("plant.vehicle.propeller.k_t", self.propeller.k_t, "(-)")?;
        non_negative("plant.vehicle.propeller.k_q", self.propeller.k_q, "(-)")?;
        positive(
            "plant.vehicle.propeller.d_prop_m",
            self.propeller.d_prop_m,
            "m",
        )?;
        Ok(())
    }
}

impl ActuatorConfig {
    /// ±30° fins at 30°/s, no fin lag, |n| ≤ 3.22 rev/s, no shaft rate limit or lag
    /// (see the field docs for the sources).
    pub fn remus100_thesis() -> Self {
        Self {
            fin_max_rad: 30f64.to_radians(),
            fin_rate_max_rad_s: 30f64.to_radians(),
            fin_lag_s: None,
            shaft_max_rev_s: 3.22,
            shaft_rate_max_rev_s2: None,
            shaft_lag_s: None,
        }
    }

    /// Limits positive and finite; fins below 90°.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let f = self.fin_max_rad;
        if !(f.is_finite() && f > 0.0 && f < std::f64::consts::FRAC_PI_2) {
            return Err(ConfigError::new(
                "plant.actuators.fin_max_rad",
                f,
                "0 < value < 1.5708 rad (90 deg)",
            ));
        }
        positive(
            "plant.actuators.fin_rate_max_rad_s",
            self.fin_rate_max_rad_s,
            "rad/s",
        )?;
        if let Some(t) = self.fin_lag_s {
            positive("plant.actuators.fin_lag_s", t, "s")?;
        }
        positive(
            "plant.actuators.shaft_max_rev_s",
            self.shaft_max_rev_s,
            "rev/s",
        )?;
        if let Some(r) = self.shaft_rate_max_rev_s2 {
            positive("plant.actuators.shaft_rate_max_rev_s2", r, "rev/s^2")?;
        }
        if let Some(t) = self.shaft_lag_s {
            positive("plant.actuators.shaft_lag_s", t, "s")?;
        }
        Ok(())
    }
}

impl EnvironmentConfig {
    /// Finite velocities; positive correlation time; non-negative σ.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match &self.current {
            CurrentConfig::Constant { v_ned_mps } => {
                for (i, v) in v_ned_mps.iter().enumerate() {
                    finite(
                        &format!("plant.environment.current.v_ned_mps[{i}]"),
                        *v,
                        "m/s",
                    )?;
                }
            }
            CurrentConfig::GaussMarkov {
                mean_ned_mps,
                sigma_mps,
                time_constant_s,
            } => {
                for i in 0..3 {
                    finite(
                        &format!("plant.environment.current.mean_ned_mps[{i}]"),
                        mean_ned_mps[i],
                        "m/s",
                    )?;
                    non_negative(
                        &format!("plant.environment.current.sigma_mps[{i}]"),
                        sigma_mps[i],
                        "m/s",
                    )?;
                }
                positive(
                    "plant.environment.current.time_constant_s",
                    *time_constant_s,
                    "s",
                )?;
            }
        }
        for i in 0..2 {
            finite(
                &format!("plant.environment.ice_drift_ne_mps[{i}]"),
                self.ice_drift_ne_mps[i],
                "m/s",
            )?;
        }
        Ok(())
    }
}

impl HullConfig {
    /// REMUS 100: radius 0.095 m, length 1.6 m, contact points nose / CO / tail.
    pub fn remus100() -> Self {
        Self {
            radius_m: 0.095,
            length_m: 1.6,
            contact_points_x_m: vec![0.8, 0.0, -0.8],
            contact_exit_hysteresis_m: 0.001,
        }
    }

    /// Positive radius and length, 1..=16 finite contact points, non-negative hysteresis.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("plant.hull.radius_m", self.radius_m, "m")?;
        positive("plant.hull.length_m", self.length_m, "m")?;
        let n = self.contact_points_x_m.len();
        if n == 0 || n > 16 {
            return Err(ConfigError::new(
                "plant.hull.contact_points_x_m",
                format!("{n} points"),
                "1 to 16 points",
            ));
        }
        for (i, x) in self.contact_points_x_m.iter().enumerate() {
            finite(&format!("plant.hull.contact_points_x_m[{i}]"), *x, "m")?;
        }
        non_negative(
            "plant.hull.contact_exit_hysteresis_m",
            self.contact_exit_hysteresis_m,
            "m",
        )
    }
}

pub(crate) fn finite(field: &str, x: f64, unit: &str) -> Result<(), ConfigError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            x,
            format!("a finite number {unit}"),
        ))
    }
}

pub(crate) fn positive(field: &str, x: f64, unit: &str) -> Result<(), ConfigError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, x, format!("> 0 {unit}")))
    }
}

pub(crate) fn non_negative(field: &str, x: f64, unit: &str) -> Result<(), ConfigError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, x, format!(">= 0 {unit}")))
    }
}

fn unit_interval(field: &str, x: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x > 0.0 && x <= 1.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, x, "0 < value <= 1 (-)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_config_is_valid() {
        PlantConfig::remus100_thesis().validate().unwrap();
    }

    #[test]
    fn errors_name_field_value_and_range() {
        let mut c = PlantConfig::remus100_thesis();
        c.dt_s = -1.0;
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "plant.dt_s = -1: expected > 0 s"
        );
        let mut c = PlantConfig::remus100_thesis();
        c.actuators.shaft_max_rev_s = f64::NAN;
        let e = c.validate().unwrap_err();
        assert_eq!(e.field, "plant.actuators.shaft_max_rev_s");
    }

    #[test]
    fn serde_round_trip_and_unknown_fields_rejected() {
        let c = PlantConfig::remus100_thesis();
        let s = serde_json::to_string(&c).unwrap();
        let back: PlantConfig = serde_json::from_str(&s).unwrap();
        assert_eq!(back, c);
        let bad = s.replacen("\"dt_s\"", "\"dt_sec\"", 1);
        assert!(serde_json::from_str::<PlantConfig>(&bad).is_err());
    }
}
