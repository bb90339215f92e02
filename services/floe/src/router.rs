//! `floe router`: a Zenoh router for deployments where the services are not on one loopback
//! (containers, a lab cluster). It is the zenoh crate's own router (`mode: "router"` in a
//! standard Zenoh JSON5 config), so any Zenoh 1.10 client — every `floe service`, `floe run`
//! and the Python helper — talks to it as it would to `zenohd`, and `zenohd` 1.10 can replace
//! it.
//!
//! With `--session S` the router also follows that run and exits with its status, so that a
//! compose deployment ends when the mission ends: it watches the clock's liveliness token
//! `floe/S/clock/alive` and its grants `floe/S/clock/step`. When the clock's token disappears
//! (the clock process exited, was killed, or lost its link), the router exits with the status
//! `floe run` exits with: 0 if the last grant it saw was `Finished` and the supervisor's
//! `floe/S/supervisor/mission` sample of the latest tick is not in phase `Abort` (a completed
//! mission), 1 otherwise (a `Failed` grant, the clock vanished mid-run, or an aborted
//! mission). A clock that never appears within `--join-timeout` is an error (exit 1).

use std::path::PathBuf;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

use anyhow::Result;
use floe_schemas::{
    decode, BusSample, ClockState, Envelope, MissionPhase, MissionStatus, StepGrant,
};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Options of `floe router`.
#[derive(clap::Args, Clone, Debug)]
pub struct RouterArgs {
    /// A standard Zenoh JSON5 config file with `mode: "router"` and the listen endpoints
    /// (e.g. compose/router.json5).
    #[arg(long)]
    pub config: PathBuf,
    /// Follow this run's clock and exit with the run's status when the clock is gone.
    /// Without it the router runs until it is stopped.
    #[arg(long)]
    pub session: Option<String>,
    /// With `--session`: how long to wait for the clock to appear [s].
    #[arg(long, default_value_t = 60.0)]
    pub join_timeout: f64,
    /// With `--session`: how long to keep routing after the clock is gone [s], so the last
    /// grants reach every client before the router closes.
    #[arg(long, default_value_t = 1.0)]
    pub linger: f64,
}

enum Seen {
    Clock { present: bool },
    Grant(ClockState, String),
    Phase(u64, MissionPhase),
}

