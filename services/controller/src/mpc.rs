//! The altitude MPC of section 3.4 (eq. 3.11, Table 4.3) as a sequential QP solved by Clarabel.
//!
//! Model (eq. 3.11, altitude written as depth so a previewed ice draft can vary along the
//! horizon; a = depth − draft, eq. 2.44): ḋepth = −u·sin θ, θ̇ = q, with the surge speed u taken
//! from the estimate and held over the horizon. Surge position x is decoupled and unweighted
//! (Q_x = 0, no reference), so it is not part of the problem. Discretisation: exact for a pitch
//! rate q_k held over [kT, (k+1)T], with h = q_k·T:
//!
//! ```text
//! θ_{k+1} = θ_k + T·q_k
//! d_{k+1} = d_k − u·T·[sin θ_k · S(h) + cos θ_k · C(h)],   S(h) = sin h / h, C(h) = (1 − cos h)/h
//! ```
//!
//! (S, C and their derivatives by Taylor series for |h| < 1e-2.) The problem over
//! q = (q_0 … q_{N−1}), stage costs on the predicted states k = 1..N (the terminal state is
//! included, so the last move is not wasted — eq. 2.8 sums k = 0..N−1):
//!
//! ```text
//! min  Σ_{k=1..N} Q_a (d_k − d_ref,k)² + Q_θ θ_k²  +  Σ_{k=0..N−1} R q_k²  +  Σ_k ρ₁ s_k + ρ₂ s_k²
//! s.t. |q_k| ≤ q_lim,  |θ_k| ≤ θ_lim                                  (hard)
//!      d_lo,k − s_k ≤ d_k ≤ d_hi,k + s_k,  s ≥ 0                      (soft, heavily penalised)
//! ```
//!
//! One slack per stage serves both depth bounds: where d_lo ≤ d_hi at most one of them is
//! violated, so this is the textbook form with s⁺ and s⁻ (s = s⁺ + s⁻; a test holds the two to
//! one optimum) with N fewer variables and rows. Where soft bounds contradict (d_lo > d_hi),
//! the larger violation is penalised, not the sum.
//!
//! With a constant draft t, d_k − d_ref,k = a_k − a_d: the thesis' altitude penalty. d_lo is the
//! depth limit of Table 4.3 (0 m), raised to draft + a_min where the altitude floor is enabled;
//! d_hi is 15 m.
//!
//! SQP: the depth map q ↦ d is linearised along the current iterate q̄ (analytic Jacobian),
//! d ≈ d(q̄) + J (q − q̄), the QP is solved, q̄ ← q*, up to `sqp_max_iterations` times or until
//! the linearised depths of the QP solution match the exact rollout under it within
//! `sqp_tolerance_m` (or max|Δq| < 1e-9 rad/s). The first iterate is the previous solution shifted by one
//! step (last move repeated), clipped to the rate limit; zeros after a failure or at the start.
//! (Clarabel is an interior-point solver and takes no primal warm start; the warm start is the
//! linearisation point.)
//!
//! The solver: every QP of a horizon has the same sparsity, so one Clarabel solver is set up
//! (ordering, symbolic factorisation, Ruiz equilibration) on a reference QP that is a function
//! of the config and the horizon alone ([`AltitudeMpc::reference_qp`]), and each QP's f, A and
//! b are written into it (`update_q`/`update_A`/`update_b`; presolve off, which these need).
//! Clarabel starts each solve from its own initial point, so a solution is still a function
//! of the QP data and the config alone: nothing carries over from an earlier solve (a test
//! holds a used MPC, its clone and a new one to the same bits). Iterative refinement of the
//! KKT solves is off: Clarabel's stopping tests use the residuals of the problem itself, not
//! of the KKT solves, so the accuracy is still its tolerances'. Over the uhi-mpc run the IPM
//! took 8.66 iterations per QP (8.72 with Clarabel's defaults, a solver per QP); refinement
//! off alone moved the QPs' first moves by 4e-8 rad/s at the median (2.5e-5 at p90). A test
//! holds the objective to that of Clarabel's defaults within 1e-6. With the single slack
//! above, these make the in-process uhi-mpc run 1.72× faster without the recorder and 1.53×
//! with it (interleaved pairs, docs/performance.md).
//!
//! The direct path: before Clarabel, each QP is tried without its soft depth bounds
//! ([`AltitudeMpc::direct_optimum`]). With θ and the linearised depths eliminated and s = 0, its
//! cost is a strictly convex quadratic in q alone (R > 0), minimised under the bounds on q and θ
//! by a small working-set method on one Cholesky factorisation of an N × N matrix; it stops only
//! at a point that satisfies that problem's KKT conditions, which make it its minimiser. When
//! that minimiser's depths also satisfy the soft bounds, (q*, s = 0) is the QP's optimum: it is
//! feasible, and no feasible point costs less, since dropping the depth bounds and fixing s = 0
//! (the slack's penalty ρ₁ s + ρ₂ s² is ≥ 0, and 0 only at s = 0) can only lower the minimum;
//! the QP is strictly convex, so the optimum is unique. Clarabel's answer is the same optimum
//! within its tolerances (a test holds the direct answer feasible and its objective to that of
//! Clarabel at tolerances of 1e-12, never above it and within 1e-8). Otherwise (a depth bound
//! binds, the working set does not settle, a factorisation fails) Clarabel solves the QP, as
//! above. In 200 s of the uhi-mpc run (1,089 QPs) Clarabel then solves 208 QPs (333 when the
//! direct path took only QPs whose unconstrained minimiser satisfies every bound), and the MPC's
//! solves take 3.7× fewer instructions (callgrind; docs/performance.md).
//!
//! Option (beyond the thesis): a constant heave rate δ added to ḋ over the horizon
//! ([`MpcProblem::heave_mps`], estimated by the controller from ν when
//! `heave_filter_s > 0`), which removes the steady altitude error a positively buoyant vehicle
//! otherwise shows (offset-free MPC).
//!
//! A QP that Clarabel reports infeasible, that hits its `max_iter`, or that fails numerically
//! makes the whole solve fail ([`MpcStatus`]); the caller falls back to the PID altitude loop.
//! No clock is read: the budget is Clarabel's iteration cap (its `time_limit` stays infinite).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::config::MpcConfig;

/// Outcome of one MPC solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpcStatus {
    /// Every QP solved to full accuracy.
    Solved,
    /// The last QP solved to Clarabel's reduced accuracy ("AlmostSolved"); used.
    AlmostSolved,
    /// A QP was primal infeasible (the hard bounds contradict): fallback.
    Infeasible,
    /// A QP reached Clarabel's `max_iter` (the iteration budget): fallback.
    IterationLimit,
    /// Clarabel failed numerically, or the problem data was rejected: fallback.
    NumericalFailure,
}

impl MpcStatus {
    /// `true` when the solution is used.
    pub fn is_ok(self) -> bool {
        matches!(self, MpcStatus::Solved | MpcStatus::AlmostSolved)
    }
}

/// One point of the predicted trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MpcPoint {
    /// Time from the solve \[s\] (k·T).
    pub t_s: f64,
    /// Predicted depth \[m\].
    pub depth_m: f64,
    /// Predicted altitude = depth − draft \[m\].
    pub altitude_m: f64,
    /// Predicted pitch \[rad\].
    pub theta_rad: f64,
}

/// The data of one solve (all slices of length N except `draft_m`, N+1, indexed k = 0..N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcProblem<'a> {
    /// Measured pitch θ_0 \[rad\].
    pub theta0_rad: f64,
    /// Measured depth d_0 \[m\].
    pub depth0_m: f64,
    /// Surge speed u [m/s], held over the horizon.
    pub surge_mps: f64,
    /// Constant heave part δ of the depth rate [m/s] (0: eq. 3.11 as printed).
    pub heave_mps: f64,
    /// Depth reference for k = 1..N \[m\].
    pub depth_ref_m: &'a [f64],
    /// Soft lower depth bound for k = 1..N \[m\].
    pub depth_lower_m: &'a [f64],
    /// Soft upper depth bound for k = 1..N \[m\].
    pub depth_upper_m: &'a [f64],
    /// Ice draft for k = 0..N \[m\] (only used to report the predicted altitude).
    pub draft_m: &'a [f64],
}

/// Result of one solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MpcSolution {
    /// Status; on failure `q_rad_s` and `predicted` are empty.
    pub status: MpcStatus,
    /// SQP iterations (QPs solved).
    pub sqp_iterations: u32,
    /// Clarabel iterations summed over the QPs (0 for a QP the direct path answers).
    pub solver_iterations: u32,
    /// The optimal pitch-rate sequence [rad/s].
    pub q_rad_s: Vec<f64>,
    /// The predicted trajectory of the nonlinear model under `q_rad_s`, k = 0..N.
    pub predicted: Vec<MpcPoint>,
    /// Largest violation of the soft depth bounds along `predicted` \[m\].
    pub max_bound_violation_m: f64,
}

/// S(h) = sin h / h, C(h) = (1 − cos h)/h and their derivatives S'(h), C'(h).
fn sc(h: f64) -> (f64, f64, f64, f64) {
    if h.abs() < 1e-2 {
        let h2 = h * h;
        let s = 1.0 - h2 / 6.0 + h2 * h2 / 120.0;
        let c = h * (0.5 - h2 / 24.0 + h2 * h2 / 720.0);
        let ds = h * (-1.0 / 3.0 + h2 / 30.0 - h2 * h2 / 840.0);
        let dc = 0.5 - h2 / 8.0 + h2 * h2 / 144.0;
        (s, c, ds, dc)
    } else {
        let (sh, ch) = h.sin_cos();
        let h2 = h * h;
        (
            sh / h,
            (1.0 - ch) / h,
            (h * ch - sh) / h2,
            (h * sh - 1.0 + ch) / h2,
        )
    }
}

