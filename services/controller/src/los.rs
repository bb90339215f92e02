//! Line-of-sight guidance along straight segments, section 2.6.5 (eq. 2.45–2.47), Table C.2.
//!
//! Inputs: the ESTIMATED horizontal position [N, E] (m) and body velocity [u, v, w] (m/s).
//! Outputs: desired course χ_d and heading ψ_d (rad), cross-track error e (m, positive when the
//! vehicle is to starboard of the path direction), the look-ahead point, the active waypoint.
//!
//! ```text
//! χ_p = atan2(E_k − E_{k−1}, N_k − N_{k−1})                  path direction
//! e   = −(N − N_{k−1})·sin χ_p + (E − E_{k−1})·cos χ_p       cross-track error
//! χ_d = χ_p + atan(−e/Δ)                                    eq. 2.45, 2.46
//! β   = asin(v/U),  U = |[u, v, w]|                          crab angle
//! ψ_d = χ_d − β                                              eq. 2.47
//! ```
//!
//! Optionally β is low-pass filtered (first order, [`crate::config::LosConfig::crab_filter_s`]).
//!
//! The first segment runs from the start position to waypoint 0. A waypoint counts as reached
//! when the estimated position is within R_acc of it (so a drifting estimate can "reach" a
//! waypoint the true vehicle missed, as in the thesis); the next segment then starts at that
//! waypoint. After the last waypoint the last segment is followed on, extended (`complete`).
//! Reference: Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2011), ch. 10.

use serde::{Deserialize, Serialize};

use crate::wrap_pi;

/// One LOS evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LosOutput {
    /// Desired course χ_d \[rad\], wrapped to (−π, π].
    pub course_rad: f64,
    /// Desired heading ψ_d = χ_d − β \[rad\], wrapped to (−π, π].
    pub heading_rad: f64,
    /// Crab angle β used \[rad\] (0 when compensation is off or U is small).
    pub crab_rad: f64,
    /// Cross-track error e \[m\].
    pub cross_track_m: f64,
    /// Point on the path Δ ahead of the vehicle's projection [N, E] m.
    pub look_ahead_ne_m: [f64; 2],
    /// Index (0-based, into the active route) of the waypoint being steered to; equals the
    /// route length once the route is complete.
    pub active_index: usize,
    /// Waypoints reached during this evaluation (0-based indices, in order).
    pub reached: Vec<usize>,
    /// `true` once the last waypoint has been reached.
    pub complete: bool,
}

/// LOS guidance over one route.
#[derive(Debug, Clone, PartialEq)]
pub struct Los {
    look_ahead_m: f64,
    acceptance_radius_m: f64,
    crab_compensation: bool,
    crab_min_speed_mps: f64,
    /// Low-pass gain per step on β (1 = unfiltered).
    crab_alpha: f64,
    crab_filtered: Option<f64>,
    route: Vec<[f64; 2]>,
    /// Start of the active segment.
    from: [f64; 2],
    /// Index of the waypoint being steered to.
    active: usize,
}

impl Los {
    /// A new LOS for `route`, starting at `start_ne_m`. `crab_alpha` ∈ (0, 1] is the per-step
    /// gain of the first-order low-pass on β, β_f ← β_f + α(β − β_f), started at the first β
    /// (1 = eq. 2.47 unfiltered).
    pub fn new(
        look_ahead_m: f64,
        acceptance_radius_m: f64,
        crab_compensation: bool,
        crab_min_speed_mps: f64,
        crab_alpha: f64,
        route: Vec<[f64; 2]>,
        start_ne_m: [f64; 2],
    ) -> Self {
        Self {
            look_ahead_m,
            acceptance_radius_m,
            crab_compensation,
            crab_min_speed_mps,
            crab_alpha,
            crab_filtered: None,
            route,
            from: start_ne_m,
            active: 0,
        }
    }

    /// The route followed.
    pub fn route(&self) -> &[[f64; 2]] {
        &self.route
    }

    /// Active segment (from, to); after completion the last segment.
    fn segment(&self) -> ([f64; 2], [f64; 2]) {
        let n = self.route.len();
        if self.active < n {
            (self.from, self.route[self.active])
        } else if n >= 2 {
            (self.route[n - 2], self.route[n - 1])
        } else {
            (self.from, self.route[n - 1])
        }
    }

