//! Timing of the estimator core's step (no criterion: a plain loop on `std::time`).
//!
//! Builds the filters the real runs use — the thesis filter of `uhi-general` (9 states,
//! frozen linearisation, `EstimatorConfig::thesis`) and the aided filter of `aided-ekf`
//! (20 states: biases and coloured measurement errors, Jacobian linearisation,
//! specific-force accelerometer; the values of `scenarios/thesis/aided-ekf.toml`) — and
//! feeds each the sensor stream of the scenarios at dt = 0.04 s: 4 IMU samples per tick
//! (100 Hz), pressure gauge and compass every tick (25 Hz), DVL every 5th tick (5 Hz), a
//! USBL fix every 50th tick (0.5 Hz, fused by the aided filter only). The stream is the
//! analytic trajectory of the behaviour tests (`tests/ekf/common.rs`) with the seeded
//! white + Gauss–Markov sensor errors of thesis Table 3.2, generated before timing.
//!
//! Prints steps/s (wall, best of the repetitions, and CPU time of this thread when
//! `/proc/thread-self/schedstat` exists) and two checksums over one pass of the stream:
//! `outputs` hashes the bit patterns of every field of every `Estimate`, `state` also the
//! full state vector and covariance after every step. An optimisation that keeps results
//! bit-identical leaves both unchanged.
//!
//! `cargo bench -p floe-estimator --bench ekf [-- TICKS REPS] [thesis|aided]` (defaults
//! 25,000 ticks = the 1000 s mission, 5 repetitions, both filters).

#[allow(dead_code)]
#[path = "../tests/ekf/common.rs"]
mod common;

use common::{Channels, ErrorModel, Noise, Plan, Traj, Truth};
use floe_estimator::{
    AccelModel, AidedConfig, BiasModel, ColouredError, Estimate, Estimator, EstimatorConfig,
    EstimatorInputs, ImuNoise, MeasurementErrorStates, MeasurementNoise,
};
use std::time::Instant;

/// `uhi-general`'s estimator: the thesis filter with the frozen linearisation.
fn thesis_config() -> EstimatorConfig {
    EstimatorConfig::thesis(0.0)
}

/// `aided-ekf`'s estimator (scenarios/thesis/aided-ekf.toml, `[estimator]`).
fn aided_config() -> EstimatorConfig {
    let coloured = |stationary_std: f64| ColouredError {
        stationary_std,
        tau_s: 0.1,
    };
    let mut e = EstimatorConfig::thesis_aided(0.0);
    e.accel_model = AccelModel::SpecificForce;
    e.p0_diag = [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-2, 1.0, 1.0, 1.0];
    e.imu_noise = ImuNoise {
        gyro_density_radps_per_sqrt_hz: 0.00012,
        accel_density_mps2_per_sqrt_hz: 0.0007,
    };
    e.measurement_noise = MeasurementNoise {
        depth_sigma_m: 0.02,
        heading_sigma_rad: 0.062,
        dvl_sigma_mps: 0.005,
    };
    e.aided = Some(AidedConfig {
        bias_model: BiasModel::GaussMarkov { tau_s: 0.1 },
        gyro_bias_density_radps_per_sqrt_s: 0.003_498_542_820_186_798_6,
        accel_bias_density_mps2_per_sqrt_s: 0.004_997_918_314_552_569,
        gyro_bias_p0_sigma_radps: 0.000_782_297_956_813_150_5,
        accel_bias_p0_sigma_mps2: 0.001_117_568_509_733_072_1,
        measurement_errors: Some(MeasurementErrorStates {
            dvl: coloured(0.026_180_808_626_934_89),
            heading: coloured(0.002_754_470_422_684_787_5),
            depth: coloured(0.008_885_388_460_273_508),
        }),
    });
    e
}

/// Thesis Table 3.2 (the scenarios' `[sensors.*.noise]`): white σ plus a Gauss–Markov error
/// of the given stationary σ with τ = 0.1 s.
fn table_3_2_noise() -> Noise {
    let gm = |white_sigma: f64, gm_sigma: f64| ErrorModel {
        white_sigma,
        gm_sigma,
        gm_tau_s: 0.1,
        bias: 0.0,
    };
    Noise {
        gyro: [gm(0.0012, 0.000_782_297_956_813_150_5); 3],
        accel: [gm(0.007, 0.001_117_568_509_733_072_1); 3],
        depth: gm(0.02, 0.008_885_388_460_273_508),
        heading: gm(0.062, 0.002_754_470_422_684_787_5),
        dvl: [gm(0.005, 0.026_180_808_626_934_89); 3],
        fix_sigma: [0.2; 3],
    }
}

