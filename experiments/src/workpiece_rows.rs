//! The paper's workpiece experiments as rows: closed-loop traces with the controller's status, attenuation at 10/14/15/17 Hz, clicks, offsets, mismatch and amplitude.

use crate::error::Result;
use avc_design::controller::Controller;
use avc_design::spec::LawForm;
use avc_design::workpiece::{self, Workpiece};
use avc_design::{design, FloatController, Spec};
use avc_flow::Context;
use avc_plan::{Plan, PlanKind};
use fixed_model::FixedController;
use serde::{Deserialize, Serialize};

/// A closed-loop run with the status of every sample (output 0 and input 0).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Trace {
    pub y: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    pub phi1: Vec<f64>,
    pub phi2: Vec<f64>,
    pub h_sat: Vec<bool>,
    pub f_sat: Vec<bool>,
    pub in_si: Vec<bool>,
}

/// Runs the workpiece of `spec` for `samples`; `None` leaves the loop open.
pub fn trace(
    spec: &Spec,
    amplitude: f64,
    samples: usize,
    mut ctrl: Option<&mut dyn Controller>,
) -> Result<Trace> {
    if samples > workpiece::MAX_RUN_SAMPLES {
        avc_flow::bail!(
            "{samples} samples: more than {}",
            workpiece::MAX_RUN_SAMPLES
        );
    }
    let mut wp = Workpiece::new(spec, amplitude)?;
    let m = spec.plant()?.m();
    let mut t = Trace {
        y: Vec::with_capacity(samples),
        u: Vec::with_capacity(samples),
        phi1: Vec::with_capacity(samples),
        phi2: Vec::with_capacity(samples),
        h_sat: Vec::with_capacity(samples),
        f_sat: Vec::with_capacity(samples),
        in_si: Vec::with_capacity(samples),
    };
    for k in 0..samples {
        let y = wp.output();
        let u = match ctrl.as_deref_mut() {
            Some(c) => {
                let u = c.step(&y);
                if let Some(fault) = c.fault() {
                    avc_flow::bail!("{} controller at sample {k}: {fault}", c.label());
                }
                let s = c.status();
                t.phi1.push(s.phi1);
                t.phi2.push(s.phi2);
                t.h_sat
                    .push(s.h_saturated.first().copied().unwrap_or(false));
                t.f_sat
                    .push(s.f_saturated.first().copied().unwrap_or(false));
                t.in_si.push(s.in_si);
                u
            }
            None => {
                t.phi1.push(1.0);
                t.phi2.push(1.0);
                t.h_sat.push(false);
                t.f_sat.push(false);
                t.in_si.push(false);
                vec![0.0; m]
            }
        };
        wp.advance(&u);
        t.y.push(y);
        t.u.push(u);
    }
    Ok(t)
}

/// 1 - A_on / A_off of output 0 over the last `window` samples, in %.
pub fn attenuation_pct(off: &Trace, on: &Trace, window: usize) -> f64 {
    100.0 * (1.0 - workpiece::amplitude(&on.y, 0, window) / workpiece::amplitude(&off.y, 0, window))
}

/// The designed controller of a spec: its float form, and its analysed plan for the fixed model.
pub struct Designed {
    pub spec: Spec,
    pub design: avc_design::Design,
    pub plan: std::result::Result<Plan, String>,
}

impl Designed {
    pub fn new(spec: &Spec) -> Result<Designed> {
        let d = design(spec).with_context(|| format!("cannot design {}", spec.name))?;
        let plan = avc_plan::plan(spec, &d, PlanKind::Analysed).map_err(|e| format!("{e}"));
        Ok(Designed {
            spec: spec.clone(),
            design: d,
            plan,
        })
    }

    pub fn float(&self) -> FloatController {
        FloatController::new(&self.design)
    }

