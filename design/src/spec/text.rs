//! Numbers, times and frequencies as the error messages and reports write them.

/// Seconds for messages: "1 µs", "1 ms", "2.5 s".
pub fn seconds_text(s: f64) -> String {
    let s = six_digits(s);
    let (v, unit) = if s >= 1.0 {
        (s, "s")
    } else if s >= 1e-3 {
        (s * 1e3, "ms")
    } else if s >= 1e-6 {
        (s * 1e6, "µs")
    } else {
        (s * 1e9, "ns")
    };
    format!("{} {unit}", num_text(v))
}

/// Hertz for messages: "1 kHz", "1 MHz".
pub fn hertz_text(hz: f64) -> String {
    let hz = six_digits(hz);
    let (v, unit) = if hz >= 1e9 {
        (hz / 1e9, "GHz")
    } else if hz >= 1e6 {
        (hz / 1e6, "MHz")
    } else if hz >= 1e3 {
        (hz / 1e3, "kHz")
    } else {
        (hz, "Hz")
    };
    format!("{} {unit}", num_text(v))
}

/// Rounded to six significant digits (so that 9.999999999999999e8 is 1e9).
fn six_digits(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// A number for messages: six decimals with trailing zeros dropped, or exponent notation
/// when it is very small or very large (so that 1e308 does not print as 309 digits).
pub fn num_text(v: f64) -> String {
    if v == 0.0 {
        return "0".into(); // never "-0"
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-3 || v.abs() >= 1e7 {
        return format!("{:e}", six_digits(v));
    }
    let t = format!("{v:.6}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}
