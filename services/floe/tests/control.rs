//! System tests of the controller service (issue 5) through the real `floe run --in-process`
//! (the same cores as the distributed run; a digest test elsewhere shows they are bit-identical):
//!
//! | test | scenario | what it shows |
//! |---|---|---|
//! | `preview_mpc_and_pid_law_keep_clear_of_the_ice` | `uhi-risk-willing` vs `uhi-risk-willing-preview`, ice seed 10 | neither collides (the thesis' Fig. 4.20 collision does not happen in floe: see the test), the preview MPC keeps a_des^min, margins printed |
//! | `controller_publishes_its_mode_every_tick` | `uhi-risk-willing`, seed 10 | `controller_mode` every tick, changing exactly at the `mode_change` events |
//! | `mpc_diagnostics_on_every_solve_tick` | same run | `mpc_*` columns exactly on the solve ticks (every T/Δt = 5 ticks in Survey), their values, the N = 40 horizon and the 5 Hz look-ahead samples on the bus |
//! | `mpc_fallbacks_are_counted_in_the_report` | the preview scenario with a 1-iteration solver budget | every solve fails, is a `mpc_fallback` event and counts in `report.json` `mpc_fallbacks` |
//! | `pitch_margin_raises_the_minimum_altitude` | `uhi-pitch-margin` with L_min = 150, 60 s | a_d ≥ a_des^min + k_θ·max(0, θ̂) at every UHI tick, with equality when held at the minimum |
//! | `preview_preset_is_consistent` | `uhi-risk-willing-preview.toml` | look-ahead sensor on, its distance equal to the plant's, the horizon reaching it |
//!
//! Runs are serialised (one at a time on the 2-core machine); the 840 s preview run is shared by
//! the tests that read it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use floe_schemas::{decode, ControlOutput, SensorFrame};
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The ice seed of the comparison: the risk-willing PID run collides at 810.54 s (thesis
/// Fig. 4.20: "collides at approximately 800 seconds").
const SEED: u64 = 10;
/// Run length of the comparison \[s\]: past the PID collision at 810.54 s.
const DURATION_S: f64 = 840.0;
/// a_des^min of the risk-willing law, Table 4.2 \[m\].
const A_MIN_RISK_WILLING_M: f64 = 3.0;
/// a_des^min of the general law, Table 4.1 \[m\], and k_θ of `uhi-pitch-margin` [m/rad].
const A_MIN_GENERAL_M: f64 = 4.0;
const K_THETA_M_PER_RAD: f64 = 5.2;
/// MPC solve period T/Δt = 0.2 s / 0.04 s (Table 4.3).
const SOLVE_PERIOD_TICKS: u64 = 5;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// What a run left behind (the bus log only for the keys of [`BUS_KEYS`]).
struct Run {
    bus: Vec<(u64, String, Vec<u8>)>,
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

    fn text(&self, name: &str) -> Vec<&str> {
        let i = self.col(name);
        self.rows.iter().map(|r| r[i].as_str()).collect()
    }

    /// A numeric column (an empty cell is NaN).
    fn num(&self, name: &str) -> Vec<f64> {
        self.text(name)
            .iter()
            .map(|c| c.parse().unwrap_or(f64::NAN))
            .collect()
    }

    fn events_of(&self, kind: &str) -> Vec<&Value> {
        self.events.iter().filter(|e| e["kind"] == kind).collect()
    }

    fn collisions(&self) -> u64 {
        self.report["collisions"].as_u64().expect("collisions")
    }

    fn min_altitude_m(&self) -> f64 {
        self.report["min_altitude_m"]
            .as_f64()
            .expect("min_altitude_m")
    }

    /// Per tick: the controller is in the survey law. At tick k it acts on the supervisor's
    /// phase of tick k − 1 (the delayed mission edge; Completed keeps the survey law) and it
    /// starts in Survey.
    fn survey(&self) -> Vec<bool> {
        let phase = self.text("phase");
        (0..phase.len())
            .map(|k| k == 0 || matches!(phase[k - 1], "Survey" | "Completed"))
            .collect()
    }

    /// Every sample of `key` (one of [`BUS_KEYS`]) with its tick.
    fn bus_samples(&self, key: &str) -> impl Iterator<Item = (u64, &[u8])> + '_ {
        assert!(BUS_KEYS.contains(&key));
        let key = key.to_string();
        self.bus
            .iter()
            .filter(move |(_, k, _)| *k == key)
            .map(|(t, _, p)| (*t, p.as_slice()))
    }
}

