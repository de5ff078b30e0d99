//! Disturbance-frequency estimators and the family member selector for self-tuning (issue 23, first step), as bit-exact integer state machines.
//!
//! # The choice, measured
//!
//! **(a) zero crossings of the exosystem estimate** `xhat[n]` (through the prefilter, Schmitt
//! thresholds +-256 tap LSB, 8 half periods, hysteresis 0.125 Hz, settling 40 samples) is the
//! estimator the hardware gets: the only one that holds in every run, noise included.
//!
//! # Formats and widths (the chosen path, paper-frequency-steps at 1 kHz)
//!
//! - Tap: `xhat[n]` (plan format <+/-30,8>, 22 fraction bits) arithmetically shifted right by
//!   [`family_exosystem_shift`] = 7 and saturated to 18 bits signed (15 fraction bits).
//! - Prefilter: two sections of 21-bit registers, 18-bit output ([`prefilter`]).
//! - Zero crossings: comparator 1 bit, the running count 8 bits, a ring of 8 x 8 bits, its
//!   pointer 3 bits, the warm-up count 4 bits, `sum` 11 bits unsigned: the estimate, samples
//!   per 8 half periods (f = 4 fs / sum, 4000 / sum Hz at 1 kHz).
//! - Selector: `active`, `pending` 6 bits (5 for 25 members), `held` 16 bits; the table 3 x 24
//!   constant keys in [-2040, 0] (12 bits signed).
//!
//! Measured by `cargo run --release -p avc-estimator --example compare` (the fixed-point model
//! self-tuned by each estimator, closed loop against the simulated workpiece of
//! `examples/paper-frequency-steps.toml`, family 8-20 Hz in 0.5 Hz steps, reset member 15 Hz;
//! steps 18 -> 17 -> 16 -> 15 -> 14 Hz every 10 s, the first "step" being 15 -> 18 Hz at
//! start-up; a chirp 8 -> 20 -> 8 Hz over 2 x 60 s; "noise": the spec's measurement noise,
//! `design.observer_measurement_noise` V = 1e-4 as white samples of variance V / Ts, 0.01 mm
//! rms = 164 ADC codes, against an open-loop output of 0.022 mm at 0.05 V). Error: |estimate -
//! disturbance frequency| from 1 s after each step; to the right member: ms from each step;
//! changes: member changes per segment (2 is one extra: a 1 Hz step crosses the 0.5 Hz member
//! between); steady: changes later than 1 s after a step; tracking: share of samples after the
//! first second with the active member within 0.5 Hz of the disturbance.
//!
//! | run | estimator | error mean / max (Hz) | to the right member (ms) | changes per step | steady | tracking |
//! | --- | --- | --- | --- | --- | --- | --- |
//! | steps, 0.05 V | **(a) zero crossings, xihat** | 0.021 / 0.063 | 288, 273, 287, 303, 321 | 1, 2, 2, 2, 2 | 0 | 98.6 % |
//! | steps, 0.05 V | (a) zero crossings, y | 2.126 / 5.578 | 294, never, never, 355, never | 5, 0, 0, 1, 0 | 2 | 37.4 % |
//! | steps, 0.05 V | (b) cross/dot, xihat pair | 0.134 / 0.750 | never, never, 94, 110, 115 | 0, 0, 1, 1, 1 | 0 | 60.6 % |
//! | steps, 0.05 V | (c) 2nd difference, xihat pair | 0.030 / 0.062 | 213, 95, 93, 95, 90 | 3, 1, 1, 1, 1 | 0 | 99.2 % |
//! | steps, 0.05 V | (c) 2nd difference, y | 1.997 / 5.062 | 163, never, never, never, never | 1, 0, 0, 0, 0 | 0 | 18.4 % |
//! | steps, 0.2 V | **(a) zero crossings, xihat** | 0.021 / 0.063 | 287, 272, 286, 302, 320 | 1, 2, 2, 2, 2 | 0 | 98.7 % |
//! | steps, 0.2 V | (a) zero crossings, y | 0.021 / 0.063 | 320, 277, 354, 307, 326 | 1, 2, 2, 2, 2 | 0 | 98.8 % |
//! | steps, 0.2 V | (b) cross/dot, xihat pair | 0.123 / 0.625 | never, never, 93, 112, 116 | 0, 0, 1, 1, 1 | 0 | 60.6 % |
//! | steps, 0.2 V | (c) 2nd difference, xihat pair | 0.029 / 0.062 | 213, 93, 93, 94, 95 | 3, 1, 1, 1, 1 | 0 | 99.2 % |
//! | steps, 0.2 V | (c) 2nd difference, y | 0.045 / 0.250 | 145, 109, 113, 118, 124 | 1, 1, 1, 1, 1 | 0 | 99.1 % |
//! | steps, 0.05 V, noise | **(a) zero crossings, xihat** | 0.106 / 0.519 | 315, 217, 225, 237, 321 | 2, 2, 1, 1, 2 | 0 | 98.5 % |
//! | steps, 0.05 V, noise | (a) zero crossings, y | 1.644 / 8.597 | 319, 811, 816, 605, 222 | 48, 57, 52, 63, 61 | 256 | 56.7 % |
//! | steps, 0.05 V, noise | (b) cross/dot, xihat pair | 0.943 / 6.250 | never (4 of 5) | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.05 V, noise | (c) 2nd difference, xihat pair | 6.255 / 8.438 | never | 1, 0, 0, 0, 0 | 0 | 0.0 % |
//! | steps, 0.05 V, noise | (c) 2nd difference, y | 2.212 / 11.500 | never (4 of 5) | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.2 V, noise | **(a) zero crossings, xihat** | 0.032 / 0.143 | 287, 271, 285, 302, 320 | 1, 2, 2, 2, 2 | 0 | 98.6 % |
//! | steps, 0.2 V, noise | (a) zero crossings, y | 0.101 / 0.391 | 320, 306, 261, 475, 222 | 1, 2, 2, 2, 1 | 0 | 98.7 % |
//! | steps, 0.2 V, noise | (b) cross/dot, xihat pair | 0.240 / 1.438 | never, 2561, 3340, 3212, 927 | 0, 1, 1, 1, 1 | 3 | 61.1 % |
//! | steps, 0.2 V, noise | (c) 2nd difference, xihat pair | 0.506 / 3.062 | never (4 of 5) | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.2 V, noise | (c) 2nd difference, y | 0.416 / 2.500 | 2617, never, never, never, 9476 | 1, 0, 0, 0, 1 | 2 | 16.1 % |
//! | chirp, 0.05 V | **(a) zero crossings, xihat** | 0.039 / 0.120 | | 49 in all | | 100.0 % |
//! | chirp, 0.05 V | (a) zero crossings, y | 2.246 / 10.522 | | 71 in all | | 45.0 % |
//! | chirp, 0.05 V | (b) cross/dot, xihat pair | 0.044 / 0.212 | | 49 in all | | 100.0 % |
//! | chirp, 0.05 V | (c) 2nd difference, xihat pair | 0.033 / 0.203 | | 50 in all | | 100.0 % |
//! | chirp, 0.05 V | (c) 2nd difference, y | 0.928 / 10.962 | | 3 in all | | 7.1 % |
//! | chirp, 0.05 V, noise | **(a) zero crossings, xihat** | 0.135 / 3.051 | | 108 in all | | 98.7 % |
//! | chirp, 0.05 V, noise | (a) zero crossings, y | 1.336 / 10.631 | | 696 in all | | 57.3 % |
//! | chirp, 0.05 V, noise | (b) cross/dot, xihat pair | 1.346 / 10.694 | | 0 in all | | 8.4 % |
//! | chirp, 0.05 V, noise | (c) 2nd difference, xihat pair | 8.256 / 14.436 | | 1 in all | | 4.2 % |
//! | chirp, 0.05 V, noise | (c) 2nd difference, y | 2.205 / 14.153 | | 12 in all | | 5.1 % |
//! | chirp, 0.2 V, noise | **(a) zero crossings, xihat** | 0.045 / 0.192 | | 50 in all | | 100.0 % |
//! | chirp, 0.2 V, noise | (a) zero crossings, y | 0.092 / 0.518 | | 61 in all | | 100.0 % |
//! | chirp, 0.2 V, noise | (b) cross/dot, xihat pair | 0.892 / 4.375 | | 9 in all | | 15.3 % |
//! | chirp, 0.2 V, noise | (c) 2nd difference, xihat pair | 1.120 / 8.234 | | 1 in all | | 6.8 % |
//! | chirp, 0.2 V, noise | (c) 2nd difference, y | 0.419 / 2.883 | | 6 in all | | 17.0 % |
//!
//! Why the others lose: (b) is biased low while the observer is tuned away from the input
//! (its pair is then an ellipse; 18 Hz reads 17.6 Hz from the 15 Hz member, so it never leaves
//! for 18 Hz); (c) is exact without noise (the fastest, 90 ms per step) but its second
//! difference raises the white noise the Kalman gain puts on the pair, which biases it to the
//! grid's top; on y every estimator fails once the controller attenuates (y is then mostly
//! noise), which is the measured reason for reading the observer. Open for (a): the steps to 15
//! and 14 Hz take 302-321 ms, just over the 300 ms (8 half periods are needed for no
//! chatter at 0.05 V with noise; with 6 the steps take 183-261 ms but 4 steady changes
//! appear), and the noisy chirp at 0.05 V tracks 98.7 % with 108 changes (the issue asks 90 %).
//!
//! The model self-tuned by (a) attenuates per segment (18, 17, 16, 15, 14 Hz; last 2 s of
//! each, as `simulate` measures): 94.5, 95.0, 95.4, 95.8, 96.1 % at 0.05 V and 29.5, 33.2,
//! 36.8, 40.9, 45.4 % at 0.2 V (the issue quotes the host-retuned 94.5 % and 29.9 % at 18 Hz);
//! with the noise (measured on the noiseless output; the controller feeds the noise through)
//! 21.8, 31.8, 29.1, 34.6, 39.9 % and 23.5, 26.6, 29.8, 33.1, 36.5 %.
//!
//! The tuning of (a), measured the same way (`HALVES`, `SCHMITT`, `SETTLE`, `HYST` in the
//! example's environment): 4 half periods chatter at 0.05 V with noise (53 steady changes);
//! 6 give 4; 8 give none. With 8, a settling time of 20 or 30 samples chatters (43, 20 steady
//! changes; estimates arrive once per half period, so 40 samples make two agree); a hysteresis
//! of 0.0625 Hz is up to 30 ms faster per step and still steady in the step runs, but doubles
//! the noisy chirp's changes (210).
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
pub const INPUT_BITS: u32 = fixed_model::tuning::INPUT_BITS;

