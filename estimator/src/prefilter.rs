//! The input low-pass every estimator reads through: two cascaded one-pole sections of shift-and-add, per word.
//!
//! The observer's exosystem estimate carries the measurement noise through its Kalman gain
//! (white, every sample), and the estimators' crossings and second differences amplify what is
//! above the family's band. Each section is the leaky integrator `s <- s + x - (s >> 3)` with
//! output `s >> 3` (a time constant of 8 samples, -3 dB near fs / 50 = 20 Hz at 1 kHz), so the
//! noise above 50 Hz drops by 8 or more per section; the phase lag is equal for both words of
//! the pair, so neither frequency nor quadrature changes.
//!
//! Widths: with |x| < 2^17 a section keeps |s| <= (2^17 + 1) 2^3 (21-bit register, see
//! [`crate::grid::leak`]); its output `s >> 3` is saturated back to [`crate::INPUT_BITS`].

use crate::grid::leak;

/// The sections' shift: a time constant of 2^3 samples.
pub const PREFILTER_SHIFT: u32 = 3;
/// Cascaded sections.
pub const SECTIONS: usize = 2;

/// The registers of one word's prefilter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Prefilter {
    s: [i64; SECTIONS],
}

impl Prefilter {
    pub fn step(&mut self, x: i64) -> i64 {
        let mut v = x;
        for s in &mut self.s {
            *s = leak(*s, v, PREFILTER_SHIFT);
            debug_assert!(s.abs() <= ((1 << (crate::INPUT_BITS - 1)) + 1) << PREFILTER_SHIFT);
            v = crate::saturate_input((*s >> PREFILTER_SHIFT) as i128);
        }
        v
    }
}
