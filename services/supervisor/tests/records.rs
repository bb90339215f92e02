//! Low-radiance log, battery energy balance, metrics, input errors and configuration.

mod common;

use common::*;
use floe_supervisor::*;

fn closed_intervals(outs: &[SupervisorOutputs]) -> Vec<LowRadianceInterval> {
    outs.iter()
        .flat_map(|o| &o.events)
        .filter_map(|e| match e {
            SupervisorEvent::LowRadianceIntervalClosed(i) => Some(i.clone()),
            _ => None,
        })
        .collect()
}

/// Intervals of L < L_min = 35: low at ticks 10..=19, and at 30..=34 with a missing sample at 32
/// (a gap does not close an interval) and a NaN at 33 (not a sample); L = 35 exactly is not low.
/// Start/end are the first/last low sample; duration = (end − start + 1)·Δt; the estimated
/// position moves 1 m north per tick so the logged positions identify the ticks.
#[test]
fn low_radiance_intervals_are_logged_with_times_and_positions() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let radiance = |k: u64| -> Option<f64> {
        match k {
            10..=19 => Some(20.0 + k as f64), // 30..39 → low only below 35: ticks 10..=14
            30 | 31 | 34 => Some(10.0),
            32 => None,
            33 => Some(f64::NAN),
            35 => Some(35.0),
            _ => Some(50.0),
        }
    };
    let outs = run(
        &mut sup,
        60,
        |k, i| {
            i.uhi_radiance_w_m2_sr_nm = radiance(k);
            i.estimate.position_ned_m = [50.0 + k as f64, 0.0, 10.0];
            i.truth.position_ned_m = [50.0 + k as f64, 0.5, 10.0];
        },
        |_| false,
    );
    let got = closed_intervals(&outs);
    assert_eq!(got.len(), 2, "{got:#?}");
    let (a, b) = (&got[0], &got[1]);
    assert_eq!((a.start_tick, a.end_tick, a.samples), (10, 14, 5));
    assert_eq!(a.start_t_s, 10.0 * DT);
    assert_eq!(a.end_t_s, 14.0 * DT);
    assert_eq!(a.duration_s, 5.0 * DT);
    assert_eq!(a.start_position_est_ned_m, [60.0, 0.0, 10.0]);
    assert_eq!(a.end_position_est_ned_m, [64.0, 0.0, 10.0]);
    assert_eq!(a.end_position_true_ned_m, [64.0, 0.5, 10.0]);
    assert_eq!(a.min_radiance_w_m2_sr_nm, 30.0);
    assert_eq!(a.mean_radiance_w_m2_sr_nm, 32.0); // (30+31+32+33+34)/5
    assert_eq!(a.closed_by, IntervalEnd::RadianceRecovered);
    assert_eq!(a.phase, Phase::Survey);
    assert_eq!((b.start_tick, b.end_tick, b.samples), (30, 34, 3));
    assert_eq!(b.duration_s, 5.0 * DT);
    assert_eq!(b.mean_radiance_w_m2_sr_nm, 10.0);
    // Closed by the sample of tick 15 and of tick 35 (L = 35 is not low).
    let closed_at: Vec<u64> = outs
        .iter()
        .filter(|o| {
            o.events
                .iter()
                .any(|e| matches!(e, SupervisorEvent::LowRadianceIntervalClosed(_)))
        })
        .map(|o| o.tick)
        .collect();
    assert_eq!(closed_at, vec![15, 35]);
    let m = sup.metrics();
    assert_eq!(m.low_radiance_intervals, got);
    assert_eq!(m.radiance_non_finite_samples, 1);
}

