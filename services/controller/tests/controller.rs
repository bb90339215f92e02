//! Service-level tests of the controller core: timed inputs in, captured outputs checked.

use floe_controller::*;

const DT: f64 = 0.04;

fn initial() -> ControllerInitial {
    ControllerInitial {
        start_ne_m: [225.0, 50.0],
        depth_m: 10.0,
        shaft_rev_s: 1.6,
        pitch_rad: 0.0,
    }
}

fn estimate(n: f64, e: f64, depth: f64, theta: f64, psi: f64) -> StateEstimate {
    StateEstimate {
        t_s: 0.0,
        eta: [n, e, depth, 0.0, theta, psi],
        nu: [1.3, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

fn inputs(est: StateEstimate, uhi: Option<UhiSample>, draft: Option<f64>) -> ControllerInputs {
    ControllerInputs {
        estimate: est,
        uhi,
        ice_draft_m: draft,
        look_ahead: None,
        command: MissionCommand::survey(),
    }
}

/// The thesis configurations validate; each bad field is reported by name with its range.
#[test]
fn config_validation_names_the_field() {
    for c in [
        ControllerConfig::thesis_uhi(),
        ControllerConfig::thesis_sensor(),
        ControllerConfig::thesis_uhi_mpc(),
    ] {
        c.validate().expect("thesis config is valid");
    }
    type Edit = Box<dyn Fn(&mut ControllerConfig)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|c| c.los.look_ahead_m = -1.0),
            "controller.los.look_ahead_m = -1: expected > 0 m",
        ),
        (
            Box::new(|c| c.dt_s = 0.0),
            "controller.dt_s = 0: expected > 0 s",
        ),
        (Box::new(|c| c.mpc.dt_s = 0.1), "controller.mpc.dt_s"),
        (Box::new(|c| c.mpc.q_x = 1.0), "controller.mpc.q_x"),
        (
            Box::new(|c| c.los.waypoints_ne_m.clear()),
            "controller.los.waypoints_ne_m",
        ),
        (
            Box::new(|c| c.actuators.shaft_max_rev_s = -1.0),
            "controller.actuators.shaft_max_rev_s",
        ),
        (
            Box::new(|c| c.uhi_law.reaction_coefficient = f64::NAN),
            "controller.uhi_law.reaction_coefficient",
        ),
        (
            Box::new(|c| c.mpc.horizon_steps = 0),
            "controller.mpc.horizon_steps",
        ),
    ];
    for (edit, msg) in cases {
        let mut c = ControllerConfig::thesis_uhi();
        edit(&mut c);
        let err = c.validate().expect_err(msg).to_string();
        assert!(err.starts_with(msg), "{err} does not start with {msg}");
        assert!(Controller::new(&c, &initial()).is_err());
    }
}

/// The config round-trips through JSON; unknown fields are rejected (deny_unknown_fields) and the
/// mode strings are the documented snake_case names.
#[test]
fn config_serde() {
    let c = ControllerConfig::thesis_uhi_mpc();
    let json = serde_json::to_string(&c).unwrap();
    assert!(json.contains("\"altitude_source\":\"uhi\""));
    assert!(json.contains("\"pitch_controller\":\"mpc\""));
    let back: ControllerConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, c);
    let bad = json.replacen("\"dt_s\":0.04", "\"dt_s\":0.04,\"bogus\":1", 1);
    assert!(serde_json::from_str::<ControllerConfig>(&bad).is_err());
    for (s, v) in [
        ("\"depth\"", AltitudeSource::Depth),
        ("\"fixed_altitude\"", AltitudeSource::FixedAltitude),
    ] {
        assert_eq!(serde_json::from_str::<AltitudeSource>(s).unwrap(), v);
    }
    assert_eq!(
        serde_json::from_str::<PitchController>("\"preview_mpc\"").unwrap(),
        PitchController::PreviewMpc
    );
}

