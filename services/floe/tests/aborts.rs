//! Each abort cause of the supervisor, provoked by a scenario, ends in the documented abort
//! (README "Aborts", `services/supervisor/src/aborts.rs`), through the real `floe run`:
//!
//! | cause | provoked by | `abort_reason` |
//! |---|---|---|
//! | loss of contact | `--kill controller@500`, over Zenoh | `LossOfContact` |
//! | collision | `scenarios/aborts/collision.toml` (survey depth inside flat ice) | `Collision` |
//! | hardware failure | `scenarios/aborts/sensor-failure.toml` (UHI frozen from 200 s) | `HardwareFailure` |
//! | low battery | `scenarios/aborts/low-battery.toml` (3 Wh pack) | `LowBattery` |
//! | L_min / a_des^min conflict | `scenarios/aborts/lmin-conflict.toml` (L_min above saturation) | `RadianceConflict` |
//!
//! Each test asserts the exit code, the outcome and `abort_reason` of report.json and the abort
//! event (with the cause's own event and numbers) in events.jsonl. For the supervisor's causes it
//! also checks the manoeuvre in timeseries.csv: phase Abort to the end, the commanded depth is
//! the documented abort depth `min(max(deepest keel seen + keel margin, estimated depth at the
//! abort), max depth)`, no new contact with the ice after the abort, and the way home retraces
//! the waypoints reached, reversed, then the launch point, where the run ends. The in-process
//! runs use the same cores as the distributed one (a digest test elsewhere shows they are
//! bit-identical). Runs are serialised: one at a time on the 2-core machine.

use std::path::PathBuf;
use std::process::Command;
use std::sync::Mutex;

