//! `simulate` with `workpiece.frequency_schedule`: the flags checked, the frequency-step experiment (`avc_experiments::frequency_steps`) run, its files written and its segments printed.

use crate::flags::SimulateOptions;
use crate::{ControllerKind, Formats};
use anyhow::{bail, Result};
use avc_design::spec::{num_text, MAX_SCENARIO_S};
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::frequency_steps::*;
use std::time::Instant;

/// The flags of one scheduled run, checked.
struct Scenario {
    kind: ControllerKind,
    delay_ms: f64,
    /// The last segment's length.
    seconds: f64,
    amplitude: f64,
}

/// `simulate` when the spec has a frequency schedule (called by `commands::simulate`).
pub fn simulate(spec: Spec, o: SimulateOptions) -> Result<()> {
    let t_start = Instant::now();
    let sc = scenario(&spec, &o)?;
    let st = measure(&spec, sc.kind.kind(), sc.amplitude, sc.seconds, sc.delay_ms)?;
    let elapsed = t_start.elapsed().as_secs_f64();
    // Every figure is ready: write the files, then print.
    write_files(&spec, &o, &sc, &st)?;
    let run = avc_report::steps_text::StepsRun {
        spec: &spec,
        steps: &st,
        controller: match sc.kind {
            ControllerKind::Float | ControllerKind::Lqr => "float",
            ControllerKind::Fixed => "fixed",
            ControllerKind::Rtl => "rtl",
        },
        seconds: sc.seconds,
        amplitude: sc.amplitude,
        delay_ms: sc.delay_ms,
        elapsed_s: elapsed,
    };
    if o.json {
        let v = avc_report::steps_text::json(&run);
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        out!("{}", avc_report::steps_text::text(&run));
    }
    Ok(())
}

/// The flags checked against the spec's schedule (a bad value is a usage error).
fn scenario(spec: &Spec, o: &SimulateOptions) -> Result<Scenario> {
    let kind = o.kind;
    if kind == ControllerKind::Lqr {
        return Err(crate::Usage("--controller lqr: with a frequency schedule both LQRs (the paper's printed gains and the designed one) run beside the AVC; choose the AVC's form with --controller float, fixed or rtl".into()).into());
    }
    if kind != ControllerKind::Float && o.formats != Formats::Analysed {
        crate::usage!("--formats uniform: with a frequency schedule the fixed-point model runs the family's plan (one set of analysed formats proven for every member); drop --formats");
    }
    let delay_ms = o.retune_delay_ms;
    if !(delay_ms.is_finite() && (0.0..=MAX_DELAY_MS).contains(&delay_ms)) {
        crate::usage!(
            "--retune-delay-ms: must be a delay in [0, {MAX_DELAY_MS}] ms, got {delay_ms}"
        );
    }
    let Some(&[last_t, _]) = spec.workpiece.frequency_schedule.last() else {
        bail!("spec {}: workpiece.frequency_schedule is empty", spec.name);
    };
    let rate = workpiece::sample_rate_hz(spec);
    let seconds = o.seconds;
    let total_s = last_t + seconds;
    if !(seconds.is_finite() && seconds * rate >= 2.0 && total_s <= MAX_SCENARIO_S) {
        crate::usage!(
            "--seconds: with a frequency schedule it is the length of the last segment (from {} s on); it must hold at least 2 samples and end by {MAX_SCENARIO_S} s, got {seconds}",
            num_text(last_t)
        );
    }
    let amplitude = crate::flags::checked_amplitude(o.amplitude, spec)?;
    Ok(Scenario {
        kind,
        delay_ms,
        seconds,
        amplitude,
    })
}

/// `--plot` and `--csv`.
fn write_files(spec: &Spec, o: &SimulateOptions, sc: &Scenario, st: &Steps) -> Result<()> {
    let sample_s = 1.0 / st.sample_rate_hz;
    let lqrs = [st.lqr.as_ref().ok(), st.designed.as_ref().ok()];
    if let Some(p) = &o.plot {
        let title = format!(
            "{}: y with the frequency schedule ({}; retune delay {} ms)",
            spec.name,
            st.what,
            num_text(sc.delay_ms)
        );
        let svg = avc_report::steps_plot::plot_svg(
            &title,
            &st.off,
            &st.fixed,
            &st.tuned,
            lqrs,
            &st.segments,
            sample_s,
        )
        .map_err(|e| anyhow::anyhow!("cannot draw the plot: {e}"))?;
        avc_safe_io::write_file_atomic(p, "svg", svg.as_bytes())?;
    }
    if let Some(p) = &o.csv {
        let csv =
            avc_report::steps_plot::csv(&st.wp, &st.off, [&st.fixed, &st.tuned], lqrs, sample_s);
        avc_safe_io::write_file_atomic(p, "csv", csv.as_bytes())?;
    }
    Ok(())
}
