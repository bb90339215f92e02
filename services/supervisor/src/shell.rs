//! The bus shell of the supervisor service (feature `shell`): the only file of this crate that
//! knows the bus.
//!
//! Roster: the participant `supervisor` runs every tick, last in the causal order, and reads, in
//! this order (all same-tick edges):
//!
//! | input | from/topic | sample |
//! |---|---|---|
//! | 0 | `plant/truth` | [`PlantTruth`] |
//! | 1 | `sensors/measurements` | [`SensorFrame`] |
//! | 2 | `estimator/estimate` | [`StateEstimate`] |
//! | 3 | `controller/command` | [`ControlOutput`] |
//!
//! It publishes on [`TOPIC`] (`mission`) one [`MissionStatus`] every tick; at the tick the
//! supervisor ends the run the output also carries [`FLAG_END_OF_RUN`] in its envelope flags.
//!
//! [`SupervisorShell::step_samples`] is the whole tick on decoded samples. It is a deterministic
//! function of the sequence of samples (and of the external aborts injected between ticks): the
//! floe CLI replays it on the recorded samples to write the run report.
//!
//! # Mapping: bus samples → core inputs
//!
//! * [`TruthSummary`] from [`PlantTruth`]: position and depth from `η`; `altitude_m` is `Some`
//!   only under ice (`ice_draft_m > 0`, the core's "None in open water"); speed **through the
//!   water** `|v − Rᵀ(Θ) v_c|` (v = ν[0..3], v_c the current, R the ZYX body-to-NED rotation);
//!   energy from `energy_tick_j`; each [`Collision`] becomes a [`CollisionEvent`] with the impact
//!   speed along the contact normal, `speed_mps · |sin(impact_angle_rad)|` (the angle is measured
//!   from the ice underside, so a grazing contact has none).
//! * [`EstimateSummary`]: `p̂ = η̂[0..3]` of the [`StateEstimate`]; the altitude is the UHI
//!   altitude of this tick's [`SensorFrame`] when it is finite (a NaN altitude is a sensor fault,
//!   which the watchdog sees through the arrivals, not a fatal input error).
//! * [`SensorArrivals`] from the frame's `Option`s: pressure `[depth]`, compass `[heading]`, DVL
//!   `[u, v, w]`, gyro `[p, q, r]` and accelerometer `[a_x, a_y, a_z]` of the **last** IMU sample
//!   of the batch (none when the batch is empty), USBL `[N, E, D]`, GPS `[N, E]` (the GPS
//!   measures no depth), UHI `[radiance, altitude]`: the radiance alone saturates at the sensor
//!   maximum (eq. 3.5, 100 W m⁻² sr⁻¹ nm⁻¹) under thin ice and would read bit-identical, i.e.
//!   "frozen", while the sensor is healthy; the altitude (eq. 3.6) carries the sensor's noise.
//!   The UHI radiance input is the frame's total radiance.
//! * [`ControllerSummary`] from [`ControlOutput`]: `waypoints_reached` from the events of kind
//!   `waypoint_reached`, each carrying a [`NamedValue`] `waypoint` (0-based index; a missing,
//!   negative or fractional index is an error); `active_waypoint`; `altitude_conflict`; the
//!   mode: [`AltitudeMode::DepthHold`] → [`ControllerMode::Depth`]; otherwise
//!   [`ControllerMode::MpcAltitude`] when the last MPC solve reported (`mpc` is `Some`) since the
//!   controller left depth hold was [`MpcStatus::Solved`] (the MPC solves every 0.2 s = 5 ticks
//!   and its move is held in between; after a fallback the PID loop steers until the next
//!   solve), else [`ControllerMode::UhiAltitude`].
//!
//! # Mapping: core outputs → [`MissionStatus`]
//!
//! * phase: same names; `abort_reason` from the command's abort: collision → `Collision`,
//!   hardware failure → `HardwareFailure`, low battery → `LowBattery`, L_min / a_des^min conflict
//!   → `RadianceConflict`, loss of contact → `LossOfContact`, and a **topside** abort →
//!   `HardwareFailure`: the schema has no topside variant; an operator's abort is a call from
//!   outside the vehicle's own checks, which neither `LossOfContact` (a participant went silent)
//!   nor the others describe, and `HardwareFailure` is the closest "the system said stop" reason.
//!   The abort event's message names the true reason ("topside abort at tick …").
//! * `target_depth_m`: the abort depth, NaN when none; `return_waypoints_ne_m`: the whole route
//!   home in Return/Abort (the controller tracks its own progress along it); `state_of_charge`
//!   from the battery model.
//! * each [`SupervisorEvent`] → an [`EventRecord`] ([`event_record`]): `kind` snake_case
//!   (`phase_change`, `abort`, `abort_cause_while_aborting`, `collision`, `low_radiance`,
//!   `battery_warning`, `battery_depleted`, `abort_depth_capped`, `run_ended`), a severity, a
//!   one-line message, a position (the collision's, the true start of a low-radiance interval,
//!   else the vehicle's true position at the tick) and the event's numbers as [`NamedValue`]s.

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_schemas::{
    AbortReason as BusAbortReason, AltitudeMode, Collision, ControlOutput, EventRecord,
    MissionPhase, MissionStatus, MpcStatus, NamedValue, PlantTruth, SensorFrame, Severity,
    StateEstimate, FLAG_END_OF_RUN,
};

