//! # floe-schemas — the contract between floe's processes
//!
//! Every sample type that crosses a process boundary lives here, with its key expression
//! (`floe/<session>/<participant>/<topic>`), its rate, its units and frames, and its codec
//! (the bytes of bincode 2.0.1 with fixed-width little-endian integers, by floe's own
//! [`wire`] codec, held to serde's bincode path by the tests). Every payload travels in an
//! [`Envelope`] (schema version, session, sender, topic, tick, sim time in integer nanoseconds,
//! flags, payload).
//!
//! **Architecture invariant:** this crate depends on no other workspace crate and knows nothing
//! about the bus transport; it is plain data and a codec.
//!
//! | type | key | sender → consumers |
//! |---|---|---|
//! | [`PlantTruth`] | `floe/<s>/plant/truth` | plant → sensors, supervisor, recorder |
//! | [`SensorFrame`] | `floe/<s>/sensors/measurements` | sensors → estimator, controller, supervisor |
//! | [`StateEstimate`] | `floe/<s>/estimator/estimate` | estimator → controller, supervisor |
//! | [`ControlOutput`] | `floe/<s>/controller/command` | controller → plant (tick k+1), supervisor |
//! | [`MissionStatus`] | `floe/<s>/supervisor/mission` | supervisor → controller (tick k+1), clock |
//! | [`StepGrant`] | `floe/<s>/clock/step` | clock → everyone |
//! | [`TickJournal`] | `floe/<s>/clock/ticks` | clock → observers (the recorder) |
//! | [`ChainValue`] | `floe/<s>/<chain-i>/value` | test chain only |

pub mod codec;
pub mod describe;
pub mod samples;
pub mod wire;

pub use codec::{
    decode, decode_serde, encode, encode_serde, encoding_schema, key, BusSample, CodecError,
    Envelope, FLAG_END_OF_RUN, MAX_SAMPLE_BYTES, SCHEMA_VERSION,
};
pub use samples::clock::{
    ClockState, JournalSample, JournalTick, OutputBatch, StepGrant, TickJournal,
};
pub use samples::common::{
    EventRecord, NamedValue, PositionFix, ScalarSample, Severity, Vec3Sample,
};
pub use samples::controller::{AltitudeMode, ControlOutput, MpcDiagnostics, MpcStatus};
pub use samples::estimator::StateEstimate;
pub use samples::plant::{Collision, PlantTruth, TruthSubstep};
pub use samples::sensors::{ImuSample, SensorFrame, UhiSample};
pub use samples::supervisor::{AbortReason, MissionPhase, MissionStatus};
pub use samples::testkit::ChainValue;

pub mod golden;

use describe::{Describe, Registry};
use serde::Serialize;

/// One bus sample type as listed in the schema description.
#[derive(Debug, Clone, Serialize)]
pub struct SampleDesc {
    pub name: &'static str,
    pub key: String,
    pub sender: &'static str,
    pub topic: &'static str,
    pub rate: &'static str,
    pub zenoh_encoding: String,
}

fn sample_desc<T: BusSample>() -> SampleDesc {
    SampleDesc {
        name: T::NAME,
        key: key("{session}", T::SENDER, T::TOPIC),
        sender: T::SENDER,
        topic: T::TOPIC,
        rate: T::RATE,
        zenoh_encoding: format!("application/octet-stream;{}", encoding_schema(T::NAME)),
    }
}

/// The complete, language-neutral description of the bus, as checked in at
/// `schemas/schema.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SchemaDescription {
    pub schema_version: u32,
    pub encoding: &'static str,
    pub wire_format: &'static str,
    pub envelope: Vec<(&'static str, &'static str)>,
    pub samples: Vec<SampleDesc>,
    pub types: Registry,
}

/// Builds the description from the Rust types.
pub fn description() -> SchemaDescription {
    let mut reg = Registry::default();
    PlantTruth::collect(&mut reg);
    SensorFrame::collect(&mut reg);
    StateEstimate::collect(&mut reg);
    ControlOutput::collect(&mut reg);
    MissionStatus::collect(&mut reg);
    StepGrant::collect(&mut reg);
    TickJournal::collect(&mut reg);
    OutputBatch::collect(&mut reg);
    ChainValue::collect(&mut reg);
    SchemaDescription {
        schema_version: SCHEMA_VERSION,
        encoding: "bincode 2.0.1, serde, fixed-width little-endian integers",
        wire_format: "f64: 8 B IEEE-754 LE; u8/bool: 1 B; u32: 4 B; u64/i64: 8 B; string: u64 length + UTF-8; \
                      array: items only; vec: u64 count + items; option: u8 tag (0/1) + item; \
                      enum: u32 variant index; struct: fields in order",
        envelope: vec![
            ("schema_version", "u32"),
            ("session", "string"),
            ("sender", "string"),
            ("topic", "string"),
            ("tick", "u64"),
            ("sim_time_ns", "u64"),
            ("flags", "u32"),
            ("payload", "vec<u8>"),
        ],
        samples: vec![
            sample_desc::<PlantTruth>(),
            sample_desc::<SensorFrame>(),
            sample_desc::<StateEstimate>(),
            sample_desc::<ControlOutput>(),
            sample_desc::<MissionStatus>(),
            sample_desc::<StepGrant>(),
            sample_desc::<TickJournal>(),
            sample_desc::<OutputBatch>(),
            sample_desc::<ChainValue>(),
        ],
        types: reg,
    }
}

/// The description as pretty JSON (what `schemas/schema.json` holds).
pub fn description_json() -> String {
    let mut s = serde_json::to_string_pretty(&description()).expect("description serialises");
    s.push('\n');
    s
}
