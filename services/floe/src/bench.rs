//! `floe bench`: benchmarks measured in one run, so their ratios hold on a noisy machine.
//!
//! `floe bench bus`: the raw Zenoh one-way hop latency between two processes (ping-pong, the
//! same payload size as the chain's samples, blocking receive, congestion control Block,
//! express), free and with both processes on one CPU, and the per-tick cost of the
//! five-participant test chain over Zenoh as `floe run` places it (all five on one CPU,
//! `services/floe/src/placement.rs`) and with `--placement off`, then tick cost ÷ (hops per
//! tick × one-way hop), the hop being the shorter of the two medians.
//!
//! `floe bench` (the suite, [`suite`]): everything issue 10 asks for, in one run, printed as a
//! table and written as JSON (`runs/bench.json` unless `--json`):
//! 1. the thesis missions `uhi-general` (PID) and `uhi-mpc`, each run distributed (`floe run`:
//!    five service processes over Zenoh) and in-process (`floe run --in-process`) as child
//!    processes, their real-time factors from report.json, and their digests compared;
//! 2. the raw Zenoh one-way hop between two processes with the mean sample size of the mission
//!    (free and on one CPU), the distributed mission's per-tick cost ÷ (hops per tick × the
//!    shorter hop), and the distributed uhi-general without the recorder placed and with
//!    `--placement off`, in `--recorder-pairs` pairs (the order alternating), the gain the
//!    median over the pairs;
//! 3. the services' step costs measured inside an in-process mission (each participant's
//!    `step` timed: the core plus its input decoding and output encoding, as a run pays it):
//!    plant steps/s and real-time factor, sensors and estimator (EKF) steps/s; the controller's
//!    step on the ticks where the MPC solves (p50, p99) in `uhi-mpc`. Rates and quantiles are
//!    taken on the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), so that other processes on a
//!    shared machine do not count; the MPC's wall p99 is printed beside it. Reading that clock
//!    is a system call (0.77 µs on a VM), so the timer's own cost, measured in the same run on
//!    empty calls, is subtracted from every step. The plant alone (issue 10's "plant alone")
//!    is also timed in its own loop on the mission's commands ([`plant_alone`]): the same
//!    participant and workload, without the other services between its steps;
//! 4. `floe sweep` of `--sweep-seeds` seeds of `uhi-risk-willing` with one and with two jobs,
//!    in `--sweep-pairs` pairs (the order alternating), the speed-up the median over the pairs;
//! 5. the peak resident memory (VmHWM at exit) of each service process and of the clock in the
//!    distributed `uhi-general` run;
//! 6. the real-time factor of uhi-general with and without the Rerun recorder
//!    (`floe run --no-recorder`), distributed and in-process, in `--recorder-pairs` pairs
//!    (twice as many in-process), each pair back to back and the order alternating from pair
//!    to pair; the cost is the median over the pairs, with its range (issue 7's target: the
//!    recorder costs ≤ 20 % of the real-time factor). One pair moves by ±20 % with the load
//!    of this 2-core machine, more than the recorder's own cost.

use std::path::PathBuf;
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use anyhow::Context;
use floe_bus::testkit::chain_roster;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::cli::{new_session_id, BenchArgs, BusArgs, ChainArgs, Loopback};
use crate::launch::{free_port, spawn_floe, SocketDir};

fn bus_opts(
    session: &str,
    listen: Vec<String>,
    connect: Vec<String>,
    loopback: Loopback,
) -> floe_bus::BusOptions {
    floe_bus::BusOptions {
        session: session.to_string(),
        zenoh_config: None,
        listen,
        connect,
        join_timeout: Duration::from_secs(15),
        tick_timeout: Duration::from_secs(3),
        mesh: loopback.mesh(),
    }
}

/// The echo side: republishes every ping as a pong.
fn echo(session: &str, connect: &str, loopback: Loopback) -> anyhow::Result<i32> {
    let z = floe_bus::open_session(&bus_opts(
        session,
        vec![],
        vec![connect.to_string()],
        loopback,
    ))?;
    let publisher = z
        .declare_publisher(format!("floe/{session}/bench/pong"))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let (tx, rx) = channel::<Vec<u8>>();
    let _sub = z
        .declare_subscriber(format!("floe/{session}/bench/ping"))
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().into_owned());
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let _tok = z
        .liveliness()
        .declare_token(format!("floe/{session}/echo/alive"))
        .wait();
    while let Ok(b) = rx.recv_timeout(Duration::from_secs(20)) {
        if b.is_empty() {
            break;
        }
        publisher
            .put(b)
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    Ok(0)
}

