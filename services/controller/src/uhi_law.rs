//! The UHI altitude law, section 3.3, eq. 3.10, Tables 4.1/4.2, and the low-radiance log.
//!
//! Inputs: the UHI radiance L [W m⁻² sr⁻¹ nm⁻¹], the estimated altitude â \[m\] (from the UHI), the
//! pitch θ \[rad\] (for the optional pitch margin). Output: the desired altitude a_d \[m\] and the mode.
//!
//! ```text
//! a_d,raw = â + |L − L_min|·r    if L > L_min      (retreat: data good enough, back off)
//!         = â − |L − L_min|·r    if L ≤ L_min      (approach: too dark, go closer)
//! a_min,eff = a_des^min + k_θ·max(0, θ)              (section 4.5; k_θ = 0 is the thesis)
//! a_d     = max(a_d,raw, a_min,eff)                  (the saturation block of section 3.3)
//! ```
//!
//! Mode: `Approach`/`Retreat` by the branch taken, `HeldAtMinimum` when the saturation acted.
//! A *conflict* (section 3.3.4) is flagged when the radiance is at or below L_min but the law is
//! held at the minimum: the data-utility and the safety threshold cannot both be met.
//!
//! Low-radiance intervals: maximal runs of UHI samples with L < L_min, reported when they close
//! (the first sample with L ≥ L_min), so the mission log can say where and when the data were
//! unusable (section 3.3: "a log is kept for the user").

use serde::{Deserialize, Serialize};

use crate::config::UhiLawConfig;

/// The mode of the UHI law at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UhiMode {
    /// L ≤ L_min: go closer to the ice.
    Approach,
    /// L > L_min: back away from the ice.
    Retreat,
    /// The desired altitude was raised to the (effective) minimum.
    HeldAtMinimum,
}

/// One evaluation of eq. 3.10.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UhiLawOutput {
    /// Desired altitude a_d after the saturation \[m\].
    pub desired_altitude_m: f64,
    /// Desired altitude before the saturation \[m\].
    pub unsaturated_altitude_m: f64,
    /// The effective minimum a_min,eff \[m\].
    pub min_altitude_m: f64,
    /// The mode.
    pub mode: UhiMode,
    /// L ≤ L_min but held at the minimum: L_min and a_des^min conflict.
    pub conflict: bool,
}

/// Eq. 3.10 with the saturation at a_des^min (plus the optional pitch margin).
pub fn desired_altitude(
    cfg: &UhiLawConfig,
    radiance: f64,
    altitude_m: f64,
    pitch_rad: f64,
) -> UhiLawOutput {
    let delta = (radiance - cfg.radiance_threshold).abs() * cfg.reaction_coefficient;
    let retreat = radiance > cfg.radiance_threshold;
    let raw = if retreat {
        altitude_m + delta
    } else {
        altitude_m - delta
    };
    let min = min_altitude(cfg, pitch_rad);
    let held = raw < min;
    UhiLawOutput {
        desired_altitude_m: if held { min } else { raw },
        unsaturated_altitude_m: raw,
        min_altitude_m: min,
        mode: if held {
            UhiMode::HeldAtMinimum
        } else if retreat {
            UhiMode::Retreat
        } else {
            UhiMode::Approach
        },
        conflict: held && !retreat,
    }
}

/// a_min,eff = a_des^min + k_θ·max(0, θ) \[m\].
pub fn min_altitude(cfg: &UhiLawConfig, pitch_rad: f64) -> f64 {
    cfg.min_desired_altitude_m + cfg.pitch_margin_m_per_rad * pitch_rad.max(0.0)
}

/// A closed interval of low radiance (L < L_min).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowRadianceInterval {
    /// Tick of the first sample with L < L_min.
    pub start_tick: u64,
    /// Tick of the first sample back at L ≥ L_min (the interval is [start, end)).
    pub end_tick: u64,
    /// Simulation time of `start_tick` \[s\].
    pub start_t_s: f64,
    /// Simulation time of `end_tick` \[s\].
    pub end_t_s: f64,
    /// Estimated [N, E] at the start \[m\].
    pub start_ne_m: [f64; 2],
    /// Estimated [N, E] at the end \[m\].
    pub end_ne_m: [f64; 2],
    /// Lowest radiance in the interval [W m⁻² sr⁻¹ nm⁻¹].
    pub min_radiance: f64,
    /// Number of UHI samples in the interval.
    pub samples: u64,
}

/// Tracks the open low-radiance interval.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LowRadianceTracker {
    open: Option<LowRadianceInterval>,
}

impl LowRadianceTracker {
    /// Feeds one UHI sample; returns the interval it closes, if any. `dt_s` converts ticks to time.
    pub fn update(
        &mut self,
        tick: u64,
        dt_s: f64,
        radiance: f64,
        threshold: f64,
        pos_ne_m: [f64; 2],
    ) -> Option<LowRadianceInterval> {
        if radiance < threshold {
            match &mut self.open {
                Some(iv) => {
                    iv.min_radiance = iv.min_radiance.min(radiance);
                    iv.samples += 1;
                }
                None => {
                    self.open = Some(LowRadianceInterval {
                        start_tick: tick,
                        end_tick: tick,
                        start_t_s: tick as f64 * dt_s,
                        end_t_s: tick as f64 * dt_s,
                        start_ne_m: pos_ne_m,
                        end_ne_m: pos_ne_m,
                        min_radiance: radiance,
                        samples: 1,
                    })
                }
            }
            None
        } else {
            self.open.take().map(|mut iv| {
                iv.end_tick = tick;
                iv.end_t_s = tick as f64 * dt_s;
                iv.end_ne_m = pos_ne_m;
                iv
            })
        }
    }