/// The bus-log keys the tests read.
const BUS_KEYS: [&str; 2] = ["controller/command", "sensors/measurements"];

/// The samples of [`BUS_KEYS`] in a bus.log: the magic `FLOEBUS1`, then per sample the tick as
/// u64 LE and key, encoding and payload each as a u64 LE length and bytes.
fn read_bus_log(log: &[u8]) -> Vec<(u64, String, Vec<u8>)> {
    assert_eq!(&log[..8], b"FLOEBUS1");
    let mut at = 8;
    let u64_at = |at: &mut usize| {
        let v = u64::from_le_bytes(log[*at..*at + 8].try_into().unwrap());
        *at += 8;
        v
    };
    let mut out = Vec::new();
    while at < log.len() {
        let tick = u64_at(&mut at);
        let mut parts = Vec::new();
        for _ in 0..3 {
            let n = u64_at(&mut at) as usize;
            parts.push(&log[at..at + n]);
            at += n;
        }
        let key = String::from_utf8(parts[0].to_vec()).unwrap();
        if BUS_KEYS.contains(&key.as_str()) {
            out.push((tick, key, parts[2].to_vec()));
        }
    }
    out
}

/// `floe run SCENARIO --in-process --quiet --seed SEED --out DIR` (a temp dir, removed once read).
fn run(scenario: &Path, seed: u64, tag: &str) -> Run {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("floe-control-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .arg("run")
        .arg(scenario)
        .args([
            "--in-process",
            "--quiet",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(&dir)
        .current_dir(root())
        .output()
        .expect("floe runs");
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .unwrap_or_else(|e| panic!("{tag}: {f}: {e}\n{}", String::from_utf8_lossy(&out.stderr)))
    };
    let report: Value = serde_json::from_str(&read("report.json")).unwrap();
    assert!(
        report["error"].is_null(),
        "{tag}: the run failed: {}",
        report["error"]
    );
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
    let bus = read_bus_log(&std::fs::read(dir.join("bus.log")).expect("bus.log"));
    let _ = std::fs::remove_dir_all(&dir);
    Run {
        bus,
        report,
        events,
        header,
        rows,
    }
}

/// A copy of `scenarios/thesis/STEM.toml` with text edits, each `from` occurring exactly once.
fn edited(stem: &str, edits: &[(&str, &str)], tag: &str) -> PathBuf {
    let src = root().join(format!("scenarios/thesis/{stem}.toml"));
    let mut text = std::fs::read_to_string(&src).unwrap();
    for (from, to) in edits {
        assert_eq!(text.matches(from).count(), 1, "`{from}` in {stem}.toml");
        text = text.replace(from, to);
    }
    let path = std::env::temp_dir().join(format!("floe-control-{}-{tag}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs an edited copy of a thesis scenario (see [`edited`]) and removes the copy.
fn run_edited(stem: &str, edits: &[(&str, &str)], seed: u64, tag: &str) -> Run {
    let path = edited(stem, edits, tag);
    let r = run(&path, seed, tag);
    let _ = std::fs::remove_file(&path);
    r
}

const FULL_DURATION: &str = "duration_s = 1000.0";

fn comparison_duration() -> String {
    format!("duration_s = {DURATION_S:.1}")
}

/// The 840 s preview-MPC run on the comparison seed, shared by the tests that read it.
fn preview_run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let d = comparison_duration();
        run_edited(
            "uhi-risk-willing-preview",
            &[(FULL_DURATION, &d)],
            SEED,
            "preview",
        )
    })
}

/// The risk-willing PID run of the comparison seed, shared by the tests that read it.
fn pid_run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let d = comparison_duration();
        run_edited("uhi-risk-willing", &[(FULL_DURATION, &d)], SEED, "pid")
    })
}

