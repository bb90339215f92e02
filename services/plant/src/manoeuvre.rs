//! Open-loop manoeuvre helpers (pure): steady speed for a shaft speed and back, open-loop
//! runs with a fixed command, and steady-state measurements over a time window — speed,
//! turning diameter (circle fit and 2U/ψ̇), yaw rate, pitch, roll, depth rate. The lead reuses
//! them in open-loop manoeuvre reports.
//!
//! Surge balance (eq. 2.33 against eq. A.3 at steady straight running, v = w = p = q = r = 0,
//! where C(ν)ν has no surge component and the fins no surge force):
//! K_T ρ D⁴ n|n| = D₁₁ |u| u  ⇒  n = u √(D₁₁ / (K_T ρ D⁴)) = u √(1.62 / 0.97894) = 1.2864 u,
//! so 1.3 m/s needs n = 1.672 rev/s (10.5 rad/s, the "about ten turns per second" of Fig. 4.15).

use serde::{Deserialize, Serialize};

use crate::actuators::{ActuatorCommand, ActuatorState};
use crate::config::{PlantConfig, VehicleConfig};
use crate::error::PlantError;
use crate::ice::IceField;
use crate::integrate::wrap_pi;
use crate::plant::{InitialState, Plant};

fn thrust_coeff(v: &VehicleConfig) -> f64 {
    v.propeller.k_t * v.rho_kg_m3 * v.propeller.d_prop_m.powi(4)
}

/// Shaft speed [rev/s] that holds surge speed `u_mps` in straight, level running
/// (force balance of eq. 2.33 against D₁₁|u|u): n = u √(D₁₁ / (K_T ρ D⁴)).
pub fn steady_shaft_speed_rev_s(v: &VehicleConfig, u_mps: f64) -> f64 {
    u_mps * (v.damping.d11 / thrust_coeff(v)).sqrt()
}

/// Steady surge speed [m/s] for shaft speed `shaft_rev_s`: u = n √(K_T ρ D⁴ / D₁₁).
pub fn steady_surge_speed_mps(v: &VehicleConfig, shaft_rev_s: f64) -> f64 {
    shaft_rev_s * (thrust_coeff(v) / v.damping.d11).sqrt()
}

/// One sample of an open-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySample {
    /// Time \[s\].
    pub t_s: f64,
    /// η.
    pub eta: [f64; 6],
    /// ν.
    pub nu: [f64; 6],
}

/// Run the plant with a constant command for `duration_s` (rounded to whole ticks),
/// returning the state at every tick (tick 0 included).
pub fn run_open_loop(
    cfg: &PlantConfig,
    ice: IceField,
    initial: InitialState,
    cmd: &ActuatorCommand,
    duration_s: f64,
) -> Result<Vec<TrajectorySample>, PlantError> {
    let mut plant = Plant::new(cfg, ice, initial)?;
    let ticks = (duration_s / cfg.dt_s).round() as u64;
    let mut out = Vec::with_capacity(ticks as usize + 1);
    for k in 0..=ticks {
        let o = plant.step(k, cmd)?;
        out.push(TrajectorySample {
            t_s: o.t_s,
            eta: o.eta,
            nu: o.nu,
        });
    }
    Ok(out)
}

/// Steady-state figures over a window of an open-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SteadyReport {
    /// Window start and end \[s\].
    pub window_s: [f64; 2],
    /// Mean speed through the water U = √(u² + v² + w²) (no current in these runs) [m/s].
    pub speed_mps: f64,
    /// Mean surge speed u [m/s].
    pub surge_mps: f64,
    /// Mean heading rate ψ̇ over the window (unwrapped ψ difference / duration) [rad/s].
    pub yaw_rate_rad_s: f64,
    /// Max |r − mean r| / |mean r| over the window (steadiness of the turn) [-], 0 if not turning.
    pub yaw_rate_rel_variation: f64,
    /// Turning diameter from a least-squares circle fit to (N, E) \[m\], when the window turns
    /// more than 90°.
    pub turning_diameter_fit_m: Option<f64>,
    /// RMS residual of that fit \[m\].
    pub circle_fit_rms_m: Option<f64>,
    /// Turning diameter 2 U_h / |ψ̇| with U_h the mean horizontal speed over ground \[m\],
    /// when |ψ̇| > 1e-6 rad/s.
    pub turning_diameter_rate_m: Option<f64>,
    /// Mean pitch θ \[rad\].
    pub pitch_rad: f64,
    /// Mean roll φ \[rad\].
    pub roll_rad: f64,
    /// Mean depth rate Ḋ = (D_end − D_start)/duration [m/s] (positive = diving).
    pub depth_rate_mps: f64,
}

/// Least-squares circle fit (Kåsa) to points (x, y): returns (centre, radius, RMS radial
/// residual), or `None` with fewer than 3 points or collinear points.
pub fn fit_circle(points: &[[f64; 2]]) -> Option<([f64; 2], f64, f64)> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = points.iter().map(|p| p[1]).sum::<f64>() / n;
    // Minimise Σ (x² + y² + a x + b y + c)² in centred coordinates.
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for p in points {
        let (x, y) = (p[0] - mx, p[1] - my);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb += row * (-(x * x + y * y));
    }
    let sol = ata.lu().solve(&atb)?;
    let (cx, cy) = (-0.5 * sol[0], -0.5 * sol[1]);
    let r2 = cx * cx + cy * cy - sol[2];
    if !(r2.is_finite() && r2 > 0.0) {
        return None;
    }
    let r = r2.sqrt();
    let rms = (points
        .iter()
        .map(|p| {
            let d = ((p[0] - mx - cx).powi(2) + (p[1] - my - cy).powi(2)).sqrt() - r;
            d * d
        })
        .sum::<f64>()
        / n)
        .sqrt();
    Some(([cx + mx, cy + my], r, rms))
}

