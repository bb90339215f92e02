//! The EKF recursion of Table 2.1 on fixed-size matrices, generic over the state dimension
//! (`N = 9`, thesis; `N = 15`, aided).
//!
//! * **Model** (eq. 3.7, IMU as input): `ṗ = R(Θ) v`, `Θ̇ = T(Θ) ω`, `v̇ = a` (or
//!   `v̇ = f − ω × v + R(Θ)ᵀ g_n`), plus `ḃ = −β b` for the aided biases, with
//!   `ω = ω_m − b_g`, `a = a_m − b_a`.
//! * **State propagation** over a step `h` from the estimate: the explicit midpoint rule
//!   with the IMU input linearly interpolated between its samples at the step midpoint. For
//!   the thesis model this is *identical* to `x̄ = Φ x̂ + Δ u` with `Φ`, `Δ` the exact
//!   discretisation of eq. 3.7 frozen at the midpoint attitude `Θ̂ + (h/2) T(Θ̂) ω`
//!   (`p̄ = p̂ + h R v̂ + h²/2 R a = p̂ + h R (v̂ + h/2 a)`). The thesis freezes at `Θ̂` itself,
//!   which lags the attitude by half a step (first order); the midpoint makes it second
//!   order at the cost of one more evaluation of the trigonometric functions.
//! * **Covariance propagation**: `P̄ = Φ P̂ Φᵀ + Q_d` with `Φ`, `Q_d` from
//!   [`crate::discretise`] for the chosen [`Linearisation`] at the midpoint state, `Q_d` by
//!   Van Loan from the continuous noise `Q + G_imu Σ_imu G_imuᵀ (+ bias noise)`.
//! * **Update** (Table 2.1): `K = P̄ Hᵀ (H P̄ Hᵀ + R)⁻¹`, `x̂ = x̄ + K ν`, Joseph form
//!   `P̂ = (I − K H) P̄ (I − K H)ᵀ + K R Kᵀ`. `H` selects states (eq. 3.9), so `H P Hᵀ` and
//!   `P Hᵀ` are read off `P` directly, and the Joseph form is evaluated expanded,
//!   `P̄ − K H P̄ − (K H P̄)ᵀ + K S Kᵀ` (the same matrix for any gain, `O(N² M)`).
//! * The thesis filter's `Φ P Φᵀ + Q_d` is computed on the one non-zero block of its `A`
//!   ([`discretise::single_block_propagation`]), not as dense `N × N` products.
//! * **Checks** after every propagation and update: angles wrapped to `(−π, π]`, `P`
//!   symmetrised (`(P + Pᵀ)/2`), state and `P` finite, `P` positive definite (Cholesky).

use crate::config::{AccelModel, Linearisation};
use crate::discretise;
use crate::error::{EstimatorError, Stage};
use crate::kinematics::{skew, wrap_angle, EulerTrig};
use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};

/// `|θ|` beyond 89° is treated as the singularity of `T(Θ)` (eq. 2.29): `cos 89° ≈ 0.01745`.
pub const COS_PITCH_MIN: f64 = 0.017_452_406_437_283_5;

/// Index of the first state of each block.
pub const P_IDX: usize = 0;
pub const THETA_IDX: usize = 3;
pub const V_IDX: usize = 6;
pub const BG_IDX: usize = 9;
pub const BA_IDX: usize = 12;
/// The coloured measurement errors of the 20-state aided filter ([`crate::aided`]):
/// DVL `[ε_u, ε_v, ε_w]`, compass `ε_ψ`, pressure gauge `ε_D`.
pub const DVL_ERR_IDX: usize = 15;
pub const HEADING_ERR_IDX: usize = 18;
pub const DEPTH_ERR_IDX: usize = 19;
/// Number of coloured measurement-error states.
pub const N_ERR: usize = 5;

/// One IMU input `u = [ω_m, a_m]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuInput {
    pub gyro: Vector3<f64>,
    pub accel: Vector3<f64>,
}

impl ImuInput {
    pub const ZERO: Self = Self {
        gyro: Vector3::new(0.0, 0.0, 0.0),
        accel: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn lerp(&self, other: &Self, s: f64) -> Self {
        Self {
            gyro: self.gyro + (other.gyro - self.gyro) * s,
            accel: self.accel + (other.accel - self.accel) * s,
        }
    }
}

/// Bias-state parameters of the aided model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasParams {
    /// `β = 1/τ` [1/s] (0: random walk).
    pub beta: f64,
    /// Gyro-bias PSD `n_bg²` [(rad/s)²/s].
    pub q_bg: f64,
    /// Accelerometer-bias PSD `n_ba²` [(m/s²)²/s].
    pub q_ba: f64,
}

