//! Text format for gridded ice drafts (`*.ice.txt`), parsed from `&str` and written to a
//! `String` (no file I/O in the core).
//!
//! ```text
//! # floe ice draft grid          <- '#' starts a comment (whole line or after a value)
//! format = floe-ice-grid/1       <- optional; if present must be exactly this
//! origin_n_m = -50               <- N of row 0 \[m\]
//! origin_e_m = -50               <- E of column 0 \[m\]
//! spacing_m = 0.5                <- node spacing \[m\], the same along N and E
//! rows = 801                     <- number of rows (along N), >= 2
//! cols = 801                     <- number of columns (along E), >= 2
//! units = m                      <- drafts in metres below the waterline (only `m`)
//! outside = error                <- optional: `error` (default) | `open_water` (draft 0 outside)
//! freeboard_m = 0.1              <- optional: snow/freeboard thickness t_s \[m\]
//! data                           <- ends the header
//! 2.9 3.0 3.1 ...                <- row 0 (N = origin_n_m), `cols` values, E increasing
//! ...                            <- `rows` rows, N increasing
//! ```
//!
//! Header keys are `key = value`, each at most once; unknown keys are errors. Values are
//! separated by whitespace; every draft must be finite and ≥ 0. Node (i, j) is at
//! N = origin_n_m + i·spacing_m, E = origin_e_m + j·spacing_m; lookups between nodes are
//! bilinear (exact at the nodes). The writer prints every number with Rust's shortest
//! round-trip representation, so `parse(write(g)) == g` bit for bit.

use std::fmt::Write as _;

use super::{IceError, IceField, IceGrid, OutsidePolicy};

/// The `format` value this module reads and writes.
pub const FORMAT: &str = "floe-ice-grid/1";

fn perr(line: usize, message: impl Into<String>) -> IceError {
    IceError::Parse {
        line,
        message: message.into(),
    }
}

/// Parse a grid (see the module doc for the format).
pub fn parse(text: &str) -> Result<IceField, IceError> {
    let mut origin_n: Option<f64> = None;
    let mut origin_e: Option<f64> = None;
    let mut spacing: Option<f64> = None;
    let mut rows: Option<usize> = None;
    let mut cols: Option<usize> = None;
    let mut units: Option<String> = None;
    let mut outside: Option<OutsidePolicy> = None;
    let mut freeboard: Option<f64> = None;
    let mut format_seen = false;

    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    let mut data_line = None;
    for (ln, raw) in lines.by_ref() {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        if line == "data" {
            data_line = Some(ln);
            break;
        }
        let (key, value) = line.split_once('=').ok_or_else(|| {
            perr(
                ln,
                format!("expected `key = value` or `data`, found `{line}`"),
            )
        })?;
        let (key, value) = (key.trim(), value.trim());
        let dup = || perr(ln, format!("`{key}` given twice"));
        match key {
            "format" => {
                if format_seen {
                    return Err(dup());
                }
                if value != FORMAT {
                    return Err(perr(ln, format!("format = `{value}`: expected `{FORMAT}`")));
                }
                format_seen = true;
            }
            "origin_n_m" => set(&mut origin_n, num(ln, key, value)?).map_err(|_| dup())?,
            "origin_e_m" => set(&mut origin_e, num(ln, key, value)?).map_err(|_| dup())?,
            "spacing_m" => set(&mut spacing, num(ln, key, value)?).map_err(|_| dup())?,
            "rows" => set(&mut rows, int(ln, key, value)?).map_err(|_| dup())?,
            "cols" => set(&mut cols, int(ln, key, value)?).map_err(|_| dup())?,
            "units" => set(&mut units, value.to_string()).map_err(|_| dup())?,
            "freeboard_m" => set(&mut freeboard, num(ln, key, value)?).map_err(|_| dup())?,
            "outside" => {
                let p = match value {
                    "error" => OutsidePolicy::Error,
                    "open_water" => OutsidePolicy::OpenWater,
                    _ => {
                        return Err(perr(
                            ln,
                            format!("outside = `{value}`: expected `error` or `open_water`"),
                        ))
                    }
                };
                set(&mut outside, p).map_err(|_| dup())?
            }
            _ => {
                return Err(perr(
                    ln,
                    format!(
                        "unknown header key `{key}` (known: format, origin_n_m, origin_e_m, spacing_m, rows, cols, units, outside, freeboard_m)"
                    ),
                ))
            }
        }
    }
    let data_line = data_line.ok_or_else(|| {
        perr(
            text.lines().count().max(1),
            "missing `data` line after the header",
        )
    })?;
    let need = |name: &str| {
        perr(
            data_line,
            format!("header key `{name}` missing before `data`"),
        )
    };
    let origin_n = origin_n.ok_or_else(|| need("origin_n_m"))?;
    let origin_e = origin_e.ok_or_else(|| need("origin_e_m"))?;
    let spacing = spacing.ok_or_else(|| need("spacing_m"))?;
    let rows = rows.ok_or_else(|| need("rows"))?;
    let cols = cols.ok_or_else(|| need("cols"))?;
    let units = units.ok_or_else(|| need("units"))?;
    if units != "m" {
        return Err(perr(
            data_line,
            format!("units = `{units}`: only `m` is supported"),
        ));
    }
    if rows < 2 || cols < 2 {
        return Err(perr(
            data_line,
            format!("rows = {rows}, cols = {cols}: expected at least 2 each"),
        ));
    }

    let mut drafts = Vec::with_capacity(rows.saturating_mul(cols).min(1 << 26));
    let mut row = 0usize;
    for (ln, raw) in lines {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        if row == rows {
            return Err(perr(ln, format!("more than rows = {rows} data rows")));
        }
        let before = drafts.len();
        for tok in line.split_whitespace() {
            let x: f64 = tok
                .parse()
                .map_err(|_| perr(ln, format!("`{tok}` is not a number (row {row})")))?;
            if !(x.is_finite() && x >= 0.0) {
                return Err(perr(
                    ln,
                    format!("draft {x} in row {row}: expected a finite value >= 0 m"),
                ));
            }
            drafts.push(x);
        }
        let got = drafts.len() - before;
        if got != cols {
            return Err(perr(
                ln,
                format!("row {row} has {got} values: expected cols = {cols}"),
            ));
        }
        row += 1;
    }
    if row != rows {
        return Err(perr(
            text.lines().count(),
            format!("{row} data rows: expected rows = {rows}"),
        ));
    }
    let grid = IceGrid::new(
        origin_n,
        origin_e,
        spacing,
        rows,
        cols,
        drafts,
        outside.unwrap_or(OutsidePolicy::Error),
    )?;
    IceField::from_grid(grid, freeboard)
}

