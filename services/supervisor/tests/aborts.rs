//! Each abort cause, provoked by constructed inputs, ends in the documented abort with its reason,
//! at the tick derived from the timeout rule (a condition starting at tick s fails at the first
//! tick k with k − s > ⌈T/Δt⌉; Δt = 0.1 s here).

mod common;

use common::*;
use floe_supervisor::*;

struct Case {
    name: &'static str,
    cfg: fn(&mut SupervisorConfig),
    input: fn(u64, &mut SupervisorInputs),
    external: Option<(u64, ExternalAbort)>,
    kind: &'static str,
    tick: u64,
    detail: &'static [&'static str],
}

fn no_cfg(_: &mut SupervisorConfig) {}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "collision at tick 20",
            cfg: no_cfg,
            input: |k, i| {
                if k == 20 {
                    i.truth.collisions.push(CollisionEvent {
                        position_ned_m: [50.0, 0.0, 10.0],
                        impact_speed_mps: 0.8,
                    })
                }
            },
            external: None,
            kind: "collision",
            tick: 20,
            detail: &["collision at tick 20", "N 50.00", "0.800 m/s"],
        },
        Case {
            // Last DVL sample at tick 9; silent timeout 3 s = 30 ticks: k − 9 > 30 → k = 40.
            name: "dvl silent",
            cfg: no_cfg,
            input: |k, i| {
                if k >= 10 {
                    i.sensors.dvl = None
                }
            },
            external: None,
            kind: "hardware_failure",
            tick: 40,
            detail: &[
                "sensor dvl",
                "silent for 3.100 s",
                "last sample at tick 9",
                "timeout 3 s",
            ],
        },
        Case {
            // A sensor that never sends: silent since tick 0, k − 0 > 20 (gyro 2 s) → k = 21.
            name: "gyro never sends",
            cfg: no_cfg,
            input: |_, i| i.sensors.gyro = None,
            external: None,
            kind: "hardware_failure",
            tick: 21,
            detail: &["sensor gyro", "no sample since the start"],
        },
        Case {
            // Compass values identical from tick 10 (tick 9 differed); frozen 5 s = 50 ticks: k = 61.
            name: "compass frozen while moving",
            cfg: no_cfg,
            input: |k, i| {
                if k >= 10 {
                    i.sensors.compass = Some(vec![1.25, -0.5])
                }
            },
            external: None,
            kind: "hardware_failure",
            tick: 61,
            detail: &["sensor compass", "frozen", "since tick 10", "timeout 5 s"],
        },
        Case {
            // NaN gyro samples from tick 10; non-finite timeout 1 s = 10 ticks: k = 21.
            name: "gyro NaN",
            cfg: no_cfg,
            input: |k, i| {
                if k >= 10 {
                    i.sensors.gyro = Some(vec![0.0, f64::NAN, 0.0])
                }
            },
            external: None,
            kind: "hardware_failure",
            tick: 21,
            detail: &["sensor gyro", "non-finite", "since tick 10"],
        },
        Case {
            // C = 0.1 Wh = 360 J, reserve 0.5 → 180 J, no return term, 1 J per tick, no hotel load:
            // E after tick k = 360 − (k + 1) < 180 ⇔ k + 1 > 180 → k = 180.
            name: "low battery (simple reserve)",
            cfg: |c| {
                c.battery.capacity_wh = 0.1;
                c.battery.reserve_fraction = 0.5;
                c.battery.return_energy_factor = 0.0;
                c.battery.hotel_load_w = 0.0;
            },
            input: |_, i| i.truth.energy_drawn_j = 1.0,
            external: None,
            kind: "low_battery",
            tick: 180,
            detail: &["low battery at tick 180", "0.050 Wh needed"],
        },
        Case {
            // Conflict from tick 30 (Survey from tick 1); limit 2 s = 20 ticks → k = 51.
            name: "L_min / a_des^min conflict",
            cfg: |c| c.aborts.conflict_time_limit_s = 2.0,
            input: |k, i| i.controller.altitude_conflict = k >= 30,
            external: None,
            kind: "radiance_altitude_conflict",
            tick: 51,
            detail: &["since tick 30", "limit 2 s"],
        },
        Case {
            // Conflict 30..=45, broken at 46, again from 47: the limit counts from 47 → k = 68.
            name: "interrupted conflict restarts the clock",
            cfg: |c| c.aborts.conflict_time_limit_s = 2.0,
            input: |k, i| i.controller.altitude_conflict = k >= 30 && k != 46,
            external: None,
            kind: "radiance_altitude_conflict",
            tick: 68,
            detail: &["since tick 47"],
        },
        Case {
            name: "loss of contact injected by the lead",
            cfg: no_cfg,
            input: |_, _| {},
            external: Some((
                15,
                ExternalAbort::LossOfContact {
                    tick: 15,
                    participant: "estimator".into(),
                    silence_s: 2.5,
                },
            )),
            kind: "loss_of_contact",
            tick: 15,
            detail: &["participant estimator", "2.500 s"],
        },
        Case {
            name: "topside abort injected by the lead",
            cfg: no_cfg,
            input: |_, _| {},
            external: Some((
                7,
                ExternalAbort::Topside {
                    tick: 7,
                    detail: "ice closing the hole".into(),
                },
            )),
            kind: "topside",
            tick: 7,
            detail: &["ice closing the hole"],
        },
    ]
}

