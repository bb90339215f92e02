//! Kinematics of the navigation model: the rotation `R(Θ)` and the Euler-rate matrix `T(Θ)`
//! (thesis section 2.5.1, eq. 2.25–2.29, from Fossen \[10\]), their partial derivatives with
//! respect to the Euler angles (the blocks of the EKF Jacobian), and angle wrapping.
//!
//! Inputs: Euler angles `Θ = [φ, θ, ψ]` \[rad\] (ZYX convention, roll, pitch nose-up, yaw),
//! body-frame vectors (velocity `v` [m/s], angular rate `ω` [rad/s]), gravity `g` [m/s²].
//! Outputs: 3×3 matrices. Frames: NED earth frame {n}, body frame {b} (x forward, y starboard,
//! z down). `R(Θ) = R_b^n`, so `ṗ^n = R(Θ) v^b` (eq. 2.27) and `Θ̇ = T(Θ) ω^b` (eq. 2.28).

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Wraps an angle to `(−π, π]` \[rad\].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    // π − ((π − a) mod 2π) lies in (−π, π]: a = π maps to π, a = −π maps to π.
    PI - (PI - a).rem_euclid(2.0 * PI)
}

/// The skew-symmetric (cross-product) matrix `S(a)`, with `S(a) b = a × b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Sines and cosines of the three Euler angles, computed once per evaluation point.
#[derive(Debug, Clone, Copy)]
pub struct EulerTrig {
    pub sphi: f64,
    pub cphi: f64,
    pub sth: f64,
    pub cth: f64,
    pub spsi: f64,
    pub cpsi: f64,
}

impl EulerTrig {
    /// Evaluates the trigonometric functions at `Θ = [φ, θ, ψ]` \[rad\].
    #[inline]
    pub fn new(theta: &Vector3<f64>) -> Self {
        let (sphi, cphi) = theta.x.sin_cos();
        let (sth, cth) = theta.y.sin_cos();
        let (spsi, cpsi) = theta.z.sin_cos();
        Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }

    /// `R_b^n(Θ) = R_z,ψ R_y,θ R_x,φ`, eq. 2.25–2.26.
    #[inline]
    pub fn r(&self) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        } = *self;
        Matrix3::new(
            cpsi * cth,
            -spsi * cphi + cpsi * sth * sphi,
            spsi * sphi + cpsi * cphi * sth,
            spsi * cth,
            cpsi * cphi + sphi * sth * spsi,
            -cpsi * sphi + sth * spsi * cphi,
            -sth,
            cth * sphi,
            cth * cphi,
        )
    }

    /// `T_Θ(Θ)`, eq. 2.29. Singular at `θ = ±π/2`; the caller checks `cos θ` first.
    #[inline]
    pub fn t(&self) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            ..
        } = *self;
        let tth = sth / cth;
        Matrix3::new(
            1.0,
            sphi * tth,
            cphi * tth,
            0.0,
            cphi,
            -sphi,
            0.0,
            sphi / cth,
            cphi / cth,
        )
    }

    /// `R(Θ)ᵀ g_n` with `g_n = [0, 0, g]`: gravity in the body frame [m/s²].
    #[inline]
    pub fn gravity_body(&self, g: f64) -> Vector3<f64> {
        Vector3::new(-self.sth, self.cth * self.sphi, self.cth * self.cphi) * g
    }

    /// `M = ∂(R(Θ) v)/∂Θ` (columns ∂/∂φ, ∂/∂θ, ∂/∂ψ).
    ///
    /// With `dR_x/dφ = R_x S(e₁)`, `dR_y/dθ = R_y S(e₂)` and `dR_z/dψ = S(e₃) R_z`:
    /// `∂(Rv)/∂φ = R (e₁ × v)`, `∂(Rv)/∂θ = R_z R_y (e₂ × R_x v)`, `∂(Rv)/∂ψ = e₃ × (R v)`.
    pub fn d_rv_d_theta(&self, v: &Vector3<f64>) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        } = *self;
        let r = self.r();
        // ∂/∂φ: R (e₁ × v) = R [0, −v_z, v_y].
        let c_phi = r * Vector3::new(0.0, -v.z, v.y);
        // ∂/∂θ: R_z R_y (e₂ × (R_x v)).
        let rx_v = Vector3::new(v.x, cphi * v.y - sphi * v.z, sphi * v.y + cphi * v.z);
        let e2x = Vector3::new(rx_v.z, 0.0, -rx_v.x);
        let ry_e2x = Vector3::new(cth * e2x.x + sth * e2x.z, e2x.y, -sth * e2x.x + cth * e2x.z);
        let c_th = Vector3::new(
            cpsi * ry_e2x.x - spsi * ry_e2x.y,
            spsi * ry_e2x.x + cpsi * ry_e2x.y,
            ry_e2x.z,
        );
        // ∂/∂ψ: e₃ × (R v) = [−(Rv)_y, (Rv)_x, 0].
        let rv = r * v;
        let c_psi = Vector3::new(-rv.y, rv.x, 0.0);
        Matrix3::from_columns(&[c_phi, c_th, c_psi])
    }

    /// `N = ∂(T(Θ) ω)/∂Θ`. With `a = q sφ + r cφ` and `b = q cφ − r sφ`,
    /// `T ω = [p + a tθ, b, a / cθ]`, so (∂a/∂φ = b, ∂b/∂φ = −a, d(1/cθ)/dθ = tθ/cθ):
    ///
    /// ```text
    ///     | b tθ    a / cθ²      0 |
    /// N = | −a      0            0 |
    ///     | b / cθ  a tθ / cθ    0 |
    /// ```
    pub fn d_tw_d_theta(&self, w: &Vector3<f64>) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            ..
        } = *self;
        let a = w.y * sphi + w.z * cphi;
        let b = w.y * cphi - w.z * sphi;
        let tth = sth / cth;
        Matrix3::new(
            b * tth,
            a / (cth * cth),
            0.0,
            -a,
            0.0,
            0.0,
            b / cth,
            a * tth / cth,
            0.0,
        )
    }

    /// `K = ∂(R(Θ)ᵀ g_n)/∂Θ` with `Rᵀ g_n = g [−sθ, cθ sφ, cθ cφ]`.
    pub fn d_rtg_d_theta(&self, g: f64) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            ..
        } = *self;
        Matrix3::new(
            0.0,
            -cth,
            0.0,
            cth * cphi,
            -sth * sphi,
            0.0,
            -cth * sphi,
            -sth * cphi,
            0.0,
        ) * g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angles() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, -0.2, 2.5),
            Vector3::new(-0.3, 0.4, -3.0),
            Vector3::new(0.7, 1.2, 0.3),
        ]
    }

    /// R is a rotation (eq. 2.24: RᵀR = I, det R = 1) and equals R_z R_y R_x (eq. 2.25).
    #[test]
    fn rotation_is_orthonormal_and_zyx() {
        for th in angles() {
            let r = EulerTrig::new(&th).r();
            // Round-off of a product of three unit-norm factors: a few ulp.
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), th.x);
            let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), th.y);
            let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), th.z);
            let zyx = (rz * ry * rx).into_inner();
            assert!((r - zyx).norm() < 1e-14);
        }
    }

    /// T(Θ) inverts the Euler-rate map ω = [φ̇ − ψ̇ sθ, θ̇ cφ + ψ̇ cθ sφ, −θ̇ sφ + ψ̇ cθ cφ].
    #[test]
    fn t_inverts_the_body_rate_map() {
        for th in angles() {
            let e = EulerTrig::new(&th);
            let rates = Vector3::new(0.3, -0.2, 0.1);
            let w = Vector3::new(
                rates.x - rates.z * e.sth,
                rates.y * e.cphi + rates.z * e.cth * e.sphi,
                -rates.y * e.sphi + rates.z * e.cth * e.cphi,
            );
            assert!((e.t() * w - rates).norm() < 1e-13);
        }
    }

    /// The analytic Jacobian blocks match central finite differences (step 1e-6 rad: the
    /// truncation error O(h²) ≈ 1e-12 and the round-off O(ε/h) ≈ 1e-10 bound the tolerance).
    #[test]
    fn jacobian_blocks_match_finite_differences() {
        let v = Vector3::new(1.4, -0.2, 0.3);
        let w = Vector3::new(0.05, -0.1, 0.2);
        let g = 9.81;
        let h = 1e-6;
        for th in angles() {
            let e = EulerTrig::new(&th);
            let (m, n, k) = (e.d_rv_d_theta(&v), e.d_tw_d_theta(&w), e.d_rtg_d_theta(g));
            for j in 0..3 {
                let mut tp = th;
                let mut tm = th;
                tp[j] += h;
                tm[j] -= h;
                let (ep, em) = (EulerTrig::new(&tp), EulerTrig::new(&tm));
                let dm = (ep.r() * v - em.r() * v) / (2.0 * h);
                let dn = (ep.t() * w - em.t() * w) / (2.0 * h);
                let dk = (ep.gravity_body(g) - em.gravity_body(g)) / (2.0 * h);
                assert!((m.column(j) - dm).norm() < 1e-8, "M col {j} at {th:?}");
                assert!((n.column(j) - dn).norm() < 1e-8, "N col {j} at {th:?}");
                assert!((k.column(j) - dk).norm() < 1e-7, "K col {j} at {th:?}");
            }
        }
    }

    #[test]
    fn wrap_angle_cases() {
        let cases = [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (2.0 * PI + 0.1, 0.1),
            (-2.0 * PI - 0.1, -0.1),
            (7.0, 7.0 - 2.0 * PI),
        ];
        for (a, want) in cases {
            assert!(
                (wrap_angle(a) - want).abs() < 1e-12,
                "wrap({a}) = {}",
                wrap_angle(a)
            );
        }
    }

    #[test]
    fn skew_is_cross_product() {
        let a = Vector3::new(1.0, -2.0, 0.5);
        let b = Vector3::new(0.3, 0.7, -1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }
}
