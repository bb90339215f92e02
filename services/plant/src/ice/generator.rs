//! Seeded synthetic deformed sea ice: level ice plus pressure-ridge keels, precomputed onto
//! a regular grid (bilinear lookups, see [`super::IceGrid`]).
//!
//! **Model.**
//! * *Level ice*: a modal draft `level.draft_m` plus a gentle roughness, the sum of K random
//!   plane waves with amplitude σ√(2/K) each (so the roughness has standard deviation σ),
//!   uniform random direction, wavelength and phase. Draft is clamped at ≥ 0.
//! * *Keels*: long straight ridges at random orientations crossing the area. Their axes cross
//!   a transect through the area's centre (random direction) at log-normal spacings
//!   (Wadhams & Davy 1986: keel spacings are log-normal): ln Δs ~ N(μ, σ²) with
//!   μ = ln(mean) − σ²/2 so that E(Δs) = `spacing_mean_m`. Each axis is turned from the
//!   transect normal by a uniform angle in ±`orientation_spread_rad`.
//!   Keel drafts (from the waterline) follow a negative exponential above a cut-off
//!   (Wadhams & Horne 1980): d = cut-off + X, X ~ Exp(mean `excess_scale_m`) truncated at
//!   `max_draft_m` (inversion of the truncated CDF, one draw per keel).
//!   The cross-section is a triangle (or a trapezoid with a flat bottom of
//!   `flat_bottom_fraction` of the width) from the level-ice underside down to the keel
//!   draft, with a total width at the level-ice underside of `width_ratio` × keel draft
//!   (Timco & Burden 1997: keel width ≈ 3.91 × keel depth for first-year ridges).
//!   Along its axis the keel's relief (draft − level) varies sinusoidally between
//!   (1 − `along_variation`) and 1 times its maximum, with a random wavelength and phase;
//!   the local width follows the local draft. Overlapping features combine by max.
//!
//! **Defaults** ([`IceConfig::thesis_like`]): area N, E ∈ [−50, 350] m (the Table B.1
//! lawn-mower pattern spans N 45..225, E 40..250, plus margin), 0.5 m grid, level draft
//! 3.0 m, keel cut-off 5 m, mean excess 1.5 m, cap 10 m, mean spacing 120 m (σ_ln = 0.7),
//! width ratio 3.9, orientations ±90° about the transect normal (uniformly random, so the
//! E-W lawn-mower legs cross keels whatever the transect direction), ±30 % along-axis variation,
//! roughness σ = 0.1 m at 10-60 m wavelengths, freeboard t_s = 0.1 m (Table 4.1).
//!
//! *Why a 3 m level draft* (real modal drafts are nearer 2 m): with Table 4.1's constants
//! the thesis radiance L = L_sun(e^{−c_i(t+t_s)} + e^{−c_w a}) + L_ext e^{−2c_w a} + β (eq. 3.5)
//! tends to 300 e^{−(t+t_s)} + 5 as a → ∞, so it can fall to L_min = 35 only if
//! t + t_s > ln 10 = 2.30 m. Level ice of 3 m gives a floor of 18.5, so the UHI law
//! (eq. 3.10) has an equilibrium altitude (≈ 15.7 m) under level ice, and keels of 5-10 m
//! give the abrupt thickening seen at ~400, 600, 800 s in Fig. 4.12-4.13.
//! The numeric keel defaults are chosen for this scenario, not taken from the cited papers
//! (which give the distribution forms).
//!
//! References: P. Wadhams & R. J. Horne (1980), J. Glaciology 25(93); P. Wadhams & T. Davy
//! (1986), J. Geophys. Res. 91(C9); G. W. Timco & R. P. Burden (1997), Cold Regions Sci.
//! Technol. 25.

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

use super::{invalid, Extent, IceError, IceField, IceGrid, OutsidePolicy};
use crate::rng::PlantRng;

