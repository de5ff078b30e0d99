//! `simulate SPEC --sweep FROM:TO:STEP [--keep 50]`: the flags checked, the frequency-deviation sweep (`avc_experiments::sweep::on_spec`) run and printed; the designed LQR's part of `design --json`.

use crate::flags::SimulateOptions;
use crate::{Formats, Usage};
use anyhow::{bail, Result};
use avc_design::lqr_design::LqrDesign;
use avc_design::spec::num_text;
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::sweep::{self, SweepRange};
use std::time::Instant;

pub fn lqr_json(lqr: &std::result::Result<LqrDesign, String>) -> serde_json::Value {
    match lqr {
        Ok(d) => d.to_json(),
        Err(e) => serde_json::json!({ "error": e }),
    }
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
    out!("{}", avc_report::text::sweep(&result));
    outln!("  ({:.1} ms)", t.elapsed().as_secs_f64() * 1e3);
    Ok(())
}
