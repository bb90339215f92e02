//! The plant's typed errors. All are fatal for the run (the caller stops the clock and
//! reports them); after an error the plant's state is left as it was before the failing
//! tick. Non-fatal events (actuator saturation, ice contact) are reported in the outputs.

use thiserror::Error;

use crate::config::ConfigError;
use crate::ice::IceError;

/// Errors of [`crate::Plant`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlantError {
    /// The configuration is out of range.
    #[error("plant config: {0}")]
    Config(#[from] ConfigError),
    /// The initial state is not usable.
    #[error("plant initial state: {field} = {value}: expected {expected}")]
    InitialState {
        /// Field, e.g. `eta[4]` or `actuators.delta_r_rad`.
        field: String,
        /// The value.
        value: f64,
        /// Allowed range.
        expected: String,
    },
    /// `step` was called with a tick other than the next one.
    #[error("plant: tick {got} out of order: expected tick {expected} (ticks run 0, 1, 2, ... without gaps)")]
    TickOutOfOrder {
        /// The tick the plant expected.
        expected: u64,
        /// The tick it was given.
        got: u64,
    },
    /// A command value was NaN or infinite.
    #[error("plant, tick {tick}: actuator command {field} = {value} is not finite")]
    NonFiniteCommand {
        /// Tick of the step.
        tick: u64,
        /// `shaft_rev_s`, `delta_s_rad` or `delta_r_rad`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The integrated state became NaN or infinite.
    #[error("plant, tick {tick}, sub-step {substep}: state became non-finite: eta = {eta:?}, nu = {nu:?}")]
    NonFiniteState {
        /// Tick of the step.
        tick: u64,
        /// Sub-step index within the tick (0-based).
        substep: u32,
        /// η = [N, E, D, φ, θ, ψ] after the sub-step.
        eta: [f64; 6],
        /// ν = [u, v, w, p, q, r] after the sub-step.
        nu: [f64; 6],
    },
    /// |θ| exceeded the configured limit (T_Θ, eq. 2.29, is singular at ±90°).
    #[error(
        "plant, tick {tick}, sub-step {substep}: pitch {:.2} deg exceeds the limit ±{:.2} deg (Euler kinematics eq. 2.29 are singular at ±90 deg); eta = {eta:?}",
        theta_rad.to_degrees(), limit_rad.to_degrees()
    )]
    PitchLimit {
        /// Tick of the step.
        tick: u64,
        /// Sub-step index.
        substep: u32,
        /// Pitch θ \[rad\].
        theta_rad: f64,
        /// The limit \[rad\].
        limit_rad: f64,
        /// η after the sub-step.
        eta: [f64; 6],
    },
    /// An ice lookup failed (the vehicle or a look-ahead point left the map).
    #[error("plant, tick {tick}: ice lookup for {what}: {source}")]
    Ice {
        /// Tick of the step.
        tick: u64,
        /// Which lookup: the vehicle, a hull point, the look-ahead point.
        what: String,
        /// The ice error.
        source: IceError,
    },
}
