//! Report section 4.4, self-tuning on the chip (issue 23): the three controllers per segment at both amplitudes, the switching figures, the chirp, the guard, the RTL evidence, the targets, the table design's resources beside the bank design's; and what `simulate` prints of one self-tuning run.

use crate::error::Result;
use crate::render::Block;
use crate::tools::{Ecp5Figures, Tools};
use avc_experiments::self_tuning::{EngineKind, ScenarioResult, TunedTrace};
use avc_experiments::self_tuning_paper::{self as paper, SelfTuning};
use avc_flow::Flow;
use avc_synth::{XilinxFamily, XilinxStats};
use serde::{Deserialize, Serialize};

/// The bank design the table design is compared with (the same plant, family and formats).
const BANK_SPEC: &str = include_str!("../../examples/paper-frequency-steps.toml");

/// One design's resources, measured the way section 1 measures the report's own.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DesignResources {
    pub design: String,
    pub spec: String,
    pub xc5v: XilinxStats,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecp5: Option<Ecp5Figures>,
    pub clocks_per_sample: u64,
    pub sample_period_clocks: u64,
}

/// The section's figures (report.json's `self_tuning`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SelfTuningSection {
    pub results: SelfTuning,
    /// The bank design, then the table design.
    pub resources: Vec<DesignResources>,
}

/// The plots of the section: (file, title).
pub const PLOTS: [(&str, &str); 2] = [
    (
        "self-tuning-steps.svg",
        "self-tuned: active member and estimate against the disturbance frequency, steps at 0.05 V",
    ),
    (
        "self-tuning-chirp.svg",
        "self-tuned: active member and estimate against the disturbance frequency, chirp at 0.05 V",
    ),
];

fn resources_of(what: &str, text: &str, pnr: bool) -> Result<DesignResources> {
    let spec = avc_design::Spec::from_toml(text).map_err(avc_flow::FlowError::from)?;
    let flow = Flow::new(spec)?;
    let g = &flow.generated;
    let mut tl = Tools::new(g.verilog(), &g.summary.module)?;
    let (xc5v, _) = tl.xilinx(XilinxFamily::Xc5v)?;
    let ecp5 = if pnr {
        Some(tl.ecp5(
            flow.spec.hardware.clock_hz / 1e6,
            &crate::tools::QUICK_PNR_SEEDS,
        )?)
    } else {
        None
    };
    Ok(DesignResources {
        design: what.into(),
        spec: flow.spec.name.clone(),
        xc5v,
        ecp5,
        clocks_per_sample: g.summary.clocks_per_sample,
        sample_period_clocks: flow.spec.sample_period_clocks(),
    })
}

/// Runs the experiment set and synthesises both designs (ECP5 when `pnr`); the plotted traces
/// go to the curves, not report.json.
pub fn measure(
    quick: bool,
    pnr: bool,
    progress: &mut dyn FnMut(&str),
) -> Result<(SelfTuningSection, Vec<(String, TunedTrace)>)> {
    let mut results = paper::measure(quick, !quick, progress)?;
    let mut traces = Vec::new();
    let plotted = [
        (PLOTS[0].0, results.steps.first_mut()),
        (PLOTS[1].0, results.chirp.first_mut()),
    ];
    for (file, r) in plotted {
        if let Some(t) = r.and_then(|r| r.trace.take()) {
            traces.push((file.to_string(), t));
        }
    }
    let all = results
        .steps
        .iter_mut()
        .chain(&mut results.noisy)
        .chain(&mut results.chirp)
        .chain(&mut results.rtl);
    for r in all {
        r.trace = None;
    }
    progress("self-tuning: Yosys (and nextpnr) on the bank and the table design");
    let resources = vec![
        resources_of("coefficient bank (host-written)", BANK_SPEC, pnr)?,
        resources_of(
            "coefficient table (block RAM, estimator, selector)",
            paper::SPEC,
            pnr,
        )?,
    ];
    Ok((SelfTuningSection { results, resources }, traces))
}

/// One decimal with its sign ("+0.3", "-0.4"; a zero without one).
fn signed(v: f64) -> String {
    let t = avc_flow::numbers::fixed(v, 1);
    if t.starts_with('-') || t == "0.0" {
        t
    } else {
        format!("+{t}")
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.1}"))
}

fn ms_list(v: &[Option<f64>]) -> String {
    v.iter()
        .map(|m| m.map_or("never".into(), |v| format!("{v:.0}")))
        .collect::<Vec<_>>()
        .join(", ")
}

fn list<T: ToString>(v: &[T]) -> String {
    v.iter().map(T::to_string).collect::<Vec<_>>().join(", ")
}

fn engine_text(r: &ScenarioResult) -> String {
    match r.engine {
        EngineKind::Model => "fixed-point model (the clock-level reference)".into(),
        EngineKind::RtlAndModel => format!(
            "RTL under Verilator and the clock-level reference, every output equal on all {} clocks",
            r.clocks_compared
        ),
    }
}

