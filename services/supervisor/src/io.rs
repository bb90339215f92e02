//! Inputs and outputs of one supervisor tick.
//!
//! The supervisor runs last in the tick (plant → sensors → estimator → controller → supervisor):
//! its inputs are tick k's truth summary, estimate, sensor arrivals, UHI radiance and controller
//! summary; its [`MissionCommand`] reaches the controller at tick k + 1.
//!
//! Frames and units: NED earth frame, metres, seconds, m/s, joules; radiance in
//! W m⁻² sr⁻¹ nm⁻¹. Every number must be finite (a typed error otherwise), except inside sensor
//! samples and the UHI radiance, where NaN/inf is the hardware-failure signal.

use serde::{Deserialize, Serialize};

use crate::aborts::AbortReason;
use crate::health::SensorId;
use crate::phases::{MissionOutcome, Phase, PhaseCause};
use crate::radiance_log::LowRadianceInterval;

/// Everything the supervisor reads at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupervisorInputs {
    /// Summary of the plant's true state (used for safety bookkeeping and metrics).
    pub truth: TruthSummary,
    /// The navigation estimate (used for decisions: descent, home).
    pub estimate: EstimateSummary,
    /// Which sensor samples arrived this tick, with their values.
    pub sensors: SensorArrivals,
    /// UHI radiance sample this tick, W m⁻² sr⁻¹ nm⁻¹ (`None` if no sample; NaN counts as invalid).
    pub uhi_radiance_w_m2_sr_nm: Option<f64>,
    /// Summary of the controller's tick.
    pub controller: ControllerSummary,
}

/// One collision reported by the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionEvent {
    /// Where, true position NED m.
    pub position_ned_m: [f64; 3],
    /// Impact speed (relative speed along the contact normal), m/s.
    pub impact_speed_mps: f64,
}

/// The plant's true state at the end of the tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthSummary {
    /// Plant time stamp, s; must be within one tick of tick·dt_s.
    pub t_s: f64,
    /// True position, NED m.
    pub position_ned_m: [f64; 3],
    /// True depth, m.
    pub depth_m: f64,
    /// True altitude below the ice (distance up to the ice underside), m; `None` in open water.
    pub altitude_m: Option<f64>,
    /// Draft of the ice above the vehicle (depth of the ice underside), m, ≥ 0; 0 in open water.
    pub ice_draft_m: f64,
    /// Speed through the water, m/s, ≥ 0.
    pub speed_mps: f64,
    /// Collisions during this tick.
    pub collisions: Vec<CollisionEvent>,
    /// Propulsion energy drawn from the battery during this tick, J, ≥ 0.
    pub energy_drawn_j: f64,
}

/// The navigation estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimateSummary {
    /// Estimated position p̂, NED m.
    pub position_ned_m: [f64; 3],
    /// Measured/estimated altitude below the ice (UHI altitude â), m, if available.
    pub altitude_m: Option<f64>,
}

/// Sensor samples that arrived this tick: `Some(values)` if a sample arrived (batched samples
/// concatenated), `None` if not. NaN/inf values are allowed: they are what the watchdog detects.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorArrivals {
    /// Pressure sensor.
    pub pressure: Option<Vec<f64>>,
    /// Compass.
    pub compass: Option<Vec<f64>>,
    /// DVL.
    pub dvl: Option<Vec<f64>>,
    /// Gyroscope.
    pub gyro: Option<Vec<f64>>,
    /// Accelerometer.
    pub accelerometer: Option<Vec<f64>>,
    /// USBL.
    pub usbl: Option<Vec<f64>>,
    /// GPS.
    pub gps: Option<Vec<f64>>,
    /// UHI.
    pub uhi: Option<Vec<f64>>,
}

impl SensorArrivals {
    /// The sample of one sensor.
    pub fn get(&self, id: SensorId) -> Option<&Vec<f64>> {
        match id {
            SensorId::Pressure => self.pressure.as_ref(),
            SensorId::Compass => self.compass.as_ref(),
            SensorId::Dvl => self.dvl.as_ref(),
            SensorId::Gyro => self.gyro.as_ref(),
            SensorId::Accelerometer => self.accelerometer.as_ref(),
            SensorId::Usbl => self.usbl.as_ref(),
            SensorId::Gps => self.gps.as_ref(),
            SensorId::Uhi => self.uhi.as_ref(),
        }
    }

