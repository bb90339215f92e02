//! `floe replay RUN_DIR`: a run again, from its `bus.log`.
//!
//! - `--to-rrd OUT.rrd` rebuilds the recording: the same [`floe_recorder::Recorder`] the live
//!   run used is fed the logged ticks in order, so the entities and values equal the live
//!   `recording.rrd` (the recorder's timelines are `tick` and `sim_time` only, no wall clock).
//! - `--viewer [ADDR]` streams it to a running Rerun viewer, paced at `--speed` × real time.
//! - `--bus` re-publishes every sample on Zenoh (loopback by default) in its envelope on
//!   `floe/<session>/<sender>/<topic>`, with the clock's liveliness token and grants, so any
//!   subscriber — `floe.observer.Observer` in Python, say — sees the run as it was.
//!
//! The bus log (README "What a run produces") is the magic `FLOEBUS1`, then per sample the
//! tick (u64 LE) and key, encoding and payload, each a u64 LE length and the bytes. It holds
//! neither the envelope's flags nor the session, so a replayed sample has flags 0 and the
//! session given by `--session`. A log cut short by a crash is read up to its last complete
//! tick.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use floe_bus::{TickSample, TickSamples, TickSink};
use floe_schemas::{
    encode, encoding_schema, BusSample, ClockState, Envelope, StepGrant, SCHEMA_VERSION,
};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::cli::BusArgs;
use crate::scenario::Scenario;
use crate::services::{self, ViewerArgs, SERVICES};

/// The bus log's magic.
pub const MAGIC: &[u8; 8] = b"FLOEBUS1";

/// Options of `floe replay`.
#[derive(clap::Args, Clone, Debug)]
pub struct ReplayArgs {
    /// The run directory (holds `bus.log` and `report.json`).
    pub run_dir: PathBuf,
    /// Rebuild the recording into this `.rrd` file.
    #[arg(long, value_name = "OUT.rrd")]
    pub to_rrd: Option<PathBuf>,
    /// Re-publish every sample on Zenoh (with `--session`, default `replay`).
    #[arg(long)]
    pub bus: bool,
    /// Replay speed for `--viewer` and `--bus` [× real time]; 0 = as fast as possible
    /// (default 1 with `--viewer`, 0 otherwise).
    #[arg(long)]
    pub speed: Option<f64>,
    /// The scenario file (default: `scenario_file` and `seed` of the run's report.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// With `--bus`: wait at most this long [s] for a subscriber before publishing.
    #[arg(long, default_value_t = 10.0)]
    pub wait_subscriber: f64,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    #[command(flatten)]
    pub busargs: BusArgs,
}

/// One tick of the bus log.
#[derive(Debug)]
pub struct LoggedTick {
    pub tick: u64,
    pub samples: TickSamples,
}

/// What was read from a bus log.
#[derive(Debug)]
pub struct BusLog {
    pub ticks: Vec<LoggedTick>,
    /// Bytes after the last complete record (a write cut short by a crash).
    pub trailing_bytes: usize,
}

fn take<'a>(buf: &'a [u8], at: &mut usize, n: usize) -> Option<&'a [u8]> {
    let end = at.checked_add(n)?;
    let s = buf.get(*at..end)?;
    *at = end;
    Some(s)
}

fn take_u64(buf: &[u8], at: &mut usize) -> Option<u64> {
    take(buf, at, 8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
}

/// Parses a bus log. Samples are grouped per tick in the order logged; a record cut short at
/// the end is left out (counted in `trailing_bytes`).
pub fn parse_bus_log(bytes: &[u8], path: &Path) -> Result<BusLog> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        bail!(
            "{}: not a floe bus log (expected the magic `FLOEBUS1` at byte 0)",
            path.display()
        );
    }
    let mut at = MAGIC.len();
    let mut ticks: Vec<LoggedTick> = Vec::new();
    loop {
        let start = at;
        if at == bytes.len() {
            break;
        }
        let rec = (|| {
            let tick = take_u64(bytes, &mut at)?;
            let mut parts = [&[][..]; 3];
            for p in &mut parts {
                let n = take_u64(bytes, &mut at)? as usize;
                *p = take(bytes, &mut at, n)?;
            }
            Some((tick, parts))
        })();
        let Some((tick, [key, encoding, payload])) = rec else {
            return Ok(BusLog {
                ticks,
                trailing_bytes: bytes.len() - start,
            });
        };
        let key = std::str::from_utf8(key)
            .with_context(|| format!("{}: byte {start}: key is not UTF-8", path.display()))?;
        let (sender, topic) = key.split_once('/').ok_or_else(|| {
            anyhow!(
                "{}: byte {start}: key `{key}` is not PARTICIPANT/TOPIC",
                path.display()
            )
        })?;
        let sample = TickSample {
            sender: sender.to_string(),
            topic: topic.to_string(),
            encoding: String::from_utf8_lossy(encoding).into_owned(),
            flags: 0,
            payload: payload.to_vec(),
        };
        match ticks.last_mut() {
            Some(t) if t.tick == tick => {
                t.samples.insert(key.to_string(), sample);
            }
            Some(t) if t.tick > tick => bail!(
                "{}: byte {start}: tick {tick} after tick {} (a bus log is in tick order)",
                path.display(),
                t.tick
            ),
            _ => ticks.push(LoggedTick {
                tick,
                samples: BTreeMap::from([(key.to_string(), sample)]),
            }),
        }
    }
    Ok(BusLog {
        ticks,
        trailing_bytes: 0,
    })
}

