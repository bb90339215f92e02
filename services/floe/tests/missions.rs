//! System tests of the thesis missions (issue 6) through the real `floe run`:
//!
//! | test | scenario | what it shows |
//! |---|---|---|
//! | `perfect_state_reaches_all_13_waypoints` | `perfect-state`, 1300 s | every Table B.1 waypoint passed within R_acc by the true position, in order; no collision |
//! | `sensors_ekf_completes_with_equal_digests` | `sensors-ekf` | completes; the report states the final drift; `--in-process`, distributed and distributed with `--placement off` digests and files are equal; the distributed run's processes are placed (the loop on one CPU, the rest on another) |
//! | `uhi_general_settles_near_l_min_on_level_ice` | `uhi-general` | on level ice the radiance settles near L_min; desired altitude and ice draft are negatively correlated (Fig. 4.13) |
//! | `conservative_keeps_away_risk_willing_comes_closer` | `uhi-conservative`, `uhi-risk-willing` | the conservative run keeps a larger mean altitude (Fig. 4.19), the risk-willing run comes closer to the ice (5th percentile of altitude) and works its stern fin and propeller harder (Figs. 4.23–4.24) |
//!
//! **Why perfect-state runs 1300 s.** Table B.1's lawn-mower route from the section 3.1 start
//! (N 225, E 50) is 1640 m long (200 m, then six 30 m and six 210 m legs). Passing each
//! waypoint at the edge of its 10 m acceptance circle saves at most 20 m per waypoint, so the
//! vehicle must cover at least 1640 − 13·20 = 1380 m; at the thesis' 1.3 m/s that takes at
//! least 1062 s, more than the thesis' 1000 s (in 1000 s the thesis scenarios reach 10 of the
//! 13). The test extends the duration and nothing else.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// R_acc, Table C.2 \[m\].
const R_ACC_M: f64 = 10.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn thesis(stem: &str) -> PathBuf {
    root().join("scenarios/thesis").join(format!("{stem}.toml"))
}

struct Run {
    code: i32,
    report: Value,
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
    /// A hash of each of [`RUN_FILES`]' bytes.
    files: Vec<(&'static str, u64)>,
}

impl Run {
    fn col(&self, name: &str) -> Vec<f64> {
        let i = self
            .header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("timeseries.csv has no column {name}"));
        self.rows.iter().map(|r| r[i]).collect()
    }
}

/// The run files that depend only on the samples and not on the transport (report.json
/// holds wall times; bus.log the encoding strings, which name the type in-process and the
/// schema and version over Zenoh).
const RUN_FILES: [&str; 2] = ["timeseries.csv", "events.jsonl"];

