//! Fixed-step RK4 over one sub-step for the state x = (η, ν), with the actuator values and
//! the ocean current held constant over the sub-step (zero-order hold).
//!
//! ```text
//! η̇ = J_Θ(η) ν                                               (eq. 2.30-2.31)
//! ν̇_r = M⁻¹ (τ(ξ, ν_r) − C_RB(ν_r)ν_r − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η))   (eq. 2.32)
//! ν̇ = ν̇_r + [−ω × v_c^b, 0]                                  (current constant in NED)
//! ```
//! The plant calls [`rk4_substep`] `substeps` times per tick, wraps φ and ψ to (−π, π] with
//! [`wrap_pi`] after each sub-step, and checks the result for finiteness and the pitch limit.

use nalgebra::{Vector3, Vector6};

use crate::actuators::{tau, ActuatorState};
use crate::vehicle::{EulerTrig, VehicleModel};

/// Inputs held constant over a sub-step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldInputs {
    /// Applied actuators.
    pub actuators: ActuatorState,
    /// Ocean current in NED [m/s].
    pub current_ned_mps: Vector3<f64>,
}

/// Time derivative of the state and the relative velocity used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivative {
    /// η̇ = [Ṅ, Ė, Ḋ, φ̇, θ̇, ψ̇].
    pub eta_dot: Vector6<f64>,
    /// ν̇ = [u̇, v̇, ẇ, ṗ, q̇, ṙ] (time derivative of the body-frame velocity components).
    pub nu_dot: Vector6<f64>,
    /// ν_r = ν − ν_c.
    pub nu_r: Vector6<f64>,
    /// Trig of the Euler angles of the state it was evaluated at.
    pub trig: EulerTrig,
}

/// Evaluate the equations of motion at (η, ν).
pub fn derivative(
    model: &VehicleModel,
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
    held: &HeldInputs,
) -> Derivative {
    derivative_with_trig(model, nu, held, EulerTrig::new(eta[3], eta[4], eta[5]))
}

/// Evaluate the equations of motion at (η, ν) given the trig of η's Euler angles (the
/// derivative does not depend on the position).
#[inline]
pub fn derivative_with_trig(
    model: &VehicleModel,
    nu: &Vector6<f64>,
    held: &HeldInputs,
    t: EulerTrig,
) -> Derivative {
    let r = t.ned_from_body();
    let v = nu.fixed_rows::<3>(0).into_owned();
    let w = nu.fixed_rows::<3>(3).into_owned();
    // Current in body axes, v_c^b = Rᵀ v_c^n.
    let c = &held.current_ned_mps;
    // (Component-wise, as `== Vector3::zeros()` compares, without the iterator.)
    let vc_b = if c.x == 0.0 && c.y == 0.0 && c.z == 0.0 {
        Vector3::zeros()
    } else {
        r.tr_mul(&held.current_ned_mps)
    };
    let nu_r = Vector6::new(
        nu[0] - vc_b.x,
        nu[1] - vc_b.y,
        nu[2] - vc_b.z,
        nu[3],
        nu[4],
        nu[5],
    );
    let rhs = tau(model, &held.actuators, &nu_r)
        - model.coriolis_rb(&nu_r)
        - model.coriolis_added(&nu_r)
        - model.damping(&nu_r)
        - model.restoring(&t);
    let mut nu_dot = model.m_inv * rhs;
    // d/dt (Rᵀ v_c^n) = −ω × v_c^b for v_c^n constant.
    let vc_dot = -w.cross(&vc_b);
    nu_dot[0] += vc_dot.x;
    nu_dot[1] += vc_dot.y;
    nu_dot[2] += vc_dot.z;
    let p_dot = r * v;
    // Θ̇ = T_Θ(Θ) ω, eq. 2.29, written out (one division).
    let inv_cth = 1.0 / t.cth;
    let sq_cr = t.sphi * w.y + t.cphi * w.z;
    let th_dot = Vector3::new(
        w.x + sq_cr * t.sth * inv_cth,
        t.cphi * w.y - t.sphi * w.z,
        sq_cr * inv_cth,
    );
    Derivative {
        eta_dot: Vector6::new(p_dot.x, p_dot.y, p_dot.z, th_dot.x, th_dot.y, th_dot.z),
        nu_dot,
        nu_r,
        trig: t,
    }
}

