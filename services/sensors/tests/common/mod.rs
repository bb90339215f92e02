//! Shared helpers for the integration tests: truth inputs and streaming statistics.
#![allow(dead_code)]

pub mod wmm_coefficients;
pub mod wmm_reference;

use floe_sensors::{SensorInputs, SubstepTruth};

/// A constant truth: vehicle at `eta` with velocity `nu` and acceleration `nu_dot`, at tick
/// `tick` of `dt_s`, with `substeps` IMU sub-steps.
#[derive(Debug, Clone)]
pub struct Truth {
    pub dt_s: f64,
    pub substeps: usize,
    pub eta: [f64; 6],
    pub nu: [f64; 6],
    pub nu_dot: [f64; 6],
    pub ice_draft_m: f64,
    pub altitude_m: f64,
    pub draft_ahead_m: Option<f64>,
    pub ice_drift_ned_mps: [f64; 3],
}

impl Truth {
    /// Level, heading north, at 10 m depth under 2 m of ice (altitude 8 m), still.
    pub fn still() -> Self {
        Self {
            dt_s: 0.04,
            substeps: 4,
            eta: [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
            nu: [0.0; 6],
            nu_dot: [0.0; 6],
            ice_draft_m: 2.0,
            altitude_m: 8.0,
            draft_ahead_m: Some(2.5),
            ice_drift_ned_mps: [0.0; 3],
        }
    }

    /// The inputs of tick `k`: time `k·Δt`, sub-steps at `k·Δt + (i+1)·Δt/n` (sim time is an
    /// integer count, never a float sum).
    pub fn inputs(&self, k: u64) -> SensorInputs {
        let t = k as f64 * self.dt_s;
        SensorInputs {
            t_s: t,
            eta: self.eta,
            nu: self.nu,
            nu_dot: self.nu_dot,
            ice_draft_m: self.ice_draft_m,
            altitude_m: self.altitude_m,
            draft_ahead_m: self.draft_ahead_m,
            ice_drift_ned_mps: self.ice_drift_ned_mps,
            substeps: (0..self.substeps)
                .map(|i| SubstepTruth {
                    t_s: t + (i + 1) as f64 * self.dt_s / self.substeps as f64,
                    eta: self.eta,
                    nu: self.nu,
                    nu_dot: self.nu_dot,
                })
                .collect(),
        }
    }
}

/// Streaming mean, variance and lag-1 autocorrelation of a sampled channel.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    n: u64,
    sum: f64,
    sum_sq: f64,
    sum_lag: f64,
    prev: Option<f64>,
}

impl Stats {
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        self.sum_sq += x * x;
        if let Some(p) = self.prev {
            self.sum_lag += x * p;
        }
        self.prev = Some(x);
    }

    pub fn n(&self) -> u64 {
        self.n
    }

    pub fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }

    pub fn std(&self) -> f64 {
        let m = self.mean();
        (self.sum_sq / self.n as f64 - m * m).sqrt()
    }

    /// Lag-1 autocorrelation ρ̂₁ = (mean of x_k x_{k−1} − mean²) / variance.
    pub fn lag1(&self) -> f64 {
        let m = self.mean();
        let var = self.sum_sq / self.n as f64 - m * m;
        (self.sum_lag / (self.n - 1) as f64 - m * m) / var
    }

    /// The Gauss–Markov μ = −ln ρ̂₁ / h, 1/s, for sample interval `h_s`.
    pub fn mu_per_s(&self, h_s: f64) -> f64 {
        -self.lag1().ln() / h_s
    }
}
