//! NaN and ±inf in every input of the plant core: each is a typed error naming the tick and
//! the field, the state is left as it was, and the next good command steps on (issue 11).

use floe_plant::*;

#[test]
fn every_non_finite_command_field_is_a_typed_error_and_changes_nothing() {
    let cfg = PlantConfig::remus100_thesis();
    let ok = ActuatorCommand {
        shaft_rev_s: 1.6,
        delta_s_rad: 0.01,
        delta_r_rad: -0.01,
    };
    type Edit = fn(&mut ActuatorCommand, f64);
    let fields: [(&str, Edit); 3] = [
        ("shaft_rev_s", |c, v| c.shaft_rev_s = v),
        ("delta_s_rad", |c, v| c.delta_s_rad = v),
        ("delta_r_rad", |c, v| c.delta_r_rad = v),
    ];
    let mut tried = 0;
    for (field, edit) in fields {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut p = Plant::new(
                &cfg,
                IceField::open_water(),
                InitialState::thesis(15.0, &cfg),
            )
            .unwrap();
            for k in 0..4 {
                p.step(k, &ok).unwrap();
            }
            let (eta, nu) = (p.eta(), p.nu());
            let mut c = ok;
            edit(&mut c, bad);
            let err = p.step(4, &c).unwrap_err();
            assert!(
                matches!(&err, PlantError::NonFiniteCommand { tick: 4, field: f, .. } if *f == field),
                "{field} = {bad}: {err:?}"
            );
            let text = err.to_string();
            assert!(text.contains("tick 4") && text.contains(field), "{text}");
            assert_eq!(
                (p.eta(), p.nu(), p.next_tick()),
                (eta, nu, 4),
                "{field} = {bad}"
            );
            let out = p.step(4, &ok).unwrap();
            assert!(p.eta().iter().chain(p.nu().iter()).all(|x| x.is_finite()));
            let _ = out;
            tried += 1;
        }
    }
    assert_eq!(tried, 9);
}