/// Coloured measurement-error states (present iff `N = 20`): pole `β = 1/τ` [1/s] and
/// driving PSD `2σ²/τ` of each, in state order `[u, v, w, ψ, D]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStateParams {
    pub beta: [f64; N_ERR],
    pub q: [f64; N_ERR],
}

/// The model constants, resolved from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    pub accel: AccelModel,
    pub linearisation: Linearisation,
    pub g: f64,
    /// Continuous PSD on the 9 navigation states.
    pub q_nav: [f64; 9],
    /// Gyro white-noise PSD [(rad/s)²/Hz].
    pub q_gyro: f64,
    /// Accelerometer white-noise PSD [(m/s²)²/Hz].
    pub q_accel: f64,
    /// Present iff `N ≥ 15`.
    pub bias: Option<BiasParams>,
    /// Present iff `N = 20`.
    pub errors: Option<ErrorStateParams>,
}

/// Filter state: estimate, covariance, time, held IMU sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter<const N: usize> {
    pub x: SVector<f64, N>,
    pub p: SMatrix<f64, N, N>,
    /// Time of the estimate \[s\].
    pub t_s: f64,
    /// The latest IMU sample (time, input), held or interpolated over the next step.
    pub last_imu: Option<(f64, ImuInput)>,
    pub model: Model,
}

#[inline]
fn v3<const N: usize>(x: &SVector<f64, N>, i: usize) -> Vector3<f64> {
    Vector3::new(x[i], x[i + 1], x[i + 2])
}

#[inline]
fn set_block<const N: usize>(m: &mut SMatrix<f64, N, N>, r: usize, c: usize, b: &Matrix3<f64>) {
    m.fixed_view_mut::<3, 3>(r, c).copy_from(b);
}

impl<const N: usize> Filter<N> {
    const HAS_BIAS: bool = N >= 15;
    const HAS_ERRORS: bool = N > DEPTH_ERR_IDX;

    /// A filter at `x0` with `P₀ = p0`, at time `t_s`. Checks `P₀` and the pitch.
    pub fn new(
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
        t_s: f64,
        model: Model,
    ) -> Result<Self, EstimatorError> {
        let mut f = Self {
            x: x0,
            p: p0,
            t_s,
            last_imu: None,
            model,
        };
        f.wrap_angles();
        f.check(0, Stage::Initialisation)?;
        f.trig_checked(0, &f.x.clone())?;
        Ok(f)
    }

    fn wrap_angles(&mut self) {
        for i in THETA_IDX..THETA_IDX + 3 {
            self.x[i] = wrap_angle(self.x[i]);
        }
    }

    fn trig_checked(&self, tick: u64, x: &SVector<f64, N>) -> Result<EulerTrig, EstimatorError> {
        let trig = EulerTrig::new(&v3(x, THETA_IDX));
        if trig.cth.abs() < COS_PITCH_MIN || !trig.cth.is_finite() {
            return Err(EstimatorError::PitchSingularity {
                tick,
                theta_rad: x[THETA_IDX + 1],
                t_s: self.t_s,
            });
        }
        Ok(trig)
    }

    /// Bias-corrected rate and acceleration at state `x`.
    #[inline]
    fn corrected(&self, x: &SVector<f64, N>, u: &ImuInput) -> (Vector3<f64>, Vector3<f64>) {
        if Self::HAS_BIAS {
            (u.gyro - v3(x, BG_IDX), u.accel - v3(x, BA_IDX))
        } else {
            (u.gyro, u.accel)
        }
    }

    /// `ẋ = f(x, u)` (eq. 3.7 and the bias model) with the trigonometric values at `x`.
    fn f(&self, x: &SVector<f64, N>, u: &ImuInput, trig: &EulerTrig) -> SVector<f64, N> {
        let (w, a) = self.corrected(x, u);
        let v = v3(x, V_IDX);
        let pdot = trig.r() * v;
        let thdot = trig.t() * w;
        let vdot = match self.model.accel {
            AccelModel::BodyLinear => a,
            AccelModel::SpecificForce => a - w.cross(&v) + trig.gravity_body(self.model.g),
        };
        let mut dx = SVector::<f64, N>::zeros();
        dx.fixed_rows_mut::<3>(P_IDX).copy_from(&pdot);
        dx.fixed_rows_mut::<3>(THETA_IDX).copy_from(&thdot);
        dx.fixed_rows_mut::<3>(V_IDX).copy_from(&vdot);
        if let Some(b) = self.model.bias {
            for i in BG_IDX..BA_IDX + 3 {
                dx[i] = -b.beta * x[i];
            }
        }
        if let Some(e) = self.model.errors {
            for j in 0..N_ERR {
                dx[DVL_ERR_IDX + j] = -e.beta[j] * x[DVL_ERR_IDX + j];
            }
        }
        dx
    }