/// `floe run SCENARIO [args]` into a scratch run directory, read back.
fn run(tag: &str, scenario: &Path, args: &[&str]) -> Run {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = std::env::temp_dir().join(format!("floe-missions-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_floe"))
        .arg("run")
        .arg(scenario)
        .args(args)
        .args(["--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("start floe");
    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json")).unwrap_or_else(|e| {
            panic!(
                "{tag}: no report.json: {e}; stderr: {}",
                String::from_utf8_lossy(&o.stderr)
            )
        }),
    )
    .expect("report.json is JSON");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    // Non-numeric cells (controller_mode, phase, mpc_status) read as NaN; the tests use
    // `phase` through `phase_is`.
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let phase_col = header
        .iter()
        .position(|h| h == "phase")
        .expect("phase column");
    let phases: Vec<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(phase_col).unwrap_or("").to_string())
        .collect();
    let files: Vec<(&str, u64)> = RUN_FILES
        .iter()
        .map(|f| {
            let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{tag}: {f}: {e}"));
            let mut h = std::collections::hash_map::DefaultHasher::new();
            std::hash::Hasher::write(&mut h, &bytes);
            (*f, std::hash::Hasher::finish(&h))
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    let mut header = header;
    let mut rows = rows;
    // Append a numeric `survey` column (1 in Survey, 0 otherwise).
    header.push("survey".into());
    for (r, p) in rows.iter_mut().zip(&phases) {
        r.push(if p == "Survey" { 1.0 } else { 0.0 });
    }
    Run {
        code: o.status.code().unwrap_or(-1),
        report,
        header,
        rows,
        files,
    }
}

/// A copy of a thesis scenario with `duration_s` replaced, in a scratch directory.
fn with_duration(stem: &str, duration_s: f64) -> PathBuf {
    let text = std::fs::read_to_string(thesis(stem)).expect("read scenario");
    let from = "duration_s = 1000.0";
    assert_eq!(text.matches(from).count(), 1, "one `{from}` in {stem}.toml");
    let dir = std::env::temp_dir().join(format!("floe-missions-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{stem}-{duration_s}.toml"));
    std::fs::write(
        &file,
        text.replace(from, &format!("duration_s = {duration_s:.1}")),
    )
    .unwrap();
    file
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    sxy / (sxx * syy).sqrt()
}

/// The waypoints of a scenario file (`waypoints_ne_m`).
fn waypoints(scenario: &Path) -> Vec<[f64; 2]> {
    let text = std::fs::read_to_string(scenario).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("waypoints_ne_m"))
        .expect("waypoints_ne_m");
    let v: Value = serde_json::from_str(line.split_once('=').unwrap().1.trim()).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn perfect_state_reaches_all_13_waypoints() {
    let scenario = with_duration("perfect-state", 1300.0);
    let wps = waypoints(&scenario);
    assert_eq!(wps.len(), 13, "Table B.1 has 13 waypoints");
    let r = run("perfect", &scenario, &["--in-process"]);
    assert_eq!(r.code, 0, "outcome {}", r.report["outcome"]);
    assert_eq!(r.report["collisions"], 0);
    let reached = r.report["mission"]["waypoints_reached"].as_array().unwrap();
    let idx: Vec<u64> = reached
        .iter()
        .map(|w| w["index"].as_u64().unwrap())
        .collect();
    assert_eq!(
        idx,
        (0..13).collect::<Vec<u64>>(),
        "waypoints reached in order"
    );
    // The true position passes within R_acc of each waypoint, in order (perfect state: the
    // controller's position is the truth, so this is the guidance switching, checked).
    let (n, e) = (r.col("north_m"), r.col("east_m"));
    let mut from = 0;
    for (k, wp) in wps.iter().enumerate() {
        let hit = (from..n.len())
            .find(|&i| ((n[i] - wp[0]).powi(2) + (e[i] - wp[1]).powi(2)).sqrt() <= R_ACC_M)
            .unwrap_or_else(|| {
                panic!(
                    "waypoint {} {wp:?} never within {R_ACC_M} m after tick {from}",
                    k + 1
                )
            });
        from = hit;
    }
    println!(
        "perfect-state: 13/13 waypoints, last at {} s",
        reached[12]["t_s"]
    );
}

#[test]
fn sensors_ekf_completes_with_equal_digests() {
    let local = run("ekf-inproc", &thesis("sensors-ekf"), &["--in-process"]);
    assert_eq!(local.code, 0, "outcome {}", local.report["outcome"]);
    assert_eq!(local.report["outcome"], "completed");
    let drift = local.report["final_drift_m"]
        .as_f64()
        .expect("final_drift_m");
    assert!(drift.is_finite() && drift > 0.0, "final drift {drift}");
    let dist = run("ekf-zenoh", &thesis("sensors-ekf"), &[]);
    assert_eq!(dist.report["transport"], "zenoh");
    assert_eq!(dist.report["digest"], local.report["digest"]);
    assert_eq!(dist.report["final_drift_m"], local.report["final_drift_m"]);
    // In-process the files are written on the writer's thread, distributed by the clock's.
    assert_eq!(dist.files, local.files, "the run files differ");
    check_placement(&dist.report);
    // Left to the scheduler, the same run.
    let free = run("ekf-free", &thesis("sensors-ekf"), &["--placement", "off"]);
    assert_eq!(free.report["placement"], Value::Null);
    assert_eq!(free.report["digest"], local.report["digest"]);
    assert_eq!(
        free.files, local.files,
        "the run files differ without placement"
    );
    println!(
        "sensors-ekf: final drift {drift:.2} m, digest {}",
        local.report["digest"]
    );
}

/// A distributed run's `placement` in report.json: on a machine with two CPUs or more the
/// loop plant → sensors → estimator → controller on one CPU, the supervisor, the recorder and
/// the clock on another, as the kernel reports each process's affinity.
fn check_placement(report: &Value) {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let p = &report["placement"];
    if cpus < 2 {
        assert_eq!(*p, Value::Null, "one CPU: nothing to place");
        return;
    }
    assert_eq!(
        p["loop"],
        serde_json::json!(["plant", "sensors", "estimator", "controller"]),
        "{p}"
    );
    let (on_loop, rest) = (p["loop_cpu"].to_string(), p["rest_cpu"].to_string());
    assert_ne!(on_loop, rest, "{p}");
    for (name, cpu) in [
        ("plant", &on_loop),
        ("sensors", &on_loop),
        ("estimator", &on_loop),
        ("controller", &on_loop),
        ("supervisor", &rest),
        ("recorder", &rest),
        ("clock", &rest),
    ] {
        assert_eq!(
            p["cpus_allowed"][name].as_str(),
            Some(cpu.as_str()),
            "{name}: {p}"
        );
    }
}

/// One uhi run shared by the tests that read it.
fn general() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| run("general", &thesis("uhi-general"), &["--in-process"]))
}

