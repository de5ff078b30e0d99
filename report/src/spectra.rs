//! Fig. 10 of the paper: the displacement spectra at the two designed frequencies (10 and 14 Hz) under the AVC and under the designed LQR, uncontrolled beside them (Hann window over the steady state, magnitude in dB).

use crate::plots::spectrum;
use crate::render::Block;
use crate::error::Result;
use avc_flow::Context;
use avc_design::lqr_design::{design_lqr, DesignedLqr};
use avc_design::spec::num_text;
use avc_design::workpiece::{self, Run};
use avc_design::Spec;
use fixed_model::FixedController;
use plotters::prelude::*;
use serde::Serialize;

const PAPER_10: &str = include_str!("../../examples/paper-10hz.toml");
const PAPER_14: &str = include_str!("../../examples/paper-14hz.toml");

/// The spectrum's highest frequency (Hz).
const F_MAX_HZ: f64 = 50.0;
/// Levels below this (dB re 1 mm) are drawn at it: far below any vibration the sensor sees.
const FLOOR_DB: f64 = -160.0;

/// One designed frequency's spectra and what they show.
#[derive(Debug, Clone, Serialize)]
pub struct Spectra {
    pub spec: String,
    pub design_hz: f64,
    /// Run length and the steady-state part the spectrum is taken over (its last `window_s`).
    pub seconds: f64,
    pub window_s: f64,
    pub resolution_hz: f64,
    /// (Hz, dB re 1 mm) per bin: uncontrolled, AVC (fixed-point model), designed LQR.
    #[serde(skip)]
    pub off: Vec<(f64, f64)>,
    #[serde(skip)]
    pub avc: Vec<(f64, f64)>,
    #[serde(skip)]
    pub lqr: Vec<(f64, f64)>,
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
pub fn measure(quick: bool) -> Result<Vec<Spectra>> {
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
        out.push(Spectra {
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
            off: s_off,
            avc: s_avc,
            lqr: s_lqr,
        });
    }
    Ok(out)
}

/// One designed frequency: the three spectra in dB against Hz, the disturbance frequency marked.
pub fn plot(s: &Spectra) -> std::result::Result<String, String> {
    const GREY: RGBColor = RGBColor(110, 110, 110);
    const BLUE: RGBColor = RGBColor(31, 119, 180);
    const RED: RGBColor = RGBColor(214, 39, 40);
    let f_max = s.off.last().map_or(F_MAX_HZ, |p| p.0);
    let hi = s
        .off
        .iter()
        .chain(&s.avc)
        .chain(&s.lqr)
        .fold(FLOOR_DB, |a, p| a.max(p.1))
        + 10.0;
    let lo = (hi - 140.0).max(FLOOR_DB);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 340)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: spectrum of y at {} Hz (Hann, last {} s, resolution {} Hz)",
                    s.spec,
                    num_text(s.design_hz),
                    num_text(s.window_s),
                    num_text(s.resolution_hz)
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..f_max, lo..hi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc("amplitude (dB re 1 mm)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(s.design_hz, lo), (s.design_hz, hi)],
                BLACK.mix(0.4).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?
            .label(format!("disturbance {} Hz", num_text(s.design_hz)))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4).stroke_width(1))
            });
        // The uncontrolled line wide and underneath: where a controller's spectrum equals it
        // (the LQR's nearly does), both stay visible.
        for (label, c, width, pts) in [
            ("controller off", GREY.mix(0.5), 4, &s.off),
            ("designed LQR", RED.mix(1.0), 1, &s.lqr),
            ("AVC (fixed-point model)", BLUE.mix(1.0), 1, &s.avc),
        ] {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|(f, v)| (*f, v.max(lo))),
                    c.stroke_width(width),
                ))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(width.max(2)))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// The section's text (the plots follow it).
pub fn blocks(all: &[Spectra]) -> Vec<Block> {
    let mut b = vec![Block::Heading(
        3,
        "4.3 Spectra at the designed frequencies (Fig. 10)".into(),
    )];
    if let Some(s) = all.first() {
        b.push(Block::Para(format!(
            "examples/paper-10hz.toml and paper-14hz.toml, each at its own frequency, {} s runs; amplitude spectrum of y (a plain DFT with a Hann window over the last {} s, the steady state; resolution {} Hz; dB re 1 mm) with the controller off, under the AVC (fixed-point model) and under the designed LQR. The paper's claim: the AVC attenuates at the designed frequency and does not amplify elsewhere. Our workpiece is the linear model (17) driven by one sinusoid, so the uncontrolled spectrum is one line (and the window's leakage); the paper's beam adds harmonics and noise.",
            num_text(s.seconds),
            num_text(s.window_s),
            num_text(s.resolution_hz)
        )));
    }
    let rise = |r: Option<(f64, f64)>| {
        r.map_or("-".into(), |(f, d)| {
            format!("{d:+.1} dB at {} Hz", num_text(f))
        })
    };
    let pct = |drop_db: f64| 100.0 * (1.0 - 10f64.powf(-drop_db / 20.0));
    b.push(Block::Table(
        [
            "designed frequency",
            "uncontrolled peak",
            "AVC drop at the peak",
            "LQR drop at the peak",
            "largest component > 1 Hz away (against the uncontrolled peak): off",
            "AVC",
            "LQR",
        ]
        .map(String::from)
        .to_vec(),
        all.iter()
            .map(|s| {
                vec![
                    format!("{} Hz", num_text(s.design_hz)),
                    format!("{:.1} dB re 1 mm", s.off_peak_db),
                    format!("{:.1} dB ({:.1} %)", s.avc_drop_db, pct(s.avc_drop_db)),
                    format!("{:.1} dB ({:.1} %)", s.lqr_drop_db, pct(s.lqr_drop_db)),
                    rise(s.off_elsewhere),
                    rise(s.avc_elsewhere),
                    rise(s.lqr_elsewhere),
                ]
            })
            .collect(),
    ));
    b
}
