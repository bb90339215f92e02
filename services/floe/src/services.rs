//! The five services of a scenario: their roster (causal order and edges) and their
//! construction from the scenario, shared by `floe run --in-process`, the distributed run's
//! `floe service NAME` processes and the report's shadow supervisor.

use anyhow::{anyhow, Context, Result};
use floe_bus::{InputSpec, Participant, ParticipantSpec, Roster};

use crate::scenario::{Feedback, IceSection, Scenario};

/// The services in causal order.
pub const SERVICES: [&str; 5] = ["plant", "sensors", "estimator", "controller", "supervisor"];

fn input(from: &str, topic: &str, delayed: bool) -> InputSpec {
    InputSpec {
        from: from.into(),
        topic: topic.into(),
        delayed,
    }
}

/// The roster of a mission run. The actuator command (controller → plant) and the mission
/// command (supervisor → controller) are the delayed edges.
pub fn roster(observers: Vec<String>) -> Roster {
    let p = |name: &str, inputs: Vec<InputSpec>, out: &str| ParticipantSpec {
        name: name.into(),
        every: 1,
        inputs,
        outputs: vec![out.into()],
    };
    Roster {
        participants: vec![
            p("plant", vec![input("controller", "command", true)], "truth"),
            p(
                "sensors",
                vec![input("plant", "truth", false)],
                "measurements",
            ),
            p(
                "estimator",
                vec![
                    input("sensors", "measurements", false),
                    input("plant", "truth", false),
                ],
                "estimate",
            ),
            p(
                "controller",
                vec![
                    input("estimator", "estimate", false),
                    input("sensors", "measurements", false),
                    input("supervisor", "mission", true),
                ],
                "command",
            ),
            p(
                "supervisor",
                vec![
                    input("plant", "truth", false),
                    input("sensors", "measurements", false),
                    input("estimator", "estimate", false),
                    input("controller", "command", false),
                ],
                "mission",
            ),
        ],
        observers,
    }
}

/// The ice field of a scenario (`base` is the scenario file's folder, for grid files).
pub fn ice_field(s: &Scenario, base: &std::path::Path) -> Result<floe_plant::IceField> {
    Ok(match &s.ice {
        IceSection::Generated(cfg) => {
            floe_plant::ice::generator::generate(cfg)
                .map_err(|e| anyhow!("ice: {e}"))?
                .field
        }
        IceSection::Grid { file } => {
            let path = base.join(file);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("ice grid {}", path.display()))?;
            floe_plant::IceField::parse_grid(&text)
                .map_err(|e| anyhow!("ice grid {}: {e}", path.display()))?
        }
        IceSection::Flat { draft_m, snow_m } => {
            floe_plant::IceField::flat(*draft_m, Some(*snow_m)).map_err(|e| anyhow!("ice: {e}"))?
        }
    })
}

/// The declination at the scenario's location and date [rad].
pub fn declination(s: &Scenario) -> Result<f64> {
    let date = s.date().map_err(|e| anyhow!("location.date: {e}"))?;
    floe_sensors::declination_rad(s.location.latitude_deg, s.location.longitude_deg, date)
        .map_err(|e| anyhow!("location: {e}"))
}

/// The plant's initial state from `[mission]`.
pub fn initial_state(s: &Scenario) -> floe_plant::InitialState {
    let m = &s.mission;
    let mut init = floe_plant::InitialState::thesis(m.start_ned_m[2], &s.plant);
    init.eta = [
        m.start_ned_m[0],
        m.start_ned_m[1],
        m.start_ned_m[2],
        0.0,
        0.0,
        m.start_heading_deg.to_radians(),
    ];
    init.nu = [m.start_speed_mps, 0.0, 0.0, 0.0, 0.0, 0.0];
    init.actuators.shaft_rev_s =
        floe_plant::manoeuvre::steady_shaft_speed_rev_s(&s.plant.vehicle, m.start_speed_mps);
    init
}

/// The supervisor's mission plan from the scenario.
pub fn mission_plan(s: &Scenario) -> floe_supervisor::MissionPlan {
    floe_supervisor::MissionPlan {
        waypoints_ne_m: s.controller.los.waypoints_ne_m.clone(),
        launch_ned_m: s.mission.start_ned_m,
        survey_depth_m: s.mission.start_ned_m[2],
        survey_altitude_m: None,
        duration_s: s.scenario.duration_s,
        dt_s: s.scenario.dt_s,
    }
}

/// The supervisor shell of a scenario (also the report's shadow supervisor).
pub fn supervisor(s: &Scenario) -> Result<floe_supervisor::shell::SupervisorShell> {
    floe_supervisor::shell::SupervisorShell::new(&s.supervisor, &mission_plan(s))
        .map_err(|e| anyhow!("supervisor: {e}"))
}

/// Builds one service's participant.
pub fn build(s: &Scenario, base: &std::path::Path, name: &str) -> Result<Box<dyn Participant>> {
    build_with_ice(s, base, name, None)
}