    /// The linearised system matrix at `x` (see [`Linearisation`]).
    fn system_matrix(
        &self,
        x: &SVector<f64, N>,
        u: &ImuInput,
        trig: &EulerTrig,
    ) -> SMatrix<f64, N, N> {
        let (w, _) = self.corrected(x, u);
        let v = v3(x, V_IDX);
        let sf = self.model.accel == AccelModel::SpecificForce;
        let mut f = SMatrix::<f64, N, N>::zeros();
        set_block(&mut f, P_IDX, V_IDX, &trig.r());
        if self.model.linearisation == Linearisation::Jacobian {
            set_block(&mut f, P_IDX, THETA_IDX, &trig.d_rv_d_theta(&v));
            set_block(&mut f, THETA_IDX, THETA_IDX, &trig.d_tw_d_theta(&w));
            if sf {
                set_block(&mut f, V_IDX, THETA_IDX, &trig.d_rtg_d_theta(self.model.g));
                set_block(&mut f, V_IDX, V_IDX, &-skew(&w));
            }
        }
        if let Some(b) = self.model.bias {
            set_block(&mut f, THETA_IDX, BG_IDX, &-trig.t());
            if sf {
                set_block(&mut f, V_IDX, BG_IDX, &-skew(&v));
            }
            set_block(&mut f, V_IDX, BA_IDX, &-Matrix3::identity());
            for i in BG_IDX..BA_IDX + 3 {
                f[(i, i)] = -b.beta;
            }
        }
        if let Some(e) = self.model.errors {
            for j in 0..N_ERR {
                f[(DVL_ERR_IDX + j, DVL_ERR_IDX + j)] = -e.beta[j];
            }
        }
        f
    }

    /// Continuous noise `Q + G Σ Gᵀ` mapped to the states at `x`.
    fn process_psd(&self, x: &SVector<f64, N>, trig: &EulerTrig) -> SMatrix<f64, N, N> {
        let m = &self.model;
        let mut q = SMatrix::<f64, N, N>::zeros();
        for i in 0..9 {
            q[(i, i)] = m.q_nav[i];
        }
        if m.q_gyro > 0.0 {
            // Gyro noise enters Θ̇ through T and, with the specific-force model, v̇ through
            // −ω × v = [v×] ω.
            let t = trig.t();
            let tt = t * t.transpose() * m.q_gyro;
            let mut b = q.fixed_view_mut::<3, 3>(THETA_IDX, THETA_IDX);
            b += tt;
            if m.accel == AccelModel::SpecificForce {
                let sv = skew(&v3(x, V_IDX));
                let cross = t * sv.transpose() * m.q_gyro;
                let mut b = q.fixed_view_mut::<3, 3>(THETA_IDX, V_IDX);
                b += cross;
                let mut b = q.fixed_view_mut::<3, 3>(V_IDX, THETA_IDX);
                b += cross.transpose();
                let mut b = q.fixed_view_mut::<3, 3>(V_IDX, V_IDX);
                b += sv * sv.transpose() * m.q_gyro;
            }
        }
        for i in V_IDX..V_IDX + 3 {
            q[(i, i)] += m.q_accel;
        }
        if let Some(b) = m.bias {
            for i in 0..3 {
                q[(BG_IDX + i, BG_IDX + i)] = b.q_bg;
                q[(BA_IDX + i, BA_IDX + i)] = b.q_ba;
            }
        }
        if let Some(e) = m.errors {
            for j in 0..N_ERR {
                q[(DVL_ERR_IDX + j, DVL_ERR_IDX + j)] = e.q[j];
            }
        }
        q
    }

