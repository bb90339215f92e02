//! Speed, heading, altitude/depth and pitch autopilots, sections 2.6.2–2.6.4, Table C.1.
//!
//! Each is a [`Pid`] (exact discrete update documented in [`crate::pid`]) with the sign
//! conventions that make Table C.1's positive gains stable with the plant's actuators:
//!
//! * **Plant signs** (thesis eq. 2.35–2.38 with x_fin = −0.638 m, i.e. aft of the origin): a positive
//!   rudder angle δ_r gives a NEGATIVE yaw moment N (nose to port), a positive stern-fin angle δ_s
//!   a NEGATIVE pitch moment M (nose down). Depth rate ḋ = −u sin θ + … (nose up, θ > 0, rises).
//!   Altitude a = depth − ice draft (the ice is ABOVE the vehicle: a smaller altitude is closer to
//!   the ice).
//! * **Heading, eq. 2.41 as printed**: δ_r = k_p(ψ−ψ_d) + k_i∫(ψ−ψ_d)dt + k_d·r. ψ > ψ_d ⇒ δ_r > 0
//!   ⇒ N < 0 ⇒ ψ decreases; the k_d·r term opposes r. Stable. The heading error is wrapped to
//!   (−π, π] before use, so the vehicle turns the short way.
//! * **Pitch, eq. 2.43 as printed**: δ_s = k_p(θ−θ_d) + k_i∫(θ−θ_d)dt + k_d·q (θ̇ ≈ q, the body
//!   pitch rate). θ > θ_d ⇒ δ_s > 0 ⇒ M < 0 ⇒ nose down. Stable.
//! * **Altitude, eq. 2.42 as printed**: θ_d = k_p(a−a_d) + k_i∫(a−a_d)dt. a > a_d (too far below
//!   the ice) ⇒ θ_d > 0, nose up ⇒ the vehicle rises ⇒ a decreases. Stable. Saturated to
//!   ±`pitch_ref_limit_rad`.
//! * **Depth, eq. 2.44** (z = a + t_i, "replace a by z"): θ_d = k_p(z−z_d) + k_i∫(z−z_d)dt, same gains;
//!   too deep ⇒ nose up. Stable.
//! * **Speed, eq. 2.40 with the sign corrected**: as printed, n = k_p(U−U_d) + … lowers the shaft
//!   speed when the vehicle is too slow — positive feedback. This crate uses
//!   n = k_p(U_d−U) + k_i∫(U_d−U)dt − k_d·dU/dt, evaluated in **rpm** (see
//!   [`crate::config::SpeedConfig`] for why Table C.1's 300/100/1 are rpm gains) and divided by 60
//!   to give the plant's rev/s. dU/dt is the backward difference (U_k − U_{k−1})/Δt (0 at the first
//!   tick). U = |[u, v, w]| (section 2.6.2).
//!
//! Outputs are saturated to the plant's limits (fins ±30°, shaft speed limits configurable), with
//! clamping anti-windup.

use crate::config::{ActuatorLimits, ControllerConfig};
use crate::pid::{Pid, PidOutput};
use crate::wrap_pi;

/// Speed PI(D) → shaft speed.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedAutopilot {
    pid: Pid,
    prev_speed_mps: Option<f64>,
    desired_speed_mps: f64,
}

impl SpeedAutopilot {
    /// From the config; the integrator is preloaded so that the first command at U = U_d is
    /// `initial_shaft_rev_s` (bumpless start from the initial state).
    pub fn new(cfg: &ControllerConfig, initial_shaft_rev_s: f64) -> Self {
        let s = &cfg.speed;
        let lim: &ActuatorLimits = &cfg.actuators;
        let mut pid = Pid::new(
            s.kp_rpm_per_mps,
            s.ki_rpm_per_m,
            s.kd_rpm_per_mps2,
            lim.shaft_min_rev_s * 60.0,
            lim.shaft_max_rev_s * 60.0,
        );
        pid.preload(initial_shaft_rev_s * 60.0, 0.0, 0.0);
        Self {
            pid,
            prev_speed_mps: None,
            desired_speed_mps: s.desired_speed_mps,
        }
    }

    /// Desired speed U_d [m/s].
    pub fn desired_speed_mps(&self) -> f64 {
        self.desired_speed_mps
    }

    /// One update at speed `speed_mps` = U; returns the shaft command [rev/s] and the PID output
    /// (in rpm).
    pub fn step(&mut self, speed_mps: f64, dt_s: f64) -> (f64, PidOutput) {
        let du = match self.prev_speed_mps {
            Some(prev) => (speed_mps - prev) / dt_s,
            None => 0.0,
        };
        self.prev_speed_mps = Some(speed_mps);
        let out = self
            .pid
            .update(self.desired_speed_mps - speed_mps, -du, dt_s);
        (out.value / 60.0, out)
    }
}

/// Heading PID → rudder angle, eq. 2.41.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingAutopilot {
    pid: Pid,
}

impl HeadingAutopilot {
    /// From the config.
    pub fn new(cfg: &ControllerConfig) -> Self {
        let g = cfg.heading;
        let f = cfg.actuators.fin_limit_rad;
        Self {
            pid: Pid::new(g.kp, g.ki, g.kd, -f, f),
        }
    }

