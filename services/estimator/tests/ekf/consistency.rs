//! Statistical consistency of the EKF (Bar-Shalom, Li & Kirubarajan, *Estimation with
//! Applications to Tracking and Navigation*, section 5.4): when the filter's model is the
//! truth's, the NEES `ε = eᵀ P⁻¹ e` of an n-dimensional error is χ²(n), so its average over
//! M independent runs, times M, is χ²(M n).
//!
//! The filter model is made right on purpose: the measurement errors are white with exactly
//! the σ of `R` (Table 3.1: 0.001 m, 0.062 rad, 0.003 m/s), the IMU errors are white with the
//! Table 3.1 σ (0.0012 rad/s, 0.007 m/s² at 100 Hz) and the filter's IMU noise densities are
//! `σ/√100`, the state noise `Q` is zero (there is no other process noise in the truth), and
//! the initial error is drawn from `N(0, P₀)`. The Jacobian linearisation is used: the frozen
//! one (thesis) omits the attitude → depth coupling `∂(R v)/∂Θ`, so pitch errors (which the
//! gyro noise makes) drive depth innovations it cannot explain.

use crate::common::*;
use floe_estimator::*;
use nalgebra::{DMatrix, DVector};

const MEASURED: [usize; 5] = [2, 5, 6, 7, 8];

fn consistent_config(initial_error: [f64; 9]) -> EstimatorConfig {
    let mut cfg = EstimatorConfig::thesis(0.0);
    cfg.linearisation = Linearisation::Jacobian;
    cfg.q_psd_diag = [0.0; 9];
    cfg.imu_noise = ImuNoise {
        gyro_density_radps_per_sqrt_hz: 0.0012 / 10.0,
        accel_density_mps2_per_sqrt_hz: 0.007 / 10.0,
    };
    cfg.p0_diag = P0;
    cfg.initial_error = Some(initial_error);
    cfg
}

const P0: [f64; 9] = [1.0, 1.0, 1e-2, 1e-4, 1e-4, 1e-3, 1e-4, 1e-4, 1e-4];

/// NEES of the measured states (depth, heading, u, v, w): `eᵀ P_m⁻¹ e` with `P_m` their 5×5
/// marginal covariance.
fn nees(est: &Estimator, out: &Estimate, truth: &[f64; 9]) -> f64 {
    let e = error(out, truth);
    let p = est.covariance();
    let ps = DMatrix::from_fn(5, 5, |a, b| p[(MEASURED[a], MEASURED[b])]);
    let es = DVector::from_fn(5, |a, _| e[MEASURED[a]]);
    let chol = ps.cholesky().expect("P of the measured states is SPD");
    es.dot(&chol.solve(&es))
}

/// 30 seeds × 120 s of the standard trajectory, all sensors every tick; the NEES is sampled
/// once a second after a 20 s transient. Observed: mean ANEES 4.94 (band [3.93, 6.19]),
/// 93 % of samples inside, mean NIS 0.994 / 0.998 / 3.01 (depth, heading, DVL).
#[test]
fn nees_of_measured_states_is_inside_the_95_percent_chi2_band() {
    const SEEDS: u64 = 30;
    const SECS: f64 = 120.0;
    let plan = Plan::standard();
    let ticks = (SECS / plan.tick_s).round() as u64;
    let truth = Truth::new(Traj::standard(), SECS + 1.0, plan.h_imu());
    let noise = Noise::table_3_1_white();
    // Sample the NEES once a second after a 20 s transient.
    let every = (1.0 / plan.tick_s).round() as u64;
    let first = (20.0 / plan.tick_s).round() as u64;
    let n_samples = ((ticks - first) / every) as usize;
    let mut sum = vec![0.0; n_samples];
    let mut nis_sum = [0.0; 3];
    let mut nis_n = [0usize; 3];
    for seed in 0..SEEDS {
        let mut g = Normal::new(seed, "initial_error");
        let e0: [f64; 9] = std::array::from_fn(|i| P0[i].sqrt() * g.sample());
        let cfg = consistent_config(e0);
        run(&cfg, &truth, &plan, &noise, seed, ticks, |out, est, x| {
            if out.tick >= first && (out.tick - first).is_multiple_of(every) {
                let i = ((out.tick - first) / every) as usize;
                if i < n_samples {
                    sum[i] += nees(est, out, x);
                }
            }
            if out.tick >= first {
                for u in &out.updates {
                    let k = match u.kind {
                        MeasurementKind::Depth => 0,
                        MeasurementKind::Heading => 1,
                        _ => 2,
                    };
                    nis_sum[k] += u.nis;
                    nis_n[k] += 1;
                }
            }
        });
    }
    let m = SEEDS as f64;
    let dof = 5.0 * m;
    let (lo, hi) = (chi2_quantile(dof, -Z95) / m, chi2_quantile(dof, Z95) / m);
    let anees: Vec<f64> = sum.iter().map(|s| s / m).collect();
    let mean = anees.iter().sum::<f64>() / anees.len() as f64;
    let inside = anees.iter().filter(|&&a| a >= lo && a <= hi).count() as f64 / anees.len() as f64;
    // The time average of the ANEES is itself inside the band (its spread is smaller than
    // that of one sample, so the band is conservative for it).
    assert!(
        lo <= mean && mean <= hi,
        "mean ANEES {mean} outside [{lo}, {hi}]"
    );
    // 95 % of the samples are expected inside; 100 serially correlated samples make the
    // fraction noisy, 0.85 is about 4 binomial σ below 0.95.
    assert!(
        inside >= 0.85,
        "only {inside} of the ANEES samples inside [{lo}, {hi}]"
    );
    // NIS: tens of thousands of innovations per sensor, white for an optimal filter, so the
    // mean NIS is tight around the dof. 99.9 % band (z = 3.29) of χ²(n·dof)/n.
    for (k, dof) in [(0, 1.0), (1, 1.0), (2, 3.0)] {
        let n = nis_n[k] as f64;
        let (lo, hi) = (
            chi2_quantile(n * dof, -Z999) / n,
            chi2_quantile(n * dof, Z999) / n,
        );
        let mean = nis_sum[k] / n;
        assert!(
            lo <= mean && mean <= hi,
            "sensor {k}: mean NIS {mean} outside [{lo}, {hi}]"
        );
    }
}

const Z95: f64 = 1.959_964;
const Z999: f64 = 3.290_527;
