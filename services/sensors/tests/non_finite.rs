//! NaN and ±inf in every value of the truth the sensor suite reads (every scalar and every
//! element of every vector, of the tick and of each IMU sub-step): each is a typed error naming
//! the tick, the field and the value, and the suite is left where it was (issue 11).

mod common;

use common::Truth;
use floe_sensors::{SensorError, SensorInputs, SensorSuite, SensorsConfig};

/// Sets one value of the inputs.
type Edit = Box<dyn Fn(&mut SensorInputs, f64)>;

/// (field name as the error spells it, edit) for every f64 of the inputs.
fn every_field(substeps: usize) -> Vec<(String, Edit)> {
    let mut out: Vec<(String, Edit)> = Vec::new();
    out.push(("t_s".into(), Box::new(|i, v| i.t_s = v)));
    for k in 0..6 {
        out.push((format!("eta[{k}]"), Box::new(move |i, v| i.eta[k] = v)));
        out.push((format!("nu[{k}]"), Box::new(move |i, v| i.nu[k] = v)));
        out.push((
            format!("nu_dot[{k}]"),
            Box::new(move |i, v| i.nu_dot[k] = v),
        ));
    }
    out.push(("ice_draft_m".into(), Box::new(|i, v| i.ice_draft_m = v)));
    out.push(("altitude_m".into(), Box::new(|i, v| i.altitude_m = v)));
    out.push((
        "draft_ahead_m".into(),
        Box::new(|i, v| i.draft_ahead_m = Some(v)),
    ));
    for k in 0..3 {
        out.push((
            format!("ice_drift_ned_mps[{k}]"),
            Box::new(move |i, v| i.ice_drift_ned_mps[k] = v),
        ));
    }
    for s in 0..substeps {
        out.push((
            format!("substeps[{s}].t_s"),
            Box::new(move |i, v| i.substeps[s].t_s = v),
        ));
        for k in 0..6 {
            out.push((
                format!("substeps[{s}].eta[{k}]"),
                Box::new(move |i, v| i.substeps[s].eta[k] = v),
            ));
            out.push((
                format!("substeps[{s}].nu[{k}]"),
                Box::new(move |i, v| i.substeps[s].nu[k] = v),
            ));
            out.push((
                format!("substeps[{s}].nu_dot[{k}]"),
                Box::new(move |i, v| i.substeps[s].nu_dot[k] = v),
            ));
        }
    }
    out
}

#[test]
fn every_non_finite_truth_value_is_a_typed_error_and_the_suite_steps_on() {
    let c = SensorsConfig::thesis();
    let truth = Truth::still();
    let fields = every_field(truth.substeps);
    assert_eq!(fields.len(), 1 + 18 + 3 + 3 + 4 * 19);
    let mut s = SensorSuite::new(&c, 1, 0.0).unwrap();
    for k in 0..3 {
        s.step(k, &truth.inputs(k)).unwrap();
    }
    for (name, edit) in &fields {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut i = truth.inputs(3);
            edit(&mut i, bad);
            let e = s.step(3, &i).unwrap_err();
            assert!(
                matches!(&e, SensorError::NonFiniteInput { tick: 3, field, value }
                    if field == name && (value.to_bits() == bad.to_bits() || value.is_nan() && bad.is_nan())),
                "{name} = {bad}: {e:?}"
            );
        }
    }
    // Nothing of the rejected inputs stuck: tick 3 still comes next, and its outputs are those
    // of a suite that never saw them.
    let mut fresh = SensorSuite::new(&c, 1, 0.0).unwrap();
    for k in 0..3 {
        fresh.step(k, &truth.inputs(k)).unwrap();
    }
    assert_eq!(
        s.step(3, &truth.inputs(3)).unwrap(),
        fresh.step(3, &truth.inputs(3)).unwrap()
    );
}
