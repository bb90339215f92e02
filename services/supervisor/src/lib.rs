//! floe-supervisor — the mission supervisor of the REMUS 100 under sea ice (pure core).
//!
//! The supervisor runs last in every tick (plant → sensors → estimator → controller → supervisor).
//! It owns the mission phases (Descent → Survey → Return → Completed, or Abort), decides aborts
//! (collision, hardware failure, low battery, L_min / a_des^min conflict, and external causes the
//! lead injects), commands the abort manoeuvre under ice (below the deepest keel seen, back along
//! the track), keeps the log of low-radiance intervals for the user, and the metrics of the run.
//!
//! Thesis references (T. E. Lone, "Navigation techniques for underwater vehicles in polar
//! regions", NTNU 2020): 2.1.3 "Temporal constraints and emergency strategies under ice" (the
//! vehicle cannot surface; return to the hole; battery margin in the cold; topside and vehicle may
//! both abort; retrace or shortest route), 3.3 (the UHI algorithm must include abort strategies for
//! loss of contact, collision, hardware failure and low battery, and log low radiance), 3.3.4 and
//! eq. 3.10 (L_min, a_des^min), 4.4.3 (abort when L_min asks to go closer than a_des^min for a
//! longer time), 4.5 (contingency handling: abort and return home), 5.2 (risk management and
//! emergency strategies as further work).
//!
//! Inputs ([`SupervisorInputs`]): truth summary, estimate, sensor arrivals, UHI radiance,
//! controller summary. Outputs ([`SupervisorOutputs`]): the [`MissionCommand`] for the controller
//! at the next tick, this tick's [`SupervisorEvent`]s, `end_of_run` and the [`MissionOutcome`].
//! [`Supervisor::metrics`] returns the run report ([`MissionMetrics`]).
//!
//! Architecture invariant: this crate (the core, everything but `shell`) knows nothing about the
//! bus; no I/O, no clock, no randomness. Time is tick·Δt. Everything is deterministic. The
//! `shell` module (feature `shell`) maps the bus samples to and from the core.
//!
//! Modules, in the order a step runs: [`battery`] (energy balance), [`radiance_log`],
//! [`health`] (sensor watchdog), [`aborts`] (causes and manoeuvre), [`phases`] (state machine),
//! [`mission`] (routes home), [`metrics`].

pub mod aborts;
pub mod battery;
pub mod config;
pub mod error;
pub mod health;
pub mod io;
pub mod metrics;
pub mod mission;
pub mod phases;
pub mod radiance_log;
#[cfg(feature = "shell")]
pub mod shell;

pub use aborts::{abort_target_depth_m, AbortReason, AbortRecord, ExternalAbort};
pub use battery::{BatteryState, J_PER_WH};
pub use config::{
    AbortConfig, BatteryConfig, MissionPlan, PhaseConfig, RadianceConfig, ReturnRoute,
    SensorHealthConfig, SensorWatch, SupervisorConfig,
};
pub use error::{ConfigError, SupervisorError};
pub use health::{SensorFailure, SensorId};
pub use io::{
    CollisionEvent, ControllerMode, ControllerSummary, EstimateSummary, MissionCommand,
    SensorArrivals, SupervisorEvent, SupervisorInputs, SupervisorOutputs, TruthSummary,
};
pub use metrics::{MissionMetrics, ModeTimes, PhaseTimes, WaypointRecord};
pub use phases::{EndCause, MissionOutcome, Phase, PhaseCause};
pub use radiance_log::{IntervalEnd, LowRadianceInterval};

use battery::Battery;
use config::ticks_for;
use error::{finite, finite3};
use health::SensorHealth;
use metrics::{mean, Accumulators, TickObservation};
use mission::{horizontal_distance_m, remaining_length_m, retrace_route};
use radiance_log::{RadianceLog, RadianceSample};

/// The mission supervisor.
#[derive(Debug, Clone)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    plan: MissionPlan,
    dt_s: f64,
    duration_ticks: u64,
    descent_limit_ticks: u64,
    conflict_limit_ticks: u64,
    next_tick: u64,
    ended_at: Option<u64>,
    phase: Phase,
    abort: Option<AbortRecord>,
    outcome: Option<MissionOutcome>,
    /// Route home (Return/Abort), (north, east) m.
    route: Vec<[f64; 2]>,
    route_next: usize,
    /// Mission waypoint indices reached, in order (consecutive repeats removed).
    reached: Vec<usize>,
    reached_records: Vec<WaypointRecord>,
    last_waypoint_reached: bool,
    draft_max_m: f64,
    depth_at_abort_m: f64,
    abort_target_depth_m: Option<f64>,
    depth_cap_reported: bool,
    battery: Battery,
    health: SensorHealth,
    conflict_since: Option<u64>,
    radiance: RadianceLog,
    pending_external: Vec<AbortReason>,
    acc: Accumulators,
    events: Vec<SupervisorEvent>,
}

