//! 1000 s runs (the thesis mission length): 25,000 ticks × 4 IMU samples.

use crate::common::*;
use floe_estimator::*;

const SECS: f64 = 1000.0;

/// Test sensor errors (not thesis Table 3.2): white of Table 3.2's σ_G plus Gauss–Markov
/// components (τ = 300 s for the IMU, 100 s for the others), and optional constant IMU biases.
fn long_run_noise(gyro_bias: [f64; 3], accel_bias: [f64; 3]) -> Noise {
    let gm = |white: f64, gm: f64, tau: f64, bias: f64| ErrorModel {
        white_sigma: white,
        gm_sigma: gm,
        gm_tau_s: tau,
        bias,
    };
    Noise {
        gyro: std::array::from_fn(|i| gm(0.0012, 1e-4, 300.0, gyro_bias[i])),
        accel: std::array::from_fn(|i| gm(0.007, 0.005, 300.0, accel_bias[i])),
        depth: gm(0.02, 0.02, 100.0, 0.0),
        heading: gm(0.062, 0.02, 100.0, 0.0),
        dvl: [gm(0.005, 0.005, 100.0, 0.0); 3],
        fix_sigma: [1.0, 1.0, 1.0],
    }
}

struct Stats {
    max_h_err_after_100s: f64,
    final_h_err: f64,
    min_eig: f64,
    ticks: u64,
    last_t_s: f64,
    biases: Option<([f64; 3], [f64; 3])>,
}

fn horizontal(out: &Estimate, x: &[f64; 9]) -> f64 {
    (out.eta[0] - x[0]).hypot(out.eta[1] - x[1])
}

fn long_run(cfg: &EstimatorConfig, plan: &Plan, noise: &Noise, truth: &Truth) -> Stats {
    let ticks = (SECS / plan.tick_s).round() as u64;
    let mut s = Stats {
        max_h_err_after_100s: 0.0,
        final_h_err: 0.0,
        min_eig: f64::INFINITY,
        ticks: 0,
        last_t_s: 0.0,
        biases: None,
    };
    run(cfg, truth, plan, noise, 7, ticks, |out, est, x| {
        let h = horizontal(out, x);
        if out.t_s >= 100.0 {
            s.max_h_err_after_100s = s.max_h_err_after_100s.max(h);
        }
        s.final_h_err = h;
        s.ticks += 1;
        s.last_t_s = out.t_s;
        s.biases = out.gyro_bias_radps.zip(out.accel_bias_mps2);
        if out.tick % 1000 == 999 {
            let p = est.covariance();
            assert_eq!(p, p.transpose(), "tick {}: P not symmetric", out.tick);
            s.min_eig = s.min_eig.min(p.symmetric_eigen().eigenvalues.min());
        }
    });
    s
}

/// The thesis filter over the full mission length with white + Gauss–Markov sensor errors:
/// every one of the 100,000 predictions and 75,000 updates passed the filter's own Cholesky
/// check (a failure would be an error), and at every 1000th tick `P` is exactly symmetric
/// with a positive smallest eigenvalue.
#[test]
fn covariance_stays_spd_over_1000_s() {
    let plan = Plan::standard();
    let truth = Truth::new(Traj::standard(), SECS + 1.0, plan.h_imu());
    let noise = long_run_noise([0.0; 3], [0.0; 3]);
    for lin in [Linearisation::Frozen, Linearisation::Jacobian] {
        let mut cfg = EstimatorConfig::thesis(0.0);
        cfg.linearisation = lin;
        let s = long_run(&cfg, &plan, &noise, &truth);
        assert_eq!(s.ticks, 25_000);
        assert_eq!(s.last_t_s, SECS);
        assert!(
            s.min_eig > 0.0,
            "{lin:?}: smallest eigenvalue {}",
            s.min_eig
        );
    }
}

