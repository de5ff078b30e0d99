//! `simulate SPEC --sweep FROM:TO:STEP [--keep 50]` (the frequency-deviation sweep on a user's spec), and the designed LQR's part of `design`'s output.

use crate::flags::SimulateOptions;
use crate::{Formats, Usage};
use anyhow::{bail, Result};
use avc_design::lqr_design::{design_lqr, LqrDesign};
use avc_design::spec::num_text;
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::sweep::{self, SweepRange, SweepResult};
use std::time::Instant;

/// The spec's LQR: an error when `[design.lqr]` was given and cannot be designed (exit 1, the
/// field named); with the defaults, a failure is shown as a note instead.
pub fn lqr_of(spec: &Spec) -> Result<std::result::Result<LqrDesign, String>> {
    match design_lqr(spec) {
        Ok(d) => Ok(Ok(d)),
        Err(e) if spec.design.lqr.is_some() => {
            Err(anyhow::Error::new(e).context(format!("cannot design the LQR of {}", spec.name)))
        }
        Err(e) => Ok(Err(e.to_string())),
    }
}

pub fn lqr_json(lqr: &std::result::Result<LqrDesign, String>) -> serde_json::Value {
    match lqr {
        Ok(d) => d.to_json(),
        Err(e) => serde_json::json!({ "error": e }),
    }
}

/// The LQR's lines of `design`'s text.
pub fn lqr_text(lqr: &std::result::Result<LqrDesign, String>) -> String {
    let d = match lqr {
        Ok(d) => d,
        Err(e) => {
            return format!("\nLQR baseline (plant only, default weights): not available: {e}\n")
        }
    };
    let w = d.weights;
    let mut s = format!(
        "\nLQR baseline (plant only, no exosystem; discrete Riccati and Kalman predictor on the ZOH-sampled plant), weights {}: q = {}, r = {}, w = {}, v = {}; |u| <= {:?} V\n",
        if d.from_spec { "from [design.lqr]" } else { "by default" },
        num_text(w.q),
        num_text(w.r),
        num_text(w.w),
        num_text(w.v),
        d.limit
    );
    s.push_str(&crate::text::matrix("K", &d.k));
    s.push_str(&crate::text::matrix("Lp", &d.lp));
    for (name, e) in d.closed_loop_eigenvalues() {
        s.push_str(&crate::text::eigenvalues(name, &e));
    }
    if let Some(m) = &d.margins {
        let gm = match (m.gain_margin_db, m.gain_margin_hz) {
            (Some(g), Some(f)) => format!("gain margin {g:.1} dB at {} Hz", num_text(f)),
            _ => "gain margin: the phase never reaches -180 deg (unbounded)".into(),
        };
        let pm = match (m.phase_margin_deg, m.phase_margin_hz) {
            (Some(p), Some(f)) => format!("phase margin {p:.1} deg at {} Hz", num_text(f)),
            _ => "phase margin: |L| never crosses 1 (unbounded)".into(),
        };
        s.push_str(&format!("  linear loop (no saturation): {gm}, {pm}\n"));
    }
    s
}

