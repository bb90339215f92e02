//! The time series of a recording, grouped like the thesis' figures. Pure: one tick's decoded
//! samples in, `(entity path, value)` pairs out; the recorder buffers and sends them.
//!
//! Every series lives under `plots/<group>/<name>`, one scalar per tick where the value exists
//! (a sensor without a sample this tick, the MPC between solves, a desired altitude outside the
//! UHI law: no value, as the empty cells of `timeseries.csv`). Angles are shown in degrees
//! (display), errors are measured − true or estimated − true, desired − actual for the
//! control errors (Fig. 4.17–4.18).

use floe_schemas::{
    AltitudeMode, ControlOutput, MissionPhase, MissionStatus, MpcStatus, PlantTruth, SensorFrame,
    StateEstimate,
};

use crate::ned::{ned_to_body, wrap_pi};
use crate::RecorderConfig;

/// One plotted series: its entity path, legend name and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesStyle {
    pub path: &'static str,
    pub name: &'static str,
    pub rgb: [u8; 3],
}

/// One plot (a time-series view of the default blueprint): title and the entity subtree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotGroup {
    pub title: &'static str,
    pub origin: &'static str,
}

const RED: [u8; 3] = [214, 39, 40];
const BLUE: [u8; 3] = [31, 119, 180];
const GREEN: [u8; 3] = [44, 160, 44];
const ORANGE: [u8; 3] = [255, 127, 14];
const PURPLE: [u8; 3] = [148, 103, 189];
const GREY: [u8; 3] = [127, 127, 127];
const CYAN: [u8; 3] = [23, 190, 207];
const BROWN: [u8; 3] = [140, 86, 75];

macro_rules! s {
    ($path:literal, $name:literal, $rgb:expr) => {
        SeriesStyle {
            path: $path,
            name: $name,
            rgb: $rgb,
        }
    };
}