/// Bits of gain the tap takes beyond the proven bound: the bound covers the ADC's full scale,
/// the disturbance at 0.05-0.2 V and its start-up transient stay within 1/32 of it (measured:
/// the largest tap word in the comparison is reported beside it), and the tap saturates.
pub const TAP_GAIN_BITS: u32 = avc_plan::table::TAP_GAIN_BITS;

/// The right shift that brings the exosystem pair's proven bound into [`INPUT_BITS`] with
/// [`TAP_GAIN_BITS`] of gain (the tap saturates beyond): the same for both words.
pub fn exosystem_shift(plan: &Plan) -> u32 {
    avc_plan::table::exosystem_shift(plan)
}

/// The tap's shift for hardware running every member of a family: the largest member's (the
/// hardware's table takes the same, `avc_plan::table`).
pub fn family_exosystem_shift(plans: &[Plan]) -> u32 {
    let refs: Vec<&Plan> = plans.iter().collect();
    avc_plan::table::family_exosystem_shift(&refs)
}

pub use fixed_model::tuning::saturate_input;

/// The exosystem estimate pair of the model's state, shifted by `shift` (arithmetic) and
/// saturated to [`INPUT_BITS`].
pub fn exosystem_pair(plan: &Plan, xhat_raw: &[i128], shift: u32) -> (i64, i64) {
    let n = plan.n;
    (
        saturate_input(xhat_raw[n] >> shift),
        saturate_input(xhat_raw[n + 1] >> shift),
    )
}