use crate::aborts::{AbortReason, ExternalAbort};
use crate::config::{MissionPlan, SupervisorConfig};
use crate::error::SupervisorError;
use crate::health::SensorFailure;
use crate::io::{
    CollisionEvent, ControllerMode, ControllerSummary, EstimateSummary, SensorArrivals,
    SupervisorEvent, SupervisorInputs, SupervisorOutputs, TruthSummary,
};
use crate::metrics::MissionMetrics;
use crate::phases::{EndCause, MissionOutcome, Phase, PhaseCause};
use crate::radiance_log::IntervalEnd;
use crate::Supervisor;

/// The output topic.
pub const TOPIC: &str = "mission";

/// The controller event kind that reports a waypoint reached.
pub const WAYPOINT_REACHED: &str = "waypoint_reached";

/// The [`NamedValue`] of a [`WAYPOINT_REACHED`] event that holds the 0-based waypoint index.
pub const WAYPOINT_VALUE: &str = "waypoint";

/// What can go wrong in one shell tick.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SupervisorShellError {
    /// The core rejected the tick.
    #[error("{0}")]
    Core(#[from] SupervisorError),
    /// A controller `waypoint_reached` event does not carry a usable waypoint index.
    #[error(
        "supervisor tick {tick}: controller event {index} (`waypoint_reached`): {problem}; \
         expected a NamedValue `waypoint` holding a 0-based integer index"
    )]
    BadWaypointEvent {
        /// Tick.
        tick: u64,
        /// Position of the event in `ControlOutput.events`.
        index: usize,
        /// What is wrong with it.
        problem: String,
    },
}

/// The result of one tick: the bus sample, its envelope flags and the core's outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionStep {
    /// The sample published on [`TOPIC`].
    pub status: MissionStatus,
    /// Envelope flags: [`FLAG_END_OF_RUN`] when the run ends at this tick, else 0.
    pub flags: u32,
    /// The core's outputs (typed events, command, outcome).
    pub outputs: SupervisorOutputs,
}

/// The supervisor participant: the [`Supervisor`] core behind the bus.
#[derive(Debug, Clone)]
pub struct SupervisorShell {
    core: Supervisor,
    /// Status of the last MPC solve the controller reported since it last was in depth hold.
    mpc_last: Option<MpcStatus>,
}

impl SupervisorShell {
    /// A shell around [`Supervisor::new`] (same arguments, same errors).
    pub fn new(cfg: &SupervisorConfig, plan: &MissionPlan) -> Result<Self, SupervisorError> {
        Ok(Self {
            core: Supervisor::new(cfg, plan)?,
            mpc_last: None,
        })
    }

    /// The core.
    pub fn supervisor(&self) -> &Supervisor {
        &self.core
    }

    /// The run report so far ([`Supervisor::metrics`]).
    pub fn metrics(&self) -> MissionMetrics {
        self.core.metrics()
    }

    /// The outcome, once the run ended ([`Supervisor::outcome`]).
    pub fn outcome(&self) -> Option<&MissionOutcome> {
        self.core.outcome()
    }

    /// Injects an abort found outside the supervisor (loss of contact, topside), applied at the
    /// next tick ([`Supervisor::abort_external`]).
    pub fn abort_external(&mut self, abort: ExternalAbort) -> Result<(), SupervisorError> {
        self.core.abort_external(abort)
    }

    /// One tick on decoded samples (see the module doc for every mapping). A rejected tick leaves
    /// the shell as it was.
    pub fn step_samples(
        &mut self,
        tick: u64,
        truth: &PlantTruth,
        frame: &SensorFrame,
        estimate: &StateEstimate,
        control: &ControlOutput,
    ) -> Result<MissionStep, SupervisorShellError> {
        let mpc_last = next_mpc_memory(self.mpc_last, control);
        let inputs = inputs_from_samples(tick, truth, frame, estimate, control, mpc_last)?;
        let outputs = self.core.step(tick, &inputs)?;
        self.mpc_last = mpc_last;
        let position = [truth.eta[0], truth.eta[1], truth.eta[2]];
        let status = mission_status(&outputs, self.core.state_of_charge(), position);
        let flags = if outputs.end_of_run {
            FLAG_END_OF_RUN
        } else {
            0
        };
        Ok(MissionStep {
            status,
            flags,
            outputs,
        })
    }
}

impl Participant for SupervisorShell {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let truth: PlantTruth = inputs.require(0)?;
        let frame: SensorFrame = inputs.require(1)?;
        let estimate: StateEstimate = inputs.require(2)?;
        let control: ControlOutput = inputs.require(3)?;
        let step = self
            .step_samples(tick, &truth, &frame, &estimate, &control)
            .map_err(|e| StepError::Core(e.to_string()))?;
        Ok(vec![Output::of(TOPIC, &step.status, step.flags)?])
    }
}

/// The MPC memory after `control`: cleared in depth hold, else the status of the solve reported
/// this tick, else unchanged.
fn next_mpc_memory(last: Option<MpcStatus>, control: &ControlOutput) -> Option<MpcStatus> {
    if control.mode == AltitudeMode::DepthHold {
        None
    } else {
        control.mpc.as_ref().map(|d| d.status).or(last)
    }
}

