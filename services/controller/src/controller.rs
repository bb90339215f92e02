//! The controller core: guidance, altitude law, MPC and autopilots composed into one step.
//!
//! Runs every tick (Δt = 0.04 s). Inputs ([`ControllerInputs`]): the state estimate (η, ν), the
//! latest UHI sample, the ice-draft estimate, an optional look-ahead draft sample, and the mission
//! command of the supervisor. Outputs ([`ControllerOutputs`]): the actuator command
//! [n (rev/s), δ_s, δ_r (rad)], the references, the LOS state, the UHI-law mode, events and the
//! MPC diagnostics. The outputs are a pure function of the configuration, the initial conditions
//! and the sequence of inputs.
//!
//! Order of one step:
//! 1. check every input is finite;
//! 2. guidance: LOS on the active route (survey route in Descent/Survey; the return route in
//!    Return/Abort, or a heading hold when that route is empty) → ψ_d; waypoint events;
//! 3. speed autopilot (U → n) and heading autopilot (ψ − ψ_d, r → δ_r);
//! 4. altitude information: draft t (input, else depth − UHI altitude, else the last known one);
//!    â = UHI altitude when a sample arrived, else depth − t;
//! 5. UHI law (eq. 3.10) on each UHI sample: a_d, mode, conflict flag, low-radiance intervals;
//! 6. vertical target for the phase: Survey → the configured source (UHI law, depth, fixed
//!    altitude); Descent/Return → the commanded target depth if any, else as Survey; Abort → the
//!    commanded target depth, else the depth held when the abort began. Before any altitude
//!    information exists, altitude targets fall back to holding the initial depth;
//! 7. desired pitch θ_d: in Survey with `pitch_controller = mpc | preview_mpc`, the MPC solves on
//!    ticks with `tick mod (T/Δt) = 0`; θ_d(k) = θ_d(k−1) + q*_0·Δt on the solve tick and the ticks
//!    up to the next solve (the thesis' kinematic integration of q), clamped to ±θ_lim. The MPC
//!    starts from the measured θ (`theta_d_mode = integrate`, thesis; `reanchor` also resets θ_d
//!    to the measured θ at each solve) or from θ_d itself (`reference_state`). A failed solve, and
//!    any tick where the MPC is not engaged (other phases; before its first solve tick), uses the
//!    altitude/depth PI of eq. 2.42, its integrator preloaded at each MPC → PI switch so θ_d is
//!    continuous (bumpless transfer); the MPC resumes from the current θ_d;
//! 8. pitch autopilot (θ − θ_d, q → δ_s).

use serde::{Deserialize, Serialize};

use crate::autopilot::{HeadingAutopilot, PitchAutopilot, SpeedAutopilot, VerticalAutopilot};
use crate::config::{AltitudeSource, ControllerConfig, PitchController, ThetaDMode};
use crate::error::{check_finite, ControllerError};
use crate::los::{Los, LosOutput};
use crate::mpc::{AltitudeMpc, MpcPoint, MpcProblem, MpcStatus};
use crate::preview::DraftPreview;
use crate::uhi_law::{
    desired_altitude, min_altitude, LowRadianceInterval, LowRadianceTracker, UhiLawOutput, UhiMode,
};
use crate::wrap_pi;

/// The navigation state estimate (or the truth, when the lead runs "perfect" mode).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateEstimate {
    /// Time stamp of the estimate \[s\].
    pub t_s: f64,
    /// η = [N, E, D (m), φ, θ, ψ (rad)], NED, ZYX Euler angles.
    pub eta: [f64; 6],
    /// ν = [u, v, w (m/s), p, q, r (rad/s)], body frame.
    pub nu: [f64; 6],
}

/// One UHI sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UhiSample {
    /// Radiance L [W m⁻² sr⁻¹ nm⁻¹].
    pub radiance: f64,
    /// Altitude to the ice measured by the UHI \[m\].
    pub altitude_m: f64,
}

/// One look-ahead ice-draft sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LookAheadSample {
    /// Horizontal distance ahead of the vehicle where the draft was measured \[m\] (> 0).
    pub distance_m: f64,
    /// Ice draft there \[m\].
    pub draft_m: f64,
}

