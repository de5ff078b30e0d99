//! The report's frequency-deviation sweep: the 15 Hz design against 8-22 Hz (float, fixed point, RTL at a few points, the designed LQR), its rows, its section and its plot.

use crate::render::Block;
use avc_experiments::workpiece_rows::Row;
use avc_experiments::sweep::{self, SweepOptions, SweepRange, SweepResult};
use crate::error::Result;
use avc_flow::Context;
use avc_design::spec::num_text;
use avc_design::Spec;
use plotters::prelude::*;

/// The paper's points of its deviation experiment (the 15 Hz design): (Hz, attenuation %).
/// 15 Hz is its nominal result; 10 and 20 Hz the nearest points below 50 %.
pub const PAPER_POINTS: [(f64, f64); 3] = [(10.0, 43.0), (15.0, 83.0), (20.0, 47.0)];
/// The paper's allowable deviation for 50 %: |dOmega| / Omega = 33.3 %.
pub const PAPER_BAND_PCT: f64 = 33.3;
/// The sweep points that get a row of the experiment table (at least these).
pub const TABLE_HZ: [f64; 8] = [8.0, 10.0, 13.0, 15.0, 17.0, 19.0, 20.0, 22.0];
/// Where the RTL runs under Verilator in the full report.
pub const RTL_HZ: [f64; 3] = [10.0, 15.0, 20.0];
/// Seconds per sweep point: the quick report's runs are shorter (the attenuation window stays 2 s).
pub fn seconds_per_point(quick: bool) -> f64 {
    if quick {
        4.0
    } else {
        10.0
    }
}

const PAPER_15: &str = include_str!("../../examples/paper-15hz.toml");

/// Runs the report's sweep: 8:22:1 on examples/paper-15hz.toml; the RTL at [`RTL_HZ`] when
/// `rtl` is given (the full report).
pub fn measure(quick: bool, rtl: bool, tick: &mut dyn FnMut(f64)) -> Result<SweepResult> {
    let spec = Spec::from_toml(PAPER_15)?;
    let design = avc_design::design(&spec).context("cannot design paper-15hz")?;
    let plan = avc_plan::plan(&spec, &design, avc_plan::PlanKind::Analysed)
        .context("cannot plan paper-15hz")?;
    let range = SweepRange::parse("8:22:1").map_err(|e| avc_flow::FlowError::Message(e))?;
    let mut subject = sweep::Subject::new(&spec, &design, Some(&plan))?;
    let scratch = std::env::temp_dir().join(format!("avc-hdl-report-sweep-{}", std::process::id()));
    let built = if rtl {
        let flow = avc_flow::Flow::new(spec.clone())?;
        Some(flow.rtl(avc_flow::Hdl::Verilog, None, &scratch)?)
    } else {
        None
    };
    subject.rtl = built.as_ref();
    let o = SweepOptions {
        seconds: seconds_per_point(quick),
        amplitude: spec.workpiece.amplitude,
        fixed: true,
        rtl_points: RTL_HZ.to_vec(),
        keep_pct: 50.0,
    };
    let r = sweep::run(&subject, range, &o, tick);
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(r?)
}

/// The point at the design frequency.
fn nominal(r: &SweepResult) -> Option<&avc_experiments::sweep::SweepPoint> {
    r.points
        .iter()
        .find(|p| (p.frequency_hz - r.design_hz).abs() < 1e-9)
}