    /// Mutable access to the sample of one sensor.
    pub fn get_mut(&mut self, id: SensorId) -> &mut Option<Vec<f64>> {
        match id {
            SensorId::Pressure => &mut self.pressure,
            SensorId::Compass => &mut self.compass,
            SensorId::Dvl => &mut self.dvl,
            SensorId::Gyro => &mut self.gyro,
            SensorId::Accelerometer => &mut self.accelerometer,
            SensorId::Usbl => &mut self.usbl,
            SensorId::Gps => &mut self.gps,
            SensorId::Uhi => &mut self.uhi,
        }
    }
}

/// The controller's vertical mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerMode {
    /// Depth autopilot (sensor cases).
    Depth,
    /// Altitude from the UHI law (thesis 3.3, eq. 3.10) and the PID altitude autopilot.
    UhiAltitude,
    /// Altitude MPC (thesis 3.4).
    MpcAltitude,
}

/// What the controller did this tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Indices (into the mission waypoints) of the waypoints reached this tick. Read only in Descent
    /// and Survey; in Return and Abort the controller follows the supervisor's route instead.
    pub waypoints_reached: Vec<usize>,
    /// Index of the waypoint being steered to.
    pub active_waypoint: Option<usize>,
    /// The UHI law asked for an altitude below a_des^min this tick (saturated, thesis 3.3.4).
    pub altitude_conflict: bool,
    /// Vertical control mode.
    pub mode: ControllerMode,
}

/// The supervisor's command, read by the controller at the next tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionCommand {
    /// The phase to execute.
    pub phase: Phase,
    /// The abort reason, once aborted.
    pub abort: Option<AbortReason>,
    /// Depth to hold in Abort (below the deepest keel seen), m.
    pub abort_target_depth_m: Option<f64>,
    /// Route home in Return and Abort, (north, east) m, ending at the launch point; empty otherwise.
    pub return_waypoints_ne_m: Vec<[f64; 2]>,
    /// Index of the next route point not yet passed (supervisor's own progress tracking).
    pub return_next_index: usize,
}

/// Something the supervisor reports (one tick's events are in the outputs; all are in the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorEvent {
    /// The phase changed.
    PhaseChanged {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// Previous phase.
        from: Phase,
        /// New phase.
        to: Phase,
        /// Why.
        cause: PhaseCause,
    },
    /// An abort was raised.
    AbortRaised {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// Phase when raised.
        phase: Phase,
        /// Reason.
        reason: AbortReason,
        /// Reason as text.
        detail: String,
    },
    /// An abort cause found after the abort was raised (it does not change the outcome).
    AbortCauseWhileAborting {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// Reason.
        reason: AbortReason,
        /// Reason as text.
        detail: String,
    },
    /// A collision reported by the plant (every one, also during an abort).
    Collision {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// The collision.
        collision: CollisionEvent,
    },
    /// A low-radiance interval was closed.
    LowRadianceIntervalClosed(LowRadianceInterval),
    /// The state of charge fell below a warning level.
    BatteryWarning {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// State of charge now.
        state_of_charge: f64,
        /// The level crossed.
        level: f64,
    },
    /// The battery is empty.
    BatteryDepleted {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
    },
    /// The abort depth was capped by `max_depth_m`: the deepest keel + margin is deeper.
    AbortDepthCapped {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// Deepest keel + margin, m.
        required_depth_m: f64,
        /// The cap, m.
        max_depth_m: f64,
    },
    /// The run ended.
    RunEnded {
        /// Tick.
        tick: u64,
        /// Mission time, s.
        t_s: f64,
        /// Outcome.
        outcome: MissionOutcome,
    },
}

/// Everything the supervisor writes at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupervisorOutputs {
    /// The tick.
    pub tick: u64,
    /// Mission time tick·dt_s, s.
    pub t_s: f64,
    /// The command for the controller (tick + 1).
    pub command: MissionCommand,
    /// Events of this tick, in the order they happened.
    pub events: Vec<SupervisorEvent>,
    /// The run ends at this tick: stop the clock.
    pub end_of_run: bool,
    /// The outcome, set with `end_of_run`.
    pub outcome: Option<MissionOutcome>,
}