/// The core's inputs of one tick; `mpc_last` is the status of the last MPC solve reported since
/// the controller left depth hold, this tick's included (see the module doc).
pub fn inputs_from_samples(
    tick: u64,
    truth: &PlantTruth,
    frame: &SensorFrame,
    estimate: &StateEstimate,
    control: &ControlOutput,
    mpc_last: Option<MpcStatus>,
) -> Result<SupervisorInputs, SupervisorShellError> {
    Ok(SupervisorInputs {
        truth: truth_summary(truth),
        estimate: estimate_summary(estimate, frame),
        sensors: sensor_arrivals(frame),
        uhi_radiance_w_m2_sr_nm: frame.uhi.as_ref().map(|u| u.radiance),
        controller: controller_summary(tick, control, mpc_last)?,
    })
}

/// `Rᵀ(Θ) v_n`: a NED vector in body axes, `R` the ZYX body-to-NED rotation (Fossen eq. 2.18).
fn ned_to_body(phi: f64, theta: f64, psi: f64, v: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let r = [
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ];
    std::array::from_fn(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
}

/// The collision as the core sees it: the impact speed along the contact normal.
pub fn collision_event(c: &Collision) -> CollisionEvent {
    CollisionEvent {
        position_ned_m: c.position_ned_m,
        impact_speed_mps: c.speed_mps * c.impact_angle_rad.sin().abs(),
    }
}

/// The truth summary of a [`PlantTruth`] (see the module doc).
pub fn truth_summary(t: &PlantTruth) -> TruthSummary {
    let v_c = ned_to_body(t.eta[3], t.eta[4], t.eta[5], t.current_ned_mps);
    let v_r = [t.nu[0] - v_c[0], t.nu[1] - v_c[1], t.nu[2] - v_c[2]];
    TruthSummary {
        t_s: t.t_s,
        position_ned_m: [t.eta[0], t.eta[1], t.eta[2]],
        depth_m: t.eta[2],
        altitude_m: (t.ice_draft_m > 0.0).then_some(t.altitude_m),
        ice_draft_m: t.ice_draft_m,
        speed_mps: (v_r[0] * v_r[0] + v_r[1] * v_r[1] + v_r[2] * v_r[2]).sqrt(),
        collisions: t.collisions.iter().map(collision_event).collect(),
        energy_drawn_j: t.energy_tick_j,
    }
}

/// The estimate summary: `p̂` from the estimate, the altitude from the frame's UHI if finite.
pub fn estimate_summary(e: &StateEstimate, frame: &SensorFrame) -> EstimateSummary {
    EstimateSummary {
        position_ned_m: [e.eta[0], e.eta[1], e.eta[2]],
        altitude_m: frame
            .uhi
            .as_ref()
            .map(|u| u.altitude_m)
            .filter(|a| a.is_finite()),
    }
}

/// Which sensors sent a sample this tick, with their values (see the module doc).
pub fn sensor_arrivals(f: &SensorFrame) -> SensorArrivals {
    let last_imu = f.imu.last();
    SensorArrivals {
        pressure: f.depth.as_ref().map(|s| vec![s.value]),
        compass: f.heading.as_ref().map(|s| vec![s.value]),
        dvl: f.dvl.as_ref().map(|s| s.value.to_vec()),
        gyro: last_imu.map(|s| s.gyro_radps.to_vec()),
        accelerometer: last_imu.map(|s| s.accel_mps2.to_vec()),
        usbl: f.usbl.as_ref().map(|s| s.ned_m.to_vec()),
        gps: f.gps.as_ref().map(|s| vec![s.ned_m[0], s.ned_m[1]]),
        uhi: f.uhi.as_ref().map(|s| vec![s.radiance, s.altitude_m]),
    }
}

/// The controller's vertical mode (see the module doc).
pub fn controller_mode(mode: AltitudeMode, mpc_last: Option<MpcStatus>) -> ControllerMode {
    match (mode, mpc_last) {
        (AltitudeMode::DepthHold, _) => ControllerMode::Depth,
        (_, Some(MpcStatus::Solved)) => ControllerMode::MpcAltitude,
        _ => ControllerMode::UhiAltitude,
    }
}

/// The waypoint index of a `waypoint_reached` event (`index` is its place in the event list).
fn waypoint_index(tick: u64, index: usize, e: &EventRecord) -> Result<usize, SupervisorShellError> {
    let bad = |problem: String| SupervisorShellError::BadWaypointEvent {
        tick,
        index,
        problem,
    };
    let v = e
        .values
        .iter()
        .find(|v| v.name == WAYPOINT_VALUE)
        .ok_or_else(|| bad("no value `waypoint`".into()))?
        .value;
    if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64 {
        Ok(v as usize)
    } else {
        Err(bad(format!("waypoint = {v}")))
    }
}

/// The controller summary of a [`ControlOutput`]; `mpc_last` as in [`inputs_from_samples`].
pub fn controller_summary(
    tick: u64,
    c: &ControlOutput,
    mpc_last: Option<MpcStatus>,
) -> Result<ControllerSummary, SupervisorShellError> {
    let waypoints_reached = c
        .events
        .iter()
        .enumerate()
        .filter(|(_, e)| e.kind == WAYPOINT_REACHED)
        .map(|(i, e)| waypoint_index(tick, i, e))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ControllerSummary {
        waypoints_reached,
        active_waypoint: Some(c.active_waypoint as usize),
        altitude_conflict: c.altitude_conflict,
        mode: controller_mode(c.mode, mpc_last),
    })
}

