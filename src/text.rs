//! Human-readable text for the command outputs: matrices and eigenvalues.

use avc_design::linalg::Mat;
use nalgebra::Complex;
use std::fmt::Write;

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