/// Generator configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IceConfig {
    /// Seed of the generator's ChaCha8 stream.
    pub seed: u64,
    /// Area covered by the grid \[m\] (include a margin around the mission).
    pub area: Extent,
    /// Grid node spacing \[m\].
    pub grid_spacing_m: f64,
    /// Snow/freeboard thickness t_s \[m\] (Table 4.1: 0.1).
    pub freeboard_m: f64,
    /// What lookups outside the area return.
    pub outside: OutsidePolicy,
    /// Level ice.
    pub level: LevelIceConfig,
    /// Ridge keels.
    pub keels: KeelConfig,
}

/// Level ice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelIceConfig {
    /// Modal (level) draft \[m\].
    pub draft_m: f64,
    /// Roughness standard deviation \[m\] (0 = perfectly level).
    pub roughness_std_m: f64,
    /// Shortest roughness wavelength \[m\].
    pub roughness_wavelength_min_m: f64,
    /// Longest roughness wavelength \[m\].
    pub roughness_wavelength_max_m: f64,
    /// Number of plane waves K summed for the roughness.
    pub roughness_waves: u32,
}

/// Pressure-ridge keels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeelConfig {
    /// Keel-draft cut-off \[m\]: only keels deeper than this are generated (Rayleigh-criterion
    /// style cut-off of the keel statistics). Must be ≥ the level draft.
    pub cutoff_draft_m: f64,
    /// Mean of the exponential excess draft above the cut-off \[m\] (before truncation).
    pub excess_scale_m: f64,
    /// Cap on keel draft \[m\]; the exponential is truncated here.
    pub max_draft_m: f64,
    /// Mean keel spacing along the transect \[m\].
    pub spacing_mean_m: f64,
    /// Standard deviation of ln(spacing) [-].
    pub spacing_log_sigma: f64,
    /// Keel width at the level-ice underside / keel draft [-] (Timco & Burden 1997: 3.91).
    pub width_ratio: f64,
    /// Flat-bottom width / total width [-], 0 = triangular, < 1.
    pub flat_bottom_fraction: f64,
    /// Keel axes deviate from the transect normal by a uniform angle in ± this \[rad\].
    pub orientation_spread_rad: f64,
    /// Relative along-axis variation of the keel relief [-], 0..1 (0 = uniform keel).
    pub along_variation: f64,
    /// Shortest along-axis variation wavelength \[m\].
    pub along_wavelength_min_m: f64,
    /// Longest along-axis variation wavelength \[m\].
    pub along_wavelength_max_m: f64,
}

impl IceConfig {
    /// Thesis-like defaults (see the module doc for the reasons).
    pub fn thesis_like(seed: u64) -> Self {
        Self {
            seed,
            area: Extent {
                n_min_m: -50.0,
                n_max_m: 350.0,
                e_min_m: -50.0,
                e_max_m: 350.0,
            },
            grid_spacing_m: 0.5,
            freeboard_m: 0.1,
            outside: OutsidePolicy::Error,
            level: LevelIceConfig {
                draft_m: 3.0,
                roughness_std_m: 0.1,
                roughness_wavelength_min_m: 10.0,
                roughness_wavelength_max_m: 60.0,
                roughness_waves: 12,
            },
            keels: KeelConfig {
                cutoff_draft_m: 5.0,
                excess_scale_m: 1.5,
                max_draft_m: 10.0,
                spacing_mean_m: 120.0,
                spacing_log_sigma: 0.7,
                width_ratio: 3.9,
                flat_bottom_fraction: 0.0,
                orientation_spread_rad: std::f64::consts::FRAC_PI_2,
                along_variation: 0.3,
                along_wavelength_min_m: 40.0,
                along_wavelength_max_m: 150.0,
            },
        }
    }

