//! `avc-hdl simulate`: the closed loop of one spec (`avc_experiments::closed_loop`) printed as text or JSON, its traces written; a schedule or a sweep goes to its own module.

use crate::flags::{checked_amplitude, plan_kind, SimulateOptions};
use crate::{ControllerKind, Formats};
use anyhow::Result;
use avc_design::workpiece::{self, Run};
use avc_design::Spec;
use avc_experiments::closed_loop::{self, ClosedLoop};
use avc_flow::numbers::{fixed, num};
use avc_flow::{load_design, load_spec, Flow};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The y and u traces (controller on) as CSV.
fn write_csv(path: &Path, run: &Run) -> Result<()> {
    let m = run.u[0].len();
    let q = run.y[0].len();
    let mut s = String::from("k");
    for c in 0..q {
        s.push_str(&format!(",y{c}_mm"));
    }
    for c in 0..m {
        s.push_str(&format!(",u{c}_v"));
    }
    s.push('\n');
    for (k, (y, u)) in run.y.iter().zip(&run.u).enumerate() {
        s.push_str(&k.to_string());
        for v in y.iter().chain(u) {
            s.push_str(&format!(",{v:.9e}"));
        }
        s.push('\n');
    }
    crate::commands::write_atomic(path, "csv", s.as_bytes())
}

pub fn simulate(path: Option<PathBuf>, o: SimulateOptions) -> Result<()> {
    let scheduled = load_spec(&path)?;
    if o.sweep.is_some() {
        return crate::sweep_command::simulate(scheduled, o);
    }
    if !scheduled.workpiece.frequency_schedule.is_empty() {
        return crate::frequency_steps::simulate(scheduled, o);
    }
    let SimulateOptions {
        kind,
        seconds,
        amplitude,
        formats,
        json,
        csv,
        plot,
        retune_delay_ms: _,
        sweep: _,
        keep: _,
    } = o;
    let t = Instant::now();
    let flow = match kind {
        ControllerKind::Rtl => Some(Flow::new(load_spec(&path)?)?),
        _ => None,
    };
    let (spec, d) = match &flow {
        Some(f) => (f.spec.clone(), f.design.clone()),
        None => load_design(&path)?,
    };
    if !(seconds.is_finite() && (2.5..=3600.0).contains(&seconds)) {
        crate::usage!("--seconds: must be between 2.5 (the attenuation is measured over the last 2 s) and 3600, got {seconds}");
    }
    let amplitude = checked_amplitude(amplitude, &spec)?;
    if kind == ControllerKind::Rtl && formats != Formats::Analysed {
        crate::usage!(
            "--controller rtl: the RTL is generated from the analysed plan only (drop --formats)"
        );
    }
    let r = closed_loop::run(
        &spec,
        &d,
        flow.as_ref(),
        &closed_loop::Options {
            kind: kind.kind(),
            formats: plan_kind(formats),
            seconds,
            amplitude,
        },
    )?;
    let elapsed = t.elapsed().as_secs_f64();
    if kind == ControllerKind::Rtl && !json {
        outln!(
            "  RTL closed loop equals the fixed-point model's y and u traces at all {} samples",
            r.samples
        );
    }
    write_traces(&spec, &r, csv.as_deref(), plot.as_deref())?;
    let s = Shown {
        spec: &spec,
        r: &r,
        seconds,
        amplitude,
        elapsed,
    };
    if json {
        print_json(&s)
    } else {
        print_text(&s)
    }
}

/// What `simulate` prints of one closed-loop run.
struct Shown<'a> {
    spec: &'a Spec,
    r: &'a ClosedLoop,
    seconds: f64,
    amplitude: f64,
    elapsed: f64,
}

/// The comparison with the float controller as JSON (absent for a float controller).
fn comparison_json(r: &ClosedLoop) -> Option<serde_json::Value> {
    r.comparison.as_ref().map(|c| {
        serde_json::json!({
            "float_attenuation": c.float_attenuation,
            "max_u_diff_vs_float_lsb": c.max_u_diff_vs_float_lsb,
            "max_u_error_vs_exact_lsb": c.max_u_error_vs_exact_lsb,
            "proven_bound_lsb": c.proven_bound_lsb,
        })
    })
}

