//! Mission metrics for the run report.
//!
//! Accumulated every tick from the inputs (true values for the safety metrics, the estimate for the
//! drift), and returned by [`crate::Supervisor::metrics`] as a serializable [`MissionMetrics`].
//! Definitions (k runs over the ticks stepped so far, Δt the tick):
//!
//! - time in a phase: Δt × number of ticks during which the phase was in force;
//! - true altitude: min and mean over the ticks with ice overhead (`truth.altitude_m` is `Some`),
//!   also the mean over the Survey ticks;
//! - radiance share: (Survey ticks with a finite UHI sample L ≥ L_min) / (Survey ticks with a finite
//!   UHI sample); `None` without such ticks;
//! - drift of the estimate: d_k = |p̂_k − p_k| in the horizontal (north, east) plane; final (last
//!   tick), max and mean;
//! - energy used: propulsion (Σ E_prop) + hotel (P_hotel·Δt per tick), Wh ([`crate::battery`]).

use serde::{Deserialize, Serialize};

use crate::aborts::AbortRecord;
use crate::battery::BatteryState;
use crate::io::{ControllerMode, SupervisorEvent};
use crate::phases::{MissionOutcome, Phase};
use crate::radiance_log::LowRadianceInterval;

/// One waypoint reached (reported by the controller during Descent/Survey).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointRecord {
    /// Index into the mission waypoints.
    pub index: usize,
    /// Tick.
    pub tick: u64,
    /// Mission time, s.
    pub t_s: f64,
}

/// Time spent in each phase, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Descent, s.
    pub descent_s: f64,
    /// Survey, s.
    pub survey_s: f64,
    /// Return, s.
    pub return_s: f64,
    /// Abort, s.
    pub abort_s: f64,
}

/// Time spent in each controller vertical mode, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ModeTimes {
    /// Depth autopilot, s.
    pub depth_s: f64,
    /// UHI altitude law, s.
    pub uhi_altitude_s: f64,
    /// Altitude MPC, s.
    pub mpc_altitude_s: f64,
}

/// The report of a run (or of the run so far).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionMetrics {
    /// Ticks stepped.
    pub ticks: u64,
    /// Mission time covered, ticks·Δt, s.
    pub elapsed_s: f64,
    /// Current (or final) phase.
    pub phase: Phase,
    /// Outcome, once the run ended.
    pub outcome: Option<MissionOutcome>,
    /// The abort, if one was raised.
    pub abort: Option<AbortRecord>,
    /// Time in each phase.
    pub phase_times: PhaseTimes,
    /// Number of mission waypoints.
    pub waypoints_total: usize,
    /// Waypoints reached, in order.
    pub waypoints_reached: Vec<WaypointRecord>,
    /// Collisions reported by the plant.
    pub collisions: u64,
    /// Minimum true altitude below the ice, m.
    pub altitude_true_min_m: Option<f64>,
    /// Mean true altitude below the ice, m.
    pub altitude_true_mean_m: Option<f64>,
    /// Mean true altitude below the ice during Survey, m.
    pub survey_altitude_true_mean_m: Option<f64>,
    /// Survey ticks with a finite UHI radiance sample.
    pub survey_radiance_samples: u64,
    /// Share of those with L ≥ L_min, in [0, 1].
    pub survey_radiance_ok_share: Option<f64>,
    /// UHI radiance samples that were NaN/inf (all phases).
    pub radiance_non_finite_samples: u64,
    /// Closed low-radiance intervals.
    pub low_radiance_intervals: Vec<LowRadianceInterval>,
    /// Total duration of the closed low-radiance intervals, s.
    pub low_radiance_time_s: f64,
    /// Energy used, propulsion + hotel, Wh.
    pub energy_used_wh: f64,
    /// Battery state now.
    pub battery: BatteryState,
    /// Horizontal drift of the estimate at the last tick, m.
    pub drift_horizontal_final_m: Option<f64>,
    /// Maximum horizontal drift, m.
    pub drift_horizontal_max_m: Option<f64>,
    /// Mean horizontal drift, m.
    pub drift_horizontal_mean_m: Option<f64>,
    /// Deepest ice draft seen, m.
    pub deepest_keel_m: f64,
    /// Abort depth commanded (last value), m.
    pub abort_target_depth_m: Option<f64>,
    /// Time in each controller mode.
    pub controller_mode_times: ModeTimes,
    /// Every event of the run, in order.
    pub events: Vec<SupervisorEvent>,
}

/// Running sums behind [`MissionMetrics`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Accumulators {
    pub ticks: u64,
    pub phase_ticks: [u64; 4],
    pub mode_ticks: [u64; 3],
    pub collisions: u64,
    pub altitude_min: Option<f64>,
    pub altitude_sum: f64,
    pub altitude_n: u64,
    pub survey_altitude_sum: f64,
    pub survey_altitude_n: u64,
    pub survey_radiance_n: u64,
    pub survey_radiance_ok: u64,
    pub radiance_non_finite: u64,
    pub drift_final: Option<f64>,
    pub drift_max: Option<f64>,
    pub drift_sum: f64,
}

/// What one tick contributes.
pub(crate) struct TickObservation {
    pub phase: Phase,
    pub mode: ControllerMode,
    pub altitude_true_m: Option<f64>,
    pub radiance: Option<f64>,
    pub l_min: f64,
    pub drift_horizontal_m: f64,
}

impl Accumulators {
    pub fn observe(&mut self, o: &TickObservation) {
        self.ticks += 1;
        let phase_index = match o.phase {
            Phase::Descent => Some(0),
            Phase::Survey => Some(1),
            Phase::Return => Some(2),
            Phase::Abort => Some(3),
            Phase::Completed => None,
        };
        if let Some(i) = phase_index {
            self.phase_ticks[i] += 1;
        }
        let mode_index = match o.mode {
            ControllerMode::Depth => 0,
            ControllerMode::UhiAltitude => 1,
            ControllerMode::MpcAltitude => 2,
        };
        self.mode_ticks[mode_index] += 1;
        let survey = o.phase == Phase::Survey;
        if let Some(a) = o.altitude_true_m {
            self.altitude_min = Some(self.altitude_min.map_or(a, |m| m.min(a)));
            self.altitude_sum += a;
            self.altitude_n += 1;
            if survey {
                self.survey_altitude_sum += a;
                self.survey_altitude_n += 1;
            }
        }
        if let Some(l) = o.radiance {
            if !l.is_finite() {
                self.radiance_non_finite += 1;
            } else if survey {
                self.survey_radiance_n += 1;
                if l >= o.l_min {
                    self.survey_radiance_ok += 1;
                }
            }
        }
        let d = o.drift_horizontal_m;
        self.drift_final = Some(d);
        self.drift_max = Some(self.drift_max.map_or(d, |m| m.max(d)));
        self.drift_sum += d;
    }
}

pub(crate) fn mean(sum: f64, n: u64) -> Option<f64> {
    (n > 0).then(|| sum / n as f64)
}