    pub fn fixed(&self) -> std::result::Result<FixedController, String> {
        self.plan
            .as_ref()
            .map(|p| FixedController::new(p, &self.spec.io, "fixed"))
            .map_err(|e| format!("no fixed-point plan: {e}"))
    }
}

/// One row of the paper's experiment table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// The experiment (BRIEF section 6 row).
    pub experiment: String,
    /// This row's case, e.g. `10 Hz`.
    pub case: String,
    /// What is measured: `attenuation %`, `settling ms`, `overshoot %`.
    pub metric: String,
    /// The paper's figure as printed.
    pub paper: String,
    /// The paper's figure as a number in `metric` units (for the chart); absent where the paper
    /// prints none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper_value: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub float: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed: Option<f64>,
    /// Why ours differs (or what the row stands for).
    pub note: String,
}

const PAPER_14: &str = include_str!("../../examples/paper-14hz.toml");
const PAPER_15: &str = include_str!("../../examples/paper-15hz.toml");
const PAPER_17: &str = include_str!("../../examples/paper-17hz.toml");
const PAPER_MISMATCH: &str = include_str!("../../examples/paper-10hz-mismatch.toml");
const PAPER_OFFSET: &str = include_str!("../../examples/paper-10hz-offset.toml");

fn example(text: &str) -> Result<Spec> {
    Ok(Spec::from_toml(text)?)
}

/// Simulated lengths: (seconds per attenuation run, seconds of the click and offset scenarios).
#[derive(Debug, Clone, Copy)]
pub struct Lengths {
    pub attenuation_s: f64,
}

impl Lengths {
    pub fn new(quick: bool) -> Lengths {
        Lengths {
            attenuation_s: if quick { 5.0 } else { 10.0 },
        }
    }
}

fn samples_of(spec: &Spec, seconds: f64) -> usize {
    (seconds * workpiece::sample_rate_hz(spec)).round() as usize
}

fn window_of(spec: &Spec) -> usize {
    (2.0 * workpiece::sample_rate_hz(spec)).round() as usize
}

/// Attenuation (float, fixed) of the controller designed on `designed` against the workpiece of
/// `truth` (the same spec, or one with another frequency or plant).
fn attenuation_pair(
    designed: &Designed,
    truth: &Spec,
    amplitude: f64,
    len: Lengths,
) -> Result<(f64, std::result::Result<f64, String>)> {
    let n = samples_of(truth, len.attenuation_s);
    let w = window_of(truth);
    let off = trace(truth, amplitude, n, None)?;
    let mut fl = designed.float();
    let on = trace(truth, amplitude, n, Some(&mut fl))?;
    let fixed = match designed.fixed() {
        Ok(mut fx) => trace(truth, amplitude, n, Some(&mut fx))
            .map(|t| attenuation_pct(&off, &t, w))
            .map_err(|e| format!("{e:#}")),
        Err(e) => Err(e),
    };
    Ok((attenuation_pct(&off, &on, w), fixed))
}

