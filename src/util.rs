//! Small helpers shared by the CLI and the analysis (and usable by the FMU layer): numbers as
//! people read them.

/// A number for text meant to be read, not parsed back: rounded to 12 significant digits
/// and printed in the shortest form of that value (11.799999999999999 → "11.8"), positional
/// for 1e-4 ≤ |x| < 1e15 and in exponent form otherwise; non-finite values as Rust prints
/// them. Machine-readable outputs (CSV, JSON) keep full precision instead.
pub fn display_number(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    if (1e-4..1e15).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_rounded_to_twelve_significant_digits() {
        assert_eq!(display_number(1.0 + 36.0 * 0.3), "11.8");
        assert_eq!(display_number(0.1 + 0.2), "0.3");
        assert_eq!(display_number(12.657226621066926), "12.6572266211");
        assert_eq!(display_number(2.1926554278192721e-4), "0.000219265542782");
        assert_eq!(display_number(2.58941659541707e-5), "2.58941659542e-5");
        assert_eq!(display_number(6.28e12), "6280000000000");
        assert_eq!(display_number(1e300), "1e300");
        assert_eq!(display_number(-184.0), "-184");
        assert_eq!(display_number(0.0), "0");
        assert_eq!(display_number(f64::NAN), "NaN");
    }
}
