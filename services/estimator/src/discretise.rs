//! Exact discretisation of the linearised navigation model (thesis section 3.2.4,
//! "Linearization", and Table 2.1).
//!
//! For `ẋ = A x + B u + G w` with `w` white of power spectral density `Q_c`, held over a step
//! `h` \[s\]:
//!
//! * `Φ = e^{A h}`, `Δ = ∫₀ʰ e^{A s} ds B`, `Γ = ∫₀ʰ e^{A s} ds G` (the matrices of eq. 2.20),
//!   all read off the matrix exponential of the augmented matrix `[[A, B], [0, 0]] h`;
//! * the process-noise covariance `Q_d = ∫₀ʰ e^{A s} G Q_c Gᵀ e^{Aᵀ s} ds` by Van Loan's method
//!   (C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23(3),
//!   1978): `expm([[−A, Q], [0, Aᵀ]] h) = [[·, Φ⁻¹ Q_d], [0, Φᵀ]]`.
//!
//! Three implementations, one meaning:
//!
//! 1. [`expm`]: the general matrix exponential, Padé (6,6) with scaling and squaring
//!    (Golub & Van Loan, *Matrix Computations*, Algorithm 11.3.1). [`van_loan`] and
//!    [`augmented`] use it. It is the reference; the filter does not call it per step.
//! 2. [`closed_form_nilpotent`]: the hot path of the thesis filter. With `R(Θ̂)` and `T(Θ̂)`
//!    frozen at the estimate, the `A` of eq. 3.7 has one non-zero block (`ṗ` row, `v` column,
//!    `= R`), so `A² = 0`: every series terminates and `Φ = I + A h`, `Γ = I h + A h²/2`,
//!    `Δ = Γ B`, `Q_d = Q h + (A Q + Q Aᵀ) h²/2 + A Q Aᵀ h³/3`. Exact, not an approximation.
//!    The augmented matrix `[[A, B], [0, 0]]` is nilpotent of order 3 and the Van Loan matrix
//!    `[[−A, Q], [0, Aᵀ]]` of order 4, which gives the same formulas.
//! 3. [`series`]: for matrices that are *not* nilpotent (the full EKF Jacobian: its
//!    `∂(T ω)/∂Θ` diagonal block is non-zero whenever the vehicle rotates; the specific-force
//!    model's `−[ω×]` and the Gauss–Markov bias poles `−1/τ`). The Taylor series of `Φ` and of
//!    `Q_d = Σₖ h^{k+1}/(k+1)! Lᵏ(Q)`, `L(X) = A X + X Aᵀ`, summed to round-off after scaling
//!    `h` so that `‖A h‖∞ ≤ 1/2`, then doubled back (`Φ(2h) = Φ(h)²`,
//!    `Q_d(2h) = Q_d(h) + Φ(h) Q_d(h) Φ(h)ᵀ`). For a nilpotent `A` the terms vanish exactly and
//!    it reproduces the closed form.
//!
//! All functions work on fixed-size `nalgebra` matrices: no heap allocation.

use nalgebra::{Matrix3, SMatrix, SVector};

/// The infinity norm (maximum absolute row sum).
pub fn inf_norm<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>) -> f64 {
    let mut best = 0.0_f64;
    for i in 0..R {
        let mut s = 0.0;
        for j in 0..C {
            s += a[(i, j)].abs();
        }
        // NaN must survive: f64::max would drop it.
        if s > best || s.is_nan() {
            best = s;
        }
    }
    best
}

