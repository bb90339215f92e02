//! Abort reasons and the abort manoeuvre under ice (thesis 2.1.3, 3.3, 4.4.3, 4.5).
//!
//! # Causes (checked every tick, in this order)
//!
//! 1. external: injected by the lead through [`crate::Supervisor::abort_external`] — loss of
//!    contact with a participant (detected by the bus layer) or a topside abort ("both the topside
//!    and the AUV should be able to call an abort", 2.1.3);
//! 2. collision: a collision event from the plant (with `stop_on_collision` the run also stops);
//! 3. hardware failure: a sensor silent, frozen or non-finite beyond its timeout ([`crate::health`]);
//! 4. low battery: charge below the reserve needed to go home ([`crate::battery`]);
//! 5. L_min / a_des^min conflict: the controller's flag "the UHI law (eq. 3.10) asks for an altitude
//!    below a_des^min" held continuously during Survey for longer than `conflict_time_limit_s`
//!    (the abort proposed in thesis 4.4.3). A conflict starting at tick s aborts at the first tick
//!    k, flag held at every tick s..=k, with k − s > ⌈limit/Δt⌉.
//!
//! The first cause raises the abort; it is the reason of the outcome. Causes found later (or in
//! the same tick after the first) are reported as [`crate::SupervisorEvent::AbortCauseWhileAborting`].
//!
//! # Manoeuvre
//!
//! Under ice the vehicle cannot float up and wait for pick-up: it must get home by itself. The
//! supervisor commands
//!
//! - a **depth** below the deepest keel seen so far:
//!   `d_abort = min(max(draft_max + keel_margin_m, d̂_abort), max_depth_m)`, where draft_max is
//!   the deepest ice draft observed since tick 0 and d̂_abort the estimated depth when the abort
//!   was raised (an abort never makes the vehicle climb towards the ice when it is already below
//!   the keel line). The target is updated every tick (a deeper keel met on the way home pushes it
//!   down; it never rises). If `draft_max + keel_margin_m` exceeds `max_depth_m`, the target is
//!   capped and an [`crate::SupervisorEvent::AbortDepthCapped`] event is emitted once;
//! - a **route**: back along the track — the waypoints reached so far, reversed, then the launch
//!   point ([`crate::mission::retrace_route`]) — the track on which the ice has been seen.
//!
//! Ice draft source: the plant's true ice draft above the vehicle. A real vehicle would measure it
//! as depth − upward altitude (pressure sensor and DVL/UHI altimeter); with truth inputs both are
//! the same number, so the truth is used and the choice is documented here.

use serde::{Deserialize, Serialize};

use crate::health::{SensorFailure, SensorId};

/// Why the mission was aborted. Every variant names the tick and the values that caused it; its
/// `Display` is the detail text for the user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AbortReason {
    /// The plant reported a collision.
    Collision {
        /// Tick of the collision.
        tick: u64,
        /// Where (true position), NED m.
        position_ned_m: [f64; 3],
        /// Impact speed reported by the plant, m/s.
        impact_speed_mps: f64,
    },
    /// A sensor failed.
    HardwareFailure {
        /// Tick at which the failure was declared.
        tick: u64,
        /// Which sensor.
        sensor: SensorId,
        /// How it failed.
        failure: SensorFailure,
        /// The timeout that was exceeded, s.
        timeout_s: f64,
    },
    /// The battery charge fell below the reserve needed to go home.
    LowBattery {
        /// Tick of the abort.
        tick: u64,
        /// State of charge, fraction.
        state_of_charge: f64,
        /// Energy left, Wh.
        remaining_wh: f64,
        /// Reserve needed, Wh.
        required_wh: f64,
        /// Length of the route home used for the reserve, m.
        route_length_m: f64,
    },
    /// The UHI law asked for an altitude below a_des^min for too long (thesis 4.4.3).
    RadianceAltitudeConflict {
        /// Tick of the abort.
        tick: u64,
        /// First tick of the unbroken conflict.
        since_tick: u64,
        /// How long the conflict lasted, s.
        duration_s: f64,
        /// The limit, s.
        limit_s: f64,
    },
    /// The bus layer lost contact with a participant (injected by the lead).
    LossOfContact {
        /// Tick of detection.
        tick: u64,
        /// The participant (service) that went silent.
        participant: String,
        /// How long it was silent, s.
        silence_s: f64,
    },
    /// The topside (operator) called an abort (injected by the lead).
    Topside {
        /// Tick of the call.
        tick: u64,
        /// Free text from the operator.
        detail: String,
    },
}

