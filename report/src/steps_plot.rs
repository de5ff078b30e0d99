//! The frequency-step experiment's files: the CSV of every trace and the SVG of y per controller, segments marked.

use avc_design::spec::num_text;
use avc_design::workpiece::{Run, Workpiece};
use avc_experiments::frequency_steps::SegmentResult;
use avc_flow::numbers::fixed as rounded;

/// k, t, the scheduled frequency, y (output 0) of every run and u (input 0) of every controller
/// (the AVC never retuned and retuned, the paper's LQR and the designed LQR; an LQR that could not
/// run leaves its columns empty).
pub fn csv(
    wp: &Workpiece,
    off: &Run,
    [fixed, tuned]: [&Run; 2],
    [lqr, designed]: [Option<&Run>; 2],
    sample_s: f64,
) -> String {
    let mut s = String::from(
        "k,t_s,frequency_hz,y_off_mm,y_fixed_mm,y_retuned_mm,y_lqr_mm,y_designed_lqr_mm,u_fixed_v,u_retuned_v,u_lqr_v,u_designed_lqr_v\n",
    );
    let opt = |r: Option<&Run>, f: &dyn Fn(&Run) -> f64| {
        r.map_or(String::new(), |r| format!("{:.9e}", f(r)))
    };
    for k in 0..off.y.len() {
        let hz = wp.segment_at(k as u64).map_or(f64::NAN, |(_, f)| f);
        s.push_str(&format!(
            "{k},{:.6},{hz},{:.9e},{:.9e},{:.9e},{},{},{:.9e},{:.9e},{},{}\n",
            k as f64 * sample_s,
            off.y[k][0],
            fixed.y[k][0],
            tuned.y[k][0],
            opt(lqr, &|r| r.y[k][0]),
            opt(designed, &|r| r.y[k][0]),
            fixed.u[k][0],
            tuned.u[k][0],
            opt(lqr, &|r| r.u[k][0]),
            opt(designed, &|r| r.u[k][0]),
        ));
    }
    s
}

/// y of output 0 over time, one panel per run (same axes), the segment boundaries marked and
/// each segment's frequency and attenuation written in it.
pub fn plot_svg(
    title: &str,
    off: &Run,
    fixed: &Run,
    tuned: &Run,
    [lqr, designed]: [Option<&Run>; 2],
    segments: &[SegmentResult],
    dt: f64,
) -> std::result::Result<String, String> {
    use plotters::prelude::*;
    const GREY: RGBColor = RGBColor(110, 110, 110);
    const BLUE: RGBColor = RGBColor(31, 119, 180);
    const ORANGE: RGBColor = RGBColor(255, 127, 14);
    const RED: RGBColor = RGBColor(214, 39, 40);
    const PURPLE: RGBColor = RGBColor(148, 103, 189);
    let first = |r: &Run| r.y.iter().map(|v| v[0]).collect::<Vec<f64>>();
    type Figure = fn(&SegmentResult) -> Option<f64>;
    let mut panels: Vec<(&str, RGBColor, Vec<f64>, Option<Figure>)> = vec![
        ("controller off", GREY, first(off), None),
        (
            "fixed (never retuned)",
            BLUE,
            first(fixed),
            Some(|s| Some(s.fixed)),
        ),
        ("retuned", ORANGE, first(tuned), Some(|s| Some(s.retuned))),
    ];
    if let Some(l) = lqr {
        panels.push(("LQR (paper's gains)", RED, first(l), Some(|s| s.lqr)));
    }
    if let Some(l) = designed {
        panels.push((
            "LQR (designed, plant only)",
            PURPLE,
            first(l),
            Some(|s| s.designed),
        ));
    }
    let peak = panels
        .iter()
        .flat_map(|p| p.2.iter())
        .fold(
            0.0f64,
            |a, v| if v.is_finite() { a.max(v.abs()) } else { a },
        )
        .max(1e-9)
        * 1.25;
    let t_end = (off.y.len().max(1)) as f64 * dt;
    let (w, h) = (900u32, 30 + 190 * panels.len() as u32);
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let body = root
            .titled(title, ("sans-serif", 16))
            .map_err(|e| e.to_string())?;
        let areas = body.split_evenly((panels.len(), 1));
        for ((label, colour, values, figure), area) in panels.iter().zip(&areas) {
            let mut chart = ChartBuilder::on(area)
                .caption(*label, ("sans-serif", 13))
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, -peak..peak)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc("y (mm)")
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(|e| e.to_string())?;
            let c = *colour;
            chart
                .draw_series(LineSeries::new(
                    crate::plots::decimate(values, dt, 800),
                    c.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
            for seg in segments {
                let t0 = seg.start as f64 * dt;
                if seg.start > 0 {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(t0, -peak), (t0, peak)],
                            BLACK.mix(0.5).stroke_width(1),
                        )))
                        .map_err(|e| e.to_string())?;
                }
                let text = match figure.and_then(|f| f(seg)) {
                    Some(v) => format!("{} Hz: {} %", num_text(seg.hz), rounded(v, 0)),
                    None => format!("{} Hz", num_text(seg.hz)),
                };
                chart
                    .draw_series(std::iter::once(Text::new(
                        text,
                        (t0 + 0.01 * t_end, peak * 0.92),
                        ("sans-serif", 11).into_font().color(&BLACK),
                    )))
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}
