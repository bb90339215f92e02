//! The hardening suite of the whole co-simulation (`floe run`, every service its own process
//! over Zenoh): process faults, hostile input on every topic, and safe defaults. The README
//! section "Hardening: what was tried and what held" tabulates what these tests try.
//!
//! * **Faults.** 20 seeded trials: each of the five services SIGKILLed and SIGSTOPped twice,
//!   at a tick drawn from a fixed seed. The documented bounds: a killed service ends the run
//!   within 2 s (its exit or its lost liveliness token), a frozen one at the tick timeout
//!   (1 s here) plus the clock's 50 ms polling; each with an error naming the service and
//!   the tick, the outcome `aborted: loss of contact with NAME`, and a run directory
//!   (report.json, events.jsonl, timeseries.csv, bus.log) complete and readable up to exactly
//!   that tick.
//! * **Hostile input.** A foreign peer (`--inject`, services/floe/src/inject.rs) publishes on
//!   every service topic: garbage, truncated, oversized and wrong-version samples each end the
//!   run naming the sender, the topic and the tick; foreign-session, unknown-sender,
//!   mismatched-key, stale, replayed (duplicated, out-of-order) samples and a 2,000-sample
//!   flood are rejected and counted, and the run keeps the digest of the clean run.
//! * **Safe defaults.** Every process of a default run listens on the loopback only and opens
//!   no UDP socket (multicast scouting is off); two concurrent runs on one Zenoh network keep
//!   their own digests.
//!
//! The runs use a copy of `scenarios/thesis/uhi-general.toml` cut to 60 s (1,500 ticks) and
//! run one at a time, so the timing bounds are not distorted by each other on 2 cores. Every
//! run has a hang guard: a run that does not end in time fails the test.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const SERVICES: [&str; 5] = ["plant", "sensors", "estimator", "controller", "supervisor"];
/// The service topics, as `participant/topic`.
const TOPICS: [&str; 5] = [
    "plant/truth",
    "sensors/measurements",
    "estimator/estimate",
    "controller/command",
    "supervisor/mission",
];
/// Ticks of the short scenario (60 s at Δt = 0.04 s: ticks 0 … 1500).
const TICKS: u64 = 1501;
/// The tick timeout of the fault trials [s].
const TICK_TIMEOUT_S: f64 = 1.0;
/// The documented bound on the detection of a killed service [s] (README "The bus").
const KILL_BOUND_S: f64 = 2.0;
/// Slack on the tick-timeout bound: the clock checks every 50 ms; the rest is for a loaded
/// 2-core CI machine.
const STOP_SLACK_S: f64 = 1.0;
/// Hang guard for one run [s].
const HANG_S: f64 = 60.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("floe-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The thesis scenario of Table 4.1 cut to `seconds`, written into `dir`.
fn cut_scenario(dir: &Path, seconds: u32) -> PathBuf {
    let src = std::fs::read_to_string(root().join("scenarios/thesis/uhi-general.toml")).unwrap();
    assert!(
        src.contains("duration_s = 1000.0"),
        "uhi-general duration changed"
    );
    let path = dir.join(format!("uhi-general-{seconds}s.toml"));
    let cut = src.replace("duration_s = 1000.0", &format!("duration_s = {seconds}.0"));
    std::fs::write(&path, cut).unwrap();
    path
}

/// The thesis scenario of Table 4.1 cut to 60 s.
fn short_scenario(dir: &Path) -> PathBuf {
    cut_scenario(dir, 60)
}

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
    dir: PathBuf,
}

impl Run {
    fn report(&self) -> Value {
        let p = self.dir.join("report.json");
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }
    /// `fault NAME tick TICK detected_after_s SECONDS`.
    fn fault_line(&self) -> (String, u64, f64) {
        let l = self
            .stdout
            .lines()
            .find(|l| l.starts_with("fault "))
            .unwrap_or_else(|| panic!("no fault line:\n{}\n{}", self.stdout, self.stderr));
        let w: Vec<&str> = l.split_whitespace().collect();
        (
            w[1].to_string(),
            w[3].parse().unwrap(),
            w[5].parse().unwrap(),
        )
    }
}

/// What a run does with a participant that never joins (`FLOE_ON_HANG`, README "The bus"):
/// with gdb at hand, the stacks of its threads, so that a failure at start-up shows where the
/// process hangs.
fn on_hang() -> Option<&'static str> {
    static GDB: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let gdb = *GDB.get_or_init(|| {
        Command::new("gdb")
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    });
    gdb.then_some(r#"gdb -batch -p "$FLOE_HANG_PID" -ex "thread apply all bt""#)
}

fn spawn(args: &[String], dir: &Path) -> Child {
    spawn_on_hang(args, dir, on_hang())
}

