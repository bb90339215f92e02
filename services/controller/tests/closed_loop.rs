//! Closed-loop tests: the controller core against the plant core (floe-plant), no bus, truth as
//! the estimate ("perfect" mode). Loop order as in the simulation: plant(k) → controller(k) →
//! the command is applied by plant(k+1).

use floe_controller as ctl;
use floe_controller::{
    AltitudeSource, Controller, ControllerConfig, ControllerInitial, ControllerInputs,
    ControllerOutputs, MissionCommand, PitchController, StateEstimate, UhiSample,
};
use floe_plant::{ActuatorCommand, IceField, InitialState, Plant, PlantConfig, PlantOutputs};

/// Radiance model for the closed loop (not eq. 3.5: a smooth monotone stand-in so the fixed point
/// is known): L(a) = 35·exp(−0.3 (a − 6)), so L = L_min (Table 4.1: 35) exactly at a = 6 m.
fn radiance(altitude_m: f64) -> f64 {
    35.0 * (-0.3 * (altitude_m - 6.0)).exp()
}

struct Run {
    plant: Vec<PlantOutputs>,
    ctl: Vec<ControllerOutputs>,
}

/// Runs `seconds` of closed loop from `init` under `ice`.
fn run(
    cfg: &ControllerConfig,
    ice: IceField,
    init: InitialState,
    shaft0: f64,
    seconds: f64,
    uhi: bool,
) -> Run {
    let mut pcfg = PlantConfig::remus100_thesis();
    pcfg.draft_ahead_distance_m = Some(10.0);
    let mut plant = Plant::new(&pcfg, ice, init.clone()).expect("plant");
    let mut c = Controller::new(
        cfg,
        &ControllerInitial {
            start_ne_m: [init.eta[0], init.eta[1]],
            depth_m: init.eta[2],
            shaft_rev_s: shaft0,
            pitch_rad: init.eta[4],
        },
    )
    .expect("controller");
    let ticks = (seconds / cfg.dt_s).round() as u64;
    let mut cmd = ActuatorCommand {
        shaft_rev_s: init.actuators.shaft_rev_s,
        delta_s_rad: 0.0,
        delta_r_rad: 0.0,
    };
    let mut out = Run {
        plant: Vec::new(),
        ctl: Vec::new(),
    };
    for k in 0..=ticks {
        let p = plant.step(k, &cmd).expect("plant step");
        let inputs = ControllerInputs {
            estimate: StateEstimate {
                t_s: p.t_s,
                eta: p.eta,
                nu: p.nu,
            },
            uhi: uhi.then(|| UhiSample {
                radiance: radiance(p.altitude_m),
                altitude_m: p.altitude_m,
            }),
            ice_draft_m: uhi.then_some(p.ice_draft_m),
            look_ahead: p
                .draft_ahead_m
                .filter(|_| uhi)
                .map(|d| ctl::LookAheadSample {
                    distance_m: 10.0,
                    draft_m: d,
                }),
            command: MissionCommand::survey(),
        };
        let o = c.step(k, &inputs).expect("controller step");
        cmd = ActuatorCommand {
            shaft_rev_s: o.actuator.shaft_rev_s,
            delta_s_rad: o.actuator.delta_s_rad,
            delta_r_rad: o.actuator.delta_r_rad,
        };
        out.plant.push(p);
        out.ctl.push(o);
    }
    out
}

/// A long straight route due east from the thesis start, so the LOS asks for ψ = 90°.
fn straight_east(cfg: &mut ControllerConfig) {
    cfg.los.waypoints_ne_m = vec![[225.0, 5000.0]];
}

fn speed(p: &PlantOutputs) -> f64 {
    (p.nu[0] * p.nu[0] + p.nu[1] * p.nu[1] + p.nu[2] * p.nu[2]).sqrt()
}

