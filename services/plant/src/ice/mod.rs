//! The sea-ice field above the vehicle: ice draft t(N, E) [m below the waterline, positive
//! down] and the snow/freeboard thickness t_s \[m\] above it; the altitude of a point at depth
//! z is a = z − t (thesis eq. 2.44 / 3.4).
//!
//! One type, [`IceField`], over pure sources ([`IceSource`]):
//! * `Flat` — a uniform draft everywhere (open water is draft 0), for manoeuvre tests;
//! * `Grid` — a regular grid of drafts with bilinear interpolation (exact at the nodes),
//!   produced by the seeded generator of deformed sea ice ([`generator`]) or parsed from the
//!   text format of [`gridfile`] (no file I/O here: parsing takes `&str`, writing returns a `String`).
//!
//! Lookups: [`IceField::draft_at`], [`IceField::gradient`], [`IceField::draft_ahead`]
//! (for a look-ahead sensor), and [`IceField::mesh`] / [`IceField::sample_mesh`] to sample the
//! field onto a coarse grid for the viewer. Leaving a grid is a typed error naming the
//! position ([`IceError::OutsideMap`]), unless the grid says `outside = open_water`, in which
//! case the draft there is 0.
//!
//! Ice drift is handled by the plant: it looks up draft₀(N − v_N t, E − v_E t).

pub mod generator;
pub mod gridfile;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What a grid returns outside its extent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutsidePolicy {
    /// Leaving the map is an error naming the position.
    Error,
    /// Outside the map there is open water: draft 0, gradient 0.
    OpenWater,
}

/// Rectangle in NED covered by a grid \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extent {
    /// Southern edge N \[m\].
    pub n_min_m: f64,
    /// Northern edge N \[m\].
    pub n_max_m: f64,
    /// Western edge E \[m\].
    pub e_min_m: f64,
    /// Eastern edge E \[m\].
    pub e_max_m: f64,
}

/// Errors of the ice field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IceError {
    /// A lookup left the map (and the map does not declare open water outside).
    #[error(
        "position N = {n_m:.3} m, E = {e_m:.3} m is outside the ice map (N {:.1}..{:.1} m, E {:.1}..{:.1} m): enlarge the map or declare `outside = open_water`",
        extent.n_min_m, extent.n_max_m, extent.e_min_m, extent.e_max_m
    )]
    OutsideMap {
        /// North \[m\] of the lookup.
        n_m: f64,
        /// East \[m\] of the lookup.
        e_m: f64,
        /// The map's extent.
        extent: Extent,
    },
    /// A lookup at a non-finite position.
    #[error("ice lookup at a non-finite position N = {n_m}, E = {e_m}")]
    NonFinitePosition {
        /// North \[m\].
        n_m: f64,
        /// East \[m\].
        e_m: f64,
    },
    /// The grid text could not be parsed.
    #[error("ice grid, line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A parameter out of range (grid construction, generator config).
    #[error("{field} = {value}: expected {expected}")]
    Invalid {
        /// Field name.
        field: String,
        /// Offending value.
        value: String,
        /// Allowed range and unit.
        expected: String,
    },
    /// The operation needs a gridded field.
    #[error("a flat ice field has no grid to write or sample by its extent")]
    NotAGrid,
}

pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl ToString,
    expected: impl Into<String>,
) -> IceError {
    IceError::Invalid {
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// A regular grid of ice drafts. Node (i, j) is at N = origin_n + i·spacing,
/// E = origin_e + j·spacing; drafts are stored row-major (row i = one N, along E).
#[derive(Debug, Clone, PartialEq)]
pub struct IceGrid {
    origin_n_m: f64,
    origin_e_m: f64,
    spacing_m: f64,
    rows: usize,
    cols: usize,
    draft_m: Vec<f64>,
    outside: OutsidePolicy,
    /// 1 / `spacing_m` when that is exact ([`exact_recip`]), for the lookups.
    inv_spacing_m: Option<f64>,
    /// (rows − 1) and (cols − 1) as f64, the largest fractional indices.
    last_row: f64,
    last_col: f64,
}

/// A located position inside a grid cell.
#[derive(Debug, Clone, Copy)]
struct Cell {
    i: usize,
    j: usize,
    tx: f64,
    ty: f64,
}

impl IceGrid {
    /// A grid; needs ≥ 2 rows and columns, a positive spacing, `rows·cols` finite,
    /// non-negative drafts.
    pub fn new(
        origin_n_m: f64,
        origin_e_m: f64,
        spacing_m: f64,
        rows: usize,
        cols: usize,
        draft_m: Vec<f64>,
        outside: OutsidePolicy,
    ) -> Result<Self, IceError> {
        if !origin_n_m.is_finite() {
            return Err(invalid("origin_n_m", origin_n_m, "a finite number (m)"));
        }
        if !origin_e_m.is_finite() {
            return Err(invalid("origin_e_m", origin_e_m, "a finite number (m)"));
        }
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(invalid("spacing_m", spacing_m, "> 0 m"));
        }
        if rows < 2 {
            return Err(invalid("rows", rows, ">= 2"));
        }
        if cols < 2 {
            return Err(invalid("cols", cols, ">= 2"));
        }
        if draft_m.len() != rows * cols {
            return Err(invalid(
                "drafts",
                format!("{} values", draft_m.len()),
                format!("rows * cols = {} values", rows * cols),
            ));
        }
        // The whole grid in one pass without a branch a node first (`0 ≤ x < ∞` is finite and
        // ≥ 0, NaN fails it), the index only on a fault: 18 instructions a node against the
        // search's 29 (`callgrind`, the thesis field).
        let valid = |x: &f64| (*x >= 0.0) & (*x < f64::INFINITY);
        if !draft_m.iter().fold(true, |ok, x| ok & valid(x)) {
            let (k, x) = draft_m
                .iter()
                .enumerate()
                .find(|(_, x)| !valid(x))
                .expect("a value that is not valid");
            return Err(invalid(
                format!("draft[row {}][col {}]", k / cols, k % cols),
                x,
                ">= 0 m (draft below the waterline)",
            ));
        }
        Ok(Self {
            origin_n_m,
            origin_e_m,
            spacing_m,
            rows,
            cols,
            draft_m,
            outside,
            inv_spacing_m: exact_recip(spacing_m),
            last_row: (rows - 1) as f64,
            last_col: (cols - 1) as f64,
        })
    }

    /// N of row 0 \[m\].
    pub fn origin_n_m(&self) -> f64 {
        self.origin_n_m
    }
    /// E of column 0 \[m\].
    pub fn origin_e_m(&self) -> f64 {
        self.origin_e_m
    }
    /// Node spacing \[m\].
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }
    /// Number of rows (along N).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns (along E).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Row-major drafts \[m\].
    pub fn drafts(&self) -> &[f64] {
        &self.draft_m
    }
    /// What lookups outside return.
    pub fn outside(&self) -> OutsidePolicy {
        self.outside
    }
    /// Draft at node (i, j) \[m\].
    pub fn node(&self, i: usize, j: usize) -> f64 {
        self.draft_m[i * self.cols + j]
    }
    /// The rectangle covered by the nodes.
    pub fn extent(&self) -> Extent {
        Extent {
            n_min_m: self.origin_n_m,
            n_max_m: self.origin_n_m + (self.rows - 1) as f64 * self.spacing_m,
            e_min_m: self.origin_e_m,
            e_max_m: self.origin_e_m + (self.cols - 1) as f64 * self.spacing_m,
        }
    }

    /// Fractional index along one axis, snapped to the node within 1e-9 of a cell so that
    /// lookups at node coordinates are exact; `None` outside [0, count − 1].
    ///
    /// Bit-for-bit the same as `f = (x − origin) / h; r = f.round(); …; i = f.floor()`, without
    /// the calls into libm that `round` and `floor` are on the x86-64 baseline (no SSE4.1):
    /// the division is a multiplication when 1/h is an exact power of two ([`exact_recip`]:
    /// both give the correctly rounded value of the same real number), rounding goes through
    /// [`round_half_away`], and `f as usize` is `floor` for the f ≥ 0 that pass the range test.
    /// `last` is `(count − 1) as f64`, cached by the grid.
    fn axis(
        x: f64,
        origin: f64,
        h: f64,
        inv_h: Option<f64>,
        count: usize,
        last: f64,
    ) -> Option<(usize, f64)> {
        let mut f = match inv_h {
            Some(s) => (x - origin) * s,
            None => (x - origin) / h,
        };
        let r = round_half_away(f);
        if (f - r).abs() < 1e-9 {
            f = r;
        }
        if !(0.0..=last).contains(&f) {
            return None;
        }
        // 0 ≤ f ≤ count − 1 < 2⁶³: truncation through i64 is floor and cheaper than `as usize`.
        let i = (f as i64 as usize).min(count - 2);
        Some((i, f - i as f64))
    }

    fn locate(&self, n: f64, e: f64) -> Option<Cell> {
        let (h, inv_h) = (self.spacing_m, self.inv_spacing_m);
        let (i, tx) = Self::axis(n, self.origin_n_m, h, inv_h, self.rows, self.last_row)?;
        let (j, ty) = Self::axis(e, self.origin_e_m, h, inv_h, self.cols, self.last_col)?;
        Some(Cell { i, j, tx, ty })
    }

    fn corners(&self, c: &Cell) -> [f64; 4] {
        let k = c.i * self.cols + c.j;
        [
            self.draft_m[k],
            self.draft_m[k + self.cols],
            self.draft_m[k + 1],
            self.draft_m[k + self.cols + 1],
        ]
    }

    fn outside_err(&self, n: f64, e: f64) -> IceError {
        IceError::OutsideMap {
            n_m: n,
            e_m: e,
            extent: self.extent(),
        }
    }

    /// Bilinear draft \[m\]: weights (1−tx)(1−ty), tx(1−ty), (1−tx)ty, tx·ty on the four nodes
    /// (tx along N, ty along E), so a node's value is returned exactly.
    pub fn draft_at(&self, n: f64, e: f64) -> Result<f64, IceError> {
        match self.locate(n, e) {
            Some(c) => {
                let [z00, z10, z01, z11] = self.corners(&c);
                let (tx, ty) = (c.tx, c.ty);
                Ok((1.0 - tx) * (1.0 - ty) * z00
                    + tx * (1.0 - ty) * z10
                    + (1.0 - tx) * ty * z01
                    + tx * ty * z11)
            }
            None => match self.outside {
                OutsidePolicy::OpenWater => Ok(0.0),
                OutsidePolicy::Error => Err(self.outside_err(n, e)),
            },
        }
    }

    /// Gradient [∂t/∂N, ∂t/∂E] of the bilinear interpolant [m/m] (cell containing the point;
    /// on a cell edge the cell to the north/east of the lower index).
    pub fn gradient(&self, n: f64, e: f64) -> Result<[f64; 2], IceError> {
        match self.locate(n, e) {
            Some(c) => {
                let [z00, z10, z01, z11] = self.corners(&c);
                let h = self.spacing_m;
                let (tx, ty) = (c.tx, c.ty);
                Ok([
                    ((1.0 - ty) * (z10 - z00) + ty * (z11 - z01)) / h,
                    ((1.0 - tx) * (z01 - z00) + tx * (z11 - z10)) / h,
                ])
            }
            None => match self.outside {
                OutsidePolicy::OpenWater => Ok([0.0, 0.0]),
                OutsidePolicy::Error => Err(self.outside_err(n, e)),
            },
        }
    }
}

