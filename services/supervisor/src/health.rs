//! Sensor health watchdog: silent, frozen and non-finite sensors (hardware failure, thesis 3.3).
//!
//! Inputs, per tick and per sensor: `Option<Vec<f64>>` — `Some(values)` when a sample arrived this
//! tick (batched samples concatenated, e.g. 4 IMU samples × 3 axes), `None` otherwise; and the true
//! speed of the vehicle (m/s). Output: the failures that start this tick.
//!
//! Three checks, each with its own timeout per sensor ([`crate::SensorWatch`]); time is counted in
//! ticks, a timeout of T s being ⌈T/Δt⌉ ticks, and a condition that started at tick s fails at the
//! first tick k with k − s > ⌈T/Δt⌉ (it has then lasted strictly longer than T):
//!
//! - **silent**: s = the tick of the last sample (tick 0 before the first one);
//! - **non-finite**: s = the first tick of an unbroken run of samples containing NaN/inf (a finite
//!   sample ends the run);
//! - **frozen**: s = the tick at which the current, bit-identical values first arrived; the run is
//!   reset by a different sample and by any tick where the vehicle does not move (true speed below
//!   `moving_speed_min_mps`), so only a sensor that repeats itself while the vehicle moves fails.
//!   Evaluated only when a sample arrives (a sensor that stops sending is silent, not frozen).
//!
//! A failure is reported once; the sensor is considered healthy again (and may fail again) after
//! a finite sample that is not frozen arrives. Checks run in the order silent, non-finite, frozen,
//! and the sensors in the fixed order of [`SensorId::ALL`], so reports are deterministic.
//!
//! A noise-free sensor model can legitimately repeat itself while the vehicle moves (e.g. a perfect
//! pressure sensor at constant depth): disable the frozen check (`frozen_timeout_s = None`) then.

use serde::{Deserialize, Serialize};

use crate::config::{ticks_for, SensorHealthConfig};

/// The sensors the supervisor watches, in the fixed order of [`SensorId::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorId {
    /// Pressure (depth) sensor.
    Pressure,
    /// Compass.
    Compass,
    /// Doppler velocity log.
    Dvl,
    /// Gyroscope.
    Gyro,
    /// Accelerometer.
    Accelerometer,
    /// USBL acoustic positioning.
    Usbl,
    /// GPS.
    Gps,
    /// Underwater hyperspectral imager.
    Uhi,
}

impl SensorId {
    /// Every sensor, in report order.
    pub const ALL: [SensorId; 8] = [
        SensorId::Pressure,
        SensorId::Compass,
        SensorId::Dvl,
        SensorId::Gyro,
        SensorId::Accelerometer,
        SensorId::Usbl,
        SensorId::Gps,
        SensorId::Uhi,
    ];

    /// The snake_case name used in config paths and messages.
    pub fn name(self) -> &'static str {
        match self {
            SensorId::Pressure => "pressure",
            SensorId::Compass => "compass",
            SensorId::Dvl => "dvl",
            SensorId::Gyro => "gyro",
            SensorId::Accelerometer => "accelerometer",
            SensorId::Usbl => "usbl",
            SensorId::Gps => "gps",
            SensorId::Uhi => "uhi",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// How a sensor failed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorFailure {
    /// No sample for `silent_s` (last sample at `last_sample_tick`, `None` if never).
    Silent {
        /// Time without a sample, s.
        silent_s: f64,
        /// Tick of the last sample.
        last_sample_tick: Option<u64>,
    },
    /// Bit-identical samples for `frozen_s` while the vehicle moved.
    Frozen {
        /// Time the values stayed identical, s.
        frozen_s: f64,
        /// Tick at which the repeated values first arrived.
        since_tick: u64,
    },
    /// Samples with NaN/inf for `non_finite_s`.
    NonFinite {
        /// Time the samples stayed non-finite, s.
        non_finite_s: f64,
        /// Tick of the first non-finite sample.
        since_tick: u64,
    },
}

impl std::fmt::Display for SensorFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SensorFailure::Silent {
                silent_s,
                last_sample_tick: Some(t),
            } => write!(f, "silent for {silent_s:.3} s (last sample at tick {t})"),
            SensorFailure::Silent {
                silent_s,
                last_sample_tick: None,
            } => write!(f, "silent for {silent_s:.3} s (no sample since the start)"),
            SensorFailure::Frozen { frozen_s, since_tick } => write!(
                f,
                "frozen: bit-identical samples for {frozen_s:.3} s while moving (since tick {since_tick})"
            ),
            SensorFailure::NonFinite {
                non_finite_s,
                since_tick,
            } => write!(f, "non-finite (NaN/inf) samples for {non_finite_s:.3} s (since tick {since_tick})"),
        }
    }
}

