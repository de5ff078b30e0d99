//! The frequency-step experiment as `simulate` prints it: the text table of the segments and retunes, and the JSON.

use avc_design::lqr::{PAPER_K, PAPER_L};
use avc_design::spec::{hertz_text, num_text};
use avc_design::Spec;
use avc_experiments::frequency_steps::*;
use avc_flow::numbers::fixed;
use std::fmt::Write;

/// One scheduled run and the flags it ran with.
pub struct StepsRun<'a> {
    pub spec: &'a Spec,
    pub steps: &'a Steps,
    /// The AVC's form: "float", "fixed" or "rtl".
    pub controller: &'static str,
    /// The last segment's length.
    pub seconds: f64,
    pub amplitude: f64,
    pub delay_ms: f64,
    pub elapsed_s: f64,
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

/// `simulate --json` with a schedule: every segment, every retune and its kick.
pub fn json(r: &StepsRun) -> serde_json::Value {
    let (seconds, amplitude, delay_ms, elapsed) = (r.seconds, r.amplitude, r.delay_ms, r.elapsed_s);
    let (spec, st) = (r.spec, r.steps);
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
    let mut v = serde_json::json!({
        "spec": spec.name,
        "frequency_schedule": schedule,
        "controller": r.controller,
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
    // Only the fixed-point and RTL runs have the hardware's state guard.
    if let (Some(c), Some(o)) = (st.state_clamps, v.as_object_mut()) {
        o.insert("state_clamps".into(), serde_json::json!(c));
    }
    v
}

/// What `simulate` prints with a schedule: the controllers, the segments as a table, the
/// retunes and their kicks.
pub fn text(r: &StepsRun) -> String {
    let (seconds, amplitude, delay_ms, elapsed) = (r.seconds, r.amplitude, r.delay_ms, r.elapsed_s);
    let (spec, st) = (r.spec, r.steps);
    let mut out = String::new();
    let (what, m) = (st.what, st.m);
    let rate = st.sample_rate_hz;
    let paper_schedule = paper_schedule(spec);
    let t_of = |k: usize| k as f64 / rate;
    let _ = writeln!(
        out,
        "simulate {} with a frequency schedule: {} segments, {} s at {}, disturbance {} V ({what} controllers)",
        spec.name,
        st.segments.len(),
        num_text(t_of(st.samples)),
        hertz_text(rate),
        num_text(amplitude)
    );
    let _ = writeln!(
        out,
        "  the last segment lasts --seconds = {} s; the disturbance state is kept across each step",
        num_text(seconds)
    );
    let _ = writeln!(
        out,
        "  fixed:   the spec's design ({}), never retuned",
        st.labels[0]
    );
    let _ = writeln!(
        out,
        "  retuned: the family member nearest the scheduled frequency ({} members), loaded by the host {} ms (--retune-delay-ms) after each step, xhat and phi kept; {} (the reset member) until the first retune",
        st.members.len(),
        num_text(delay_ms),
        st.labels[0]
    );
    let _ = writeln!(
        out,
        "  LQR:     K = {PAPER_K:?}, L = {PAPER_L:?}^T, {LQR_NOTE}"
    );
    let _ = writeln!(out, "  LQR des.: {DESIGNED_NOTE}");
    if r.controller == "fixed" {
        let _ = writeln!(
        out,"  fixed point: fixed and retuned run the family plan's formats (the hardware's); retuning loads a member's plan into the model (FixedModel::retune), the state kept");
    }
    if let Some(c) = st.state_clamps {
        let _ = writeln!(
            out,
            "  state guard: the retuned hardware's state_clamps = {c} (samples in which an observer state write saturated across a switch; 0: never)"
        );
    }
    if let Err(e) = &st.lqr {
        let _ = writeln!(out, "  LQR not available for this spec: {e}");
    }
    if let Err(e) = &st.designed {
        let _ = writeln!(out, "  designed LQR not available for this spec: {e}");
    }
    let _ = writeln!(out, "  attenuation 100 (1 - A_on / A_off) of {WINDOW_NOTE}");
    if st.m > 1 {
        let _ = writeln!(
            out,
            "  (the spec has {m} outputs; the table is for output 0)"
        );
    }
    out.push('\n');
    let _ = writeln!(
        out,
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
        let _ = writeln!(
            out,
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
    out.push('\n');
    let _ = writeln!(
        out,
        "  retunes: {}",
        if log.is_empty() {
            "none".to_string()
        } else {
            log.join(", ")
        }
    );
    for (r, kk) in st.log.iter().zip(&st.kicks) {
        let _ = writeln!(
        out,
            "  kick at {} s: |u change| {} V at the switch, largest change in the second before {} V, the never-retuned controller's change at that instant {} V",
            num_text(t_of(r.sample as usize)),
            fixed(kk.jump, 4),
            fixed(kk.before_max, 4),
            fixed(kk.fixed_same_instant, 4)
        );
    }
    let _ = writeln!(
        out,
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
    let _ = writeln!(out, "  ({} ms)", fixed(elapsed * 1e3, 1));
    out
}
