//! Fig. 10 of the paper, measured: the displacement spectra at the two designed frequencies (10 and 14 Hz) under the AVC and under the designed LQR, uncontrolled beside them (Hann window over the steady state, magnitude in dB).

use crate::error::Result;
use avc_design::lqr_design::{design_lqr, DesignedLqr};
use avc_design::workpiece::{self, Run};
use avc_design::Spec;
use avc_flow::Context;
use fixed_model::FixedController;
use serde::{Deserialize, Serialize};

const PAPER_10: &str = include_str!("../../examples/paper-10hz.toml");
const PAPER_14: &str = include_str!("../../examples/paper-14hz.toml");

/// The spectrum's highest frequency (Hz).
pub const F_MAX_HZ: f64 = 50.0;
/// Levels below this (dB re 1 mm) are drawn at it: far below any vibration the sensor sees.
pub const FLOOR_DB: f64 = -160.0;

/// One designed frequency's spectra and what they show.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Spectra {
    pub spec: String,
    pub design_hz: f64,
    /// Run length and the steady-state part the spectrum is taken over (its last `window_s`).
    pub seconds: f64,
    pub window_s: f64,
    pub resolution_hz: f64,
    /// At the design frequency: level with the controller off, and the AVC's and the LQR's drop (dB).
    pub off_peak_db: f64,
    pub avc_drop_db: f64,
    pub lqr_drop_db: f64,
    /// The largest component more than 1 Hz from the design frequency, (Hz, dB against the
    /// uncontrolled peak), of the uncontrolled, the AVC's and the LQR's spectrum: what a
    /// controller puts elsewhere (saturation harmonics, transients) shows here.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub off_elsewhere: Option<(f64, f64)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub avc_elsewhere: Option<(f64, f64)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lqr_elsewhere: Option<(f64, f64)>,
}

/// (Hz, dB re 1 mm) per bin: uncontrolled, AVC (fixed-point model), designed LQR (what the
/// plot draws; not in report.json).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SpectrumCurves {
    pub off: Vec<(f64, f64)>,
    pub avc: Vec<(f64, f64)>,
    pub lqr: Vec<(f64, f64)>,
}

/// Amplitude spectrum (Hann window, plain DFT) of the last `n` samples, at `step` Hz up to `f_max`.
pub fn spectrum(v: &[f64], rate: f64, n: usize, f_max: f64, step: f64) -> Vec<(f64, f64)> {
    let tail = &v[v.len().saturating_sub(n)..];
    let n = tail.len();
    let mean = tail.iter().sum::<f64>() / n.max(1) as f64;
    let w: Vec<f64> = (0..n)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos())
        .collect();
    let wsum: f64 = w.iter().sum();
    let bins = (f_max / step).floor() as usize;
    (1..=bins)
        .map(|b| {
            let f = b as f64 * step;
            let (mut re, mut im) = (0.0, 0.0);
            for (k, (x, wk)) in tail.iter().zip(&w).enumerate() {
                let ph = 2.0 * std::f64::consts::PI * f * k as f64 / rate;
                re += (x - mean) * wk * ph.cos();
                im -= (x - mean) * wk * ph.sin();
            }
            (f, 2.0 * (re * re + im * im).sqrt() / wsum)
        })
        .collect()
}

fn db(a: f64) -> f64 {
    if a > 0.0 && a.is_finite() {
        (20.0 * a.log10()).max(FLOOR_DB)
    } else {
        FLOOR_DB
    }
}

fn spectrum_db(run: &Run, rate: f64, n: usize, step: f64) -> Vec<(f64, f64)> {
    let y: Vec<f64> = run.y.iter().map(|v| v[0]).collect();
    spectrum(&y, rate, n, F_MAX_HZ.min(rate / 2.0), step)
        .into_iter()
        .map(|(f, a)| (f, db(a)))
        .collect()
}

/// The bin nearest `hz`.
fn at(s: &[(f64, f64)], hz: f64) -> f64 {
    s.iter()
        .min_by(|a, b| (a.0 - hz).abs().total_cmp(&(b.0 - hz).abs()))
        .map_or(FLOOR_DB, |p| p.1)
}

fn elsewhere(on: &[(f64, f64)], f0: f64, peak: f64) -> Option<(f64, f64)> {
    on.iter()
        .filter(|o| (o.0 - f0).abs() > 1.0)
        .map(|o| (o.0, o.1 - peak))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Runs the 10 Hz and 14 Hz designs: `quick` takes 6 s runs (the last 4 s, 0.25 Hz), the full
/// report 10 s runs (the last 8 s, 0.125 Hz).
pub fn measure(quick: bool) -> Result<Vec<(Spectra, SpectrumCurves)>> {
    let (seconds, window_s) = if quick { (6.0, 4.0) } else { (10.0, 8.0) };
    let mut out = Vec::new();
    for text in [PAPER_10, PAPER_14] {
        let spec = Spec::from_toml(text)?;
        let d =
            avc_design::design(&spec).with_context(|| format!("cannot design {}", spec.name))?;
        let plan = avc_plan::plan(&spec, &d, avc_plan::PlanKind::Analysed)
            .with_context(|| format!("cannot plan {}", spec.name))?;
        let lqr = design_lqr(&spec).with_context(|| format!("the LQR of {}", spec.name))?;
        let rate = workpiece::sample_rate_hz(&spec);
        let n = (seconds * rate).round() as usize;
        let nw = (window_s * rate).round() as usize;
        let amp = spec.workpiece.amplitude;
        let off = workpiece::run(&spec, amp, n, None)?;
        let mut fx = FixedController::new(&plan, &spec.io, "fixed");
        let avc = workpiece::run(&spec, amp, n, Some(&mut fx))?;
        let mut lq = DesignedLqr::new(&lqr);
        let lq = workpiece::run(&spec, amp, n, Some(&mut lq))?;
        let step = 1.0 / window_s;
        let (s_off, s_avc, s_lqr) = (
            spectrum_db(&off, rate, nw, step),
            spectrum_db(&avc, rate, nw, step),
            spectrum_db(&lq, rate, nw, step),
        );
        let f0 = spec.disturbance.frequencies_hz[0];
        let peak = at(&s_off, f0);
        let figures = Spectra {
            spec: spec.name.clone(),
            design_hz: f0,
            seconds,
            window_s,
            resolution_hz: step,
            off_peak_db: peak,
            avc_drop_db: peak - at(&s_avc, f0),
            lqr_drop_db: peak - at(&s_lqr, f0),
            off_elsewhere: elsewhere(&s_off, f0, peak),
            avc_elsewhere: elsewhere(&s_avc, f0, peak),
            lqr_elsewhere: elsewhere(&s_lqr, f0, peak),
        };
        let curves = SpectrumCurves {
            off: s_off,
            avc: s_avc,
            lqr: s_lqr,
        };
        out.push((figures, curves));
    }
    Ok(out)
}
