//! System tests of the backbone with the five-process test chain (no physics): determinism
//! across transports, bounded failure detection, hostile input. They run the real `floe`
//! binary; the Zenoh runs are serialised (one at a time) so timing bounds are not distorted by
//! each other on a 2-core machine.

use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

static ZENOH: Mutex<()> = Mutex::new(());

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
    wall_s: f64,
}

fn floe(args: &[&str]) -> Run {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .args(args)
        .output()
        .expect("floe runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        wall_s: t.elapsed().as_secs_f64(),
    }
}

fn chain(args: &[&str]) -> Run {
    let mut a = vec!["testkit", "chain"];
    a.extend_from_slice(args);
    floe(&a)
}

fn digest(r: &Run) -> String {
    assert_eq!(r.code, 0, "run failed: {}", r.stderr);
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("digest "))
        .expect("digest line");
    line.split_whitespace().nth(1).unwrap().to_string()
}

fn samples_rejected(r: &Run) -> u64 {
    let line = r.stdout.lines().find(|l| l.starts_with("digest ")).unwrap();
    let w: Vec<&str> = line.split_whitespace().collect();
    let i = w.iter().position(|x| *x == "rejected").unwrap();
    w[i + 1].parse().unwrap()
}

/// Seconds from the fault injection to the end of the run, as the manipulator reports it.
fn detection_s(r: &Run) -> f64 {
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("fault "))
        .unwrap_or_else(|| panic!("no fault line in: {}\n{}", r.stdout, r.stderr));
    line.split_whitespace().last().unwrap().parse().unwrap()
}

fn failure_line(r: &Run) -> String {
    r.stderr
        .lines()
        .find(|l| l.starts_with("floe: run failed:"))
        .unwrap_or_else(|| panic!("no failure line in: {}", r.stderr))
        .to_string()
}

#[test]
fn same_digest_in_process_and_over_zenoh_three_times() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let reference = digest(&chain(&[
        "--transport",
        "in-process",
        "--ticks",
        "1500",
        "--seed",
        "11",
    ]));
    // Twice over the default mesh of Unix sockets, then over the same sockets with Zenoh's
    // batched transport and gossip, and over TCP on the loopback.
    for (i, loopback) in ["unix", "unix", "unix-batched", "tcp"]
        .into_iter()
        .enumerate()
    {
        let z = digest(&chain(&[
            "--transport",
            "zenoh",
            "--ticks",
            "1500",
            "--seed",
            "11",
            "--loopback",
            loopback,
        ]));
        assert_eq!(
            z, reference,
            "zenoh run {i} (--loopback {loopback}) differs from the in-process run"
        );
    }
    // Another seed gives another digest (the digest is not constant).
    let other = digest(&chain(&[
        "--transport",
        "in-process",
        "--ticks",
        "1500",
        "--seed",
        "12",
    ]));
    assert_ne!(other, reference);
}

/// A sample the mesh cannot carry (its links have no fragmentation) is refused by its sender
/// with an error naming the size and the limit, before it is sent; the same chain runs over
/// `--loopback unix-batched` with the in-process digest.
#[test]
fn a_sample_too_large_for_the_mesh_is_refused_by_its_sender() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let big = ["--ticks", "50", "--seed", "3", "--pad", "70000"];
    let r = chain(&big);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let line = failure_line(&r);
    assert!(line.contains("chain0"), "{line}");
    assert!(
        r.stderr
            .contains("participant `chain0` failed at tick 0: its `value` sample is ")
            && r.stderr
                .contains("over the 60000 bytes a local run's low-latency links carry"),
        "{}",
        r.stderr
    );
    let mut inproc = big.to_vec();
    inproc.extend(["--transport", "in-process"]);
    let mut batched = big.to_vec();
    batched.extend(["--loopback", "unix-batched"]);
    assert_eq!(digest(&chain(&batched)), digest(&chain(&inproc)));
}

