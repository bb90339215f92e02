//! The scenario presets: the thesis' cases (and what goes beyond them), built from the cores'
//! thesis constructors. `floe scenario write` turns them into `scenarios/thesis/*.toml`.

use std::collections::BTreeMap;

use floe_controller::ControllerConfig;
use floe_estimator::EstimatorConfig;
use floe_plant::{IceConfig, PlantConfig};
use floe_sensors::SensorsConfig;
use floe_supervisor::SupervisorConfig;

use crate::scenario::{Feedback, IceSection, Location, Meta, Mission, Scenario};

/// (file stem, description, source) of every preset.
pub const ALL: &[(&str, &str, &str)] = &[
    (
        "perfect-state",
        "Lawn-mower survey at 15 m depth with the controller fed the true state",
        "Thesis section 3.1 and 4.3, Fig. 4.7",
    ),
    (
        "sensors-ekf",
        "Lawn-mower survey at 15 m depth, sensor models and the unaided 9-state EKF",
        "Thesis sections 3.2 and 4.1-4.3, Tables 3.1-3.2, Figs. 4.1-4.8",
    ),
    (
        "uhi-general",
        "UHI altitude law under the ice, general case",
        "Thesis section 4.4.1, Table 4.1, Figs. 4.10-4.18",
    ),
    (
        "uhi-conservative",
        "UHI altitude law, conservative case",
        "Thesis section 4.4.2, Table 4.2, Figs. 4.19, 4.21, 4.23-4.24",
    ),
    (
        "uhi-risk-willing",
        "UHI altitude law, risk-willing case",
        "Thesis section 4.4.2, Table 4.2, Figs. 4.20, 4.22-4.24",
    ),
    (
        "uhi-mpc",
        "UHI altitude law with the altitude MPC on the pitch reference",
        "Thesis sections 3.4 and 4.4.4, Table 4.3, Figs. 4.25-4.26",
    ),
    (
        "aided-ekf",
        "Beyond the thesis: the EKF with bias states aided by USBL fixes",
        "Thesis section 4.5, Fig. 4.27 (further work)",
    ),
    (
        "uhi-risk-willing-preview",
        "Beyond the thesis: the risk-willing UHI law with the look-ahead ice sensor and the preview MPC",
        "Thesis sections 4.4.2 and 4.5, Table 4.2, Fig. 4.20 (further work: the terrain ahead)",
    ),
    (
        "uhi-pitch-margin",
        "Beyond the thesis: the general UHI law with the pitch-dependent safety margin",
        "Thesis sections 4.4.1 and 4.5, Table 4.1 (further work: pitch in the safety margin)",
    ),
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
        "uhi-risk-willing" | "uhi-risk-willing-preview" => {
            controller.uhi_law = floe_controller::UhiLawConfig::risk_willing()
        }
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
    // Table 3.2 read literally (σ_M the std of the discrete driving noise, μ_M the time constant
    // τ = 0.1 s; floe_sensors::noise, reading C) and the thesis' frozen linearisation (section
    // 3.2.4). Under the other reading (σ_M stationary, τ = 10 s) the unmeasured roll and pitch
    // of the 9-state filter wander by tens of degrees and the UHI cases hit the ice.
    let mut sensors = SensorsConfig::thesis_literal();
    if uhi {
        // - Sunlight crosses the ice, then the water: its transmittances multiply (Beer–Lambert,
        //   eq. 2.12), as section 3.2.3 describes the path and Fig. 4.14 plots it. Eq. 3.5 as
        //   printed adds them (`RadianceModel::ThesisSum`), which keeps L_sun e^{-c_w a} under
        //   any ice and moves the L_min = 25 altitude by metres with the draft; under it
        //   Figs. 4.23–4.24 (the conservative run uses fins and propeller less) do not hold.
        sensors.uhi.radiance.model = floe_sensors::RadianceModel::BeerLambertProduct;
    }
    let mut estimator = EstimatorConfig::thesis(0.0);
    estimator.linearisation = floe_estimator::Linearisation::Frozen;
    if stem == "aided-ekf" {
        // USBL (not in the thesis): the transceiver hangs 5 m below the launch hole at the
        // mission start (N 225, E 50; below the 3 m level-ice draft), one fix every 2 s (a
        // 270 m slant range — the far corner of the survey — is 0.36 s of two-way travel),
        // σ = 0.1 m + 1 % of the slant range per axis, i.e. 0.2 m below the hole (10 m of
        // range at the 15 m survey depth) and 2.8 m at the far corner.
        sensors.usbl.enabled = true;
        sensors.usbl.transponder_ned_m = [225.0, 50.0, 5.0];
        sensors.usbl.rate_hz = 0.5;
        sensors.usbl.noise = floe_sensors::NoiseParams::new(0.1, 0.0, 0.1);
        sensors.usbl.white_std_per_range = 0.01;
        // A strapdown accelerometer senses specific force: gravity makes roll and pitch
        // observable, which the thesis' body-linear `a = v̇` leaves to the gyro alone.
        sensors.imu.accel_output = floe_sensors::AccelOutput::SpecificForce;
        estimator = aided_estimator(&sensors);
    }
    let mut plant = PlantConfig::remus100_thesis();
    match stem {
        "uhi-risk-willing-preview" => {
            // The look-ahead ice sensor (10 m ahead, 5 Hz): the plant reports the true draft
            // at the sensor's distance, so the two distances are one value.
            sensors.lookahead.enabled = true;
            plant.draft_ahead_distance_m = Some(sensors.lookahead.distance_m);
            // Preview MPC with N = 40 (T = 0.2 s: 8 s, 10.4 m at U_d = 1.3 m/s), so the
            // horizon reaches the farthest previewed draft; the MPC options of `uhi-mpc`.
            controller.vertical.pitch_controller = floe_controller::PitchController::PreviewMpc;
            controller.mpc.preview_horizon_steps = 40;
            controller.mpc.theta_d_mode = floe_controller::ThetaDMode::ReferenceState;
            controller.mpc.heave_filter_s = 5.0;
        }
        "uhi-pitch-margin" => {
            // k_θ = U_d·t_r (the thesis gives no value; floe's choice): nose up at θ the
            // vehicle climbs at U_d·sin θ ≈ U_d·θ, and the minimum altitude grows by the climb
            // over a reaction time t_r = 4 s of the vertical loop (the Table C.1 pitch loop
            // alone lags θ_d by ≈ 1 s, the peak cross-correlation of θ and θ_d in a
            // truth-fed risk-willing run; the slow altitude PI adds the rest):
            // 1.3 m/s × 4 s = 5.2 m/rad, +1.4 m at the 15° pitch limit.
            controller.uhi_law.pitch_margin_m_per_rad = 1.3 * 4.0;
        }
        _ => {}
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
            feedback: if stem == "perfect-state" {
                Feedback::Truth
            } else {
                Feedback::Estimate
            },
        },
        location: Location {
            latitude_deg: 78.0,
            longitude_deg: 15.5,
            date: "2020-06-01".into(),
        },
        ice: IceSection::Generated(IceConfig::thesis_like(seed)),
        plant,
        sensors,
        estimator,
        controller,
        supervisor,
        participants: BTreeMap::new(),
        manoeuvre: None,
    })
}

