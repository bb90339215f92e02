//! System tests of navigation on the thesis' lawn-mower mission (issue 4): each runs the real
//! `floe run --in-process` on a checked-in scenario (all five participants, 1000 s) and asserts
//! on what the run directory recorded — `report.json`, `timeseries.csv` and the samples of
//! `bus.log` (the sensor frames and the estimates with their covariance diagonal).
//!
//! The error budget all bands below derive from (thesis Table 3.2 read literally, as the thesis
//! presets do: `floe_sensors::noise` reading C, σ_M the standard deviation of the discrete
//! driving noise, τ = μ_M = 0.1 s, at each sensor's own sample interval):
//!
//! * **DVL**: Gauss–Markov σ = 0.3 · 0.1 · √tanh(0.2 / 0.2) = 0.026 m/s per body axis, τ = 0.1 s,
//!   white 0.005 m/s, at 5 Hz. The thesis filter trusts the DVL (`R` = 0.003² of Table 3.1), so
//!   its velocity error is this process and its position error the integral: per axis
//!   `Var ≈ 2σ²τT` = 2 · 6.9e-4 · 0.1 · 1000 = 0.14 m², σ_p ≈ 0.37 m at T = 1000 s.
//! * **Compass**: Gauss–Markov σ = 0.062 · 0.1 · √tanh(0.2) = 2.8 mrad, τ = 0.1 s, plus white
//!   0.062 rad at 25 Hz; its mean over the run is a fraction of a milliradian.
//! * **Gyroscope**: σ = 0.035 · 0.1 · √tanh(0.05) = 0.78 mrad/s, τ = 0.1 s, white 1.2 mrad/s
//!   at 100 Hz: integrated by the filter (roll and pitch are never measured), a random walk of
//!   a few milliradians over the run, of Fig. 4.6b's order (0.2°).
//!
//! * **USBL** (aided preset): σ = 0.1 m + 1 % of the slant range per axis, one fix every 2 s,
//!   the transceiver in the launch hole; 2.8 m at the far corner of the survey (270 m).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use floe_schemas::{decode, SensorFrame, StateEstimate};
use serde_json::Value;