use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Keel margin, maximum abort depth and acceptance radius of the thesis presets the abort
/// scenarios are made from (`supervisor.aborts`, `controller.los.acceptance_radius_m`).
const KEEL_MARGIN_M: f64 = 5.0;
const MAX_DEPTH_M: f64 = 100.0;
const R_ACC_M: f64 = 10.0;
/// Base step of the presets, s.
const DT_S: f64 = 0.04;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// What a run left behind.
struct Run {
    code: i32,
    stderr: String,
    report: Value,
    events: Vec<Value>,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Run {
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    /// A numeric column (an empty cell is NaN).
    fn num(&self, name: &str) -> Vec<f64> {
        let i = self.col(name);
        self.rows
            .iter()
            .map(|r| r[i].parse().unwrap_or(f64::NAN))
            .collect()
    }

    fn text(&self, name: &str) -> Vec<&str> {
        let i = self.col(name);
        self.rows.iter().map(|r| r[i].as_str()).collect()
    }

    fn events_of(&self, kind: &str) -> Vec<&Value> {
        self.events.iter().filter(|e| e["kind"] == kind).collect()
    }

    fn outcome(&self) -> &str {
        self.report["outcome"].as_str().unwrap()
    }
}

/// `floe run SCENARIO --quiet --out DIR ARGS…` from the workspace root.
fn run(scenario: &str, args: &[&str]) -> Run {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let name = scenario
        .rsplit('/')
        .next()
        .unwrap()
        .trim_end_matches(".toml");
    let dir = std::env::temp_dir().join(format!("floe-aborts-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .args(["run", scenario, "--quiet", "--out"])
        .arg(&dir)
        .args(args)
        .current_dir(root())
        .output()
        .expect("floe runs");
    let read =
        |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    let report = serde_json::from_str(&read("report.json")).unwrap();
    let events = read("events.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let csv = read("timeseries.csv");
    let mut lines = csv.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    Run {
        code: out.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        report,
        events,
        header,
        rows,
    }
}

/// The named value of an event.
fn value(e: &Value, name: &str) -> f64 {
    e["values"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == name)
        .unwrap_or_else(|| panic!("event without {name}: {e}"))["value"]
        .as_f64()
        .unwrap()
}

/// The one supervisor abort event; checks what every aborted run shares: exit code 1, the
/// one-line reason on stderr, outcome `aborted: <the abort's detail>`, `abort_reason`.
fn supervisor_abort<'a>(r: &'a Run, reason: &str, detail_starts: &str) -> &'a Value {
    assert_eq!(r.code, 1, "stderr: {}", r.stderr);
    assert_eq!(r.report["abort_reason"], reason);
    assert_eq!(r.report["final_phase"], "Abort");
    let aborts = r.events_of("abort");
    assert_eq!(aborts.len(), 1, "{:?}", aborts);
    let abort = aborts[0];
    assert_eq!(abort["source"], "supervisor");
    let detail = r.report["mission"]["abort"]["detail"].as_str().unwrap();
    assert!(detail.starts_with(detail_starts), "{detail}");
    assert_eq!(r.outcome(), format!("aborted: {detail}"));
    assert_eq!(
        abort["message"].as_str().unwrap(),
        format!("abort raised in phase survey: {detail}")
    );
    assert_eq!(
        r.stderr.lines().last().unwrap(),
        format!("floe: aborted: {detail}")
    );
    abort
}

/// The documented manoeuvre after the abort raised at tick `k`: phase Abort to the end; the
/// commanded depth (the mission command reaches the controller at k + 1) never rises and ends at
/// the report's abort depth, which is the documented rule over the deepest keel seen; no new
/// contact with the ice; the way home is the reached waypoints reversed, then the launch point,
/// each reached within R_acc, and the run ends there.
fn check_manoeuvre(r: &Run, k: usize, start_ne_m: [f64; 2], waypoints_ne_m: &[[f64; 2]]) {
    let phase = r.text("phase");
    assert!(
        phase[k..].iter().all(|p| *p == "Abort"),
        "phase after abort"
    );
    assert!(phase[..k].iter().all(|p| *p != "Abort"));

    let m = &r.report["mission"];
    let target = m["abort_target_depth_m"].as_f64().unwrap();
    let keel = m["deepest_keel_m"].as_f64().unwrap();
    let drafts = r.num("ice_draft_m");
    assert_eq!(keel, drafts.iter().cloned().fold(0.0, f64::max));
    let est_depth_at_abort = r.num("est_depth_m")[k];
    let rule = (keel + KEEL_MARGIN_M)
        .max(est_depth_at_abort)
        .min(MAX_DEPTH_M);
    // 1e-9 m: the rule and the supervisor compute the same f64 operations on the same numbers.
    assert!(
        (target - rule).abs() < 1e-9,
        "target {target} m, rule {rule} m"
    );
    let desired = r.num("desired_depth_m");
    let commanded = &desired[k + 1..];
    assert!(!commanded.is_empty());
    assert!(
        commanded.windows(2).all(|w| w[1] >= w[0]),
        "abort depth rose"
    );
    assert_eq!(*commanded.last().unwrap(), target);

    let contacts_after = r
        .events
        .iter()
        .filter(|e| e["kind"] == "collision" && e["source"] == "plant")
        .filter(|e| e["tick"].as_u64().unwrap() > k as u64)
        .count();
    assert_eq!(
        contacts_after, 0,
        "the vehicle touched the ice after the abort"
    );

    let reached: Vec<usize> = m["waypoints_reached"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["index"].as_u64().unwrap() as usize)
        .collect();
    let mut route: Vec<[f64; 2]> = reached.iter().rev().map(|&i| waypoints_ne_m[i]).collect();
    route.push(start_ne_m);
    let home: Vec<[f64; 2]> = r
        .events_of("waypoint_reached")
        .into_iter()
        .filter(|e| {
            e["message"]
                .as_str()
                .unwrap()
                .starts_with("Return waypoint")
        })
        .map(|e| [value(e, "north_m"), value(e, "east_m")])
        .collect();
    assert_eq!(home.len(), route.len(), "route {route:?}, reached {home:?}");
    for (p, q) in home.iter().zip(&route) {
        let d = (p[0] - q[0]).hypot(p[1] - q[1]);
        assert!(d <= R_ACC_M + 1e-9, "{p:?} is {d} m from route point {q:?}");
    }
    let ended = r.events_of("run_ended");
    assert_eq!(ended.len(), 1);
    assert!(
        ended[0]["message"]
            .as_str()
            .unwrap()
            .ends_with("(back_at_launch)"),
        "{}",
        ended[0]["message"]
    );
}

/// Table B.1 waypoints (the `controller.los.waypoints_ne_m` of every preset).
const TABLE_B1: [[f64; 2]; 13] = [
    [225.0, 250.0],
    [195.0, 250.0],
    [195.0, 40.0],
    [165.0, 40.0],
    [165.0, 250.0],
    [135.0, 250.0],
    [135.0, 40.0],
    [105.0, 40.0],
    [105.0, 250.0],
    [75.0, 250.0],
    [75.0, 40.0],
    [45.0, 40.0],
    [45.0, 250.0],
];
const LAUNCH_NE_M: [f64; 2] = [225.0, 50.0];

fn tick_of(e: &Value) -> usize {
    e["tick"].as_u64().unwrap() as usize
}

/// A killed controller process is a loss of contact: the lockstep clock cannot go on without
/// it, so the run ends at the tick it is detected, after the kill at 500 and before the end,
/// with the abort recorded by the clock.
#[test]
fn a_killed_service_is_a_loss_of_contact_abort() {
    let r = run(
        "scenarios/thesis/uhi-general.toml",
        &["--kill", "controller@500"],
    );
    assert_eq!(r.code, 1, "stderr: {}", r.stderr);
    assert!(
        r.outcome()
            .starts_with("aborted: loss of contact with controller: "),
        "{}",
        r.outcome()
    );
    assert_eq!(r.report["abort_reason"], "LossOfContact");
    assert_eq!(r.report["transport"], "zenoh");
    let ticks = r.report["ticks"].as_u64().unwrap();
    assert!((500..25_000).contains(&ticks), "ticks {ticks}");
    let aborts = r.events_of("abort");
    assert_eq!(aborts.len(), 1);
    let a = aborts[0];
    assert_eq!(a["source"], "clock");
    assert!(a["tick"].as_u64().unwrap() >= 500);
    assert!(a["message"]
        .as_str()
        .unwrap()
        .starts_with("abort: loss of contact with controller at tick "));
    assert_eq!(
        r.stderr.lines().last().unwrap(),
        format!("floe: {}", r.outcome())
    );
}

/// The survey depth (15 m) is inside flat ice of 15.5 m draft: climbing from 20 m, the hull
/// touches the ice when its top reaches the draft, depth = 15.5 + 0.095 m (hull radius); the
/// plant's contact and the supervisor's collision event come in that tick, and the abort sends
/// the vehicle to 15.5 + 5 m and home.
#[test]
fn a_forced_collision_aborts_below_the_ice_and_home() {
    let r = run("scenarios/aborts/collision.toml", &["--in-process"]);
    let abort = supervisor_abort(&r, "Collision", "collision at tick ");
    let k = tick_of(abort);
    let plant: Vec<&Value> = r
        .events_of("collision")
        .into_iter()
        .filter(|e| e["source"] == "plant")
        .collect();
    assert_eq!(plant.len(), 1);
    assert_eq!(tick_of(plant[0]), k);
    let depth = plant[0]["position_ned_m"][2].as_f64().unwrap();
    // The contact point is on the hull axis, radius 0.095 m below the ice underside.
    assert!((depth - 15.595).abs() < 1e-9, "contact depth {depth} m");
    assert!(value(abort, "impact_speed_mps") > 0.0);
    assert_eq!(r.report["collisions"], 1);
    assert_eq!(r.report["mission"]["abort_target_depth_m"], 20.5);
    check_manoeuvre(&r, k, LAUNCH_NE_M, &TABLE_B1);
}

/// The UHI repeats its last sample from 200 s on (`sensors.uhi.fault = freeze`): the sample of
/// tick 4999 (199.96 s) stays, and the watchdog declares the failure at the first tick whose
/// bit-identical run exceeds the 5 s frozen timeout, (k − 4999)·0.04 s > 5 s: k = 5125.
#[test]
fn a_frozen_sensor_is_a_hardware_failure_abort() {
    let r = run("scenarios/aborts/sensor-failure.toml", &["--in-process"]);
    let abort = supervisor_abort(&r, "HardwareFailure", "hardware failure at tick ");
    let k = tick_of(abort);
    assert_eq!(k, 5125);
    assert!(abort["message"]
        .as_str()
        .unwrap()
        .contains("sensor uhi frozen"));
    assert!(value(abort, "failure_duration_s") > value(abort, "timeout_s"));
    assert_eq!(value(abort, "timeout_s"), 5.0);
    check_manoeuvre(&r, k, LAUNCH_NE_M, &TABLE_B1);
}

/// A 3 Wh pack: the abort comes when the charge left no longer covers the reserve and the way
/// home; the event's numbers agree with each other and with the 3 Wh capacity.
#[test]
fn a_tiny_battery_is_a_low_battery_abort() {
    let r = run("scenarios/aborts/low-battery.toml", &["--in-process"]);
    let abort = supervisor_abort(&r, "LowBattery", "low battery at tick ");
    let k = tick_of(abort);
    let remaining = value(abort, "remaining_wh");
    assert!(remaining < value(abort, "required_wh"));
    // 1e-12: state of charge = remaining / capacity, one division.
    assert!((value(abort, "state_of_charge") - remaining / 3.0).abs() < 1e-12);
    assert!(value(abort, "route_length_m") > 0.0);
    check_manoeuvre(&r, k, LAUNCH_NE_M, &TABLE_B1);
}

/// L_min = 150 W m⁻² sr⁻¹ nm⁻¹ is above the UHI's 100 W m⁻² sr⁻¹ nm⁻¹ saturation: the law never
/// retreats, so while its desired altitude is saturated at a_des^min the controller flags the
/// conflict at every tick (mode HeldAtMinimum); the abort comes at the first tick k with
/// (k − s)·Δt > 60 s, i.e. k = s + 1501, s the first tick of that held interval.
#[test]
fn an_lmin_that_cannot_be_met_is_a_conflict_abort() {
    let r = run("scenarios/aborts/lmin-conflict.toml", &["--in-process"]);
    let abort = supervisor_abort(
        &r,
        "RadianceConflict",
        "L_min / a_des^min conflict at tick ",
    );
    let k = tick_of(abort);
    let mode = r.text("controller_mode");
    // The conflict timer runs from the start of the held interval that contains the abort
    // tick (the UHI altitude noise can lift the law off a_des^min for a while before that,
    // which restarts the timer).
    assert_eq!(mode[k], "HeldAtMinimum");
    let s = (0..=k)
        .rev()
        .take_while(|&i| mode[i] == "HeldAtMinimum")
        .last()
        .unwrap();
    assert_eq!(k, s + 1501);
    assert!(
        abort["message"]
            .as_str()
            .is_some_and(|m| m.contains(&format!("(since tick {s})"))),
        "{}",
        abort["message"]
    );
    assert_eq!(value(abort, "limit_s"), 60.0);
    // 1e-9 s: the duration is a whole number of ticks times Δt.
    assert!((value(abort, "duration_s") - (k - s) as f64 * DT_S).abs() < 1e-9);
    let radiance = r.num("radiance");
    assert!(radiance
        .iter()
        .filter(|x| x.is_finite())
        .all(|x| *x < 150.0));
    assert!(!r.events_of("low_radiance").is_empty());
    check_manoeuvre(&r, k, LAUNCH_NE_M, &TABLE_B1);
}
