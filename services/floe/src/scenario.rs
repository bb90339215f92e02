//! Scenario files: one TOML file per experiment, every physical value explicit.
//!
//! A scenario has a `[scenario]` header (name, source in the thesis, seed, duration, Δt), the
//! `[mission]` (start state, Table B.1 waypoints, whether the controller is fed the estimate
//! or the truth), the `[location]` for the geomagnetic declination, the `[ice]` field, and one
//! section per service holding that core's configuration verbatim (`[plant]`, `[sensors]`,
//! `[estimator]`, `[controller]`, `[supervisor]`). Unknown keys are rejected everywhere; a
//! parse or range error names the file, line, column and field, and what was expected.
//!
//! The thesis scenarios in `scenarios/thesis/` (and the abort scenarios in `scenarios/aborts/`)
//! are written from the presets of [`crate::presets`] by `floe scenario write`, so that the files
//! and the cores' `thesis()` constructors agree; `services/floe/tests/scenario_errors.rs` checks
//! that the checked-in files pass `floe scenario check` and equal their preset, and that every
//! file of the malformed-scenario table (`tests/scenarios/malformed/expected.toml`) fails with
//! exactly its error.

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
    /// `[manoeuvre]`: an open-loop command schedule replacing the autopilots
    /// (`scenarios/manoeuvres/`, see [`crate::manoeuvre`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manoeuvre: Option<crate::manoeuvre::Manoeuvre>,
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
///
/// Displayed as one line, `FILE:LINE:COLUMN: FIELD: MESSAGE`: LINE and COLUMN (1-based) point
/// at the offending key (or value, for an array element and a TOML syntax error; at the table
/// that lacks a key for a missing one); FIELD is the dotted path (`sensors.dvl.noise.white_std`,
/// `controller.los.waypoints_ne_m[1]`); MESSAGE says what was found and what was expected, with
/// the unit (`got -0.005, expected >= 0 m/s`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct ScenarioError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub field: String,
    pub message: String,
}

/// Line and column (1-based, the column in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

/// Splits one component of a dotted path into its key and array indices: `a[1][0]` → (`a`, [1, 0]).
fn key_and_indices(part: &str) -> (&str, Vec<usize>) {
    match part.split_once('[') {
        Some((key, rest)) => {
            let indices = rest
                .split('[')
                .filter_map(|i| i.trim_end_matches(']').parse().ok())
                .collect();
            (key, indices)
        }
        None => (part, Vec::new()),
    }
}

/// The byte span of a dotted path (`sensors.dvl.rate_hz`, `controller.los.waypoints_ne_m[1][0]`)
/// in a TOML document: the key's span, or the element's for an indexed path. `None` when the
/// path is not in the document.
fn span_of(doc: &toml_edit::ImDocument<&str>, path: &str) -> Option<std::ops::Range<usize>> {
    let mut item: &toml_edit::Item = doc.as_item();
    let mut value: Option<&toml_edit::Value> = None;
    let mut span = None;
    for part in path.split('.') {
        let (key, indices) = key_and_indices(part);
        let (k, v) = match value {
            Some(toml_edit::Value::InlineTable(t)) => {
                let (k, v) = t.get_key_value(key)?;
                (k, v)
            }
            Some(_) => return None,
            None => item.as_table_like()?.get_key_value(key)?,
        };
        span = k.span().or(span);
        item = v;
        value = v.as_value();
        for i in indices {
            let element = value?.as_array()?.get(i)?;
            span = element.span().or(span);
            value = Some(element);
        }
    }
    span
}

/// A test on one TOML value.
type ValueTest = Box<dyn Fn(&toml_edit::Value) -> bool>;

/// The value a serde "invalid type" message quotes (`invalid type: string "x", expected …`,
/// `invalid type: floating point `1.5`, expected …`), as a test on TOML values.
fn quoted_value(message: &str) -> Option<ValueTest> {
    let rest = message.strip_prefix("invalid type: ")?;
    let (what, _) = rest.split_once(", expected")?;
    if let Some(q) = what.strip_prefix("string ") {
        let q = q.to_string();
        return Some(Box::new(move |v| {
            v.as_str().is_some_and(|s| format!("{s:?}") == q)
        }));
    }
    let (kind, quoted) = what.split_once(" `")?;
    let quoted = quoted.strip_suffix('`')?.to_string();
    match kind {
        "floating point" => {
            let x: f64 = quoted.parse().ok()?;
            Some(Box::new(move |v| {
                v.as_float()
                    .is_some_and(|f| f == x || (f.is_nan() && x.is_nan()))
            }))
        }
        "integer" => {
            let x: i64 = quoted.parse().ok()?;
            Some(Box::new(move |v| v.as_integer() == Some(x)))
        }
        "boolean" => {
            let x: bool = quoted.parse().ok()?;
            Some(Box::new(move |v| v.as_bool() == Some(x)))
        }
        _ => None,
    }
}

