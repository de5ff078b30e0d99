//! Rendering a measured report: its plots drawn from the curves, its text as Markdown and HTML, its figures as JSON; no measuring.

use crate::data::{Report, ReportData};
use crate::document::document;
use crate::error::Result;
use crate::render::{html, markdown};
use avc_experiments::spectra::spectrum;
use avc_experiments::workpiece_rows::Row;
use std::collections::BTreeMap;

/// The report's files from what was measured: report.md, report.html, report.json, then every
/// plot in the report's order.
pub fn render(data: &ReportData) -> Result<Vec<(String, Vec<u8>)>> {
    let svgs = draw(data).map_err(|e| avc_flow::err!("cannot draw a plot: {e}"))?;
    let r = &data.report;
    let (md, html) = pages(r, data.samples, &svgs);
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("report.md".into(), md.into_bytes()),
        ("report.html".into(), html.into_bytes()),
        ("report.json".into(), json(r)?.into_bytes()),
    ];
    for p in &r.plots {
        let svg = svgs.get(&p.file).cloned().unwrap_or_default();
        files.push((p.file.clone(), svg.into_bytes()));
    }
    Ok(files)
}

/// report.md and report.html of `r` (`svgs`: each plot's SVG by file name, inlined in the HTML).
pub fn pages(r: &Report, samples: usize, svgs: &BTreeMap<String, String>) -> (String, String) {
    let blocks = document(r, samples, svgs);
    (
        markdown(&blocks),
        html(&format!("avc-hdl report: {}", r.spec), &blocks),
    )
}

/// report.json: every figure, no run times.
pub fn json(r: &Report) -> Result<String> {
    Ok(serde_json::to_string_pretty(r)? + "\n")
}

/// Every plot's SVG by file name.
fn draw(data: &ReportData) -> std::result::Result<BTreeMap<String, String>, String> {
    let (r, c) = (&data.report, &data.curves);
    let rate = c.sample_rate_hz;
    let dt = 1.0 / rate;
    let n = data.samples;
    let y_off: Vec<f64> = c.off.y.iter().map(|v| v[0]).collect();
    let y_on: Vec<f64> = c.fixed.y.iter().map(|v| v[0]).collect();
    let n_fft = ((4.0 * rate) as usize).min(n);
    let sp_off = spectrum(&y_off, rate, n_fft, 60.0_f64.min(rate / 2.0), 0.25);
    let sp_on = spectrum(&y_on, rate, n_fft, 60.0_f64.min(rate / 2.0), 0.25);
    let bars: Vec<&Row> = r
        .experiments
        .iter()
        .filter(|x| x.metric == "attenuation %" && x.paper_value.is_some())
        .collect();
    let mut svgs = BTreeMap::new();
    let fx = &c.fixed;
    let main = [
        ("y.svg", crate::plots::y_plot(&c.off, fx, dt)?),
        (
            "u.svg",
            crate::plots::u_plot(fx, dt, c.h_limit, c.f_limit, c.inner)?,
        ),
        ("phi.svg", crate::plots::phi_plot(fx, dt)?),
        ("flags.svg", crate::plots::flags_plot(fx, dt)?),
        (
            "spectrum.svg",
            crate::plots::spectrum_plot(&sp_off, &sp_on)?,
        ),
        ("experiments.svg", crate::plots::experiments_plot(&bars)?),
    ];
    for (file, svg) in main {
        svgs.insert(file.to_string(), svg);
    }
    svgs.extend(crate::robustness::plots(&r.robustness, &c.spectra)?);
    Ok(svgs)
}
