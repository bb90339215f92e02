//! Supervisor configuration and the mission plan.
//!
//! [`SupervisorConfig::thesis`] returns the values used for the thesis cases. The thesis (NTNU 2020)
//! fixes only some of them: L_min (Table 4.1), the radius of acceptance R_acc (Table C.2) and the
//! minimum desired altitude a_des^min (Tables 4.1/4.2), which sets the keel margin. Everything else
//! (battery, timeouts, limits) is not in the thesis: each value says where it comes from or that it
//! is an assumption. Scenario files should carry every value explicitly; there is no `Default`.
//!
//! Units: metres, seconds, watts, watt-hours; radiance in W m⁻² sr⁻¹ nm⁻¹ (thesis Table 4.1).

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::health::SensorId;

/// Everything the supervisor needs to know besides the mission plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Phase transitions (descent, return, home).
    pub phases: PhaseConfig,
    /// Abort manoeuvre and abort conditions.
    pub aborts: AbortConfig,
    /// Battery model.
    pub battery: BatteryConfig,
    /// Sensor health watchdog.
    pub sensors: SensorHealthConfig,
    /// Low-radiance log.
    pub radiance: RadianceConfig,
}

/// How the vehicle goes home in the Return phase (after the last waypoint).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReturnRoute {
    /// Straight to the launch point (the shortest route, thesis 2.1.3).
    Direct,
    /// Back along the waypoints reached, reversed, then the launch point (the known track, thesis 2.1.3).
    Retrace,
}

/// Phase-transition parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseConfig {
    /// Descent ends when the estimated depth is within this of the survey depth (or the measured
    /// altitude within this of the survey altitude), m.
    pub descent_tolerance_m: f64,
    /// Descent ends after this time even if the survey depth is not reached (the vehicle then
    /// surveys from where it is; the phase-change event says so), s.
    pub descent_time_limit_s: f64,
    /// The run ends when, in Return or Abort, the estimated horizontal position is within this
    /// radius of the launch point; also the radius for tracking progress along the return route, m.
    pub home_acceptance_radius_m: f64,
    /// Route of the Return phase.
    pub return_route: ReturnRoute,
}

/// Abort manoeuvre and abort conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbortConfig {
    /// Abort depth = deepest ice draft seen so far + this margin (capped by `max_depth_m`), m.
    pub keel_margin_m: f64,
    /// Deepest depth the abort manoeuvre may command, m.
    pub max_depth_m: f64,
    /// A collision stops the run (fatal) instead of triggering an abort while the run continues.
    pub stop_on_collision: bool,
    /// The controller's L_min / a_des^min conflict flag must hold this long, continuously during
    /// the Survey phase, to trigger an abort (thesis 4.4.3), s.
    pub conflict_time_limit_s: f64,
}

/// Battery model parameters (see [`crate::battery`] for the energy balance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryConfig {
    /// Usable capacity, Wh.
    pub capacity_wh: f64,
    /// State of charge at tick 0, in (0, 1].
    pub initial_state_of_charge: f64,
    /// Constant hotel load (computers, sensors, UHI), W.
    pub hotel_load_w: f64,
    /// Fixed reserve that must remain at all times, as a fraction of capacity, in [0, 1).
    pub reserve_fraction: f64,
    /// Safety factor on the estimated energy to go home along the abort route (≥ 0; 0 disables
    /// the term and leaves the simple reserve percentage).
    pub return_energy_factor: f64,
    /// Speed assumed for the way home in the return-energy estimate, m/s.
    pub return_speed_mps: f64,
    /// State-of-charge levels at which a warning event is emitted once, each in (0, 1).
    pub warning_state_of_charge: Vec<f64>,
}

/// Watchdog parameters for one sensor. A `None` timeout disables that check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorWatch {
    /// Failure when no sample arrived for longer than this, s.
    pub silent_timeout_s: Option<f64>,
    /// Failure when samples stay bit-identical for longer than this while the vehicle moves, s.
    pub frozen_timeout_s: Option<f64>,
    /// Failure when samples contain NaN/inf for longer than this, s.
    pub non_finite_timeout_s: Option<f64>,
}