/// `simulate --sweep`.
pub fn simulate(spec: Spec, o: SimulateOptions) -> Result<()> {
    let t = Instant::now();
    let text = o.sweep.clone().unwrap_or_default();
    let range = SweepRange::parse(&text).map_err(Usage)?;
    if !(o.keep.is_finite() && (0.0..=100.0).contains(&o.keep)) {
        return Err(Usage(format!(
            "--keep: must be an attenuation in [0, 100] %, got {}",
            o.keep
        ))
        .into());
    }
    if !spec.workpiece.frequency_schedule.is_empty() {
        return Err(Usage(
            "--sweep: the spec has a workpiece.frequency_schedule; a sweep replaces the disturbance frequency itself (drop one of them)".into(),
        )
        .into());
    }
    if o.csv.is_some() {
        return Err(
            Usage("--sweep: --csv is not supported with a sweep; use --json".into()).into(),
        );
    }
    let rate = workpiece::sample_rate_hz(&spec);
    range.check_nyquist(rate).map_err(Usage)?;
    let seconds = o.seconds;
    if !(seconds.is_finite() && (2.5..=3600.0).contains(&seconds)) {
        bail!("--seconds: the length of each sweep point must be between 2.5 (the attenuation is measured over the last 2 s) and 3600, got {seconds}");
    }
    let total = range.points().len() as f64 * seconds;
    if total > sweep::MAX_TOTAL_S {
        bail!(
            "--sweep with --seconds {}: {} points of {} s are {} s of simulation per controller, more than the limit of {} s; sweep fewer points or shorter runs",
            num_text(seconds),
            range.points().len(),
            num_text(seconds),
            num_text(total),
            num_text(sweep::MAX_TOTAL_S)
        );
    }
    let amplitude = o.amplitude.unwrap_or(spec.workpiece.amplitude);
    if !(amplitude.is_finite() && amplitude >= 0.0) {
        bail!("--amplitude: must be >= 0 V, got {amplitude}");
    }
    if o.formats != Formats::Analysed {
        return Err(Usage(
            "--sweep: the fixed-point model runs the analysed plan (drop --formats)".into(),
        )
        .into());
    }
    let result = sweep::on_spec(&spec, o.kind.kind(), range, seconds, amplitude, o.keep)?;
    if let Some(p) = &o.plot {
        let svg = avc_report::sweep_plot(&result)
            .map_err(|e| anyhow::anyhow!("cannot draw the plot: {e}"))?;
        avc_safe_io::write_file_atomic(p, "svg", svg.as_bytes())?;
    }
    if o.json {
        let mut v = serde_json::to_value(&result)?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert(
                "elapsed_s".into(),
                serde_json::json!(t.elapsed().as_secs_f64()),
            );
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    print_text(&result)?;
    outln!("  ({:.1} ms)", t.elapsed().as_secs_f64() * 1e3);
    Ok(())
}

fn print_text(r: &SweepResult) -> Result<()> {
    outln!(
        "simulate {} --sweep {}:{}:{}: the {} Hz design against a disturbance of {} V at each frequency, {} s per point (attenuation over the last {} s)",
        r.spec,
        num_text(r.range.from_hz),
        num_text(r.range.to_hz),
        num_text(r.range.step_hz),
        num_text(r.design_hz),
        num_text(r.amplitude_v),
        num_text(r.seconds),
        num_text(r.window_s)
    );
    outln!("  LQR: {}", r.lqr);
    let fixed = r.points.iter().any(|p| p.fixed_pct.is_some());
    let rtl = r.points.iter().any(|p| p.rtl_pct.is_some());
    let mut head = format!(
        "  {:>9} {:>10} {:>12} {:>8}",
        "frequency", "deviation", "A_off (mm)", "float %"
    );
    if fixed {
        head.push_str(&format!(" {:>8}", "fixed %"));
    }
    if rtl {
        head.push_str(&format!(" {:>7}", "RTL %"));
    }
    head.push_str(&format!(" {:>7}", "LQR %"));
    outln!();
    outln!("{head}");
    let opt = |v: Option<f64>, w: usize| v.map_or(format!("{:>w$}", "-"), |x| format!("{x:>w$.1}"));
    for p in &r.points {
        let mut line = format!(
            "  {:>9} {:>9.1}% {:>12.5} {:>8.1}",
            format!("{} Hz", num_text(p.frequency_hz)),
            p.deviation_pct,
            p.amplitude_off_mm,
            p.float_pct
        );
        if fixed {
            line.push_str(&format!(" {}", opt(p.fixed_pct, 8)));
        }
        if rtl {
            line.push_str(&format!(" {}", opt(p.rtl_pct, 7)));
        }
        line.push_str(&format!(" {:>7.1}", p.lqr_pct));
        outln!("{line}");
    }
    outln!();
    for b in &r.bands {
        outln!("  {}", sweep::band_text(b, r.design_hz));
    }
    if rtl {
        outln!("  the RTL's y and u traces equal the fixed-point model's at every sample of every point");
    }
    Ok(())
}