/// The bus phase of a core phase.
pub fn mission_phase(p: Phase) -> MissionPhase {
    match p {
        Phase::Descent => MissionPhase::Descent,
        Phase::Survey => MissionPhase::Survey,
        Phase::Return => MissionPhase::Return,
        Phase::Abort => MissionPhase::Abort,
        Phase::Completed => MissionPhase::Completed,
    }
}

/// The bus abort reason (see the module doc for `Topside` → `HardwareFailure`).
pub fn bus_abort_reason(r: Option<&AbortReason>) -> BusAbortReason {
    match r {
        None => BusAbortReason::None,
        Some(AbortReason::Collision { .. }) => BusAbortReason::Collision,
        Some(AbortReason::HardwareFailure { .. }) => BusAbortReason::HardwareFailure,
        Some(AbortReason::LowBattery { .. }) => BusAbortReason::LowBattery,
        Some(AbortReason::RadianceAltitudeConflict { .. }) => BusAbortReason::RadianceConflict,
        Some(AbortReason::LossOfContact { .. }) => BusAbortReason::LossOfContact,
        Some(AbortReason::Topside { .. }) => BusAbortReason::HardwareFailure,
    }
}

/// The bus sample of one tick's core outputs; `state_of_charge` is the battery's after the tick
/// and `position_ned_m` the vehicle's true position (for the events).
pub fn mission_status(
    o: &SupervisorOutputs,
    state_of_charge: f64,
    position_ned_m: [f64; 3],
) -> MissionStatus {
    let c = &o.command;
    MissionStatus {
        t_s: o.t_s,
        phase: mission_phase(c.phase),
        abort_reason: bus_abort_reason(c.abort.as_ref()),
        target_depth_m: c.abort_target_depth_m.unwrap_or(f64::NAN),
        return_waypoints_ne_m: c.return_waypoints_ne_m.clone(),
        state_of_charge,
        events: o
            .events
            .iter()
            .map(|e| event_record(o.t_s, e, position_ned_m))
            .collect(),
        end_of_run: o.end_of_run,
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Descent => "descent",
        Phase::Survey => "survey",
        Phase::Return => "return",
        Phase::Abort => "abort",
        Phase::Completed => "completed",
    }
}

fn phase_cause_name(c: PhaseCause) -> &'static str {
    match c {
        PhaseCause::SurveyDepthReached => "survey_depth_reached",
        PhaseCause::DescentTimeLimit => "descent_time_limit",
        PhaseCause::LastWaypointReached => "last_waypoint_reached",
        PhaseCause::AbortRaised => "abort_raised",
        PhaseCause::BackAtLaunch => "back_at_launch",
        PhaseCause::DurationReached => "duration_reached",
    }
}

fn end_cause_name(c: EndCause) -> &'static str {
    match c {
        EndCause::DurationReached => "duration_reached",
        EndCause::BackAtLaunch => "back_at_launch",
        EndCause::FatalStop => "fatal_stop",
        EndCause::BatteryDepleted => "battery_depleted",
    }
}

fn interval_end_name(e: IntervalEnd) -> &'static str {
    match e {
        IntervalEnd::RadianceRecovered => "radiance_recovered",
        IntervalEnd::PhaseChange => "phase_change",
        IntervalEnd::EndOfRun => "end_of_run",
    }
}

fn nv(name: &str, value: f64) -> NamedValue {
    NamedValue {
        name: name.to_string(),
        value,
    }
}

/// The numbers of an abort reason, named with their units.
pub fn abort_reason_values(r: &AbortReason) -> Vec<NamedValue> {
    match r {
        AbortReason::Collision {
            impact_speed_mps, ..
        } => vec![nv("impact_speed_mps", *impact_speed_mps)],
        AbortReason::HardwareFailure {
            failure, timeout_s, ..
        } => {
            let lasted_s = match failure {
                SensorFailure::Silent { silent_s, .. } => *silent_s,
                SensorFailure::Frozen { frozen_s, .. } => *frozen_s,
                SensorFailure::NonFinite { non_finite_s, .. } => *non_finite_s,
            };
            vec![
                nv("failure_duration_s", lasted_s),
                nv("timeout_s", *timeout_s),
            ]
        }
        AbortReason::LowBattery {
            state_of_charge,
            remaining_wh,
            required_wh,
            route_length_m,
            ..
        } => vec![
            nv("state_of_charge", *state_of_charge),
            nv("remaining_wh", *remaining_wh),
            nv("required_wh", *required_wh),
            nv("route_length_m", *route_length_m),
        ],
        AbortReason::RadianceAltitudeConflict {
            duration_s,
            limit_s,
            ..
        } => vec![nv("duration_s", *duration_s), nv("limit_s", *limit_s)],
        AbortReason::LossOfContact { silence_s, .. } => vec![nv("silence_s", *silence_s)],
        AbortReason::Topside { .. } => vec![],
    }
}

fn outcome_text(o: &MissionOutcome) -> String {
    match o {
        MissionOutcome::Completed { end } => format!("completed ({})", end_cause_name(*end)),
        MissionOutcome::Aborted { reason, end } => {
            format!("aborted: {} ({})", reason.kind(), end_cause_name(*end))
        }
    }
}

