//! Deterministic behaviour: tracking a known trajectory with noise-free sensors, the order of
//! the integrator, multi-rate timing, heading wrap-around and the declination switch.

use crate::common::*;
use floe_estimator::*;
use std::f64::consts::PI;

struct MaxErr {
    pos: f64,
    att: f64,
    vel: f64,
}

fn max_errors(cfg: &EstimatorConfig, plan: &Plan, traj: Traj, secs: f64) -> MaxErr {
    let truth = Truth::new(traj, secs + 1.0, plan.h_imu());
    let ticks = (secs / plan.tick_s).round() as u64;
    let mut m = MaxErr {
        pos: 0.0,
        att: 0.0,
        vel: 0.0,
    };
    run(
        cfg,
        &truth,
        plan,
        &Noise::default(),
        1,
        ticks,
        |out, _, x| {
            let e = error(out, x);
            m.pos = e[0..3].iter().fold(m.pos, |a, v| a.max(v.abs()));
            m.att = e[3..6].iter().fold(m.att, |a, v| a.max(v.abs()));
            m.vel = e[6..9].iter().fold(m.vel, |a, v| a.max(v.abs()));
        },
    );
    m
}

/// With noise-free sensors and the filter started at the true state, every error is the
/// integrator's truncation error. The state propagation is second order (see
/// `dead_reckoning_converges_at_second_order`), with a 100 Hz dead-reckoning error of about
/// 5e-6 m, 1e-7 rad and 3e-8 m/s after 60 s on this trajectory. The updates pull the measured
/// states back to the truth; only the (unmeasured) horizontal position accumulates. The
/// tolerances are 5–10× the maxima observed over 300 s and far below every sensor σ (1e-3 m,
/// 0.06 rad, 3e-3 m/s): any modelling error (a sign, a missing term, a one-sample lag of
/// h·|ω| ≈ 1e-4 rad) exceeds them by orders of magnitude. The specific-force model is looser:
/// gravity (9.81 m/s²) multiplies the attitude truncation error in `v̇`.
#[test]
fn noise_free_tracking_to_integrator_precision() {
    struct Case {
        mode: Mode,
        lin: Linearisation,
        acc: AccelModel,
        tol: [f64; 3],
    }
    const BL: [f64; 3] = [1e-5, 2e-6, 1e-9];
    const SF: [f64; 3] = [2e-4, 5e-5, 1e-7];
    let cases = [
        Case {
            mode: Mode::Thesis,
            lin: Linearisation::Frozen,
            acc: AccelModel::BodyLinear,
            tol: BL,
        },
        Case {
            mode: Mode::Thesis,
            lin: Linearisation::Jacobian,
            acc: AccelModel::BodyLinear,
            tol: BL,
        },
        Case {
            mode: Mode::Thesis,
            lin: Linearisation::Frozen,
            acc: AccelModel::SpecificForce,
            tol: SF,
        },
        Case {
            mode: Mode::Thesis,
            lin: Linearisation::Jacobian,
            acc: AccelModel::SpecificForce,
            tol: SF,
        },
        Case {
            mode: Mode::Aided,
            lin: Linearisation::Frozen,
            acc: AccelModel::BodyLinear,
            tol: BL,
        },
        Case {
            mode: Mode::Aided,
            lin: Linearisation::Jacobian,
            acc: AccelModel::BodyLinear,
            tol: BL,
        },
        Case {
            mode: Mode::Aided,
            lin: Linearisation::Jacobian,
            acc: AccelModel::SpecificForce,
            tol: SF,
        },
    ];
    for c in cases {
        let mut cfg = match c.mode {
            Mode::Thesis => EstimatorConfig::thesis(0.0),
            Mode::Aided => EstimatorConfig::thesis_aided(0.0),
        };
        cfg.linearisation = c.lin;
        cfg.accel_model = c.acc;
        let plan = Plan {
            accel_model: c.acc,
            ..Plan::standard()
        };
        let m = max_errors(&cfg, &plan, Traj::standard(), 300.0);
        let label = format!("{:?} {:?} {:?}", c.mode, c.lin, c.acc);
        assert!(m.pos < c.tol[0], "{label}: position error {:e} m", m.pos);
        assert!(m.att < c.tol[1], "{label}: attitude error {:e} rad", m.att);
        assert!(m.vel < c.tol[2], "{label}: velocity error {:e} m/s", m.vel);
    }
}

/// Pure dead reckoning (no measurements): halving the IMU interval divides the error by 4,
/// the signature of a second-order method (midpoint rule with linearly interpolated input).
/// Observed ratios are 4.00 ± 0.01; [3.6, 4.4] allows for the higher-order terms.
#[test]
fn dead_reckoning_converges_at_second_order() {
    let cfg = EstimatorConfig::thesis(0.0);
    let errs: Vec<MaxErr> = [4, 8, 16]
        .into_iter()
        .map(|n| {
            let plan = Plan {
                imu_per_tick: n,
                depth_every: None,
                heading_every: None,
                dvl_every: None,
                ..Plan::standard()
            };
            max_errors(&cfg, &plan, Traj::standard(), 60.0)
        })
        .collect();
    assert!(errs[0].pos < 1e-5 && errs[0].att < 3e-7 && errs[0].vel < 1e-7);
    for w in errs.windows(2) {
        for (coarse, fine, what) in [
            (w[0].pos, w[1].pos, "position"),
            (w[0].att, w[1].att, "attitude"),
            (w[0].vel, w[1].vel, "velocity"),
        ] {
            let ratio = coarse / fine;
            assert!((3.6..4.4).contains(&ratio), "{what}: error ratio {ratio}");
        }
    }
}