/// Mission phase set by the supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionPhase {
    /// Going down to the working depth/altitude.
    Descent,
    /// Following the survey route with the configured vertical law.
    Survey,
    /// Going home along the return route.
    Return,
    /// Emergency: go to the target depth (away from the ice).
    Abort,
}

/// The supervisor's command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionCommand {
    /// Phase.
    pub phase: MissionPhase,
    /// Target depth \[m\] for Descent/Return/Abort (ignored in Survey).
    pub target_depth_m: Option<f64>,
    /// Return route [N, E] m for Return/Abort (empty: hold the heading).
    pub return_waypoints_ne_m: Vec<[f64; 2]>,
}

impl MissionCommand {
    /// The survey phase with no return data.
    pub fn survey() -> Self {
        Self {
            phase: MissionPhase::Survey,
            target_depth_m: None,
            return_waypoints_ne_m: Vec::new(),
        }
    }
}

/// Everything the controller reads at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerInputs {
    /// State estimate.
    pub estimate: StateEstimate,
    /// The UHI sample of this tick, if any.
    pub uhi: Option<UhiSample>,
    /// Ice draft estimate t = depth − UHI altitude \[m\], if known.
    pub ice_draft_m: Option<f64>,
    /// Look-ahead draft sample of this tick, if any.
    pub look_ahead: Option<LookAheadSample>,
    /// Mission command.
    pub command: MissionCommand,
}

/// Initial conditions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerInitial {
    /// Start of the first LOS segment [N, E] m (section 3.1: [225, 50]).
    pub start_ne_m: [f64; 2],
    /// Depth held until altitude information exists \[m\] (10 m or 15 m, section 3.1).
    pub depth_m: f64,
    /// Shaft speed the speed integrator is preloaded to [rev/s] (bumpless start at U = U_d).
    pub shaft_rev_s: f64,
    /// Initial desired pitch θ_d \[rad\] (normally the initial pitch).
    pub pitch_rad: f64,
}

/// The actuator command ξ = [n, δ_s, δ_r] (eq. 2.39).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ActuatorCommand {
    /// Shaft speed n [rev/s].
    pub shaft_rev_s: f64,
    /// Stern-fin angle δ_s \[rad\].
    pub delta_s_rad: f64,
    /// Rudder angle δ_r \[rad\].
    pub delta_r_rad: f64,
}

/// The kind of vertical target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VerticalTarget {
    /// Altitude below the ice.
    Altitude,
    /// Depth.
    Depth,
}

/// Which law produced θ_d this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PitchRefSource {
    /// The altitude/depth PI (eq. 2.42).
    Pid,
    /// The integrated MPC pitch rate.
    Mpc,
    /// The PI, because the last MPC solve failed.
    MpcFallback,
}

/// The references of this tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct References {
    /// Desired speed U_d [m/s].
    pub speed_mps: f64,
    /// Desired course χ_d \[rad\].
    pub course_rad: f64,
    /// Desired heading ψ_d \[rad\].
    pub heading_rad: f64,
    /// Desired pitch θ_d \[rad\].
    pub pitch_rad: f64,
    /// Kind of vertical target.
    pub vertical_target: VerticalTarget,
    /// Desired altitude a_d \[m\] (altitude targets).
    pub altitude_m: Option<f64>,
    /// Desired depth \[m\]: the target for depth targets, draft + a_d for altitude targets when the
    /// draft is known.
    pub depth_m: Option<f64>,
}

/// The active route.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RouteKind {
    /// The survey route (config).
    Survey,
    /// The return route (mission command).
    Return,
    /// No route: heading held.
    HeadingHold,
}

/// Guidance state of this tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LosState {
    /// Active route.
    pub route: RouteKind,
    /// 0-based index of the waypoint steered to (= route length once complete).
    pub active_index: usize,
    /// Cross-track error \[m\] (positive to starboard of the path).
    pub cross_track_m: f64,
    /// Look-ahead point [N, E] m.
    pub look_ahead_ne_m: [f64; 2],
    /// Crab angle β used \[rad\].
    pub crab_rad: f64,
    /// The route's last waypoint has been reached.
    pub complete: bool,
}