    /// Propagates the estimate and covariance by `h` \[s\] with the (midpoint) input `u`.
    pub fn propagate(&mut self, tick: u64, h: f64, u: &ImuInput) -> Result<(), EstimatorError> {
        let trig0 = self.trig_checked(tick, &self.x)?;
        let k1 = self.f(&self.x, u, &trig0);
        let x_mid = self.x + k1 * (0.5 * h);
        let trig_mid = self.trig_checked(tick, &x_mid)?;
        let k2 = self.f(&x_mid, u, &trig_mid);
        let qc = self.process_psd(&x_mid, &trig_mid);
        if N == 9 && self.model.linearisation == Linearisation::Frozen {
            // Thesis hot path: A's only block is R at (p, v) (`system_matrix`), A² = 0, and
            // Φ P Φᵀ + Q_d is exact in closed form, computed on that block alone.
            self.p =
                discretise::single_block_propagation(&self.p, &qc, &trig_mid.r(), P_IDX, V_IDX, h);
        } else {
            let a = self.system_matrix(&x_mid, u, &trig_mid);
            let (phi, qd) = if let Some(e) = self.model.errors {
                discretise_with_error_states(&a, &qc, h, &e)
            } else {
                discretise::series(&a, &qc, h)
            };
            self.p = phi * self.p * phi.transpose() + qd;
        }
        self.x += k2 * h;
        self.t_s += h;
        self.wrap_angles();
        self.check(tick, Stage::Predict)
    }

    /// Joseph-form update with `H` selecting the states `idx`, innovation `nu`, measurement
    /// variances `r`. Returns the NIS `νᵀ S⁻¹ ν`.
    pub fn update<const M: usize>(
        &mut self,
        tick: u64,
        stage: Stage,
        idx: [usize; M],
        nu: SVector<f64, M>,
        r: SVector<f64, M>,
    ) -> Result<f64, EstimatorError> {
        let mut pht = SMatrix::<f64, N, M>::zeros();
        for (c, &i) in idx.iter().enumerate() {
            pht.set_column(c, &self.p.column(i));
        }
        let mut s = SMatrix::<f64, M, M>::from_fn(|a, b| pht[(idx[a], b)]);
        for c in 0..M {
            s[(c, c)] += r[c];
        }
        let chol = Cholesky::new(s).ok_or(EstimatorError::NotPositiveDefinite {
            tick,
            stage,
            t_s: self.t_s,
        })?;
        let s_inv_nu = chol.solve(&nu);
        let nis = nu.dot(&s_inv_nu);
        let k = pht * chol.inverse();
        self.x += k * nu;
        // The Joseph form expanded: with H P̄ = phtᵀ (P̄ symmetric) and S = H P̄ Hᵀ + R,
        // (I − K H) P̄ (I − K H)ᵀ + K R Kᵀ = P̄ − K phtᵀ − (K phtᵀ)ᵀ + K S Kᵀ, for any K,
        // so it keeps the Joseph form's tolerance of a sub-optimal gain. Three N × N × M
        // products instead of two dense N × N × N ones.
        let khp = k * pht.transpose();
        let ks = k * s;
        self.p = self.p - khp - khp.transpose() + ks * k.transpose();
        self.wrap_angles();
        self.check(tick, stage)?;
        Ok(nis)
    }

    /// Update of `M` measurements `y_c = x[idx_c] (+ x[err_c] with error states) + white`:
    /// without the coloured error states this is [`Filter::update`] (the same arithmetic);
    /// with them `H` has a second 1 in each row, at the error state `err[c]`.
    pub fn update_measurement<const M: usize>(
        &mut self,
        tick: u64,
        stage: Stage,
        idx: [usize; M],
        err: [usize; M],
        nu: SVector<f64, M>,
        r: SVector<f64, M>,
    ) -> Result<f64, EstimatorError> {
        if !Self::HAS_ERRORS {
            return self.update(tick, stage, idx, nu, r);
        }
        let mut h = SMatrix::<f64, M, N>::zeros();
        for c in 0..M {
            h[(c, idx[c])] = 1.0;
            h[(c, err[c])] = 1.0;
        }
        self.update_h(tick, stage, &h, nu, r)
    }

    /// The predicted measurement error `x[i]` of an error state (0 without error states).
    pub fn measurement_error(&self, i: usize) -> f64 {
        if Self::HAS_ERRORS {
            self.x[i]
        } else {
            0.0
        }
    }