fn near(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// The note of an attenuation row: agreement within 5 points, or the standing reason.
fn attenuation_note(paper: f64, ours: f64, reason: &str) -> String {
    if near(paper, ours, 5.0) {
        format!("within 5 points of the paper ({:+.1})", ours - paper)
    } else {
        format!("{:+.1} points: {reason}", ours - paper)
    }
}

/// The reason an attenuation row falls short, measured: whether the actuator limit binds (the
/// largest |u| of the run against h + f) and what the same design does below saturation.
fn saturation_reason(d: &Designed, spec: &Spec, len: Lengths) -> Result<String> {
    let n = samples_of(spec, len.attenuation_s);
    let w = window_of(spec).min(n);
    let mut fl = d.float();
    let on = trace(spec, spec.workpiece.amplitude, n, Some(&mut fl))?;
    let max_u = on.u.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    let h_pct = 100.0 * on.h_sat[n - w..].iter().filter(|s| **s).count() as f64 / w as f64;
    // phi2 stops at alpha, so the steady-state limit is h + alpha f
    let limit = spec.law.h_limit[0] + spec.law.alpha * spec.law.f_limit[0];
    let small = 0.05;
    let (below, _) = attenuation_pair(d, spec, small, len)?;
    Ok(format!(
        "the actuator limit binds: the h clamp is active on {h_pct:.0} % of the last 2 s and |u| reaches {max_u:.3} V of the steady-state limit h + alpha f = {limit:.3} V; xi = {} V through P of (17) needs more at this frequency. At {small} V the same design attenuates {below:.1} %. The paper's w scaling and beam are not the model (17)",
        spec.workpiece.amplitude
    ))
}

fn att_row(
    experiment: &str,
    case: String,
    paper: f64,
    pair: (f64, std::result::Result<f64, String>),
    reason: &str,
) -> Row {
    let (fl, fx) = pair;
    let mut note = attenuation_note(paper, fl, reason);
    if let Err(e) = &fx {
        note.push_str(&format!("; fixed point: {e}"));
    }
    Row {
        experiment: experiment.into(),
        case,
        metric: "attenuation %".into(),
        paper: format!("{paper} %"),
        paper_value: Some(paper),
        float: Some(fl),
        fixed: fx.ok(),
        note,
    }
}

fn with_limit(spec: &Spec, limit: f64) -> Spec {
    let mut s = spec.clone();
    s.law.h_limit = vec![limit; s.law.h_limit.len()];
    s.law.f_limit = vec![limit; s.law.f_limit.len()];
    s.name = format!("{}-limit-{}mv", spec.name, (limit * 1e3).round());
    s
}

/// Samples after `start` (up to `end`) until |e - target| stays within `band`; in ms.
fn settling_ms(
    e: &[f64],
    start: usize,
    end: usize,
    target: f64,
    band: f64,
    ms_per_sample: f64,
) -> f64 {
    let last = (start..end).rev().find(|&k| (e[k] - target).abs() > band);
    match last {
        Some(k) => (k + 1 - start) as f64 * ms_per_sample,
        None => 0.0,
    }
}

/// One controller's response to the clicks: (settling ms per click, overshoot % per click).
struct ClickResponse {
    settle_ms: Vec<f64>,
    overshoot_mm: Vec<f64>,
}

fn click_response(
    designed: &Designed,
    clicks: &[(f64, Vec<f64>)],
    seconds: f64,
    fixed: bool,
) -> Result<ClickResponse> {
    let spec = &designed.spec;
    let n = samples_of(spec, seconds);
    let rate = workpiece::sample_rate_hz(spec);
    let ms = 1e3 / rate;
    let lsb = spec.io.adc_lsb_mm();
    let run = |k: usize| -> Result<Trace> {
        let mut s = spec.clone();
        s.workpiece.clicks = clicks[..k]
            .iter()
            .map(|(at, st)| avc_design::spec::Click {
                at_s: *at,
                state: st.clone(),
            })
            .collect();
        if fixed {
            let mut c = designed.fixed().map_err(avc_flow::FlowError::Message)?;
            trace(&s, s.workpiece.amplitude, n, Some(&mut c))
        } else {
            let mut c = designed.float();
            trace(&s, s.workpiece.amplitude, n, Some(&mut c))
        }
    };
    let runs: Vec<Trace> = (0..=clicks.len()).map(run).collect::<Result<_>>()?;
    let mut out = ClickResponse {
        settle_ms: vec![],
        overshoot_mm: vec![],
    };
    for i in 0..clicks.len() {
        let start = (clicks[i].0 * rate).round() as usize;
        let end = clicks
            .get(i + 1)
            .map(|c| (c.0 * rate).round() as usize)
            .unwrap_or(n);
        let e: Vec<f64> = runs[i + 1]
            .y
            .iter()
            .zip(&runs[i].y)
            .map(|(a, b)| a[0] - b[0])
            .collect();
        let peak = e[start..end].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let band = (0.05 * peak).max(2.0 * lsb);
        out.settle_ms
            .push(settling_ms(&e, start, end, 0.0, band, ms));
        // The largest deflection once the controller has answered (after the click's own sample).
        let after = e[(start + 1).min(end)..end]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        out.overshoot_mm.push(after);
    }
    Ok(out)
}

/// The experiment table of BRIEF section 6, re-run in simulation. `tick` is called per row group.
pub fn experiments(quick: bool, tick: &mut dyn FnMut(&str)) -> Result<Vec<Row>> {
    let len = Lengths::new(quick);
    let mut rows = Vec::new();
    let base10 = Spec::default_spec();
    let s14 = example(PAPER_14)?;
    let s15 = example(PAPER_15)?;
    let s17 = example(PAPER_17)?;
    tick("attenuation at 10, 14, 15, 17 Hz");
    rows.extend(attenuation_rows(&[&base10, &s14, &s15, &s17], len)?);
    tick("model mismatch");
    rows.extend(mismatch_rows(len)?);
    tick("actuator-limit sweep");
    rows.extend(limit_rows(&s14, len)?);
    tick("disturbance-amplitude sweep");
    rows.extend(amplitude_rows(&s14, len)?);
    tick("clicks, law (13) vs (14)");
    rows.extend(click_rows(&base10)?);
    tick("sensor offsets");
    rows.extend(offset_rows()?);
    tick("frequency variation");
    rows.extend(frequency_variation_rows(&s15, len)?);
    Ok(rows)
}

/// The attenuation at 10, 14, 15 and 17 Hz (w = 0.2 V, u limit 0.2 V).
fn attenuation_rows(specs: &[&Spec; 4], len: Lengths) -> Result<Vec<Row>> {
    let [base10, s14, s15, s17] = *specs;
    let mut rows = Vec::new();
    let exp = "attenuation, w = 0.2 V, u limit 0.2 V";
    for (spec, paper) in [(base10, 67.0), (s14, 78.0), (s15, 83.0), (s17, 74.0)] {
        let d = Designed::new(spec)?;
        let pair = attenuation_pair(&d, spec, spec.workpiece.amplitude, len)?;
        let f = spec.disturbance.frequencies_hz[0];
        let reason = saturation_reason(&d, spec, len)?;
        rows.push(att_row(exp, format!("{f} Hz"), paper, pair, &reason));
    }

    Ok(rows)
}

/// The 10 Hz design on the mismatched plant A', B': as designed, and redesigned on A', B'.
fn mismatch_rows(len: Lengths) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let mm = example(PAPER_MISMATCH)?;
    let exp = "10 Hz, model mismatch A11 = -0.015, B = [5.5, -1.7]";
    let d = Designed::new(&mm)?;
    let pair = attenuation_pair(&d, &mm, mm.workpiece.amplitude, len)?;
    rows.push(att_row(
        exp,
        "designed on (17), run on A', B'".into(),
        59.0,
        pair,
        "not redesigned: Pi, Gamma and the observer are solved for (17), so on A', B' the feedforward no longer cancels the disturbance at y; the paper redesigned (it printed a new F for B')",
    ));
    // As the paper did: the design made on the mismatched model itself.
    let mut redesigned = mm.clone();
    if let Some(m) = &mm.workpiece.mismatch {
        redesigned.plant.A = m.A.clone();
        redesigned.plant.B = m.B.clone();
    }
    redesigned.name = "paper-10hz-mismatch-redesigned".into();
    let d = Designed::new(&redesigned)?;
    let pair = attenuation_pair(&d, &mm, mm.workpiece.amplitude, len)?;
    rows.push(att_row(
        exp,
        "redesigned on A', B' (as the paper)".into(),
        59.0,
        pair,
        "the redesign knows the true plant here (A', B' are the workpiece), so it does as well as the nominal design; the paper's beam also differs from A', B' in ways they do not capture",
    ));

    Ok(rows)
}

