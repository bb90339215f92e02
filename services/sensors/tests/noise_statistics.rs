//! Noise statistics of every sensor channel over long seeded runs (eqs. 3.1–3.2, Table 3.2).
//!
//! The two parts of eq. 3.2 are separated by configuring one at a time to zero:
//!
//! * Markov only (`white_std = 0`): the error is the sampled Gauss–Markov process, an AR(1)
//!   with stationary std σ_M and lag-1 autocorrelation ρ₁ = e^{−μh}; so σ̂ must match σ_M and
//!   μ̂ = −ln ρ̂₁ / h must match μ_M, both within 5 %.
//! * White only (`markov_std = 0`): σ̂ must match σ_G within 5 % and ρ̂₁ must be ~0.
//!
//! Run lengths. For an AR(1) sampled N times over T = N h seconds with τ = 1/μ, the relative
//! std of μ̂ from ρ̂₁ is ≈ sqrt(2 τ / T) (Var ρ̂₁ ≈ (1 − ρ²)/N, dμ = dρ/(ρ h)) and that of σ̂ is
//! ≈ sqrt(τ / (2 T)). With τ = 10 s and T = 128 000 s: 1.25 % and 0.6 %, so 5 % is a 4σ
//! margin for μ̂ on every channel. For white noise the relative std of σ̂ is 1/sqrt(2N); the
//! slowest channel (USBL, 0.25 Hz) gets N = 3 200 samples in 12 800 s: 1.25 %, again 4σ.
//!
//! Table 3.2 values are used as configured by `SensorsConfig::thesis()`. Where floe's own
//! default has a long correlation time (GPS τ = 100 s) the test sets μ = 0.1 1/s so the run
//! stays short; USBL/look-ahead/UHI-altitude get explicit test values. The same code path
//! serves every channel, so this checks the implementation, not a particular number.

mod common;

use common::{Stats, Truth};
use floe_sensors::{NoiseParams, SensorOutputs, SensorSuite, SensorsConfig};

const SEED: u64 = 20_200_601;

/// (channel name, sample interval h in s, expected params) with a getter pushing its errors.
struct Channel {
    name: &'static str,
    h_s: f64,
    params: NoiseParams,
    stats: Stats,
    get: fn(&SensorOutputs, &mut Vec<f64>),
}

fn channels(c: &SensorsConfig, usbl_white_std: f64) -> Vec<Channel> {
    let mut v = Vec::new();
    let mut add = |name, h_s, params, get| {
        v.push(Channel {
            name,
            h_s,
            params,
            stats: Stats::default(),
            get,
        })
    };
    let imu_h = 1.0 / c.imu.rate_hz;
    add("gyro p", imu_h, c.imu.gyro, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.gyro_radps[0]))
    });
    add("gyro q", imu_h, c.imu.gyro, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.gyro_radps[1]))
    });
    add("gyro r", imu_h, c.imu.gyro, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.gyro_radps[2]))
    });
    add("accel x", imu_h, c.imu.accel, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.accel_mps2[0]))
    });
    add("accel y", imu_h, c.imu.accel, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.accel_mps2[1]))
    });
    add("accel z", imu_h, c.imu.accel, |o, out| {
        out.extend(o.errors.imu.iter().map(|s| s.accel_mps2[2]))
    });
    add(
        "depth",
        1.0 / c.pressure.rate_hz,
        c.pressure.noise,
        |o, out| out.extend(o.errors.depth.as_ref().map(|s| s.depth_m)),
    );
    add(
        "heading",
        1.0 / c.compass.rate_hz,
        c.compass.noise,
        |o, out| out.extend(o.errors.heading.as_ref().map(|s| s.heading_rad)),
    );
    add("dvl u", 1.0 / c.dvl.rate_hz, c.dvl.noise, |o, out| {
        out.extend(o.errors.dvl.as_ref().map(|s| s.v_body_mps[0]))
    });
    add("dvl v", 1.0 / c.dvl.rate_hz, c.dvl.noise, |o, out| {
        out.extend(o.errors.dvl.as_ref().map(|s| s.v_body_mps[1]))
    });
    add("dvl w", 1.0 / c.dvl.rate_hz, c.dvl.noise, |o, out| {
        out.extend(o.errors.dvl.as_ref().map(|s| s.v_body_mps[2]))
    });
    add(
        "uhi altitude",
        1.0 / c.uhi.rate_hz,
        c.uhi.altitude_noise,
        |o, out| out.extend(o.errors.uhi.as_ref().map(|s| s.altitude_m)),
    );
    add("gps n", 1.0 / c.gps.rate_hz, c.gps.noise, |o, out| {
        out.extend(o.errors.gps.as_ref().map(|s| s.position_ne_m[0]))
    });
    add("gps e", 1.0 / c.gps.rate_hz, c.gps.noise, |o, out| {
        out.extend(o.errors.gps.as_ref().map(|s| s.position_ne_m[1]))
    });
    let usbl = NoiseParams {
        white_std: usbl_white_std,
        ..c.usbl.noise
    };
    add("usbl n", 1.0 / c.usbl.rate_hz, usbl, |o, out| {
        out.extend(o.errors.usbl.as_ref().map(|s| s.position_ned_m[0]))
    });
    add("usbl e", 1.0 / c.usbl.rate_hz, usbl, |o, out| {
        out.extend(o.errors.usbl.as_ref().map(|s| s.position_ned_m[1]))
    });
    add("usbl d", 1.0 / c.usbl.rate_hz, usbl, |o, out| {
        out.extend(o.errors.usbl.as_ref().map(|s| s.position_ned_m[2]))
    });
    add(
        "lookahead",
        1.0 / c.lookahead.rate_hz,
        c.lookahead.noise,
        |o, out| out.extend(o.errors.lookahead.as_ref().map(|s| s.draft_m)),
    );
    v
}

