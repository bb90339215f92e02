//! Underwater hyperspectral imager (UHI) radiance model, thesis section 3.2.3.
//!
//! Inputs: the true altitude `a` (m, vehicle to ice underside, eq. 3.4 `z = a + t`) and the
//! ice draft `t` (m) at the vehicle. Output: the radiance reaching the upward-looking UHI in
//! W m⁻² sr⁻¹ nm⁻¹, broken down into the sunlight term, the lamp term and backscatter, plus the
//! total saturated at the sensor maximum (100, section 4.4.2).
//!
//! * [`RadianceModel::ThesisSum`] ([`RadianceParams::thesis`]), eq. 3.5 exactly as printed:
//!   `L = L_sun (e^{−c_i (t + t_s)} + e^{−c_w a}) + L_ext e^{−2 c_w a} + β`.
//!   Physically doubtful: the sunlight's ice and water attenuations are *added*, so under
//!   thick ice the sun term stays at least `L_sun e^{−c_w a}`.
//! * [`RadianceModel::BeerLambertProduct`]: sunlight crosses ice then water, so the
//!   transmittances multiply (Beer–Lambert, eq. 2.12):
//!   `L = L_sun e^{−c_i (t + t_s)} e^{−c_w a} + L_ext e^{−2 c_w a} + β`. The path section
//!   3.2.3 describes and Fig. 4.14 plots; the thesis UHI scenarios use it (`floe::presets`),
//!   and with it Figs. 4.19–4.24 hold, which they do not under the printed sum.
//!
//! Table 4.1 constants: c_i = 1 1/m, c_w = 0.2 1/m, t_s = 0.1 m, β = 5, L_sun = 300,
//! L_ext = 2000 (radiances in W m⁻² sr⁻¹ nm⁻¹).

use serde::{Deserialize, Serialize};

use crate::config::ConfigError;

/// Radiance unit used in messages.
const RAD_UNIT: &str = "W m^-2 sr^-1 nm^-1";

/// Which radiance law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RadianceModel {
    /// Eq. 3.5 as printed (sum of the ice and water transmittances of sunlight).
    ThesisSum,
    /// Sunlight transmittances multiplied (Beer–Lambert through ice, then water).
    BeerLambertProduct,
}

/// Constants of the radiance law (Table 4.1) and the sensor maximum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadianceParams {
    /// Which law.
    pub model: RadianceModel,
    /// c_i: ice attenuation coefficient, 1/m.
    pub c_i_per_m: f64,
    /// c_w: sea-water attenuation coefficient, 1/m.
    pub c_w_per_m: f64,
    /// t_s: snow/ice/slush above sea level, m.
    pub snow_thickness_m: f64,
    /// β: backscatter, W m⁻² sr⁻¹ nm⁻¹.
    pub backscatter: f64,
    /// L_sun: sunlight radiance, W m⁻² sr⁻¹ nm⁻¹.
    pub l_sun: f64,
    /// L_ext: external (halogen lamp) radiance, W m⁻² sr⁻¹ nm⁻¹.
    pub l_ext: f64,
    /// Sensor maximum: the reported total saturates here (100, section 4.4.2).
    pub max_radiance: f64,
}

impl RadianceParams {
    /// Table 4.1 constants, eq. 3.5 as printed, saturation at 100 (section 4.4.2).
    pub const fn thesis() -> Self {
        Self {
            model: RadianceModel::ThesisSum,
            c_i_per_m: 1.0,
            c_w_per_m: 0.2,
            snow_thickness_m: 0.1,
            backscatter: 5.0,
            l_sun: 300.0,
            l_ext: 2000.0,
            max_radiance: 100.0,
        }
    }

    /// Checks every field; `path` is e.g. `sensors.uhi.radiance`.
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        ConfigError::check_non_negative(&format!("{path}.c_i_per_m"), self.c_i_per_m, "1/m")?;
        ConfigError::check_non_negative(&format!("{path}.c_w_per_m"), self.c_w_per_m, "1/m")?;
        ConfigError::check_non_negative(
            &format!("{path}.snow_thickness_m"),
            self.snow_thickness_m,
            "m",
        )?;
        ConfigError::check_non_negative(
            &format!("{path}.backscatter"),
            self.backscatter,
            RAD_UNIT,
        )?;
        ConfigError::check_non_negative(&format!("{path}.l_sun"), self.l_sun, RAD_UNIT)?;
        ConfigError::check_non_negative(&format!("{path}.l_ext"), self.l_ext, RAD_UNIT)?;
        ConfigError::check_positive(&format!("{path}.max_radiance"), self.max_radiance, RAD_UNIT)
    }
}

/// The radiance at the UHI and its parts (Fig. 4.14 breakdown), W m⁻² sr⁻¹ nm⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RadianceBreakdown {
    /// Sunlight term (`L_sun (e^{−c_i(t+t_s)} + e^{−c_w a})` for eq. 3.5).
    pub sun: f64,
    /// Lamp term `L_ext e^{−2 c_w a}`.
    pub lamp: f64,
    /// Backscatter β.
    pub backscatter: f64,
    /// `sun + lamp + backscatter`, before saturation.
    pub unsaturated: f64,
    /// `min(unsaturated, max_radiance)`: what the sensor reports.
    pub total: f64,
}