fn max_abs<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>) -> f64 {
    a.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The matrix exponential `e^A`: Padé (6,6) approximant with scaling and squaring
/// (Golub & Van Loan, Algorithm 11.3.1). `A` is scaled by `2^{−j}` so that `‖A 2^{−j}‖∞ ≤ 1/2`,
/// for which the (6,6) approximant's relative backward error is below `4·10⁻¹⁶`
/// (`2^{3−2q} (q!)² / ((2q)! (2q+1)!)` with `q = 6`). A non-finite input gives a NaN matrix.
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    const Q: usize = 6;
    let norm = inf_norm(a);
    if !norm.is_finite() {
        return SMatrix::from_element(f64::NAN);
    }
    let mut j = 0_i32;
    while norm * 0.5_f64.powi(j) > 0.5 {
        j += 1;
    }
    let a = a * 0.5_f64.powi(j);
    let mut x = SMatrix::<f64, N, N>::identity();
    let mut num = x;
    let mut den = x;
    let mut c = 1.0;
    for k in 1..=Q {
        // c_k = c_{k−1} (q − k + 1) / (k (2q − k + 1))
        c *= (Q - k + 1) as f64 / (k * (2 * Q - k + 1)) as f64;
        x = a * x;
        num += x * c;
        if k % 2 == 0 {
            den += x * c;
        } else {
            den -= x * c;
        }
    }
    // D_qq(A) is non-singular for ‖A‖∞ ≤ 1/2 (Golub & Van Loan, Lemma 11.3.1).
    let mut e = solve(den, num);
    for _ in 0..j {
        e = e * e;
    }
    e
}

/// Solves `D X = B` by Gaussian elimination with partial pivoting (in place, on the stack).
/// A singular `D` gives a NaN matrix.
fn solve<const N: usize>(
    mut d: SMatrix<f64, N, N>,
    mut b: SMatrix<f64, N, N>,
) -> SMatrix<f64, N, N> {
    for k in 0..N {
        let mut piv = k;
        for i in k + 1..N {
            if d[(i, k)].abs() > d[(piv, k)].abs() {
                piv = i;
            }
        }
        if d[(piv, k)] == 0.0 || !d[(piv, k)].is_finite() {
            return SMatrix::from_element(f64::NAN);
        }
        d.swap_rows(k, piv);
        b.swap_rows(k, piv);
        for i in k + 1..N {
            let l = d[(i, k)] / d[(k, k)];
            if l != 0.0 {
                for j in k..N {
                    d[(i, j)] -= l * d[(k, j)];
                }
                for j in 0..N {
                    b[(i, j)] -= l * b[(k, j)];
                }
            }
        }
    }
    for k in (0..N).rev() {
        for j in 0..N {
            let mut s = b[(k, j)];
            for i in k + 1..N {
                s -= d[(k, i)] * b[(i, j)];
            }
            b[(k, j)] = s / d[(k, k)];
        }
    }
    b
}

/// `(Φ, Q_d)` by Van Loan's method with the general [`expm`]: `M = 2N` is the size of the
/// Van Loan matrix `[[−A, Q_c], [0, Aᵀ]] h` (checked at compile time). `q_c` is the
/// continuous-time noise PSD already mapped to the states (`G Q_c Gᵀ`).
pub fn van_loan<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    q_c: &SMatrix<f64, N, N>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    const { assert!(M == 2 * N, "van_loan: M must be 2N") };
    let mut c = SMatrix::<f64, M, M>::zeros();
    c.fixed_view_mut::<N, N>(0, 0).copy_from(&(-a * h));
    c.fixed_view_mut::<N, N>(0, N).copy_from(&(q_c * h));
    c.fixed_view_mut::<N, N>(N, N)
        .copy_from(&(a.transpose() * h));
    let e = expm(&c);
    let phi: SMatrix<f64, N, N> = e.fixed_view::<N, N>(N, N).transpose();
    let e12: SMatrix<f64, N, N> = e.fixed_view::<N, N>(0, N).into_owned();
    (phi, phi * e12)
}

/// `(Φ, Δ)` from the exponential of the augmented matrix `[[A, B], [0, 0]] h`
/// (`NU = N + U`, checked at compile time): `Φ = e^{A h}`, `Δ = ∫₀ʰ e^{A s} ds B`.
pub fn augmented<const N: usize, const U: usize, const NU: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, U>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, U>) {
    const { assert!(NU == N + U, "augmented: NU must be N + U") };
    let mut c = SMatrix::<f64, NU, NU>::zeros();
    c.fixed_view_mut::<N, N>(0, 0).copy_from(&(a * h));
    c.fixed_view_mut::<N, U>(0, N).copy_from(&(b * h));
    let e = expm(&c);
    (
        e.fixed_view::<N, N>(0, 0).into_owned(),
        e.fixed_view::<N, U>(0, N).into_owned(),
    )
}

