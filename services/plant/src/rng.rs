//! Deterministic randomness for the plant.
//!
//! Every random draw in this crate comes from a [`ChaCha8Rng`] held in the state of the
//! component that uses it (the ocean-current Gauss–Markov process, the ice generator),
//! seeded from a `u64`. Seeds for sub-components are derived from a scenario seed and a
//! name with [`derive_seed`] (SplitMix64 over the name's bytes), never with std's
//! `DefaultHasher` (whose output may change between Rust releases).
//!
//! The few distributions needed are written out here so that their exact arithmetic is
//! part of this crate (and of its determinism contract), not of a dependency's version:
//! uniform on [0, 1) from the top 53 bits of a `u64`, the standard normal by Box–Muller
//! (cosine branch only), the exponential by inversion and the log-normal as `exp(normal)`.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One SplitMix64 output step (Steele, Lea & Flood 2014; the constants of `java.util.SplittableRandom`).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed for a named sub-component: `h = splitmix64(seed)`, then for every byte `b` of `name`
/// `h = splitmix64(h ^ b)`. Fixed and documented so any language can reproduce it.
pub fn derive_seed(scenario_seed: u64, name: &str) -> u64 {
    name.bytes().fold(splitmix64(scenario_seed), |h, b| {
        splitmix64(h ^ u64::from(b))
    })
}

/// A seeded ChaCha8 stream with the distributions the plant uses.
#[derive(Debug, Clone)]
pub struct PlantRng(ChaCha8Rng);

impl PlantRng {
    /// A stream seeded with `ChaCha8Rng::seed_from_u64(seed)`.
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform on [0, 1): the top 53 bits of one `u64`, times 2^-53.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Uniform on [a, b).
    pub fn uniform_in(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Standard normal by Box–Muller: `sqrt(-2 ln(1 - u1)) cos(2π u2)` (two uniforms per draw).
    pub fn standard_normal(&mut self) -> f64 {
        let u1 = self.uniform();
        let u2 = self.uniform();
        (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Exponential with mean `scale` by inversion: `-scale ln(1 - u)`.
    pub fn exponential(&mut self, scale: f64) -> f64 {
        -scale * (1.0 - self.uniform()).ln()
    }

    /// Log-normal: `exp(mu + sigma N(0,1))`, i.e. `ln X ~ N(mu, sigma²)`.
    pub fn log_normal(&mut self, mu: f64, sigma: f64) -> f64 {
        (mu + sigma * self.standard_normal()).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 reference value: the first output of the generator seeded with 0 is
    /// `splitmix64(0) = 0xE220A8397B1DCDAF` (published test vector).
    #[test]
    fn splitmix64_matches_reference_vector() {
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn derived_seeds_differ_by_name_and_are_stable() {
        let a = derive_seed(7, "plant/current");
        let b = derive_seed(7, "ice/generator");
        assert_ne!(a, b);
        assert_eq!(a, derive_seed(7, "plant/current"));
        assert_ne!(a, derive_seed(8, "plant/current"));
    }

    /// Moments of the samplers over 200 000 draws: standard error of a mean is σ/√n ≈ 0.0022σ,
    /// so 0.01 (≈ 4.5 standard errors) is a safe bound.
    #[test]
    fn sampler_moments() {
        let mut rng = PlantRng::new(42);
        let n = 200_000;
        let (mut s, mut s2, mut e) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let x = rng.standard_normal();
            s += x;
            s2 += x * x;
            e += rng.exponential(2.0);
        }
        let n = n as f64;
        assert!((s / n).abs() < 0.01);
        assert!((s2 / n - 1.0).abs() < 0.01);
        assert!((e / n / 2.0 - 1.0).abs() < 0.01);
    }
}
