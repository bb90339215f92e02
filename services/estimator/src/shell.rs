//! The estimator's bus shell: decodes the sensor frame of tick k, runs the EKF, publishes the
//! 12-state estimate. The only file of this crate that knows the bus.
//!
//! Roster inputs (in this order): `[0]` sensors/measurements (SensorFrame), `[1]` plant/truth
//! (PlantTruth; read only in perfect-state runs, where the "estimate" is the truth, thesis
//! Fig. 4.7). Output: `estimate` (StateEstimate) every tick.

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_schemas::{PlantTruth, SensorFrame, StateEstimate};

use crate::{
    Estimate, Estimator, EstimatorConfig, EstimatorError, EstimatorInputs, ImuSample,
    InitialEstimate, PositionFix, Timed,
};

/// The estimator as a lockstep participant.
pub struct EstimatorShell {
    /// None in perfect-state runs.
    ekf: Option<Estimator>,
}

impl EstimatorShell {
    /// An EKF-driven estimator, or (`perfect_state`) one that passes the truth through.
    pub fn new(
        cfg: &EstimatorConfig,
        initial: InitialEstimate,
        perfect_state: bool,
    ) -> Result<Self, EstimatorError> {
        let ekf = if perfect_state {
            None
        } else {
            Some(Estimator::new(cfg, initial)?)
        };
        Ok(EstimatorShell { ekf })
    }
}

/// Maps a sensor frame to the EKF's inputs (USBL preferred over GPS when both arrive).
pub fn ekf_inputs(f: &SensorFrame) -> EstimatorInputs {
    let fix = f.usbl.as_ref().or(f.gps.as_ref()).map(|p| PositionFix {
        t_s: p.t_s,
        ned_m: p.ned_m,
        sigma_m: p.sigma_m,
    });
    EstimatorInputs {
        imu: f
            .imu
            .iter()
            .map(|s| ImuSample {
                t_s: s.t_s,
                gyro_radps: s.gyro_radps,
                accel_mps2: s.accel_mps2,
            })
            .collect(),
        depth: f.depth.as_ref().map(|s| Timed {
            t_s: s.t_s,
            value: s.value,
        }),
        heading: f.heading.as_ref().map(|s| Timed {
            t_s: s.t_s,
            value: s.value,
        }),
        dvl: f.dvl.as_ref().map(|s| Timed {
            t_s: s.t_s,
            value: s.value,
        }),
        position_fix: fix,
    }
}

/// Maps the EKF's estimate to the bus sample.
pub fn estimate_sample(e: &Estimate) -> StateEstimate {
    StateEstimate {
        t_s: e.t_s,
        eta: e.eta,
        nu: e.nu,
        cov_diag: e.cov_diag.clone(),
        gyro_bias: e.gyro_bias_radps,
        accel_bias: e.accel_bias_mps2,
        perfect_state: false,
    }
}

impl Participant for EstimatorShell {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let sample = match &mut self.ekf {
            None => {
                let t: PlantTruth = inputs.require(1)?;
                StateEstimate {
                    t_s: t.t_s,
                    eta: t.eta,
                    nu: t.nu,
                    cov_diag: vec![0.0; 9],
                    gyro_bias: None,
                    accel_bias: None,
                    perfect_state: true,
                }
            }
            Some(ekf) => {
                let frame: SensorFrame = inputs.require(0)?;
                let e = ekf
                    .step(tick, &ekf_inputs(&frame))
                    .map_err(|e| StepError::Core(e.to_string()))?;
                estimate_sample(&e)
            }
        };
        Ok(vec![Output::of("estimate", &sample, 0)?])
    }
}