/// A phase change closes the open interval (each interval lies in one phase), and so does the end.
#[test]
fn low_radiance_interval_closed_by_phase_change_and_end() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        2000,
        |k, i| {
            i.uhi_radiance_w_m2_sr_nm = Some(if k >= 40 { 1.0 } else { 50.0 });
            if k == 60 {
                i.controller.waypoints_reached = vec![2];
            }
        },
        |_| false,
    );
    let got = closed_intervals(&outs);
    assert_eq!(got.len(), 2);
    assert_eq!(
        (got[0].phase, got[0].start_tick, got[0].end_tick),
        (Phase::Survey, 40, 60)
    );
    assert_eq!(got[0].closed_by, IntervalEnd::PhaseChange);
    assert_eq!(
        (got[1].phase, got[1].start_tick, got[1].end_tick),
        (Phase::Return, 61, 1000)
    );
    assert_eq!(got[1].closed_by, IntervalEnd::EndOfRun);
}

/// Energy balance (battery module doc): E_k = s₀·C_J − Σ (E_prop + P_hotel·Δt).
/// C = 1 Wh = 3600 J, P_hotel = 10 W, Δt = 0.1 s, E_prop = 0.7 J/tick: 1.7 J per tick.
/// - after n ticks: E = 3600 − 1.7 n, SoC = E/3600, used = 1.7 n / 3600 Wh;
/// - warning 0.5: first n with 3600 − 1.7 n < 1800 ⇒ n > 1058.8 ⇒ n = 1059, tick 1058;
/// - reserve f_res = 0.3, no return term: E < 1080 ⇒ n > 1482.35 ⇒ n = 1483, tick 1482.
///
/// Tolerance 1e-9 J: 1.7 is not exact in binary and 1500 additions round.
#[test]
fn battery_energy_balance() {
    let mut c = cfg();
    c.battery.capacity_wh = 1.0;
    c.battery.hotel_load_w = 10.0;
    c.battery.reserve_fraction = 0.3;
    c.battery.return_energy_factor = 0.0;
    c.battery.warning_state_of_charge = vec![0.5];
    let mut p = plan();
    p.duration_s = 200.0;
    let mut sup = Supervisor::new(&c, &p).unwrap();
    let outs = run(
        &mut sup,
        2000,
        |_, i| i.truth.energy_drawn_j = 0.7,
        has_abort,
    );
    let n = outs.len() as f64;
    let m = sup.metrics();
    let e = 3600.0 - 1.7 * n;
    assert!((m.battery.remaining_wh * 3600.0 - e).abs() < 1e-9);
    assert!((m.battery.state_of_charge - e / 3600.0).abs() < 1e-12);
    assert!((m.energy_used_wh - 1.7 * n / 3600.0).abs() < 1e-12);
    assert!((m.battery.propulsion_used_wh - 0.7 * n / 3600.0).abs() < 1e-12);
    let warning_tick = outs
        .iter()
        .find(|o| {
            o.events.iter().any(
                |e| matches!(e, SupervisorEvent::BatteryWarning { level, .. } if *level == 0.5),
            )
        })
        .map(|o| o.tick);
    assert_eq!(warning_tick, Some(1058));
    let (tick, reason, _) = first_abort(&outs).unwrap();
    assert_eq!(tick, 1482);
    match reason {
        AbortReason::LowBattery {
            required_wh,
            remaining_wh,
            ..
        } => {
            assert!((required_wh - 0.3).abs() < 1e-12);
            assert!(remaining_wh < required_wh);
        }
        other => panic!("{other:?}"),
    }
}

