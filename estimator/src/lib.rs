//! Disturbance-frequency estimators and the family member selector for self-tuning (issue 23, first step), as bit-exact integer state machines.
//!
//! # The choice, measured
//!
//! **(a) zero crossings of the exosystem estimate** `xhat[n]` (through the prefilter, Schmitt
//! thresholds +-256 tap LSB, 6 half periods, hysteresis 0.15 Hz, settling 60 samples) is the
//! estimator the hardware gets: the only one that holds in every run, noise included.
//!
//! # Formats and widths (the chosen path, paper-frequency-steps at 1 kHz)
//!
//! - Tap: `xhat[n]` (plan format <+/-30,8>, 22 fraction bits) arithmetically shifted right by
//!   [`family_exosystem_shift`] = 7 and saturated to 18 bits signed (15 fraction bits).
//! - Prefilter: two sections of 21-bit registers, 18-bit output ([`prefilter`]).
//! - Zero crossings: comparator 1 bit, the running count 8 bits, a ring of 6 x 8 bits (8 at
//!   most), its pointer 3 bits, the warm-up count 4 bits, `sum` 11 bits unsigned: the estimate,
//!   samples per 6 half periods (f = 3 fs / sum, 3000 / sum Hz at 1 kHz).
//! - Selector: `active`, `pending` 6 bits (5 for 25 members), `held` 6 bits (what settle_samples = 60 needs); the table 3 x 24
//!   constant keys in [-1530, 0] (12 bits signed).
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
//! | steps, 0.05 V | **(a) zero crossings, xihat** | 0.033 / 0.072 | 253, 205, 245, 256, 270 | 1, 1, 2, 2, 2 | 0 | 98.6 % |
//! | steps, 0.05 V | (a) zero crossings, y | 0.353 / 0.353 | 286, never, never, 275, never | 1, 0, 0, 1, 0 | 0 | 38.2 % |
//! | steps, 0.05 V | (b) cross/dot, xihat pair | 0.135 / 0.750 | never, never, 114, 130, 134 | 0, 0, 1, 1, 1 | 0 | 60.5 % |
//! | steps, 0.05 V | (c) 2nd difference, xihat pair | 0.030 / 0.062 | 194, 115, 113, 114, 110 | 1, 1, 1, 1, 1 | 0 | 99.1 % |
//! | steps, 0.05 V | (c) 2nd difference, y | 1.997 / 5.062 | 183, never, never, never, never | 1, 0, 0, 0, 0 | 0 | 18.4 % |
//! | steps, 0.2 V | **(a) zero crossings, xihat** | 0.033 / 0.072 | 251, 203, 243, 255, 268 | 1, 1, 2, 2, 2 | 0 | 98.6 % |
//! | steps, 0.2 V | (a) zero crossings, y | 0.033 / 0.072 | 285, 209, 248, 327, 274 | 1, 1, 2, 2, 2 | 0 | 98.6 % |
//! | steps, 0.2 V | (b) cross/dot, xihat pair | 0.146 / 0.625 | never, never, 113, 132, never | 0, 0, 1, 1, 0 | 0 | 40.3 % |
//! | steps, 0.2 V | (c) 2nd difference, xihat pair | 0.029 / 0.062 | 195, 112, 114, 114, 115 | 1, 1, 1, 1, 1 | 0 | 99.1 % |
//! | steps, 0.2 V | (c) 2nd difference, y | 0.045 / 0.250 | 165, 129, 133, 138, 144 | 1, 1, 1, 1, 1 | 0 | 98.9 % |
//! | steps, 0.05 V, noise | **(a) zero crossings, xihat** | 0.143 / 0.659 | 281, 176, 214, 226, 272 | 1, 1, 2, 1, 2 | 0 | 98.6 % |
//! | steps, 0.05 V, noise | (a) zero crossings, y | 1.574 / 8.644 | 313, 1588, 901, 2095, 242 | 21, 29, 28, 35, 31 | 125 | 54.3 % |
//! | steps, 0.05 V, noise | (b) cross/dot, xihat pair | 0.943 / 6.250 | never, never, never, 0, never | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.05 V, noise | (c) 2nd difference, xihat pair | 6.255 / 8.438 | never, never, never, never, never | 1, 0, 0, 0, 0 | 0 | 0.0 % |
//! | steps, 0.05 V, noise | (c) 2nd difference, y | 2.212 / 11.500 | never, never, never, 0, never | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.2 V, noise | **(a) zero crossings, xihat** | 0.045 / 0.182 | 279, 203, 212, 222, 269 | 1, 1, 1, 1, 2 | 0 | 98.4 % |
//! | steps, 0.2 V, noise | (a) zero crossings, y | 0.135 / 0.634 | 285, 241, 186, 226, 489 | 1, 1, 1, 1, 2 | 0 | 98.3 % |
//! | steps, 0.2 V, noise | (b) cross/dot, xihat pair | 0.255 / 1.312 | never, never, 2536, 5668, never | 0, 0, 1, 1, 0 | 2 | 24.1 % |
//! | steps, 0.2 V, noise | (c) 2nd difference, xihat pair | 0.506 / 3.062 | never, never, never, 0, never | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | steps, 0.2 V, noise | (c) 2nd difference, y | 0.423 / 2.625 | never, never, never, 0, never | 0, 0, 0, 0, 0 | 0 | 20.4 % |
//! | chirp, 0.05 V | **(a) zero crossings, xihat** | 0.037 / 0.132 |  | 48 in all | 0 | 100.0 % |
//! | chirp, 0.05 V | (a) zero crossings, y | 0.834 / 11.819 |  | 37 in all | 0 | 50.1 % |
//! | chirp, 0.05 V | (b) cross/dot, xihat pair | 2.339 / 7.311 |  | 1 in all | 0 | 3.4 % |
//! | chirp, 0.05 V | (c) 2nd difference, xihat pair | 0.033 / 0.206 |  | 49 in all | 0 | 100.0 % |
//! | chirp, 0.05 V | (c) 2nd difference, y | 0.936 / 9.948 |  | 5 in all | 0 | 7.9 % |
//! | chirp, 0.05 V, noise | **(a) zero crossings, xihat** | 0.170 / 4.752 |  | 67 in all | 0 | 99.0 % |
//! | chirp, 0.05 V, noise | (a) zero crossings, y | 1.413 / 11.373 |  | 414 in all | 0 | 57.0 % |
//! | chirp, 0.05 V, noise | (b) cross/dot, xihat pair | 1.346 / 10.694 |  | 0 in all | 0 | 8.4 % |
//! | chirp, 0.05 V, noise | (c) 2nd difference, xihat pair | 8.256 / 14.436 |  | 1 in all | 0 | 4.2 % |
//! | chirp, 0.05 V, noise | (c) 2nd difference, y | 2.261 / 14.424 |  | 3 in all | 0 | 10.5 % |
//! | chirp, 0.2 V, noise | **(a) zero crossings, xihat** | 0.048 / 0.219 |  | 50 in all | 0 | 100.0 % |
//! | chirp, 0.2 V, noise | (a) zero crossings, y | 0.119 / 0.690 |  | 49 in all | 0 | 99.3 % |
//! | chirp, 0.2 V, noise | (b) cross/dot, xihat pair | 2.292 / 7.436 |  | 1 in all | 0 | 3.4 % |
//! | chirp, 0.2 V, noise | (c) 2nd difference, xihat pair | 1.120 / 8.234 |  | 1 in all | 0 | 6.3 % |
//! | chirp, 0.2 V, noise | (c) 2nd difference, y | 0.387 / 2.582 |  | 0 in all | 0 | 8.4 % |
//!
//! Why the others lose: (b) is biased low while the observer is tuned away from the input
//! (its pair is then an ellipse; 18 Hz reads 17.6 Hz from the 15 Hz member, so it never leaves
//! for 18 Hz); (c) is exact without noise (the fastest, 90 ms per step) but its second
//! difference raises the white noise the Kalman gain puts on the pair, which biases it to the
//! grid's top; on y every estimator fails once the controller attenuates (y is then mostly
//! noise), which is the measured reason for reading the observer. (a) reaches the issue's
//! 300 ms in every step run (slowest 281 ms, the noisy start-up) with no steady change, and the
//! noisy chirp at 0.05 V tracks 99.0 % with 67 changes (the issue asks 90 %).
//!
//! The model self-tuned by (a) attenuates per segment (18, 17, 16, 15, 14 Hz; last 2 s of
//! each, as `simulate` measures): 94.5, 95.1, 95.4, 95.8, 96.1 % at 0.05 V and 29.5, 33.2,
//! 36.8, 40.9, 45.4 % at 0.2 V (the issue quotes the host-retuned 94.5 % and 29.9 % at 18 Hz);
//! with the noise (measured on the noiseless output; the controller feeds the noise through)
//! 21.7, 31.8, 29.1, 34.6, 39.9 % and 23.5, 26.6, 29.8, 33.1, 36.5 %.
//!
//! Where a step's time goes (`--example step_timing`, 15 -> 14 Hz at 0.05 V): the first
//! estimate that moves comes 31-33 ms after the step (the next crossing, through the
//! observer's and the prefilter's lag, about 14 samples of it the prefilter's), the estimate is
//! past the right member's threshold once the ring holds about 7/8 of new half periods, and the
//! settling time follows. With 8 half periods and 40 samples that was 33 + 249 + 39 = 321 ms
//! (the window alone 249 ms at 14 Hz: no settling time or hysteresis brings it under 300 ms
//! with margin); with 6 half periods and 60 samples it is 33 + 178 + 59 = 270 ms.
//!
//! The tuning of (a), measured the same way (`HALVES`, `SCHMITT`, `SETTLE`, `HYST`, `SEED` in
//! the example's environment; the noise's seed 1 unless said):
//!
//! - 8 half periods, 40 samples, 0.125 Hz (the previous choice): 288-321 ms per step, 0 steady
//!   changes; over seeds 1-8 of the noisy 0.05 V run 2 seeds chatter (2 steady changes each)
//!   and every seed has a step over 300 ms (up to 433 ms); the noisy 0.2 V run 302-322 ms.
//! - 8 half periods, a settling time of 1, 10 or 20 samples: 251-301 ms, but 77, 42, 43 steady
//!   changes at 0.05 V with noise. A single late zero crossing moves the sum for one estimate
//!   (one half period), so the settling time must outlast one half period; 8 half periods
//!   with 0.0625 Hz and 40 samples: 244-321 ms (the noisy start-up and 14 Hz still over).
//! - 6 half periods: 30 or 40 samples chatter (97 and 4 steady changes at 0.05 V with noise),
//!   50 samples 2 (and 2-4 over seeds 2-8); **60 samples** none (0.125 or 0.15 Hz; over seeds
//!   1-8 none with 0.15 Hz, 2 in one seed with 0.125 Hz), 203-281 ms; 80 samples reach 301 ms.
//! - 4 half periods (80 or 100 samples): the steps at 0.2 V take 164-264 ms, but at 0.05 V with
//!   noise the estimate wanders (steps up to 3.4 s, up to 13 steady changes over seeds 1-8).
//!
//! Left open: at 0.05 V with noise the other seeds still have a slow step (each of seeds 2-8
//! one or two over 300 ms, 307-852 ms; at 0.2 V with noise all within 275 ms): the
//! observer's noise, narrowband at the active member, pulls the estimate towards it.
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
//! - [`zero_crossing::ZeroCrossing`] (a): samples between sign changes, summed over 6 half
//!   periods; the estimate is that sum (11 bits unsigned).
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
