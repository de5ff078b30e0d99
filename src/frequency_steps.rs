//! `simulate` with `workpiece.frequency_schedule`: the flags checked, the frequency-step experiment (`avc_experiments::frequency_steps`) run, its segments printed and its files written.

use crate::commands::SimulateOptions;
use crate::{ControllerKind, Formats};
use anyhow::{bail, Result};
use avc_design::lqr::{PAPER_K, PAPER_L};
use avc_design::spec::{hertz_text, num_text, MAX_SCENARIO_S};
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::frequency_steps::*;
use std::time::Instant;

/// `simulate` when the spec has a frequency schedule (called by `commands::simulate`).
pub fn simulate(spec: Spec, o: SimulateOptions) -> Result<()> {
    let t_start = Instant::now();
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
    let schedule = spec.workpiece.frequency_schedule.clone();
    let Some(&[last_t, _]) = schedule.last() else {
        bail!("spec {}: workpiece.frequency_schedule is empty", spec.name);
    };
    let rate = workpiece::sample_rate_hz(&spec);
    let seconds = o.seconds;
    let total_s = last_t + seconds;
    if !(seconds.is_finite() && seconds * rate >= 2.0 && total_s <= MAX_SCENARIO_S) {
        crate::usage!(
            "--seconds: with a frequency schedule it is the length of the last segment (from {} s on); it must hold at least 2 samples and end by {MAX_SCENARIO_S} s, got {seconds}",
            num_text(last_t)
        );
    }
    let amplitude = crate::commands::checked_amplitude(o.amplitude, &spec)?;
    let st = measure(&spec, kind.kind(), amplitude, seconds, delay_ms)?;
    let Steps {
        what,
        labels,
        members,
        samples,
        wp,
        off,
        fixed,
        tuned,
        lqr,
        designed,
        segments,
        log,
        m,
    } = st;
    let retuned_log = log;
    let paper_schedule = schedule.len() == PAPER_FREQUENCIES_HZ.len()
        && schedule
            .iter()
            .zip(PAPER_FREQUENCIES_HZ)
            .all(|(e, f)| e[1] == f);
    let sample_s = 1.0 / rate;
    // k / rate, not k * sample_s: 10200 / 1000 is 10.2, 10200 * 0.001 is 10.200000000000001.
    let t_of = |k: usize| k as f64 / rate;
    let elapsed = t_start.elapsed().as_secs_f64();

    // Every figure is ready: write the files, then print.
    if let Some(p) = &o.plot {
        let title = format!(
            "{}: y with the frequency schedule ({what}; retune delay {} ms)",
            spec.name,
            num_text(delay_ms)
        );
        let svg = crate::frequency_steps_output::plot_svg(
            &title,
            &off,
            &fixed,
            &tuned,
            [lqr.as_ref().ok(), designed.as_ref().ok()],
            &segments,
            sample_s,
        )
        .map_err(|e| anyhow::anyhow!("cannot draw the plot: {e}"))?;
        avc_safe_io::write_file_atomic(p, "svg", svg.as_bytes())?;
    }
    if let Some(p) = &o.csv {
        crate::frequency_steps_output::write_csv(
            p,
            &wp,
            &off,
            [&fixed, &tuned],
            [lqr.as_ref().ok(), designed.as_ref().ok()],
            sample_s,
        )?;
    }
    if o.json {
        let segs: Vec<serde_json::Value> = segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                serde_json::json!({
                    "segment": i + 1,
                    "start_s": t_of(s.start),
                    "end_s": t_of(s.end),
                    "frequency_hz": s.hz,
                    "window_s": t_of(s.window),
                    "retuned_member": labels[s.member],
                    "retuned_member_hz": members[s.member].frequencies_hz[0],
                    "amplitude_off_mm": s.amplitude_off_mm,
                    "attenuation_pct": {
                        "fixed": s.fixed,
                        "retuned": s.retuned,
                        "lqr": s.lqr,
                        "designed_lqr": s.designed,
                    },
                })
            })
            .collect();
        let retunes: Vec<serde_json::Value> = retuned_log
            .iter()
            .map(|r| {
                let kk = kick(&tuned, &fixed, r.sample as usize, rate);
                serde_json::json!({
                    "at_s": t_of(r.sample as usize),
                    "member": labels[r.member],
                    "member_hz": members[r.member].frequencies_hz[0],
                    "u_jump_v": kk.jump,
                    "u_step_max_in_second_before_v": kk.before_max,
                    "u_step_of_fixed_same_instant_v": kk.fixed_same_instant,
                })
            })
            .collect();
        let v = serde_json::json!({
            "spec": spec.name,
            "frequency_schedule": schedule,
            "controller": match kind { ControllerKind::Float | ControllerKind::Lqr => "float", ControllerKind::Fixed => "fixed", ControllerKind::Rtl => "rtl" },
            "seconds": t_of(samples),
            "last_segment_s": seconds,
            "sample_rate_hz": rate,
            "amplitude_v": amplitude,
            "retune_delay_ms": delay_ms,
            "window": WINDOW_NOTE,
            "outputs": m,
            "controllers": {
                "fixed": format!("the spec's design ({}), never retuned ({what})", labels[0]),
                "retuned": format!("the family member nearest the scheduled frequency ({} members), loaded {} ms after each step; the reset member {} until the first retune ({what})", members.len(), num_text(delay_ms), labels[0]),
                "lqr": LQR_NOTE,
                "designed_lqr": DESIGNED_NOTE,
            },
            "lqr": {
                "K": PAPER_K,
                "L": PAPER_L,
                "error": lqr.as_ref().err(),
            },
            "designed_lqr": {
                "error": designed.as_ref().err(),
            },
            "segments": segs,
            "retunes": retunes,
            "max_abs_u_v": {
                "fixed": fixed.max_abs_u,
                "retuned": tuned.max_abs_u,
                "lqr": lqr.as_ref().ok().map(|r| r.max_abs_u),
                "designed_lqr": designed.as_ref().ok().map(|r| r.max_abs_u),
            },
            "paper": if paper_schedule {
                serde_json::json!({
                    "figure": "Fig. 9",
                    "avc_pct": PAPER_AVC_PCT,
                    "lqr_pct": PAPER_LQR_PCT,
                    "note": "the paper's ranges over 18 -> 14 Hz for its fixed 15 Hz AVC and its LQR, not per segment",
                })
            } else {
                serde_json::Value::Null
            },
            "elapsed_s": elapsed,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }

    outln!(
        "simulate {} with a frequency schedule: {} segments, {} s at {}, disturbance {} V ({what} controllers)",
        spec.name,
        segments.len(),
        num_text(t_of(samples)),
        hertz_text(rate),
        num_text(amplitude)
    );
    outln!(
        "  the last segment lasts --seconds = {} s; the disturbance state is kept across each step",
        num_text(seconds)
    );
    outln!(
        "  fixed:   the spec's design ({}), never retuned",
        labels[0]
    );
    outln!(
        "  retuned: the family member nearest the scheduled frequency ({} members), loaded by the host {} ms (--retune-delay-ms) after each step, xhat and phi kept; {} (the reset member) until the first retune",
        members.len(),
        num_text(delay_ms),
        labels[0]
    );
    outln!("  LQR:     K = {PAPER_K:?}, L = {PAPER_L:?}^T, {LQR_NOTE}");
    outln!("  LQR des.: {DESIGNED_NOTE}");
    if kind == ControllerKind::Fixed {
        outln!("  fixed point: fixed and retuned run the family plan's formats (the hardware's); retuning loads a member's plan into the model (FixedModel::retune), the state kept");
    }
    if let Err(e) = &lqr {
        outln!("  LQR not available for this spec: {e}");
    }
    if let Err(e) = &designed {
        outln!("  designed LQR not available for this spec: {e}");
    }
    outln!("  attenuation 100 (1 - A_on / A_off) of {WINDOW_NOTE}");
    if m > 1 {
        outln!("  (the spec has {m} outputs; the table is for output 0)");
    }
    outln!();
    outln!(
        "  {:<8} {:<12} {:<10} {:<11} {:>8} {:>10} {:>8} {:>11}  paper (Fig. 9)",
        "segment",
        "time (s)",
        "frequency",
        "retuned to",
        "fixed %",
        "retuned %",
        "LQR %",
        "LQR des. %"
    );
    for (i, s) in segments.iter().enumerate() {
        let paper = if paper_schedule {
            format!(
                "AVC {}-{} %, LQR {}-{} % (over 18 -> 14 Hz)",
                PAPER_AVC_PCT[0], PAPER_AVC_PCT[1], PAPER_LQR_PCT[0], PAPER_LQR_PCT[1]
            )
        } else {
            "-".into()
        };
        outln!(
            "  {:<8} {:<12} {:<10} {:<11} {:>8} {:>10} {:>8} {:>11}  {paper}",
            i + 1,
            format!("{}-{}", num_text(t_of(s.start)), num_text(t_of(s.end))),
            hertz_text(s.hz),
            labels[s.member],
            pct_text(s.fixed),
            pct_text(s.retuned),
            s.lqr.map_or("n/a".into(), pct_text),
            s.designed.map_or("n/a".into(), pct_text)
        );
    }
    let log: Vec<String> = retuned_log
        .iter()
        .map(|r| {
            format!(
                "{} s -> {}",
                num_text(t_of(r.sample as usize)),
                labels[r.member]
            )
        })
        .collect();
    outln!();
    outln!(
        "  retunes: {}",
        if log.is_empty() {
            "none".to_string()
        } else {
            log.join(", ")
        }
    );
    for r in &retuned_log {
        let kk = kick(&tuned, &fixed, r.sample as usize, rate);
        outln!(
            "  kick at {} s: |u change| {} V at the switch, largest change in the second before {} V, the never-retuned controller's change at that instant {} V",
            num_text(t_of(r.sample as usize)),
            avc_flow::numbers::fixed(kk.jump, 4),
            avc_flow::numbers::fixed(kk.before_max, 4),
            avc_flow::numbers::fixed(kk.fixed_same_instant, 4)
        );
    }
    outln!(
        "  max |u|: fixed {} V, retuned {} V, LQR {}, designed LQR {}",
        avc_flow::numbers::fixed(fixed.max_abs_u, 4),
        avc_flow::numbers::fixed(tuned.max_abs_u, 4),
        lqr.as_ref().map_or("n/a".into(), |r| format!(
            "{} V",
            avc_flow::numbers::fixed(r.max_abs_u, 4)
        )),
        designed.as_ref().map_or("n/a".into(), |r| format!(
            "{} V",
            avc_flow::numbers::fixed(r.max_abs_u, 4)
        ))
    );
    outln!("  ({} ms)", avc_flow::numbers::fixed(elapsed * 1e3, 1));
    Ok(())
}

/// A percentage with one decimal ("0.0", not "-0.0", for a value that rounds to zero).
fn pct_text(v: f64) -> String {
    rounded(v, 1)
}

/// `v` with `decimals` decimals, without the sign of a value that rounds to zero.
pub fn rounded(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}
