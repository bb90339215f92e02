//! Fault hooks: per sensor, `fault = { kind = "silent" | "freeze" | "nan", from_s = t }`.
//!
//! From the first sample whose sample time `t_s >= from_s` on:
//!
//! * `silent`: the sensor produces no output (its `Option` is `None`, the IMU's `Vec` is empty);
//! * `freeze`: every sample repeats the values of the last sample before the fault, with the
//!   current sample time (a stuck sensor still sending); if the fault is active from the very
//!   first sample, the first sample's values are the ones that stay frozen;
//! * `nan`: every value of the sample is NaN (sample time stays valid).
//!
//! The noise processes keep running underneath a fault, so a fault changes no other sample.

use serde::{Deserialize, Serialize};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// No output from `from_s` on.
    Silent,
    /// Repeats the last value from `from_s` on.
    Freeze,
    /// Outputs NaN values from `from_s` on.
    Nan,
}

/// A fault of one sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    /// What goes wrong.
    pub kind: FaultKind,
    /// Sample time from which on it goes wrong, s.
    pub from_s: f64,
}

/// A measurement sample a fault can act on.
pub trait Sample: Clone {
    /// Replaces the sample time.
    fn set_t_s(&mut self, t_s: f64);
    /// Sets every value (not the sample time) to NaN.
    fn fill_nan(&mut self);
}

/// The fault state of one sensor: the configured fault and the last good sample.
#[derive(Debug, Clone)]
pub struct FaultHook<T: Sample> {
    fault: Option<FaultConfig>,
    frozen: Option<T>,
}

impl<T: Sample> FaultHook<T> {
    /// A hook for the optional fault.
    pub fn new(fault: Option<FaultConfig>) -> Self {
        Self {
            fault,
            frozen: None,
        }
    }

    /// The output for the measurement `m` taken at `t_s`.
    pub fn apply(&mut self, t_s: f64, m: T) -> Option<T> {
        match self.fault {
            Some(f) if t_s >= f.from_s => match f.kind {
                FaultKind::Silent => None,
                FaultKind::Nan => {
                    let mut m = m;
                    m.fill_nan();
                    Some(m)
                }
                FaultKind::Freeze => {
                    let mut out = self.frozen.get_or_insert(m).clone();
                    out.set_t_s(t_s);
                    Some(out)
                }
            },
            _ => {
                if matches!(
                    self.fault,
                    Some(FaultConfig {
                        kind: FaultKind::Freeze,
                        ..
                    })
                ) {
                    self.frozen = Some(m.clone());
                }
                Some(m)
            }
        }
    }
}