/// Every series with its style (logged once, static, as `SeriesLines`).
pub const STYLES: &[SeriesStyle] = &[
    // Fig. 4.12: depth, estimated depth, desired depth a_d + t, ice draft t.
    s!("plots/depth/true", "depth z [m]", RED),
    s!("plots/depth/estimate", "estimated depth ẑ [m]", BLUE),
    s!("plots/depth/desired", "desired depth a_d + t [m]", GREEN),
    s!("plots/depth/ice_draft", "ice draft t [m]", GREY),
    // Fig. 4.13: altitude true, UHI (eq. 3.6), desired (eq. 3.10).
    s!("plots/altitude/true", "altitude a [m]", RED),
    s!("plots/altitude/uhi", "UHI altitude a_UHI [m]", ORANGE),
    s!("plots/altitude/desired", "desired altitude a_d [m]", GREEN),
    s!("plots/altitude/ice_draft", "ice draft t [m]", GREY),
    // Fig. 4.14, 4.21–4.22: radiance L = sun + lamp terms (eq. 3.5) and L_min.
    s!("plots/radiance/total", "radiance L", RED),
    s!("plots/radiance/sun", "sun term", ORANGE),
    s!("plots/radiance/lamp", "lamp term", BLUE),
    s!("plots/radiance/l_min", "L_min", GREY),
    // Fig. 4.15, 4.23: shaft speed.
    s!("plots/shaft/applied", "shaft speed n [rev/s]", RED),
    s!("plots/shaft/commanded", "commanded n_c [rev/s]", GREY),
    // Fig. 4.16, 4.24: fins.
    s!("plots/fins/stern", "stern δ_s [°]", BLUE),
    s!("plots/fins/stern_commanded", "commanded δ_s [°]", CYAN),
    s!("plots/fins/rudder", "rudder δ_r [°]", RED),
    s!("plots/fins/rudder_commanded", "commanded δ_r [°]", ORANGE),
    // Fig. 4.17–4.18: state errors (desired − actual).
    s!("plots/state_error/altitude", "a_d − a [m]", GREEN),
    s!("plots/state_error/speed", "U_d − U [m/s]", BLUE),
    s!("plots/state_error/pitch", "θ_d − θ [°]", RED),
    s!("plots/state_error/heading", "ψ_d − ψ [°]", PURPLE),
    s!("plots/state_error/cross_track", "cross-track e [m]", BROWN),
    // Fig. 4.6a–d: EKF errors (estimate − truth) per state group.
    s!("plots/ekf_error/position/north", "N̂ − N [m]", RED),
    s!("plots/ekf_error/position/east", "Ê − E [m]", GREEN),
    s!("plots/ekf_error/position/down", "D̂ − D [m]", BLUE),
    s!("plots/ekf_error/attitude/roll", "φ̂ − φ [°]", RED),
    s!("plots/ekf_error/attitude/pitch", "θ̂ − θ [°]", GREEN),
    s!("plots/ekf_error/attitude/yaw", "ψ̂ − ψ [°]", BLUE),
    s!("plots/ekf_error/velocity/u", "û − u [m/s]", RED),
    s!("plots/ekf_error/velocity/v", "v̂ − v [m/s]", GREEN),
    s!("plots/ekf_error/velocity/w", "ŵ − w [m/s]", BLUE),
    s!("plots/ekf_error/rates/p", "p̂ − p [°/s]", RED),
    s!("plots/ekf_error/rates/q", "q̂ − q [°/s]", GREEN),
    s!("plots/ekf_error/rates/r", "r̂ − r [°/s]", BLUE),
    // Fig. 4.1–4.5: sensor errors (measured − true).
    s!(
        "plots/sensor_error/nav/depth",
        "pressure depth [m] (4.1)",
        BLUE
    ),
    s!(
        "plots/sensor_error/nav/heading",
        "compass heading [°] (4.2)",
        RED
    ),
    s!("plots/sensor_error/dvl/u", "DVL u [m/s] (4.3)", RED),
    s!("plots/sensor_error/dvl/v", "DVL v [m/s]", GREEN),
    s!("plots/sensor_error/dvl/w", "DVL w [m/s]", BLUE),
    s!("plots/sensor_error/gyro/p", "gyro p [°/s] (4.4)", RED),
    s!("plots/sensor_error/gyro/q", "gyro q [°/s]", GREEN),
    s!("plots/sensor_error/gyro/r", "gyro r [°/s]", BLUE),
    s!("plots/sensor_error/accel/x", "accel x [m/s²] (4.5)", RED),
    s!("plots/sensor_error/accel/y", "accel y [m/s²]", GREEN),
    s!("plots/sensor_error/accel/z", "accel z [m/s²]", BLUE),
    s!(
        "plots/sensor_error/nav/uhi_altitude",
        "UHI altitude a_e [m] (eq. 3.6)",
        ORANGE
    ),
    // MPC (section 3.4, Table 4.3): status, effort, fallbacks.
    s!(
        "plots/mpc/status",
        "status (0 solved, 1 infeasible, 2 budget, 3 failed)",
        RED
    ),
    s!("plots/mpc/iterations", "interior-point iterations", BLUE),
    s!("plots/mpc/sqp_passes", "SQP passes", GREEN),
    s!("plots/mpc/fallbacks", "fallbacks to PID (total)", ORANGE),
    s!(
        "plots/mpc/predicted_altitude_end",
        "predicted a at horizon end [m]",
        PURPLE
    ),
    // Mission: phase, UHI law mode, waypoint, battery, energy.
    s!(
        "plots/mission/phase",
        "phase (0 descent, 1 survey, 2 return, 3 abort, 4 done)",
        RED
    ),
    s!(
        "plots/mission/mode",
        "UHI mode (0 approach, 1 retreat, 2 held, 3 depth hold)",
        BLUE
    ),
    s!("plots/mission/active_waypoint", "active waypoint", GREEN),
    s!(
        "plots/mission/state_of_charge",
        "state of charge [0..1]",
        ORANGE
    ),
    s!("plots/mission/energy", "propulsion energy [Wh]", PURPLE),
];