/// Reads `RUN_DIR/bus.log`, dropping a last tick that lacks a service's sample (cut short by
/// a crash); says so on stderr.
pub fn read_run_log(run_dir: &Path) -> Result<Vec<LoggedTick>> {
    let path = run_dir.join("bus.log");
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut log = parse_bus_log(&bytes, &path)?;
    if log.trailing_bytes > 0 {
        eprintln!(
            "floe: replay: {}: the last {} bytes are a record cut short (a crashed run); replaying up to the last complete one",
            path.display(),
            log.trailing_bytes
        );
    }
    let outputs = services::roster(vec![]).expected_outputs(0);
    if let Some(last) = log.ticks.last() {
        let complete = outputs
            .iter()
            .all(|(p, t)| last.samples.contains_key(&format!("{p}/{t}")));
        if !complete {
            eprintln!(
                "floe: replay: {}: tick {} is incomplete (a crashed run); replaying up to tick {}",
                path.display(),
                last.tick,
                last.tick.saturating_sub(1)
            );
            log.ticks.pop();
        }
    }
    Ok(log.ticks)
}

/// The scenario of a run: `--scenario`, else report.json's `scenario_file` and `seed`.
fn scenario_of(a: &ReplayArgs) -> Result<(Scenario, PathBuf, Option<String>)> {
    let report_path = a.run_dir.join("report.json");
    let report: Option<serde_json::Value> = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let error = report
        .as_ref()
        .and_then(|r| r["error"].as_str().map(str::to_string));
    let (file, seed) = match (&a.scenario, &report) {
        (Some(f), _) => (f.clone(), None),
        (None, Some(r)) => (
            PathBuf::from(r["scenario_file"].as_str().ok_or_else(|| {
                anyhow!("{}: no `scenario_file`", report_path.display())
            })?),
            r["seed"].as_u64(),
        ),
        (None, None) => bail!(
            "{}: missing or unreadable (a run killed before its end has none): name the scenario with --scenario FILE",
            report_path.display()
        ),
    };
    let mut s = Scenario::load(&file).map_err(|e| anyhow!("{e}"))?;
    if let Some(seed) = seed {
        s.scenario.seed = seed;
        if let crate::scenario::IceSection::Generated(ice) = &mut s.ice {
            ice.seed = seed;
        }
    }
    let base = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    Ok((s, base, error))
}

