//! NaN and ±inf in every numeric input of the estimator core (issue 11): each is a typed
//! `NonFinite` error naming the tick and the input, the filter is left exactly as it was (the
//! same tick then steps on with good inputs), and nothing non-finite reaches the estimate.
//! Swept over the thesis 9-state filter and the aided filter (which fuses position fixes).

use floe_estimator::*;

const DT: f64 = 0.04;

fn initial() -> InitialEstimate {
    InitialEstimate {
        t_s: 0.0,
        eta: [225.0, 50.0, 15.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2],
        v_body_mps: [1.3, 0.0, 0.0],
    }
}

/// A good tick k: four 100 Hz IMU samples ending at k·Δt, and depth, heading, DVL and a
/// position fix at k·Δt, consistent with a straight run east at 1.3 m/s.
fn good(k: u64) -> EstimatorInputs {
    let t = k as f64 * DT;
    let imu = (0..4)
        .map(|j| ImuSample {
            t_s: t - (3 - j) as f64 * 0.01,
            gyro_radps: [0.0, 0.0, 0.0],
            accel_mps2: [0.0, 0.0, 0.0],
        })
        .collect();
    EstimatorInputs {
        imu,
        depth: Some(Timed {
            t_s: t,
            value: 15.0,
        }),
        heading: Some(Timed {
            t_s: t,
            value: std::f64::consts::FRAC_PI_2,
        }),
        dvl: Some(Timed {
            t_s: t,
            value: [1.3, 0.0, 0.0],
        }),
        position_fix: Some(PositionFix {
            t_s: t,
            ned_m: [225.0, 50.0 + 1.3 * t, 15.0],
            sigma_m: [1.0, 1.0, 1.0],
        }),
    }
}

type Edit = fn(&mut EstimatorInputs, f64);

/// Every numeric field of the inputs: (path, the name the error must carry, how to set it).
fn fields() -> Vec<(&'static str, &'static str, Edit)> {
    vec![
        ("imu[0].t_s", "imu[0]", |i, v| i.imu[0].t_s = v),
        ("imu[2].t_s", "imu[2]", |i, v| i.imu[2].t_s = v),
        ("imu[1].gyro[0]", "imu[1]", |i, v| {
            i.imu[1].gyro_radps[0] = v
        }),
        ("imu[1].gyro[1]", "imu[1]", |i, v| {
            i.imu[1].gyro_radps[1] = v
        }),
        ("imu[1].gyro[2]", "imu[1]", |i, v| {
            i.imu[1].gyro_radps[2] = v
        }),
        ("imu[3].accel[0]", "imu[3]", |i, v| {
            i.imu[3].accel_mps2[0] = v
        }),
        ("imu[3].accel[1]", "imu[3]", |i, v| {
            i.imu[3].accel_mps2[1] = v
        }),
        ("imu[3].accel[2]", "imu[3]", |i, v| {
            i.imu[3].accel_mps2[2] = v
        }),
        ("depth.t_s", "depth", |i, v| {
            i.depth.as_mut().unwrap().t_s = v
        }),
        ("depth.value", "depth", |i, v| {
            i.depth.as_mut().unwrap().value = v
        }),
        ("heading.t_s", "heading", |i, v| {
            i.heading.as_mut().unwrap().t_s = v
        }),
        ("heading.value", "heading", |i, v| {
            i.heading.as_mut().unwrap().value = v
        }),
        ("dvl.t_s", "DVL", |i, v| i.dvl.as_mut().unwrap().t_s = v),
        ("dvl.value[0]", "DVL", |i, v| {
            i.dvl.as_mut().unwrap().value[0] = v
        }),
        ("dvl.value[1]", "DVL", |i, v| {
            i.dvl.as_mut().unwrap().value[1] = v
        }),
        ("dvl.value[2]", "DVL", |i, v| {
            i.dvl.as_mut().unwrap().value[2] = v
        }),
        ("fix.t_s", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().t_s = v
        }),
        ("fix.ned_m[0]", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().ned_m[0] = v
        }),
        ("fix.ned_m[1]", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().ned_m[1] = v
        }),
        ("fix.ned_m[2]", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().ned_m[2] = v
        }),
        ("fix.sigma_m[0]", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().sigma_m[0] = v
        }),
        ("fix.sigma_m[2]", "position fix", |i, v| {
            i.position_fix.as_mut().unwrap().sigma_m[2] = v
        }),
    ]
}

fn all_finite(e: &Estimate) -> bool {
    let json = serde_json::to_value(e).unwrap();
    fn walk(v: &serde_json::Value) -> bool {
        match v {
            // serde_json writes a non-finite f64 as null.
            serde_json::Value::Null => false,
            serde_json::Value::Array(a) => a.iter().all(walk),
            serde_json::Value::Object(o) => o.iter().all(|(k, v)| {
                // Optional parts that are absent are null too: only fields known to be
                // numbers count.
                matches!(
                    k.as_str(),
                    "altitude_m" | "gyro_bias_radps" | "accel_bias_mps2"
                ) || walk(v)
            }),
            _ => true,
        }
    }
    walk(&json)
}

#[test]
fn every_non_finite_input_is_a_typed_error_and_changes_nothing() {
    let configs = [
        ("thesis", EstimatorConfig::thesis(0.0)),
        ("aided", EstimatorConfig::thesis_aided(0.0)),
    ];
    let mut tried = 0;
    for (cfg_name, cfg) in &configs {
        for (path, name, edit) in fields() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let what = format!("{cfg_name}: {path} = {bad}");
                let mut est = Estimator::new(cfg, initial()).unwrap();
                for k in 1..=5 {
                    est.step(k, &good(k)).unwrap();
                }
                let before = est.clone();
                let mut inputs = good(6);
                edit(&mut inputs, bad);
                let err = est.step(6, &inputs).unwrap_err();
                match &err {
                    EstimatorError::NonFinite { tick: 6, what: w } => {
                        assert!(w.contains(name), "{what}: error names `{w}`")
                    }
                    other => panic!("{what}: expected NonFinite at tick 6, got {other:?}"),
                }
                assert!(err.to_string().contains("tick 6"), "{what}: {err}");
                assert!(est == before, "{what}: a rejected tick changed the filter");
                let next = est.step(6, &good(6)).unwrap();
                assert!(all_finite(&next), "{what}: {next:?}");
                assert!(est.state().iter().all(|x| x.is_finite()), "{what}");
                tried += 1;
            }
        }
    }
    assert_eq!(tried, 2 * 22 * 3);
}