/// Why our attenuation at point `p` differs from the paper's `paper` (the reason column, one line).
fn model_note(r: &SweepResult, p: &avc_experiments::sweep::SweepPoint, paper: f64) -> String {
    let ours = p.fixed_pct.unwrap_or(p.float_pct);
    let (at, gain0) = nominal(r).map_or(("n/a".to_string(), f64::NAN), |q| {
        (
            format!("{:.1} %", q.fixed_pct.unwrap_or(q.float_pct)),
            q.plant_gain_mm_per_v,
        )
    });
    if (p.frequency_hz - r.design_hz).abs() < 1e-9 {
        format!("in our model (17) the actuator limit binds at the design's own frequency (the row \"attenuation, w = 0.2 V\" at {} Hz measures it); the paper used a model per frequency that it did not print", num_text(r.design_hz))
    } else if ours > paper {
        format!("ours is higher: in (17) the plant's gain at {} Hz is {:.3} mm/V against {:.3} mm/V at {} Hz, so the 0.2 V actuator reaches further, and the fast observer still follows part of an off-frequency disturbance; the paper's workpiece at {} Hz was not (17)", num_text(p.frequency_hz), p.plant_gain_mm_per_v, gain0, num_text(r.design_hz), num_text(p.frequency_hz))
    } else {
        format!("ours is lower: in (17) the actuator limit binds near the design frequency (at {} Hz itself {at} against the paper's 83 %) and the internal model is off by {:+.1} %; the paper used a model per frequency that it did not print", num_text(r.design_hz), p.deviation_pct)
    }
}

/// The band's reason: our nominal figure against the paper's.
fn band_note(r: &SweepResult) -> String {
    let at = nominal(r).map_or("n/a".to_string(), |q| {
        format!("{:.1} %", q.fixed_pct.unwrap_or(q.float_pct))
    });
    format!("our 15 Hz design attenuates {at} at its own frequency in (17) against the paper's 83 % (one model for every frequency; the paper used a model per frequency it did not print), so the band around it differs")
}

/// The LQR's reason, from the figures of the point at the design frequency.
fn lqr_note(r: &SweepResult) -> String {
    match nominal(r) {
        Some(p) => format!("plant-only LQR, float only: at {} Hz the plant's gain is {:.3} mm/V while the disturbance gives {:.3} mm at {} V, so feedback through the limited actuator without an internal model of the disturbance can do little", num_text(p.frequency_hz), p.plant_gain_mm_per_v, p.amplitude_off_mm, num_text(r.amplitude_v)),
        None => "plant-only LQR, float only: no internal model of the disturbance".into(),
    }
}