    /// Joseph-form update with a general measurement matrix `H` (M×N), innovation `nu` and
    /// measurement variances `r`. Returns the NIS.
    pub fn update_h<const M: usize>(
        &mut self,
        tick: u64,
        stage: Stage,
        h: &SMatrix<f64, M, N>,
        nu: SVector<f64, M>,
        r: SVector<f64, M>,
    ) -> Result<f64, EstimatorError> {
        let pht = self.p * h.transpose();
        let mut s = h * pht;
        for c in 0..M {
            s[(c, c)] += r[c];
        }
        let chol = Cholesky::new(s).ok_or(EstimatorError::NotPositiveDefinite {
            tick,
            stage,
            t_s: self.t_s,
        })?;
        let nis = nu.dot(&chol.solve(&nu));
        let k = pht * chol.inverse();
        self.x += k * nu;
        let ikh = SMatrix::<f64, N, N>::identity() - k * h;
        let kr = SMatrix::<f64, N, M>::from_fn(|a, b| k[(a, b)] * r[b]);
        self.p = ikh * self.p * ikh.transpose() + kr * k.transpose();
        self.wrap_angles();
        self.check(tick, stage)?;
        Ok(nis)
    }

    /// Symmetrises `P`, then checks finiteness and positive definiteness.
    ///
    /// The fast factorisation ([`fast_positive_definite`]) reads every value of the lower
    /// triangle (after symmetrising, every value of `P`) and fails on any non-finite one, so
    /// when it succeeds `P` is finite and positive definite; only when it fails are the
    /// finiteness scan and nalgebra's Cholesky run to tell the two errors apart. The outcome
    /// is the one of the scan-then-factorise order, at the cost of one factorisation.
    fn check(&mut self, tick: u64, stage: Stage) -> Result<(), EstimatorError> {
        symmetrise(&mut self.p);
        if !all_finite(self.x.as_slice()) {
            return Err(EstimatorError::NonFinite {
                tick,
                what: format!("state estimate after the {stage}"),
            });
        }
        if fast_positive_definite(&self.p) {
            return Ok(());
        }
        if !all_finite(self.p.as_slice()) {
            return Err(EstimatorError::NonFinite {
                tick,
                what: format!("covariance after the {stage}"),
            });
        }
        if Cholesky::new(self.p).is_none() {
            return Err(EstimatorError::NotPositiveDefinite {
                tick,
                stage,
                t_s: self.t_s,
            });
        }
        Ok(())
    }

    /// The attitude `Θ̂` \[rad\].
    pub fn theta(&self) -> Vector3<f64> {
        v3(&self.x, THETA_IDX)
    }

    /// Gyro bias estimate (zero without bias states).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        if Self::HAS_BIAS {
            v3(&self.x, BG_IDX)
        } else {
            Vector3::zeros()
        }
    }
}

/// `(Φ, Q_d)` of the 20-state model: the error states are decoupled from the others in `A`
/// and `Q` (their rows and columns hold only the pole `−β` and the PSD `q` on the diagonal),
/// so `Φ` and `Q_d` are block diagonal — the first 15 states by [`discretise::series`], each
/// error state exactly: `φ = e^{−βh}`, `q_d = q (1 − e^{−2βh}) / (2β)` (Van Loan on a scalar).
fn discretise_with_error_states<const N: usize>(
    a: &SMatrix<f64, N, N>,
    qc: &SMatrix<f64, N, N>,
    h: f64,
    e: &ErrorStateParams,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    const K: usize = DVL_ERR_IDX;
    let a15: SMatrix<f64, K, K> = a.fixed_view::<K, K>(0, 0).into_owned();
    let q15: SMatrix<f64, K, K> = qc.fixed_view::<K, K>(0, 0).into_owned();
    let (phi15, qd15) = discretise::series(&a15, &q15, h);
    let mut phi = SMatrix::<f64, N, N>::zeros();
    let mut qd = SMatrix::<f64, N, N>::zeros();
    phi.fixed_view_mut::<K, K>(0, 0).copy_from(&phi15);
    qd.fixed_view_mut::<K, K>(0, 0).copy_from(&qd15);
    for j in 0..N_ERR {
        let i = K + j;
        let bh = e.beta[j] * h;
        phi[(i, i)] = (-bh).exp();
        // 1 − e^{−2βh} as −expm1(−2βh): βh is ~1e-3 per IMU step.
        qd[(i, i)] = e.q[j] * (-(-2.0 * bh).exp_m1()) / (2.0 * e.beta[j]);
    }
    (phi, qd)
}

/// `P ← (P + Pᵀ)/2` in place, without the temporaries: the same values (each pair summed as
/// `p_rc + p_cr`, the diagonal as `p_ii + p_ii`, both halved).
fn symmetrise<const N: usize>(p: &mut SMatrix<f64, N, N>) {
    let m = p.as_mut_slice();
    for c in 0..N {
        m[c + N * c] = (m[c + N * c] + m[c + N * c]) * 0.5;
        for r in c + 1..N {
            let v = (m[r + N * c] + m[c + N * r]) * 0.5;
            m[r + N * c] = v;
            m[c + N * r] = v;
        }
    }
}

