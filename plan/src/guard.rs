//! The state guard of hardware that can switch coefficient sets: the observer state writes saturate, and the proof that for one coefficient set the saturation never acts.
//!
//! A run-time bank (`hardware.coefficient_bank = "write_port"` or `"table"`) can make another
//! set active between two samples; the new set's observer then starts from the old set's state,
//! a transient no member's range proof covers (the family plan gives it one integer bit of
//! headroom, measured, not proven). So in such hardware each state write
//! `xhat_i <- narrow(sum ...)` rounds half up to xhat_i's fraction bits as always, then clamps
//! to the format's range `[min_raw, max_raw]` instead of wrapping, and a per-sample bit says a
//! clamp acted (the `state_clamped` / `state_clamps` ports). For the plan's own coefficients the
//! proven bound of every state (on the stored, rounded word) lies inside its format: the clamp
//! cannot act while one set runs from reset, which [`guard_states`] checks.
//!
//! The law's other words (lx, w, fw, ...) are not registers carried across a sample and keep
//! their narrowing: they read the (guarded) state, and phi1/phi2 only decay from ONE by rho, the
//! same constant for every member, so neither can leave its format across a switch.

use crate::{Plan, PlanError};

/// Bits of the `state_clamps` counter: samples in which a state write clamped, saturating at
/// 2^16 - 1.
pub const STATE_CLAMPS_BITS: u32 = 16;

/// The largest `state_clamps` count.
pub const MAX_STATE_CLAMPS: u32 = (1 << STATE_CLAMPS_BITS) - 1;

/// Marks `plan` as guarded, with its [`guard_note`], after checking that no state's proven
/// bound reaches its format's limit (the clamp cannot act for this coefficient set); refuses
/// naming the state otherwise.
pub fn guard_states(plan: &mut Plan) -> Result<(), PlanError> {
    for (i, s) in plan.xhat.iter().enumerate() {
        let max = s.format.max_value();
        if !(s.bound.is_finite() && s.bound <= max) {
            return Err(PlanError::DoesNotFit {
                what: format!("signal xhat[{i}] (state guard)"),
                detail: format!(
                    "the proven bound {:.6e} is not inside its format {} (at most {:.6e}): the saturation of the state write could act without a switch",
                    s.bound, s.format, max
                ),
            });
        }
    }
    plan.state_guard = true;
    plan.notes.push(guard_note(plan));
    Ok(())
}

/// The plan's note on the guard: the smallest margin between a state's bound and its format.
pub fn guard_note(plan: &Plan) -> String {
    let tightest = plan
        .xhat
        .iter()
        .enumerate()
        .map(|(i, s)| {
            (
                i,
                (s.format.max_value() / s.bound.max(f64::MIN_POSITIVE)).log2(),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let margin = tightest.map_or(String::new(), |(i, bits)| {
        format!(" (smallest margin {bits:.2} bit(s), xhat[{i}])")
    });
    format!(
        "state guard: the observer state writes round, then saturate to their formats instead of wrapping (a run-time bank can switch coefficient sets between samples); for this coefficient set every state's proven bound lies inside its format{margin}, so the clamp cannot act from reset without a switch; state_clamped / state_clamps show if it ever does"
    )
}