/// L_min of the general case, Table 4.1 \[W m⁻² sr⁻¹ nm⁻¹\].
const L_MIN_GENERAL: f64 = 35.0;

#[test]
fn uhi_general_settles_near_l_min_on_level_ice() {
    let r = general();
    assert_eq!(r.report["outcome"], "completed", "{}", r.report["outcome"]);
    let (ice, rad, ad, survey, t) = (
        r.col("ice_draft_m"),
        r.col("radiance"),
        r.col("desired_altitude_m"),
        r.col("survey"),
        r.col("t_s"),
    );
    // Level ice: a 20 s window (500 ticks) in Survey whose draft varies by less than 0.2 m,
    // after the first 60 s of it (the law needs time to settle: the altitude loop's time
    // constant is tens of seconds). Its last 5 s are the "settled" samples.
    let w = 500;
    let mut settled = Vec::new();
    let mut k = w;
    while k < ice.len() {
        let win = &ice[k - w..k];
        let (lo, hi) = win
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let in_survey = survey[k - w..k].iter().all(|&s| s == 1.0) && t[k - w] > 60.0;
        if in_survey && hi - lo < 0.2 {
            settled.extend_from_slice(&rad[k - 125..k]);
            k += w;
        } else {
            k += 25;
        }
    }
    assert!(
        settled.len() >= 500,
        "at least four level-ice windows in the survey (found {} samples)",
        settled.len()
    );
    settled.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = settled[settled.len() / 2];
    // The band: L_min ± 30 %. The law (eq. 3.10) moves a_d by |L − L_min|·r per step until the
    // radiance meets L_min; the UHI altitude error and the vehicle's lag keep it off by a few units.
    println!(
        "uhi-general: {} settled samples on level ice, median radiance {median:.1} (L_min {L_MIN_GENERAL})",
        settled.len()
    );
    assert!(
        (median - L_MIN_GENERAL).abs() <= 0.3 * L_MIN_GENERAL,
        "median radiance on level ice {median:.1}, outside L_min ± 30 % = [{:.1}, {:.1}]",
        0.7 * L_MIN_GENERAL,
        1.3 * L_MIN_GENERAL
    );
    // Fig. 4.13: thick ice lowers the radiance, so the law brings the vehicle closer.
    let s: Vec<usize> = (0..ice.len())
        .filter(|&i| survey[i] == 1.0 && t[i] > 60.0)
        .collect();
    let x: Vec<f64> = s.iter().map(|&i| ice[i]).collect();
    let y: Vec<f64> = s.iter().map(|&i| ad[i]).collect();
    let rho = pearson(&x, &y);
    println!("uhi-general: corr(desired altitude, ice draft) = {rho:.3}");
    assert!(
        rho < -0.3,
        "desired altitude vs ice draft correlation {rho:.3}, expected < −0.3"
    );
}