/// `--csv` and `--plot`.
fn write_traces(
    spec: &Spec,
    r: &ClosedLoop,
    csv: Option<&Path>,
    plot: Option<&Path>,
) -> Result<()> {
    if let Some(p) = csv {
        write_csv(p, &r.on)?;
    }
    if let Some(p) = plot {
        let title = format!(
            "{}: {} controller, attenuation {} %",
            spec.name,
            r.label,
            fixed(r.attenuation[0] * 100.0, 1)
        );
        let svg = avc_report::svg_plot::runs_svg(&title, &r.off, &r.on, 1.0 / r.sample_rate_hz);
        crate::commands::write_atomic(p, "svg", svg.as_bytes())?;
    }
    Ok(())
}

/// `--json`.
fn print_json(s: &Shown) -> Result<()> {
    let (spec, r, seconds, amplitude, elapsed) = (s.spec, s.r, s.seconds, s.amplitude, s.elapsed);
    let (off, on, att, window) = (&r.off, &r.on, &r.attenuation, r.window);
    let m = att.len();
    let comparison = comparison_json(r);
    let mut v = serde_json::json!({
        "spec": spec.name,
        "controller": r.label,
        "seconds": seconds,
        "amplitude_v": amplitude,
        "attenuation": att,
        "amplitude_off_mm": (0..m).map(|c| workpiece::amplitude(&off.y, c, window)).collect::<Vec<_>>(),
        "amplitude_on_mm": (0..m).map(|c| workpiece::amplitude(&on.y, c, window)).collect::<Vec<_>>(),
        "mean_off_mm": (0..m).map(|c| closed_loop::mean_of(&off.y, c, window)).collect::<Vec<_>>(),
        "mean_on_mm": (0..m).map(|c| closed_loop::mean_of(&on.y, c, window)).collect::<Vec<_>>(),
        "max_abs_u_v": on.max_abs_u,
        "phi1": on.phi1,
        "phi2": on.phi2,
        "elapsed_s": elapsed,
    });
    // Present only with a fixed or rtl controller (never null).
    if let Some(c) = comparison {
        v["comparison"] = c;
    }
    outln!("{}", serde_json::to_string_pretty(&v)?);
    Ok(())
}

/// The attenuation per output, the means with a sensor offset, the comparison with the float
/// controller.
fn print_text(s: &Shown) -> Result<()> {
    let (spec, r, seconds, amplitude, elapsed) = (s.spec, s.r, s.seconds, s.amplitude, s.elapsed);
    let (off, on, att, window) = (&r.off, &r.on, &r.attenuation, r.window);
    let rate = r.sample_rate_hz;
    let comparison = comparison_json(r);
    outln!(
        "simulate {} with the {} controller, {} s at {}, disturbance {} V",
        spec.name,
        r.label,
        num(seconds),
        avc_design::spec::hertz_text(rate),
        num(amplitude)
    );
    for (c, a) in att.iter().enumerate() {
        outln!(
            "  output {c}: amplitude off {} mm, on {} mm, attenuation {} %",
            fixed(workpiece::amplitude(&off.y, c, window), 5),
            fixed(workpiece::amplitude(&on.y, c, window), 5),
            fixed(a * 100.0, 1)
        );
        if !spec.workpiece.offsets.is_empty() {
            // The attenuation ignores the mean; a sensor offset (the bias mode) shows here.
            let added: f64 = spec.workpiece.offsets.iter().map(|o| o.mm[c]).sum();
            outln!(
                "  output {c}: mean off {} mm, on {} mm (workpiece.offsets add {} mm in all)",
                fixed(closed_loop::mean_of(&off.y, c, window), 5),
                fixed(closed_loop::mean_of(&on.y, c, window), 5),
                num(added)
            );
        }
    }
    outln!(
        "  max |u| = {} V, final phi1 = {}, phi2 = {}",
        fixed(on.max_abs_u, 4),
        fixed(on.phi1, 5),
        fixed(on.phi2, 5)
    );
    if let Some(c) = &comparison {
        let f = |k: &str| c[k].as_f64().unwrap_or(f64::NAN);
        outln!(
            "  float controller on the same scenario: attenuation {} %; largest |u - u_float| = {} DAC LSB",
            fixed(c["float_attenuation"][0].as_f64().unwrap_or(f64::NAN) * 100.0, 1),
            fixed(f("max_u_diff_vs_float_lsb"), 1)
        );
        outln!(
            "  rounding error along this run: largest |u_fixed - u_exact| = {} DAC LSB, proven bound {} LSB",
            fixed(f("max_u_error_vs_exact_lsb"), 4),
            fixed(f("proven_bound_lsb"), 4)
        );
    }
    outln!("  ({} ms)", fixed(elapsed * 1e3, 1));
    Ok(())
}
