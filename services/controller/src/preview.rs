//! Ice-draft preview from a look-ahead sensor, for the preview MPC (beyond the thesis; section 4.5
//! asks for "more information about the terrain ahead").
//!
//! A look-ahead sample says: the ice draft \[m\] a horizontal distance d \[m\] ahead of the vehicle is
//! t. The samples are stored against the along-track odometer s \[m\] (s = Σ u·cos θ·Δt over the
//! ticks, from the estimate), at s + d. The draft at a distance σ ahead is then the piecewise-linear
//! interpolation through (s, t_now) — the current draft estimate — and the stored samples beyond s,
//! held constant past the farthest sample. Samples behind the vehicle are dropped; a sample whose
//! position is not beyond the last stored one (the vehicle slowed or the distance changed) replaces
//! the stored samples at or beyond it, so the store stays sorted.

use std::collections::VecDeque;

/// Most samples kept (at 25 Hz and 1.3 m/s a 50 m look-ahead needs ~960).
const MAX_SAMPLES: usize = 4096;

/// The preview store.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DraftPreview {
    odometer_m: f64,
    samples: VecDeque<(f64, f64)>,
}

impl DraftPreview {
    /// Advances the odometer by `ds_m` (≥ 0 expected) and drops samples now behind the vehicle.
    pub fn advance(&mut self, ds_m: f64) {
        self.odometer_m += ds_m;
        while let Some(&(s, _)) = self.samples.front() {
            if s <= self.odometer_m {
                self.samples.pop_front();
            } else {
                break;
            }
        }
    }

    /// Stores a look-ahead sample: draft `draft_m` at `distance_m` ahead.
    pub fn push(&mut self, distance_m: f64, draft_m: f64) {
        let s = self.odometer_m + distance_m;
        while let Some(&(last, _)) = self.samples.back() {
            if last >= s {
                self.samples.pop_back();
            } else {
                break;
            }
        }
        if s > self.odometer_m {
            self.samples.push_back((s, draft_m));
        }
        while self.samples.len() > MAX_SAMPLES {
            self.samples.pop_front();
        }
    }

    /// `true` when at least one sample ahead is stored.
    pub fn has_samples(&self) -> bool {
        !self.samples.is_empty()
    }

    /// The previewed draft `ahead_m` ahead, given the current draft `draft_now_m`.
    pub fn draft_at(&self, ahead_m: f64, draft_now_m: f64) -> f64 {
        let target = self.odometer_m + ahead_m.max(0.0);
        let (mut s0, mut t0) = (self.odometer_m, draft_now_m);
        for &(s1, t1) in &self.samples {
            if target <= s1 {
                let w = (target - s0) / (s1 - s0);
                return t0 + w * (t1 - t0);
            }
            s0 = s1;
            t0 = t1;
        }
        t0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interpolation through (0, t_now) and the stored samples; held past the last one.
    #[test]
    fn interpolates_and_holds() {
        let mut p = DraftPreview::default();
        p.push(10.0, 4.0);
        p.advance(5.0); // sample now 5 m ahead
        p.push(10.0, 6.0); // 10 m ahead
        let cases = [
            (0.0, 2.0),
            (2.5, 3.0),
            (5.0, 4.0),
            (7.5, 5.0),
            (10.0, 6.0),
            (30.0, 6.0),
        ];
        for (ahead, expected) in cases {
            assert!((p.draft_at(ahead, 2.0) - expected).abs() < 1e-12, "{ahead}");
        }
        p.advance(6.0); // first sample now behind: dropped
        assert!((p.draft_at(0.0, 5.5) - 5.5).abs() < 1e-12);
        assert!((p.draft_at(4.0, 5.5) - 6.0).abs() < 1e-12);
        assert!((p.draft_at(2.0, 5.0) - 5.5).abs() < 1e-12);
    }

    /// A sample not beyond the stored ones replaces them (the store stays sorted).
    #[test]
    fn out_of_order_sample_replaces() {
        let mut p = DraftPreview::default();
        p.push(10.0, 4.0);
        p.push(5.0, 8.0);
        assert_eq!(p.samples.len(), 1);
        assert!((p.draft_at(5.0, 0.0) - 8.0).abs() < 1e-12);
    }
}
