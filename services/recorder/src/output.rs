//! Where a recording goes: an `.rrd` file, a running Rerun viewer over gRPC, or a viewer the
//! recorder starts. A missing viewer is never an error: the recording goes on to the file and
//! the caller gets a note saying why the viewer was left out.

use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use rerun::sink::{FileSink, GrpcSink, LogSink};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::RecorderError;

/// The Rerun viewer's default gRPC port.
pub const DEFAULT_VIEWER_PORT: u16 = 9876;

/// Where to send a recording.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// Write an `.rrd` file here (created or truncated).
    pub rrd: Option<PathBuf>,
    /// Stream to a running viewer: `HOST:PORT`, `PORT`, a `rerun+http://…/proxy` URL, or empty
    /// for 127.0.0.1:9876.
    pub viewer: Option<String>,
    /// The recording id (the run's session, so the viewer groups a run's data).
    pub recording_id: String,
    /// The recording's name in the viewer.
    pub name: String,
}

/// An opened recording stream and what was left out, for the user.
pub struct Opened {
    pub stream: RecordingStream,
    /// One line per destination that was skipped (no viewer listening, no `rerun` on PATH).
    pub notes: Vec<String>,
    /// A live viewer is among the sinks (the recorder then sends its columns more often:
    /// [`crate::Recorder::with_live_viewer`]).
    pub live: bool,
}

/// The `rerun+http://HOST:PORT/proxy` URL and socket address of a viewer address.
pub fn viewer_url(addr: &str) -> Result<(String, SocketAddr), RecorderError> {
    let bad = |why: &str| RecorderError::Viewer(format!("viewer address `{addr}`: {why}"));
    let hostport = if addr.trim().is_empty() {
        format!("127.0.0.1:{DEFAULT_VIEWER_PORT}")
    } else if let Some(rest) = addr
        .strip_prefix("rerun+http://")
        .or_else(|| addr.strip_prefix("rerun+https://"))
        .or_else(|| addr.strip_prefix("rerun://"))
    {
        rest.split('/').next().unwrap_or_default().to_string()
    } else if addr.chars().all(|c| c.is_ascii_digit()) {
        format!("127.0.0.1:{addr}")
    } else {
        addr.to_string()
    };
    let sock = hostport
        .to_socket_addrs()
        .map_err(|e| {
            bad(&format!(
                "{e} (expected HOST:PORT, PORT or rerun+http://HOST:PORT/proxy)"
            ))
        })?
        .next()
        .ok_or_else(|| bad("resolves to no address"))?;
    Ok((format!("rerun+http://{hostport}/proxy"), sock))
}

fn grpc_sink(url: &str) -> Result<GrpcSink, RecorderError> {
    let uri = url
        .parse()
        .map_err(|e| RecorderError::Viewer(format!("viewer URL `{url}`: {e}")))?;
    Ok(GrpcSink::new(uri))
}

/// Starts a Rerun viewer (`rerun` on PATH) listening on the default port and returns its
/// address, or a note saying why it could not be started.
pub fn spawn_viewer() -> Result<String, String> {
    let opts = rerun::SpawnOptions::default();
    rerun::spawn(&opts).map_err(|e| {
        format!(
            "--spawn-viewer: could not start the Rerun viewer ({e}); install it with \
             `pip install rerun-sdk==0.36.3`. Recording to the file only."
        )
    })?;
    Ok(opts.connect_addr().to_string())
}

/// Opens the recording stream with the default blueprint and every reachable destination.
pub fn open(out: &Outputs) -> Result<Opened, RecorderError> {
    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    let mut notes = Vec::new();
    if let Some(path) = &out.rrd {
        let sink = FileSink::new(path.clone()).map_err(|e| RecorderError::File {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        sinks.push(Box::new(sink));
    }
    let mut live = false;
    if let Some(addr) = &out.viewer {
        let (url, sock) = viewer_url(addr)?;
        if TcpStream::connect_timeout(&sock, Duration::from_millis(500)).is_ok() {
            sinks.push(Box::new(grpc_sink(&url)?));
            live = true;
        } else {
            notes.push(format!(
                "--viewer: no Rerun viewer is listening at {sock} (start one with `rerun`); \
                 recording to the file only."
            ));
        }
    }
    // No destination at all: a disabled stream (every log call is a no-op).
    let stream = if sinks.is_empty() {
        RecordingStream::disabled()
    } else {
        RecordingStreamBuilder::new("floe")
            .recording_id(out.recording_id.clone())
            .recording_name(out.name.clone())
            .with_blueprint(crate::default_blueprint())
            .set_sinks(sinks)?
    };
    Ok(Opened {
        stream,
        notes,
        live,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viewer_addresses() {
        let (u, s) = viewer_url("").unwrap();
        assert_eq!(u, "rerun+http://127.0.0.1:9876/proxy");
        assert_eq!(s.port(), 9876);
        assert_eq!(
            viewer_url("9000").unwrap().0,
            "rerun+http://127.0.0.1:9000/proxy"
        );
        assert_eq!(
            viewer_url("rerun+http://127.0.0.1:9877/proxy").unwrap().0,
            "rerun+http://127.0.0.1:9877/proxy"
        );
        let e = viewer_url("no port here").unwrap_err().to_string();
        assert!(e.contains("no port here"), "{e}");
    }
}