/// Risk-willing law (Table 4.2: L_min = 50, r = 1/17.5, a_des^min = 3 m) on ice seed 10, sensors
/// and EKF in the loop, PID pitch reference (the thesis) vs the preview MPC (N = 40, look-ahead
/// 10 m), 840 s each.
///
/// The thesis' risk-willing vehicle hits a keel at about 800 s (Fig. 4.20). In floe it does not:
/// with Table 3.2 read literally (the thesis presets) neither the PID nor the preview run
/// collides on this seed, or on seeds 1–11 of the PID law. An earlier reading of Table 3.2
/// (σ_M stationary, τ = 10 s) made this seed collide at 810.54 s, but the cause was the unaided
/// EKF's pitch error (θ̂ ≈ −0.3 rad against θ ≈ +0.2 rad at the collision), not a keel: fed the
/// true state the PID law collided on none of seeds 1–20. On floe's generated ice (3 m level
/// draft, keels to 10 m) eq. 3.5 meets L_min = 50 about 13 m below the ice, farther than any
/// keel reaches down, so the law has nothing to collide with.
///
/// Asserted: neither run collides; the preview MPC never fails a solve and never comes closer
/// to the ice than a_des^min. The margins are printed.
#[test]
fn preview_mpc_and_pid_law_keep_clear_of_the_ice() {
    let pid = pid_run();
    let pv = preview_run();
    println!(
        "seed {SEED}, {DURATION_S} s: min altitude PID {:.2} m, preview MPC {:.2} m",
        pid.min_altitude_m(),
        pv.min_altitude_m()
    );
    assert_eq!(pid.collisions(), 0, "the PID run collided");
    assert_eq!(pid.report["abort_reason"], "None");
    assert_eq!(pv.collisions(), 0, "preview MPC collided");
    assert!(pv.events_of("collision").is_empty());
    assert_eq!(pv.report["abort_reason"], "None");
    assert_eq!(pv.report["mpc_fallbacks"], 0);
    assert!(
        pv.min_altitude_m() >= A_MIN_RISK_WILLING_M,
        "preview MPC min altitude {} m below a_des^min = {A_MIN_RISK_WILLING_M} m",
        pv.min_altitude_m()
    );
}

/// `controller_mode` is published every tick, always one of the four modes, and changes from one
/// tick to the next exactly at the ticks of the controller's `mode_change` events (the first UHI
/// sample's event is at tick 0, where the mode leaves the DepthHold of "no UHI sample yet").
/// Observed on the PID run of the comparison (seed 10, 840 s): Approach and Retreat only (the
/// preview MPC run stays in Retreat: its altitude lags a_d, see below).
#[test]
fn controller_publishes_its_mode_every_tick() {
    let r = pid_run();
    let mode = r.text("controller_mode");
    assert_eq!(mode.len() as u64, r.report["ticks"].as_u64().unwrap());
    assert!(mode
        .iter()
        .all(|m| ["Approach", "Retreat", "HeldAtMinimum", "DepthHold"].contains(m)));
    let changes: Vec<u64> = (1..mode.len())
        .filter(|&k| mode[k] != mode[k - 1])
        .map(|k| k as u64)
        .collect();
    let events: Vec<u64> = r
        .events_of("mode_change")
        .iter()
        .filter(|e| e["source"] == "controller")
        .map(|e| e["tick"].as_u64().unwrap())
        .collect();
    assert_eq!(
        events.first(),
        Some(&0),
        "the first UHI sample's mode event"
    );
    assert_eq!(events[1..], changes[..]);
    assert!(!changes.is_empty());
}

