//! The family the selector picks from: member frequencies in ascending order and the sample rate, read from a spec's `[family]`.

use crate::error::{field, Result};
use avc_design::Spec;

/// At most this many members: the selector's compare table has one entry per neighbour pair.
pub const MAX_MEMBERS: usize = 64;

/// The members' frequencies (ascending, distinct) and the rate the estimators run at.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub frequencies_hz: Vec<f64>,
    pub sample_rate_hz: f64,
}

impl Family {
    /// Checks the members: 2 to [`MAX_MEMBERS`], ascending, finite, below half the sample rate.
    pub fn new(frequencies_hz: Vec<f64>, sample_rate_hz: f64) -> Result<Family> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(field(
                "sample_rate_hz",
                format!("must be a finite rate > 0 Hz, got {sample_rate_hz}"),
            ));
        }
        if frequencies_hz.len() < 2 || frequencies_hz.len() > MAX_MEMBERS {
            return Err(field(
                "family.frequencies_hz",
                format!(
                    "{} members: self-tuning needs between 2 and {MAX_MEMBERS}",
                    frequencies_hz.len()
                ),
            ));
        }
        let nyquist = sample_rate_hz / 2.0;
        for (k, f) in frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && *f > 0.0 && *f < nyquist / 4.0) {
                return Err(field(
                    "family.frequencies_hz",
                    format!("member {k}: {f} Hz is not in (0, {} Hz) (an eighth of the sample rate, where the estimators' small-angle tables hold)", nyquist / 4.0),
                ));
            }
            if k > 0 && *f <= frequencies_hz[k - 1] {
                return Err(field(
                    "family.frequencies_hz",
                    format!("member {k}: {f} Hz is not above the member before it"),
                ));
            }
        }
        Ok(Family {
            frequencies_hz,
            sample_rate_hz,
        })
    }

    /// The family of a spec with a single-frequency `[family]`, sorted by frequency.
    pub fn of_spec(spec: &Spec) -> Result<Family> {
        let mut f: Vec<f64> = Vec::new();
        for m in spec.family_members()? {
            match m.frequencies_hz.as_slice() {
                [hz] => f.push(*hz),
                other => {
                    return Err(field(
                        "family.frequencies_hz",
                        format!(
                            "a member has {} frequencies; the estimator tracks one",
                            other.len()
                        ),
                    ))
                }
            }
        }
        f.sort_by(f64::total_cmp);
        Family::new(f, avc_design::workpiece::sample_rate_hz(spec))
    }

    pub fn len(&self) -> usize {
        self.frequencies_hz.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frequencies_hz.is_empty()
    }

    /// The boundary between members k and k + 1: their mean frequency.
    pub fn boundary_hz(&self, k: usize) -> f64 {
        0.5 * (self.frequencies_hz[k] + self.frequencies_hz[k + 1])
    }

    /// Half the smallest spacing between neighbours (the hysteresis must stay below it).
    pub fn half_spacing_hz(&self) -> f64 {
        self.frequencies_hz
            .windows(2)
            .map(|w| 0.5 * (w[1] - w[0]))
            .fold(f64::INFINITY, f64::min)
    }

    /// The member nearest `hz` (the lower one on a tie), for the harness and the tests.
    pub fn nearest(&self, hz: f64) -> usize {
        (0..self.len() - 1)
            .filter(|&k| hz > self.boundary_hz(k))
            .count()
    }
}

/// The selector's table is built from the members' frequencies.
impl AsRef<[f64]> for Family {
    fn as_ref(&self) -> &[f64] {
        &self.frequencies_hz
    }
}
