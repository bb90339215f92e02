//! estimator → controller, supervisor, recorder.

use crate::{codec::BusSample, schema_struct};

schema_struct! {
    /// The navigation estimate at tick k (estimator service output, every tick): the 12-state
    /// output of the thesis' "Signal syntheses" (9 EKF states + gyro rates).
    pub struct StateEstimate {
        /// Sim time [s].
        pub t_s: f64,
        /// η̂ = [N, E, D, φ, θ, ψ]: position [m] NED, Euler angles [rad].
        pub eta: [f64; 6],
        /// ν̂ = [u, v, w, p, q, r]: body velocity [m/s] (EKF) and gyro rates [rad/s].
        pub nu: [f64; 6],
        /// Diagonal of the state covariance P, in state order [N E D φ θ ψ u v w (+ biases)],
        /// units squared.
        pub cov_diag: Vec<f64>,
        /// Estimated gyro bias [rad/s] (aided mode only).
        pub gyro_bias: Option<[f64; 3]>,
        /// Estimated accelerometer bias [m/s²] (aided mode only).
        pub accel_bias: Option<[f64; 3]>,
        /// True when the controller is fed the plant's true state instead (perfect-state runs).
        pub perfect_state: bool,
    }
}

impl BusSample for StateEstimate {
    const NAME: &'static str = "StateEstimate";
    const SENDER: &'static str = "estimator";
    const TOPIC: &'static str = "estimate";
    const RATE: &'static str = "every tick";
}
