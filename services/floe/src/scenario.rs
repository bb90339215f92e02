//! Scenario files: one TOML file per experiment, every physical value explicit.
//!
//! A scenario has a `[scenario]` header (name, source in the thesis, seed, duration, Δt), the
//! `[mission]` (start state, Table B.1 waypoints, whether the controller is fed the estimate
//! or the truth), the `[location]` for the geomagnetic declination, the `[ice]` field, and one
//! section per service holding that core's configuration verbatim (`[plant]`, `[sensors]`,
//! `[estimator]`, `[controller]`, `[supervisor]`). Unknown keys are rejected everywhere; a
//! parse or range error names the file, line, column and field, and what was expected.
//!
//! The thesis scenarios in `scenarios/thesis/` are written from the presets below by
//! `floe scenario write`, so that the files and the cores' `thesis()` constructors agree; a
//! test checks that the checked-in files still parse and equal their preset.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use floe_controller::ControllerConfig;
use floe_estimator::EstimatorConfig;
use floe_plant::{IceConfig, PlantConfig};
use floe_sensors::SensorsConfig;
use floe_supervisor::SupervisorConfig;

/// `[scenario]`: what this run is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub name: String,
    pub description: String,
    /// Where in the thesis it comes from (section, table, figure).
    pub source: String,
    /// Seed of every random process (sensor noise, ice generator, currents).
    pub seed: u64,
    /// Mission duration [s].
    pub duration_s: f64,
    /// Base step Δt [s] (sim time = tick · Δt).
    pub dt_s: f64,
}

/// What the controller is fed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// The EKF's estimate (sensor cases, Fig. 4.8).
    Estimate,
    /// The plant's true state (perfect-state case, Fig. 4.7).
    Truth,
}

/// `[mission]`: the start state and the route (section 3.1, Table B.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    /// Start position [N, E, D] [m].
    pub start_ned_m: [f64; 3],
    /// Start heading [deg].
    pub start_heading_deg: f64,
    /// Start surge speed [m/s].
    pub start_speed_mps: f64,
    /// What the controller is fed. (The waypoints of Table B.1 are `controller.los.waypoints_ne_m`.)
    pub feedback: Feedback,
}

/// `[location]`: where and when, for the declination (section 3.2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Location {
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// Date `YYYY-MM-DD`.
    pub date: String,
}

/// `[ice]`: the ice field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case", deny_unknown_fields)]
pub enum IceSection {
    /// The seeded synthetic deformed-ice generator.
    Generated(IceConfig),
    /// A gridded ice-draft file (path relative to the scenario file).
    Grid { file: PathBuf },
    /// Level ice of one draft everywhere [m].
    Flat { draft_m: f64, snow_m: f64 },
}

/// How a participant is provided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ParticipantOverride {
    /// Start this command instead of the Rust service (e.g. `["python3", "-m", "…"]`).
    pub command: Option<Vec<String>>,
    /// Do not start anything: wait for an external process to join.
    #[serde(default)]
    pub external: bool,
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub scenario: Meta,
    pub mission: Mission,
    pub location: Location,
    pub ice: IceSection,
    pub plant: PlantConfig,
    pub sensors: SensorsConfig,
    pub estimator: EstimatorConfig,
    pub controller: ControllerConfig,
    pub supervisor: SupervisorConfig,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub participants: BTreeMap<String, ParticipantOverride>,
}

/// A scenario that could not be loaded: file, line, column, field, what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct ScenarioError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub field: String,
    pub message: String,
}

