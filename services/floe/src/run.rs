//! `floe run SCENARIO`: the whole co-simulation. By default every service is its own process
//! over Zenoh on the loopback, started by floe itself; `--in-process` runs the same cores in
//! one process with an identical digest. The run directory holds `report.json`,
//! `timeseries.csv`, `events.jsonl` and `bus.log`, all written as the run goes, so a failed
//! run keeps everything up to its last complete tick.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use floe_bus::{ClockConfig, Participant, TickSamples, TickSink};
use floe_schemas::{decode, ControlOutput, MissionStatus, PlantTruth, SensorFrame, StateEstimate};

use crate::cli::{new_session_id, BusArgs};
use crate::launch::{open_clock_session, spawn_command, spawn_floe, Children, Fault, SocketDir};
use crate::placement::{Placement, PlacementMode};
use crate::scenario::Scenario;
use crate::services::{self, ViewerArgs, SERVICES};
use crate::sink_threads::SinkThreads;

/// Options of `floe run`.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Run every service in this process (no Zenoh).
    #[arg(long)]
    pub in_process: bool,
    /// Run directory (default: runs/<scenario>-<seed>-<session>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// SIGKILL a service when the clock reaches a tick: NAME@TICK (fault injection).
    #[arg(long)]
    pub kill: Vec<Fault>,
    /// SIGSTOP a service when the clock reaches a tick: NAME@TICK.
    #[arg(long)]
    pub stop: Vec<Fault>,
    /// Publish hostile input from a foreign peer when the clock reaches a tick:
    /// KIND:PARTICIPANT/TOPIC@TICK (kinds and outcomes: services/floe/src/inject.rs).
    #[arg(long, conflicts_with = "in_process")]
    pub inject: Vec<crate::inject::Injection>,
    /// Start no service: every participant is external (as `[participants.X] external =
    /// true` for all five) and joins the clock over the bus — e.g. one container per service
    /// against a router (compose/). Needs `--session` and a way onto that bus
    /// (`--zenoh-config`, `--connect` or `--listen`).
    #[arg(long, conflicts_with = "in_process")]
    pub external_all: bool,
    /// Record nothing to Rerun (no `recording.rrd`, no recorder process): for benchmarks. The
    /// digest is the same either way.
    #[arg(long)]
    pub no_recorder: bool,
    /// Which CPUs the run's service processes use: `auto` puts the roster's longest loop
    /// (plant → sensors → estimator → controller) on one CPU and the supervisor, the recorder
    /// and the clock on a second; `off` leaves them to the scheduler
    /// (services/floe/src/placement.rs). Results do not depend on it.
    #[arg(long, value_enum, default_value_t = PlacementMode::Auto, conflicts_with = "in_process")]
    pub placement: PlacementMode,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    #[command(flatten)]
    pub bus: BusArgs,
}

/// Options of `floe service NAME` (one service process of a distributed run).
#[derive(clap::Args, Clone, Debug)]
pub struct ServiceArgs {
    /// plant, sensors, estimator, controller or supervisor.
    pub name: String,
    #[arg(long)]
    pub scenario: PathBuf,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Exit with the run's status as `floe run` does: 1 also when the bus run finished but the
    /// mission ended in phase Abort (followed on the bus; used by compose/, where every
    /// container exits with the run's status). Without it a service exits 0 once its part of
    /// the run finished.
    #[arg(long)]
    pub exit_with_mission: bool,
    /// The run has no recorder observer (`floe run --no-recorder` passes it on): the roster
    /// every process of a run uses must be the same.
    #[arg(long)]
    pub no_recorder: bool,
    /// `floe service recorder`: the run directory to write `recording.rrd` into (default the
    /// one `floe run` picks, runs/<scenario>-<seed>-<session>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// `floe service recorder`: live viewer options.
    #[command(flatten)]
    pub viewer: ViewerArgs,
    #[command(flatten)]
    pub bus: BusArgs,
}

fn load(path: &Path, seed: Option<u64>) -> Result<Scenario> {
    let mut s = Scenario::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(seed) = seed {
        set_seed(&mut s, seed);
    }
    Ok(s)
}

/// Overrides a scenario's seed: a new seed draws new noise and, for a generated field, new ice.
pub fn set_seed(s: &mut Scenario, seed: u64) {
    s.scenario.seed = seed;
    if let crate::scenario::IceSection::Generated(ice) = &mut s.ice {
        ice.seed = seed;
    }
}

/// The five services of `s` built for an in-process run, in roster order.
pub fn build_all(s: &Scenario, base: &Path) -> Result<Vec<Box<dyn Participant>>> {
    build_all_with_ice(s, base, None)
}

/// [`build_all`], the plant with `ice` when given (see [`services::build_with_ice`]).
pub fn build_all_with_ice(
    s: &Scenario,
    base: &Path,
    mut ice: Option<floe_plant::IceField>,
) -> Result<Vec<Box<dyn Participant>>> {
    SERVICES
        .iter()
        .map(|n| {
            services::build_with_ice(s, base, n, if *n == "plant" { ice.take() } else { None })
        })
        .collect()
}

