//! The recorder: every complete tick of the bus as Rerun data.
//!
//! Timelines: `tick` (sequence, the lockstep tick k) and `sim_time` (duration, k·Δt in integer
//! nanoseconds, as the envelope carries it). Wall-clock timelines (`log_time`, `log_tick`) are
//! off, so a recording depends only on the samples: the live one and one rebuilt from
//! `bus.log` hold the same rows.
//!
//! Entities (NED, see [`crate::ned`]):
//! - `world` — `ViewCoordinates::FRD` (x = N, y = E, z = D), static.
//! - `world/ice` — the ice underside as a mesh coloured by draft (viridis, thin → thick),
//!   static, sampled from the plant's [`floe_plant::IceField`].
//! - `world/mission/{path,waypoints,acceptance}` — the LOS path, the waypoints (Fig. 4.10)
//!   and their radius of acceptance (Fig. 4.7), static.
//! - `world/vehicle` (true pose, every tick) with `world/vehicle/hull`, and `world/estimate`
//!   (estimated pose) with `world/estimate/hull` (wire frame).
//! - `world/trajectory/{true,estimate}/<segment>` — the paths so far, as line strips of at
//!   most [`SEGMENT_POINTS`] points, re-logged every [`TRAIL_EVERY`] ticks while they grow.
//! - `world/collisions` — every hull–ice contact so far.
//! - `world/los` — the LOS look-ahead beam (vehicle → look-ahead point, every
//!   [`TRAIL_STRIDE`] ticks, buffered like the series), `world/mpc/prediction`
//!   — the MPC's predicted altitudes placed under the ice along track.
//! - `plots/**` — the time series of [`crate::series`]; `events` — the text log.
//!
//! Per-tick series, poses and LOS beams are buffered in columns and sent as columns (one
//! chunk per entity per flush, [`crate::in_order`]) rather than one `log` call per value,
//! which keeps the recorder's cost per tick small next to the co-simulation's.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use floe_bus::{TickSamples, TickSink};
use floe_schemas::{
    decode, ControlOutput, EventRecord, MissionStatus, PlantTruth, SensorFrame, Severity,
    StateEstimate,
};
use rerun::components::{Color, RotationQuat};
use rerun::datatypes::Quaternion;
use rerun::{RecordingStream, TimeCell, TimeColumn, Timeline};

use crate::in_order::send_in_order;
use crate::ned::{circle_ned, quat_ned_from_body, view, viridis};
use crate::series::{tick_values, TickData, STYLES};
use crate::{RecorderConfig, RecorderError, MAX_MESH_SIDE};

/// Name of the sequence timeline (the lockstep tick).
pub const TICK: &str = "tick";
/// Name of the duration timeline (sim time k·Δt).
pub const SIM_TIME: &str = "sim_time";
/// Ticks between re-logs of the growing trajectory strips (1 s at Δt = 0.04 s).
pub const TRAIL_EVERY: u64 = 25;
/// Ticks between trajectory points (0.2 s at Δt = 0.04 s, ≈ 0.3 m at survey speed).
pub const TRAIL_STRIDE: u64 = 5;
/// Points per trajectory segment before a new segment entity starts (10 s of track: a
/// growing segment is re-logged whole, so short segments keep the re-logged data small).
pub const SEGMENT_POINTS: usize = 50;
/// Ticks of buffered columns before they are sent (10 s of sim time): bounds what a killed
/// recorder process loses however fast the run goes (at 120× real time, a wall bound of
/// 0.2 s alone would leave 600 ticks unsent).
pub const FLUSH_TICKS: usize = 250;
/// The same for a recorder in the run's own process (`floe run --in-process`, `floe replay`):
/// no recorder process can be killed apart from the run, and a run that fails sends
/// everything at [`Recorder::finish`]; the wall bound still holds. Ten times fewer chunks.
pub const FLUSH_TICKS_IN_PROCESS: usize = 2500;
/// Longest time buffered columns wait before they are sent when only a file is written:
/// bounds what a killed recorder loses in a slow run. Every send is one chunk per series
/// (≈ 50), and Rerun's file writer pays per chunk: at 0.2 s the recorder process of a
/// distributed uhi-general run used 4.9 CPU-s, at 1 s 3.3–3.5 s (2026-12-21, Xeon).
pub const FLUSH_WALL_FILE: Duration = Duration::from_millis(1000);
/// The same with a live viewer among the sinks: keeps its plots and vehicle current.
pub const FLUSH_WALL_LIVE: Duration = Duration::from_millis(200);

