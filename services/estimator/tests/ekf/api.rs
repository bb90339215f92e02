//! The step contract: errors name the tick, fixes are ignored (and counted) in thesis mode,
//! the standalone predict/update calls agree with `step`, and the initial-error option.

use crate::common::*;
use floe_estimator::ekf::{Filter, Model};
use floe_estimator::*;
use nalgebra::{SMatrix, SVector};

fn initial() -> InitialEstimate {
    Traj::standard().initial()
}

fn imu(t_s: f64) -> ImuSample {
    ImuSample {
        t_s,
        gyro_radps: [0.0, 0.0, 0.02],
        accel_mps2: [0.0; 3],
    }
}

#[test]
fn non_finite_inputs_are_errors_naming_the_tick() {
    let mut est = Estimator::new(&EstimatorConfig::thesis(0.0), initial()).unwrap();
    let mut bad = imu(0.01);
    bad.gyro_radps[1] = f64::NAN;
    let err = est
        .step(
            7,
            &EstimatorInputs {
                imu: vec![bad],
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, EstimatorError::NonFinite { tick: 7, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("tick 7"));
    let err = est
        .step(
            8,
            &EstimatorInputs {
                dvl: Some(Timed {
                    t_s: 0.01,
                    value: [1.0, f64::INFINITY, 0.0],
                }),
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, EstimatorError::NonFinite { tick: 8, .. }),
        "{err}"
    );
}

/// A state that overflows (an absurd accelerometer reading integrated for ~100 steps) is
/// caught as a non-finite error at the tick where it happens, not propagated.
#[test]
fn a_diverging_state_is_a_typed_error() {
    let mut est = Estimator::new(&EstimatorConfig::thesis(0.0), initial()).unwrap();
    let mut s = imu(0.01);
    s.accel_mps2 = [f64::MAX, 0.0, 0.0];
    let mut tick = 0;
    let err = loop {
        tick += 1;
        s.t_s = tick as f64 * 0.01;
        if let Err(e) = est.step(
            tick,
            &EstimatorInputs {
                imu: vec![s],
                ..Default::default()
            },
        ) {
            break e;
        }
        assert!(tick < 1000, "no error after {tick} ticks");
    };
    assert!(
        matches!(err, EstimatorError::NonFinite { tick: t, .. } if t == tick),
        "{err}"
    );
}

#[test]
fn samples_out_of_time_order_are_errors() {
    let mut est = Estimator::new(&EstimatorConfig::thesis(0.0), initial()).unwrap();
    est.step(
        0,
        &EstimatorInputs {
            imu: vec![imu(0.01), imu(0.02)],
            ..Default::default()
        },
    )
    .unwrap();
    let err = est
        .step(
            1,
            &EstimatorInputs {
                depth: Some(Timed {
                    t_s: 0.015,
                    value: 15.0,
                }),
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            EstimatorError::OutOfOrder {
                tick: 1,
                what: "depth",
                ..
            }
        ),
        "{err}"
    );
    let err = est
        .step(
            2,
            &EstimatorInputs {
                imu: vec![imu(0.04), imu(0.03)],
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, EstimatorError::InvalidInput { tick: 2, .. }),
        "{err}"
    );
}

#[test]
fn thesis_mode_ignores_position_fixes_and_counts_them() {
    let fix = PositionFix {
        t_s: 0.01,
        ned_m: [230.0, 50.0, 15.0],
        sigma_m: [1.0; 3],
    };
    let inputs = EstimatorInputs {
        imu: vec![imu(0.01)],
        position_fix: Some(fix),
        ..Default::default()
    };
    let mut est = Estimator::new(&EstimatorConfig::thesis(0.0), initial()).unwrap();
    let out = est.step(0, &inputs).unwrap();
    assert_eq!(out.ignored_position_fixes, 1);
    assert!(out.updates.is_empty());
    assert_eq!(out.cov_diag.len(), 9);
    assert!(out.gyro_bias_radps.is_none());
    let mut aided = Estimator::new(&EstimatorConfig::thesis_aided(0.0), initial()).unwrap();
    let out = aided.step(0, &inputs).unwrap();
    assert_eq!(out.ignored_position_fixes, 0);
    assert_eq!(out.updates.len(), 1);
    assert_eq!(out.updates[0].kind, MeasurementKind::PositionFix);
    assert_eq!(out.updates[0].dof, 3);
    assert_eq!(out.cov_diag.len(), 15);
    assert!(out.gyro_bias_radps.is_some() && out.accel_bias_mps2.is_some());
    let bad = PositionFix {
        sigma_m: [1.0, 0.0, 1.0],
        ..fix
    };
    let err = aided
        .step(
            1,
            &EstimatorInputs {
                position_fix: Some(bad),
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, EstimatorError::InvalidInput { tick: 1, .. }),
        "{err}"
    );
}

/// `predict` + `update_*` called one by one give bit-identical results to `step` when the
/// measurements coincide with IMU samples (the interpolation then never needs the next
/// sample).
#[test]
fn standalone_calls_equal_step() {
    let cfg = EstimatorConfig::thesis(0.0);
    let mut a = Estimator::new(&cfg, initial()).unwrap();
    let mut b = Estimator::new(&cfg, initial()).unwrap();
    for k in 0..50_u64 {
        let samples: Vec<_> = (1..=4).map(|j| imu((4 * k + j) as f64 * 0.01)).collect();
        let t = samples[3].t_s;
        let depth = Timed {
            t_s: t,
            value: 15.0 + 0.001 * k as f64,
        };
        let heading = Timed { t_s: t, value: 1.5 };
        let dvl = Timed {
            t_s: t,
            value: [1.3, 0.0, 0.01],
        };
        let out = a
            .step(
                k,
                &EstimatorInputs {
                    imu: samples.clone(),
                    depth: Some(depth),
                    heading: Some(heading),
                    dvl: Some(dvl),
                    position_fix: None,
                },
            )
            .unwrap();
        for s in &samples {
            b.predict(k, s).unwrap();
        }
        let r1 = b.update_depth(k, &depth).unwrap();
        let r2 = b.update_heading(k, &heading).unwrap();
        let r3 = b.update_dvl(k, &dvl).unwrap();
        assert_eq!(out.updates, vec![r1, r2, r3]);
        assert_eq!(a.state(), b.state());
        assert_eq!(a.covariance(), b.covariance());
    }
    assert_eq!(a.current(49), b.current(49));
}

/// The option `initial_error` is added to the given initial state.
#[test]
fn initial_error_is_added_to_the_initial_state() {
    let mut cfg = EstimatorConfig::thesis(0.0);
    let e = [-225.0, -50.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0];
    cfg.initial_error = Some(e);
    let est = Estimator::new(&cfg, initial()).unwrap();
    let x = est.state();
    let i = initial();
    assert_eq!(x[0], 0.0);
    assert_eq!(x[1], 0.0);
    assert!((x[5] - (i.eta[5] + 0.1)).abs() < 1e-15);
    assert_eq!(est.time_s(), 0.0);
    assert_eq!(est.covariance(), nalgebra::DMatrix::identity(9, 9));
}

/// A covariance that is not positive definite is refused with the stage and tick; a pitch
/// at the singularity of T(Θ) likewise.
#[test]
fn non_spd_covariance_and_pitch_singularity_are_typed_errors() {
    let model = Model {
        accel: AccelModel::BodyLinear,
        linearisation: Linearisation::Frozen,
        g: 9.81,
        q_nav: [1e-3; 9],
        q_gyro: 0.0,
        q_accel: 0.0,
        bias: None,
        errors: None,
    };
    let mut p = SMatrix::<f64, 9, 9>::identity();
    p[(4, 4)] = -1e-3;
    let err = Filter::<9>::new(SVector::zeros(), p, 0.0, model).unwrap_err();
    assert!(
        matches!(
            err,
            EstimatorError::NotPositiveDefinite {
                tick: 0,
                stage: Stage::Initialisation,
                ..
            }
        ),
        "{err}"
    );
    assert!(!ekf::is_spd(&p));
    assert!(ekf::is_spd(&SMatrix::<f64, 9, 9>::identity()));
    let mut i = initial();
    i.eta[4] = 89.5_f64.to_radians();
    let err = Estimator::new(&EstimatorConfig::thesis(0.0), i).unwrap_err();
    assert!(
        matches!(err, EstimatorError::PitchSingularity { tick: 0, .. }),
        "{err}"
    );
}

/// The benchmark entry point runs and is deterministic.
#[test]
fn bench_entry_point_is_deterministic() {
    let cfg = EstimatorConfig::thesis(0.0);
    let a = bench_predict_update(&cfg, 1000).unwrap();
    let b = bench_predict_update(&cfg, 1000).unwrap();
    assert!(a.is_finite());
    assert_eq!(a.to_bits(), b.to_bits());
}