/// Exact discrete model of eq. 3.11 for piecewise-constant q (plus a constant heave rate δ,
/// 0 for the thesis model): returns θ_k and d_k, k = 0..N.
pub fn rollout(
    theta0: f64,
    depth0: f64,
    surge_mps: f64,
    heave_mps: f64,
    dt_s: f64,
    q: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mut th = Vec::with_capacity(q.len() + 1);
    let mut d = Vec::with_capacity(q.len() + 1);
    th.push(theta0);
    d.push(depth0);
    for (k, &qk) in q.iter().enumerate() {
        let (s, c, _, _) = sc(qk * dt_s);
        let (st, ct) = th[k].sin_cos();
        d.push(d[k] - surge_mps * dt_s * (st * s + ct * c) + heave_mps * dt_s);
        th.push(th[k] + dt_s * qk);
    }
    (th, d)
}

/// Column-by-column CSC assembly (rows pushed in increasing order within a column).
struct CscBuilder {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
}

impl CscBuilder {
    fn with_capacity(ncols: usize, nnz: usize) -> Self {
        let mut colptr = Vec::with_capacity(ncols + 1);
        colptr.push(0);
        Self {
            colptr,
            rowval: Vec::with_capacity(nnz),
            nzval: Vec::with_capacity(nnz),
        }
    }
    fn entry(&mut self, row: usize, value: f64) {
        self.rowval.push(row);
        self.nzval.push(value);
    }
    fn end_column(&mut self) {
        self.colptr.push(self.rowval.len());
    }
    fn build(self, nrows: usize) -> CscMatrix<f64> {
        let ncols = self.colptr.len() - 1;
        CscMatrix::new(nrows, ncols, self.colptr, self.rowval, self.nzval)
    }
}

/// The normals a_i of the 4N bounds on q and θ ([`AltitudeMpc::bound_limit`] has the rows'
/// order and their b_i): ±e_k for the rates, ±T (1 for j ≤ k) for θ_{k+1}.
fn bound_normals(n: usize, dt_s: f64) -> Vec<DVector<f64>> {
    (0..4 * n)
        .map(|i| {
            let (kind, k) = (i / n, i % n);
            let sign = if kind % 2 == 0 { 1.0 } else { -1.0 };
            if kind < 2 {
                DVector::from_fn(n, |j, _| if j == k { sign } else { 0.0 })
            } else {
                DVector::from_fn(n, |j, _| if j <= k { sign * dt_s } else { 0.0 })
            }
        })
        .collect()
}

/// The depth map linearised along an iterate q̄ ([`AltitudeMpc::linearise`]).
struct Linearised {
    /// θ̄_k and d̄_k, k = 0..N: the rollout under q̄.
    thbar: Vec<f64>,
    dbar: Vec<f64>,
    /// ∂g_k/∂θ_k and ∂g_k/∂q_k at (θ̄_k, q̄_k), k = 0..N−1.
    g_th: Vec<f64>,
    g_q: Vec<f64>,
}

/// Local partial derivatives of the step increment g_k = d_{k+1} − d_k at (θ_k, q_k):
/// returns (∂g/∂θ, ∂g/∂q).
fn increment_partials(theta: f64, q: f64, u: f64, t: f64) -> (f64, f64) {
    let (s, c, ds, dc) = sc(q * t);
    let (st, ct) = theta.sin_cos();
    (-u * t * (ct * s - st * c), -u * t * t * (st * ds + ct * dc))
}

/// Steps [`AltitudeMpc::rate_and_pitch_optimum`] may take before the QP goes to Clarabel: a
/// step adds one bound to the working set or drops one (a horizon's saturated stretch is a
/// bound a stage).
const DIRECT_MAX_STEPS: usize = 40;

/// How close the active-set method must come to the minimiser of its working set (rad/s), and
/// how far below 0 a multiplier may be, at an answer of the direct path (Clarabel's own
/// tolerances are 1e-8).
const DIRECT_TOLERANCE: f64 = 1e-12;

/// A representative surge speed [m/s] for the reference QP whose equilibration every QP of
/// a run reuses ([`AltitudeMpc::reference_qp`]); the REMUS 100's cruise is 1.3–1.5 m/s.
const REFERENCE_SURGE_MPS: f64 = 1.5;

/// The altitude MPC with its warm-start memory and its Clarabel solver.
pub struct AltitudeMpc {
    cfg: MpcConfig,
    n: usize,
    prev_q: Option<Vec<f64>>,
    /// Set up on the first solve from the reference QP (a function of `cfg` and `n` alone),
    /// then updated with each QP's data: see the module doc.
    solver: Option<Box<DefaultSolver<f64>>>,
    /// Try [`Self::direct_optimum`] before Clarabel (always, but in tests that hold
    /// Clarabel's path on its own).
    direct_first: bool,
    /// [`bound_normals`] of this horizon.
    normals: Vec<DVector<f64>>,
}

impl Clone for AltitudeMpc {
    /// The clone sets its own solver up on its first solve; as the solver is a function of the
    /// config and the horizon alone, the clone solves exactly as the original.
    fn clone(&self) -> Self {
        Self {
            cfg: self.cfg,
            n: self.n,
            prev_q: self.prev_q.clone(),
            solver: None,
            direct_first: self.direct_first,
            normals: self.normals.clone(),
        }
    }
}

impl std::fmt::Debug for AltitudeMpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AltitudeMpc")
            .field("cfg", &self.cfg)
            .field("n", &self.n)
            .field("prev_q", &self.prev_q)
            .field("solver_set_up", &self.solver.is_some())
            .field("direct_first", &self.direct_first)
            .finish()
    }
}

impl AltitudeMpc {
    /// An MPC with horizon `horizon_steps` (the config's `horizon_steps` or
    /// `preview_horizon_steps`, chosen by the caller).
    pub fn new(cfg: &MpcConfig, horizon_steps: usize) -> Self {
        Self {
            cfg: *cfg,
            n: horizon_steps,
            prev_q: None,
            solver: None,
            direct_first: true,
            normals: bound_normals(horizon_steps, cfg.dt_s),
        }
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.n
    }

    /// Forgets the warm start (the next solve starts from q = 0).
    pub fn reset_warm_start(&mut self) {
        self.prev_q = None;
    }

    /// Solves the problem; the slices of `p` must have the lengths documented on [`MpcProblem`].
    pub fn solve(&mut self, p: &MpcProblem<'_>) -> MpcSolution {
        let n = self.n;
        assert!(
            p.depth_ref_m.len() == n
                && p.depth_lower_m.len() == n
                && p.depth_upper_m.len() == n
                && p.draft_m.len() == n + 1,
            "MpcProblem slice lengths must match the horizon"
        );
        let qlim = self.cfg.q_limit_rad_s;
        let mut qbar: Vec<f64> = match &self.prev_q {
            Some(prev) if prev.len() == n => {
                let mut w: Vec<f64> = prev[1..].to_vec();
                w.push(prev[n - 1]);
                w.iter_mut().for_each(|x| *x = x.clamp(-qlim, qlim));
                w
            }
            _ => vec![0.0; n],
        };
        let mut sqp_iterations = 0;
        let mut solver_iterations = 0;
        let mut last_status = MpcStatus::Solved;
        for _ in 0..self.cfg.sqp_max_iterations {
            let (status, iters, x) = self.solve_qp(p, &qbar);
            sqp_iterations += 1;
            solver_iterations += iters;
            if !status.is_ok() {
                self.prev_q = None;
                return MpcSolution {
                    status,
                    sqp_iterations,
                    solver_iterations,
                    q_rad_s: Vec::new(),
                    predicted: Vec::new(),
                    max_bound_violation_m: 0.0,
                };
            }
            last_status = status;
            let mut delta: f64 = 0.0;
            for (qb, &xn) in qbar.iter_mut().zip(&x[..n]) {
                // Interior-point solutions sit within ~1e-9 of a bound; clip to the hard limit.
                let xn = xn.clamp(-qlim, qlim);
                delta = delta.max((xn - *qb).abs());
                *qb = xn;
            }
            // Linearisation error at the new iterate: QP depths x[2N..3N] vs the exact rollout.
            let (_, d_exact) = rollout(
                p.theta0_rad,
                p.depth0_m,
                p.surge_mps,
                p.heave_mps,
                self.cfg.dt_s,
                &qbar,
            );
            let model_err = (0..n)
                .map(|k| (x[2 * n + k] - d_exact[k + 1]).abs())
                .fold(0.0, f64::max);
            if model_err < self.cfg.sqp_tolerance_m || delta < 1e-9 {
                break;
            }
        }
        let (th, d) = rollout(
            p.theta0_rad,
            p.depth0_m,
            p.surge_mps,
            p.heave_mps,
            self.cfg.dt_s,
            &qbar,
        );
        let viol = d[1..]
            .iter()
            .zip(p.depth_upper_m.iter().zip(p.depth_lower_m))
            .fold(0.0f64, |v, (dk, (hi, lo))| v.max(dk - hi).max(lo - dk));
        let predicted = (0..=n)
            .map(|k| MpcPoint {
                t_s: k as f64 * self.cfg.dt_s,
                depth_m: d[k],
                altitude_m: d[k] - p.draft_m[k],
                theta_rad: th[k],
            })
            .collect();
        self.prev_q = Some(qbar.clone());
        MpcSolution {
            status: last_status,
            sqp_iterations,
            solver_iterations,
            q_rad_s: qbar,
            predicted,
            max_bound_violation_m: viol.max(0.0),
        }
    }