/// Radiance at the UHI, eq. 3.5 (or the Beer–Lambert option) at true altitude `altitude_m`
/// and ice draft `draft_m`.
pub fn radiance(p: &RadianceParams, altitude_m: f64, draft_m: f64) -> RadianceBreakdown {
    let ice = (-p.c_i_per_m * (draft_m + p.snow_thickness_m)).exp();
    let water = (-p.c_w_per_m * altitude_m).exp();
    let sun = match p.model {
        RadianceModel::ThesisSum => p.l_sun * (ice + water),
        RadianceModel::BeerLambertProduct => p.l_sun * ice * water,
    };
    let lamp = p.l_ext * (-2.0 * p.c_w_per_m * altitude_m).exp();
    let unsaturated = sun + lamp + p.backscatter;
    RadianceBreakdown {
        sun,
        lamp,
        backscatter: p.backscatter,
        unsaturated,
        total: unsaturated.min(p.max_radiance),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed eq. 3.5 values with Table 4.1 constants (c_i = 1, c_w = 0.2, t_s = 0.1,
    /// β = 5, L_sun = 300, L_ext = 2000), exponentials to 7 digits:
    ///
    /// * a = 20, t = 1: ice = e^{−1.1} = 0.3328711, water = e^{−4} = 0.01831564,
    ///   sun = 300 · 0.3511867 = 105.3560; lamp = 2000 e^{−8} = 2000 · 0.0003354626 = 0.6709253;
    ///   sum = 105.3560 + 0.6709 + 5 = 111.0269 → saturates at 100.
    /// * a = 20, t = 3: ice = e^{−3.1} = 0.0450492, sun = 300 · (0.0450492 + 0.01831564)
    ///   = 300 · 0.06336484 = 19.00945; lamp = 0.6709253; total = 24.68038.
    /// * a = 15, t = 2: ice = e^{−2.1} = 0.1224564, water = e^{−3} = 0.04978707,
    ///   sun = 300 · 0.1722435 = 51.67305; lamp = 2000 e^{−6} = 2000 · 0.002478752 = 4.957504;
    ///   total = 61.63055.
    /// * a = 25, t = 4: ice = e^{−4.1} = 0.01657268, water = e^{−5} = 0.006737947,
    ///   sun = 300 · 0.02331062 = 6.993187; lamp = 2000 e^{−10} = 2000 · 4.539993e−5
    ///   = 0.09079986; total = 12.08399.
    /// * a = 10, t = 0 (open water): ice = e^{−0.1} = 0.9048374, water = e^{−2} = 0.1353353,
    ///   sun = 300 · 1.0401727 = 312.0518; lamp = 2000 e^{−4} = 36.63128; sum = 353.6831 → 100.
    ///
    /// Tolerance 1e-4: the hand values carry 7 significant digits (≤ 5e-5 rounding).
    #[test]
    fn eq_3_5_matches_hand_computed_table() {
        let p = RadianceParams::thesis();
        // (a, t, sun, lamp, unsaturated, total)
        let table = [
            (20.0, 1.0, 105.3560, 0.6709253, 111.0269, 100.0),
            (20.0, 3.0, 19.00945, 0.6709253, 24.68038, 24.68038),
            (15.0, 2.0, 51.67305, 4.957504, 61.63055, 61.63055),
            (25.0, 4.0, 6.993187, 0.09079986, 12.08399, 12.08399),
            (10.0, 0.0, 312.0518, 36.63128, 353.6831, 100.0),
        ];
        for (a, t, sun, lamp, unsat, total) in table {
            let r = radiance(&p, a, t);
            for (got, want, what) in [
                (r.sun, sun, "sun"),
                (r.lamp, lamp, "lamp"),
                (r.unsaturated, unsat, "unsaturated"),
                (r.total, total, "total"),
            ] {
                assert!(
                    (got - want).abs() < 1e-4,
                    "a={a} t={t} {what}: {got} vs {want}"
                );
            }
            assert_eq!(r.backscatter, 5.0);
        }
    }

    /// Beer–Lambert option at a = 15, t = 2: sun = 300 e^{−2.1} e^{−3} = 300 · 0.122456 ·
    /// 0.0497871 = 1.82903; lamp = 4.95750; total = 11.7865.
    #[test]
    fn beer_lambert_product_matches_hand_value() {
        let p = RadianceParams {
            model: RadianceModel::BeerLambertProduct,
            ..RadianceParams::thesis()
        };
        let r = radiance(&p, 15.0, 2.0);
        assert!((r.sun - 1.82903).abs() < 5e-5, "{}", r.sun);
        assert!((r.total - 11.7865).abs() < 5e-4, "{}", r.total);
    }

    /// Every term of eq. 3.5 that depends on `a` is a decaying exponential, so the total falls
    /// strictly with altitude until it saturates; it never exceeds the sensor maximum.
    #[test]
    fn radiance_falls_monotonically_with_altitude_and_saturates() {
        for model in [RadianceModel::ThesisSum, RadianceModel::BeerLambertProduct] {
            let p = RadianceParams {
                model,
                ..RadianceParams::thesis()
            };
            for t in [0.0, 0.5, 2.0, 5.0] {
                let mut prev = f64::INFINITY;
                let mut prev_unsat = f64::INFINITY;
                for i in 0..400 {
                    let a = i as f64 * 0.1;
                    let r = radiance(&p, a, t);
                    assert!(r.total <= 100.0);
                    assert!(r.unsaturated < prev_unsat);
                    assert!(r.total <= prev);
                    if r.unsaturated < 100.0 {
                        assert!(r.total < prev || prev == f64::INFINITY);
                    } else {
                        assert_eq!(r.total, 100.0);
                    }
                    prev = r.total;
                    prev_unsat = r.unsaturated;
                }
            }
        }
    }
}
