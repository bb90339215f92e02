//! System tests of the open-loop manoeuvres (`scenarios/manoeuvres/`): each runs the real
//! `floe run --in-process` on a checked-in file — all five participants, the controller replaced
//! by the `[manoeuvre]` schedule — and compares the figures of its `report.json` with the plant
//! crate's own values for the plant configuration in that file: the vertical-plane equilibrium
//! of eq. 2.32 (solved here, as in `services/plant/tests/physics.rs`), the plant's open-loop
//! turning circle (`floe_plant::manoeuvre::turning_circle`) and the trim shaft speed.
//! Also: the files equal their presets, and a bad `[manoeuvre]` is an error naming its field.

use std::path::{Path, PathBuf};
use std::process::Command;

use floe_plant::manoeuvre::{steady_shaft_speed_rev_s, turning_circle};
use floe_plant::vehicle::VehicleModel;
use floe_plant::PlantConfig;
use serde_json::Value;

const MANOEUVRES: [&str; 3] = ["straight-run", "turning-circle", "stern-step"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn file(name: &str) -> PathBuf {
    root().join(format!("scenarios/manoeuvres/{name}.toml"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("manoeuvres-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn floe(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .args(args)
        .output()
        .expect("floe runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs a manoeuvre file in-process; returns its report and stdout. The run must complete:
/// the supervisor neither aborts nor ends it early.
fn run(name: &str) -> (Value, String) {
    let out = scratch(&format!("run-{name}"));
    let f = file(name);
    let (code, stdout, stderr) = floe(&[
        "run",
        f.to_str().unwrap(),
        "--in-process",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{name}: {stdout}\n{stderr}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["outcome"], "completed", "{name}");
    assert_eq!(report["abort_reason"], "None", "{name}");
    let duration = report["sim_time_s"].as_f64().unwrap();
    let survey = report["mission"]["phase_times"]["survey_s"]
        .as_f64()
        .unwrap();
    // Survey from tick 1 to the end: only tick 0 is Descent (one Δt = 0.04 s).
    assert!(
        (survey - duration).abs() < 0.05,
        "{name}: survey {survey} s of {duration} s"
    );
    (report, stdout)
}

/// The plant configuration of a scenario file (its `[plant]` section).
fn plant_of(name: &str) -> PlantConfig {
    let text = std::fs::read_to_string(file(name)).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    doc["plant"].clone().try_into().unwrap()
}

fn window<'a>(report: &'a Value, name: &str) -> &'a Value {
    let w = &report["manoeuvre"]["windows"][name];
    assert!(
        w.is_object() && w.get("error").is_none(),
        "window {name}: {w}"
    );
    w
}

fn num(w: &Value, key: &str) -> f64 {
    w[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {w}"))
}

/// Steady vertical-plane flight (q = 0, ν̇ = 0, v = p = r = 0) of eq. 2.32 at shaft speed n and
/// stern fins δ_s, as derived in `services/plant/tests/physics.rs`:
/// ```text
/// X: K_T ρ D⁴ n² − D₁₁ u² + (B − W) sin θ = 0
/// Z: −D₃₃ |w| w − k (u² δ_s + u w) + (W − B) cos θ = 0
/// M: (A₃₃ − A₁₁) u w + k x_fin (u² δ_s + u w) − D₅₃ |w| w − z_g W sin θ = 0
/// ```
/// with k = ½ρ c_L S. Returns (u, w, θ) by Newton's method (finite-difference Jacobian).
fn vertical_equilibrium(cfg: &PlantConfig, n: f64, ds: f64) -> [f64; 3] {
    let model = VehicleModel::new(&cfg.vehicle).unwrap();
    let v = &cfg.vehicle;
    let (k, xf) = (model.fin_coeff, v.fins.x_fin_m);
    let munk = v.m_a[2][2] - v.m_a[0][0];
    let (w_n, b_n) = (v.weight_n, v.buoyancy_n);
    let zgw = v.r_g_m[2] * w_n;
    let f = |x: [f64; 3]| -> [f64; 3] {
        let [u, w, th] = x;
        let lift = u * u * ds + u * w;
        [
            model.thrust_coeff * n * n - v.damping.d11 * u * u + (b_n - w_n) * th.sin(),
            -v.damping.d33 * w.abs() * w - k * lift + (w_n - b_n) * th.cos(),
            munk * u * w + k * xf * lift - v.damping.d53 * w.abs() * w - zgw * th.sin(),
        ]
    };
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let mut x = [0.75, -0.07, -0.25];
    for _ in 0..50 {
        let fx = f(x);
        let mut jac = [[0.0; 3]; 3];
        for j in 0..3 {
            let mut xp = x;
            xp[j] += 1e-7;
            let fp = f(xp);
            for i in 0..3 {
                jac[i][j] = (fp[i] - fx[i]) / 1e-7;
            }
        }
        // Cramer's rule for J dx = −f.
        let d = det(jac);
        for j in 0..3 {
            let mut m = jac;
            for i in 0..3 {
                m[i][j] = -fx[i];
            }
            x[j] += det(m) / d;
        }
    }
    assert!(f(x).iter().all(|r| r.abs() < 1e-10), "equilibrium solved");
    x
}

/// Compares a measured window with the vertical-plane equilibrium at (n, δ_s). Tolerances as in
/// the plant's test: the thesis model keeps a pitch limit cycle of ±0.3° (period ≈ 7 s) around
/// the equilibrium, so the window means (100-200 s, many cycles) match within 2 mrad in pitch
/// and 1 % in surge and depth rate (Ḋ = −u sin θ + w cos θ). K_Q = 0 keeps the motion in the
/// vertical plane: the heading does not change at all.
fn assert_equilibrium(label: &str, w: &Value, cfg: &PlantConfig, n: f64, ds: f64) -> f64 {
    let [u, wz, th] = vertical_equilibrium(cfg, n, ds);
    let d_rate = -u * th.sin() + wz * th.cos();
    let (pitch, surge, depth_rate, speed) = (
        num(w, "pitch_rad"),
        num(w, "surge_mps"),
        num(w, "depth_rate_mps"),
        num(w, "speed_mps"),
    );
    println!(
        "{label}: equilibrium pitch {:.3}°, u {u:.4} m/s, depth rate {d_rate:.4} m/s; \
         measured pitch {:.3}°, u {surge:.4} m/s, U {speed:.4} m/s, depth rate {depth_rate:.4} m/s",
        th.to_degrees(),
        pitch.to_degrees()
    );
    assert!((pitch - th).abs() < 2e-3, "{label}: pitch {pitch} vs {th}");
    assert!(
        (surge / u - 1.0).abs() < 0.01,
        "{label}: surge {surge} vs {u}"
    );
    let speed_eq = (u * u + wz * wz).sqrt();
    assert!((speed / speed_eq - 1.0).abs() < 0.01, "{label}: U {speed}");
    assert!(
        (depth_rate / d_rate - 1.0).abs() < 0.01,
        "{label}: depth rate {depth_rate} vs {d_rate}"
    );
    assert_eq!(num(w, "yaw_rate_rad_s"), 0.0, "{label}: no turn");
    assert!(w["turning_diameter_fit_m"].is_null(), "{label}");
    th
}

/// The trim shaft speed (eq. 2.33 against D₁₁|u|u: n = 1.3 √(1.62 / 0.97894) = 1.6723 rev/s)
/// is reported, resolved in the schedule, and applied through the window.
fn assert_trim(report: &Value, w: &Value, cfg: &PlantConfig) -> f64 {
    let n = steady_shaft_speed_rev_s(&cfg.vehicle, 1.3);
    assert!((n - 1.6723).abs() < 1e-4);
    let trim = report["manoeuvre"]["trim_shaft_rev_s"].as_f64().unwrap();
    assert!((trim - n).abs() < 1e-12, "trim {trim} vs {n}");
    // The applied shaft speed is the command through the plant's actuator model: at steady
    // state equal to it up to the rounding of the window mean (5000 samples).
    let applied = num(w, "applied_shaft_rev_s");
    assert!((applied - n).abs() < 1e-9, "applied {applied}");
    n
}

/// Straight run at the trim shaft speed with level fins (K_Q = 0): the thesis model does not
/// hold 1.3 m/s level — the Munk moment (A₃₃ − A₁₁)uw beats the fins' restoring moment and the
/// vehicle settles nose-down (≈ −14.7°), slowed to ≈ 0.77 m/s, diving ≈ 0.13 m/s — exactly the
/// vertical-plane equilibrium of eq. 2.32.
#[test]
fn straight_run_settles_at_the_vertical_plane_equilibrium() {
    let (report, stdout) = run("straight-run");
    let cfg = plant_of("straight-run");
    assert_eq!(cfg.vehicle.propeller.k_q, 0.0);
    let w = window(&report, "steady");
    let n = assert_trim(&report, w, &cfg);
    assert_eq!(num(w, "applied_delta_s_deg"), 0.0);
    assert_eq!(num(w, "applied_delta_r_deg"), 0.0);
    let th = assert_equilibrium("straight run", w, &cfg, n, 0.0);
    assert!(th < -10f64.to_radians(), "nose-down: {th}");
    assert!(
        stdout.lines().any(|l| l.starts_with("manoeuvre steady")),
        "{stdout}"
    );
}

/// Turning circle, 15° rudder at the trim shaft speed, thesis plant as printed (K_Q ≠ 0).
/// The bus run must reproduce the plant crate's own open-loop turning circle for the same
/// configuration and window: the command is constant from tick 0, so the one-tick delay of the
/// command edge changes nothing, and the start pose (position, heading, depth in open water)
/// does not enter the dynamics; 1e-6 relative leaves room only for floating-point reordering.
/// Independently: the circle fit and 2U_h/|ψ̇| agree within 0.5 % with a fit residual below
/// 1 cm, the yaw rate varies < 1 % (steady), and the vehicle turns to port (ψ̇ < 0 for δ_r > 0).
/// The plant test prints 14.69 m and −0.0963 rad/s; within 1 %.
#[test]
fn turning_circle_matches_the_plants_own() {
    let (report, stdout) = run("turning-circle");
    let cfg = plant_of("turning-circle");
    assert_eq!(
        cfg,
        PlantConfig::remus100_thesis(),
        "thesis plant as printed"
    );
    let w = window(&report, "steady");
    let n = assert_trim(&report, w, &cfg);
    assert!((num(w, "applied_delta_r_deg") - 15.0).abs() < 1e-9);
    let [t0, t1] = [
        w["window_s"][0].as_f64().unwrap(),
        w["window_s"][1].as_f64().unwrap(),
    ];
    let reference = turning_circle(&cfg, 15f64.to_radians(), n, t0, t1 - t0).unwrap();
    let (fit, rate, r) = (
        num(w, "turning_diameter_fit_m"),
        num(w, "turning_diameter_rate_m"),
        num(w, "yaw_rate_rad_s"),
    );
    let fit_ref = reference.turning_diameter_fit_m.unwrap();
    println!(
        "turning circle: bus run diameter {fit:.4} m (fit) / {rate:.4} m (2U/ψ̇), yaw rate {r:.5} rad/s, \
         pitch {:.2}°, depth rate {:.4} m/s; plant {fit_ref:.4} m, {:.5} rad/s",
        num(w, "pitch_deg"),
        num(w, "depth_rate_mps"),
        reference.yaw_rate_rad_s
    );
    assert!((fit / fit_ref - 1.0).abs() < 1e-6, "{fit} vs {fit_ref}");
    assert!((r / reference.yaw_rate_rad_s - 1.0).abs() < 1e-6);
    assert!((num(w, "pitch_rad") - reference.pitch_rad).abs() < 1e-6);
    assert!((num(w, "depth_rate_mps") / reference.depth_rate_mps - 1.0).abs() < 1e-6);
    assert!((num(w, "speed_mps") / reference.speed_mps - 1.0).abs() < 1e-6);
    assert!((fit / rate - 1.0).abs() < 0.005);
    assert!(num(w, "circle_fit_rms_m") < 0.01);
    assert!(num(w, "yaw_rate_rel_variation") < 0.01);
    assert!(r < 0.0, "turns to port");
    assert!((fit / 14.69 - 1.0).abs() < 0.01 && (r / -0.0963 - 1.0).abs() < 0.01);
    assert!(stdout.contains("turning diameter"), "{stdout}");
}

/// Stern-fin step: level fins for 200 s, then δ_s = 5° (K_Q = 0). Before the step the vehicle
/// is at the δ_s = 0 equilibrium, after it at the δ_s = 5° one (≈ −16.4°, ≈ 0.125 m/s): a
/// positive stern fin pitches the nose further down (M_s = k x_fin u² δ_s < 0) and the vehicle
/// still dives. The step is applied 100 s before the second window: the slowest mode (surge,
/// τ = M₁₁ / (2 D₁₁ u) ≈ 31.4 / (2 · 1.62 · 0.69) ≈ 14 s) has decayed by e⁻⁷.
#[test]
fn stern_step_moves_between_the_two_equilibria() {
    let (report, stdout) = run("stern-step");
    let cfg = plant_of("stern-step");
    let before = window(&report, "before");
    let after = window(&report, "after");
    let n = assert_trim(&report, after, &cfg);
    assert_eq!(num(before, "applied_delta_s_deg"), 0.0);
    assert!((num(after, "applied_delta_s_deg") - 5.0).abs() < 1e-9);
    let th0 = assert_equilibrium("stern 0°", before, &cfg, n, 0.0);
    let th5 = assert_equilibrium("stern 5°", after, &cfg, n, 5f64.to_radians());
    assert!(th5 < th0 && num(after, "pitch_rad") < num(before, "pitch_rad"));
    assert!(num(after, "depth_rate_mps") > 0.0);
    assert!(
        (num(after, "pitch_deg") - -16.38).abs() < 0.12
            && (num(after, "depth_rate_mps") / 0.1254 - 1.0).abs() < 0.01,
        "the plant test's figures"
    );
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.starts_with("manoeuvre "))
            .count(),
        2,
        "{stdout}"
    );
}

/// `floe scenario write` regenerates exactly the checked-in manoeuvre files, and only those.
#[test]
fn scenario_files_equal_their_presets() {
    let dir = scratch("write");
    let (thesis, manoeuvres) = (dir.join("thesis"), dir.join("manoeuvres"));
    let (code, stdout, stderr) = floe(&[
        "scenario",
        "write",
        thesis.to_str().unwrap(),
        "--manoeuvres",
        manoeuvres.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let mut expected: Vec<String> = MANOEUVRES.iter().map(|n| format!("{n}.toml")).collect();
    expected.sort();
    assert_eq!(names(&manoeuvres), expected);
    assert_eq!(
        names(&root().join("scenarios/manoeuvres")),
        expected,
        "scenarios/manoeuvres/ holds exactly the presets"
    );
    for n in MANOEUVRES {
        let written = std::fs::read_to_string(manoeuvres.join(format!("{n}.toml"))).unwrap();
        let checked_in = std::fs::read_to_string(file(n)).unwrap();
        assert!(
            written == checked_in,
            "scenarios/manoeuvres/{n}.toml differs from its preset: run `floe scenario write`"
        );
    }
}

/// A bad `[manoeuvre]` is rejected with the field and the reason.
#[test]
fn bad_manoeuvre_sections_name_the_field() {
    let text = std::fs::read_to_string(file("turning-circle")).unwrap();
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "delta_r_deg = 15.0",
            "delta_r_deg = 45.0",
            "manoeuvre.schedule[0].delta_r_deg",
            "fin_max_rad",
        ),
        (
            "shaft_rev_s = \"trim\"",
            "shaft_rev_s = \"fast\"",
            "manoeuvre.schedule",
            "\"trim\"",
        ),
        (
            "to_s = 300.0",
            "to_s = 301.0",
            "manoeuvre.windows[0].to_s",
            "duration",
        ),
        (
            "from_s = 0.0\nshaft",
            "from_s = 1.0\nshaft",
            "manoeuvre.schedule[0].from_s",
            "must start at 0 s",
        ),
    ];
    for (i, (from, to, field, reason)) in cases.iter().enumerate() {
        assert_eq!(text.matches(from).count(), 1, "{from}");
        let path = dir.join(format!("bad-{i}.toml"));
        std::fs::write(&path, text.replace(from, to)).unwrap();
        let (code, stdout, _) = floe(&["scenario", "check", path.to_str().unwrap()]);
        assert_eq!(code, 1, "{to}: {stdout}");
        assert!(
            stdout.contains(field) && stdout.contains(reason),
            "{to}: {stdout}"
        );
    }
}