/// The plots of the default blueprint, in thesis order.
pub const GROUPS: &[PlotGroup] = &[
    PlotGroup {
        title: "Depth (Fig. 4.12)",
        origin: "plots/depth",
    },
    PlotGroup {
        title: "Altitude (Fig. 4.13)",
        origin: "plots/altitude",
    },
    PlotGroup {
        title: "Radiance (Fig. 4.14)",
        origin: "plots/radiance",
    },
    PlotGroup {
        title: "Shaft speed (Fig. 4.15)",
        origin: "plots/shaft",
    },
    PlotGroup {
        title: "Fins (Fig. 4.16)",
        origin: "plots/fins",
    },
    PlotGroup {
        title: "State errors (Fig. 4.17–4.18)",
        origin: "plots/state_error",
    },
    PlotGroup {
        title: "EKF position error (Fig. 4.6a)",
        origin: "plots/ekf_error/position",
    },
    PlotGroup {
        title: "EKF attitude error (Fig. 4.6b)",
        origin: "plots/ekf_error/attitude",
    },
    PlotGroup {
        title: "EKF velocity error (Fig. 4.6c)",
        origin: "plots/ekf_error/velocity",
    },
    PlotGroup {
        title: "EKF rate error (Fig. 4.6d)",
        origin: "plots/ekf_error/rates",
    },
    PlotGroup {
        title: "Sensor errors: depth, heading, UHI altitude (Fig. 4.1–4.2)",
        origin: "plots/sensor_error/nav",
    },
    PlotGroup {
        title: "DVL error (Fig. 4.3)",
        origin: "plots/sensor_error/dvl",
    },
    PlotGroup {
        title: "Gyro error (Fig. 4.4)",
        origin: "plots/sensor_error/gyro",
    },
    PlotGroup {
        title: "Accelerometer error (Fig. 4.5)",
        origin: "plots/sensor_error/accel",
    },
    PlotGroup {
        title: "MPC",
        origin: "plots/mpc",
    },
    PlotGroup {
        title: "Mission",
        origin: "plots/mission",
    },
];

/// The decoded samples of one tick.
pub struct TickData<'a> {
    pub truth: &'a PlantTruth,
    pub frame: &'a SensorFrame,
    pub estimate: &'a StateEstimate,
    pub control: &'a ControlOutput,
    pub mission: &'a MissionStatus,
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// Index of a phase in [`MissionPhase`] order (the plotted code).
pub fn phase_code(p: MissionPhase) -> f64 {
    match p {
        MissionPhase::Descent => 0.0,
        MissionPhase::Survey => 1.0,
        MissionPhase::Return => 2.0,
        MissionPhase::Abort => 3.0,
        MissionPhase::Completed => 4.0,
    }
}

fn mode_code(m: AltitudeMode) -> f64 {
    match m {
        AltitudeMode::Approach => 0.0,
        AltitudeMode::Retreat => 1.0,
        AltitudeMode::HeldAtMinimum => 2.0,
        AltitudeMode::DepthHold => 3.0,
    }
}

fn status_code(s: MpcStatus) -> f64 {
    match s {
        MpcStatus::Solved => 0.0,
        MpcStatus::Infeasible => 1.0,
        MpcStatus::BudgetExceeded => 2.0,
        MpcStatus::Failed => 3.0,
    }
}

