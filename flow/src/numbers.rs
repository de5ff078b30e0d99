//! The one formatter of printed numbers: meaningful digits, never `-0`, never a float's noise digits.

/// A number with its meaningful digits: up to six decimals, trailing zeros dropped, exponent
/// notation when very small or large (`3000.030000300003` prints `3000.03`, `-0.0` prints `0`).
pub fn num(v: f64) -> String {
    avc_design::spec::num_text(v)
}

/// `v` with `decimals` decimals (a table column); a value that rounds to zero prints without a sign.
pub fn fixed(v: f64, decimals: usize) -> String {
    unsigned_zero(format!("{v:.decimals$}"))
}

/// `v` in exponent notation with `decimals` decimals; a zero prints without a sign.
pub fn sci(v: f64, decimals: usize) -> String {
    unsigned_zero(format!("{v:.decimals$e}"))
}

/// `fixed` with an explicit sign (`+0.5`, `-0.5`, `+0.0`: the imaginary part of an eigenvalue).
pub fn signed(v: f64, decimals: usize) -> String {
    let t = fixed(v, decimals);
    if t.starts_with('-') {
        t
    } else {
        format!("+{t}")
    }
}

/// Drops the minus of a printed value whose digits are all zero ("-0.00", "-0.0e0").
fn unsigned_zero(t: String) -> String {
    let mantissa = t.split(['e', 'E']).next().unwrap_or("");
    if t.starts_with('-') && mantissa.chars().all(|c| matches!(c, '-' | '0' | '.')) {
        t[1..].to_string()
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_negative_zero_and_no_noise_digits() {
        assert_eq!(num(3000.030000300003), "3000.03");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(1e308), "1e308");
        assert_eq!(fixed(-0.00001, 1), "0.0");
        assert_eq!(fixed(-0.05, 1), "-0.1");
        assert_eq!(fixed(-0.0, 4), "0.0000");
        assert_eq!(sci(-0.0, 6), "0.000000e0");
        assert_eq!(sci(-1.5e-3, 2), "-1.50e-3");
        assert_eq!(signed(-0.0, 3), "+0.000");
        assert_eq!(signed(-0.25, 2), "-0.25");
        assert_eq!(signed(0.25, 2), "+0.25");
    }
}
