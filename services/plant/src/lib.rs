//! # floe-plant — the REMUS 100 in 6 DOF under a sea-ice field
//!
//! The pure core of floe's plant service: the vehicle model of the thesis ("Navigation
//! techniques for underwater vehicles in polar regions", NTNU 2020), section 2.5 and
//! Appendix A, integrated with fixed-step RK4, under an ice field that is generated (seeded)
//! or read from a text grid, with hull–ice contact detection.
//!
//! **Architecture invariant:** this crate knows nothing about the bus, files, clocks or
//! environment variables; all randomness comes from seeded ChaCha8 streams held in the state.
//! The optional `shell` feature (the bus shell) is the only part that may touch I/O.
//!
//! | module | what |
//! |---|---|
//! | [`config`] | [`PlantConfig`] with [`PlantConfig::remus100_thesis`], validation |
//! | [`vehicle`] | kinematics eq. 2.21-2.31, M_RB, M_A, C_RB, C_A, D, g (eq. 2.32, App. A) |
//! | [`actuators`] | propeller and fins eq. 2.33-2.39, saturation, rate limits, lags, power |
//! | [`current`] | ocean current: constant or Gauss–Markov |
//! | [`integrate`] | RK4 sub-step, angle wrapping |
//! | [`ice`] | [`IceField`]: flat, gridded, generated ([`ice::generator`]), text grid ([`ice::gridfile`]) |
//! | [`collision`] | hull clearance, [`CollisionEvent`] |
//! | [`plant`] | [`Plant`]: `new` / `step`, [`PlantOutputs`] |
//! | [`manoeuvre`] | steady speed ↔ shaft speed, open-loop runs, turning circle measurements |
//! | [`rng`] | seed derivation (SplitMix64) and samplers |
//!
//! **Clock:** `step(0, _)` publishes the initial state; `step(k ≥ 1, cmd)` integrates over
//! [(k−1)Δt, kΔt] with the command the controller computed at tick k−1.
//!
//! **Frames and units:** NED earth frame, body x forward / y starboard / z down, ZYX Euler
//! angles (φ roll, θ pitch nose-up positive, ψ yaw), SI units, radians, shaft speed in rev/s.
//!
//! **Open-loop behaviour of the thesis model** (found by the tests, kept as printed): the
//! model has no hull lift, so the Munk moment of C_A (eq. A.5, (A₃₃ − A₁₁)uw = 34.57 uw)
//! outweighs the fins' restoring moment (k x_fin u w = −6.78 uw). Open loop, with level fins
//! and the 1.3 m/s shaft speed, the buoyant vehicle (B − W = 7 N) settles nose-down at
//! θ = −14.7°, diving at 0.13 m/s at u = 0.77 m/s, with a ±0.3° pitch limit cycle (period
//! ≈ 7 s); the straight course is unstable in yaw (the propeller roll torque starts a ≈ 30 m
//! spiral). The thesis' autopilots (Table C.1) must close these loops; the manoeuvre tests
//! isolate what they measure accordingly (see `tests/physics.rs`).

pub mod actuators;
pub mod collision;
pub mod config;
pub mod current;
pub mod error;
pub mod ice;
pub mod integrate;
pub mod manoeuvre;
pub mod plant;
pub mod rng;
pub mod vehicle;

#[cfg(feature = "shell")]
pub mod shell;

pub use actuators::{ActuatorCommand, ActuatorState, SaturationFlags};
pub use collision::CollisionEvent;
pub use config::{
    ActuatorConfig, ConfigError, CurrentConfig, DampingConfig, EnvironmentConfig, FinConfig,
    HullConfig, PlantConfig, PowerModel, PropellerConfig, VehicleConfig,
};
pub use error::PlantError;
pub use ice::generator::{GeneratedIce, IceConfig};
pub use ice::{Extent, IceError, IceField, IceGrid, IceMesh, IceSource, OutsidePolicy};
pub use plant::{InitialState, Plant, PlantOutputs, SubstepTruth};

/// Work load for an external benchmark (no clock in here): runs the thesis plant for `n`
/// ticks in open water from the thesis initial state (15 m, 1.3 m/s), with a command that
/// alternates the rudder ±5° every 500 ticks, and returns a checksum of the final state
/// (N + E + D + ψ) so the work cannot be optimised away. Time it from outside:
/// 1000 s of simulation = 25 000 ticks (measured ≈ 44 ms of CPU time on the 2-core
/// development VM under load, ≈ 23 000 × real time).
pub fn bench_plant_steps(n: usize) -> f64 {
    let cfg = PlantConfig::remus100_thesis();
    let init = InitialState::thesis(15.0, &cfg);
    let shaft = init.actuators.shaft_rev_s;
    let mut plant = Plant::new(&cfg, IceField::open_water(), init).expect("thesis config is valid");
    let mut checksum = 0.0;
    for k in 0..=n as u64 {
        let rudder = if (k / 500) % 2 == 0 {
            5f64.to_radians()
        } else {
            -5f64.to_radians()
        };
        let cmd = ActuatorCommand {
            shaft_rev_s: shaft,
            delta_s_rad: 0.0,
            delta_r_rad: rudder,
        };
        let o = plant
            .step(k, &cmd)
            .expect("open-water thesis run is well-posed");
        checksum = o.eta[0] + o.eta[1] + o.eta[2] + o.eta[5];
    }
    checksum
}
