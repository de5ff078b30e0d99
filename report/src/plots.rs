//! The report's plots, drawn with plotters' SVG backend (text as SVG `<text>`: no fonts needed).

use avc_experiments::workpiece_rows::{Row, Trace};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;

const W: u32 = 900;
const H: u32 = 320;
/// A plot's drawing area.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A chart with linear axes in f64 on a plot's area.
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The frame every line plot of the report is drawn in: a caption over linear axes with their
/// names, the grid's light lines off.
pub struct Frame<'t> {
    pub caption: &'t str,
    pub x: std::ops::Range<f64>,
    pub y: std::ops::Range<f64>,
    pub x_desc: &'t str,
    pub y_desc: &'t str,
    /// Room for the y labels (px).
    pub y_label_area: u32,
}

/// The chart of `f` on `area`, its mesh drawn.
pub fn frame<'a, 'b>(area: &'a Area<'b>, f: &Frame) -> Result<Chart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(f.caption, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(f.y_label_area)
        .build_cartesian_2d(f.x.clone(), f.y.clone())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(f.x_desc)
        .y_desc(f.y_desc)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// The legend box every report plot carries, upper right.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())
}

/// A legend entry: a short line in `style`.
pub fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// A white SVG of `size` with what `draw` puts on it.
pub fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), String>,
) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// Points (t, v) decimated to each column's first, min, max and last values (the look is kept).
pub fn decimate(v: &[f64], dt: f64, cols: usize) -> Vec<(f64, f64)> {
    if v.len() <= 2 * cols {
        return v
            .iter()
            .enumerate()
            .map(|(k, x)| (k as f64 * dt, *x))
            .collect();
    }
    let per = v.len().div_ceil(cols);
    let mut out = Vec::with_capacity(4 * cols);
    for (c, chunk) in v.chunks(per).enumerate() {
        let k0 = c * per;
        let (mut imin, mut imax) = (0, 0);
        for (i, x) in chunk.iter().enumerate() {
            if *x < chunk[imin] {
                imin = i;
            }
            if *x > chunk[imax] {
                imax = i;
            }
        }
        let mut idx = vec![0, imin, imax, chunk.len() - 1];
        idx.sort_unstable();
        idx.dedup();
        out.extend(idx.into_iter().map(|i| ((k0 + i) as f64 * dt, chunk[i])));
    }
    out
}

fn range(series: &[&[f64]]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9);
    (lo - pad, hi + pad)
}