/// The sample keys of a mission tick.
pub const KEYS: [&str; 5] = [
    "plant/truth",
    "sensors/measurements",
    "estimator/estimate",
    "controller/command",
    "supervisor/mission",
];

/// One buffered column of values of one entity.
#[derive(Default)]
struct Column {
    ticks: Vec<i64>,
    times_ns: Vec<i64>,
    values: Vec<f64>,
}

impl Column {
    /// An empty column with room for `n` values (the size of the last flush: the buffers do
    /// not grow from nothing again every flush).
    fn with_capacity(n: usize) -> Column {
        Column {
            ticks: Vec::with_capacity(n),
            times_ns: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
        }
    }
}

/// Buffered poses (translation + attitude) of one entity.
#[derive(Default)]
struct PoseColumn {
    ticks: Vec<i64>,
    times_ns: Vec<i64>,
    translations: Vec<[f32; 3]>,
    quaternions: Vec<RotationQuat>,
}

/// Buffered LOS beams (one two-point strip per row).
#[derive(Default)]
struct BeamColumn {
    ticks: Vec<i64>,
    times_ns: Vec<i64>,
    strips: Vec<[[f32; 3]; 2]>,
}

/// A growing line strip split in segments.
struct Trail {
    root: &'static str,
    rgb: [u8; 3],
    segment: usize,
    points: Vec<[f32; 3]>,
    dirty: bool,
}

impl Trail {
    fn new(root: &'static str, rgb: [u8; 3]) -> Self {
        Trail {
            root,
            rgb,
            segment: 0,
            points: Vec::new(),
            dirty: false,
        }
    }

    fn push(&mut self, rec: &RecordingStream, p: [f32; 3]) -> Result<(), RecorderError> {
        if self.points.len() >= SEGMENT_POINTS {
            self.log(rec)?;
            let last = *self.points.last().expect("a full segment has points");
            self.segment += 1;
            self.points = vec![last];
        }
        self.points.push(p);
        self.dirty = true;
        Ok(())
    }

    fn log(&mut self, rec: &RecordingStream) -> Result<(), RecorderError> {
        if !self.dirty || self.points.len() < 2 {
            return Ok(());
        }
        self.dirty = false;
        let path = format!("{}/{:03}", self.root, self.segment);
        rec.log(
            path,
            &rerun::LineStrips3D::new([self.points.clone()])
                .with_colors([Color::from_rgb(self.rgb[0], self.rgb[1], self.rgb[2])])
                .with_radii([0.15f32]),
        )?;
        Ok(())
    }
}

/// What the recorder did, for the run report and the tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecorderStats {
    /// Ticks recorded.
    pub ticks: u64,
    /// Last tick recorded.
    pub last_tick: Option<u64>,
    /// Ticks whose samples did not decode (non-fatal: logged as errors in `events`).
    pub bad_ticks: u64,
    /// Events logged.
    pub events: u64,
    /// Collisions drawn.
    pub collisions: u64,
}