/// 1/h when h is a power of two whose reciprocal is a normal number (then x / h and x · (1/h)
/// are the correctly rounded values of the same real number, so they are bit-identical);
/// `None` otherwise (divide).
fn exact_recip(h: f64) -> Option<f64> {
    const MANTISSA: u64 = (1 << 52) - 1;
    let r = 1.0 / h;
    (h.is_normal() && h.to_bits() & MANTISSA == 0 && r.is_normal()).then_some(r)
}

/// `f.round()` (half away from zero, sign kept: round(−0.3) = −0) without a libm call for
/// |f| < 2⁵², where `f as i64` truncates exactly and f − trunc(f) and trunc(f) ± 1 are exact;
/// larger (or non-finite) values go to `round`.
fn round_half_away(f: f64) -> f64 {
    if f.abs() < 4_503_599_627_370_496.0 {
        let t = f as i64 as f64;
        let d = f - t;
        let r = if d >= 0.5 {
            t + 1.0
        } else if d <= -0.5 {
            t - 1.0
        } else {
            t
        };
        r.copysign(f)
    } else {
        f.round()
    }
}

/// Where the drafts come from.
#[derive(Debug, Clone, PartialEq)]
pub enum IceSource {
    /// The same draft everywhere \[m\] (0 = open water).
    Flat {
        /// Draft \[m\].
        draft_m: f64,
    },
    /// Gridded drafts with bilinear interpolation.
    Grid(IceGrid),
}

