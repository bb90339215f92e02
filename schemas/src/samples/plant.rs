//! plant → sensors, supervisor, recorder (and the controller in perfect-state scenarios).

use crate::{codec::BusSample, schema_struct};

schema_struct! {
    /// The true state at the end of one plant sub-step (for the 100 Hz IMU).
    pub struct TruthSubstep {
        /// Sim time [s].
        pub t_s: f64,
        /// η = [N, E, D, φ, θ, ψ]: position [m] NED and Euler angles [rad] (eq. 2.21).
        pub eta: [f64; 6],
        /// ν = [u, v, w, p, q, r]: body velocity [m/s] and body angular rate [rad/s].
        pub nu: [f64; 6],
        /// ν̇: body-frame acceleration [m/s², rad/s²].
        pub nu_dot: [f64; 6],
    }
}

schema_struct! {
    /// A contact between the hull and the ice underside.
    pub struct Collision {
        /// Sim time of contact [s].
        pub t_s: f64,
        /// Contact position [m], NED.
        pub position_ned_m: [f64; 3],
        /// Speed over ground at contact [m/s].
        pub speed_mps: f64,
        /// Angle between the velocity and the ice underside [rad].
        pub impact_angle_rad: f64,
        /// Ice draft at the contact point [m].
        pub draft_m: f64,
    }
}

schema_struct! {
    /// The true vehicle and environment state at tick k (plant service output, every tick).
    pub struct PlantTruth {
        /// Sim time [s] (= k·Δt).
        pub t_s: f64,
        /// η = [N, E, D, φ, θ, ψ]: position [m] NED and Euler angles [rad] (eq. 2.21).
        pub eta: [f64; 6],
        /// ν = [u, v, w, p, q, r]: body velocity [m/s] and angular rate [rad/s], body frame.
        pub nu: [f64; 6],
        /// ν̇: body-frame acceleration [m/s², rad/s²] (what the accelerometer measures, eq. 3.7).
        pub nu_dot: [f64; 6],
        /// Applied (saturated, rate-limited) actuators ξ = [n rev/s, δ_s rad, δ_r rad] (eq. 2.39).
        pub actuators: [f64; 3],
        /// Ice draft at the vehicle [m] below the waterline.
        pub ice_draft_m: f64,
        /// Snow/freeboard above the waterline t_s [m] (eq. 3.5).
        pub snow_m: f64,
        /// True altitude below the ice a = z − t [m] (eq. 3.4).
        pub altitude_m: f64,
        /// Ice draft a configured distance ahead [m] (for a look-ahead sensor), if configured.
        pub draft_ahead_m: Option<f64>,
        /// Ocean current at the vehicle [m/s], NED.
        pub current_ned_mps: [f64; 3],
        /// Ice drift velocity [m/s], NED.
        pub ice_drift_ned_mps: [f64; 3],
        /// Propulsion energy drawn during this tick [J].
        pub energy_tick_j: f64,
        /// Propulsion energy drawn since the start [J].
        pub energy_total_j: f64,
        /// Hull–ice contacts that began during this tick.
        pub collisions: Vec<Collision>,
        /// Truth at the end of each sub-step of this tick, in time order (empty at tick 0).
        pub substeps: Vec<TruthSubstep>,
    }
}

impl BusSample for PlantTruth {
    const NAME: &'static str = "PlantTruth";
    const SENDER: &'static str = "plant";
    const TOPIC: &'static str = "truth";
    const RATE: &'static str = "every tick";
}