/// Rows for the experiment table: a row per [`TABLE_HZ`] point, the band row, the LQR's rows.
pub fn rows(r: &SweepResult) -> Vec<Row> {
    let exp = "designed at 15 Hz, disturbance at f (frequency deviation)";
    let mut rows = Vec::new();
    for p in r
        .points
        .iter()
        .filter(|p| TABLE_HZ.contains(&p.frequency_hz))
    {
        let paper = PAPER_POINTS
            .iter()
            .find(|q| q.0 == p.frequency_hz)
            .map(|q| q.1);
        let ours = p.fixed_pct.unwrap_or(p.float_pct);
        let note = match paper {
            Some(v) if (v - ours).abs() <= 5.0 => {
                format!("within 5 points of the paper ({:+.1})", ours - v)
            }
            Some(v) => format!("{:+.1} points: {}", ours - v, model_note(r, p, v)),
            None => {
                "the paper measured [8, 13] and [19, 22] Hz but printed only 10 and 20 Hz".into()
            }
        };
        let rtl = match (p.rtl_pct, p.rtl_equals_fixed) {
            (Some(x), Some(true)) => {
                format!("; RTL under Verilator {x:.1} %, traces equal the fixed-point model's")
            }
            (Some(x), _) => format!(
                "; RTL under Verilator {x:.1} %, TRACES DIFFER from the fixed-point model's"
            ),
            _ => String::new(),
        };
        rows.push(Row {
            experiment: exp.into(),
            case: format!(
                "AVC at {} Hz ({:+.1} %)",
                num_text(p.frequency_hz),
                p.deviation_pct
            ),
            metric: "attenuation %".into(),
            paper: paper.map_or("not printed".into(), |v| format!("{v} %")),
            paper_value: paper,
            float: Some(p.float_pct),
            fixed: p.fixed_pct,
            note: format!("{note}{rtl}"),
        });
    }
    let band_of = |name: &str| r.bands.iter().find(|b| b.controller == name);
    if let Some(fl) = band_of("AVC float") {
        let fx = band_of("AVC fixed point");
        rows.push(Row {
            experiment: exp.into(),
            case: "largest deviation keeping 50 %, AVC".into(),
            metric: "|df| / f % (to the nearest point below 50 %)".into(),
            paper: format!("{PAPER_BAND_PCT} % (10 Hz: 43 %, 20 Hz: 47 %)"),
            paper_value: Some(PAPER_BAND_PCT),
            float: fl.failing_deviation_pct,
            fixed: fx.and_then(|b| b.failing_deviation_pct),
            note: format!(
                "{}; {}",
                sweep::band_text(fx.unwrap_or(fl), r.design_hz),
                band_note(r)
            ),
        });
    }
    if let Some(b) = band_of("designed LQR") {
        rows.push(Row {
            experiment: exp.into(),
            case: "largest deviation keeping 50 %, designed LQR".into(),
            metric: "|df| / f % (to the nearest point below 50 %)".into(),
            paper: "not measured".into(),
            paper_value: None,
            float: b.failing_deviation_pct,
            fixed: None,
            note: format!("{}; {}", sweep::band_text(b, r.design_hz), lqr_note(r)),
        });
    }
    for p in r
        .points
        .iter()
        .filter(|p| TABLE_HZ.contains(&p.frequency_hz))
    {
        rows.push(Row {
            experiment: exp.into(),
            case: format!("designed LQR at {} Hz", num_text(p.frequency_hz)),
            metric: "attenuation %".into(),
            paper: "not measured".into(),
            paper_value: None,
            float: Some(p.lqr_pct),
            fixed: None,
            note: lqr_note(r),
        });
    }
    rows
}

/// The report's sweep section (heading level 3 inside section 4).
pub fn blocks(r: &SweepResult, quick: bool) -> Vec<Block> {
    let mut b = vec![Block::Heading(
        3,
        "4.1 Frequency-deviation sweep (the 15 Hz design)".into(),
    )];
    b.push(Block::Para(format!(
        "examples/paper-15hz.toml (law (13), never retuned) against a {} V disturbance at every {} Hz from {} to {} Hz, {} s per point{} (attenuation over the last {} s); the fixed-point model runs the spec's analysed plan, the RTL runs under Verilator at {} Hz{}. Beside it the designed LQR: {}. The paper measured [8, 13] and [19, 22] Hz and printed 43 % at 10 Hz and 47 % at 20 Hz: with 50 % as the minimum, |dOmega| / Omega = {PAPER_BAND_PCT} %.",
        num_text(r.amplitude_v),
        num_text(r.range.step_hz),
        num_text(r.range.from_hz),
        num_text(r.range.to_hz),
        num_text(r.seconds),
        if quick { " (--quick: shorter runs than the full report's 10 s)" } else { "" },
        num_text(r.window_s),
        RTL_HZ.map(num_text).join(", "),
        if quick { " in the full report only (not run with --quick)" } else { "" },
        r.lqr
    )));
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.1}"));
    b.push(Block::Table(
        [
            "frequency",
            "deviation",
            "A_off (mm)",
            "AVC float %",
            "AVC fixed %",
            "RTL %",
            "designed LQR %",
            "paper %",
        ]
        .map(String::from)
        .to_vec(),
        r.points
            .iter()
            .map(|p| {
                vec![
                    format!("{} Hz", num_text(p.frequency_hz)),
                    format!("{:+.1} %", p.deviation_pct),
                    format!("{:.5}", p.amplitude_off_mm),
                    format!("{:.1}", p.float_pct),
                    opt(p.fixed_pct),
                    match (p.rtl_pct, p.rtl_equals_fixed) {
                        (Some(x), Some(true)) => format!("{x:.1} (= fixed, bit for bit)"),
                        (Some(x), _) => format!("{x:.1} (DIFFERS from fixed)"),
                        _ => "-".into(),
                    },
                    format!("{:.1}", p.lqr_pct),
                    PAPER_POINTS
                        .iter()
                        .find(|q| q.0 == p.frequency_hz)
                        .map_or(String::new(), |q| format!("{}", q.1)),
                ]
            })
            .collect(),
    ));
    b.push(Block::List(
        r.bands
            .iter()
            .map(|x| sweep::band_text(x, r.design_hz))
            .collect(),
    ));
    b.push(Block::List(vec![
        format!("AVC against the paper: {}.", band_note(r)),
        format!("Designed LQR: {}.", lqr_note(r)),
    ]));
    b
}

