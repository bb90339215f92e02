//! Test support: an analytic vehicle trajectory with exact IMU readings, a seeded noise
//! generator (white + first-order Gauss–Markov), and a runner that feeds the estimator tick by
//! tick the way the floe loop does (4 IMU samples per 0.04 s tick, measurements at whole
//! multiples of the tick).
//!
//! The trajectory: constant yaw rate `ψ = ψ₀ + r₀ t`, a pitch oscillation
//! `θ = θₐ sin(Ω_θ t)`, a small roll oscillation `φ = φₐ sin(Ω_φ t)`, and a body velocity
//! `v = [u₀ + uₐ sin(Ω_u t), vₐ sin(Ω_v t), wₐ cos(Ω_w t)]`. Everything but the position is in
//! closed form: `ω = T(Θ)⁻¹ Θ̇` (`p = φ̇ − ψ̇ sθ`, `q = θ̇ cφ + ψ̇ cθ sφ`,
//! `r = −θ̇ sφ + ψ̇ cθ cφ`), `v̇` by differentiation, `f = v̇ + ω × v − Rᵀ g_n`. The position
//! `p(t) = p₀ + ∫ R(Θ) v dt` is integrated by 5-point Gauss–Legendre on each 0.01 s interval
//! (local error ~ h¹¹, i.e. at round-off: the truth is exact for the purposes of the tests).
//! `R` comes from nalgebra's `Rotation3::from_euler_angles` (ZYX), independent of the crate.

use floe_estimator::{
    AccelModel, Estimate, Estimator, EstimatorConfig, EstimatorInputs, ImuSample, InitialEstimate,
    PositionFix, Timed,
};
use nalgebra::{Rotation3, Vector3};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

pub const G: f64 = 9.81;

/// SplitMix64 step (Steele, Lea & Flood 2014), the documented seed-derivation function.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of the stream `name` of scenario seed `seed`: SplitMix64 folded over the name's bytes.
pub fn derive_seed(seed: u64, name: &str) -> u64 {
    name.bytes()
        .fold(splitmix64(seed), |h, b| splitmix64(h ^ u64::from(b)))
}

/// A seeded standard-normal stream (Box–Muller on ChaCha8).
pub struct Normal(ChaCha8Rng);

impl Normal {
    pub fn new(seed: u64, name: &str) -> Self {
        Self(ChaCha8Rng::seed_from_u64(derive_seed(seed, name)))
    }