/// (file stem, description, source) of every open-loop manoeuvre preset; `floe scenario write`
/// turns them into `scenarios/manoeuvres/*.toml` (see [`crate::manoeuvre`]).
pub const MANOEUVRES: &[(&str, &str, &str)] = &[
    (
        "straight-run",
        "Open-loop straight run at the trim shaft speed (1.3 m/s), fins level, propeller roll torque off",
        "Beyond the thesis: open-loop manoeuvre of the App. A model (eq. 2.32-2.39)",
    ),
    (
        "turning-circle",
        "Open-loop turning circle: 15 deg rudder at the trim shaft speed (1.3 m/s), stern fins level",
        "Beyond the thesis: open-loop manoeuvre of the App. A model (eq. 2.32-2.39)",
    ),
    (
        "stern-step",
        "Open-loop 5 deg stern-fin step at 200 s from level fins at the trim shaft speed, propeller roll torque off",
        "Beyond the thesis: open-loop manoeuvre of the App. A model (eq. 2.32-2.39)",
    ),
];

/// The manoeuvre preset called `name`: the perfect-state thesis scenario in open water
/// (flat ice of draft 0, start at 30 m depth heading north at 1.3 m/s with the trim shaft speed),
/// its controller replaced by a `[manoeuvre]` command schedule.
///
/// - The supervisor stays the thesis one and is harmless here: the start depth is the survey
///   depth (Survey from tick 0), the open-loop controller reports no waypoint (no Return, so no
///   "back at launch" end), open water has no keel and no collision, the battery lasts hours.
///   The single waypoint is never steered to; the mission plan needs one.
/// - `straight-run` and `stern-step` set the propeller roll torque K_Q = 0 (eq. 2.34), as the
///   plant's vertical-plane test does: with it the open-loop unstable yaw mode turns the
///   "straight" run into a circle (≈ 30 m at 0.05 rad/s), and the figures would no longer be
///   the vertical-plane equilibrium. `turning-circle` keeps the thesis plant as printed.
pub fn manoeuvre_preset(name: &str) -> Option<Scenario> {
    use crate::manoeuvre::{CommandStep, Manoeuvre, ShaftSpeed, Window};
    let (stem, description, source) = *MANOEUVRES.iter().find(|p| p.0 == name)?;
    let mut s = preset("perfect-state")?;
    let step = |from_s: f64, delta_s_deg: f64, delta_r_deg: f64| CommandStep {
        from_s,
        shaft_rev_s: ShaftSpeed::Trim,
        delta_s_deg,
        delta_r_deg,
    };
    let window = |name: &str, from_s: f64, to_s: f64| Window {
        name: name.into(),
        from_s,
        to_s,
    };
    let (duration_s, schedule, windows) = match stem {
        "straight-run" => (
            300.0,
            vec![step(0.0, 0.0, 0.0)],
            vec![window("steady", 100.0, 300.0)],
        ),
        "turning-circle" => (
            300.0,
            vec![step(0.0, 0.0, 15.0)],
            vec![window("steady", 100.0, 300.0)],
        ),
        _ => (
            500.0,
            vec![step(0.0, 0.0, 0.0), step(200.0, 5.0, 0.0)],
            vec![
                window("before", 100.0, 200.0),
                window("after", 300.0, 500.0),
            ],
        ),
    };
    s.scenario = Meta {
        name: stem.into(),
        description: description.into(),
        source: source.into(),
        duration_s,
        ..s.scenario
    };
    s.mission.start_ned_m = [0.0, 0.0, 30.0];
    s.mission.start_heading_deg = 0.0;
    s.mission.feedback = Feedback::Truth;
    s.ice = IceSection::Flat {
        draft_m: 0.0,
        snow_m: 0.0,
    };
    if stem != "turning-circle" {
        s.plant.vehicle.propeller.k_q = 0.0;
    }
    s.controller.los.waypoints_ne_m = vec![[1000.0, 0.0]];
    s.controller.vertical.desired_depth_m = 30.0;
    s.manoeuvre = Some(Manoeuvre { schedule, windows });
    Some(s)
}