/// Non-fatal saturations this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Saturation {
    /// Shaft-speed command at a limit.
    pub shaft: bool,
    /// Stern fin at ±limit.
    pub stern: bool,
    /// Rudder at ±limit.
    pub rudder: bool,
    /// θ_d at its limit.
    pub pitch_ref: bool,
}

/// An event of this tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerEvent {
    /// A waypoint was reached (estimated position within R_acc).
    WaypointReached {
        /// Route.
        route: RouteKind,
        /// 0-based waypoint index in that route.
        index: usize,
        /// Tick.
        tick: u64,
        /// Estimated position [N, E] m when reached.
        estimated_ne_m: [f64; 2],
    },
    /// The UHI-law mode changed (the first sample reports `from: None`).
    UhiModeChanged {
        /// Tick.
        tick: u64,
        /// Previous mode.
        from: Option<UhiMode>,
        /// New mode.
        to: UhiMode,
    },
    /// A low-radiance interval closed.
    LowRadianceIntervalClosed(LowRadianceInterval),
    /// An MPC solve failed; the PI altitude loop is used until the next solve.
    MpcFallback {
        /// Tick.
        tick: u64,
        /// Why.
        status: MpcStatus,
    },
    /// The mission phase changed.
    PhaseChanged {
        /// Tick.
        tick: u64,
        /// Previous phase.
        from: MissionPhase,
        /// New phase.
        to: MissionPhase,
    },
}

/// MPC diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MpcDiagnostics {
    /// The MPC is configured and the phase uses it.
    pub engaged: bool,
    /// A solve ran this tick.
    pub solved_this_tick: bool,
    /// Status of the last solve (None before the first).
    pub last_status: Option<MpcStatus>,
    /// SQP iterations of this tick's solve (0 when none ran).
    pub sqp_iterations: u32,
    /// Clarabel iterations of this tick's solve (0 when none ran, or when the MPC's direct path
    /// answered every QP).
    pub solver_iterations: u32,
    /// First move q*_0 of the last successful solve, integrated into θ_d [rad/s].
    pub first_move_rad_s: f64,
    /// Predicted trajectory of this tick's solve (empty on other ticks or on failure).
    pub predicted: Vec<MpcPoint>,
    /// Solves so far.
    pub solve_count: u64,
    /// Failed solves (fallbacks) so far.
    pub fallback_count: u64,
}

/// Everything the controller produces at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    /// Tick.
    pub tick: u64,
    /// Simulation time tick·Δt \[s\].
    pub t_s: f64,
    /// Actuator command (applied by the plant at tick + 1).
    pub actuator: ActuatorCommand,
    /// References.
    pub references: References,
    /// Which law produced θ_d.
    pub pitch_ref_source: PitchRefSource,
    /// Estimated altitude â used \[m\] (None before any altitude information).
    pub altitude_estimate_m: Option<f64>,
    /// Ice draft used \[m\].
    pub ice_draft_m: Option<f64>,
    /// UHI-law evaluation of this tick (None when no UHI sample).
    pub uhi_law: Option<UhiLawOutput>,
    /// Last UHI-law mode (approach / retreat / held at minimum).
    pub uhi_mode: Option<UhiMode>,
    /// The UHI law wants to go below a_min (L ≤ L_min while held at the minimum), last sample.
    pub uhi_conflict: bool,
    /// Guidance state.
    pub los: LosState,
    /// Saturations.
    pub saturation: Saturation,
    /// Events of this tick, in order.
    pub events: Vec<ControllerEvent>,
    /// MPC diagnostics.
    pub mpc: MpcDiagnostics,
}

/// Per-tick gain of the crab-angle low-pass: α = 1 − exp(−Δt/τ), 1 when τ = 0 (unfiltered).
fn crab_alpha(cfg: &ControllerConfig) -> f64 {
    let tau = cfg.los.crab_filter_s;
    if tau > 0.0 {
        1.0 - (-cfg.dt_s / tau).exp()
    } else {
        1.0
    }
}