/// The exact discrete model of a nilpotent `A` with `A² = 0` (the thesis' eq. 3.7 with
/// `R`, `T` frozen): see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NilpotentDiscrete<const N: usize> {
    /// `Φ = I + A h`.
    pub phi: SMatrix<f64, N, N>,
    /// `Γ = ∫₀ʰ e^{A s} ds = I h + A h²/2` (noise input `G = I`); `Δ = Γ B`.
    pub gamma: SMatrix<f64, N, N>,
    /// `Q_d = Q h + (A Q + Q Aᵀ) h²/2 + A Q Aᵀ h³/3` (Van Loan, exact for `A² = 0`).
    pub qd: SMatrix<f64, N, N>,
}

/// Closed-form `Φ`, `Γ`, `Q_d` for `A² = 0` (the caller guarantees it; a debug build checks).
/// `q_c` must be symmetric.
pub fn closed_form_nilpotent<const N: usize>(
    a: &SMatrix<f64, N, N>,
    q_c: &SMatrix<f64, N, N>,
    h: f64,
) -> NilpotentDiscrete<N> {
    let (phi, qd) = closed_form_phi_qd(a, q_c, h);
    NilpotentDiscrete {
        phi,
        gamma: SMatrix::<f64, N, N>::identity() * h + a * (0.5 * h * h),
        qd,
    }
}

/// The `Φ` and `Q_d` of [`closed_form_nilpotent`] (the same arithmetic) without `Γ`, which the
/// filter's covariance propagation does not need.
pub fn closed_form_phi_qd<const N: usize>(
    a: &SMatrix<f64, N, N>,
    q_c: &SMatrix<f64, N, N>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    debug_assert!(max_abs(&(a * a)) == 0.0, "closed_form_nilpotent: A² ≠ 0");
    let eye = SMatrix::<f64, N, N>::identity();
    let aq = a * q_c;
    let aqat = aq * a.transpose();
    (
        eye + a * h,
        q_c * h + (aq + aq.transpose()) * (0.5 * h * h) + aqat * (h * h * h / 3.0),
    )
}

/// The covariance propagation `Φ P Φᵀ + Q_d` of the thesis filter without forming `Φ`, `Q_d`
/// or any `N × N` product: for `A` whose only non-zero block is the 3 × 3 `b` at block row
/// `row`, block column `col` (`row ≠ col`, so `A² = 0`; eq. 3.7 frozen: `b = R(Θ̂)` at
/// `(p, v)`), `Φ = I + E`, `E = A h`, and
///
/// * `Φ P = P + E P`, where `E P` is zero but for its rows `row`: `h b P[col, :]`;
/// * `(Φ P) Φᵀ = W + W Eᵀ` (`W = Φ P`), where `W Eᵀ` is zero but for its columns `row`:
///   `W[:, col] (h b)ᵀ`;
/// * `Q_d = Q h + (A Q + Q Aᵀ) h²/2 + A Q Aᵀ h³/3` ([`closed_form_phi_qd`]) with `A Q` zero but
///   for its rows `row`: `Z = b Q[col, :]`, so `Q Aᵀ` is `Zᵀ` in the columns `row` and `A Q Aᵀ`
///   is `Z[:, col] bᵀ` in the block `(row, row)`.
///
/// Two `3 × N × 3` products for `Φ P Φᵀ` (162 multiplications at `N = 9`, against 1,458 for
/// the dense `Φ P Φᵀ`) and two for `Q_d`. The same matrix as the dense formula up to round-off:
/// the sums skip the exact zeros of `Φ` and `A`, and the rest is associated differently
/// (tested against it to 1e-15 relative). `q_c` must be symmetric.
pub fn single_block_propagation<const N: usize>(
    p: &SMatrix<f64, N, N>,
    q_c: &SMatrix<f64, N, N>,
    b: &Matrix3<f64>,
    row: usize,
    col: usize,
    h: f64,
) -> SMatrix<f64, N, N> {
    debug_assert!(row != col && row + 3 <= N && col + 3 <= N);
    let m = b * h;
    let mut w = *p;
    let mp = m * p.fixed_rows::<3>(col);
    let mut rows = w.fixed_rows_mut::<3>(row);
    rows += mp;
    let wm = w.fixed_columns::<3>(col) * m.transpose();
    let mut cols = w.fixed_columns_mut::<3>(row);
    cols += wm;
    let z = b * q_c.fixed_rows::<3>(col);
    let h2 = 0.5 * h * h;
    let mut qd = q_c * h;
    let mut rows = qd.fixed_rows_mut::<3>(row);
    rows += z * h2;
    let mut cols = qd.fixed_columns_mut::<3>(row);
    cols += z.transpose() * h2;
    let zb = z.fixed_columns::<3>(col) * b.transpose();
    let mut aa = qd.fixed_view_mut::<3, 3>(row, row);
    aa += zb * (h * h * h / 3.0);
    w + qd
}