/// The ice field: drafts plus the snow/freeboard thickness t_s (thesis Table 4.1 uses
/// t_s = 0.1 m), which is `None` when the source does not say.
#[derive(Debug, Clone, PartialEq)]
pub struct IceField {
    source: IceSource,
    freeboard_m: Option<f64>,
}

/// A sampled, regular mesh of the field for the viewer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IceMesh {
    /// N of row 0 \[m\].
    pub origin_n_m: f64,
    /// E of column 0 \[m\].
    pub origin_e_m: f64,
    /// Spacing \[m\].
    pub spacing_m: f64,
    /// Rows (along N).
    pub rows: usize,
    /// Columns (along E).
    pub cols: usize,
    /// Row-major drafts \[m\].
    pub draft_m: Vec<f64>,
}

impl IceMesh {
    /// Vertices in NED \[m\]: (N, E, D = draft), row-major (the ice underside).
    pub fn vertices_ned(&self) -> Vec<[f64; 3]> {
        let mut v = Vec::with_capacity(self.rows * self.cols);
        for i in 0..self.rows {
            for j in 0..self.cols {
                v.push([
                    self.origin_n_m + i as f64 * self.spacing_m,
                    self.origin_e_m + j as f64 * self.spacing_m,
                    self.draft_m[i * self.cols + j],
                ]);
            }
        }
        v
    }

    /// Two triangles per cell, indices into [`IceMesh::vertices_ned`].
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut t = Vec::with_capacity(2 * (self.rows - 1) * (self.cols - 1));
        let c = self.cols as u32;
        for i in 0..(self.rows as u32 - 1) {
            for j in 0..(c - 1) {
                let a = i * c + j;
                t.push([a, a + c, a + 1]);
                t.push([a + 1, a + c, a + c + 1]);
            }
        }
        t
    }
}

impl IceField {
    /// A uniform draft `draft_m` ≥ 0 everywhere (0 = open water).
    pub fn flat(draft_m: f64, freeboard_m: Option<f64>) -> Result<Self, IceError> {
        if !(draft_m.is_finite() && draft_m >= 0.0) {
            return Err(invalid("draft_m", draft_m, ">= 0 m"));
        }
        check_freeboard(freeboard_m)?;
        Ok(Self {
            source: IceSource::Flat { draft_m },
            freeboard_m,
        })
    }

    /// Open water everywhere (draft 0, no freeboard).
    pub fn open_water() -> Self {
        Self {
            source: IceSource::Flat { draft_m: 0.0 },
            freeboard_m: None,
        }
    }

    /// A gridded field.
    pub fn from_grid(grid: IceGrid, freeboard_m: Option<f64>) -> Result<Self, IceError> {
        check_freeboard(freeboard_m)?;
        Ok(Self {
            source: IceSource::Grid(grid),
            freeboard_m,
        })
    }