    fn unit(&mut self) -> f64 {
        // (0, 1]: 53 random bits, never 0 (ln 0).
        ((self.0.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    pub fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.unit(), self.unit());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// White + Gauss–Markov error of one scalar channel: `ε = ε_M + ε_G` (thesis eq. 3.2), with
/// `ε_M` the exact discretisation of `ε̇_M = −ε_M/τ + w` at the channel's sample interval,
/// `ε_{k+1} = e^{−h/τ} ε_k + σ_M √(1 − e^{−2h/τ}) n_k`, started in its stationary law
/// (stationary standard deviation `σ_M`), plus a constant bias.
pub struct Channel {
    rng: Normal,
    white_sigma: f64,
    gm_sigma: f64,
    gm_phi: f64,
    gm: f64,
    bias: f64,
}

impl Channel {
    pub fn new(seed: u64, name: &str, e: ErrorModel, h_s: f64) -> Self {
        let mut rng = Normal::new(seed, name);
        let gm_phi = if e.gm_tau_s > 0.0 {
            (-h_s / e.gm_tau_s).exp()
        } else {
            0.0
        };
        let gm = e.gm_sigma * rng.sample();
        Self {
            rng,
            white_sigma: e.white_sigma,
            gm_sigma: e.gm_sigma,
            gm_phi,
            gm,
            bias: e.bias,
        }
    }

    pub fn next(&mut self) -> f64 {
        let white = self.white_sigma * self.rng.sample();
        let out = self.bias + self.gm + white;
        if self.gm_sigma > 0.0 {
            self.gm = self.gm_phi * self.gm
                + self.gm_sigma * (1.0 - self.gm_phi * self.gm_phi).sqrt() * self.rng.sample();
        }
        out
    }
}

/// Error model of one channel.
#[derive(Debug, Clone, Copy, Default)]
pub struct ErrorModel {
    pub white_sigma: f64,
    pub gm_sigma: f64,
    pub gm_tau_s: f64,
    pub bias: f64,
}

impl ErrorModel {
    pub fn white(s: f64) -> Self {
        Self {
            white_sigma: s,
            ..Self::default()
        }
    }
}

/// Error models of every sensor (per axis for the 3-axis ones).
#[derive(Debug, Clone, Copy, Default)]
pub struct Noise {
    pub gyro: [ErrorModel; 3],
    pub accel: [ErrorModel; 3],
    pub depth: ErrorModel,
    pub heading: ErrorModel,
    pub dvl: [ErrorModel; 3],
    /// USBL fix σ per axis [m] (white).
    pub fix_sigma: [f64; 3],
}

impl Noise {
    /// White measurement errors of exactly the thesis' `R` (Table 3.1) and white IMU noise of
    /// Table 3.1: the model the EKF assumes when its IMU densities are set to match.
    pub fn table_3_1_white() -> Self {
        Self {
            gyro: [ErrorModel::white(0.0012); 3],
            accel: [ErrorModel::white(0.007); 3],
            depth: ErrorModel::white(0.001),
            heading: ErrorModel::white(0.062),
            dvl: [ErrorModel::white(0.003); 3],
            fix_sigma: [1.0; 3],
        }
    }
}

/// The analytic trajectory (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Traj {
    pub p0: [f64; 3],
    pub psi0: f64,
    pub r0: f64,
    pub th_amp: f64,
    pub th_om: f64,
    pub phi_amp: f64,
    pub phi_om: f64,
    pub u0: f64,
    pub u_amp: f64,
    pub u_om: f64,
    pub v_amp: f64,
    pub v_om: f64,
    pub w_amp: f64,
    pub w_om: f64,
}

impl Traj {
    /// Starts at the thesis mission start (N = 225, E = 50, D = 15, heading 90°), u ≈ 1.3 m/s,
    /// turning at 0.02 rad/s (a 65 m radius), pitch ±0.1 rad at 0.3 rad/s, roll ±0.05 rad.
    pub fn standard() -> Self {
        Self {
            p0: [225.0, 50.0, 15.0],
            psi0: PI / 2.0,
            r0: 0.02,
            th_amp: 0.1,
            th_om: 0.3,
            phi_amp: 0.05,
            phi_om: 0.5,
            u0: 1.3,
            u_amp: 0.2,
            u_om: 0.1,
            v_amp: 0.05,
            v_om: 0.2,
            w_amp: 0.03,
            w_om: 0.15,
        }
    }

    pub fn theta(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.phi_amp * (self.phi_om * t).sin(),
            self.th_amp * (self.th_om * t).sin(),
            self.psi0 + self.r0 * t,
        )
    }

    pub fn theta_dot(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.phi_amp * self.phi_om * (self.phi_om * t).cos(),
            self.th_amp * self.th_om * (self.th_om * t).cos(),
            self.r0,
        )
    }

    pub fn v(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.u0 + self.u_amp * (self.u_om * t).sin(),
            self.v_amp * (self.v_om * t).sin(),
            self.w_amp * (self.w_om * t).cos(),
        )
    }

    pub fn v_dot(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.u_amp * self.u_om * (self.u_om * t).cos(),
            self.v_amp * self.v_om * (self.v_om * t).cos(),
            -self.w_amp * self.w_om * (self.w_om * t).sin(),
        )
    }

    pub fn rot(&self, t: f64) -> Rotation3<f64> {
        let th = self.theta(t);
        Rotation3::from_euler_angles(th.x, th.y, th.z)
    }

    /// Body angular rate `ω = T(Θ)⁻¹ Θ̇`.
    pub fn omega(&self, t: f64) -> Vector3<f64> {
        let th = self.theta(t);
        let d = self.theta_dot(t);
        let (sphi, cphi) = th.x.sin_cos();
        let (sth, cth) = th.y.sin_cos();
        Vector3::new(
            d.x - d.z * sth,
            d.y * cphi + d.z * cth * sphi,
            -d.y * sphi + d.z * cth * cphi,
        )
    }

    /// Accelerometer reading for `model`.
    pub fn accel(&self, t: f64, model: AccelModel) -> Vector3<f64> {
        match model {
            AccelModel::BodyLinear => self.v_dot(t),
            AccelModel::SpecificForce => {
                let g_b = self.rot(t).inverse() * Vector3::new(0.0, 0.0, G);
                self.v_dot(t) + self.omega(t).cross(&self.v(t)) - g_b
            }
        }
    }

    pub fn pdot(&self, t: f64) -> Vector3<f64> {
        self.rot(t) * self.v(t)
    }

    pub fn initial(&self) -> InitialEstimate {
        let th = self.theta(0.0);
        let v = self.v(0.0);
        InitialEstimate {
            t_s: 0.0,
            eta: [self.p0[0], self.p0[1], self.p0[2], th.x, th.y, th.z],
            v_body_mps: [v.x, v.y, v.z],
        }
    }
}

