//! Mission phases, their transitions and the outcome of a run.
//!
//! ```text
//!            depth within tol        last waypoint        back within R of
//!            (or time limit)         reached              the launch point
//!   Descent ───────────────▶ Survey ─────────▶ Return ───────────────────▶ Completed
//!      │                        │                 │
//!      └──────── any abort cause ┴─────────────────┴──▶ Abort ──(back at launch)──▶ end (Aborted)
//!
//!   mission duration reached: end from any phase (Completed, or Aborted if an abort was raised)
//!   stop_on_collision and a collision, or the battery empty: end at once (fatal)
//! ```
//!
//! - **Descent**: from tick 0 until the estimated depth is within `descent_tolerance_m` of the
//!   survey depth (or, for an altitude-referenced survey, the measured altitude within tolerance of
//!   the survey altitude), or until `descent_time_limit_s`.
//! - **Survey**: following the waypoints. The controller reports each waypoint reached; waypoints
//!   reached while still descending count too. The last waypoint switches to Return; if it was
//!   reached during Descent, Return follows in the very tick Descent ends.
//! - **Return**: back to the launch point along [`crate::ReturnRoute`] (under ice the vehicle
//!   cannot surface: it must come back to the hole or the topside, thesis 2.1.3).
//! - **Abort**: below the deepest keel seen and back along the track (see [`crate::aborts`]). An
//!   abort raised during Return keeps the Return route (the vehicle is already on its way home,
//!   and the battery reserve was computed for that route) and adds the abort depth.
//! - **Completed**: the run ended without an abort.
//!
//! Timing: the phase in force during tick k is the one output at tick k − 1 (the controller
//! applies the supervisor's command one tick later). All checks of tick k use tick k's inputs; a
//! transition decided at tick k is in the outputs of tick k and applies from tick k + 1. The home
//! check runs only in a phase that was already Return or Abort at the start of the tick. The
//! mission time of tick k is k·Δt and the duration is reached at tick N = duration_s/Δt.

use serde::{Deserialize, Serialize};

use crate::aborts::AbortReason;

/// The mission phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Going down to the survey depth.
    Descent,
    /// Following the waypoints.
    Survey,
    /// Going back to the launch point after the last waypoint.
    Return,
    /// Abort manoeuvre: deep, back along the track.
    Abort,
    /// The run ended without an abort.
    Completed,
}

/// Why a phase changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseCause {
    /// The survey depth (or altitude) was reached within tolerance.
    SurveyDepthReached,
    /// The descent time limit passed before the survey depth was reached.
    DescentTimeLimit,
    /// The controller reported the last waypoint reached.
    LastWaypointReached,
    /// An abort was raised.
    AbortRaised,
    /// Back within the acceptance radius of the launch point.
    BackAtLaunch,
    /// The mission duration was reached.
    DurationReached,
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndCause {
    /// The mission duration was reached.
    DurationReached,
    /// Back within the acceptance radius of the launch point after Return or Abort.
    BackAtLaunch,
    /// A fatal condition stopped the run (a collision with `stop_on_collision = true`).
    FatalStop,
    /// The battery is empty.
    BatteryDepleted,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionOutcome {
    /// No abort was raised.
    Completed {
        /// Why the run ended.
        end: EndCause,
    },
    /// An abort was raised (the first one; later causes are events).
    Aborted {
        /// The abort reason.
        reason: AbortReason,
        /// Why the run ended.
        end: EndCause,
    },
}