    /// The interval still open (its end fields hold the start values), e.g. to flush at the end
    /// of a run.
    pub fn open_interval(&self) -> Option<&LowRadianceInterval> {
        self.open.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table of (L, â) against eq. 3.10 evaluated by hand, for the three thesis parameter sets;
    /// a_d never falls below a_des^min. Tolerance 1e-12 m: a few ulps of the arithmetic.
    #[test]
    fn eq_3_10_table() {
        use UhiMode::*;
        let g = UhiLawConfig::general(); // L_min 35, r 1/35, a_min 4
        let c = UhiLawConfig::conservative(); // 25, 1/70, 5
        let r = UhiLawConfig::risk_willing(); // 50, 1/17.5, 3
        let cases: &[(&UhiLawConfig, f64, f64, f64, UhiMode, bool)] = &[
            // (cfg, L, â, expected a_d, mode, conflict)
            (&g, 70.0, 6.0, 6.0 + 35.0 / 35.0, Retreat, false),
            (&g, 35.0, 6.0, 6.0, Approach, false), // L = L_min: approach branch, Δa = 0
            (&g, 0.0, 6.0, 5.0, Approach, false),  // "if the radiance is zero ... 1 m shorter"
            (&g, 0.0, 4.5, 4.0, HeldAtMinimum, true),
            (&g, 40.0, 2.0, 4.0, HeldAtMinimum, false), // retreating but still below the minimum
            (&c, 95.0, 8.0, 9.0, Retreat, false),
            (&c, 11.0, 5.1, 5.0, HeldAtMinimum, true),
            (&c, 11.0, 6.0, 5.8, Approach, false),
            (&r, 15.0, 6.0, 4.0, Approach, false),
            (&r, 15.0, 4.0, 3.0, HeldAtMinimum, true),
            (&r, 67.5, 3.5, 4.5, Retreat, false),
        ];
        for &(cfg, l, a, expected, mode, conflict) in cases {
            let out = desired_altitude(cfg, l, a, 0.0);
            assert!(
                (out.desired_altitude_m - expected).abs() < 1e-12,
                "L={l} a={a}: {out:?}, expected {expected}"
            );
            assert_eq!(out.mode, mode, "L={l} a={a}");
            assert_eq!(out.conflict, conflict, "L={l} a={a}");
            assert!(out.desired_altitude_m >= cfg.min_desired_altitude_m);
        }
    }

    /// Over a grid of L and â the output is eq. 3.10 saturated at a_des^min, never below it.
    #[test]
    fn never_below_minimum() {
        let g = UhiLawConfig::general();
        for i in 0..=40 {
            for j in 0..=40 {
                let l = i as f64 * 5.0;
                let a = j as f64 * 0.5;
                let out = desired_altitude(&g, l, a, 0.0);
                let raw = if l > 35.0 {
                    a + (l - 35.0) / 35.0
                } else {
                    a - (35.0 - l) / 35.0
                };
                assert!(out.desired_altitude_m >= 4.0);
                assert!((out.desired_altitude_m - raw.max(4.0)).abs() < 1e-12);
            }
        }
    }

    /// The pitch margin raises the minimum only for nose-up pitch: a_min,eff = 4 + 10·0.1 = 5 m at
    /// θ = 0.1 rad, 4 m at θ = −0.1 rad.
    #[test]
    fn pitch_margin() {
        let mut g = UhiLawConfig::general();
        g.pitch_margin_m_per_rad = 10.0;
        assert!((min_altitude(&g, 0.1) - 5.0).abs() < 1e-12);
        assert_eq!(min_altitude(&g, -0.1), 4.0);
        let out = desired_altitude(&g, 0.0, 5.5, 0.1);
        assert_eq!(out.mode, UhiMode::HeldAtMinimum);
        assert!((out.desired_altitude_m - 5.0).abs() < 1e-12);
    }

    /// Intervals open at the first L < L_min, track the minimum, and close at the first L ≥ L_min.
    #[test]
    fn low_radiance_interval() {
        let mut t = LowRadianceTracker::default();
        let series = [40.0, 30.0, 20.0, 25.0, 35.0, 50.0, 10.0];
        let mut closed = Vec::new();
        for (k, l) in series.iter().enumerate() {
            if let Some(iv) = t.update(k as u64, 0.04, *l, 35.0, [k as f64, 0.0]) {
                closed.push(iv);
            }
        }
        assert_eq!(closed.len(), 1);
        let iv = &closed[0];
        assert_eq!((iv.start_tick, iv.end_tick, iv.samples), (1, 4, 3));
        assert_eq!(iv.min_radiance, 20.0);
        assert!((iv.end_t_s - 0.16).abs() < 1e-15);
        assert_eq!(iv.start_ne_m, [1.0, 0.0]);
        assert_eq!(t.open_interval().map(|i| i.start_tick), Some(6));
    }
}