/// 14 Hz, w = 0.30 V, the actuator limit (h = f) from 0.25 to 0.15 V.
fn limit_rows(s14: &Spec, len: Lengths) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let exp = "14 Hz, w = 0.30 V, actuator limit (h = f)";
    for (limit, paper) in [(0.25, 62.0), (0.20, 42.2), (0.15, 35.8)] {
        let spec = with_limit(s14, limit);
        let d = Designed::new(&spec)?;
        let pair = attenuation_pair(&d, &spec, 0.30, len)?;
        rows.push(att_row(
            exp,
            format!("limit {limit} V"),
            paper,
            pair,
            "both clamps (h and f) are set to the limit; the paper does not say how it split its limit between them",
        ));
    }

    Ok(rows)
}

/// 14 Hz, actuator limit 0.15 V, the disturbance amplitude from 0.30 to 0.10 V.
fn amplitude_rows(s14: &Spec, len: Lengths) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let exp = "14 Hz, actuator limit 0.15 V, disturbance amplitude";
    let spec = with_limit(s14, 0.15);
    let d = Designed::new(&spec)?;
    for (amp, paper) in [
        (0.30, 24.7),
        (0.25, 44.9),
        (0.20, 60.6),
        (0.15, 76.5),
        (0.10, 79.6),
    ] {
        let pair = attenuation_pair(&d, &spec, amp, len)?;
        rows.push(att_row(
            exp,
            format!("w = {amp} V"),
            paper,
            pair,
            "the paper's Fig. 7 frequency is taken as 14 Hz and both clamps as 0.15 V; its 0.30 V point (24.7 %) also disagrees with its own limit sweep (35.8 %)",
        ));
    }

    Ok(rows)
}