/// The per-segment table of one or more stepped runs: one row per (amplitude, segment).
pub fn segment_table(runs: &[&ScenarioResult]) -> Block {
    let mut rows = Vec::new();
    for r in runs {
        for s in &r.segments {
            let gap = match (s.self_tuned_pct, s.host_pct) {
                (Some(a), Some(h)) => signed(a - h),
                _ => "-".into(),
            };
            rows.push(vec![
                format!("{} V", r.amplitude_v),
                format!("{} Hz", s.hz),
                format!("{:.5}", s.amplitude_off_mm),
                pct(s.never_pct),
                pct(s.host_pct),
                pct(s.self_tuned_pct),
                gap,
                s.self_tuned_member_hz
                    .map_or("-".into(), |f| format!("{f} Hz")),
            ]);
        }
    }
    Block::Table(
        [
            "amplitude",
            "segment",
            "off (mm)",
            "never retuned %",
            "host-retuned %",
            "self-tuned %",
            "self - host",
            "self-tuned member at the end",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// The switching figures of the self-tuned runs, one row per run.
pub fn switching_table(runs: &[&ScenarioResult]) -> Block {
    let rows = runs
        .iter()
        .filter_map(|r| r.switching.as_ref().map(|s| (r, s)))
        .map(|(r, s)| {
            vec![
                r.scenario.clone(),
                if s.to_right_ms.is_empty() {
                    "-".into()
                } else {
                    ms_list(&s.to_right_ms)
                },
                if s.changes_per_step.is_empty() {
                    format!("{} in all", s.changes)
                } else {
                    list(&s.changes_per_step)
                },
                s.steady_changes.to_string(),
                format!(
                    "{} / {:.3}",
                    s.error_mean_hz.map_or("-".into(), |v| format!("{v:.3}")),
                    s.error_max_hz
                ),
                format!("{:.1} %", s.tracking_pct),
                r.state_clamped.map_or("no guard".into(), |c| c.to_string()),
            ]
        })
        .collect();
    Block::Table(
        [
            "run",
            "to the right member per step (ms)",
            "member changes per step",
            "steady changes",
            "estimate error mean / max (Hz)",
            "tracking",
            "state_clamped",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// The report's section (nothing when the report did not run it).
pub fn blocks(s: &SelfTuningSection, svgs: &[(String, String, String)]) -> Vec<Block> {
    let r = &s.results;
    let mut b = vec![Block::Heading(
        3,
        "4.4 Self-tuning on the chip (issue 23)".into(),
    )];
    b.push(Block::Para(format!(
        "`{}` (`hardware.coefficient_bank = \"table\"`: every member of 8-20 Hz in 0.5 Hz steps in block RAM, the zero-crossing estimator on the observer's disturbance estimate and the member selector in the hardware), designed at 15 Hz. Never retuned: the reset member throughout; host-retuned: the host loads the member nearest the scheduled frequency {} ms after each step (`member_select`, `member_load`); self-tuned: `auto_tune` high. Each sample runs the clock-level reference of the hardware (the fixed-point model with the port timing), closed loop against the simulated workpiece; attenuation of output 0 over each segment's last 2 s (its second half when shorter than 4 s), as section 4.1 measures it.{}",
        r.spec,
        paper::DELAY_MS,
        if r.quick { " Quick mode: 3 s segments and 10 s chirps, no RTL run." } else { "" }
    )));
    let steps: Vec<&ScenarioResult> = r.steps.iter().collect();
    b.push(segment_table(&steps));
    let noisy: Vec<&ScenarioResult> = r.noisy.iter().collect();
    if let Some(n) = noisy.first() {
        b.push(Block::Para(format!(
            "With the spec's measurement noise added to y before the ADC (white, {:.4} mm rms: `design.observer_measurement_noise` as samples of variance V / Ts; the attenuation is measured on the noise-free output):",
            n.noise_mm
        )));
        b.push(segment_table(&noisy));
    }
    b.push(Block::Para("The self-tuned runs: the first step is the start-up from the reset member (15 Hz) to the schedule's first frequency; a 1 Hz step passes the 0.5 Hz member between, so 2 changes is one extra; steady: changes later than 1 s after a step; tracking: share of the samples after the first second with the active member within one family step (0.5 Hz) of the disturbance frequency; estimate error from 1 s after each step. The chirps (8 -> 20 -> 8 Hz, linear, a step every 10 ms; self-tuned only, tracking is their figure) run at 0.05 V, at 0.2 V and at 0.05 V with the noise.".into()));
    let tuned: Vec<&ScenarioResult> = r
        .steps
        .iter()
        .chain(&r.noisy)
        .chain(&r.chirp)
        .chain(&r.rtl)
        .collect();
    b.push(switching_table(&tuned));
    b.push(Block::Para(match &r.rtl {
        Some(x) => format!(
            "RTL = model: the {} ran on the generated Verilog under Verilator with all three controllers, every output port equal to the clock-level reference's on all {} clocks ({} samples per controller); its figures equal the model's run above.",
            x.scenario, x.clocks_compared, x.samples
        ),
        None => "RTL = model: not run in quick mode (the full report runs the 0.05 V steps on the RTL, compared on every clock).".into(),
    }));
    b.push(Block::Para(
        "The issue's targets, judged on these figures:".into(),
    ));
    b.push(Block::Table(
        ["target", "met", "measured"].map(String::from).to_vec(),
        r.targets
            .iter()
            .map(|t| {
                vec![
                    t.target.clone(),
                    if t.met { "met" } else { "NOT met" }.into(),
                    t.measured.clone(),
                ]
            })
            .collect(),
    ));
    for (file, title, svg) in svgs {
        b.push(Block::Plot(file.clone(), title.clone(), svg.clone()));
    }
    b.push(resources_table(&s.resources));
    b
}

fn resources_table(res: &[DesignResources]) -> Block {
    let rows = res
        .iter()
        .map(|d| {
            vec![
                d.design.clone(),
                format!("`{}`", d.spec),
                format!("{} ({} LUT6)", d.xc5v.lut, d.xc5v.lut6),
                d.xc5v.ff.to_string(),
                d.xc5v.dsp.to_string(),
                d.xc5v.bram.to_string(),
                d.ecp5.as_ref().map_or("not placed".into(), |e| {
                    format!(
                        "{} LUT4, {} FF, {} MULT18X18D, Fmax {}",
                        e.lut4,
                        e.ff,
                        e.mult18,
                        e.fmax_mhz.map_or("n/a".into(), |f| format!("{f:.1} MHz"))
                    )
                }),
                format!("{} of {}", d.clocks_per_sample, d.sample_period_clocks),
            ]
        })
        .collect();
    Block::Table(
        [
            "design",
            "spec",
            "xc5v LUT",
            "xc5v FF",
            "DSP48E",
            "block RAM",
            "ECP5 (nextpnr, one seed)",
            "clocks per sample of the period",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// The active member's frequency and the estimate against the disturbance frequency.
pub fn plot(title: &str, t: &TunedTrace) -> std::result::Result<String, String> {
    use plotters::prelude::*;
    const GREY: RGBColor = RGBColor(110, 110, 110);
    const BLUE: RGBColor = RGBColor(31, 119, 180);
    const ORANGE: RGBColor = RGBColor(255, 127, 14);
    let dt = t.every as f64 / t.sample_rate_hz.max(1e-9);
    let at = |k: usize| k as f64 * dt;
    let t_end = at(t.disturbance_hz.len().max(1));
    let finite = |v: &f64| v.is_finite() && *v > 0.0;
    let all = t
        .disturbance_hz
        .iter()
        .chain(&t.member_hz)
        .chain(t.estimate_hz.iter().flatten())
        .filter(|v| finite(v));
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
    let (lo, hi) = if lo <= hi {
        ((lo - 1.0).max(0.0), hi + 1.0)
    } else {
        (0.0, 1.0)
    };
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (900, 380)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("Hz")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| e.to_string())?;
        let line = |v: &[f64]| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .filter(|(_, v)| finite(v))
                .map(|(k, v)| (at(k), *v))
                .collect()
        };
        let est: Vec<f64> = t.estimate_hz.iter().map(|e| e.unwrap_or(0.0)).collect();
        let series = [
            ("disturbance", GREY, line(&t.disturbance_hz), 3),
            ("estimate", ORANGE, line(&est), 1),
            ("active member", BLUE, line(&t.member_hz), 2),
        ];
        for (label, colour, points, width) in series {
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(width)))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// What `simulate` prints of one self-tuning run.
pub fn text(spec: &str, r: &ScenarioResult) -> String {
    let mut s = format!(
        "simulate {spec}: {} on the {}; host delay {} ms\n",
        r.scenario,
        engine_text(r),
        r.delay_ms
    );
    let runs = [r];
    if !r.segments.is_empty() {
        s.push_str(&crate::render::markdown(&[segment_table(&runs)]));
    }
    if r.switching.is_some() {
        s.push_str(&crate::render::markdown(&[switching_table(&runs)]));
    }
    s.push_str(&format!(
        "state_clamped: {}\n",
        r.state_clamped.map_or(
            "not measured (the hardware has no state_clamped guard)".into(),
            |c| c.to_string()
        )
    ));
    s
}

/// The self-tuned run's trace as CSV (one row per plotted point: every 10 ms).
pub fn csv(t: &TunedTrace) -> String {
    let mut s = String::from("k,t_s,disturbance_hz,member_hz,estimate_hz\n");
    for (i, ((d, m), e)) in t
        .disturbance_hz
        .iter()
        .zip(&t.member_hz)
        .zip(&t.estimate_hz)
        .enumerate()
    {
        let k = i * t.every;
        s.push_str(&format!(
            "{k},{:.3},{d},{m},{}\n",
            k as f64 / t.sample_rate_hz,
            e.map_or(String::new(), |v| format!("{v:.6}"))
        ));
    }
    s
}