    /// Ranges of every field; the error names field, value and range.
    pub fn validate(&self) -> Result<(), IceError> {
        let a = &self.area;
        for (f, x) in [
            ("ice.area.n_min_m", a.n_min_m),
            ("ice.area.n_max_m", a.n_max_m),
            ("ice.area.e_min_m", a.e_min_m),
            ("ice.area.e_max_m", a.e_max_m),
        ] {
            if !x.is_finite() {
                return Err(invalid(f, x, "a finite number (m)"));
            }
        }
        let h = self.grid_spacing_m;
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid("ice.grid_spacing_m", h, "> 0 m"));
        }
        if a.n_max_m < a.n_min_m + h {
            return Err(invalid(
                "ice.area.n_max_m",
                a.n_max_m,
                format!(">= n_min_m + grid_spacing_m = {} m", a.n_min_m + h),
            ));
        }
        if a.e_max_m < a.e_min_m + h {
            return Err(invalid(
                "ice.area.e_max_m",
                a.e_max_m,
                format!(">= e_min_m + grid_spacing_m = {} m", a.e_min_m + h),
            ));
        }
        let nodes = ((a.n_max_m - a.n_min_m) / h + 1.0) * ((a.e_max_m - a.e_min_m) / h + 1.0);
        if nodes > 5.0e7 {
            return Err(invalid(
                "ice.grid_spacing_m",
                h,
                format!("a spacing giving at most 5e7 nodes (this gives {nodes:.3e})"),
            ));
        }
        nonneg("ice.freeboard_m", self.freeboard_m)?;
        let l = &self.level;
        nonneg("ice.level.draft_m", l.draft_m)?;
        nonneg("ice.level.roughness_std_m", l.roughness_std_m)?;
        pos(
            "ice.level.roughness_wavelength_min_m",
            l.roughness_wavelength_min_m,
        )?;
        if !(l.roughness_wavelength_max_m.is_finite()
            && l.roughness_wavelength_max_m >= l.roughness_wavelength_min_m)
        {
            return Err(invalid(
                "ice.level.roughness_wavelength_max_m",
                l.roughness_wavelength_max_m,
                ">= roughness_wavelength_min_m (m)",
            ));
        }
        if l.roughness_waves > 1000 {
            return Err(invalid(
                "ice.level.roughness_waves",
                l.roughness_waves,
                "0..=1000",
            ));
        }
        let k = &self.keels;
        if !(k.cutoff_draft_m.is_finite() && k.cutoff_draft_m >= l.draft_m) {
            return Err(invalid(
                "ice.keels.cutoff_draft_m",
                k.cutoff_draft_m,
                format!(">= ice.level.draft_m = {} m", l.draft_m),
            ));
        }
        pos("ice.keels.excess_scale_m", k.excess_scale_m)?;
        if !(k.max_draft_m.is_finite() && k.max_draft_m > k.cutoff_draft_m) {
            return Err(invalid(
                "ice.keels.max_draft_m",
                k.max_draft_m,
                format!("> cutoff_draft_m = {} m", k.cutoff_draft_m),
            ));
        }
        pos("ice.keels.spacing_mean_m", k.spacing_mean_m)?;
        nonneg("ice.keels.spacing_log_sigma", k.spacing_log_sigma)?;
        pos("ice.keels.width_ratio", k.width_ratio)?;
        if !(k.flat_bottom_fraction.is_finite() && (0.0..1.0).contains(&k.flat_bottom_fraction)) {
            return Err(invalid(
                "ice.keels.flat_bottom_fraction",
                k.flat_bottom_fraction,
                "0 <= value < 1 (-)",
            ));
        }
        if !(k.orientation_spread_rad.is_finite()
            && (0.0..=PI / 2.0).contains(&k.orientation_spread_rad))
        {
            return Err(invalid(
                "ice.keels.orientation_spread_rad",
                k.orientation_spread_rad,
                "0..=1.5708 rad (90 deg)",
            ));
        }
        if !(k.along_variation.is_finite() && (0.0..=1.0).contains(&k.along_variation)) {
            return Err(invalid(
                "ice.keels.along_variation",
                k.along_variation,
                "0..=1 (-)",
            ));
        }
        pos("ice.keels.along_wavelength_min_m", k.along_wavelength_min_m)?;
        if !(k.along_wavelength_max_m.is_finite()
            && k.along_wavelength_max_m >= k.along_wavelength_min_m)
        {
            return Err(invalid(
                "ice.keels.along_wavelength_max_m",
                k.along_wavelength_max_m,
                ">= along_wavelength_min_m (m)",
            ));
        }
        Ok(())
    }
}

