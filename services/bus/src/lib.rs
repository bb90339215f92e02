//! # floe-bus — the lockstep participant protocol and clock
//!
//! One semantics, two transports: [`run_in_process`] steps every participant in one process
//! (tests, Monte Carlo), [`zenoh_bus`] runs each participant as its own process over Zenoh
//! with the clock in the `floe` process. Both hand each participant the same input bytes, so
//! both give the same [`RunDigest`].
//!
//! **Architecture invariant:** this crate knows the envelope and the roster, never the
//! physics: payloads are opaque bytes to it. It is the only crate besides the CLI that touches
//! Zenoh.

pub mod digest;
pub mod engine;
pub mod error;
pub mod inbox;
pub mod inprocess;
pub mod participant;
pub mod roster;
pub mod zenoh_bus;

pub use digest::RunDigest;
pub use engine::{
    ClockDeliveries, NullSink, Offer, Rejections, RunSummary, SampleStore, SampleView,
    TickCollector, TickSample, TickSamples, TickSink,
};
pub use error::{BusError, StepError};
pub use inprocess::run_in_process;
pub use participant::{Inputs, Output, Participant};
pub use roster::{input_tick, InputSpec, ParticipantSpec, Roster};
pub use zenoh_bus::{
    empty_summary, mesh_clock_zid, one_zenoh_runtime, open_clock_session, open_session, run_clock,
    run_clock_on, run_participant, zenoh_runtime_set_here, BusOptions, ClockConfig, NoWatchdog,
    ParticipantExit, Watchdog, BATCH_TICKS, BATCH_TOPIC, CLOCK, GRANT_WINDOW,
    PARTICIPANT_JOIN_GRACE, ZENOH_RUNTIME_ENV, ZENOH_RUNTIME_LAYOUT,
};
pub mod testkit;
