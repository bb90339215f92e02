//! An independent f64 World Magnetic Model declination, for cross-checking the crate.
//!
//! Written from the WMM technical report (§1.2) without the crate's code: the scalar potential
//!
//! ```text
//! V(r, θ, λ) = a Σ_{n=1}^{12} (a/r)^{n+1} Σ_{m=0}^{n} (g_n^m(t) cos mλ + h_n^m(t) sin mλ) P_n^m(cos θ)
//! ```
//!
//! with Schmidt semi-normalised associated Legendre functions P_n^m, `g(t) = g + ġ (t − t0)`,
//! and `B = −∇V` taken by central finite differences in spherical coordinates (so the
//! derivative algebra of the report is not re-typed either):
//! `X' = (1/r) ∂V/∂θ` (north), `Y' = −(1/(r sin θ)) ∂V/∂λ` (east), `Z' = ∂V/∂r` (down),
//! then rotated from geocentric to geodetic: `X = X' cos ψ − Z' sin ψ` with `ψ = φ' − φ`,
//! and `D = atan2(Y', X)`.

use super::wmm_coefficients::{Model, MODELS};

const WGS84_A: f64 = 6_378_137.0;
const WGS84_F: f64 = 1.0 / 298.257_223_563;
const WMM_A: f64 = 6_371_200.0;

/// Schmidt semi-normalised P_n^m(cos θ), n ≤ 12, indexed `[n][m]`.
#[allow(clippy::needless_range_loop)] // the recurrence reads p[n−1][m] and p[n−2][m]
fn schmidt(theta: f64) -> [[f64; 13]; 13] {
    let (s, x) = theta.sin_cos();
    let mut p = [[0.0; 13]; 13];
    p[0][0] = 1.0;
    for n in 1..=12usize {
        let nf = n as f64;
        p[n][n] = if n == 1 {
            s
        } else {
            ((2.0 * nf - 1.0) / (2.0 * nf)).sqrt() * s * p[n - 1][n - 1]
        };
        for m in 0..n {
            let mf = m as f64;
            let prev2 = if n >= 2 { p[n - 2][m] } else { 0.0 };
            let k = if n >= 2 {
                ((nf - 1.0).powi(2) - mf * mf).max(0.0).sqrt()
            } else {
                0.0
            };
            p[n][m] = ((2.0 * nf - 1.0) * x * p[n - 1][m] - k * prev2) / (nf * nf - mf * mf).sqrt();
        }
    }
    p
}

fn potential(model: &Model, dt_yr: f64, r: f64, theta: f64, lambda: f64) -> f64 {
    let (_, g, h, gd, hd) = model;
    let p = schmidt(theta);
    let mut v = 0.0;
    let mut i = 0;
    for (n, p_n) in p.iter().enumerate().skip(1) {
        let rn = (WMM_A / r).powi(n as i32 + 1);
        for (m, p_nm) in p_n.iter().enumerate().take(n + 1) {
            let gg = g[i] + gd[i] * dt_yr;
            let hh = h[i] + hd[i] * dt_yr;
            let ml = m as f64 * lambda;
            v += rn * (gg * ml.cos() + hh * ml.sin()) * p_nm;
            i += 1;
        }
    }
    WMM_A * v
}

/// Declination in degrees at geodetic `lat_deg`, `lon_deg`, height `h_m`, for the model with
/// epoch `epoch` at `dt_yr` years after it.
pub fn declination_deg(epoch: i32, dt_yr: f64, lat_deg: f64, lon_deg: f64, h_m: f64) -> f64 {
    let model = MODELS.iter().find(|m| m.0 == epoch).expect("bundled epoch");
    let phi = lat_deg.to_radians();
    let lambda = lon_deg.to_radians();
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let rc = WGS84_A / (1.0 - e2 * phi.sin().powi(2)).sqrt();
    let p = (rc + h_m) * phi.cos();
    let z = (rc * (1.0 - e2) + h_m) * phi.sin();
    let r = p.hypot(z);
    let phi_c = z.atan2(p);
    let theta = std::f64::consts::FRAC_PI_2 - phi_c;

    let v = |r: f64, th: f64, la: f64| potential(model, dt_yr, r, th, la);
    let (dr, dth, dla) = (1.0, 1e-6, 1e-6);
    let dv_dr = (v(r + dr, theta, lambda) - v(r - dr, theta, lambda)) / (2.0 * dr);
    let dv_dth = (v(r, theta + dth, lambda) - v(r, theta - dth, lambda)) / (2.0 * dth);
    let dv_dla = (v(r, theta, lambda + dla) - v(r, theta, lambda - dla)) / (2.0 * dla);

    let x_c = dv_dth / r; // north = −B_θ = (1/r) ∂V/∂θ
    let y_c = -dv_dla / (r * theta.sin()); // east = B_λ = −(1/(r sin θ)) ∂V/∂λ
    let z_c = dv_dr; // down = −B_r = ∂V/∂r
    let psi = phi_c - phi;
    let x = x_c * psi.cos() - z_c * psi.sin();
    y_c.atan2(x).to_degrees()
}

/// Years since the epoch for a calendar day the way WMM's software counts them: whole years
/// plus (day of year − 1) / days in year.
pub fn years_since(epoch: i32, year: i32, ordinal: u32) -> f64 {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    let days = if leap { 366.0 } else { 365.0 };
    (year - epoch) as f64 + (ordinal as f64 - 1.0) / days
}
