//! Log of low-radiance intervals, for the user (thesis 3.3 and 3.3.4: "at least the AUV can log
//! locations and time when the data quality was not usable").
//!
//! Input per tick: the UHI radiance sample L (W m⁻² sr⁻¹ nm⁻¹) or `None`, the estimated and true
//! positions (NED, m) and the phase in force during the tick. A sample is **low** when L < L_min
//! (eq. 3.10: below L_min the data are worthless). An interval is an unbroken run of low samples:
//!
//! - it opens at the first low sample, and
//! - it closes at the first valid sample with L ≥ L_min, at a phase change (each interval lies in
//!   one phase) or at the end of the run.
//!
//! Ticks without a sample (`None`) or with a non-finite sample do not close an interval and do not
//! contribute to its statistics (non-finite samples are counted, and watched by the hardware-failure
//! check of the UHI). The start/end fields describe the first and the last low sample; the
//! duration counts each low sample's tick, `(end_tick − start_tick + 1)·Δt`.

use serde::{Deserialize, Serialize};

use crate::phases::Phase;

/// Why an interval was closed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntervalEnd {
    /// A sample with L ≥ L_min arrived.
    RadianceRecovered,
    /// The phase changed.
    PhaseChange,
    /// The run ended.
    EndOfRun,
}

/// One low-radiance interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowRadianceInterval {
    /// Phase during the interval.
    pub phase: Phase,
    /// Tick of the first low sample.
    pub start_tick: u64,
    /// Tick of the last low sample.
    pub end_tick: u64,
    /// Time of the first low sample, s.
    pub start_t_s: f64,
    /// Time of the last low sample, s.
    pub end_t_s: f64,
    /// `(end_tick − start_tick + 1)·Δt`, s.
    pub duration_s: f64,
    /// Estimated position at the first low sample, NED m (what the vehicle itself would log).
    pub start_position_est_ned_m: [f64; 3],
    /// Estimated position at the last low sample, NED m.
    pub end_position_est_ned_m: [f64; 3],
    /// True position at the first low sample, NED m.
    pub start_position_true_ned_m: [f64; 3],
    /// True position at the last low sample, NED m.
    pub end_position_true_ned_m: [f64; 3],
    /// Minimum radiance in the interval, W m⁻² sr⁻¹ nm⁻¹.
    pub min_radiance_w_m2_sr_nm: f64,
    /// Mean radiance of the low samples, W m⁻² sr⁻¹ nm⁻¹.
    pub mean_radiance_w_m2_sr_nm: f64,
    /// Number of low samples.
    pub samples: u64,
    /// Why it was closed.
    pub closed_by: IntervalEnd,
}

#[derive(Debug, Clone)]
struct Open {
    phase: Phase,
    start_tick: u64,
    end_tick: u64,
    start_est: [f64; 3],
    end_est: [f64; 3],
    start_true: [f64; 3],
    end_true: [f64; 3],
    min: f64,
    sum: f64,
    n: u64,
}

/// One tick's sample, as the log sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RadianceSample {
    pub tick: u64,
    pub phase: Phase,
    pub radiance: Option<f64>,
    pub position_est_ned_m: [f64; 3],
    pub position_true_ned_m: [f64; 3],
}

/// The log.
#[derive(Debug, Clone)]
pub(crate) struct RadianceLog {
    l_min: f64,
    dt_s: f64,
    open: Option<Open>,
    closed: Vec<LowRadianceInterval>,
}

impl RadianceLog {
    pub fn new(l_min: f64, dt_s: f64) -> Self {
        Self {
            l_min,
            dt_s,
            open: None,
            closed: Vec::new(),
        }
    }

    /// Feed one tick; return the interval closed by this sample, if any.
    pub fn push(&mut self, s: RadianceSample) -> Option<LowRadianceInterval> {
        let l = s.radiance.filter(|l| l.is_finite())?;
        if l < self.l_min {
            match &mut self.open {
                Some(o) => {
                    o.end_tick = s.tick;
                    o.end_est = s.position_est_ned_m;
                    o.end_true = s.position_true_ned_m;
                    o.min = o.min.min(l);
                    o.sum += l;
                    o.n += 1;
                }
                None => {
                    self.open = Some(Open {
                        phase: s.phase,
                        start_tick: s.tick,
                        end_tick: s.tick,
                        start_est: s.position_est_ned_m,
                        end_est: s.position_est_ned_m,
                        start_true: s.position_true_ned_m,
                        end_true: s.position_true_ned_m,
                        min: l,
                        sum: l,
                        n: 1,
                    })
                }
            }
            None
        } else {
            self.close(IntervalEnd::RadianceRecovered)
        }
    }

    /// Close the open interval, if any.
    pub fn close(&mut self, why: IntervalEnd) -> Option<LowRadianceInterval> {
        let o = self.open.take()?;
        let dt = self.dt_s;
        let interval = LowRadianceInterval {
            phase: o.phase,
            start_tick: o.start_tick,
            end_tick: o.end_tick,
            start_t_s: o.start_tick as f64 * dt,
            end_t_s: o.end_tick as f64 * dt,
            duration_s: (o.end_tick - o.start_tick + 1) as f64 * dt,
            start_position_est_ned_m: o.start_est,
            end_position_est_ned_m: o.end_est,
            start_position_true_ned_m: o.start_true,
            end_position_true_ned_m: o.end_true,
            min_radiance_w_m2_sr_nm: o.min,
            mean_radiance_w_m2_sr_nm: o.sum / o.n as f64,
            samples: o.n,
            closed_by: why,
        };
        self.closed.push(interval.clone());
        Some(interval)
    }

    pub fn closed(&self) -> &[LowRadianceInterval] {
        &self.closed
    }
}
