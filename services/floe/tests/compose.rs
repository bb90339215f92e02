//! Containers (compose/): the `floe` image built FROM scratch by compose/build.sh and the
//! compose deployment of compose/docker-compose.yml — a `floe router`, the clock
//! (`floe run --external-all`, which writes the run directory onto a mounted volume), the
//! recorder (`floe service recorder`, recording.rrd in the same directory) and one container per
//! service, all Zenoh clients of the router.
//!
//! - the compose run of thesis/uhi-general.toml ends like the local run of the same scenario
//!   and seed: same digest, same outcome, every container exited with the run's status, and the
//!   recorder recorded every tick; likewise for a mission that completes (exit 0 everywhere);
//! - `docker kill` of the controller container mid-run ends the run with an error naming the
//!   controller; the run directory on the volume (report, time series, events, bus log,
//!   recording) is readable up to the last complete tick; every container exits;
//! - the image holds only the binary, the shared libraries `ldd` lists for it, the scenarios
//!   and the Zenoh configs: no shell, no package manager.
//!
//! Without a Docker engine (`docker info` fails, or no `docker-compose`) each test prints why it
//! is skipped and passes: the deployment cannot be exercised, and nothing else is asserted.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

const FLOE: &str = env!("CARGO_BIN_EXE_floe");
const SCENARIO: &str = "thesis/uhi-general.toml";
/// The image the tests build (overwritten by every test run).
const TAG: &str = "floe:compose-test";
/// Every compose service besides the router and the clock (`run`).
const SERVICES: [&str; 6] = [
    "recorder",
    "plant",
    "sensors",
    "estimator",
    "controller",
    "supervisor",
];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn out(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("running {cmd:?}: {e}"))
}