    /// The depth map linearised along `qbar`: the rollout under it and the partials of each
    /// step's depth increment ([`increment_partials`]).
    fn linearise(&self, p: &MpcProblem<'_>, qbar: &[f64]) -> Linearised {
        let (t, u) = (self.cfg.dt_s, p.surge_mps);
        let (thbar, dbar) = rollout(p.theta0_rad, p.depth0_m, u, p.heave_mps, t, qbar);
        let (g_th, g_q) = (0..self.n)
            .map(|k| increment_partials(thbar[k], qbar[k], u, t))
            .unzip();
        Linearised {
            thbar,
            dbar,
            g_th,
            g_q,
        }
    }

    /// The QP's optimum without Clarabel when no soft depth bound binds at it (the module doc
    /// says why it is then the QP's optimum); `None` otherwise, when the bounds on q and θ are
    /// not settled within [`DIRECT_MAX_STEPS`], or when a matrix does not factorise. Returned in
    /// the QP's variable layout (q | θ_{1..N} | d_{1..N} | s = 0).
    ///
    /// With the linearisation's partials, d_{k+1} = c_k + Σ_j J_kj q_j, where
    /// J_kj = g_q,j + T Σ_{i=j+1..k} g_θ,i for j ≤ k (0 above) and c = d̄ − J q̄; and
    /// θ_{k+1} = θ_0 + T Σ_{j≤k} q_j. The cost is then ½ qᵀ H q + gᵀ q + const with
    /// H/2 = Q_a JᵀJ + Q_θ T² LᵀL + R I and g/2 = Q_a Jᵀ (c − d_ref) + Q_θ T θ_0 Lᵀ1
    /// (L the lower triangle of ones: (LᵀL)_ab = N − max(a, b), (Lᵀ1)_a = N − a). H is positive
    /// definite (R > 0, a validated config): one Cholesky factorisation serves
    /// [`Self::rate_and_pitch_optimum`], which minimises it under the bounds on q and θ.
    fn direct_optimum(
        &self,
        p: &MpcProblem<'_>,
        qbar: &[f64],
        lin: &Linearised,
    ) -> Option<Vec<f64>> {
        let n = self.n;
        let cfg = &self.cfg;
        let t = cfg.dt_s;
        let mut jm = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            let mut acc = lin.g_q[j];
            jm[(j, j)] = acc;
            for k in j + 1..n {
                acc += t * lin.g_th[k];
                jm[(k, j)] = acc;
            }
        }
        let c =
            DVector::from_fn(n, |k, _| lin.dbar[k + 1]) - &jm * DVector::from_column_slice(qbar);
        let mut h = jm.tr_mul(&jm) * cfg.q_a;
        let mut g = jm.tr_mul(&(&c - DVector::from_column_slice(p.depth_ref_m))) * cfg.q_a;
        for a in 0..n {
            if cfg.q_theta != 0.0 {
                for b in 0..n {
                    h[(a, b)] += cfg.q_theta * t * t * (n - a.max(b)) as f64;
                }
                g[a] += cfg.q_theta * t * p.theta0_rad * (n - a) as f64;
            }
            h[(a, a)] += cfg.r_q;
        }
        let chol = h.cholesky()?;
        let q = self.rate_and_pitch_optimum(&chol, &chol.solve(&-g), p.theta0_rad)?;
        let d = c + &jm * &q;
        let mut x = vec![0.0; 4 * n];
        let mut theta = p.theta0_rad;
        for k in 0..n {
            theta += t * q[k];
            // Written so that a NaN fails.
            if !(d[k] <= p.depth_upper_m[k] && d[k] >= p.depth_lower_m[k]) {
                return None;
            }
            x[k] = q[k];
            x[n + k] = theta;
            x[2 * n + k] = d[k];
        }
        Some(x)
    }

    /// Bound `i` on q as a row `a_iᵀ q ≤ b_i`: i = k, N + k, 2N + k, 3N + k for q_k ≤ q_lim,
    /// −q_k ≤ q_lim, θ_{k+1} ≤ θ_lim, −θ_{k+1} ≤ θ_lim (θ_{k+1} − θ_0 = T Σ_{j≤k} q_j). Its
    /// normal a_i is a function of the horizon and T alone, built once ([`AltitudeMpc::new`]);
    /// this is its b_i.
    fn bound_limit(&self, i: usize, theta0: f64) -> f64 {
        let kind = i / self.n;
        match kind {
            0 | 1 => self.cfg.q_limit_rad_s,
            2 => self.cfg.theta_limit_rad - theta0,
            _ => self.cfg.theta_limit_rad + theta0,
        }
    }

    /// The minimiser of ½ qᵀ H q + gᵀ q under the 4N bounds on q and θ ([`Self::bound_limit`]),
    /// given H's factorisation and the unconstrained minimiser `q_free` = −H⁻¹ g; `None` when
    /// θ_0 itself is out of bounds, when it is not settled within [`DIRECT_MAX_STEPS`], or when
    /// a factorisation fails.
    ///
    /// `q_free` is the answer when it satisfies every bound. Otherwise a primal active-set
    /// method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 16.3) starts at
    /// q = 0, which the bounds allow when |θ_0| ≤ θ_lim, with an empty working set W. The
    /// minimiser with the bounds of W held as equalities is q̂ = q_free − H⁻¹ C_Wᵀ λ with
    /// (C_W H⁻¹ C_Wᵀ) λ = C_W q_free − b_W. A step moves q towards q̂ as far as the bounds
    /// outside W allow and adds the first one it meets (independent of W's, as the step is
    /// parallel to W's bounds, so C_W H⁻¹ C_Wᵀ stays positive definite); at q = q̂ the bound of
    /// the most negative multiplier leaves W. It stops at q = q̂ with every λ ≥ 0: q is feasible
    /// and satisfies the KKT conditions (stationarity, λ ≥ 0, λ only on bounds held with
    /// equality), which for this convex problem make it the minimiser.
    fn rate_and_pitch_optimum(
        &self,
        chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>,
        q_free: &DVector<f64>,
        theta0: f64,
    ) -> Option<DVector<f64>> {
        let n = self.n;
        let rows: Vec<(&DVector<f64>, f64)> = (0..4 * n)
            .map(|i| (&self.normals[i], self.bound_limit(i, theta0)))
            .collect();
        let feasible = |q: &DVector<f64>| rows.iter().all(|(a, b)| a.dot(q) <= *b);
        if feasible(q_free) {
            return Some(q_free.clone());
        }
        // q = 0 holds θ at θ_0 (written so that a NaN fails).
        let start_feasible = theta0.abs() <= self.cfg.theta_limit_rad;
        if !start_feasible {
            return None;
        }
        // The working set, each bound with H⁻¹ a_i.
        let mut working: Vec<(usize, DVector<f64>)> = Vec::new();
        let mut q = DVector::<f64>::zeros(n);
        for _ in 0..DIRECT_MAX_STEPS {
            let m = working.len();
            let (target, lambda) = if m == 0 {
                (q_free.clone(), DVector::zeros(0))
            } else {
                let s = DMatrix::from_fn(m, m, |a, b| rows[working[a].0].0.dot(&working[b].1));
                let r = DVector::from_fn(m, |a, _| {
                    rows[working[a].0].0.dot(q_free) - rows[working[a].0].1
                });
                let lambda = s.cholesky()?.solve(&r);
                let mut target = q_free.clone();
                for (w, (_, hinv_a)) in working.iter().enumerate() {
                    target.axpy(-lambda[w], hinv_a, 1.0);
                }
                (target, lambda)
            };
            let step = &target - &q;
            if step.amax() <= DIRECT_TOLERANCE {
                let drop = (0..m)
                    .filter(|&w| lambda[w] < -DIRECT_TOLERANCE)
                    .min_by(|&a, &b| lambda[a].total_cmp(&lambda[b]));
                match drop {
                    Some(w) => {
                        working.remove(w);
                        continue;
                    }
                    None => return Some(target),
                }
            }
            // The first bound outside W that the step meets.
            let mut alpha = 1.0;
            let mut blocking = None;
            for (i, (a, b)) in rows.iter().enumerate() {
                let rate = a.dot(&step);
                if rate > 0.0 && working.iter().all(|(w, _)| *w != i) {
                    let reach = ((b - a.dot(&q)) / rate).max(0.0);
                    if reach < alpha {
                        alpha = reach;
                        blocking = Some(i);
                    }
                }
            }
            if !alpha.is_finite() {
                return None;
            }
            q.axpy(alpha, &step, 1.0);
            if let Some(i) = blocking {
                working.push((i, chol.solve(rows[i].0)));
            }
        }
        None
    }

    /// The QP linearised along `qbar` in the sparse (non-condensed) form: its linear cost f,
    /// constraint matrix A and right-hand side b (P is [`Self::cost_matrix`]; the cones are
    /// [`Self::cones`]).
    ///
    /// Variables z (4N): q_k (k = 0..N−1) | θ_{k+1} | d_{k+1} | s_k. Rows: 2N equalities
    /// (ZeroCone) — θ_{k+1} − θ_k − T q_k = 0 and the depth step linearised at (θ̄_k, q̄_k),
    /// d_{k+1} − d_k − g_θ,k θ_k − g_q,k q_k = ḡ_k − g_θ,k θ̄_k − g_q,k q̄_k (known θ_0, d_0 moved
    /// to the right-hand side) — then 7N inequalities A z ≤ b (NonnegativeCone): q ≤ q_lim,
    /// −q ≤ q_lim, θ ≤ θ_lim, −θ ≤ θ_lim, d − s ≤ d_hi, −d − s ≤ −d_lo, −s ≤ 0.
    /// Eliminating θ and d gives exactly the first-order expansion of the exact rollout around q̄.
    /// P is diagonal (2R, 2Q_θ, 2Q_a, 2ρ₂): the KKT system is banded and the cost of a solve
    /// grows linearly with N. One slack serves both soft bounds of a stage (see the module doc).
    fn assemble(
        &self,
        p: &MpcProblem<'_>,
        qbar: &[f64],
        lin: &Linearised,
    ) -> (Vec<f64>, CscMatrix<f64>, Vec<f64>) {
        let n = self.n;
        let cfg = &self.cfg;
        let t = cfg.dt_s;
        let Linearised {
            thbar,
            dbar,
            g_th,
            g_q,
        } = lin;
        let nv = 4 * n;
        let (id, is) = (2 * n, 3 * n);
        let mut f = vec![0.0; nv];
        for k in 0..n {
            f[id + k] = -2.0 * cfg.q_a * p.depth_ref_m[k];
            f[is + k] = cfg.slack_linear_weight;
        }
        // Row layout.
        let eq_th = 0;
        let eq_d = n;
        let base = 2 * n;
        let (r_qhi, r_qlo, r_thhi, r_thlo, r_dhi, r_dlo, r_s) = (
            base,
            base + n,
            base + 2 * n,
            base + 3 * n,
            base + 4 * n,
            base + 5 * n,
            base + 6 * n,
        );
        let m = 9 * n;
        let mut a = CscBuilder::with_capacity(nv, 15 * n);
        // Columns q_k.
        for (k, gq) in g_q.iter().enumerate() {
            a.entry(eq_th + k, -t);
            a.entry(eq_d + k, -gq);
            a.entry(r_qhi + k, 1.0);
            a.entry(r_qlo + k, -1.0);
            a.end_column();
        }
        // Columns θ_{k+1}: in its own θ equation, the next θ equation and the next depth equation
        // (θ_{k+1} is the linearisation point of step k+1).
        for k in 0..n {
            a.entry(eq_th + k, 1.0);
            if k + 1 < n {
                a.entry(eq_th + k + 1, -1.0);
                a.entry(eq_d + k + 1, -g_th[k + 1]);
            }
            a.entry(r_thhi + k, 1.0);
            a.entry(r_thlo + k, -1.0);
            a.end_column();
        }
        // Columns d_{k+1}.
        for k in 0..n {
            a.entry(eq_d + k, 1.0);
            if k + 1 < n {
                a.entry(eq_d + k + 1, -1.0);
            }
            a.entry(r_dhi + k, 1.0);
            a.entry(r_dlo + k, -1.0);
            a.end_column();
        }
        // Columns s_k: in both soft bounds of the stage and its own sign.
        for k in 0..n {
            a.entry(r_dhi + k, -1.0);
            a.entry(r_dlo + k, -1.0);
            a.entry(r_s + k, -1.0);
            a.end_column();
        }
        let mut b = vec![0.0; m];
        b[eq_th] = p.theta0_rad;
        for k in 0..n {
            let gbar = dbar[k + 1] - dbar[k];
            b[eq_d + k] = if k == 0 {
                p.depth0_m + gbar - g_q[0] * qbar[0]
            } else {
                gbar - g_th[k] * thbar[k] - g_q[k] * qbar[k]
            };
            b[r_qhi + k] = cfg.q_limit_rad_s;
            b[r_qlo + k] = cfg.q_limit_rad_s;
            b[r_thhi + k] = cfg.theta_limit_rad;
            b[r_thlo + k] = cfg.theta_limit_rad;
            b[r_dhi + k] = p.depth_upper_m[k];
            b[r_dlo + k] = -p.depth_lower_m[k];
        }
        (f, a.build(m), b)
    }

    /// P of the QP: diagonal (2R, 2Q_θ, 2Q_a, 2ρ₂), upper-triangular CSC.
    fn cost_matrix(&self) -> CscMatrix<f64> {
        let n = self.n;
        let cfg = &self.cfg;
        let nv = 4 * n;
        let (ith, id, ish) = (n, 2 * n, 3 * n);
        let mut pb = CscBuilder::with_capacity(nv, nv);
        for j in 0..nv {
            let w = if j < ith {
                cfg.r_q
            } else if j < id {
                cfg.q_theta
            } else if j < ish {
                cfg.q_a
            } else {
                cfg.slack_quadratic_weight
            };
            pb.entry(j, 2.0 * w);
            pb.end_column();
        }
        pb.build(nv)
    }

    /// The QP's cones: 2N equalities, then 7N inequalities.
    fn cones(&self) -> [SupportedConeT<f64>; 2] {
        [
            SupportedConeT::ZeroConeT(2 * self.n),
            SupportedConeT::NonnegativeConeT(7 * self.n),
        ]
    }

    /// The reference QP, a function of the config and the horizon alone: linearised at q̄ = 0
    /// from θ_0 = 0 and mid-range depth, at [`REFERENCE_SURGE_MPS`], with the depth reference
    /// and bounds at the config's depth range. The solver is set up (and equilibrated) on it.
    fn reference_qp(&self) -> (Vec<f64>, CscMatrix<f64>, Vec<f64>) {
        let n = self.n;
        let mid = 0.5 * (self.cfg.depth_min_m + self.cfg.depth_max_m);
        let (d_ref, lo, hi) = (
            vec![mid; n],
            vec![self.cfg.depth_min_m; n],
            vec![self.cfg.depth_max_m; n],
        );
        let draft = vec![0.0; n + 1];
        let p = MpcProblem {
            theta0_rad: 0.0,
            depth0_m: mid,
            surge_mps: REFERENCE_SURGE_MPS,
            heave_mps: 0.0,
            depth_ref_m: &d_ref,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &draft,
        };
        let qbar = vec![0.0; n];
        self.assemble(&p, &qbar, &self.linearise(&p, &qbar))
    }

    /// A Clarabel solver set up on the reference QP.
    fn set_up_solver(&self) -> Option<Box<DefaultSolver<f64>>> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.cfg.solver_max_iterations)
            .time_limit(f64::INFINITY)
            // Data updates need the problem as given (no presolve).
            .presolve_enable(false)
            // No refinement of the KKT solves: see the module doc.
            .iterative_refinement_enable(false)
            .build()
            .ok()?;
        let (f, a, b) = self.reference_qp();
        DefaultSolver::new(&self.cost_matrix(), &f, &a, &b, &self.cones(), settings)
            .ok()
            .map(Box::new)
    }

    /// Builds and solves the QP linearised along `qbar` ([`Self::assemble`]) on the solver set
    /// up once from the reference QP. Returns the status, Clarabel's iteration count and the
    /// primal solution.
    fn solve_qp(&mut self, p: &MpcProblem<'_>, qbar: &[f64]) -> (MpcStatus, u32, Vec<f64>) {
        let lin = self.linearise(p, qbar);
        if self.direct_first {
            if let Some(x) = self.direct_optimum(p, qbar, &lin) {
                return (MpcStatus::Solved, 0, x);
            }
        }
        let (f, a, b) = self.assemble(p, qbar, &lin);
        if self.solver.is_none() {
            self.solver = self.set_up_solver();
        }
        let Some(solver) = self.solver.as_mut() else {
            return (MpcStatus::NumericalFailure, 0, Vec::new());
        };
        if solver.update_q(&f).is_err()
            || solver.update_A(&a).is_err()
            || solver.update_b(&b).is_err()
        {
            return (MpcStatus::NumericalFailure, 0, Vec::new());
        }
        solver.solve();
        let sol = &solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => MpcStatus::Solved,
            SolverStatus::AlmostSolved => MpcStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                MpcStatus::Infeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => MpcStatus::IterationLimit,
            _ => MpcStatus::NumericalFailure,
        };
        let x = sol.x.clone();
        if status.is_ok() && x.iter().any(|v| !v.is_finite()) {
            return (MpcStatus::NumericalFailure, sol.iterations, Vec::new());
        }
        (status, sol.iterations, x)
    }
}