fn pos(f: &str, x: f64) -> Result<(), IceError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(f, x, "> 0"))
    }
}

fn nonneg(f: &str, x: f64) -> Result<(), IceError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(invalid(f, x, ">= 0"))
    }
}

/// One pressure-ridge keel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Keel {
    /// Position of the axis along the transect from the area centre \[m\].
    pub transect_s_m: f64,
    /// Spacing from the previous keel along the transect \[m\] (the first: from the transect start).
    pub spacing_m: f64,
    /// A point of the axis (on the transect) [N m, E m].
    pub axis_point_ne_m: [f64; 2],
    /// Direction of the axis, from north towards east \[rad\].
    pub direction_rad: f64,
    /// Maximum keel draft from the waterline \[m\].
    pub draft_m: f64,
    /// Width at the level-ice underside where the keel is deepest \[m\] (`width_ratio` × draft).
    pub width_m: f64,
    /// Along-axis variation wavelength \[m\].
    pub along_wavelength_m: f64,
    /// Along-axis variation phase \[rad\].
    pub along_phase_rad: f64,
}

/// One plane wave of the level-ice roughness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoughnessWave {
    /// Amplitude \[m\].
    pub amplitude_m: f64,
    /// Wave-vector direction from north towards east \[rad\].
    pub direction_rad: f64,
    /// Wavelength \[m\].
    pub wavelength_m: f64,
    /// Phase \[rad\].
    pub phase_rad: f64,
}

/// The random draws of one generation (everything the grid is computed from).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IceDraws {
    /// Transect direction from north towards east \[rad\], in [0, π).
    pub transect_direction_rad: f64,
    /// Transect centre (the area centre) [N m, E m].
    pub transect_center_ne_m: [f64; 2],
    /// Level-ice roughness waves.
    pub roughness: Vec<RoughnessWave>,
    /// Keels in transect order.
    pub keels: Vec<Keel>,
}

/// A generated field and the draws it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedIce {
    /// The gridded field.
    pub field: IceField,
    /// The draws (for statistics and documentation).
    pub draws: IceDraws,
}

/// Mean of an exponential with mean `scale` truncated to [0, limit]:
/// s − L e^{−L/s} / (1 − e^{−L/s}).
pub fn truncated_exponential_mean(scale: f64, limit: f64) -> f64 {
    let q = (-limit / scale).exp();
    scale - limit * q / (1.0 - q)
}