/// Waits until tick `k` is due at `speed` × real time (no wait for speed 0).
fn pace(started: Instant, k: u64, dt_s: f64, speed: f64) {
    if speed > 0.0 {
        let due = started + Duration::from_secs_f64(k as f64 * dt_s / speed);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// `floe replay`.
pub fn replay(a: ReplayArgs) -> Result<i32> {
    let streaming = a.viewer.viewer.is_some() || a.viewer.spawn_viewer;
    if a.to_rrd.is_none() && !streaming && !a.bus {
        bail!("floe replay: say what to do: --to-rrd OUT.rrd, --viewer [ADDR] or --bus");
    }
    if let Some(sp) = a.speed {
        if !(sp.is_finite() && sp >= 0.0) {
            bail!(
                "floe replay --speed: got {sp}, expected a factor >= 0 (0 = as fast as possible)"
            );
        }
    }
    let ticks = read_run_log(&a.run_dir)?;
    if ticks.is_empty() {
        bail!(
            "{}: the bus log holds no complete tick",
            a.run_dir.join("bus.log").display()
        );
    }
    let (s, base, error) = scenario_of(&a)?;
    let dt_s = s.scenario.dt_s;
    let dt_ns = s.dt_ns();
    let speed = a.speed.unwrap_or(if streaming { 1.0 } else { 0.0 });
    let id = format!(
        "replay-{}",
        a.run_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    let mut rec = if a.to_rrd.is_some() || streaming {
        let ice = services::ice_field(&s, &base)?;
        Some(services::open_recorder(&s, ice, a.to_rrd.clone(), &a.viewer, &id)?.in_process())
    } else {
        None
    };
    let mut bus = if a.bus {
        Some(BusReplay::open(&a)?)
    } else {
        None
    };
    let started = Instant::now();
    for t in &ticks {
        pace(started, t.tick, dt_s, speed);
        if let Some(b) = bus.as_mut() {
            b.publish_tick(t, dt_ns)?;
        }
        if let Some(r) = rec.as_mut() {
            r.on_tick(t.tick, t.tick * dt_ns, &t.samples);
        }
    }
    let last = ticks.last().expect("not empty").tick;
    if let Some(b) = bus.as_mut() {
        b.finish(last, dt_ns)?;
    }
    if let Some(r) = rec.as_mut() {
        if let Some(e) = &error {
            r.note(
                floe_schemas::Severity::Error,
                &format!("the run failed: {e}"),
            );
        }
        let stats = r.finish(Duration::from_secs(10));
        if let Some(e) = &r.error {
            bail!("replay: recorder: {e}");
        }
        if let Some(out) = &a.to_rrd {
            println!(
                "replayed {} ticks (0 … {last}) into {}",
                stats.ticks,
                out.display()
            );
        }
    }
    if a.bus {
        println!(
            "replayed {} ticks (0 … {last}) on the bus, session `{}`",
            ticks.len(),
            a.busargs.session.as_deref().unwrap_or("replay")
        );
    }
    Ok(0)
}

/// Re-publishing a run on Zenoh as its clock and services did.
struct BusReplay {
    session: zenoh::Session,
    id: String,
    publishers: BTreeMap<String, zenoh::pubsub::Publisher<'static>>,
    grants: zenoh::pubsub::Publisher<'static>,
    _alive: zenoh::liveliness::LivelinessToken,
}

fn zerr(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("zenoh: {e}")
}

impl BusReplay {
    fn open(a: &ReplayArgs) -> Result<BusReplay> {
        let id = a
            .busargs
            .session
            .clone()
            .unwrap_or_else(|| "replay".to_string());
        let mut opts = a.busargs.options(&id);
        if opts.zenoh_config.is_none() && opts.listen.is_empty() && opts.connect.is_empty() {
            opts.listen = vec!["tcp/127.0.0.1:7447".to_string()];
        }
        let session = floe_bus::open_session(&opts).map_err(|e| anyhow!("{e}"))?;
        let grants = session
            .declare_publisher(floe_schemas::key(&id, floe_bus::CLOCK, StepGrant::TOPIC))
            .congestion_control(CongestionControl::Block)
            .encoding(
                Encoding::APPLICATION_OCTET_STREAM.with_schema(encoding_schema(StepGrant::NAME)),
            )
            .wait()
            .map_err(zerr)?;
        let mut publishers = BTreeMap::new();
        for spec in services::roster(vec![]).participants {
            for topic in &spec.outputs {
                let p = session
                    .declare_publisher(floe_schemas::key(&id, &spec.name, topic))
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(zerr)?;
                publishers.insert(format!("{}/{topic}", spec.name), p);
            }
        }
        let alive = session
            .liveliness()
            .declare_token(floe_schemas::key(&id, floe_bus::CLOCK, "alive"))
            .wait()
            .map_err(zerr)?;
        // Nothing published before a subscriber is matched would reach it.
        let deadline = Instant::now() + Duration::from_secs_f64(a.wait_subscriber.max(0.0));
        let probe = &publishers["plant/truth"];
        loop {
            let matched = probe
                .matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(false);
            if matched {
                break;
            }
            if Instant::now() >= deadline {
                eprintln!(
                    "floe: replay --bus: no subscriber on floe/{id}/** after {:.0} s; publishing anyway",
                    a.wait_subscriber
                );
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(BusReplay {
            session,
            id,
            publishers,
            grants,
            _alive: alive,
        })
    }

    fn grant(&self, through: u64, state: ClockState, reason: &str, dt_ns: u64) -> Result<()> {
        let env = Envelope {
            schema_version: SCHEMA_VERSION,
            session: self.id.clone(),
            sender: floe_bus::CLOCK.into(),
            topic: StepGrant::TOPIC.into(),
            tick: through,
            sim_time_ns: through * dt_ns,
            flags: 0,
            payload: encode(&StepGrant {
                through_tick: through,
                state,
                reason: reason.into(),
            })?,
        };
        self.grants.put(env.to_bytes()?).wait().map_err(zerr)
    }

    fn publish_tick(&mut self, t: &LoggedTick, dt_ns: u64) -> Result<()> {
        self.grant(t.tick, ClockState::Running, "", dt_ns)?;
        for (key, smp) in &t.samples {
            let Some(p) = self.publishers.get(key) else {
                bail!(
                    "bus log tick {}: `{key}` is not an output of the mission roster ({})",
                    t.tick,
                    SERVICES.join(", ")
                );
            };
            let env = Envelope {
                schema_version: SCHEMA_VERSION,
                session: self.id.clone(),
                sender: smp.sender.clone(),
                topic: smp.topic.clone(),
                tick: t.tick,
                sim_time_ns: t.tick * dt_ns,
                flags: smp.flags,
                payload: smp.payload.clone(),
            };
            // The log keeps the Zenoh encoding of a distributed run and the type name of an
            // in-process one.
            let encoding = if smp.encoding.contains('/') {
                Encoding::from(smp.encoding.clone())
            } else {
                Encoding::APPLICATION_OCTET_STREAM.with_schema(encoding_schema(&smp.encoding))
            };
            p.put(env.to_bytes()?)
                .encoding(encoding)
                .wait()
                .map_err(zerr)?;
        }
        Ok(())
    }

    fn finish(&mut self, last: u64, dt_ns: u64) -> Result<()> {
        self.grant(
            last,
            ClockState::Finished,
            "replay: last logged tick",
            dt_ns,
        )?;
        // Give the last samples time to leave before the session closes.
        std::thread::sleep(Duration::from_millis(300));
        let _ = &self.session;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(tick: u64, key: &str, payload: &[u8]) -> Vec<u8> {
        let mut v = tick.to_le_bytes().to_vec();
        for part in [key.as_bytes(), b"enc".as_slice(), payload] {
            v.extend((part.len() as u64).to_le_bytes());
            v.extend(part);
        }
        v
    }

    /// Samples are grouped per tick; a record cut short at the end (a crash mid-write) is left
    /// out and counted; a wrong magic, a bad key or ticks out of order are errors naming the
    /// byte offset.
    #[test]
    fn bus_log_parsing() {
        let p = Path::new("run/bus.log");
        let mut log = MAGIC.to_vec();
        log.extend(record(0, "plant/truth", &[1, 2]));
        log.extend(record(0, "sensors/measurements", &[3]));
        log.extend(record(1, "plant/truth", &[4]));
        let full = parse_bus_log(&log, p).unwrap();
        assert_eq!(full.ticks.len(), 2);
        assert_eq!(full.trailing_bytes, 0);
        assert_eq!(full.ticks[0].samples.len(), 2);
        assert_eq!(full.ticks[0].samples["plant/truth"].payload, vec![1, 2]);
        assert_eq!(full.ticks[1].samples["plant/truth"].sender, "plant");
        for cut in 1..record(1, "plant/truth", &[4]).len() {
            let part = parse_bus_log(&log[..log.len() - cut], p).unwrap();
            assert_eq!(part.ticks.len(), 1, "cut {cut}");
            assert_eq!(
                part.trailing_bytes,
                record(1, "plant/truth", &[4]).len() - cut
            );
        }
        let e = parse_bus_log(b"FLOEBUS2", p).unwrap_err().to_string();
        assert!(e.contains("run/bus.log") && e.contains("FLOEBUS1"), "{e}");
        let mut bad = MAGIC.to_vec();
        bad.extend(record(0, "nokey", &[]));
        let e = parse_bus_log(&bad, p).unwrap_err().to_string();
        assert!(e.contains("byte 8") && e.contains("nokey"), "{e}");
        let mut back = MAGIC.to_vec();
        back.extend(record(2, "plant/truth", &[]));
        back.extend(record(1, "plant/truth", &[]));
        let e = parse_bus_log(&back, p).unwrap_err().to_string();
        assert!(e.contains("tick 1 after tick 2"), "{e}");
    }
}