/// Standard deviation of the 1 s means of `x` over the rows `rows`: how much an actuator moves
/// at the frequencies the altitude loop works at (the raw signal carries the gyro's white noise,
/// which the thesis feeds to the controller unfiltered).
fn slow_std(x: &[f64], rows: &[usize]) -> f64 {
    let v: Vec<f64> = rows.iter().map(|&i| x[i]).collect();
    let m: Vec<f64> = v.chunks_exact(25).map(mean).collect();
    let mm = mean(&m);
    (m.iter().map(|a| (a - mm).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
}

/// Rows in Survey after the first 60 s (the start at 10 m depth under 3–5 m of ice is the same
/// transient for every UHI case).
fn survey_rows(r: &Run) -> Vec<usize> {
    let (s, t) = (r.col("survey"), r.col("t_s"));
    (0..s.len())
        .filter(|&i| s[i] == 1.0 && t[i] > 60.0)
        .collect()
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[((v.len() - 1) as f64 * p) as usize]
}

#[test]
fn conservative_keeps_away_risk_willing_comes_closer() {
    let c = run(
        "conservative",
        &thesis("uhi-conservative"),
        &["--in-process"],
    );
    let w = run(
        "risk-willing",
        &thesis("uhi-risk-willing"),
        &["--in-process"],
    );
    for r in [&c, &w] {
        assert_eq!(r.report["outcome"], "completed", "{}", r.report["outcome"]);
    }
    let stats = |r: &Run| {
        let rows = survey_rows(r);
        let alt = r.col("altitude_m");
        let a: Vec<f64> = rows.iter().map(|&i| alt[i]).collect();
        (
            mean(&a),
            percentile(a, 0.05),
            slow_std(&r.col("delta_s_rad"), &rows),
            slow_std(&r.col("shaft_rev_s"), &rows),
            slow_std(&r.col("desired_altitude_m"), &rows),
        )
    };
    let (ac, pc, sc, nc, dc) = stats(&c);
    let (aw, pw, sw, nw, dw) = stats(&w);
    println!(
        "survey after 60 s      mean altitude  p5 altitude  std of 1 s means: stern fin, shaft, a_d\n\
         conservative           {ac:9.2} m  {pc:9.2} m   {sc:.4} rad, {nc:.4} rev/s, {dc:.2} m\n\
         risk-willing           {aw:9.2} m  {pw:9.2} m   {sw:.4} rad, {nw:.4} rev/s, {dw:.2} m"
    );
    // Fig. 4.19–4.20: the conservative vehicle keeps its distance (L_min 25 is met farther
    // from the ice than L_min 50), the risk-willing one comes closer.
    assert!(
        ac > aw + 2.0,
        "conservative mean altitude {ac:.2} m vs risk-willing {aw:.2} m"
    );
    assert!(
        pw < pc,
        "risk-willing p5 altitude {pw:.2} m vs conservative {pc:.2} m"
    );
    // Fig. 4.23–4.24: the risk-willing vehicle, nearer the ice and with a four times faster
    // reaction coefficient, works its stern fin and propeller harder (the spread of their
    // 1 s means; seed 1: fin 0.0063 vs 0.0118 rad, shaft 0.127 vs 0.137 rev/s). This holds with
    // the scenarios' Beer–Lambert radiance (sunlight through ice, then water). Under eq. 3.5
    // as printed (`model = "thesis_sum"`) it does not: the sun's water term alone keeps the
    // L_min = 25 altitude far from the ice and moves it by metres with the draft, so the
    // conservative fins work harder (0.0131 vs 0.0048 rad; README, "where floe departs").
    assert!(
        sc < sw,
        "stern fin: conservative {sc:.4} rad vs risk-willing {sw:.4} rad (Fig. 4.24)"
    );
    assert!(
        nc < nw,
        "shaft speed: conservative {nc:.4} rev/s vs risk-willing {nw:.4} rev/s (Fig. 4.23)"
    );
}