/// Every value finite: the largest exponent field below the all-ones of ∞ and NaN (branch-free,
/// so that it vectorises, unlike an early-exit `all`).
fn all_finite(v: &[f64]) -> bool {
    const EXP_MASK: u64 = 0x7ff0_0000_0000_0000;
    v.iter().fold(0, |acc, x| acc.max(x.to_bits() & EXP_MASK)) != EXP_MASK
}

/// `Cholesky::new(*p).is_some()`, decided faster: the same left-looking factorisation of the
/// lower triangle, with the same arithmetic (`m_rj − l_jk m_rk`, then `√d`, then `/ √d`) but
/// skipping the columns `k` with `l_jk = 0`. With finite values, a skipped term `0 · m_rk` is
/// a signed zero, which leaves every non-zero value unchanged, so every pivot `d_j` has the
/// value nalgebra computes (a zero pivot possibly with another sign, rejected either way):
/// "all pivots > 0" here is nalgebra's answer. Any other outcome (a pivot ≤ 0 or NaN, or a
/// non-finite value on the way) is settled by nalgebra's own factorisation.
#[cfg(test)]
fn positive_definite<const N: usize>(p: &SMatrix<f64, N, N>) -> bool {
    if fast_positive_definite(p) {
        return true;
    }
    Cholesky::new(*p).is_some()
}

fn fast_positive_definite<const N: usize>(p: &SMatrix<f64, N, N>) -> bool {
    // Column-major: m[r + N c] = p[(r, c)]; only the lower triangle (r ≥ c) is read.
    let mut m = *p;
    let m = m.as_mut_slice();
    for j in 0..N {
        let (done, rest) = m.split_at_mut(N * j);
        let col_j = &mut rest[j..N];
        for k in 0..j {
            let col_k = &done[N * k + j..N * k + N];
            let f = col_k[0];
            if f == 0.0 {
                continue;
            }
            col_j.iter_mut().zip(col_k).for_each(|(y, &x)| *y -= f * x);
        }
        let d = col_j[0];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let s = d.sqrt();
        col_j[0] = s;
        let mut finite = true;
        for y in &mut col_j[1..] {
            *y /= s;
            finite &= y.is_finite();
        }
        if !finite {
            return false;
        }
    }
    true
}