impl Supervisor {
    /// A supervisor for `mission`, in phase Descent, expecting tick 0 next.
    pub fn new(cfg: &SupervisorConfig, mission: &MissionPlan) -> Result<Self, SupervisorError> {
        cfg.validate().map_err(SupervisorError::Config)?;
        mission.validate().map_err(SupervisorError::Mission)?;
        let dt_s = mission.dt_s;
        Ok(Self {
            cfg: cfg.clone(),
            plan: mission.clone(),
            dt_s,
            duration_ticks: mission.duration_ticks(),
            descent_limit_ticks: ticks_for(cfg.phases.descent_time_limit_s, dt_s),
            conflict_limit_ticks: ticks_for(cfg.aborts.conflict_time_limit_s, dt_s),
            next_tick: 0,
            ended_at: None,
            phase: Phase::Descent,
            abort: None,
            outcome: None,
            route: Vec::new(),
            route_next: 0,
            reached: Vec::new(),
            reached_records: Vec::new(),
            last_waypoint_reached: false,
            draft_max_m: 0.0,
            depth_at_abort_m: 0.0,
            abort_target_depth_m: None,
            depth_cap_reported: false,
            battery: Battery::new(&cfg.battery, dt_s),
            health: SensorHealth::new(&cfg.sensors, dt_s),
            conflict_since: None,
            radiance: RadianceLog::new(cfg.radiance.l_min_w_m2_sr_nm, dt_s),
            pending_external: Vec::new(),
            acc: Accumulators::default(),
            events: Vec::new(),
        })
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The outcome, once the run ended.
    pub fn outcome(&self) -> Option<&MissionOutcome> {
        self.outcome.as_ref()
    }

    /// The battery's state of charge now, in [0, 1] ([`battery`]).
    pub fn state_of_charge(&self) -> f64 {
        self.battery.state_of_charge()
    }

    /// Inject an abort detected outside the supervisor (loss of contact found by the bus layer,
    /// topside abort). It is applied at the next [`Supervisor::step`], before the internal causes,
    /// so the run report has a single abort type. Several injections keep their order.
    pub fn abort_external(&mut self, abort: ExternalAbort) -> Result<(), SupervisorError> {
        if let ExternalAbort::LossOfContact {
            tick, silence_s, ..
        } = &abort
        {
            let (tick, s) = (*tick, *silence_s);
            finite(tick, || "abort_external.silence_s".to_string(), s)?;
            if s < 0.0 {
                return Err(SupervisorError::InvalidInput {
                    tick,
                    what: "abort_external.silence_s".into(),
                    value: s.to_string(),
                    expected: ">= 0 s".into(),
                });
            }
        }
        self.pending_external.push(abort.into());
        Ok(())
    }

    /// The run report so far (complete once `end_of_run` was output).
    pub fn metrics(&self) -> MissionMetrics {
        let a = &self.acc;
        let dt = self.dt_s;
        let battery = self.battery.snapshot();
        let intervals = self.radiance.closed().to_vec();
        MissionMetrics {
            ticks: a.ticks,
            elapsed_s: a.ticks as f64 * dt,
            phase: self.phase,
            outcome: self.outcome.clone(),
            abort: self.abort.clone(),
            phase_times: PhaseTimes {
                descent_s: a.phase_ticks[0] as f64 * dt,
                survey_s: a.phase_ticks[1] as f64 * dt,
                return_s: a.phase_ticks[2] as f64 * dt,
                abort_s: a.phase_ticks[3] as f64 * dt,
            },
            waypoints_total: self.plan.waypoints_ne_m.len(),
            waypoints_reached: self.reached_records.clone(),
            collisions: a.collisions,
            altitude_true_min_m: a.altitude_min,
            altitude_true_mean_m: mean(a.altitude_sum, a.altitude_n),
            survey_altitude_true_mean_m: mean(a.survey_altitude_sum, a.survey_altitude_n),
            survey_radiance_samples: a.survey_radiance_n,
            survey_radiance_ok_share: mean(a.survey_radiance_ok as f64, a.survey_radiance_n),
            radiance_non_finite_samples: a.radiance_non_finite,
            low_radiance_time_s: intervals.iter().map(|i| i.duration_s).sum(),
            low_radiance_intervals: intervals,
            energy_used_wh: battery.propulsion_used_wh + battery.hotel_used_wh,
            battery,
            drift_horizontal_final_m: a.drift_final,
            drift_horizontal_max_m: a.drift_max,
            drift_horizontal_mean_m: mean(a.drift_sum, a.ticks),
            deepest_keel_m: self.draft_max_m,
            abort_target_depth_m: self.abort_target_depth_m,
            controller_mode_times: ModeTimes {
                depth_s: a.mode_ticks[0] as f64 * dt,
                uhi_altitude_s: a.mode_ticks[1] as f64 * dt,
                mpc_altitude_s: a.mode_ticks[2] as f64 * dt,
            },
            events: self.events.clone(),
        }
    }

    /// One tick. See [`phases`] for the order of decisions and the timing.
    pub fn step(
        &mut self,
        tick: u64,
        inputs: &SupervisorInputs,
    ) -> Result<SupervisorOutputs, SupervisorError> {
        if let Some(ended_at) = self.ended_at {
            return Err(SupervisorError::RunEnded { tick, ended_at });
        }
        if tick != self.next_tick {
            return Err(SupervisorError::TickOutOfOrder {
                expected: self.next_tick,
                got: tick,
            });
        }
        self.validate_inputs(tick, inputs)?;
        self.next_tick += 1;

        let dt = self.dt_s;
        let t_s = tick as f64 * dt;
        let phase_now = self.phase;
        let truth = &inputs.truth;
        let est = &inputs.estimate;
        let p_hat_ne = [est.position_ned_m[0], est.position_ned_m[1]];
        let p_ne = [truth.position_ned_m[0], truth.position_ned_m[1]];
        let launch_ne = [self.plan.launch_ned_m[0], self.plan.launch_ned_m[1]];
        let l_min = self.cfg.radiance.l_min_w_m2_sr_nm;
        let mut events = Vec::new();

        // 1. Bookkeeping: metrics, battery, keel, waypoints, collisions, route progress.
        self.acc.observe(&TickObservation {
            phase: phase_now,
            mode: inputs.controller.mode,
            altitude_true_m: truth.altitude_m,
            radiance: inputs.uhi_radiance_w_m2_sr_nm,
            l_min,
            drift_horizontal_m: horizontal_distance_m(p_hat_ne, p_ne),
        });
        for level in self.battery.draw(truth.energy_drawn_j) {
            events.push(SupervisorEvent::BatteryWarning {
                tick,
                t_s,
                state_of_charge: self.battery.state_of_charge(),
                level,
            });
        }
        self.draft_max_m = self.draft_max_m.max(truth.ice_draft_m);
        if matches!(phase_now, Phase::Descent | Phase::Survey) {
            let last = self.plan.waypoints_ne_m.len() - 1;
            for &i in &inputs.controller.waypoints_reached {
                if self.reached.last() != Some(&i) {
                    self.reached.push(i);
                    self.reached_records.push(WaypointRecord {
                        index: i,
                        tick,
                        t_s,
                    });
                }
                if i == last {
                    self.last_waypoint_reached = true;
                }
            }
        }
        for c in &truth.collisions {
            self.acc.collisions += 1;
            events.push(SupervisorEvent::Collision {
                tick,
                t_s,
                collision: c.clone(),
            });
        }
        if matches!(phase_now, Phase::Return | Phase::Abort) {
            let r = self.cfg.phases.home_acceptance_radius_m;
            while self
                .route
                .get(self.route_next)
                .is_some_and(|p| horizontal_distance_m(p_hat_ne, *p) <= r)
            {
                self.route_next += 1;
            }
        }

        // 2. Radiance log (the sample belongs to the phase in force during the tick).
        if let Some(interval) = self.radiance.push(RadianceSample {
            tick,
            phase: phase_now,
            radiance: inputs.uhi_radiance_w_m2_sr_nm,
            position_est_ned_m: est.position_ned_m,
            position_true_ned_m: truth.position_ned_m,
        }) {
            events.push(SupervisorEvent::LowRadianceIntervalClosed(interval));
        }

        // 3. Abort causes, in the documented order.
        let mut causes: Vec<AbortReason> = std::mem::take(&mut self.pending_external);
        for c in &truth.collisions {
            causes.push(AbortReason::Collision {
                tick,
                position_ned_m: c.position_ned_m,
                impact_speed_mps: c.impact_speed_mps,
            });
        }
        let arrivals = SensorId::ALL.map(|id| (id, inputs.sensors.get(id)));
        for f in self.health.update(tick, &arrivals, truth.speed_mps) {
            causes.push(AbortReason::HardwareFailure {
                tick,
                sensor: f.sensor,
                failure: f.failure,
                timeout_s: f.timeout_s,
            });
        }
        if self.abort.is_none() {
            let route_length_m = self.route_home_length_m(phase_now, p_hat_ne, launch_ne);
            let required_j = self.battery.required_j(route_length_m);
            if self.battery.remaining_j() < required_j {
                causes.push(self.low_battery(tick, required_j, route_length_m));
            }
        }
        if phase_now == Phase::Survey && inputs.controller.altitude_conflict {
            let since = *self.conflict_since.get_or_insert(tick);
            if tick - since > self.conflict_limit_ticks {
                causes.push(AbortReason::RadianceAltitudeConflict {
                    tick,
                    since_tick: since,
                    duration_s: (tick - since) as f64 * dt,
                    limit_s: self.cfg.aborts.conflict_time_limit_s,
                });
                self.conflict_since = None;
            }
        } else {
            self.conflict_since = None;
        }

        // 4. Raise the abort (first cause) or report the later causes.
        let depth_est_m = est.position_ned_m[2];
        let now = TickContext {
            tick,
            t_s,
            phase: phase_now,
            depth_est_m,
        };
        for reason in causes {
            if self.abort.is_none() {
                self.raise_abort(&now, reason, &mut events);
            } else {
                events.push(SupervisorEvent::AbortCauseWhileAborting {
                    tick,
                    t_s,
                    detail: reason.to_string(),
                    reason,
                });
            }
        }

        // 5. Normal phase transitions.
        if self.abort.is_none() {
            if self.phase == Phase::Descent {
                let tol = self.cfg.phases.descent_tolerance_m;
                let depth_ok = (depth_est_m - self.plan.survey_depth_m).abs() <= tol;
                let altitude_ok = match (self.plan.survey_altitude_m, est.altitude_m) {
                    (Some(target), Some(a)) => (a - target).abs() <= tol,
                    _ => false,
                };
                if depth_ok || altitude_ok {
                    self.set_phase(
                        tick,
                        t_s,
                        Phase::Survey,
                        PhaseCause::SurveyDepthReached,
                        &mut events,
                    );
                } else if tick >= self.descent_limit_ticks {
                    self.set_phase(
                        tick,
                        t_s,
                        Phase::Survey,
                        PhaseCause::DescentTimeLimit,
                        &mut events,
                    );
                }
            }
            if self.phase == Phase::Survey && self.last_waypoint_reached {
                self.route = match self.cfg.phases.return_route {
                    ReturnRoute::Direct => vec![launch_ne],
                    ReturnRoute::Retrace => {
                        retrace_route(&self.plan.waypoints_ne_m, &self.reached, launch_ne)
                    }
                };
                self.route_next = 0;
                self.set_phase(
                    tick,
                    t_s,
                    Phase::Return,
                    PhaseCause::LastWaypointReached,
                    &mut events,
                );
            }
        }
        if self.phase == Phase::Abort {
            self.update_abort_depth(tick, t_s, &mut events);
        }

        // 6. End of run, by priority: fatal stop, battery empty, back at launch, duration.
        let mut end = None;
        if self.cfg.aborts.stop_on_collision && !truth.collisions.is_empty() {
            end = Some(EndCause::FatalStop);
        }
        if end.is_none() && self.battery.depleted() {
            events.push(SupervisorEvent::BatteryDepleted { tick, t_s });
            if self.abort.is_none() {
                let reason = self.low_battery(tick, self.battery.required_j(0.0), 0.0);
                self.raise_abort(&now, reason, &mut events);
            }
            end = Some(EndCause::BatteryDepleted);
        }
        if end.is_none()
            && matches!(phase_now, Phase::Return | Phase::Abort)
            && horizontal_distance_m(p_hat_ne, launch_ne)
                <= self.cfg.phases.home_acceptance_radius_m
        {
            end = Some(EndCause::BackAtLaunch);
        }
        if end.is_none() && tick >= self.duration_ticks {
            end = Some(EndCause::DurationReached);
        }
        if let Some(end) = end {
            self.finish(tick, t_s, end, &mut events);
        }

        // 7. Outputs.
        let command = self.command();
        self.events.extend(events.iter().cloned());
        Ok(SupervisorOutputs {
            tick,
            t_s,
            command,
            events,
            end_of_run: self.ended_at.is_some(),
            outcome: self.outcome.clone(),
        })
    }

    fn command(&self) -> MissionCommand {
        let homing = matches!(self.phase, Phase::Return | Phase::Abort);
        MissionCommand {
            phase: self.phase,
            abort: self.abort.as_ref().map(|a| a.reason.clone()),
            abort_target_depth_m: self.abort_target_depth_m,
            return_waypoints_ne_m: if homing {
                self.route.clone()
            } else {
                Vec::new()
            },
            return_next_index: if homing { self.route_next } else { 0 },
        }
    }

    /// Length of the route the vehicle would follow home if it aborted now: the rest of the Return
    /// route in Return, the retrace route otherwise ([`mission`]).
    fn route_home_length_m(
        &self,
        phase_now: Phase,
        p_hat_ne: [f64; 2],
        launch_ne: [f64; 2],
    ) -> f64 {
        if phase_now == Phase::Return {
            remaining_length_m(p_hat_ne, &self.route, self.route_next)
        } else {
            let route = retrace_route(&self.plan.waypoints_ne_m, &self.reached, launch_ne);
            remaining_length_m(p_hat_ne, &route, 0)
        }
    }

    fn low_battery(&self, tick: u64, required_j: f64, route_length_m: f64) -> AbortReason {
        AbortReason::LowBattery {
            tick,
            state_of_charge: self.battery.state_of_charge(),
            remaining_wh: self.battery.remaining_j() / J_PER_WH,
            required_wh: required_j / J_PER_WH,
            route_length_m,
        }
    }

    fn raise_abort(
        &mut self,
        now: &TickContext,
        reason: AbortReason,
        events: &mut Vec<SupervisorEvent>,
    ) {
        let TickContext {
            tick,
            t_s,
            phase: phase_now,
            depth_est_m,
        } = *now;
        let launch_ne = [self.plan.launch_ned_m[0], self.plan.launch_ned_m[1]];
        let detail = reason.to_string();
        if phase_now != Phase::Return {
            self.route = retrace_route(&self.plan.waypoints_ne_m, &self.reached, launch_ne);
            self.route_next = 0;
        }
        self.depth_at_abort_m = depth_est_m;
        self.abort = Some(AbortRecord {
            tick,
            t_s,
            phase: phase_now,
            reason: reason.clone(),
            detail: detail.clone(),
        });
        events.push(SupervisorEvent::AbortRaised {
            tick,
            t_s,
            phase: phase_now,
            reason,
            detail,
        });
        self.set_phase(tick, t_s, Phase::Abort, PhaseCause::AbortRaised, events);
        self.update_abort_depth(tick, t_s, events);
    }

    /// The abort depth rule of [`aborts`]; never rises once set.
    fn update_abort_depth(&mut self, tick: u64, t_s: f64, events: &mut Vec<SupervisorEvent>) {
        let a = &self.cfg.aborts;
        let (target, capped) = abort_target_depth_m(
            self.draft_max_m,
            a.keel_margin_m,
            self.depth_at_abort_m,
            a.max_depth_m,
        );
        let target = self
            .abort_target_depth_m
            .map_or(target, |old| old.max(target));
        self.abort_target_depth_m = Some(target);
        if capped && !self.depth_cap_reported {
            self.depth_cap_reported = true;
            events.push(SupervisorEvent::AbortDepthCapped {
                tick,
                t_s,
                required_depth_m: self.draft_max_m + a.keel_margin_m,
                max_depth_m: a.max_depth_m,
            });
        }
    }

    fn set_phase(
        &mut self,
        tick: u64,
        t_s: f64,
        to: Phase,
        cause: PhaseCause,
        events: &mut Vec<SupervisorEvent>,
    ) {
        let from = self.phase;
        if from == to {
            return;
        }
        if let Some(interval) = self.radiance.close(IntervalEnd::PhaseChange) {
            events.push(SupervisorEvent::LowRadianceIntervalClosed(interval));
        }
        self.phase = to;
        self.conflict_since = None;
        events.push(SupervisorEvent::PhaseChanged {
            tick,
            t_s,
            from,
            to,
            cause,
        });
    }

    fn finish(&mut self, tick: u64, t_s: f64, end: EndCause, events: &mut Vec<SupervisorEvent>) {
        // Close the log first: the last interval ends with the run, not with the final phase change.
        if let Some(interval) = self.radiance.close(IntervalEnd::EndOfRun) {
            events.push(SupervisorEvent::LowRadianceIntervalClosed(interval));
        }
        let outcome = match &self.abort {
            Some(a) => MissionOutcome::Aborted {
                reason: a.reason.clone(),
                end,
            },
            None => {
                // Without an abort only these two ends are possible (a fatal collision and an
                // empty battery raise an abort first).
                let cause = match end {
                    EndCause::BackAtLaunch => PhaseCause::BackAtLaunch,
                    _ => PhaseCause::DurationReached,
                };
                self.set_phase(tick, t_s, Phase::Completed, cause, events);
                MissionOutcome::Completed { end }
            }
        };
        events.push(SupervisorEvent::RunEnded {
            tick,
            t_s,
            outcome: outcome.clone(),
        });
        self.outcome = Some(outcome);
        self.ended_at = Some(tick);
    }

    /// Every check on the inputs, before any state changes (a rejected tick leaves the supervisor
    /// as it was).
    fn validate_inputs(&self, tick: u64, i: &SupervisorInputs) -> Result<(), SupervisorError> {
        let tr = &i.truth;
        let t_s = finite(tick, || "truth.t_s".into(), tr.t_s)?;
        let expected_t_s = tick as f64 * self.dt_s;
        if (t_s - expected_t_s).abs() > self.dt_s * (1.0 + 1e-9) {
            return Err(SupervisorError::ClockMismatch {
                tick,
                t_s,
                expected_t_s,
            });
        }
        finite3(tick, "truth.position_ned_m", &tr.position_ned_m)?;
        finite(tick, || "truth.depth_m".into(), tr.depth_m)?;
        if let Some(a) = tr.altitude_m {
            finite(tick, || "truth.altitude_m".into(), a)?;
        }
        let draft = finite(tick, || "truth.ice_draft_m".into(), tr.ice_draft_m)?;
        at_least(tick, "truth.ice_draft_m", draft, "m")?;
        let speed = finite(tick, || "truth.speed_mps".into(), tr.speed_mps)?;
        at_least(tick, "truth.speed_mps", speed, "m/s")?;
        for (k, c) in tr.collisions.iter().enumerate() {
            finite3(
                tick,
                &format!("truth.collisions[{k}].position_ned_m"),
                &c.position_ned_m,
            )?;
            finite(
                tick,
                || format!("truth.collisions[{k}].impact_speed_mps"),
                c.impact_speed_mps,
            )?;
        }
        let e = finite(tick, || "truth.energy_drawn_j".into(), tr.energy_drawn_j)?;
        at_least(tick, "truth.energy_drawn_j", e, "J (no regeneration)")?;
        finite3(tick, "estimate.position_ned_m", &i.estimate.position_ned_m)?;
        if let Some(a) = i.estimate.altitude_m {
            finite(tick, || "estimate.altitude_m".into(), a)?;
        }
        for id in SensorId::ALL {
            if i.sensors.get(id).is_some_and(|v| v.is_empty()) {
                return Err(SupervisorError::InvalidInput {
                    tick,
                    what: format!("sensors.{}", id.name()),
                    value: "[]".into(),
                    expected: "at least one value in a sample (None when no sample arrived)".into(),
                });
            }
        }
        if matches!(self.phase, Phase::Descent | Phase::Survey) {
            let n = self.plan.waypoints_ne_m.len();
            for &w in &i.controller.waypoints_reached {
                if w >= n {
                    return Err(SupervisorError::InvalidInput {
                        tick,
                        what: "controller.waypoints_reached".into(),
                        value: w.to_string(),
                        expected: format!("a waypoint index < {n}"),
                    });
                }
            }
        }
        Ok(())
    }
}

/// What a decision of one tick needs to know about the tick.
#[derive(Debug, Clone, Copy)]
struct TickContext {
    tick: u64,
    t_s: f64,
    /// The phase in force during the tick (before this tick's transitions).
    phase: Phase,
    /// Estimated depth, m.
    depth_est_m: f64,
}

fn at_least(tick: u64, what: &str, v: f64, unit: &str) -> Result<(), SupervisorError> {
    if v >= 0.0 {
        Ok(())
    } else {
        Err(SupervisorError::InvalidInput {
            tick,
            what: what.into(),
            value: v.to_string(),
            expected: format!(">= 0 {unit}"),
        })
    }
}