/// MPC diagnostics: the `mpc_*` cells are filled exactly on the solve ticks — tick ≡ 0 mod
/// T/Δt = 5 while the controller is in the survey law — and hold what the MPC was given
/// (u = û, θ = θ̂ of the estimate, the UHI altitude, a_d of the same tick); every first move is
/// within q_lim = 15°/s. On the bus, every successful solve predicts N + 1 = 41 points (the
/// preview horizon of the preset) within |θ| ≤ 15° (1e-7 rad: Clarabel's feasibility
/// tolerance), its fallback count never decreases, and the look-ahead draft arrives every 5
/// ticks (5 Hz). Observed: 4201 solves on the 840 s run, all `Solved`.
#[test]
fn mpc_diagnostics_on_every_solve_tick() {
    let r = preview_run();
    let status = r.text("mpc_status");
    let survey = r.survey();
    let cols = |names: &[&str]| -> Vec<Vec<&str>> { names.iter().map(|c| r.text(c)).collect() };
    let off = cols(&["mpc_u_mps", "mpc_pitch_rad", "mpc_first_move_q_radps"]);
    let pairs = [
        ("mpc_u_mps", "est_u_mps"),
        ("mpc_pitch_rad", "est_pitch_rad"),
        ("mpc_altitude_m", "uhi_altitude_m"),
        ("mpc_desired_altitude_m", "desired_altitude_m"),
    ];
    let mpc_cols = cols(&pairs.map(|p| p.0));
    let same_cols = cols(&pairs.map(|p| p.1));
    let q0 = r.num("mpc_first_move_q_radps");
    let mut solves = 0;
    for (k, s) in status.iter().enumerate() {
        let expected = (k as u64).is_multiple_of(SOLVE_PERIOD_TICKS) && survey[k];
        assert_eq!(!s.is_empty(), expected, "tick {k}: mpc_status `{s}`");
        if !expected {
            assert!(
                off.iter().all(|c| c[k].is_empty()),
                "tick {k}: MPC cells off a solve tick"
            );
            continue;
        }
        solves += 1;
        assert!(["Solved", "Infeasible", "BudgetExceeded", "Failed"].contains(s));
        for (i, (mpc, same)) in pairs.iter().enumerate() {
            assert_eq!(mpc_cols[i][k], same_cols[i][k], "tick {k}: {mpc} vs {same}");
        }
        let q = q0[k];
        assert!(q.abs() <= 15f64.to_radians() + 1e-9, "tick {k}: q0 = {q}");
    }
    assert!(solves > 4000, "{solves} solves");
    assert!(status.iter().all(|s| s.is_empty() || *s == "Solved"));

    let mut fallbacks = 0;
    let mut predicted = 0;
    for (tick, payload) in r.bus_samples("controller/command") {
        let c: ControlOutput = decode(payload, "ControlOutput").unwrap();
        let Some(m) = c.mpc else { continue };
        assert_eq!(tick % SOLVE_PERIOD_TICKS, 0);
        assert!(m.fallbacks_total >= fallbacks);
        fallbacks = m.fallbacks_total;
        assert_eq!(m.predicted_pitch_rad.len(), 41, "tick {tick}");
        assert_eq!(m.predicted_altitude_m.len(), 41, "tick {tick}");
        assert!(m
            .predicted_pitch_rad
            .iter()
            .all(|t| t.abs() <= 15f64.to_radians() + 1e-7));
        predicted += 1;
    }
    assert_eq!(predicted, solves);
    let looks: Vec<u64> = r
        .bus_samples("sensors/measurements")
        .filter(|(_, p)| {
            let f: SensorFrame = decode(p, "SensorFrame").unwrap();
            f.lookahead_draft.is_some()
        })
        .map(|(t, _)| t)
        .collect();
    assert!(looks.len() > 4000, "{} look-ahead samples", looks.len());
    assert!(looks.windows(2).all(|w| w[1] - w[0] == 5));
}

/// A solver budget of one Clarabel iteration cannot converge: every solve that reaches Clarabel
/// fails (IterationLimit, published as `BudgetExceeded`), the PI of eq. 2.42 takes over, each
/// failure is an `mpc_fallback` event, and `report.json` counts them all in `mpc_fallbacks`. The
/// solves the MPC's direct path answers (no soft depth bound binding) need no Clarabel iteration
/// and stay `Solved`. 101 solves on 20 s (ticks 0, 5, …, 500), both kinds among them (observed:
/// 94 failures, 7 direct answers).
#[test]
fn mpc_fallbacks_are_counted_in_the_report() {
    let r = run_edited(
        "uhi-risk-willing-preview",
        &[
            (FULL_DURATION, "duration_s = 20.0"),
            ("solver_max_iterations = 50", "solver_max_iterations = 1"),
        ],
        SEED,
        "budget",
    );
    let status = r.text("mpc_status");
    let solve_ticks = status.iter().filter(|s| !s.is_empty()).count();
    assert_eq!(solve_ticks, 101);
    assert!(status
        .iter()
        .all(|s| s.is_empty() || *s == "BudgetExceeded" || *s == "Solved"));
    let failed = status.iter().filter(|s| **s == "BudgetExceeded").count();
    assert!(
        failed >= 20 && failed < solve_ticks,
        "{failed} of {solve_ticks} solves failed"
    );
    assert_eq!(r.events_of("mpc_fallback").len(), failed);
    assert_eq!(r.report["mpc_fallbacks"], failed as u64);
    // The PI kept flying: no collision, θ_d within the ±15° reference limit.
    assert_eq!(r.collisions(), 0);
    assert!(r
        .num("desired_pitch_rad")
        .iter()
        .all(|t| t.abs() <= 15f64.to_radians() + 1e-12));
}

