//! Actuators: propeller (eq. 2.33-2.34), stern and rudder fins (eq. 2.35-2.38), their
//! saturation, rate limits and lags, and the propulsion power drawn.
//!
//! Inputs: the commanded ξ = [n, δ_s, δ_r] (eq. 2.39) as an [`ActuatorCommand`]
//! (n in rev/s, fin angles in rad). Outputs: the applied [`ActuatorState`] and the
//! generalised force τ = [X_p, Y_r, Z_s, K_p, M_s, N_r] on the vehicle (N, N m).
//!
//! **Shaft speed unit.** Eq. 2.33 with Table A.1 gives X_p = K_T ρ D⁴ n|n| = 0.97894 n|n| N.
//! The surge balance X_p = 1.62 u|u| (eq. A.3) at u = 1.3 m/s needs
//! n = 1.3 √(1.62 / 0.97894) = 1.672; the thesis' Fig. 4.15 shows "about ten turns per
//! second", which is 1.672 · 2π = 10.5 **rad/s**. So n in eq. 2.33-2.34 is in rev/s (the usual
//! K_T convention), and the thesis figure is in rad/s. This crate uses rev/s throughout
//! (`shaft_rev_s`).
//!
//! **Signs.** Positive δ_r gives Y_r > 0 at the tail (x_fin < 0), so N_r < 0: the nose turns
//! to port (r < 0). Positive δ_s gives Z_s < 0 (up) at the tail, so M_s < 0: nose down
//! (θ decreases) and the vehicle dives. This matches the thesis' control laws eq. 2.41 and
//! 2.43, where δ = k_p(ψ − ψ_d) and δ = k_p(θ − θ_d) with positive gains.
//!
//! **Roll torque.** K_p = K_Q ρ D⁵ n|n| (eq. 2.34) is applied with the printed sign.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

use crate::config::{ActuatorConfig, PowerModel};
use crate::vehicle::VehicleModel;

/// Commanded actuator values ξ = [n, δ_s, δ_r], eq. 2.39.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorCommand {
    /// Propeller shaft speed n [rev/s].
    pub shaft_rev_s: f64,
    /// Stern-fin (elevator) angle δ_s \[rad\]; positive = nose down.
    pub delta_s_rad: f64,
    /// Rudder angle δ_r \[rad\]; positive = turn to port.
    pub delta_r_rad: f64,
}

/// The actuator values applied to the vehicle (after saturation, lag and rate limits).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorState {
    /// Applied shaft speed n [rev/s].
    pub shaft_rev_s: f64,
    /// Applied stern-fin angle δ_s \[rad\].
    pub delta_s_rad: f64,
    /// Applied rudder angle δ_r \[rad\].
    pub delta_r_rad: f64,
}

impl ActuatorState {
    /// All zero: propeller stopped, fins level.
    pub const ZERO: Self = Self {
        shaft_rev_s: 0.0,
        delta_s_rad: 0.0,
        delta_r_rad: 0.0,
    };
}

/// Which commanded values exceeded their saturation limit this tick (non-fatal: the value is
/// clamped and the run continues; the flag reports it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SaturationFlags {
    /// |n_cmd| > shaft_max_rev_s.
    pub shaft: bool,
    /// |δ_s,cmd| > fin_max_rad.
    pub stern: bool,
    /// |δ_r,cmd| > fin_max_rad.
    pub rudder: bool,
}

fn move_towards(x: f64, target: f64, lag_s: Option<f64>, rate_max: Option<f64>, h: f64) -> f64 {
    let desired = match lag_s {
        Some(t) => x + (1.0 - (-h / t).exp()) * (target - x),
        None => target,
    };
    match rate_max {
        Some(r) => {
            let step = r * h;
            x + (desired - x).clamp(-step, step)
        }
        None => desired,
    }
}

/// Advance the applied actuator values over one sub-step of length `h` \[s\] towards the
/// saturated command: saturation, then first-order lag (if configured, exact discretisation
/// x += (1 − e^{−h/T})(target − x)), then rate limit. Returns the new state (held constant over
/// the sub-step) and the saturation flags of the command.
pub fn advance(
    cfg: &ActuatorConfig,
    state: &ActuatorState,
    cmd: &ActuatorCommand,
    h: f64,
) -> (ActuatorState, SaturationFlags) {
    let (target, flags) = saturate(cfg, cmd);
    (advance_towards(cfg, state, &target, h), flags)
}

/// The saturated command (each value clamped to its limit) and which values were clamped:
/// the first half of [`advance`], the same for every sub-step of a tick.
pub(crate) fn saturate(
    cfg: &ActuatorConfig,
    cmd: &ActuatorCommand,
) -> (ActuatorCommand, SaturationFlags) {
    let fm = cfg.fin_max_rad;
    let nm = cfg.shaft_max_rev_s;
    let flags = SaturationFlags {
        shaft: cmd.shaft_rev_s.abs() > nm,
        stern: cmd.delta_s_rad.abs() > fm,
        rudder: cmd.delta_r_rad.abs() > fm,
    };
    let target = ActuatorCommand {
        shaft_rev_s: cmd.shaft_rev_s.clamp(-nm, nm),
        delta_s_rad: cmd.delta_s_rad.clamp(-fm, fm),
        delta_r_rad: cmd.delta_r_rad.clamp(-fm, fm),
    };
    (target, flags)
}

