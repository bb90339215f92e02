//! Shared test fixtures: a small mission and nominal inputs.
#![allow(dead_code)]

use floe_supervisor::*;

/// Tick of the test missions, s (coarser than the 0.04 s default to keep tick arithmetic readable).
pub const DT: f64 = 0.1;

/// Three waypoints, launch at the origin at 10 m, 100 s.
pub fn plan() -> MissionPlan {
    MissionPlan {
        waypoints_ne_m: vec![[100.0, 0.0], [100.0, 100.0], [0.0, 100.0]],
        launch_ned_m: [0.0, 0.0, 10.0],
        survey_depth_m: 10.0,
        survey_altitude_m: None,
        duration_s: 100.0,
        dt_s: DT,
    }
}

pub fn cfg() -> SupervisorConfig {
    SupervisorConfig::thesis()
}

/// Nominal inputs at `tick`: 50 m north of the launch point (outside its 10 m radius) at the
/// survey depth, 5 m below 5 m of ice, moving at 1.3 m/s, every monitored sensor sending a
/// changing sample, radiance 40 (above L_min = 35), no energy drawn.
pub fn base(tick: u64) -> SupervisorInputs {
    let p = [50.0, 0.0, 10.0];
    let sample = || Some(vec![tick as f64, 1.0]);
    SupervisorInputs {
        truth: TruthSummary {
            t_s: tick as f64 * DT,
            position_ned_m: p,
            depth_m: 10.0,
            altitude_m: Some(5.0),
            ice_draft_m: 5.0,
            speed_mps: 1.3,
            collisions: vec![],
            energy_drawn_j: 0.0,
        },
        estimate: EstimateSummary {
            position_ned_m: p,
            altitude_m: Some(5.0),
        },
        sensors: SensorArrivals {
            pressure: sample(),
            compass: sample(),
            dvl: sample(),
            gyro: sample(),
            accelerometer: sample(),
            usbl: None,
            gps: None,
            uhi: sample(),
        },
        uhi_radiance_w_m2_sr_nm: Some(40.0),
        controller: ControllerSummary {
            waypoints_reached: vec![],
            active_waypoint: Some(0),
            altitude_conflict: false,
            mode: ControllerMode::UhiAltitude,
        },
    }
}

/// Step `sup` from tick 0 while `until` is false for the outputs, at most `max_ticks` ticks,
/// with inputs `base(tick)` modified by `modify`. Returns every output.
pub fn run(
    sup: &mut Supervisor,
    max_ticks: u64,
    mut modify: impl FnMut(u64, &mut SupervisorInputs),
    until: impl Fn(&SupervisorOutputs) -> bool,
) -> Vec<SupervisorOutputs> {
    let mut outs = Vec::new();
    for tick in 0..max_ticks {
        let mut i = base(tick);
        modify(tick, &mut i);
        let o = sup.step(tick, &i).expect("step");
        let stop = until(&o) || o.end_of_run;
        outs.push(o);
        if stop {
            break;
        }
    }
    outs
}

/// The first AbortRaised event in `outs`: (tick, reason, detail).
pub fn first_abort(outs: &[SupervisorOutputs]) -> Option<(u64, AbortReason, String)> {
    outs.iter()
        .flat_map(|o| o.events.iter())
        .find_map(|e| match e {
            SupervisorEvent::AbortRaised {
                tick,
                reason,
                detail,
                ..
            } => Some((*tick, reason.clone(), detail.clone())),
            _ => None,
        })
}

pub fn has_abort(o: &SupervisorOutputs) -> bool {
    o.events
        .iter()
        .any(|e| matches!(e, SupervisorEvent::AbortRaised { .. }))
}
