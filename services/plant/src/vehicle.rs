//! The REMUS 100 in 6 DOF: kinematics (thesis eq. 2.21-2.31) and kinetics (eq. 2.32).
//!
//! ```text
//! η̇ = J_Θ(η) ν                                                     (2.30)
//! M ν̇_r + C(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ,   M = M_RB + M_A       (2.32)
//! ```
//!
//! * η = [N, E, D, φ, θ, ψ] (m, m, m, rad, rad, rad), NED position of the CO and ZYX Euler
//!   angles; ν = [u, v, w, p, q, r] (m/s, rad/s) body-frame velocity over ground.
//! * ν_r = ν − ν_c with ν_c = [R(Θ)ᵀ v_c^n, 0, 0, 0] the ocean current in body axes.
//! * M_RB: eq. A.1 (printed as "C_RB" in the thesis; it is the rigid-body mass matrix about
//!   the CO, consistent with m = 30.479 kg and r_g = [0, 0, 0.0196] m:
//!   m z_g = 30.479 · 0.0196 = 0.597). M_A: eq. A.2. Both are symmetric.
//! * C_RB(ν_r): eq. A.4 with I_b the lower-right 3×3 block of M_RB (the inertia about the CO:
//!   diag(0.189, 3.462, 3.45) = Prestero's I_g = diag(0.177, 3.45, 3.45) + m z_g² on the
//!   x and y axes). C_A(ν_r): eq. A.5 with the A_ij blocks of M_A (eq. A.6). Both are
//!   skew-symmetric, so νᵀCν = 0 and, without damping and forcing, ½νᵀMν is conserved.
//!   Eq. 2.32 is evaluated in ν_r for both, as printed; for a current that is constant and
//!   irrotational in NED this is exact (Fossen 2021, Property 8.1: C_RB(x)x is the same for
//!   every parametrisation, and M_RB ν̇_r + C_RB(ν_r)ν_r = M_RB ν̇ + C_RB(ν)ν).
//!   The state is (η, ν); ν̇ = ν̇_r + ν̇_c with ν̇_c = [−ω × v_c^b, 0] for a current constant in NED.
//! * D(ν_r): eq. A.3; the hydrodynamic damping force is −D(ν_r)ν_r.
//! * g(η): restoring forces from W = 299 N, B = 306 N, r_g, r_b (Table A.1; Fossen 2021 eq. 4.6).
//! * τ: propeller and fins, see [`crate::actuators`].
//!
//! In the hot path C ν, D ν and g are evaluated as vectors (cross products) to avoid building
//! 6×6 matrices; the matrix forms [`VehicleModel::c_rb_matrix`], [`VehicleModel::c_a_matrix`]
//! and [`VehicleModel::d_matrix`] follow the printed equations and a test checks both agree.
//!
//! References: thesis Appendix A and Table A.1; T. Prestero (2001), "Verification of a
//! six-degree of freedom simulation model for the REMUS AUV", MIT/WHOI; T. I. Fossen (2021),
//! Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., Wiley.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::config::{ConfigError, DampingConfig, VehicleConfig};

/// Skew-symmetric matrix S(a) with S(a) b = a × b (Fossen's S(·), used in eq. A.4-A.5).
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Sines and cosines of the Euler angles, computed once per evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerTrig {
    /// sin φ, cos φ
    pub sphi: f64,
    /// cos φ
    pub cphi: f64,
    /// sin θ
    pub sth: f64,
    /// cos θ
    pub cth: f64,
    /// sin ψ
    pub spsi: f64,
    /// cos ψ
    pub cpsi: f64,
}

impl EulerTrig {
    /// From roll φ, pitch θ, yaw ψ \[rad\].
    pub fn new(phi: f64, theta: f64, psi: f64) -> Self {
        let (sphi, cphi) = phi.sin_cos();
        let (sth, cth) = theta.sin_cos();
        let (spsi, cpsi) = psi.sin_cos();
        Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }

    /// The trig of the angles (φ + dφ, θ + dθ, ψ + dψ) by the angle-addition formulas, with
    /// sin/cos of the small increments from their Taylor series when |d| < 0.1 rad
    /// (truncation error < 0.1¹¹/11! ≈ 2.5e-19, below rounding). Used for the RK4 stages,
    /// whose angles differ from the sub-step start by h/2 or h times the angle rates; a
    /// third of the cost of three `sin_cos` calls.
    pub fn shifted(&self, d_phi: f64, d_theta: f64, d_psi: f64) -> Self {
        let (sp, cp) = rotate(self.sphi, self.cphi, d_phi);
        let (st, ct) = rotate(self.sth, self.cth, d_theta);
        let (ss, cs) = rotate(self.spsi, self.cpsi, d_psi);
        Self {
            sphi: sp,
            cphi: cp,
            sth: st,
            cth: ct,
            spsi: ss,
            cpsi: cs,
        }
    }

