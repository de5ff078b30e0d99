//! The command outputs as text: the design (matrices, eigenvalues, residuals, warnings, the LQR baseline) and the sweep's table.

use avc_design::linalg::Mat;
use avc_design::lqr_design::LqrDesign;
use avc_design::spec::num_text;
use avc_design::Design;
use avc_experiments::sweep::{self, SweepResult};
use avc_flow::numbers::fixed;
use nalgebra::Complex;
use std::fmt::Write;

/// A matrix, its name and size first, one row a line.
pub fn matrix(name: &str, m: &Mat) -> String {
    let mut s = format!("{name} ({}x{}):\n", m.nrows(), m.ncols());
    for i in 0..m.nrows() {
        s.push_str("   ");
        for j in 0..m.ncols() {
            let _ = write!(s, " {:>13}", avc_flow::numbers::sci(m[(i, j)], 6));
        }
        s.push('\n');
    }
    s
}

/// Eigenvalues, one a line.
pub fn eigenvalues(name: &str, e: &[Complex<f64>]) -> String {
    let list: Vec<String> = e
        .iter()
        .map(|z| {
            use avc_flow::numbers::{fixed, signed};
            if z.im == 0.0 {
                fixed(z.re, 6)
            } else {
                format!("{}{}i", fixed(z.re, 6), signed(z.im, 6))
            }
        })
        .collect();
    format!("  {name}: {}\n", list.join(", "))
}

/// What `design` prints: the matrices, the closed-loop eigenvalues, the LQR baseline (or why
/// it is not available), the residuals and the warnings; `ms` is the time the design took.
pub fn design(d: &Design, lqr: &Result<LqrDesign, String>, ms: f64) -> String {
    let mut out = format!(
        "design {} (n = {}, m = {}, r = {}), in {} ms\n\n",
        d.name,
        d.n(),
        d.m(),
        d.r(),
        fixed(ms, 1)
    );
    out.push_str(&format!("{}\n\n", d.observer_summary()));
    for (name, m) in d.matrices() {
        out.push_str(&matrix(name, m));
    }
    out.push_str("\nclosed-loop eigenvalues:\n");
    for (name, e) in d.closed_loop_eigenvalues() {
        out.push_str(&eigenvalues(name, &e));
    }
    out.push_str(&lqr_baseline(lqr));
    out.push_str("\nresiduals (normwise backward error):\n");
    for r in &d.residuals {
        out.push_str(&format!(
            "  {:>10}  {}\n",
            avc_flow::numbers::sci(r.relative, 3),
            r.equation
        ));
    }
    if d.warnings.is_empty() {
        out.push_str("\nno warnings\n");
    } else {
        out.push_str("\nWARNINGS:\n");
        for w in &d.warnings {
            out.push_str(&format!("  - {w}\n"));
        }
    }
    out
}

/// The LQR's lines of `design`'s text.
pub fn lqr_baseline(lqr: &Result<LqrDesign, String>) -> String {
    let d = match lqr {
        Ok(d) => d,
        Err(e) => {
            return format!("\nLQR baseline (plant only, default weights): not available: {e}\n")
        }
    };
    let w = d.weights;
    let mut s = format!(
        "\nLQR baseline (plant only, no exosystem; discrete Riccati and Kalman predictor on the ZOH-sampled plant), weights {}: q = {}, r = {}, w = {}, v = {}; |u| <= {:?} V\n",
        if d.from_spec { "from [design.lqr]" } else { "by default" },
        num_text(w.q),
        num_text(w.r),
        num_text(w.w),
        num_text(w.v),
        d.limit
    );
    s.push_str(&matrix("K", &d.k));
    s.push_str(&matrix("Lp", &d.lp));
    for (name, e) in d.closed_loop_eigenvalues() {
        s.push_str(&eigenvalues(name, &e));
    }
    if let Some(m) = &d.margins {
        let gm = match (m.gain_margin_db, m.gain_margin_hz) {
            (Some(g), Some(f)) => format!("gain margin {g:.1} dB at {} Hz", num_text(f)),
            _ => "gain margin: the phase never reaches -180 deg (unbounded)".into(),
        };
        let pm = match (m.phase_margin_deg, m.phase_margin_hz) {
            (Some(p), Some(f)) => format!("phase margin {p:.1} deg at {} Hz", num_text(f)),
            _ => "phase margin: |L| never crosses 1 (unbounded)".into(),
        };
        s.push_str(&format!("  linear loop (no saturation): {gm}, {pm}\n"));
    }
    s
}

/// What `simulate --sweep` prints: the table of points, the bands.
pub fn sweep(r: &SweepResult) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "simulate {} --sweep {}:{}:{}: the {} Hz design against a disturbance of {} V at each frequency, {} s per point (attenuation over the last {} s)",
        r.spec,
        num_text(r.range.from_hz),
        num_text(r.range.to_hz),
        num_text(r.range.step_hz),
        num_text(r.design_hz),
        num_text(r.amplitude_v),
        num_text(r.seconds),
        num_text(r.window_s)
    );
    let _ = writeln!(out, "  LQR: {}", r.lqr);
    let fixed = r.points.iter().any(|p| p.fixed_pct.is_some());
    let rtl = r.points.iter().any(|p| p.rtl_pct.is_some());
    let mut head = format!(
        "  {:>9} {:>10} {:>12} {:>8}",
        "frequency", "deviation", "A_off (mm)", "float %"
    );
    if fixed {
        head.push_str(&format!(" {:>8}", "fixed %"));
    }
    if rtl {
        head.push_str(&format!(" {:>7}", "RTL %"));
    }
    head.push_str(&format!(" {:>7}", "LQR %"));
    out.push('\n');
    let _ = writeln!(out, "{head}");
    let opt = |v: Option<f64>, w: usize| v.map_or(format!("{:>w$}", "-"), |x| format!("{x:>w$.1}"));
    for p in &r.points {
        let mut line = format!(
            "  {:>9} {:>9.1}% {:>12.5} {:>8.1}",
            format!("{} Hz", num_text(p.frequency_hz)),
            p.deviation_pct,
            p.amplitude_off_mm,
            p.float_pct
        );
        if fixed {
            line.push_str(&format!(" {}", opt(p.fixed_pct, 8)));
        }
        if rtl {
            line.push_str(&format!(" {}", opt(p.rtl_pct, 7)));
        }
        line.push_str(&format!(" {:>7.1}", p.lqr_pct));
        let _ = writeln!(out, "{line}");
    }
    out.push('\n');
    for b in &r.bands {
        let _ = writeln!(out, "  {}", sweep::band_text(b, r.design_hz));
    }
    if rtl {
        let _ = writeln!(out, "  the RTL's y and u traces equal the fixed-point model's at every sample of every point");
    }
    out
}