/// Every leaf value under `item` that `matches`, with its dotted path below `prefix` and its
/// span.
fn find_values(
    item: &toml_edit::Item,
    prefix: &str,
    matches: &dyn Fn(&toml_edit::Value) -> bool,
    out: &mut Vec<(String, Option<std::ops::Range<usize>>)>,
) {
    fn in_value(
        v: &toml_edit::Value,
        path: String,
        matches: &dyn Fn(&toml_edit::Value) -> bool,
        out: &mut Vec<(String, Option<std::ops::Range<usize>>)>,
    ) {
        match v {
            toml_edit::Value::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    in_value(e, format!("{path}[{i}]"), matches, out);
                }
            }
            toml_edit::Value::InlineTable(t) => {
                for (k, e) in t.iter() {
                    in_value(e, format!("{path}.{k}"), matches, out);
                }
            }
            _ if matches(v) => out.push((path, v.span())),
            _ => {}
        }
    }
    if let Some(v) = item.as_value() {
        in_value(v, prefix.to_string(), matches, out);
    } else if let Some(t) = item.as_table_like() {
        for (k, e) in t.iter() {
            find_values(e, &format!("{prefix}.{k}"), matches, out);
        }
    }
}

/// A type error inside a section serde reads as a whole (the tagged `[ice]`) comes with the
/// section's path and span only. When exactly one value in that section is the one the message
/// quotes, that value is the culprit: returns its dotted path and span.
fn culprit_in_section(
    doc: &toml_edit::ImDocument<&str>,
    section: &str,
    message: &str,
) -> Option<(String, std::ops::Range<usize>)> {
    let matches = quoted_value(message)?;
    let mut item: &toml_edit::Item = doc.as_item();
    for part in section.split('.') {
        item = item.as_table_like()?.get(part)?;
    }
    // serde named a value (not a section): its own span is right.
    item.as_table_like()?;
    let mut found = Vec::new();
    find_values(item, section, &*matches, &mut found);
    match found.as_slice() {
        [(path, Some(span))] => Some((path.clone(), span.clone())),
        _ => None,
    }
}

/// The span of the value at a dotted path (its key's, or an array element's, when the value
/// carries none).
fn value_span(doc: &toml_edit::ImDocument<&str>, path: &str) -> Option<std::ops::Range<usize>> {
    let mut item: &toml_edit::Item = doc.as_item();
    for part in path.split('.') {
        let (key, indices) = key_and_indices(part);
        if !indices.is_empty() {
            return span_of(doc, path);
        }
        item = item.as_table_like()?.get(key)?;
    }
    item.as_value()
        .and_then(|v| v.span())
        .or_else(|| span_of(doc, path))
}

/// The path below `[ice]` of an error in a generated-ice section. serde reads the tagged
/// `[ice]` as a whole and reports only `ice`; deserializing the table (without its `source`
/// tag) straight into [`IceConfig`] gives the same error with its full path.
fn generated_ice_error_path(text: &str) -> Option<String> {
    let doc: toml::Table = toml::from_str(text).ok()?;
    let mut ice = doc.get("ice")?.as_table()?.clone();
    if ice.remove("source")?.as_str()? != "generated" {
        return None;
    }
    let err = serde_path_to_error::deserialize::<_, IceConfig>(toml::Value::Table(ice)).err()?;
    let path = err.path().to_string();
    (!path.is_empty() && path != ".").then(|| format!("ice.{path}"))
}