    /// R_b^n(Θ) = R_z,ψ R_y,θ R_x,φ, eq. 2.25-2.26 (maps body vectors to NED).
    pub fn ned_from_body(&self) -> Matrix3<f64> {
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

    /// T_Θ(Θ), eq. 2.29 (Euler-angle rates from body angular velocity). Singular at θ = ±90°;
    /// the plant stops before `max_pitch_rad`.
    pub fn t_theta(&self) -> Matrix3<f64> {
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
}

/// sin and cos of a small angle: Taylor series to x¹¹ / x¹² (Horner form, multiplications
/// only) for |x| < 0.1, else `sin_cos`.
pub fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 0.1 {
        const S3: f64 = -1.0 / 6.0;
        const S5: f64 = 1.0 / 120.0;
        const S7: f64 = -1.0 / 5040.0;
        const S9: f64 = 1.0 / 362_880.0;
        const S11: f64 = -1.0 / 39_916_800.0;
        const C2: f64 = -0.5;
        const C4: f64 = 1.0 / 24.0;
        const C6: f64 = -1.0 / 720.0;
        const C8: f64 = 1.0 / 40_320.0;
        const C10: f64 = -1.0 / 3_628_800.0;
        const C12: f64 = 1.0 / 479_001_600.0;
        let x2 = x * x;
        let s = x + x * x2 * (S3 + x2 * (S5 + x2 * (S7 + x2 * (S9 + x2 * S11))));
        let c = 1.0 + x2 * (C2 + x2 * (C4 + x2 * (C6 + x2 * (C8 + x2 * (C10 + x2 * C12)))));
        (s, c)
    } else {
        x.sin_cos()
    }
}

/// (sin(a + d), cos(a + d)) from (sin a, cos a) and d.
fn rotate(s: f64, c: f64, d: f64) -> (f64, f64) {
    if d == 0.0 {
        return (s, c);
    }
    let (sd, cd) = small_sin_cos(d);
    (s * cd + c * sd, c * cd - s * sd)
}

/// R_b^n(Θ) for roll φ, pitch θ, yaw ψ \[rad\], eq. 2.26.
pub fn ned_from_body(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    EulerTrig::new(phi, theta, psi).ned_from_body()
}

/// J_Θ(η) = blockdiag(R_b^n(Θ), T_Θ(Θ)), eq. 2.31.
pub fn j_theta(phi: f64, theta: f64, psi: f64) -> Matrix6<f64> {
    let t = EulerTrig::new(phi, theta, psi);
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.ned_from_body());
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&t.t_theta());
    j
}

/// Precomputed vehicle model built from a [`VehicleConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    /// M_RB, eq. A.1.
    pub m_rb: Matrix6<f64>,
    /// M_A, eq. A.2.
    pub m_a: Matrix6<f64>,
    /// M = M_RB + M_A (symmetric positive definite, checked).
    pub m: Matrix6<f64>,
    /// M⁻¹ (from the Cholesky factor).
    pub m_inv: Matrix6<f64>,
    /// Vehicle mass m = `M_RB[0][0]` \[kg\].
    pub mass_kg: f64,
    /// I_b: lower-right block of M_RB [kg m²] (inertia about the CO).
    pub i_b: Matrix3<f64>,
    /// r_g^b \[m\].
    pub r_g: Vector3<f64>,
    /// r_b^b \[m\].
    pub r_b: Vector3<f64>,
    a11: Matrix3<f64>,
    a12: Matrix3<f64>,
    a21: Matrix3<f64>,
    a22: Matrix3<f64>,
    damping: DampingConfig,
    /// W \[N\].
    pub weight_n: f64,
    /// B \[N\].
    pub buoyancy_n: f64,
    /// ρ [kg/m³].
    pub rho: f64,
    /// K_T ρ D⁴ [kg m]: thrust per (rev/s)², eq. 2.33. Thesis: 2.5075·1025·0.1397⁴ = 0.97894.
    pub thrust_coeff: f64,
    /// K_Q ρ D⁵ [kg m²]: torque per (rev/s)², eq. 2.34. Thesis: 0.3203·1025·0.1397⁵ = 0.017469.
    pub torque_coeff: f64,
    /// ½ ρ c_L,α S_fin [kg/m], eq. 2.35-2.38. Thesis: ½·1025·3.12·6.65e-3 = 10.633.
    pub fin_coeff: f64,
    /// x_fin \[m\].
    pub x_fin: f64,
}

