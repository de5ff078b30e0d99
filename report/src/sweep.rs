//! The report's frequency-deviation sweep drawn and described: its section (4.1) and its plot.

use crate::plots;
use crate::render::Block;
use avc_design::spec::num_text;
use avc_experiments::sweep::{self, SweepResult};
use avc_experiments::sweep_rows::*;
use plotters::prelude::*;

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
    let caption = format!(
        "attenuation against disturbance frequency, {} Hz design",
        num_text(r.design_hz)
    );
    plots::svg((900, 380), |root| {
        let mut chart = plots::frame(
            root,
            &plots::Frame {
                caption: &caption,
                x: (f_lo - pad)..(f_hi + pad),
                y: lo..hi,
                x_desc: "disturbance frequency (Hz)",
                y_desc: "attenuation (%)",
                y_label_area: 60,
            },
        )?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(f_lo - pad, keep), (f_hi + pad, keep)],
                BLACK.mix(0.5).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?
            .label(format!("{} % threshold", num_text(keep)))
            .legend(plots::legend_line(BLACK.mix(0.5).stroke_width(1)));
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(r.design_hz, lo), (r.design_hz, hi)],
                BLACK.mix(0.3).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?;
        let line =
            |get: fn(&avc_experiments::sweep::SweepPoint) -> Option<f64>| -> Vec<(f64, f64)> {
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
            .legend(plots::legend_line(BLUE.stroke_width(2)));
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
            .legend(plots::legend_line(RED.stroke_width(2)));
        chart
            .draw_series(
                PAPER_POINTS
                    .iter()
                    .map(|&(f, v)| TriangleMarker::new((f, v), 6, GREY.filled())),
            )
            .map_err(|e| e.to_string())?
            .label("paper")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, GREY.filled()));
        plots::legend(&mut chart)
    })
}
