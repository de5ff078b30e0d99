//! The plan as text: every signal's format and proven range, the coefficients, the error bound.

use crate::{Coef, Outcome, Plan, PlanKind};
use std::fmt::Write;

fn coef_rows(out: &mut String, name: &str, m: &[Vec<Coef>]) {
    for (i, row) in m.iter().enumerate() {
        for (j, c) in row.iter().enumerate() {
            let _ = writeln!(
                out,
                "  {:<14} {:<12} {:>15.8e} -> {:>15.8e}  raw {}",
                format!("{name}[{i}][{j}]"),
                c.format.to_string(),
                c.value,
                c.quantised(),
                c.raw
            );
        }
    }
}

/// Total bits of state (registers that live across samples) and of coefficient storage.
pub fn storage_bits(p: &Plan) -> (u64, u64) {
    let state: u64 = p
        .xhat
        .iter()
        .map(|s| s.format.word_length as u64)
        .sum::<u64>()
        + 2 * p.phi.format.word_length as u64;
    let coefs: u64 = [
        &p.ao, &p.bo_u, &p.bo_y, &p.map, &p.lambda, &p.psi, &p.f, &p.x_i,
    ]
    .iter()
    .flat_map(|m| m.iter().flatten())
    .chain(std::iter::once(&p.rho))
    .chain(p.f_limit.iter())
    .map(|c| c.format.word_length as u64)
    .sum();
    (state, coefs)
}

pub fn text(p: &Plan) -> String {
    let mut out = String::new();
    let kind = match p.kind {
        PlanKind::Analysed => "analysed",
        PlanKind::Uniform => "uniform baseline",
        PlanKind::OneWord => "one-word baseline",
    };
    let _ = writeln!(
        out,
        "fixed-point plan {} ({kind}); LabVIEW notation <+/-WL,IWL>, value = raw * 2^(IWL-WL)",
        p.name
    );
    let _ = writeln!(
        out,
        "  y (ADC code) {}   u_applied (DAC code - offset {}) {}",
        p.y, p.dac_offset_code, p.u_applied
    );
    realization_text(&mut out, p);
    let _ = writeln!(
        out,
        "\nsignals (bound = proven |value|, error = proven |fixed - exact|):"
    );
    for (name, s) in p.signals() {
        let _ = writeln!(
            out,
            "  {:<14} {:<12} bound {:>11.4e}  error {:>10.3e}",
            name,
            s.format.to_string(),
            s.bound,
            s.error
        );
    }
    let _ = writeln!(out, "\ncoefficients (ideal -> quantised):");
    coef_rows(&mut out, "ao", &p.ao);
    coef_rows(&mut out, "bo_u", &p.bo_u);
    coef_rows(&mut out, "bo_y", &p.bo_y);
    coef_rows(&mut out, "map", &p.map);
    coef_rows(&mut out, "lambda", &p.lambda);
    coef_rows(&mut out, "psi", &p.psi);
    coef_rows(&mut out, "f", &p.f);
    coef_rows(&mut out, "x_i", &p.x_i);
    coef_rows(&mut out, "rho", std::slice::from_ref(&vec![p.rho.clone()]));
    coef_rows(&mut out, "f_limit", std::slice::from_ref(&p.f_limit));
    let _ = writeln!(
        out,
        "  h_limit raw {:?}, alpha raw {}, T0 = {} samples",
        p.h_limit_raw, p.alpha_raw, p.t0_samples
    );
    let c = &p.coefficient_report;
    let _ = writeln!(
        out,
        "\ncoefficient quantisation ({}-bit words):",
        c.coefficient_bits
    );
    let _ = writeln!(
        out,
        "  observer spectral radius {:.6} ideal, {:.6} quantised; largest eigenvalue shift {:.3e}",
        c.observer_radius_ideal, c.observer_radius_quantised, c.observer_eig_shift
    );
    let _ = writeln!(
        out,
        "  closed loop (plant + observer + linear law) radius phi1=1: {:.6} ideal, {:.6} quantised; phi1=0: {:.6} ideal, {:.6} quantised",
        c.closed_loop_radius_ideal[0], c.closed_loop_radius_quantised[0], c.closed_loop_radius_ideal[1], c.closed_loop_radius_quantised[1]
    );
    let (state, coefs) = storage_bits(p);
    let _ = writeln!(
        out,
        "  storage: {state} bits of state, {coefs} bits of coefficients"
    );
    let _ = writeln!(
        out,
        "\nproven output error |u_fixed - u_exact| <= {:.4} DAC LSB (budget {}), before the DAC's own rounding, given the same phi decisions",
        p.output_error_bound, p.output_error_budget
    );
    for n in &p.notes {
        let _ = writeln!(out, "  note: {n}");
    }
    out
}

