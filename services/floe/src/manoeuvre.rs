//! Open-loop manoeuvres, as naval architects run them: the `[manoeuvre]` section of a scenario,
//! the participant that replaces the controller with a fixed command schedule, and the
//! steady-state figures of the run's truth trajectory.
//!
//! A manoeuvre scenario (`scenarios/manoeuvres/`) drives the plant with scheduled actuator
//! commands ξ = [n, δ_s, δ_r] (eq. 2.39) instead of the autopilots (eq. 2.40-2.43): a straight run
//! at a fixed shaft speed, a turning circle, a stern-fin step. Everything else is the mission
//! run — all five participants, the same roster, the same bus — so the figures come out of
//! `floe run` exactly as a mission's do, from the plant's truth as recorded in `timeseries.csv`.
//!
//! ```toml
//! [[manoeuvre.schedule]]      # one entry per command change, the first at 0 s
//! from_s = 0.0
//! shaft_rev_s = "trim"        # or a number [rev/s]; "trim" holds the mission start speed
//! delta_s_deg = 0.0           # stern fins [deg], positive = nose down
//! delta_r_deg = 15.0          # rudder [deg], positive = turn to port
//!
//! [[manoeuvre.windows]]       # where to measure, one or more
//! name = "steady"
//! from_s = 100.0
//! to_s = 300.0
//! ```
//!
//! `"trim"` is the shaft speed that holds the mission's start speed in straight, level running,
//! n = u √(D₁₁ / (K_T ρ D⁴)) (eq. 2.33 against D₁₁|u|u of eq. A.3; 1.6723 rev/s for 1.3 m/s).
//! Degrees are converted to radians here, at the edge.
//!
//! The measurements are the plant crate's ([`floe_plant::manoeuvre::measure_steady`]): mean speed
//! through the water, surge, heading rate, turning diameter (least-squares circle fit and 2U/|ψ̇|),
//! pitch, roll and depth rate over each window.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_plant::manoeuvre::{measure_steady, steady_shaft_speed_rev_s, TrajectorySample};
use floe_schemas::{AltitudeMode, ControlOutput, MissionStatus, SensorFrame, StateEstimate};

use crate::scenario::Scenario;

/// `[manoeuvre]`: the command schedule and the measurement windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manoeuvre {
    /// The commands, by start time; each holds until the next one starts. The first starts at 0 s.
    pub schedule: Vec<CommandStep>,
    /// Where the steady-state figures are measured.
    pub windows: Vec<Window>,
}

/// One entry of the schedule: the command applied from `from_s` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandStep {
    /// Start time [s] (a whole number of ticks).
    pub from_s: f64,
    /// Propeller shaft speed n [rev/s], or `"trim"`.
    pub shaft_rev_s: ShaftSpeed,
    /// Stern-fin angle δ_s [deg]; positive = nose down.
    pub delta_s_deg: f64,
    /// Rudder angle δ_r [deg]; positive = turn to port.
    pub delta_r_deg: f64,
}

/// A shaft-speed command: a value, or the trim speed of the mission's start speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShaftSpeed {
    /// The shaft speed that holds `mission.start_speed_mps` in straight, level running.
    Trim,
    /// A fixed shaft speed [rev/s].
    RevS(f64),
}

impl Serialize for ShaftSpeed {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ShaftSpeed::Trim => s.serialize_str("trim"),
            ShaftSpeed::RevS(n) => s.serialize_f64(*n),
        }
    }
}

