//! Estimator (a): samples between zero crossings, summed over the last few half periods.
//!
//! A Schmitt comparator (thresholds `+-schmitt` in input LSB) turns the input into a sign; each
//! change of sign ends a half period, whose length in samples goes into a ring of
//! [`HALF_PERIODS`] registers, and `sum` is the ring's total (one add and one subtract per
//! crossing). `sum` samples for `HALF_PERIODS` half periods: f = HALF_PERIODS fs / (2 sum).
//! The estimate is `sum` itself; its key is `-sum` (the selector wants a key growing with
//! frequency), so member selection is compares against `-floor(HALF_PERIODS fs / (2 g))` at the
//! boundary frequencies g: no division anywhere.
//!
//! Widths: a half period counts up to [`MAX_HALF_PERIOD`] = 255 samples (8 bits unsigned) and
//! saturates there (at 1 kHz that is a frequency below 1.96 Hz, far under any member; a
//! saturated count restarts the measurement, the estimate invalid until the ring refills); `sum` <= 4 x 255 = 1020 (10 bits unsigned).
//! The input is an 18-bit signed word ([`crate::INPUT_BITS`]).

/// Half periods summed per estimate: two periods, so a 14 Hz estimate is 143 ms old at most.
pub const HALF_PERIODS: usize = 4;
/// A half-period count saturates here (8 bits).
pub const MAX_HALF_PERIOD: u16 = 255;
/// The largest `sum`: 10 bits.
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
    at: u8,
    /// Half periods measured since reset, saturating at HALF_PERIODS + 1 (the first crossing
    /// ends a partial half period, which is not counted as valid).
    seen: u8,
    sum: u16,
}

impl ZeroCrossing {
    /// `schmitt`: the comparator's hysteresis in input LSB (0: the plain sign).
    pub fn new(schmitt: i64) -> ZeroCrossing {
        debug_assert!((0..1 << (crate::INPUT_BITS - 1)).contains(&schmitt));
        ZeroCrossing {
            schmitt,
            high: false,
            since: 0,
            ring: [0; HALF_PERIODS],
            at: 0,
            seen: 0,
            sum: 0,
        }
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
                self.at = ((i + 1) % HALF_PERIODS) as u8;
            }
            self.seen = (self.seen + 1).min(HALF_PERIODS as u8 + 1);
            self.since = 0;
        } else if self.since == MAX_HALF_PERIOD {
            // No crossing for 255 samples: the signal is gone or far below the family. The next
            // crossing starts afresh and the ring refills before the estimate is valid again.
            self.seen = 0;
        }
        debug_assert!(self.sum <= MAX_SUM);
        let valid = self.seen as usize > HALF_PERIODS;
        valid.then_some(self.sum)
    }

    /// The selector key of an estimate: grows with frequency.
    pub fn key(sum: u16) -> i64 {
        -(sum as i64)
    }

    /// The least key an input of at least `hz` gives (design time): `-floor(H fs / (2 hz))`.
    pub fn key_at(sample_rate_hz: f64, hz: f64) -> i64 {
        -((HALF_PERIODS as f64 * sample_rate_hz / (2.0 * hz)).floor() as i64)
    }

    /// The frequency an estimate stands for (for reports, not the datapath).
    pub fn hz(sample_rate_hz: f64, sum: u16) -> f64 {
        HALF_PERIODS as f64 * sample_rate_hz / (2.0 * sum.max(1) as f64)
    }
}
