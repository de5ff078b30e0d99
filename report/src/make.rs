//! The report made: measured ([`crate::measure`]), rendered ([`crate::files`]) and written all or none; its headline, and a headline read back.

use crate::data::Report;
use crate::document::seeds_text;
use crate::error::Result;
use crate::measure::{measure, sha256_hex, Progress, ReportOptions};
use avc_flow::Context;
use std::path::{Path, PathBuf};

/// What [`report`] wrote: the report, its folder, and which tool results came from the cache.
pub struct Written {
    pub report: Report,
    pub dir: PathBuf,
    pub from_cache: Vec<&'static str>,
}

/// Measures `spec` (loaded from `o.spec`, with `o.multipliers` applied) and writes
/// `o.out/<name>/report/`: report.md, report.html, report.json and the plots.
pub fn report(o: &ReportOptions, spec: avc_design::Spec, p: &dyn Progress) -> Result<Written> {
    let dir = o.out.join(&spec.name).join("report");
    let m = measure(o, spec, p)?;
    let files = crate::files::render(&m.data)?;
    avc_safe_io::write_files_atomic(&dir, &files)
        .with_context(|| format!("cannot write the report to {}", dir.display()))?;
    Ok(Written {
        report: m.data.report,
        dir,
        from_cache: m.from_cache,
    })
}

/// The headline of a report: one line each for resources, timing and accuracy.
pub fn headline(r: &Report) -> Vec<String> {
    let x = &r.resources.xc5v;
    let mut v = vec![format!(
        "xc5v (Yosys): {} LUT ({} LUT6), {} FF, {} DSP48E, {} carry, {} block RAM (the LX50 has 48 RAMB36) = {:.2} % / {:.2} % / {:.1} % of the LX50's LUT / FF / DSP48E; generator: {} register bits, about {} DSP slices",
        x.lut, x.lut6, x.ff, x.dsp, x.carry, x.bram, r.resources.xc5v_share_pct[0], r.resources.xc5v_share_pct[1],
        r.resources.xc5v_share_pct[2], r.generator.register_bits, r.generator.dsp_slices_estimate
    )];
    if let Some(e) = &r.resources.ecp5 {
        v.push(format!(
            "ECP5 {} (nextpnr): Fmax {} vs {} MHz ({}), {} LUT4, {} FF, {} MULT18X18D",
            e.device,
            e.fmax_mhz
                .map(|f| format!("{f:.1} MHz ({})", seeds_text(e)))
                .unwrap_or("n/a".into()),
            avc_flow::numbers::num(e.target_mhz),
            if e.timing_met { "met" } else { "NOT met" },
            e.lut4,
            e.ff,
            e.mult18
        ));
    }
    let t = &r.timing;
    v.push(format!(
        "timing: {} clocks per sample, strobes >= {} clocks apart, latency {} clock = {:.3} us, headroom {} of {} clocks",
        t.clocks_per_sample, t.min_strobe_period_clocks, t.latency_clocks, t.latency_us, t.headroom_clocks, t.sample_period_clocks
    ));
    let a = &r.accuracy;
    v.push(format!(
        "accuracy: |u_fixed - u_exact| observed {:.4} LSB <= proven {:.4} LSB; attenuation float {:.1} %, fixed {:.1} %{}",
        a.observed_error_lsb,
        a.output_error_bound_lsb,
        a.attenuation_float_pct,
        a.attenuation_fixed_pct,
        a.attenuation_rtl_pct.map(|x| format!(", RTL {x:.1} %")).unwrap_or_default()
    ));
    v
}

/// The measured headline of the report in `dir` (`dir/report/report.json`), if it was made
/// from this Verilog (for `run`'s closing lines).
pub fn existing_headline(dir: &Path, verilog: &str) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("report").join("report.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    if v["verilog_sha256"].as_str()? != sha256_hex(verilog) {
        return None;
    }
    let x = &v["resources"]["xc5v"];
    let mut out = vec![format!(
        "xc5v: {} LUT, {} FF, {} DSP48E",
        x["lut"], x["ff"], x["dsp"]
    )];
    if let Some(fm) = v["timing"]["ecp5_fmax_mhz"].as_f64() {
        let target = v["timing"]["clock_mhz"].as_f64().unwrap_or(f64::NAN);
        out.push(format!(
            "ECP5 Fmax {fm:.1} MHz ({} MHz target)",
            avc_flow::numbers::num(target)
        ));
    }
    Some(out)
}