/// Draw the level-ice waves and the keels (no rasterisation).
pub fn draw(cfg: &IceConfig) -> Result<IceDraws, IceError> {
    cfg.validate()?;
    let mut rng = PlantRng::new(cfg.seed);
    let a = &cfg.area;
    let center = [0.5 * (a.n_min_m + a.n_max_m), 0.5 * (a.e_min_m + a.e_max_m)];
    let alpha = rng.uniform_in(0.0, PI);

    let l = &cfg.level;
    let k_waves = if l.roughness_std_m > 0.0 {
        l.roughness_waves
    } else {
        0
    };
    let amp = if k_waves > 0 {
        l.roughness_std_m * (2.0 / f64::from(k_waves)).sqrt()
    } else {
        0.0
    };
    let roughness = (0..k_waves)
        .map(|_| RoughnessWave {
            amplitude_m: amp,
            direction_rad: rng.uniform_in(0.0, TAU),
            wavelength_m: rng
                .uniform_in(l.roughness_wavelength_min_m, l.roughness_wavelength_max_m),
            phase_rad: rng.uniform_in(0.0, TAU),
        })
        .collect();

    let k = &cfg.keels;
    let diag = ((a.n_max_m - a.n_min_m).powi(2) + (a.e_max_m - a.e_min_m).powi(2)).sqrt();
    // Long enough that keels at the transect ends, turned by the spread, still reach corners.
    let half_len =
        0.5 * diag / k.orientation_spread_rad.cos().max(0.5) + k.width_ratio * k.max_draft_m;
    let sigma = k.spacing_log_sigma;
    let mu = k.spacing_mean_m.ln() - 0.5 * sigma * sigma;
    let limit = k.max_draft_m - k.cutoff_draft_m;
    let q = 1.0 - (-limit / k.excess_scale_m).exp();
    let (ta, tb) = (alpha.cos(), alpha.sin());
    let mut keels = Vec::new();
    let mut s = -half_len;
    loop {
        let spacing = rng.log_normal(mu, sigma);
        s += spacing;
        if s > half_len {
            break;
        }
        let u = rng.uniform();
        let excess = -k.excess_scale_m * (1.0 - u * q).ln();
        let draft = (k.cutoff_draft_m + excess).min(k.max_draft_m);
        let turn = rng.uniform_in(-k.orientation_spread_rad, k.orientation_spread_rad);
        let direction = (alpha + 0.5 * PI + turn).rem_euclid(PI);
        let along_wavelength_m = rng.uniform_in(k.along_wavelength_min_m, k.along_wavelength_max_m);
        let along_phase_rad = rng.uniform_in(0.0, TAU);
        keels.push(Keel {
            transect_s_m: s,
            spacing_m: spacing,
            axis_point_ne_m: [center[0] + s * ta, center[1] + s * tb],
            direction_rad: direction,
            draft_m: draft,
            width_m: k.width_ratio * draft,
            along_wavelength_m,
            along_phase_rad,
        });
    }
    Ok(IceDraws {
        transect_direction_rad: alpha,
        transect_center_ne_m: center,
        roughness,
        keels,
    })
}

/// Level-ice draft with roughness at (N, E) \[m\], ≥ 0.
pub fn level_draft(cfg: &IceConfig, draws: &IceDraws, n: f64, e: f64) -> f64 {
    let mut d = cfg.level.draft_m;
    for w in &draws.roughness {
        let (s, c) = w.direction_rad.sin_cos();
        d += w.amplitude_m * (TAU * (n * c + e * s) / w.wavelength_m + w.phase_rad).sin();
    }
    d.max(0.0)
}

/// Draft of one keel at (N, E) \[m\], or `None` outside its cross-section.
pub fn keel_draft(cfg: &IceConfig, keel: &Keel, n: f64, e: f64) -> Option<f64> {
    let (sb, cb) = keel.direction_rad.sin_cos();
    let dn = n - keel.axis_point_ne_m[0];
    let de = e - keel.axis_point_ne_m[1];
    let along = dn * cb + de * sb;
    let lateral = (-dn * sb + de * cb).abs();
    keel_profile(cfg, keel, along, lateral)
}

fn keel_profile(cfg: &IceConfig, keel: &Keel, along: f64, lateral: f64) -> Option<f64> {
    let k = &cfg.keels;
    let level = cfg.level.draft_m;
    let relief_max = keel.draft_m - level;
    let factor = 1.0
        - k.along_variation
            * 0.5
            * (1.0 + (TAU * along / keel.along_wavelength_m + keel.along_phase_rad).sin());
    let local_draft = level + relief_max * factor;
    let half = 0.5 * k.width_ratio * local_draft;
    if lateral >= half {
        return None;
    }
    let flat = k.flat_bottom_fraction * half;
    if lateral <= flat {
        Some(local_draft)
    } else {
        Some(level + (local_draft - level) * (half - lateral) / (half - flat))
    }
}

/// Most threads [`generate`] fills rows on.
pub const GENERATE_THREADS: usize = 2;