/// Line and column of `field` in the document, or of its nearest ancestor present there
/// (a missing key is reported at its table); 1:1 when none is.
fn locate(doc: Option<&toml_edit::ImDocument<&str>>, text: &str, field: &str) -> (usize, usize) {
    let Some(doc) = doc else {
        return (1, 1);
    };
    let mut path = field;
    loop {
        if let Some(s) = span_of(doc, path) {
            return line_col(text, s.start);
        }
        match path.rfind(['.', '[']) {
            Some(i) => path = &path[..i],
            None => return (1, 1),
        }
    }
}

/// The unit a field declares by the suffix of its name (`duration_s` → s, `rate_hz` → Hz);
/// `None` for dimensionless fields and names without a unit suffix. Array indices are ignored.
pub fn unit_of(field: &str) -> Option<&'static str> {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_w_m2_sr_nm", "W m^-2 sr^-1 nm^-1"),
        ("_radps_per_sqrt_hz", "rad/s/sqrt(Hz)"),
        ("_mps2_per_sqrt_hz", "m/s^2/sqrt(Hz)"),
        ("_rpm_per_mps2", "rpm s^2/m"),
        ("_rpm_per_mps", "rpm s/m"),
        ("_rpm_per_m", "rpm/m"),
        ("_m_per_rad", "m/rad"),
        ("_kg_m3", "kg/m^3"),
        ("_rad_s", "rad/s"),
        ("_rev_s", "rev/s"),
        ("_per_s", "1/s"),
        ("_per_m", "1/m"),
        ("_radps", "rad/s"),
        ("_mps2", "m/s^2"),
        ("_mps", "m/s"),
        ("_m2", "m^2"),
        ("_deg", "deg"),
        ("_rad", "rad"),
        ("_hz", "Hz"),
        ("_wh", "Wh"),
        ("_w", "W"),
        ("_n", "N"),
        ("_j", "J"),
        ("_s", "s"),
        ("_m", "m"),
    ];
    let leaf = field.rsplit('.').next().unwrap_or(field);
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    SUFFIXES
        .iter()
        .find(|(suffix, _)| leaf.ends_with(suffix))
        .map(|(_, unit)| *unit)
}