/// The second half of [`advance`]: lag and rate limit towards the saturated command `target`
/// (from [`saturate`]) over one sub-step.
pub(crate) fn advance_towards(
    cfg: &ActuatorConfig,
    state: &ActuatorState,
    target: &ActuatorCommand,
    h: f64,
) -> ActuatorState {
    let fm = cfg.fin_max_rad;
    let nm = cfg.shaft_max_rev_s;
    let fin_rate = Some(cfg.fin_rate_max_rad_s);
    ActuatorState {
        shaft_rev_s: move_towards(
            state.shaft_rev_s,
            target.shaft_rev_s,
            cfg.shaft_lag_s,
            cfg.shaft_rate_max_rev_s2,
            h,
        )
        .clamp(-nm, nm),
        delta_s_rad: move_towards(
            state.delta_s_rad,
            target.delta_s_rad,
            cfg.fin_lag_s,
            fin_rate,
            h,
        )
        .clamp(-fm, fm),
        delta_r_rad: move_towards(
            state.delta_r_rad,
            target.delta_r_rad,
            cfg.fin_lag_s,
            fin_rate,
            h,
        )
        .clamp(-fm, fm),
    }
}

/// Propeller thrust X_p = K_T ρ D⁴ n|n| \[N\], eq. 2.33.
pub fn thrust_n(model: &VehicleModel, shaft_rev_s: f64) -> f64 {
    model.thrust_coeff * shaft_rev_s * shaft_rev_s.abs()
}

/// Propeller torque (and roll moment) K_p = Q = K_Q ρ D⁵ n|n| [N m], eq. 2.34.
pub fn torque_nm(model: &VehicleModel, shaft_rev_s: f64) -> f64 {
    model.torque_coeff * shaft_rev_s * shaft_rev_s.abs()
}

/// τ = [X_p, Y_r, Z_s, K_p, M_s, N_r] (eq. 2.33-2.38) for the applied actuators and the
/// relative velocity ν_r = [u_r, v_r, w_r, p, q, r]:
/// ```text
/// Y_r =  ½ρ c_L S [u²δ_r − uv − x_fin u r],   N_r = x_fin Y_r
/// Z_s = −½ρ c_L S [u²δ_s + uw − x_fin u q],   M_s = −x_fin Z_s
/// ```
pub fn tau(model: &VehicleModel, act: &ActuatorState, nu_r: &Vector6<f64>) -> Vector6<f64> {
    let (u, v, w, q, r) = (nu_r[0], nu_r[1], nu_r[2], nu_r[4], nu_r[5]);
    let k = model.fin_coeff;
    let xf = model.x_fin;
    let lat = u * u * act.delta_r_rad - u * v - xf * u * r;
    let vert = u * u * act.delta_s_rad + u * w - xf * u * q;
    Vector6::new(
        thrust_n(model, act.shaft_rev_s),
        k * lat,
        -k * vert,
        torque_nm(model, act.shaft_rev_s),
        k * xf * vert,
        k * xf * lat,
    )
}

/// Electrical propulsion power \[W\] drawn for the applied shaft speed and relative surge
/// speed, per the configured [`PowerModel`]:
/// * `ShaftTorque`: P = 2π n Q / η_drive = 2π K_Q ρ D⁵ n²|n| / η_drive (≥ 0 in both directions).
/// * `ThrustPower`: P = |X_p| |u_r| / η.
pub fn propulsion_power_w(
    model: &VehicleModel,
    power: &PowerModel,
    shaft_rev_s: f64,
    u_r: f64,
) -> f64 {
    match *power {
        PowerModel::ShaftTorque { drive_efficiency } => {
            std::f64::consts::TAU * shaft_rev_s * torque_nm(model, shaft_rev_s) / drive_efficiency
        }
        PowerModel::ThrustPower {
            propulsive_efficiency,
        } => thrust_n(model, shaft_rev_s).abs() * u_r.abs() / propulsive_efficiency,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ActuatorConfig {
        ActuatorConfig::remus100_thesis()
    }

    /// Data-driven: (state, command, h) → applied value after one sub-step.
    #[test]
    fn saturation_and_rate_limit() {
        let c = cfg();
        let h = 0.01;
        let step = c.fin_rate_max_rad_s * h; // 30 deg/s * 0.01 s = 0.3 deg
        let cases = [
            // (δ_r now, δ_r cmd, expected δ_r after)
            (0.0, 0.001, 0.001),
            (0.0, 1.0, step),
            (0.0, -1.0, -step),
            (c.fin_max_rad, 2.0, c.fin_max_rad),
            (c.fin_max_rad - 0.5 * step, 2.0, c.fin_max_rad),
        ];
        for (now, cmd, want) in cases {
            let s = ActuatorState {
                delta_r_rad: now,
                ..ActuatorState::ZERO
            };
            let cmd = ActuatorCommand {
                shaft_rev_s: 9.0,
                delta_s_rad: 0.0,
                delta_r_rad: cmd,
            };
            let (next, flags) = advance(&c, &s, &cmd, h);
            assert!(
                (next.delta_r_rad - want).abs() < 1e-15,
                "{now} {cmd:?} {next:?}"
            );
            assert_eq!(
                next.shaft_rev_s, c.shaft_max_rev_s,
                "no shaft rate limit by default"
            );
            assert!(flags.shaft);
            assert_eq!(flags.rudder, cmd.delta_r_rad.abs() > c.fin_max_rad);
        }
    }

    /// A first-order lag with T reaches 1 − e^{−1} of a step after T seconds.
    #[test]
    fn shaft_lag_time_constant() {
        let mut c = cfg();
        c.shaft_lag_s = Some(0.5);
        let cmd = ActuatorCommand {
            shaft_rev_s: 2.0,
            delta_s_rad: 0.0,
            delta_r_rad: 0.0,
        };
        let mut s = ActuatorState::ZERO;
        for _ in 0..50 {
            s = advance(&c, &s, &cmd, 0.01).0;
        }
        let want = 2.0 * (1.0 - (-1.0f64).exp());
        assert!((s.shaft_rev_s - want).abs() < 1e-12);
    }
}