/// Fills the rows `first_row ..` of the grid held in `d` (`cols` nodes a row, level draft
/// already in every node): the roughness waves, the clamp at 0, then the keels.
fn fill_rows(cfg: &IceConfig, draws: &IceDraws, first_row: usize, cols: usize, d: &mut [f64]) {
    let a = &cfg.area;
    let h = cfg.grid_spacing_m;
    // Level ice row by row: each wave sin(k_N N + k_E E + φ) advances along a row by the
    // fixed angle k_E h, so it is rotated by angle addition instead of calling sin per node
    // (rounding drift over a row of 10⁴ nodes stays ~1e-12 m; deterministic).
    let steps: Vec<(f64, f64)> = draws
        .roughness
        .iter()
        .map(|w| (TAU * w.direction_rad.sin() / w.wavelength_m * h).sin_cos())
        .collect();
    let keels: Vec<(f64, f64)> = draws
        .keels
        .iter()
        .map(|k| k.direction_rad.sin_cos())
        .collect();
    // The waves go over two rows at once: the rotation along a row is a chain of dependent
    // multiplications, and two independent chains keep the CPU's units busy (each node gets
    // the same operations in the same order as row by row).
    for (p, pair) in d.chunks_mut(2 * cols).enumerate() {
        let i = first_row + 2 * p;
        let (r0, r1) = pair.split_at_mut(cols.min(pair.len()));
        for (w, &(sd, cd)) in draws.roughness.iter().zip(&steps) {
            let (s, c) = w.direction_rad.sin_cos();
            let start = |i: usize| {
                let n = a.n_min_m + i as f64 * h;
                (TAU * (n * c + a.e_min_m * s) / w.wavelength_m + w.phase_rad).sin_cos()
            };
            let (mut sv0, mut cv0) = start(i);
            if r1.is_empty() {
                for x in r0.iter_mut() {
                    *x += w.amplitude_m * sv0;
                    let s_next = sv0 * cd + cv0 * sd;
                    cv0 = cv0 * cd - sv0 * sd;
                    sv0 = s_next;
                }
                continue;
            }
            let (mut sv1, mut cv1) = start(i + 1);
            for (x0, x1) in r0.iter_mut().zip(r1.iter_mut()) {
                *x0 += w.amplitude_m * sv0;
                *x1 += w.amplitude_m * sv1;
                let s0 = sv0 * cd + cv0 * sd;
                let s1 = sv1 * cd + cv1 * sd;
                cv0 = cv0 * cd - sv0 * sd;
                cv1 = cv1 * cd - sv1 * sd;
                sv0 = s0;
                sv1 = s1;
            }
        }
    }
    for (r, row) in d.chunks_mut(cols).enumerate() {
        let n = a.n_min_m + (first_row + r) as f64 * h;
        for x in row.iter_mut() {
            *x = x.max(0.0);
        }
        for (keel, &(sb, cb)) in draws.keels.iter().zip(&keels) {
            let hw = 0.5 * keel.width_m;
            let [pn, pe] = keel.axis_point_ne_m;
            let dn = n - pn;
            // lateral = −dn sb + de cb; |lateral| < hw.
            let (jlo, jhi) = if cb.abs() > 1e-12 {
                let e1 = pe + (-hw + dn * sb) / cb;
                let e2 = pe + (hw + dn * sb) / cb;
                let (lo, hi) = if e1 < e2 { (e1, e2) } else { (e2, e1) };
                let jlo = ((lo - a.e_min_m) / h).ceil().max(0.0);
                let jhi = ((hi - a.e_min_m) / h).floor().min((cols - 1) as f64);
                if jhi < jlo {
                    continue;
                }
                (jlo as usize, jhi as usize)
            } else if (dn * sb).abs() < hw {
                (0, cols - 1)
            } else {
                continue;
            };
            for (j, slot) in row.iter_mut().enumerate().take(jhi + 1).skip(jlo) {
                let de = a.e_min_m + j as f64 * h - pe;
                let along = dn * cb + de * sb;
                let lateral = (-dn * sb + de * cb).abs();
                if let Some(kd) = keel_profile(cfg, keel, along, lateral) {
                    if kd > *slot {
                        *slot = kd;
                    }
                }
            }
        }
    }
}

