//! Disturbance-frequency estimators and the family member selector for self-tuning (issue 23, first step), as bit-exact integer state machines.
//!
//! RESULTS_TABLE
//!
//! # Which signal
//!
//! The estimators read the observer's disturbance estimate, the exosystem states
//! `xhat[n], xhat[n + 1]` of the fixed-point model ([`exosystem_pair`]), not the measured
//! output y. The exosystem estimate is what the controller cancels: its amplitude is the
//! disturbance's whatever the attenuation, while y shrinks as the controller works (to 5 % of
//! the open loop at 94.5 % attenuation), so y's zero crossings and products are dominated by
//! the measurement noise exactly when the controller is doing well. The observer is linear, so
//! in steady state its estimate oscillates at the disturbance's frequency even when it is tuned
//! to another member (only amplitude and phase are off); its Kalman gain filters the noise; and
//! it comes as a pair in (near) quadrature every sample at no cost. The measured comparison
//! above includes both estimators on y, so the choice is measured, not argued.
//!
//! # The state machines
//!
//! - [`zero_crossing::ZeroCrossing`] (a): samples between sign changes, summed over 4 half
//!   periods; the estimate is that sum (10 bits unsigned).
//! - [`phase::PhaseEstimator`] with [`phase::PhaseKind::CrossDot`] (b) and
//!   [`phase::PhaseKind::SecondDifference`] (c): averaged products of the pair, an 8-step
//!   bisection of a 256-point ROM; the estimate in 2^-F Hz ([`grid::Grid`], F = 4 for 8-20 Hz).
//! - [`selector::Selector`]: nearest member by compares against a constant table, hysteresis
//!   between neighbours, a settling time before a switch.
//!
//! Per sample each is registers, adds, compares, shifts, constant-ROM reads and (b, c) a
//! bounded number of products; no division, no float, no loop that is not over a constant
//! table. Widths are stated and proven in each module and checked by debug assertions and the
//! tests at the extremes. Floats appear only at design time (building the tables) and in
//! [`experiment`] (the simulated workpiece and the figures).

pub mod error;
pub mod experiment;
pub mod family;
pub mod grid;
pub mod metrics;
pub mod phase;
pub mod prefilter;
pub mod selector;
pub mod zero_crossing;

pub use error::{EstimatorError, Result};
pub use family::Family;
pub use phase::{PhaseEstimator, PhaseKind};
pub use selector::{Selector, SelectorTable};
pub use zero_crossing::ZeroCrossing;

use avc_plan::Plan;

/// The estimators' input words are signed 18 bits (a DSP48E's B port).
pub const INPUT_BITS: u32 = 18;

/// Bits of gain the tap takes beyond the proven bound: the bound covers the ADC's full scale,
/// the disturbance at 0.05-0.2 V and its start-up transient stay within 1/32 of it (measured:
/// the largest tap word in the comparison is reported beside it), and the tap saturates.
pub const TAP_GAIN_BITS: u32 = 5;

/// The right shift that brings the exosystem pair's proven bound into [`INPUT_BITS`] with
/// [`TAP_GAIN_BITS`] of gain (the tap saturates beyond): the same for both words (a different
/// shift per word would turn the circle into an ellipse).
pub fn exosystem_shift(plan: &Plan) -> u32 {
    let bits = |i: usize| {
        let s = &plan.xhat[i];
        let max_raw = (s.bound * (s.format.frac() as f64).exp2()).ceil() as i128;
        avc_plan::format::unsigned_bits(max_raw.max(1))
    };
    let need = bits(plan.n).max(bits(plan.n + 1));
    need.saturating_sub(INPUT_BITS - 1 + TAP_GAIN_BITS)
}

/// Saturates a word to [`INPUT_BITS`] signed (the proven bound makes this a no-op in steady
/// state; across a member switch the state is not proven, so the tap saturates).
pub fn saturate_input(x: i128) -> i64 {
    let lim = (1i128 << (INPUT_BITS - 1)) - 1;
    x.clamp(-lim, lim) as i64
}

/// The exosystem estimate pair of the model's state, shifted by `shift` (arithmetic) and
/// saturated to [`INPUT_BITS`].
pub fn exosystem_pair(plan: &Plan, xhat_raw: &[i128], shift: u32) -> (i64, i64) {
    let n = plan.n;
    (
        saturate_input(xhat_raw[n] >> shift),
        saturate_input(xhat_raw[n + 1] >> shift),
    )
}
