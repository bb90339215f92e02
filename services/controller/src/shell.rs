//! The controller's bus shell: decodes the estimate, the UHI and look-ahead samples of tick k
//! and the supervisor's mission command of tick k−1, steps the core, and publishes the
//! actuator command with its references, mode and MPC diagnostics. The only file of this crate
//! that knows the bus.
//!
//! Roster inputs (in this order): `[0]` estimator/estimate (StateEstimate), `[1]`
//! sensors/measurements (SensorFrame), `[2]` supervisor/mission (MissionStatus, delayed edge).
//! Output: `command` (ControlOutput) every tick.

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_schemas::{
    AltitudeMode, ControlOutput, EventRecord, MissionPhase as BusPhase, MissionStatus, NamedValue,
    SensorFrame, Severity,
};

use crate::controller::{
    ControllerEvent, ControllerInputs, ControllerOutputs, LookAheadSample, MissionCommand,
    MissionPhase, StateEstimate, UhiSample,
};
use crate::mpc::MpcStatus;
use crate::uhi_law::UhiMode;
use crate::{Controller, ControllerConfig, ControllerError, ControllerInitial};

/// The controller as a lockstep participant.
pub struct ControllerShell {
    core: Controller,
    /// Distance ahead of the look-ahead ice sensor \[m\] (from the sensor configuration).
    lookahead_distance_m: f64,
    /// The last mission command (held between supervisor samples).
    mission: MissionCommand,
}

impl ControllerShell {
    pub fn new(
        cfg: &ControllerConfig,
        initial: &ControllerInitial,
        lookahead_distance_m: f64,
    ) -> Result<Self, ControllerError> {
        Ok(ControllerShell {
            core: Controller::new(cfg, initial)?,
            lookahead_distance_m,
            mission: MissionCommand::survey(),
        })
    }
}

/// Maps the supervisor's mission status to the controller's command.
pub fn mission_command(m: &MissionStatus) -> MissionCommand {
    let phase = match m.phase {
        BusPhase::Descent => MissionPhase::Descent,
        BusPhase::Survey | BusPhase::Completed => MissionPhase::Survey,
        BusPhase::Return => MissionPhase::Return,
        BusPhase::Abort => MissionPhase::Abort,
    };
    MissionCommand {
        phase,
        target_depth_m: m.target_depth_m.is_finite().then_some(m.target_depth_m),
        return_waypoints_ne_m: m.return_waypoints_ne_m.clone(),
    }
}

fn event(
    t_s: f64,
    kind: &str,
    severity: Severity,
    message: String,
    pos: Option<[f64; 3]>,
    values: Vec<(&str, f64)>,
) -> EventRecord {
    EventRecord {
        t_s,
        kind: kind.into(),
        severity,
        message,
        position_ned_m: pos,
        values: values
            .into_iter()
            .map(|(n, v)| NamedValue {
                name: n.into(),
                value: v,
            })
            .collect(),
    }
}