impl<'de> Deserialize<'de> for ShaftSpeed {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = ShaftSpeed;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a shaft speed in rev/s or \"trim\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<ShaftSpeed, E> {
                Ok(ShaftSpeed::RevS(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ShaftSpeed, E> {
                Ok(ShaftSpeed::RevS(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ShaftSpeed, E> {
                Ok(ShaftSpeed::RevS(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ShaftSpeed, E> {
                match v {
                    "trim" => Ok(ShaftSpeed::Trim),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A measurement window [from_s, to_s] (both ends included).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Its key in the report (`report.json` → `manoeuvre.windows.<name>`).
    pub name: String,
    /// Start [s].
    pub from_s: f64,
    /// End [s].
    pub to_s: f64,
}

/// Whole ticks of `t_s` at Δt, or `None` when `t_s` is not a whole number of ticks.
fn whole_ticks(t_s: f64, dt_s: f64) -> Option<u64> {
    let k = t_s / dt_s;
    ((k - k.round()).abs() < 1e-9 * k.abs().max(1.0) && k >= -0.5).then(|| k.round() as u64)
}

impl Manoeuvre {
    /// Range checks against the scenario (duration, Δt, the plant's actuator limits); returns
    /// (dotted field, message) like [`Scenario::validate`].
    pub fn validate(&self, s: &Scenario) -> Result<(), (String, String)> {
        let dt = s.scenario.dt_s;
        let duration = s.scenario.duration_s;
        let act = &s.plant.actuators;
        let fin_max_deg = act.fin_max_rad.to_degrees();
        let err = |field: String, msg: String| Err((field, msg));
        if self.schedule.is_empty() {
            return err(
                "manoeuvre.schedule".into(),
                "empty: expected at least one command, the first from 0 s".into(),
            );
        }
        let mut previous: Option<f64> = None;
        for (i, c) in self.schedule.iter().enumerate() {
            let f = |name: &str| format!("manoeuvre.schedule[{i}].{name}");
            if i == 0 && c.from_s != 0.0 {
                return err(
                    f("from_s"),
                    format!(
                        "{} s: the first command must start at 0 s (the plant needs a command from tick 0)",
                        c.from_s
                    ),
                );
            }
            if !(c.from_s.is_finite() && c.from_s >= 0.0 && c.from_s < duration) {
                return err(
                    f("from_s"),
                    format!(
                        "{} s: expected 0 ≤ from_s < duration {duration} s",
                        c.from_s
                    ),
                );
            }
            if whole_ticks(c.from_s, dt).is_none() {
                return err(
                    f("from_s"),
                    format!("{} s is not a whole number of ticks of {dt} s", c.from_s),
                );
            }
            if let Some(p) = previous {
                if c.from_s <= p {
                    return err(
                        f("from_s"),
                        format!(
                            "{} s: the schedule must be in increasing time (the previous entry starts at {p} s)",
                            c.from_s
                        ),
                    );
                }
            }
            previous = Some(c.from_s);
            if let ShaftSpeed::RevS(n) = c.shaft_rev_s {
                if !(n.is_finite() && n.abs() <= act.shaft_max_rev_s) {
                    return err(
                        f("shaft_rev_s"),
                        format!(
                            "{n} rev/s: expected |n| ≤ plant.actuators.shaft_max_rev_s = {} rev/s, or \"trim\"",
                            act.shaft_max_rev_s
                        ),
                    );
                }
            }
            for (name, v) in [
                ("delta_s_deg", c.delta_s_deg),
                ("delta_r_deg", c.delta_r_deg),
            ] {
                if !(v.is_finite() && v.abs() <= fin_max_deg + 1e-9) {
                    return err(
                        f(name),
                        format!(
                            "{v}°: expected |δ| ≤ plant.actuators.fin_max_rad = {fin_max_deg:.1}°"
                        ),
                    );
                }
            }
        }
        if self
            .schedule
            .iter()
            .any(|c| c.shaft_rev_s == ShaftSpeed::Trim)
            && !(s.mission.start_speed_mps.is_finite() && s.mission.start_speed_mps > 0.0)
        {
            return err(
                "mission.start_speed_mps".into(),
                format!(
                    "{} m/s: \"trim\" holds the start speed, expected > 0 m/s",
                    s.mission.start_speed_mps
                ),
            );
        }
        if self.windows.is_empty() {
            return err(
                "manoeuvre.windows".into(),
                "empty: expected at least one measurement window".into(),
            );
        }
        for (i, w) in self.windows.iter().enumerate() {
            let f = |name: &str| format!("manoeuvre.windows[{i}].{name}");
            if w.name.trim().is_empty() {
                return err(f("name"), "empty: expected a name for the report".into());
            }
            if self.windows[..i].iter().any(|o| o.name == w.name) {
                return err(f("name"), format!("`{}` is used twice", w.name));
            }
            if !(w.from_s.is_finite() && w.from_s >= 0.0) {
                return err(f("from_s"), format!("{} s: expected ≥ 0 s", w.from_s));
            }
            if !(w.to_s.is_finite() && w.to_s <= duration && w.to_s >= w.from_s + 2.0 * dt) {
                return err(
                    f("to_s"),
                    format!(
                        "{} s: expected from_s + 2 Δt = {} s ≤ to_s ≤ duration {duration} s",
                        w.to_s,
                        w.from_s + 2.0 * dt
                    ),
                );
            }
        }
        Ok(())
    }

    /// The commanded ξ = [n rev/s, δ_s rad, δ_r rad] of each schedule entry, with its first tick.
    pub fn resolve(&self, s: &Scenario) -> Vec<(u64, [f64; 3])> {
        let trim = trim_shaft_rev_s(s);
        self.schedule
            .iter()
            .map(|c| {
                let n = match c.shaft_rev_s {
                    ShaftSpeed::Trim => trim,
                    ShaftSpeed::RevS(n) => n,
                };
                (
                    whole_ticks(c.from_s, s.scenario.dt_s).unwrap_or(0),
                    [n, c.delta_s_deg.to_radians(), c.delta_r_deg.to_radians()],
                )
            })
            .collect()
    }
}

/// The trim shaft speed of a scenario: the one that holds `mission.start_speed_mps` in straight,
/// level running (eq. 2.33 against D₁₁|u|u, [`steady_shaft_speed_rev_s`]).
pub fn trim_shaft_rev_s(s: &Scenario) -> f64 {
    steady_shaft_speed_rev_s(&s.plant.vehicle, s.mission.start_speed_mps)
}

/// The `controller` participant of a manoeuvre scenario: publishes the scheduled command every
/// tick, ignoring the estimate, the measurements and the mission command (it still decodes them,
/// so a malformed sample ends the run as it would with the autopilots).
///
/// Roster (as the controller shell's): inputs `[0]` estimator/estimate, `[1]`
/// sensors/measurements, `[2]` supervisor/mission (delayed); output `command`
/// ([`ControlOutput`]) with the references NaN (there are none), mode `DepthHold` and no events.
pub struct ManoeuvreController {
    /// (first tick, ξ) of each schedule entry, in increasing tick order.
    steps: Vec<(u64, [f64; 3])>,
    dt_s: f64,
}

impl ManoeuvreController {
    /// The controller of scenario `s`, whose `[manoeuvre]` is `m`.
    pub fn new(m: &Manoeuvre, s: &Scenario) -> Result<Self> {
        m.validate(s)
            .map_err(|(field, msg)| anyhow::anyhow!("{field}: {msg}"))?;
        Ok(ManoeuvreController {
            steps: m.resolve(s),
            dt_s: s.scenario.dt_s,
        })
    }

    /// The command in force at tick `tick` (the plant applies it at tick + 1).
    pub fn command_at(&self, tick: u64) -> [f64; 3] {
        self.steps
            .iter()
            .rev()
            .find(|(k, _)| *k <= tick)
            .map(|(_, c)| *c)
            .unwrap_or(self.steps[0].1)
    }

    /// The bus sample of tick `tick`.
    pub fn sample(&self, tick: u64) -> ControlOutput {
        ControlOutput {
            t_s: tick as f64 * self.dt_s,
            command: self.command_at(tick),
            desired_heading_rad: f64::NAN,
            desired_pitch_rad: f64::NAN,
            desired_altitude_m: f64::NAN,
            desired_depth_m: f64::NAN,
            desired_speed_mps: f64::NAN,
            mode: AltitudeMode::DepthHold,
            active_waypoint: 0,
            cross_track_m: f64::NAN,
            lookahead_point_ne_m: [f64::NAN; 2],
            altitude_conflict: false,
            mpc: None,
            events: vec![],
        }
    }
}

impl Participant for ManoeuvreController {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let _: StateEstimate = inputs.require(0)?;
        let _: SensorFrame = inputs.require(1)?;
        let _: Option<MissionStatus> = inputs.get(2)?;
        Ok(vec![Output::of("command", &self.sample(tick), 0)?])
    }
}

/// The truth trajectory and the applied actuators [n, δ_s, δ_r] of a run, from its
/// `timeseries.csv` (empty cells read as NaN).
pub fn read_timeseries(path: &Path) -> Result<(Vec<TrajectorySample>, Vec<[f64; 3]>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .with_context(|| format!("{}: empty, expected a header line", path.display()))?
        .split(',')
        .collect();
    let col = |name: &str| -> Result<usize> {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column `{name}`", path.display()))
    };
    let t = col("t_s")?;
    let eta = [
        "north_m",
        "east_m",
        "depth_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
    ]
    .map(col);
    let nu = ["u_mps", "v_mps", "w_mps", "p_radps", "q_radps", "r_radps"].map(col);
    let act = ["shaft_rev_s", "delta_s_rad", "delta_r_rad"].map(col);
    let idx = |a: [Result<usize>; 6]| -> Result<[usize; 6]> {
        let v: Vec<usize> = a.into_iter().collect::<Result<_>>()?;
        Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
    };
    let (eta, nu) = (idx(eta)?, idx(nu)?);
    let act: Vec<usize> = act.into_iter().collect::<Result<_>>()?;
    let mut samples = Vec::new();
    let mut applied = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            bail!(
                "{}:{}: {} cells, expected {} (the header's)",
                path.display(),
                i + 2,
                cells.len(),
                header.len()
            );
        }
        let num = |j: usize| -> Result<f64> {
            let c = cells[j];
            if c.is_empty() {
                return Ok(f64::NAN);
            }
            c.parse::<f64>().with_context(|| {
                format!(
                    "{}:{}: column `{}`: `{c}` is not a number",
                    path.display(),
                    i + 2,
                    header[j]
                )
            })
        };
        let six = |ix: &[usize; 6]| -> Result<[f64; 6]> {
            let mut out = [0.0; 6];
            for (o, j) in out.iter_mut().zip(ix) {
                *o = num(*j)?;
            }
            Ok(out)
        };
        samples.push(TrajectorySample {
            t_s: num(t)?,
            eta: six(&eta)?,
            nu: six(&nu)?,
        });
        applied.push([num(act[0])?, num(act[1])?, num(act[2])?]);
    }
    Ok((samples, applied))
}

/// The manoeuvre part of `report.json`: the trim shaft speed, the resolved schedule, and per
/// window the plant crate's [`floe_plant::manoeuvre::SteadyReport`] with pitch and roll in
/// degrees and the mean applied actuators. A window the run did not reach holds an `error`.
pub fn report(m: &Manoeuvre, s: &Scenario, dir: &Path) -> Result<serde_json::Value> {
    let (samples, applied) = read_timeseries(&dir.join("timeseries.csv"))?;
    let dt = s.scenario.dt_s;
    // Half a tick of slack: t_s is k·Δt in floating point.
    let eps = 0.5 * dt;
    let mut windows = serde_json::Map::new();
    for w in &m.windows {
        let inside: Vec<usize> = (0..samples.len())
            .filter(|&i| samples[i].t_s >= w.from_s - eps && samples[i].t_s <= w.to_s + eps)
            .collect();
        let last_t = samples.last().map(|x| x.t_s).unwrap_or(f64::NAN);
        let reached = inside
            .last()
            .is_some_and(|&i| samples[i].t_s >= w.to_s - eps);
        let traj: Vec<TrajectorySample> = inside.iter().map(|&i| samples[i]).collect();
        let value = match measure_steady(&traj, w.from_s - eps) {
            Some(r) if reached => {
                let mut v = serde_json::to_value(r)?;
                let n = inside.len() as f64;
                let mean = |j: usize| inside.iter().map(|&i| applied[i][j]).sum::<f64>() / n;
                let o = v
                    .as_object_mut()
                    .context("a SteadyReport is a JSON object")?;
                o.insert("samples".into(), inside.len().into());
                o.insert("pitch_deg".into(), r.pitch_rad.to_degrees().into());
                o.insert("roll_deg".into(), r.roll_rad.to_degrees().into());
                o.insert("applied_shaft_rev_s".into(), mean(0).into());
                o.insert("applied_delta_s_deg".into(), mean(1).to_degrees().into());
                o.insert("applied_delta_r_deg".into(), mean(2).to_degrees().into());
                v
            }
            _ => serde_json::json!({
                "error": format!(
                    "window `{}` ({} s to {} s) not measured: the run's truth ends at {last_t} s",
                    w.name, w.from_s, w.to_s
                )
            }),
        };
        windows.insert(w.name.clone(), value);
    }
    let schedule: Vec<serde_json::Value> = m
        .resolve(s)
        .iter()
        .map(|(k, c)| {
            serde_json::json!({
                "from_s": *k as f64 * dt,
                "shaft_rev_s": c[0],
                "delta_s_deg": c[1].to_degrees(),
                "delta_r_deg": c[2].to_degrees(),
            })
        })
        .collect();
    Ok(serde_json::json!({
        "trim_shaft_rev_s": trim_shaft_rev_s(s),
        "schedule": schedule,
        "windows": windows,
    }))
}

/// One summary line per window of a [`report`] value (in the scenario's window order).
pub fn summary_lines(m: &Manoeuvre, report: &serde_json::Value) -> Vec<String> {
    if let Some(e) = report.get("error") {
        return vec![format!("manoeuvre not measured: {e}")];
    }
    let windows: BTreeMap<&str, &serde_json::Value> = m
        .windows
        .iter()
        .filter_map(|w| Some((w.name.as_str(), report.get("windows")?.get(&w.name)?)))
        .collect();
    m.windows
        .iter()
        .filter_map(|w| {
            let v = windows.get(w.name.as_str())?;
            if let Some(e) = v.get("error").and_then(|e| e.as_str()) {
                return Some(format!("manoeuvre {e}"));
            }
            let x = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            let diameter = match v.get("turning_diameter_fit_m").and_then(|x| x.as_f64()) {
                Some(d) => format!("turning diameter {d:.2} m"),
                None => "no full turn".to_string(),
            };
            Some(format!(
                "manoeuvre {} {:.0}–{:.0} s: speed {:.3} m/s, yaw rate {:+.4} rad/s, {diameter}, pitch {:+.2}°, depth rate {:+.4} m/s",
                w.name,
                w.from_s,
                w.to_s,
                x("speed_mps"),
                x("yaw_rate_rad_s"),
                x("pitch_deg"),
                x("depth_rate_mps")
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The schedule holds each command from its start tick until the next one's.
    #[test]
    fn command_at_follows_the_schedule() {
        let c = ManoeuvreController {
            steps: vec![(0, [1.0, 0.0, 0.0]), (5, [2.0, 0.1, 0.0])],
            dt_s: 0.04,
        };
        assert_eq!(c.command_at(0), [1.0, 0.0, 0.0]);
        assert_eq!(c.command_at(4), [1.0, 0.0, 0.0]);
        assert_eq!(c.command_at(5), [2.0, 0.1, 0.0]);
        assert_eq!(c.command_at(1_000_000), [2.0, 0.1, 0.0]);
        let s = c.sample(25);
        assert_eq!(s.t_s, 1.0);
        assert!(s.desired_depth_m.is_nan() && s.events.is_empty());
    }

    /// `shaft_rev_s` reads a number or the word "trim", and nothing else.
    #[test]
    fn shaft_speed_parses_number_or_trim() {
        #[derive(Deserialize)]
        struct T {
            n: ShaftSpeed,
        }
        let p = |s: &str| toml::from_str::<T>(s).map(|t| t.n);
        assert_eq!(p("n = \"trim\"").unwrap(), ShaftSpeed::Trim);
        assert_eq!(p("n = 1.5").unwrap(), ShaftSpeed::RevS(1.5));
        assert_eq!(p("n = 2").unwrap(), ShaftSpeed::RevS(2.0));
        let e = p("n = \"fast\"").unwrap_err().to_string();
        assert!(e.contains("\"trim\""), "{e}");
    }
}