/// Every sensor on; the truth is at the surface in open water so the GPS has a fix.
fn all_on() -> (SensorsConfig, Truth) {
    let mut c = SensorsConfig::thesis();
    c.usbl.enabled = true;
    c.usbl.transponder_ned_m = [30.0, 40.0, 0.2]; // slant range 50 m from the truth below
    c.lookahead.enabled = true;
    c.gps.noise.markov_mu_per_s = 0.1;
    c.usbl.noise = NoiseParams::new(0.1, 0.5, 0.1);
    c.lookahead.noise = NoiseParams::new(0.1, 0.1, 0.1);
    c.uhi.altitude_noise = NoiseParams::new(0.05, 0.2, 0.1);
    let mut truth = Truth::still();
    truth.eta = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0];
    truth.ice_draft_m = 0.0;
    (c, truth)
}

fn for_each_noise(c: &mut SensorsConfig, f: impl Fn(&mut NoiseParams)) {
    f(&mut c.imu.gyro);
    f(&mut c.imu.accel);
    f(&mut c.pressure.noise);
    f(&mut c.compass.noise);
    f(&mut c.dvl.noise);
    f(&mut c.uhi.altitude_noise);
    f(&mut c.gps.noise);
    f(&mut c.usbl.noise);
    f(&mut c.lookahead.noise);
}

fn run(c: &SensorsConfig, truth: &Truth, ticks: u64, chans: &mut [Channel]) {
    let mut suite = SensorSuite::new(c, SEED, 0.0).unwrap();
    let mut buf = Vec::new();
    for k in 0..ticks {
        let out = suite.step(k, &truth.inputs(k)).unwrap();
        for ch in chans.iter_mut() {
            buf.clear();
            (ch.get)(&out, &mut buf);
            for x in &buf {
                ch.stats.push(*x);
            }
        }
    }
}

fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want
}

#[test]
fn markov_part_has_configured_stationary_std_and_correlation_time() {
    let (mut c, truth) = all_on();
    for_each_noise(&mut c, |p| p.white_std = 0.0);
    c.usbl.white_std_per_range = 0.0;
    let mut chans = channels(&c, 0.0);
    // 128 000 s at 25 Hz (module doc).
    run(&c, &truth, 3_200_000, &mut chans);
    let mut report = String::new();
    let mut ok = true;
    for ch in &chans {
        let s = ch.stats.std();
        let mu = ch.stats.mu_per_s(ch.h_s);
        let (es, emu) = (
            rel(s, ch.params.markov_std),
            rel(mu, ch.params.markov_mu_per_s),
        );
        report += &format!(
            "{:>12}: n={:>8} std={:.5} (want {:.5}, {:+.2}%) mu={:.5} (want {:.5}, {:+.2}%) mean={:+.5}\n",
            ch.name,
            ch.stats.n(),
            s,
            ch.params.markov_std,
            100.0 * es,
            mu,
            ch.params.markov_mu_per_s,
            100.0 * emu,
            ch.stats.mean()
        );
        ok &= es < 0.05 && emu < 0.05;
    }
    eprintln!("{report}");
    assert!(ok, "Markov statistics off by more than 5 %:\n{report}");
}

#[test]
fn white_part_has_configured_std_and_no_correlation() {
    let (mut c, truth) = all_on();
    for_each_noise(&mut c, |p| p.markov_std = 0.0);
    // USBL white std at the 50 m slant range: σ = σ0 + k·range = 0.1 + 0.01 · 50 = 0.6 m.
    let usbl_std = c.usbl.noise.white_std + c.usbl.white_std_per_range * 50.0;
    assert!((usbl_std - 0.6).abs() < 1e-12);
    let mut chans = channels(&c, usbl_std);
    run(&c, &truth, 320_000, &mut chans);
    let mut report = String::new();
    let mut ok = true;
    for ch in &chans {
        let s = ch.stats.std();
        let r1 = ch.stats.lag1();
        let es = rel(s, ch.params.white_std);
        // |ρ̂₁| of white noise has std 1/sqrt(N): allow 4 of them.
        let r1_tol = 4.0 / (ch.stats.n() as f64).sqrt();
        report += &format!(
            "{:>12}: n={:>8} std={:.5} (want {:.5}, {:+.2}%) lag1={:+.4} (tol {:.4})\n",
            ch.name,
            ch.stats.n(),
            s,
            ch.params.white_std,
            100.0 * es,
            r1,
            r1_tol
        );
        ok &= es < 0.05 && r1.abs() < r1_tol;
    }
    eprintln!("{report}");
    assert!(ok, "white-noise statistics off:\n{report}");
}