/// Return term: E_req = f_res·C_J + k_ret·(L/v_ret)·(P_hotel + P̄_prop). The estimate is at
/// N = 100 m with no waypoint reached, so the route home is the launch point: L = 100 m; with
/// v_ret = 1 m/s, k_ret = 1, P_hotel = 10 W and P̄_prop = 0.7 J / 0.1 s = 7 W:
/// E_req = 1080 + 100·17 = 2780 J; 3600 − 1.7 n < 2780 ⇒ n > 482.35 ⇒ n = 483, tick 482.
#[test]
fn battery_reserve_includes_the_way_home() {
    let mut c = cfg();
    c.battery.capacity_wh = 1.0;
    c.battery.hotel_load_w = 10.0;
    c.battery.reserve_fraction = 0.3;
    c.battery.return_energy_factor = 1.0;
    c.battery.return_speed_mps = 1.0;
    let mut sup = Supervisor::new(&c, &plan()).unwrap();
    let outs = run(
        &mut sup,
        1000,
        |_, i| {
            i.truth.energy_drawn_j = 0.7;
            i.estimate.position_ned_m = [100.0, 0.0, 10.0];
        },
        has_abort,
    );
    let (tick, reason, detail) = first_abort(&outs).unwrap();
    assert_eq!(tick, 482, "{detail}");
    match reason {
        AbortReason::LowBattery {
            required_wh,
            route_length_m,
            ..
        } => {
            assert_eq!(route_length_m, 100.0);
            assert!((required_wh * 3600.0 - 2780.0).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
}

/// An empty battery ends the run: low-battery abort (if none yet) and end cause BatteryDepleted.
/// C = 1 Wh, 1.7 J/tick, no reserve: E ≤ 0 ⇒ n ≥ 2117.6 ⇒ n = 2118, tick 2117.
#[test]
fn battery_depletion_ends_the_run() {
    let mut c = cfg();
    c.battery.capacity_wh = 1.0;
    c.battery.hotel_load_w = 10.0;
    c.battery.reserve_fraction = 0.0;
    c.battery.return_energy_factor = 0.0;
    let mut p = plan();
    p.duration_s = 300.0;
    let mut sup = Supervisor::new(&c, &p).unwrap();
    let outs = run(
        &mut sup,
        5000,
        |_, i| i.truth.energy_drawn_j = 0.7,
        |_| false,
    );
    let last = outs.last().unwrap();
    assert_eq!(last.tick, 2117);
    assert!(last.end_of_run);
    assert!(matches!(
        last.outcome,
        Some(MissionOutcome::Aborted {
            reason: AbortReason::LowBattery { .. },
            end: EndCause::BatteryDepleted
        })
    ));
    assert_eq!(sup.metrics().battery.state_of_charge, 0.0);
}

/// Metrics on a 5-tick constructed sequence (tick 0 is Descent, ticks 1..=4 Survey):
/// - true altitude [5, 4, 6, none, 3] ⇒ min 3, mean (5+4+6+3)/4 = 4.5; Survey mean (4+6+3)/3;
/// - radiance [50, 30, 50, none, 35], L_min = 35, Survey ticks 1..=4 ⇒ 3 samples, 2 with L ≥ 35;
/// - drift: p̂ − p = (3, 4) at tick 2 (5 m), (0, 1) at the last tick ⇒ max 5, final 1, mean 6/5;
/// - energy: 2 J propulsion per tick + 15 W hotel × 0.1 s ⇒ 3.5 J/tick, 17.5 J = 17.5/3600 Wh;
/// - one waypoint, one collision.
#[test]
fn metrics_on_a_small_sequence() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let altitude = [Some(5.0), Some(4.0), Some(6.0), None, Some(3.0)];
    let radiance = [Some(50.0), Some(30.0), Some(50.0), None, Some(35.0)];
    let outs = run(
        &mut sup,
        5,
        |k, i| {
            let k = k as usize;
            i.truth.altitude_m = altitude[k];
            i.uhi_radiance_w_m2_sr_nm = radiance[k];
            i.truth.energy_drawn_j = 2.0;
            if k == 2 {
                i.estimate.position_ned_m = [53.0, 4.0, 10.0];
                i.controller.waypoints_reached = vec![0];
            }
            if k == 4 {
                i.estimate.position_ned_m = [50.0, 1.0, 10.0];
                // In the last tick, so the abort it raises does not shorten the Survey.
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 10.0],
                    impact_speed_mps: 0.1,
                });
            }
        },
        |_| false,
    );
    assert_eq!(outs.len(), 5);
    let m = sup.metrics();
    assert_eq!(m.ticks, 5);
    assert_eq!(m.altitude_true_min_m, Some(3.0));
    assert_eq!(m.altitude_true_mean_m, Some(4.5));
    assert!((m.survey_altitude_true_mean_m.unwrap() - 13.0 / 3.0).abs() < 1e-12);
    assert_eq!(m.survey_radiance_samples, 3);
    assert!((m.survey_radiance_ok_share.unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(m.drift_horizontal_max_m, Some(5.0));
    assert_eq!(m.drift_horizontal_final_m, Some(1.0));
    assert!((m.drift_horizontal_mean_m.unwrap() - 1.2).abs() < 1e-12);
    assert!((m.energy_used_wh - 17.5 / 3600.0).abs() < 1e-15);
    assert_eq!(m.waypoints_reached.len(), 1);
    assert_eq!(m.waypoints_reached[0].tick, 2);
    assert_eq!(m.collisions, 1);
    assert_eq!(m.phase_times.descent_s, DT);
    assert_eq!(m.controller_mode_times.uhi_altitude_s, 5.0 * DT);
    // The report serializes and reads back unchanged.
    let json = serde_json::to_string(&m).unwrap();
    let back: MissionMetrics = serde_json::from_str(&json).unwrap();
    assert_eq!(back, m);
}

/// NaN, +inf and −inf in every numeric non-sensor input (issue 11) is a typed error naming the
/// input and the tick; a rejected tick leaves the supervisor unchanged (the same tick can be
/// stepped again and gives the output of a copy that never saw the bad one).
#[test]
fn non_finite_inputs_are_typed_errors() {
    type Mutate = fn(&mut SupervisorInputs, f64);
    let cases: Vec<(&str, Mutate)> = vec![
        ("truth.t_s", |i, v| i.truth.t_s = v),
        ("truth.position_ned_m[0]", |i, v| {
            i.truth.position_ned_m[0] = v
        }),
        ("truth.position_ned_m[1]", |i, v| {
            i.truth.position_ned_m[1] = v
        }),
        ("truth.position_ned_m[2]", |i, v| {
            i.truth.position_ned_m[2] = v
        }),
        ("truth.depth_m", |i, v| i.truth.depth_m = v),
        ("truth.altitude_m", |i, v| i.truth.altitude_m = Some(v)),
        ("truth.ice_draft_m", |i, v| i.truth.ice_draft_m = v),
        ("truth.speed_mps", |i, v| i.truth.speed_mps = v),
        ("truth.collisions[0].position_ned_m[0]", |i, v| {
            i.truth.collisions.push(CollisionEvent {
                position_ned_m: [v, 50.0, 9.0],
                impact_speed_mps: 0.2,
            })
        }),
        ("truth.collisions[0].position_ned_m[2]", |i, v| {
            i.truth.collisions.push(CollisionEvent {
                position_ned_m: [300.0, 50.0, v],
                impact_speed_mps: 0.2,
            })
        }),
        ("truth.collisions[0].impact_speed_mps", |i, v| {
            i.truth.collisions.push(CollisionEvent {
                position_ned_m: [0.0; 3],
                impact_speed_mps: v,
            })
        }),
        ("truth.energy_drawn_j", |i, v| i.truth.energy_drawn_j = v),
        ("estimate.position_ned_m[0]", |i, v| {
            i.estimate.position_ned_m[0] = v
        }),
        ("estimate.position_ned_m[1]", |i, v| {
            i.estimate.position_ned_m[1] = v
        }),
        ("estimate.position_ned_m[2]", |i, v| {
            i.estimate.position_ned_m[2] = v
        }),
        ("estimate.altitude_m", |i, v| {
            i.estimate.altitude_m = Some(v)
        }),
    ];
    let mut tried = 0;
    for (what, mutate) in &cases {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
            sup.step(0, &base(0)).unwrap();
            let mut untouched = sup.clone();
            let mut input = base(1);
            mutate(&mut input, bad);
            match sup.step(1, &input) {
                Err(SupervisorError::NonFinite {
                    tick: 1, what: w, ..
                }) => assert_eq!(&w, what, "{what} = {bad}"),
                other => panic!("{what} = {bad}: {other:?}"),
            }
            assert_eq!(
                sup.step(1, &base(1)).unwrap(),
                untouched.step(1, &base(1)).unwrap(),
                "{what} = {bad}: state changed by a rejected tick"
            );
            tried += 1;
        }
    }
    assert_eq!(tried, 16 * 3);
}