/// `uhi-pitch-margin` (Table 4.1 with k_θ = 5.2 m/rad, section 4.5): at every tick with a UHI
/// sample under the law, a_d ≥ a_des^min + k_θ·max(0, θ̂) with θ̂ the estimated pitch the law was
/// given, and a_d equals that minimum whenever the mode is HeldAtMinimum (1e-9 m: the same
/// arithmetic on the same f64s, printed round-trip). The margin binds in the run: observed 1302
/// held ticks of 1501, 173 of them with θ̂ > 0.05 rad (a floor raised by more than 0.26 m).
#[test]
fn pitch_margin_raises_the_minimum_altitude() {
    // L_min = 150, above the UHI's saturation at 100 (as scenarios/aborts/lmin-conflict.toml):
    // the law is held at its floor from about 8 s on; 60 s, so the supervisor's 60 s conflict
    // limit is not reached. On the thesis' L_min = 35 the floor is never reached (eq. 3.5 gives
    // more than 100 below 6 m of altitude), so the margin could not show.
    let r = run_edited(
        "uhi-pitch-margin",
        &[
            (FULL_DURATION, "duration_s = 60.0"),
            ("radiance_threshold = 35.0", "radiance_threshold = 150.0"),
            ("l_min_w_m2_sr_nm = 35.0", "l_min_w_m2_sr_nm = 150.0"),
        ],
        1,
        "margin",
    );
    let (a_d, theta, uhi, mode) = (
        r.num("desired_altitude_m"),
        r.num("est_pitch_rad"),
        r.num("uhi_altitude_m"),
        r.text("controller_mode"),
    );
    let mut held = 0;
    let mut raised = 0;
    for k in 0..a_d.len() {
        if !(a_d[k].is_finite() && uhi[k].is_finite()) {
            continue;
        }
        let floor = A_MIN_GENERAL_M + K_THETA_M_PER_RAD * theta[k].max(0.0);
        assert!(
            a_d[k] >= floor - 1e-9,
            "tick {k}: a_d {} below {floor}",
            a_d[k]
        );
        if mode[k] == "HeldAtMinimum" {
            assert!((a_d[k] - floor).abs() < 1e-9, "tick {k}");
            held += 1;
            if theta[k] > 0.05 {
                raised += 1;
            }
        }
    }
    assert!(held > 0 && raised > 0, "held {held}, raised {raised}");
}

/// The preview preset: the look-ahead sensor is on, the plant reports the draft at the same
/// distance (the sensor fails the run without it), and the preview horizon N·T·U_d reaches the
/// previewed distance (40 × 0.2 s × 1.3 m/s = 10.4 m ≥ 10 m).
#[test]
fn preview_preset_is_consistent() {
    let text =
        std::fs::read_to_string(root().join("scenarios/thesis/uhi-risk-willing-preview.toml"))
            .unwrap();
    let s: toml::Value = toml::from_str(&text).unwrap();
    let look = &s["sensors"]["lookahead"];
    assert_eq!(look["enabled"].as_bool(), Some(true));
    let d = look["distance_m"].as_float().unwrap();
    assert_eq!(s["plant"]["draft_ahead_distance_m"].as_float(), Some(d));
    let c = &s["controller"];
    assert_eq!(
        c["vertical"]["pitch_controller"].as_str(),
        Some("preview_mpc")
    );
    let n = c["mpc"]["preview_horizon_steps"].as_integer().unwrap() as f64;
    let t = c["mpc"]["dt_s"].as_float().unwrap();
    let u = c["speed"]["desired_speed_mps"].as_float().unwrap();
    assert!(n * t * u >= d, "horizon {} m < look-ahead {d} m", n * t * u);
    assert_eq!(c["uhi_law"]["min_desired_altitude_m"].as_float(), Some(3.0));
}