struct Stream {
    name: &'static str,
    config: EstimatorConfig,
    initial: floe_estimator::InitialEstimate,
    ticks: Vec<EstimatorInputs>,
}

fn stream(name: &'static str, config: EstimatorConfig, n: u64) -> Stream {
    let mut plan = Plan::standard();
    plan.dvl_every = Some(5);
    plan.fix_every = Some(50);
    plan.accel_model = config.accel_model;
    let noise = table_3_2_noise();
    let truth = Truth::new(Traj::standard(), n as f64 * plan.tick_s + 1.0, plan.h_imu());
    let mut ch = Channels::new(10, &noise, &plan);
    let ticks = (0..n)
        .map(|k| common::inputs(k, &truth, &plan, &noise, &mut ch))
        .collect();
    Stream {
        name,
        config,
        initial: truth.traj.initial(),
        ticks,
    }
}

/// FNV-1a over 64-bit words.
struct Hash(u64);

impl Hash {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn f(&mut self, x: f64) {
        self.word(x.to_bits());
    }

    fn estimate(&mut self, e: &Estimate) {
        self.word(e.tick);
        self.f(e.t_s);
        e.eta
            .iter()
            .chain(&e.nu)
            .chain(&e.cov_diag)
            .for_each(|&x| self.f(x));
        for u in &e.updates {
            self.word(u.kind as u64);
            self.word(u64::from(u.dof));
            self.f(u.t_s);
            u.innovation.iter().for_each(|&x| self.f(x));
            self.f(u.nis);
        }
        for b in [e.gyro_bias_radps, e.accel_bias_mps2].iter().flatten() {
            b.iter().for_each(|&x| self.f(x));
        }
        self.word(u64::from(e.ignored_position_fixes));
    }
}

/// CPU time of this thread [ns], if the kernel reports it.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn checksums(s: &Stream) -> (u64, u64) {
    let mut out = Hash(0xcbf2_9ce4_8422_2325);
    let mut state = Hash(0xcbf2_9ce4_8422_2325);
    let mut est = Estimator::new(&s.config, s.initial).expect("estimator");
    for (k, inp) in s.ticks.iter().enumerate() {
        let e = est.step(k as u64, inp).expect("step");
        out.estimate(&e);
        state.estimate(&e);
        est.state().iter().for_each(|&x| state.f(x));
        est.covariance().iter().for_each(|&x| state.f(x));
    }
    (out.0, state.0)
}

fn time(s: &Stream, reps: usize) {
    let mut best_wall = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    let mut sink = 0.0;
    for _ in 0..reps {
        let mut est = Estimator::new(&s.config, s.initial).expect("estimator");
        let cpu0 = thread_cpu_ns();
        let t0 = Instant::now();
        for (k, inp) in s.ticks.iter().enumerate() {
            let e = est.step(k as u64, inp).expect("step");
            sink += e.eta[0];
        }
        let wall = t0.elapsed().as_secs_f64();
        best_wall = best_wall.min(wall);
        if let (Some(a), Some(b)) = (cpu0, thread_cpu_ns()) {
            best_cpu = best_cpu.min((b - a) as f64 * 1e-9);
        }
    }
    std::hint::black_box(sink);
    let n = s.ticks.len() as f64;
    let (outputs, state) = checksums(s);
    println!(
        "{:<7} {:>9.0} steps/s wall ({:>6.2} µs/step), {:>9.0} steps/s CPU | checksum outputs {outputs:016x} state {state:016x}",
        s.name,
        n / best_wall,
        best_wall / n * 1e6,
        n / best_cpu,
    );
}

fn main() {
    // `cargo bench` passes `--bench`; numbers are ours.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let nums: Vec<u64> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let only: Vec<&str> = args
        .iter()
        .filter(|a| *a == "thesis" || *a == "aided")
        .map(String::as_str)
        .collect();
    let ticks = nums.first().copied().unwrap_or(25_000);
    let reps = nums.get(1).copied().unwrap_or(5) as usize;
    println!("estimator step, {ticks} ticks × {reps} repetitions (best)");
    for s in [
        stream("thesis", thesis_config(), ticks),
        stream("aided", aided_config(), ticks),
    ]
    .into_iter()
    .filter(|s| only.is_empty() || only.contains(&s.name))
    {
        time(&s, reps);
    }
}