fn mat6(a: &[[f64; 6]; 6]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| a[i][j])
}

impl VehicleModel {
    /// Build and check the model: M = M_RB + M_A must be symmetric (|M_ij − M_ji| ≤ 1e-9)
    /// and positive definite (Cholesky succeeds).
    pub fn new(cfg: &VehicleConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let m_rb = mat6(&cfg.m_rb);
        let m_a = mat6(&cfg.m_a);
        for (name, mm) in [("m_rb", &m_rb), ("m_a", &m_a)] {
            for i in 0..6 {
                for j in (i + 1)..6 {
                    if (mm[(i, j)] - mm[(j, i)]).abs() > 1e-9 {
                        return Err(ConfigError::new(
                            format!("plant.vehicle.{name}[{i}][{j}]"),
                            mm[(i, j)],
                            format!(
                                "equal to {name}[{j}][{i}] = {} (the mass matrix must be symmetric for energy conservation)",
                                mm[(j, i)]
                            ),
                        ));
                    }
                }
            }
        }
        let m = m_rb + m_a;
        let chol = m.cholesky().ok_or_else(|| {
            ConfigError::new(
                "plant.vehicle.m_rb + plant.vehicle.m_a",
                "M",
                "a positive definite matrix",
            )
        })?;
        let m_inv = chol.inverse();
        let p = &cfg.propeller;
        let rho = cfg.rho_kg_m3;
        Ok(Self {
            m_rb,
            m_a,
            m,
            m_inv,
            mass_kg: cfg.m_rb[0][0],
            i_b: m_rb.fixed_view::<3, 3>(3, 3).into_owned(),
            r_g: Vector3::from(cfg.r_g_m),
            r_b: Vector3::from(cfg.r_b_m),
            a11: m_a.fixed_view::<3, 3>(0, 0).into_owned(),
            a12: m_a.fixed_view::<3, 3>(0, 3).into_owned(),
            a21: m_a.fixed_view::<3, 3>(3, 0).into_owned(),
            a22: m_a.fixed_view::<3, 3>(3, 3).into_owned(),
            damping: cfg.damping.clone(),
            weight_n: cfg.weight_n,
            buoyancy_n: cfg.buoyancy_n,
            rho,
            thrust_coeff: p.k_t * rho * p.d_prop_m.powi(4),
            torque_coeff: p.k_q * rho * p.d_prop_m.powi(5),
            fin_coeff: 0.5 * rho * cfg.fins.cl_alpha * cfg.fins.s_fin_m2,
            x_fin: cfg.fins.x_fin_m,
        })
    }