/// The recorder sink. Create it with [`Recorder::new`], feed it ticks (it is a
/// [`TickSink`]), then call [`Recorder::finish`].
pub struct Recorder {
    rec: RecordingStream,
    cfg: RecorderConfig,
    dt_ns: u64,
    /// The series columns, one per [`STYLES`] entry, in its order ([`tick_values`] names a
    /// value's column by its index).
    columns: Vec<Column>,
    /// The tick whose time the stream's clock has yet to be set to: only logs that are not
    /// columns read that clock, so it is set just before one ([`clock`]).
    pending_time: Cell<Option<(u64, u64)>>,
    poses: BTreeMap<&'static str, PoseColumn>,
    los: BeamColumn,
    buffered_ticks: usize,
    last_flush: Instant,
    /// [`FLUSH_WALL_FILE`], or [`FLUSH_WALL_LIVE`] with a live viewer.
    flush_wall: Duration,
    /// [`FLUSH_TICKS`], or [`FLUSH_TICKS_IN_PROCESS`].
    flush_ticks: usize,
    trail_true: Trail,
    trail_est: Trail,
    collisions: Vec<[f32; 3]>,
    collision_labels: Vec<String>,
    stats: RecorderStats,
    /// The first error of the recording stream, if any (the run goes on without it).
    pub error: Option<String>,
}

fn color(rgb: [u8; 3]) -> Color {
    Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

/// `(level, colour)` of an event severity.
fn level(s: Severity) -> &'static str {
    match s {
        Severity::Info => rerun::TextLogLevel::INFO,
        Severity::Warning => rerun::TextLogLevel::WARN,
        Severity::Error => rerun::TextLogLevel::ERROR,
    }
}

impl Recorder {
    /// Logs the static scene (view coordinates, ice mesh, mission, hull, series styles) and
    /// returns the sink. `dt_ns` is the base step Δt [ns].
    pub fn new(
        rec: RecordingStream,
        cfg: RecorderConfig,
        dt_ns: u64,
    ) -> Result<Recorder, RecorderError> {
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        let r = Recorder {
            rec,
            dt_ns,
            columns: STYLES.iter().map(|_| Column::default()).collect(),
            pending_time: Cell::new(None),
            poses: BTreeMap::new(),
            los: BeamColumn::default(),
            buffered_ticks: 0,
            last_flush: Instant::now(),
            flush_wall: FLUSH_WALL_FILE,
            flush_ticks: FLUSH_TICKS,
            trail_true: Trail::new("world/trajectory/true", [214, 39, 40]),
            trail_est: Trail::new("world/trajectory/estimate", [31, 119, 180]),
            collisions: Vec::new(),
            collision_labels: Vec::new(),
            stats: RecorderStats::default(),
            error: None,
            cfg,
        };
        r.log_static()?;
        Ok(r)
    }

    /// Sends the buffered columns at least every [`FLUSH_WALL_LIVE`] instead of every
    /// [`FLUSH_WALL_FILE`]: for a stream with a live viewer among its sinks.
    pub fn with_live_viewer(mut self) -> Self {
        self.flush_wall = FLUSH_WALL_LIVE;
        self
    }

    /// Sends the buffered columns every [`FLUSH_TICKS_IN_PROCESS`] ticks instead of every
    /// [`FLUSH_TICKS`]: for a recorder in the run's own process.
    pub fn in_process(mut self) -> Self {
        self.flush_ticks = FLUSH_TICKS_IN_PROCESS;
        self
    }

    /// The recording stream (e.g. to flush it or add sinks), its clock at the last tick
    /// recorded.
    pub fn stream(&self) -> &RecordingStream {
        self.clock()
    }