/// Multi-rate: depth every 2 ticks, heading every 5, DVL every tick but 5 ms before the tick
/// end (between two IMU samples). The filter predicts to each measurement's own time with the
/// interpolated IMU input, so the noise-free precision of the synchronous case holds; the
/// updates are reported in time order and the estimate is at the last IMU sample.
#[test]
fn measurements_between_imu_samples_are_applied_at_their_own_time() {
    let plan = Plan {
        depth_every: Some(2),
        heading_every: Some(5),
        dvl_offset_s: -0.005,
        ..Plan::standard()
    };
    let secs = 100.0;
    let truth = Truth::new(Traj::standard(), secs + 1.0, plan.h_imu());
    let ticks = (secs / plan.tick_s).round() as u64;
    let cfg = EstimatorConfig::thesis(0.0);
    let mut max_pos = 0.0_f64;
    let mut max_att = 0.0_f64;
    run(
        &cfg,
        &truth,
        &plan,
        &Noise::default(),
        1,
        ticks,
        |out, _, x| {
            let e = error(out, x);
            max_pos = e[0..3].iter().fold(max_pos, |a, v| a.max(v.abs()));
            max_att = e[3..6].iter().fold(max_att, |a, v| a.max(v.abs()));
            let t_end = ((out.tick + 1) * 4) as f64 * 0.01;
            assert_eq!(out.t_s, t_end, "estimate time at tick {}", out.tick);
            assert!(out.updates.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            let kinds: Vec<_> = out.updates.iter().map(|u| u.kind).collect();
            let mut want = vec![MeasurementKind::Dvl];
            if (out.tick + 1).is_multiple_of(2) {
                want.push(MeasurementKind::Depth);
            }
            if (out.tick + 1).is_multiple_of(5) {
                want.push(MeasurementKind::Heading);
            }
            assert_eq!(kinds, want, "tick {}", out.tick);
        },
    );
    assert!(max_pos < 1e-5, "position error {max_pos:e} m");
    assert!(max_att < 2e-6, "attitude error {max_att:e} rad");
}

/// A turn through ψ = ±π in both directions, with the compass reporting in (−π, π] or in
/// [0, 2π): the estimate stays in (−π, π], its wrapped error stays at noise-free precision,
/// consecutive estimates differ by the turn (|Δψ| ≈ |r| Δt, never 2π), and no heading
/// innovation is larger than the noise-free precision.
#[test]
fn heading_crossing_pi_produces_no_jump() {
    for (psi0, r0) in [(PI - 0.1, 0.05), (-PI + 0.1, -0.05)] {
        for heading_0_2pi in [false, true] {
            let traj = Traj {
                psi0,
                r0,
                ..Traj::standard()
            };
            let plan = Plan {
                heading_0_2pi,
                ..Plan::standard()
            };
            let truth = Truth::new(traj, 11.0, plan.h_imu());
            let mut prev: Option<f64> = None;
            let mut crossed = false;
            run(
                &EstimatorConfig::thesis(0.0),
                &truth,
                &plan,
                &Noise::default(),
                1,
                250,
                |out, _, x| {
                    let psi = out.eta[5];
                    assert!(psi > -PI && psi <= PI, "ψ̂ = {psi} outside (−π, π]");
                    assert!(
                        wrap(psi - x[5]).abs() < 1e-6,
                        "t = {}: ψ̂ − ψ = {}",
                        out.t_s,
                        wrap(psi - x[5])
                    );
                    if let Some(p) = prev {
                        let step = wrap(psi - p);
                        assert!(
                            (step - r0 * plan.tick_s).abs() < 1e-6,
                            "t = {}: Δψ̂ = {step}",
                            out.t_s
                        );
                        crossed |= (psi - p).abs() > PI;
                    }
                    prev = Some(psi);
                    for u in &out.updates {
                        assert!(
                            u.innovation[0].abs() < 1e-6,
                            "{:?} innovation {:?}",
                            u.kind,
                            u.innovation
                        );
                    }
                },
            );
            assert!(crossed, "the run did not cross ±π (ψ₀ = {psi0}, r = {r0})");
        }
    }
}

/// The compass measures ψ_m = ψ − D. With compensation the filter uses ψ_m + D and tracks ψ;
/// without it, it converges to ψ − D: a constant bias of −D (thesis Fig. 4.2). Noise-free
/// sensors; after 20 s (≫ the ≈ 0.4 s heading time constant √(R Δt / Q) of the thesis
/// tuning) the bias is constant to 1e-6 rad.
#[test]
fn declination_switch_gives_the_constant_bias() {
    let d = 0.3;
    let plan = Plan {
        declination_rad: d,
        ..Plan::standard()
    };
    let truth = Truth::new(Traj::standard(), 61.0, plan.h_imu());
    for compensate in [true, false] {
        let mut cfg = EstimatorConfig::thesis(d);
        cfg.compensate_declination = compensate;
        let want = if compensate { 0.0 } else { -d };
        let mut checked = 0;
        run(
            &cfg,
            &truth,
            &plan,
            &Noise::default(),
            1,
            1500,
            |out, _, x| {
                if out.t_s >= 20.0 {
                    let bias = wrap(out.eta[5] - x[5]);
                    assert!(
                        (bias - want).abs() < 1e-6,
                        "compensate = {compensate}: bias {bias} at t = {}",
                        out.t_s
                    );
                    checked += 1;
                }
            },
        );
        assert!(checked > 1000);
    }
}
