//! Phase progression on constructed runs.

mod common;

use common::*;
use floe_supervisor::*;

fn phase_changes(outs: &[SupervisorOutputs]) -> Vec<(u64, Phase, Phase, PhaseCause)> {
    outs.iter()
        .flat_map(|o| &o.events)
        .filter_map(|e| match e {
            SupervisorEvent::PhaseChanged {
                tick,
                from,
                to,
                cause,
                ..
            } => Some((*tick, *from, *to, *cause)),
            _ => None,
        })
        .collect()
}

/// Descent → Survey → Return → Completed. The vehicle starts at the surface and descends 0.5 m
/// per tick (estimated depth 0.5·k), so it is within 1 m of the 10 m survey depth from tick 18
/// (9 m). Waypoints are reported at ticks 50, 100, 150; the last one switches to Return (direct
/// route to the launch point). The vehicle is back at the launch point from tick 200; the home
/// check runs in a tick that started in Return, so the run completes at tick 200.
#[test]
fn descent_survey_return_completed() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        1000,
        |k, i| {
            let depth = (0.5 * k as f64).min(10.0);
            i.truth.depth_m = depth;
            i.truth.position_ned_m[2] = depth;
            i.estimate.position_ned_m[2] = depth;
            i.controller.waypoints_reached = match k {
                50 => vec![0],
                100 => vec![1],
                150 => vec![2],
                _ => vec![],
            };
            if k >= 200 {
                i.estimate.position_ned_m = [0.0, 0.0, 10.0];
                i.truth.position_ned_m = [0.0, 0.0, 10.0];
            }
        },
        |_| false,
    );
    assert_eq!(
        phase_changes(&outs),
        vec![
            (
                18,
                Phase::Descent,
                Phase::Survey,
                PhaseCause::SurveyDepthReached
            ),
            (
                150,
                Phase::Survey,
                Phase::Return,
                PhaseCause::LastWaypointReached
            ),
            (
                200,
                Phase::Return,
                Phase::Completed,
                PhaseCause::BackAtLaunch
            ),
        ]
    );
    assert_eq!(outs[17].command.phase, Phase::Descent);
    assert_eq!(outs[18].command.phase, Phase::Survey);
    assert!(outs[149].command.return_waypoints_ne_m.is_empty());
    assert_eq!(outs[150].command.return_waypoints_ne_m, vec![[0.0, 0.0]]);
    let last = outs.last().unwrap();
    assert_eq!(last.tick, 200);
    assert!(last.end_of_run);
    assert_eq!(
        last.outcome,
        Some(MissionOutcome::Completed {
            end: EndCause::BackAtLaunch
        })
    );
    let m = sup.metrics();
    assert_eq!(m.phase, Phase::Completed);
    assert_eq!(
        m.waypoints_reached
            .iter()
            .map(|w| w.index)
            .collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    // Phase in force per tick: Descent 0..=18, Survey 19..=150, Return 151..=200.
    assert_eq!(m.phase_times.descent_s, 19.0 * DT);
    assert_eq!(m.phase_times.survey_s, 132.0 * DT);
    assert_eq!(m.phase_times.return_s, 50.0 * DT);
    assert!(matches!(
        sup.step(201, &base(201)),
        Err(SupervisorError::RunEnded { ended_at: 200, .. })
    ));
}

/// Without a last waypoint, the run ends at tick N = duration_s/dt_s = 1000, Completed.
#[test]
fn duration_reached_completes() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(&mut sup, 2000, |_, _| {}, |_| false);
    let last = outs.last().unwrap();
    assert_eq!(last.tick, 1000);
    assert_eq!(
        last.outcome,
        Some(MissionOutcome::Completed {
            end: EndCause::DurationReached
        })
    );
    assert_eq!(last.command.phase, Phase::Completed);
}

/// The thesis mission (Δt = 0.04 s, 1000 s) ends at tick 25 000.
#[test]
fn thesis_mission_duration_in_ticks() {
    assert_eq!(MissionPlan::thesis(15.0).duration_ticks(), 25_000);
}

/// A descent that never reaches the survey depth switches to Survey at the time limit
/// (5 s = 50 ticks).
#[test]
fn descent_time_limit() {
    let mut c = cfg();
    c.phases.descent_time_limit_s = 5.0;
    let mut sup = Supervisor::new(&c, &plan()).unwrap();
    let outs = run(
        &mut sup,
        100,
        |_, i| i.estimate.position_ned_m[2] = 2.0,
        |_| false,
    );
    assert_eq!(
        phase_changes(&outs),
        vec![(
            50,
            Phase::Descent,
            Phase::Survey,
            PhaseCause::DescentTimeLimit
        )]
    );
}