/// `(Φ, Q_d)` for any `A` by the scaled Taylor series and doubling described in the module
/// documentation. Exact (terminating) for nilpotent `A`; to round-off otherwise.
pub fn series<const N: usize>(
    a: &SMatrix<f64, N, N>,
    q_c: &SMatrix<f64, N, N>,
    h: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    // At ‖A dt‖∞ ≤ 1/2 the k-th Φ term is ≤ 2^{−k}/k! and the k-th Q_d term ≤ dt‖Q‖/(k+1)!
    // (‖L‖ ≤ 2‖A‖): 25 terms are far more than round-off needs; the loop stops earlier.
    const MAX_TERMS: usize = 25;
    // Stop when a term is below a quarter ulp of the sum (Frobenius norms, squared).
    const TOL2: f64 = (f64::EPSILON * 0.25) * (f64::EPSILON * 0.25);
    let norm = inf_norm(a) * h.abs();
    if !norm.is_finite() || !h.is_finite() {
        let nan = SMatrix::from_element(f64::NAN);
        return (nan, nan);
    }
    let mut s = 0_i32;
    while norm * 0.5_f64.powi(s) > 0.5 {
        s += 1;
    }
    let dt = h * 0.5_f64.powi(s);
    let adt = a * dt;
    let mask = BlockMask::of(&adt);
    let mut phi = SMatrix::<f64, N, N>::identity();
    let mut e_term = phi;
    let mut d_term = q_c * dt;
    let mut qd = d_term;
    let (mut phi_done, mut qd_done) = (false, false);
    for k in 0..MAX_TERMS {
        if !phi_done {
            e_term = mask.left_mul(&adt, &e_term) * (1.0 / (k + 1) as f64);
            phi += e_term;
            phi_done = e_term.norm_squared() <= TOL2 * phi.norm_squared();
        }
        if !qd_done {
            let g = mask.left_mul(&adt, &d_term);
            d_term = (g + g.transpose()) * (1.0 / (k + 2) as f64);
            qd += d_term;
            qd_done = d_term.norm_squared() <= TOL2 * qd.norm_squared();
        }
        if phi_done && qd_done {
            break;
        }
    }
    for _ in 0..s {
        qd += phi * qd * phi.transpose();
        phi = phi * phi;
    }
    (phi, qd)
}

/// The non-zero 3×3 blocks of a matrix whose size is a multiple of 3 (the navigation
/// matrices are block-sparse: 3 of 9 blocks in the thesis Jacobian, about 8 of 25 in the
/// aided one), so that `A X` costs only the non-zero blocks.
struct BlockMask {
    blocks: [(usize, usize); Self::CAP],
    len: usize,
    /// False when `N` is not a multiple of 3 or too large: dense products.
    sparse: bool,
}

impl BlockMask {
    const CAP: usize = 64;

    fn of<const N: usize>(a: &SMatrix<f64, N, N>) -> Self {
        let mut m = Self {
            blocks: [(0, 0); Self::CAP],
            len: 0,
            sparse: (N / 3) * 3 == N && (N / 3) * (N / 3) <= Self::CAP,
        };
        if m.sparse {
            for bi in 0..N / 3 {
                for bj in 0..N / 3 {
                    if a.fixed_view::<3, 3>(3 * bi, 3 * bj)
                        .iter()
                        .any(|&x| x != 0.0)
                    {
                        m.blocks[m.len] = (bi, bj);
                        m.len += 1;
                    }
                }
            }
        }
        m
    }

