//! The coefficient table of a `coefficient_bank = "table"` design: every family member's raw words in the hardware's formats, and the self-tuning selector's design-time constants.
//!
//! Members are ordered by frequency (ascending), so `member_select = k` is the k-th lowest and
//! the selector's neighbours are adjacent indices. The selector's constants are compares
//! against the zero-crossing estimate `sum` (samples per `half_periods` half periods): its key
//! `-sum` grows with frequency, and the key of a frequency g is `-floor(H fs / (2 g))`, so the
//! hardware needs no divider.

use crate::error::PlanError;
use crate::family::FamilyPlan;
use crate::Plan;
use avc_design::spec::CoefficientBank;
use avc_design::{DesignError, Spec};
use serde::Serialize;

/// The estimators' input words are signed 18 bits (a DSP48E's B port).
pub const TAP_BITS: u32 = 18;
/// Bits of gain the tap takes beyond the proven bound (the tap saturates beyond; measured in
/// the `avc-estimator` crate: the disturbance and its start-up stay within 1/32 of the bound).
pub const TAP_GAIN_BITS: u32 = 5;
/// A zero-crossing half-period count saturates here (8 bits).
pub const MAX_HALF_PERIOD: u32 = 255;

/// One member of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableMember {
    pub label: String,
    pub frequencies_hz: Vec<f64>,
    /// Raw coefficient words in bank order ([`Plan::coefficients`]).
    pub raws: Vec<i64>,
}

/// The selector's constants and the estimator's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningPlan {
    /// Arithmetic right shift of the exosystem estimate into the 18-bit tap.
    pub shift: u32,
    pub schmitt: i64,
    pub half_periods: u32,
    pub settle_samples: u32,
    pub hysteresis_hz: f64,
    pub sample_rate_hz: f64,
    /// Key at each neighbour pair's midpoint: `key >= boundary[k]` means nearer k + 1.
    pub boundary: Vec<i64>,
    /// Key to reach before leaving member k for k + 1.
    pub up: Vec<i64>,
    /// Key to fall below before leaving member k + 1 for k.
    pub down: Vec<i64>,
}

/// The table: members by ascending frequency, the reset member's index, the selector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TablePlan {
    pub members: Vec<TableMember>,
    pub reset: usize,
    /// None: no estimator (fewer than two members, or members of several frequencies).
    pub tuning: Option<TuningPlan>,
}

fn field(name: &str, reason: impl Into<String>) -> PlanError {
    PlanError::Design(DesignError::Field {
        field: name.to_string(),
        reason: reason.into(),
    })
}

/// Bits of the right shift that brings the exosystem pair's proven bound into [`TAP_BITS`]
/// with [`TAP_GAIN_BITS`] of gain: the same for both words of the pair.
pub fn exosystem_shift(plan: &Plan) -> u32 {
    let bits = |i: usize| {
        let s = &plan.xhat[i];
        let max_raw = (s.bound * (s.format.frac() as f64).exp2()).ceil() as i128;
        crate::format::unsigned_bits(max_raw.max(1))
    };
    let need = bits(plan.n).max(bits(plan.n + 1));
    need.saturating_sub(TAP_BITS - 1 + TAP_GAIN_BITS)
}

/// The tap's shift for hardware running every member: the largest member's.
pub fn family_exosystem_shift(plans: &[&Plan]) -> u32 {
    plans.iter().map(|p| exosystem_shift(p)).max().unwrap_or(0)
}

/// The least zero-crossing key an input of at least `hz` gives: `-floor(H fs / (2 hz))`.
pub fn zero_crossing_key_at(half_periods: u32, sample_rate_hz: f64, hz: f64) -> i64 {
    -((half_periods as f64 * sample_rate_hz / (2.0 * hz)).floor() as i64)
}

/// The selector's keys: (boundary, up, down), one of each per neighbour pair.
pub type SelectorKeys = (Vec<i64>, Vec<i64>, Vec<i64>);