/// One classical RK4 step of length `h` from (η, ν). `k1` may be supplied when the caller
/// already evaluated the derivative at the start with the same held inputs (bit-identical
/// to recomputing it). The stage trig comes from the start's by angle addition
/// ([`EulerTrig::shifted`]). Returns (η₁, ν₁) and the trig of η₁'s angles by the same
/// angle addition (the plant resynchronises with exact `sin_cos` once per tick).
pub fn rk4_substep(
    model: &VehicleModel,
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
    held: &HeldInputs,
    h: f64,
    k1: Option<&Derivative>,
) -> (Vector6<f64>, Vector6<f64>, EulerTrig) {
    let k1 = match k1 {
        Some(k) => *k,
        None => derivative(model, eta, nu, held),
    };
    let s = rk4_step(model, eta, nu, held, h, &k1);
    (s.eta1, s.nu1, s.trig1())
}

/// The result of [`rk4_step`]: the end state, and what [`Rk4Step::trig1`] needs to carry the
/// start's trig to the end by angle addition (computed only when the caller wants it).
pub(crate) struct Rk4Step {
    pub eta1: Vector6<f64>,
    pub nu1: Vector6<f64>,
    start_trig: EulerTrig,
    d_angles: [f64; 3],
}

impl Rk4Step {
    /// Trig of η₁'s angles by angle addition from the start's, as [`rk4_substep`] returns it.
    pub fn trig1(&self) -> EulerTrig {
        let [a, b, c] = self.d_angles;
        self.start_trig.shifted(a, b, c)
    }
}

/// [`rk4_substep`] with k1 given, leaving the end trig to [`Rk4Step::trig1`] (the plant does
/// not need it at a tick's last sub-step, where it computes the exact `sin_cos`).
pub(crate) fn rk4_step(
    model: &VehicleModel,
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
    held: &HeldInputs,
    h: f64,
    k1: &Derivative,
) -> Rk4Step {
    let hh = 0.5 * h;
    let stage = |k: &Derivative, c: f64| {
        let trig = k1
            .trig
            .shifted(c * k.eta_dot[3], c * k.eta_dot[4], c * k.eta_dot[5]);
        derivative_with_trig(model, &(nu + c * k.nu_dot), held, trig)
    };
    let k2 = stage(k1, hh);
    let k3 = stage(&k2, hh);
    let k4 = stage(&k3, h);
    let s = h / 6.0;
    let d_eta = s * (k1.eta_dot + 2.0 * k2.eta_dot + 2.0 * k3.eta_dot + k4.eta_dot);
    let eta1 = eta + d_eta;
    let nu1 = nu + s * (k1.nu_dot + 2.0 * k2.nu_dot + 2.0 * k3.nu_dot + k4.nu_dot);
    Rk4Step {
        eta1,
        nu1,
        start_trig: k1.trig,
        d_angles: [d_eta[3], d_eta[4], d_eta[5]],
    }
}

/// Wrap an angle to (−π, π]; values already in range are returned unchanged (bit-exact).
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_cases() {
        let cases = [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (1.5 * PI, -0.5 * PI),
            (-1.5 * PI, 0.5 * PI),
            (7.0, 7.0 - 2.0 * PI),
            (0.3, 0.3),
        ];
        for (a, want) in cases {
            let got = wrap_pi(a);
            assert!((got - want).abs() < 1e-12, "{a} -> {got}, want {want}");
            assert!(got > -PI && got <= PI);
        }
    }
}
