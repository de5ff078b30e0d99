//! Estimator (a): samples between zero crossings, summed over the last few half periods.
//!
//! A Schmitt comparator (thresholds `+-schmitt` in input LSB) turns the input into a sign; each
//! change of sign ends a half period, whose length in samples goes into a ring of `halves`
//! registers (at most [`HALF_PERIODS`]), and `sum` is the ring's total (one add and one
//! subtract per crossing). `sum` samples for `halves` half periods: f = halves fs / (2 sum).
//! The estimate is `sum` itself (an unsigned sample count); its key is `-sum` (the selector
//! wants a key growing with frequency), so member selection is compares against
//! `-floor(halves fs / (2 g))` at the boundary frequencies g: no division anywhere.
//!
//! Widths: a half period counts up to [`MAX_HALF_PERIOD`] = 255 samples (8 bits unsigned) and
//! saturates there (at 1 kHz a frequency below 1.96 Hz, far under any member; a saturated
//! count restarts the measurement, the estimate invalid until the ring refills); `sum` <=
//! 8 x 255 = 2040 (11 bits unsigned). The input is an 18-bit signed word ([`crate::INPUT_BITS`]).

use crate::error::{field, Result};
use crate::family::Family;

/// The most half periods summed per estimate (the ring's length).
pub const HALF_PERIODS: usize = 8;
/// A half-period count saturates here (8 bits).
pub const MAX_HALF_PERIOD: u16 = 255;
/// The largest `sum`: 11 bits.
pub const MAX_SUM: u16 = HALF_PERIODS as u16 * MAX_HALF_PERIOD;

/// The zero-crossing estimator's registers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZeroCrossing {
    schmitt: i64,
    /// Comparator state: true once the input went above +schmitt, false below -schmitt.
    high: bool,
    /// Samples since the last crossing (saturating).
    since: u16,
    ring: [u16; HALF_PERIODS],
    /// Half periods in use (even, 2..=HALF_PERIODS).
    halves: u8,
    at: u8,
    /// Half periods measured since reset, saturating at HALF_PERIODS + 1 (the first crossing
    /// ends a partial half period, which is not counted as valid).
    seen: u8,
    sum: u16,
}

impl ZeroCrossing {
    /// `schmitt`: the comparator's hysteresis in input LSB (0: the plain sign); `halves`: the
    /// half periods summed, even (a Schmitt comparator's rising and falling halves differ;
    /// a pair of them is a whole period) and at most [`HALF_PERIODS`].
    pub fn new(schmitt: i64, halves: usize) -> Result<ZeroCrossing> {
        if !(0..1 << (crate::INPUT_BITS - 1)).contains(&schmitt) {
            return Err(field(
                "schmitt",
                format!("must be in [0, 2^17) input LSB, got {schmitt}"),
            ));
        }
        if !(2..=HALF_PERIODS).contains(&halves) || !halves.is_multiple_of(2) {
            return Err(field(
                "halves",
                format!("must be even and in [2, {HALF_PERIODS}], got {halves}"),
            ));
        }
        Ok(ZeroCrossing {
            halves: halves as u8,
            schmitt,
            high: false,
            since: 0,
            ring: [0; HALF_PERIODS],
            at: 0,
            seen: 0,
            sum: 0,
        })
    }

    /// Refuses a family whose lowest member's half period (with a quarter to spare for the
    /// estimate's spread) would saturate the 8-bit count at this sample rate.
    pub fn check_family(family: &Family) -> Result<()> {
        let lowest = family.frequencies_hz[0];
        let half = family.sample_rate_hz / (2.0 * lowest);
        if half * 1.25 >= MAX_HALF_PERIOD as f64 {
            return Err(field(
                "family.frequencies_hz",
                format!("the lowest member, {lowest} Hz, has a half period of {half:.1} samples at {} Hz: the zero-crossing count holds at most {MAX_HALF_PERIOD} (with a quarter to spare, {:.1})", family.sample_rate_hz, MAX_HALF_PERIOD as f64 / 1.25),
            ));
        }
        Ok(())
    }

    /// The sum of the last half periods in samples (valid or not).
    pub fn sum(&self) -> u16 {
        self.sum
    }

    /// One sample of the input; returns the estimate (`sum`) once the ring holds
    /// [`HALF_PERIODS`] whole unsaturated half periods.
    pub fn step(&mut self, x: i64) -> Option<u16> {
        debug_assert!(x.unsigned_abs() < 1 << (crate::INPUT_BITS - 1));
        self.since = (self.since + 1).min(MAX_HALF_PERIOD);
        let crossed = if self.high {
            x < -self.schmitt
        } else {
            x > self.schmitt
        };
        if crossed {
            self.high = !self.high;
            if self.seen > 0 {
                let i = self.at as usize;
                self.sum = self.sum - self.ring[i] + self.since;
                self.ring[i] = self.since;
                self.at = if i + 1 == self.halves as usize {
                    0
                } else {
                    i as u8 + 1
                };
            }
            self.seen = (self.seen + 1).min(self.halves + 1);
            self.since = 0;
        } else if self.since == MAX_HALF_PERIOD {
            // No crossing for 255 samples: the signal is gone or far below the family. The next
            // crossing starts afresh and the ring refills before the estimate is valid again.
            self.seen = 0;
        }
        debug_assert!(self.sum <= MAX_SUM);
        let valid = self.seen > self.halves;
        valid.then_some(self.sum)
    }

    /// The selector key of an estimate: grows with frequency.
    pub fn key(sum: u16) -> i64 {
        -(sum as i64)
    }

    /// The least key an input of at least `hz` gives (design time): `-floor(H fs / (2 hz))`.
    pub fn key_at(&self, sample_rate_hz: f64, hz: f64) -> i64 {
        -((self.halves as f64 * sample_rate_hz / (2.0 * hz)).floor() as i64)
    }

    /// The frequency an estimate stands for (for reports, not the datapath).
    pub fn hz(&self, sample_rate_hz: f64, sum: u16) -> f64 {
        self.halves as f64 * sample_rate_hz / (2.0 * sum.max(1) as f64)
    }
}
