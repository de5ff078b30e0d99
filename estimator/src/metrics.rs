//! The figures of a self-tuned run: the estimate's error after settling, the time from each step to the right member, member changes and chatter, chirp tracking.

use crate::experiment::{Scenario, Trace};
use crate::family::Family;

/// How long after a step (or the run's start) the estimate counts as settled.
pub const SETTLED_S: f64 = 1.0;

/// The figures of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// Mean and max |estimate - true| (Hz) over settled samples with an estimate.
    pub error_mean_hz: f64,
    pub error_max_hz: f64,
    /// Settled samples without an estimate.
    pub invalid_settled: usize,
    /// Per step: ms from the step to the first sample the right member is active (None: never
    /// within its segment).
    pub to_right_ms: Vec<Option<f64>>,
    /// Per step: member changes within its segment.
    pub changes_per_step: Vec<usize>,
    /// All member changes.
    pub changes: usize,
    /// Changes more than [`SETTLED_S`] after a step (steady segments; in a chirp, not measured).
    pub steady_changes: usize,
    /// Share of samples after the first second with the active member within one family step
    /// (the least spacing) of the disturbance frequency.
    pub tracking: f64,
}

pub fn figures(trace: &Trace, scenario: &Scenario, family: &Family) -> Figures {
    let fs = family.sample_rate_hz;
    let n = trace.active.len();
    let settle = (SETTLED_S * fs).round() as usize;
    let starts: Vec<usize> = scenario
        .steps_s
        .iter()
        .map(|t| (t * fs).round() as usize)
        .collect();
    // Settled: SETTLED_S after the last step (a chirp: after its first second).
    let settled = |k: usize| match starts.iter().rev().find(|&&s| s <= k) {
        Some(&s) => k >= s + settle,
        None => k >= settle,
    };
    let (mut sum, mut max, mut count, mut invalid) = (0.0, 0.0f64, 0usize, 0usize);
    for k in (0..n).filter(|&k| settled(k)) {
        match trace.estimate_hz[k] {
            Some(e) => {
                let err = (e - trace.true_hz[k]).abs();
                sum += err;
                max = max.max(err);
                count += 1;
            }
            None => invalid += 1,
        }
    }
    let changed = |k: usize| k > 0 && trace.active[k] != trace.active[k - 1];
    let mut to_right_ms = Vec::new();
    let mut changes_per_step = Vec::new();
    for (i, &s) in starts.iter().enumerate() {
        let end = starts.get(i + 1).copied().unwrap_or(n).min(n);
        let right = family.nearest(trace.true_hz[s.min(n - 1)]);
        let first = (s..end).find(|&k| trace.active[k] == right);
        to_right_ms.push(first.map(|k| (k - s) as f64 * 1e3 / fs));
        // A change at the step's first sample belongs to it (the selector's output after it).
        changes_per_step.push((s.max(1)..end).filter(|&k| changed(k)).count());
    }
    let changes = (1..n).filter(|&k| changed(k)).count();
    let steady_changes = if starts.is_empty() {
        0
    } else {
        (1..n).filter(|&k| changed(k) && settled(k)).count()
    };
    let step = 2.0 * family.half_spacing_hz();
    let tracked: Vec<bool> = (settle..n)
        .map(|k| (family.frequencies_hz[trace.active[k]] - trace.true_hz[k]).abs() <= step + 1e-9)
        .collect();
    let tracking = tracked.iter().filter(|&&t| t).count() as f64 / tracked.len().max(1) as f64;
    Figures {
        error_mean_hz: if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        },
        error_max_hz: max,
        invalid_settled: invalid,
        to_right_ms,
        changes_per_step,
        changes,
        steady_changes,
        tracking,
    }
}
