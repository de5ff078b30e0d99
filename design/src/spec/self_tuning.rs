//! `[hardware.self_tuning]`: the on-chip frequency estimator and member selector's settings, and their checks against the family.
//!
//! The defaults are the estimator choice measured in the `avc-estimator` crate (zero crossings
//! of the observer's exosystem estimate through the prefilter, 6 half periods, Schmitt +-256
//! tap LSB, hysteresis 0.15 Hz, settling 60 samples: the steps' right member within 300 ms with
//! no steady change in the noisy runs; 8 half periods and 40 samples took up to 345 ms).

use super::{CoefficientBank, Spec};
use crate::error::{DesignError, Result};
use serde::{Deserialize, Serialize};

/// The most half periods the zero-crossing estimator sums (its ring's length).
pub const MAX_HALF_PERIODS: u32 = 8;
/// The longest settling time the selector counts (a 16-bit counter).
pub const MAX_SETTLE_SAMPLES: u32 = 65_535;
/// The Schmitt threshold is below the tap's full scale (18-bit signed words).
pub const MAX_SCHMITT: i64 = (1 << 17) - 1;

/// See the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelfTuningSpec {
    /// Half periods summed per estimate: even, 2..=8.
    #[serde(default = "default_halves")]
    pub half_periods: u32,
    /// Samples the estimate must stay nearer another member before the selector switches.
    #[serde(default = "default_settle")]
    pub settle_samples: u32,
    /// Hz past the midpoint between neighbours before the selector leaves a member.
    #[serde(default = "default_hysteresis")]
    pub hysteresis_hz: f64,
    /// The zero-crossing comparator's hysteresis in tap LSB.
    #[serde(default = "default_schmitt")]
    pub schmitt: i64,
}

fn default_halves() -> u32 {
    6
}
fn default_settle() -> u32 {
    60
}
fn default_hysteresis() -> f64 {
    0.15
}
fn default_schmitt() -> i64 {
    256
}

impl Default for SelfTuningSpec {
    fn default() -> Self {
        SelfTuningSpec {
            half_periods: default_halves(),
            settle_samples: default_settle(),
            hysteresis_hz: default_hysteresis(),
            schmitt: default_schmitt(),
        }
    }
}

fn field(name: &str, reason: impl Into<String>) -> DesignError {
    DesignError::Field {
        field: name.to_string(),
        reason: reason.into(),
    }
}

/// The single frequencies of the family's members (the spec's own and the `[family]`'s),
/// ascending and distinct (None: some member has several). Reads the sets only: the members
/// are validated as specs of their own elsewhere (this runs inside that validation).
pub fn member_frequencies(spec: &Spec) -> Result<Option<Vec<f64>>> {
    let own = &spec.disturbance.frequencies_hz;
    let mut sets = vec![own.clone()];
    if let Some(family) = &spec.family {
        sets.extend(family.frequency_sets(own.len())?);
    }
    let mut f = Vec::new();
    for set in sets {
        match set.as_slice() {
            [hz] => f.push(*hz),
            _ => return Ok(None),
        }
    }
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * a.abs().max(1.0));
    Ok(Some(f))
}

/// Whether the table design gets the estimator and selector (`auto_tune`): a table of at least
/// two single-frequency members.
pub fn has_estimator(spec: &Spec) -> Result<bool> {
    if spec.coefficient_bank() != CoefficientBank::Table {
        return Ok(false);
    }
    Ok(member_frequencies(spec)?.is_some_and(|f| f.len() >= 2))
}

/// The settings in use (the spec's or the defaults).
pub fn settings(spec: &Spec) -> SelfTuningSpec {
    spec.hardware.self_tuning.clone().unwrap_or_default()
}

/// Refuses a table without a family, self-tuning without a table or with fewer than two
/// single-frequency members, and settings out of range (named, with the limit).
pub fn validate(spec: &Spec) -> Result<()> {
    let table = spec.coefficient_bank() == CoefficientBank::Table;
    if table && spec.family.is_none() {
        return Err(field(
            "hardware.coefficient_bank",
            "\"table\" stores every [family] member on chip: the spec has no [family]",
        ));
    }
    let Some(st) = &spec.hardware.self_tuning else {
        return Ok(());
    };
    if !table {
        return Err(field(
            "hardware.self_tuning",
            "the on-chip selector picks members of a table: it needs hardware.coefficient_bank = \"table\"",
        ));
    }
    let freqs =
        match member_frequencies(spec)? {
            Some(f) if f.len() >= 2 => f,
            Some(f) => {
                return Err(field(
                    "hardware.self_tuning",
                    format!(
                    "auto_tune needs a family of at least 2 members to pick from; this one has {}",
                    f.len()
                ),
                ))
            }
            None => return Err(field(
                "hardware.self_tuning",
                "the estimator measures one frequency: every family member must have exactly one",
            )),
        };
    let h = st.half_periods;
    if !(2..=MAX_HALF_PERIODS).contains(&h) || h % 2 != 0 {
        return Err(field(
            "hardware.self_tuning.half_periods",
            format!("must be even and in [2, {MAX_HALF_PERIODS}], got {h}"),
        ));
    }
    if st.settle_samples == 0 || st.settle_samples > MAX_SETTLE_SAMPLES {
        return Err(field(
            "hardware.self_tuning.settle_samples",
            format!(
                "must be in [1, {MAX_SETTLE_SAMPLES}] samples (a 16-bit counter), got {}",
                st.settle_samples
            ),
        ));
    }
    let spacing = freqs
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let half = spacing / 2.0;
    if !(st.hysteresis_hz.is_finite() && st.hysteresis_hz > 0.0 && st.hysteresis_hz < half) {
        return Err(field(
            "hardware.self_tuning.hysteresis_hz",
            format!(
                "must be in (0, {half} Hz) (half the least spacing of the family's members), got {}",
                st.hysteresis_hz
            ),
        ));
    }
    if !(0..=MAX_SCHMITT).contains(&st.schmitt) {
        return Err(field(
            "hardware.self_tuning.schmitt",
            format!("must be in [0, {MAX_SCHMITT}] tap LSB, got {}", st.schmitt),
        ));
    }
    Ok(())
}