/// Speed PI (Table C.1 gains in rpm): started with an EMPTY integrator (shaft command 0) at
/// 1.3 m/s, the loop must find the trim shaft speed itself; U settles at U_d = 1.3 m/s within
/// 2 mm/s after 120 s (the linearised loop has ζ ≈ 0.8, ω_n ≈ 0.4 rad/s: settling ≈ 15 s; the
/// tolerance covers the slow integral tail), and never drops below 1.0 m/s on the way.
#[test]
fn speed_settles_at_1_3() {
    let mut cfg = ControllerConfig::thesis_sensor();
    straight_east(&mut cfg);
    cfg.vertical.desired_depth_m = 15.0;
    let pcfg = PlantConfig::remus100_thesis();
    let r = run(
        &cfg,
        IceField::open_water(),
        InitialState::thesis(15.0, &pcfg),
        0.0,
        150.0,
        false,
    );
    let last = r.plant.last().unwrap();
    assert!((speed(last) - 1.3).abs() < 2e-3, "U = {}", speed(last));
    let min = r.plant.iter().map(speed).fold(f64::INFINITY, f64::min);
    assert!(min > 1.0, "min U = {min}");
    for o in &r.ctl {
        assert!(
            o.actuator.shaft_rev_s >= 0.0
                && o.actuator.shaft_rev_s <= cfg.actuators.shaft_max_rev_s
        );
    }
}

fn heading_step(crab_filter_s: f64) -> (ControllerConfig, Run) {
    let mut cfg = ControllerConfig::thesis_sensor();
    let d = 5000.0 / 2f64.sqrt();
    cfg.los.waypoints_ne_m = vec![[225.0 + d, 50.0 + d]];
    cfg.los.crab_filter_s = crab_filter_s;
    let pcfg = PlantConfig::remus100_thesis();
    let init = InitialState::thesis(15.0, &pcfg);
    let shaft = init.actuators.shaft_rev_s;
    let r = run(&cfg, IceField::open_water(), init, shaft, 150.0, false);
    (cfg, r)
}

/// Heading step: the thesis start heads 90°; the route asks for 45° (waypoint far to the
/// north-east, first segment from the start so e = 0 initially). With the crab angle low-pass
/// filtered (τ = 5 s) the heading PID (integral action) settles without steady error: over the
/// last 50 s |ψ − ψ_d| < 0.05°, |ψ − 45°| < 0.1° (ψ_d = χ_d − β differs from 45° by the vehicle's
/// small steady sideslip, v ≈ −1 mm/s from the propeller torque) and |e| < 0.1 m; the rudder stays
/// within ±30°.
#[test]
fn heading_step_settles_without_steady_error() {
    let (cfg, r) = heading_step(5.0);
    for (p, o) in r.plant.iter().zip(&r.ctl).skip(2500) {
        let err = ctl::wrap_pi(p.eta[5] - o.references.heading_rad).to_degrees();
        assert!(err.abs() < 0.05, "t = {}: heading error {err} deg", p.t_s);
        assert!((p.eta[5] - 45f64.to_radians()).to_degrees().abs() < 0.1);
        assert!(
            o.los.cross_track_m.abs() < 0.1,
            "cross-track {} m",
            o.los.cross_track_m
        );
    }
    for o in &r.ctl {
        assert!(o.actuator.delta_r_rad.abs() <= cfg.actuators.fin_limit_rad + 1e-12);
    }
}

/// The same step with eq. 2.47 as printed (β = asin(v/U) unfiltered): the turn's own sway feeds
/// the rudder back into ψ_d and the loop settles into a small limit cycle instead (about ±1° with
/// a ~45 s period on the thesis plant). This guards that it stays bounded (|ψ − 45°| < 2°,
/// |e| < 0.5 m over the last 50 s) — the reason the filter option exists.
#[test]
fn heading_step_unfiltered_crab_stays_bounded() {
    let (_, r) = heading_step(0.0);
    for (p, o) in r.plant.iter().zip(&r.ctl).skip(2500) {
        assert!((p.eta[5] - 45f64.to_radians()).to_degrees().abs() < 2.0);
        assert!(o.los.cross_track_m.abs() < 0.5);
    }
}

/// Depth step 10 m → 15 m (the sensor cases' depth hold): settles within 5 cm after 200 s; the
/// pitch stays within the ±15° reference limit plus 3° of tracking overshoot, the stern fin within
/// ±30°, and the depth overshoot is below 0.5 m.
#[test]
fn depth_step_settles_within_limits() {
    let mut cfg = ControllerConfig::thesis_sensor();
    straight_east(&mut cfg);
    let pcfg = PlantConfig::remus100_thesis();
    let init = InitialState::thesis(10.0, &pcfg);
    let shaft = init.actuators.shaft_rev_s;
    let r = run(&cfg, IceField::open_water(), init, shaft, 200.0, false);
    let last = r.plant.last().unwrap();
    assert!((last.eta[2] - 15.0).abs() < 0.05, "depth {}", last.eta[2]);
    let max_depth = r.plant.iter().map(|p| p.eta[2]).fold(0.0, f64::max);
    assert!(max_depth < 15.5, "overshoot to {max_depth}");
    for (p, o) in r.plant.iter().zip(&r.ctl) {
        assert!(
            p.eta[4].abs() < 18f64.to_radians(),
            "pitch {}",
            p.eta[4].to_degrees()
        );
        assert!(o.actuator.delta_s_rad.abs() <= cfg.actuators.fin_limit_rad + 1e-12);
        assert!(o.references.pitch_rad.abs() <= cfg.vertical.pitch_ref_limit_rad + 1e-12);
    }
}