impl SensorWatch {
    /// No check at all (the sensor is not monitored).
    pub fn unmonitored() -> Self {
        Self {
            silent_timeout_s: None,
            frozen_timeout_s: None,
            non_finite_timeout_s: None,
        }
    }
}

/// Sensor watchdog configuration, one [`SensorWatch`] per sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorHealthConfig {
    /// The vehicle "moves" (frozen check active) when its true speed is at least this, m/s.
    pub moving_speed_min_mps: f64,
    /// Pressure (depth) sensor.
    pub pressure: SensorWatch,
    /// Compass.
    pub compass: SensorWatch,
    /// Doppler velocity log.
    pub dvl: SensorWatch,
    /// Gyroscope (IMU).
    pub gyro: SensorWatch,
    /// Accelerometer (IMU).
    pub accelerometer: SensorWatch,
    /// USBL acoustic positioning (intermittent aiding).
    pub usbl: SensorWatch,
    /// GPS (surface only).
    pub gps: SensorWatch,
    /// Underwater hyperspectral imager (altitude and radiance).
    pub uhi: SensorWatch,
}

impl SensorHealthConfig {
    /// The watch of one sensor.
    pub fn watch(&self, id: SensorId) -> &SensorWatch {
        match id {
            SensorId::Pressure => &self.pressure,
            SensorId::Compass => &self.compass,
            SensorId::Dvl => &self.dvl,
            SensorId::Gyro => &self.gyro,
            SensorId::Accelerometer => &self.accelerometer,
            SensorId::Usbl => &self.usbl,
            SensorId::Gps => &self.gps,
            SensorId::Uhi => &self.uhi,
        }
    }
}

/// Low-radiance log configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadianceConfig {
    /// Radiance threshold L_min: a sample L < L_min is "low" (thesis 3.3.4, eq. 3.10), W m⁻² sr⁻¹ nm⁻¹.
    pub l_min_w_m2_sr_nm: f64,
}

impl SupervisorConfig {
    /// The configuration for the thesis cases (general UHI case, Table 4.1).
    ///
    /// | value | source |
    /// |---|---|
    /// | `radiance.l_min_w_m2_sr_nm = 35` | Table 4.1 (general case; 25 conservative / 50 risky, Table 4.2) |
    /// | `phases.home_acceptance_radius_m = 10` | R_acc, Table C.2 |
    /// | `aborts.keel_margin_m = 5` | a_des^min of the conservative case, Table 4.2 (an abort is the conservative moment) |
    /// | `aborts.max_depth_m = 100` | REMUS 100 depth rating (manufacturer; not in the thesis) |
    /// | `aborts.stop_on_collision = false` | issue brief: a collision aborts and the run continues |
    /// | `aborts.conflict_time_limit_s = 60` | assumption; thesis 4.4.3 only says "for a longer time" |
    /// | `battery.capacity_wh = 1000` | REMUS 100 standard 1 kWh lithium-ion pack (manufacturer data; not in the thesis) |
    /// | `battery.hotel_load_w = 15` | assumption (order of magnitude of a small AUV's computers + sensors) |
    /// | `battery.reserve_fraction = 0.2` | assumption; thesis 2.1.3: Li-ion drains in the cold, keep a larger margin |
    /// | `battery.return_energy_factor = 1.5` | assumption (50 % margin on the way home, same reason) |
    /// | `battery.return_speed_mps = 1.3` | mission surge speed u = 1.3 m/s (thesis chapter 4) |
    /// | `phases.descent_tolerance_m = 1`, `descent_time_limit_s = 120` | assumptions (the thesis runs start at depth) |
    /// | sensor timeouts 2–3 s silent, 5 s frozen, 1 s NaN | assumptions ("a few seconds"); USBL and GPS not monitored (no fix under ice) |
    pub fn thesis() -> Self {
        let continuous = |silent_s: f64| SensorWatch {
            silent_timeout_s: Some(silent_s),
            frozen_timeout_s: Some(5.0),
            non_finite_timeout_s: Some(1.0),
        };
        Self {
            phases: PhaseConfig {
                descent_tolerance_m: 1.0,
                descent_time_limit_s: 120.0,
                home_acceptance_radius_m: 10.0,
                return_route: ReturnRoute::Direct,
            },
            aborts: AbortConfig {
                keel_margin_m: 5.0,
                max_depth_m: 100.0,
                stop_on_collision: false,
                conflict_time_limit_s: 60.0,
            },
            battery: BatteryConfig {
                capacity_wh: 1000.0,
                initial_state_of_charge: 1.0,
                hotel_load_w: 15.0,
                reserve_fraction: 0.2,
                return_energy_factor: 1.5,
                return_speed_mps: 1.3,
                warning_state_of_charge: vec![0.5, 0.3],
            },
            sensors: SensorHealthConfig {
                moving_speed_min_mps: 0.2,
                pressure: continuous(3.0),
                compass: continuous(3.0),
                dvl: continuous(3.0),
                gyro: continuous(2.0),
                accelerometer: continuous(2.0),
                usbl: SensorWatch::unmonitored(),
                gps: SensorWatch::unmonitored(),
                uhi: continuous(3.0),
            },
            radiance: RadianceConfig {
                l_min_w_m2_sr_nm: 35.0,
            },
        }
    }