    fn log_static(&self) -> Result<(), RecorderError> {
        let rec = &self.rec;
        let cfg = &self.cfg;
        rec.log_static("world", &rerun::ViewCoordinates::FRD())?;
        self.log_ice()?;
        // Mission: path from the start through every waypoint, waypoints, acceptance circles.
        let d = cfg.waypoint_depth_m;
        let mut path = vec![view(cfg.start_ned_m)];
        path.extend(cfg.waypoints_ne_m.iter().map(|w| view([w[0], w[1], d])));
        rec.log_static(
            "world/mission/path",
            &rerun::LineStrips3D::new([path])
                .with_colors([color([127, 127, 127])])
                .with_radii([0.1f32]),
        )?;
        rec.log_static(
            "world/mission/waypoints",
            &rerun::Points3D::new(cfg.waypoints_ne_m.iter().map(|w| view([w[0], w[1], d])))
                .with_radii([1.0f32])
                .with_colors([color([44, 160, 44])])
                .with_labels((1..=cfg.waypoints_ne_m.len()).map(|i| format!("WP{i}"))),
        )?;
        let circles: Vec<Vec<[f32; 3]>> = cfg
            .waypoints_ne_m
            .iter()
            .map(|w| {
                circle_ned(*w, d, cfg.acceptance_radius_m, 48)
                    .into_iter()
                    .map(view)
                    .collect()
            })
            .collect();
        rec.log_static(
            "world/mission/acceptance",
            &rerun::LineStrips3D::new(circles)
                .with_colors([color([214, 39, 40])])
                .with_radii([0.2f32]),
        )?;
        let half = [
            (cfg.hull_length_m / 2.0) as f32,
            cfg.hull_radius_m as f32,
            cfg.hull_radius_m as f32,
        ];
        // The hull is small next to a 1 km survey: drawn 5× enlarged so it can be found.
        let shown = half.map(|h| h * 5.0);
        rec.log_static(
            "world/vehicle/hull",
            &rerun::Ellipsoids3D::from_half_sizes([shown])
                .with_colors([color([255, 200, 0])])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels(["REMUS 100 (×5)"]),
        )?;
        rec.log_static(
            "world/estimate/hull",
            &rerun::Ellipsoids3D::from_half_sizes([shown])
                .with_colors([color([23, 190, 207])])
                .with_fill_mode(rerun::FillMode::MajorWireframe),
        )?;
        for s in STYLES {
            rec.log_static(
                s.path,
                &rerun::SeriesLines::new()
                    .with_names([s.name])
                    .with_colors([color(s.rgb)])
                    .with_widths([1.5f32]),
            )?;
        }
        rec.log_static(
            "world/los",
            &rerun::LineStrips3D::update_fields()
                .with_colors([color([44, 160, 44])])
                .with_radii([0.12f32]),
        )?;
        rec.log_static(
            "world/collisions",
            &rerun::Points3D::update_fields()
                .with_radii([3.0f32])
                .with_colors([color([255, 0, 0])]),
        )?;
        Ok(())
    }