/// The specific force f = v̇ + ω × v − Rᵀ(Θ) g_n an accelerometer senses (see
/// `floe_sensors::AccelOutput::SpecificForce`).
fn specific_force(eta: &[f64; 6], nu: &[f64; 6], nu_dot: &[f64; 6], g: f64) -> [f64; 3] {
    let (v, w) = ([nu[0], nu[1], nu[2]], [nu[3], nu[4], nu[5]]);
    let wxv = [
        w[1] * v[2] - w[2] * v[1],
        w[2] * v[0] - w[0] * v[2],
        w[0] * v[1] - w[1] * v[0],
    ];
    let gb = ned_to_body(eta[3], eta[4], eta[5], [0.0, 0.0, g]);
    [
        nu_dot[0] + wxv[0] - gb[0],
        nu_dot[1] + wxv[1] - gb[1],
        nu_dot[2] + wxv[2] - gb[2],
    ]
}

/// `a` and `b` equal, at compile time.
const fn same_path(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The index of series `path` in [`STYLES`]; a path that is not there fails the build where
/// [`series!`] names it.
pub const fn style_index(path: &str) -> usize {
    let mut i = 0;
    while i < STYLES.len() {
        if same_path(STYLES[i].path, path) {
            return i;
        }
        i += 1;
    }
    panic!("a series path that STYLES does not list")
}

/// The [`STYLES`] index of a series path, found at compile time.
macro_rules! series {
    ($path:literal) => {{
        const I: usize = style_index($path);
        I
    }};
}

/// The values of every series at one tick (only those that exist), handed to `out` as
/// (index in [`STYLES`], value) in [`STYLES`] order: the recorder keeps one column per style,
/// so a value goes to its column without a lookup by path.
pub fn tick_values(d: &TickData<'_>, cfg: &RecorderConfig, mut out: impl FnMut(usize, f64)) {
    let (t, fr, e, c, m) = (d.truth, d.frame, d.estimate, d.control, d.mission);
    let mut put = |i: usize, x: f64| {
        if x.is_finite() {
            out(i, x);
        }
    };
    put(series!("plots/depth/true"), t.eta[2]);
    put(series!("plots/depth/estimate"), e.eta[2]);
    put(series!("plots/depth/desired"), c.desired_depth_m);
    put(series!("plots/depth/ice_draft"), t.ice_draft_m);
    put(series!("plots/altitude/true"), t.altitude_m);
    if let Some(u) = &fr.uhi {
        put(series!("plots/altitude/uhi"), u.altitude_m);
    }
    put(series!("plots/altitude/desired"), c.desired_altitude_m);
    put(series!("plots/altitude/ice_draft"), t.ice_draft_m);
    if let Some(u) = &fr.uhi {
        put(series!("plots/radiance/total"), u.radiance);
        put(series!("plots/radiance/sun"), u.sun_term);
        put(series!("plots/radiance/lamp"), u.lamp_term);
    }
    put(series!("plots/radiance/l_min"), cfg.l_min);
    put(series!("plots/shaft/applied"), t.actuators[0]);
    put(series!("plots/shaft/commanded"), c.command[0]);
    put(series!("plots/fins/stern"), deg(t.actuators[1]));
    put(series!("plots/fins/stern_commanded"), deg(c.command[1]));
    put(series!("plots/fins/rudder"), deg(t.actuators[2]));
    put(series!("plots/fins/rudder_commanded"), deg(c.command[2]));
    put(
        series!("plots/state_error/altitude"),
        c.desired_altitude_m - t.altitude_m,
    );
    let speed = (t.nu[0].powi(2) + t.nu[1].powi(2) + t.nu[2].powi(2)).sqrt();
    put(
        series!("plots/state_error/speed"),
        c.desired_speed_mps - speed,
    );
    put(
        series!("plots/state_error/pitch"),
        deg(wrap_pi(c.desired_pitch_rad - t.eta[4])),
    );
    put(
        series!("plots/state_error/heading"),
        deg(wrap_pi(c.desired_heading_rad - t.eta[5])),
    );
    put(series!("plots/state_error/cross_track"), c.cross_track_m);
    put(
        series!("plots/ekf_error/position/north"),
        e.eta[0] - t.eta[0],
    );
    put(
        series!("plots/ekf_error/position/east"),
        e.eta[1] - t.eta[1],
    );
    put(
        series!("plots/ekf_error/position/down"),
        e.eta[2] - t.eta[2],
    );
    put(
        series!("plots/ekf_error/attitude/roll"),
        deg(wrap_pi(e.eta[3] - t.eta[3])),
    );
    put(
        series!("plots/ekf_error/attitude/pitch"),
        deg(wrap_pi(e.eta[4] - t.eta[4])),
    );
    put(
        series!("plots/ekf_error/attitude/yaw"),
        deg(wrap_pi(e.eta[5] - t.eta[5])),
    );
    put(series!("plots/ekf_error/velocity/u"), e.nu[0] - t.nu[0]);
    put(series!("plots/ekf_error/velocity/v"), e.nu[1] - t.nu[1]);
    put(series!("plots/ekf_error/velocity/w"), e.nu[2] - t.nu[2]);
    put(series!("plots/ekf_error/rates/p"), deg(e.nu[3] - t.nu[3]));
    put(series!("plots/ekf_error/rates/q"), deg(e.nu[4] - t.nu[4]));
    put(series!("plots/ekf_error/rates/r"), deg(e.nu[5] - t.nu[5]));
    if let Some(s) = &fr.depth {
        put(series!("plots/sensor_error/nav/depth"), s.value - t.eta[2]);
    }
    if let Some(s) = &fr.heading {
        // Magnetic heading − true heading: −declination + noise (Fig. 4.2's constant bias).
        put(
            series!("plots/sensor_error/nav/heading"),
            deg(wrap_pi(s.value - t.eta[5])),
        );
    }
    if let Some(s) = &fr.dvl {
        put(series!("plots/sensor_error/dvl/u"), s.value[0] - t.nu[0]);
        put(series!("plots/sensor_error/dvl/v"), s.value[1] - t.nu[1]);
        put(series!("plots/sensor_error/dvl/w"), s.value[2] - t.nu[2]);
    }
    // The IMU sample taken at the end of the tick, against the truth at that instant.
    if let Some(imu) = fr.imu.iter().rev().find(|s| (s.t_s - t.t_s).abs() < 1e-9) {
        put(
            series!("plots/sensor_error/gyro/p"),
            deg(imu.gyro_radps[0] - t.nu[3]),
        );
        put(
            series!("plots/sensor_error/gyro/q"),
            deg(imu.gyro_radps[1] - t.nu[4]),
        );
        put(
            series!("plots/sensor_error/gyro/r"),
            deg(imu.gyro_radps[2] - t.nu[5]),
        );
        let a_true = match cfg.accel_specific_force_g {
            Some(g) => specific_force(&t.eta, &t.nu, &t.nu_dot, g),
            None => [t.nu_dot[0], t.nu_dot[1], t.nu_dot[2]],
        };
        put(
            series!("plots/sensor_error/accel/x"),
            imu.accel_mps2[0] - a_true[0],
        );
        put(
            series!("plots/sensor_error/accel/y"),
            imu.accel_mps2[1] - a_true[1],
        );
        put(
            series!("plots/sensor_error/accel/z"),
            imu.accel_mps2[2] - a_true[2],
        );
    }
    if let Some(u) = &fr.uhi {
        put(
            series!("plots/sensor_error/nav/uhi_altitude"),
            u.altitude_m - t.altitude_m,
        );
    }
    if let Some(mpc) = &c.mpc {
        put(series!("plots/mpc/status"), status_code(mpc.status));
        put(series!("plots/mpc/iterations"), f64::from(mpc.iterations));
        put(series!("plots/mpc/sqp_passes"), f64::from(mpc.sqp_passes));
        put(series!("plots/mpc/fallbacks"), mpc.fallbacks_total as f64);
        if let Some(a) = mpc.predicted_altitude_m.last() {
            put(series!("plots/mpc/predicted_altitude_end"), *a);
        }
    }
    put(series!("plots/mission/phase"), phase_code(m.phase));
    put(series!("plots/mission/mode"), mode_code(c.mode));
    put(
        series!("plots/mission/active_waypoint"),
        f64::from(c.active_waypoint),
    );
    put(series!("plots/mission/state_of_charge"), m.state_of_charge);
    put(series!("plots/mission/energy"), t.energy_total_j / 3600.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_series_has_a_style_and_a_group() {
        let mut paths: Vec<&str> = STYLES.iter().map(|s| s.path).collect();
        paths.sort_unstable();
        let n = paths.len();
        paths.dedup();
        assert_eq!(paths.len(), n, "series paths are unique");
        for s in STYLES {
            assert!(
                GROUPS
                    .iter()
                    .any(|g| s.path.starts_with(&format!("{}/", g.origin))),
                "{} belongs to no plot",
                s.path
            );
        }
    }

    fn config() -> RecorderConfig {
        RecorderConfig {
            scenario: "test".into(),
            dt_s: 0.04,
            ice: floe_plant::IceField::flat(2.0, None).unwrap(),
            start_ned_m: [0.0; 3],
            waypoints_ne_m: vec![],
            waypoint_depth_m: 15.0,
            acceptance_radius_m: 10.0,
            l_min: 0.5,
            hull_length_m: 1.6,
            hull_radius_m: 0.095,
            mpc_dt_s: 0.2,
            declination_rad: 0.0,
            accel_specific_force_g: None,
            ice_mesh_spacing_m: 5.0,
        }
    }

    /// The values come with their [`STYLES`] index, each series at most once and in STYLES
    /// order (the recorder's columns are indexed by it), and each is the value of the path
    /// the index names: the depth and radiance series of the golden samples, checked by hand.
    #[test]
    fn tick_values_name_their_series_by_style_index() {
        use floe_schemas::golden;
        let (t, fr, e, c, m) = (
            golden::plant_truth(),
            golden::sensor_frame(),
            golden::state_estimate(),
            golden::control_output(),
            golden::mission_status(),
        );
        let d = TickData {
            truth: &t,
            frame: &fr,
            estimate: &e,
            control: &c,
            mission: &m,
        };
        let mut got: Vec<(usize, f64)> = Vec::new();
        tick_values(&d, &config(), |i, v| got.push((i, v)));
        assert!(got.len() > 30, "{} values", got.len());
        assert!(got.windows(2).all(|w| w[0].0 < w[1].0), "STYLES order");
        let value = |path: &str| {
            got.iter()
                .find(|(i, _)| STYLES[*i].path == path)
                .map(|(_, v)| *v)
        };
        assert_eq!(value("plots/depth/true"), Some(t.eta[2]));
        assert_eq!(value("plots/depth/estimate"), Some(e.eta[2]));
        assert_eq!(value("plots/radiance/l_min"), Some(0.5));
        let uhi = fr.uhi.as_ref().expect("the golden frame has a UHI sample");
        assert_eq!(value("plots/radiance/lamp"), Some(uhi.lamp_term));
        assert_eq!(
            value("plots/mission/state_of_charge"),
            Some(m.state_of_charge)
        );
        assert_eq!(style_index("plots/depth/true"), 0);
        assert_eq!(
            STYLES[style_index("plots/mission/energy")].path,
            "plots/mission/energy"
        );
    }

    /// At rest and level, the accelerometer senses f = [0, 0, −g] (the config's doc).
    #[test]
    fn specific_force_at_rest_and_level() {
        let f = specific_force(&[0.0; 6], &[0.0; 6], &[0.0; 6], 9.81);
        assert!((f[0]).abs() < 1e-12 && (f[1]).abs() < 1e-12 && (f[2] + 9.81).abs() < 1e-12);
    }
}