#[test]
fn each_abort_cause_gives_its_documented_abort() {
    for case in cases() {
        let mut c = cfg();
        (case.cfg)(&mut c);
        let mut sup = Supervisor::new(&c, &plan()).unwrap();
        let mut outs = Vec::new();
        for tick in 0..1000 {
            if let Some((at, ext)) = &case.external {
                if *at == tick {
                    sup.abort_external(ext.clone()).unwrap();
                }
            }
            let mut i = base(tick);
            (case.input)(tick, &mut i);
            let o = sup.step(tick, &i).unwrap();
            let done = has_abort(&o);
            outs.push(o);
            if done {
                break;
            }
        }
        let (tick, reason, detail) =
            first_abort(&outs).unwrap_or_else(|| panic!("{}: no abort", case.name));
        assert_eq!(reason.kind(), case.kind, "{}: {detail}", case.name);
        assert_eq!(tick, case.tick, "{}: {detail}", case.name);
        assert_eq!(reason.tick(), case.tick, "{}", case.name);
        for part in case.detail {
            assert!(
                detail.contains(part),
                "{}: detail {detail:?} lacks {part:?}",
                case.name
            );
        }
        let last = outs.last().unwrap();
        assert_eq!(last.command.phase, Phase::Abort, "{}", case.name);
        assert_eq!(last.command.abort.as_ref(), Some(&reason), "{}", case.name);
        assert!(
            !last.end_of_run,
            "{}: an abort alone does not end the run",
            case.name
        );
        assert_eq!(sup.metrics().abort.unwrap().reason, reason, "{}", case.name);
    }
}

/// A sensor repeating itself while the vehicle does not move is not frozen.
#[test]
fn frozen_check_needs_motion() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        200,
        |_, i| {
            i.truth.speed_mps = 0.1; // below moving_speed_min_mps = 0.2
            i.sensors.compass = Some(vec![1.25]);
        },
        has_abort,
    );
    assert_eq!(outs.len(), 200);
    assert!(first_abort(&outs).is_none());
}

/// A collision with stop_on_collision = true is fatal: abort and end of run in the same tick.
#[test]
fn collision_is_fatal_with_stop_on_collision() {
    let mut c = cfg();
    c.aborts.stop_on_collision = true;
    let mut sup = Supervisor::new(&c, &plan()).unwrap();
    let outs = run(
        &mut sup,
        1000,
        |k, i| {
            if k == 20 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 5.0],
                    impact_speed_mps: 1.0,
                })
            }
        },
        |_| false,
    );
    let last = outs.last().unwrap();
    assert_eq!(last.tick, 20);
    assert!(last.end_of_run);
    match last.outcome.as_ref().unwrap() {
        MissionOutcome::Aborted {
            reason: AbortReason::Collision { tick: 20, .. },
            end: EndCause::FatalStop,
        } => {}
        other => panic!("unexpected outcome {other:?}"),
    }
    assert!(matches!(
        sup.step(21, &base(21)),
        Err(SupervisorError::RunEnded { ended_at: 20, .. })
    ));
}

/// After the abort, later causes are events and do not change the outcome; a collision during the
/// abort is counted.
#[test]
fn later_causes_are_reported_not_replacing_the_abort() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        300,
        |k, i| {
            if k == 20 || k == 100 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 5.0],
                    impact_speed_mps: 0.5,
                })
            }
            if k >= 50 {
                i.sensors.dvl = None;
            }
        },
        |_| false,
    );
    let m = sup.metrics();
    assert_eq!(m.collisions, 2);
    assert!(matches!(
        m.abort.as_ref().unwrap().reason,
        AbortReason::Collision { tick: 20, .. }
    ));
    let later: Vec<&str> = outs
        .iter()
        .flat_map(|o| &o.events)
        .filter_map(|e| match e {
            SupervisorEvent::AbortCauseWhileAborting { reason, .. } => Some(reason.kind()),
            _ => None,
        })
        .collect();
    // DVL silent from tick 50 (last sample 49) → tick 80; second collision at tick 100.
    assert_eq!(later, vec!["hardware_failure", "collision"]);
}