/// The 15 Hz design with the real frequency 18 -> 14 Hz: the AVC, the paper's LQR and the
/// designed LQR at each.
fn frequency_variation_rows(s15: &Spec, len: Lengths) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let d15 = Designed::new(s15)?;
    for f in [18.0, 17.0, 16.0, 15.0, 14.0] {
        let mut truth = s15.clone();
        truth.disturbance.frequencies_hz = vec![f];
        truth.name = format!("paper-15hz-at-{f}hz").replace('.', "_");
        let (fl, fx) = attenuation_pair(&d15, &truth, truth.workpiece.amplitude, len)?;
        rows.push(Row {
            experiment: "designed at 15 Hz, real frequency 18 -> 14 Hz".into(),
            case: format!("AVC at {f} Hz"),
            metric: "attenuation %".into(),
            paper: "65-83 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: Some(fl),
            fixed: fx.ok(),
            note: "the internal model is fixed at 15 Hz; away from it the regulator no longer cancels the disturbance".into(),
        });
    }
    for f in [18.0, 17.0, 16.0, 15.0, 14.0] {
        let mut truth = s15.clone();
        truth.disturbance.frequencies_hz = vec![f];
        let mut lqr = avc_design::lqr::LqrController::paper(&truth)?;
        let (att, _) = lqr_attenuation(&truth, len, &mut lqr)?;
        rows.push(Row {
            experiment: "designed at 15 Hz, real frequency 18 -> 14 Hz".into(),
            case: format!("LQR at {f} Hz"),
            metric: "attenuation %".into(),
            paper: "36-66 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: Some(att),
            fixed: None,
            note: "the paper's K and L as printed do not reproduce its LQR: with the textbook observer sign A - L C is unstable, with the other sign (used here, A + L C stable) u = -K xhat barely moves y; float only".into(),
        });
    }
    for f in [18.0, 17.0, 16.0, 15.0, 14.0] {
        let mut truth = s15.clone();
        truth.disturbance.frequencies_hz = vec![f];
        let d = avc_design::lqr_design::design_lqr(&truth)?;
        let mut lqr = avc_design::lqr_design::DesignedLqr::new(&d);
        let (att, max_u) = lqr_attenuation(&truth, len, &mut lqr)?;
        rows.push(Row {
            experiment: "designed at 15 Hz, real frequency 18 -> 14 Hz".into(),
            case: format!("designed LQR at {f} Hz"),
            metric: "attenuation %".into(),
            paper: "36-66 % (range over 18 -> 14 Hz)".into(),
            paper_value: None,
            float: Some(att),
            fixed: None,
            note: format!("the LQR designed the paper's way on (A, B, C) alone (discrete Riccati and Kalman predictor, q = {}, r = {}): max |u| {max_u:.4} V of its {} V limit; it has no internal model of the disturbance (section 4.2); float only", avc_design::spec::num_text(d.weights.q), avc_design::spec::num_text(d.weights.r), avc_design::spec::num_text(d.limit[0])),
        });
    }
    Ok(rows)
}