/// The environment variable naming a folder where each process of a run writes its peak
/// resident memory at exit (`NAME.vmhwm_kb`, from VmHWM in /proc/self/status; `floe bench`).
pub const PEAK_RSS_DIR_ENV: &str = "FLOE_PEAK_RSS_DIR";

/// Peak resident memory of this process so far [kB] (VmHWM), if /proc tells.
pub fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn write_peak_rss(name: &str) {
    if let (Some(dir), Some(kb)) = (std::env::var_os(PEAK_RSS_DIR_ENV), peak_rss_kb()) {
        let path = Path::new(&dir).join(format!("{name}.vmhwm_kb"));
        if let Err(e) = std::fs::write(&path, format!("{kb}\n")) {
            eprintln!("floe: {name}: writing {}: {e}", path.display());
        }
    }
}

/// `floe service NAME`.
pub fn service(a: ServiceArgs) -> Result<i32> {
    let r = service_inner(&a);
    write_peak_rss(&a.name);
    r
}

fn service_inner(a: &ServiceArgs) -> Result<i32> {
    let s = load(&a.scenario, a.seed)?;
    let base = a.scenario.parent().unwrap_or(Path::new(".")).to_path_buf();
    let session = a.bus.session.clone().context("--session is required")?;
    if a.name == services::RECORDER {
        return recorder_service(a, &s, &base, &session);
    }
    let mut part = services::build(&s, &base, &a.name)?;
    let roster = services::roster(services::observers(!a.no_recorder));
    let watch = if a.exit_with_mission {
        Some(crate::router::MissionWatch::start(
            &a.bus.options(&session),
        )?)
    } else {
        None
    };
    match floe_bus::run_participant(
        &a.bus.options(&session),
        &roster,
        &a.name,
        part.as_mut(),
        s.dt_ns(),
    ) {
        Ok(_) => match watch.as_ref().and_then(|w| w.final_phase()) {
            Some((tick, floe_schemas::MissionPhase::Abort)) => {
                eprintln!(
                    "floe: {}: the run finished with the mission aborted (phase Abort at tick {tick})",
                    a.name
                );
                Ok(1)
            }
            _ => Ok(0),
        },
        Err(e) => {
            eprintln!("floe: {}: {e}", a.name);
            Ok(1)
        }
    }
}

/// The default run directory of a scenario and session (`floe run` and `floe service
/// recorder` agree on it).
fn default_dir(s: &Scenario, session: &str) -> PathBuf {
    PathBuf::from("runs").join(format!(
        "{}-{}-{}",
        s.scenario.name,
        s.scenario.seed,
        &session[..8.min(session.len())]
    ))
}

/// The recording file of a run directory.
pub const RECORDING: &str = "recording.rrd";

/// `floe service recorder`: the read-only observer of a distributed run. It writes
/// `recording.rrd` in the run directory (and streams to a viewer when asked); it never
/// publishes a sample, so it cannot change the run.
fn recorder_service(a: &ServiceArgs, s: &Scenario, base: &Path, session: &str) -> Result<i32> {
    if a.no_recorder {
        anyhow::bail!(
            "floe service recorder --no-recorder: a run without a recorder has no recorder process"
        );
    }
    let dir = a.out.clone().unwrap_or_else(|| default_dir(s, session));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let ice = services::ice_field(s, base)?;
    let mut rec = services::open_recorder(s, ice, Some(dir.join(RECORDING)), &a.viewer, session)?;
    let watch = if a.exit_with_mission {
        Some(crate::router::MissionWatch::start(&a.bus.options(session))?)
    } else {
        None
    };
    let roster = services::roster(services::observers(true));
    let r = floe_recorder::run_observer(
        &a.bus.options(session),
        &roster,
        services::RECORDER,
        s.last_tick(),
        s.dt_ns(),
        &mut rec,
    );
    match &r {
        Ok(exit) => {
            if let Some(f) = &exit.failure {
                rec.note(
                    floe_schemas::Severity::Error,
                    &format!("the run failed: {f}"),
                );
            }
        }
        Err(e) => rec.note(floe_schemas::Severity::Error, &format!("recorder: {e}")),
    }
    let stats = rec.finish(std::time::Duration::from_secs(10));
    if let Some(e) = &rec.error {
        eprintln!("floe: recorder: {e}");
    }
    // Exit status as the services': 1 when the bus run failed (or, with
    // --exit-with-mission, the mission ended aborted), else 0.
    match r {
        Ok(exit) => {
            eprintln!(
                "floe: recorder: {} ticks in {}",
                stats.ticks,
                dir.join(RECORDING).display()
            );
            if let Some(f) = &exit.failure {
                eprintln!("floe: recorder: the run failed: {f}");
                return Ok(1);
            }
            match watch.as_ref().and_then(|w| w.final_phase()) {
                Some((tick, floe_schemas::MissionPhase::Abort)) => {
                    eprintln!(
                        "floe: recorder: the run finished with the mission aborted (phase Abort at tick {tick})"
                    );
                    Ok(1)
                }
                _ => Ok(0),
            }
        }
        Err(e) => {
            eprintln!("floe: recorder: {e}");
            Ok(1)
        }
    }
}