/// The selector's compare table for ascending member frequencies: (boundary, up, down), or the
/// reason the estimate's resolution cannot order them.
pub fn selector_keys(
    frequencies_hz: &[f64],
    hysteresis_hz: f64,
    key_at: impl Fn(f64) -> i64,
) -> Result<SelectorKeys, String> {
    let mid = |k: usize| (frequencies_hz[k] + frequencies_hz[k + 1]) / 2.0;
    let pairs = 0..frequencies_hz.len().saturating_sub(1);
    let boundary: Vec<i64> = pairs.clone().map(|k| key_at(mid(k))).collect();
    let up: Vec<i64> = pairs
        .clone()
        .map(|k| key_at(mid(k) + hysteresis_hz))
        .collect();
    let down: Vec<i64> = pairs.map(|k| key_at(mid(k) - hysteresis_hz)).collect();
    for k in 0..boundary.len() {
        // Every member reachable (strictly increasing boundaries), the hysteresis realised
        // (down < up) and the neighbours' bands not overlapping.
        let ordered = down[k] <= boundary[k]
            && boundary[k] <= up[k]
            && down[k] < up[k]
            && (k == 0 || (up[k - 1] <= down[k] && boundary[k - 1] < boundary[k]));
        if !ordered {
            return Err(format!("{hysteresis_hz} Hz: the estimate's resolution cannot order the thresholds around {} Hz (down {}, boundary {}, up {}); use a finer estimate or a smaller hysteresis", mid(k), down[k], boundary[k], up[k]));
        }
    }
    Ok((boundary, up, down))
}

/// The table of `spec`'s family plan (None unless `hardware.coefficient_bank = "table"`).
pub fn table_plan(spec: &Spec, fp: &FamilyPlan) -> Result<Option<TablePlan>, PlanError> {
    if spec.coefficient_bank() != CoefficientBank::Table {
        return Ok(None);
    }
    let mut order: Vec<usize> = (0..fp.members.len()).collect();
    order.sort_by(|&a, &b| {
        let (fa, fb) = (&fp.members[a].frequencies_hz, &fp.members[b].frequencies_hz);
        fa.iter()
            .zip(fb)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(fa.len().cmp(&fb.len()))
    });
    let members: Vec<TableMember> = order
        .iter()
        .map(|&k| {
            let m = &fp.members[k];
            TableMember {
                label: m.label.clone(),
                frequencies_hz: m.frequencies_hz.clone(),
                raws: m.plan.coefficients().iter().map(|(_, c)| c.raw).collect(),
            }
        })
        .collect();
    let reset = order.iter().position(|&k| k == 0).unwrap_or(0);
    let tuning = if avc_design::self_tuning::has_estimator(spec)? {
        Some(tuning_plan(spec, fp, &members)?)
    } else {
        None
    };
    Ok(Some(TablePlan {
        members,
        reset,
        tuning,
    }))
}

fn tuning_plan(
    spec: &Spec,
    fp: &FamilyPlan,
    members: &[TableMember],
) -> Result<TuningPlan, PlanError> {
    let st = avc_design::self_tuning::settings(spec);
    let fs = avc_design::workpiece::sample_rate_hz(spec);
    let freqs: Vec<f64> = members.iter().map(|m| m.frequencies_hz[0]).collect();
    let lowest = freqs[0];
    let half = fs / (2.0 * lowest);
    if half * 1.25 >= MAX_HALF_PERIOD as f64 {
        return Err(field(
            "family.frequencies_hz",
            format!("the lowest member, {lowest} Hz, has a half period of {half:.1} samples at {fs} Hz: the estimator's zero-crossing count holds at most {MAX_HALF_PERIOD} (with a quarter to spare, {:.1})", MAX_HALF_PERIOD as f64 / 1.25),
        ));
    }
    let h = st.half_periods;
    let (boundary, up, down) =
        selector_keys(&freqs, st.hysteresis_hz, |g| zero_crossing_key_at(h, fs, g))
            .map_err(|e| field("hardware.self_tuning.hysteresis_hz", e))?;
    let plans: Vec<&Plan> = fp.members.iter().map(|m| &m.plan).collect();
    Ok(TuningPlan {
        shift: family_exosystem_shift(&plans),
        schmitt: st.schmitt,
        half_periods: h,
        settle_samples: st.settle_samples,
        hysteresis_hz: st.hysteresis_hz,
        sample_rate_hz: fs,
        boundary,
        up,
        down,
    })
}