/// The controller.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControllerConfig,
    mpc_period: u64,
    survey_los: Los,
    return_los: Option<Los>,
    hold_heading_rad: Option<f64>,
    speed: SpeedAutopilot,
    heading: HeadingAutopilot,
    vertical: VerticalAutopilot,
    pitch: PitchAutopilot,
    mpc: Option<AltitudeMpc>,
    preview: DraftPreview,
    phase: Option<MissionPhase>,
    initial_depth_m: f64,
    abort_depth_m: Option<f64>,
    draft_m: Option<f64>,
    desired_altitude_m: Option<f64>,
    uhi_mode: Option<UhiMode>,
    uhi_conflict: bool,
    low_radiance: LowRadianceTracker,
    theta_d_rad: f64,
    last_source: PitchRefSource,
    mpc_engaged_q: Option<f64>,
    heave_estimate_mps: Option<f64>,
    mpc_last_status: Option<MpcStatus>,
    mpc_first_move: f64,
    mpc_solves: u64,
    mpc_fallbacks: u64,
    last_tick: Option<u64>,
}

impl Controller {
    /// Validates the config and builds the controller.
    pub fn new(
        cfg: &ControllerConfig,
        initial: &ControllerInitial,
    ) -> Result<Self, ControllerError> {
        cfg.validate()?;
        for (what, v) in [
            ("initial.start_ne_m[0]", initial.start_ne_m[0]),
            ("initial.start_ne_m[1]", initial.start_ne_m[1]),
            ("initial.depth_m", initial.depth_m),
            ("initial.shaft_rev_s", initial.shaft_rev_s),
            ("initial.pitch_rad", initial.pitch_rad),
        ] {
            check_finite(what, v, 0)?;
        }
        let l = &cfg.los;
        let mpc = match cfg.vertical.pitch_controller {
            PitchController::Pid => None,
            PitchController::Mpc => Some(AltitudeMpc::new(&cfg.mpc, cfg.mpc.horizon_steps)),
            PitchController::PreviewMpc => {
                Some(AltitudeMpc::new(&cfg.mpc, cfg.mpc.preview_horizon_steps))
            }
        };
        Ok(Self {
            mpc_period: cfg.mpc_period_ticks(),
            survey_los: Los::new(
                l.look_ahead_m,
                l.acceptance_radius_m,
                l.crab_compensation,
                l.crab_min_speed_mps,
                crab_alpha(cfg),
                l.waypoints_ne_m.clone(),
                initial.start_ne_m,
            ),
            return_los: None,
            hold_heading_rad: None,
            speed: SpeedAutopilot::new(cfg, initial.shaft_rev_s),
            heading: HeadingAutopilot::new(cfg),
            vertical: VerticalAutopilot::new(cfg),
            pitch: PitchAutopilot::new(cfg),
            mpc,
            preview: DraftPreview::default(),
            phase: None,
            initial_depth_m: initial.depth_m,
            abort_depth_m: None,
            draft_m: None,
            desired_altitude_m: None,
            uhi_mode: None,
            uhi_conflict: false,
            low_radiance: LowRadianceTracker::default(),
            theta_d_rad: initial.pitch_rad,
            last_source: PitchRefSource::Pid,
            mpc_engaged_q: None,
            heave_estimate_mps: None,
            mpc_last_status: None,
            mpc_first_move: 0.0,
            mpc_solves: 0,
            mpc_fallbacks: 0,
            last_tick: None,
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The low-radiance interval still open, if any (to flush at the end of a run).
    pub fn open_low_radiance_interval(&self) -> Option<&LowRadianceInterval> {
        self.low_radiance.open_interval()
    }

    fn check_inputs(tick: u64, i: &ControllerInputs) -> Result<(), ControllerError> {
        check_finite("estimate.t_s", i.estimate.t_s, tick)?;
        const ETA: [&str; 6] = [
            "estimate.eta[0] (N)",
            "estimate.eta[1] (E)",
            "estimate.eta[2] (D)",
            "estimate.eta[3] (phi)",
            "estimate.eta[4] (theta)",
            "estimate.eta[5] (psi)",
        ];
        const NU: [&str; 6] = [
            "estimate.nu[0] (u)",
            "estimate.nu[1] (v)",
            "estimate.nu[2] (w)",
            "estimate.nu[3] (p)",
            "estimate.nu[4] (q)",
            "estimate.nu[5] (r)",
        ];
        for k in 0..6 {
            check_finite(ETA[k], i.estimate.eta[k], tick)?;
            check_finite(NU[k], i.estimate.nu[k], tick)?;
        }
        if let Some(u) = &i.uhi {
            check_finite("uhi.radiance", u.radiance, tick)?;
            check_finite("uhi.altitude_m", u.altitude_m, tick)?;
        }
        if let Some(d) = i.ice_draft_m {
            check_finite("ice_draft_m", d, tick)?;
        }
        if let Some(la) = &i.look_ahead {
            check_finite("look_ahead.distance_m", la.distance_m, tick)?;
            check_finite("look_ahead.draft_m", la.draft_m, tick)?;
            if la.distance_m <= 0.0 {
                return Err(ControllerError::InvalidInput {
                    what: "look_ahead.distance_m".into(),
                    reason: format!("{} m: expected > 0 m", la.distance_m),
                    tick,
                });
            }
        }
        if let Some(d) = i.command.target_depth_m {
            check_finite("command.target_depth_m", d, tick)?;
        }
        for (k, wp) in i.command.return_waypoints_ne_m.iter().enumerate() {
            if wp[0].is_finite() && wp[1].is_finite() {
                // Named only when bad: this runs every tick.
                continue;
            }
            check_finite(
                &format!("command.return_waypoints_ne_m[{k}][0]"),
                wp[0],
                tick,
            )?;
            check_finite(
                &format!("command.return_waypoints_ne_m[{k}][1]"),
                wp[1],
                tick,
            )?;
        }
        Ok(())
    }

    /// One controller tick.
    pub fn step(
        &mut self,
        tick: u64,
        inputs: &ControllerInputs,
    ) -> Result<ControllerOutputs, ControllerError> {
        Self::check_inputs(tick, inputs)?;
        if let Some(last) = self.last_tick {
            if tick <= last {
                return Err(ControllerError::InvalidInput {
                    what: "tick".into(),
                    reason: format!("{tick} after {last}: ticks must increase"),
                    tick,
                });
            }
        }
        self.last_tick = Some(tick);
        let dt = self.cfg.dt_s;
        let est = &inputs.estimate;
        let [n_m, e_m, depth_m, _phi, theta, psi] = est.eta;
        let [u, v, w, _p, q, r] = est.nu;
        let pos = [n_m, e_m];
        let cmd = &inputs.command;
        let mut events = Vec::new();

        // Phase bookkeeping (the first tick sets the phase without an event).
        if self.phase != Some(cmd.phase) {
            if let Some(from) = self.phase {
                events.push(ControllerEvent::PhaseChanged {
                    tick,
                    from,
                    to: cmd.phase,
                });
            }
            if cmd.phase == MissionPhase::Abort {
                self.abort_depth_m = Some(depth_m);
            }
            self.phase = Some(cmd.phase);
        }

        // 2. Guidance.
        let (route, los_out) = self.guidance(cmd, pos, [u, v, w], psi);
        if let Some(out) = &los_out {
            for &index in &out.reached {
                events.push(ControllerEvent::WaypointReached {
                    route,
                    index,
                    tick,
                    estimated_ne_m: pos,
                });
            }
        }
        let (course_d, heading_d, los_state) = match &los_out {
            Some(o) => (
                o.course_rad,
                o.heading_rad,
                LosState {
                    route,
                    active_index: o.active_index,
                    cross_track_m: o.cross_track_m,
                    look_ahead_ne_m: o.look_ahead_ne_m,
                    crab_rad: o.crab_rad,
                    complete: o.complete,
                },
            ),
            None => {
                let h = self.hold_heading_rad.unwrap_or(psi);
                let la = self.cfg.los.look_ahead_m;
                (
                    h,
                    h,
                    LosState {
                        route,
                        active_index: 0,
                        cross_track_m: 0.0,
                        look_ahead_ne_m: [n_m + la * h.cos(), e_m + la * h.sin()],
                        crab_rad: 0.0,
                        complete: false,
                    },
                )
            }
        };

        // 3. Speed and heading.
        let speed = (u * u + v * v + w * w).sqrt();
        let (shaft, shaft_pid) = self.speed.step(speed, dt);
        let rudder = self.heading.step(psi, heading_d, r, dt);

        // 4. Altitude information.
        if let Some(d) = inputs.ice_draft_m {
            self.draft_m = Some(d);
        } else if let Some(s) = &inputs.uhi {
            self.draft_m = Some(depth_m - s.altitude_m);
        }
        let altitude_est = match (&inputs.uhi, self.draft_m) {
            (Some(s), _) => Some(s.altitude_m),
            (None, Some(d)) => Some(depth_m - d),
            (None, None) => None,
        };
        // Along-track odometer and look-ahead store (horizontal speed u·cos θ).
        self.preview.advance(u * theta.cos() * dt);
        if let Some(la) = &inputs.look_ahead {
            self.preview.push(la.distance_m, la.draft_m);
        }

        // Heave part of the depth rate for the offset-free MPC option: δ = v sinφ cosθ + w cosφ cosθ,
        // low-pass filtered (exact first-order discretisation), initialised with the first value.
        if self.cfg.mpc.heave_filter_s > 0.0 {
            let phi = est.eta[3];
            let raw = theta.cos() * (v * phi.sin() + w * phi.cos());
            let alpha = 1.0 - (-dt / self.cfg.mpc.heave_filter_s).exp();
            let h = self.heave_estimate_mps.get_or_insert(raw);
            *h += alpha * (raw - *h);
        }

        // 5. UHI law.
        let mut uhi_out = None;
        if let Some(s) = &inputs.uhi {
            let law = desired_altitude(&self.cfg.uhi_law, s.radiance, s.altitude_m, theta);
            if self.uhi_mode != Some(law.mode) {
                events.push(ControllerEvent::UhiModeChanged {
                    tick,
                    from: self.uhi_mode,
                    to: law.mode,
                });
            }
            self.uhi_mode = Some(law.mode);
            self.uhi_conflict = law.conflict;
            self.desired_altitude_m = Some(law.desired_altitude_m);
            if let Some(iv) = self.low_radiance.update(
                tick,
                dt,
                s.radiance,
                self.cfg.uhi_law.radiance_threshold,
                pos,
            ) {
                events.push(ControllerEvent::LowRadianceIntervalClosed(iv));
            }
            uhi_out = Some(law);
        }

        // 6. Vertical target: (kind, value).
        let (target, target_value) = self.vertical_target(cmd, altitude_est.is_some());
        let survey_like = cmd.phase == MissionPhase::Survey;

        // 7. Desired pitch.
        let measured = match target {
            VerticalTarget::Altitude => altitude_est.unwrap_or(depth_m),
            VerticalTarget::Depth => depth_m,
        };
        let mut mpc_diag = MpcDiagnostics {
            engaged: false,
            solved_this_tick: false,
            last_status: self.mpc_last_status,
            sqp_iterations: 0,
            solver_iterations: 0,
            first_move_rad_s: self.mpc_first_move,
            predicted: Vec::new(),
            solve_count: self.mpc_solves,
            fallback_count: self.mpc_fallbacks,
        };
        let mut source = PitchRefSource::Pid;
        let mpc_in_use = survey_like && self.mpc.is_some();
        if !mpc_in_use {
            self.mpc_engaged_q = None;
        }
        if mpc_in_use {
            mpc_diag.engaged = true;
            if tick.is_multiple_of(self.mpc_period) {
                let sol = self.solve_mpc(inputs, target, target_value);
                self.mpc_solves += 1;
                self.mpc_last_status = Some(sol.status);
                mpc_diag.solved_this_tick = true;
                mpc_diag.last_status = Some(sol.status);
                mpc_diag.sqp_iterations = sol.sqp_iterations;
                mpc_diag.solver_iterations = sol.solver_iterations;
                if sol.status.is_ok() {
                    let q0 = sol.q_rad_s[0];
                    self.mpc_engaged_q = Some(q0);
                    self.mpc_first_move = q0;
                    mpc_diag.first_move_rad_s = q0;
                    mpc_diag.predicted = sol.predicted;
                    if self.cfg.mpc.theta_d_mode == ThetaDMode::Reanchor {
                        self.theta_d_rad = theta;
                    }
                } else {
                    self.mpc_fallbacks += 1;
                    self.mpc_engaged_q = None;
                    events.push(ControllerEvent::MpcFallback {
                        tick,
                        status: sol.status,
                    });
                }
                mpc_diag.solve_count = self.mpc_solves;
                mpc_diag.fallback_count = self.mpc_fallbacks;
            }
            source = match (self.mpc_engaged_q, self.mpc_last_status) {
                (Some(_), _) => PitchRefSource::Mpc,
                (None, Some(s)) if !s.is_ok() => PitchRefSource::MpcFallback,
                _ => PitchRefSource::Pid,
            };
        }
        let pitch_ref_saturated;
        if let (PitchRefSource::Mpc, Some(qh)) = (source, self.mpc_engaged_q) {
            let lim = self.cfg.mpc.theta_limit_rad;
            let raw = self.theta_d_rad + qh * dt;
            self.theta_d_rad = raw.clamp(-lim, lim);
            pitch_ref_saturated = raw.abs() > lim;
        } else {
            if self.last_source == PitchRefSource::Mpc {
                self.vertical
                    .preload(self.theta_d_rad, measured, target_value);
            }
            let out = self.vertical.step(measured, target_value, dt);
            self.theta_d_rad = out.value;
            pitch_ref_saturated = out.saturated;
        }
        self.last_source = source;

        // 8. Pitch autopilot.
        let stern = self.pitch.step(theta, self.theta_d_rad, q, dt);

        let (alt_ref, depth_ref) = match target {
            VerticalTarget::Altitude => {
                (Some(target_value), self.draft_m.map(|d| d + target_value))
            }
            VerticalTarget::Depth => (None, Some(target_value)),
        };
        let outputs = ControllerOutputs {
            tick,
            t_s: tick as f64 * dt,
            actuator: ActuatorCommand {
                shaft_rev_s: shaft,
                delta_s_rad: stern.value,
                delta_r_rad: rudder.value,
            },
            references: References {
                speed_mps: self.speed.desired_speed_mps(),
                course_rad: course_d,
                heading_rad: heading_d,
                pitch_rad: self.theta_d_rad,
                vertical_target: target,
                altitude_m: alt_ref,
                depth_m: depth_ref,
            },
            pitch_ref_source: source,
            altitude_estimate_m: altitude_est,
            ice_draft_m: self.draft_m,
            uhi_law: uhi_out,
            uhi_mode: self.uhi_mode,
            uhi_conflict: self.uhi_conflict,
            los: los_state,
            saturation: Saturation {
                shaft: shaft_pid.saturated,
                stern: stern.saturated,
                rudder: rudder.saturated,
                pitch_ref: pitch_ref_saturated,
            },
            events,
            mpc: mpc_diag,
        };
        for (what, v) in [
            ("output actuator.shaft_rev_s", outputs.actuator.shaft_rev_s),
            ("output actuator.delta_s_rad", outputs.actuator.delta_s_rad),
            ("output actuator.delta_r_rad", outputs.actuator.delta_r_rad),
            ("output references.pitch_rad", outputs.references.pitch_rad),
        ] {
            check_finite(what, v, tick)?;
        }
        Ok(outputs)
    }

    /// Guidance for the phase. Returns the route kind and the LOS output (None for a heading hold).
    fn guidance(
        &mut self,
        cmd: &MissionCommand,
        pos: [f64; 2],
        v_body: [f64; 3],
        psi: f64,
    ) -> (RouteKind, Option<LosOutput>) {
        match cmd.phase {
            MissionPhase::Descent | MissionPhase::Survey => {
                self.hold_heading_rad = None;
                (RouteKind::Survey, Some(self.survey_los.step(pos, v_body)))
            }
            MissionPhase::Return | MissionPhase::Abort => {
                if cmd.return_waypoints_ne_m.is_empty() {
                    self.return_los = None;
                    self.hold_heading_rad.get_or_insert(wrap_pi(psi));
                    (RouteKind::HeadingHold, None)
                } else {
                    self.hold_heading_rad = None;
                    let same = self
                        .return_los
                        .as_ref()
                        .is_some_and(|l| l.route() == cmd.return_waypoints_ne_m.as_slice());
                    if !same {
                        let l = &self.cfg.los;
                        self.return_los = Some(Los::new(
                            l.look_ahead_m,
                            l.acceptance_radius_m,
                            l.crab_compensation,
                            l.crab_min_speed_mps,
                            crab_alpha(&self.cfg),
                            cmd.return_waypoints_ne_m.clone(),
                            pos,
                        ));
                    }
                    let los = self.return_los.as_mut().expect("set above");
                    (RouteKind::Return, Some(los.step(pos, v_body)))
                }
            }
        }
    }

    /// The vertical target (kind, value in m) for the current phase.
    fn vertical_target(&self, cmd: &MissionCommand, have_altitude: bool) -> (VerticalTarget, f64) {
        let survey = || -> (VerticalTarget, f64) {
            match self.cfg.vertical.altitude_source {
                AltitudeSource::Depth => (VerticalTarget::Depth, self.cfg.vertical.desired_depth_m),
                AltitudeSource::Uhi => match (have_altitude, self.desired_altitude_m) {
                    (true, Some(a)) => (VerticalTarget::Altitude, a),
                    _ => (VerticalTarget::Depth, self.initial_depth_m),
                },
                AltitudeSource::FixedAltitude => {
                    if have_altitude {
                        (VerticalTarget::Altitude, self.cfg.vertical.fixed_altitude_m)
                    } else {
                        (VerticalTarget::Depth, self.initial_depth_m)
                    }
                }
            }
        };
        match cmd.phase {
            MissionPhase::Survey => survey(),
            MissionPhase::Descent | MissionPhase::Return => match cmd.target_depth_m {
                Some(z) => (VerticalTarget::Depth, z),
                None => survey(),
            },
            MissionPhase::Abort => (
                VerticalTarget::Depth,
                cmd.target_depth_m
                    .or(self.abort_depth_m)
                    .unwrap_or(self.initial_depth_m),
            ),
        }
    }

    /// Builds and solves the MPC problem for this tick.
    fn solve_mpc(
        &mut self,
        inputs: &ControllerInputs,
        target: VerticalTarget,
        target_value: f64,
    ) -> crate::mpc::MpcSolution {
        let cfg = &self.cfg.mpc;
        let est = &inputs.estimate;
        let theta0 = match cfg.theta_d_mode {
            ThetaDMode::ReferenceState => self.theta_d_rad,
            ThetaDMode::Integrate | ThetaDMode::Reanchor => est.eta[4],
        };
        let u = est.nu[0];
        let heave = self.heave_estimate_mps.unwrap_or(0.0);
        let mpc = self.mpc.as_mut().expect("solve_mpc only with an MPC");
        let n = mpc.horizon();
        let draft_now = self.draft_m;
        let preview = self.cfg.vertical.pitch_controller == PitchController::PreviewMpc
            && self.preview.has_samples();
        // Draft over the horizon, k = 0..N: held, or previewed at the along-track distance
        // u·cos θ·kT (measured θ).
        let draft: Vec<f64> = (0..=n)
            .map(|k| match draft_now {
                Some(t0) if preview => self
                    .preview
                    .draft_at(u * est.eta[4].cos() * k as f64 * cfg.dt_s, t0),
                Some(t0) => t0,
                None => 0.0,
            })
            .collect();
        let depth_ref: Vec<f64> = (1..=n)
            .map(|k| match target {
                VerticalTarget::Altitude => draft[k] + target_value,
                VerticalTarget::Depth => target_value,
            })
            .collect();
        let floor = min_altitude(&self.cfg.uhi_law, est.eta[4]);
        let lower: Vec<f64> = (1..=n)
            .map(|k| {
                if cfg.altitude_floor && draft_now.is_some() {
                    cfg.depth_min_m.max(draft[k] + floor)
                } else {
                    cfg.depth_min_m
                }
            })
            .collect();
        let upper = vec![cfg.depth_max_m; n];
        mpc.solve(&MpcProblem {
            theta0_rad: theta0,
            depth0_m: est.eta[2],
            surge_mps: u,
            heave_mps: heave,
            depth_ref_m: &depth_ref,
            depth_lower_m: &lower,
            depth_upper_m: &upper,
            draft_m: &draft,
        })
    }
}
