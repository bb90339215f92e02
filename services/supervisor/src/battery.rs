//! Battery model: energy balance, state of charge and the reserve needed to go home.
//!
//! Inputs per tick k: the propulsion energy drawn by the plant during the tick, E_prop,k (J, ≥ 0),
//! and the tick Δt (s). Parameters ([`crate::BatteryConfig`]): usable capacity C (Wh), initial
//! state of charge s₀, hotel load P_hotel (W), reserve fraction f_res, return-energy factor k_ret,
//! return speed v_ret (m/s).
//!
//! # Energy balance
//!
//! With C_J = 3600·C the capacity in joules, the energy left after tick k is
//!
//! ```text
//! E_k = s₀·C_J − Σ_{j=0..k} (E_prop,j + P_hotel·Δt)
//! ```
//!
//! (the pack is the only source; every joule drawn by the motor or by the hotel load leaves it, no
//! regeneration), and the state of charge is SoC_k = E_k / C_J. The energy used so far is
//! s₀·C_J − E_k, in Wh divided by 3600.
//!
//! # Reserve needed to go home
//!
//! Under ice the vehicle cannot surface, so the charge must always cover the way back to the launch
//! point. With L the length of the route home (m, [`crate::mission`]) and P̄_prop = Σ E_prop / (n·Δt)
//! the mean propulsion power over the n ticks so far, the reserve is
//!
//! ```text
//! E_req = f_res·C_J + k_ret · (L / v_ret) · (P_hotel + P̄_prop)
//! ```
//!
//! a fixed reserve percentage (the cold-water margin of thesis 2.1.3) plus the energy to travel L
//! at v_ret with a safety factor. k_ret = 0 leaves the simple reserve percentage. A low-battery
//! abort is raised at the first tick with E_k < E_req.

use serde::{Deserialize, Serialize};

use crate::config::BatteryConfig;

/// Joules per watt-hour.
pub const J_PER_WH: f64 = 3600.0;

/// A snapshot of the battery, for outputs and the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BatteryState {
    /// Energy left, Wh.
    pub remaining_wh: f64,
    /// State of charge, E / C in [0, 1] (0 when depleted).
    pub state_of_charge: f64,
    /// Propulsion energy used so far, Wh.
    pub propulsion_used_wh: f64,
    /// Hotel energy used so far, Wh.
    pub hotel_used_wh: f64,
}

/// The battery.
#[derive(Debug, Clone)]
pub(crate) struct Battery {
    cfg: BatteryConfig,
    capacity_j: f64,
    remaining_j: f64,
    propulsion_j: f64,
    hotel_j: f64,
    ticks: u64,
    dt_s: f64,
    warnings_left: Vec<f64>,
}

impl Battery {
    pub fn new(cfg: &BatteryConfig, dt_s: f64) -> Self {
        let capacity_j = cfg.capacity_wh * J_PER_WH;
        let mut warnings_left = cfg.warning_state_of_charge.clone();
        // Highest level first, so crossings are reported in the order they happen.
        warnings_left.sort_by(|a, b| b.total_cmp(a));
        warnings_left.dedup();
        let soc0 = cfg.initial_state_of_charge;
        // Levels already below the initial charge are never crossed.
        warnings_left.retain(|w| *w < soc0);
        Self {
            cfg: cfg.clone(),
            capacity_j,
            remaining_j: soc0 * capacity_j,
            propulsion_j: 0.0,
            hotel_j: 0.0,
            ticks: 0,
            dt_s,
            warnings_left,
        }
    }

    /// Draw one tick's energy; return the warning levels crossed this tick (highest first).
    pub fn draw(&mut self, propulsion_j: f64) -> Vec<f64> {
        let hotel_j = self.cfg.hotel_load_w * self.dt_s;
        self.remaining_j -= propulsion_j + hotel_j;
        self.propulsion_j += propulsion_j;
        self.hotel_j += hotel_j;
        self.ticks += 1;
        let soc = self.state_of_charge();
        let mut crossed = Vec::new();
        while let Some(&w) = self.warnings_left.first() {
            if soc < w {
                crossed.push(w);
                self.warnings_left.remove(0);
            } else {
                break;
            }
        }
        crossed
    }

    pub fn remaining_j(&self) -> f64 {
        self.remaining_j
    }

    pub fn depleted(&self) -> bool {
        self.remaining_j <= 0.0
    }

    pub fn state_of_charge(&self) -> f64 {
        (self.remaining_j / self.capacity_j).max(0.0)
    }

    /// Mean propulsion power over the ticks drawn so far, W (0 before the first tick).
    pub fn mean_propulsion_w(&self) -> f64 {
        if self.ticks == 0 {
            0.0
        } else {
            self.propulsion_j / (self.ticks as f64 * self.dt_s)
        }
    }

    /// E_req for a route home of `route_length_m` (see the module doc), J.
    pub fn required_j(&self, route_length_m: f64) -> f64 {
        let c = &self.cfg;
        let travel_s = route_length_m / c.return_speed_mps;
        c.reserve_fraction * self.capacity_j
            + c.return_energy_factor * travel_s * (c.hotel_load_w + self.mean_propulsion_w())
    }

    pub fn snapshot(&self) -> BatteryState {
        BatteryState {
            remaining_wh: self.remaining_j.max(0.0) / J_PER_WH,
            state_of_charge: self.state_of_charge(),
            propulsion_used_wh: self.propulsion_j / J_PER_WH,
            hotel_used_wh: self.hotel_j / J_PER_WH,
        }
    }
}