/// Aiding bounds the horizontal error (thesis Fig. 4.27), on a straight run where body-frame
/// errors accumulate (on a circle they would cancel): constant IMU biases (gyro
/// [5e-4, −5e-4, 1e-3] rad/s, accelerometer [0.01, −0.01, 0.005] m/s²), a 0.01 m/s DVL surge
/// bias and Gauss–Markov compass errors (σ 0.02 rad, τ 100 s), none of which the 9-state
/// filter models. USBL fixes σ = 1 m every 2 s.
///
/// Bound, aided: 4 m over [100 s, 1000 s]. With Q = 1e-3 m²/s on position and R = 1 m² every
/// T = 2 s the filter averages fixes with a gain K ≈ √(Q T / R) ≈ 0.045, a time constant
/// T/K ≈ 45 s; the largest unmodelled velocity error, a 3σ compass excursion
/// (0.06 rad × 1.3 m/s ≈ 0.08 m/s), then holds the estimate ≈ 3.5 m off; the fix noise adds
/// ≈ σ √(K/2) ≈ 0.15 m. Observed: 3.0 m. Unaided: more than 10 m at the end (observed 21 m),
/// and the aided biases converge: b̂_gz within 3e-4 rad/s of 1e-3 (the gyro's Gauss–Markov
/// part has σ 1e-4), b̂_ax within 5e-3 of 0.01 m/s².
#[test]
fn aided_mode_bounds_the_horizontal_error_where_unaided_drifts() {
    let plan = Plan::standard();
    let traj = Traj {
        r0: 0.0,
        ..Traj::standard()
    };
    let truth = Truth::new(traj, SECS + 1.0, plan.h_imu());
    let mut noise = long_run_noise([5e-4, -5e-4, 1e-3], [0.01, -0.01, 0.005]);
    noise.dvl[0].bias = 0.01;
    let mut unaided = EstimatorConfig::thesis(0.0);
    unaided.linearisation = Linearisation::Jacobian;
    let u = long_run(&unaided, &plan, &noise, &truth);
    let aided_plan = Plan {
        fix_every: Some(50),
        ..plan
    };
    let a = long_run(
        &EstimatorConfig::thesis_aided(0.0),
        &aided_plan,
        &noise,
        &truth,
    );
    assert!(
        a.max_h_err_after_100s < 4.0,
        "aided: {} m",
        a.max_h_err_after_100s
    );
    assert!(u.final_h_err > 10.0, "unaided: {} m", u.final_h_err);
    assert!(u.min_eig > 0.0 && a.min_eig > 0.0);
    let (bg, ba) = a.biases.expect("aided biases");
    assert!((bg[2] - 1e-3).abs() < 3e-4, "b̂_g = {bg:?}");
    assert!((ba[0] - 0.01).abs() < 5e-3, "b̂_a = {ba:?}");
}

/// The sensor errors of thesis Table 3.2 outside the IMU (read as stationary σ, τ = 1/μ =
/// 10 s) with Table 3.1's white IMU noise: DVL 0.005 m/s white + 0.3 m/s Gauss–Markov at
/// 5 Hz, compass 0.062 + 0.062 rad, pressure gauge 0.02 + 0.2 m, and USBL fixes σ = 1 m
/// every 2 s.
fn table_3_2_measurement_noise() -> (Noise, Plan) {
    let gm = |white: f64, gm: f64| ErrorModel {
        white_sigma: white,
        gm_sigma: gm,
        gm_tau_s: 10.0,
        bias: 0.0,
    };
    let noise = Noise {
        gyro: [ErrorModel::white(0.0012); 3],
        accel: [ErrorModel::white(0.007); 3],
        depth: gm(0.02, 0.2),
        heading: gm(0.062, 0.062),
        dvl: [gm(0.005, 0.3); 3],
        fix_sigma: [1.0; 3],
    };
    let plan = Plan {
        dvl_every: Some(5),
        fix_every: Some(50),
        ..Plan::standard()
    };
    (noise, plan)
}