/// An altitude-referenced survey also ends the descent when the measured altitude is within tolerance.
#[test]
fn descent_ends_on_survey_altitude() {
    let mut p = plan();
    p.survey_altitude_m = Some(4.0);
    let mut sup = Supervisor::new(&cfg(), &p).unwrap();
    let outs = run(
        &mut sup,
        100,
        |k, i| {
            i.estimate.position_ned_m[2] = 2.0;
            i.estimate.altitude_m = Some(if k >= 30 { 4.5 } else { 8.0 });
        },
        |_| false,
    );
    assert_eq!(
        phase_changes(&outs),
        vec![(
            30,
            Phase::Descent,
            Phase::Survey,
            PhaseCause::SurveyDepthReached
        )]
    );
}

/// The last waypoint reached during Descent switches to Return as soon as Descent ends, same tick.
#[test]
fn last_waypoint_during_descent() {
    let mut sup = Supervisor::new(&cfg(), &plan()).unwrap();
    let outs = run(
        &mut sup,
        100,
        |k, i| {
            i.estimate.position_ned_m[2] = if k >= 20 { 10.0 } else { 2.0 };
            if k == 5 {
                i.controller.waypoints_reached = vec![0, 1, 2];
            }
        },
        |_| false,
    );
    assert_eq!(
        phase_changes(&outs),
        vec![
            (
                20,
                Phase::Descent,
                Phase::Survey,
                PhaseCause::SurveyDepthReached
            ),
            (
                20,
                Phase::Survey,
                Phase::Return,
                PhaseCause::LastWaypointReached
            ),
        ]
    );
}

/// With return_route = retrace, the Return route is the track reversed, and progress along it is
/// tracked against the estimate (R_acc = 10 m).
#[test]
fn retrace_return_route_and_progress() {
    let mut c = cfg();
    c.phases.return_route = ReturnRoute::Retrace;
    let mut sup = Supervisor::new(&c, &plan()).unwrap();
    let outs = run(
        &mut sup,
        100,
        |k, i| {
            if k == 10 {
                i.controller.waypoints_reached = vec![0, 1, 2];
            }
            if k >= 20 {
                // 5 m from waypoint 2 = (0, 100): the first route point.
                i.estimate.position_ned_m = [5.0, 100.0, 10.0];
            }
        },
        |_| false,
    );
    assert_eq!(
        outs[10].command.return_waypoints_ne_m,
        vec![[0.0, 100.0], [100.0, 100.0], [100.0, 0.0], [0.0, 0.0]]
    );
    assert_eq!(outs[19].command.return_next_index, 0);
    assert_eq!(outs[20].command.return_next_index, 1);
}

/// The thesis mission at its own tick (Δt = 0.04 s, 1000 s, 13 waypoints, thesis config), nominal
/// inputs: the run ends Completed at tick N = 25 000, and the hotel energy is exactly the hotel
/// load over the ticks stepped, 15 W × 25 001 × 0.04 s (tolerance 1e-6 Wh for 25 001 additions).
#[test]
fn thesis_mission_nominal_run() {
    let plan = MissionPlan::thesis(15.0);
    let mut sup = Supervisor::new(&SupervisorConfig::thesis(), &plan).unwrap();
    let mut last = None;
    for tick in 0..30_000u64 {
        let mut i = base(tick);
        i.truth.t_s = tick as f64 * plan.dt_s;
        i.estimate.position_ned_m = [150.0, 150.0, 15.0];
        i.truth.position_ned_m = [150.0, 150.0, 15.0];
        let o = sup.step(tick, &i).unwrap();
        if o.end_of_run {
            last = Some(o);
            break;
        }
    }
    let last = last.expect("the run ends");
    assert_eq!(last.tick, 25_000);
    assert_eq!(
        last.outcome,
        Some(MissionOutcome::Completed {
            end: EndCause::DurationReached
        })
    );
    let m = sup.metrics();
    let hotel_wh = 15.0 * 25_001.0 * 0.04 / 3600.0;
    assert!((m.battery.hotel_used_wh - hotel_wh).abs() < 1e-6);
    assert_eq!(m.waypoints_total, 13);
}