/// NaN inside sensor samples and the radiance is the hardware-failure signal, not an error.
#[test]
fn non_finite_sensor_values_are_not_errors() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let mut i = base(0);
    i.sensors.dvl = Some(vec![f64::NAN, 1.0, f64::INFINITY]);
    i.uhi_radiance_w_m2_sr_nm = Some(f64::NAN);
    assert!(sup.step(0, &i).is_ok());
}

/// Other bad inputs: range errors, ticks out of order, a clock mismatch.
#[test]
fn invalid_inputs_are_typed_errors() {
    type Mutate = fn(&mut SupervisorInputs);
    let cases: Vec<(&str, Mutate)> = vec![
        ("truth.energy_drawn_j", |i| i.truth.energy_drawn_j = -1.0),
        ("truth.ice_draft_m", |i| i.truth.ice_draft_m = -0.5),
        ("truth.speed_mps", |i| i.truth.speed_mps = -0.1),
        ("sensors.dvl", |i| i.sensors.dvl = Some(vec![])),
        ("controller.waypoints_reached", |i| {
            i.controller.waypoints_reached = vec![3]
        }),
    ];
    for (what, mutate) in cases {
        let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
        let mut bad = base(0);
        mutate(&mut bad);
        match sup.step(0, &bad) {
            Err(SupervisorError::InvalidInput {
                tick: 0, what: w, ..
            }) => assert_eq!(w, what),
            other => panic!("{what}: {other:?}"),
        }
    }
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    assert_eq!(
        sup.step(1, &base(1)),
        Err(SupervisorError::TickOutOfOrder {
            expected: 0,
            got: 1
        })
    );
    let mut i = base(0);
    i.truth.t_s = 0.5;
    assert!(matches!(
        sup.step(0, &i),
        Err(SupervisorError::ClockMismatch { tick: 0, .. })
    ));
    // The plant may stamp the end of its step, one tick later: accepted.
    let mut i = base(0);
    i.truth.t_s = DT;
    assert!(sup.step(0, &i).is_ok());
    let bad = ExternalAbort::LossOfContact {
        tick: 3,
        participant: "plant".into(),
        silence_s: f64::NAN,
    };
    assert!(matches!(
        sup.abort_external(bad),
        Err(SupervisorError::NonFinite { tick: 3, .. })
    ));
}

