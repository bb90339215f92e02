//! Seed derivation and the normal-variate stream every noise process draws from.
//!
//! Every random number of the sensor suite comes from a [`NormalStream`]: a
//! `rand_chacha::ChaCha8Rng` seeded with [`derive_seed`]`(scenario_seed, name)`, where `name`
//! names one noise process of one axis of one sensor (for example `"dvl/u/markov"` or
//! `"imu/gyro/q/white"`). Because each process owns its stream, enabling, disabling or
//! re-parameterising one sensor (or one component of one sensor) never changes the numbers
//! another one draws.
//!
//! # The seed derivation (fixed; changing it changes every run's noise)
//!
//! ```text
//! mix(x)  = SplitMix64 finaliser of (x + 0x9E37_79B9_7F4A_7C15):
//!           z = x + 0x9E3779B97F4A7C15
//!           z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9
//!           z = (z ^ (z >> 27)) * 0x94D049BB133111EB
//!           z ^ (z >> 31)                                  (wrapping u64 arithmetic)
//! h0      = mix(scenario_seed)
//! h_{i+1} = mix(h_i ^ byte_i)         for every UTF-8 byte of `name`, in order
//! seed    = mix(h_n ^ n)              n = number of bytes (so "a" and "a\0" differ)
//! ```
//!
//! The stream is `ChaCha8Rng::seed_from_u64(seed)` (rand_core's documented PCG32 expansion of
//! the u64 into the 32-byte key) and the normal variates are `rand_distr::StandardNormal`
//! (ziggurat); both are pinned by `Cargo.lock`.

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The SplitMix64 finaliser applied to `x + golden gamma` (Steele, Lea & Flood 2014).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of the noise process `name` in the scenario `scenario_seed` (see the module doc).
pub fn derive_seed(scenario_seed: u64, name: &str) -> u64 {
    let mut h = splitmix64(scenario_seed);
    for b in name.bytes() {
        h = splitmix64(h ^ u64::from(b));
    }
    splitmix64(h ^ name.len() as u64)
}

/// A stream of independent standard normal variates N(0, 1) for one noise process.
#[derive(Debug, Clone)]
pub struct NormalStream {
    rng: ChaCha8Rng,
}

impl NormalStream {
    /// The stream of process `name` in scenario `scenario_seed`.
    pub fn new(scenario_seed: u64, name: &str) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(derive_seed(scenario_seed, name)),
        }
    }

    /// The next N(0, 1) variate.
    pub fn next_std_normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 reference outputs: the first outputs of the SplitMix64 generator seeded with
    /// 0 are 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4 (Vigna's splitmix64.c); the generator's
    /// k-th output is `mix(k * gamma)` in our notation, i.e. `splitmix64((k-1) * gamma)`.
    #[test]
    fn splitmix64_matches_reference_sequence() {
        let gamma = 0x9E37_79B9_7F4A_7C15u64;
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(gamma), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn derived_seeds_differ_by_name_and_seed() {
        let a = derive_seed(1, "dvl/u/markov");
        assert_ne!(a, derive_seed(1, "dvl/v/markov"));
        assert_ne!(a, derive_seed(2, "dvl/u/markov"));
        assert_ne!(derive_seed(1, "a"), derive_seed(1, "a\0"));
        assert_eq!(a, derive_seed(1, "dvl/u/markov"));
    }
}
