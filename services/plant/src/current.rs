//! Ocean current in NED: constant, or mean + first-order Gauss–Markov deviation per
//! component (thesis eq. 3.1 form), discretised exactly once per tick and held constant
//! within the tick (zero-order hold).
//!
//! Output: v_c^n [m/s] (north, east, down). The relative velocity ν_r = ν − [R(Θ)ᵀ v_c^n, 0]
//! enters eq. 2.32 (see [`crate::vehicle`]).

use crate::config::CurrentConfig;
use crate::rng::PlantRng;

/// The ocean-current process of one plant.
#[derive(Debug, Clone)]
pub struct OceanCurrent {
    mean: [f64; 3],
    deviation: [f64; 3],
    /// e^{−Δt/T} per tick (1 for a constant current).
    phi: f64,
    /// σ √(1 − φ²) per component.
    drive: [f64; 3],
    rng: Option<PlantRng>,
}

impl OceanCurrent {
    /// Build from the config; `seed` seeds the Gauss–Markov draws, `dt_s` is the tick.
    pub fn new(cfg: &CurrentConfig, seed: u64, dt_s: f64) -> Self {
        match cfg {
            CurrentConfig::Constant { v_ned_mps } => Self {
                mean: *v_ned_mps,
                deviation: [0.0; 3],
                phi: 1.0,
                drive: [0.0; 3],
                rng: None,
            },
            CurrentConfig::GaussMarkov {
                mean_ned_mps,
                sigma_mps,
                time_constant_s,
            } => {
                let phi = (-dt_s / time_constant_s).exp();
                let g = (1.0 - phi * phi).sqrt();
                Self {
                    mean: *mean_ned_mps,
                    deviation: [0.0; 3],
                    phi,
                    drive: [sigma_mps[0] * g, sigma_mps[1] * g, sigma_mps[2] * g],
                    rng: Some(PlantRng::new(seed)),
                }
            }
        }
    }

    /// Current velocity in NED [m/s] for the present tick.
    pub fn velocity_ned(&self) -> [f64; 3] {
        [
            self.mean[0] + self.deviation[0],
            self.mean[1] + self.deviation[1],
            self.mean[2] + self.deviation[2],
        ]
    }

    /// Whether the current is constant (then [`OceanCurrent::advance`] changes nothing).
    pub fn is_constant(&self) -> bool {
        self.rng.is_none()
    }

    /// Advance one tick: x ← φ x + σ√(1−φ²) w for each component (three normal draws, N, E, D).
    pub fn advance(&mut self) {
        if let Some(rng) = self.rng.as_mut() {
            for i in 0..3 {
                let w = rng.standard_normal();
                self.deviation[i] = self.phi * self.deviation[i] + self.drive[i] * w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact discretisation keeps the stationary variance σ²: started at x₀ = 0 the
    /// variance after k steps is σ²(1 − φ^{2k}); after 100 correlation times it is σ².
    /// 400 independent processes × late samples: the sample std of the north component is within
    /// 10 % of σ (standard error of a std estimate from ~4000 weakly correlated samples ≈ 3-5 %).
    #[test]
    fn gauss_markov_stationary_std() {
        let cfg = CurrentConfig::GaussMarkov {
            mean_ned_mps: [0.1, 0.0, 0.0],
            sigma_mps: [0.05, 0.05, 0.0],
            time_constant_s: 2.0,
        };
        let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
        for seed in 0..400 {
            let mut c = OceanCurrent::new(&cfg, seed, 0.04);
            for k in 0..6000 {
                c.advance();
                if k >= 5000 && k % 100 == 0 {
                    let x = c.velocity_ned()[0] - 0.1;
                    s += x;
                    s2 += x * x;
                    n += 1.0;
                }
            }
            assert_eq!(c.velocity_ned()[2], 0.0);
        }
        let std = (s2 / n - (s / n).powi(2)).sqrt();
        assert!((std / 0.05 - 1.0).abs() < 0.1, "std {std}");
    }
}