    /// Check every field; the error names the field, the value, the allowed range and its unit.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let p = &self.phases;
        positive(
            "supervisor.phases.descent_tolerance_m",
            p.descent_tolerance_m,
            "m",
        )?;
        non_negative(
            "supervisor.phases.descent_time_limit_s",
            p.descent_time_limit_s,
            "s",
        )?;
        positive(
            "supervisor.phases.home_acceptance_radius_m",
            p.home_acceptance_radius_m,
            "m",
        )?;

        let a = &self.aborts;
        non_negative("supervisor.aborts.keel_margin_m", a.keel_margin_m, "m")?;
        positive("supervisor.aborts.max_depth_m", a.max_depth_m, "m")?;
        non_negative(
            "supervisor.aborts.conflict_time_limit_s",
            a.conflict_time_limit_s,
            "s",
        )?;

        let b = &self.battery;
        positive("supervisor.battery.capacity_wh", b.capacity_wh, "Wh")?;
        let soc0 = b.initial_state_of_charge;
        if !(soc0.is_finite() && soc0 > 0.0 && soc0 <= 1.0) {
            return Err(ConfigError::new(
                "supervisor.battery.initial_state_of_charge",
                soc0,
                "in (0, 1] (fraction of capacity)",
            ));
        }
        non_negative("supervisor.battery.hotel_load_w", b.hotel_load_w, "W")?;
        let r = b.reserve_fraction;
        if !(r.is_finite() && (0.0..1.0).contains(&r)) {
            return Err(ConfigError::new(
                "supervisor.battery.reserve_fraction",
                r,
                "in [0, 1) (fraction of capacity)",
            ));
        }
        non_negative(
            "supervisor.battery.return_energy_factor",
            b.return_energy_factor,
            "(dimensionless)",
        )?;
        positive(
            "supervisor.battery.return_speed_mps",
            b.return_speed_mps,
            "m/s",
        )?;
        for (i, w) in b.warning_state_of_charge.iter().enumerate() {
            if !(w.is_finite() && *w > 0.0 && *w < 1.0) {
                return Err(ConfigError::new(
                    format!("supervisor.battery.warning_state_of_charge[{i}]"),
                    w,
                    "in (0, 1) (fraction of capacity)",
                ));
            }
        }

        let s = &self.sensors;
        non_negative(
            "supervisor.sensors.moving_speed_min_mps",
            s.moving_speed_min_mps,
            "m/s",
        )?;
        for id in SensorId::ALL {
            let w = s.watch(id);
            let name = id.name();
            for (check, v) in [
                ("silent_timeout_s", w.silent_timeout_s),
                ("frozen_timeout_s", w.frozen_timeout_s),
                ("non_finite_timeout_s", w.non_finite_timeout_s),
            ] {
                if let Some(v) = v {
                    non_negative(&format!("supervisor.sensors.{name}.{check}"), v, "s")?;
                }
            }
        }