    /// `A X`, visiting only the non-zero blocks of `A`.
    fn left_mul<const N: usize>(
        &self,
        a: &SMatrix<f64, N, N>,
        x: &SMatrix<f64, N, N>,
    ) -> SMatrix<f64, N, N> {
        if !self.sparse {
            return a * x;
        }
        let mut c = SMatrix::<f64, N, N>::zeros();
        for &(bi, bj) in &self.blocks[..self.len] {
            let blk = a.fixed_view::<3, 3>(3 * bi, 3 * bj);
            let xr = x.fixed_rows::<3>(3 * bj);
            c.fixed_rows_mut::<3>(3 * bi).gemm(1.0, &blk, &xr, 1.0);
        }
        c
    }
}

/// `Δ u` for the closed form: `Γ (B u)` with `Γ = I h + A h²/2`.
pub fn closed_form_input<const N: usize>(
    d: &NilpotentDiscrete<N>,
    bu: &SVector<f64, N>,
) -> SVector<f64, N> {
    d.gamma * bu
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    fn rel(a: f64, b: f64) -> f64 {
        a / b.max(1e-300)
    }

    /// expm of a rotation generator is the rotation (Rodrigues); of a diagonal, the
    /// element-wise exp; of a nilpotent Jordan block, the terminating series. Tolerances:
    /// a few ulp times the number of squarings.
    #[test]
    fn expm_known_cases() {
        let w = Vector3::new(0.3, -1.2, 2.0);
        for scale in [1e-3, 1.0, 10.0] {
            let ws = w * scale;
            let want = Rotation3::new(ws).into_inner();
            let got = expm(&crate::kinematics::skew(&ws));
            assert!(
                (got - want).norm() < 1e-13 * (1.0 + ws.norm()),
                "scale {scale}"
            );
        }
        let d = Matrix3::from_diagonal(&Vector3::new(-5.0, 0.1, 3.0));
        let got = expm(&d);
        for i in 0..3 {
            assert!(rel((got[(i, i)] - d[(i, i)].exp()).abs(), d[(i, i)].exp()) < 1e-14);
        }
        let j = Matrix3::new(0.0, 2.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0);
        let want = Matrix3::identity() + j + j * j * 0.5;
        assert!((expm(&j) - want).norm() < 1e-14);
        let nan = Matrix3::from_element(f64::NAN);
        assert!(expm(&nan).iter().all(|x| x.is_nan()));
    }

    /// Van Loan on a scalar: `a = −λ`, `Q_d = q (1 − e^{−2λh}) / (2λ)`.
    #[test]
    fn van_loan_scalar() {
        let a = SMatrix::<f64, 1, 1>::new(-0.7);
        let q = SMatrix::<f64, 1, 1>::new(2.0);
        let h = 1.3;
        let (phi, qd) = van_loan::<1, 2>(&a, &q, h);
        assert!((phi[0] - (-0.7_f64 * h).exp()).abs() < 1e-15);
        let want = 2.0 * (1.0 - (-1.4_f64 * h).exp()) / 1.4;
        assert!(rel((qd[0] - want).abs(), want) < 1e-14);
        let (phi_s, qd_s) = series(&a, &q, h);
        assert!((phi_s[0] - phi[0]).abs() < 1e-15);
        assert!(rel((qd_s[0] - want).abs(), want) < 1e-14);
    }

    fn thesis_a(theta: Vector3<f64>) -> SMatrix<f64, 9, 9> {
        let r = crate::kinematics::EulerTrig::new(&theta).r();
        let mut a = SMatrix::<f64, 9, 9>::zeros();
        a.fixed_view_mut::<3, 3>(0, 6).copy_from(&r);
        a
    }

    fn spd_q() -> SMatrix<f64, 9, 9> {
        let l = SMatrix::<f64, 9, 9>::from_fn(|i, j| {
            if j <= i {
                ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 }
            } else {
                0.0
            }
        });
        l * l.transpose() * 1e-3
    }

    /// The thesis' A (eq. 3.7, R frozen) squares to exactly zero, and the closed form equals
    /// the general expm for Φ, Δ (augmented matrix) and Q_d (Van Loan). Tolerance 1e-14
    /// relative: the Padé reference is accurate to a few ulp at ‖·‖ ≤ 1/2.
    #[test]
    fn closed_form_equals_expm() {
        for (theta, h) in [
            (Vector3::new(0.1, -0.2, 2.0), 0.01),
            (Vector3::new(-0.5, 0.8, -2.9), 0.04),
            (Vector3::new(0.0, 0.0, 0.0), 0.5),
        ] {
            let a = thesis_a(theta);
            assert_eq!(max_abs(&(a * a)), 0.0, "A² must be exactly zero");
            let q = spd_q();
            let cf = closed_form_nilpotent(&a, &q, h);
            let (phi, qd) = van_loan::<9, 18>(&a, &q, h);
            assert!(max_abs(&(cf.phi - phi)) < 1e-14);
            assert!(max_abs(&(cf.qd - qd)) < 1e-14 * max_abs(&qd));
            // Δ for eq. 3.7's B = [[0, 0], [T, 0], [0, I]].
            let t = crate::kinematics::EulerTrig::new(&theta).t();
            let mut b = SMatrix::<f64, 9, 6>::zeros();
            b.fixed_view_mut::<3, 3>(3, 0).copy_from(&t);
            b.fixed_view_mut::<3, 3>(6, 3)
                .copy_from(&Matrix3::identity());
            let (phi2, delta) = augmented::<9, 6, 15>(&a, &b, h);
            assert!(max_abs(&(cf.phi - phi2)) < 1e-14);
            assert!(max_abs(&(cf.gamma * b - delta)) < 1e-14 * max_abs(&delta));
            // The series terminates on the same values.
            let (phi3, qd3) = series(&a, &q, h);
            assert!(max_abs(&(phi3 - phi)) < 1e-14);
            assert!(max_abs(&(qd3 - qd)) < 1e-14 * max_abs(&qd));
        }
    }

    /// The structured propagation equals the dense `Φ P Φᵀ + Q_d` of the closed form, for a
    /// full SPD `P` and `Q` (every block coupled, unlike the thesis filter's), at the thesis'
    /// `(p, v)` block and at another off-diagonal block. Tolerance 1e-15 relative: the two
    /// differ only in how the same products are summed.
    #[test]
    fn single_block_propagation_equals_the_dense_formula() {
        let p = spd_q() * 1e3 + SMatrix::<f64, 9, 9>::identity() * 0.5;
        for (theta, h) in [
            (Vector3::new(0.1, -0.2, 2.0), 0.01),
            (Vector3::new(-0.5, 0.8, -2.9), 0.04),
            (Vector3::new(0.3, 0.0, 1.0), 0.5),
        ] {
            let r = crate::kinematics::EulerTrig::new(&theta).r();
            let q = spd_q();
            for (row, col) in [(0, 6), (3, 0)] {
                let mut a = SMatrix::<f64, 9, 9>::zeros();
                a.fixed_view_mut::<3, 3>(row, col).copy_from(&r);
                let (phi, qd) = closed_form_phi_qd(&a, &q, h);
                let dense = phi * p * phi.transpose() + qd;
                let fast = single_block_propagation(&p, &q, &r, row, col, h);
                let err = max_abs(&(fast - dense));
                assert!(
                    err <= 1e-15 * max_abs(&dense),
                    "block ({row}, {col}), h = {h}: {err}"
                );
            }
        }
    }

    /// A non-nilpotent matrix of the size and norm of the EKF Jacobian, and a large step that
    /// needs scaling and doubling: the series equals Van Loan with expm.
    #[test]
    fn series_equals_van_loan_for_general_matrices() {
        let a = SMatrix::<f64, 9, 9>::from_fn(|i, j| (((i * 5 + j * 11) % 13) as f64 - 6.0) * 0.3);
        let q = spd_q();
        for h in [1e-3, 0.01, 0.2, 3.0] {
            let (phi, qd) = van_loan::<9, 18>(&a, &q, h);
            let (phi_s, qd_s) = series(&a, &q, h);
            let scale = max_abs(&phi).max(1.0);
            assert!(max_abs(&(phi - phi_s)) < 1e-12 * scale, "Φ at h = {h}");
            assert!(
                max_abs(&(qd - qd_s)) < 1e-12 * max_abs(&qd),
                "Q_d at h = {h}"
            );
        }
    }
}