    /// Parse the text grid format of [`gridfile`].
    pub fn parse_grid(text: &str) -> Result<Self, IceError> {
        gridfile::parse(text)
    }

    /// Write the field in the text grid format of [`gridfile`] (round-trips exactly).
    pub fn to_grid_text(&self) -> Result<String, IceError> {
        match &self.source {
            IceSource::Grid(g) => Ok(gridfile::write(g, self.freeboard_m)),
            IceSource::Flat { .. } => Err(IceError::NotAGrid),
        }
    }

    /// The source.
    pub fn source(&self) -> &IceSource {
        &self.source
    }

    /// Snow/freeboard thickness t_s \[m\], if known.
    pub fn freeboard_m(&self) -> Option<f64> {
        self.freeboard_m
    }

    /// Extent of a gridded field (`None` for a flat field: unbounded).
    pub fn extent(&self) -> Option<Extent> {
        match &self.source {
            IceSource::Grid(g) => Some(g.extent()),
            IceSource::Flat { .. } => None,
        }
    }

    /// Ice draft t(N, E) [m, positive down].
    pub fn draft_at(&self, n_m: f64, e_m: f64) -> Result<f64, IceError> {
        if !(n_m.is_finite() && e_m.is_finite()) {
            return Err(IceError::NonFinitePosition { n_m, e_m });
        }
        match &self.source {
            IceSource::Flat { draft_m } => Ok(*draft_m),
            IceSource::Grid(g) => g.draft_at(n_m, e_m),
        }
    }

    /// Gradient [∂t/∂N, ∂t/∂E] [m/m].
    pub fn gradient(&self, n_m: f64, e_m: f64) -> Result<[f64; 2], IceError> {
        if !(n_m.is_finite() && e_m.is_finite()) {
            return Err(IceError::NonFinitePosition { n_m, e_m });
        }
        match &self.source {
            IceSource::Flat { .. } => Ok([0.0, 0.0]),
            IceSource::Grid(g) => g.gradient(n_m, e_m),
        }
    }

    /// Draft `distance_m` ahead of (N, E) along the horizontal heading ψ \[rad\]:
    /// t(N + d cos ψ, E + d sin ψ).
    pub fn draft_ahead(
        &self,
        n_m: f64,
        e_m: f64,
        heading_rad: f64,
        distance_m: f64,
    ) -> Result<f64, IceError> {
        let (s, c) = heading_rad.sin_cos();
        self.draft_at(n_m + distance_m * c, e_m + distance_m * s)
    }

    /// Sample the field on a regular mesh (row i at N = origin_n + i·spacing).
    pub fn sample_mesh(
        &self,
        origin_n_m: f64,
        origin_e_m: f64,
        spacing_m: f64,
        rows: usize,
        cols: usize,
    ) -> Result<IceMesh, IceError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(invalid("spacing_m", spacing_m, "> 0 m"));
        }
        if rows < 2 || cols < 2 {
            return Err(invalid(
                "rows x cols",
                format!("{rows} x {cols}"),
                "at least 2 x 2",
            ));
        }
        let mut draft_m = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                draft_m.push(self.draft_at(
                    origin_n_m + i as f64 * spacing_m,
                    origin_e_m + j as f64 * spacing_m,
                )?);
            }
        }
        Ok(IceMesh {
            origin_n_m,
            origin_e_m,
            spacing_m,
            rows,
            cols,
            draft_m,
        })
    }

    /// Sample a gridded field over its whole extent at about `spacing_m` (rounded so the mesh
    /// spans the extent exactly).
    pub fn mesh(&self, spacing_m: f64) -> Result<IceMesh, IceError> {
        let ext = self.extent().ok_or(IceError::NotAGrid)?;
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(invalid("spacing_m", spacing_m, "> 0 m"));
        }
        let ln = ext.n_max_m - ext.n_min_m;
        let le = ext.e_max_m - ext.e_min_m;
        let cells = ((ln.max(le) / spacing_m).round() as usize).max(1);
        let h = ln.max(le) / cells as f64;
        let rows = ((ln / h).round() as usize).max(1) + 1;
        let cols = ((le / h).round() as usize).max(1) + 1;
        let mut m = self.sample_mesh(ext.n_min_m, ext.e_min_m, h, rows, cols);
        if m.is_err() {
            // Rounding may put the last row a hair outside: clamp the last node onto the edge.
            let mut draft_m = Vec::with_capacity(rows * cols);
            for i in 0..rows {
                for j in 0..cols {
                    let n = (ext.n_min_m + i as f64 * h).min(ext.n_max_m);
                    let e = (ext.e_min_m + j as f64 * h).min(ext.e_max_m);
                    draft_m.push(self.draft_at(n, e)?);
                }
            }
            m = Ok(IceMesh {
                origin_n_m: ext.n_min_m,
                origin_e_m: ext.e_min_m,
                spacing_m: h,
                rows,
                cols,
                draft_m,
            });
        }
        m
    }
}