/// [`spawn`] with `FLOE_ON_HANG` set to `on_hang` (unset with `None`).
fn spawn_on_hang(args: &[String], dir: &Path, on_hang: Option<&str>) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_floe"));
    if let Some(c) = on_hang {
        cmd.env("FLOE_ON_HANG", c);
    }
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .spawn()
        .expect("floe starts")
}

fn finish(mut child: Child, dir: &Path, what: &str) -> Run {
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed().as_secs_f64() > HANG_S {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{what}: no end after {HANG_S} s (hang); stderr: {}",
                std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    // The stacks of a participant that never joined (`FLOE_ON_HANG`), for the failure message.
    if let Ok(files) = std::fs::read_dir(dir.join("run")) {
        for f in files.flatten() {
            if f.file_name().to_string_lossy().starts_with("hang-") {
                let text = std::fs::read_to_string(f.path()).unwrap_or_default();
                stderr += &format!("\n--- {} ---\n{text}", f.path().display());
            }
        }
    }
    Run {
        code: status.code().unwrap_or(-1),
        stdout: std::fs::read_to_string(dir.join("stdout.txt")).unwrap_or_default(),
        stderr,
        dir: dir.join("run"),
    }
}

fn run_args(scenario: &Path, dir: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "run".into(),
        scenario.display().to_string(),
        "--quiet".into(),
        "--out".into(),
        dir.join("run").display().to_string(),
    ];
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn floe_run(scenario: &Path, dir: &Path, extra: &[&str]) -> Run {
    let child = spawn(&run_args(scenario, dir, extra), dir);
    finish(child, dir, &format!("floe run {}", extra.join(" ")))
}

/// Reads the run directory and checks it is complete and consistent up to `ticks` complete
/// ticks: report.json, a timeseries row per tick 0..ticks, every events.jsonl line an object
/// with a tick below `ticks` (the clock's abort at `ticks`), and a bus.log of whole records
/// holding the five service samples of every tick 0..ticks.
fn check_run_dir(dir: &Path, ticks: u64) {
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = ts.lines().skip(1).collect();
    assert_eq!(
        rows.len() as u64,
        ticks,
        "timeseries rows in {}",
        dir.display()
    );
    for (i, r) in rows.iter().enumerate() {
        let t: u64 = r.split(',').next().unwrap().parse().unwrap();
        assert_eq!(t, i as u64, "timeseries row {i}");
    }
    let ev = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    for l in ev.lines() {
        let v: Value =
            serde_json::from_str(l).unwrap_or_else(|e| panic!("events.jsonl `{l}`: {e}"));
        assert!(
            v["tick"].as_u64().unwrap() <= ticks,
            "event beyond the end: {l}"
        );
    }
    let log = std::fs::read(dir.join("bus.log")).unwrap();
    assert_eq!(&log[..8], b"FLOEBUS1");
    let mut at = 8;
    let u64_at = |b: &[u8], i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
    let mut per_tick: std::collections::BTreeMap<u64, BTreeSet<String>> = Default::default();
    while at < log.len() {
        assert!(at + 8 <= log.len(), "bus.log: partial record at byte {at}");
        let tick = u64_at(&log, at);
        at += 8;
        let mut parts = Vec::new();
        for _ in 0..3 {
            assert!(at + 8 <= log.len(), "bus.log: partial length at byte {at}");
            let n = u64_at(&log, at) as usize;
            at += 8;
            assert!(at + n <= log.len(), "bus.log: partial field at byte {at}");
            parts.push(log[at..at + n].to_vec());
            at += n;
        }
        per_tick
            .entry(tick)
            .or_default()
            .insert(String::from_utf8(parts[0].clone()).unwrap());
    }
    assert_eq!(per_tick.len() as u64, ticks, "bus.log ticks");
    let want: BTreeSet<String> = TOPICS.iter().map(|s| s.to_string()).collect();
    for (i, (t, keys)) in per_tick.iter().enumerate() {
        assert_eq!(*t, i as u64, "bus.log tick order");
        assert_eq!(keys, &want, "bus.log samples of tick {t}");
    }
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// 20 trials: SIGKILL and SIGSTOP of each service, twice each, at seeded random ticks.
#[test]
fn killed_or_frozen_services_end_the_run_within_the_bound_naming_service_and_tick() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("trials");
    let scenario = short_scenario(&base);
    let mut x = 20_201_217_u64;
    let mut table = Vec::new();
    for trial in 0..20 {
        let service = SERVICES[trial % 5];
        let kill = (trial / 5) % 2 == 0;
        x = splitmix64(x);
        // The clock's watchdog injects at its first check (every 50 ms) at or after `at`, and a
        // service computes up to a grant window (64 ticks) past the clock: a fault injected in
        // the last 50 ms + 64 ticks of the run can land after the service has finished, and the
        // run then ends cleanly (seen at ≈ 5,000 ticks/s with `at` = 1192 of 1,500). Faults
        // fall by tick 819, which leaves 681 ticks: enough up to ≈ 12,000 ticks/s.
        let at = 20 + x % 800;
        let dir = base.join(format!("t{trial:02}"));
        std::fs::create_dir_all(&dir).unwrap();
        let fault = format!("{service}@{at}");
        let tt = TICK_TIMEOUT_S.to_string();
        let r = floe_run(
            &scenario,
            &dir,
            &[
                if kill { "--kill" } else { "--stop" },
                &fault,
                "--tick-timeout",
                &tt,
            ],
        );
        let what = format!(
            "trial {trial}: {} {fault}",
            if kill { "SIGKILL" } else { "SIGSTOP" }
        );
        assert_eq!(r.code, 1, "{what}: {}", r.stderr);
        let (name, fault_tick, detected) = r.fault_line();
        assert_eq!(name, service, "{what}");
        assert!(fault_tick >= at, "{what}: injected at {fault_tick}");
        let report = r.report();
        let ticks = report["ticks"].as_u64().unwrap();
        let error = report["error"].as_str().unwrap_or_default().to_string();
        assert!(
            error.contains(&format!("`{service}`")) && error.contains(&format!("at tick {ticks}"))
                || error.contains(&format!("`{service}` did not answer tick {ticks} ")),
            "{what}: error does not name the service and the tick {ticks}: {error}"
        );
        if kill {
            assert!(
                error.contains("exited at tick") || error.contains("lost liveliness"),
                "{what}: {error}"
            );
            assert!(
                detected < KILL_BOUND_S,
                "{what}: detected after {detected} s (bound {KILL_BOUND_S} s)"
            );
        } else {
            assert!(
                error.contains(&format!("within {TICK_TIMEOUT_S:.1} s (tick timeout)")),
                "{what}: {error}"
            );
            assert!(
                detected < TICK_TIMEOUT_S + STOP_SLACK_S,
                "{what}: detected after {detected} s (tick timeout {TICK_TIMEOUT_S} s)"
            );
        }
        assert!(
            (fault_tick..TICKS).contains(&ticks),
            "{what}: ended after {ticks} ticks"
        );
        assert_eq!(
            report["outcome"].as_str().unwrap(),
            format!("aborted: loss of contact with {service}: {error}"),
            "{what}"
        );
        assert_eq!(report["abort_reason"], "LossOfContact", "{what}");
        check_run_dir(&r.dir, ticks);
        let events = std::fs::read_to_string(r.dir.join("events.jsonl")).unwrap();
        let last: Value = serde_json::from_str(events.lines().last().unwrap()).unwrap();
        assert_eq!(last["kind"], "abort", "{what}");
        assert_eq!(last["source"], "clock", "{what}");
        assert_eq!(last["tick"].as_u64(), Some(ticks), "{what}");
        table.push(format!(
            "{what}: fault at tick {fault_tick}, ended at tick {ticks}, detected after {detected:.3} s"
        ));
    }
    eprintln!("{}", table.join("\n"));
    let _ = std::fs::remove_dir_all(&base);
}

/// A service whose own step fails (the plant past its pitch limit, `max_pitch_rad` = 0.05 in
/// the stern-step manoeuvre: at tick 29) ends a run on the default mesh with the record
/// complete up to the failure, as in-process: the ticks it computed but had not yet sent the
/// clock in a batch still reach it, and the others send theirs when its token goes.
#[test]
fn a_service_failing_on_the_mesh_keeps_the_record_up_to_its_failure() {
    let dir = scratch("pitch-limit");
    let src = std::fs::read_to_string(root().join("scenarios/manoeuvres/stern-step.toml")).unwrap();
    let limit = src
        .lines()
        .find(|l| l.starts_with("max_pitch_rad = "))
        .expect("stern-step sets max_pitch_rad");
    let scenario = dir.join("stern-step-pitch-limit.toml");
    std::fs::write(&scenario, src.replace(limit, "max_pitch_rad = 0.05")).unwrap();
    let local = floe_run(
        &scenario,
        &scratch("pitch-limit-local"),
        &["--in-process", "--no-recorder"],
    );
    assert_eq!(local.code, 1, "{}", local.stderr);
    let error = local.report()["error"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    let tick: u64 = error
        .strip_prefix("participant `plant` failed at tick ")
        .and_then(|r| r.split(':').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("in-process error: {error}"));
    assert!(
        tick > 16,
        "the plant fails at tick {tick}: too early to test a batch"
    );
    check_run_dir(&local.dir, tick);
    let mesh = floe_run(&scenario, &dir, &["--no-recorder"]);
    assert_eq!(mesh.code, 1, "{}", mesh.stderr);
    assert!(
        mesh.stderr.contains(&format!(
            "participant `plant` failed at tick {tick}: plant, tick {tick}"
        )),
        "the plant's own error: {}",
        mesh.stderr
    );
    assert_eq!(mesh.report()["ticks"], tick, "{}", mesh.report()["error"]);
    check_run_dir(&mesh.dir, tick);
    let err = mesh.report()["error"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(
        err.contains("`plant`") && err.contains(&format!("at tick {tick}")),
        "{err}"
    );
}

/// A participant that runs but never joins (here a supervisor command that only sleeps) ends
/// the run at the join timeout naming it, and the run says what the kernel reports its
/// threads waiting in (stderr and events.jsonl), so that a hang at start-up can be told from
/// a slow start; the process is killed afterwards.
#[test]
fn a_participant_that_hangs_before_it_joins_is_named_with_what_its_threads_wait_in() {
    let dir = scratch("hang-at-join");
    let src = std::fs::read_to_string(short_scenario(&dir)).unwrap();
    let scenario = dir.join("uhi-general-sleeping-supervisor.toml");
    // `sh -c` takes the launcher's arguments as its positional parameters and ignores them.
    let hang = "\n[participants.supervisor]\ncommand = [\"sh\", \"-c\", \"sleep 30; :\", \"sh\"]\n";
    std::fs::write(&scenario, src + hang).unwrap();
    let t0 = Instant::now();
    let child = spawn_on_hang(
        &run_args(&scenario, &dir, &["--join-timeout", "2", "--no-recorder"]),
        &dir,
        Some(r#"echo "$FLOE_HANG_NAME $FLOE_HANG_PID"; cat "/proc/$FLOE_HANG_PID/comm""#),
    );
    let r = finish(child, &dir, "floe run with a sleeping supervisor");
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("join timeout after 2.0 s: missing participant(s): supervisor"),
        "{}",
        r.stdout
    );
    let line = r
        .stderr
        .lines()
        .find(|l| l.contains("supervisor is running (pid "))
        .unwrap_or_else(|| panic!("no line on the hanging supervisor:\n{}", r.stderr));
    let threads = line
        .split_once("but never joined; its threads: ")
        .map(|(_, t)| t)
        .unwrap_or_else(|| panic!("{line}"));
    // One thread, the shell, asleep (S) waiting for its `sleep`.
    assert!(threads.starts_with("sh S "), "{line}");
    // FLOE_ON_HANG ran with the hanging process's name and id, before it was killed.
    let pid: u32 = line
        .split_once("(pid ")
        .and_then(|(_, r)| r.split(')').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    let hook = std::fs::read_to_string(r.dir.join("hang-supervisor.txt")).unwrap();
    assert_eq!(hook, format!("supervisor {pid}\nsh\n"), "{line}");
    assert!(line.contains("FLOE_ON_HANG output: "), "{line}");
    let events = std::fs::read_to_string(r.dir.join("events.jsonl")).unwrap();
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"kind\":\"join\"") && l.contains("supervisor is running")),
        "{events}"
    );
    assert!(
        t0.elapsed() < Duration::from_secs(15),
        "the sleeping supervisor was not killed: {:?}",
        t0.elapsed()
    );
}

/// Garbage, truncated, oversized and wrong-version samples on every service topic end the run
/// with a typed error naming the sender, the topic and the tick; nothing panics or hangs.
/// (A sample over 1 MiB reaches the clock only over links that fragment: `--loopback
/// unix-batched` here; on the default mesh the link itself refuses it, see
/// `an_oversized_frame_on_the_mesh_cuts_off_its_sender_and_changes_nothing`.)
#[test]
fn bad_samples_on_every_topic_end_the_run_naming_sender_topic_and_tick() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("bad");
    let scenario = short_scenario(&base);
    let kinds = [
        ("garbage", ""),
        ("truncated", "truncated"),
        ("oversized", "exceeds the 1048576-byte limit"),
        ("version", "schema version 2, this build speaks version 1"),
    ];
    for (i, topic) in TOPICS.iter().enumerate() {
        for (j, (kind, detail)) in kinds.iter().enumerate() {
            let dir = base.join(format!("{i}{j}"));
            std::fs::create_dir_all(&dir).unwrap();
            let inj = format!("{kind}:{topic}@100");
            let mut args = vec!["--inject", &inj];
            if *kind == "oversized" {
                args.extend(["--loopback", "unix-batched"]);
            }
            let r = floe_run(&scenario, &dir, &args);
            assert_eq!(r.code, 1, "{inj}: {}", r.stderr);
            assert!(!r.stderr.contains("panicked"), "{inj}: {}", r.stderr);
            let report = r.report();
            let error = report["error"].as_str().unwrap_or_default();
            let (p, t) = topic.split_once('/').unwrap();
            let ticks = report["ticks"].as_u64().unwrap();
            let want = format!("bad sample from `{p}` on topic `{t}` at tick {ticks}: ");
            assert!(
                error.starts_with(&want) && error.contains(detail),
                "{inj}: `{error}` is not `{want}…{detail}…`"
            );
            assert!((100..TICKS).contains(&ticks), "{inj}: {ticks} ticks");
            assert_eq!(report["outcome"], format!("failed: {error}"), "{inj}");
            check_run_dir(&r.dir, ticks);
        }
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// On the default mesh a message over a link's 64 KB frame cannot travel at all: the process
/// that receives one closes its link to the sender. A foreign peer sending 1 MiB on a
/// participant's key is thus cut off, and the run completes with the clean digest.
#[test]
fn an_oversized_frame_on_the_mesh_cuts_off_its_sender_and_changes_nothing() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("oversized-mesh");
    let scenario = short_scenario(&base);
    let clean_dir = base.join("clean");
    std::fs::create_dir_all(&clean_dir).unwrap();
    let clean = floe_run(&scenario, &clean_dir, &["--in-process"]);
    assert_eq!(clean.code, 0, "{}", clean.stderr);
    let dir = base.join("mesh");
    std::fs::create_dir_all(&dir).unwrap();
    let r = floe_run(
        &scenario,
        &dir,
        &["--inject", "oversized:controller/command@100"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert_eq!(r.report()["digest"], clean.report()["digest"]);
    check_run_dir(&r.dir, TICKS);
    let _ = std::fs::remove_dir_all(&base);
}

/// Foreign and repeated samples on every topic (and on the clock's) are rejected and counted,
/// and the digest is the clean in-process run's.
#[test]
fn foreign_noise_on_every_topic_keeps_the_clean_digest() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("noise");
    let scenario = short_scenario(&base);
    let clean_dir = base.join("clean");
    std::fs::create_dir_all(&clean_dir).unwrap();
    let clean = floe_run(&scenario, &clean_dir, &["--in-process"]);
    assert_eq!(clean.code, 0, "{}", clean.stderr);
    let clean_digest = clean.report()["digest"].as_str().unwrap().to_string();

    let mut inj: Vec<String> = Vec::new();
    for (i, topic) in TOPICS.iter().chain(["clock/step"].iter()).enumerate() {
        let t0 = 60 + 150 * i as u64;
        let mut kinds = vec!["foreign-session", "unknown-sender", "mismatch", "replay"];
        if *topic != "clock/step" {
            // A well-formed envelope for tick 0 on the clock's key carries no grant: it is a
            // bad sample to every participant (see the README table), not noise.
            kinds.push("stale");
        }
        for (j, k) in kinds.iter().enumerate() {
            inj.push(format!("{k}:{topic}@{}", t0 + 20 * j as u64));
        }
    }
    inj.push("flood:controller/command@1000".into());
    let mut args: Vec<&str> = Vec::new();
    for i in &inj {
        args.extend(["--inject", i.as_str()]);
    }
    let dir = base.join("noisy");
    std::fs::create_dir_all(&dir).unwrap();
    let r = floe_run(&scenario, &dir, &args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report = r.report();
    assert_eq!(
        report["digest"].as_str().unwrap(),
        clean_digest,
        "foreign noise changed the digest"
    );
    let rej = &report["rejected_samples"];
    let n = |k: &str| rej[k].as_u64().unwrap();
    // The clock skips its own key before decoding, so what is sent on `clock/step` is counted
    // only by the participants (as ignored); the five service topics and the flood count here.
    assert!(n("foreign_session") >= 5 + 1000, "{rej}");
    assert!(n("unknown_sender") >= 6 + 1000, "{rej}");
    assert!(n("mismatched_key") >= 5, "{rej}");
    // 5 stale envelopes, and two replays on each of the 5 service topics.
    assert!(n("stale") + n("duplicates") >= 5 + 10, "{rej}");
    check_run_dir(&r.dir, TICKS);
    let _ = std::fs::remove_dir_all(&base);
}

/// The (local address, remote address, state) of every socket of `pids`, from /proc/net.
fn sockets_of(pids: &[u32]) -> Vec<(String, String, String, String)> {
    let mut inodes = BTreeSet::new();
    for pid in pids {
        let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
            continue;
        };
        for fd in fds.flatten() {
            if let Ok(l) = std::fs::read_link(fd.path()) {
                let l = l.display().to_string();
                if let Some(i) = l.strip_prefix("socket:[").and_then(|s| s.strip_suffix(']')) {
                    inodes.insert(i.to_string());
                }
            }
        }
    }
    let mut out = Vec::new();
    for proto in ["tcp", "tcp6", "udp", "udp6"] {
        let Ok(text) = std::fs::read_to_string(format!("/proc/net/{proto}")) else {
            continue;
        };
        for l in text.lines().skip(1) {
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() > 9 && inodes.contains(w[9]) {
                out.push((
                    proto.to_string(),
                    w[1].to_string(),
                    w[2].to_string(),
                    w[3].to_string(),
                ));
            }
        }
    }
    // Num RefCount Protocol Flags Type St Inode [Path]: a listening socket has
    // __SO_ACCEPTCON (0x10000) in its flags; reported as ("unix", path, "", "0A" | St).
    if let Ok(text) = std::fs::read_to_string("/proc/net/unix") {
        for l in text.lines().skip(1) {
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() > 6 && inodes.contains(w[6]) {
                let flags = u32::from_str_radix(w[3], 16).unwrap_or(0);
                let st = if flags & 0x10000 != 0 { "0A" } else { w[5] };
                out.push((
                    "unix".to_string(),
                    w.get(7).unwrap_or(&"").to_string(),
                    String::new(),
                    st.to_string(),
                ));
            }
        }
    }
    out
}

/// True for 127.0.0.0/8, ::1 and ::ffff:127.x in /proc/net hex notation.
fn loopback(hex_addr: &str) -> bool {
    let ip = hex_addr.split(':').next().unwrap();
    match ip.len() {
        8 => ip.ends_with("7F"),
        32 => {
            ip == "00000000000000000000000001000000"
                || (ip.starts_with("0000000000000000FFFF0000") && ip.ends_with("7F"))
        }
        _ => false,
    }
}

fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Ok(stat) = std::fs::read_to_string(format!("/proc/{p}/stat")) {
            // pid (comm) state ppid …; comm may hold spaces, so split after the last ')'.
            let after = &stat[stat.rfind(')').unwrap_or(0) + 1..];
            let ppid: u32 = after
                .split_whitespace()
                .nth(1)
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            if ppid == pid {
                out.push(p);
            }
        }
    }
    out
}

