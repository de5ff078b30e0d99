//! The input low-pass every estimator reads through: two cascaded one-pole sections of shift-and-add, per word (the state machine lives in `fixed_model::tuning`, which the hardware's model shares).
//!
//! The observer's exosystem estimate carries the measurement noise through its Kalman gain
//! (white, every sample), and the estimators' crossings and second differences amplify what is
//! above the family's band. Each section is the leaky integrator `s <- s + x - (s >> 3)` with
//! output `s >> 3` (a time constant of 8 samples, -3 dB near fs / 50 = 20 Hz at 1 kHz), so the
//! noise above 50 Hz drops by 8 or more per section; the phase lag is equal for both words of
//! the pair, so neither frequency nor quadrature changes.
//!
//! Widths: with |x| < 2^17 a section keeps |s| <= (2^17 + 1) 2^3 (22-bit register, see
//! [`crate::grid::leak`]); its output `s >> 3` is saturated back to [`crate::INPUT_BITS`].

pub use fixed_model::tuning::{Prefilter, PREFILTER_SHIFT, SECTIONS};