/// One sample of a tick as the [`RunWriter`] reads it: its `participant/topic` key, its
/// encoding string and its payload.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SampleRef<'a> {
    pub key: &'a str,
    pub encoding: &'a str,
    pub payload: &'a [u8],
}

/// Collects the run's products tick by tick.
pub struct RunWriter {
    /// None for a metrics-only writer (`floe sweep`).
    files: Option<Files>,
    shadow: floe_supervisor::shell::SupervisorShell,
    pub metrics: Metrics,
    l_min: f64,
    progress: Option<Progress>,
    last_tick: u64,
    dt_s: f64,
    /// The CSV line being built (reused).
    line: String,
    last_flush: Instant,
}

struct Files {
    timeseries: BufWriter<File>,
    events: BufWriter<File>,
    buslog: BufWriter<File>,
}

struct Progress {
    started: Instant,
    last_print: Instant,
}

/// What the summary needs, accumulated from the samples.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Metrics {
    pub ticks: u64,
    pub waypoints_reached: Vec<u32>,
    pub collisions: u64,
    pub min_altitude_m: f64,
    pub mean_altitude_m: f64,
    altitude_sum: f64,
    altitude_n: u64,
    pub radiance_ok_share: f64,
    radiance_ok: u64,
    radiance_n: u64,
    pub energy_j: f64,
    pub final_drift_m: f64,
    pub max_drift_m: f64,
    pub mpc_fallbacks: u64,
    pub phase: String,
    pub abort_reason: String,
    /// Every under-ice altitude sample when kept (`floe sweep`'s distribution), else empty.
    #[serde(skip)]
    pub altitudes: Vec<f64>,
    #[serde(skip)]
    keep_altitudes: bool,
}

const TS_HEADER: &str = "tick,t_s,north_m,east_m,depth_m,roll_rad,pitch_rad,yaw_rad,u_mps,v_mps,w_mps,p_radps,q_radps,r_radps,\
est_north_m,est_east_m,est_depth_m,est_roll_rad,est_pitch_rad,est_yaw_rad,est_u_mps,est_v_mps,est_w_mps,est_p_radps,est_q_radps,est_r_radps,\
ice_draft_m,altitude_m,uhi_altitude_m,radiance,radiance_sun,radiance_lamp,desired_altitude_m,desired_depth_m,desired_heading_rad,desired_pitch_rad,\
shaft_rev_s,delta_s_rad,delta_r_rad,cmd_shaft_rev_s,cmd_delta_s_rad,cmd_delta_r_rad,controller_mode,active_waypoint,cross_track_m,\
mpc_status,mpc_u_mps,mpc_altitude_m,mpc_pitch_rad,mpc_desired_altitude_m,mpc_first_move_q_radps,phase,energy_j";

/// Appends `,x` (empty for a non-finite value) to a CSV line.
fn put(line: &mut String, x: f64) {
    line.push(',');
    if x.is_finite() {
        crate::csvnum::push_f64(line, x);
    }
}

/// Appends `,x` for Some, `,` for None.
fn put_opt(line: &mut String, x: Option<f64>) {
    match x {
        Some(x) => put(line, x),
        None => line.push(','),
    }
}

/// Output buffer of each run file [B]: large, so the files are written in big blocks.
const FILE_BUFFER_B: usize = 1 << 20;

/// How often the files are flushed while a run goes [s of wall time].
const FLUSH_EVERY_S: f64 = 0.25;

/// ... and every this many ticks (1 s of sim time at Δt = 0.04 s), so a run that stalls (a frozen
/// participant, until the tick timeout) has its files on disk up to a few ticks before the stall.
const FLUSH_EVERY_TICKS: u64 = 25;

