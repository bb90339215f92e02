//! Contact between the hull and the ice underside.
//!
//! A hull-axis point at body x = x_p (nose, CO, tail by default) is at
//! p = [N, E, D] + R(Θ)[x_p, 0, 0] = [N + x_p cψ cθ, E + x_p sψ cθ, D − x_p sθ].
//! Its clearance is c = p_D − r_hull − t(p_N − v_N t, p_E − v_E t) (ice drift v); the hull
//! touches the ice when min_p c ≤ 0 (thesis eq. 2.44: altitude a = z − t, here for the hull
//! top). The plant checks the clearance at every RK4 sub-step end; on entry it refines the
//! contact time by bisection on the sub-step (re-integrating from the sub-step start) and
//! reports one [`CollisionEvent`] per entry. Contact ends when the clearance exceeds
//! `contact_exit_hysteresis_m`. The plant does not stop: the caller decides.
//!
//! Limitation: a feature that the hull enters and leaves within one 0.01 s sub-step
//! (≈ 1.3 cm of travel at 1.3 m/s) is not seen; generated keels are metres wide.

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::config::HullConfig;
use crate::ice::{IceError, IceField};
use crate::vehicle::EulerTrig;

/// A contact of the hull with the ice underside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionEvent {
    /// Tick whose integration interval contains the contact.
    pub tick: u64,
    /// Contact time \[s\] (refined within the sub-step by bisection).
    pub t_s: f64,
    /// Body-x of the hull point that touched \[m\] (0.8 = nose, −0.8 = tail).
    pub hull_point_x_m: f64,
    /// NED position of that hull-axis point \[m\].
    pub contact_point_ned_m: [f64; 3],
    /// Vehicle pose η at contact.
    pub eta: [f64; 6],
    /// Speed of the contact point relative to the (drifting) ice [m/s].
    pub speed_mps: f64,
    /// Angle between that velocity and the ice underside's tangent plane \[rad\]:
    /// 0 = grazing, π/2 = head-on into the ice.
    pub impact_angle_rad: f64,
    /// Ice draft at the contact point \[m\].
    pub draft_m: f64,
}

/// The smallest clearance over the hull points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// min over points of depth − radius − draft \[m\].
    pub clearance_m: f64,
    /// Index into `contact_points_x_m` of the minimising point.
    pub point: usize,
    /// Draft at that point \[m\].
    pub draft_m: f64,
    /// NED position of that point \[m\].
    pub position_ned_m: [f64; 3],
}

/// Position of hull-axis point x_p \[m\] in NED.
pub fn hull_point_ned(eta: &Vector6<f64>, trig: &EulerTrig, x_p: f64) -> [f64; 3] {
    [
        eta[0] + x_p * trig.cpsi * trig.cth,
        eta[1] + x_p * trig.spsi * trig.cth,
        eta[2] - x_p * trig.sth,
    ]
}

/// Minimum clearance over the hull points at time `t_s`. On an ice error returns the error
/// and the body-x of the point whose lookup failed.
pub fn clearance(
    ice: &IceField,
    hull: &HullConfig,
    eta: &Vector6<f64>,
    trig: &EulerTrig,
    t_s: f64,
    ice_drift_ne_mps: [f64; 2],
) -> Result<Clearance, (IceError, f64)> {
    clearance_probed(ice, hull, eta, trig, t_s, ice_drift_ne_mps, None).map(|(c, _)| c)
}

/// [`clearance`], and the draft at the lookup position `probe` = [N, E] \[m\] (drift already
/// subtracted) when one of the hull points was looked up at exactly that position (same bits:
/// the same lookup, hence the same value); `None` when none was. The plant probes the CO's
/// own draft lookup this way, which the hull point x = 0 usually makes already.
pub(crate) fn clearance_probed(
    ice: &IceField,
    hull: &HullConfig,
    eta: &Vector6<f64>,
    trig: &EulerTrig,
    t_s: f64,
    ice_drift_ne_mps: [f64; 2],
    probe: Option<[f64; 2]>,
) -> Result<(Clearance, Option<f64>), (IceError, f64)> {
    let (sn, se) = (ice_drift_ne_mps[0] * t_s, ice_drift_ne_mps[1] * t_s);
    let mut probed = None;
    let mut best = Clearance {
        clearance_m: f64::INFINITY,
        point: 0,
        draft_m: 0.0,
        position_ned_m: [0.0; 3],
    };
    for (k, &x) in hull.contact_points_x_m.iter().enumerate() {
        let p = hull_point_ned(eta, trig, x);
        let (n, e) = (p[0] - sn, p[1] - se);
        let draft = ice.draft_at(n, e).map_err(|err| (err, x))?;
        if let Some([pn, pe]) = probe {
            if probed.is_none() && n.to_bits() == pn.to_bits() && e.to_bits() == pe.to_bits() {
                probed = Some(draft);
            }
        }
        let c = p[2] - hull.radius_m - draft;
        if c < best.clearance_m {
            best = Clearance {
                clearance_m: c,
                point: k,
                draft_m: draft,
                position_ned_m: p,
            };
        }
    }
    Ok((best, probed))
}

/// Speed and impact angle of hull point `x_p` for body velocity ν, against the ice
/// underside z = t(N, E) whose normal is (−∂t/∂N, −∂t/∂E, 1)/‖·‖.
pub fn impact(
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
    x_p: f64,
    gradient: [f64; 2],
    ice_drift_ne_mps: [f64; 2],
) -> (f64, f64) {
    let trig = EulerTrig::new(eta[3], eta[4], eta[5]);
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let w = Vector3::new(nu[3], nu[4], nu[5]);
    let v_point_b = v + w.cross(&Vector3::new(x_p, 0.0, 0.0));
    let v_ned = trig.ned_from_body() * v_point_b
        - Vector3::new(ice_drift_ne_mps[0], ice_drift_ne_mps[1], 0.0);
    let speed = v_ned.norm();
    if speed == 0.0 {
        return (0.0, 0.0);
    }
    let normal = Vector3::new(-gradient[0], -gradient[1], 1.0).normalize();
    let s = (v_ned.dot(&normal).abs() / speed).min(1.0);
    (speed, s.asin())
}
