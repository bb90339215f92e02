//! controller → plant (the delayed edge: applied at tick k+1), supervisor, recorder.

use crate::{codec::BusSample, samples::common::EventRecord, schema_enum, schema_struct};

schema_enum! {
    /// The UHI altitude law's mode (thesis section 3.3.4, eq. 3.10).
    pub enum AltitudeMode {
        /// L ≤ L_min: move closer to the ice.
        Approach,
        /// L > L_min: back away from the ice.
        Retreat,
        /// The law asked for less than a_des^min and is held there.
        HeldAtMinimum,
        /// Not under the UHI law (depth hold, abort, descent).
        DepthHold,
    }
}

schema_enum! {
    /// Outcome of one MPC solve.
    pub enum MpcStatus {
        /// Solved to optimality.
        Solved,
        /// Infeasible: the PID altitude loop took over for this step.
        Infeasible,
        /// Iteration budget exceeded: fell back to the PID loop.
        BudgetExceeded,
        /// Solver failure: fell back to the PID loop.
        Failed,
    }
}

schema_struct! {
    /// Diagnostics of the altitude MPC solve at this tick (thesis section 3.4, Table 4.3).
    pub struct MpcDiagnostics {
        /// Solve outcome.
        pub status: MpcStatus,
        /// Interior-point iterations, summed over the sequential-QP passes (0 for a pass whose
        /// unconstrained optimum satisfies every bound: no interior-point solve).
        pub iterations: u32,
        /// Sequential-QP passes.
        pub sqp_passes: u32,
        /// First move: pitch rate q [rad/s].
        pub first_move_q_radps: f64,
        /// MPC inputs: surge u [m/s], altitude â [m], pitch θ [rad], desired altitude a_d [m].
        pub inputs: [f64; 4],
        /// Predicted altitude over the horizon [m].
        pub predicted_altitude_m: Vec<f64>,
        /// Predicted pitch over the horizon [rad].
        pub predicted_pitch_rad: Vec<f64>,
        /// Fallbacks to the PID loop since the start.
        pub fallbacks_total: u64,
    }
}

schema_struct! {
    /// Controller output at tick k (every tick): the actuator command, its references and state.
    pub struct ControlOutput {
        /// Sim time [s].
        pub t_s: f64,
        /// Commanded ξ = [n rev/s, δ_s rad, δ_r rad] (eq. 2.39), applied by the plant at k+1.
        pub command: [f64; 3],
        /// Desired heading ψ_d [rad] (eq. 2.47).
        pub desired_heading_rad: f64,
        /// Desired pitch θ_d [rad] (eq. 2.42 or the MPC).
        pub desired_pitch_rad: f64,
        /// Desired altitude a_d [m] (eq. 3.10), NaN when not under the UHI law.
        pub desired_altitude_m: f64,
        /// Desired depth [m] (= a_d + t in altitude mode, eq. 2.44).
        pub desired_depth_m: f64,
        /// Desired speed U_d [m/s].
        pub desired_speed_mps: f64,
        /// The UHI law's mode.
        pub mode: AltitudeMode,
        /// Index (0-based) of the waypoint being steered to.
        pub active_waypoint: u32,
        /// LOS cross-track error e [m] (eq. 2.46).
        pub cross_track_m: f64,
        /// LOS look-ahead point [N, E] [m], NED.
        pub lookahead_point_ne_m: [f64; 2],
        /// True when the UHI law asks for an altitude below a_des^min (L_min vs a_min conflict).
        pub altitude_conflict: bool,
        /// MPC diagnostics when the MPC ran this tick.
        pub mpc: Option<MpcDiagnostics>,
        /// Events of this tick (waypoint reached, mode change, low-radiance interval closed).
        pub events: Vec<EventRecord>,
    }
}

impl BusSample for ControlOutput {
    const NAME: &'static str = "ControlOutput";
    const SENDER: &'static str = "controller";
    const TOPIC: &'static str = "command";
    const RATE: &'static str = "every tick (MPC every 0.2 s)";
}