    /// δ_r \[rad\] for heading ψ, desired ψ_d, yaw rate r.
    pub fn step(&mut self, psi_rad: f64, psi_d_rad: f64, r_rad_s: f64, dt_s: f64) -> PidOutput {
        self.pid.update(wrap_pi(psi_rad - psi_d_rad), r_rad_s, dt_s)
    }
}

/// Pitch PID → stern-fin angle, eq. 2.43.
#[derive(Debug, Clone, PartialEq)]
pub struct PitchAutopilot {
    pid: Pid,
}

impl PitchAutopilot {
    /// From the config.
    pub fn new(cfg: &ControllerConfig) -> Self {
        let g = cfg.pitch;
        let f = cfg.actuators.fin_limit_rad;
        Self {
            pid: Pid::new(g.kp, g.ki, g.kd, -f, f),
        }
    }

    /// δ_s \[rad\] for pitch θ, desired θ_d, pitch rate q.
    pub fn step(&mut self, theta_rad: f64, theta_d_rad: f64, q_rad_s: f64, dt_s: f64) -> PidOutput {
        self.pid.update(theta_rad - theta_d_rad, q_rad_s, dt_s)
    }
}

/// Altitude/depth PI → desired pitch, eq. 2.42 (and 2.44 for depth).
#[derive(Debug, Clone, PartialEq)]
pub struct VerticalAutopilot {
    pid: Pid,
}

impl VerticalAutopilot {
    /// From the config.
    pub fn new(cfg: &ControllerConfig) -> Self {
        let g = cfg.altitude;
        let l = cfg.vertical.pitch_ref_limit_rad;
        Self {
            pid: Pid::new(g.kp, g.ki, 0.0, -l, l),
        }
    }

    /// θ_d \[rad\] for the measured `value` (altitude a or depth z, m) and its desired value.
    pub fn step(&mut self, value_m: f64, desired_m: f64, dt_s: f64) -> PidOutput {
        self.pid.update(value_m - desired_m, 0.0, dt_s)
    }

    /// Bumpless transfer: the next [`VerticalAutopilot::step`] with this error returns
    /// `theta_d_rad` (within the integrator clamp).
    pub fn preload(&mut self, theta_d_rad: f64, value_m: f64, desired_m: f64) {
        self.pid.preload(theta_d_rad, value_m - desired_m, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sign table: each autopilot's first output for a positive error has the sign that drives
    /// the error down given the plant's actuator signs (module doc).
    #[test]
    fn sign_conventions() {
        let cfg = ControllerConfig::thesis_uhi();
        let dt = cfg.dt_s;
        // Too slow -> more shaft speed than the bumpless 1.6 rev/s.
        let mut sp = SpeedAutopilot::new(&cfg, 1.6);
        let (n, _) = sp.step(1.2, dt);
        assert!(n > 1.6, "{n}");
        let mut sp = SpeedAutopilot::new(&cfg, 1.6);
        assert!(
            (sp.step(1.3, dt).0 - 1.6).abs() < 1e-12,
            "bumpless at U = U_d"
        );
        // Heading above desired -> positive rudder (negative yaw moment).
        let mut h = HeadingAutopilot::new(&cfg);
        assert!(h.step(0.2, 0.0, 0.0, dt).value > 0.0);
        // Wrapping: psi = 179 deg, psi_d = -179 deg: error is -2 deg, not 358 deg.
        let mut h = HeadingAutopilot::new(&cfg);
        let out = h.step(179f64.to_radians(), (-179f64).to_radians(), 0.0, dt);
        assert!((out.value - 1.6 * (-2f64).to_radians()).abs() < 1e-12);
        // Pitch above desired -> positive stern fin (nose-down moment).
        let mut p = PitchAutopilot::new(&cfg);
        assert!(p.step(0.1, 0.0, 0.0, dt).value > 0.0);
        // Altitude above desired -> nose up.
        let mut v = VerticalAutopilot::new(&cfg);
        assert!(v.step(8.0, 6.0, dt).value > 0.0);
        // Saturation at the fin and pitch-reference limits.
        let mut p = PitchAutopilot::new(&cfg);
        let out = p.step(1.0, 0.0, 0.0, dt);
        assert_eq!(out.value, cfg.actuators.fin_limit_rad);
        let mut v = VerticalAutopilot::new(&cfg);
        assert_eq!(
            v.step(100.0, 0.0, dt).value,
            cfg.vertical.pitch_ref_limit_rad
        );
    }

    /// Heading loop on a first-order Nomoto-like yaw model with the plant's sign
    /// (ṙ = −b·δ_r − r/τ, ψ̇ = r, b = 0.5 1/s², τ = 1 s): the step settles with no steady error
    /// (integral action; tolerance 1e-3 rad after 120 s).
    #[test]
    fn heading_step_on_simple_yaw_model_settles() {
        let cfg = ControllerConfig::thesis_uhi();
        let dt = cfg.dt_s;
        let mut h = HeadingAutopilot::new(&cfg);
        let (mut psi, mut r) = (0.0f64, 0.0f64);
        let psi_d = 0.5;
        for _ in 0..3000 {
            let d = h.step(psi, psi_d, r, dt).value;
            let rdot = -0.5 * d - r;
            r += rdot * dt;
            psi += r * dt;
        }
        assert!((psi - psi_d).abs() < 1e-3, "psi = {psi}");
    }
}