/// [`build`], the plant with `ice` when given (the scenario's field, made once for a run whose
/// plant and recorder share a process) instead of generating or reading it again.
pub fn build_with_ice(
    s: &Scenario,
    base: &std::path::Path,
    name: &str,
    ice: Option<floe_plant::IceField>,
) -> Result<Box<dyn Participant>> {
    let init = initial_state(s);
    Ok(match name {
        "plant" => {
            let ice = match ice {
                Some(ice) => ice,
                None => ice_field(s, base)?,
            };
            Box::new(
                floe_plant::shell::PlantShell::new(&s.plant, ice, init)
                    .map_err(|e| anyhow!("plant: {e}"))?,
            )
        }
        "sensors" => Box::new(
            floe_sensors::shell::SensorsShell::new(&s.sensors, s.scenario.seed, declination(s)?)
                .map_err(|e| anyhow!("sensors: {e}"))?,
        ),
        "estimator" => {
            let mut cfg = s.estimator.clone();
            cfg.declination_rad = declination(s)?;
            let initial = floe_estimator::InitialEstimate {
                t_s: 0.0,
                eta: init.eta,
                v_body_mps: [init.nu[0], init.nu[1], init.nu[2]],
            };
            Box::new(
                floe_estimator::shell::EstimatorShell::new(
                    &cfg,
                    initial,
                    s.mission.feedback == Feedback::Truth,
                )
                .map_err(|e| anyhow!("estimator: {e}"))?,
            )
        }
        "controller" if s.manoeuvre.is_some() => Box::new(
            crate::manoeuvre::ManoeuvreController::new(s.manoeuvre.as_ref().expect("checked"), s)
                .context("controller (manoeuvre)")?,
        ),
        "controller" => {
            let initial = floe_controller::ControllerInitial {
                start_ne_m: [init.eta[0], init.eta[1]],
                depth_m: init.eta[2],
                shaft_rev_s: init.actuators.shaft_rev_s,
                pitch_rad: init.eta[4],
            };
            Box::new(
                floe_controller::shell::ControllerShell::new(
                    &s.controller,
                    &initial,
                    s.sensors.lookahead.distance_m,
                )
                .map_err(|e| anyhow!("controller: {e}"))?,
            )
        }
        "supervisor" => Box::new(supervisor(s)?),
        other => anyhow::bail!(
            "`{other}` is not a service (expected one of {})",
            SERVICES.join(", ")
        ),
    })
}

/// The observer name of the recorder in a run's roster (`Roster::observers`).
pub const RECORDER: &str = floe_recorder::RECORDER;

/// The observers of a run: the recorder unless `--no-recorder`.
pub fn observers(recorder: bool) -> Vec<String> {
    if recorder {
        vec![RECORDER.to_string()]
    } else {
        vec![]
    }
}

/// The recorder's static context (ice, waypoints, hull, reference lines) from a scenario and
/// its ice field ([`ice_field`]).
pub fn recorder_config(
    s: &Scenario,
    ice: floe_plant::IceField,
) -> Result<floe_recorder::RecorderConfig> {
    let los = &s.controller.los;
    Ok(floe_recorder::RecorderConfig {
        scenario: s.scenario.name.clone(),
        dt_s: s.scenario.dt_s,
        ice,
        start_ned_m: s.mission.start_ned_m,
        waypoints_ne_m: los.waypoints_ne_m.clone(),
        waypoint_depth_m: s.mission.start_ned_m[2],
        acceptance_radius_m: los.acceptance_radius_m,
        l_min: s.supervisor.radiance.l_min_w_m2_sr_nm,
        hull_length_m: s.plant.hull.length_m,
        hull_radius_m: s.plant.hull.radius_m,
        mpc_dt_s: s.controller.mpc.dt_s,
        declination_rad: declination(s)?,
        accel_specific_force_g: match s.sensors.imu.accel_output {
            floe_sensors::AccelOutput::SpecificForce => Some(s.sensors.imu.gravity_mps2),
            floe_sensors::AccelOutput::LinearAcceleration => None,
        },
        // 5 m: finer than the thesis' ice features (keels tens of metres wide); the recorder
        // coarsens it to at most MAX_MESH_SIDE nodes a side.
        ice_mesh_spacing_m: 5.0,
    })
}

/// Where a recording goes (`floe run`, `floe service recorder`, `floe replay`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ViewerArgs {
    /// Also stream live to a running Rerun viewer over gRPC: HOST:PORT, PORT or
    /// rerun+http://HOST:PORT/proxy (default rerun+http://127.0.0.1:9876/proxy). Without a
    /// viewer listening the run goes on and says so in one line.
    #[arg(long, num_args = 0..=1, default_missing_value = "", value_name = "ADDR")]
    pub viewer: Option<String>,
    /// Start the Rerun viewer (`rerun` on PATH, `pip install rerun-sdk==0.36.3`) and stream to it.
    #[arg(long)]
    pub spawn_viewer: bool,
}

/// Opens a recorder writing `rrd` (if any) and streaming as `v` asks. Skipped viewers are
/// printed as one note line each on stderr; nothing here fails for a missing viewer.
pub fn open_recorder(
    s: &Scenario,
    ice: floe_plant::IceField,
    rrd: Option<std::path::PathBuf>,
    v: &ViewerArgs,
    recording_id: &str,
) -> Result<floe_recorder::Recorder> {
    let mut viewer = v.viewer.clone();
    if v.spawn_viewer {
        match floe_recorder::output::spawn_viewer() {
            Ok(addr) => viewer = Some(viewer.unwrap_or(addr)),
            Err(note) => eprintln!("floe: {note}"),
        }
    }
    let opened = floe_recorder::open(&floe_recorder::Outputs {
        rrd,
        viewer,
        recording_id: recording_id.to_string(),
        name: s.scenario.name.clone(),
    })
    .map_err(|e| anyhow!("recorder: {e}"))?;
    for note in &opened.notes {
        eprintln!("floe: {note}");
    }
    let r = floe_recorder::Recorder::new(opened.stream, recorder_config(s, ice)?, s.dt_ns())
        .map_err(|e| anyhow!("recorder: {e}"))?;
    Ok(if opened.live { r.with_live_viewer() } else { r })
}
