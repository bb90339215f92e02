//! floe-controller: the pure core of the REMUS 100 controller of the floe co-simulation.
//!
//! What it is: guidance, navigation-independent control and the UHI altitude logic of the thesis
//! "Navigation techniques for underwater vehicles in polar regions" (NTNU 2020), chapter 2.6 and
//! sections 3.3–3.4, plus the options its section 4.5 asks for (pitch-dependent safety margin,
//! preview of the ice ahead).
//!
//! * [`los`] — LOS guidance, eq. 2.45–2.47, Table C.2.
//! * [`pid`] — the discrete PID element (exact update formulas, anti-windup).
//! * [`autopilot`] — speed, heading, altitude/depth and pitch loops, eq. 2.40–2.44, Table C.1, with
//!   the sign conventions against the plant's actuators.
//! * [`uhi_law`] — the UHI altitude law, eq. 3.10, Tables 4.1/4.2, low-radiance log.
//! * [`mpc`] — the altitude MPC, eq. 3.11, Table 4.3, a sequential QP on Clarabel.
//! * [`preview`] — the look-ahead ice-draft store for the preview MPC.
//! * [`controller`] — [`Controller::new`] / [`Controller::step`] composing all of the above.
//!
//! Inputs per tick: state estimate η = [N, E, D, φ, θ, ψ], ν = [u, v, w, p, q, r]; UHI sample
//! (radiance, altitude); ice draft; look-ahead draft; mission command. Output: the actuator command
//! ξ = [n (rev/s), δ_s, δ_r (rad)] (eq. 2.39) with references, modes, events and diagnostics.
//!
//! **Architecture invariant:** this library knows nothing about the bus, files, clocks or the
//! environment; `step` is deterministic (no hash-map iteration, no randomness, no threads). The
//! `shell` feature adds the bus binary.

pub mod autopilot;
pub mod config;
pub mod controller;
pub mod error;
pub mod los;
pub mod mpc;
pub mod pid;
pub mod preview;
pub mod uhi_law;

pub use config::{
    ActuatorLimits, AltitudeSource, ControllerConfig, LosConfig, MpcConfig, PiGains, PidGains,
    PitchController, SpeedConfig, UhiLawConfig, VerticalConfig, THESIS_WAYPOINTS_NE_M,
};
pub use controller::{
    ActuatorCommand, Controller, ControllerEvent, ControllerInitial, ControllerInputs,
    ControllerOutputs, LookAheadSample, LosState, MissionCommand, MissionPhase, MpcDiagnostics,
    PitchRefSource, References, RouteKind, Saturation, StateEstimate, UhiSample, VerticalTarget,
};
pub use error::{ConfigError, ControllerError};
pub use mpc::{bench_mpc, MpcPoint, MpcStatus};
pub use uhi_law::{LowRadianceInterval, UhiLawOutput, UhiMode};

/// Wraps an angle to (−π, π] [rad]: x − 2π·k with `rem_euclid`, exact for the Python port
/// (`math.fmod`-free: r = x mod 2π in [0, 2π), then r − 2π if r > π).
pub fn wrap_pi(x: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let r = x.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r - two_pi
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// wrap_pi maps into (−π, π] and preserves the angle modulo 2π.
    #[test]
    fn wrap_table() {
        for (x, y) in [(0.0, 0.0), (PI, PI), (-PI, PI), (3.0 * PI, PI), (1.5 * PI, -0.5 * PI), (-0.1, -0.1), (7.0, 7.0 - 2.0 * PI)] {
            assert!((wrap_pi(x) - y).abs() < 1e-12, "{x} -> {} expected {y}", wrap_pi(x));
        }
    }
}
