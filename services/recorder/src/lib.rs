//! # floe-recorder — the recorder observer: every bus sample as Rerun data
//!
//! The recorder turns each complete tick of a run into Rerun data on the `tick` and
//! `sim_time` timelines: the 3D scene in NED (the ice underside coloured by draft, the true
//! and estimated trajectories and poses, the hull, waypoints with their acceptance circles,
//! collisions, the LOS look-ahead beam, the MPC's predicted altitude), the time series grouped
//! like the thesis' figures (Fig. 4.1–4.6, 4.12–4.18, 4.21–4.24), a text log of events and a
//! default blueprint. It saves an `.rrd` file and, when asked, streams to a running viewer
//! over gRPC.
//!
//! Two ways in, one recorder: [`Recorder`] is a [`floe_bus::TickSink`] (in-process runs and
//! `floe replay` feed it directly), and [`run_observer`] is the observer participant of a
//! distributed run — its own process, read-only on the bus, joined through
//! `Roster::observers`.
//!
//! **Architecture invariant:** the recorder only reads. It never publishes a sample, so a run
//! with and without it has the same digest. Like the service shells, it is a thin layer over
//! the schemas: it decodes samples, it computes no physics beyond the display's errors and
//! frame conversions ([`ned`]).

pub mod blueprint;
pub mod config;
pub mod in_order;
pub mod ned;
pub mod observer;
pub mod output;
pub mod recorder;
pub mod series;

pub use blueprint::default_blueprint;
pub use config::{RecorderConfig, MAX_MESH_SIDE};
pub use observer::{run_observer, ObserverExit};
pub use output::{open, viewer_url, Opened, Outputs};
pub use recorder::{Recorder, RecorderStats, KEYS, SIM_TIME, TICK};

/// The name of the recorder on the bus (the roster's observer).
pub const RECORDER: &str = "recorder";

/// Errors of the recorder. None of them stops a run: the CLI reports them and the run goes on.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("tick {tick}: no `{key}` sample")]
    MissingSample { tick: u64, key: &'static str },
    #[error("tick {tick}: `{key}` does not decode: {error}")]
    BadSample {
        tick: u64,
        key: &'static str,
        error: floe_schemas::CodecError,
    },
    #[error("ice mesh: {0}")]
    Ice(String),
    #[error("recording file {}: {reason}", path.display())]
    File {
        path: std::path::PathBuf,
        reason: String,
    },
    #[error("{0}")]
    Viewer(String),
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    #[error("rerun serialisation: {0}")]
    Serialise(#[from] rerun::SerializationError),
}