/// (file stem, description, source) of every abort preset; `floe scenario write` turns them
/// into `scenarios/aborts/*.toml`. Each provokes one abort cause of the supervisor (thesis 2.1.3,
/// 3.3, 4.4.3; see the README section "Aborts"); `services/floe/tests/aborts.rs` runs them. They
/// are not thesis cases. Loss of contact needs no scenario of its own: it is provoked on the
/// command line, `floe run scenarios/thesis/uhi-general.toml --kill controller@500`.
pub const ABORTS: &[(&str, &str, &str)] = &[
    (
        "collision",
        "Forced collision: the 15 m survey depth lies inside flat ice of 15.5 m draft; the vehicle starts at 20 m and climbs into the ice",
        "Beyond the thesis: abort on collision (thesis sections 2.1.3, 3.3)",
    ),
    (
        "sensor-failure",
        "Hardware failure: the UHI freezes (repeats its last sample) from 200 s on, general UHI case",
        "Beyond the thesis: abort on hardware failure (thesis section 3.3)",
    ),
    (
        "low-battery",
        "Low battery: the general UHI case with a 3 Wh pack instead of the 1 kWh one",
        "Beyond the thesis: abort on low battery (thesis sections 2.1.3, 3.3)",
    ),
    (
        "lmin-conflict",
        "An L_min that cannot be met: 150 W m^-2 sr^-1 nm^-1, above the UHI's 100 W m^-2 sr^-1 nm^-1 saturation, so the law asks for an altitude below a_des^min until the 60 s conflict limit",
        "Beyond the thesis: the abort proposed in thesis section 4.4.3 (persistent L_min / a_des^min conflict)",
    ),
];

