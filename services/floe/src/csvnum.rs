//! Numbers for `timeseries.csv`, fast: the text `format!("{x}")` gives, without `core::fmt`.
//!
//! A thesis run writes ≈ 50 floats per tick; formatting them through `core::fmt` (Grisu with
//! its padding and `Formatter` machinery) was 10 % of an in-process mission's CPU time (perf,
//! `floe run --in-process --no-recorder`). `zmij` (Schubfach; it replaced `ryu` here, whose
//! layout it keeps: this function then took 81 % of the instructions, callgrind of 200 s
//! in-process, 5,001 rows) finds the same shortest
//! round-trip digits (but possibly on ties) and, for the magnitudes a run writes, the same
//! layout (but for an integer's `.0`); the rest goes through `core::fmt`, so the file's bytes
//! do not change. A test compares the two on two million random floats and on the edge cases.

/// Appends `x` as `format!("{x}")` would; `x` must be finite (the CSV leaves a non-finite
/// value's cell empty before calling this).
pub fn push_f64(out: &mut String, x: f64) {
    debug_assert!(x.is_finite());
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x);
    // For 1e-5 ≤ |x| < 1e16 (and zero) zmij writes plain decimal, as `Display` does (its
    // `FIXED_DEC_EXP` is −5..=15, ryu's range), except that an integer gets a `.0` (`Display`
    // writes `1`, zmij `1.0`; a fraction's shortest digits never end in 0). Outside that range
    // zmij writes an exponent and `Display` does not: those few go through `core::fmt`.
    //
    // Both find the shortest digits that read back as `x` and, of those, the closest; they can
    // differ only on a tie, `x` exactly half-way between two such candidates, which `core::fmt`
    // rounds half up (`1000 + 2⁻¹⁴`: `Display` `…0610351563`; ryu, before zmij, wrote
    // `…0610351562`). Ties are told apart exactly, see [`may_tie`], and go through `core::fmt`.
    //
    // One pass over zmij's few bytes finds both what decides the path (an exponent) and the
    // decimals the tie test needs (`contains`, `split_once` and `strip_suffix` were three
    // scans, a quarter of the run writer's instructions).
    let b = s.as_bytes();
    let mut dot = None;
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'.' => dot = Some(i),
            b'e' => return push_display(out, x),
            _ => {}
        }
    }
    let decimals = dot.map_or(0, |d| b.len() - d - 1);
    if may_tie(x, decimals) {
        return push_display(out, x);
    }
    if decimals == 1 && b[b.len() - 1] == b'0' {
        out.push_str(&s[..s.len() - 2]);
    } else {
        out.push_str(s);
    }
}

/// `format!("{x}")` appended (the exponent and tie cases of [`push_f64`]).
#[cold]
fn push_display(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    let _ = write!(out, "{x}");
}

/// True when `x` may lie exactly half-way between two candidates of the digits zmij wrote
/// (plain decimal, `decimals` after its point). Then, with the candidates' `k` decimals, `x = c + 5·10^-(k+1)` has
/// exactly `k + 1` decimals; and a dyadic `x = M·2^E` (`M` odd, `E < 0`) has exactly `−E`. So
/// a tie needs `k + 1 = −E`, and zmij wrote `k` decimals (a candidate ending in 0 would have
/// been shorter, and then the unique answer of both). Integers (`E ≥ 0`) are exact: no tie.
fn may_tie(x: f64, decimals: usize) -> bool {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Zero or subnormal (the latter zmij writes with an exponent anyway).
        return x != 0.0;
    }
    let m = (bits & ((1 << 52) - 1)) | (1 << 52);
    let e = biased - 1075 + m.trailing_zeros() as i32;
    if e >= 0 {
        return false;
    }
    decimals as i32 + 1 == -e
}

#[cfg(test)]
mod tests {
    use super::push_f64;

    fn same(x: f64) {
        let mut s = String::new();
        push_f64(&mut s, x);
        assert_eq!(s, format!("{x}"), "bits {:#018x}", x.to_bits());
    }

    #[test]
    fn edge_cases_read_as_display_writes_them() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.04,
            1e-7,
            1.5e-7,
            123.456,
            1e15,
            1e16,
            1.2345678901234567e20,
            1e21,
            1e22,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            std::f64::consts::PI,
            1000.0,
            25_000.0,
            0.000_123,
            // Ties: ryu rounded them otherwise than `Display`; zmij may too.
            1000.0 + 1.0 / 16384.0,
            f64::from_bits(0xc316_fed6_ebaf_054d),
            f64::from_bits(0xc2d3_d1bb_0c92_a148),
        ] {
            same(x);
        }
    }

    #[test]
    fn random_floats_read_as_display_writes_them() {
        // splitmix64: every bit pattern is as likely (all exponents), and a scaled uniform
        // sample covers the magnitudes a run writes.
        let mut z = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            x ^ (x >> 31)
        };
        for _ in 0..500_000 {
            let x = f64::from_bits(next());
            if x.is_finite() {
                same(x);
            }
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            same((u - 0.5) * 10f64.powi((next() % 12) as i32 - 4));
            // Any mantissa, with a binary exponent from 2⁻¹⁸ to 2⁵¹: the fast path's range
            // and a little beyond on either side.
            let bits = next();
            let exp = 1023 - 18 + (bits >> 52) % 70;
            same(f64::from_bits((bits & 0x800f_ffff_ffff_ffff) | (exp << 52)));
            // Dyadic values with few bits (where ties live): an integer of 12 to 52 bits over
            // 2^0 … 2^59.
            let m = next() >> (12 + next() % 41);
            same(m as f64 / 2f64.powi((next() % 60) as i32));
        }
    }
}