    /// C_RB(ν) as printed in eq. A.4:
    /// `[[0, −mS(v) − mS(ω)S(r_g)], [−mS(v) + mS(r_g)S(ω), −S(I_b ω)]]`.
    pub fn c_rb_matrix(&self, nu: &Vector6<f64>) -> Matrix6<f64> {
        let v = nu.fixed_rows::<3>(0).into_owned();
        let w = nu.fixed_rows::<3>(3).into_owned();
        let m = self.mass_kg;
        let sv = skew(&v);
        let sw = skew(&w);
        let sr = skew(&self.r_g);
        let mut c = Matrix6::zeros();
        c.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-m * sv - m * sw * sr));
        c.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-m * sv + m * sr * sw));
        c.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(-skew(&(self.i_b * w))));
        c
    }

    /// C_A(ν_r) as printed in eq. A.5 with a₁ = A₁₁v + A₁₂ω, a₂ = A₂₁v + A₂₂ω:
    /// `[[0, −S(a₁)], [−S(a₁), −S(a₂)]]`.
    pub fn c_a_matrix(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        let v = nu_r.fixed_rows::<3>(0).into_owned();
        let w = nu_r.fixed_rows::<3>(3).into_owned();
        let a1 = self.a11 * v + self.a12 * w;
        let a2 = self.a21 * v + self.a22 * w;
        let mut c = Matrix6::zeros();
        c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&a1)));
        c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-skew(&a1)));
        c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-skew(&a2)));
        c
    }

    /// D(ν_r) as printed in eq. A.3.
    pub fn d_matrix(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        let d = &self.damping;
        let [u, v, w, p, q, r] = [nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]];
        let mut m = Matrix6::zeros();
        m[(0, 0)] = d.d11 * u.abs();
        m[(1, 1)] = d.d22 * v.abs();
        m[(1, 5)] = d.d26 * r.abs();
        m[(2, 2)] = d.d33 * w.abs();
        m[(2, 4)] = d.d35 * q.abs();
        m[(3, 3)] = d.d44 * p.abs();
        m[(4, 2)] = d.d53 * w.abs();
        m[(4, 4)] = d.d55 * q.abs();
        m[(5, 1)] = d.d62 * v.abs();
        m[(5, 5)] = d.d66 * r.abs();
        m
    }

    /// C_RB(ν)ν, equal to `c_rb_matrix(ν) * ν`:
    /// `[m ω×v + m ω×(ω×r_g), m r_g×(ω×v) + ω×(I_b ω)]`.
    #[inline]
    pub fn coriolis_rb(&self, nu: &Vector6<f64>) -> Vector6<f64> {
        let v = nu.fixed_rows::<3>(0).into_owned();
        let w = nu.fixed_rows::<3>(3).into_owned();
        let m = self.mass_kg;
        let wxv = w.cross(&v);
        let f = m * (wxv + w.cross(&w.cross(&self.r_g)));
        let t = m * self.r_g.cross(&wxv) + w.cross(&(self.i_b * w));
        Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
    }

    /// C_A(ν_r)ν_r, equal to `c_a_matrix(ν_r) * ν_r`: `[ω × a₁, v × a₁ + ω × a₂]`.
    #[inline]
    pub fn coriolis_added(&self, nu_r: &Vector6<f64>) -> Vector6<f64> {
        let v = nu_r.fixed_rows::<3>(0).into_owned();
        let w = nu_r.fixed_rows::<3>(3).into_owned();
        let a1 = self.a11 * v + self.a12 * w;
        let a2 = self.a21 * v + self.a22 * w;
        let f = w.cross(&a1);
        let t = v.cross(&a1) + w.cross(&a2);
        Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
    }

    /// D(ν_r)ν_r, equal to `d_matrix(ν_r) * ν_r`.
    pub fn damping(&self, nu_r: &Vector6<f64>) -> Vector6<f64> {
        let d = &self.damping;
        let [u, v, w, p, q, r] = [nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]];
        Vector6::new(
            d.d11 * u.abs() * u,
            d.d22 * v.abs() * v + d.d26 * r.abs() * r,
            d.d33 * w.abs() * w + d.d35 * q.abs() * q,
            d.d44 * p.abs() * p,
            d.d53 * w.abs() * w + d.d55 * q.abs() * q,
            d.d62 * v.abs() * v + d.d66 * r.abs() * r,
        )
    }

    /// Restoring forces g(η) (left-hand side of eq. 2.32; Fossen 2021 eq. 4.6):
    /// ```text
    /// g = [ (W−B) sθ, −(W−B) cθ sφ, −(W−B) cθ cφ,
    ///       −(y_g W − y_b B) cθ cφ + (z_g W − z_b B) cθ sφ,
    ///        (z_g W − z_b B) sθ + (x_g W − x_b B) cθ cφ,
    ///       −(x_g W − x_b B) cθ sφ − (y_g W − y_b B) sθ ]
    /// ```
    /// With W − B = −7 N the vehicle is pulled up; z_g W = 5.86 N m gives roll and pitch stiffness.
    pub fn restoring(&self, t: &EulerTrig) -> Vector6<f64> {
        let (w, b) = (self.weight_n, self.buoyancy_n);
        let (rg, rb) = (&self.r_g, &self.r_b);
        let wb = w - b;
        let xm = rg.x * w - rb.x * b;
        let ym = rg.y * w - rb.y * b;
        let zm = rg.z * w - rb.z * b;
        Vector6::new(
            wb * t.sth,
            -wb * t.cth * t.sphi,
            -wb * t.cth * t.cphi,
            -ym * t.cth * t.cphi + zm * t.cth * t.sphi,
            zm * t.sth + xm * t.cth * t.cphi,
            -xm * t.cth * t.sphi - ym * t.sth,
        )
    }

    /// Kinetic energy ½ νᵀ M ν \[J\] (with ν_r when there is a current).
    pub fn kinetic_energy(&self, nu: &Vector6<f64>) -> f64 {
        0.5 * nu.dot(&(self.m * nu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> VehicleModel {
        VehicleModel::new(&VehicleConfig::remus100_thesis()).unwrap()
    }

    fn sample_nu(k: u32) -> Vector6<f64> {
        let f = f64::from(k);
        Vector6::new(
            1.3 + 0.1 * f.sin(),
            0.2 * (1.3 * f).cos(),
            -0.15 * (0.7 * f).sin(),
            0.3 * (2.1 * f).cos(),
            -0.2 * (0.4 * f).sin(),
            0.25 * (1.7 * f).cos(),
        )
    }

    /// The vector forms used in the hot path equal the printed matrix forms times ν.
    #[test]
    fn vector_forms_equal_matrix_forms() {
        let m = model();
        for k in 0..50 {
            let nu = sample_nu(k);
            let e1 = (m.c_rb_matrix(&nu) * nu - m.coriolis_rb(&nu)).norm();
            let e2 = (m.c_a_matrix(&nu) * nu - m.coriolis_added(&nu)).norm();
            let e3 = (m.d_matrix(&nu) * nu - m.damping(&nu)).norm();
            assert!(e1 < 1e-12 && e2 < 1e-12 && e3 < 1e-9, "{e1} {e2} {e3}");
        }
    }

    /// Energy conservation needs M = Mᵀ and C(ν) = −C(ν)ᵀ (then νᵀCν = 0).
    #[test]
    fn mass_symmetric_and_coriolis_skew() {
        let m = model();
        assert!((m.m - m.m.transpose()).norm() == 0.0);
        for k in 0..50 {
            let nu = sample_nu(k);
            let c = m.c_rb_matrix(&nu) + m.c_a_matrix(&nu);
            assert!((c + c.transpose()).norm() < 1e-12);
            assert!(nu.dot(&(m.coriolis_rb(&nu) + m.coriolis_added(&nu))).abs() < 1e-12);
        }
    }

    /// An asymmetric mass matrix is rejected, naming the entry (energy conservation needs M = Mᵀ).
    #[test]
    fn asymmetric_mass_matrix_rejected() {
        let mut cfg = VehicleConfig::remus100_thesis();
        cfg.m_a[1][5] = -1.5;
        let e = VehicleModel::new(&cfg).unwrap_err();
        assert_eq!(e.field, "plant.vehicle.m_a[1][5]");
        assert!(e.to_string().contains("symmetric"), "{e}");
    }

    /// M_RB (A.1) is consistent with m = 30.479 kg and z_g = 0.0196 m: m z_g = 0.5974 ≈ 0.597.
    #[test]
    fn m_rb_consistent_with_r_g() {
        let m = model();
        assert!((m.m_rb[(0, 4)] - m.mass_kg * m.r_g.z).abs() < 1e-3);
        assert!((m.m_rb[(1, 3)] + m.mass_kg * m.r_g.z).abs() < 1e-3);
        assert!((m.thrust_coeff - 0.97894).abs() < 1e-4);
        assert!((m.torque_coeff - 0.017469).abs() < 1e-5);
        assert!((m.fin_coeff - 10.633).abs() < 1e-3);
    }

    /// The angle-addition trig equals direct sin/cos to within a few ulp.
    #[test]
    fn shifted_trig_matches_direct() {
        let base = EulerTrig::new(0.3, -1.2, 3.1);
        for k in -20..=20 {
            let d = f64::from(k) * 0.0123;
            let a = base.shifted(d, -0.5 * d, 2.0 * d);
            let b = EulerTrig::new(0.3 + d, -1.2 - 0.5 * d, 3.1 + 2.0 * d);
            for (x, y) in [
                (a.sphi, b.sphi),
                (a.cphi, b.cphi),
                (a.sth, b.sth),
                (a.cth, b.cth),
                (a.spsi, b.spsi),
                (a.cpsi, b.cpsi),
            ] {
                assert!((x - y).abs() < 1e-15, "{d}: {x} vs {y}");
            }
        }
    }

    /// R(Θ) of eq. 2.26 equals R_z R_y R_x of eq. 2.23-2.25.
    #[test]
    fn rotation_is_product_of_elementary_rotations() {
        let (phi, th, psi): (f64, f64, f64) = (0.3, -0.4, 2.0);
        let rx = Matrix3::new(
            1.0,
            0.0,
            0.0,
            0.0,
            phi.cos(),
            -phi.sin(),
            0.0,
            phi.sin(),
            phi.cos(),
        );
        let ry = Matrix3::new(
            th.cos(),
            0.0,
            th.sin(),
            0.0,
            1.0,
            0.0,
            -th.sin(),
            0.0,
            th.cos(),
        );
        let rz = Matrix3::new(
            psi.cos(),
            -psi.sin(),
            0.0,
            psi.sin(),
            psi.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        );
        assert!((ned_from_body(phi, th, psi) - rz * ry * rx).norm() < 1e-15);
    }
}