/// What a value of the thesis presets at `path` looks like, for "missing" errors: the kind of
/// value with its unit and an example (`a number in deg, e.g. start_heading_deg = 90.0`), or the
/// keys of a table. `None` when no preset has the path (e.g. a field of another enum variant).
fn expected_shape(path: &str) -> Option<String> {
    let leaf = path.rsplit('.').next().unwrap_or(path);
    let value = crate::presets::ALL.iter().find_map(|(stem, _, _)| {
        let preset = toml::Value::try_from(crate::presets::preset(stem)?).ok()?;
        path.split('.')
            .try_fold(preset, |v, key| v.get(key).cloned())
    })?;
    let unit = unit_of(path)
        .map(|u| format!(" in {u}"))
        .unwrap_or_default();
    Some(match &value {
        toml::Value::Table(t) => format!(
            "a table [{path}] with {}",
            t.keys().cloned().collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Float(_) => format!("a number{unit}, e.g. {leaf} = {value}"),
        toml::Value::Integer(_) => format!("a whole number{unit}, e.g. {leaf} = {value}"),
        toml::Value::Boolean(_) => format!("true or false, e.g. {leaf} = {value}"),
        toml::Value::String(_) => format!("a string, e.g. {leaf} = {value}"),
        toml::Value::Array(a) => format!("an array of {}{unit}", a.len()),
        toml::Value::Datetime(_) => format!("a date, e.g. {leaf} = {value}"),
    })
}

/// serde's Rust type names in "invalid type" messages, in words.
fn type_in_words(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, words) in [
        ("expected u64", "expected a whole number >= 0"),
        ("expected u32", "expected a whole number >= 0"),
        ("expected usize", "expected a whole number >= 0"),
        ("expected u16", "expected a whole number >= 0"),
        ("expected u8", "expected a whole number >= 0"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected a map", "expected a table"),
    ] {
        if let Some(rest) = m.strip_suffix(rust) {
            m = format!("{rest}{words}");
        }
    }
    if let Some(i) = m.find("expected struct ") {
        m = format!("{}expected a table", &m[..i]);
    }
    m
}

/// The dotted field a TOML syntax error at `offset` belongs to: the table header in force and
/// the key on the error's line, if any.
fn syntax_field(text: &str, offset: usize) -> String {
    let (line, _) = line_col(text, offset);
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line - 1).copied().unwrap_or("").trim();
    let header = |l: &str| {
        let l = l.trim();
        l.starts_with('[').then(|| {
            l.trim_start_matches('[')
                .split([']', '#'])
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
    };
    if let Some(h) = header(here) {
        return h;
    }
    let table = lines[..line.saturating_sub(1).min(lines.len())]
        .iter()
        .rev()
        .find_map(|l| header(l));
    let key = here
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#'));
    match (table, key) {
        (Some(t), Some(k)) => format!("{t}.{k}"),
        (Some(t), None) => t,
        (None, Some(k)) => k,
        (None, None) => "(document)".into(),
    }
}

/// A core's config error as (dotted field, message): the field gets its section prefix when the
/// core reports it without one.
fn core_error(section: &str, field: &str, value: &str, expected: &str) -> (String, String) {
    let field = if field == section || field.starts_with(&format!("{section}.")) {
        field.to_string()
    } else {
        format!("{section}.{field}")
    };
    (field, format!("got {value}, expected {expected}"))
}

/// The participants a scenario can override.
const PARTICIPANTS: [&str; 5] = ["plant", "sensors", "estimator", "controller", "supervisor"];

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 1,
            column: 1,
            field: "(file)".into(),
            message: format!("cannot read: {e}; expected a readable TOML scenario file"),
        })?;
        Self::parse(&text, &file)
    }

    /// Parses and validates scenario text (`file` names it in errors; a `[ice]` grid file is
    /// read relative to `file`'s folder and must parse).
    pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let error =
            |(line, column): (usize, usize), field: String, message: String| ScenarioError {
                file: file.to_string(),
                line,
                column,
                field,
                message,
            };
        let doc = match toml_edit::ImDocument::parse(text) {
            Ok(doc) => doc,
            Err(e) => {
                let offset = e.span().map(|s| s.start).unwrap_or(0);
                let mut message = e.message().trim().replace('\n', "; ");
                if !message.contains("expected") {
                    message.push_str(if message.starts_with("duplicate key") {
                        "; expected each key once per table"
                    } else if message.contains("string") {
                        "; expected a string closed by its quote on the same line"
                    } else {
                        "; expected valid TOML (https://toml.io/en/v1.0.0)"
                    });
                }
                return Err(error(
                    line_col(text, offset),
                    syntax_field(text, offset),
                    format!("TOML syntax error: {message}"),
                ));
            }
        };
        let de = toml::de::Deserializer::new(text);
        let mut path = String::new();
        let parsed: Result<Scenario, _> = serde_path_to_error::deserialize(de).map_err(|e| {
            path = e.path().to_string();
            e.into_inner()
        });
        let scenario = match parsed {
            Ok(s) => s,
            Err(e) => {
                let message = e.message().trim().replace('\n', "; ");
                let parent = if path.is_empty() || path == "." {
                    String::new()
                } else {
                    path
                };
                let at = e
                    .span()
                    .map(|s| line_col(text, s.start))
                    .unwrap_or_else(|| locate(Some(&doc), text, &parent));
                if let Some(key) = message
                    .strip_prefix("missing field `")
                    .and_then(|m| m.strip_suffix('`'))
                {
                    let field = if parent.is_empty() {
                        key.to_string()
                    } else {
                        format!("{parent}.{key}")
                    };
                    let shape = expected_shape(&field).unwrap_or_else(|| {
                        let unit = unit_of(&field)
                            .map(|u| format!(" in {u}"))
                            .unwrap_or_default();
                        format!("a value{unit}")
                    });
                    let what = if shape.starts_with("a table") {
                        "section"
                    } else {
                        "key"
                    };
                    return Err(error(
                        locate(Some(&doc), text, &parent),
                        field,
                        format!("missing {what}, expected {shape} (a scenario states every value)"),
                    ));
                }
                // Where serde lost the path below a section it read as a whole (`[ice]`).
                let precise = (parent == "ice")
                    .then(|| generated_ice_error_path(text))
                    .flatten()
                    .and_then(|p| value_span(&doc, &p).map(|s| (p, s)));
                let (at, parent) = match precise
                    .or_else(|| culprit_in_section(&doc, &parent, &message))
                {
                    Some((path, span)) if !parent.is_empty() => (line_col(text, span.start), path),
                    _ => (at, parent),
                };
                let field = if parent.is_empty() {
                    "(document)".to_string()
                } else {
                    parent
                };
                let mut message = type_in_words(&message);
                if message.starts_with("invalid ") {
                    if let Some(u) = unit_of(&field) {
                        message = format!("{message}, in {u}");
                    }
                }
                return Err(error(at, field, message));
            }
        };
        if let Err((field, message)) = scenario.validate() {
            return Err(error(locate(Some(&doc), text, &field), field, message));
        }
        if let IceSection::Grid { file: grid } = &scenario.ice {
            let base = Path::new(file).parent().unwrap_or(Path::new(""));
            let path = base.join(grid);
            let at = locate(Some(&doc), text, "ice.file");
            let grid_text = std::fs::read_to_string(&path).map_err(|e| {
                error(
                    at,
                    "ice.file".into(),
                    format!(
                        "cannot read {}: {e}; expected a gridded ice-draft file, its path relative to the scenario's folder",
                        path.display()
                    ),
                )
            })?;
            floe_plant::IceField::parse_grid(&grid_text)
                .map_err(|e| error(at, "ice.file".into(), format!("{}: {e}", path.display())))?;
        }
        Ok(scenario)
    }

    /// Range checks with units; returns (dotted field, message). The message says what was found
    /// and what was expected, e.g. `got -0.04 s, expected 0 s < dt_s <= 1 s`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |field: &str, message: String| Err((field.to_string(), message));
        let m = &self.scenario;
        if !(m.dt_s.is_finite() && m.dt_s > 0.0 && m.dt_s <= 1.0) {
            return fail(
                "scenario.dt_s",
                format!("got {} s, expected 0 s < dt_s <= 1 s", m.dt_s),
            );
        }
        if !(m.duration_s.is_finite() && m.duration_s > 0.0 && m.duration_s <= 86_400.0) {
            return fail(
                "scenario.duration_s",
                format!(
                    "got {} s, expected 0 s < duration_s <= 86400 s",
                    m.duration_s
                ),
            );
        }
        let ticks = m.duration_s / m.dt_s;
        if (ticks - ticks.round()).abs() >= 1e-9 * ticks.max(1.0) {
            return fail(
                "scenario.duration_s",
                format!(
                    "got {} s = {ticks} ticks, expected a whole number of ticks of dt_s = {} s",
                    m.duration_s, m.dt_s
                ),
            );
        }
        // One base step for every service: each core integrates with its own copy of Δt.
        for (field, dt) in [
            ("plant.dt_s", self.plant.dt_s),
            ("sensors.dt_s", self.sensors.dt_s),
            ("controller.dt_s", self.controller.dt_s),
        ] {
            if (dt - m.dt_s).abs() > 1e-12 {
                return fail(
                    field,
                    format!(
                        "got {dt} s, expected scenario.dt_s = {} s (every service steps with the base tick)",
                        m.dt_s
                    ),
                );
            }
        }

        let mi = &self.mission;
        for (i, axis) in [(0, "north"), (1, "east")] {
            if !mi.start_ned_m[i].is_finite() {
                return fail(
                    &format!("mission.start_ned_m[{i}]"),
                    format!(
                        "got {}, expected a finite {axis} position in m",
                        mi.start_ned_m[i]
                    ),
                );
            }
        }
        let depth = mi.start_ned_m[2];
        if !(0.0..=100.0).contains(&depth) {
            return fail(
                "mission.start_ned_m[2]",
                format!(
                    "got depth {depth} m, expected 0 m to 100 m (the REMUS 100's depth rating)"
                ),
            );
        }
        if !(-360.0..=360.0).contains(&mi.start_heading_deg) {
            return fail(
                "mission.start_heading_deg",
                format!(
                    "got {} deg, expected -360 deg to 360 deg",
                    mi.start_heading_deg
                ),
            );
        }
        if !(0.0..=2.6).contains(&mi.start_speed_mps) {
            return fail(
                "mission.start_speed_mps",
                format!(
                    "got {} m/s, expected 0 m/s to 2.6 m/s (the REMUS 100's top speed, 5 kn)",
                    mi.start_speed_mps
                ),
            );
        }

        let loc = &self.location;
        if !(-90.0..=90.0).contains(&loc.latitude_deg) {
            return fail(
                "location.latitude_deg",
                format!("got {} deg, expected -90 deg to 90 deg", loc.latitude_deg),
            );
        }
        if !(-180.0..=180.0).contains(&loc.longitude_deg) {
            return fail(
                "location.longitude_deg",
                format!(
                    "got {} deg, expected -180 deg to 180 deg",
                    loc.longitude_deg
                ),
            );
        }
        let date = self.date().map_err(|e| ("location.date".to_string(), e))?;
        if let Err(e) = floe_sensors::declination_rad(loc.latitude_deg, loc.longitude_deg, date) {
            use floe_sensors::DeclinationError as D;
            let message = match e {
                D::InvalidDate { date } => {
                    format!("got {date}, expected a calendar date YYYY-MM-DD that exists")
                }
                D::OutsideModelValidity { date, min, max } => format!(
                    "got {date}, expected a date within the World Magnetic Model's validity, {min} to {max}"
                ),
                other => other.to_string(),
            };
            return fail("location.date", message);
        }

        match &self.ice {
            IceSection::Generated(cfg) => cfg.validate().map_err(|e| match e {
                floe_plant::IceError::Invalid {
                    field,
                    value,
                    expected,
                } => core_error("ice", &field, &value, &expected),
                other => ("ice".to_string(), other.to_string()),
            })?,
            IceSection::Grid { file } => {
                if file.as_os_str().is_empty() {
                    return fail(
                        "ice.file",
                        "got an empty path, expected a gridded ice-draft file relative to the scenario's folder".into(),
                    );
                }
            }
            IceSection::Flat { draft_m, snow_m } => {
                for (field, v) in [("ice.draft_m", draft_m), ("ice.snow_m", snow_m)] {
                    if !(v.is_finite() && *v >= 0.0) {
                        return fail(field, format!("got {v} m, expected >= 0 m"));
                    }
                }
            }
        }

        for (name, o) in &self.participants {
            let field = format!("participants.{name}");
            if !PARTICIPANTS.contains(&name.as_str()) {
                return fail(
                    &field,
                    format!(
                        "unknown participant `{name}`, expected one of {}",
                        PARTICIPANTS.join(", ")
                    ),
                );
            }
            if o.external && o.command.is_some() {
                return fail(
                    &field,
                    "got both `command` and `external = true`, expected one of them (`command`: floe starts that program; `external`: it joins by itself)".into(),
                );
            }
            if o.command.as_ref().is_some_and(|c| c.is_empty()) {
                return fail(
                    &format!("{field}.command"),
                    "got an empty command, expected a program and its arguments".into(),
                );
            }
        }

        self.plant
            .validate()
            .map_err(|e| core_error("plant", &e.field, &e.value, &e.expected))?;
        self.sensors
            .validate()
            .map_err(|e| core_error("sensors", &e.field, &e.value, &e.expected))?;
        self.estimator
            .validate()
            .map_err(|e| core_error("estimator", &e.field, &e.value, &e.expected))?;
        self.controller
            .validate()
            .map_err(|e| core_error("controller", &e.field, &e.value, &e.expected))?;
        self.supervisor
            .validate()
            .map_err(|e| core_error("supervisor", &e.field, &e.value, &e.expected))?;

        // One L_min (eq. 3.10): the controller's threshold and the supervisor's low-radiance log.
        let l_min = self.supervisor.radiance.l_min_w_m2_sr_nm;
        let field = "supervisor.radiance.l_min_w_m2_sr_nm";
        if l_min < 0.0 {
            return fail(
                field,
                format!("got {l_min} W m^-2 sr^-1 nm^-1, expected >= 0 W m^-2 sr^-1 nm^-1"),
            );
        }
        let threshold = self.controller.uhi_law.radiance_threshold;
        if l_min != threshold {
            return fail(
                field,
                format!(
                    "got {l_min} W m^-2 sr^-1 nm^-1, expected controller.uhi_law.radiance_threshold = {threshold} W m^-2 sr^-1 nm^-1 (one L_min, eq. 3.10)"
                ),
            );
        }
        if let Some(m) = &self.manoeuvre {
            m.validate(self)?;
        }
        Ok(())
    }

    /// The location's date.
    pub fn date(&self) -> Result<floe_sensors::CalendarDate, String> {
        let parts: Vec<&str> = self.location.date.split('-').collect();
        let bad = || format!("got \"{}\", expected a date YYYY-MM-DD", self.location.date);
        if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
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