/// The abort preset called `name`: a thesis preset (perfect-state for `collision`, uhi-general
/// for the others) with the one change that provokes its abort cause.
pub fn abort_preset(name: &str) -> Option<Scenario> {
    let (stem, description, source) = *ABORTS.iter().find(|p| p.0 == name)?;
    let base = if stem == "collision" {
        "perfect-state"
    } else {
        "uhi-general"
    };
    let mut s = preset(base)?;
    s.scenario = Meta {
        name: stem.into(),
        description: description.into(),
        source: source.into(),
        ..s.scenario
    };
    match stem {
        "collision" => {
            s.ice = IceSection::Flat {
                draft_m: 15.5,
                snow_m: 0.1,
            };
            s.mission.start_ned_m[2] = 20.0;
            s.controller.vertical.desired_depth_m = 15.0;
        }
        "sensor-failure" => {
            s.sensors.uhi.fault = Some(floe_sensors::FaultConfig {
                kind: floe_sensors::FaultKind::Freeze,
                from_s: 200.0,
            });
        }
        "low-battery" => s.supervisor.battery.capacity_wh = 3.0,
        _ => {
            s.controller.uhi_law.radiance_threshold = 150.0;
            s.supervisor.radiance.l_min_w_m2_sr_nm = 150.0;
        }
    }
    Some(s)
}

/// The aided filter of the `aided-ekf` preset, matched to the sensor error model it runs
/// against (Table 3.2 read as in `floe_sensors::noise`: `markov_std` the stationary σ,
/// `markov_mu_per_s` = 1/τ): the measurement `R` is the white σ_G alone, the Gauss–Markov
/// parts of the DVL, compass and pressure gauge are filter states, and the gyro and
/// accelerometer biases are Gauss–Markov states with the sensors' σ_M and τ
/// (`n_b = σ_M √(2/τ)`). The IMU white noise is `thesis_aided`'s density `σ_G / √f_s` (Table
/// 3.2 keeps Table 3.1's σ_G for the gyro and accelerometer). `P₀`: the
/// filter starts at the true state; 1 m on position and 1 m/s on velocity as in the thesis'
/// `P₀ = I`, but 1.8° on roll and pitch and 5.7° on heading, because `P₀ = I` (57°) lets the
/// first updates through gravity swing the attitude by tens of degrees.
fn aided_estimator(sensors: &SensorsConfig) -> EstimatorConfig {
    use floe_estimator::{AccelModel, BiasModel, ColouredError, MeasurementErrorStates};
    let coloured = |n: &floe_sensors::NoiseParams| ColouredError {
        stationary_std: n.markov_std,
        tau_s: 1.0 / n.markov_mu_per_s,
    };
    let imu = &sensors.imu;
    let mut e = EstimatorConfig::thesis_aided(0.0);
    e.accel_model = AccelModel::SpecificForce;
    e.p0_diag = [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-2, 1.0, 1.0, 1.0];
    e.measurement_noise.depth_sigma_m = sensors.pressure.noise.white_std;
    e.measurement_noise.heading_sigma_rad = sensors.compass.noise.white_std;
    e.measurement_noise.dvl_sigma_mps = sensors.dvl.noise.white_std;
    if let Some(a) = e.aided.as_mut() {
        // One τ for both biases: Table 3.2 gives the gyro and the accelerometer the same μ_M.
        a.bias_model = BiasModel::GaussMarkov {
            tau_s: 1.0 / imu.gyro.markov_mu_per_s,
        };
        a.gyro_bias_density_radps_per_sqrt_s =
            imu.gyro.markov_std * (2.0 * imu.gyro.markov_mu_per_s).sqrt();
        a.accel_bias_density_mps2_per_sqrt_s =
            imu.accel.markov_std * (2.0 * imu.accel.markov_mu_per_s).sqrt();
        a.gyro_bias_p0_sigma_radps = imu.gyro.markov_std;
        a.accel_bias_p0_sigma_mps2 = imu.accel.markov_std;
        a.measurement_errors = Some(MeasurementErrorStates {
            dvl: coloured(&sensors.dvl.noise),
            heading: coloured(&sensors.compass.noise),
            depth: coloured(&sensors.pressure.noise),
        });
    }
    e
}
