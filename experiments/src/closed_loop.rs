//! The closed loop of one spec with one form of its controller against the simulated workpiece: attenuation off and on, and for the fixed point and the RTL their agreement with the float controller, the exact law and each other.

use crate::error::Result;
use crate::ControllerKind;
use avc_design::controller::Controller;
use avc_design::workpiece::{self, Run};
use avc_design::{Design, FloatController, Spec};
use avc_flow::{Context, Flow, Hdl};
use avc_plan::PlanKind;
use std::path::Path;

/// The controller of `kind` for the designed `d`: the fixed-point model in the formats of
/// `formats` (the flow's own plan when analysed), the RTL the flow generated (built once).
pub fn controller(
    spec: &Spec,
    d: &Design,
    kind: ControllerKind,
    formats: PlanKind,
    flow: Option<&Flow>,
) -> Result<Box<dyn Controller>> {
    match kind {
        ControllerKind::Float => Ok(Box::new(FloatController::new(d))),
        ControllerKind::Lqr => {
            let lqr = avc_design::lqr_design::design_lqr(spec)
                .with_context(|| format!("cannot design the LQR of {}", spec.name))?;
            Ok(Box::new(avc_design::lqr_design::DesignedLqr::new(&lqr)))
        }
        ControllerKind::Fixed => {
            let label = match formats {
                PlanKind::Analysed => "fixed",
                PlanKind::Uniform => "fixed (uniform baseline)",
                PlanKind::OneWord => "fixed (one-word baseline)",
            };
            let p = match (formats, flow) {
                (PlanKind::Analysed, Some(f)) => f.plan.clone(),
                _ => avc_flow::plan_of(spec, d, formats)?,
            };
            Ok(Box::new(fixed_model::FixedController::new(
                &p, &spec.io, label,
            )))
        }
        ControllerKind::Rtl => {
            let Some(flow) = flow else {
                avc_flow::bail!("--controller rtl needs the generated design");
            };
            let design = flow.rtl(Hdl::Verilog, None, Path::new("out"))?;
            Ok(Box::new(testbench::rtl::RtlController::new(&design)?))
        }
    }
}

/// What one closed-loop run takes.
pub struct Options {
    pub kind: ControllerKind,
    /// The fixed-point model's formats.
    pub formats: PlanKind,
    pub seconds: f64,
    /// The disturbance amplitude (V, > 0).
    pub amplitude: f64,
}

/// The fixed point (or the RTL) against the float controller on the same scenario, and the
/// rounding error along the run against the proven bound.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub float_attenuation: Vec<f64>,
    pub max_u_diff_vs_float_lsb: f64,
    pub max_u_error_vs_exact_lsb: f64,
    pub proven_bound_lsb: f64,
}

/// One closed-loop run: the workpiece with the controller off and on.
pub struct ClosedLoop {
    pub label: String,
    pub sample_rate_hz: f64,
    pub samples: usize,
    /// The last samples the attenuation and the means are taken over (2 s).
    pub window: usize,
    pub off: Run,
    pub on: Run,
    /// 1 - A_on / A_off per output.
    pub attenuation: Vec<f64>,
    /// With a fixed-point or RTL controller.
    pub comparison: Option<Comparison>,
}