/// A failure found this tick.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FailureReport {
    pub sensor: SensorId,
    pub failure: SensorFailure,
    pub timeout_s: f64,
}

#[derive(Debug, Clone, Default)]
struct Track {
    last_sample_tick: Option<u64>,
    last_values: Option<Vec<u64>>,
    values_since_tick: u64,
    non_finite_since: Option<u64>,
    failed: bool,
}

/// Per-sensor timeouts in ticks.
#[derive(Debug, Clone, Copy)]
struct WatchTicks {
    silent: Option<(u64, f64)>,
    frozen: Option<(u64, f64)>,
    non_finite: Option<(u64, f64)>,
}

/// The watchdog state of every sensor.
#[derive(Debug, Clone)]
pub(crate) struct SensorHealth {
    dt_s: f64,
    moving_speed_min_mps: f64,
    watch: [WatchTicks; 8],
    tracks: [Track; 8],
}

impl SensorHealth {
    pub fn new(cfg: &SensorHealthConfig, dt_s: f64) -> Self {
        let conv = |t: Option<f64>| t.map(|s| (ticks_for(s, dt_s), s));
        let watch = SensorId::ALL.map(|id| {
            let w = cfg.watch(id);
            WatchTicks {
                silent: conv(w.silent_timeout_s),
                frozen: conv(w.frozen_timeout_s),
                non_finite: conv(w.non_finite_timeout_s),
            }
        });
        Self {
            dt_s,
            moving_speed_min_mps: cfg.moving_speed_min_mps,
            watch,
            tracks: Default::default(),
        }
    }

    /// Update with this tick's arrivals; return the failures that start this tick.
    pub fn update(
        &mut self,
        tick: u64,
        arrivals: &[(SensorId, Option<&Vec<f64>>); 8],
        speed_mps: f64,
    ) -> Vec<FailureReport> {
        let moving = speed_mps >= self.moving_speed_min_mps;
        let dt = self.dt_s;
        let mut out = Vec::new();
        for (id, sample) in arrivals.iter() {
            let i = id.index();
            let w = self.watch[i];
            let tr = &mut self.tracks[i];
            let mut found: Option<(SensorFailure, f64)> = None;
            let mut frozen_now = false;
            if !moving {
                // Standing still: identical samples are expected, restart the frozen run.
                tr.values_since_tick = tick;
            }
            if let Some(values) = sample {
                tr.last_sample_tick = Some(tick);
                if values.iter().all(|v| v.is_finite()) {
                    tr.non_finite_since = None;
                    let bits: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
                    let same = tr.last_values.as_ref() == Some(&bits);
                    if same && moving {
                        if let Some((limit, timeout_s)) = w.frozen {
                            let held = tick - tr.values_since_tick;
                            if held > limit {
                                frozen_now = true;
                                found = Some((
                                    SensorFailure::Frozen {
                                        frozen_s: held as f64 * dt,
                                        since_tick: tr.values_since_tick,
                                    },
                                    timeout_s,
                                ));
                            }
                        }
                    } else if !same {
                        tr.values_since_tick = tick;
                        tr.last_values = Some(bits);
                    }
                } else {
                    tr.non_finite_since.get_or_insert(tick);
                }
            }
            // Silent.
            if let Some((limit, timeout_s)) = w.silent {
                let last = tr.last_sample_tick.unwrap_or(0);
                let held = tick - last;
                if held > limit {
                    found = Some((
                        SensorFailure::Silent {
                            silent_s: held as f64 * dt,
                            last_sample_tick: tr.last_sample_tick,
                        },
                        timeout_s,
                    ));
                }
            }
            // Non-finite (takes precedence over frozen; silent takes precedence over both).
            if let (Some(since), Some((limit, timeout_s))) = (tr.non_finite_since, w.non_finite) {
                let held = tick - since;
                let silent_found = matches!(found, Some((SensorFailure::Silent { .. }, _)));
                if held > limit && !silent_found {
                    found = Some((
                        SensorFailure::NonFinite {
                            non_finite_s: held as f64 * dt,
                            since_tick: since,
                        },
                        timeout_s,
                    ));
                }
            }
            match found {
                Some((failure, timeout_s)) => {
                    if !tr.failed {
                        tr.failed = true;
                        out.push(FailureReport {
                            sensor: *id,
                            failure,
                            timeout_s,
                        });
                    }
                }
                None => {
                    // Healthy again once a finite, non-frozen sample arrived.
                    let good_sample =
                        sample.is_some() && tr.non_finite_since.is_none() && !frozen_now;
                    if good_sample {
                        tr.failed = false;
                    }
                }
            }
        }
        out
    }
}
