//! The member selector: nearest member by threshold compares, hysteresis between neighbours, a settling time before a switch (the state machine lives in `fixed_model::tuning`, which the hardware's model shares).
//!
//! It reads an integer key that grows with frequency (each estimator states how its estimate
//! maps to a key) and compares it against a constant table built at design time from the
//! family: for each neighbour pair (k, k + 1) the key at their mean frequency (`boundary`), at
//! the mean plus the hysteresis (`up`, to leave k for k + 1) and at the mean minus it (`down`,
//! to leave k + 1 for k). Per sample: at most `2 (members - 1) + 2` compares, one counter
//! increment; no arithmetic on the key at all.
//!
//! Registers: `active`, `pending` (member indices, 6 bits for [`MAX_MEMBERS`]), `held`
//! (samples the pending member has been the target, saturating at `settle`, at most
//! [`MAX_SETTLE_SAMPLES`]: 16 bits).

pub use fixed_model::tuning::{Selector, SelectorTable, MAX_SETTLE_SAMPLES};