/// 5-point Gauss–Legendre nodes and weights on [−1, 1].
const GL_X: [f64; 5] = [
    0.0,
    -0.538_469_310_105_683,
    0.538_469_310_105_683,
    -0.906_179_845_938_664,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
    0.236_926_885_056_189,
];

/// Truth position on a grid of `h` [s], with Gauss–Legendre in between.
pub struct Truth {
    pub traj: Traj,
    h: f64,
    grid: Vec<Vector3<f64>>,
}

impl Truth {
    pub fn new(traj: Traj, t_end: f64, h: f64) -> Self {
        let n = (t_end / h).ceil() as usize + 2;
        let mut grid = Vec::with_capacity(n);
        let mut p = Vector3::from(traj.p0);
        grid.push(p);
        for i in 0..n {
            p += Self::integral(&traj, i as f64 * h, (i + 1) as f64 * h);
            grid.push(p);
        }
        Self { traj, h, grid }
    }

    fn integral(traj: &Traj, a: f64, b: f64) -> Vector3<f64> {
        let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
        let mut s = Vector3::zeros();
        for (x, w) in GL_X.iter().zip(GL_W) {
            s += traj.pdot(m + r * x) * w;
        }
        s * r
    }

    pub fn pos(&self, t: f64) -> Vector3<f64> {
        let i = ((t / self.h).floor() as usize).min(self.grid.len() - 1);
        let t_i = i as f64 * self.h;
        if (t - t_i).abs() < 1e-12 {
            self.grid[i]
        } else {
            self.grid[i] + Self::integral(&self.traj, t_i, t)
        }
    }

    /// True 9-state `[N, E, D, φ, θ, ψ (wrapped), u, v, w]` at `t`.
    pub fn state(&self, t: f64) -> [f64; 9] {
        let p = self.pos(t);
        let th = self.traj.theta(t);
        let v = self.traj.v(t);
        [p.x, p.y, p.z, th.x, th.y, wrap(th.z), v.x, v.y, v.z]
    }
}

pub fn wrap(a: f64) -> f64 {
    PI - (PI - a).rem_euclid(2.0 * PI)
}

/// Sensor timing and conventions.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    pub imu_per_tick: u64,
    pub tick_s: f64,
    /// Measurement periods in ticks (`None`: never).
    pub depth_every: Option<u64>,
    pub heading_every: Option<u64>,
    pub dvl_every: Option<u64>,
    pub fix_every: Option<u64>,
    /// Offset of the DVL sample time from the tick end [s] (≤ 0), to place it between IMU
    /// samples.
    pub dvl_offset_s: f64,
    pub accel_model: AccelModel,
    pub declination_rad: f64,
    /// Report the compass heading in [0, 2π) instead of (−π, π].
    pub heading_0_2pi: bool,
}

impl Plan {
    pub fn standard() -> Self {
        Self {
            imu_per_tick: 4,
            tick_s: 0.04,
            depth_every: Some(1),
            heading_every: Some(1),
            dvl_every: Some(1),
            fix_every: None,
            dvl_offset_s: 0.0,
            accel_model: AccelModel::BodyLinear,
            declination_rad: 0.0,
            heading_0_2pi: false,
        }
    }

    pub fn h_imu(&self) -> f64 {
        self.tick_s / self.imu_per_tick as f64
    }
}

/// All noise channels of one run.
pub struct Channels {
    gyro: [Channel; 3],
    accel: [Channel; 3],
    depth: Channel,
    heading: Channel,
    dvl: [Channel; 3],
    fix: [Channel; 3],
}

