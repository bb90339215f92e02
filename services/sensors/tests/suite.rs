//! Service-level tests of the sensor suite: timed truth in, captured samples compared.

mod common;

use common::Truth;
use floe_sensors::{
    accel_truth, declination_rad, wrap_pi, AccelOutput, DvlTrack, FaultConfig, FaultKind,
    NoiseParams, SensorError, SensorOutputs, SensorSuite, SensorsConfig, THESIS_DATE,
    THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG,
};

fn run(c: &SensorsConfig, seed: u64, decl: f64, truth: &Truth, ticks: u64) -> Vec<SensorOutputs> {
    let mut s = SensorSuite::new(c, seed, decl).unwrap();
    (0..ticks)
        .map(|k| s.step(k, &truth.inputs(k)).unwrap())
        .collect()
}

/// A config with every error set to zero (truth comes out unchanged) and every sensor on.
fn noiseless_all_on() -> SensorsConfig {
    let mut c = SensorsConfig::thesis();
    c.usbl.enabled = true;
    c.lookahead.enabled = true;
    c.usbl.white_std_per_range = 0.0;
    for p in [
        &mut c.imu.gyro,
        &mut c.imu.accel,
        &mut c.pressure.noise,
        &mut c.compass.noise,
        &mut c.dvl.noise,
        &mut c.uhi.altitude_noise,
        &mut c.gps.noise,
        &mut c.usbl.noise,
        &mut c.lookahead.noise,
    ] {
        *p = NoiseParams::ZERO;
    }
    c
}

#[test]
fn same_seed_same_bytes_other_seed_other_noise() {
    let c = SensorsConfig::thesis();
    let truth = Truth::still();
    let a = run(&c, 7, 0.1, &truth, 500);
    let b = run(&c, 7, 0.1, &truth, 500);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    let other = run(&c, 8, 0.1, &truth, 500);
    assert_ne!(a[10].depth, other[10].depth);
    assert_ne!(a[10].imu, other[10].imu);
}

/// Each noise channel owns a stream seeded from (seed, channel name), so switching sensors on
/// or off must leave every other sensor's samples bit-identical.
#[test]
fn adding_a_sensor_does_not_change_another_sensors_noise() {
    let mut few = SensorsConfig::thesis();
    few.dvl.enabled = false;
    few.gps.enabled = false;
    let mut many = SensorsConfig::thesis();
    many.usbl.enabled = true;
    many.lookahead.enabled = true;
    let truth = Truth::still();
    let a = run(&few, 42, 0.1, &truth, 1000);
    let b = run(&many, 42, 0.1, &truth, 1000);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.imu, y.imu);
        assert_eq!(x.depth, y.depth);
        assert_eq!(x.heading, y.heading);
        assert_eq!(x.uhi, y.uhi);
        assert!(x.dvl.is_none() && x.usbl.is_none() && x.lookahead.is_none());
    }
    assert!(b
        .iter()
        .any(|o| o.dvl.is_some() && o.usbl.is_some() && o.lookahead.is_some()));
}

/// Rates: over 100 ticks from tick 0 the IMU gives 4 samples per tick at the sub-step times,
/// pressure/compass/UHI every tick, DVL and look-ahead every 5th, GPS every 25th, USBL every
/// 100th; each sample carries the truth's time.
#[test]
fn sensors_sample_at_their_rates_with_sample_times() {
    let c = noiseless_all_on();
    let mut truth = Truth::still();
    truth.eta[2] = 0.1;
    truth.ice_draft_m = 0.0;
    let out = run(&c, 1, 0.0, &truth, 100);
    let count = |f: fn(&SensorOutputs) -> bool| out.iter().filter(|o| f(o)).count();
    assert_eq!(out.iter().map(|o| o.imu.len()).sum::<usize>(), 400);
    assert_eq!(count(|o| o.depth.is_some()), 100);
    assert_eq!(count(|o| o.heading.is_some()), 100);
    assert_eq!(count(|o| o.uhi.is_some()), 100);
    assert_eq!(count(|o| o.dvl.is_some()), 20);
    assert_eq!(count(|o| o.lookahead.is_some()), 20);
    assert_eq!(count(|o| o.gps.is_some()), 4);
    assert_eq!(count(|o| o.usbl.is_some()), 1);
    let o = &out[50];
    assert_eq!(o.tick, 50);
    assert_eq!(o.depth.as_ref().unwrap().t_s, 50.0 * 0.04);
    assert_eq!(o.gps.as_ref().unwrap().t_s, 50.0 * 0.04);
    let imu_t: Vec<f64> = o.imu.iter().map(|s| s.t_s).collect();
    let want: Vec<f64> = (1..=4).map(|i| 2.0 + i as f64 * 0.01).collect();
    for (g, w) in imu_t.iter().zip(&want) {
        assert!((g - w).abs() < 1e-12);
    }
}