/// The thesis configuration is valid and every field check names the field, value and range.
#[test]
fn config_validation_names_the_field() {
    assert!(SupervisorConfig::thesis().validate().is_ok());
    assert!(MissionPlan::thesis(10.0).validate().is_ok());
    type Mutate = fn(&mut SupervisorConfig);
    let cases: Vec<(Mutate, &str)> = vec![
        (
            |c| c.battery.capacity_wh = -1.0,
            "supervisor.battery.capacity_wh = -1: expected > 0 Wh",
        ),
        (
            |c| c.battery.reserve_fraction = 1.0,
            "supervisor.battery.reserve_fraction = 1: expected in [0, 1)",
        ),
        (
            |c| c.battery.initial_state_of_charge = 0.0,
            "supervisor.battery.initial_state_of_charge = 0",
        ),
        (
            |c| c.battery.warning_state_of_charge = vec![0.5, 1.5],
            "supervisor.battery.warning_state_of_charge[1] = 1.5",
        ),
        (
            |c| c.sensors.dvl.silent_timeout_s = Some(-1.0),
            "supervisor.sensors.dvl.silent_timeout_s = -1: expected >= 0 s",
        ),
        (
            |c| c.aborts.max_depth_m = f64::NAN,
            "supervisor.aborts.max_depth_m = NaN: expected > 0 m",
        ),
        (
            |c| c.phases.home_acceptance_radius_m = 0.0,
            "supervisor.phases.home_acceptance_radius_m = 0",
        ),
        (
            |c| c.radiance.l_min_w_m2_sr_nm = f64::INFINITY,
            "supervisor.radiance.l_min_w_m2_sr_nm = inf",
        ),
    ];
    for (mutate, text) in cases {
        let mut c = cfg();
        mutate(&mut c);
        let err = Supervisor::new(&c, &plan()).unwrap_err().to_string();
        assert!(err.contains(text), "{err:?} lacks {text:?}");
    }
    type MutatePlan = fn(&mut MissionPlan);
    let plans: Vec<(MutatePlan, &str)> = vec![
        (
            |p| p.waypoints_ne_m.clear(),
            "mission.waypoints_ne_m = []: expected at least one waypoint",
        ),
        (
            |p| p.duration_s = 100.05,
            "mission.duration_s = 100.05: expected a whole number of ticks",
        ),
        (|p| p.dt_s = 0.0, "mission.dt_s = 0: expected > 0 s"),
        (
            |p| p.launch_ned_m[2] = f64::NAN,
            "mission.launch_ned_m[2] = NaN",
        ),
    ];
    for (mutate, text) in plans {
        let mut p = plan();
        mutate(&mut p);
        let err = Supervisor::new(&cfg(), &p).unwrap_err().to_string();
        assert!(err.contains(text), "{err:?} lacks {text:?}");
    }
}

