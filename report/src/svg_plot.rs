//! Plots as self-contained SVG: the displacement with the controller off and on, and the control voltage.

use std::fmt::Write;

/// One trace: label, colour, values.
pub struct Trace<'a> {
    pub label: &'a str,
    pub colour: &'a str,
    pub values: Vec<f64>,
}

const W: f64 = 900.0;
const H: f64 = 260.0;
const MARGIN: f64 = 60.0;

fn panel(out: &mut String, top: f64, title: &str, unit: &str, traces: &[Trace], sample_s: f64) {
    let n = traces
        .iter()
        .map(|t| t.values.len())
        .max()
        .unwrap_or(0)
        .max(2);
    let peak = traces
        .iter()
        .flat_map(|t| t.values.iter())
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1e-12);
    let x = |k: usize| MARGIN + (W - 2.0 * MARGIN) * k as f64 / (n - 1) as f64;
    let y = |v: f64| top + H / 2.0 - (H / 2.0 - 20.0) * v / peak;
    let _ = writeln!(
        out,
        r##"<rect x="{MARGIN}" y="{top}" width="{}" height="{H}" fill="none" stroke="#888"/>"##,
        W - 2.0 * MARGIN
    );
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="{}" font-size="14">{title}</text>"##,
        top - 6.0
    );
    let _ = writeln!(
        out,
        r##"<text x="5" y="{}" font-size="11">{peak:.3} {unit}</text>"##,
        y(peak) + 4.0
    );
    let _ = writeln!(
        out,
        r##"<text x="5" y="{}" font-size="11">{:.3} {unit}</text>"##,
        y(-peak) + 4.0,
        -peak
    );
    let _ = writeln!(
        out,
        r##"<line x1="{MARGIN}" x2="{}" y1="{}" y2="{}" stroke="#ccc"/>"##,
        W - MARGIN,
        y(0.0),
        y(0.0)
    );
    for (i, t) in traces.iter().enumerate() {
        // Decimate to about two points per pixel column, keeping each column's extremes.
        let cols = (W - 2.0 * MARGIN) as usize;
        let per = (t.values.len() / cols).max(1);
        let mut pts = String::new();
        for (c, chunk) in t.values.chunks(per).enumerate() {
            let lo = chunk.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = chunk.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let k = c * per;
            let _ = write!(
                pts,
                "{:.1},{:.1} {:.1},{:.1} ",
                x(k),
                y(lo),
                x(k + chunk.len() - 1),
                y(hi)
            );
        }
        let _ = writeln!(
            out,
            r#"<polyline fill="none" stroke="{}" stroke-width="1" points="{}"/>"#,
            t.colour,
            pts.trim_end()
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12" fill="{}">{}</text>"#,
            W - MARGIN - 220.0,
            top + 16.0 + 14.0 * i as f64,
            t.colour,
            t.label
        );
    }
    let secs = (n - 1) as f64 * sample_s;
    let _ = writeln!(
        out,
        r##"<text x="{}" y="{}" font-size="11">{secs:.1} s</text>"##,
        W - MARGIN - 20.0,
        top + H + 14.0
    );
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="{}" font-size="11">0 s</text>"##,
        top + H + 14.0
    );
}

/// Displacement off/on and control voltage as one SVG document.
pub fn closed_loop_svg(
    title: &str,
    y_off: &[f64],
    y_on: &[f64],
    u: &[f64],
    sample_s: f64,
) -> String {
    let mut out = String::new();
    let total = 2.0 * H + 120.0;
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{total}" font-family="sans-serif">"#
    );
    let _ = writeln!(out, r##"<rect width="100%" height="100%" fill="white"/>"##);
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="18" font-size="16">{title}</text>"##
    );
    panel(
        &mut out,
        40.0,
        "displacement y",
        "mm",
        &[
            Trace {
                label: "controller off",
                colour: "#999999",
                values: y_off.to_vec(),
            },
            Trace {
                label: "controller on",
                colour: "#c0392b",
                values: y_on.to_vec(),
            },
        ],
        sample_s,
    );
    panel(
        &mut out,
        40.0 + H + 50.0,
        "control voltage u",
        "V",
        &[Trace {
            label: "u",
            colour: "#2c7fb8",
            values: u.to_vec(),
        }],
        sample_s,
    );
    out.push_str("</svg>\n");
    out
}

/// The first output and input of a run with the controller off and on, as [`closed_loop_svg`].
pub fn runs_svg(
    title: &str,
    off: &avc_design::workpiece::Run,
    on: &avc_design::workpiece::Run,
    sample_s: f64,
) -> String {
    let first = |rows: &[Vec<f64>]| rows.iter().map(|r| r[0]).collect::<Vec<f64>>();
    closed_loop_svg(
        title,
        &first(&off.y),
        &first(&on.y),
        &first(&on.u),
        sample_s,
    )
}