/// The child processes of `floe run` `pid` once all six (five services and the recorder) run
/// and the run's time series has more than `rows` lines; what there is after 30 s otherwise.
fn running_services(pid: u32, base: &Path, rows: usize) -> Vec<u32> {
    let t0 = Instant::now();
    loop {
        let kids = children_of(pid);
        let lines = std::fs::read_to_string(base.join("run/timeseries.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if (kids.len() == 6 && lines > rows) || t0.elapsed() > Duration::from_secs(30) {
            return kids;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The sockets of the seven live processes of a run (the clock, the five services and the
/// recorder), seen while the run is held by a frozen plant, and the run's end.
fn sockets_of_a_held_run(tag: &str, extra: &[&str]) -> Vec<(String, String, String, String)> {
    let base = scratch(tag);
    let scenario = short_scenario(&base);
    let mut args = vec!["--stop", "plant@300", "--tick-timeout", "5"];
    args.extend_from_slice(extra);
    let child = spawn(&run_args(&scenario, &base, &args), &base);
    let pid = child.id();
    let mut all = running_services(pid, &base, 250);
    all.push(pid);
    let procs = all.len();
    let seen = sockets_of(&all);
    let r = finish(child, &base, &format!("{tag} run"));
    assert_eq!(
        procs, 7,
        "did not see the clock, the five services and the recorder: {}",
        r.stderr
    );
    assert_eq!(r.code, 1, "the frozen plant must end the run: {}", r.stderr);
    let _ = std::fs::remove_dir_all(&base);
    seen
}

/// A default run (no Zenoh config) links its processes by Unix sockets in one private
/// directory, a socket per process, and opens no TCP or UDP socket at all (so no multicast
/// scouting); the directory is gone when the run ends.
#[test]
fn a_default_run_links_its_processes_by_unix_sockets_only() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let seen = sockets_of_a_held_run("unixlinks", &[]);
    let inet: Vec<_> = seen.iter().filter(|(p, ..)| p != "unix").collect();
    assert!(inet.is_empty(), "a default run opened {inet:?}");
    let listening: BTreeSet<&str> = seen
        .iter()
        .filter(|(_, _, _, st)| st == "0A")
        .map(|(_, path, _, _)| path.as_str())
        .collect();
    let dirs: BTreeSet<_> = listening
        .iter()
        .map(|p| std::path::Path::new(p).parent().unwrap().to_path_buf())
        .collect();
    assert_eq!(dirs.len(), 1, "one socket directory per run: {listening:?}");
    let dir = dirs.into_iter().next().unwrap();
    let names: BTreeSet<String> = listening
        .iter()
        .map(|p| {
            std::path::Path::new(p)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let expected: BTreeSet<String> = [
        "clock",
        "plant",
        "sensors",
        "estimator",
        "controller",
        "supervisor",
        "recorder",
    ]
    .iter()
    .map(|n| format!("{n}.sock"))
    .collect();
    assert_eq!(names, expected, "a listening socket per process");
    assert!(
        dir.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("floe-"),
        "{}",
        dir.display()
    );
    for (_, path, _, _) in &seen {
        assert!(
            path.is_empty() || std::path::Path::new(path).starts_with(&dir),
            "a socket {path} outside the run's directory {}",
            dir.display()
        );
    }
    assert!(!dir.exists(), "{} outlived the run", dir.display());
}

/// With `--loopback tcp` a run listens on the loopback only and opens no UDP socket.
#[test]
fn a_tcp_run_listens_on_the_loopback_only_and_does_not_scout() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let seen = sockets_of_a_held_run("loopback", &["--loopback", "tcp"]);
    let listening: Vec<_> = seen
        .iter()
        .filter(|(p, _, _, st)| p.starts_with("tcp") && st == "0A")
        .collect();
    assert!(
        listening.len() >= 6,
        "expected a listening socket per process: {seen:?}"
    );
    for (proto, local, remote, st) in seen.iter().filter(|(p, ..)| p != "unix") {
        assert!(
            proto.starts_with("tcp"),
            "a {proto} socket {local} (multicast scouting must be off)"
        );
        assert!(
            loopback(local),
            "{proto} {local} (state {st}) is not loopback"
        );
        if st != "0A" {
            assert!(loopback(remote), "{proto} link to {remote} is not loopback");
        }
    }
}

/// The run's `recording.rrd` exists and is not empty.
fn assert_recording_kept(dir: &Path) {
    let rrd = std::fs::metadata(dir.join("recording.rrd")).map(|m| m.len());
    assert!(
        rrd.as_ref().is_ok_and(|n| *n > 0),
        "the recording is kept: {rrd:?}"
    );
}

/// Sends SIGINT to a running `floe run`, waits for its end, checks the shell's 130 within
/// 10 s, and returns the run with its report's tick count and error.
fn interrupt(child: Child, base: &Path, what: &str) -> (Run, u64, String) {
    let status = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let t = Instant::now();
    let r = finish(child, base, what);
    let took = t.elapsed().as_secs_f64();
    assert_eq!(r.code, 130, "{what}: {}", r.stderr);
    assert!(took < 10.0, "{what} took {took:.1} s to end");
    let report = r.report();
    let ticks = report["ticks"].as_u64().unwrap();
    let error = report["error"].as_str().unwrap_or_default().to_string();
    (r, ticks, error)
}

/// Ctrl-C (SIGINT) on a distributed run ends it as a failure naming the signal and the tick,
/// within a few seconds: the run directory keeps every completed tick (report, time series,
/// events, bus.log) and a recording, no service outlives the run, and its socket directory
/// (under the `TMPDIR` given) is gone. The exit status is the shell's 128 + 2.
#[test]
fn an_interrupted_run_keeps_what_it_recorded_and_leaves_nothing_behind() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("interrupt");
    let tmp = base.join("tmp");
    std::fs::create_dir_all(&tmp).unwrap();
    let scenario = cut_scenario(&base, 240);
    let socket_dirs = || -> Vec<PathBuf> {
        std::fs::read_dir(&tmp)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("floe-")
            })
            .collect()
    };
    let child = Command::new(env!("CARGO_BIN_EXE_floe"))
        .args(run_args(&scenario, &base, &[]))
        .env("TMPDIR", &tmp)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(base.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(base.join("stderr.txt")).unwrap())
        .spawn()
        .expect("floe starts");
    let pid = child.id();
    let kids = running_services(pid, &base, 500);
    assert_eq!(kids.len(), 6, "the five services and the recorder");
    assert_eq!(socket_dirs().len(), 1, "the run's socket directory");
    let (r, ticks, error) = interrupt(child, &base, "the interrupted run");
    assert!(
        error.contains(&format!("interrupted by SIGINT at tick {ticks}")),
        "{error}"
    );
    assert!(ticks > 400 && ticks < 6001, "{ticks} ticks");
    check_run_dir(&r.dir, ticks);
    assert_recording_kept(&r.dir);
    for k in kids {
        assert!(
            !Path::new(&format!("/proc/{k}")).exists(),
            "service process {k} outlived the run"
        );
    }
    assert!(socket_dirs().is_empty(), "{:?} left behind", socket_dirs());
    let _ = std::fs::remove_dir_all(&base);
}

/// Ctrl-C on an in-process run ends it the same way: after the tick it completed, with the
/// error naming the signal and that tick, exit 130, and a run directory (report, time series,
/// events, bus.log, recording) consistent up to that tick.
#[test]
fn an_interrupted_in_process_run_keeps_what_it_recorded() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("interrupt-inproc");
    // 75,000 ticks: the signal comes long before the end, even on a fast machine.
    let scenario = cut_scenario(&base, 3000);
    let child = spawn(&run_args(&scenario, &base, &["--in-process"]), &base);
    let t0 = Instant::now();
    while std::fs::read_to_string(base.join("run/timeseries.csv"))
        .map(|t| t.lines().count())
        .unwrap_or(0)
        < 500
    {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let (r, ticks, error) = interrupt(child, &base, "the interrupted in-process run");
    let report = r.report();
    assert_eq!(
        error,
        format!("the clock ended the run: interrupted by SIGINT at tick {ticks}"),
        "the tick that never ran is named, as in a distributed run"
    );
    assert!((500..75_000).contains(&ticks), "{ticks} ticks");
    assert_eq!(report["transport"], "in-process");
    check_run_dir(&r.dir, ticks);
    assert_recording_kept(&r.dir);
    let _ = std::fs::remove_dir_all(&base);
}

/// Two runs at once on one Zenoh network (the second connects to the first's endpoint, while
/// the first, four times as long, is running): each keeps the digest of its own clean
/// in-process run.
#[test]
fn two_concurrent_runs_on_one_network_keep_their_own_digests() {
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scratch("concurrent");
    let long = cut_scenario(&base, 240);
    let scenario = short_scenario(&base);
    let mut digests = Vec::new();
    for (seed, sc) in [("3", &long), ("4", &scenario)] {
        let d = base.join(format!("inproc{seed}"));
        std::fs::create_dir_all(&d).unwrap();
        let r = floe_run(sc, &d, &["--in-process", "--seed", seed]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        digests.push(r.report()["digest"].as_str().unwrap().to_string());
    }
    assert_ne!(digests[0], digests[1], "seeds 3 and 4 must differ");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let (da, db) = (base.join("a"), base.join("b"));
    std::fs::create_dir_all(&da).unwrap();
    std::fs::create_dir_all(&db).unwrap();
    let a = spawn(
        &run_args(&long, &da, &["--seed", "3", "--listen", &ep]),
        &da,
    );
    // The second run joins once the first one's clock is up (its services are computing).
    let t0 = Instant::now();
    while !std::fs::read_to_string(da.join("run/timeseries.csv"))
        .map(|t| t.lines().count() > 2)
        .unwrap_or(false)
    {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "run a did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let b = spawn(
        &run_args(&scenario, &db, &["--seed", "4", "--connect", &ep]),
        &db,
    );
    let rb = finish(b, &db, "run b");
    let a_still_running = std::fs::read_to_string(da.join("run/timeseries.csv"))
        .map(|t| (t.lines().count() as u64) < 6001)
        .unwrap_or(false);
    let ra = finish(a, &da, "run a");
    assert!(
        a_still_running,
        "run a ended before run b: the runs did not overlap"
    );
    assert_eq!(ra.code, 0, "{}", ra.stderr);
    assert_eq!(rb.code, 0, "{}", rb.stderr);
    let (pa, pb) = (ra.report(), rb.report());
    assert_eq!(pa["digest"].as_str().unwrap(), digests[0]);
    assert_eq!(pb["digest"].as_str().unwrap(), digests[1]);
    let _ = std::fs::remove_dir_all(&base);
}

/// A clock that cannot listen fails the run before any service starts, with the same report a
/// later failure leaves: `report.json` says `failed` and names the endpoint, exit code 1.
#[test]
fn a_clock_that_cannot_listen_fails_the_run_with_a_report_naming_the_endpoint() {
    let base = scratch("unbindable");
    let scenario = short_scenario(&base);
    // 192.0.2.0/24 is TEST-NET-1: no interface of this machine holds it.
    let r = floe_run(
        &scenario,
        &base,
        &["--no-recorder", "--listen", "tcp/192.0.2.1:7447"],
    );
    assert_eq!(r.code, 1, "a failed run: {}", r.stderr);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(r.dir.join("report.json")).unwrap()).unwrap();
    let outcome = report["outcome"].as_str().unwrap_or_default();
    assert!(
        outcome.starts_with("failed") && outcome.contains("tcp/192.0.2.1:7447"),
        "{outcome}"
    );
    assert!(r.stderr.contains("192.0.2.1:7447"), "{}", r.stderr);
}