/// The config reads from JSON and rejects unknown fields.
#[test]
fn config_serde_round_trip_and_unknown_fields() {
    let c = SupervisorConfig::thesis();
    let json = serde_json::to_string(&c).unwrap();
    let back: SupervisorConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, c);
    let bad = json.replacen("\"stop_on_collision\"", "\"stop_on_colision\"", 1);
    let err = serde_json::from_str::<SupervisorConfig>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("stop_on_colision"), "{err}");
}

/// Same inputs, same outputs (no hidden state, no clock).
#[test]
fn deterministic() {
    let go = || {
        let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
        let outs = run(
            &mut sup,
            300,
            |k, i| {
                i.uhi_radiance_w_m2_sr_nm = Some(30.0 + (k % 17) as f64);
                i.truth.energy_drawn_j = 0.3;
                if k > 100 {
                    i.sensors.dvl = None;
                }
            },
            |_| false,
        );
        (outs, sup.metrics())
    };
    assert_eq!(go(), go());
}

/// Outputs and the report encode with the bus codec (bincode 2, serde, fixed-int little-endian)
/// and decode unchanged.
#[test]
fn outputs_and_report_round_trip_through_bincode() {
    let codec = bincode::config::standard()
        .with_fixed_int_encoding()
        .with_little_endian();
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        100,
        |k, i| {
            i.uhi_radiance_w_m2_sr_nm = Some(if k % 20 < 5 { 10.0 } else { 50.0 });
            if k == 60 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 10.0],
                    impact_speed_mps: 0.2,
                })
            }
        },
        |_| false,
    );
    for o in &outs {
        let bytes = bincode::serde::encode_to_vec(o, codec).unwrap();
        let (back, _): (SupervisorOutputs, usize) =
            bincode::serde::decode_from_slice(&bytes, codec).unwrap();
        assert_eq!(&back, o);
    }
    let m = sup.metrics();
    let bytes = bincode::serde::encode_to_vec(&m, codec).unwrap();
    let (back, _): (MissionMetrics, usize) =
        bincode::serde::decode_from_slice(&bytes, codec).unwrap();
    assert_eq!(back, m);
}
