//! The designed LQR's weight study: the plant-only LQR at the 15 Hz design's frequency with output weights from 1 to 1e6.

use crate::error::Result;
use avc_design::lqr_design::{design_lqr, DesignedLqr, LqrWeights};
use avc_design::workpiece;
use avc_design::Spec;
use avc_flow::Context;
use serde::{Deserialize, Serialize};

/// The output weights of the LQR weight study (r = 1, the Kalman weights at their defaults).
const STUDY_Q: [f64; 4] = [1.0, 1e2, 1e4, 1e6];

/// The designed LQR at the 15 Hz design's own frequency, with one output weight.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WeightPoint {
    pub q: f64,
    pub r: f64,
    pub k: Vec<f64>,
    pub attenuation_pct: f64,
    pub max_abs_u_v: f64,
    pub u_limit_v: f64,
    /// Share of the samples (last 2 s) at the limit.
    pub saturated_pct: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_margin_db: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_margin_deg: Option<f64>,
}

const PAPER_15: &str = include_str!("../../examples/paper-15hz.toml");

/// Runs the study: one closed loop per output weight (`quick`: shorter runs).
pub fn weight_study(quick: bool) -> Result<Vec<WeightPoint>> {
    let base = Spec::from_toml(PAPER_15)?;
    let seconds = crate::sweep_rows::seconds_per_point(quick);
    let rate = workpiece::sample_rate_hz(&base);
    let n = (seconds * rate).round() as usize;
    let window = (crate::sweep::WINDOW_S * rate).round() as usize;
    let amp = base.workpiece.amplitude;
    let off = workpiece::run(&base, amp, n, None)?;
    let mut out = Vec::new();
    for q in STUDY_Q {
        let mut spec = base.clone();
        spec.design.lqr = Some(LqrWeights {
            q,
            ..LqrWeights::default()
        });
        let d = design_lqr(&spec).with_context(|| format!("the LQR with q = {q}"))?;
        let mut c = DesignedLqr::new(&d);
        let on = workpiece::run(&spec, amp, n, Some(&mut c))?;
        let tail = &on.u[on.u.len().saturating_sub(window)..];
        let at_limit = tail.iter().filter(|u| u[0].abs() >= d.limit[0]).count();
        out.push(WeightPoint {
            q,
            r: d.weights.r,
            k: d.k.iter().copied().collect(),
            attenuation_pct: 100.0 * workpiece::attenuation(&off, &on, 0, window),
            max_abs_u_v: on.max_abs_u,
            u_limit_v: d.limit[0],
            saturated_pct: 100.0 * at_limit as f64 / tail.len().max(1) as f64,
            gain_margin_db: d.margins.and_then(|m| m.gain_margin_db),
            phase_margin_deg: d.margins.and_then(|m| m.phase_margin_deg),
        });
    }
    Ok(out)
}