        let l = self.radiance.l_min_w_m2_sr_nm;
        if !l.is_finite() {
            return Err(ConfigError::new(
                "supervisor.radiance.l_min_w_m2_sr_nm",
                l,
                "a finite radiance in W m^-2 sr^-1 nm^-1",
            ));
        }
        Ok(())
    }
}

/// The mission: waypoints, launch point, survey depth, duration and tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionPlan {
    /// Survey waypoints (north, east), m, in the order they are followed (Table B.1).
    pub waypoints_ne_m: Vec<[f64; 2]>,
    /// Launch point (north, east, down), m: where the vehicle starts and must return to (the hole
    /// in the ice or the topside's position, thesis 2.1.3).
    pub launch_ned_m: [f64; 3],
    /// Survey depth, m (15 m in the sensor cases, 10 m in the UHI cases).
    pub survey_depth_m: f64,
    /// Survey altitude below the ice, m, if the survey is altitude-referenced: Descent also ends when
    /// the measured altitude is within tolerance of it. `None` for depth-referenced surveys.
    pub survey_altitude_m: Option<f64>,
    /// Mission duration, s (1000 s in the thesis). Must be a whole number of ticks.
    pub duration_s: f64,
    /// The base tick Δt, s (0.04 s by default).
    pub dt_s: f64,
}

impl MissionPlan {
    /// The thesis mission: Table B.1 waypoints, start at N = 225, E = 50 at `survey_depth_m`
    /// (15 m sensor cases, 10 m UHI cases), 1000 s, Δt = 0.04 s.
    pub fn thesis(survey_depth_m: f64) -> Self {
        Self {
            waypoints_ne_m: vec![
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
            ],
            launch_ned_m: [225.0, 50.0, survey_depth_m],
            survey_depth_m,
            survey_altitude_m: None,
            duration_s: 1000.0,
            dt_s: 0.04,
        }
    }

    /// Check every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("mission.dt_s", self.dt_s, "s")?;
        positive("mission.duration_s", self.duration_s, "s")?;
        let n = self.duration_s / self.dt_s;
        if (n - n.round()).abs() > 1e-6 {
            return Err(ConfigError::new(
                "mission.duration_s",
                self.duration_s,
                format!("a whole number of ticks of dt_s = {} s", self.dt_s),
            ));
        }
        if self.waypoints_ne_m.is_empty() {
            return Err(ConfigError::new(
                "mission.waypoints_ne_m",
                "[]",
                "at least one waypoint",
            ));
        }
        for (i, w) in self.waypoints_ne_m.iter().enumerate() {
            for (j, x) in w.iter().enumerate() {
                if !x.is_finite() {
                    return Err(ConfigError::new(
                        format!("mission.waypoints_ne_m[{i}][{j}]"),
                        x,
                        "finite m",
                    ));
                }
            }
        }
        for (j, x) in self.launch_ned_m.iter().enumerate() {
            if !x.is_finite() {
                return Err(ConfigError::new(
                    format!("mission.launch_ned_m[{j}]"),
                    x,
                    "finite m",
                ));
            }
        }
        non_negative("mission.survey_depth_m", self.survey_depth_m, "m")?;
        if let Some(a) = self.survey_altitude_m {
            positive("mission.survey_altitude_m", a, "m")?;
        }
        Ok(())
    }

    /// Number of ticks of the mission, N = duration_s / dt_s (validated to be whole).
    pub fn duration_ticks(&self) -> u64 {
        (self.duration_s / self.dt_s).round() as u64
    }
}

fn positive(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, format!("> 0 {unit}")))
    }
}

fn non_negative(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, format!(">= 0 {unit}")))
    }
}

/// Whole ticks covering `seconds`: ⌈seconds / dt⌉, with a 1e-9 guard so that 2 s / 0.04 s is 50
/// ticks and not 51 because of binary rounding.
pub(crate) fn ticks_for(seconds: f64, dt_s: f64) -> u64 {
    ((seconds / dt_s) - 1e-9).ceil().max(0.0) as u64
}