impl AbortReason {
    /// The tick named by the reason.
    pub fn tick(&self) -> u64 {
        match self {
            AbortReason::Collision { tick, .. }
            | AbortReason::HardwareFailure { tick, .. }
            | AbortReason::LowBattery { tick, .. }
            | AbortReason::RadianceAltitudeConflict { tick, .. }
            | AbortReason::LossOfContact { tick, .. }
            | AbortReason::Topside { tick, .. } => *tick,
        }
    }

    /// A short machine-friendly kind: `collision`, `hardware_failure`, `low_battery`,
    /// `radiance_altitude_conflict`, `loss_of_contact`, `topside`.
    pub fn kind(&self) -> &'static str {
        match self {
            AbortReason::Collision { .. } => "collision",
            AbortReason::HardwareFailure { .. } => "hardware_failure",
            AbortReason::LowBattery { .. } => "low_battery",
            AbortReason::RadianceAltitudeConflict { .. } => "radiance_altitude_conflict",
            AbortReason::LossOfContact { .. } => "loss_of_contact",
            AbortReason::Topside { .. } => "topside",
        }
    }
}

impl std::fmt::Display for AbortReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AbortReason::Collision {
                tick,
                position_ned_m: p,
                impact_speed_mps,
            } => write!(
                f,
                "collision at tick {tick}: position N {:.2} E {:.2} D {:.2} m, impact speed {impact_speed_mps:.3} m/s",
                p[0], p[1], p[2]
            ),
            AbortReason::HardwareFailure {
                tick,
                sensor,
                failure,
                timeout_s,
            } => write!(
                f,
                "hardware failure at tick {tick}: sensor {} {failure}, timeout {timeout_s} s",
                sensor.name()
            ),
            AbortReason::LowBattery {
                tick,
                state_of_charge,
                remaining_wh,
                required_wh,
                route_length_m,
            } => write!(
                f,
                "low battery at tick {tick}: state of charge {:.2} %, {remaining_wh:.3} Wh left < {required_wh:.3} Wh needed (reserve + {route_length_m:.1} m home)",
                state_of_charge * 100.0
            ),
            AbortReason::RadianceAltitudeConflict {
                tick,
                since_tick,
                duration_s,
                limit_s,
            } => write!(
                f,
                "L_min / a_des^min conflict at tick {tick}: the UHI law asked for an altitude below a_des^min for {duration_s:.3} s (since tick {since_tick}), limit {limit_s} s"
            ),
            AbortReason::LossOfContact {
                tick,
                participant,
                silence_s,
            } => write!(
                f,
                "loss of contact at tick {tick}: participant {participant} silent for {silence_s:.3} s"
            ),
            AbortReason::Topside { tick, detail } => write!(f, "topside abort at tick {tick}: {detail}"),
        }
    }
}

/// An abort injected by the lead (the bus layer or the topside).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExternalAbort {
    /// The bus layer lost contact with a participant.
    LossOfContact {
        /// Tick of detection.
        tick: u64,
        /// The participant.
        participant: String,
        /// How long it was silent, s.
        silence_s: f64,
    },
    /// The topside calls an abort.
    Topside {
        /// Tick of the call.
        tick: u64,
        /// Free text.
        detail: String,
    },
}

impl From<ExternalAbort> for AbortReason {
    fn from(e: ExternalAbort) -> Self {
        match e {
            ExternalAbort::LossOfContact {
                tick,
                participant,
                silence_s,
            } => AbortReason::LossOfContact {
                tick,
                participant,
                silence_s,
            },
            ExternalAbort::Topside { tick, detail } => AbortReason::Topside { tick, detail },
        }
    }
}

/// The abort that was raised, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbortRecord {
    /// Tick at which the abort was raised.
    pub tick: u64,
    /// Mission time, s.
    pub t_s: f64,
    /// Phase when it was raised.
    pub phase: crate::Phase,
    /// The reason.
    pub reason: AbortReason,
    /// The reason as text.
    pub detail: String,
}

/// The abort depth rule of the module doc: `min(max(draft_max + margin, depth_at_abort), max_depth)`.
/// Returns the target and whether the cap was hit.
pub fn abort_target_depth_m(
    draft_max_m: f64,
    keel_margin_m: f64,
    depth_at_abort_m: f64,
    max_depth_m: f64,
) -> (f64, bool) {
    let wanted = (draft_max_m + keel_margin_m).max(depth_at_abort_m);
    let capped = draft_max_m + keel_margin_m > max_depth_m;
    (wanted.min(max_depth_m), capped)
}