/// Median and p99 of the one-way hop (half the round trip) [s], over the links a local run
/// uses with `--loopback` (the echo connects to this process's endpoint). With `cpu`, both
/// processes (every thread of this one, and the echo) run on that CPU alone, as the members
/// of a placed run's loop do (`services/floe/src/placement.rs`).
fn ping_pong(
    pings: u64,
    payload: usize,
    loopback: Loopback,
    cpu: Option<usize>,
) -> anyhow::Result<(f64, f64)> {
    let _pinned = cpu.map(crate::placement::pin_this_process);
    let session = new_session_id();
    let sockets = if loopback.sockets() {
        Some(SocketDir::create()?)
    } else {
        None
    };
    let ep = match &sockets {
        Some(d) => d.endpoint("bench"),
        None => format!("tcp/127.0.0.1:{}", free_port()?),
    };
    let z = floe_bus::open_session(&bus_opts(&session, vec![ep.clone()], vec![], loopback))?;
    let (tx, rx) = channel::<Vec<u8>>();
    let _sub = z
        .declare_subscriber(format!("floe/{session}/bench/pong"))
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().into_owned());
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let (ttx, trx) = channel::<bool>();
    let _live = z
        .liveliness()
        .declare_subscriber(format!("floe/{session}/echo/alive"))
        .history(true)
        .callback(move |_| {
            let _ = ttx.send(true);
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let publisher = z
        .declare_publisher(format!("floe/{session}/bench/ping"))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut child = spawn_floe(
        "echo",
        &[
            "bench".into(),
            "bus".into(),
            "--echo".into(),
            session.clone(),
            "--json".into(),
            ep.clone(),
            "--loopback".into(),
            loopback.as_arg().into(),
        ],
        cpu,
    )?;
    trx.recv_timeout(Duration::from_secs(15))
        .context("echo process did not join")?;
    let body = vec![0xa5u8; payload.max(1)];
    // Warm up until the echo answers (its subscriber may need a moment after its token).
    let warm_deadline = Instant::now() + Duration::from_secs(10);
    loop {
        publisher
            .put(body.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        if rx.recv_timeout(Duration::from_millis(100)).is_ok() {
            break;
        }
        anyhow::ensure!(Instant::now() < warm_deadline, "echo never answered");
    }
    while rx.try_recv().is_ok() {}
    let mut rtts = Vec::with_capacity(pings as usize);
    for _ in 0..pings {
        let t = Instant::now();
        publisher
            .put(body.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        rx.recv_timeout(Duration::from_secs(5))
            .context("pong lost")?;
        rtts.push(t.elapsed().as_secs_f64());
    }
    publisher
        .put(Vec::<u8>::new())
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let _ = child.child.wait();
    rtts.sort_by(|a, b| a.total_cmp(b));
    let med = rtts[rtts.len() / 2] / 2.0;
    let p99 = rtts[(rtts.len() * 99 / 100).min(rtts.len() - 1)] / 2.0;
    Ok((med, p99))
}

/// The raw hops of one bench, each (median, p99) as [`ping_pong`] gives it.
struct Hops {
    /// Over the runs' links, both processes where the scheduler puts them.
    runs: (f64, f64),
    /// Over the runs' links, both processes on the CPU of a placed run's loop (None when
    /// nothing is placed: one CPU, or `--placement off`).
    one_cpu: Option<(usize, (f64, f64))>,
    /// The other link ([`Loopback::other`]) and its hop.
    other: Loopback,
    other_hop: (f64, f64),
}

impl Hops {
    /// The hop over the runs' links first (scheduler's placement, then on one CPU), then over
    /// the other link. `cpu` is the loop's CPU of a placed run.
    fn measure(
        pings: u64,
        payload: usize,
        runs: Loopback,
        cpu: Option<usize>,
    ) -> anyhow::Result<Hops> {
        let hop = ping_pong(pings, payload, runs, None)?;
        let one_cpu = match cpu {
            Some(c) => Some((c, ping_pong(pings, payload, runs, Some(c))?)),
            None => None,
        };
        let other = runs.other();
        Ok(Hops {
            runs: hop,
            one_cpu,
            other,
            other_hop: ping_pong(pings, payload, other, None)?,
        })
    }

    /// The floor a tick is measured against: the shorter median of the runs' links, free or
    /// on one CPU (the placed runs' members hand over on one CPU).
    fn floor(&self) -> f64 {
        self.one_cpu
            .map(|(_, (m, _))| m.min(self.runs.0))
            .unwrap_or(self.runs.0)
    }

    /// Which of the two [`Hops::floor`] is.
    fn floor_is(&self) -> &'static str {
        match self.one_cpu {
            Some((_, (m, _))) if m < self.runs.0 => "the hop on one CPU",
            _ => "the hop",
        }
    }
}

/// Where the bench's placed runs put their loop (the chain's and the mission's are placed on
/// the same CPUs: the loop on the one this process runs on).
fn loop_cpu() -> Option<usize> {
    let auto = crate::placement::PlacementMode::Auto;
    crate::placement::Placement::for_this_machine(&chain_roster(false), auto).map(|p| p.loop_cpu)
}

pub fn bench(a: BenchArgs) -> anyhow::Result<i32> {
    if let Some(session) = &a.echo {
        let connect = a
            .json
            .as_ref()
            .map(|p| p.display().to_string())
            .context("echo needs an endpoint")?;
        return echo(session, &connect, a.loopback);
    }
    match a.what.as_deref() {
        None | Some("all") => return suite(&a),
        Some("bus") => {}
        Some(other) => {
            anyhow::bail!("floe bench {other}: expected nothing or `all` (the suite), or `bus`")
        }
    }
    // Size the chain's samples like the payload under test.
    let pad = a.payload.saturating_sub(64);
    let envelope_bytes = {
        let v = floe_schemas::ChainValue {
            state: 0,
            inputs: vec![0; 1 + pad / 8],
            x: 0.0,
        };
        let payload = floe_schemas::encode(&v)?;
        payload.len() + 64
    };
    let placed_cpu = loop_cpu();
    let h = Hops::measure(a.pings, envelope_bytes, a.loopback, placed_cpu)?;
    let (hop_med, hop_p99) = h.runs;
    let (other, (other_med, other_p99)) = (h.other, h.other_hop);
    let chain = |placement| ChainArgs {
        transport: "zenoh".into(),
        ticks: a.ticks,
        seed: 1,
        decimate: false,
        pad,
        kill: vec![],
        stop: vec![],
        absent: vec![],
        inject: vec![],
        json: true,
        placement,
        bus: BusArgs {
            session: None,
            zenoh_config: None,
            connect: vec![],
            listen: vec![],
            loopback: a.loopback,
            mesh: false,
            join_timeout: 15.0,
            tick_timeout: 3.0,
        },
    };
    // The chain as `floe run` places it, then left to the scheduler (the comparison).
    let tick_of = |placement| -> anyhow::Result<f64> {
        let summary = crate::testkit_cmd::run_chain(&chain(placement))?;
        Ok(summary.ticks_wall_s / a.ticks as f64)
    };
    let tick_s = tick_of(crate::placement::PlacementMode::Auto)?;
    let free_tick_s = match placed_cpu {
        Some(_) => Some(tick_of(crate::placement::PlacementMode::Off)?),
        None => None,
    };
    let hops = chain_roster(false).critical_hops();
    let floor = h.floor();
    let ratio = tick_s / (hops as f64 * floor);
    println!(
        "floe bench bus  (payload ≈ {envelope_bytes} B per sample, {} cores)",
        num_cpus()
    );
    println!(
        "  raw zenoh one-way hop      median {:8.1} µs   p99 {:8.1} µs   ({} round trips, {})",
        hop_med * 1e6,
        hop_p99 * 1e6,
        a.pings,
        a.loopback.describe()
    );
    if let Some((cpu, (m, p))) = h.one_cpu {
        println!(
            "    both on CPU {cpu:<11} median {:8.1} µs   p99 {:8.1} µs",
            m * 1e6,
            p * 1e6
        );
    }
    println!(
        "    the same over {:<13} median {:8.1} µs   p99 {:8.1} µs   ({:.2} × the run's)",
        other.describe(),
        other_med * 1e6,
        other_p99 * 1e6,
        other_med / hop_med.max(1e-12)
    );
    let placed = match placed_cpu {
        Some(c) => format!("the five on CPU {c}"),
        None => "not placed".to_string(),
    };
    println!(
        "  chain tick (5 processes)   mean   {:8.1} µs   {:8.0} ticks/s   ({} ticks, {}, {placed})",
        tick_s * 1e6,
        1.0 / tick_s,
        a.ticks,
        a.loopback.describe()
    );
    if let Some(f) = free_tick_s {
        println!(
            "    --placement off          mean   {:8.1} µs   {:8.0} ticks/s   ({:.2} × the placed tick)",
            f * 1e6,
            1.0 / f,
            f / tick_s.max(1e-12)
        );
    }
    println!("  hops per tick              {hops}");
    println!(
        "  tick ÷ (hops × hop)        {ratio:8.2}   (target ≤ 1.5; against {}, {:.1} µs)",
        h.floor_is(),
        floor * 1e6
    );
    if let Some(path) = &a.json {
        let j = serde_json::json!({
            "payload_bytes": envelope_bytes,
            "hop_one_way_median_us": hop_med * 1e6,
            "hop_one_way_p99_us": hop_p99 * 1e6,
            "hop_one_cpu_median_us": h.one_cpu.map(|(_, (m, _))| m * 1e6),
            "hop_one_cpu_p99_us": h.one_cpu.map(|(_, (_, p))| p * 1e6),
            "floor_us": floor * 1e6,
            "loopback": a.loopback.as_arg(),
            "other_loopback": other.as_arg(),
            "other_hop_one_way_median_us": other_med * 1e6,
            "other_hop_one_way_p99_us": other_p99 * 1e6,
            "chain_tick_us": tick_s * 1e6,
            "chain_ticks_per_s": 1.0 / tick_s,
            "chain_loop_cpu": placed_cpu,
            "chain_tick_placement_off_us": free_tick_s.map(|f| f * 1e6),
            "hops_per_tick": hops,
            "ratio": ratio,
        });
        std::fs::write(path, serde_json::to_string_pretty(&j)?)?;
    }
    Ok(0)
}

fn num_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// (tick, wall seconds, thread CPU seconds) of every step.
type StepTimes = std::sync::Arc<std::sync::Mutex<Vec<(u64, f64, f64)>>>;

/// CPU time of the calling thread [s] (what a step costs whatever else the machine runs).
fn thread_cpu_s() -> f64 {
    // SAFETY: clock_gettime only writes the struct it is given.
    let mut ts: libc::timespec = unsafe { std::mem::zeroed() };
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A participant wrapper that records the wall and CPU time of every `step`.
struct Timed {
    inner: Box<dyn floe_bus::Participant>,
    times: StepTimes,
}

impl floe_bus::Participant for Timed {
    fn step(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        inputs: &floe_bus::Inputs<'_>,
    ) -> Result<Vec<floe_bus::Output>, floe_bus::StepError> {
        let (dt, dc, out) = timed(|| self.inner.step(tick, sim_time_ns, inputs));
        self.times.lock().expect("step times").push((tick, dt, dc));
        out
    }
}

/// One timed call: (wall s, thread CPU s, what `f` returned). Used by [`Timed`] and by the
/// timer's calibration ([`timer_overhead`]), so both measure the same instructions around `f`.
#[inline(always)]
fn timed<R>(f: impl FnOnce() -> R) -> (f64, f64, R) {
    let c = thread_cpu_s();
    let t = Instant::now();
    let r = f();
    let dt = t.elapsed().as_secs_f64();
    let dc = thread_cpu_s() - c;
    (dt, dc, r)
}

/// Empty calls timed by [`timer_overhead`].
const TIMER_CALIBRATION_CALLS: usize = 20_000;

/// What [`timed`] adds to every interval it measures, as (wall s, CPU s): the medians over
/// [`TIMER_CALIBRATION_CALLS`] empty calls. Reading the thread's CPU clock is a system call
/// (0.77 µs each on the 2026-12-21 AMD EPYC VM, against 28 ns for the monotonic clock), and
/// about one call's worth falls inside every interval: a fifth of a plant step there. The
/// per-step rates of the table are corrected by it.
fn timer_overhead() -> (f64, f64) {
    let mut wall = Vec::with_capacity(TIMER_CALIBRATION_CALLS);
    let mut cpu = Vec::with_capacity(TIMER_CALIBRATION_CALLS);
    for _ in 0..TIMER_CALIBRATION_CALLS {
        let (dw, dc, ()) = timed(|| std::hint::black_box(()));
        wall.push(dw);
        cpu.push(dc);
    }
    (quantile(&mut wall, 0.5), quantile(&mut cpu, 0.5))
}

/// Mean payload bytes per sample, and the plant's inputs and outputs for [`plant_alone`] (a
/// sink).
#[derive(Default)]
struct SizeSink {
    bytes: u64,
    samples: u64,
    /// The controller's command of every tick (the plant reads tick k−1's at tick k).
    commands: Vec<Vec<u8>>,
    /// The plant's truth of every tick, hashed.
    truths: Vec<u64>,
}

impl floe_bus::TickSink for SizeSink {
    fn on_tick(&mut self, _: u64, _: u64, samples: &floe_bus::TickSamples) {
        let views: Vec<_> = samples
            .iter()
            .map(|(k, s)| floe_bus::SampleView::of(k, s))
            .collect();
        self.on_tick_views(0, 0, &views);
    }

    fn on_tick_views(&mut self, _: u64, _: u64, samples: &[floe_bus::SampleView<'_>]) {
        for s in samples {
            self.bytes += s.payload.len() as u64;
            self.samples += 1;
            match s.key {
                "controller/command" => self.commands.push(s.payload.to_vec()),
                "plant/truth" => self.truths.push(fnv(s.payload)),
                _ => {}
            }
        }
    }
}

/// FNV-1a 64 of some bytes (checks that [`plant_alone`] computed what the mission did).
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Passes of [`plant_alone`]; the median counts.
const PLANT_ALONE_PASSES: usize = 5;

/// The plant alone (issue 10: "plant alone ≥ 20,000× real time"): the plant participant as
/// the mission built it, stepped in its own loop on the commands the controller sent in the
/// timed mission (decode, core, encode: everything its process does but the bus), timed by
/// the thread's CPU clock around the whole loop, so no timer sits between steps. Returns the
/// median steps per CPU second over [`PLANT_ALONE_PASSES`] passes. The first pass checks every
/// truth against the mission's, so the workload is the mission's, tick for tick.
fn plant_alone(path: &std::path::Path, sink: &SizeSink) -> anyhow::Result<f64> {
    let s = crate::scenario::Scenario::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let base = path.parent().unwrap_or(std::path::Path::new("."));
    let roster = crate::services::roster(vec![]);
    let specs = &roster
        .get("plant")
        .ok_or_else(|| anyhow::anyhow!("the roster has no plant"))?
        .inputs;
    anyhow::ensure!(
        sink.commands.len() == sink.truths.len() && !sink.truths.is_empty(),
        "the timed mission recorded {} commands and {} truths",
        sink.commands.len(),
        sink.truths.len()
    );
    let mut rates = Vec::with_capacity(PLANT_ALONE_PASSES);
    for pass in 0..PLANT_ALONE_PASSES {
        let mut plant = crate::services::build(&s, base, "plant")?;
        let ticks = sink.truths.len() as u64;
        let mut outs = Vec::with_capacity(if pass == 0 { ticks as usize } else { 0 });
        let c0 = thread_cpu_s();
        for k in 0..ticks {
            let payloads = [(k > 0).then(|| sink.commands[k as usize - 1].as_slice())];
            let inputs = floe_bus::Inputs {
                specs,
                payloads: &payloads,
            };
            let out = plant
                .step(k, k * s.dt_ns(), &inputs)
                .map_err(|e| anyhow::anyhow!("plant alone, tick {k}: {e}"))?;
            if pass == 0 {
                outs.push(out);
            } else {
                std::hint::black_box(out);
            }
        }
        let cpu = thread_cpu_s() - c0;
        for (k, out) in outs.iter().enumerate() {
            anyhow::ensure!(
                out.len() == 1 && fnv(&out[0].payload) == sink.truths[k],
                "plant alone: tick {k}'s truth differs from the timed mission's"
            );
        }
        rates.push(ticks as f64 / cpu.max(1e-12));
    }
    Ok(median(&rates))
}

/// What one timed in-process mission measured.
struct TimedMission {
    /// (tick, wall s, CPU s) of every service's steps, in roster order.
    times: Vec<Vec<(u64, f64, f64)>>,
    /// Mean payload of a sample [B].
    mean_bytes: f64,
    dt_s: f64,
    /// MPC solve period in ticks.
    mpc_every: u64,
    /// What the sink kept (the plant's commands and truths).
    sink: SizeSink,
}

/// Times every service's step in an in-process run of `path`.
/// `overhead` (wall s, CPU s; [`timer_overhead`]) is subtracted from every step's times, so a
/// single step can come out slightly negative; sums and quantiles are what the table uses.
fn timed_mission(path: &std::path::Path, overhead: (f64, f64)) -> anyhow::Result<TimedMission> {
    let s = crate::scenario::Scenario::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let base = path.parent().unwrap_or(std::path::Path::new("."));
    let mut parts: Vec<Box<dyn floe_bus::Participant>> = Vec::new();
    let mut handles: Vec<StepTimes> = Vec::new();
    for p in crate::run::build_all(&s, base)? {
        let times: StepTimes = Default::default();
        times
            .lock()
            .expect("step times")
            .reserve(s.last_tick() as usize + 1);
        handles.push(times.clone());
        parts.push(Box::new(Timed { inner: p, times }));
    }
    let mut sink = SizeSink::default();
    let roster = crate::services::roster(vec![]);
    floe_bus::run_in_process(&roster, &mut parts, s.last_tick(), s.dt_ns(), &mut sink)
        .map_err(|(e, _)| anyhow::anyhow!("{}: {e}", path.display()))?;
    drop(parts);
    Ok(TimedMission {
        times: handles
            .into_iter()
            .map(|h| {
                let mut v = std::mem::take(&mut *h.lock().expect("step times"));
                for (_, w, c) in &mut v {
                    *w -= overhead.0;
                    *c -= overhead.1;
                }
                v
            })
            .collect(),
        mean_bytes: sink.bytes as f64 / sink.samples.max(1) as f64,
        dt_s: s.scenario.dt_s,
        mpc_every: (s.controller.mpc.dt_s / s.scenario.dt_s).round().max(1.0) as u64,
        sink,
    })
}

/// What `floe run` reported (report.json) and the run's wall time.
#[derive(Clone)]
struct MissionRun {
    rtf: f64,
    wall_s: f64,
    sim_s: f64,
    /// CPU time of every process of the run (the clock and the services) [s].
    cpu_s: f64,
    ticks: u64,
    digest: String,
    outcome: String,
}

/// One with/without-recorder pair.
struct RecorderPair {
    rtf_with: f64,
    rtf_without: f64,
    cpu_s_with: f64,
    cpu_s_without: f64,
    digest_equal: bool,
    cost: f64,
}

/// The recorder's cost over several pairs of one kind of run.
struct RecorderCost {
    how: &'static str,
    pairs: Vec<RecorderPair>,
    median: f64,
    min: f64,
    max: f64,
}

impl RecorderCost {
    fn of(
        how: &'static str,
        runs: &[(MissionRun, MissionRun)],
        cost: impl Fn(&MissionRun, &MissionRun) -> f64,
    ) -> RecorderCost {
        let pairs: Vec<RecorderPair> = runs
            .iter()
            .map(|(w, b)| RecorderPair {
                rtf_with: w.rtf,
                rtf_without: b.rtf,
                cpu_s_with: w.cpu_s,
                cpu_s_without: b.cpu_s,
                digest_equal: w.digest == b.digest,
                cost: cost(w, b),
            })
            .collect();
        let costs: Vec<f64> = pairs.iter().map(|p| p.cost).collect();
        let (min, max) = range(&costs);
        RecorderCost {
            how,
            median: median(&costs),
            min,
            max,
            pairs,
        }
    }
}

/// The smallest and the largest value (∞ and −∞ for none).
fn range(xs: &[f64]) -> (f64, f64) {
    xs.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// The median (the mean of the middle two for an even count); NaN for none.
fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Runs `floe run SCENARIO` as a child process (distributed, or `--in-process`).
fn floe_run(
    scenario: &std::path::Path,
    in_process: bool,
    out: &std::path::Path,
    rss_dir: Option<&std::path::Path>,
    recorder: bool,
    loopback: Loopback,
    extra: &[&str],
) -> anyhow::Result<MissionRun> {
    let exe = std::env::current_exe().context("locating the floe binary")?;
    let mut cmd = std::process::Command::new(exe);
    crate::launch::own_zenoh_runtime(&mut cmd);
    cmd.arg("run")
        .arg(scenario)
        .arg("--quiet")
        .arg("--loopback")
        .arg(loopback.as_arg())
        .arg("--out")
        .arg(out);
    if in_process {
        cmd.arg("--in-process");
    }
    if !recorder {
        cmd.arg("--no-recorder");
    }
    cmd.args(extra);
    if let Some(d) = rss_dir {
        std::fs::create_dir_all(d)?;
        cmd.env(crate::run::PEAK_RSS_DIR_ENV, d);
    }
    let cpu0 = crate::sweep::children_cpu_time_s();
    let status = cmd
        .stdout(std::process::Stdio::null())
        .status()
        .with_context(|| format!("floe run {}", scenario.display()))?;
    let cpu_s = crate::sweep::children_cpu_time_s() - cpu0;
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json"))
            .with_context(|| format!("{}/report.json", out.display()))?,
    )?;
    // A mission the supervisor aborts (uhi-general at seed 1 hits a keel and aborts) still
    // measures the bus and the cores over the ticks it ran; a failed run does not.
    let outcome = report["outcome"].as_str().unwrap_or("");
    anyhow::ensure!(
        status.success() || outcome.starts_with("aborted"),
        "floe run {}{} did not complete: {}",
        scenario.display(),
        if in_process { " --in-process" } else { "" },
        report["outcome"]
    );
    Ok(MissionRun {
        rtf: report["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        wall_s: report["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        sim_s: report["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        cpu_s,
        ticks: report["ticks"].as_u64().unwrap_or(0),
        digest: report["digest"].as_str().unwrap_or("").to_string(),
        outcome: report["outcome"].as_str().unwrap_or("").to_string(),
    })
}

/// Pair `i` of a comparison: (`run(true)`, `run(false)`), run back to back, `run(true)` first
/// in the even pairs and second in the odd ones, so that neither side always goes first.
fn alternating_pair<T>(
    i: usize,
    run: impl Fn(bool) -> anyhow::Result<T>,
) -> anyhow::Result<(T, T)> {
    if i % 2 == 1 {
        let second = run(false)?;
        Ok((run(true)?, second))
    } else {
        let first = run(true)?;
        Ok((first, run(false)?))
    }
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    crate::sweep::percentile(v, q)
}

/// `floe bench`: the whole suite (see the module doc).
pub fn suite(a: &BenchArgs) -> anyhow::Result<i32> {
    let out = &a.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let scen = |stem: &str| a.scenarios.join(format!("{stem}.toml"));
    let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_default()
    };
    let load_before = load();
    eprintln!(
        "floe bench: {} cores, {cpu_model}, load {load_before}",
        num_cpus()
    );

    // 3. Cores, timed inside in-process missions (also gives the mean sample size).
    eprintln!("floe bench: timing the services in-process (uhi-general, uhi-mpc)");
    let overhead = timer_overhead();
    let general = timed_mission(&scen("uhi-general"), overhead)?;
    let mpc = timed_mission(&scen("uhi-mpc"), overhead)?;
    // Steps per second of CPU time (the machine is shared: wall time counts other processes).
    let steps_per_s = |m: &TimedMission, i: usize| {
        let total: f64 = m.times[i].iter().map(|(_, _, c)| c).sum();
        m.times[i].len() as f64 / total.max(1e-12)
    };
    let plant_sps = steps_per_s(&general, 0);
    let plant_alone_sps = plant_alone(&scen("uhi-general"), &general.sink)?;
    let sensors_sps = steps_per_s(&general, 1);
    let ekf_sps = steps_per_s(&general, 2);
    let controller_pid_sps = steps_per_s(&general, 3);
    let supervisor_sps = steps_per_s(&general, 4);
    let mpc_solves = || {
        mpc.times[3]
            .iter()
            .filter(|(k, _, _)| k.is_multiple_of(mpc.mpc_every))
    };
    let mut mpc_ticks: Vec<f64> = mpc_solves().map(|(_, _, c)| *c).collect();
    let mut mpc_wall: Vec<f64> = mpc_solves().map(|(_, w, _)| *w).collect();
    let mpc_p50 = quantile(&mut mpc_ticks, 0.5);
    let mpc_p99 = quantile(&mut mpc_ticks, 0.99);
    let mpc_wall_p99 = quantile(&mut mpc_wall, 0.99);

    // 1. Missions, distributed and in-process, as `floe run` runs them.
    let mut missions = vec![];
    let rss_dir = out.join("peak-rss");
    let _ = std::fs::remove_dir_all(&rss_dir);
    // 6. The recorder's cost: uhi-general also without it, each run right after its run with it.
    let mut bare: Vec<MissionRun> = vec![];
    for stem in ["uhi-general", "uhi-mpc"] {
        eprintln!("floe bench: floe run {stem} (distributed, then in-process)");
        let with_bare = stem == "uhi-general";
        let bare_dir = |tag: &str| out.join(format!("{stem}-{tag}-no-recorder"));
        let dist = floe_run(
            &scen(stem),
            false,
            &out.join(format!("{stem}-zenoh")),
            with_bare.then_some(rss_dir.as_path()),
            true,
            a.loopback,
            &[],
        )?;
        if with_bare {
            eprintln!("floe bench: floe run {stem} --no-recorder (distributed)");
            bare.push(floe_run(
                &scen(stem),
                false,
                &bare_dir("zenoh"),
                None,
                false,
                a.loopback,
                &[],
            )?);
        }
        let inproc = floe_run(
            &scen(stem),
            true,
            &out.join(format!("{stem}-inproc")),
            None,
            true,
            a.loopback,
            &[],
        )?;
        if with_bare {
            eprintln!("floe bench: floe run {stem} --no-recorder (in-process)");
            bare.push(floe_run(
                &scen(stem),
                true,
                &bare_dir("inproc"),
                None,
                false,
                a.loopback,
                &[],
            )?);
        }
        missions.push((stem, dist, inproc));
    }
    // More pairs, alternating which run goes first (the first pairs were with, then without).
    let mut pairs: [(&str, Vec<(MissionRun, MissionRun)>); 2] = [
        (
            "distributed",
            vec![(missions[0].1.clone(), bare[0].clone())],
        ),
        ("in-process", vec![(missions[0].2.clone(), bare[1].clone())]),
    ];
    for (k, (how, runs)) in pairs.iter_mut().enumerate() {
        let in_process = k == 1;
        let n = if in_process {
            2 * a.recorder_pairs
        } else {
            a.recorder_pairs
        };
        for i in 1..n {
            eprintln!("floe bench: recorder pair {} of {n} ({how})", i + 1);
            let dir = |tag: &str| out.join(format!("recorder-pair-{how}-{tag}"));
            let run = |with: bool| {
                let tag = if with { "with" } else { "without" };
                floe_run(
                    &scen("uhi-general"),
                    in_process,
                    &dir(tag),
                    None,
                    with,
                    a.loopback,
                    &[],
                )
            };
            runs.push(alternating_pair(i, run)?);
        }
    }
    // The placement's pairs (placed, `--placement off`), as many as the distributed recorder
    // pairs, back to back and the order alternating.
    let mut placement_pairs: Vec<(MissionRun, MissionRun)> = vec![];
    for i in 0..a.recorder_pairs.max(1) {
        eprintln!(
            "floe bench: placement pair {} of {} (distributed, no recorder)",
            i + 1,
            a.recorder_pairs.max(1)
        );
        let run = |placed: bool| {
            let (tag, extra): (&str, &[&str]) = if placed {
                ("placed", &[])
            } else {
                ("placement-off", &["--placement", "off"])
            };
            floe_run(
                &scen("uhi-general"),
                false,
                &out.join(format!("placement-pair-{tag}")),
                None,
                false,
                a.loopback,
                extra,
            )
        };
        placement_pairs.push(alternating_pair(i, run)?);
    }
    let placement_gain: Vec<f64> = placement_pairs
        .iter()
        .map(|(p, o)| p.rtf / o.rtf.max(1e-9))
        .collect();
    let pick = |f: fn(&(MissionRun, MissionRun)) -> f64| {
        median(&placement_pairs.iter().map(f).collect::<Vec<_>>())
    };
    let (gain_min, gain_max) = range(&placement_gain);
    // Cost as a share of the real-time factor without the recorder (≤ 0: no measurable cost).
    let cost = |with: &MissionRun, bare: &MissionRun| 1.0 - with.rtf / bare.rtf.max(1e-9);
    let rec_cost: Vec<RecorderCost> = pairs
        .iter()
        .map(|(how, runs)| RecorderCost::of(how, runs, cost))
        .collect();

    // 2. The bus floor with the mission's sample size.
    let payload = general.mean_bytes.round() as usize + 64;
    eprintln!("floe bench: raw Zenoh hop ({payload} B)");
    let h = Hops::measure(a.pings, payload, a.loopback, loop_cpu())?;
    let (hop_med, hop_p99) = h.runs;
    let (other, (other_med, other_p99)) = (h.other, h.other_hop);
    let floor = h.floor();
    let hops = crate::services::roster(vec![]).critical_hops();

    // 4. Sweep scaling, in pairs: one pair's halves meet different minutes of a shared VM.
    let sweep_args = |jobs: usize, pair: usize| crate::sweep::SweepArgs {
        scenario: scen("uhi-risk-willing"),
        seeds: a.sweep_seeds,
        seed0: None,
        jobs: Some(jobs),
        grid: vec![],
        duration: a.sweep_duration,
        out: Some(out.join(format!("sweep-pair{}-jobs{jobs}", pair + 1))),
        quiet: true,
    };
    let mut sweep_pairs = vec![];
    for i in 0..a.sweep_pairs.max(1) {
        eprintln!(
            "floe bench: floe sweep uhi-risk-willing, {} seeds, --jobs 1 / --jobs 2, pair {} of {}",
            a.sweep_seeds,
            i + 1,
            a.sweep_pairs.max(1)
        );
        let (one, two) = alternating_pair(i, |first| {
            crate::sweep::sweep(&sweep_args(if first { 1 } else { 2 }, i))
        })?;
        if let Some(why) = one.interrupted.as_ref().or(two.interrupted.as_ref()) {
            anyhow::bail!("floe bench: the sweep was {why}");
        }
        sweep_pairs.push((one, two));
    }
    let sweep_pick = |f: fn(&(crate::sweep::SweepResult, crate::sweep::SweepResult)) -> f64| {
        median(&sweep_pairs.iter().map(f).collect::<Vec<_>>())
    };
    let speedups: Vec<f64> = sweep_pairs
        .iter()
        .map(|(one, two)| one.wall_s / two.wall_s.max(1e-9))
        .collect();
    let speedup = median(&speedups);
    let (speedup_min, speedup_max) = range(&speedups);
    let jobs2_cpu_over_wall = sweep_pick(|(_, two)| two.cpu_s / two.wall_s.max(1e-9));

    // 5. Memory.
    let mut rss: Vec<(String, u64)> = vec![];
    for name in crate::services::SERVICES.iter().chain(["clock"].iter()) {
        let kb = std::fs::read_to_string(rss_dir.join(format!("{name}.vmhwm_kb")))
            .ok()
            .and_then(|t| t.trim().parse().ok())
            .with_context(|| format!("{name} wrote no peak RSS to {}", rss_dir.display()))?;
        rss.push((name.to_string(), kb));
    }
    let load_after = load();

    // The table.
    let mut t = String::new();
    let mut line = |l: String| {
        println!("{l}");
        t.push_str(&l);
        t.push('\n');
    };
    line(format!(
        "floe bench — {} cores, {cpu_model}, load {load_before} (before) / {load_after} (after)",
        num_cpus()
    ));
    line("| measurement | value | target | met |".into());
    line("|---|---|---|---|".into());
    let yes = |ok: bool| if ok { "yes" } else { "**no**" };
    for (stem, dist, inproc) in &missions {
        let target_in = if *stem == "uhi-mpc" { 2000.0 } else { 10_000.0 };
        line(format!(
            "| {stem} ({:.0} s sim, {}), distributed (5 processes over Zenoh) | {:.0}× real time ({:.2} s wall, {:.2} CPU-s in all 6 processes) | ≥ 200× | {} |",
            dist.sim_s,
            dist.outcome.split(':').next().unwrap_or(""),
            dist.rtf,
            dist.wall_s,
            dist.cpu_s,
            yes(dist.rtf >= 200.0)
        ));
        line(format!(
            "| {stem} ({:.0} s sim), in-process | {:.0}× real time ({:.2} s wall; {:.2} CPU-s = {:.0}× real time per CPU second) | ≥ {target_in:.0}× | {} |",
            inproc.sim_s,
            inproc.rtf,
            inproc.wall_s,
            inproc.cpu_s,
            inproc.sim_s / inproc.cpu_s.max(1e-9),
            yes(inproc.rtf >= target_in)
        ));
        line(format!(
            "| {stem} digests distributed = in-process | {} | equal | {} |",
            if dist.digest == inproc.digest {
                "equal"
            } else {
                "DIFFERENT"
            },
            yes(dist.digest == inproc.digest)
        ));
    }
    line(format!(
        "| raw Zenoh one-way hop, {payload} B, two processes, {} (the runs' links) | median {:.1} µs, p99 {:.1} µs | — | — |",
        a.loopback.describe(),
        hop_med * 1e6,
        hop_p99 * 1e6
    ));
    if let Some((cpu, (m, p))) = h.one_cpu {
        line(format!(
            "| the same hop, both processes on CPU {cpu} (as a placed run's loop) | median {:.1} µs, p99 {:.1} µs | — | — |",
            m * 1e6,
            p * 1e6
        ));
    }
    line(format!(
        "| the same hop over {} (`--loopback {}`) | median {:.1} µs, p99 {:.1} µs ({:.2} × the runs') | — | — |",
        other.describe(),
        other.as_arg(),
        other_med * 1e6,
        other_p99 * 1e6,
        other_med / hop_med.max(1e-12)
    ));
    line(format!(
        "| uhi-general distributed without the recorder: placed (the loop on one CPU) / `--placement off`, median of {} pairs | {:.0}× / {:.0}× real time = {:.2}× (pairs {:.2} … {:.2}×; CPU {:.2} s / {:.2} s) | — | — |",
        placement_pairs.len(),
        pick(|(p, _)| p.rtf),
        pick(|(_, o)| o.rtf),
        median(&placement_gain),
        gain_min,
        gain_max,
        pick(|(p, _)| p.cpu_s),
        pick(|(_, o)| o.cpu_s)
    ));
    let mut ratios = vec![];
    for (stem, dist, _) in &missions {
        let tick_s = dist.wall_s / dist.ticks.max(1) as f64;
        let ratio = tick_s / (hops as f64 * floor);
        ratios.push((stem.to_string(), tick_s, ratio));
        line(format!(
            "| {stem} per tick ÷ ({hops} hops × hop; {}) | {:.1} µs ÷ {:.1} µs = {ratio:.2} | ≤ 1.5 | {} |",
            h.floor_is(),
            tick_s * 1e6,
            hops as f64 * floor * 1e6,
            yes(ratio <= 1.5)
        ));
    }
    line(format!(
        "| timer overhead per timed step (median of {TIMER_CALIBRATION_CALLS} empty calls: two thread CPU clock reads), subtracted from the step rows below | {:.3} µs CPU, {:.3} µs wall | — | — |",
        overhead.1 * 1e6,
        overhead.0 * 1e6
    ));
    let plant_rtf = plant_sps * general.dt_s;
    let plant_alone_rtf = plant_alone_sps * general.dt_s;
    line(format!(
        "| plant alone: its participant (decode, core, encode) in its own loop on the mission's {} commands, median of {PLANT_ALONE_PASSES} passes, per CPU second | {plant_alone_sps:.0} steps/s = {plant_alone_rtf:.0}× real time | ≥ 20,000× | {} |",
        general.sink.commands.len(),
        yes(plant_alone_rtf >= 20_000.0)
    ));
    line(format!(
        "| plant step in the mission (core + codec, uhi-general, the other services between its steps), per CPU second | {plant_sps:.0} steps/s = {plant_rtf:.0}× real time | — | — |"
    ));
    line(format!(
        "| sensors step, per CPU second | {sensors_sps:.0} steps/s | — | — |"
    ));
    line(format!(
        "| estimator step (EKF + codec), per CPU second | {ekf_sps:.0} steps/s | ≥ 200,000 | {} |",
        yes(ekf_sps >= 200_000.0)
    ));
    line(format!(
        "| controller step (PID) / supervisor step, per CPU second | {controller_pid_sps:.0} / {supervisor_sps:.0} steps/s | — | — |"
    ));
    // What the five steps alone allow: a tick cannot cost less than their sum (the in-process
    // targets are measured against this ceiling).
    let steps_us = [
        plant_sps,
        sensors_sps,
        ekf_sps,
        controller_pid_sps,
        supervisor_sps,
    ]
    .iter()
    .map(|r| 1e6 / r.max(1e-9))
    .sum::<f64>();
    let ceiling_rtf = general.dt_s / (steps_us * 1e-6);
    line(format!(
        "| uhi-general: the five service steps alone, per tick (CPU) | {steps_us:.1} µs = at most {ceiling_rtf:.0}× real time in-process on one core | ≥ 10,000× needs ≤ {:.1} µs | {} |",
        general.dt_s * 1e6 / 10_000.0,
        yes(ceiling_rtf >= 10_000.0)
    ));
    line(format!(
        "| controller step on MPC ticks (uhi-mpc, {} solves), CPU time | p50 {:.3} ms, p99 {:.3} ms (wall p99 {:.3} ms) | p99 ≤ 2 ms | {} |",
        mpc_ticks.len(),
        mpc_p50 * 1e3,
        mpc_p99 * 1e3,
        mpc_wall_p99 * 1e3,
        yes(mpc_p99 <= 2e-3)
    ));
    line(format!(
        "| sweep {} seeds uhi-risk-willing{}: --jobs 1 / --jobs 2, median of {} pairs | {:.2} s / {:.2} s (medians), speed-up {speedup:.2}× (pairs {speedup_min:.2} … {speedup_max:.2}×; CPU {jobs2_cpu_over_wall:.2}× wall with 2 jobs) | ≥ 1.8× | {} |",
        a.sweep_seeds,
        a.sweep_duration.map(|d| format!(" ({d} s)")).unwrap_or_default(),
        sweep_pairs.len(),
        sweep_pick(|(one, _)| one.wall_s),
        sweep_pick(|(_, two)| two.wall_s),
        yes(speedup >= 1.8)
    ));
    for (name, kb) in &rss {
        line(format!(
            "| peak RSS {name} (uhi-general distributed) | {:.1} MB | ≤ 50 MB | {} |",
            *kb as f64 / 1024.0,
            if name == "clock" {
                "—"
            } else {
                yes(*kb as f64 / 1024.0 <= 50.0)
            }
        ));
    }
    for r in &rec_cost {
        line(format!(
            "| uhi-general {}: real time with / without the recorder, median of {} pairs | {:.0}× / {:.0}× (CPU {:.2} s / {:.2} s): the recorder costs {:.0} % (pairs {:.0} … {:.0} %) | ≤ 20 % | {} |",
            r.how,
            r.pairs.len(),
            median(&r.pairs.iter().map(|p| p.rtf_with).collect::<Vec<_>>()),
            median(&r.pairs.iter().map(|p| p.rtf_without).collect::<Vec<_>>()),
            median(&r.pairs.iter().map(|p| p.cpu_s_with).collect::<Vec<_>>()),
            median(&r.pairs.iter().map(|p| p.cpu_s_without).collect::<Vec<_>>()),
            r.median * 100.0,
            r.min * 100.0,
            r.max * 100.0,
            yes(r.median <= 0.20)
        ));
    }
    std::fs::write(out.join("bench.md"), &t)?;

    let j = serde_json::json!({
        "machine": { "cores": num_cpus(), "cpu": cpu_model, "load_before": load_before, "load_after": load_after },
        "missions": missions.iter().map(|(stem, d, i)| serde_json::json!({
            "scenario": stem, "distributed_rtf": d.rtf, "distributed_wall_s": d.wall_s,
            "in_process_rtf": i.rtf, "in_process_wall_s": i.wall_s, "ticks": d.ticks,
            "sim_s": d.sim_s, "distributed_cpu_s": d.cpu_s, "in_process_cpu_s": i.cpu_s,
            "digest_distributed": d.digest, "digest_in_process": i.digest,
            "outcome_distributed": d.outcome, "outcome_in_process": i.outcome,
        })).collect::<Vec<_>>(),
        "bus": {
            "payload_bytes": payload, "hop_one_way_median_us": hop_med * 1e6,
            "hop_one_way_p99_us": hop_p99 * 1e6, "hops_per_tick": hops,
            "hop_one_cpu_median_us": h.one_cpu.map(|(_, (m, _))| m * 1e6),
            "hop_one_cpu_p99_us": h.one_cpu.map(|(_, (_, p))| p * 1e6), "floor_us": floor * 1e6,
            "loopback": a.loopback.as_arg(), "other_loopback": other.as_arg(),
            "other_hop_one_way_median_us": other_med * 1e6, "other_hop_one_way_p99_us": other_p99 * 1e6,
            "per_tick": ratios.iter().map(|(s, t, r)| serde_json::json!({
                "scenario": s, "tick_us": t * 1e6, "ratio_to_floor": r })).collect::<Vec<_>>(),
        },
        "cores": {
            "plant_steps_per_s": plant_sps, "plant_rtf": plant_rtf,
            "plant_alone_steps_per_s": plant_alone_sps, "plant_alone_rtf": plant_alone_rtf,
            "sensors_steps_per_s": sensors_sps, "estimator_steps_per_s": ekf_sps,
            "controller_pid_steps_per_s": controller_pid_sps, "supervisor_steps_per_s": supervisor_sps,
            "mpc_tick_cpu_p50_ms": mpc_p50 * 1e3, "mpc_tick_cpu_p99_ms": mpc_p99 * 1e3,
            "mpc_tick_wall_p99_ms": mpc_wall_p99 * 1e3, "step_rates_basis": "thread CPU time",
            "timer_overhead_cpu_us": overhead.1 * 1e6, "timer_overhead_wall_us": overhead.0 * 1e6,
            "mpc_solves": mpc_ticks.len(), "five_steps_us_per_tick": steps_us,
            "in_process_ceiling_rtf": ceiling_rtf,
        },
        "placement": { "scenario": "uhi-general", "recorder": false,
            "gain_median": median(&placement_gain), "gain_min": gain_min, "gain_max": gain_max,
            "pairs": placement_pairs.iter().map(|(p, o)| serde_json::json!({
                "placed_rtf": p.rtf, "placed_cpu_s": p.cpu_s, "off_rtf": o.rtf,
                "off_cpu_s": o.cpu_s, "digest_equal": p.digest == o.digest })).collect::<Vec<_>>() },
        "sweep": { "seeds": a.sweep_seeds, "duration_s": a.sweep_duration,
            "speedup": speedup, "speedup_min": speedup_min, "speedup_max": speedup_max,
            "jobs2_cpu_over_wall": jobs2_cpu_over_wall,
            "pairs": sweep_pairs.iter().zip(&speedups).map(|((one, two), speedup)| serde_json::json!({
                "jobs1_wall_s": one.wall_s, "jobs1_cpu_s": one.cpu_s,
                "jobs2_wall_s": two.wall_s, "jobs2_cpu_s": two.cpu_s,
                "speedup": speedup })).collect::<Vec<_>>() },
        "peak_rss_kb": rss.iter().map(|(n, k)| (n.clone(), serde_json::json!(k))).collect::<serde_json::Map<_, _>>(),
        "recorder": rec_cost.iter().map(|r| serde_json::json!({
            "run": r.how, "cost_median": r.median, "cost_min": r.min, "cost_max": r.max,
            "pairs": r.pairs.iter().map(|p| serde_json::json!({
                "rtf_with": p.rtf_with, "rtf_without": p.rtf_without,
                "cpu_s_with": p.cpu_s_with, "cpu_s_without": p.cpu_s_without,
                "digest_equal": p.digest_equal, "cost": p.cost })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    let json = a
        .json
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/bench.json"));
    if let Some(d) = json.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(&json, serde_json::to_string_pretty(&j)? + "\n")?;
    println!(
        "wrote {} and {}",
        json.display(),
        out.join("bench.md").display()
    );
    Ok(0)
}
