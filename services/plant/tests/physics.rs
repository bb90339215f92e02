//! Physics tests of the plant: each asserts an invariant or a value derived in its doc comment.

use floe_plant::manoeuvre::{
    open_loop_report, run_open_loop, steady_shaft_speed_rev_s, steady_surge_speed_mps,
    turning_circle,
};
use floe_plant::rng::PlantRng;
use floe_plant::vehicle::{ned_from_body, VehicleModel};
use floe_plant::*;
use nalgebra::{Matrix3, Vector3, Vector6};

fn thesis() -> PlantConfig {
    PlantConfig::remus100_thesis()
}

/// A vehicle with no damping, no fins, no restoring (W = B, r_b = r_g): no forces at all
/// unless it moves; used where a test needs exactly known free motion.
fn free_body() -> PlantConfig {
    let mut c = thesis();
    c.vehicle.damping = DampingConfig {
        d11: 0.0,
        d22: 0.0,
        d26: 0.0,
        d33: 0.0,
        d35: 0.0,
        d44: 0.0,
        d53: 0.0,
        d55: 0.0,
        d62: 0.0,
        d66: 0.0,
    };
    c.vehicle.buoyancy_n = c.vehicle.weight_n;
    c.vehicle.r_b_m = c.vehicle.r_g_m;
    c.vehicle.fins.cl_alpha = 0.0;
    c
}

const STOP: ActuatorCommand = ActuatorCommand {
    shaft_rev_s: 0.0,
    delta_s_rad: 0.0,
    delta_r_rad: 0.0,
};

/// Positive buoyancy, no thrust, level fins. With n = 0 and u ≈ 0 the fins and the propeller
/// give no force (eq. 2.33-2.38 are ∝ n² or u). At terminal velocity the heave balance is
/// −D₃₃|w|w − g_z = 0 with g_z = −(W − B) cθ cφ = +7 N (θ, φ ≈ 0):
/// 1310 |w| w = −7 ⇒ w = −√(7/1310) = −0.07310 m/s (upward).
/// The A.3 coupling D₅₃ = −3.18|w| pitches the vehicle by ≈ −3 mrad (3.18·0.0053/5.86),
/// which changes the balance by < 0.01 %; tolerance 0.5 % covers that and the small pitch
/// oscillation. Mean over 20-60 s; the heave time constant is ≈ 66 kg / (2·1310·0.073) = 0.35 s.
#[test]
fn buoyant_vehicle_rises_at_terminal_heave_speed() {
    let cfg = thesis();
    let init = InitialState::at_rest([0.0, 0.0, 50.0, 0.0, 0.0, 0.0]);
    let s = run_open_loop(&cfg, IceField::open_water(), init, &STOP, 60.0).unwrap();
    let expected = -(7.0f64 / 1310.0).sqrt();
    let w: Vec<&_> = s.iter().filter(|x| x.t_s >= 20.0).collect();
    let mean_w = w.iter().map(|x| x.nu[2]).sum::<f64>() / w.len() as f64;
    let d_rate = (w.last().unwrap().eta[2] - w[0].eta[2]) / (w.last().unwrap().t_s - w[0].t_s);
    println!("terminal heave: expected {expected:.5} m/s, body w {mean_w:.5} m/s, depth rate {d_rate:.5} m/s");
    assert!((mean_w / expected - 1.0).abs() < 0.005, "w {mean_w}");
    assert!(
        (d_rate / expected - 1.0).abs() < 0.005,
        "depth rate {d_rate}"
    );
}

