//! A family of designs for one hardware: the spec with its disturbance frequencies replaced, member by member.

use crate::error::{DesignError, Result};
use crate::spec::{hertz_text, Spec, MIN_FREQUENCY_HZ};
use serde::{Deserialize, Serialize};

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

fn field(reason: impl Into<String>) -> DesignError {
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

/// One member of a family: its frequencies and the spec designed for them.
#[derive(Debug, Clone)]
pub struct Member {
    pub frequencies_hz: Vec<f64>,
    pub spec: Spec,
}

/// The label of a member: its frequencies, e.g. `12.5 Hz` or `10 Hz + 20 Hz`.
pub fn member_label(frequencies_hz: &[f64]) -> String {
    frequencies_hz
        .iter()
        .map(|f| hertz_text(*f))
        .collect::<Vec<_>>()
        .join(" + ")
}

impl Spec {
    /// The spec with its disturbance frequencies replaced (the family and the workpiece stay).
    pub fn with_frequencies(&self, frequencies_hz: &[f64]) -> Spec {
        let mut s = self.clone();
        s.disturbance.frequencies_hz = frequencies_hz.to_vec();
        s
    }

    /// The family's members, the reset member (the spec's own disturbance) first; a spec without
    /// `[family]` is a family of one. Each member is validated as a spec of its own.
    pub fn family_members(&self) -> Result<Vec<Member>> {
        let own = self.disturbance.frequencies_hz.clone();
        let mut sets = vec![own.clone()];
        if let Some(family) = &self.family {
            for set in family.frequency_sets(own.len())? {
                if !sets.iter().any(|s| same_set(s, &set)) {
                    sets.push(set);
                }
            }
        }
        sets.into_iter()
            .map(|set| {
                let spec = self.with_frequencies(&set);
                spec.validate().map_err(|e| match e {
                    DesignError::Field { field: f, reason } if set != own => {
                        field(format!("member {}: {f}: {reason}", member_label(&set)))
                    }
                    other => other,
                })?;
                Ok(Member {
                    frequencies_hz: set,
                    spec,
                })
            })
            .collect()
    }
}

fn same_set(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * x.abs().max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets(toml_text: &str) -> Vec<Vec<f64>> {
        let f: FamilySpec = toml::from_str(toml_text).unwrap();
        f.frequency_sets(1).unwrap()
    }

    #[test]
    fn a_list_of_three_numbers_is_three_members_and_a_grid_is_a_table() {
        assert_eq!(
            sets("frequencies_hz = [45.0, 50.0, 55.0]"),
            vec![vec![45.0], vec![50.0], vec![55.0]]
        );
        assert_eq!(
            sets("frequencies_hz = [8, 10, 600]"),
            vec![vec![8.0], vec![10.0], vec![600.0]]
        );
        assert_eq!(
            sets("frequencies_hz = { from = 8.0, to = 9.0, step = 0.5 }"),
            vec![vec![8.0], vec![8.5], vec![9.0]]
        );
    }
}