/// On the default mesh the clock gets every member's samples in batches (`OutputBatch`), none
/// one by one (the members' access control keeps their single `put`s from the clock's link),
/// and a batch carries many; off the mesh every sample comes one by one. The digest is the same.
#[test]
fn on_the_mesh_the_clock_gets_the_samples_batched() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let run = |loopback: &str| -> serde_json::Value {
        let r = chain(&[
            "--ticks",
            "1000",
            "--seed",
            "5",
            "--loopback",
            loopback,
            "--json",
        ]);
        assert_eq!(r.code, 0, "--loopback {loopback}: {}", r.stderr);
        serde_json::from_str(r.stdout.lines().last().unwrap_or_default())
            .unwrap_or_else(|e| panic!("--loopback {loopback}: {e}: {}", r.stdout))
    };
    let mesh = run("unix");
    let plain = run("unix-batched");
    let n = |v: &serde_json::Value, path: &str| -> u64 {
        v.pointer(path)
            .and_then(|x| x.as_u64())
            .unwrap_or_else(|| panic!("no {path} in {v}"))
    };
    assert_eq!(n(&mesh, "/samples"), 5000, "{mesh}");
    assert_eq!(n(&mesh, "/deliveries/single"), 0, "{mesh}");
    assert_eq!(n(&mesh, "/deliveries/batched"), 5000, "{mesh}");
    let batches = n(&mesh, "/deliveries/batches");
    assert!(
        batches > 0 && batches * 4 <= 5000,
        "{batches} batches for 5000 samples: {mesh}"
    );
    assert_eq!(n(&mesh, "/rejections/duplicates"), 0, "{mesh}");
    assert_eq!(n(&plain, "/deliveries/single"), 5000, "{plain}");
    assert_eq!(n(&plain, "/deliveries/batches"), 0, "{plain}");
    assert_eq!(mesh["digest"], plain["digest"]);
}

#[test]
fn multi_rate_roster_is_deterministic_across_transports() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let a = digest(&chain(&[
        "--transport",
        "in-process",
        "--ticks",
        "999",
        "--decimate",
    ]));
    let b = digest(&chain(&[
        "--transport",
        "zenoh",
        "--ticks",
        "999",
        "--decimate",
    ]));
    assert_eq!(a, b);
}

/// SIGKILL: the participant's liveliness token vanishes with its links (the kernel closes its
/// sockets), so the run must end well within the 2 s bound, naming it and the tick; over the
/// default Unix sockets and over TCP.
#[test]
fn killed_participant_ends_the_run_within_two_seconds() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    for loopback in ["unix", "tcp"] {
        let r = chain(&[
            "--ticks",
            "100000",
            "--kill",
            "chain2@300",
            "--loopback",
            loopback,
        ]);
        assert_eq!(r.code, 1, "--loopback {loopback}: {}", r.stderr);
        let line = failure_line(&r);
        assert!(line.contains("`chain2`"), "{line}");
        assert!(line.contains("at tick"), "{line}");
        assert!(
            line.contains("lost liveliness") || line.contains("exited"),
            "{line}"
        );
        let d = detection_s(&r);
        assert!(
            d < 2.0,
            "--loopback {loopback}: detected after {d} s (bound 2 s)"
        );
    }
}

/// SIGSTOP: the process keeps its links, so only the tick timeout can catch it: the run ends
/// one timeout (2 s here) after the tick stalled, naming the frozen participant.
#[test]
fn stopped_participant_ends_the_run_at_the_tick_timeout() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let r = chain(&[
        "--ticks",
        "100000",
        "--stop",
        "chain1@300",
        "--tick-timeout",
        "2",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let line = failure_line(&r);
    assert!(line.contains("`chain1` did not answer tick"), "{line}");
    assert!(
        line.contains("within 2.0 s (tick timeout): no answer to a status query"),
        "{line}"
    );
    // The live participants downstream answer the status query, naming the input they lack.
    assert!(
        line.contains("also waiting on it: chain2 (waiting for tick"),
        "{line}"
    );
    assert!(line.contains("input chain1/"), "{line}");
    let d = detection_s(&r);
    assert!(
        (1.9..3.5).contains(&d),
        "detected after {d} s (tick timeout 2 s)"
    );
}

#[test]
fn missing_participant_ends_the_run_at_the_join_timeout() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let r = chain(&[
        "--ticks",
        "100",
        "--absent",
        "chain3",
        "--join-timeout",
        "3",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let line = failure_line(&r);
    assert!(
        line.contains("join timeout after 3.0 s: missing participant(s): chain3"),
        "{line}"
    );
    assert!(r.wall_s < 3.0 + 4.0, "took {} s", r.wall_s);
}

#[test]
fn bad_samples_on_a_participant_topic_are_typed_errors() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let cases = [
        (
            "garbage:chain2@200",
            "bad sample from `chain2` on topic `value` at tick",
            "",
        ),
        (
            "truncated:chain3@200",
            "bad sample from `chain3` on topic `value` at tick",
            "truncated",
        ),
        (
            "version:chain1@200",
            "bad sample from `chain1` on topic `value` at tick",
            "schema version 2",
        ),
        // The key a member's batches reach the clock on (only the clock reads it).
        (
            "truncated:chain2/batch@200",
            "bad sample from `chain2` on topic `batch` at tick",
            "truncated",
        ),
    ];
    for (inj, want, detail) in cases {
        let r = chain(&["--ticks", "100000", "--inject", inj]);
        assert_eq!(r.code, 1, "{inj}: {}", r.stderr);
        let line = failure_line(&r);
        assert!(
            line.contains(want) && line.contains(detail),
            "{inj}: {line}"
        );
    }
}

#[test]
fn foreign_samples_are_counted_and_do_not_change_the_digest() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let clean = digest(&chain(&[
        "--transport",
        "in-process",
        "--ticks",
        "2500",
        "--seed",
        "5",
    ]));
    let r = chain(&[
        "--ticks",
        "2500",
        "--seed",
        "5",
        "--inject",
        "flood@100",
        "--inject",
        "mismatch@200",
        "--inject",
        "stale@300",
        "--inject",
        "unknown-sender@400",
        "--inject",
        "off-key@500",
    ]);
    assert_eq!(digest(&r), clean);
    assert!(
        samples_rejected(&r) >= 2005,
        "rejected {}",
        samples_rejected(&r)
    );
}