/// Measure steady-state figures over the samples with t ≥ `from_s`; `None` with fewer than 2.
pub fn measure_steady(samples: &[TrajectorySample], from_s: f64) -> Option<SteadyReport> {
    let w: Vec<&TrajectorySample> = samples.iter().filter(|s| s.t_s >= from_s).collect();
    if w.len() < 2 {
        return None;
    }
    let first = w[0];
    let last = w[w.len() - 1];
    let dur = last.t_s - first.t_s;
    let n = w.len() as f64;
    let mean = |f: &dyn Fn(&TrajectorySample) -> f64| w.iter().map(|s| f(s)).sum::<f64>() / n;
    let speed = mean(&|s| (s.nu[0].powi(2) + s.nu[1].powi(2) + s.nu[2].powi(2)).sqrt());
    let surge = mean(&|s| s.nu[0]);
    let mut dpsi = 0.0;
    for pair in w.windows(2) {
        dpsi += wrap_pi(pair[1].eta[5] - pair[0].eta[5]);
    }
    let yaw_rate = dpsi / dur;
    let mean_r = mean(&|s| s.nu[5]);
    let yaw_var = if mean_r.abs() > 1e-9 {
        w.iter()
            .map(|s| (s.nu[5] - mean_r).abs())
            .fold(0.0, f64::max)
            / mean_r.abs()
    } else {
        0.0
    };
    let (fit_d, fit_rms) = if dpsi.abs() > std::f64::consts::FRAC_PI_2 {
        let pts: Vec<[f64; 2]> = w.iter().map(|s| [s.eta[0], s.eta[1]]).collect();
        match fit_circle(&pts) {
            Some((_, r, rms)) => (Some(2.0 * r), Some(rms)),
            None => (None, None),
        }
    } else {
        (None, None)
    };
    // Horizontal speed over ground from the path length.
    let mut path = 0.0;
    for pair in w.windows(2) {
        path += ((pair[1].eta[0] - pair[0].eta[0]).powi(2)
            + (pair[1].eta[1] - pair[0].eta[1]).powi(2))
        .sqrt();
    }
    let u_h = path / dur;
    let rate_d = (yaw_rate.abs() > 1e-6).then(|| 2.0 * u_h / yaw_rate.abs());
    Some(SteadyReport {
        window_s: [first.t_s, last.t_s],
        speed_mps: speed,
        surge_mps: surge,
        yaw_rate_rad_s: yaw_rate,
        yaw_rate_rel_variation: yaw_var,
        turning_diameter_fit_m: fit_d,
        circle_fit_rms_m: fit_rms,
        turning_diameter_rate_m: rate_d,
        pitch_rad: mean(&|s| s.eta[4]),
        roll_rad: mean(&|s| s.eta[3]),
        depth_rate_mps: (last.eta[2] - first.eta[2]) / dur,
    })
}

/// Open-loop manoeuvre in open water: start at N = E = 0, depth `start_depth_m`, heading 0,
/// level, surging at the steady speed of the command's shaft speed with the shaft already
/// there and fins level; apply `cmd` for `settle_s + measure_s` and measure the last
/// `measure_s`. (There is no free surface in the model: start deep enough.)
pub fn open_loop_report(
    cfg: &PlantConfig,
    cmd: &ActuatorCommand,
    start_depth_m: f64,
    settle_s: f64,
    measure_s: f64,
) -> Result<(SteadyReport, Vec<TrajectorySample>), PlantError> {
    let n = cmd.shaft_rev_s.clamp(
        -cfg.actuators.shaft_max_rev_s,
        cfg.actuators.shaft_max_rev_s,
    );
    let initial = InitialState {
        eta: [0.0, 0.0, start_depth_m, 0.0, 0.0, 0.0],
        nu: [
            steady_surge_speed_mps(&cfg.vehicle, n),
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        actuators: ActuatorState {
            shaft_rev_s: n,
            delta_s_rad: 0.0,
            delta_r_rad: 0.0,
        },
    };
    let samples = run_open_loop(
        cfg,
        IceField::open_water(),
        initial,
        cmd,
        settle_s + measure_s,
    )?;
    let report = measure_steady(&samples, settle_s).ok_or_else(|| PlantError::InitialState {
        field: "measure_s".into(),
        value: measure_s,
        expected: "a window of at least two ticks".into(),
    })?;
    Ok((report, samples))
}

/// Turning circle: rudder `rudder_rad` (positive = to port) at shaft speed `shaft_rev_s`,
/// stern fins level, from 100 m depth; see [`open_loop_report`].
pub fn turning_circle(
    cfg: &PlantConfig,
    rudder_rad: f64,
    shaft_rev_s: f64,
    settle_s: f64,
    measure_s: f64,
) -> Result<SteadyReport, PlantError> {
    let cmd = ActuatorCommand {
        shaft_rev_s,
        delta_s_rad: 0.0,
        delta_r_rad: rudder_rad,
    };
    open_loop_report(cfg, &cmd, 100.0, settle_s, measure_s).map(|(r, _)| r)
}