/// Generate the field: level ice on every node, then each keel rasterised over the band
/// of nodes within its maximum half-width, combined by max.
///
/// Rows are independent (a node's value depends only on its own position and the draws), so
/// they are filled in up to [`GENERATE_THREADS`] bands of rows on threads of their own: the
/// same values on any number of threads (the keels combine by max, which does not depend on
/// their order). The generation is part of every run's start, inside the wall time that a
/// run's real-time factor divides by.
pub fn generate(cfg: &IceConfig) -> Result<GeneratedIce, IceError> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, GENERATE_THREADS);
    generate_on(cfg, threads)
}

/// [`generate`] on `threads` threads (at least one).
fn generate_on(cfg: &IceConfig, threads: usize) -> Result<GeneratedIce, IceError> {
    let draws = draw(cfg)?;
    let a = &cfg.area;
    let h = cfg.grid_spacing_m;
    let rows = ((a.n_max_m - a.n_min_m) / h + 1e-9).floor() as usize + 1;
    let cols = ((a.e_max_m - a.e_min_m) / h + 1e-9).floor() as usize + 1;
    let mut d = vec![cfg.level.draft_m; rows * cols];
    // Below a hundred thousand nodes a thread costs more than it saves.
    let threads = if rows * cols < 100_000 {
        1
    } else {
        threads.max(1)
    };
    let band = rows.div_ceil(threads);
    std::thread::scope(|scope| {
        let mut bands = d.chunks_mut(band * cols).enumerate();
        let first = bands.next();
        for (b, rows_of_band) in bands {
            let draws = &draws;
            scope.spawn(move || fill_rows(cfg, draws, b * band, cols, rows_of_band));
        }
        if let Some((_, rows_of_band)) = first {
            fill_rows(cfg, &draws, 0, cols, rows_of_band);
        }
    });
    let grid = IceGrid::new(a.n_min_m, a.e_min_m, h, rows, cols, d, cfg.outside)?;
    Ok(GeneratedIce {
        field: IceField::from_grid(grid, Some(cfg.freeboard_m))?,
        draws,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ice::IceSource;

    fn drafts(g: &GeneratedIce) -> Vec<u64> {
        match g.field.source() {
            IceSource::Grid(grid) => grid.drafts().iter().map(|x| x.to_bits()).collect(),
            IceSource::Flat { .. } => panic!("a generated field is a grid"),
        }
    }

    /// The rows are independent: any number of threads (bands of odd and even length, a last
    /// band shorter than the others) gives the same bits, and every node is the pointwise
    /// formula's value (level ice with its waves, clamped, then the deepest keel) to within
    /// the angle addition's rounding.
    #[test]
    fn any_number_of_threads_gives_the_same_field_as_the_pointwise_formula() {
        let cfg = IceConfig::thesis_like(1);
        let one = generate_on(&cfg, 1).unwrap();
        let bits = drafts(&one);
        for threads in [2, 3, 7] {
            assert!(
                drafts(&generate_on(&cfg, threads).unwrap()) == bits,
                "{threads} threads"
            );
        }
        let IceSource::Grid(grid) = one.field.source() else {
            unreachable!()
        };
        let (rows, cols) = (grid.rows(), grid.cols());
        let h = cfg.grid_spacing_m;
        let mut worst = 0.0_f64;
        for i in (0..rows).step_by(37) {
            for j in (0..cols).step_by(23) {
                let n = cfg.area.n_min_m + i as f64 * h;
                let e = cfg.area.e_min_m + j as f64 * h;
                let want = one
                    .draws
                    .keels
                    .iter()
                    .filter_map(|k| keel_draft(&cfg, k, n, e))
                    .fold(level_draft(&cfg, &one.draws, n, e), f64::max);
                worst = worst.max((grid.node(i, j) - want).abs());
            }
        }
        assert!(worst < 1e-9, "largest difference {worst} m");
    }
}