impl RunWriter {
    pub fn create(dir: &Path, s: &Scenario, progress: bool) -> Result<RunWriter> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let open = |n: &str| -> Result<BufWriter<File>> {
            Ok(BufWriter::with_capacity(
                FILE_BUFFER_B,
                File::create(dir.join(n)).with_context(|| format!("creating {n}"))?,
            ))
        };
        let mut timeseries = open("timeseries.csv")?;
        writeln!(timeseries, "{TS_HEADER}")?;
        let mut buslog = open("bus.log")?;
        buslog.write_all(b"FLOEBUS1")?;
        let files = Files {
            timeseries,
            events: open("events.jsonl")?,
            buslog,
        };
        let mut w = Self::metrics_only(s)?;
        w.files = Some(files);
        w.progress = progress.then(|| Progress {
            started: Instant::now(),
            last_print: Instant::now(),
        });
        Ok(w)
    }

    /// A writer that writes no file and keeps only the metrics, with every under-ice altitude
    /// sample for the distribution (`floe sweep`).
    pub fn metrics_only(s: &Scenario) -> Result<RunWriter> {
        Ok(RunWriter {
            files: None,
            shadow: services::supervisor(s)?,
            metrics: Metrics {
                min_altitude_m: f64::INFINITY,
                keep_altitudes: true,
                ..Default::default()
            },
            l_min: s.supervisor.radiance.l_min_w_m2_sr_nm,
            progress: None,
            last_tick: s.last_tick(),
            dt_s: s.scenario.dt_s,
            line: String::with_capacity(1024),
            last_flush: Instant::now(),
        })
    }

    fn event(&mut self, tick: u64, source: &str, e: &floe_schemas::EventRecord) {
        let Some(files) = &mut self.files else {
            return;
        };
        let mut v = serde_json::to_value(e).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("tick".into(), tick.into());
            o.insert("source".into(), source.into());
        }
        let _ = writeln!(files.events, "{v}");
    }

    /// Flushes every file (every FLUSH_EVERY_S of wall time while the run goes, and at the end).
    pub fn flush(&mut self) {
        if let Some(files) = &mut self.files {
            let _ = files.timeseries.flush();
            let _ = files.events.flush();
            let _ = files.buslog.flush();
        }
    }

    fn row(
        &mut self,
        tick: u64,
        t: &PlantTruth,
        fr: &SensorFrame,
        e: &StateEstimate,
        c: &ControlOutput,
        m: &MissionStatus,
    ) {
        let Some(files) = &mut self.files else {
            return;
        };
        let uhi = fr.uhi.as_ref();
        let mpc = c.mpc.as_ref();
        let line = &mut self.line;
        line.clear();
        {
            use std::fmt::Write as _;
            let _ = write!(line, "{tick}");
        }
        put(line, t.t_s);
        for x in t.eta.iter().chain(t.nu.iter()) {
            put(line, *x);
        }
        for x in e.eta.iter().chain(e.nu.iter()) {
            put(line, *x);
        }
        put(line, t.ice_draft_m);
        put(line, t.altitude_m);
        put_opt(line, uhi.map(|u| u.altitude_m));
        put_opt(line, uhi.map(|u| u.radiance));
        put_opt(line, uhi.map(|u| u.sun_term));
        put_opt(line, uhi.map(|u| u.lamp_term));
        for x in [
            c.desired_altitude_m,
            c.desired_depth_m,
            c.desired_heading_rad,
            c.desired_pitch_rad,
        ] {
            put(line, x);
        }
        for x in t.actuators.iter().chain(c.command.iter()) {
            put(line, *x);
        }
        line.push(',');
        line.push_str(c.mode.name());
        {
            use std::fmt::Write as _;
            let _ = write!(line, ",{}", c.active_waypoint);
        }
        put(line, c.cross_track_m);
        line.push(',');
        if let Some(m) = mpc {
            line.push_str(m.status.name());
        }
        for i in 0..4 {
            put_opt(line, mpc.map(|m| m.inputs[i]));
        }
        put_opt(line, mpc.map(|m| m.first_move_q_radps));
        line.push(',');
        line.push_str(m.phase.name());
        put(line, t.energy_total_j);
        line.push('\n');
        let _ = files.timeseries.write_all(line.as_bytes());
    }

    /// `samples` in key order, as a [`TickSamples`] map iterates them.
    fn absorb(&mut self, tick: u64, samples: &[SampleRef<'_>]) -> Result<()> {
        if let Some(files) = &mut self.files {
            for s in samples {
                let _ = files.buslog.write_all(&tick.to_le_bytes());
                for part in [s.key.as_bytes(), s.encoding.as_bytes(), s.payload] {
                    let _ = files.buslog.write_all(&(part.len() as u64).to_le_bytes());
                    let _ = files.buslog.write_all(part);
                }
            }
        }
        let get = |k: &str| {
            samples
                .iter()
                .find(|s| s.key == k)
                .map(|s| s.payload)
                .with_context(|| format!("tick {tick}: no {k}"))
        };
        let t: PlantTruth = decode(get("plant/truth")?, "PlantTruth")?;
        let fr: SensorFrame = decode(get("sensors/measurements")?, "SensorFrame")?;
        let e: StateEstimate = decode(get("estimator/estimate")?, "StateEstimate")?;
        let c: ControlOutput = decode(get("controller/command")?, "ControlOutput")?;
        let m: MissionStatus = decode(get("supervisor/mission")?, "MissionStatus")?;
        let _ = self.shadow.step_samples(tick, &t, &fr, &e, &c);
        self.row(tick, &t, &fr, &e, &c, &m);
        for ev in &c.events {
            if ev.kind == "waypoint_reached" {
                if let Some(v) = ev.values.iter().find(|v| v.name == "waypoint") {
                    self.metrics.waypoints_reached.push(v.value as u32);
                }
            }
            self.event(tick, "controller", ev);
        }
        for ev in &m.events {
            self.event(tick, "supervisor", ev);
        }
        for col in &t.collisions {
            self.metrics.collisions += 1;
            let ev = floe_schemas::EventRecord {
                t_s: col.t_s,
                kind: "collision".into(),
                severity: floe_schemas::Severity::Error,
                message: format!(
                    "hull hit the ice at {:.2} s: speed {:.2} m/s, impact angle {:.1}°, draft {:.2} m",
                    col.t_s,
                    col.speed_mps,
                    col.impact_angle_rad.to_degrees(),
                    col.draft_m
                ),
                position_ned_m: Some(col.position_ned_m),
                values: vec![],
            };
            self.event(tick, "plant", &ev);
        }
        let mm = &mut self.metrics;
        mm.ticks = tick + 1;
        if t.altitude_m.is_finite() && t.ice_draft_m > 0.0 {
            mm.min_altitude_m = mm.min_altitude_m.min(t.altitude_m);
            mm.altitude_sum += t.altitude_m;
            mm.altitude_n += 1;
            mm.mean_altitude_m = mm.altitude_sum / mm.altitude_n as f64;
            if mm.keep_altitudes {
                mm.altitudes.push(t.altitude_m);
            }
        }
        if let (Some(u), floe_schemas::MissionPhase::Survey) = (&fr.uhi, m.phase) {
            mm.radiance_n += 1;
            if u.radiance >= self.l_min {
                mm.radiance_ok += 1;
            }
            mm.radiance_ok_share = mm.radiance_ok as f64 / mm.radiance_n as f64;
        }
        mm.energy_j = t.energy_total_j;
        let drift = ((e.eta[0] - t.eta[0]).powi(2) + (e.eta[1] - t.eta[1]).powi(2)).sqrt();
        mm.final_drift_m = drift;
        mm.max_drift_m = mm.max_drift_m.max(drift);
        if let Some(mp) = &c.mpc {
            mm.mpc_fallbacks = mp.fallbacks_total;
        }
        mm.phase = m.phase.name().to_string();
        mm.abort_reason = m.abort_reason.name().to_string();
        Ok(())
    }

    /// The shadow supervisor's mission metrics.
    pub fn mission_metrics(&self) -> serde_json::Value {
        serde_json::to_value(self.shadow.metrics()).unwrap_or_default()
    }
}

