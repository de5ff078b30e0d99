//! Estimator (a): samples between zero crossings, summed over the last few half periods (the state machine lives in `fixed_model::tuning`, which the hardware's model shares).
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

pub use fixed_model::tuning::{ZeroCrossing, HALF_PERIODS, MAX_HALF_PERIOD, MAX_SUM};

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
