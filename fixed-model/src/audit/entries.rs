//! The audit's entries: one recomputed constant against the plan's word, and the report of all of them.

use super::*;
use avc_plan::{Coef, Format};
use std::fmt;

/// One audited constant.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditEntry {
    /// Plan field and index, e.g. `ao[1][2]`, `alpha_raw`.
    pub name: String,
    /// The value recomputed from the spec and design (in the units the word is stored in).
    pub value: f64,
    /// The plan's raw word (for a float constant: 0, see `used`).
    pub raw: i128,
    /// The word's format; None for an integer constant (LSB 1) or a float constant.
    pub format: Option<Format>,
    /// What the implementation uses: `raw * lsb` (or the float itself).
    pub used: f64,
    /// Weight of one LSB of the word (a float constant: one ulp of the value).
    pub lsb: f64,
    /// |used - value| in LSB.
    pub error_lsb: f64,
    /// The tolerance in LSB: 0.5 plus the float allowance (or 4 ulps for a float constant).
    pub allowed_lsb: f64,
    /// The raw word fits its format (no overflow, no saturation of the value).
    pub fits: bool,
    /// An extra condition, if any, and whether it holds (e.g. rho < 1 after quantisation).
    pub condition: Option<(String, bool)>,
    pub pass: bool,
}

/// Every audited constant.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditReport {
    pub name: String,
    pub entries: Vec<AuditEntry>,
}

impl AuditReport {
    pub fn passed(&self) -> bool {
        self.entries.iter().all(|e| e.pass)
    }
    pub fn failures(&self) -> Vec<&AuditEntry> {
        self.entries.iter().filter(|e| !e.pass).collect()
    }
    /// Names of the failing constants.
    pub fn failed_names(&self) -> Vec<String> {
        self.failures().iter().map(|e| e.name.clone()).collect()
    }
    pub fn entry(&self, name: &str) -> Option<&AuditEntry> {
        self.entries.iter().find(|e| e.name == name)
    }
    /// The largest error in LSB over the entries whose name starts with `prefix`.
    pub fn worst(&self, prefix: &str) -> f64 {
        self.entries
            .iter()
            .filter(|e| e.name.starts_with(prefix))
            .map(|e| e.error_lsb)
            .fold(0.0, f64::max)
    }
}

impl fmt::Display for AuditReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "audit of {}: {} constants, {} failing",
            self.name,
            self.entries.len(),
            self.failures().len()
        )?;
        for e in &self.entries {
            let fmt_text = e.format.map_or_else(|| "-".to_string(), |x| x.to_string());
            write!(
                f,
                "  {:<18} value {:>+16.9e} raw {:>14} {:<12} error {:>9.3e} LSB (<= {:.6}) {}",
                e.name,
                e.value,
                e.raw,
                fmt_text,
                e.error_lsb,
                e.allowed_lsb,
                if e.pass { "pass" } else { "FAIL" }
            )?;
            if !e.fits {
                write!(f, " (does not fit its format)")?;
            }
            if let Some((c, ok)) = &e.condition {
                write!(f, " [{c}: {}]", if *ok { "holds" } else { "VIOLATED" })?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

/// Fits `raw` into `format` (two's complement or unsigned, `word_length` bits).
pub(super) fn fits(raw: i128, format: Format) -> bool {
    let wl = format.word_length;
    if wl == 0 || wl > 126 {
        return false;
    }
    let (lo, hi) = if format.signed {
        (-(1i128 << (wl - 1)), (1i128 << (wl - 1)) - 1)
    } else {
        (0, (1i128 << wl) - 1)
    };
    raw >= lo && raw <= hi
}

pub(super) fn frac_of(format: Format) -> i32 {
    format.word_length as i32 - format.integer_length
}

/// A word in a fixed-point format against its recomputed value; `float_abs` bounds the float
/// error of `value` in absolute terms.
pub(super) fn word(
    name: String,
    value: f64,
    raw: i128,
    format: Format,
    float_abs: f64,
) -> AuditEntry {
    let lsb = (-(frac_of(format) as f64)).exp2();
    let used = raw as f64 * lsb;
    let error_lsb = (used - value).abs() / lsb;
    let allowed_lsb = 0.5 + float_abs / lsb;
    let fits = fits(raw, format);
    AuditEntry {
        name,
        value,
        raw,
        format: Some(format),
        used,
        lsb,
        error_lsb,
        allowed_lsb,
        fits,
        condition: None,
        pass: fits && error_lsb <= allowed_lsb,
    }
}

pub(super) fn coef(name: String, value: f64, c: &Coef, float_abs: f64) -> AuditEntry {
    word(name, value, c.raw as i128, c.format, float_abs)
}

/// An integer constant (LSB 1) rounded from `value`; `range` is where it must lie.
pub(super) fn integer(
    name: &str,
    value: f64,
    raw: i128,
    float_abs: f64,
    range: (i128, i128),
) -> AuditEntry {
    let error_lsb = (raw as f64 - value).abs();
    let allowed_lsb = 0.5 + float_abs;
    let fits = raw >= range.0 && raw <= range.1;
    AuditEntry {
        name: name.to_string(),
        value,
        raw,
        format: None,
        used: raw as f64,
        lsb: 1.0,
        error_lsb,
        allowed_lsb,
        fits,
        condition: None,
        pass: fits && error_lsb <= allowed_lsb,
    }
}

/// A float the implementation uses directly, against its recomputation (4 ulps).
pub(super) fn float(name: &str, value: f64, used: f64) -> AuditEntry {
    let ulp = EPS * value.abs().max(f64::MIN_POSITIVE);
    let error_lsb = (used - value).abs() / ulp;
    AuditEntry {
        name: name.to_string(),
        value,
        raw: 0,
        format: None,
        used,
        lsb: ulp,
        error_lsb,
        allowed_lsb: 4.0,
        fits: true,
        condition: None,
        pass: error_lsb <= 4.0,
    }
}

/// An integer format (frac 0) must hold every code in [lo, hi].
pub(super) fn holds_codes(name: &str, format: Format, lo: i128, hi: i128) -> AuditEntry {
    let ok = frac_of(format) == 0 && fits(lo, format) && fits(hi, format);
    AuditEntry {
        name: name.to_string(),
        value: hi as f64,
        raw: hi,
        format: Some(format),
        used: hi as f64,
        lsb: 1.0,
        error_lsb: 0.0,
        allowed_lsb: 0.5,
        fits: ok,
        condition: Some((format!("integer format holding [{lo}, {hi}]"), ok)),
        pass: ok,
    }
}

pub(super) fn with_condition(mut e: AuditEntry, what: String, ok: bool) -> AuditEntry {
    e.pass = e.pass && ok;
    e.condition = Some((what, ok));
    e
}