impl TickSink for RunWriter {
    /// Ctrl-C or SIGTERM on an in-process run or a sweep (once [`crate::launch::catch_interrupts`]
    /// is installed): the run ends after the tick it completed, with its files.
    fn stop(&self) -> Option<String> {
        crate::launch::interrupt_reason()
    }

    fn on_tick(&mut self, tick: u64, sim_time_ns: u64, samples: &TickSamples) {
        let views: Vec<floe_bus::SampleView<'_>> = samples
            .iter()
            .map(|(k, s)| floe_bus::SampleView::of(k, s))
            .collect();
        self.on_tick_views(tick, sim_time_ns, &views);
    }

    /// A sweep's in-process job: the runner's samples read where they are.
    fn on_tick_views(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        samples: &[floe_bus::SampleView<'_>],
    ) {
        let refs: Vec<SampleRef<'_>> = samples
            .iter()
            .map(|s| SampleRef {
                key: s.key,
                encoding: s.encoding,
                payload: s.payload,
            })
            .collect();
        self.take_tick(tick, &refs);
    }
}

impl RunWriter {
    /// One complete tick, its samples in key order: the files, the metrics, the flushes and
    /// the progress line ([`TickSink::on_tick`] here, or the writer thread in-process).
    pub(crate) fn take_tick(&mut self, tick: u64, samples: &[SampleRef<'_>]) {
        if let Err(e) = self.absorb(tick, samples) {
            eprintln!("floe: recording tick {tick}: {e:#}");
        }
        // Written as the run goes: flushed every FLUSH_EVERY_S, every FLUSH_EVERY_TICKS and at
        // the last tick (and by `floe run` when the run ends for any reason), not every tick.
        if self.last_flush.elapsed().as_secs_f64() > FLUSH_EVERY_S
            || tick.is_multiple_of(FLUSH_EVERY_TICKS)
            || tick == self.last_tick
        {
            self.last_flush = Instant::now();
            self.flush();
        }
        if let Some(p) = &mut self.progress {
            if p.last_print.elapsed().as_secs_f64() > 0.25 || tick == self.last_tick {
                p.last_print = Instant::now();
                let sim = tick as f64 * self.dt_s;
                let rtf = sim / p.started.elapsed().as_secs_f64().max(1e-9);
                let frac = tick as f64 / self.last_tick.max(1) as f64;
                let n = (frac * 30.0) as usize;
                eprint!(
                    "\r[{}{}] {:7.1} s / {:.0} s  {:7.0}× real time ",
                    "#".repeat(n),
                    ".".repeat(30 - n.min(30)),
                    sim,
                    self.last_tick as f64 * self.dt_s,
                    rtf
                );
                if tick == self.last_tick {
                    eprintln!();
                }
            }
        }
    }
}

/// `floe run`.
pub fn run(a: RunArgs) -> Result<i32> {
    let r = run_inner(a);
    write_peak_rss("clock");
    r
}

fn run_inner(a: RunArgs) -> Result<i32> {
    let s = load(&a.scenario, a.seed)?;
    let base = a.scenario.parent().unwrap_or(Path::new(".")).to_path_buf();
    if a.external_all && a.bus.session.is_none() {
        anyhow::bail!(
            "floe run --external-all: --session is required (the external services must join that session)"
        );
    }
    let session = a.bus.session.clone().unwrap_or_else(new_session_id);
    let dir = a.out.clone().unwrap_or_else(|| default_dir(&s, &session));
    let mut writer = RunWriter::create(&dir, &s, !a.quiet)?;
    let recorder_on = !a.no_recorder;
    let roster = services::roster(services::observers(recorder_on && !a.in_process));
    // In-process, the wall time starts before the ice field is made (once: the plant and the
    // recorder share it), so that it still covers building the services.
    let t_build = Instant::now();
    let mut ice = if a.in_process {
        Some(services::ice_field(&s, &base)?)
    } else {
        None
    };
    // In-process the recorder is a sink of this process; distributed it is its own process.
    let in_recorder = match &ice {
        Some(ice) if recorder_on => Some(
            services::open_recorder(
                &s,
                ice.clone(),
                Some(dir.join(RECORDING)),
                &a.viewer,
                &session,
            )?
            .in_process(),
        ),
        _ => None,
    };
    let t0 = if a.in_process {
        t_build
    } else {
        Instant::now()
    };
    // Where a distributed run's processes run, and what the kernel says they may use.
    let mut placement: Option<Placement> = None;
    let mut placed: Vec<(String, Option<String>)> = Vec::new();
    let result = if a.in_process {
        let mut parts = build_all_with_ice(&s, &base, ice.take())?;
        // The files and the recording are made on other threads (the services' steps are
        // this thread's); the wall time includes their last ticks and closing the files.
        let mut sinks = SinkThreads::start(writer, in_recorder)?;
        crate::launch::catch_interrupts();
        let r = floe_bus::run_in_process(&roster, &mut parts, s.last_tick(), s.dt_ns(), &mut sinks);
        let failure = r.as_ref().err().map(|(e, _)| e.to_string());
        writer = sinks.finish(failure.as_deref())?;
        r
    } else {
        let mut bus = a.bus.clone();
        // A participant started by hand finds the others by gossip (it is told one endpoint):
        // a run with one is not a mesh.
        let external = a.external_all
            || SERVICES
                .iter()
                .any(|n| s.participants.get(*n).is_some_and(|o| o.external));
        if external && bus.loopback == crate::cli::Loopback::Unix {
            bus.loopback = crate::cli::Loopback::UnixBatched;
        }
        let cfg = ClockConfig {
            last_tick: s.last_tick(),
            dt_ns: s.dt_ns(),
            window: floe_bus::GRANT_WINDOW,
        };
        // Bound before any service starts: the endpoint they are told is the one listening.
        // A session that does not open fails the run before tick 0, with its report.
        match open_clock_session(&mut bus, &session) {
            Err(e) => Err((e, floe_bus::empty_summary(&cfg))),
            Ok((clock_session, sockets)) => {
                crate::launch::catch_interrupts();
                placement = Placement::for_this_machine(&roster, a.placement);
                let cpu_of = |name: &str| placement.as_ref().map(|p| p.cpu_of(name));
                let mut procs: Vec<crate::launch::ChildProc> = Vec::new();
                let started = |procs: &[crate::launch::ChildProc]| -> Vec<String> {
                    procs.iter().map(|p| p.name.clone()).collect()
                };
                for name in SERVICES {
                    let o = s.participants.get(name).cloned().unwrap_or_default();
                    if o.external || a.external_all {
                        continue;
                    }
                    let mut args = vec!["--session".to_string(), session.clone()];
                    args.extend(["--join-timeout".into(), bus.join_timeout.to_string()]);
                    args.extend(["--tick-timeout".into(), bus.tick_timeout.to_string()]);
                    if !recorder_on {
                        args.push("--no-recorder".into());
                    }
                    if let Some(z) = &bus.zenoh_config {
                        args.extend(["--zenoh-config".into(), z.display().to_string()]);
                    } else {
                        for c in &bus.listen {
                            args.extend(["--connect".into(), c.clone()]);
                        }
                        args.extend(SocketDir::link_args(
                            sockets.as_ref(),
                            bus.mesh,
                            name,
                            &started(&procs),
                        ));
                    }
                    let proc = match &o.command {
                        Some(cmd) => {
                            let mut extra = vec!["--name".to_string(), name.to_string()];
                            extra.extend(["--scenario".into(), a.scenario.display().to_string()]);
                            if let Some(seed) = a.seed {
                                extra.extend(["--seed".into(), seed.to_string()]);
                            }
                            extra.extend(args);
                            spawn_command(name, cmd, &extra, cpu_of(name))
                        }
                        None => {
                            let mut full = vec!["service".to_string(), name.to_string()];
                            full.extend(["--scenario".into(), a.scenario.display().to_string()]);
                            if let Some(seed) = a.seed {
                                full.extend(["--seed".into(), seed.to_string()]);
                            }
                            full.extend(args);
                            spawn_floe(name, &full, cpu_of(name))
                        }
                    }
                    .with_context(|| format!("starting {name}"))?;
                    procs.push(proc);
                }
                if recorder_on && !a.external_all {
                    let mut full = vec![
                        "service".to_string(),
                        services::RECORDER.to_string(),
                        "--scenario".into(),
                        a.scenario.display().to_string(),
                        "--session".into(),
                        session.clone(),
                        "--join-timeout".into(),
                        bus.join_timeout.to_string(),
                        "--tick-timeout".into(),
                        bus.tick_timeout.to_string(),
                        "--out".into(),
                        dir.display().to_string(),
                    ];
                    if let Some(seed) = a.seed {
                        full.extend(["--seed".into(), seed.to_string()]);
                    }
                    if let Some(z) = &bus.zenoh_config {
                        full.extend(["--zenoh-config".into(), z.display().to_string()]);
                    } else {
                        for c in &bus.listen {
                            full.extend(["--connect".into(), c.clone()]);
                        }
                        full.extend(SocketDir::link_args(
                            sockets.as_ref(),
                            bus.mesh,
                            services::RECORDER,
                            &started(&procs),
                        ));
                    }
                    if let Some(v) = &a.viewer.viewer {
                        full.extend(["--viewer".into(), v.clone()]);
                    }
                    if a.viewer.spawn_viewer {
                        full.push("--spawn-viewer".into());
                    }
                    // A viewer the recorder starts would inherit its one CPU: unplaced then.
                    let cpu = cpu_of(services::RECORDER).filter(|_| !a.viewer.spawn_viewer);
                    procs.push(
                        spawn_floe(services::RECORDER, &full, cpu)
                            .context("starting the recorder")?,
                    );
                }
                // The clock (this process: its thread and its Zenoh session's) with the rest,
                // and what the kernel says each process may use.
                let _pinned = placement.as_ref().map(|p| {
                    let pinned = crate::placement::pin_this_process(p.rest_cpu);
                    placed = procs
                        .iter()
                        .map(|c| (c.name.clone(), c.child.id()))
                        .chain([(floe_bus::CLOCK.to_string(), std::process::id())])
                        .map(|(name, pid)| (name, crate::placement::cpus_allowed(pid)))
                        .collect();
                    pinned
                });
                let everyone = started(&procs);
                let mut children =
                    Children::with_faults(procs, &a.kill, &a.stop, &a.inject, || {
                        let mut o = bus.options(&session);
                        o.listen.clear();
                        if o.zenoh_config.is_none() {
                            o.connect = bus.listen.clone();
                        }
                        // In a mesh the injector links to every process itself, as the last one.
                        if let (Some(d), true) = (&sockets, o.mesh) {
                            o.connect.extend(everyone.iter().map(|n| d.endpoint(n)));
                        }
                        o
                    })?;
                let r = floe_bus::run_clock_on(
                    clock_session,
                    &bus.options(&session),
                    &roster,
                    &cfg,
                    &mut writer,
                    &mut children,
                );
                children.report_fault();
                // A participant that never joined but still runs hangs or is slow: what the
                // kernel says its threads wait in goes to stderr and events.jsonl, before it
                // is killed below.
                if let Err((floe_bus::BusError::JoinTimeout { missing, .. }, _)) = &r {
                    for (name, pid, mut line) in children.describe(missing) {
                        match crate::launch::on_hang(&dir, &name, pid) {
                            Some(Ok(p)) => {
                                line += &format!(
                                    " ({} output: {})",
                                    crate::launch::ON_HANG_ENV,
                                    p.display()
                                )
                            }
                            Some(Err(e)) => line += &format!(" ({e})"),
                            None => {}
                        }
                        eprintln!("floe: {line}");
                        let ev = floe_schemas::EventRecord {
                            t_s: 0.0,
                            kind: "join".into(),
                            severity: floe_schemas::Severity::Error,
                            message: line,
                            position_ned_m: None,
                            values: vec![],
                        };
                        writer.event(0, "clock", &ev);
                    }
                }
                // The recorder finishes its file after the clock's last grant: it gets longer than
                // the services to exit.
                children.reap_one(services::RECORDER, std::time::Duration::from_secs(30));
                children.reap(std::time::Duration::from_secs(if r.is_ok() {
                    5
                } else {
                    1
                }));
                r
            }
        }
    };
    writer.flush();
    let (summary, error) = match result {
        Ok(s) => (s, None),
        Err((e, s)) => (s, Some(e)),
    };
    let wall = t0.elapsed().as_secs_f64();
    // Loss of contact (a participant exited, was killed or stopped answering) is the abort cause
    // the bus layer finds: the lockstep clock cannot advance without that participant, so the
    // run ends at the tick of detection with the abort recorded (README "Aborts"). Any other
    // error (a core error, a bad sample) is a failure, not an abort.
    let lost = error.as_ref().and_then(|e| match e {
        floe_bus::BusError::LostLiveliness { participant, tick }
        | floe_bus::BusError::Exited {
            participant, tick, ..
        }
        | floe_bus::BusError::TickTimeout {
            participant, tick, ..
        } => Some((participant.clone(), *tick)),
        _ => None,
    });
    if let (Some((p, tick)), Some(e)) = (&lost, &error) {
        let ev = floe_schemas::EventRecord {
            t_s: *tick as f64 * s.scenario.dt_s,
            kind: "abort".into(),
            severity: floe_schemas::Severity::Error,
            message: format!(
                "abort: loss of contact with {p} at tick {tick}: {e}; the co-simulation stops here"
            ),
            position_ned_m: None,
            values: vec![],
        };
        writer.event(*tick, "clock", &ev);
        writer.flush();
    }
    let abort_detail = writer.mission_metrics()["abort"]["detail"]
        .as_str()
        .map(str::to_string);
    let m = &writer.metrics;
    let outcome = match (&error, &lost, m.phase.as_str()) {
        (Some(e), Some((p, _)), _) => format!("aborted: loss of contact with {p}: {e}"),
        (Some(e), None, _) => format!("failed: {e}"),
        (None, _, "Abort") => format!(
            "aborted: {}",
            abort_detail.as_deref().unwrap_or(&m.abort_reason)
        ),
        (None, _, _) => "completed".to_string(),
    };
    let abort_reason = match (&lost, m.abort_reason.as_str()) {
        (Some(_), "None") => "LossOfContact".to_string(),
        _ => m.abort_reason.clone(),
    };
    let sim_s = m.ticks as f64 * s.scenario.dt_s;
    let mut report = serde_json::json!({
        "scenario": s.scenario.name,
        "scenario_file": a.scenario.display().to_string(),
        "seed": s.scenario.seed,
        "transport": if a.in_process { "in-process" } else { "zenoh" },
        "outcome": outcome,
        "error": error.as_ref().map(|e| e.to_string()),
        "digest": summary.digest,
        "ticks": m.ticks,
        "samples": summary.samples,
        "sim_time_s": sim_s,
        "wall_time_s": wall,
        "real_time_factor": sim_s / wall.max(1e-9),
        "rejected_samples": summary.rejections,
        "clock_deliveries": summary.deliveries,
        "waypoints_reached": m.waypoints_reached,
        "waypoints_total": s.controller.los.waypoints_ne_m.len(),
        "collisions": m.collisions,
        "min_altitude_m": if m.min_altitude_m.is_finite() { Some(m.min_altitude_m) } else { None },
        "mean_altitude_m": m.mean_altitude_m,
        "radiance_ok_share": m.radiance_ok_share,
        "energy_wh": m.energy_j / 3600.0,
        "final_drift_m": m.final_drift_m,
        "max_drift_m": m.max_drift_m,
        "mpc_fallbacks": m.mpc_fallbacks,
        "final_phase": m.phase,
        "abort_reason": abort_reason,
        "mission": writer.mission_metrics(),
        "placement": placement.as_ref().map(|p| p.report(&placed)),
    });
    if let Some(mv) = &s.manoeuvre {
        report["manoeuvre"] = crate::manoeuvre::report(mv, &s, &dir)
            .unwrap_or_else(|e| serde_json::json!({ "error": format!("{e:#}") }));
    }
    std::fs::write(
        dir.join("report.json"),
        serde_json::to_string_pretty(&report)? + "\n",
    )?;
    println!("run       {}", dir.display());
    println!("outcome   {outcome}");
    println!("digest    {}", summary.digest);
    println!(
        "mission   {:.0} s sim in {:.2} s wall ({:.0}× real time), {} / {} waypoints, {} collisions",
        sim_s,
        wall,
        sim_s / wall.max(1e-9),
        m.waypoints_reached.len(),
        s.controller.los.waypoints_ne_m.len(),
        m.collisions
    );
    println!(
        "altitude  min {:.2} m, mean {:.2} m; radiance ≥ L_min {:.0} % of survey; energy {:.1} Wh; drift {:.2} m; MPC fallbacks {}",
        if m.min_altitude_m.is_finite() { m.min_altitude_m } else { f64::NAN },
        m.mean_altitude_m,
        100.0 * m.radiance_ok_share,
        m.energy_j / 3600.0,
        m.final_drift_m,
        m.mpc_fallbacks
    );
    if let Some(mv) = &s.manoeuvre {
        for line in crate::manoeuvre::summary_lines(mv, &report["manoeuvre"]) {
            println!("{line}");
        }
    }
    if outcome != "completed" {
        eprintln!("floe: {outcome}");
        // The shell's convention for a process ended by a signal.
        return Ok(crate::launch::interrupted().map_or(1, |sig| 128 + sig));
    }
    Ok(0)
}