/// Work load for an external timing of the MPC (no clock in here): `solves` solves of the Table
/// 4.3 problem (N = 10) along a closed-loop-like sequence — the depth reference varies slowly
/// (±2 m sine, period ~60 solves) and the next state is the predicted state one step ahead, so the
/// warm start is as in a run. Returns the Clarabel iterations summed (so the work is not optimised
/// away; a QP the direct path answers adds none). For reference, solves timed inside a closed
/// loop with the plant (`floe bench`, 2-core VM) take a median of ~0.003–0.004 ms and a p99 of
/// ~0.20–0.29 ms of CPU at N = 10 (the p99 is the QPs that reach Clarabel).
pub fn bench_mpc(solves: usize) -> u64 {
    let cfg = MpcConfig::thesis();
    let n = cfg.horizon_steps;
    let mut mpc = AltitudeMpc::new(&cfg, n);
    let lo = vec![cfg.depth_min_m; n];
    let hi = vec![cfg.depth_max_m; n];
    let draft = vec![4.0; n + 1];
    let (mut theta, mut depth) = (0.0, 10.0);
    let mut total = 0u64;
    for i in 0..solves {
        let d_ref = vec![10.0 + 2.0 * (i as f64 * 0.1).sin(); n];
        let sol = mpc.solve(&MpcProblem {
            theta0_rad: theta,
            depth0_m: depth,
            surge_mps: 1.3,
            heave_mps: 0.0,
            depth_ref_m: &d_ref,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &draft,
        });
        total += u64::from(sol.solver_iterations);
        if let Some(p) = sol.predicted.get(1) {
            theta = p.theta_rad;
            depth = p.depth_m;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn problem_vectors(
        n: usize,
        d_ref: f64,
        lo: f64,
        hi: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        (vec![d_ref; n], vec![lo; n], vec![hi; n], vec![0.0; n + 1])
    }

    /// The closed-form S, C, S', C' agree with the Taylor branch at the switch |h| = 1e-2
    /// (within 1e-12: the series truncation is O(h⁶) ≈ 1e-12·h-scale and the closed form loses
    /// ~1e-16/h² to cancellation), and S', C' match central differences of S, C.
    #[test]
    fn series_and_closed_form_agree() {
        for h in [1e-2 - 1e-15, -1e-2 + 1e-15] {
            let a = sc(h);
            let (sh, ch) = h.sin_cos();
            let b = (
                sh / h,
                (1.0 - ch) / h,
                (h * ch - sh) / (h * h),
                (h * sh - 1.0 + ch) / (h * h),
            );
            assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12);
            assert!(
                (a.2 - b.2).abs() < 1e-10 && (a.3 - b.3).abs() < 1e-10,
                "{a:?} {b:?}"
            );
        }
        for h in [-0.05, -0.003, 0.0, 0.004, 0.05] {
            let e = 1e-6;
            let (s, c, ds, dc) = sc(h);
            let (sp, cp, _, _) = sc(h + e);
            let (sm, cm, _, _) = sc(h - e);
            assert!((ds - (sp - sm) / (2.0 * e)).abs() < 1e-8, "h={h}");
            assert!((dc - (cp - cm) / (2.0 * e)).abs() < 1e-8, "h={h}");
            assert!(s.is_finite() && c.is_finite());
        }
    }

    /// The exact discretisation matches a fine RK4 integration of eq. 3.11 (1e-10 m: RK4 with
    /// 1000 sub-steps has an error ~ (T/1000)⁴ far below that).
    #[test]
    fn rollout_matches_fine_integration() {
        let q = [0.2, -0.1, 0.0, 0.26, -0.26];
        let (th, d) = rollout(0.1, 10.0, 1.3, 0.0, 0.2, &q);
        let (mut tt, mut dd) = (0.1f64, 10.0f64);
        let h = 0.2 / 1000.0;
        for (k, &qk) in q.iter().enumerate() {
            for _ in 0..1000 {
                let f = |th: f64| -1.3 * th.sin();
                let k1 = f(tt);
                let k2 = f(tt + 0.5 * h * qk);
                let k3 = k2;
                let k4 = f(tt + h * qk);
                dd += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                tt += h * qk;
            }
            assert!((d[k + 1] - dd).abs() < 1e-10, "k={k}: {} vs {dd}", d[k + 1]);
            assert!((th[k + 1] - tt).abs() < 1e-12);
        }
    }

    /// The analytic partials of the depth increment g(θ, q) match central finite differences of
    /// the exact one-step rollout (1e-9: FD error O(ε²) with ε = 1e-6 plus rounding ~1e-16/ε).
    #[test]
    fn increment_partials_match_finite_differences() {
        let g = |th: f64, q: f64| {
            let (_, d) = rollout(th, 0.0, 1.4, 0.0, 0.2, &[q]);
            d[1]
        };
        for (th, q) in [
            (0.2, 0.1),
            (-0.3, -0.2),
            (0.0, 0.005),
            (0.1, 0.0),
            (0.25, 0.26),
        ] {
            let e = 1e-6;
            let (a, b) = increment_partials(th, q, 1.4, 0.2);
            let fa = (g(th + e, q) - g(th - e, q)) / (2.0 * e);
            let fb = (g(th, q + e) - g(th, q - e)) / (2.0 * e);
            assert!((a - fa).abs() < 1e-9, "dg/dtheta {a} vs {fa}");
            assert!((b - fb).abs() < 1e-9, "dg/dq {b} vs {fb}");
        }
    }

    /// Every constraint holds at the solution of a problem with binding limits (large altitude
    /// error: q and θ saturate): |q| ≤ q_lim, |θ_k| ≤ θ_lim up to Clarabel's feasibility tolerance
    /// (1e-7 rad), and the nonlinear prediction respects the soft depth limits (no slack needed).
    #[test]
    fn solution_satisfies_constraints() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mut mpc = AltitudeMpc::new(&cfg, n);
        for (theta0, d0, dref) in [
            (0.0, 10.0, 5.0),
            (0.2, 10.0, 14.0),
            (-0.25, 3.0, 0.0),
            (0.05, 14.5, 20.0),
        ] {
            let (r, lo, hi, dr) = problem_vectors(n, dref, cfg.depth_min_m, cfg.depth_max_m);
            let sol = mpc.solve(&MpcProblem {
                theta0_rad: theta0,
                depth0_m: d0,
                surge_mps: 1.3,
                heave_mps: 0.0,
                depth_ref_m: &r,
                depth_lower_m: &lo,
                depth_upper_m: &hi,
                draft_m: &dr,
            });
            assert!(sol.status.is_ok(), "{sol:?}");
            assert_eq!(sol.q_rad_s.len(), n);
            assert_eq!(sol.predicted.len(), n + 1);
            for q in &sol.q_rad_s {
                assert!(q.abs() <= cfg.q_limit_rad_s + 1e-12);
            }
            for p in &sol.predicted[1..] {
                assert!(p.theta_rad.abs() <= cfg.theta_limit_rad + 1e-7, "{p:?}");
                assert!(
                    p.depth_m >= cfg.depth_min_m - 1e-6 && p.depth_m <= cfg.depth_max_m + 1e-6,
                    "{p:?}"
                );
            }
            assert!(sol.max_bound_violation_m < 1e-6);
            assert!(sol.sqp_iterations >= 1 && sol.sqp_iterations <= cfg.sqp_max_iterations);
        }
    }

    /// Linear case: at θ ≈ 0 with a small altitude error no constraint binds, and the dynamics are
    /// affine up to O(θ³): d_{k+1} = d_k − uT(θ_k + T q_k/2). The QP optimum must equal the
    /// unconstrained batch least-squares (LQ) solution q* = −H⁻¹g built here with nalgebra from
    /// that linear model: min Σ Q_a (d_k − r)² + R q². Tolerance 2e-5 rad/s (relative ~1e-3):
    /// the model error of sin θ ≈ θ at |θ| ≤ 0.02 rad is ~θ³/6 ≈ 1.3e-6 per step, the solver's
    /// tolerance 1e-8.
    #[test]
    fn matches_unconstrained_lq_in_linear_regime() {
        let mut cfg = MpcConfig::thesis();
        cfg.sqp_max_iterations = 5;
        let n = cfg.horizon_steps;
        let (u, t, d0, dref) = (1.3, cfg.dt_s, 10.0, 10.05);
        let mut mpc = AltitudeMpc::new(&cfg, n);
        let (r, lo, hi, dr) = problem_vectors(n, dref, cfg.depth_min_m, cfg.depth_max_m);
        let sol = mpc.solve(&MpcProblem {
            theta0_rad: 0.0,
            depth0_m: d0,
            surge_mps: u,
            heave_mps: 0.0,
            depth_ref_m: &r,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &dr,
        });
        assert_eq!(sol.status, MpcStatus::Solved);
        // Linear model: d = d0·1 + G q, G[k][j] = −uT²(k − j + 1/2) for j ≤ k (θ_0 = 0).
        let mut g = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            for j in 0..=k {
                g[(k, j)] = -u * t * t * ((k - j) as f64 + 0.5);
            }
        }
        let e0 = DVector::from_element(n, d0 - dref);
        let h = g.transpose() * &g * cfg.q_a + DMatrix::identity(n, n) * cfg.r_q;
        let rhs = -(g.transpose() * e0 * cfg.q_a);
        let q_lq = h.cholesky().expect("H is positive definite").solve(&rhs);
        for j in 0..n {
            assert!(
                (sol.q_rad_s[j] - q_lq[j]).abs() < 2e-5,
                "q[{j}] = {} vs LQ {}",
                sol.q_rad_s[j],
                q_lq[j]
            );
            assert!(
                q_lq[j].abs() < 0.5 * cfg.q_limit_rad_s,
                "no binding rate limit"
            );
        }
        assert!(sol
            .predicted
            .iter()
            .all(|p| p.theta_rad.abs() < 0.5 * cfg.theta_limit_rad));
    }

    /// Projected-gradient reference for the NONLINEAR problem (exact rollout; the rate limit by
    /// projection, the pitch limit by a quadratic penalty of weight 1e6; no depth bound active),
    /// gradient by central differences, step adapted (×1.2 on success, ×0.5 on failure), stopped
    /// at a relative decrease below 1e-13.
    fn projected_gradient_reference(cfg: &MpcConfig, th0: f64, d0: f64, dref: f64) -> Vec<f64> {
        let n = cfg.horizon_steps;
        let (u, t) = (1.3, cfg.dt_s);
        let cost = |q: &[f64]| -> f64 {
            let (th, d) = rollout(th0, d0, u, 0.0, t, q);
            let mut c = 0.0;
            for k in 1..=n {
                c += cfg.q_a * (d[k] - dref).powi(2);
                let over = (th[k].abs() - cfg.theta_limit_rad).max(0.0);
                c += 1e6 * over * over;
            }
            c + q.iter().map(|x| cfg.r_q * x * x).sum::<f64>()
        };
        let mut q = vec![0.0; n];
        let mut step = 1e-3;
        let mut c_prev = cost(&q);
        for _ in 0..200_000 {
            let grad: Vec<f64> = (0..n)
                .map(|j| {
                    let mut qp = q.clone();
                    qp[j] += 1e-7;
                    let mut qm = q.clone();
                    qm[j] -= 1e-7;
                    (cost(&qp) - cost(&qm)) / 2e-7
                })
                .collect();
            let cand: Vec<f64> = q
                .iter()
                .zip(&grad)
                .map(|(x, g)| (x - step * g).clamp(-cfg.q_limit_rad_s, cfg.q_limit_rad_s))
                .collect();
            let c = cost(&cand);
            if c < c_prev {
                let done = (c_prev - c) < 1e-13 * c_prev;
                q = cand;
                c_prev = c;
                step *= 1.2;
                if done {
                    break;
                }
            } else {
                step *= 0.5;
                if step < 1e-15 {
                    break;
                }
            }
        }
        q
    }

    /// Nonlinear cases (|θ| up to 12°: sin θ clearly nonlinear), N = 10, Table 4.3 weights:
    /// (a) θ_0 = 12°, a 0.3 m rise: the first move is interior (no bound active at k = 0);
    /// (b) θ_0 = −12°, hold depth: the rate limit binds for the first four moves.
    /// The SQP first move must match the independent projected-gradient solve of the nonlinear
    /// problem within 1e-4 rad/s (observed ~1e-5: the reference's stopping rule and the SQP's
    /// 1e-4 m linearisation tolerance each leave ~1e-5 rad/s), and so must the whole sequence.
    #[test]
    fn nonlinear_first_move_matches_reference() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let d0 = 8.0;
        for (th0_deg, dref, interior) in [(12.0f64, 7.7, true), (-12.0, 8.0, false)] {
            let th0 = th0_deg.to_radians();
            let mut mpc = AltitudeMpc::new(&cfg, n);
            let (r, lo, hi, dr) = problem_vectors(n, dref, cfg.depth_min_m, cfg.depth_max_m);
            let sol = mpc.solve(&MpcProblem {
                theta0_rad: th0,
                depth0_m: d0,
                surge_mps: 1.3,
                heave_mps: 0.0,
                depth_ref_m: &r,
                depth_lower_m: &lo,
                depth_upper_m: &hi,
                draft_m: &dr,
            });
            assert!(sol.status.is_ok());
            let q_ref = projected_gradient_reference(&cfg, th0, d0, dref);
            assert_eq!(
                sol.q_rad_s[0].abs() < 0.9 * cfg.q_limit_rad_s,
                interior,
                "case dref = {dref}: q0 = {}",
                sol.q_rad_s[0]
            );
            assert!(
                (sol.q_rad_s[0] - q_ref[0]).abs() < 1e-4,
                "dref = {dref}: MPC q0 = {} vs reference {}",
                sol.q_rad_s[0],
                q_ref[0]
            );
            for (a, b) in sol.q_rad_s.iter().zip(&q_ref) {
                assert!((a - b).abs() < 1e-4, "dref = {dref}: {a} vs {b}");
            }
        }
    }

    /// Forced infeasibility: θ_0 = 25° with θ_lim = 15° and q_lim = 15°/s cannot satisfy
    /// θ_1 ≤ 15° (θ_1 ≥ 25° − 3°): Clarabel reports infeasibility and the solve fails; the warm
    /// start is dropped.
    #[test]
    fn contradicting_hard_bounds_fail() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mut mpc = AltitudeMpc::new(&cfg, n);
        let (r, lo, hi, dr) = problem_vectors(n, 10.0, cfg.depth_min_m, cfg.depth_max_m);
        let sol = mpc.solve(&MpcProblem {
            theta0_rad: 25f64.to_radians(),
            depth0_m: 10.0,
            surge_mps: 1.3,
            heave_mps: 0.0,
            depth_ref_m: &r,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &dr,
        });
        assert_eq!(sol.status, MpcStatus::Infeasible);
        assert!(sol.q_rad_s.is_empty() && sol.predicted.is_empty());
        assert!(mpc.prev_q.is_none());
    }

    /// An iteration budget of 1 Clarabel iteration cannot converge: IterationLimit (a failure).
    #[test]
    fn iteration_budget_overrun_fails() {
        let mut cfg = MpcConfig::thesis();
        cfg.solver_max_iterations = 1;
        let n = cfg.horizon_steps;
        // Clarabel's budget: the direct path would answer this QP without it.
        let mut mpc = clarabel_only(&cfg, n);
        let (r, lo, hi, dr) = problem_vectors(n, 12.0, cfg.depth_min_m, cfg.depth_max_m);
        let sol = mpc.solve(&MpcProblem {
            theta0_rad: 0.0,
            depth0_m: 10.0,
            surge_mps: 1.3,
            heave_mps: 0.0,
            depth_ref_m: &r,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &dr,
        });
        assert_eq!(sol.status, MpcStatus::IterationLimit);
        assert!(!sol.status.is_ok());
    }

    /// Soft bounds keep contradicting depth limits feasible: lower bound 16 m above an upper
    /// bound of 15 m still solves, with a violation reported instead of a failure.
    #[test]
    fn soft_depth_bounds_stay_feasible() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mut mpc = AltitudeMpc::new(&cfg, n);
        let (r, _, hi, dr) = problem_vectors(n, 14.0, cfg.depth_min_m, cfg.depth_max_m);
        let lo = vec![16.0; n];
        let sol = mpc.solve(&MpcProblem {
            theta0_rad: 0.0,
            depth0_m: 14.0,
            surge_mps: 1.3,
            heave_mps: 0.0,
            depth_ref_m: &r,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &dr,
        });
        assert!(sol.status.is_ok(), "{sol:?}");
        assert!(sol.max_bound_violation_m > 0.4);
    }

    /// Two solves of the same problem give bit-identical answers (determinism), and the warm
    /// start (shifted previous solution) does not change the optimum beyond the SQP tolerance.
    #[test]
    fn deterministic_and_warm_start_consistent() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let (r, lo, hi, dr) = problem_vectors(n, 11.0, cfg.depth_min_m, cfg.depth_max_m);
        let prob = MpcProblem {
            theta0_rad: 0.05,
            depth0_m: 10.0,
            surge_mps: 1.3,
            heave_mps: 0.0,
            depth_ref_m: &r,
            depth_lower_m: &lo,
            depth_upper_m: &hi,
            draft_m: &dr,
        };
        let a = AltitudeMpc::new(&cfg, n).solve(&prob);
        let b = AltitudeMpc::new(&cfg, n).solve(&prob);
        assert_eq!(a, b);
        let mut warm = AltitudeMpc::new(&cfg, n);
        warm.solve(&prob);
        let c = warm.solve(&prob);
        for (x, y) in a.q_rad_s.iter().zip(&c.q_rad_s) {
            assert!((x - y).abs() < 1e-6, "{x} vs {y}");
        }
    }

    /// The data of one problem, owned ([`OwnedProblem::view`] lends it as an [`MpcProblem`]).
    struct OwnedProblem {
        theta0_rad: f64,
        depth0_m: f64,
        surge_mps: f64,
        depth_ref_m: Vec<f64>,
        depth_lower_m: Vec<f64>,
        depth_upper_m: Vec<f64>,
        draft_m: Vec<f64>,
    }

    impl OwnedProblem {
        fn view(&self) -> MpcProblem<'_> {
            MpcProblem {
                theta0_rad: self.theta0_rad,
                depth0_m: self.depth0_m,
                surge_mps: self.surge_mps,
                heave_mps: 0.0,
                depth_ref_m: &self.depth_ref_m,
                depth_lower_m: &self.depth_lower_m,
                depth_upper_m: &self.depth_upper_m,
                draft_m: &self.draft_m,
            }
        }
    }

    /// A problem at 1.3 m/s with a constant depth reference and constant soft bounds, under no
    /// ice (draft 0).
    fn level_problem(n: usize, theta0: f64, d0: f64, d_ref: f64, lo: f64, hi: f64) -> OwnedProblem {
        OwnedProblem {
            theta0_rad: theta0,
            depth0_m: d0,
            surge_mps: 1.3,
            depth_ref_m: vec![d_ref; n],
            depth_lower_m: vec![lo; n],
            depth_upper_m: vec![hi; n],
            draft_m: vec![0.0; n + 1],
        }
    }

    /// A sequence of closed-loop-like problems (as [`bench_mpc`]) at 1.3 m/s within the
    /// config's depth range: the depth reference moves, the state follows the prediction, and
    /// every fifth problem starts deeper.
    fn problem_sequence(cfg: &MpcConfig, count: usize) -> Vec<OwnedProblem> {
        let n = cfg.horizon_steps;
        let mut mpc = AltitudeMpc::new(cfg, n);
        let (mut theta, mut depth) = (0.0, 10.0);
        let mut out = Vec::new();
        for i in 0..count {
            let prob = OwnedProblem {
                theta0_rad: theta,
                depth0_m: if i % 5 == 4 { depth + 1.5 } else { depth },
                surge_mps: 1.3,
                depth_ref_m: vec![10.0 + 2.0 * (i as f64 * 0.1).sin(); n],
                depth_lower_m: vec![cfg.depth_min_m; n],
                depth_upper_m: vec![cfg.depth_max_m; n],
                draft_m: vec![4.0; n + 1],
            };
            let sol = mpc.solve(&prob.view());
            assert!(sol.status.is_ok(), "problem {i}: {sol:?}");
            theta = sol.predicted[1].theta_rad;
            depth = sol.predicted[1].depth_m;
            out.push(prob);
        }
        out
    }

    /// An MPC that takes every QP to Clarabel (no [`AltitudeMpc::direct_optimum`]).
    fn clarabel_only(cfg: &MpcConfig, n: usize) -> AltitudeMpc {
        let mut mpc = AltitudeMpc::new(cfg, n);
        mpc.direct_first = false;
        mpc
    }

    /// `½ xᵀ P x + fᵀ x` of the QP's variables (P diagonal), Clarabel's `obj_val`.
    fn qp_objective(mpc: &AltitudeMpc, f: &[f64], x: &[f64]) -> f64 {
        let p = mpc.cost_matrix();
        (0..x.len())
            .map(|j| 0.5 * p.nzval[j] * x[j] * x[j] + f[j] * x[j])
            .sum()
    }

    /// The solver set up once and updated per QP carries nothing from one solve to the next: a
    /// used MPC (after forgetting its warm start) and its clone solve bit for bit as a new one.
    #[test]
    fn the_reused_solver_carries_nothing_between_solves() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mut used = clarabel_only(&cfg, n);
        for (k, mut owned) in problem_sequence(&cfg, 40).into_iter().enumerate() {
            owned.surge_mps = 1.1 + 0.01 * k as f64;
            let prob = owned.view();
            used.reset_warm_start();
            let mut twin = used.clone();
            let a = used.solve(&prob);
            let b = clarabel_only(&cfg, n).solve(&prob);
            let c = twin.solve(&prob);
            assert!(a.status.is_ok(), "{a:?}");
            assert_eq!(a, b, "problem {k}: used vs new");
            assert_eq!(a, c, "problem {k}: used vs its clone");
        }
    }

    /// The settings of [`AltitudeMpc::set_up_solver`] (no iterative refinement, the reference
    /// QP's equilibration) reach the optimum of a fresh solver with Clarabel's defaults: the
    /// same objective to 1e-6 (relative) and first moves within 1e-3 rad/s (the cost is flat
    /// along some directions, so the tolerances pin the objective more tightly than q).
    #[test]
    fn the_fast_settings_reach_the_default_settings_optimum() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mut mpc = clarabel_only(&cfg, n);
        let mut worst_obj: f64 = 0.0;
        let mut worst_q: f64 = 0.0;
        for owned in problem_sequence(&cfg, 100) {
            let prob = owned.view();
            let qbar = vec![0.0; n];
            let (status, _, x) = mpc.solve_qp(&prob, &qbar);
            assert!(status.is_ok());
            let obj = mpc.solver.as_ref().unwrap().solution.obj_val;
            let (f, a, b) = mpc.assemble(&prob, &qbar, &mpc.linearise(&prob, &qbar));
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                .build()
                .unwrap();
            let mut reference =
                DefaultSolver::new(&mpc.cost_matrix(), &f, &a, &b, &mpc.cones(), settings).unwrap();
            reference.solve();
            assert_eq!(reference.solution.status, SolverStatus::Solved);
            let obj_ref = reference.solution.obj_val;
            worst_obj = worst_obj.max((obj - obj_ref).abs() / obj_ref.abs().max(1.0));
            worst_q = worst_q.max(
                x[..n]
                    .iter()
                    .zip(&reference.solution.x[..n])
                    .map(|(u, v)| (u - v).abs())
                    .fold(0.0, f64::max),
            );
        }
        assert!(
            worst_obj < 1e-6,
            "objective differs by {worst_obj:e} (relative)"
        );
        assert!(worst_q < 1e-3, "first moves differ by {worst_q:e} rad/s");
    }

    /// A Clarabel solver at tolerances of 1e-12 on the QP `(f, a, b)` of `mpc`: a reference
    /// whose own error is far below the tolerances of the tests that use it.
    fn tight_reference(mpc: &AltitudeMpc, f: &[f64], a: &CscMatrix<f64>, b: &[f64]) -> Vec<f64> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-12)
            .tol_feas(1e-12)
            .tol_ktratio(1e-10)
            .max_iter(200)
            .build()
            .unwrap();
        let mut reference =
            DefaultSolver::new(&mpc.cost_matrix(), f, a, b, &mpc.cones(), settings).unwrap();
        reference.solve();
        assert_eq!(reference.solution.status, SolverStatus::Solved);
        reference.solution.x.clone()
    }

    /// The direct path's answer `x` against the tight reference `xr` on the same QP (f, a, b):
    /// `x` is feasible (its 2N equalities within 1e-10, its 7N inequalities exceeded by at most
    /// 1e-10), and its objective is never above the reference's and within 1e-8 of it
    /// (relative), which together make it the optimum to that accuracy; q and θ agree within
    /// 1e-4 (the reference's own accuracy in q, at an objective of ~6,000 and a gap tolerance
    /// of 1e-12: the cost is nearly flat along the last moves), and the reference's slacks are 0.
    fn assert_matches_reference(
        mpc: &AltitudeMpc,
        (f, a, b): (&[f64], &CscMatrix<f64>, &[f64]),
        x: &[f64],
        xr: &[f64],
        what: &str,
    ) {
        let n = mpc.n;
        let mut ax = vec![0.0; b.len()];
        for (col, xj) in x.iter().enumerate() {
            for e in a.colptr[col]..a.colptr[col + 1] {
                ax[a.rowval[e]] += a.nzval[e] * xj;
            }
        }
        for (i, (axi, bi)) in ax.iter().zip(b).enumerate() {
            let r = axi - bi;
            if i < 2 * n {
                assert!(r.abs() < 1e-10, "{what}: equality row {i} off by {r:e}");
            } else {
                assert!(r < 1e-10, "{what}: inequality row {i} exceeded by {r:e}");
            }
        }
        let (obj, obj_ref) = (qp_objective(mpc, f, x), qp_objective(mpc, f, xr));
        assert!(
            obj <= obj_ref + 1e-10 * obj_ref.abs(),
            "{what}: objective {obj} above Clarabel's {obj_ref}"
        );
        assert!(
            (obj - obj_ref).abs() < 1e-8 * obj_ref.abs().max(1.0),
            "{what}: objective {obj} vs {obj_ref}"
        );
        for k in 0..n {
            assert!(
                (x[k] - xr[k]).abs() < 1e-4,
                "{what}: q[{k}] {} vs {}",
                x[k],
                xr[k]
            );
            assert!((x[n + k] - xr[n + k]).abs() < 1e-4, "{what}: θ[{k}]");
            assert!(xr[3 * n + k].abs() < 1e-7, "{what}: s[{k}]");
        }
    }

    /// Where no soft depth bound binds, the direct path's answer is the QP's optimum: on 400
    /// problems (small and large depth errors, pitch, speed and reference varying, every fifth
    /// with a soft depth bound close by; the thesis weights, then Q_θ > 0 with a heave rate)
    /// every QP it answers matches the tight Clarabel reference ([`assert_matches_reference`]).
    /// All three outcomes occur: answers with no bound held, answers holding bounds on q or θ,
    /// and QPs left to Clarabel; so the test cannot pass by the direct path declining everything.
    #[test]
    fn the_direct_optimum_is_the_qps_optimum() {
        let (mut free, mut held, mut declined) = (0, 0, 0);
        for (q_theta, heave) in [(0.0, 0.0), (0.5, 0.05)] {
            let mut cfg = MpcConfig::thesis();
            cfg.q_theta = q_theta;
            let n = cfg.horizon_steps;
            let mpc = AltitudeMpc::new(&cfg, n);
            for i in 0..200 {
                // Small depth errors, every seventh problem a large one, and every fifth a soft
                // upper depth bound 0.1 m below the start.
                let x = i as f64;
                let offset = if i % 7 == 6 {
                    3.0
                } else {
                    0.4 * (0.37 * x).sin()
                };
                let base = 10.0 + 2.0 * (0.1 * x).sin();
                let hi = if i % 5 == 4 {
                    base + offset - 0.1
                } else {
                    cfg.depth_max_m
                };
                let owned = OwnedProblem {
                    theta0_rad: 0.05 * (0.21 * x).sin(),
                    depth0_m: base + offset,
                    surge_mps: 1.0 + 0.6 * (0.5 + 0.5 * (0.13 * x).cos()),
                    depth_ref_m: (0..n).map(|k| base + 0.05 * k as f64 * x.sin()).collect(),
                    depth_lower_m: vec![cfg.depth_min_m; n],
                    depth_upper_m: vec![hi; n],
                    draft_m: vec![4.0; n + 1],
                };
                let prob = MpcProblem {
                    heave_mps: heave,
                    ..owned.view()
                };
                let qbar: Vec<f64> = (0..n).map(|k| 0.01 * ((i + k) as f64).sin()).collect();
                let lin = mpc.linearise(&prob, &qbar);
                let Some(x) = mpc.direct_optimum(&prob, &qbar, &lin) else {
                    declined += 1;
                    continue;
                };
                let at_limit = (0..n).any(|k| {
                    (x[k].abs() - cfg.q_limit_rad_s).abs() < 1e-9
                        || (x[n + k].abs() - cfg.theta_limit_rad).abs() < 1e-9
                });
                if at_limit {
                    held += 1;
                } else {
                    free += 1;
                }
                let (f, a, b) = mpc.assemble(&prob, &qbar, &lin);
                let xr = tight_reference(&mpc, &f, &a, &b);
                assert_matches_reference(&mpc, (&f, &a, &b), &x, &xr, &format!("problem {i}"));
            }
        }
        assert!(
            free >= 50 && held >= 50 && declined >= 20,
            "{free} answered free, {held} holding bounds, {declined} declined"
        );
    }

    /// The bounds on q and θ are held without Clarabel: a large depth error (both bind), the
    /// pitch-rate limit alone, the pitch limit alone, and a case whose working set must shed
    /// bounds. Each answer holds a bound and matches the tight Clarabel reference; a direct path
    /// that ignored either kind of bound, or never dropped one, fails.
    #[test]
    fn rate_and_pitch_bounds_are_held_without_clarabel() {
        let thesis = MpcConfig::thesis();
        let n = thesis.horizon_steps;
        for (r_q, theta0, d0, d_ref) in [
            (thesis.r_q, 0.0, 10.0, 14.0),
            // 0.2 m of depth error: the unconstrained minimiser asks for 0.34 rad/s (limit
            // 0.26) and pitches to 0.12 rad only.
            (thesis.r_q, 0.0, 10.0, 10.2),
            // A heavier rate penalty: the unconstrained minimiser keeps |q| ≤ 0.11 rad/s but
            // pitches to 0.30 rad, past the 0.26 rad limit.
            (20.0, 0.95 * thesis.theta_limit_rad, 10.0, 9.3),
            // A light rate penalty, nose down at 13.5° with the reference 3 m shallower: the
            // active-set method meets bounds on its way that do not bind at the optimum, and
            // must let them go again (one that never drops a bound fails here).
            (0.1, -0.9 * thesis.theta_limit_rad, 10.0, 7.0),
        ] {
            let cfg = MpcConfig { r_q, ..thesis };
            let mut mpc = AltitudeMpc::new(&cfg, n);
            let owned = level_problem(n, theta0, d0, d_ref, cfg.depth_min_m, cfg.depth_max_m);
            let prob = owned.view();
            let qbar = vec![0.0; n];
            let what = format!("θ0 {theta0}, d_ref {d_ref}, R {r_q}");
            let lin = mpc.linearise(&prob, &qbar);
            let x = mpc
                .direct_optimum(&prob, &qbar, &lin)
                .unwrap_or_else(|| panic!("{what}: declined"));
            assert!(
                (0..n).any(|k| (x[k].abs() - cfg.q_limit_rad_s).abs() < 1e-9
                    || (x[n + k].abs() - cfg.theta_limit_rad).abs() < 1e-9),
                "{what}: no bound held"
            );
            let (f, a, b) = mpc.assemble(&prob, &qbar, &lin);
            let xr = tight_reference(&mpc, &f, &a, &b);
            assert_matches_reference(&mpc, (&f, &a, &b), &x, &xr, &what);
            let sol = mpc.solve(&prob);
            assert!(
                sol.status.is_ok() && sol.solver_iterations == 0,
                "{what}: {sol:?}"
            );
        }
    }

    /// A binding soft depth bound goes to Clarabel: the upper bound alone, the lower bound alone
    /// (the minimiser under the bounds on q and θ overshoots to 11.07 m, 8.93 m with |q| ≤ 0.12
    /// rad/s and |θ| ≤ 0.09 rad), and contradicting bounds. [`AltitudeMpc::solve`] still answers
    /// each through Clarabel; a direct path without either depth test fails here.
    #[test]
    fn a_binding_depth_bound_goes_to_clarabel() {
        let thesis = MpcConfig::thesis();
        let n = thesis.horizon_steps;
        for (r_q, d0, d_ref, lo, hi) in [
            (20.0, 10.9, 11.2, 0.0, 11.0),
            (20.0, 9.1, 8.8, 9.0, 15.0),
            (thesis.r_q, 10.0, 10.0, 11.0, 9.0),
        ] {
            let cfg = MpcConfig { r_q, ..thesis };
            let mut mpc = AltitudeMpc::new(&cfg, n);
            let owned = level_problem(n, 0.0, d0, d_ref, lo, hi);
            let prob = owned.view();
            let qbar = vec![0.0; n];
            let lin = mpc.linearise(&prob, &qbar);
            assert!(
                mpc.direct_optimum(&prob, &qbar, &lin).is_none(),
                "d_ref {d_ref}, bounds {lo}..{hi}"
            );
            let sol = mpc.solve(&prob);
            assert!(sol.status.is_ok(), "{sol:?}");
            assert!(sol.solver_iterations > 0, "Clarabel answered");
        }
    }

    /// One slack per stage reaches the optimum of the textbook form with a slack per bound
    /// (s⁺ for the upper, s⁻ for the lower depth bound): at most one bound of a stage is
    /// violated when d_lo ≤ d_hi, so s = s⁺ + s⁻ and the penalties agree. The two-slack QP is
    /// built here from the one-slack QP's rows and solved with Clarabel's defaults.
    #[test]
    fn one_slack_per_stage_matches_two() {
        let cfg = MpcConfig::thesis();
        let n = cfg.horizon_steps;
        let mpc = AltitudeMpc::new(&cfg, n);
        // Starting past the lower bound (d_lo = 4 m) with the reference beyond it, past the
        // upper bound (d_hi = 14 m) likewise, and well within both.
        for (d0, d_ref, lo, hi) in [
            (3.5, 2.0, 4.0, 14.0),
            (14.6, 14.5, 4.0, 14.0),
            (9.0, 10.0, 4.0, 14.0),
        ] {
            let owned = level_problem(n, 0.0, d0, d_ref, lo, hi);
            let prob = owned.view();
            let qbar = vec![0.0; n];
            let (f, a, b) = mpc.assemble(&prob, &qbar, &mpc.linearise(&prob, &qbar));
            let settings = || {
                DefaultSettingsBuilder::default()
                    .verbose(false)
                    .build()
                    .unwrap()
            };
            let mut one =
                DefaultSolver::new(&mpc.cost_matrix(), &f, &a, &b, &mpc.cones(), settings())
                    .unwrap();
            one.solve();
            // The two-slack form: the q, θ and d columns keep their rows (none is a slack row);
            // s⁺_k sits in the upper bound's row and its own sign row, s⁻_k in the lower's.
            let (r_dhi, r_dlo, m2) = (6 * n, 7 * n, 10 * n);
            let mut colptr = a.colptr[..=3 * n].to_vec();
            let mut rowval = a.rowval[..a.colptr[3 * n]].to_vec();
            let mut nzval = a.nzval[..a.colptr[3 * n]].to_vec();
            for (bound_row, sign_row) in [(r_dhi, 8 * n), (r_dlo, 9 * n)] {
                for k in 0..n {
                    rowval.extend([bound_row + k, sign_row + k]);
                    nzval.extend([-1.0, -1.0]);
                    colptr.push(rowval.len());
                }
            }
            let a2 = CscMatrix::new(m2, 5 * n, colptr, rowval, nzval);
            let mut b2 = b[..8 * n].to_vec();
            b2.resize(m2, 0.0);
            let mut f2 = f[..3 * n].to_vec();
            f2.resize(5 * n, cfg.slack_linear_weight);
            let p1 = mpc.cost_matrix();
            let mut pdiag = p1.nzval[..3 * n].to_vec();
            pdiag.resize(5 * n, 2.0 * cfg.slack_quadratic_weight);
            let p2 = CscMatrix::new(
                5 * n,
                5 * n,
                (0..=5 * n).collect(),
                (0..5 * n).collect(),
                pdiag,
            );
            let cones2 = [
                SupportedConeT::ZeroConeT(2 * n),
                SupportedConeT::NonnegativeConeT(8 * n),
            ];
            let mut two = DefaultSolver::new(&p2, &f2, &a2, &b2, &cones2, settings()).unwrap();
            two.solve();
            assert_eq!(one.solution.status, SolverStatus::Solved);
            assert_eq!(two.solution.status, SolverStatus::Solved);
            let (o1, o2) = (one.solution.obj_val, two.solution.obj_val);
            assert!(
                (o1 - o2).abs() <= 1e-6 * o2.abs().max(1.0),
                "{d0} → {d_ref}: objective {o1} vs {o2}"
            );
            // The cost is flat along some moves (the last one moves only θ_N, unweighted), so
            // the solvers' tolerances pin the objective more tightly than z.
            for k in 0..3 * n {
                let (x1, x2) = (one.solution.x[k], two.solution.x[k]);
                assert!(
                    (x1 - x2).abs() < 1e-3,
                    "{d0} → {d_ref}: z[{k}] {x1} vs {x2}"
                );
            }
            let slack: f64 = one.solution.x[3 * n..].iter().sum();
            let slack2: f64 = two.solution.x[3 * n..].iter().sum();
            assert!(
                (slack - slack2).abs() < 1e-4,
                "{d0} → {d_ref}: slacks {slack} vs {slack2}"
            );
            if !(lo..=hi).contains(&d_ref) {
                assert!(
                    slack > 1e-3,
                    "{d0} → {d_ref}: a soft bound should be violated"
                );
            }
        }
    }
}