/// Altitude step under flat ice (draft 2 m): from a = 8 m to a fixed a_d = 5 m with the PI of
/// eq. 2.42. The thesis REMUS is positively buoyant (B − W ≈ 9 N), so holding depth needs a
/// −2.3° trim pitch that only the slow integral (k_i = 0.001) supplies: the step overshoots by
/// ~1.1 m before it creeps back. Asserted: within 2 cm of 5 m after 250 s, never closer than
/// 3.7 m to the ice, no contact, pitch reference within ±15°.
#[test]
fn altitude_step_under_flat_ice_pid() {
    let mut cfg = ControllerConfig::thesis_uhi();
    straight_east(&mut cfg);
    cfg.vertical.altitude_source = AltitudeSource::FixedAltitude;
    cfg.vertical.fixed_altitude_m = 5.0;
    let r = altitude_step(&cfg, 250.0, 0.02, 3.7);
    assert!(r
        .ctl
        .iter()
        .all(|o| o.references.pitch_rad.abs() <= cfg.vertical.pitch_ref_limit_rad + 1e-12));
}

/// The same altitude step with the MPC (Table 4.3) producing θ_d, in the `reference_state` mode
/// with the heave-rate estimate (τ = 5 s; offset-free, so no steady error from the buoyancy
/// trim). Settles within 2 cm after 200 s, stays above 4.5 m, no solve fails, and every solve
/// respects |q| ≤ 15°/s and |θ| ≤ 15° in its prediction. (The thesis `integrate` mode runs away
/// on this plant: θ_d integrates q while the pitch loop lags — a ±15° oscillation, see the crate
/// notes.)
#[test]
fn altitude_step_under_flat_ice_mpc() {
    let mut cfg = ControllerConfig::thesis_uhi_mpc();
    straight_east(&mut cfg);
    cfg.vertical.altitude_source = AltitudeSource::FixedAltitude;
    cfg.vertical.fixed_altitude_m = 5.0;
    cfg.mpc.theta_d_mode = ctl::ThetaDMode::ReferenceState;
    cfg.mpc.heave_filter_s = 5.0;
    let r = altitude_step(&cfg, 200.0, 0.02, 4.5);
    let last = r.ctl.last().unwrap();
    assert_eq!(last.mpc.fallback_count, 0);
    assert!(last.mpc.solve_count > 900);
    for o in &r.ctl {
        assert!(o.mpc.first_move_rad_s.abs() <= cfg.mpc.q_limit_rad_s + 1e-12);
        for pt in &o.mpc.predicted {
            assert!(pt.theta_rad.abs() <= cfg.mpc.theta_limit_rad + 1e-6);
        }
    }
}

fn altitude_step(cfg: &ControllerConfig, seconds: f64, tol_m: f64, min_m: f64) -> Run {
    let pcfg = PlantConfig::remus100_thesis();
    let init = InitialState::thesis(10.0, &pcfg);
    let shaft = init.actuators.shaft_rev_s;
    let r = run(
        cfg,
        IceField::flat(2.0, None).unwrap(),
        init,
        shaft,
        seconds,
        true,
    );
    let last = r.plant.last().unwrap();
    assert!(
        (last.altitude_m - 5.0).abs() < tol_m,
        "altitude {}",
        last.altitude_m
    );
    let min_alt = r
        .plant
        .iter()
        .map(|p| p.altitude_m)
        .fold(f64::INFINITY, f64::min);
    assert!(min_alt > min_m, "min altitude {min_alt}");
    assert!(r.plant.iter().all(|p| !p.in_contact));
    r
}