fn check_freeboard(freeboard_m: Option<f64>) -> Result<(), IceError> {
    match freeboard_m {
        Some(f) if !(f.is_finite() && f >= 0.0) => Err(invalid("freeboard_m", f, ">= 0 m")),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(outside: OutsidePolicy) -> IceGrid {
        // 3 x 4 nodes, spacing 2 m, origin (10, -4): draft = 1 + 0.5 i + 0.25 j (+ a bump).
        let mut d = Vec::new();
        for i in 0..3 {
            for j in 0..4 {
                d.push(
                    1.0 + 0.5 * i as f64
                        + 0.25 * j as f64
                        + if (i, j) == (1, 2) { 1.0 } else { 0.0 },
                );
            }
        }
        IceGrid::new(10.0, -4.0, 2.0, 3, 4, d, outside).unwrap()
    }

    /// A draft that is not finite or is negative is refused, naming the first such node; zero
    /// and −0 are drafts (open water).
    #[test]
    fn a_draft_that_is_not_finite_and_non_negative_is_refused_at_its_node() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e-300, -2.0] {
            let mut d = vec![1.0; 12];
            d[6] = bad;
            d[9] = bad;
            match IceGrid::new(0.0, 0.0, 1.0, 3, 4, d, OutsidePolicy::Error) {
                Err(IceError::Invalid { field, .. }) => {
                    assert_eq!(field, "draft[row 1][col 2]", "{bad}")
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
        let mut d = vec![1.0; 12];
        d[0] = 0.0;
        d[11] = -0.0;
        assert!(IceGrid::new(0.0, 0.0, 1.0, 3, 4, d, OutsidePolicy::Error).is_ok());
    }

    /// The axis lookup as first written (divide, `round`, `floor`): the reference that
    /// [`IceGrid::axis`] must reproduce bit for bit.
    fn axis_reference(x: f64, origin: f64, h: f64, count: usize) -> Option<(usize, f64)> {
        let mut f = (x - origin) / h;
        let r = f.round();
        if (f - r).abs() < 1e-9 {
            f = r;
        }
        let last = (count - 1) as f64;
        if !(0.0..=last).contains(&f) {
            return None;
        }
        let i = (f.floor() as usize).min(count - 2);
        Some((i, f - i as f64))
    }

    /// Values around the awkward places: zeros of both signs, halves, near-integers within
    /// and beyond the 1e-9 snap, 2⁵² and beyond, non-finite, and a deterministic scatter.
    fn awkward_values() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            -4_503_599_627_370_497.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE * 0.5,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for k in -40..=840 {
            let n = f64::from(k) * 0.5;
            for d in [0.0, 1e-10, -1e-10, 9.9e-10, 1.1e-9, 1e-12, 0.25, 0.5, 0.75] {
                v.push(n + d);
                v.push(n - d);
            }
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..20_000 {
            x = crate::rng::splitmix64(x);
            v.push((x >> 11) as f64 / (1u64 << 53) as f64 * 500.0 - 75.0);
        }
        v
    }

    #[test]
    fn round_half_away_is_round_bit_for_bit() {
        for f in awkward_values() {
            let (a, b) = (round_half_away(f), f.round());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{f:e}: {a:e} vs {b:e}"
            );
        }
    }

    /// The lookup's axis (multiplication by an exact 1/h, no libm) equals the reference, bits
    /// of the fraction included, for power-of-two spacings (multiply) and others (divide).
    #[test]
    fn axis_matches_reference_bit_for_bit() {
        for (origin, h) in [
            (-50.0, 0.5),
            (10.0, 2.0),
            (-4.0, 0.3),
            (0.0, 1.0),
            (3.0, 0.125),
        ] {
            let inv_h = exact_recip(h);
            assert_eq!(inv_h.is_some(), h != 0.3, "h = {h}");
            for x in awkward_values() {
                let x = origin + x * h;
                for count in [2, 3, 801] {
                    let a = IceGrid::axis(x, origin, h, inv_h, count, (count - 1) as f64);
                    let b = axis_reference(x, origin, h, count);
                    assert_eq!(
                        a.map(|(i, t)| (i, t.to_bits())),
                        b.map(|(i, t)| (i, t.to_bits())),
                        "x = {x:e}, origin {origin}, h {h}, count {count}"
                    );
                }
            }
        }
    }

    /// Bilinear interpolation returns node values exactly at every node.
    #[test]
    fn exact_at_nodes() {
        let g = grid(OutsidePolicy::Error);
        for i in 0..3 {
            for j in 0..4 {
                let n = 10.0 + 2.0 * i as f64;
                let e = -4.0 + 2.0 * j as f64;
                assert_eq!(g.draft_at(n, e).unwrap(), g.node(i, j));
            }
        }
    }

    /// On a plane t = 1 + 0.25 (N−10) + 0.125 (E+4) (no bump cell), bilinear is exact everywhere
    /// and the gradient is [0.25, 0.125].
    #[test]
    fn plane_interpolation_and_gradient() {
        let g = grid(OutsidePolicy::Error);
        let (n, e) = (10.7, -3.1); // cell (0, 0), away from the bump
        let want = 1.0 + 0.25 * (n - 10.0) + 0.125 * (e + 4.0);
        assert!((g.draft_at(n, e).unwrap() - want).abs() < 1e-12);
        let gr = g.gradient(n, e).unwrap();
        assert!((gr[0] - 0.25).abs() < 1e-12 && (gr[1] - 0.125).abs() < 1e-12);
    }

    #[test]
    fn outside_policies() {
        let g = grid(OutsidePolicy::Error);
        let err = g.draft_at(9.0, 0.0).unwrap_err();
        assert!(matches!(err, IceError::OutsideMap { n_m, .. } if n_m == 9.0));
        assert!(err.to_string().contains("N = 9.000 m"));
        let g = grid(OutsidePolicy::OpenWater);
        assert_eq!(g.draft_at(9.0, 0.0).unwrap(), 0.0);
        assert_eq!(g.gradient(100.0, 0.0).unwrap(), [0.0, 0.0]);
    }

    #[test]
    fn draft_ahead_and_mesh() {
        let f = IceField::from_grid(grid(OutsidePolicy::Error), Some(0.1)).unwrap();
        let a = f
            .draft_ahead(10.0, -4.0, std::f64::consts::FRAC_PI_2, 2.0)
            .unwrap();
        assert_eq!(a, f.draft_at(10.0, -2.0).unwrap());
        let m = f.mesh(1.0).unwrap();
        assert_eq!((m.rows, m.cols), (5, 7));
        assert_eq!(m.vertices_ned().len(), 35);
        assert_eq!(m.triangles().len(), 2 * 4 * 6);
        assert_eq!(m.draft_m[2 * 7 + 4], f.draft_at(12.0, 0.0).unwrap());
        assert!(IceField::open_water().mesh(1.0).is_err());
    }
}
