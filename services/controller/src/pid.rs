//! A discrete PID element with output saturation and clamping anti-windup.
//!
//! All autopilots of section 2.6 (eq. 2.40–2.43) are instances of this element. The exact update
//! at tick k, with error e_k, measured rate ṙ_k (r or q, never a differentiated error) and the
//! integrator state I_k (I_0 = 0 unless preloaded):
//!
//! ```text
//! u_raw = kp·e_k + ki·I_k + kd·ṙ_k
//! u_k   = clamp(u_raw, u_min, u_max)
//! I_{k+1} = I_k + e_k·dt            (forward Euler)
//!   unless  u_raw > u_max and ki·e_k > 0   (conditional integration:
//!       or  u_raw < u_min and ki·e_k < 0    never integrate further into saturation)
//! then, if ki > 0: I_{k+1} = clamp(I_{k+1}, u_min/ki, u_max/ki)   (integral term alone within
//!                                                                  the output range)
//! ```
//!
//! So the output at tick k uses the integral of the errors of ticks 0..k-1. Python ports must
//! follow this order exactly (a 1e-9 reproduction target).

use serde::{Deserialize, Serialize};

/// Result of one PID update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidOutput {
    /// The saturated output u_k.
    pub value: f64,
    /// The unsaturated output u_raw.
    pub raw: f64,
    /// `true` when u_raw was outside [u_min, u_max].
    pub saturated: bool,
}

/// A PID element (see the module documentation for the exact update).
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    u_min: f64,
    u_max: f64,
    integral: f64,
}

impl Pid {
    /// A PID with gains (kp, ki, kd) and output limits [u_min, u_max] (u_min < u_max).
    pub fn new(kp: f64, ki: f64, kd: f64, u_min: f64, u_max: f64) -> Self {
        Self {
            kp,
            ki,
            kd,
            u_min,
            u_max,
            integral: 0.0,
        }
    }

    /// The integrator state I (∫e dt).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Sets the integrator so that the output for (`error`, `rate`) equals `output` (bumpless
    /// transfer), within the integrator clamp. Does nothing when ki = 0.
    pub fn preload(&mut self, output: f64, error: f64, rate: f64) {
        if self.ki > 0.0 {
            let i = (output - self.kp * error - self.kd * rate) / self.ki;
            self.integral = i.clamp(self.u_min / self.ki, self.u_max / self.ki);
        }
    }

    /// One update with error `error`, measured rate `rate` and step `dt_s`.
    pub fn update(&mut self, error: f64, rate: f64, dt_s: f64) -> PidOutput {
        let raw = self.kp * error + self.ki * self.integral + self.kd * rate;
        let value = raw.clamp(self.u_min, self.u_max);
        let winding_up = (raw > self.u_max && self.ki * error > 0.0)
            || (raw < self.u_min && self.ki * error < 0.0);
        if !winding_up {
            self.integral += error * dt_s;
        }
        if self.ki > 0.0 {
            self.integral = self
                .integral
                .clamp(self.u_min / self.ki, self.u_max / self.ki);
        }
        PidOutput {
            value,
            raw,
            saturated: raw > self.u_max || raw < self.u_min,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The update follows the documented formula: P + I (from the previous ticks) + D on rate.
    #[test]
    fn formula_matches_documentation() {
        let mut pid = Pid::new(2.0, 0.5, 0.1, -10.0, 10.0);
        let dt = 0.04;
        let errs = [1.0, 0.5, -0.25, 2.0];
        let rates = [0.0, 1.0, -2.0, 0.3];
        let mut i = 0.0;
        for (e, r) in errs.iter().zip(rates) {
            let out = pid.update(*e, r, dt);
            let expected = 2.0 * e + 0.5 * i + 0.1 * r;
            assert!(
                (out.value - expected).abs() < 1e-15,
                "{out:?} vs {expected}"
            );
            i += e * dt;
        }
        assert!((pid.integral() - i).abs() < 1e-15);
    }

    /// A saturated output with an error of the same sign does not integrate (conditional
    /// integration); an error of the opposite sign does.
    #[test]
    fn clamping_anti_windup() {
        let mut pid = Pid::new(1.0, 1.0, 0.0, -0.5, 0.5);
        for _ in 0..100 {
            let out = pid.update(2.0, 0.0, 0.1);
            assert_eq!(out.value, 0.5);
            assert!(out.saturated);
        }
        assert_eq!(pid.integral(), 0.0, "no windup while saturated");
        pid.update(-0.1, 0.0, 0.1);
        assert!((pid.integral() + 0.01).abs() < 1e-15);
    }

    /// The integral term alone never exceeds the output range.
    #[test]
    fn integrator_clamped_to_output_range() {
        let mut pid = Pid::new(0.0, 2.0, 1.0, -1.0, 1.0);
        for _ in 0..1000 {
            pid.update(1e-3, -1e9, 1.0); // raw below u_min, error positive: integrates
        }
        assert!((pid.integral() - 0.5).abs() < 1e-12, "I <= u_max/ki");
    }

    /// Preloading gives the requested output on the next update (bumpless transfer).
    #[test]
    fn preload_is_bumpless() {
        let mut pid = Pid::new(0.05, 0.001, 0.0, -0.26, 0.26);
        pid.preload(0.1, 1.0, 0.0);
        let out = pid.update(1.0, 0.0, 0.04);
        assert!((out.value - 0.1).abs() < 1e-12);
    }
}