/// A NaN anywhere in the inputs is a typed error naming the input and the tick.
#[test]
fn non_finite_input_is_an_error() {
    let mut c = Controller::new(&ControllerConfig::thesis_uhi(), &initial()).unwrap();
    let mut i = inputs(estimate(225.0, 50.0, 10.0, 0.0, 1.57), None, None);
    i.estimate.nu[4] = f64::NAN;
    match c.step(3, &i) {
        Err(ControllerError::NonFinite { what, tick, .. }) => {
            assert_eq!(tick, 3);
            assert!(what.contains("nu[4]"), "{what}");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    let mut i = inputs(estimate(225.0, 50.0, 10.0, 0.0, 1.57), None, None);
    i.uhi = Some(UhiSample {
        radiance: f64::INFINITY,
        altitude_m: 5.0,
    });
    let err = c.step(4, &i).unwrap_err().to_string();
    assert!(
        err.contains("uhi.radiance") && err.contains("tick 4"),
        "{err}"
    );
}

/// Survey with the UHI law: the mode-change events, the conflict flag and the low-radiance
/// interval appear as the radiance series goes above, below and back above L_min; the desired
/// altitude equals eq. 3.10 and the desired depth is draft + a_d.
#[test]
fn uhi_modes_events_and_intervals() {
    let mut c = Controller::new(&ControllerConfig::thesis_uhi(), &initial()).unwrap();
    // (radiance, altitude) per tick; draft = depth − altitude = 10 − altitude.
    let series = [
        (70.0, 6.0),
        (70.0, 6.0),
        (20.0, 6.0),
        (10.0, 6.0),
        (0.0, 4.2),
        (50.0, 6.0),
    ];
    let mut events = Vec::new();
    let mut outs = Vec::new();
    for (k, (l, a)) in series.iter().enumerate() {
        let i = inputs(
            estimate(225.0, 50.0, 10.0, 0.0, 1.57),
            Some(UhiSample {
                radiance: *l,
                altitude_m: *a,
            }),
            Some(10.0 - a),
        );
        let o = c.step(k as u64, &i).unwrap();
        events.extend(o.events.clone());
        outs.push(o);
    }
    assert_eq!(outs[0].uhi_mode, Some(UhiMode::Retreat));
    assert!((outs[0].references.altitude_m.unwrap() - 7.0).abs() < 1e-12);
    assert!((outs[0].references.depth_m.unwrap() - 11.0).abs() < 1e-12);
    assert_eq!(outs[2].uhi_mode, Some(UhiMode::Approach));
    assert!((outs[2].references.altitude_m.unwrap() - (6.0 - 15.0 / 35.0)).abs() < 1e-12);
    assert_eq!(outs[4].uhi_mode, Some(UhiMode::HeldAtMinimum));
    assert!(outs[4].uhi_conflict);
    assert_eq!(outs[4].references.altitude_m, Some(4.0));
    assert!(!outs[5].uhi_conflict);
    let modes: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            ControllerEvent::UhiModeChanged { tick, to, .. } => Some((*tick, *to)),
            _ => None,
        })
        .collect();
    assert_eq!(
        modes,
        vec![
            (0, UhiMode::Retreat),
            (2, UhiMode::Approach),
            (4, UhiMode::HeldAtMinimum),
            (5, UhiMode::Retreat)
        ]
    );
    let intervals: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            ControllerEvent::LowRadianceIntervalClosed(iv) => Some(iv.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(intervals.len(), 1);
    assert_eq!((intervals[0].start_tick, intervals[0].end_tick), (2, 5));
    assert_eq!(intervals[0].min_radiance, 0.0);
    assert!((intervals[0].end_t_s - 5.0 * DT).abs() < 1e-12);
}

/// Before any altitude information the UHI source holds the initial depth; with the depth source
/// the target is 15 m (sensor cases).
#[test]
fn vertical_target_selection() {
    let mut c = Controller::new(&ControllerConfig::thesis_uhi(), &initial()).unwrap();
    let o = c
        .step(
            0,
            &inputs(estimate(225.0, 50.0, 10.0, 0.0, 1.57), None, None),
        )
        .unwrap();
    assert_eq!(o.references.vertical_target, VerticalTarget::Depth);
    assert_eq!(o.references.depth_m, Some(10.0));
    let mut c = Controller::new(&ControllerConfig::thesis_sensor(), &initial()).unwrap();
    let o = c
        .step(
            0,
            &inputs(estimate(225.0, 50.0, 10.0, 0.0, 1.57), None, Some(3.0)),
        )
        .unwrap();
    assert_eq!(o.references.depth_m, Some(15.0));
    // Too shallow for 15 m: nose down (θ_d < 0).
    assert!(o.references.pitch_rad < 0.0);
    let mut cfg = ControllerConfig::thesis_uhi();
    cfg.vertical.altitude_source = AltitudeSource::FixedAltitude;
    let mut c = Controller::new(&cfg, &initial()).unwrap();
    let o = c
        .step(
            0,
            &inputs(estimate(225.0, 50.0, 10.0, 0.0, 1.57), None, Some(3.0)),
        )
        .unwrap();
    assert_eq!(o.references.altitude_m, Some(5.0));
    assert_eq!(o.altitude_estimate_m, Some(7.0));
}

/// The LOS switches waypoints on the ESTIMATED position and reports index, tick and position.
/// The first segment runs from the start (225, 50) to waypoint 0 (225, 250): due east.
#[test]
fn waypoint_reached_event_on_estimate() {
    let mut c = Controller::new(&ControllerConfig::thesis_uhi(), &initial()).unwrap();
    let o = c
        .step(
            0,
            &inputs(estimate(228.0, 60.0, 10.0, 0.0, 1.57), None, None),
        )
        .unwrap();
    assert!(
        (o.references.course_rad - (std::f64::consts::FRAC_PI_2 + (3.0f64 / 20.0).atan())).abs()
            < 1e-12
    );
    assert_eq!(o.los.active_index, 0);
    // An estimate 9 m from waypoint 0 (the truth may be elsewhere).
    let o = c
        .step(
            1,
            &inputs(estimate(234.0, 250.0, 10.0, 0.0, 1.57), None, None),
        )
        .unwrap();
    assert_eq!(
        o.events,
        vec![ControllerEvent::WaypointReached {
            route: RouteKind::Survey,
            index: 0,
            tick: 1,
            estimated_ne_m: [234.0, 250.0]
        }]
    );
    assert_eq!(o.los.active_index, 1);
}

/// Abort: depth target from the command, heading held when no return route is given; Return with
/// a route starts its first segment at the current estimated position.
#[test]
fn abort_and_return() {
    let mut c = Controller::new(&ControllerConfig::thesis_uhi(), &initial()).unwrap();
    let mut i = inputs(estimate(225.0, 100.0, 10.0, 0.0, 1.2), None, Some(4.0));
    i.command = MissionCommand {
        phase: MissionPhase::Abort,
        target_depth_m: Some(30.0),
        return_waypoints_ne_m: vec![],
    };
    let survey = inputs(estimate(225.0, 100.0, 10.0, 0.0, 1.2), None, Some(4.0));
    assert!(
        c.step(0, &survey).unwrap().events.is_empty(),
        "no event for the first phase"
    );
    let o = c.step(1, &i).unwrap();
    assert!(o.events.iter().any(|e| matches!(
        e,
        ControllerEvent::PhaseChanged {
            from: MissionPhase::Survey,
            to: MissionPhase::Abort,
            ..
        }
    )));
    assert_eq!(o.los.route, RouteKind::HeadingHold);
    assert_eq!(o.references.heading_rad, 1.2);
    assert_eq!(o.references.depth_m, Some(30.0));
    assert!(o.references.pitch_rad < 0.0, "dive away from the ice");
    i.estimate.eta[5] = 0.3; // heading drifts: the hold keeps 1.2
    let o = c.step(2, &i).unwrap();
    assert_eq!(o.references.heading_rad, 1.2);
    i.command = MissionCommand {
        phase: MissionPhase::Return,
        target_depth_m: None,
        return_waypoints_ne_m: vec![[0.0, 100.0]],
    };
    let o = c.step(3, &i).unwrap();
    assert_eq!(o.los.route, RouteKind::Return);
    assert!(
        o.los.cross_track_m.abs() < 1e-12,
        "segment starts at the vehicle"
    );
    assert!(
        (o.references.course_rad.abs() - std::f64::consts::PI).abs() < 1e-12,
        "due south"
    );
}

fn mpc_inputs(theta: f64, depth: f64, altitude: f64) -> ControllerInputs {
    inputs(
        estimate(225.0, 50.0, depth, theta, 1.57),
        Some(UhiSample {
            radiance: 35.0,
            altitude_m: altitude,
        }), // L = L_min: a_d = â
        Some(depth - altitude),
    )
}

/// The MPC solves on ticks that are multiples of 5 (T = 0.2 s) and θ_d integrates the held first
/// move between solves: θ_d(k) − θ_d(k−1) = q*_0·Δt exactly (up to rounding, 1e-15 rad).
#[test]
fn mpc_every_five_ticks_and_theta_d_integration() {
    let mut cfg = ControllerConfig::thesis_uhi_mpc();
    cfg.vertical.altitude_source = AltitudeSource::FixedAltitude; // a_d = 5 m, â = 7 m: rise
    let mut c = Controller::new(&cfg, &initial()).unwrap();
    let mut prev_theta_d = 0.0;
    let mut q0 = f64::NAN;
    for k in 0..12u64 {
        let o = c.step(k, &mpc_inputs(0.0, 10.0, 7.0)).unwrap();
        assert_eq!(o.mpc.solved_this_tick, k % 5 == 0, "tick {k}");
        assert!(o.mpc.engaged);
        assert_eq!(o.pitch_ref_source, PitchRefSource::Mpc);
        if o.mpc.solved_this_tick {
            assert_eq!(o.mpc.last_status, Some(MpcStatus::Solved));
            assert_eq!(o.mpc.predicted.len(), cfg.mpc.horizon_steps + 1);
            q0 = o.mpc.first_move_rad_s;
            assert!(q0 > 0.0, "too far from the ice: nose up");
        } else {
            assert!(o.mpc.predicted.is_empty());
        }
        let d = o.references.pitch_rad - prev_theta_d;
        assert!((d - q0 * DT).abs() < 1e-15, "tick {k}: {d} vs {}", q0 * DT);
        prev_theta_d = o.references.pitch_rad;
        assert_eq!(o.mpc.solve_count, k / 5 + 1);
    }
}

/// Forced infeasibility: a measured pitch of 25° with θ_lim = 15° and q_lim = 15°/s contradicts the
/// hard bounds. The solve fails, the fallback is counted and reported, and θ_d comes from the PI
/// (bumpless: preloaded to the previous θ_d, then one PI step); after recovery the MPC resumes.
#[test]
fn forced_infeasible_mpc_falls_back_to_pid() {
    let cfg = ControllerConfig::thesis_uhi_mpc();
    let mut c = Controller::new(&cfg, &initial()).unwrap();
    let o = c
        .step(0, &mpc_inputs(25f64.to_radians(), 10.0, 6.0))
        .unwrap();
    assert_eq!(o.mpc.last_status, Some(MpcStatus::Infeasible));
    assert_eq!(o.mpc.fallback_count, 1);
    assert_eq!(o.pitch_ref_source, PitchRefSource::MpcFallback);
    assert!(o.events.iter().any(|e| matches!(
        e,
        ControllerEvent::MpcFallback {
            tick: 0,
            status: MpcStatus::Infeasible
        }
    )));
    // a = a_d (L = L_min) so the PI gives its integrator value: θ_d = 0 at the start.
    assert!(o.references.pitch_rad.abs() < 1e-12);
    for k in 1..5 {
        let o = c
            .step(k, &mpc_inputs(25f64.to_radians(), 10.0, 6.0))
            .unwrap();
        assert_eq!(o.pitch_ref_source, PitchRefSource::MpcFallback);
        assert!(!o.mpc.solved_this_tick);
    }
    let o = c.step(5, &mpc_inputs(0.0, 10.0, 6.0)).unwrap();
    assert_eq!(o.mpc.last_status, Some(MpcStatus::Solved));
    assert_eq!(o.pitch_ref_source, PitchRefSource::Mpc);
    assert_eq!((o.mpc.solve_count, o.mpc.fallback_count), (2, 1));
}

/// Preview: a keel 10 m ahead (draft 2 m → 5 m) makes the preview MPC (N = 25, 5 s ≈ 6.5 m) dive
/// before the keel arrives, while the plain MPC, holding the draft, stays level (a = a_d).
#[test]
fn preview_mpc_dives_before_a_keel() {
    let run = |pc: PitchController| -> f64 {
        let mut cfg = ControllerConfig::thesis_uhi();
        cfg.vertical.pitch_controller = pc;
        let mut c = Controller::new(&cfg, &initial()).unwrap();
        let mut i = mpc_inputs(0.0, 8.0, 6.0); // draft 2 m
        i.look_ahead = Some(LookAheadSample {
            distance_m: 10.0,
            draft_m: 5.0,
        });
        let o = c.step(0, &i).unwrap();
        assert_eq!(o.mpc.last_status, Some(MpcStatus::Solved));
        o.mpc.first_move_rad_s
    };
    let plain = run(PitchController::Mpc);
    let preview = run(PitchController::PreviewMpc);
    assert!(plain.abs() < 1e-6, "plain MPC q0 = {plain}");
    assert!(
        preview < -1e-3,
        "preview MPC q0 = {preview}: should pitch nose down"
    );
}

/// Outputs are a pure function of the inputs: two controllers fed the same sequence agree
/// bit for bit (including MPC diagnostics).
#[test]
fn deterministic() {
    let cfg = ControllerConfig::thesis_uhi_mpc();
    let mut a = Controller::new(&cfg, &initial()).unwrap();
    let mut b = Controller::new(&cfg, &initial()).unwrap();
    for k in 0..50u64 {
        let x = k as f64;
        let i = inputs(
            estimate(
                225.0 + 0.1 * x,
                50.0 + 1.3 * x * DT,
                10.0 + 0.01 * x,
                0.01 * (0.3 * x).sin(),
                1.5,
            ),
            Some(UhiSample {
                radiance: 30.0 + 10.0 * (0.1 * x).sin(),
                altitude_m: 6.0,
            }),
            Some(4.0),
        );
        assert_eq!(a.step(k, &i).unwrap(), b.step(k, &i).unwrap());
    }
}

// NaN and ±inf in every numeric input of the controller core (issue 11): each is a typed
// `NonFinite` error naming the tick, the input and the value, the controller is left as it
// was (its next good tick gives exactly the output of a copy that never saw the bad one), and
// the command stays finite. Swept over the thesis UHI-law/PID and the UHI-MPC configurations.

/// A good tick: on the first survey leg at 10 m under 4 m of ice, every optional input
/// present (the return data are carried, unused, in the survey phase).
fn good_tick(k: u64) -> ControllerInputs {
    let t = k as f64 * 0.04;
    ControllerInputs {
        estimate: StateEstimate {
            t_s: t,
            eta: [225.0, 50.0 + 1.3 * t, 10.0, 0.0, 0.01, 1.57],
            nu: [1.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        },
        uhi: Some(UhiSample {
            radiance: 40.0,
            altitude_m: 6.0,
        }),
        ice_draft_m: Some(4.0),
        look_ahead: Some(LookAheadSample {
            distance_m: 10.0,
            draft_m: 4.2,
        }),
        command: MissionCommand {
            phase: MissionPhase::Survey,
            target_depth_m: Some(15.0),
            return_waypoints_ne_m: vec![[225.0, 50.0], [300.0, 50.0]],
        },
    }
}

type Edit = fn(&mut ControllerInputs, f64);

/// Every numeric input: the name the error must carry and how to set it.
fn fields() -> Vec<(&'static str, Edit)> {
    let mut v: Vec<(&'static str, Edit)> = vec![
        ("estimate.t_s", |i, x| i.estimate.t_s = x),
        ("estimate.eta[0]", |i, x| i.estimate.eta[0] = x),
        ("estimate.eta[1]", |i, x| i.estimate.eta[1] = x),
        ("estimate.eta[2]", |i, x| i.estimate.eta[2] = x),
        ("estimate.eta[3]", |i, x| i.estimate.eta[3] = x),
        ("estimate.eta[4]", |i, x| i.estimate.eta[4] = x),
        ("estimate.eta[5]", |i, x| i.estimate.eta[5] = x),
        ("estimate.nu[0]", |i, x| i.estimate.nu[0] = x),
        ("estimate.nu[1]", |i, x| i.estimate.nu[1] = x),
        ("estimate.nu[2]", |i, x| i.estimate.nu[2] = x),
        ("estimate.nu[3]", |i, x| i.estimate.nu[3] = x),
        ("estimate.nu[4]", |i, x| i.estimate.nu[4] = x),
        ("estimate.nu[5]", |i, x| i.estimate.nu[5] = x),
    ];
    v.extend::<[(&'static str, Edit); 9]>([
        ("uhi.radiance", |i, x| i.uhi.as_mut().unwrap().radiance = x),
        ("uhi.altitude_m", |i, x| {
            i.uhi.as_mut().unwrap().altitude_m = x
        }),
        ("ice_draft_m", |i, x| i.ice_draft_m = Some(x)),
        ("look_ahead.distance_m", |i, x| {
            i.look_ahead.as_mut().unwrap().distance_m = x
        }),
        ("look_ahead.draft_m", |i, x| {
            i.look_ahead.as_mut().unwrap().draft_m = x
        }),
        ("command.target_depth_m", |i, x| {
            i.command.target_depth_m = Some(x)
        }),
        ("command.return_waypoints_ne_m[0][0]", |i, x| {
            i.command.return_waypoints_ne_m[0][0] = x
        }),
        ("command.return_waypoints_ne_m[1][1]", |i, x| {
            i.command.return_waypoints_ne_m[1][1] = x
        }),
        ("command.return_waypoints_ne_m[1][0]", |i, x| {
            i.command.return_waypoints_ne_m[1][0] = x
        }),
    ]);
    v
}

fn finite_command(o: &ControllerOutputs) -> bool {
    let c = &o.actuator;
    [c.shaft_rev_s, c.delta_s_rad, c.delta_r_rad]
        .iter()
        .all(|x| x.is_finite())
}

#[test]
fn every_non_finite_input_is_a_typed_error_and_changes_nothing_swept() {
    let configs = [
        ("uhi", ControllerConfig::thesis_uhi()),
        ("uhi-mpc", ControllerConfig::thesis_uhi_mpc()),
    ];
    let mut tried = 0;
    for (cfg_name, cfg) in &configs {
        for (field, edit) in fields() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let what = format!("{cfg_name}: {field} = {bad}");
                let mut c = Controller::new(cfg, &initial()).unwrap();
                for k in 0..5 {
                    c.step(k, &good_tick(k)).unwrap();
                }
                let mut untouched = c.clone();
                let mut inputs = good_tick(5);
                edit(&mut inputs, bad);
                match c.step(5, &inputs) {
                    Err(ControllerError::NonFinite {
                        what: w,
                        tick,
                        value,
                    }) => {
                        assert_eq!(tick, 5, "{what}");
                        assert!(w.starts_with(field), "{what}: error names `{w}`");
                        assert!(
                            value.to_bits() == bad.to_bits() || (value.is_nan() && bad.is_nan()),
                            "{what}: error carries {value}"
                        );
                    }
                    other => panic!("{what}: expected NonFinite at tick 5, got {other:?}"),
                }
                let after = c.step(5, &good_tick(5)).unwrap();
                let reference = untouched.step(5, &good_tick(5)).unwrap();
                assert_eq!(
                    after, reference,
                    "{what}: a rejected tick changed the controller"
                );
                assert!(finite_command(&after), "{what}: {after:?}");
                tried += 1;
            }
        }
    }
    assert_eq!(tried, 2 * 22 * 3);
}