/// With zero noise every measurement equals its truth, and the errors are exactly zero.
#[test]
fn noiseless_suite_reports_truth() {
    let c = noiseless_all_on();
    let mut truth = Truth::still();
    truth.eta = [12.0, -3.0, 0.3, 0.05, -0.1, 1.2];
    truth.nu = [1.3, 0.1, -0.05, 0.01, 0.02, -0.03];
    truth.nu_dot = [0.2, -0.1, 0.05, 0.0, 0.0, 0.0];
    truth.ice_draft_m = 0.0;
    truth.altitude_m = 6.0;
    truth.draft_ahead_m = Some(1.5);
    let out = run(&c, 3, 0.0, &truth, 1);
    let o = &out[0];
    assert_eq!(o.depth.as_ref().unwrap().depth_m, 0.3);
    assert!((o.heading.as_ref().unwrap().heading_rad - 1.2).abs() < 1e-15);
    assert_eq!(o.imu[0].gyro_radps, [0.01, 0.02, -0.03]);
    assert_eq!(o.imu[0].accel_mps2, [0.2, -0.1, 0.05]);
    assert_eq!(o.gps.as_ref().unwrap().position_ne_m, [12.0, -3.0]);
    assert_eq!(o.usbl.as_ref().unwrap().position_ned_m, [12.0, -3.0, 0.3]);
    assert_eq!(o.lookahead.as_ref().unwrap().draft_m, 1.5);
    assert_eq!(o.lookahead.as_ref().unwrap().distance_m, 10.0);
    let u = o.uhi.as_ref().unwrap();
    let r = floe_sensors::radiance(&c.uhi.radiance, 6.0, 0.0);
    assert_eq!(
        (u.radiance, u.sun, u.lamp, u.backscatter, u.altitude_m),
        (r.total, r.sun, r.lamp, 5.0, 6.0)
    );
    assert_eq!(u.radiance, 100.0, "6 m under open water saturates eq. 3.5");
    let e = &o.errors;
    assert_eq!(e.depth.as_ref().unwrap().depth_m, 0.0);
    assert_eq!(e.uhi.as_ref().unwrap().altitude_m, 0.0);
    assert_eq!(e.imu[3].accel_mps2, [0.0; 3]);
    assert_eq!(e.usbl.as_ref().unwrap().position_ned_m, [0.0; 3]);
}

/// The UHI measures the radiance at the true altitude and ice draft (eq. 3.5): at 10 m depth
/// under 2 m of ice (a = 8 m) it is 300 (e^{−2.1} + e^{−1.6}) + 2000 e^{−3.2} + 5
/// = 300 (0.1224564 + 0.2018965) + 2000 · 0.0407622 + 5 = 97.30587 + 81.52439 + 5 = 183.83 → 100;
/// at a = 20 m under 3 m: 24.68038 (hand value of the uhi unit test).
#[test]
fn uhi_reports_eq_3_5_at_true_altitude_and_draft() {
    let c = noiseless_all_on();
    let mut truth = Truth::still();
    let o = &run(&c, 3, 0.0, &truth, 1)[0];
    let u = o.uhi.as_ref().unwrap();
    assert!((u.sun - 97.30587).abs() < 1e-4 && (u.lamp - 81.52439).abs() < 1e-4);
    assert_eq!(u.radiance, 100.0);
    truth.altitude_m = 20.0;
    truth.ice_draft_m = 3.0;
    let o = &run(&c, 3, 0.0, &truth, 1)[0];
    assert!((o.uhi.as_ref().unwrap().radiance - 24.68038).abs() < 1e-4);
}