/// `floe router`.
pub fn router(a: RouterArgs) -> Result<i32> {
    let config = zenoh::Config::from_file(&a.config)
        .map_err(|e| anyhow::anyhow!("zenoh config {}: {e}", a.config.display()))?;
    let session = zenoh::open(config).wait().map_err(|e| {
        anyhow::anyhow!("opening the Zenoh router with {}: {e}", a.config.display())
    })?;
    eprintln!(
        "floe router: Zenoh router up with {} (zid {})",
        a.config.display(),
        session.zid()
    );
    let Some(s) = a.session.clone() else {
        // Route until stopped (SIGTERM/SIGINT end the process).
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    };
    let (tx, rx) = channel::<Seen>();
    let tx_tokens = tx.clone();
    let _tokens = session
        .liveliness()
        .declare_subscriber(floe_schemas::key(&s, floe_bus::CLOCK, "alive"))
        .history(true)
        .callback(move |sample| {
            let _ = tx_tokens.send(Seen::Clock {
                present: sample.kind() == SampleKind::Put,
            });
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("watching the clock of session {s}: {e}"))?;
    let tx_mission = tx.clone();
    let _mission = session
        .declare_subscriber(floe_schemas::key(&s, "supervisor", MissionStatus::TOPIC))
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            if let Ok(env) = Envelope::from_bytes(&bytes) {
                if let Ok(m) = decode::<MissionStatus>(&env.payload, "MissionStatus") {
                    let _ = tx_mission.send(Seen::Phase(env.tick, m.phase));
                }
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to the mission status of session {s}: {e}"))?;
    let _grants = session
        .declare_subscriber(floe_schemas::key(&s, floe_bus::CLOCK, StepGrant::TOPIC))
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            let grant = Envelope::from_bytes(&bytes)
                .ok()
                .and_then(|env| decode::<StepGrant>(&env.payload, "StepGrant").ok());
            if let Some(g) = grant {
                let _ = tx.send(Seen::Grant(g.state, g.reason));
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to the grants of session {s}: {e}"))?;

    let deadline = Instant::now() + Duration::from_secs_f64(a.join_timeout);
    let mut clock_seen = false;
    let mut last: Option<(ClockState, String)> = None;
    let mut phase: Option<(u64, MissionPhase)> = None;
    loop {
        let wait = if clock_seen {
            Duration::from_secs(3600)
        } else {
            deadline.saturating_duration_since(Instant::now())
        };
        match rx.recv_timeout(wait) {
            Ok(Seen::Clock { present: true }) => {
                clock_seen = true;
                eprintln!("floe router: clock of session {s} joined");
            }
            Ok(Seen::Clock { present: false }) => break,
            Ok(Seen::Grant(state, reason)) => {
                clock_seen = true;
                if state != ClockState::Running {
                    last = Some((state, reason));
                }
            }
            Ok(Seen::Phase(tick, p)) => {
                if phase.is_none_or(|(t, _)| tick >= t) {
                    phase = Some((tick, p));
                }
            }
            Err(RecvTimeoutError::Timeout) if !clock_seen => {
                eprintln!(
                    "floe router: session {s}: the clock did not join within the join timeout of {} s",
                    a.join_timeout
                );
                return Ok(1);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                anyhow::bail!("session {s}: the router's subscribers closed")
            }
        }
    }
    std::thread::sleep(Duration::from_secs_f64(a.linger));
    let code = match &last {
        Some((ClockState::Finished, _)) => match phase {
            Some((tick, MissionPhase::Abort)) => {
                eprintln!(
                    "floe router: session {s}: the run finished with the mission aborted (phase Abort at tick {tick})"
                );
                1
            }
            _ => {
                eprintln!("floe router: session {s}: the run finished; exiting");
                0
            }
        },
        Some((_, reason)) => {
            eprintln!("floe router: session {s}: the run failed: {reason}");
            1
        }
        None => {
            eprintln!("floe router: session {s}: the clock left before the run finished");
            1
        }
    };
    session
        .close()
        .wait()
        .map_err(|e| anyhow::anyhow!("closing the Zenoh router: {e}"))?;
    Ok(code)
}

/// The supervisor's mission phase of the latest tick seen on the bus, followed by a second
/// Zenoh session of its own (`floe service NAME --exit-with-mission`): a service process that
/// computed its part of a finished run can then exit with the run's status, 1 for a mission
/// that ended in phase `Abort`, as `floe run` does. The watch only subscribes, so it changes
/// neither the lockstep nor the digest.
pub struct MissionWatch {
    _session: zenoh::Session,
    _sub: zenoh::pubsub::Subscriber<()>,
    latest: std::sync::Arc<std::sync::Mutex<Option<(u64, MissionPhase)>>>,
}

impl MissionWatch {
    pub fn start(opts: &floe_bus::BusOptions) -> Result<MissionWatch> {
        let session = floe_bus::open_session(opts)
            .map_err(|e| anyhow::anyhow!("mission watch of session {}: {e}", opts.session))?;
        let latest = std::sync::Arc::new(std::sync::Mutex::new(None::<(u64, MissionPhase)>));
        let sink = latest.clone();
        let sub = session
            .declare_subscriber(floe_schemas::key(
                &opts.session,
                "supervisor",
                MissionStatus::TOPIC,
            ))
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                let Ok(env) = Envelope::from_bytes(&bytes) else {
                    return;
                };
                let Ok(m) = decode::<MissionStatus>(&env.payload, "MissionStatus") else {
                    return;
                };
                if let Ok(mut l) = sink.lock() {
                    if l.is_none_or(|(t, _)| env.tick >= t) {
                        *l = Some((env.tick, m.phase));
                    }
                }
            })
            .wait()
            .map_err(|e| {
                anyhow::anyhow!(
                    "mission watch: subscribing to the mission status of session {}: {e}",
                    opts.session
                )
            })?;
        Ok(MissionWatch {
            _session: session,
            _sub: sub,
            latest,
        })
    }

    /// The phase of the latest tick seen, after a short wait for samples still in flight on
    /// the watch's own link.
    pub fn final_phase(&self) -> Option<(u64, MissionPhase)> {
        std::thread::sleep(Duration::from_millis(300));
        self.latest.lock().ok().and_then(|l| *l)
    }
}
