//! Numbers in the tables on stdout: fixed point for ordinary magnitudes, scientific notation
//! past them, so that γ = 10³⁰⁸ prints as `1.00000e308` and not as 309 digits, and a step of
//! 2·10⁻⁶ keeps its digits. Only the printed text; the Parquet files hold the f64 values.

/// Below this magnitude (and above 0) a number is printed in scientific notation.
pub const SMALLEST_FIXED: f64 = 1e-4;
/// From this magnitude on a number is printed in scientific notation.
pub const LARGEST_FIXED: f64 = 1e9;

/// `x` with `decimals` decimals (`format!("{x:.decimals$}")`, today's text) when x is 0, not
/// finite, or 10⁻⁴ ≤ |x| < 10⁹; otherwise in scientific notation with `decimals` significant
/// digits (at least 1): `2.00000e-6` for 2·10⁻⁶ at 6 decimals.
pub fn number(x: f64, decimals: usize) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (SMALLEST_FIXED..LARGEST_FIXED).contains(&a) {
        format!("{x:.decimals$}")
    } else {
        format!("{x:.*e}", decimals.saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn ordinary_magnitudes_print_as_before_and_extreme_ones_in_scientific_notation() {
        for x in [0.0, 2.0, -0.951057, 1e-4, 0.002289, 123456.5, 999_999_999.0, -3.25] {
            assert_eq!(number(x, 6), format!("{x:.6}"));
        }
        assert_eq!(number(f64::NAN, 6), "NaN");
        assert_eq!(number(f64::INFINITY, 6), "inf");
        assert_eq!(number(2e-6, 6), "2.00000e-6");
        assert_eq!(number(-1e-17, 6), "-1.00000e-17");
        assert_eq!(number(1e308, 6), "1.00000e308");
        assert_eq!(number(-2.5e9, 4), "-2.500e9");
        assert_eq!(number(1e308, 0), "1e308");
        assert!(number(f64::MAX, 6).len() < 14);
    }
}