/// The UHI law in the loop (Table 4.1) with the stand-in radiance L(a) = 35·exp(−0.3(a−6)):
/// eq. 3.10 moves a_d towards where L = L_min, so from a = 8 m the vehicle approaches and settles
/// at a = 6 m (within 5 cm after 600 s: near the fixed point the law offsets a_d by only
/// r·|dL/da|·(a − 6) = 0.3 (a − 6), so the PI sees 30 % of the error and converges slowly),
/// never below a_des^min = 4 m.
#[test]
fn uhi_law_settles_where_radiance_meets_threshold() {
    let mut cfg = ControllerConfig::thesis_uhi();
    straight_east(&mut cfg);
    let pcfg = PlantConfig::remus100_thesis();
    let init = InitialState::thesis(10.0, &pcfg);
    let shaft = init.actuators.shaft_rev_s;
    let r = run(
        &cfg,
        IceField::flat(2.0, None).unwrap(),
        init,
        shaft,
        600.0,
        true,
    );
    let last = r.plant.last().unwrap();
    assert!(
        (last.altitude_m - 6.0).abs() < 0.05,
        "altitude {}",
        last.altitude_m
    );
    assert!(r.plant.iter().all(|p| p.altitude_m > 4.0));
    assert!(r
        .ctl
        .iter()
        .all(|o| o.references.altitude_m.is_none_or(|a| a >= 4.0)));
}

/// Preview MPC (N = 25, look-ahead 10 m) under flat ice (the preview sees a constant draft):
/// same settling as the plain MPC.
#[test]
fn preview_mpc_flat_ice() {
    let mut cfg = ControllerConfig::thesis_uhi();
    cfg.vertical.pitch_controller = PitchController::PreviewMpc;
    cfg.mpc.theta_d_mode = ctl::ThetaDMode::ReferenceState;
    cfg.mpc.heave_filter_s = 5.0;
    straight_east(&mut cfg);
    cfg.vertical.altitude_source = AltitudeSource::FixedAltitude;
    let r = altitude_step(&cfg, 200.0, 0.02, 4.5);
    assert_eq!(r.ctl.last().unwrap().mpc.fallback_count, 0);
}

/// A keel on the route: flat 2 m draft, ramping to 5 m over E = 150…160 m, 5 m to E = 200 m,
/// back to 2 m at E = 210 m (a 17° flank, steeper than the 15° pitch limit). Fixed a_d = 6 m.
fn keel_ice() -> IceField {
    let (rows, cols) = (51, 401);
    let mut d = Vec::with_capacity(rows * cols);
    for _ in 0..rows {
        for j in 0..cols {
            let e = j as f64;
            let t = if e < 150.0 {
                2.0
            } else if e < 160.0 {
                2.0 + 0.3 * (e - 150.0)
            } else if e < 200.0 {
                5.0
            } else if e < 210.0 {
                5.0 - 0.3 * (e - 200.0)
            } else {
                2.0
            };
            d.push(t);
        }
    }
    let grid = floe_plant::IceGrid::new(
        200.0,
        0.0,
        1.0,
        rows,
        cols,
        d,
        floe_plant::OutsidePolicy::OpenWater,
    )
    .unwrap();
    IceField::from_grid(grid, None).unwrap()
}

/// Under the keel the preview MPC (look-ahead 10 m, N = 25) starts diving before the flank
/// arrives, so its closest approach to the ice is larger than the plain MPC's (which only sees
/// the draft under the vehicle); neither touches the ice.
#[test]
fn preview_mpc_keeps_more_clearance_under_a_keel() {
    let min_alt = |pc: PitchController| -> f64 {
        let mut cfg = ControllerConfig::thesis_uhi();
        cfg.vertical.pitch_controller = pc;
        cfg.mpc.theta_d_mode = ctl::ThetaDMode::ReferenceState;
        cfg.mpc.heave_filter_s = 5.0;
        straight_east(&mut cfg);
        cfg.vertical.altitude_source = AltitudeSource::FixedAltitude;
        cfg.vertical.fixed_altitude_m = 6.0;
        let pcfg = PlantConfig::remus100_thesis();
        let init = InitialState::thesis(8.0, &pcfg);
        let shaft = init.actuators.shaft_rev_s;
        let r = run(&cfg, keel_ice(), init, shaft, 200.0, true);
        assert!(r.plant.iter().all(|p| !p.in_contact));
        assert_eq!(r.ctl.last().unwrap().mpc.fallback_count, 0);
        r.plant
            .iter()
            .map(|p| p.altitude_m)
            .fold(f64::INFINITY, f64::min)
    };
    let plain = min_alt(PitchController::Mpc);
    let preview = min_alt(PitchController::PreviewMpc);
    assert!(
        preview > plain + 0.2,
        "preview min altitude {preview} vs plain {plain}"
    );
}
