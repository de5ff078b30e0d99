//! Fixed-point number formats as LabVIEW's FXP type has them, and the one rounding rule.

use serde::Serialize;
use std::fmt;

/// A two's complement word: `word_length` bits of which `integer_length` are integer bits (LabVIEW FXP
/// <signed, WL, IWL>). The value of raw word `k` is `k * 2^(integer_length - word_length)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
pub struct Format {
    pub signed: bool,
    pub word_length: u32,
    pub integer_length: i32,
}

impl Format {
    pub fn signed(word_length: u32, integer_length: i32) -> Format {
        Format {
            signed: true,
            word_length,
            integer_length,
        }
    }
    pub fn unsigned(word_length: u32, integer_length: i32) -> Format {
        Format {
            signed: false,
            word_length,
            integer_length,
        }
    }

    /// Signed format with `frac` fraction bits that holds every raw word in [-max_raw, max_raw].
    pub fn signed_holding(max_raw: i128, frac: i32) -> Format {
        let wl = signed_bits(max_raw);
        Format::signed(wl, wl as i32 - frac)
    }

    /// Unsigned format with `frac` fraction bits that holds every raw word in [0, max_raw].
    pub fn unsigned_holding(max_raw: i128, frac: i32) -> Format {
        let wl = unsigned_bits(max_raw);
        Format::unsigned(wl, wl as i32 - frac)
    }

    /// Fraction bits (may be negative when the LSB weighs more than 1).
    pub fn frac(&self) -> i32 {
        self.word_length as i32 - self.integer_length
    }

    /// Weight of one LSB.
    pub fn lsb(&self) -> f64 {
        (-(self.frac() as f64)).exp2()
    }

    pub fn min_raw(&self) -> i128 {
        if self.signed {
            -(1i128 << (self.word_length - 1))
        } else {
            0
        }
    }

    pub fn max_raw(&self) -> i128 {
        if self.signed {
            (1i128 << (self.word_length - 1)) - 1
        } else {
            (1i128 << self.word_length) - 1
        }
    }

    pub fn contains(&self, raw: i128) -> bool {
        raw >= self.min_raw() && raw <= self.max_raw()
    }

    pub fn to_f64(&self, raw: i128) -> f64 {
        raw as f64 * self.lsb()
    }

    /// Largest magnitude the format represents.
    pub fn max_value(&self) -> f64 {
        self.to_f64(self.max_raw())
    }
}

impl fmt::Display for Format {
    /// LabVIEW's notation: `<+/-32,16>` signed, `<+32,16>` unsigned.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.signed { "+/-" } else { "+" };
        write!(f, "<{s}{},{}>", self.word_length, self.integer_length)
    }
}

/// Bits of a signed word holding [-max_raw, max_raw] (at least 2).
pub fn signed_bits(max_raw: i128) -> u32 {
    let m = max_raw.unsigned_abs();
    (128 - m.leading_zeros() + 1).max(2)
}

/// Bits of an unsigned word holding [0, max_raw] (at least 1).
pub fn unsigned_bits(max_raw: i128) -> u32 {
    (128 - max_raw.unsigned_abs().leading_zeros()).max(1)
}

/// Narrows `raw` with `from_frac` fraction bits to `to_frac` fraction bits: exact when widening,
/// round half up (add half an LSB of the target, then arithmetic shift right) when narrowing.
/// This is the only rounding in the datapath; it is one adder and a wire shift in hardware.
pub fn round_half_up(raw: i128, from_frac: i32, to_frac: i32) -> i128 {
    if from_frac <= to_frac {
        raw << (to_frac - from_frac)
    } else {
        let d = from_frac - to_frac;
        (raw + (1i128 << (d - 1))) >> d
    }
}

/// Saturates `raw` into [lo, hi].
pub fn saturate(raw: i128, lo: i128, hi: i128) -> i128 {
    raw.clamp(lo, hi)
}

/// Raw word of `value` in `format`, rounded to nearest (ties away from zero), saturated to the format.
pub fn quantise(value: f64, format: Format) -> i128 {
    let scaled = (value * (format.frac() as f64).exp2()).round();
    if scaled >= format.max_raw() as f64 {
        format.max_raw()
    } else if scaled <= format.min_raw() as f64 {
        format.min_raw()
    } else {
        scaled as i128
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labview_notation() {
        assert_eq!(Format::signed(32, 16).to_string(), "<+/-32,16>");
        assert_eq!(Format::unsigned(17, 1).to_string(), "<+17,1>");
    }

    #[test]
    fn holding_is_tight() {
        let f = Format::signed_holding(127, 3);
        assert_eq!(f.word_length, 8);
        assert!(f.contains(127) && f.contains(-127));
        let g = Format::signed_holding(128, 3);
        assert_eq!(g.word_length, 9);
    }

    #[test]
    fn rounding_ties_go_up() {
        assert_eq!(round_half_up(3, 1, 0), 2); // 1.5 -> 2
        assert_eq!(round_half_up(-3, 1, 0), -1); // -1.5 -> -1
        assert_eq!(round_half_up(5, 2, 0), 1); // 1.25 -> 1
        assert_eq!(round_half_up(5, 0, 3), 40);
    }
}