/// The names of the threads (`/proc/<pid>/task/*/comm`, up to the first `-`) of every child
/// of `parent`.
fn child_thread_kinds(parent: u32) -> std::collections::BTreeSet<String> {
    let mut kinds = std::collections::BTreeSet::new();
    let Ok(procs) = std::fs::read_dir("/proc") else {
        return kinds;
    };
    for p in procs.flatten() {
        let stat = std::fs::read_to_string(p.path().join("stat")).unwrap_or_default();
        // `pid (comm) state ppid …`: the ppid is the second field after the comm's `)`.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|s| s.parse::<u32>().ok());
        if ppid != Some(parent) {
            continue;
        }
        for t in std::fs::read_dir(p.path().join("task"))
            .into_iter()
            .flatten()
            .flatten()
        {
            if let Ok(comm) = std::fs::read_to_string(t.path().join("comm")) {
                let comm = comm.trim();
                kinds.insert(comm.split('-').next().unwrap_or(comm).to_string());
            }
        }
    }
    kinds
}

/// The thread kinds seen in the chain's participants while a 4,000-tick chain runs over
/// `loopback`, with `ZENOH_RUNTIME` set to `runtime` (None: unset, floe's own choice).
fn chain_thread_kinds(loopback: &str, runtime: Option<&str>) -> std::collections::BTreeSet<String> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_floe"));
    cmd.args([
        "testkit",
        "chain",
        "--ticks",
        "4000",
        "--loopback",
        loopback,
    ])
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::null());
    match runtime {
        Some(r) => cmd.env(floe_bus::ZENOH_RUNTIME_ENV, r),
        None => cmd.env_remove(floe_bus::ZENOH_RUNTIME_ENV),
    };
    let mut child = cmd.spawn().expect("floe runs");
    let mut kinds = std::collections::BTreeSet::new();
    while child.try_wait().expect("wait").is_none() {
        kinds.extend(child_thread_kinds(child.id()));
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    kinds
}

/// Every process of a local run's mesh runs Zenoh in one runtime
/// (`floe_bus::ZENOH_RUNTIME_LAYOUT`, chosen by each process's first session): the chain
/// participants' threads include Zenoh's `app` runtime and none of its `rx`, `tx`, `net` or
/// `acc` threads. Over `unix-batched` (Zenoh's default transport, where the one runtime could
/// wait on itself) they keep Zenoh's threads, and a user's `ZENOH_RUNTIME` wins: with `()`
/// (Zenoh's defaults) a mesh has its `rx` threads, which also shows that the scan sees
/// Zenoh's threads at all.
#[test]
fn a_mesh_runs_zenoh_in_one_runtime_per_process() {
    let _g = ZENOH.lock().unwrap_or_else(|e| e.into_inner());
    let ours = chain_thread_kinds("unix", None);
    assert!(ours.contains("app"), "no Zenoh app thread seen: {ours:?}");
    for k in ["rx", "tx", "net", "acc"] {
        assert!(
            !ours.contains(k),
            "a `{k}` thread with floe's layout: {ours:?}"
        );
    }
    for (loopback, runtime) in [("unix-batched", None), ("unix", Some("()"))] {
        let kinds = chain_thread_kinds(loopback, runtime);
        assert!(
            kinds.contains("rx"),
            "no `rx` thread over {loopback} with ZENOH_RUNTIME={runtime:?}: {kinds:?}"
        );
    }
}