/// Abort manoeuvre: the target depth is below the deepest keel seen (+ margin), it never rises,
/// it follows a deeper keel met on the way home, and it is capped by max_depth_m with an event.
/// The route is the waypoints reached, reversed, then the launch point.
#[test]
fn abort_depth_below_deepest_keel_and_retrace_route() {
    let mut c = cfg();
    c.aborts.max_depth_m = 30.0;
    let margin = c.aborts.keel_margin_m;
    let mut sup = Supervisor::new(&c, &plan()).unwrap();
    let draft = |k: u64| match k {
        10 => 12.0, // deepest keel before the abort
        150 => 20.0,
        200 => 40.0,
        _ => 3.0,
    };
    let outs = run(
        &mut sup,
        300,
        |k, i| {
            i.truth.ice_draft_m = draft(k);
            if k == 30 {
                i.controller.waypoints_reached = vec![0];
            }
            if k == 60 {
                i.controller.waypoints_reached = vec![1];
            }
            if k == 100 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [100.0, 50.0, 10.0],
                    impact_speed_mps: 0.3,
                })
            }
        },
        |_| false,
    );
    let at = |k: usize| &outs[k].command;
    assert_eq!(at(99).phase, Phase::Survey);
    assert_eq!(at(100).phase, Phase::Abort);
    let d100 = at(100).abort_target_depth_m.unwrap();
    assert_eq!(d100, 12.0 + margin);
    assert!(d100 > 12.0, "below the deepest keel");
    assert_eq!(
        at(100).return_waypoints_ne_m,
        vec![[100.0, 100.0], [100.0, 0.0], [0.0, 0.0]]
    );
    // A deeper keel met during the abort pushes the target down; it never comes back up.
    assert_eq!(at(149).abort_target_depth_m, Some(12.0 + margin));
    assert_eq!(at(150).abort_target_depth_m, Some(20.0 + margin));
    assert_eq!(at(199).abort_target_depth_m, Some(20.0 + margin));
    // 40 m + 5 m > 30 m: capped, with one event.
    assert_eq!(at(200).abort_target_depth_m, Some(30.0));
    assert_eq!(at(250).abort_target_depth_m, Some(30.0));
    let capped: Vec<_> = outs
        .iter()
        .flat_map(|o| &o.events)
        .filter(|e| matches!(e, SupervisorEvent::AbortDepthCapped { .. }))
        .collect();
    assert_eq!(capped.len(), 1);
    assert_eq!(sup.metrics().deepest_keel_m, 40.0);
}

/// When the vehicle is already below the keel line, the abort does not make it climb.
#[test]
fn abort_depth_never_above_current_depth() {
    assert_eq!(abort_target_depth_m(3.0, 5.0, 15.0, 100.0), (15.0, false));
    assert_eq!(abort_target_depth_m(12.0, 5.0, 15.0, 100.0), (17.0, false));
    assert_eq!(abort_target_depth_m(98.0, 5.0, 15.0, 100.0), (100.0, true));
}

/// An abort raised during Return keeps the Return route and adds the abort depth.
#[test]
fn abort_during_return_keeps_return_route() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        200,
        |k, i| {
            if k == 10 {
                i.controller.waypoints_reached = vec![0, 1, 2];
            }
            if k == 50 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 10.0],
                    impact_speed_mps: 0.3,
                })
            }
        },
        |_| false,
    );
    assert_eq!(outs[10].command.phase, Phase::Return);
    assert_eq!(outs[10].command.return_waypoints_ne_m, vec![[0.0, 0.0]]);
    assert_eq!(outs[50].command.phase, Phase::Abort);
    assert_eq!(outs[50].command.return_waypoints_ne_m, vec![[0.0, 0.0]]);
    assert_eq!(outs[50].command.abort_target_depth_m, Some(10.0)); // max(5 + 5, 10)
}

/// After an abort the run ends when the vehicle is back within R_acc of the launch point.
#[test]
fn abort_ends_back_at_launch() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        1000,
        |k, i| {
            if k == 5 {
                i.truth.collisions.push(CollisionEvent {
                    position_ned_m: [50.0, 0.0, 10.0],
                    impact_speed_mps: 0.3,
                })
            }
            if k >= 40 {
                // 9 m from the launch point, inside R_acc = 10 m.
                i.estimate.position_ned_m = [9.0, 0.0, 10.0];
            }
        },
        |_| false,
    );
    let last = outs.last().unwrap();
    assert_eq!(last.tick, 40);
    assert!(last.end_of_run);
    assert_eq!(last.command.phase, Phase::Abort);
    assert!(matches!(
        last.outcome,
        Some(MissionOutcome::Aborted {
            end: EndCause::BackAtLaunch,
            ..
        })
    ));
}