const TICKS: usize = 25_001;
const DT_S: f64 = 0.04;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn thesis(name: &str) -> PathBuf {
    root().join(format!("scenarios/thesis/{name}.toml"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("navigation-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// What one run recorded.
struct Run {
    name: &'static str,
    report: Value,
    /// `timeseries.csv`, column name → one value per tick (empty cells NaN).
    columns: BTreeMap<String, Vec<f64>>,
    /// Every `estimator/estimate` sample of `bus.log`, by tick.
    estimates: Vec<StateEstimate>,
    /// Every compass sample of the `sensors/measurements` frames: (tick, ψ_m [rad]).
    compass: Vec<(usize, f64)>,
}

impl Run {
    fn col(&self, name: &str) -> &[f64] {
        self.columns
            .get(name)
            .unwrap_or_else(|| panic!("{}: timeseries.csv has no column {name}", self.name))
    }

    fn num(&self, field: &str) -> f64 {
        self.report[field]
            .as_f64()
            .unwrap_or_else(|| panic!("{}: report.json has no number {field}", self.name))
    }

    /// Horizontal estimate error `|p̂ − p|` in N, E at every tick [m].
    fn horizontal_error(&self) -> Vec<f64> {
        let (n, e) = (self.col("north_m"), self.col("east_m"));
        let (en, ee) = (self.col("est_north_m"), self.col("est_east_m"));
        (0..n.len())
            .map(|k| (en[k] - n[k]).hypot(ee[k] - e[k]))
            .collect()
    }

    /// Heading-estimate error `wrap(ψ̂ − ψ)` at every tick [rad].
    fn heading_error(&self) -> Vec<f64> {
        let (y, ey) = (self.col("yaw_rad"), self.col("est_yaw_rad"));
        (0..y.len()).map(|k| wrap(ey[k] - y[k])).collect()
    }
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    PI - (PI - a).rem_euclid(2.0 * PI)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Runs `scenario` in-process into a scratch directory and reads the run directory back.
fn run(name: &'static str, scenario: &Path) -> Run {
    let dir = scratch(name);
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .arg("run")
        .arg(scenario)
        .args(["--in-process", "--quiet", "--out"])
        .arg(&dir)
        .output()
        .expect("floe runs");
    assert!(
        out.status.success(),
        "{name}: floe run {} failed:\n{}\n{}",
        scenario.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
            .expect("report.json is JSON");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(TICKS); header.len()];
    for line in lines {
        for (c, cell) in line.split(',').enumerate() {
            cols[c].push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    let columns = header.into_iter().zip(cols).collect();
    let (estimates, compass) = read_bus_log(&dir.join("bus.log"));
    Run {
        name,
        report,
        columns,
        estimates,
        compass,
    }
}

/// `bus.log`: `FLOEBUS1`, then per sample the tick (u64 LE) and the key, encoding and payload,
/// each as a u64 LE length and bytes (README, "What a run produces").
fn read_bus_log(path: &Path) -> (Vec<StateEstimate>, Vec<(usize, f64)>) {
    let bytes = std::fs::read(path).expect("bus.log");
    assert_eq!(&bytes[..8], b"FLOEBUS1", "bus.log magic");
    let u64_at = |at: &mut usize| {
        let v = u64::from_le_bytes(bytes[*at..*at + 8].try_into().unwrap());
        *at += 8;
        v as usize
    };
    let part = |at: &mut usize| {
        let len = u64_at(at);
        let start = *at;
        *at += len;
        start..*at
    };
    let mut at = 8;
    let mut estimates = Vec::with_capacity(TICKS);
    let mut compass = Vec::new();
    while at < bytes.len() {
        let tick = u64_at(&mut at);
        let key = part(&mut at);
        let _encoding = part(&mut at);
        let payload = &bytes[part(&mut at)];
        match &bytes[key] {
            b"estimator/estimate" => {
                let e: StateEstimate = decode(payload, "StateEstimate").expect("estimate");
                assert_eq!(estimates.len(), tick, "one estimate per tick");
                estimates.push(e);
            }
            b"sensors/measurements" => {
                let f: SensorFrame = decode(payload, "SensorFrame").expect("sensor frame");
                if let Some(h) = f.heading {
                    compass.push((tick, h.value));
                }
            }
            _ => {}
        }
    }
    (estimates, compass)
}

fn unaided() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| run("sensors-ekf", &thesis("sensors-ekf")))
}

fn aided() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| run("aided-ekf", &thesis("aided-ekf")))
}

/// `sensors-ekf` with `estimator.compensate_declination = false`, written to a scratch dir.
fn uncompensated() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| {
        let text = std::fs::read_to_string(thesis("sensors-ekf")).unwrap();
        let on = "compensate_declination = true";
        assert_eq!(
            text.matches(on).count(),
            1,
            "one `{on}` in sensors-ekf.toml"
        );
        let dir = scratch("uncompensated-scenario");
        let file = dir.join("sensors-ekf-uncompensated.toml");
        std::fs::write(&file, text.replace(on, "compensate_declination = false")).unwrap();
        run("sensors-ekf-uncompensated", &file)
    })
}

/// The WMM declination of the thesis site and floe's date (section 3.2.2) [rad].
fn declination() -> f64 {
    floe_sensors::declination_rad(
        floe_sensors::THESIS_SITE_LAT_DEG,
        floe_sensors::THESIS_SITE_LON_DEG,
        floe_sensors::THESIS_DATE,
    )
    .expect("WMM covers 2020-06-01")
}

/// The unaided thesis EKF dead-reckons (thesis Fig. 4.6a, "around 10 meters" at 1000 s):
/// report.json carries the drift at the last tick, t = 1000 s, and it is the horizontal error
/// of that row of timeseries.csv.
///
/// Band for the drift at 1000 s: [0.05 m, 20 m]: not zero (nothing aids the filter) and not
/// beyond the sensors' error budget — the DVL's 0.37 m per axis of the module doc plus the
/// along-track effect of a heading error of a few milliradians over 1300 m of track (a few
/// metres). This seed gives ≈ 1.5 m, smaller than the thesis' "around 10 meters": the literal
/// reading of Table 3.2 makes the coloured errors nearly white (τ = 0.1 s), so they average
/// out (`floe_sensors::noise` discusses the readings). The largest drift of the run lies in
/// the same band.
#[test]
fn unaided_drift_at_1000_s_is_reported_and_plausible() {
    let r = unaided();
    assert_eq!(r.report["outcome"], "completed", "{}", r.report);
    assert_eq!(r.num("ticks") as usize, TICKS);
    let t = r.col("t_s");
    assert_eq!(t.len(), TICKS);
    assert!(
        (t[TICKS - 1] - 1000.0).abs() < 1e-9,
        "last row at {} s",
        t[TICKS - 1]
    );
    let final_drift = r.num("final_drift_m");
    let h = r.horizontal_error();
    // The report and the timeseries are written from the same samples: equal to print
    // precision (the CSV prints f64 in full, so to round-off of the hypot).
    assert!(
        (final_drift - h[TICKS - 1]).abs() < 1e-9,
        "report {final_drift} m, timeseries {} m",
        h[TICKS - 1]
    );
    assert!(
        (0.05..=20.0).contains(&final_drift),
        "unaided drift at 1000 s: {final_drift} m"
    );
    let max_drift = r.num("max_drift_m");
    let max_h = h.iter().cloned().fold(0.0, f64::max);
    assert!((max_drift - max_h).abs() < 1e-9, "{max_drift} vs {max_h}");
    assert!(
        (final_drift..=20.0).contains(&max_drift),
        "unaided max drift {max_drift} m"
    );
}

/// With USBL aiding (the `aided-ekf` preset) the horizontal error stays under 8 m for the
/// whole run, where the unaided filter reaches more than 10 m (previous test; 41 m on this
/// seed).
///
/// The bound: the 20-state filter estimates the DVL's Gauss–Markov error from the fixes, so
/// between fixes the position error grows like the integral of a velocity error with
/// `q = 2σ²/τ` = 0.018 (m/s)²/s, corrected by fixes of variance `σ_f²` every Δ = 2 s. The
/// steady-state position variance of that filter (integrated random walk observed in white
/// noise of density `r = σ_f² Δ`) is `√2 q^{1/4} r^{3/4}`: at the far corner (σ_f = 2.8 m)
/// 4.1 m², σ = 2.0 m per axis; near the hole less. 8 m is 4σ of the worst per-axis value
/// (2.8σ in the horizontal plane, where a 2-D error of σ = 2 m exceeds 8 m with probability
/// `e^{−8}` per independent sample, ≈ 0.02 over the ≈ 50 correlation times of a run).
/// The RMS over the run cannot exceed the far corner's √2 · 2.0 = 2.8 m: < 3 m.
/// Observed on seeds 1–4: 5.2, 5.4, 5.6, 4.5 m; RMS 1.5 m.
#[test]
fn aided_drift_stays_bounded_over_the_whole_run() {
    let r = aided();
    assert_eq!(r.report["outcome"], "completed", "{}", r.report);
    let max_drift = r.num("max_drift_m");
    let h = r.horizontal_error();
    let max_h = h.iter().cloned().fold(0.0, f64::max);
    assert!((max_drift - max_h).abs() < 1e-9, "{max_drift} vs {max_h}");
    assert!(max_drift < 8.0, "aided max drift {max_drift} m");
    let rms = (h.iter().map(|x| x * x).sum::<f64>() / h.len() as f64).sqrt();
    assert!(rms < 3.0, "aided RMS horizontal error {rms} m");
}

/// The filter's position covariance is honest about that error: with the sensors' coloured
/// errors as states, the normalised horizontal error `(e_N²/P_NN + e_E²/P_EE)/2` averages to
/// about 1 (χ²(2)/2 has mean 1). The average over a run of strongly correlated samples is
/// not tight: [0.3, 3] (observed 0.92). Treating the DVL error as white instead (the former
/// 15-state preset with `R` = 0.003²) averaged 272: that filter's covariance claimed
/// half a metre while its error was up to 22 m.
#[test]
fn aided_position_covariance_matches_its_error() {
    let r = aided();
    let (n, e) = (r.col("north_m"), r.col("east_m"));
    let (en, ee) = (r.col("est_north_m"), r.col("est_east_m"));
    let mut sum = 0.0;
    for (k, est) in r.estimates.iter().enumerate() {
        let pn = est.cov_diag[0];
        let pe = est.cov_diag[1];
        sum += 0.5 * ((en[k] - n[k]).powi(2) / pn + (ee[k] - e[k]).powi(2) / pe);
    }
    let avg = sum / r.estimates.len() as f64;
    assert!(
        (0.3..=3.0).contains(&avg),
        "mean normalised horizontal error² {avg}"
    );
}

/// The compass measures `ψ_m = ψ − D` (Fig. 4.2's constant offset); compensated by the WMM
/// declination `D` it has zero mean, and so has the EKF's heading error. Tolerance 1.5°: far
/// above the standard deviation of the mean of the compass error over 1000 s (white 0.062 rad
/// over 25,000 samples and a 2.8 mrad, τ = 0.1 s Gauss–Markov part: hundredths of a degree,
/// module doc) and far below the 10° declination it must remove; the filter's heading follows
/// the compass, its gyro-driven part averages out over the same time.
#[test]
fn compensated_heading_error_has_zero_mean() {
    let d = declination();
    // The WMM2020 value at UNIS, Svalbard, June 2020: about 10° east.
    assert!(
        (9.0..=11.0).contains(&d.to_degrees()),
        "declination {}°",
        d.to_degrees()
    );
    let r = unaided();
    let yaw = r.col("yaw_rad");
    let compass: Vec<f64> = r
        .compass
        .iter()
        .map(|&(k, psi_m)| wrap(psi_m + d - yaw[k]))
        .collect();
    assert_eq!(compass.len(), TICKS, "a compass sample every tick (25 Hz)");
    let tol = 1.5_f64.to_radians();
    let m = mean(&compass);
    assert!(
        m.abs() < tol,
        "compensated compass error mean {}°",
        m.to_degrees()
    );
    let m = mean(&r.heading_error());
    assert!(
        m.abs() < tol,
        "heading-estimate error mean {}°",
        m.to_degrees()
    );
}

/// With `estimator.compensate_declination = false` the filter takes `ψ_m` for `ψ`: its
/// heading estimate is biased by `−D` (≈ −10°), constantly. Whole run: mean error within
/// 1.5° of `−D` (as above). Constancy: the compass' own noise is the same in both runs (same
/// seed, streams independent of the truth) and the heading update is linear in the
/// measurement, so a constant offset of the compass moves the heading estimate by that
/// constant; only the attitude-dependent couplings of the Jacobian, evaluated on two
/// trajectories 10° apart, differ. In every 100 s window the mean difference of the two runs'
/// heading errors is `−D` within 0.1° (observed: 0.013° in the first window, which holds the
/// initial convergence from the true heading, 0.001° in the others).
#[test]
fn uncompensated_heading_estimate_is_biased_by_the_declination() {
    let d = declination();
    let u = uncompensated();
    assert_eq!(u.report["outcome"], "completed", "{}", u.report);
    let eu = u.heading_error();
    let m = mean(&eu);
    assert!(
        (m + d).abs() < 1.5_f64.to_radians(),
        "mean heading-estimate error {}°, declination {}°",
        m.to_degrees(),
        d.to_degrees()
    );
    let ec = unaided().heading_error();
    let window = (100.0 / DT_S) as usize;
    for (w, (a, b)) in eu.chunks(window).zip(ec.chunks(window)).enumerate() {
        let diff: Vec<f64> = a.iter().zip(b).map(|(x, y)| wrap(x - y)).collect();
        let md = mean(&diff);
        assert!(
            (md + d).abs() < 0.1_f64.to_radians(),
            "window {w} ({} s…): bias {}°, declination {}°",
            w * 100,
            md.to_degrees(),
            d.to_degrees()
        );
    }
}

/// Every estimate of every run carries a covariance diagonal of the filter's size (9 states
/// unaided, 20 aided: the 9, the gyro and accelerometer biases, the DVL, compass and depth
/// errors) whose every entry is finite and positive from the first tick to the last.
#[test]
fn covariance_diagonal_stays_positive() {
    for (r, n) in [(unaided(), 9), (uncompensated(), 9), (aided(), 20)] {
        assert_eq!(r.estimates.len(), TICKS, "{}", r.name);
        for (k, e) in r.estimates.iter().enumerate() {
            assert!(
                !e.perfect_state,
                "{}: tick {k} is not an EKF estimate",
                r.name
            );
            assert_eq!(e.cov_diag.len(), n, "{}: tick {k}", r.name);
            if let Some(i) = e.cov_diag.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                panic!("{}: tick {k}: P[{i}][{i}] = {}", r.name, e.cov_diag[i]);
            }
        }
    }
}