/// Two clicks on the 10 Hz design, for law (13) (inner) and (14) (outer).
fn click_rows(base: &Spec) -> Result<Vec<Row>> {
    // The paper's 2.5 N has no counterpart in (17) (no force input): a click kicks the state along
    // B, sized so that the output jumps by the undamped vibration amplitude.
    let plant = base.plant()?;
    let n_probe = samples_of(base, 3.0);
    let off = trace(base, base.workpiece.amplitude, n_probe, None)?;
    let a_off = workpiece::amplitude(&off.y, 0, window_of(base));
    let cb: f64 = (0..plant.n())
        .map(|i| plant.C[(0, i)] * plant.B[(i, 0)])
        .sum();
    let scale = a_off / cb.abs();
    let kick: Vec<f64> = (0..plant.n()).map(|i| plant.B[(i, 0)] * scale).collect();
    let clicks = vec![(4.0, kick.clone()), (6.0, kick)];
    let seconds = 8.0;
    let mut resp = Vec::new();
    for form in [LawForm::Inner, LawForm::Outer] {
        let mut s = base.clone();
        s.law.form = form;
        let d = Designed::new(&s)?;
        let fl = click_response(&d, &clicks, seconds, false)?;
        let fx = click_response(&d, &clicks, seconds, true).ok();
        resp.push((fl, fx));
    }
    let paper_settle = [[147.0, 98.0], [206.0, 139.0]];
    let names = ["law (13)", "law (14)"];
    let mut rows = Vec::new();
    for (f, (fl, fx)) in resp.iter().enumerate() {
        for (c, paper) in paper_settle[f].iter().enumerate() {
            let ours = fl.settle_ms[c];
            rows.push(Row {
                experiment: "two clicks: settling time (5 % band), law (13) vs (14)".into(),
                case: format!("{} click {}", names[f], c + 1),
                metric: "settling ms".into(),
                paper: format!("{paper} ms"),
                paper_value: Some(*paper),
                float: Some(ours),
                fixed: fx.as_ref().map(|x| x.settle_ms[c]),
                note: "the click is our assumption (a state kick along B the size of the undamped vibration); the paper's 2.5 N impulse has no counterpart in (17)".into(),
            });
        }
    }
    let lower = |a: &ClickResponse, b: &ClickResponse| {
        let m =
            |r: &ClickResponse| r.overshoot_mm.iter().sum::<f64>() / r.overshoot_mm.len() as f64;
        100.0 * (1.0 - m(a) / m(b))
    };
    let fl_lower = lower(&resp[0].0, &resp[1].0);
    let fx_lower = match (&resp[0].1, &resp[1].1) {
        (Some(a), Some(b)) => Some(lower(a, b)),
        _ => None,
    };
    rows.push(Row {
        experiment: "two clicks: overshoot, law (13) lower than (14) by".into(),
        case: "overshoot (13) vs (14)".into(),
        metric: "overshoot lower %".into(),
        paper: "12 % lower with (13)".into(),
        paper_value: Some(12.0),
        float: Some(fl_lower),
        fixed: fx_lower,
        note: format!(
            "overshoot = the largest deflection after the click's sample; (13): {:.4} / {:.4} mm, (14): {:.4} / {:.4} mm (float); the paper does not define its overshoot",
            resp[0].0.overshoot_mm[0], resp[0].0.overshoot_mm[1], resp[1].0.overshoot_mm[0], resp[1].0.overshoot_mm[1]
        ),
    });
    Ok(rows)
}

