//! A manifest read back as input: its hardware plan checked like a spec (sizes, formats, words) and its design_id recomputed from its content.

use crate::error::Result;
use avc_design::spec::{MAX_CHANNELS, MAX_EXO_STATES, MAX_STATES};
use avc_plan::format::Format;
use avc_plan::{Plan, SignalPlan};

/// The widest coefficient word a bank holds (raw words are 64-bit; the planner stops at 62).
pub const MAX_COEFFICIENT_BITS: u32 = 62;
/// The widest signal word (the model and the RTL compute in 128 bits).
pub const MAX_SIGNAL_BITS: u32 = 64;
/// The largest |integer_length| of any format (the binary point within reach of the word).
pub const MAX_INTEGER_LENGTH: i32 = 128;

fn refuse(field: &str, reason: impl std::fmt::Display) -> crate::FlowError {
    crate::err!("manifest field `bank.hardware_plan.{field}`: {reason}")
}

/// A format with a word length in [2, max] (1 for unsigned) and an integer length within reach.
fn check_format(field: &str, f: &Format, max: u32) -> Result<()> {
    let min = if f.signed { 2 } else { 1 };
    if !(min..=max).contains(&f.word_length) {
        return Err(refuse(
            &format!("{field}.word_length"),
            format!(
                "must be between {min} and {max} bits, got {}",
                f.word_length
            ),
        ));
    }
    if f.integer_length.abs() > MAX_INTEGER_LENGTH {
        return Err(refuse(
            &format!("{field}.integer_length"),
            format!(
                "must be within +/-{MAX_INTEGER_LENGTH}, got {}",
                f.integer_length
            ),
        ));
    }
    Ok(())
}

fn check_len(field: &str, len: usize, want: usize) -> Result<()> {
    if len != want {
        return Err(refuse(field, format!("expected {want} entries, got {len}")));
    }
    Ok(())
}

fn check_matrix<T>(field: &str, m: &[Vec<T>], rows: usize, cols: usize) -> Result<()> {
    check_len(field, m.len(), rows)?;
    for (i, row) in m.iter().enumerate() {
        check_len(&format!("{field}[{i}]"), row.len(), cols)?;
    }
    Ok(())
}

/// The signals of a plan, by field name.
fn signals(p: &Plan) -> Vec<(String, &SignalPlan)> {
    let lists: [(&str, &[SignalPlan]); 11] = [
        ("xhat", &p.xhat),
        ("xphys", &p.xphys),
        ("lx", &p.lx),
        ("psi_xi", &p.psi_xi),
        ("phi_psi_xi", &p.phi_psi_xi),
        ("w", &p.w),
        ("fw", &p.fw),
        ("h_term", &p.h_term),
        ("u", &p.u),
        ("xw", &p.xw),
        ("phi", std::slice::from_ref(&p.phi)),
    ];
    let mut out: Vec<(String, &SignalPlan)> = lists
        .iter()
        .flat_map(|(name, v)| {
            v.iter().enumerate().map(move |(i, s)| {
                let field = if *name == "phi" {
                    "phi".to_string()
                } else {
                    format!("{name}[{i}]")
                };
                (field, s)
            })
        })
        .collect();
    out.push(("one_minus_phi1".into(), &p.one_minus_phi1));
    out.push(("quad".into(), &p.quad));
    out
}

/// The hardware plan a manifest holds, checked as a spec is: sizes within the supported
/// limits, every matrix and vector of its size, every format's word length in range, every
/// coefficient word inside its format, every bound and error finite.
pub fn check_plan(p: &Plan) -> Result<()> {
    for (field, v, max) in [
        ("n", p.n, MAX_STATES),
        ("m", p.m, MAX_CHANNELS),
        ("r", p.r, MAX_EXO_STATES),
    ] {
        if !(1..=max).contains(&v) {
            return Err(refuse(
                field,
                format!("must be between 1 and {max}, got {v}"),
            ));
        }
    }
    let (n, m, r) = (p.n, p.m, p.r);
    let s = n + r;
    check_matrix("ao", &p.ao, s, s)?;
    check_matrix("bo_u", &p.bo_u, s, m)?;
    check_matrix("bo_y", &p.bo_y, s, m)?;
    if !p.map.is_empty() {
        check_matrix("map", &p.map, s, s)?;
    }
    check_matrix("lambda", &p.lambda, m, r)?;
    check_matrix("psi", &p.psi, n, r)?;
    check_matrix("f", &p.f, m, n)?;
    check_matrix("x_i", &p.x_i, n, n)?;
    check_len("f_limit", p.f_limit.len(), m)?;
    check_len("h_limit_raw", p.h_limit_raw.len(), m)?;
    for (field, len, want) in [
        ("xhat", p.xhat.len(), s),
        ("lx", p.lx.len(), m),
        ("psi_xi", p.psi_xi.len(), n),
        ("phi_psi_xi", p.phi_psi_xi.len(), n),
        ("w", p.w.len(), n),
        ("fw", p.fw.len(), m),
        ("h_term", p.h_term.len(), m),
        ("u", p.u.len(), m),
        ("xw", p.xw.len(), n),
    ] {
        check_len(field, len, want)?;
    }
    if !p.xphys.is_empty() {
        check_len("xphys", p.xphys.len(), s)?;
    }
    for (field, c) in p.coefficients() {
        check_format(&format!("{field}.format"), &c.format, MAX_COEFFICIENT_BITS)?;
        if !c.format.contains(c.raw as i128) {
            return Err(refuse(
                &format!("{field}.raw"),
                format!("{} does not fit its format {}", c.raw, c.format),
            ));
        }
        if !c.value.is_finite() {
            return Err(refuse(&format!("{field}.value"), "must be a finite number"));
        }
    }
    for (field, sp) in signals(p) {
        check_format(&format!("{field}.format"), &sp.format, MAX_SIGNAL_BITS)?;
        if !(sp.bound.is_finite() && sp.bound >= 0.0 && sp.error.is_finite() && sp.error >= 0.0) {
            return Err(refuse(
                &field,
                "its bound and error must be finite numbers >= 0",
            ));
        }
    }
    check_format("y", &p.y, MAX_SIGNAL_BITS)?;
    check_format("u_applied", &p.u_applied, MAX_SIGNAL_BITS)?;
    if !(p.adc_min < p.adc_max && p.dac_min < p.dac_max) {
        crate::bail!(
            "manifest field `bank.hardware_plan.adc_min`/`dac_min`: the converter ranges are empty"
        );
    }
    Ok(())
}