/// Attenuation against frequency: AVC float (line), fixed point and RTL (markers), the
/// designed LQR (line), the paper's points, the threshold and the design frequency.
pub fn plot(r: &SweepResult) -> std::result::Result<String, String> {
    const BLUE: RGBColor = RGBColor(31, 119, 180);
    const ORANGE: RGBColor = RGBColor(255, 127, 14);
    const GREEN: RGBColor = RGBColor(44, 160, 44);
    const RED: RGBColor = RGBColor(214, 39, 40);
    const GREY: RGBColor = RGBColor(90, 90, 90);
    let (f_lo, f_hi) = (r.range.from_hz, r.range.to_hz);
    let pad = ((f_hi - f_lo) * 0.04).max(0.5);
    let keep = r.bands.first().map_or(50.0, |b| b.keep_pct);
    let values = r
        .points
        .iter()
        .flat_map(|p| [Some(p.float_pct), p.fixed_pct, p.rtl_pct, Some(p.lqr_pct)])
        .flatten();
    let lo = values.clone().fold(0.0f64, f64::min).max(-200.0) - 5.0;
    let hi = values.fold(100.0f64, f64::max) + 5.0;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (900, 380)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "attenuation against disturbance frequency, {} Hz design",
                    num_text(r.design_hz)
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((f_lo - pad)..(f_hi + pad), lo..hi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("disturbance frequency (Hz)")
            .y_desc("attenuation (%)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(f_lo - pad, keep), (f_hi + pad, keep)],
                BLACK.mix(0.5).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?
            .label(format!("{} % threshold", num_text(keep)))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5).stroke_width(1))
            });
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(r.design_hz, lo), (r.design_hz, hi)],
                BLACK.mix(0.3).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?;
        let line = |get: fn(&avc_experiments::sweep::SweepPoint) -> Option<f64>| -> Vec<(f64, f64)> {
            r.points
                .iter()
                .filter_map(|p| get(p).map(|v| (p.frequency_hz, v)))
                .collect()
        };
        chart
            .draw_series(LineSeries::new(
                line(|p| Some(p.float_pct)),
                BLUE.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("AVC, float")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .draw_series(
                line(|p| p.fixed_pct)
                    .into_iter()
                    .map(|pt| Circle::new(pt, 4, ORANGE.filled())),
            )
            .map_err(|e| e.to_string())?
            .label("AVC, fixed point")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, ORANGE.filled()));
        chart
            .draw_series(
                line(|p| p.rtl_pct)
                    .into_iter()
                    .map(|pt| Cross::new(pt, 6, GREEN.stroke_width(2))),
            )
            .map_err(|e| e.to_string())?
            .label("AVC, RTL (Verilator)")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, GREEN.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                line(|p| Some(p.lqr_pct)),
                RED.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("designed LQR (plant only)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart
            .draw_series(
                PAPER_POINTS
                    .iter()
                    .map(|&(f, v)| TriangleMarker::new((f, v), 6, GREY.filled())),
            )
            .map_err(|e| e.to_string())?
            .label("paper")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, GREY.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}
