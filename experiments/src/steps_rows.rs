//! Fig. 9 as rows from the scheduled run (18 -> 17 -> 16 -> 15 -> 14 Hz): (a) the paper's printed LQR and the designed LQR, (b) the 15 Hz AVC never retuned, (c) the AVC with frequency feedback (the host retunes it to the measured frequency), per segment.

use crate::error::Result;
use crate::frequency_steps::{measure, Steps};
use crate::workpiece_rows::Row;
use crate::ControllerKind;
use avc_design::spec::num_text;
use avc_design::Spec;

const STEPS: &str = include_str!("../../examples/paper-frequency-steps.toml");
/// The host's delay after each step (ms), `simulate`'s default.
const DELAY_MS: f64 = 200.0;
/// The last segment's length (s): the others are the schedule's 10 s.
const LAST_S: f64 = 10.0;

fn run(kind: ControllerKind) -> Result<(Spec, Steps)> {
    let spec = Spec::from_toml(STEPS)?;
    let st = measure(&spec, kind, spec.workpiece.amplitude, LAST_S, DELAY_MS)?;
    Ok((spec, st))
}

/// Rows per segment: (b), (c) with (c) - (b), the printed LQR and the designed LQR (float; the
/// AVC's rows also in the fixed-point model, retuned through the family plan's member plans).
pub fn rows() -> Result<Vec<Row>> {
    let (spec, fl) = run(ControllerKind::Float)?;
    let lqr = avc_design::lqr_design::design_lqr(&spec)?;
    let w = lqr.weights;
    let (_, fx) = run(ControllerKind::Fixed)?;
    let exp = "designed at 15 Hz, real frequency 18 -> 17 -> 16 -> 15 -> 14 Hz (Fig. 9, the scheduled run, 10 s segments)";
    let mut rows = Vec::new();
    let seg = |s: &crate::frequency_steps::SegmentResult| format!("{} Hz", num_text(s.hz));
    for (a, b) in fl.segments.iter().zip(&fx.segments) {
        rows.push(Row {
            experiment: exp.into(),
            case: format!("(b) AVC never retuned, {}", seg(a)),
            metric: "attenuation %".into(),
            paper: "65-83 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: Some(a.fixed),
            fixed: Some(b.fixed),
            note: "the internal model stays at 15 Hz; our model (17) also attenuates less than the paper's at 14-17 Hz (the paper used a model per frequency it did not print)".into(),
        });
    }
    for (a, b) in fl.segments.iter().zip(&fx.segments) {
        rows.push(Row {
            experiment: exp.into(),
            case: format!("(c) AVC with frequency feedback (host retune), {}", seg(a)),
            metric: "attenuation %".into(),
            paper: "better than (b)".into(),
            paper_value: None,
            float: Some(a.retuned),
            fixed: Some(b.retuned),
            note: format!(
                "the host loads the family member for the measured frequency (the {} member of the spec's {} in its [family], {} ms after the step): the paper's adaptive law \"based on the real vibration frequency which was assumed measurable\"; (c) - (b) = {:+.1} points float, {:+.1} fixed point{}",
                fl.labels.get(a.member).map_or("?", |s| s.as_str()),
                fl.members.len(),
                num_text(DELAY_MS),
                a.retuned - a.fixed,
                b.retuned - b.fixed,
                if (a.retuned - a.fixed).abs() < 2.0 {
                    ": in our model the actuator limit binds (each member saturates at its own frequency as the 15 Hz design does), so retuning gains little"
                } else {
                    ""
                }
            ),
        });
    }
    for a in &fl.segments {
        rows.push(Row {
            experiment: exp.into(),
            case: format!("(a) LQR, paper's gains, {}", seg(a)),
            metric: "attenuation %".into(),
            paper: "36-66 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: a.lqr,
            fixed: None,
            note: "the printed K and L do not reproduce the paper's LQR on our model (with the observer sign that is stable, u = -K xhat barely moves y); float only".into(),
        });
        rows.push(Row {
            experiment: exp.into(),
            case: format!("(a) LQR, designed (plant only), {}", seg(a)),
            metric: "attenuation %".into(),
            paper: "36-66 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: a.designed,
            fixed: None,
            note: format!(
                "discrete LQR and Kalman predictor on (A, B, C) without the exosystem, weights q = {}, r = {}, w = {}, v = {}: max |u| {} V against its limit {} V; section 4.2 shows what stronger output weights do; float only",
                num_text(w.q),
                num_text(w.r),
                num_text(w.w),
                num_text(w.v),
                fl.designed.as_ref().map_or("n/a".into(), |r| format!("{:.4}", r.max_abs_u)),
                num_text(lqr.limit[0])
            ),
        });
    }
    Ok(rows)
}
