//! Fig. 10 of the paper, drawn and described: the displacement spectra at 10 and 14 Hz under the AVC and the designed LQR, uncontrolled beside them.

use crate::plots;
use crate::render::Block;
use avc_design::spec::num_text;
use avc_experiments::spectra::{Spectra, SpectrumCurves, FLOOR_DB, F_MAX_HZ};
use plotters::prelude::*;

/// One designed frequency: the three spectra in dB against Hz, the disturbance frequency marked.
pub fn plot(s: &Spectra, c: &SpectrumCurves) -> std::result::Result<String, String> {
    const GREY: RGBColor = RGBColor(110, 110, 110);
    const BLUE: RGBColor = RGBColor(31, 119, 180);
    const RED: RGBColor = RGBColor(214, 39, 40);
    let f_max = c.off.last().map_or(F_MAX_HZ, |p| p.0);
    let hi = c
        .off
        .iter()
        .chain(&c.avc)
        .chain(&c.lqr)
        .fold(FLOOR_DB, |a, p| a.max(p.1))
        + 10.0;
    let lo = (hi - 140.0).max(FLOOR_DB);
    let caption = format!(
        "{}: spectrum of y at {} Hz (Hann, last {} s, resolution {} Hz)",
        s.spec,
        num_text(s.design_hz),
        num_text(s.window_s),
        num_text(s.resolution_hz)
    );
    plots::svg((900, 340), |root| {
        let mut chart = plots::frame(
            root,
            &plots::Frame {
                caption: &caption,
                x: 0.0..f_max,
                y: lo..hi,
                x_desc: "frequency (Hz)",
                y_desc: "amplitude (dB re 1 mm)",
                y_label_area: 70,
            },
        )?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(s.design_hz, lo), (s.design_hz, hi)],
                BLACK.mix(0.4).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?
            .label(format!("disturbance {} Hz", num_text(s.design_hz)))
            .legend(plots::legend_line(BLACK.mix(0.4).stroke_width(1)));
        // The uncontrolled line wide and underneath: where a controller's spectrum equals it
        // (the LQR's nearly does), both stay visible.
        for (label, c, width, pts) in [
            ("controller off", GREY.mix(0.5), 4, &c.off),
            ("designed LQR", RED.mix(1.0), 1, &c.lqr),
            ("AVC (fixed-point model)", BLUE.mix(1.0), 1, &c.avc),
        ] {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|(f, v)| (*f, v.max(lo))),
                    c.stroke_width(width),
                ))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(plots::legend_line(c.stroke_width(width.max(2))));
        }
        plots::legend(&mut chart)
    })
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
