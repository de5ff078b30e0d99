//! `[family]`: the operating range one bitstream must cover, as the spec gives it.

use crate::error::{DesignError, Result};
use serde::{Deserialize, Serialize};

use super::MIN_FREQUENCY_HZ;
/// At most this many members: each one is designed and proven, and the bank image lists them.
pub const MAX_FAMILY_MEMBERS: usize = 256;

/// `[family]`: the operating range one bitstream must cover.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilySpec {
    /// `{ from, to, step }` (single-frequency disturbance) or a list of members, each a
    /// frequency or a list of frequencies (one per disturbance frequency of the spec).
    pub frequencies_hz: FamilyFrequencies,
}

/// A list is tried first: serde reads a struct from a sequence too, so with the grid first
/// `[45, 50, 55]` would be taken as `{ from = 45, to = 50, step = 55 }` (55 Hz dropped).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FamilyFrequencies {
    List(Vec<FrequencySet>),
    Grid(FrequencyGrid),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencyGrid {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FrequencySet {
    One(f64),
    Several(Vec<f64>),
}

/// An error in `family.frequencies_hz`.
pub(crate) fn field(reason: impl Into<String>) -> DesignError {
    DesignError::Field {
        field: "family.frequencies_hz".into(),
        reason: reason.into(),
    }
}

impl FamilySpec {
    /// The members' frequency sets in the order given, sizes checked before anything is built.
    pub fn frequency_sets(&self, per_member: usize) -> Result<Vec<Vec<f64>>> {
        let sets = match &self.frequencies_hz {
            FamilyFrequencies::Grid(g) => {
                for (name, v) in [("from", g.from), ("to", g.to), ("step", g.step)] {
                    if !v.is_finite() || v <= 0.0 {
                        return Err(field(format!(
                            "`{name}` must be a finite frequency > 0 Hz, got {v}"
                        )));
                    }
                }
                if g.to < g.from {
                    return Err(field(format!(
                        "`to` ({} Hz) is below `from` ({} Hz)",
                        g.to, g.from
                    )));
                }
                if per_member != 1 {
                    return Err(field(format!(
                        "a {{ from, to, step }} grid replaces one frequency, but the spec's disturbance has {per_member}: give a list of frequency sets"
                    )));
                }
                let count = ((g.to - g.from) / g.step + 1e-9).floor() + 1.0;
                if count > MAX_FAMILY_MEMBERS as f64 {
                    return Err(field(format!(
                        "{count} members ({} to {} Hz in steps of {} Hz): at most {MAX_FAMILY_MEMBERS}",
                        g.from, g.to, g.step
                    )));
                }
                (0..count as usize)
                    .map(|k| vec![g.from + k as f64 * g.step])
                    .collect()
            }
            FamilyFrequencies::List(list) => {
                if list.is_empty() || list.len() > MAX_FAMILY_MEMBERS {
                    return Err(field(format!(
                        "{} members: give between 1 and {MAX_FAMILY_MEMBERS}",
                        list.len()
                    )));
                }
                list.iter()
                    .map(|s| match s {
                        FrequencySet::One(f) => vec![*f],
                        FrequencySet::Several(v) => v.clone(),
                    })
                    .collect::<Vec<_>>()
            }
        };
        for (k, set) in sets.iter().enumerate() {
            if set.len() != per_member {
                return Err(field(format!(
                    "member {k} has {} frequencies, the spec's disturbance has {per_member}",
                    set.len()
                )));
            }
            if let Some(f) = set
                .iter()
                .find(|f| !(f.is_finite() && **f >= MIN_FREQUENCY_HZ))
            {
                return Err(field(format!(
                    "member {k}: {f} is not a frequency of at least {MIN_FREQUENCY_HZ} Hz"
                )));
            }
        }
        Ok(sets)
    }
}
