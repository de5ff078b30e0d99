//! `simulate` with `workpiece.frequency_schedule`: the flags checked, the frequency-step experiment (`avc_experiments::frequency_steps`) run, its files written and its segments printed.

use crate::flags::SimulateOptions;
use crate::{ControllerKind, Formats};
use anyhow::{bail, Result};
use avc_design::lqr::{PAPER_K, PAPER_L};
use avc_design::spec::{hertz_text, num_text, MAX_SCENARIO_S};
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::frequency_steps::*;
use avc_flow::numbers::fixed;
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
    if o.json {
        print_json(&spec, &sc, &st, elapsed)
    } else {
        print_text(&spec, &sc, &st, elapsed)
    }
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

/// Whether the schedule is the paper's Fig. 9 (its ranges are printed beside).
fn paper_schedule(spec: &Spec) -> bool {
    let schedule = &spec.workpiece.frequency_schedule;
    schedule.len() == PAPER_FREQUENCIES_HZ.len()
        && schedule
            .iter()
            .zip(PAPER_FREQUENCIES_HZ)
            .all(|(e, f)| e[1] == f)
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

/// `--json`: every segment, every retune and its kick.
fn print_json(spec: &Spec, sc: &Scenario, st: &Steps, elapsed: f64) -> Result<()> {
    let (kind, seconds, amplitude, delay_ms) = (sc.kind, sc.seconds, sc.amplitude, sc.delay_ms);
    let what = st.what;
    let rate = st.sample_rate_hz;
    let schedule = &spec.workpiece.frequency_schedule;
    let paper_schedule = paper_schedule(spec);
    // k / rate, not k * sample_s: 10200 / 1000 is 10.2, 10200 * 0.001 is 10.200000000000001.
    let t_of = |k: usize| k as f64 / rate;
    let segs: Vec<serde_json::Value> = st
        .segments
        .iter()
        .enumerate()
        .map(|(i, s)| {
            serde_json::json!({
                "segment": i + 1,
                "start_s": t_of(s.start),
                "end_s": t_of(s.end),
                "frequency_hz": s.hz,
                "window_s": t_of(s.window),
                "retuned_member": st.labels[s.member],
                "retuned_member_hz": st.members[s.member].frequencies_hz[0],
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
    let retunes: Vec<serde_json::Value> = st
        .log
        .iter()
        .zip(&st.kicks)
        .map(|(r, kk)| {
            serde_json::json!({
                "at_s": t_of(r.sample as usize),
                "member": st.labels[r.member],
                "member_hz": st.members[r.member].frequencies_hz[0],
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
        "seconds": t_of(st.samples),
        "last_segment_s": seconds,
        "sample_rate_hz": rate,
        "amplitude_v": amplitude,
        "retune_delay_ms": delay_ms,
        "window": WINDOW_NOTE,
        "outputs": st.m,
        "controllers": {
            "fixed": format!("the spec's design ({}), never retuned ({what})", st.labels[0]),
            "retuned": format!("the family member nearest the scheduled frequency ({} members), loaded {} ms after each step; the reset member {} until the first retune ({what})", st.members.len(), num_text(delay_ms), st.labels[0]),
            "lqr": LQR_NOTE,
            "designed_lqr": DESIGNED_NOTE,
        },
        "lqr": {
            "K": PAPER_K,
            "L": PAPER_L,
            "error": st.lqr.as_ref().err(),
        },
        "designed_lqr": {
            "error": st.designed.as_ref().err(),
        },
        "segments": segs,
        "retunes": retunes,
        "max_abs_u_v": {
            "fixed": st.fixed.max_abs_u,
            "retuned": st.tuned.max_abs_u,
            "lqr": st.lqr.as_ref().ok().map(|r| r.max_abs_u),
            "designed_lqr": st.designed.as_ref().ok().map(|r| r.max_abs_u),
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
    Ok(())
}

/// The segments as a table, the retunes and their kicks.
fn print_text(spec: &Spec, sc: &Scenario, st: &Steps, elapsed: f64) -> Result<()> {
    let (kind, seconds, amplitude, delay_ms) = (sc.kind, sc.seconds, sc.amplitude, sc.delay_ms);
    let (what, m) = (st.what, st.m);
    let rate = st.sample_rate_hz;
    let paper_schedule = paper_schedule(spec);
    let t_of = |k: usize| k as f64 / rate;
    outln!(
        "simulate {} with a frequency schedule: {} segments, {} s at {}, disturbance {} V ({what} controllers)",
        spec.name,
        st.segments.len(),
        num_text(t_of(st.samples)),
        hertz_text(rate),
        num_text(amplitude)
    );
    outln!(
        "  the last segment lasts --seconds = {} s; the disturbance state is kept across each step",
        num_text(seconds)
    );
    outln!(
        "  fixed:   the spec's design ({}), never retuned",
        st.labels[0]
    );
    outln!(
        "  retuned: the family member nearest the scheduled frequency ({} members), loaded by the host {} ms (--retune-delay-ms) after each step, xhat and phi kept; {} (the reset member) until the first retune",
        st.members.len(),
        num_text(delay_ms),
        st.labels[0]
    );
    outln!("  LQR:     K = {PAPER_K:?}, L = {PAPER_L:?}^T, {LQR_NOTE}");
    outln!("  LQR des.: {DESIGNED_NOTE}");
    if kind == ControllerKind::Fixed {
        outln!("  fixed point: fixed and retuned run the family plan's formats (the hardware's); retuning loads a member's plan into the model (FixedModel::retune), the state kept");
    }
    if let Err(e) = &st.lqr {
        outln!("  LQR not available for this spec: {e}");
    }
    if let Err(e) = &st.designed {
        outln!("  designed LQR not available for this spec: {e}");
    }
    outln!("  attenuation 100 (1 - A_on / A_off) of {WINDOW_NOTE}");
    if st.m > 1 {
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
    for (i, s) in st.segments.iter().enumerate() {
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
            st.labels[s.member],
            fixed(s.fixed, 1),
            fixed(s.retuned, 1),
            s.lqr.map_or("n/a".into(), |v| fixed(v, 1)),
            s.designed.map_or("n/a".into(), |v| fixed(v, 1))
        );
    }
    let log: Vec<String> = st
        .log
        .iter()
        .map(|r| {
            format!(
                "{} s -> {}",
                num_text(t_of(r.sample as usize)),
                st.labels[r.member]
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
    for (r, kk) in st.log.iter().zip(&st.kicks) {
        outln!(
            "  kick at {} s: |u change| {} V at the switch, largest change in the second before {} V, the never-retuned controller's change at that instant {} V",
            num_text(t_of(r.sample as usize)),
            fixed(kk.jump, 4),
            fixed(kk.before_max, 4),
            fixed(kk.fixed_same_instant, 4)
        );
    }
    outln!(
        "  max |u|: fixed {} V, retuned {} V, LQR {}, designed LQR {}",
        fixed(st.fixed.max_abs_u, 4),
        fixed(st.tuned.max_abs_u, 4),
        st.lqr
            .as_ref()
            .map_or("n/a".into(), |r| format!("{} V", fixed(r.max_abs_u, 4))),
        st.designed
            .as_ref()
            .map_or("n/a".into(), |r| format!("{} V", fixed(r.max_abs_u, 4)))
    );
    outln!("  ({} ms)", fixed(elapsed * 1e3, 1));
    Ok(())
}