/// Straight, level running: with v = w = p = q = r = 0 the surge equation of eq. 2.32 is
/// M₁₁ u̇ = X_p − D₁₁|u|u (C(ν)ν has no surge term, the fins no surge force), so at steady
/// state K_T ρ D⁴ n|n| = 1.62 |u| u ⇒ u = n √(0.97894 / 1.62) = 0.77736 n.
/// The test isolates surge, keeping v, w, p, q, r exactly zero: neutral buoyancy (W = B: no
/// pitch-down, see the stern-fin test), the CG at the CO (r_g = r_b = 0 and the m z_g
/// entries of M_RB zeroed: otherwise surge acceleration excites pitch through M_RB[4][0],
/// and the thesis model's pitch mode is open-loop unstable at cruise speed) and no propeller
/// roll torque (K_Q = 0: roll would excite the open-loop unstable yaw mode). From rest, u(t) = U tanh(t/τ) with τ = M₁₁/√(X_p D₁₁)
/// ≤ 31.4/√(0.38·1.62) = 40 s for the slowest case; 300 s gives tanh(7.5) = 1 − 6e-7.
/// Tolerance 1e-4 relative (the brief asks 1 %).
#[test]
fn steady_surge_speed_matches_thrust_drag_balance() {
    let mut cfg = thesis();
    cfg.vehicle.buoyancy_n = cfg.vehicle.weight_n;
    cfg.vehicle.r_g_m = [0.0; 3];
    cfg.vehicle.r_b_m = [0.0; 3];
    for (i, j) in [(0, 4), (4, 0), (1, 3), (3, 1)] {
        cfg.vehicle.m_rb[i][j] = 0.0;
    }
    cfg.vehicle.propeller.k_q = 0.0;
    let n13 = steady_shaft_speed_rev_s(&cfg.vehicle, 1.3);
    println!(
        "shaft speed holding 1.3 m/s: {n13:.4} rev/s = {:.2} rad/s = {:.0} rpm",
        n13 * std::f64::consts::TAU,
        n13 * 60.0
    );
    assert!((n13 - 1.6723).abs() < 1e-4);
    assert!((steady_surge_speed_mps(&cfg.vehicle, n13) - 1.3).abs() < 1e-12);
    for n in [0.8, n13, 2.5] {
        let cmd = ActuatorCommand {
            shaft_rev_s: n,
            ..STOP
        };
        let init = InitialState {
            actuators: ActuatorState {
                shaft_rev_s: n,
                ..ActuatorState::ZERO
            },
            ..InitialState::at_rest([0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
        };
        let s = run_open_loop(&cfg, IceField::open_water(), init, &cmd, 300.0).unwrap();
        let last = s.last().unwrap();
        assert_eq!(&last.nu[1..], &[0.0; 5], "pure surge");
        let u = last.nu[0];
        let expected = n * (2.5075 * 1025.0 * 0.1397f64.powi(4) / 1.62).sqrt();
        println!("n = {n:.4} rev/s: u = {u:.6} m/s, balance {expected:.6} m/s");
        assert!((u / expected - 1.0).abs() < 1e-4, "n {n}: u {u}");
    }
}

/// 15° rudder at the 1.3 m/s shaft speed, thesis model (positive buoyancy, roll torque).
/// Sign: N_r = ½ρ c_L S x_fin u² δ_r < 0 for δ_r > 0 (x_fin < 0), so the vehicle turns to
/// port: ψ̇ < 0. Steady: yaw rate varies < 1 % over the last 100 s; two independent diameter
/// measures (least-squares circle fit of N, E and 2U_h/|ψ̇|) agree within 0.5 %, and the fit
/// residual is below 1 cm. −15° mirrors it (ψ̇ > 0); the propeller roll torque breaks the
/// symmetry slightly, so the diameters agree within 2 %.
#[test]
fn rudder_15_deg_gives_steady_turning_circle() {
    let cfg = thesis();
    let n = steady_shaft_speed_rev_s(&cfg.vehicle, 1.3);
    let port = turning_circle(&cfg, 15f64.to_radians(), n, 100.0, 100.0).unwrap();
    let stbd = turning_circle(&cfg, -15f64.to_radians(), n, 100.0, 100.0).unwrap();
    for (name, r) in [("+15 deg", &port), ("-15 deg", &stbd)] {
        println!(
            "turning circle {name}: diameter fit {:.3} m, from rate {:.3} m, yaw rate {:.4} rad/s, speed {:.3} m/s, pitch {:.2} deg, depth rate {:.3} m/s",
            r.turning_diameter_fit_m.unwrap(),
            r.turning_diameter_rate_m.unwrap(),
            r.yaw_rate_rad_s,
            r.speed_mps,
            r.pitch_rad.to_degrees(),
            r.depth_rate_mps
        );
        let fit = r.turning_diameter_fit_m.unwrap();
        let rate = r.turning_diameter_rate_m.unwrap();
        assert!((fit / rate - 1.0).abs() < 0.005);
        assert!(r.circle_fit_rms_m.unwrap() < 0.01);
        assert!(r.yaw_rate_rel_variation < 0.01);
        assert!(fit > 5.0 && fit < 50.0);
    }
    assert!(port.yaw_rate_rad_s < 0.0 && stbd.yaw_rate_rad_s > 0.0);
    let (dp, ds) = (
        port.turning_diameter_fit_m.unwrap(),
        stbd.turning_diameter_fit_m.unwrap(),
    );
    assert!((dp / ds - 1.0).abs() < 0.02);
}

/// Steady vertical-plane flight (q = 0, ν̇ = 0, v = p = r = 0) of eq. 2.32 solves
/// ```text
/// X: K_T ρ D⁴ n² − D₁₁ u² + (B − W) sin θ = 0
/// Z: −D₃₃ |w| w − k (u² δ_s + u w) + (W − B) cos θ = 0
/// M: (A₃₃ − A₁₁) u w + k x_fin (u² δ_s + u w) − D₅₃ |w| w − z_g W sin θ = 0
/// ```
/// with k = ½ρ c_L S, the Munk term (A₃₃ − A₁₁)uw = 34.57 uw from C_A (eq. A.5; C_RB and the
/// ω-terms vanish with ω = 0), D₅₃ = −3.18, z_g W = 5.86 N m. Depth rate Ḋ = −u sθ + w cθ.
/// The sign the thesis' conventions imply: δ_s > 0 adds M_s = k x_fin u² δ_s < 0 (nose down),
/// so θ(5°) < θ(0°), and the vehicle dives (Ḋ > 0).
/// Note (thesis model, open loop): the Munk moment exceeds the fins' restoring moment, so even
/// with level fins the buoyant vehicle settles nose-down (≈ −14.7°) diving at ≈ 0.13 m/s, and
/// it keeps a small pitch limit cycle (±0.3°, period ≈ 7 s, independent of the step size).
/// The test solves the three equations by Newton's method and compares the simulated means
/// over 200-400 s (many cycles): pitch within 2 mrad, depth rate and speed within 1 %.
/// K_Q = 0 keeps the motion in the vertical plane (the roll torque would start a turn).
#[test]
fn stern_fin_step_gives_derived_steady_pitch_and_depth_rate() {
    let mut cfg = thesis();
    cfg.vehicle.propeller.k_q = 0.0;
    let model = VehicleModel::new(&cfg.vehicle).unwrap();
    let v = &cfg.vehicle;
    let n = steady_shaft_speed_rev_s(v, 1.3);
    let k = model.fin_coeff;
    let xf = v.fins.x_fin_m;
    let munk = v.m_a[2][2] - v.m_a[0][0];
    let (w_n, b_n) = (v.weight_n, v.buoyancy_n);
    let zgw = v.r_g_m[2] * w_n;
    let equations = |x: [f64; 3], ds: f64| -> [f64; 3] {
        let [u, w, th] = x;
        let lift = u * u * ds + u * w;
        [
            model.thrust_coeff * n * n - v.damping.d11 * u * u + (b_n - w_n) * th.sin(),
            -v.damping.d33 * w.abs() * w - k * lift + (w_n - b_n) * th.cos(),
            munk * u * w + k * xf * lift - v.damping.d53 * w.abs() * w - zgw * th.sin(),
        ]
    };
    let solve = |ds: f64| -> [f64; 3] {
        let mut x = [0.75, -0.07, -0.25];
        for _ in 0..50 {
            let f = equations(x, ds);
            let mut jac = Matrix3::zeros();
            for j in 0..3 {
                let mut xp = x;
                xp[j] += 1e-7;
                let fp = equations(xp, ds);
                for i in 0..3 {
                    jac[(i, j)] = (fp[i] - f[i]) / 1e-7;
                }
            }
            let dx = jac.lu().solve(&-Vector3::from(f)).unwrap();
            for i in 0..3 {
                x[i] += dx[i];
            }
        }
        assert!(equations(x, ds).iter().all(|r| r.abs() < 1e-10));
        x
    };
    let mut pitch = Vec::new();
    for ds_deg in [0.0f64, 5.0] {
        let ds = ds_deg.to_radians();
        let [u, w, th] = solve(ds);
        let d_rate = -u * th.sin() + w * th.cos();
        let cmd = ActuatorCommand {
            shaft_rev_s: n,
            delta_s_rad: ds,
            delta_r_rad: 0.0,
        };
        let (r, _) = open_loop_report(&cfg, &cmd, 200.0, 200.0, 200.0).unwrap();
        println!(
            "stern {ds_deg} deg: equilibrium pitch {:.3} deg, depth rate {d_rate:.4} m/s, u {u:.4} m/s; simulated pitch {:.3} deg, depth rate {:.4} m/s, u {:.4} m/s",
            th.to_degrees(),
            r.pitch_rad.to_degrees(),
            r.depth_rate_mps,
            r.surge_mps
        );
        assert!((r.pitch_rad - th).abs() < 2e-3);
        assert!((r.depth_rate_mps / d_rate - 1.0).abs() < 0.01);
        assert!((r.surge_mps / u - 1.0).abs() < 0.01);
        assert_eq!(r.yaw_rate_rad_s, 0.0, "stays in the vertical plane");
        pitch.push((th, d_rate, r.pitch_rad, r.depth_rate_mps));
    }
    let (th0, _, sim0, _) = pitch[0];
    let (th5, dd5, sim5, simdd5) = pitch[1];
    assert!(
        th5 < th0 && sim5 < sim0,
        "positive stern fin pitches the nose down"
    );
    assert!(dd5 > 0.0 && simdd5 > 0.0, "and the vehicle dives");
}

/// With zero damping, no fins, no thrust and W = B, r_b = r_g (g ≡ 0), eq. 2.32 reduces to
/// M ν̇ + C(ν)ν = 0. With M = Mᵀ (A.1 and A.2 are symmetric) and C = C_RB + C_A
/// skew-symmetric (A.4, A.5), d/dt ½νᵀMν = νᵀMν̇ = −νᵀCν = 0: the kinetic energy is conserved.
/// RK4's energy error per unit time is O(h⁴); with h = 0.01 s over 20 s of tumbling the
/// relative drift is ~1e-9, asserted < 1e-7. (Longer runs tumble through the 85° pitch guard.)
#[test]
fn kinetic_energy_conserved_without_damping_and_forcing() {
    let cfg = free_body();
    let init = InitialState {
        eta: [0.0, 0.0, 100.0, 0.0, 0.0, 0.0],
        nu: [1.0, 0.05, -0.03, 0.3, 0.01, 0.01],
        actuators: ActuatorState::ZERO,
    };
    let mut p = Plant::new(&cfg, IceField::open_water(), init.clone()).unwrap();
    let m = p.model().clone();
    assert_eq!(m.m, m.m.transpose(), "M = M_RB + M_A must be symmetric");
    let e0 = m.kinetic_energy(&Vector6::from(init.nu));
    let mut worst: f64 = 0.0;
    for k in 0..=500 {
        let o = p.step(k, &STOP).unwrap();
        for s in &o.substeps {
            let e = m.kinetic_energy(&Vector6::from(s.nu));
            worst = worst.max((e / e0 - 1.0).abs());
        }
    }
    println!("kinetic energy {e0:.6} J, worst relative drift over 20 s: {worst:.2e}");
    assert!(worst < 1e-7);
    assert!(worst > 0.0, "the test must exercise the integrator");
}

/// Eq. 2.27: ṗ = R(Θ) v. The position the plant integrates must equal the integral of
/// R(Θ(t)) v(t) over its own reported trajectory. Composite Simpson over the 100 Hz truth
/// (tick start + 4 sub-step ends = 2 Simpson panels per tick) has error O(h⁴) ≈ 1e-8 m
/// over 60 s of a 15° turn with pitch and roll; asserted < 1e-6 m. A sign or index error in
/// R would give metres.
#[test]
fn position_integrates_rotated_body_velocity() {
    let cfg = thesis();
    let mut init = InitialState::thesis(50.0, &cfg);
    init.eta[0] = 0.0;
    init.eta[1] = 0.0;
    let cmd = ActuatorCommand {
        shaft_rev_s: init.actuators.shaft_rev_s,
        delta_s_rad: 0.05,
        delta_r_rad: 15f64.to_radians(),
    };
    let mut p = Plant::new(&cfg, IceField::open_water(), init).unwrap();
    let o0 = p.step(0, &cmd).unwrap();
    let rv = |eta: &[f64; 6], nu: &[f64; 6]| {
        ned_from_body(eta[3], eta[4], eta[5]) * Vector3::new(nu[0], nu[1], nu[2])
    };
    let mut prev = (o0.eta, o0.nu);
    let mut integral = Vector3::new(o0.eta[0], o0.eta[1], o0.eta[2]);
    let mut last = o0.eta;
    let h = cfg.substep_s();
    for k in 1..=1500 {
        let o = p.step(k, &cmd).unwrap();
        let s = &o.substeps;
        for pair in [
            (prev, (s[0].eta, s[0].nu), (s[1].eta, s[1].nu)),
            (
                (s[1].eta, s[1].nu),
                (s[2].eta, s[2].nu),
                (s[3].eta, s[3].nu),
            ),
        ] {
            let (a, b, c) = pair;
            integral += (2.0 * h / 6.0) * (rv(&a.0, &a.1) + 4.0 * rv(&b.0, &b.1) + rv(&c.0, &c.1));
        }
        prev = (s[3].eta, s[3].nu);
        last = o.eta;
    }
    let err = (integral - Vector3::new(last[0], last[1], last[2])).norm();
    println!("position vs Simpson integral of R(Theta) v over 60 s: {err:.2e} m");
    assert!(err < 1e-6);
}

/// R(Θ) of eq. 2.26 is orthonormal with determinant +1 for any angles (eq. 2.24):
/// 10 000 seeded random (φ, θ, ψ); RᵀR = I to 1e-14, det R = 1 to 1e-14.
#[test]
fn rotation_matrix_is_orthonormal() {
    let mut rng = PlantRng::new(2020);
    for _ in 0..10_000 {
        let (phi, th, psi) = (
            rng.uniform_in(-3.2, 3.2),
            rng.uniform_in(-1.55, 1.55),
            rng.uniform_in(-3.2, 3.2),
        );
        let r = ned_from_body(phi, th, psi);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
    }
}

/// A vehicle moving with the water (ν_r = 0) feels no hydrodynamic force; with W = B and
/// r_b = r_g there is no restoring force either, and ω = 0 makes ν̇_c = −ω × v_c^b = 0, so it
/// drifts with the current exactly: p(t) = p₀ + v_c t (to rounding, 1e-9 m over 100 s).
#[test]
fn vehicle_at_rest_in_the_water_drifts_with_the_current() {
    let mut cfg = thesis();
    cfg.vehicle.buoyancy_n = cfg.vehicle.weight_n;
    cfg.vehicle.r_b_m = cfg.vehicle.r_g_m;
    let vc = [0.2, -0.1, 0.0];
    cfg.environment.current = CurrentConfig::Constant { v_ned_mps: vc };
    let psi: f64 = 0.5;
    let vb = ned_from_body(0.0, 0.0, psi).transpose() * Vector3::from(vc);
    let init = InitialState {
        eta: [0.0, 0.0, 30.0, 0.0, 0.0, psi],
        nu: [vb.x, vb.y, vb.z, 0.0, 0.0, 0.0],
        actuators: ActuatorState::ZERO,
    };
    let s = run_open_loop(&cfg, IceField::open_water(), init, &STOP, 100.0).unwrap();
    let e = s.last().unwrap().eta;
    let err = ((e[0] - 20.0).powi(2) + (e[1] + 10.0).powi(2) + (e[2] - 30.0).powi(2)).sqrt();
    assert!(err < 1e-9, "drift error {err}");
}

/// Shaft-torque power (eq. 2.34): P = 2π n Q / η with Q = K_Q ρ D⁵ n² for a constant shaft
/// speed; over a 1 s run (25 ticks) the energy is P · 1 s exactly (zero-order hold).
/// At n = 1.672 rev/s: Q = 0.017469·2.7967 = 0.048855 N m, P_shaft = 0.5133 W, /0.7 = 0.7333 W.
#[test]
fn propulsion_energy_equals_shaft_power_times_time() {
    let cfg = thesis();
    let init = InitialState::thesis(20.0, &cfg);
    let n = init.actuators.shaft_rev_s;
    let cmd = ActuatorCommand {
        shaft_rev_s: n,
        ..STOP
    };
    let mut p = Plant::new(&cfg, IceField::open_water(), init).unwrap();
    let mut o = p.step(0, &cmd).unwrap();
    assert_eq!(o.propulsion_energy_total_j, 0.0);
    for k in 1..=25 {
        o = p.step(k, &cmd).unwrap();
    }
    let q = 0.3203 * 1025.0 * 0.1397f64.powi(5) * n * n;
    let power = std::f64::consts::TAU * n * q / 0.7;
    println!("propulsion power at {n:.4} rev/s: {power:.4} W");
    assert!((power - 0.7333).abs() < 1e-3);
    assert!((o.propulsion_energy_total_j / power - 1.0).abs() < 1e-12);
    assert!((o.propulsion_power_w / power - 1.0).abs() < 1e-12);
}

#[test]
fn nan_command_is_a_typed_error_naming_the_tick() {
    let cfg = thesis();
    let mut p = Plant::new(
        &cfg,
        IceField::open_water(),
        InitialState::thesis(15.0, &cfg),
    )
    .unwrap();
    let ok = ActuatorCommand {
        shaft_rev_s: 1.6,
        ..STOP
    };
    for k in 0..3 {
        p.step(k, &ok).unwrap();
    }
    let before = p.eta();
    let bad = ActuatorCommand {
        delta_r_rad: f64::NAN,
        ..ok
    };
    let err = p.step(3, &bad).unwrap_err();
    assert!(matches!(
        err,
        PlantError::NonFiniteCommand {
            tick: 3,
            field: "delta_r_rad",
            ..
        }
    ));
    assert!(err.to_string().contains("tick 3"), "{err}");
    assert_eq!(p.eta(), before, "state unchanged after an error");
    assert_eq!(p.next_tick(), 3);
    assert!(matches!(
        p.step(5, &ok),
        Err(PlantError::TickOutOfOrder {
            expected: 3,
            got: 5
        })
    ));
    p.step(3, &ok).unwrap();
}

/// A state that overflows is a typed error naming tick, sub-step and the state vector.
#[test]
fn non_finite_state_is_a_typed_error() {
    let cfg = thesis();
    let init = InitialState {
        nu: [1e200, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..InitialState::at_rest([0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
    };
    let mut p = Plant::new(&cfg, IceField::open_water(), init).unwrap();
    p.step(0, &STOP).unwrap();
    let err = p.step(1, &STOP).unwrap_err();
    match &err {
        PlantError::NonFiniteState {
            tick: 1,
            substep: 0,
            nu,
            ..
        } => assert!(!nu[0].is_finite()),
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("tick 1, sub-step 0"), "{err}");
}

/// Pitching through the 85° guard is a typed error (T_Θ, eq. 2.29, is singular at 90°).
#[test]
fn pitch_beyond_the_limit_is_a_typed_error() {
    let cfg = free_body();
    let init = InitialState {
        nu: [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..InitialState::at_rest([0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
    };
    let mut p = Plant::new(&cfg, IceField::open_water(), init).unwrap();
    let mut err = None;
    for k in 0..100 {
        if let Err(e) = p.step(k, &STOP) {
            err = Some((k, e));
            break;
        }
    }
    // q = 1 rad/s reaches 85° = 1.4835 rad after ≈ 1.48 s: tick 38 (1.48 / 0.04 = 37.1).
    let (k, e) = err.expect("the pitch guard must trip");
    assert_eq!(k, 38);
    assert!(matches!(e, PlantError::PitchLimit { tick: 38, .. }), "{e}");
}

/// Tick 0 publishes the initial state unchanged; tick k is at k·Δt and carries one truth per
/// sub-step at offsets h, 2h, 3h, 4h.
#[test]
fn tick_convention_and_substep_truth() {
    let cfg = thesis();
    let init = InitialState::thesis(15.0, &cfg);
    let mut p = Plant::new(&cfg, IceField::flat(3.0, Some(0.1)).unwrap(), init.clone()).unwrap();
    let cmd = ActuatorCommand {
        shaft_rev_s: 3.0,
        delta_s_rad: 0.0,
        delta_r_rad: 0.0,
    };
    let o = p.step(0, &cmd).unwrap();
    assert_eq!(o.eta, init.eta);
    assert_eq!(o.nu, init.nu);
    assert_eq!(
        o.actuators, init.actuators,
        "tick 0 does not apply the command"
    );
    assert!(o.substeps.is_empty());
    assert_eq!(o.altitude_m, 12.0);
    assert_eq!(o.freeboard_m, Some(0.1));
    for k in 1..=250u64 {
        let o = p.step(k, &cmd).unwrap();
        assert_eq!(o.t_s, k as f64 * 0.04);
        assert_eq!(o.substeps.len(), 4);
        for (j, s) in o.substeps.iter().enumerate() {
            assert!((s.t_offset_s - (j + 1) as f64 * 0.01).abs() < 1e-15);
        }
        assert_eq!(o.substeps[3].eta, o.eta);
        assert_eq!(o.substeps[3].nu_dot, o.nu_dot);
        assert_eq!(
            o.actuators.shaft_rev_s, 3.0,
            "no shaft lag or rate limit by default"
        );
        assert_eq!(o.altitude_m, o.eta[2] - 3.0);
    }
}

/// Same config and seed ⇒ bit-identical outputs (Gauss–Markov current drawn from the seed);
/// another seed ⇒ a different current.
#[test]
fn deterministic_per_seed() {
    let mut cfg = thesis();
    cfg.environment.current = CurrentConfig::GaussMarkov {
        mean_ned_mps: [0.1, 0.05, 0.0],
        sigma_mps: [0.05, 0.05, 0.01],
        time_constant_s: 30.0,
    };
    let run = |seed: u64| {
        let mut c = cfg.clone();
        c.seed = seed;
        let init = InitialState::thesis(15.0, &c);
        let cmd = ActuatorCommand {
            shaft_rev_s: init.actuators.shaft_rev_s,
            delta_s_rad: 0.02,
            delta_r_rad: 0.1,
        };
        let mut p = Plant::new(&c, IceField::open_water(), init).unwrap();
        (0..=500)
            .map(|k| p.step(k, &cmd).unwrap())
            .collect::<Vec<_>>()
    };
    let a = run(7);
    assert_eq!(a, run(7));
    let b = run(8);
    assert_ne!(
        a.last().unwrap().current_ned_mps,
        b.last().unwrap().current_ned_mps
    );
}