impl Channels {
    pub fn new(seed: u64, noise: &Noise, plan: &Plan) -> Self {
        let h = plan.h_imu();
        let ax = ["x", "y", "z"];
        let per = |name: &str, e: &[ErrorModel; 3], h: f64| -> [Channel; 3] {
            std::array::from_fn(|i| Channel::new(seed, &format!("{name}.{}", ax[i]), e[i], h))
        };
        let t_of = |every: Option<u64>| every.unwrap_or(1) as f64 * plan.tick_s;
        Self {
            gyro: per("gyro", &noise.gyro, h),
            accel: per("accel", &noise.accel, h),
            depth: Channel::new(seed, "depth", noise.depth, t_of(plan.depth_every)),
            heading: Channel::new(seed, "heading", noise.heading, t_of(plan.heading_every)),
            dvl: per("dvl", &noise.dvl, t_of(plan.dvl_every)),
            fix: per("fix", &noise.fix_sigma.map(ErrorModel::white), 1.0),
        }
    }
}

/// Builds the inputs of tick `k` (covering `(k Δt, (k+1) Δt]`).
pub fn inputs(
    k: u64,
    truth: &Truth,
    plan: &Plan,
    noise: &Noise,
    ch: &mut Channels,
) -> EstimatorInputs {
    let traj = &truth.traj;
    let n = plan.imu_per_tick;
    let h = plan.h_imu();
    let imu = (1..=n)
        .map(|j| {
            let t = (k * n + j) as f64 * h;
            let w = traj.omega(t);
            let a = traj.accel(t, plan.accel_model);
            ImuSample {
                t_s: t,
                gyro_radps: std::array::from_fn(|i| w[i] + ch.gyro[i].next()),
                accel_mps2: std::array::from_fn(|i| a[i] + ch.accel[i].next()),
            }
        })
        .collect();
    let t_end = ((k + 1) * n) as f64 * h;
    let due = |every: Option<u64>| every.is_some_and(|e| (k + 1).is_multiple_of(e));
    let depth = due(plan.depth_every).then(|| Timed {
        t_s: t_end,
        value: truth.pos(t_end).z + ch.depth.next(),
    });
    let heading = due(plan.heading_every).then(|| {
        let psi_m = traj.theta(t_end).z - plan.declination_rad + ch.heading.next();
        let value = if plan.heading_0_2pi {
            psi_m.rem_euclid(2.0 * PI)
        } else {
            wrap(psi_m)
        };
        Timed { t_s: t_end, value }
    });
    let dvl = due(plan.dvl_every).then(|| {
        let t = t_end + plan.dvl_offset_s;
        let v = traj.v(t);
        Timed {
            t_s: t,
            value: std::array::from_fn(|i| v[i] + ch.dvl[i].next()),
        }
    });
    let position_fix = due(plan.fix_every).then(|| {
        let p = truth.pos(t_end);
        PositionFix {
            t_s: t_end,
            ned_m: std::array::from_fn(|i| p[i] + ch.fix[i].next()),
            sigma_m: noise.fix_sigma,
        }
    });
    EstimatorInputs {
        imu,
        depth,
        heading,
        dvl,
        position_fix,
    }
}

/// Runs `ticks` ticks and calls `observe(estimate, estimator, truth_state)` after each.
pub fn run<F>(
    cfg: &EstimatorConfig,
    truth: &Truth,
    plan: &Plan,
    noise: &Noise,
    seed: u64,
    ticks: u64,
    mut observe: F,
) where
    F: FnMut(&Estimate, &Estimator, &[f64; 9]),
{
    let mut est = Estimator::new(cfg, truth.traj.initial()).expect("estimator");
    let mut ch = Channels::new(seed, noise, plan);
    for k in 0..ticks {
        let inp = inputs(k, truth, plan, noise, &mut ch);
        let out = est
            .step(k, &inp)
            .unwrap_or_else(|e| panic!("seed {seed}, tick {k}: {e}"));
        let x = truth.state(out.t_s);
        observe(&out, &est, &x);
    }
}

/// Estimation error `x̂ − x` with the angles wrapped.
pub fn error(est: &Estimate, truth: &[f64; 9]) -> [f64; 9] {
    let x = [
        est.eta[0], est.eta[1], est.eta[2], est.eta[3], est.eta[4], est.eta[5], est.nu[0],
        est.nu[1], est.nu[2],
    ];
    std::array::from_fn(|i| {
        let e = x[i] - truth[i];
        if (3..6).contains(&i) {
            wrap(e)
        } else {
            e
        }
    })
}

/// Wilson–Hilferty approximation of the χ² quantile with `k` degrees of freedom at the
/// standard-normal quantile `z` (relative error < 0.1 % for k ≥ 30).
pub fn chi2_quantile(k: f64, z: f64) -> f64 {
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + z * c.sqrt()).powi(3)
}
