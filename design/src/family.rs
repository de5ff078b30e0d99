//! A family of designs for one hardware: the spec with its disturbance frequencies replaced, member by member.

use crate::error::{DesignError, Result};
use crate::spec::family_spec::field;
use crate::spec::{hertz_text, Spec};

// The `[family]` section is part of the spec's schema; its types live there.
pub use crate::spec::family_spec::{
    FamilyFrequencies, FamilySpec, FrequencyGrid, FrequencySet, MAX_FAMILY_MEMBERS,
};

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
