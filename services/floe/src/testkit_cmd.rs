//! `floe testkit`: the backbone's five-participant test chain, in one process or as five
//! processes over Zenoh, with fault injection for the failure tests.

use std::time::Instant;

use anyhow::Context;
use floe_bus::testkit::{chain_name, chain_roster, ChainParticipant, CHAIN_LEN};
use floe_bus::{ClockConfig, NullSink, Participant};

use crate::cli::{new_session_id, BusArgs, ChainArgs};
use crate::launch::{open_clock_session, spawn_floe, ChildProc, Children, SocketDir};
use crate::placement::Placement;

/// Base step of the chain: 40 ms, as the thesis runs.
const DT_NS: u64 = 40_000_000;

pub fn chain(a: ChainArgs) -> anyhow::Result<i32> {
    let t0 = Instant::now();
    let result = run_chain_result(&a)?;
    report(&a, result, t0)
}

/// Runs the chain and returns its summary, or an error for a failed run.
pub fn run_chain(a: &ChainArgs) -> anyhow::Result<floe_bus::RunSummary> {
    match run_chain_result(a)? {
        Ok(s) => Ok(s),
        Err((e, _)) => Err(anyhow::anyhow!("chain run failed: {e}")),
    }
}

type ChainResult = Result<floe_bus::RunSummary, (floe_bus::BusError, floe_bus::RunSummary)>;

fn run_chain_result(a: &ChainArgs) -> anyhow::Result<ChainResult> {
    let roster = chain_roster(a.decimate);
    let last_tick = a.ticks.saturating_sub(1);
    let result = match a.transport.as_str() {
        "in-process" => {
            let mut parts: Vec<Box<dyn Participant>> = (0..CHAIN_LEN)
                .map(|i| {
                    let mut p = ChainParticipant::new(i, a.seed);
                    p.pad = a.pad;
                    Box::new(p) as Box<dyn Participant>
                })
                .collect();
            floe_bus::run_in_process(&roster, &mut parts, last_tick, DT_NS, &mut NullSink)
        }
        "zenoh" => {
            let session = a.bus.session.clone().unwrap_or_else(new_session_id);
            let mut bus = a.bus.clone();
            let (clock_session, sockets) = open_clock_session(&mut bus, &session)?;
            let placement = Placement::for_this_machine(&roster, a.placement);
            let cpu_of = |name: &str| placement.as_ref().map(|p| p.cpu_of(name));
            let mut child_bus = bus.clone();
            child_bus.listen.clear();
            if child_bus.zenoh_config.is_none() {
                child_bus.connect = bus.listen.clone();
            }
            let mut procs = Vec::new();
            for i in 0..CHAIN_LEN {
                let name = chain_name(i);
                if a.absent.contains(&name) {
                    continue;
                }
                let mut args = vec![
                    "testkit".into(),
                    "participant".into(),
                    name.clone(),
                    "--seed".into(),
                    a.seed.to_string(),
                    "--pad".into(),
                    a.pad.to_string(),
                    "--session".into(),
                    session.clone(),
                    "--join-timeout".into(),
                    child_bus.join_timeout.to_string(),
                    "--tick-timeout".into(),
                    child_bus.tick_timeout.to_string(),
                ];
                if a.decimate {
                    args.push("--decimate".into());
                }
                for c in &child_bus.connect {
                    args.extend(["--connect".into(), c.clone()]);
                }
                let earlier: Vec<String> =
                    procs.iter().map(|p: &ChildProc| p.name.clone()).collect();
                args.extend(SocketDir::link_args(
                    sockets.as_ref(),
                    bus.mesh,
                    &name,
                    &earlier,
                ));
                if let Some(z) = &child_bus.zenoh_config {
                    args.extend(["--zenoh-config".into(), z.display().to_string()]);
                }
                procs.push(
                    spawn_floe(&name, &args, cpu_of(&name))
                        .with_context(|| format!("starting {name}"))?,
                );
            }
            let everyone: Vec<String> = procs.iter().map(|p| p.name.clone()).collect();
            let mut children = Children::with_faults(procs, &a.kill, &a.stop, &a.inject, || {
                let mut o = child_bus.options(&session);
                o.listen.clear();
                // In a mesh the injector links to every process itself, as the last one.
                if let (Some(d), true) = (&sockets, o.mesh) {
                    o.connect.extend(everyone.iter().map(|n| d.endpoint(n)));
                }
                o
            })?;
            let cfg = ClockConfig {
                last_tick,
                dt_ns: DT_NS,
                window: floe_bus::GRANT_WINDOW,
            };
            let _pinned = placement
                .as_ref()
                .map(|p| crate::placement::pin_this_process(p.rest_cpu));
            let r = floe_bus::run_clock_on(
                clock_session,
                &bus.options(&session),
                &roster,
                &cfg,
                &mut NullSink,
                &mut children,
            );
            children.report_fault();
            let grace = if r.is_ok() { 3 } else { 1 };
            children.reap(std::time::Duration::from_secs(grace));
            r
        }
        other => anyhow::bail!("--transport {other}: expected `zenoh` or `in-process`"),
    };
    Ok(result)
}

fn report(a: &ChainArgs, result: ChainResult, t0: Instant) -> anyhow::Result<i32> {
    let wall = t0.elapsed().as_secs_f64();
    match result {
        Ok(s) => {
            if a.json {
                println!("{}", serde_json::to_string(&s)?);
            } else {
                println!(
                    "digest {}  ticks {}  samples {}  rejected {}  wall {:.3} s",
                    s.digest,
                    s.last_tick.map(|t| t + 1).unwrap_or(0),
                    s.samples,
                    s.rejections.total(),
                    wall
                );
            }
            Ok(0)
        }
        Err((e, s)) => {
            eprintln!("floe: run failed: {e}");
            eprintln!(
                "floe: complete ticks: {}, digest so far {}",
                s.last_tick.map(|t| t + 1).unwrap_or(0),
                s.digest
            );
            Ok(1)
        }
    }
}

pub fn participant(
    name: &str,
    seed: u64,
    decimate: bool,
    pad: usize,
    bus: &BusArgs,
) -> anyhow::Result<i32> {
    let roster = chain_roster(decimate);
    let index: usize = name
        .strip_prefix("chain")
        .and_then(|i| i.parse().ok())
        .filter(|i| *i < CHAIN_LEN)
        .with_context(|| {
            format!(
                "`{name}` is not a chain participant (chain0 … chain{})",
                CHAIN_LEN - 1
            )
        })?;
    let session = bus.session.clone().context("--session is required")?;
    let mut p = ChainParticipant::new(index, seed);
    p.pad = pad;
    match floe_bus::run_participant(&bus.options(&session), &roster, name, &mut p, DT_NS) {
        Ok(_) => Ok(0),
        Err(e) => {
            eprintln!("floe: {name}: {e}");
            Ok(1)
        }
    }
}