/// The compass reports magnetic heading ψ − D (+ noise). Over a long run the compensated
/// heading (measured + D) has zero mean error, the uncompensated one a mean error of −D.
/// With the thesis noise (σ_M = 0.062 rad, τ = 10 s) the std of a T-second mean is
/// ≈ σ_M sqrt(2τ/T) = 0.062 · sqrt(20/10000) = 0.0028 rad for T = 10 000 s (the white part adds
/// 0.062/sqrt(250 000) = 1.2e-4), so the tolerance is 0.012 rad (> 4σ) against |D| > 0.1 rad at
/// UNIS. With a small σ (1e-3 rad on both parts, T = 1000 s) the std of the mean is
/// 1e-3 · sqrt(20/1000) = 1.4e-4 rad and the tolerance 6e-4 rad (> 4σ).
#[test]
fn compensated_heading_has_zero_mean_error_uncompensated_minus_declination() {
    let decl = declination_rad(THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG, THESIS_DATE).unwrap();
    assert!(
        decl.abs() > 0.1,
        "UNIS declination {decl} rad should be large (> 5.7 deg)"
    );
    let mut truth = Truth::still();
    truth.eta[5] = 3.0; // near ±π so the wrap matters
    for (noise, ticks, tol) in [
        (NoiseParams::new(0.062, 0.062, 0.1), 250_000u64, 0.012),
        (NoiseParams::new(1e-3, 1e-3, 0.1), 25_000, 6e-4),
    ] {
        let mut c = SensorsConfig::thesis();
        c.compass.noise = noise;
        c.imu.enabled = false;
        let mut s = SensorSuite::new(&c, 5, decl).unwrap();
        let (mut comp, mut raw, mut n) = (0.0, 0.0, 0.0);
        for k in 0..ticks {
            let h = s
                .step(k, &truth.inputs(k))
                .unwrap()
                .heading
                .unwrap()
                .heading_rad;
            assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&h));
            comp += wrap_pi(h + decl - truth.eta[5]);
            raw += wrap_pi(h - truth.eta[5]);
            n += 1.0;
        }
        let (comp, raw) = (comp / n, raw / n);
        assert!(
            comp.abs() < tol,
            "compensated mean error {comp} (tol {tol})"
        );
        assert!(
            (raw + decl).abs() < tol,
            "uncompensated mean error {raw} vs -D = {}",
            -decl
        );
    }
}

/// The errors field of the compass is measured − TRUE heading: its mean is −D (Fig. 4.2).
#[test]
fn heading_errors_show_the_declination_bias() {
    let mut c = noiseless_all_on();
    c.compass.noise = NoiseParams::ZERO;
    let truth = Truth::still();
    let o = &run(&c, 1, 0.2, &truth, 1)[0];
    assert!((o.errors.heading.as_ref().unwrap().heading_rad + 0.2).abs() < 1e-15);
    assert!((o.heading.as_ref().unwrap().heading_rad + 0.2).abs() < 1e-15);
}

/// GPS fixes only at the surface (true depth < 0.5 m) in open water (ice draft 0).
#[test]
fn gps_only_at_surface_in_open_water() {
    let c = SensorsConfig::thesis();
    for (depth, draft, fix) in [
        (0.2, 0.0, true),
        (0.49, 0.0, true),
        (0.5, 0.0, false),
        (0.2, 0.3, false),
        (15.0, 0.0, false),
        (15.0, 2.0, false),
    ] {
        let mut truth = Truth::still();
        truth.eta[2] = depth;
        truth.ice_draft_m = draft;
        let out = run(&c, 9, 0.0, &truth, 51);
        let fixes: Vec<u64> = out
            .iter()
            .filter(|o| o.gps.is_some())
            .map(|o| o.tick)
            .collect();
        let want: Vec<u64> = if fix { vec![0, 25, 50] } else { vec![] };
        assert_eq!(fixes, want, "depth {depth} draft {draft}");
    }
}

/// DVL locked on a drifting floe measures v_body − Rᵀ v_ice. Heading east (ψ = π/2), level:
/// body x = east, body y = south. Ice drifting 0.2 m/s north and 0.1 m/s east is, in body axes,
/// [0.1, −0.2, 0]; with u = 1.3 the DVL reads [1.2, 0.2, 0]. Ground track reads [1.3, 0, 0].
#[test]
fn dvl_is_relative_to_drifting_ice_or_ground() {
    let mut c = noiseless_all_on();
    let mut truth = Truth::still();
    truth.eta[5] = std::f64::consts::FRAC_PI_2;
    truth.nu[0] = 1.3;
    truth.ice_drift_ned_mps = [0.2, 0.1, 0.0];
    for (track, want) in [
        (DvlTrack::Ice, [1.2, 0.2, 0.0]),
        (DvlTrack::Ground, [1.3, 0.0, 0.0]),
    ] {
        c.dvl.track = track;
        let v = run(&c, 1, 0.0, &truth, 1)[0]
            .dvl
            .as_ref()
            .unwrap()
            .v_body_mps;
        for (g, w) in v.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{track:?}: {v:?} vs {want:?}");
        }
    }
}