fn ok(cmd: &mut Command) -> String {
    let o = out(cmd);
    assert!(
        o.status.success(),
        "{cmd:?} failed ({}):\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Why the compose tests cannot run here, if they cannot.
fn no_docker() -> Option<String> {
    let probe = |prog: &str, args: &[&str]| -> Option<String> {
        match Command::new(prog).args(args).output() {
            Err(e) => Some(format!("`{prog}` cannot be started: {e}")),
            Ok(o) if !o.status.success() => Some(format!(
                "`{prog} {}` failed: {}",
                args.join(" "),
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Ok(_) => None,
        }
    };
    probe("docker", &["info", "--format", "{{.ServerVersion}}"])
        .or_else(|| probe("docker-compose", &["version"]))
}

macro_rules! require_docker {
    ($test:literal) => {
        if let Some(why) = no_docker() {
            // Straight to the stderr file descriptor, past libtest's output capture, so the
            // skip shows in a plain `cargo test` run.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED {}: no Docker engine ({why}); the compose tests need `docker` and `docker-compose`",
                $test
            );
            return;
        }
    };
}

/// One compose run at a time: the machine's cores are shared, and a second run would slow the
/// first one's lockstep.
static SERIAL: Mutex<()> = Mutex::new(());
static IMAGE: OnceLock<()> = OnceLock::new();

/// Builds the image once per test process with compose/build.sh from the binary under test.
fn image() {
    IMAGE.get_or_init(|| {
        let log = ok(Command::new(repo().join("compose/build.sh"))
            .arg(TAG)
            .env("FLOE_BIN", FLOE)
            .current_dir(repo()));
        println!("{log}");
    });
}

/// A compose project of its own (containers, network) and a run volume; `down` on drop.
struct Project {
    name: String,
    runs: PathBuf,
    session: String,
    /// Path under scenarios/.
    scenario: &'static str,
}

impl Project {
    fn new(tag: &str) -> Project {
        Project::with_scenario(tag, SCENARIO)
    }

    fn with_scenario(tag: &str, scenario: &'static str) -> Project {
        let name = format!("floetest{tag}{}", std::process::id());
        let runs = std::env::temp_dir().join(format!("{name}-runs"));
        let _ = std::fs::remove_dir_all(&runs);
        std::fs::create_dir_all(&runs).unwrap();
        Project {
            session: name.clone(),
            name,
            runs,
            scenario,
        }
    }

    fn compose(&self) -> Command {
        let uid = ok(Command::new("id").arg("-u")).trim().to_string();
        let gid = ok(Command::new("id").arg("-g")).trim().to_string();
        let mut c = Command::new("docker-compose");
        c.args(["-p", &self.name, "-f"])
            .arg(repo().join("compose/docker-compose.yml"))
            .env("FLOE_IMAGE", TAG)
            .env("FLOE_RUNS", &self.runs)
            .env("FLOE_SESSION", &self.session)
            .env("FLOE_SCENARIO", self.scenario)
            .env("FLOE_UID", uid)
            .env("FLOE_GID", gid);
        c
    }

    fn run_dir(&self) -> PathBuf {
        self.runs.join("run")
    }

    /// Container id of each compose service.
    fn containers(&self) -> Vec<(String, String)> {
        ["router", "run"]
            .iter()
            .chain(SERVICES.iter())
            .map(|s| {
                let id = ok(self.compose().args(["ps", "-q", s])).trim().to_string();
                assert!(!id.is_empty(), "no container for compose service {s}");
                (s.to_string(), id)
            })
            .collect()
    }

    /// Waits until every container has exited (bounded: a container still running after
    /// `bound` fails the test, since every container must exit when the run ends); returns
    /// each service's exit code.
    fn wait_all(&self, bound: Duration) -> Vec<(String, i64)> {
        let cs = self.containers();
        let t0 = Instant::now();
        loop {
            let states: Vec<(String, String, i64)> = cs
                .iter()
                .map(|(s, id)| {
                    let st = ok(Command::new("docker").args([
                        "inspect",
                        "-f",
                        "{{.State.Status}} {{.State.ExitCode}}",
                        id,
                    ]));
                    let (status, code) = st.trim().split_once(' ').unwrap();
                    (s.clone(), status.to_string(), code.parse().unwrap())
                })
                .collect();
            if states.iter().all(|(_, st, _)| st == "exited") {
                return states.into_iter().map(|(s, _, c)| (s, c)).collect();
            }
            assert!(
                t0.elapsed() < bound,
                "containers still running {} s after the run should have ended: {states:?}",
                bound.as_secs()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Project {
    fn drop(&mut self) {
        let _ = self
            .compose()
            .args(["down", "--remove-orphans", "-t", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
        let _ = std::fs::remove_dir_all(&self.runs);
    }
}

/// The recorder's recording.rrd on the volume: a Rerun file (the `RRF2` magic) holding `ticks`
/// ticks, as the recorder container's last log line counts them ("floe: recorder: N ticks in
/// …"). Where a `rerun` CLI is at hand (PATH, or the venv target/py of scripts/test.sh), also
/// `rerun rrd verify`.
fn check_recording(p: &Project, ticks: u64) {
    let rrd = p.run_dir().join("recording.rrd");
    let bytes = std::fs::read(&rrd).unwrap_or_else(|e| panic!("{}: {e}", rrd.display()));
    assert!(
        bytes.len() > 1024 && &bytes[..4] == b"RRF2",
        "{} is no Rerun recording ({} bytes, starts {:?})",
        rrd.display(),
        bytes.len(),
        &bytes[..bytes.len().min(4)]
    );
    let logs = out(p.compose().args(["logs", "--no-color", "recorder"]));
    let text = String::from_utf8_lossy(&logs.stdout);
    let recorded = text
        .lines()
        .filter_map(|l| l.split_once("floe: recorder: ").map(|(_, r)| r))
        .find_map(|r| r.strip_suffix(" ticks in /runs/run/recording.rrd"))
        .unwrap_or_else(|| panic!("the recorder logged no tick count:\n{text}"));
    assert_eq!(
        recorded.trim().parse::<u64>().ok(),
        Some(ticks),
        "the recorder recorded {recorded} ticks, the run {ticks}:\n{text}"
    );
    let venv = repo().join("target/py/bin/rerun");
    let cli = if venv.is_file() {
        Some(venv.into_os_string())
    } else if Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        Some("rerun".into())
    } else {
        None
    };
    match cli {
        Some(cli) => {
            ok(Command::new(&cli)
                .args(["rrd", "verify"])
                .arg(&rrd)
                .env("RERUN_ANALYTICS", "false"));
            println!("rerun rrd verify {}: ok", rrd.display());
        }
        None => println!("no rerun CLI here: recording.rrd checked by magic and tick count only"),
    }
}

fn report(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("report.json"))
        .unwrap_or_else(|e| panic!("{}/report.json: {e}", dir.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn compose_run_of_uhi_general_has_the_local_digest() {
    require_docker!("compose_run_of_uhi_general_has_the_local_digest");
    compose_run_matches_the_local_run("digest", SCENARIO);
}

/// The exit-0 side of "every container exits with the run's status": a mission that completes
/// (the open-loop straight run, 300 s), whatever the thesis mission's outcome is.
#[test]
fn compose_run_of_a_completed_mission_exits_0_everywhere() {
    require_docker!("compose_run_of_a_completed_mission_exits_0_everywhere");
    let codes = compose_run_matches_the_local_run("done", "manoeuvres/straight-run.toml");
    assert!(
        codes.iter().all(|(_, c)| *c == 0),
        "the straight run did not complete everywhere: {codes:?}"
    );
}

/// Runs `scenario` locally (in process) and in compose; asserts the same digest, outcome and
/// ticks, a complete recording, and every container's exit code equal to the local run's;
/// returns the codes.
fn compose_run_matches_the_local_run(tag: &str, scenario: &'static str) -> Vec<(String, i64)> {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    image();
    // The local reference: the same scenario and seed in one process (the in-process and the
    // Zenoh transports give the same digest: tests/backbone.rs), so the comparison is against
    // the bytes the cores produce, not against another container run.
    let local_dir =
        std::env::temp_dir().join(format!("floe-compose-local-{tag}-{}", std::process::id()));
    let local = out(Command::new(FLOE)
        .arg("run")
        .arg(repo().join("scenarios").join(scenario))
        // No recording needed here (the digest is the same with or without the recorder).
        .args(["--in-process", "--quiet", "--no-recorder", "--out"])
        .arg(&local_dir));
    let local_report = report(&local_dir);
    let _ = std::fs::remove_dir_all(&local_dir);
    let local_code = i64::from(local.status.code().expect("local run exit code"));

    let p = Project::with_scenario(tag, scenario);
    let up = out(p.compose().args(["up", "--no-color"]));
    let codes = p.wait_all(Duration::from_secs(30));
    println!("{}", String::from_utf8_lossy(&up.stdout));
    let r = report(&p.run_dir());
    assert_eq!(
        r["error"],
        serde_json::Value::Null,
        "the compose run failed: {}",
        r["outcome"]
    );
    assert_eq!(r["transport"], "zenoh");
    assert_eq!(
        r["digest"], local_report["digest"],
        "{scenario}: compose digest differs from the local run's"
    );
    assert_eq!(r["outcome"], local_report["outcome"]);
    assert_eq!(r["ticks"], local_report["ticks"]);
    check_recording(&p, r["ticks"].as_u64().unwrap());
    for (service, code) in &codes {
        // Every container exits with the run's status: 0 only for a completed mission, 1 for
        // an abort, as `floe run` locally.
        assert_eq!(
            *code, local_code,
            "container {service} exited with {code}, the local run {local_code}: {codes:?}"
        );
    }
    codes
}

#[test]
fn docker_kill_of_the_controller_ends_the_run_naming_it() {
    require_docker!("docker_kill_of_the_controller_ends_the_run_naming_it");
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    image();
    let p = Project::new("kill");
    ok(p.compose().args(["up", "-d", "--no-color"]));
    // Kill once the run is under way: 300 rows of timeseries.csv (tick 299 of the mission's
    // 25 000: 1000 s at Δt = 0.04 s).
    let ts = p.run_dir().join("timeseries.csv");
    let t0 = Instant::now();
    loop {
        let rows = std::fs::read_to_string(&ts)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if rows > 300 {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the compose run did not reach tick 300 (timeseries.csv has {rows} lines)"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let controller = ok(p.compose().args(["ps", "-q", "controller"]))
        .trim()
        .to_string();
    ok(Command::new("docker").args(["kill", &controller]));
    let codes = p.wait_all(Duration::from_secs(30));
    println!("exit codes after docker kill of the controller: {codes:?}");
    for (service, code) in &codes {
        // SIGKILL: 128 + 9. Every other container (the recorder too) sees the failed run and
        // exits 1.
        let want = if service == "controller" { 137 } else { 1 };
        assert_eq!(
            *code, want,
            "container {service} exited with {code}: {codes:?}"
        );
    }

    let dir = p.run_dir();
    let r = report(&dir);
    let error = r["error"].as_str().expect("report.json error");
    assert!(
        error.contains("controller"),
        "error names no participant: {error}"
    );
    assert!(
        r["outcome"]
            .as_str()
            .unwrap()
            .starts_with("aborted: loss of contact with controller"),
        "{}",
        r["outcome"]
    );
    assert_eq!(r["abort_reason"], "LossOfContact");
    let ticks = r["ticks"].as_u64().unwrap();
    assert!(
        ticks >= 300,
        "the run recorded {ticks} ticks, fewer than before the kill"
    );
    println!("the killed run recorded {ticks} ticks: {error}");
    check_recording(&p, ticks);
    assert!(
        ticks < 25_000,
        "the run did not stop at the kill ({ticks} ticks)"
    );

    // timeseries.csv: the header and one full row per complete tick, 0 … ticks−1.
    let text = std::fs::read_to_string(&ts).unwrap();
    let mut lines = text.lines();
    let width = lines.next().unwrap().split(',').count();
    let mut n = 0u64;
    for line in lines {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), width, "row {n} is incomplete: {line}");
        assert_eq!(cols[0].parse::<u64>().unwrap(), n, "rows out of order");
        n += 1;
    }
    assert_eq!(n, ticks, "timeseries.csv rows vs report ticks");

    // events.jsonl: every line is JSON; the last is the clock's abort naming the controller.
    let events: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("events.jsonl: {e}: {l}")))
        .collect();
    let last = events.last().expect("no events");
    assert_eq!(last["kind"], "abort");
    assert_eq!(last["source"], "clock");
    assert!(last["message"].as_str().unwrap().contains("controller"));

    // bus.log: the magic, then whole records only, none beyond the last complete tick.
    let log = std::fs::read(dir.join("bus.log")).unwrap();
    assert_eq!(&log[..8], b"FLOEBUS1");
    let mut at = 8;
    let u64_at = |i: usize| u64::from_le_bytes(log[i..i + 8].try_into().unwrap());
    let mut records = 0u64;
    while at < log.len() {
        let tick = u64_at(at);
        assert!(
            tick < ticks,
            "bus.log has tick {tick} beyond the {ticks} complete ones"
        );
        at += 8;
        for _ in 0..3 {
            let len = u64_at(at) as usize;
            at += 8 + len;
            assert!(at <= log.len(), "bus.log ends inside record {records}");
        }
        records += 1;
    }
    assert_eq!(
        records,
        r["samples"].as_u64().unwrap(),
        "bus.log records vs report samples"
    );
}

#[test]
fn the_image_holds_no_shell_or_package_manager() {
    require_docker!("the_image_holds_no_shell_or_package_manager");
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    image();
    let dir = std::env::temp_dir().join(format!("floe-compose-image-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tar = dir.join("image.tar");
    ok(Command::new("docker")
        .args(["image", "save", "-o"])
        .arg(&tar)
        .arg(TAG));
    ok(Command::new("tar").arg("-xf").arg(&tar).arg("-C").arg(&dir));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let mut files = Vec::new();
    for layer in manifest[0]["Layers"].as_array().unwrap() {
        let list = ok(Command::new("tar")
            .arg("-tvf")
            .arg(dir.join(layer.as_str().unwrap())));
        for line in list.lines() {
            // `tar -tv`: mode owner size date time path; keep non-directories.
            let path = line.split_whitespace().nth(5).unwrap().to_string();
            if !line.starts_with('d') {
                files.push(path);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("files in {TAG}:\n  {}", files.join("\n  "));

    let ldd = ok(Command::new("ldd").arg(FLOE));
    let mut libs: Vec<String> = ldd
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            match w.as_slice() {
                [_, "=>", p, ..] if p.starts_with('/') => Some(p.to_string()),
                [p, ..] if p.starts_with('/') => Some(p.to_string()),
                _ => None,
            }
        })
        .map(|p| p.trim_start_matches('/').to_string())
        .collect();
    libs.sort();
    let mut image_libs: Vec<String> = files
        .iter()
        .filter(|f| f.starts_with("lib"))
        .cloned()
        .collect();
    image_libs.sort();
    assert_eq!(
        image_libs, libs,
        "the image's libraries are not exactly ldd's list"
    );
    for f in &files {
        let allowed = f == "usr/bin/floe"
            || libs.contains(f)
            || (f.starts_with("scenarios/") && repo().join(f).is_file())
            || f == "etc/floe/client.json5"
            || f == "etc/floe/router.json5";
        assert!(allowed, "unexpected file in the image: {f}");
        let base = f.rsplit('/').next().unwrap();
        for tool in [
            "sh", "bash", "dash", "ash", "busybox", "apt", "apt-get", "dpkg", "apk", "yum", "dnf",
            "rpm", "pip",
        ] {
            assert_ne!(base, tool, "{f} in the image");
        }
    }
    assert!(files.iter().any(|f| f == "usr/bin/floe"));
    // The image runs: the binary finds its libraries.
    let v = ok(Command::new("docker").args(["run", "--rm", TAG, "--version"]));
    assert!(v.starts_with("floe "), "{v}");
}