/// Runs `spec` (designed as `d`; `flow` for the RTL) for `o.seconds` with the controller off
/// and with the controller of `o.kind`. The RTL's traces are checked equal to the fixed-point
/// model's, sample by sample.
pub fn run(spec: &Spec, d: &Design, flow: Option<&Flow>, o: &Options) -> Result<ClosedLoop> {
    let rate = workpiece::sample_rate_hz(spec);
    let samples = (o.seconds * rate).round() as usize;
    let window = (2.0 * rate).round() as usize;
    let off = workpiece::run(spec, o.amplitude, samples, None)?;
    let mut ctrl = controller(spec, d, o.kind, o.formats, flow)?;
    let on = workpiece::run(spec, o.amplitude, samples, Some(ctrl.as_mut()))?;
    let attenuation = (0..d.m())
        .map(|c| workpiece::attenuation(&off, &on, c, window))
        .collect();
    let comparison = match o.kind {
        ControllerKind::Float | ControllerKind::Lqr => None,
        _ => Some(compare_with_float(spec, d, o, samples, window, &off, &on)?),
    };
    if o.kind == ControllerKind::Rtl {
        // The RTL is bit-exact with the model: its traces must be the model's, exactly.
        let p = avc_flow::plan_of(spec, d, o.formats)?;
        let mut model = fixed_model::FixedController::new(&p, &spec.io, "fixed");
        let fixed = workpiece::run(spec, o.amplitude, samples, Some(&mut model))?;
        if let Some(k) = (0..samples).find(|&k| fixed.u[k] != on.u[k] || fixed.y[k] != on.y[k]) {
            avc_flow::bail!("the RTL's closed loop departs from the fixed-point model's at sample {k}: u {:?} vs {:?}", on.u[k], fixed.u[k]);
        }
    }
    Ok(ClosedLoop {
        label: ctrl.label().to_string(),
        sample_rate_hz: rate,
        samples,
        window,
        off,
        on,
        attenuation,
        comparison,
    })
}

fn compare_with_float(
    spec: &Spec,
    d: &Design,
    o: &Options,
    samples: usize,
    window: usize,
    off: &Run,
    on: &Run,
) -> Result<Comparison> {
    let mut float = FloatController::new(d);
    let fl = workpiece::run(spec, o.amplitude, samples, Some(&mut float))?;
    let lsb = spec.io.dac_lsb_v();
    let diff =
        on.u.iter()
            .zip(&fl.u)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / lsb))
            .fold(0.0, f64::max);
    let p = avc_flow::plan_of(spec, d, o.formats)?;
    let adc: Vec<Vec<i64>> = on.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect();
    let mut model = fixed_model::FixedModel::new(&p, &spec.io);
    let err = fixed_model::exact::largest_error(&mut model, &adc, true)?;
    Ok(Comparison {
        float_attenuation: (0..d.m())
            .map(|c| workpiece::attenuation(off, &fl, c, window))
            .collect(),
        max_u_diff_vs_float_lsb: diff,
        max_u_error_vs_exact_lsb: err,
        proven_bound_lsb: p.output_error_bound,
    })
}

/// Mean of output `channel` over the last `window` samples (where a sensor offset shows).
pub fn mean_of(y: &[Vec<f64>], channel: usize, window: usize) -> f64 {
    let tail = &y[y.len().saturating_sub(window)..];
    tail.iter().map(|v| v[channel]).sum::<f64>() / tail.len().max(1) as f64
}

/// `run`'s closed loop: the float controller, the fixed-point model and the RTL of `flow`
/// (10 s, the spec's amplitude), each run handed to `each` as it ends with its attenuation per
/// output (last 2 s); the RTL's traces checked equal to the model's (a difference is a
/// mismatch). Returns (off, the RTL's run).
pub fn three_forms(flow: &Flow, each: &mut dyn FnMut(&str, &Run, &[f64])) -> Result<(Run, Run)> {
    let (spec, d) = (&flow.spec, &flow.design);
    let rate = workpiece::sample_rate_hz(spec);
    let samples = (10.0 * rate) as usize;
    let window = (2.0 * rate) as usize;
    let off = workpiece::run(spec, spec.workpiece.amplitude, samples, None)?;
    let mut runs = Vec::new();
    for kind in [
        ControllerKind::Float,
        ControllerKind::Fixed,
        ControllerKind::Rtl,
    ] {
        let mut c = controller(spec, d, kind, PlanKind::Analysed, Some(flow))?;
        let on = workpiece::run(spec, spec.workpiece.amplitude, samples, Some(c.as_mut()))?;
        let att: Vec<f64> = (0..d.m())
            .map(|ch| workpiece::attenuation(&off, &on, ch, window))
            .collect();
        each(&c.label(), &on, &att);
        runs.push(on);
    }
    if runs[1].u != runs[2].u || runs[1].y != runs[2].y {
        return Err(avc_flow::FlowError::Mismatch(
            "the RTL's closed loop departs from the fixed-point model's".into(),
        )
        .into());
    }
    let rtl = runs.swap_remove(2);
    Ok((off, rtl))
}
