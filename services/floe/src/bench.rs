//! `floe bench`: benchmarks measured in one run, so their ratios hold on a noisy machine.
//!
//! `floe bench bus`: the raw Zenoh one-way hop latency between two processes (ping-pong, the
//! same payload size as the chain's samples, blocking receive, congestion control Block,
//! express) and the per-tick cost of the five-participant test chain over Zenoh, then
//! tick cost ÷ (hops per tick × one-way hop).

use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use anyhow::Context;
use floe_bus::testkit::chain_roster;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::cli::{new_session_id, BenchArgs, BusArgs, ChainArgs};
use crate::launch::{free_port, spawn_floe};

fn bus_opts(session: &str, listen: Vec<String>, connect: Vec<String>) -> floe_bus::BusOptions {
    floe_bus::BusOptions {
        session: session.to_string(),
        zenoh_config: None,
        listen,
        connect,
        join_timeout: Duration::from_secs(15),
        tick_timeout: Duration::from_secs(3),
    }
}

/// The echo side: republishes every ping as a pong.
fn echo(session: &str, connect: &str) -> anyhow::Result<i32> {
    let z = floe_bus::open_session(&bus_opts(session, vec![], vec![connect.to_string()]))?;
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

/// Median and p99 of the one-way hop (half the round trip) [s].
fn ping_pong(pings: u64, payload: usize) -> anyhow::Result<(f64, f64)> {
    let session = new_session_id();
    let port = free_port()?;
    let ep = format!("tcp/127.0.0.1:{port}");
    let z = floe_bus::open_session(&bus_opts(&session, vec![ep.clone()], vec![]))?;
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
        ],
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

pub fn bench(a: BenchArgs) -> anyhow::Result<i32> {
    if let Some(session) = &a.echo {
        let connect = a
            .json
            .as_ref()
            .map(|p| p.display().to_string())
            .context("echo needs an endpoint")?;
        return echo(session, &connect);
    }
    anyhow::ensure!(
        a.what == "bus",
        "floe bench {}: only `bus` is available",
        a.what
    );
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
    let (hop_med, hop_p99) = ping_pong(a.pings, envelope_bytes)?;
    let chain = ChainArgs {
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
        bus: BusArgs {
            session: None,
            zenoh_config: None,
            connect: vec![],
            listen: vec![],
            join_timeout: 15.0,
            tick_timeout: 3.0,
        },
    };
    let summary = crate::testkit_cmd::run_chain(&chain)?;
    let hops = chain_roster(false).critical_hops();
    let tick_s = summary.ticks_wall_s / a.ticks as f64;
    let ratio = tick_s / (hops as f64 * hop_med);
    println!(
        "floe bench bus  (payload ≈ {envelope_bytes} B per sample, {} cores)",
        num_cpus()
    );
    println!(
        "  raw zenoh one-way hop      median {:8.1} µs   p99 {:8.1} µs   ({} round trips)",
        hop_med * 1e6,
        hop_p99 * 1e6,
        a.pings
    );
    println!(
        "  chain tick (5 processes)   mean   {:8.1} µs   {:8.0} ticks/s   ({} ticks)",
        tick_s * 1e6,
        1.0 / tick_s,
        a.ticks
    );
    println!("  hops per tick              {hops}");
    println!("  tick ÷ (hops × hop)        {ratio:8.2}   (target ≤ 1.5)");
    if let Some(path) = &a.json {
        let j = serde_json::json!({
            "payload_bytes": envelope_bytes,
            "hop_one_way_median_us": hop_med * 1e6,
            "hop_one_way_p99_us": hop_p99 * 1e6,
            "chain_tick_us": tick_s * 1e6,
            "chain_ticks_per_s": 1.0 / tick_s,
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