/// Specific force f = v̇ + ω×v − Rᵀ g_n (see `AccelOutput::SpecificForce`), g = 9.81:
/// * at rest, level: f = [0, 0, −g];
/// * at rest, pitched up θ: Rᵀ g_n = g [−sin θ, 0, cos θ], f = [g sin θ, 0, −g cos θ];
/// * level, u = 1.3, turning r = 0.1: ω×v = [0, r u, 0] = [0, 0.13, 0], f = [0, 0.13, −g];
///
/// The default output is ν̇ = [u̇, v̇, ẇ] whatever the attitude.
#[test]
fn accelerometer_outputs() {
    let g = 9.81;
    let th: f64 = 0.3;
    // (η, ν, ν̇, expected f)
    type Case = ([f64; 6], [f64; 6], [f64; 6], [f64; 3]);
    let cases: [Case; 3] = [
        ([0.0; 6], [0.0; 6], [0.0; 6], [0.0, 0.0, -g]),
        (
            [0.0, 0.0, 5.0, 0.0, th, 0.0],
            [0.0; 6],
            [0.0; 6],
            [g * th.sin(), 0.0, -g * th.cos()],
        ),
        (
            [0.0; 6],
            [1.3, 0.0, 0.0, 0.0, 0.0, 0.1],
            [0.0; 6],
            [0.0, 0.13, -g],
        ),
    ];
    for (eta, nu, nu_dot, want) in cases {
        let f = accel_truth(AccelOutput::SpecificForce, &eta, &nu, &nu_dot, g);
        for (a, b) in f.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{f:?} vs {want:?}");
        }
    }
    let nu_dot = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0];
    let a = accel_truth(
        AccelOutput::LinearAcceleration,
        &[0.0, 0.0, 0.0, 0.4, 0.3, 1.0],
        &[1.3; 6],
        &nu_dot,
        g,
    );
    assert_eq!(a, [0.1, 0.2, 0.3]);
}

/// Faults on the pressure gauge from 1.98 s (first faulted sample: tick 50, 2.00 s) and on the
/// IMU from 1.995 s (first faulted sample: the last sub-step of tick 49, 2.00 s; the times are
/// chosen between samples so float rounding of k·Δt cannot move them): silent gives no output,
/// freeze repeats the last pre-fault value with the current time, nan gives NaN values; the
/// noise keeps running (samples before the fault equal the fault-free run's).
#[test]
fn faults_behave_as_specified() {
    let truth = Truth::still();
    let base = SensorsConfig::thesis();
    let clean = run(&base, 11, 0.0, &truth, 100);
    for kind in [FaultKind::Silent, FaultKind::Freeze, FaultKind::Nan] {
        let mut c = base.clone();
        c.pressure.fault = Some(FaultConfig { kind, from_s: 1.98 });
        c.imu.fault = Some(FaultConfig {
            kind,
            from_s: 1.995,
        });
        let out = run(&c, 11, 0.0, &truth, 100);
        for k in 0..100usize {
            let (o, r) = (&out[k], &clean[k]);
            assert_eq!(o.heading, r.heading, "other sensors unaffected");
            if k < 50 {
                assert_eq!(o.depth, r.depth);
                if k < 49 {
                    assert_eq!(o.imu, r.imu);
                } else {
                    assert_eq!(o.imu[..3], r.imu[..3]);
                }
                continue;
            }
            let t = k as f64 * 0.04;
            match kind {
                FaultKind::Silent => {
                    assert!(o.depth.is_none() && o.errors.depth.is_none());
                    assert!(o.imu.is_empty());
                }
                FaultKind::Freeze => {
                    let d = o.depth.as_ref().unwrap();
                    assert_eq!(d.depth_m, clean[49].depth.as_ref().unwrap().depth_m);
                    assert_eq!(d.t_s, t);
                    let last_good = &clean[49].imu[2];
                    for s in &o.imu {
                        assert_eq!(
                            (s.gyro_radps, s.accel_mps2),
                            (last_good.gyro_radps, last_good.accel_mps2)
                        );
                    }
                }
                FaultKind::Nan => {
                    let d = o.depth.as_ref().unwrap();
                    assert!(d.depth_m.is_nan() && d.t_s == t);
                    assert!(o.errors.depth.as_ref().unwrap().depth_m.is_nan());
                    assert!(o.imu.iter().all(|s| s
                        .gyro_radps
                        .iter()
                        .chain(&s.accel_mps2)
                        .all(|x| x.is_nan())));
                }
            }
        }
        // The IMU sample at exactly 2.0 s (last sub-step of tick 49) is already faulted.
        assert_eq!(
            out[49].imu.len(),
            if kind == FaultKind::Silent { 3 } else { 4 }
        );
    }
}