/// Maps the core's outputs to the bus sample.
pub fn control_sample(o: &ControllerOutputs) -> ControlOutput {
    let mode = match o.uhi_mode {
        Some(UhiMode::Approach) => AltitudeMode::Approach,
        Some(UhiMode::Retreat) => AltitudeMode::Retreat,
        Some(UhiMode::HeldAtMinimum) => AltitudeMode::HeldAtMinimum,
        None => AltitudeMode::DepthHold,
    };
    let mpc = (o.mpc.engaged && o.mpc.solved_this_tick).then(|| floe_schemas::MpcDiagnostics {
        status: match o.mpc.last_status {
            Some(MpcStatus::Solved) | Some(MpcStatus::AlmostSolved) | None => {
                floe_schemas::MpcStatus::Solved
            }
            Some(MpcStatus::Infeasible) => floe_schemas::MpcStatus::Infeasible,
            Some(MpcStatus::IterationLimit) => floe_schemas::MpcStatus::BudgetExceeded,
            #[allow(unreachable_patterns)]
            Some(_) => floe_schemas::MpcStatus::Failed,
        },
        iterations: o.mpc.solver_iterations,
        sqp_passes: o.mpc.sqp_iterations,
        first_move_q_radps: o.mpc.first_move_rad_s,
        inputs: [0.0; 4],
        predicted_altitude_m: o.mpc.predicted.iter().map(|p| p.altitude_m).collect(),
        predicted_pitch_rad: o.mpc.predicted.iter().map(|p| p.theta_rad).collect(),
        fallbacks_total: o.mpc.fallback_count,
    });
    let events = o
        .events
        .iter()
        .map(|e| match e {
            ControllerEvent::WaypointReached {
                index,
                estimated_ne_m,
                route,
                ..
            } => event(
                o.t_s,
                "waypoint_reached",
                Severity::Info,
                format!(
                    "{route:?} waypoint {} reached (estimated position)",
                    index + 1
                ),
                None,
                vec![
                    ("waypoint", *index as f64),
                    ("north_m", estimated_ne_m[0]),
                    ("east_m", estimated_ne_m[1]),
                ],
            ),
            ControllerEvent::UhiModeChanged { from, to, .. } => event(
                o.t_s,
                "mode_change",
                Severity::Info,
                format!("UHI law mode {from:?} → {to:?}"),
                None,
                vec![],
            ),
            ControllerEvent::LowRadianceIntervalClosed(i) => event(
                o.t_s,
                "low_radiance",
                Severity::Warning,
                format!(
                    "radiance below L_min from {:.2} s to {:.2} s (min {:.1})",
                    i.start_t_s, i.end_t_s, i.min_radiance
                ),
                None,
                vec![
                    ("start_s", i.start_t_s),
                    ("end_s", i.end_t_s),
                    ("min_radiance", i.min_radiance),
                    ("start_north_m", i.start_ne_m[0]),
                    ("start_east_m", i.start_ne_m[1]),
                    ("end_north_m", i.end_ne_m[0]),
                    ("end_east_m", i.end_ne_m[1]),
                ],
            ),
            ControllerEvent::MpcFallback { status, .. } => event(
                o.t_s,
                "mpc_fallback",
                Severity::Warning,
                format!("MPC {status:?}: PID altitude loop used for this step"),
                None,
                vec![],
            ),
            ControllerEvent::PhaseChanged { from, to, .. } => event(
                o.t_s,
                "controller_phase",
                Severity::Info,
                format!("controller phase {from:?} → {to:?}"),
                None,
                vec![],
            ),
        })
        .collect();
    ControlOutput {
        t_s: o.t_s,
        command: [
            o.actuator.shaft_rev_s,
            o.actuator.delta_s_rad,
            o.actuator.delta_r_rad,
        ],
        desired_heading_rad: o.references.heading_rad,
        desired_pitch_rad: o.references.pitch_rad,
        desired_altitude_m: o.references.altitude_m.unwrap_or(f64::NAN),
        desired_depth_m: o.references.depth_m.unwrap_or(f64::NAN),
        desired_speed_mps: o.references.speed_mps,
        mode,
        active_waypoint: o.los.active_index as u32,
        cross_track_m: o.los.cross_track_m,
        lookahead_point_ne_m: o.los.look_ahead_ne_m,
        altitude_conflict: o.uhi_conflict,
        mpc,
        events,
    }
}

impl ControllerShell {
    /// Steps the core from decoded samples.
    pub fn step_samples(
        &mut self,
        tick: u64,
        estimate: &floe_schemas::StateEstimate,
        frame: &SensorFrame,
        mission: Option<&MissionStatus>,
    ) -> Result<ControlOutput, ControllerError> {
        if let Some(m) = mission {
            self.mission = mission_command(m);
        }
        let uhi = frame.uhi.as_ref().map(|u| UhiSample {
            radiance: u.radiance,
            altitude_m: u.altitude_m,
        });
        let ice_draft_m = frame.uhi.as_ref().map(|u| estimate.eta[2] - u.altitude_m);
        let inputs = ControllerInputs {
            estimate: StateEstimate {
                t_s: estimate.t_s,
                eta: estimate.eta,
                nu: estimate.nu,
            },
            uhi,
            ice_draft_m,
            look_ahead: frame.lookahead_draft.as_ref().map(|l| LookAheadSample {
                distance_m: self.lookahead_distance_m,
                draft_m: l.value,
            }),
            command: self.mission.clone(),
        };
        let out = self.core.step(tick, &inputs)?;
        let mut sample = control_sample(&out);
        if let Some(m) = &mut sample.mpc {
            m.inputs = [
                estimate.nu[0],
                out.altitude_estimate_m.unwrap_or(f64::NAN),
                estimate.eta[4],
                out.references.altitude_m.unwrap_or(f64::NAN),
            ];
        }
        Ok(sample)
    }
}

impl Participant for ControllerShell {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let estimate: floe_schemas::StateEstimate = inputs.require(0)?;
        let frame: SensorFrame = inputs.require(1)?;
        let mission: Option<MissionStatus> = inputs.get(2)?;
        let sample = self
            .step_samples(tick, &estimate, &frame, mission.as_ref())
            .map_err(|e| StepError::Core(e.to_string()))?;
        Ok(vec![Output::of("command", &sample, 0)?])
    }
}