    /// The ice underside: sampled over the grid's extent (or, for a flat field, over the
    /// mission's bounding box plus 100 m), at most [`MAX_MESH_SIDE`] nodes a side.
    fn log_ice(&self) -> Result<(), RecorderError> {
        let cfg = &self.cfg;
        let (n0, n1, e0, e1) = match cfg.ice.extent() {
            Some(x) => (x.n_min_m, x.n_max_m, x.e_min_m, x.e_max_m),
            None => {
                let mut ne: Vec<[f64; 2]> = cfg.waypoints_ne_m.clone();
                ne.push([cfg.start_ned_m[0], cfg.start_ned_m[1]]);
                let fold = |i: usize, f: fn(f64, f64) -> f64, init: f64| {
                    ne.iter().map(|p| p[i]).fold(init, f)
                };
                (
                    fold(0, f64::min, f64::INFINITY) - 100.0,
                    fold(0, f64::max, f64::NEG_INFINITY) + 100.0,
                    fold(1, f64::min, f64::INFINITY) - 100.0,
                    fold(1, f64::max, f64::NEG_INFINITY) + 100.0,
                )
            }
        };
        let side = (n1 - n0).max(e1 - e0);
        let h = cfg
            .ice_mesh_spacing_m
            .max(side / (MAX_MESH_SIDE - 1) as f64);
        let rows = (((n1 - n0) / h).floor() as usize + 1).clamp(2, MAX_MESH_SIDE);
        let cols = (((e1 - e0) / h).floor() as usize + 1).clamp(2, MAX_MESH_SIDE);
        let mesh = cfg
            .ice
            .sample_mesh(n0, e0, h, rows, cols)
            .map_err(|e| RecorderError::Ice(e.to_string()))?;
        let (lo, hi) = mesh
            .draft_m
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
                (a.min(*d), b.max(*d))
            });
        let span = (hi - lo).max(1e-9);
        let vertices: Vec<[f32; 3]> = mesh.vertices_ned().into_iter().map(view).collect();
        let colors: Vec<Color> = mesh
            .draft_m
            .iter()
            .map(|d| color(viridis((d - lo) / span)))
            .collect();
        let triangles: Vec<[u32; 3]> = mesh.triangles();
        self.rec.log_static(
            "world/ice",
            &rerun::Mesh3D::new(vertices)
                .with_triangle_indices(triangles)
                .with_vertex_colors(colors)
                .with_face_rendering(rerun::components::MeshFaceRendering::DoubleSided),
        )?;
        self.rec.log_static(
            "world/ice/legend",
            &rerun::TextDocument::new(format!(
                "Ice underside, coloured by draft: viridis from {lo:.2} m (violet, thin) to \
                 {hi:.2} m (yellow, thick); {rows} × {cols} nodes every {h:.1} m."
            )),
        )?;
        Ok(())
    }

    fn set_time(&self, tick: u64, sim_time_ns: u64) {
        self.pending_time.set(None);
        set_time(&self.rec, tick, sim_time_ns);
    }

    /// The stream, its clock set to the tick being recorded (for a `log`, which reads it).
    fn clock(&self) -> &RecordingStream {
        clock(&self.rec, &self.pending_time)
    }

    fn event(&mut self, source: &str, e: &EventRecord) -> Result<(), RecorderError> {
        self.stats.events += 1;
        self.clock().log(
            "events",
            &rerun::TextLog::new(format!("[{source}] {}: {}", e.kind, e.message))
                .with_level(level(e.severity)),
        )?;
        Ok(())
    }

    /// Records one complete tick. Errors are returned, not logged: the sink decides.
    pub fn record(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        samples: &TickSamples,
    ) -> Result<(), RecorderError> {
        self.record_payloads(tick, sim_time_ns, |k| {
            samples.get(k).map(|s| s.payload.as_slice())
        })
    }

    /// Records one complete tick given the payload of each of [`KEYS`] (`None`: missing), as
    /// [`Recorder::on_tick`] does: an error is noted in `events` and counted, and the run goes on.
    pub fn on_payloads<'a>(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        payload: impl Fn(&'static str) -> Option<&'a [u8]>,
    ) {
        if let Err(e) = self.record_payloads(tick, sim_time_ns, payload) {
            self.bad_tick(e);
        }
    }

    fn bad_tick(&mut self, e: RecorderError) {
        self.stats.bad_ticks += 1;
        let msg = e.to_string();
        self.note(Severity::Error, &msg);
        self.error.get_or_insert(msg);
    }

    /// [`Recorder::record`] with the payload of each of [`KEYS`] looked up by `payload`.
    pub fn record_payloads<'a>(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        payload: impl Fn(&'static str) -> Option<&'a [u8]>,
    ) -> Result<(), RecorderError> {
        let get = |k: &'static str| payload(k).ok_or(RecorderError::MissingSample { tick, key: k });
        let bad = |key: &'static str| {
            move |e| RecorderError::BadSample {
                tick,
                key,
                error: e,
            }
        };
        let t: PlantTruth = decode(get(KEYS[0])?, "PlantTruth").map_err(bad(KEYS[0]))?;
        let fr: SensorFrame = decode(get(KEYS[1])?, "SensorFrame").map_err(bad(KEYS[1]))?;
        let e: StateEstimate = decode(get(KEYS[2])?, "StateEstimate").map_err(bad(KEYS[2]))?;
        let c: ControlOutput = decode(get(KEYS[3])?, "ControlOutput").map_err(bad(KEYS[3]))?;
        let m: MissionStatus = decode(get(KEYS[4])?, "MissionStatus").map_err(bad(KEYS[4]))?;
        // The columns carry their own times: the stream's clock (two thread-local map
        // updates, 4 % of the recorder's instructions when set every tick) is set only when
        // something is logged at this tick.
        self.pending_time.set(Some((tick, sim_time_ns)));
        let ticks = tick as i64;
        let ns = sim_time_ns as i64;
        let data = TickData {
            truth: &t,
            frame: &fr,
            estimate: &e,
            control: &c,
            mission: &m,
        };
        let columns = &mut self.columns;
        tick_values(&data, &self.cfg, |i, v| {
            let col = &mut columns[i];
            col.ticks.push(ticks);
            col.times_ns.push(ns);
            col.values.push(v);
        });
        for (path, eta) in [("world/vehicle", &t.eta), ("world/estimate", &e.eta)] {
            let q = quat_ned_from_body(eta[3], eta[4], eta[5]);
            let p = self.poses.entry(path).or_default();
            p.ticks.push(ticks);
            p.times_ns.push(ns);
            p.translations.push(view([eta[0], eta[1], eta[2]]));
            p.quaternions
                .push(RotationQuat(Quaternion::from_xyzw(q.map(|x| x as f32))));
        }
        self.buffered_ticks += 1;

        // Trajectories.
        if tick.is_multiple_of(TRAIL_STRIDE) {
            let rec = clock(&self.rec, &self.pending_time);
            self.trail_true
                .push(rec, view([t.eta[0], t.eta[1], t.eta[2]]))?;
            self.trail_est
                .push(rec, view([e.eta[0], e.eta[1], e.eta[2]]))?;
        }
        if tick.is_multiple_of(TRAIL_EVERY) {
            let rec = clock(&self.rec, &self.pending_time);
            self.trail_true.log(rec)?;
            self.trail_est.log(rec)?;
        }

        // LOS look-ahead beam (eq. 2.46–2.47), from the estimated position the controller
        // steers by to the look-ahead point at the same depth.
        if tick.is_multiple_of(TRAIL_STRIDE) {
            let la = c.lookahead_point_ne_m;
            if la.iter().all(|x| x.is_finite()) {
                self.los.ticks.push(ticks);
                self.los.times_ns.push(ns);
                self.los.strips.push([
                    view([e.eta[0], e.eta[1], e.eta[2]]),
                    view([la[0], la[1], e.eta[2]]),
                ]);
            }
        }

        // The MPC's predicted altitudes, placed along track at u·h per step under the ice.
        if let Some(mpc) = &c.mpc {
            let (s, co) = e.eta[5].sin_cos();
            let u = mpc.inputs[0];
            let pts: Vec<[f32; 3]> = mpc
                .predicted_altitude_m
                .iter()
                .enumerate()
                .filter_map(|(k, a)| {
                    let dist = u * self.cfg.mpc_dt_s * (k + 1) as f64;
                    let (n, ee) = (e.eta[0] + dist * co, e.eta[1] + dist * s);
                    let draft = self.cfg.ice.draft_at(n, ee).ok()?;
                    a.is_finite().then(|| view([n, ee, draft + a]))
                })
                .collect();
            if pts.len() >= 2 {
                self.clock().log(
                    "world/mpc/prediction",
                    &rerun::LineStrips3D::new([pts])
                        .with_colors([color([148, 103, 189])])
                        .with_radii([0.2f32]),
                )?;
            }
        }

        // Collisions: every contact so far.
        if !t.collisions.is_empty() {
            for col in &t.collisions {
                self.collisions.push(view(col.position_ned_m));
                self.collision_labels.push(format!(
                    "collision {:.1} s, {:.2} m/s",
                    col.t_s, col.speed_mps
                ));
                let ev = EventRecord {
                    t_s: col.t_s,
                    kind: "collision".into(),
                    severity: Severity::Error,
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
                self.event("plant", &ev)?;
            }
            self.stats.collisions = self.collisions.len() as u64;
            self.clock().log(
                "world/collisions",
                &rerun::Points3D::new(self.collisions.clone())
                    .with_labels(self.collision_labels.clone()),
            )?;
        }
        for ev in &c.events {
            self.event("controller", ev)?;
        }
        for ev in &m.events {
            self.event("supervisor", ev)?;
        }

        self.stats.ticks += 1;
        self.stats.last_tick = Some(tick);
        if self.buffered_ticks >= self.flush_ticks || self.last_flush.elapsed() >= self.flush_wall {
            self.flush_columns()?;
        }
        Ok(())
    }

    /// Sends every buffered column (one chunk per entity).
    pub fn flush_columns(&mut self) -> Result<(), RecorderError> {
        self.last_flush = Instant::now();
        self.buffered_ticks = 0;
        let time_columns = |ticks: Vec<i64>, ns: Vec<i64>| {
            [
                TimeColumn::new_sequence(TICK, ticks),
                TimeColumn::new(Some(true), Timeline::new_duration(SIM_TIME), ns.into()),
            ]
        };
        for (style, col) in STYLES.iter().zip(&mut self.columns) {
            if col.values.is_empty() {
                continue;
            }
            let n = col.values.len();
            let col = std::mem::replace(col, Column::with_capacity(n));
            send_in_order(
                &self.rec,
                style.path,
                time_columns(col.ticks, col.times_ns),
                rerun::Scalars::new(col.values).columns_of_unit_batches()?,
            )?;
        }
        let los = std::mem::take(&mut self.los);
        if !los.ticks.is_empty() {
            send_in_order(
                &self.rec,
                "world/los",
                time_columns(los.ticks, los.times_ns),
                rerun::LineStrips3D::update_fields()
                    .with_strips(los.strips)
                    .columns_of_unit_batches()?,
            )?;
        }
        for (path, p) in std::mem::take(&mut self.poses) {
            if p.ticks.is_empty() {
                continue;
            }
            send_in_order(
                &self.rec,
                path,
                time_columns(p.ticks, p.times_ns),
                rerun::Transform3D::update_fields()
                    .with_many_translation(p.translations)
                    .with_many_quaternion(p.quaternions)
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    /// Sends everything still buffered and flushes the stream (bounded by `timeout`, so a
    /// viewer that went away cannot hold the run). Returns what was recorded.
    pub fn finish(&mut self, timeout: Duration) -> RecorderStats {
        if let Err(e) = self.flush_columns() {
            self.error.get_or_insert(e.to_string());
        }
        if let Some(k) = self.stats.last_tick {
            self.set_time(k, k * self.dt_ns);
        }
        let _ = self.trail_true.log(&self.rec);
        let _ = self.trail_est.log(&self.rec);
        if let Err(e) = self.rec.flush_with_timeout(timeout) {
            self.error
                .get_or_insert(format!("flushing the recording: {e}"));
        }
        self.stats.clone()
    }

    /// What was recorded so far.
    pub fn stats(&self) -> &RecorderStats {
        &self.stats
    }

    /// Logs a line in `events` at the last recorded tick (e.g. how the run ended).
    pub fn note(&mut self, severity: Severity, message: &str) {
        if let Some(k) = self.stats.last_tick {
            self.set_time(k, k * self.dt_ns);
        }
        let _ = self.rec.log(
            "events",
            &rerun::TextLog::new(format!("[recorder] {message}")).with_level(level(severity)),
        );
    }
}

/// Sets the stream's clock (this thread's) to `tick` and its sim time.
fn set_time(rec: &RecordingStream, tick: u64, sim_time_ns: u64) {
    rec.set_time_sequence(TICK, tick as i64);
    rec.set_time(SIM_TIME, TimeCell::from_duration_nanos(sim_time_ns as i64));
}

/// `rec` with its clock at the pending tick, if one is pending (then no longer).
fn clock<'a>(rec: &'a RecordingStream, pending: &Cell<Option<(u64, u64)>>) -> &'a RecordingStream {
    if let Some((tick, ns)) = pending.take() {
        set_time(rec, tick, ns);
    }
    rec
}

impl TickSink for Recorder {
    fn on_tick(&mut self, tick: u64, sim_time_ns: u64, samples: &TickSamples) {
        if let Err(e) = self.record(tick, sim_time_ns, samples) {
            self.bad_tick(e);
        }
    }
}