/// A freeze active from the first sample holds the first sample's values for ever.
#[test]
fn freeze_from_start_holds_first_value() {
    let mut c = SensorsConfig::thesis();
    c.compass.fault = Some(FaultConfig {
        kind: FaultKind::Freeze,
        from_s: 0.0,
    });
    let out = run(&c, 2, 0.0, &Truth::still(), 30);
    let first = out[0].heading.as_ref().unwrap().heading_rad;
    assert!(out
        .iter()
        .all(|o| o.heading.as_ref().unwrap().heading_rad == first));
}

#[test]
fn non_finite_truth_is_a_typed_error_naming_tick_and_field() {
    let c = SensorsConfig::thesis();
    let truth = Truth::still();
    let mut s = SensorSuite::new(&c, 1, 0.0).unwrap();
    for k in 0..5 {
        s.step(k, &truth.inputs(k)).unwrap();
    }
    let mut bad = truth.inputs(5);
    bad.eta[2] = f64::NAN;
    let e = s.step(5, &bad).unwrap_err();
    assert!(
        matches!(&e, SensorError::NonFiniteInput { tick: 5, field, value } if field == "eta[2]" && value.is_nan()),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "sensors tick 5: input eta[2] = NaN is not finite"
    );
    let mut bad = truth.inputs(5);
    bad.substeps[1].nu[4] = f64::INFINITY;
    assert_eq!(
        s.step(5, &bad).unwrap_err().to_string(),
        "sensors tick 5: input substeps[1].nu[4] = inf is not finite"
    );
    let mut bad = truth.inputs(5);
    bad.altitude_m = f64::NEG_INFINITY;
    assert_eq!(
        s.step(5, &bad).unwrap_err().to_string(),
        "sensors tick 5: input altitude_m = -inf is not finite"
    );
    // The failed calls left the suite where it was: tick 5 still comes next.
    s.step(5, &truth.inputs(5)).unwrap();
}

#[test]
fn structural_input_errors() {
    let mut c = SensorsConfig::thesis();
    let truth = Truth::still();
    let mut s = SensorSuite::new(&c, 1, 0.0).unwrap();
    let mut three = truth.inputs(0);
    three.substeps.pop();
    assert_eq!(
        s.step(0, &three).unwrap_err(),
        SensorError::ImuSubsteps {
            tick: 0,
            expected: 4,
            got: 3
        }
    );
    s.step(0, &truth.inputs(0)).unwrap();
    assert_eq!(
        s.step(2, &truth.inputs(2)).unwrap_err(),
        SensorError::TickOutOfOrder {
            expected: 1,
            got: 2
        }
    );

    c.lookahead.enabled = true;
    let mut s = SensorSuite::new(&c, 1, 0.0).unwrap();
    let mut no_ahead = truth.inputs(0);
    no_ahead.draft_ahead_m = None;
    let e = s.step(0, &no_ahead).unwrap_err();
    assert!(
        matches!(
            e,
            SensorError::MissingInput {
                tick: 0,
                field: "draft_ahead_m",
                ..
            }
        ),
        "{e}"
    );

    assert_eq!(
        SensorSuite::new(&SensorsConfig::thesis(), 1, f64::NAN)
            .unwrap_err()
            .to_string(),
        "sensors declination_rad = NaN: expected a finite angle in [-pi, pi] rad"
    );
    let mut bad = SensorsConfig::thesis();
    bad.dvl.rate_hz = -1.0;
    assert_eq!(
        SensorSuite::new(&bad, 1, 0.0).unwrap_err().to_string(),
        "sensors.dvl.rate_hz = -1: expected > 0 Hz"
    );
}

/// The plant reports no sub-steps at tick 0 (no interval precedes t = 0): the suite accepts that
/// at tick 0 only, the IMU then emits nothing while the other sensors sample as usual; later
/// ticks still need every sub-step.
#[test]
fn tick_zero_without_substeps() {
    let c = SensorsConfig::thesis();
    let truth = Truth::still();
    let mut s = SensorSuite::new(&c, 3, 0.0).unwrap();
    let mut first = truth.inputs(0);
    first.substeps.clear();
    let o0 = s.step(0, &first).unwrap();
    assert!(o0.imu.is_empty() && o0.errors.imu.is_empty());
    assert!(
        o0.depth.is_some(),
        "the other sensors sample at tick 0 as usual"
    );
    assert_eq!(s.step(1, &truth.inputs(1)).unwrap().imu.len(), 4);
    let mut none = truth.inputs(2);
    none.substeps.clear();
    assert_eq!(
        s.step(2, &none).unwrap_err(),
        SensorError::ImuSubsteps {
            tick: 2,
            expected: 4,
            got: 0
        }
    );
}