    /// Evaluates the guidance law at the estimated position `pos_ne_m` with body velocity
    /// `v_body_mps` = [u, v, w].
    pub fn step(&mut self, pos_ne_m: [f64; 2], v_body_mps: [f64; 3]) -> LosOutput {
        let mut reached = Vec::new();
        while self.active < self.route.len() {
            let wp = self.route[self.active];
            let d = (pos_ne_m[0] - wp[0]).hypot(pos_ne_m[1] - wp[1]);
            if d <= self.acceptance_radius_m {
                reached.push(self.active);
                self.from = wp;
                self.active += 1;
            } else {
                break;
            }
        }
        let complete = self.active >= self.route.len();
        let (a, b) = self.segment();
        let (dn, de) = (b[0] - a[0], b[1] - a[1]);
        let (chi_p, e, proj) = if dn.hypot(de) > 1e-6 {
            let chi_p = de.atan2(dn);
            let (s, c) = chi_p.sin_cos();
            let rn = pos_ne_m[0] - a[0];
            let re = pos_ne_m[1] - a[1];
            let e = -rn * s + re * c;
            let along = rn * c + re * s;
            (chi_p, e, [a[0] + along * c, a[1] + along * s])
        } else {
            // Degenerate segment: steer straight at its end point.
            let chi = (b[1] - pos_ne_m[1]).atan2(b[0] - pos_ne_m[0]);
            (chi, 0.0, pos_ne_m)
        };
        let course = wrap_pi(chi_p + (-e / self.look_ahead_m).atan());
        let u_total = (v_body_mps[0] * v_body_mps[0]
            + v_body_mps[1] * v_body_mps[1]
            + v_body_mps[2] * v_body_mps[2])
            .sqrt();
        let crab_raw = if self.crab_compensation && u_total >= self.crab_min_speed_mps {
            (v_body_mps[1] / u_total).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let crab = match &mut self.crab_filtered {
            Some(f) => {
                *f += self.crab_alpha * (crab_raw - *f);
                *f
            }
            None => *self.crab_filtered.insert(crab_raw),
        };
        let (s, c) = chi_p.sin_cos();
        LosOutput {
            course_rad: course,
            heading_rad: wrap_pi(course - crab),
            crab_rad: crab,
            cross_track_m: e,
            look_ahead_ne_m: [
                proj[0] + self.look_ahead_m * c,
                proj[1] + self.look_ahead_m * s,
            ],
            active_index: self.active,
            reached,
            complete,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn los(route: Vec<[f64; 2]>, start: [f64; 2], crab: bool) -> Los {
        Los::new(20.0, 10.0, crab, 0.1, 1.0, route, start)
    }

    /// Sign convention: a vehicle east (starboard) of a northbound path has e > 0 and is steered
    /// west (χ_d < 0); on the path χ_d = χ_p.
    #[test]
    fn cross_track_sign_and_course() {
        let cases = [
            // (pos, expected e, expected course)
            ([50.0, 5.0], 5.0, (-5.0f64 / 20.0).atan()),
            ([50.0, -5.0], -5.0, (5.0f64 / 20.0).atan()),
            ([50.0, 0.0], 0.0, 0.0),
        ];
        for (pos, e, chi) in cases {
            let mut l = los(vec![[100.0, 0.0]], [0.0, 0.0], true);
            let out = l.step(pos, [1.3, 0.0, 0.0]);
            assert!((out.cross_track_m - e).abs() < 1e-12, "{pos:?}: {out:?}");
            assert!((out.course_rad - chi).abs() < 1e-12, "{pos:?}: {out:?}");
            assert_eq!(out.heading_rad, out.course_rad);
        }
    }

    /// Simple kinematics (speed U along heading ψ = ψ_d, perfect heading): the cross-track error
    /// of an eastbound segment decays monotonically from 15 m towards 0. In continuous time
    /// ė = U sin(atan(−e/Δ)) = −U e/√(Δ²+e²), so |e| decreases strictly and is below 1 cm after
    /// ~4 Δ/U·ln(1500) s; we run 200 s at 1.3 m/s (Δ/U ≈ 15 s).
    #[test]
    fn cross_track_error_decays() {
        let mut l = los(vec![[0.0, 1000.0]], [0.0, 0.0], true);
        let (mut n, mut e) = (-15.0, 0.0); // 15 m north = port of an eastbound path: e = -15
        let dt = 0.04;
        let mut prev = f64::INFINITY;
        for _ in 0..5000 {
            let out = l.step([n, e], [1.3, 0.0, 0.0]);
            assert!(out.cross_track_m.abs() <= prev + 1e-12);
            prev = out.cross_track_m.abs();
            n += 1.3 * out.heading_rad.cos() * dt;
            e += 1.3 * out.heading_rad.sin() * dt;
        }
        assert!(prev < 0.01, "final |e| = {prev}");
    }

    /// Waypoints switch exactly when the estimated position enters R_acc; the next segment starts
    /// at the waypoint; the reached index is reported once.
    #[test]
    fn waypoint_switching_at_acceptance_radius() {
        let route = vec![[100.0, 0.0], [100.0, 100.0]];
        let mut l = los(route, [0.0, 0.0], true);
        let out = l.step([89.9, 0.0], [1.3, 0.0, 0.0]);
        assert!(out.reached.is_empty());
        assert_eq!(out.active_index, 0);
        let out = l.step([90.0, 0.0], [1.3, 0.0, 0.0]);
        assert_eq!(out.reached, vec![0]);
        assert_eq!(out.active_index, 1);
        // Now on segment (100,0)->(100,100): course east, vehicle 10 m south = starboard? no:
        // for an eastbound path starboard is south, so e = +10.
        assert!((out.cross_track_m - 10.0).abs() < 1e-12);
        assert!((out.course_rad - (std::f64::consts::FRAC_PI_2 + (-0.5f64).atan())).abs() < 1e-12);
        let out = l.step([95.0, 95.0], [1.3, 0.0, 0.0]);
        assert_eq!(out.reached, vec![1]);
        assert!(out.complete);
        assert_eq!(out.active_index, 2);
        // Completed: follow the last segment extended.
        assert!(
            (out.course_rad - (std::f64::consts::FRAC_PI_2 + (-5.0f64 / 20.0).atan())).abs()
                < 1e-12
        );
    }

    /// A steady side current c (m/s, towards +N) on an eastbound path: the vehicle moves through
    /// the water at U_w along its heading, over ground with the current added; the estimate reports
    /// the ground velocity in the body frame (DVL bottom/ice lock). With the crab angle
    /// β = asin(v/U) subtracted the course over ground converges to the path and e → 0; without it
    /// the LOS settles where the current balances the correction, at e_ss with
    /// U_w sin(atan(−e/Δ)) ≈ −c, i.e. e_ss ≈ −Δ·tan(asin(c/U_w)) (≈ −4.7 m for c = 0.3, U_w = 1.3).
    #[test]
    fn crab_angle_compensates_side_current() {
        let run = |crab: bool| -> f64 {
            let mut l = los(vec![[0.0, 5000.0]], [0.0, 0.0], crab);
            let (mut n, mut e, mut psi) = (0.0f64, 0.0f64, std::f64::consts::FRAC_PI_2);
            let (uw, c, dt) = (1.3, 0.3, 0.04);
            let mut last = 0.0;
            for _ in 0..10000 {
                // ground velocity in NED, then in body
                let vn = uw * psi.cos() + c;
                let ve = uw * psi.sin();
                let u = vn * psi.cos() + ve * psi.sin();
                let v = -vn * psi.sin() + ve * psi.cos();
                let out = l.step([n, e], [u, v, 0.0]);
                last = out.cross_track_m;
                psi = out.heading_rad; // perfect heading autopilot
                n += vn * dt;
                e += ve * dt;
            }
            last
        };
        let with = run(true);
        let without = run(false);
        assert!(with.abs() < 0.05, "with crab compensation e = {with}");
        let e_ss = -20.0 * (0.3f64 / 1.3).asin().tan();
        assert!(
            (without - e_ss).abs() < 0.3,
            "without: e = {without}, expected ≈ {e_ss}"
        );
    }
}