/// The observer's coordinates, every candidate's cost and why the chosen one.
fn realization_text(out: &mut String, p: &Plan) {
    let _ = writeln!(
        out,
        "\nobserver realization: {} coordinates{}",
        p.coordinates.name(),
        if p.map.is_empty() {
            " (the law reads the state words)"
        } else {
            " (the law reads xphys = map * xhat)"
        }
    );
    let Some(choice) = &p.realization else {
        return;
    };
    let _ = writeln!(
        out,
        "  {:<13} {:>9} {:>9} {:>7} {:>11} {:>12} {:>12}",
        "candidate", "coef bits", "products", "slices", "state bits", "stored bits", "error (LSB)"
    );
    for c in &choice.candidates {
        match &c.outcome {
            Outcome::Planned(k) => {
                let _ = writeln!(
                    out,
                    "  {:<13} {:>9} {:>9} {:>7} {:>11} {:>12} {:>12.4}",
                    c.coordinates.name(),
                    k.coefficient_bits,
                    k.products,
                    k.slices,
                    k.state_bits,
                    k.stored_bits,
                    k.output_error_bound
                );
            }
            Outcome::Refused(why) => {
                let _ = writeln!(out, "  {:<13} refused: {why}", c.coordinates.name());
            }
        }
    }
    let _ = writeln!(out, "  chosen: {}", choice.reason);
}

/// The analysed plan next to the uniform baseline: formats per signal, storage, stability, bound.
pub fn comparison(analysed: &Plan, uniform: &Plan) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "\nanalysed plan against the uniform baseline (every signal <+/-32,16>, every coefficient <+/-32,8>):");
    let _ = writeln!(
        out,
        "  {:<14} {:<12} {:<12}",
        "signal", "analysed", "uniform"
    );
    for ((name, a), (_, u)) in analysed.signals().iter().zip(uniform.signals()) {
        let _ = writeln!(
            out,
            "  {:<14} {:<12} {:<12}",
            name,
            a.format.to_string(),
            u.format.to_string()
        );
    }
    let (sa, ca) = storage_bits(analysed);
    let (su, cu) = storage_bits(uniform);
    let _ = writeln!(out, "  state bits           {sa:<12} {su:<12}");
    let _ = writeln!(out, "  coefficient bits     {ca:<12} {cu:<12}");
    let ra = analysed.coefficient_report.observer_radius_quantised;
    let ru = uniform.coefficient_report.observer_radius_quantised;
    let _ = writeln!(
        out,
        "  observer radius      {ra:<12.6} {ru:<12.6}{}",
        if ru >= 1.0 {
            "  (uniform: UNSTABLE)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        out,
        "  proven |u error| LSB {:<12.4} {:<12}",
        analysed.output_error_bound,
        if uniform.output_error_bound.is_finite() {
            format!("{:.4}", uniform.output_error_bound)
        } else {
            "none".into()
        }
    );
    out
}

/// The family's plan as text: its members, who sets each bound, and what it costs against the
/// reset member alone.
pub fn family_text(fp: &crate::FamilyPlan) -> String {
    let mut out = String::new();
    let hw = fp.hardware();
    let labels: Vec<&str> = fp.members.iter().map(|m| m.label.as_str()).collect();
    let _ = writeln!(
        out,
        "family of {} designs, one hardware (reset member {}): {}",
        fp.members.len(),
        labels[0],
        labels.join(", ")
    );
    let _ = writeln!(
        out,
        "every member shares the observer's state coordinates (plant state and disturbance state),\nso a switch needs no state map: the host loads the new coefficients and commits them."
    );
    let (s1, c1) = storage_bits(&fp.single);
    let (s2, c2) = storage_bits(hw);
    let dp = |p: &Plan| -> u64 {
        p.signals()
            .iter()
            .map(|(_, s)| s.format.word_length as u64)
            .sum()
    };
    let _ = writeln!(
        out,
        "cost against the reset member alone: state {s1} -> {s2} bits, coefficients {c1} -> {c2} bits ({} -> {} per word), signal words {} -> {} bits; output error bound {:.4} -> {:.4} LSB (worst member {:.4})",
        fp.single.coefficient_report.coefficient_bits,
        hw.coefficient_report.coefficient_bits,
        dp(&fp.single),
        dp(hw),
        fp.single.output_error_bound,
        hw.output_error_bound,
        fp.members
            .iter()
            .map(|m| m.plan.output_error_bound)
            .fold(0.0, f64::max)
    );
    let _ = writeln!(out, "\nsignal formats and the member that sets each bound:");
    for ((name, s), (_, by)) in hw.signals().iter().zip(&fp.bound_by) {
        let single = fp
            .single
            .signals()
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s.format.to_string())
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "  {:<16} {:<14} (alone {:<14}) bound set by {by}",
            name,
            s.format.to_string(),
            single
        );
    }
    for n in &fp.notes {
        let _ = writeln!(out, "  note: {n}");
    }
    out
}