/// Line and column (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// Finds the byte span of a dotted key path (`sensors.dvl.rate_hz`) in a TOML text.
fn span_of(text: &str, path: &str) -> Option<std::ops::Range<usize>> {
    let doc: toml_edit::ImDocument<&str> = toml_edit::ImDocument::parse(text).ok()?;
    let mut item: &toml_edit::Item = doc.as_item();
    let mut span = None;
    for part in path.split('.') {
        let (key, idx) = match part.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let table = item.as_table_like()?;
        let (k, v) = table.get_key_value(key)?;
        span = k.span().or(span);
        item = v;
        if let Some(i) = idx {
            let arr = item.as_array()?;
            let val = arr.get(i)?;
            span = val.span().or(span);
            return span;
        }
    }
    span
}

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 0,
            column: 0,
            field: "(file)".into(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, &file)
    }

    /// Parses and validates scenario text (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let de = toml::de::Deserializer::new(text);
        let mut path = String::new();
        let parsed: Result<Scenario, _> = serde_path_to_error::deserialize(de).map_err(|e| {
            path = e.path().to_string();
            e.into_inner()
        });
        let scenario = match parsed {
            Ok(s) => s,
            Err(e) => {
                let (line, column) = e
                    .span()
                    .map(|s| line_col(text, s.start))
                    .or_else(|| span_of(text, &path).map(|s| line_col(text, s.start)))
                    .unwrap_or((0, 0));
                let field = if path.is_empty() || path == "." { "(document)".to_string() } else { path };
                return Err(ScenarioError {
                    file: file.to_string(),
                    line,
                    column,
                    field,
                    message: e.message().trim().to_string(),
                });
            }
        };
        if let Err((field, message)) = scenario.validate() {
            let (line, column) = span_of(text, &field).map(|s| line_col(text, s.start)).unwrap_or((0, 0));
            return Err(ScenarioError { file: file.to_string(), line, column, field, message });
        }
        Ok(scenario)
    }

    /// Range checks with units; returns (dotted field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let m = &self.scenario;
        let check = |ok: bool, field: &str, msg: String| if ok { Ok(()) } else { Err((field.to_string(), msg)) };
        check(
            m.dt_s.is_finite() && m.dt_s > 0.0 && m.dt_s <= 1.0,
            "scenario.dt_s",
            format!("{} s: expected 0 < dt_s ≤ 1 s", m.dt_s),
        )?;
        check(
            m.duration_s.is_finite() && m.duration_s > 0.0 && m.duration_s <= 86_400.0,
            "scenario.duration_s",
            format!("{} s: expected 0 < duration_s ≤ 86400 s", m.duration_s),
        )?;
        let ticks = m.duration_s / m.dt_s;
        check(
            (ticks - ticks.round()).abs() < 1e-9 * ticks.max(1.0),
            "scenario.duration_s",
            format!("{} s is not a whole number of ticks of {} s", m.duration_s, m.dt_s),
        )?;
        check(
            (0.0..=500.0).contains(&self.mission.start_ned_m[2]),
            "mission.start_ned_m",
            format!("depth {} m: expected 0 … 500 m", self.mission.start_ned_m[2]),
        )?;
        check(
            (-90.0..=90.0).contains(&self.location.latitude_deg),
            "location.latitude_deg",
            format!("{}°: expected −90° … 90°", self.location.latitude_deg),
        )?;
        check(
            (-180.0..=360.0).contains(&self.location.longitude_deg),
            "location.longitude_deg",
            format!("{}°: expected −180° … 360°", self.location.longitude_deg),
        )?;
        self.date().map_err(|e| ("location.date".to_string(), e))?;
        for (name, o) in &self.participants {
            check(
                ["plant", "sensors", "estimator", "controller", "supervisor"].contains(&name.as_str()),
                &format!("participants.{name}"),
                "expected one of plant, sensors, estimator, controller, supervisor".into(),
            )?;
            check(
                !(o.external && o.command.is_some()),
                &format!("participants.{name}"),
                "`command` and `external = true` exclude each other".into(),
            )?;
        }
        self.plant.validate().map_err(|e| (format!("plant.{}", e.field), e.to_string()))?;
        self.sensors.validate().map_err(|e| (format!("sensors.{}", e.field), e.to_string()))?;
        self.estimator.validate().map_err(|e| (format!("estimator.{}", e.field), e.to_string()))?;
        self.controller.validate().map_err(|e| (format!("controller.{}", e.field), e.to_string()))?;
        self.supervisor.validate().map_err(|e| (format!("supervisor.{}", e.field), e.to_string()))?;
        Ok(())
    }

    /// The location's date.
    pub fn date(&self) -> Result<floe_sensors::CalendarDate, String> {
        let parts: Vec<&str> = self.location.date.split('-').collect();
        let bad = || format!("`{}`: expected a date YYYY-MM-DD", self.location.date);
        if parts.len() != 3 {
            return Err(bad());
        }
        let year = parts[0].parse().map_err(|_| bad())?;
        let month = parts[1].parse().map_err(|_| bad())?;
        let day = parts[2].parse().map_err(|_| bad())?;
        Ok(floe_sensors::CalendarDate { year, month, day })
    }

    /// Last tick of the run (inclusive): duration / Δt.
    pub fn last_tick(&self) -> u64 {
        (self.scenario.duration_s / self.scenario.dt_s).round() as u64
    }

    /// Δt in integer nanoseconds.
    pub fn dt_ns(&self) -> u64 {
        (self.scenario.dt_s * 1e9).round() as u64
    }

    /// The scenario as TOML (what `floe scenario write` puts in a file).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scenario serialises")
    }
}