/// Mean over the run (after 100 s) of `(e_N²/P_NN + e_E²/P_EE)/2` and the largest
/// horizontal error after 100 s.
fn horizontal_consistency(cfg: &EstimatorConfig, plan: &Plan, noise: &Noise) -> (f64, f64) {
    let truth = Truth::new(Traj::standard(), SECS + 1.0, plan.h_imu());
    let ticks = (SECS / plan.tick_s).round() as u64;
    let (mut sum, mut n, mut max_h) = (0.0, 0_u64, 0.0_f64);
    run(cfg, &truth, plan, noise, 11, ticks, |out, _, x| {
        if out.t_s >= 100.0 {
            let (en, ee) = (out.eta[0] - x[0], out.eta[1] - x[1]);
            sum += 0.5 * (en * en / out.cov_diag[0] + ee * ee / out.cov_diag[1]);
            n += 1;
            max_h = max_h.max(en.hypot(ee));
        }
    });
    (sum / n as f64, max_h)
}

/// With the coloured DVL, compass and depth errors as states (`aided.measurement_errors`,
/// 20 states) the USBL-aided filter is consistent in position and bounded; the 15-state
/// filter, which takes the same errors as white with their full stationary σ, is neither.
///
/// Bound, 20 states: 3.5 m after 100 s. The filter estimates the DVL error (σ 0.3 m/s,
/// τ 10 s: a velocity random walk of PSD q = 2σ²/τ = 0.018 (m/s)²/s on the 10 s scale) from
/// fixes of variance 1 m² every 2 s (density r = 2 m² s): the steady-state position variance
/// √2 q^{1/4} r^{3/4} = 0.87 m², σ = 0.93 m per axis; 3.5 m is 3.8σ per axis. Consistency:
/// the mean normalised horizontal error² is about 1 (χ²(2)/2); over one run of correlated
/// samples we accept [0.5, 2]. Observed: 2.1 m and 0.80. The 15-state filter leaves both
/// (observed 6.3 m and 13.9): it believes its DVL averages down like white noise and follows
/// it between fixes.
#[test]
fn coloured_measurement_errors_as_states_keep_the_aided_filter_consistent() {
    let (noise, plan) = table_3_2_measurement_noise();
    let mut white = EstimatorConfig::thesis_aided(0.0);
    // The 15-state filter: R = white + Gauss–Markov, σ = √(σ_G² + σ_M²).
    white.measurement_noise = MeasurementNoise {
        depth_sigma_m: 0.02_f64.hypot(0.2),
        heading_sigma_rad: 0.062_f64.hypot(0.062),
        dvl_sigma_mps: 0.005_f64.hypot(0.3),
    };
    let mut coloured = EstimatorConfig::thesis_aided(0.0);
    coloured.measurement_noise = MeasurementNoise {
        depth_sigma_m: 0.02,
        heading_sigma_rad: 0.062,
        dvl_sigma_mps: 0.005,
    };
    let gm = |s: f64| ColouredError {
        stationary_std: s,
        tau_s: 10.0,
    };
    coloured.aided.as_mut().unwrap().measurement_errors = Some(MeasurementErrorStates {
        dvl: gm(0.3),
        heading: gm(0.062),
        depth: gm(0.2),
    });
    let (nees_c, max_c) = horizontal_consistency(&coloured, &plan, &noise);
    let (nees_w, max_w) = horizontal_consistency(&white, &plan, &noise);
    assert!(max_c < 3.5, "20 states: max horizontal error {max_c} m");
    assert!(
        (0.5..=2.0).contains(&nees_c),
        "20 states: mean NEES/2 {nees_c}"
    );
    assert!(max_w > 3.5, "15 states: max horizontal error {max_w} m");
    assert!(nees_w > 2.0, "15 states: mean NEES/2 {nees_w}");
}