/// The events-log record of one supervisor event at sim time `t_s`; `position_ned_m` is the
/// vehicle's true position, used for events without a place of their own.
pub fn event_record(t_s: f64, e: &SupervisorEvent, position_ned_m: [f64; 3]) -> EventRecord {
    let rec = |kind: &str, severity, message: String, position: [f64; 3], values| EventRecord {
        t_s,
        kind: kind.to_string(),
        severity,
        message,
        position_ned_m: Some(position),
        values,
    };
    let here = position_ned_m;
    match e {
        SupervisorEvent::PhaseChanged {
            from, to, cause, ..
        } => rec(
            "phase_change",
            Severity::Info,
            format!(
                "phase {} -> {} ({})",
                phase_name(*from),
                phase_name(*to),
                phase_cause_name(*cause)
            ),
            here,
            vec![],
        ),
        SupervisorEvent::AbortRaised {
            phase,
            reason,
            detail,
            ..
        } => rec(
            "abort",
            Severity::Error,
            format!("abort raised in phase {}: {detail}", phase_name(*phase)),
            here,
            abort_reason_values(reason),
        ),
        SupervisorEvent::AbortCauseWhileAborting { reason, detail, .. } => rec(
            "abort_cause_while_aborting",
            Severity::Warning,
            format!("further abort cause while aborting: {detail}"),
            here,
            abort_reason_values(reason),
        ),
        SupervisorEvent::Collision { collision, .. } => {
            let p = collision.position_ned_m;
            rec(
                "collision",
                Severity::Error,
                format!(
                    "collision at N {:.2} E {:.2} D {:.2} m, impact speed {:.3} m/s",
                    p[0], p[1], p[2], collision.impact_speed_mps
                ),
                p,
                vec![nv("impact_speed_mps", collision.impact_speed_mps)],
            )
        }
        SupervisorEvent::LowRadianceIntervalClosed(i) => rec(
            "low_radiance",
            Severity::Warning,
            format!(
                "low radiance (L < L_min) from t = {:.2} s to {:.2} s ({:.2} s, {} samples, min {:.2}, \
                 mean {:.2} W m^-2 sr^-1 nm^-1) in phase {}, closed by {}",
                i.start_t_s,
                i.end_t_s,
                i.duration_s,
                i.samples,
                i.min_radiance_w_m2_sr_nm,
                i.mean_radiance_w_m2_sr_nm,
                phase_name(i.phase),
                interval_end_name(i.closed_by)
            ),
            i.start_position_true_ned_m,
            vec![
                nv("start_t_s", i.start_t_s),
                nv("end_t_s", i.end_t_s),
                nv("duration_s", i.duration_s),
                nv("min_radiance_w_m2_sr_nm", i.min_radiance_w_m2_sr_nm),
                nv("mean_radiance_w_m2_sr_nm", i.mean_radiance_w_m2_sr_nm),
                nv("samples", i.samples as f64),
            ],
        ),
        SupervisorEvent::BatteryWarning {
            state_of_charge,
            level,
            ..
        } => rec(
            "battery_warning",
            Severity::Warning,
            format!(
                "battery state of charge {:.1} % fell below {:.1} %",
                state_of_charge * 100.0,
                level * 100.0
            ),
            here,
            vec![nv("state_of_charge", *state_of_charge), nv("level", *level)],
        ),
        SupervisorEvent::BatteryDepleted { .. } => rec(
            "battery_depleted",
            Severity::Error,
            "battery depleted".to_string(),
            here,
            vec![],
        ),
        SupervisorEvent::AbortDepthCapped {
            required_depth_m,
            max_depth_m,
            ..
        } => rec(
            "abort_depth_capped",
            Severity::Warning,
            format!(
                "abort depth capped at {max_depth_m:.2} m: deepest keel + margin is {required_depth_m:.2} m"
            ),
            here,
            vec![nv("required_depth_m", *required_depth_m), nv("max_depth_m", *max_depth_m)],
        ),
        SupervisorEvent::RunEnded { outcome, .. } => rec(
            "run_ended",
            match outcome {
                MissionOutcome::Completed { .. } => Severity::Info,
                MissionOutcome::Aborted { .. } => Severity::Warning,
            },
            format!("run ended: {}", outcome_text(outcome)),
            here,
            vec![],
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floe_bus::InputSpec;
    use floe_schemas::{
        decode, encode, ImuSample, MpcDiagnostics, ScalarSample, UhiSample, Vec3Sample,
    };

    const DT: f64 = 0.04;

    /// 50 m south of the thesis launch point (N 225, E 50, outside its 10 m acceptance radius)
    /// at 10 m under 5 m of ice, heading east at 1.3 m/s.
    fn truth(tick: u64) -> PlantTruth {
        let t = tick as f64 * DT;
        PlantTruth {
            t_s: t,
            eta: [
                175.0,
                50.0 + 1.3 * t,
                10.0,
                0.0,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ],
            nu: [1.3, 0.0, 0.0, 0.0, 0.0, 0.0],
            nu_dot: [0.0; 6],
            actuators: [20.0, 0.0, 0.0],
            ice_draft_m: 5.0,
            snow_m: 0.1,
            altitude_m: 5.0,
            draft_ahead_m: None,
            current_ned_mps: [0.0; 3],
            ice_drift_ned_mps: [0.0; 3],
            energy_tick_j: 1.0,
            energy_total_j: tick as f64,
            collisions: vec![],
            substeps: vec![],
        }
    }

    /// Every sensor but GPS/USBL sends a value that changes with the tick; radiance 40 ≥ L_min.
    fn frame(tick: u64) -> SensorFrame {
        let t = tick as f64 * DT;
        let x = tick as f64 * 1e-3;
        SensorFrame {
            t_s: t,
            imu: (1..=4)
                .map(|i| ImuSample {
                    t_s: t - DT + i as f64 * DT / 4.0,
                    gyro_radps: [x + i as f64, 0.0, 0.0],
                    accel_mps2: [0.0, x + 10.0 * i as f64, 0.0],
                })
                .collect(),
            depth: Some(ScalarSample {
                t_s: t,
                value: 10.0 + x,
            }),
            heading: Some(ScalarSample {
                t_s: t,
                value: 1.5 + x,
            }),
            dvl: Some(Vec3Sample {
                t_s: t,
                value: [1.3 + x, 0.0, 0.0],
            }),
            uhi: Some(UhiSample {
                t_s: t,
                radiance: 40.0,
                sun_term: 20.0,
                lamp_term: 15.0,
                backscatter: 5.0,
                altitude_m: 5.0 + x,
            }),
            gps: None,
            usbl: None,
            lookahead_draft: None,
        }
    }

    fn estimate(tick: u64) -> StateEstimate {
        let tr = truth(tick);
        StateEstimate {
            t_s: tr.t_s,
            eta: tr.eta,
            nu: tr.nu,
            cov_diag: vec![0.1; 9],
            gyro_bias: None,
            accel_bias: None,
            perfect_state: false,
        }
    }

    fn control(tick: u64) -> ControlOutput {
        ControlOutput {
            t_s: tick as f64 * DT,
            command: [20.0, 0.0, 0.0],
            desired_heading_rad: 1.5,
            desired_pitch_rad: 0.0,
            desired_altitude_m: 5.0,
            desired_depth_m: 10.0,
            desired_speed_mps: 1.3,
            mode: AltitudeMode::Approach,
            active_waypoint: 0,
            cross_track_m: 0.0,
            lookahead_point_ne_m: [225.0, 60.0],
            altitude_conflict: false,
            mpc: None,
            events: vec![],
        }
    }

    fn waypoint_event(t_s: f64, index: f64) -> EventRecord {
        EventRecord {
            t_s,
            kind: WAYPOINT_REACHED.into(),
            severity: Severity::Info,
            message: "waypoint reached".into(),
            position_ned_m: None,
            values: vec![nv("waypoint", index)],
        }
    }

    fn specs() -> Vec<InputSpec> {
        [
            ("plant", "truth"),
            ("sensors", "measurements"),
            ("estimator", "estimate"),
            ("controller", "command"),
        ]
        .iter()
        .map(|(from, topic)| InputSpec {
            from: (*from).into(),
            topic: (*topic).into(),
            delayed: false,
        })
        .collect()
    }

    /// Steps `shell` through `floe_bus::Inputs` with the encoded samples; returns the decoded
    /// status and the envelope flags.
    fn step_bus(
        shell: &mut SupervisorShell,
        tick: u64,
        samples: (&PlantTruth, &SensorFrame, &StateEstimate, &ControlOutput),
    ) -> (MissionStatus, u32) {
        let bytes = [
            encode(samples.0).unwrap(),
            encode(samples.1).unwrap(),
            encode(samples.2).unwrap(),
            encode(samples.3).unwrap(),
        ];
        let payloads: Vec<Option<&[u8]>> = bytes.iter().map(|b| Some(b.as_slice())).collect();
        let specs = specs();
        let outs = shell
            .step(
                tick,
                0,
                &Inputs {
                    specs: &specs,
                    payloads: &payloads,
                },
            )
            .unwrap();
        assert_eq!(outs.len(), 1);
        assert_eq!(outs[0].topic, "mission");
        assert_eq!(outs[0].type_name, "MissionStatus");
        (
            decode(&outs[0].payload, "MissionStatus").unwrap(),
            outs[0].flags,
        )
    }

    /// Thesis config and mission (10 m, UHI case) with the duration shortened to 0.12 s: tick 0
    /// reaches the survey depth (Descent → Survey), tick 1 reports waypoint 0 and a
    /// collision (abort: collision), tick 3 = duration 0.12 s / 0.04 s ends the run (aborted) with
    /// FLAG_END_OF_RUN.
    #[test]
    fn participant_step_maps_phases_waypoints_collisions_and_end_of_run() {
        let cfg = SupervisorConfig::thesis();
        let mut plan = MissionPlan::thesis(10.0);
        plan.duration_s = 0.12;
        let mut shell = SupervisorShell::new(&cfg, &plan).unwrap();

        let (s0, f0) = step_bus(
            &mut shell,
            0,
            (&truth(0), &frame(0), &estimate(0), &control(0)),
        );
        assert_eq!(f0, 0);
        assert_eq!(s0.phase, MissionPhase::Survey);
        assert_eq!(s0.abort_reason, BusAbortReason::None);
        assert!(s0.target_depth_m.is_nan());
        assert!(!s0.end_of_run);
        assert_eq!(s0.events.len(), 1);
        let e = &s0.events[0];
        assert_eq!(
            (e.kind.as_str(), e.severity),
            ("phase_change", Severity::Info)
        );
        assert_eq!(e.message, "phase descent -> survey (survey_depth_reached)");
        assert_eq!(e.position_ned_m, Some([175.0, 50.0, 10.0]));
        // 1000 Wh pack, 1 J propulsion + 15 W · 0.04 s hotel drawn.
        assert!((s0.state_of_charge - (1.0 - 1.6 / 3.6e6)).abs() < 1e-12);

        let mut t1 = truth(1);
        t1.collisions.push(Collision {
            t_s: t1.t_s,
            position_ned_m: [175.0, 52.0, 5.5],
            speed_mps: 1.0,
            impact_angle_rad: std::f64::consts::FRAC_PI_6,
            draft_m: 5.0,
        });
        let mut c1 = control(1);
        c1.events.push(waypoint_event(t1.t_s, 0.0));
        let (s1, f1) = step_bus(&mut shell, 1, (&t1, &frame(1), &estimate(1), &c1));
        assert_eq!(f1, 0);
        assert_eq!(s1.phase, MissionPhase::Abort);
        assert_eq!(s1.abort_reason, BusAbortReason::Collision);
        // Deepest keel 5 m + margin 5 m = 10 m, the depth at the abort is 10 m.
        assert_eq!(s1.target_depth_m, 10.0);
        // Retrace route: the reached waypoint 0, then the launch point.
        assert_eq!(
            s1.return_waypoints_ne_m,
            vec![[225.0, 250.0], [225.0, 50.0]]
        );
        let kinds: Vec<&str> = s1.events.iter().map(|e| e.kind.as_str()).collect();
        assert_eq!(kinds, ["collision", "abort", "phase_change"]);
        let col = &s1.events[0];
        assert_eq!(col.position_ned_m, Some([175.0, 52.0, 5.5]));
        // 1 m/s at 30° from the ice underside: 0.5 m/s along the normal (1e-15: sin rounding).
        assert!((col.values[0].value - 0.5).abs() < 1e-15);
        assert_eq!(s1.events[1].severity, Severity::Error);
        assert!(s1.events[1]
            .message
            .starts_with("abort raised in phase survey: collision at tick 1"));
        assert_eq!(shell.metrics().waypoints_reached[0].index, 0);
        assert_eq!(shell.metrics().collisions, 1);

        let (s2, f2) = step_bus(
            &mut shell,
            2,
            (&truth(2), &frame(2), &estimate(2), &control(2)),
        );
        assert_eq!(
            (s2.phase, f2, s2.end_of_run),
            (MissionPhase::Abort, 0, false)
        );
        let (s3, f3) = step_bus(
            &mut shell,
            3,
            (&truth(3), &frame(3), &estimate(3), &control(3)),
        );
        assert_eq!(f3, FLAG_END_OF_RUN);
        assert!(s3.end_of_run);
        let last = s3.events.last().unwrap();
        assert_eq!(last.kind, "run_ended");
        assert_eq!(
            last.message,
            "run ended: aborted: collision (duration_reached)"
        );
        assert!(matches!(
            shell.outcome(),
            Some(MissionOutcome::Aborted { .. })
        ));
    }

    /// The bus path and `step_samples` (the CLI's shadow copy) give the same status, tick by tick.
    #[test]
    fn step_samples_matches_the_bus_path() {
        let cfg = SupervisorConfig::thesis();
        let plan = MissionPlan::thesis(10.0);
        let mut bus = SupervisorShell::new(&cfg, &plan).unwrap();
        let mut shadow = SupervisorShell::new(&cfg, &plan).unwrap();
        for tick in 0..20 {
            let (tr, fr, es, co) = (truth(tick), frame(tick), estimate(tick), control(tick));
            let (status, flags) = step_bus(&mut bus, tick, (&tr, &fr, &es, &co));
            let step = shadow.step_samples(tick, &tr, &fr, &es, &co).unwrap();
            assert_eq!(encode(&step.status).unwrap(), encode(&status).unwrap());
            assert_eq!(step.flags, flags);
        }
        assert_eq!(bus.metrics(), shadow.metrics());
    }

    #[test]
    fn bad_inputs_are_typed_errors_and_leave_the_shell_unchanged() {
        let mut shell =
            SupervisorShell::new(&SupervisorConfig::thesis(), &MissionPlan::thesis(10.0)).unwrap();
        let mut c = control(0);
        c.events.push(waypoint_event(0.0, 1.5));
        let e = shell
            .step_samples(0, &truth(0), &frame(0), &estimate(0), &c)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "supervisor tick 0: controller event 0 (`waypoint_reached`): waypoint = 1.5; \
             expected a NamedValue `waypoint` holding a 0-based integer index"
        );
        c.events[0].values.clear();
        assert!(matches!(
            shell.step_samples(0, &truth(0), &frame(0), &estimate(0), &c),
            Err(SupervisorShellError::BadWaypointEvent { .. })
        ));
        let mut es = estimate(0);
        es.eta[0] = f64::NAN;
        assert_eq!(
            shell
                .step_samples(0, &truth(0), &frame(0), &es, &control(0))
                .unwrap_err()
                .to_string(),
            "supervisor tick 0: input estimate.position_ned_m[0] = NaN is not finite"
        );
        // Tick 0 is still next.
        shell
            .step_samples(0, &truth(0), &frame(0), &estimate(0), &control(0))
            .unwrap();

        let specs = specs();
        let bytes = encode(&truth(1)).unwrap();
        let payloads = [Some(bytes.as_slice()), None, None, None];
        let e = shell
            .step(
                1,
                0,
                &Inputs {
                    specs: &specs,
                    payloads: &payloads,
                },
            )
            .unwrap_err();
        assert_eq!(e.to_string(), "input `sensors/measurements` is missing");
    }

    /// The sensor arrivals: one value list per sensor that sent a sample; the IMU's last sample.
    #[test]
    fn arrivals_and_summaries() {
        let f = frame(2);
        let x = 2.0 * 1e-3;
        let a = sensor_arrivals(&f);
        assert_eq!(a.gyro, Some(vec![x + 4.0, 0.0, 0.0]));
        assert_eq!(a.accelerometer, Some(vec![0.0, x + 40.0, 0.0]));
        assert_eq!(a.pressure, Some(vec![10.0 + x]));
        assert_eq!(a.dvl, Some(vec![1.3 + x, 0.0, 0.0]));
        assert_eq!(a.uhi, Some(vec![40.0, 5.0 + x]));
        assert_eq!((a.gps.clone(), a.usbl.clone()), (None, None));
        let empty = SensorFrame {
            imu: vec![],
            ..f.clone()
        };
        assert_eq!(sensor_arrivals(&empty).gyro, None);

        // Speed through the water: heading east at 1.3 m/s with a 0.3 m/s current from behind
        // (eastward) leaves 1.0 m/s (1e-12: rotation rounding).
        let mut t = truth(0);
        t.current_ned_mps = [0.0, 0.3, 0.0];
        let s = truth_summary(&t);
        assert!((s.speed_mps - 1.0).abs() < 1e-12);
        t.ice_draft_m = 0.0;
        assert_eq!(truth_summary(&t).altitude_m, None);

        let mut nan_uhi = f;
        nan_uhi.uhi.as_mut().unwrap().altitude_m = f64::NAN;
        assert_eq!(estimate_summary(&estimate(0), &nan_uhi).altitude_m, None);
    }

    /// Mode: depth hold → Depth; an MPC solve makes it MpcAltitude until a fallback or depth hold.
    #[test]
    fn controller_mode_follows_the_last_mpc_solve() {
        let diag = |status| MpcDiagnostics {
            status,
            iterations: 3,
            sqp_passes: 1,
            first_move_q_radps: 0.0,
            inputs: [1.3, 5.0, 0.0, 5.0],
            predicted_altitude_m: vec![],
            predicted_pitch_rad: vec![],
            fallbacks_total: 0,
        };
        let with = |mode, mpc| ControlOutput {
            mode,
            mpc,
            ..control(0)
        };
        let sequence = [
            (with(AltitudeMode::DepthHold, None), ControllerMode::Depth),
            (
                with(AltitudeMode::Approach, None),
                ControllerMode::UhiAltitude,
            ),
            (
                with(AltitudeMode::Approach, Some(diag(MpcStatus::Solved))),
                ControllerMode::MpcAltitude,
            ),
            (
                with(AltitudeMode::Retreat, None),
                ControllerMode::MpcAltitude,
            ),
            (
                with(AltitudeMode::Retreat, Some(diag(MpcStatus::Infeasible))),
                ControllerMode::UhiAltitude,
            ),
            (
                with(AltitudeMode::Retreat, None),
                ControllerMode::UhiAltitude,
            ),
            (
                with(AltitudeMode::HeldAtMinimum, Some(diag(MpcStatus::Solved))),
                ControllerMode::MpcAltitude,
            ),
            (with(AltitudeMode::DepthHold, None), ControllerMode::Depth),
            (
                with(AltitudeMode::Approach, None),
                ControllerMode::UhiAltitude,
            ),
        ];
        let mut memory = None;
        for (i, (c, expected)) in sequence.iter().enumerate() {
            memory = next_mpc_memory(memory, c);
            assert_eq!(
                controller_summary(0, c, memory).unwrap().mode,
                *expected,
                "row {i}"
            );
        }
    }

    #[test]
    fn abort_reasons_map_to_the_schema() {
        let topside = AbortReason::Topside {
            tick: 3,
            detail: "operator".into(),
        };
        assert_eq!(
            bus_abort_reason(Some(&topside)),
            BusAbortReason::HardwareFailure
        );
        let loc = AbortReason::LossOfContact {
            tick: 3,
            participant: "estimator".into(),
            silence_s: 2.0,
        };
        assert_eq!(bus_abort_reason(Some(&loc)), BusAbortReason::LossOfContact);
        let conflict = AbortReason::RadianceAltitudeConflict {
            tick: 9,
            since_tick: 1,
            duration_s: 61.0,
            limit_s: 60.0,
        };
        assert_eq!(
            bus_abort_reason(Some(&conflict)),
            BusAbortReason::RadianceConflict
        );
        assert_eq!(bus_abort_reason(None), BusAbortReason::None);

        // An injected topside abort reaches the bus at the next tick.
        let mut shell =
            SupervisorShell::new(&SupervisorConfig::thesis(), &MissionPlan::thesis(10.0)).unwrap();
        shell
            .abort_external(ExternalAbort::Topside {
                tick: 0,
                detail: "operator".into(),
            })
            .unwrap();
        let s = shell
            .step_samples(0, &truth(0), &frame(0), &estimate(0), &control(0))
            .unwrap()
            .status;
        assert_eq!(
            (s.phase, s.abort_reason),
            (MissionPhase::Abort, BusAbortReason::HardwareFailure)
        );
        assert!(
            s.events[0]
                .message
                .contains("topside abort at tick 0: operator"),
            "{}",
            s.events[0].message
        );
    }
}