/// The thesis' cases (and what goes beyond them), built from the cores' thesis constructors.
pub mod presets {
    use super::*;

    /// (file stem, description, source) of every preset.
    pub const ALL: &[(&str, &str, &str)] = &[
        ("perfect-state", "Lawn-mower survey at 15 m depth with the controller fed the true state", "Thesis section 3.1 and 4.3, Fig. 4.7"),
        ("sensors-ekf", "Lawn-mower survey at 15 m depth, sensor models and the unaided 9-state EKF", "Thesis sections 3.2 and 4.1-4.3, Tables 3.1-3.2, Figs. 4.1-4.8"),
        ("uhi-general", "UHI altitude law under the ice, general case", "Thesis section 4.4.1, Table 4.1, Figs. 4.10-4.18"),
        ("uhi-conservative", "UHI altitude law, conservative case", "Thesis section 4.4.2, Table 4.2, Figs. 4.19, 4.21, 4.23-4.24"),
        ("uhi-risk-willing", "UHI altitude law, risk-willing case", "Thesis section 4.4.2, Table 4.2, Figs. 4.20, 4.22-4.24"),
        ("uhi-mpc", "UHI altitude law with the altitude MPC on the pitch reference", "Thesis sections 3.4 and 4.4.4, Table 4.3, Figs. 4.25-4.26"),
        ("aided-ekf", "Beyond the thesis: the EKF with bias states aided by USBL fixes", "Thesis section 4.5, Fig. 4.27 (further work)"),
    ];

    /// The preset called `name`.
    pub fn preset(name: &str) -> Option<Scenario> {
        let (stem, description, source) = *ALL.iter().find(|p| p.0 == name)?;
        let uhi = stem.starts_with("uhi");
        let depth = if uhi { 10.0 } else { 15.0 };
        let seed = 1;
        let mut controller = match stem {
            "uhi-mpc" => ControllerConfig::thesis_uhi_mpc(),
            _ if uhi => ControllerConfig::thesis_uhi(),
            _ => ControllerConfig::thesis_sensor(),
        };
        match stem {
            "uhi-conservative" => controller.uhi_law = floe_controller::UhiLawConfig::conservative(),
            "uhi-risk-willing" => controller.uhi_law = floe_controller::UhiLawConfig::risk_willing(),
            _ => {}
        }
        // Deviations from the thesis' printed settings, each an option whose thesis form stays
        // available (see the scenario README section "Deviations"):
        // - LOS crab angle low-passed (5 s): the raw β = asin(v/U) of eq. 2.47 feeds the
        //   vehicle's own turning sway back into ψ_d (a ±1° heading limit cycle).
        controller.los.crab_filter_s = 5.0;
        if stem == "uhi-mpc" {
            // - MPC plans from θ_d and estimates heave: the thesis' integrate mode oscillates
            //   ±15° on this plant.
            controller.mpc.theta_d_mode = floe_controller::ThetaDMode::ReferenceState;
            controller.mpc.heave_filter_s = 5.0;
        }
        let mut supervisor = SupervisorConfig::thesis();
        supervisor.radiance.l_min_w_m2_sr_nm = controller.uhi_law.radiance_threshold;
        let mut sensors = SensorsConfig::thesis();
        let mut estimator = EstimatorConfig::thesis(0.0);
        // - The EKF linearises with the full Jacobian: with the thesis' frozen R(Θ̂), T(Θ̂)
        //   pitch and roll are unobservable and Table 3.2's gyro Gauss–Markov error drives
        //   pitch to the θ = ±90° singularity within about a minute.
        estimator.linearisation = floe_estimator::Linearisation::Jacobian;
        if stem == "aided-ekf" {
            estimator = EstimatorConfig::thesis_aided(0.0);
            sensors.usbl.enabled = true;
        }
        Some(Scenario {
            scenario: Meta {
                name: stem.into(),
                description: description.into(),
                source: source.into(),
                seed,
                duration_s: 1000.0,
                dt_s: 0.04,
            },
            mission: Mission {
                start_ned_m: [225.0, 50.0, depth],
                start_heading_deg: 90.0,
                start_speed_mps: 1.3,
                feedback: if stem == "perfect-state" { Feedback::Truth } else { Feedback::Estimate },
            },
            location: Location { latitude_deg: 78.0, longitude_deg: 15.5, date: "2020-06-01".into() },
            ice: IceSection::Generated(IceConfig::thesis_like(seed)),
            plant: PlantConfig::remus100_thesis(),
            sensors,
            estimator,
            controller,
            supervisor,
            participants: BTreeMap::new(),
        })
    }
}