/// The 0.02 mm sensor offset, twice (examples/paper-10hz-offset): settling of each.
fn offset_rows() -> Result<Vec<Row>> {
    let spec = example(PAPER_OFFSET)?;
    let d = Designed::new(&spec)?;
    let rate = workpiece::sample_rate_hz(&spec);
    let ms = 1e3 / rate;
    let last = spec
        .workpiece
        .offsets
        .iter()
        .map(|o| o.at_s)
        .fold(0.0, f64::max);
    let n = samples_of(&spec, last + 2.0);
    let settle = |fixed: bool| -> Result<Vec<f64>> {
        let run = |s: &Spec| -> Result<Trace> {
            if fixed {
                let mut c = d.fixed().map_err(avc_flow::FlowError::Message)?;
                trace(s, s.workpiece.amplitude, n, Some(&mut c))
            } else {
                let mut c = d.float();
                trace(s, s.workpiece.amplitude, n, Some(&mut c))
            }
        };
        let with = run(&spec)?;
        // The vibration stays; what settles is y's mean over one disturbance period (centred).
        let period = (rate / spec.disturbance.frequencies_hz[0]).round().max(1.0) as usize;
        let y: Vec<f64> = with.y.iter().map(|v| v[0]).collect();
        let e: Vec<f64> = (0..n)
            .map(|k| {
                let a = k.saturating_sub(period / 2);
                let b = (a + period).min(n);
                y[a..b].iter().sum::<f64>() / (b - a) as f64
            })
            .collect();
        let mut out = Vec::new();
        let times: Vec<usize> = spec
            .workpiece
            .offsets
            .iter()
            .map(|o| (o.at_s * rate).round() as usize)
            .collect();
        for (i, &start) in times.iter().enumerate() {
            let end = times.get(i + 1).copied().unwrap_or(n);
            let end = end.saturating_sub(period / 2).max(start + 1);
            let tail = (end - start).min((0.3 * rate) as usize);
            let target = e[end - tail..end].iter().sum::<f64>() / tail as f64;
            let step = spec.workpiece.offsets[i].mm[0].abs();
            let band = (0.1 * step).max(2.0 * spec.io.adc_lsb_mm());
            out.push(settling_ms(&e, start, end, target, band, ms));
        }
        Ok(out)
    };
    let fl = settle(false)?;
    let fx = settle(true).ok();
    Ok((0..fl.len())
        .map(|i| Row {
            experiment: "constant 0.02 mm sensor offset, twice: settling (10 % band)".into(),
            case: format!("offset {}", i + 1),
            metric: "settling ms".into(),
            paper: "within 100 ms".into(),
            paper_value: Some(100.0),
            float: Some(fl[i]),
            fixed: fx.as_ref().map(|v| v[i]),
            note: "y's mean over one disturbance period (centred) settles to its new constant (the bias mode of the observer takes the offset)".into(),
        })
        .collect())
}

/// An LQR's attenuation (%) on `truth` over an attenuation run, and its largest |u| (input 0).
fn lqr_attenuation(truth: &Spec, len: Lengths, lqr: &mut dyn Controller) -> Result<(f64, f64)> {
    let n = samples_of(truth, len.attenuation_s);
    let w = window_of(truth);
    let amplitude = truth.workpiece.amplitude;
    let off = trace(truth, amplitude, n, None)?;
    let on = trace(truth, amplitude, n, Some(lqr))?;
    let max_u = on.u.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    Ok((attenuation_pct(&off, &on, w), max_u))
}