/// Lines over time: (label, colour, values), one shared axis.
fn time_plot(
    title: &str,
    y_desc: &str,
    dt: f64,
    lines: &[(&str, RGBColor, &[f64])],
) -> Result<String, String> {
    let n = lines.iter().map(|l| l.2.len()).max().unwrap_or(1);
    let t_end = n as f64 * dt;
    let all: Vec<&[f64]> = lines.iter().map(|l| l.2).collect();
    let (lo, hi) = range(&all);
    svg((W, H), |root| {
        let mut chart = frame(
            root,
            &Frame {
                caption: title,
                x: 0.0..t_end,
                y: lo..hi,
                x_desc: "time (s)",
                y_desc,
                y_label_area: 70,
            },
        )?;
        for (label, colour, values) in lines {
            let c = *colour;
            chart
                .draw_series(LineSeries::new(
                    decimate(values, dt, 800),
                    c.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label(*label)
                .legend(legend_line(c.stroke_width(2)));
        }
        legend(&mut chart)
    })
}

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREEN_: RGBColor = RGBColor(44, 160, 44);
const RED_: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(110, 110, 110);

pub fn y_plot(off: &Trace, on: &Trace, dt: f64) -> Result<String, String> {
    let a: Vec<f64> = off.y.iter().map(|v| v[0]).collect();
    let b: Vec<f64> = on.y.iter().map(|v| v[0]).collect();
    time_plot(
        "displacement y, controller off and on (fixed-point model)",
        "y (mm)",
        dt,
        &[("controller off", GREY, &a), ("controller on", BLUE_, &b)],
    )
}

/// u with the law's bound: (1 - phi1) h + phi2 f for (13), h for (14).
pub fn u_plot(on: &Trace, dt: f64, h: f64, f: f64, inner: bool) -> Result<String, String> {
    let u: Vec<f64> = on.u.iter().map(|v| v[0]).collect();
    let bound: Vec<f64> = on
        .phi1
        .iter()
        .zip(&on.phi2)
        .map(|(p1, p2)| if inner { (1.0 - p1) * h + p2 * f } else { h })
        .collect();
    let neg: Vec<f64> = bound.iter().map(|b| -b).collect();
    time_plot(
        "control voltage u and its limits",
        "u (V)",
        dt,
        &[
            ("u", BLUE_, &u),
            ("+limit", RED_, &bound),
            ("-limit", RED_, &neg),
        ],
    )
}

pub fn phi_plot(on: &Trace, dt: f64) -> Result<String, String> {
    time_plot(
        "phi1 and phi2",
        "phi",
        dt,
        &[("phi1", BLUE_, &on.phi1), ("phi2", ORANGE, &on.phi2)],
    )
}

pub fn flags_plot(on: &Trace, dt: f64) -> Result<String, String> {
    let level = |v: &[bool], base: f64| -> Vec<f64> {
        v.iter()
            .map(|b| base + if *b { 1.0 } else { 0.0 })
            .collect()
    };
    let si = level(&on.in_si, 0.0);
    let h = level(&on.h_sat, 1.5);
    let f = level(&on.f_sat, 3.0);
    time_plot(
        "flags: w in SI (0-1), h clamp active (1.5-2.5), f clamp active (3-4)",
        "flag (offset)",
        dt,
        &[
            ("in SI", GREEN_, &si),
            ("h saturated", RED_, &h),
            ("f saturated", ORANGE, &f),
        ],
    )
}

pub fn spectrum_plot(off: &[(f64, f64)], on: &[(f64, f64)]) -> Result<String, String> {
    let f_max = off.last().map(|p| p.0).unwrap_or(1.0);
    let floor: f64 = 1e-7;
    let hi = off.iter().chain(on).fold(floor, |a, p| a.max(p.1)) * 2.0;
    svg((W, H), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "amplitude spectrum of y (last 4 s, Hann window)",
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..f_max, (floor..hi).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc("amplitude (mm)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| e.to_string())?;
        for (label, c, pts) in [("controller off", GREY, off), ("controller on", BLUE_, on)] {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|(f, a)| (*f, a.max(floor))),
                    c.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(legend_line(c.stroke_width(2)));
        }
        legend(&mut chart)
    })
}

/// One bar series: label, colour, x offset, the figure of a row.
type Bars = (&'static str, RGBColor, f64, fn(&Row) -> Option<f64>);

/// The experiment table's attenuation rows as grouped bars: paper, float, fixed.
pub fn experiments_plot(rows: &[&Row]) -> Result<String, String> {
    let n = rows.len().max(1);
    let labels: Vec<String> = rows.iter().map(|r| r.case.clone()).collect();
    let top = rows
        .iter()
        .flat_map(|r| [r.paper_value, r.float, r.fixed])
        .flatten()
        .fold(100.0f64, f64::max);
    let bottom = rows
        .iter()
        .flat_map(|r| [r.paper_value, r.float, r.fixed])
        .flatten()
        .fold(0.0f64, f64::min);
    svg((W, 440), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "the paper's experiments: attenuation (%)",
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(110)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), bottom..top * 1.05)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                    labels[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .x_label_style(
                ("sans-serif", 11)
                    .into_font()
                    .transform(FontTransform::Rotate90),
            )
            .y_desc("attenuation (%)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| e.to_string())?;
        let series: [Bars; 3] = [
            ("paper", GREY, -0.27, |r| r.paper_value),
            ("ours, float", BLUE_, 0.0, |r| r.float),
            ("ours, fixed point", ORANGE, 0.27, |r| r.fixed),
        ];
        for (label, c, dx, get) in series {
            chart
                .draw_series(rows.iter().enumerate().filter_map(|(i, r)| {
                    get(r).map(|v| {
                        let x = i as f64 + dx;
                        Rectangle::new([(x - 0.12, 0.0), (x + 0.12, v)], c.filled())
                    })
                }))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
        legend(&mut chart)
    })
}