/// Write a grid (and optional freeboard) in the format above.
pub fn write(g: &IceGrid, freeboard_m: Option<f64>) -> String {
    let mut s = String::with_capacity(g.rows() * g.cols() * 8 + 256);
    let _ = writeln!(
        s,
        "# floe ice draft grid: drafts in metres below the waterline, positive down"
    );
    let _ = writeln!(
        s,
        "# row i: N = origin_n_m + i*spacing_m; column j: E = origin_e_m + j*spacing_m"
    );
    let _ = writeln!(s, "format = {FORMAT}");
    let _ = writeln!(s, "origin_n_m = {}", g.origin_n_m());
    let _ = writeln!(s, "origin_e_m = {}", g.origin_e_m());
    let _ = writeln!(s, "spacing_m = {}", g.spacing_m());
    let _ = writeln!(s, "rows = {}", g.rows());
    let _ = writeln!(s, "cols = {}", g.cols());
    let _ = writeln!(s, "units = m");
    let _ = writeln!(
        s,
        "outside = {}",
        match g.outside() {
            OutsidePolicy::Error => "error",
            OutsidePolicy::OpenWater => "open_water",
        }
    );
    if let Some(f) = freeboard_m {
        let _ = writeln!(s, "freeboard_m = {f}");
    }
    let _ = writeln!(s, "data");
    for i in 0..g.rows() {
        for j in 0..g.cols() {
            if j > 0 {
                s.push(' ');
            }
            let _ = write!(s, "{}", g.node(i, j));
        }
        s.push('\n');
    }
    s
}

fn strip_comment(line: &str) -> &str {
    match line.find('#') {
        Some(k) => &line[..k],
        None => line,
    }
}

fn set<T>(slot: &mut Option<T>, v: T) -> Result<(), ()> {
    if slot.is_some() {
        return Err(());
    }
    *slot = Some(v);
    Ok(())
}

fn num(ln: usize, key: &str, value: &str) -> Result<f64, IceError> {
    value
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| perr(ln, format!("{key} = `{value}`: expected a finite number")))
}

fn int(ln: usize, key: &str, value: &str) -> Result<usize, IceError> {
    value.parse::<usize>().map_err(|_| {
        perr(
            ln,
            format!("{key} = `{value}`: expected a non-negative integer"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "# test grid\n\
        origin_n_m = 0\norigin_e_m = 10\nspacing_m = 1\nrows = 2\ncols = 3\nunits = m\n\
        outside = open_water   # open water outside\ndata\n1 2 3\n4 5 6.5\n";

    #[test]
    fn parse_small_grid() {
        let f = parse(SMALL).unwrap();
        assert_eq!(f.draft_at(1.0, 12.0).unwrap(), 6.5);
        assert_eq!(
            f.draft_at(0.5, 10.5).unwrap(),
            0.25 * (1.0 + 2.0 + 4.0 + 5.0)
        );
        assert_eq!(f.draft_at(-1.0, 10.0).unwrap(), 0.0);
        assert_eq!(f.freeboard_m(), None);
    }

    /// Each malformed input names the line and what was expected.
    #[test]
    fn parse_errors() {
        let cases: [(&str, usize, &str); 6] = [
            ("origin_n_m = 0\ndata\n", 2, "origin_e_m"),
            ("origin_n_m = x\n", 1, "finite number"),
            ("bogus = 1\n", 1, "unknown header key"),
            (
                "origin_n_m = 0\norigin_e_m = 0\nspacing_m = 1\nrows = 2\ncols = 2\nunits = m\ndata\n1 2\n3\n",
                9,
                "expected cols = 2",
            ),
            (
                "origin_n_m = 0\norigin_e_m = 0\nspacing_m = 1\nrows = 2\ncols = 2\nunits = cm\ndata\n",
                7,
                "only `m`",
            ),
            (
                "origin_n_m = 0\norigin_e_m = 0\nspacing_m = 1\nrows = 2\ncols = 2\nunits = m\ndata\n1 2\n3 -1\n",
                9,
                ">= 0 m",
            ),
        ];
        for (text, line, needle) in cases {
            match parse(text) {
                Err(IceError::Parse { line: l, message }) => {
                    assert_eq!(l, line, "{text:?}: {message}");
                    assert!(message.contains(needle), "{message}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }
}
