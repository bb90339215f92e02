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
//! * [`mpc`] — the altitude MPC, eq. 3.11, Table 4.3, a sequential QP: solved directly where no
//!   soft depth bound binds, on Clarabel where one does.
//! * [`preview`] — the look-ahead ice-draft store for the preview MPC.
//! * [`controller`] — [`Controller::new`] / [`Controller::step`] composing all of the above.
//!
//! Inputs per tick: state estimate η = [N, E, D, φ, θ, ψ], ν = [u, v, w, p, q, r]; UHI sample
//! (radiance, altitude); ice draft; look-ahead draft; mission command. Output: the actuator command
//! ξ = [n (rev/s), δ_s, δ_r (rad)] (eq. 2.39) with references, modes, events and diagnostics.
//!
//! ## Choices and deviations from the thesis (each documented where it is implemented)
//!
//! * **Speed law sign and units** ([`autopilot`], [`config::SpeedConfig`]): eq. 2.40 as printed
//!   (n = k_p(U − U_d) + …) is positive feedback; the law uses U_d − U. Table C.1's 300/100/1 are
//!   read as rpm gains (÷60 → rev/s); the third value is a derivative gain on the measured dU/dt.
//! * **Heading, pitch, altitude laws** (eq. 2.41–2.43) are used as printed: with the plant's
//!   actuator signs (x_fin < 0: +δ_r → N < 0, +δ_s → M < 0, nose down) they are stable.
//! * **MPC cost** ([`mpc`]): stage costs on the predicted states k = 1..N (eq. 2.8 sums
//!   k = 0..N−1, which leaves the last move without effect); Q_x must be 0 (no surge reference).
//!   Depth limits are soft (slacks, heavily penalised); |q| and |θ| limits are hard.
//! * **MPC discretisation**: exact for a pitch rate held over T; solved as a sequential QP
//!   (≤ `sqp_max_iterations` QPs). Each QP is first solved over the pitch rates alone, with their
//!   bounds held by an active-set method (the direct path), and goes to Clarabel, in the sparse
//!   (non-condensed) form, where that answer breaks a soft depth bound.
//! * **θ_d from the MPC** ([`config::ThetaDMode`]): `integrate` (thesis, default) integrates q
//!   from the measured pitch; on the floe plant with the Table C.1 pitch gains it runs away in a
//!   closed-loop altitude step (θ_d keeps integrating while the pitch loop lags: a ±15°
//!   oscillation). `reference_state` (the MPC plans from θ_d itself) with `heave_filter_s = 5`
//!   (offset-free heave estimate) settles cleanly; both are options.
//! * **Crab angle** ([`config::LosConfig::crab_filter_s`]): eq. 2.47's β = asin(v/U) unfiltered
//!   (default) gives a ±1° heading limit cycle on the floe plant; a 5 s low-pass removes it.
//! * **Beyond the thesis** (options, off in the thesis constructors): pitch-dependent minimum
//!   altitude (section 4.5), MPC altitude floor, preview MPC from a look-ahead draft sensor.
//! * **Mission phases**: Descent/Return use the commanded target depth if any, else the survey
//!   law; Abort holds the commanded depth (else the depth at the abort); Return/Abort follow the
//!   return route from the current estimate, or hold the heading when it is empty; the MPC runs in
//!   Survey only.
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
    PitchController, SpeedConfig, ThetaDMode, UhiLawConfig, VerticalConfig, THESIS_WAYPOINTS_NE_M,
};
pub use controller::{
    ActuatorCommand, Controller, ControllerEvent, ControllerInitial, ControllerInputs,
    ControllerOutputs, LookAheadSample, LosState, MissionCommand, MissionPhase, MpcDiagnostics,
    PitchRefSource, References, RouteKind, Saturation, StateEstimate, UhiSample, VerticalTarget,
};
pub use error::{ConfigError, ControllerError};
pub use mpc::{bench_mpc, MpcPoint, MpcStatus};
pub use uhi_law::{LowRadianceInterval, UhiLawOutput, UhiMode};

/// Wraps an angle to (−π, π] \[rad\]: x − 2π·k with `rem_euclid`, exact for the Python port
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
        for (x, y) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (1.5 * PI, -0.5 * PI),
            (-0.1, -0.1),
            (7.0, 7.0 - 2.0 * PI),
        ] {
            assert!(
                (wrap_pi(x) - y).abs() < 1e-12,
                "{x} -> {} expected {y}",
                wrap_pi(x)
            );
        }
    }
}

#[cfg(feature = "shell")]
pub mod shell;