/// Checks that a covariance is symmetric positive definite (exposed for tests and callers
/// that assemble their own `P`).
pub fn is_spd<const N: usize>(p: &SMatrix<f64, N, N>) -> bool {
    p.iter().all(|v| v.is_finite()) && p == &p.transpose() && Cholesky::new(*p).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise;

    fn model(lin: Linearisation) -> Model {
        Model {
            accel: AccelModel::BodyLinear,
            linearisation: lin,
            g: 9.81,
            q_nav: [1e-3; 9],
            q_gyro: 1e-8,
            q_accel: 1e-6,
            bias: None,
            errors: None,
        }
    }

    /// The module documentation's identity: for the thesis model the midpoint step equals
    /// `Φ x̂ + Δ u` with `Φ`, `Δ` the exact discretisation (expm of the augmented matrix) of
    /// eq. 3.7 frozen at the midpoint attitude `Θ̂ + (h/2) T(Θ̂) ω`. Tolerance: round-off.
    #[test]
    fn midpoint_step_is_the_exact_discretisation_frozen_at_the_midpoint() {
        let x0 = SVector::<f64, 9>::from_column_slice(&[
            225.0, 50.0, 15.0, 0.05, -0.1, 1.5, 1.3, 0.05, -0.02,
        ]);
        let u = ImuInput {
            gyro: Vector3::new(0.01, -0.03, 0.02),
            accel: Vector3::new(0.02, -0.01, 0.005),
        };
        let h = 0.01;
        let mut f =
            Filter::<9>::new(x0, SMatrix::identity(), 0.0, model(Linearisation::Frozen)).unwrap();
        f.propagate(0, h, &u).unwrap();
        let trig0 = EulerTrig::new(&v3(&x0, THETA_IDX));
        let theta_mid = v3(&x0, THETA_IDX) + trig0.t() * u.gyro * (0.5 * h);
        let tm = EulerTrig::new(&theta_mid);
        let mut a = SMatrix::<f64, 9, 9>::zeros();
        a.fixed_view_mut::<3, 3>(P_IDX, V_IDX).copy_from(&tm.r());
        let mut b = SMatrix::<f64, 9, 6>::zeros();
        b.fixed_view_mut::<3, 3>(THETA_IDX, 0).copy_from(&tm.t());
        b.fixed_view_mut::<3, 3>(V_IDX, 3)
            .copy_from(&Matrix3::identity());
        let (phi, delta) = discretise::augmented::<9, 6, 15>(&a, &b, h);
        let mut uv = SVector::<f64, 6>::zeros();
        uv.fixed_rows_mut::<3>(0).copy_from(&u.gyro);
        uv.fixed_rows_mut::<3>(3).copy_from(&u.accel);
        let want = phi * x0 + delta * uv;
        assert!((f.x - want).amax() < 1e-12, "{}", (f.x - want).amax());
        // The same with the closed form Δ u = Γ (B u).
        let d = discretise::closed_form_nilpotent(&a, &SMatrix::zeros(), h);
        let want2 = d.phi * x0 + discretise::closed_form_input(&d, &(b * uv));
        assert!((f.x - want2).amax() < 1e-12);
    }

    /// The 20-state discretisation (series on the first 15 states, the error states exact)
    /// equals the series on the whole block-diagonal matrix. Tolerance: round-off of the
    /// series (1e-12 relative, as in the discretise tests).
    #[test]
    fn error_states_discretise_like_the_full_series() {
        let mut a = SMatrix::<f64, 20, 20>::zeros();
        let mut q = SMatrix::<f64, 20, 20>::zeros();
        for i in 0..15 {
            for j in 0..15 {
                a[(i, j)] = (((i * 5 + j * 11) % 13) as f64 - 6.0) * 0.05;
            }
            q[(i, i)] = 1e-3 * (1 + i % 4) as f64;
        }
        let e = ErrorStateParams {
            beta: [0.1, 0.1, 0.1, 0.05, 0.2],
            q: [0.018, 0.018, 0.018, 7.7e-4, 8e-3],
        };
        for j in 0..N_ERR {
            a[(DVL_ERR_IDX + j, DVL_ERR_IDX + j)] = -e.beta[j];
            q[(DVL_ERR_IDX + j, DVL_ERR_IDX + j)] = e.q[j];
        }
        for h in [0.01, 0.04, 0.2] {
            let (phi, qd) = discretise_with_error_states(&a, &q, h, &e);
            let (phi_s, qd_s) = discretise::series(&a, &q, h);
            assert!((phi - phi_s).amax() < 1e-12 * phi_s.amax(), "Φ at h = {h}");
            assert!((qd - qd_s).amax() < 1e-12 * qd_s.amax(), "Q_d at h = {h}");
        }
    }

    /// With error states a measurement sees `x[idx] + x[err]`: the general update with that
    /// `H` moves the two states in proportion to their variances (equal here, so by half the
    /// innovation each, less the measurement's share), and without error states
    /// `update_measurement` is `update` exactly.
    #[test]
    fn measurement_with_an_error_state_splits_the_innovation() {
        let mut m = model(Linearisation::Jacobian);
        m.bias = Some(BiasParams {
            beta: 0.0,
            q_bg: 0.0,
            q_ba: 0.0,
        });
        m.errors = Some(ErrorStateParams {
            beta: [0.1; N_ERR],
            q: [0.0; N_ERR],
        });
        let mut f = Filter::<20>::new(SVector::zeros(), SMatrix::identity(), 0.0, m).unwrap();
        let (nu, r) = (0.6, 1.0);
        let nis = f
            .update_measurement(
                0,
                Stage::DepthUpdate,
                [P_IDX + 2],
                [DEPTH_ERR_IDX],
                SVector::<f64, 1>::new(nu),
                SVector::<f64, 1>::new(r),
            )
            .unwrap();
        // S = 1 + 1 + r = 3, K = [1/3, 1/3] on (D, ε_D).
        assert!((f.x[P_IDX + 2] - nu / 3.0).abs() < 1e-15);
        assert!((f.x[DEPTH_ERR_IDX] - nu / 3.0).abs() < 1e-15);
        assert!((nis - nu * nu / 3.0).abs() < 1e-15);
        // The two now anticorrelated: P_{D,ε} = −1/3.
        assert!((f.p[(P_IDX + 2, DEPTH_ERR_IDX)] + 1.0 / 3.0).abs() < 1e-15);
        let mut a = Filter::<9>::new(
            SVector::zeros(),
            SMatrix::identity(),
            0.0,
            model(Linearisation::Frozen),
        )
        .unwrap();
        let mut b = a.clone();
        let (y, rr) = (SVector::<f64, 1>::new(0.3), SVector::<f64, 1>::new(0.05));
        a.update(0, Stage::DepthUpdate, [2], y, rr).unwrap();
        b.update_measurement(0, Stage::DepthUpdate, [2], [0], y, rr)
            .unwrap();
        assert_eq!(a, b);
    }

    /// The fast positive-definiteness decision is nalgebra's Cholesky decision, on SPD
    /// matrices with many exact zeros (of both signs, the thesis filter's decoupled blocks),
    /// on indefinite, singular and unsymmetric ones (nalgebra reads the lower triangle), and
    /// on non-finite ones.
    #[test]
    fn positive_definite_is_the_cholesky_decision() {
        let mut seed = 11_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            seed >> 33
        };
        let (mut spd, mut not) = (0, 0);
        for case in 0..3000 {
            let l = SMatrix::<f64, 9, 9>::from_fn(|i, j| match (i >= j, next() % 5) {
                (false, _) => 0.0,
                (true, 0) => -0.0,
                (true, 1) => 0.0,
                (true, r) => (r as f64 - 2.5) * ((next() % 1000) as f64 / 500.0 + 0.01),
            });
            let mut p = l * l.transpose();
            match case % 4 {
                0 => p[(4, 4)] -= (next() % 3) as f64,
                1 => p[(2, 6)] = p[(6, 2)] + 0.1,
                _ => {}
            }
            let want = Cholesky::new(p).is_some();
            assert_eq!(positive_definite(&p), want, "case {case}: {p}");
            // With finite values the fast path alone decides (nalgebra is never needed).
            assert_eq!(fast_positive_definite(&p), want, "case {case}: {p}");
            if want {
                spd += 1;
            } else {
                not += 1;
            }
        }
        assert!(spd > 100 && not > 100, "{spd} SPD, {not} not");
        let mut p = SMatrix::<f64, 9, 9>::identity();
        p[(5, 1)] = f64::INFINITY;
        assert_eq!(positive_definite(&p), Cholesky::new(p).is_some());
        p[(5, 1)] = f64::NAN;
        assert_eq!(positive_definite(&p), Cholesky::new(p).is_some());
    }

    /// `Filter::check` trusts a successful fast factorisation to mean "finite" too: it fails
    /// on a non-finite value anywhere in a symmetric matrix, SPD but for that value, at every
    /// position (diagonal and off-diagonal, both signs of ∞ and NaN).
    #[test]
    fn fast_positive_definite_fails_on_any_non_finite_value() {
        let l = SMatrix::<f64, 9, 9>::from_fn(|i, j| {
            if j <= i {
                0.2 + 0.05 * ((i * 3 + j) % 7) as f64
            } else {
                0.0
            }
        });
        let spd = l * l.transpose() + SMatrix::<f64, 9, 9>::identity();
        assert!(fast_positive_definite(&spd));
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for r in 0..9 {
                for c in 0..=r {
                    let mut p = spd;
                    p[(r, c)] = bad;
                    p[(c, r)] = bad;
                    assert!(!fast_positive_definite(&p), "{bad} at ({r}, {c})");
                }
            }
        }
    }

    /// Joseph-form update of a scalar measurement: with the optimal gain it equals the short
    /// form `(I − K H) P̄`, keeps `P` symmetric, and the NIS is `ν² / (P_ii + r)`.
    #[test]
    fn joseph_update_matches_the_short_form() {
        let l = SMatrix::<f64, 9, 9>::from_fn(|i, j| {
            if j <= i {
                0.1 + 0.01 * (i + j) as f64
            } else {
                0.0
            }
        });
        let p0 = l * l.transpose() + SMatrix::identity() * 0.01;
        let mut f =
            Filter::<9>::new(SVector::zeros(), p0, 0.0, model(Linearisation::Jacobian)).unwrap();
        let (nu, r) = (0.3, 0.05);
        let nis = f
            .update(
                0,
                Stage::DepthUpdate,
                [2],
                SVector::<f64, 1>::new(nu),
                SVector::<f64, 1>::new(r),
            )
            .unwrap();
        let k = p0.column(2) / (p0[(2, 2)] + r);
        let mut ikh = SMatrix::<f64, 9, 9>::identity();
        let mut c = ikh.column_mut(2);
        c -= &k;
        let short = ikh * p0;
        assert!((f.p - short).amax() < 1e-14);
        assert_eq!(f.p, f.p.transpose());
        assert!((nis - nu * nu / (p0[(2, 2)] + r)).abs() < 1e-14);
        assert!((f.x - k * nu).amax() < 1e-15);
    }
}
