//! Independent audit of a plan's constants against the spec and design, and the fixed loop against the float loop.
//!
//! The model and the RTL both read the same [`Plan`], so a mistake made once in the plan (a
//! doubled `alpha`, a wrong LSB in the I/O folding) gives zero lock-step mismatches. This module
//! recomputes every constant the hardware uses from the [`Spec`] and the [`Design`] with its own
//! code: it reads from the plan only the raw words and which format each word was given, never
//! the plan's ideal values, and calls nothing of `avc_plan::format` or `avc_plan::analysis`, nor
//! the `IoSpec` LSB helpers or the design's `zoh`/`expm` (the plan uses those).
//!
//! # How each constant is recomputed
//!
//! * LSBs from the raw I/O fields: `dac_lsb = dac_full_scale_v / 2^(dac_bits-1)` V per code,
//!   `adc_lsb = adc_full_scale_v / 2^(adc_bits-1) / sensor_v_per_mm` mm per code.
//! * `ao`, `bo_u`, `bo_y`: the observer is rebuilt in continuous time from the plant, `Lambda`,
//!   an `Omega` built here from `disturbance.frequencies_hz` and the gain `L`:
//!   `Aobs = [[A, -B Lambda], [0, Omega]] + L [C, 0]`, inputs `[[B], [0]]` (u) and `-L` (y), and
//!   discretised over `law.sample_period` by this module's own zero-order hold (Taylor series
//!   with scaling and squaring on the augmented matrix). Then `bo_u = Bo_u * dac_lsb`,
//!   `bo_y = Bo_y * adc_lsb`.
//! * With `design.observer = "discrete"` the audit solves the DARE itself, by another method
//!   than the design's (the Riccati difference iteration, then Newton–Kleinman, on this
//!   module's double-double zero-order hold of the augmented plant, then refined in
//!   double-double; `audit_discrete`), so `ao = Ad - K Cbar`, `bo_u = Bd`, `bo_y = K` are
//!   checked against a solve that shares no code with the design's; each entry is allowed four
//!   times the distance of the audit's own f64 solve from its refined one (what double
//!   precision reaches on that equation) on top of the zero-order hold's allowance.
//! * In another realization (the plan's `map` non-empty) the basis is the hardware's own
//!   quantised map `T`: `ao` must be `T^-1 Ao T` and `bo_u`, `bo_y` must be `T^-1 Bo`, each
//!   entry allowed the first-order effect of the map's own rounding (see `realized_observer`).
//! * `lambda = Lambda / dac_lsb`, `psi = Psi`, `f = F / dac_lsb`, `x_i = X_I` (the design's).
//! * `rho = exp(-gamma Ts)`, `f_limit[c] = law.f_limit[c] / dac_lsb`,
//!   `h_limit[c] = law.h_limit[c] / dac_lsb` in lx's format (inner, (13)) or u's (outer, (14)).
//! * `alpha = law.alpha` in phi's format; `phi_one = 1` in phi's format (`Plan::phi_one`).
//! * `t0_samples = law.t0 / law.sample_period` (integer, LSB 1).
//! * `dac_offset_code = dac_offset_v / dac_lsb` (integer); `dac_min/max`, `adc_min/max` the
//!   two's complement ends of `dac_bits`/`adc_bits`, exact.
//! * The I/O formats: `y` must be an integer format holding the ADC range, `u_applied` an
//!   integer format holding `ceil((h_limit + f_limit) / dac_lsb) + 1` codes.
//! * The float LSBs the I/O wrapper uses (`IoSpec::adc_lsb_mm`, `IoSpec::dac_lsb_v`) against the
//!   ones above.
//!
//! # The pass rule
//!
//! A word passes when it fits its format and `|raw * 2^-frac - value| <= LSB/2 + float`, where
//! `float` bounds the floating-point error of the recomputed value itself:
//! * a value from one or two correctly rounded operations (a quotient, a product, `exp`):
//!   `4 eps |value|` (eps = 2^-52);
//! * a zero-order-hold entry: this module computes it in double-double (about 106 bits), so its
//!   own error is negligible; the plan's word was rounded from the design's f64 exponential, whose
//!   error is allowed as `16 N eps max_j |E_ij|` (N the augmented size, E the augmented
//!   exponential, i the entry's row) times the entry's folding scale, plus `4 eps |value|`.
//!   The report gives the tolerance in LSB: it stays within a few hundredths above the half LSB.

use crate::dd::{Dd, DdMat};
use crate::FixedController;
use avc_design::controller::FloatController;
use avc_design::design::Observer;
use avc_design::linalg::Mat;
use avc_design::spec::LawForm;
use avc_design::workpiece;
use avc_design::{Design, Spec};
use avc_plan::{Coef, Plan};
use thiserror::Error;

mod discrete;
mod entries;
use entries::*;
pub use entries::{AuditEntry, AuditReport};

const EPS: f64 = f64::EPSILON;

/// Why an audit or an end-to-end run could not be carried out (a failed check is not an error).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AuditError {
    #[error("the plan's {what} is {got}, the design's is {want}")]
    Shape {
        what: String,
        got: String,
        want: String,
    },
    #[error("the recomputed {name} is not finite ({value})")]
    NonFinite { name: String, value: f64 },
    #[error("closed-loop run failed: {0}")]
    Simulation(String),
    #[error("the audit's own discrete observer could not be computed: {0}")]
    Discrete(String),
    #[error("the plan's {0} basis cannot be recomputed from the design's observer (a repeated eigenvalue, or a peak gain that does not settle)")]
    Basis(String),
}

/// exp(M) in double-double: a Taylor series on M / 2^s (|M / 2^s|_inf <= 1/2), then s squarings.
fn expm(m: &DdMat) -> DdMat {
    let n = m.rows;
    let norm = (0..n)
        .map(|i| (0..n).map(|j| m.at(i, j).hi.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut s = 0i32;
    while norm / (s as f64).exp2() > 0.5 && s < 200 {
        s += 1;
    }
    let mut a = m.clone();
    for x in &mut a.v {
        *x = x.scale((-(s as f64)).exp2());
    }
    let mut sum = DdMat::identity(n);
    let mut term = DdMat::identity(n);
    // 2^-k / k! < 2^-110 for k >= 28: the truncation is below double-double precision.
    for k in 1..=32 {
        term = term.mul(&a);
        for x in &mut term.v {
            *x = x.div_f64(k as f64);
        }
        for (s, t) in sum.v.iter_mut().zip(&term.v) {
            *s = s.add(*t);
        }
    }
    for _ in 0..s {
        sum = sum.mul(&sum);
    }
    sum
}

/// Float allowance of an f64 zero-order hold (the plan's value is one): an entry of row i of
/// exp(M) is, in every algorithm, sums of N-term inner products whose terms are at most the row's
/// largest entry, so its f64 error is taken as `16 N eps max_j |exp(M)_ij|`.
fn zoh_row_allowance(e: &DdMat, i: usize) -> f64 {
    let n = e.rows;
    let row_max = (0..n).map(|j| e.at(i, j).hi.abs()).fold(0.0, f64::max);
    16.0 * n as f64 * EPS * row_max
}

/// Omega from the spec: [[0, -w], [w, 0]] per frequency (w in rad per time unit), then the bias's 0.
fn omega(spec: &Spec) -> Mat {
    let freqs = &spec.disturbance.frequencies_hz;
    let r = 2 * freqs.len() + usize::from(spec.disturbance.bias);
    let mut o = Mat::zeros(r, r);
    for (k, f) in freqs.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f * spec.plant.time_unit_s;
        o[(2 * k, 2 * k + 1)] = -w;
        o[(2 * k + 1, 2 * k)] = w;
    }
    o
}

/// The discretised observer rebuilt in double-double from the plant, Lambda, Omega and the
/// continuous gain L (the paper's observer), or, for the discrete observer, from the audit's own
/// zero-order hold of the augmented plant and its own DARE solve ([`discrete`]):
/// (Ao, Bo_u, Bo_y, their float allowances per row).
fn observer(spec: &Spec, d: &Design) -> Result<(Mat, Mat, Mat, ObserverFloat), AuditError> {
    match &d.observer {
        Observer::Continuous { L, .. } => {
            let (ao, bo_u, bo_y, rows) = zoh_observer(spec, d, Some(L));
            let float = ObserverFloat {
                ao: rows.clone(),
                bo_u: rows.clone(),
                bo_y: rows,
            };
            Ok((ao, bo_u, bo_y, float))
        }
        Observer::Discrete(_) => {
            let e = observer_exponential(spec, d, None);
            let nx = d.Ao.nrows();
            let allowance: Vec<f64> = (0..nx).map(|i| zoh_row_allowance(&e, i)).collect();
            let p = &d.plant;
            let (n, m) = (p.A.nrows(), p.B.ncols());
            let cbar = Mat::from_fn(m, nx, |c, j| if j < n { p.C[(c, j)] } else { 0.0 });
            discrete::observer(spec, &e, &allowance, (&cbar, n))
        }
    }
}

/// The zero-order hold of the observer in continuous time (gain `l`): (Ao, Bo_u, Bo_y, float
/// allowance per row).
fn zoh_observer(spec: &Spec, d: &Design, l: Option<&Mat>) -> (Mat, Mat, Mat, Vec<f64>) {
    let e = observer_exponential(spec, d, l);
    let nx = d.Ao.nrows();
    let m = d.plant.B.ncols();
    let ao = Mat::from_fn(nx, nx, |i, j| e.to_f64(i, j));
    let bo_u = Mat::from_fn(nx, m, |i, c| e.to_f64(i, nx + c));
    let bo_y = Mat::from_fn(nx, m, |i, c| e.to_f64(i, nx + m + c));
    let allowance = (0..nx).map(|i| zoh_row_allowance(&e, i)).collect();
    (ao, bo_u, bo_y, allowance)
}

/// exp(M ts) in double-double, M = [[Aobs, Bu, -L], [0, 0, 0]], Aobs = [[A, -B Lambda],
/// [0, Omega]] + L [C, 0]; with `l` None the augmented plant alone (its top rows are Ad, Bd).
pub(crate) fn observer_exponential(spec: &Spec, d: &Design, l: Option<&Mat>) -> DdMat {
    let p = &d.plant;
    let (n, m) = (p.A.nrows(), p.B.ncols());
    let om = omega(spec);
    let r = om.nrows();
    let nx = n + r;
    let ts = spec.law.sample_period;
    let size = nx + 2 * m;
    let gain = |i: usize, c: usize| l.map_or(0.0, |l| l[(i, c)]);
    let mut big = DdMat::zeros(size, size);
    for i in 0..nx {
        for j in 0..nx {
            let mut x = Dd::ZERO;
            if i < n && j < n {
                x = x.add(Dd::of(p.A[(i, j)]));
            }
            if i < n && j >= n {
                for c in 0..m {
                    x = x.add(Dd::two_prod(p.B[(i, c)], d.Lambda[(c, j - n)]).neg());
                }
            }
            if i >= n && j >= n {
                x = x.add(Dd::of(om[(i - n, j - n)]));
            }
            if j < n {
                for c in 0..m {
                    x = x.add(Dd::two_prod(gain(i, c), p.C[(c, j)]));
                }
            }
            big.set(i, j, x.mul(Dd::of(ts)));
        }
        for c in 0..m {
            let bu = if i < n { p.B[(i, c)] } else { 0.0 };
            big.set(i, nx + c, Dd::two_prod(bu, ts));
            big.set(i, nx + m + c, Dd::two_prod(-gain(i, c), ts));
        }
    }
    expm(&big)
}

/// The float allowance of each recomputed observer entry, per row of Ao, Bo_u and Bo_y (before
/// the I/O scaling).
pub(crate) struct ObserverFloat {
    pub ao: Vec<f64>,
    pub bo_u: Vec<f64>,
    pub bo_y: Vec<f64>,
}

fn shape(what: &str, c: &[Vec<Coef>], rows: usize, cols: usize) -> Result<(), AuditError> {
    if c.len() != rows || c.iter().any(|row| row.len() != cols) {
        return Err(AuditError::Shape {
            what: format!("{what} shape"),
            got: format!("{}x{}", c.len(), c.first().map_or(0, |row| row.len())),
            want: format!("{rows}x{cols}"),
        });
    }
    Ok(())
}

/// Audits every entry of a coefficient matrix against `value(i, j)` with float allowance `float(v)`.
fn matrix_entries(
    out: &mut Vec<AuditEntry>,
    name: &str,
    c: &[Vec<Coef>],
    value: &dyn Fn(usize, usize) -> f64,
    float: &dyn Fn(usize, usize, f64) -> f64,
) -> Result<(), AuditError> {
    for (i, row) in c.iter().enumerate() {
        for (j, k) in row.iter().enumerate() {
            let v = value(i, j);
            let label = format!("{name}[{i}][{j}]");
            if !v.is_finite() {
                return Err(AuditError::NonFinite {
                    name: label,
                    value: v,
                });
            }
            out.push(coef(label, v, k, float(i, j, v)));
        }
    }
    Ok(())
}

/// The observer in another realization: this module recomputes the plan's ideal basis `T`
/// from its own `Ao` ([`crate::basis`]), so the map's words are checked against `T`, `ao`
/// against `T^-1 Ao T` on its modal blocks (and zero off them) and `bo_u`, `bo_y` against
/// `T^-1 Bo`, each to half an LSB plus the float error of the recomputation: the zero-order
/// hold's, carried through the basis, the basis's own (eigenvector accuracy to first order, and
/// the relative error of a scaled column), and the products' rounding (`4 N eps cond(T)` of
/// their magnitudes).
fn realized_observer(
    out: &mut Vec<AuditEntry>,
    spec: &Spec,
    plan: &Plan,
    (ao, bo_u, bo_y): (&Mat, &Mat, &Mat),
    float: &ObserverFloat,
    (dac_lsb, adc_lsb): (f64, f64),
) -> Result<(), AuditError> {
    let nx = ao.nrows();
    let m = bo_u.ncols();
    shape("map", &plan.map, nx, nx)?;
    let u_max = (0..m)
        .map(|c| (spec.law.h_limit[c] + spec.law.f_limit[c]) / dac_lsb)
        .fold(0.0, f64::max);
    let y_max = (spec.io.adc_bits as f64 - 1.0).exp2();
    let bounds: Vec<f64> = [vec![u_max.ceil() + 1.0; m], vec![y_max; m]].concat();
    let inputs = Mat::from_fn(nx, 2 * m, |i, c| {
        if c < m {
            bo_u[(i, c)]
        } else {
            bo_y[(i, c - m)]
        }
    });
    let coords = plan.coordinates;
    let basis = crate::basis::ideal_basis(coords, ao, &inputs, &bounds)
        .ok_or_else(|| AuditError::Basis(coords.name().to_string()))?;
    // Everything in the unit-norm modal basis first; the diagonal scale d then enters each
    // entry exactly: map_ij d_j, ao_ij d_j / d_i, bo_ic / d_i.
    let t = &basis.modal;
    let d = &basis.scale;
    let t_inv = t
        .clone()
        .try_inverse()
        .ok_or_else(|| AuditError::Basis(coords.name().to_string()))?;
    let abs = |m: &Mat| m.map(f64::abs);
    let (t_abs, t_inv_abs) = (abs(t), abs(&t_inv));
    let rounding = 4.0 * nx as f64 * EPS * t.norm() * t_inv.norm();
    let rel = basis.scale_relative;
    matrix_entries(
        out,
        "map",
        &plan.map,
        &|i, j| t[(i, j)] * d[j],
        &|i, j, v| basis.float[(i, j)] * d[j] + (rel + 4.0 * EPS) * v.abs(),
    )?;
    let in_block = |i: usize, j: usize| {
        basis
            .blocks
            .iter()
            .any(|&(s, k)| (s..s + k).contains(&i) && (s..s + k).contains(&j))
    };
    let full = &t_inv * ao * t;
    let a = Mat::from_fn(
        nx,
        nx,
        |i, j| if in_block(i, j) { full[(i, j)] } else { 0.0 },
    );
    let zoh = Mat::from_fn(nx, nx, |i, _| float.ao[i]);
    let float_a = &t_inv_abs * (abs(ao) * &basis.float + &basis.float * abs(&a))
        + &t_inv_abs * &zoh * &t_abs
        + &t_inv_abs * abs(ao) * &t_abs * rounding;
    matrix_entries(
        out,
        "ao",
        &plan.ao,
        &|i, j| a[(i, j)] * d[j] / d[i],
        &|i, j, v| float_a[(i, j)] * d[j] / d[i] + (2.0 * rel + 4.0 * EPS) * v.abs(),
    )?;
    for (name, words, b, lsb, rows) in [
        ("bo_u", &plan.bo_u, bo_u, dac_lsb, &float.bo_u),
        ("bo_y", &plan.bo_y, bo_y, adc_lsb, &float.bo_y),
    ] {
        let b_m = &t_inv * b;
        let zoh_col = Mat::from_fn(nx, b.ncols(), |i, _| rows[i] * lsb);
        let float_b = &t_inv_abs * &basis.float * abs(&b_m)
            + &t_inv_abs * zoh_col
            + &t_inv_abs * abs(b) * rounding;
        matrix_entries(out, name, words, &|i, c| b_m[(i, c)] / d[i], &|i, c, v| {
            float_b[(i, c)] / d[i] + (rel + 4.0 * EPS) * v.abs()
        })?;
    }
    Ok(())
}

/// Recomputes every constant the hardware uses from `spec` and `design` and checks the plan's words.
pub fn audit(spec: &Spec, design: &Design, plan: &Plan) -> Result<AuditReport, AuditError> {
    let p = &design.plant;
    let (n, m) = (p.A.nrows(), p.B.ncols());
    let r = omega(spec).nrows();
    check_shapes(spec, plan, (n, m, r))?;
    let io = &spec.io;
    let dac_lsb = io.dac_full_scale_v / (io.dac_bits as f64 - 1.0).exp2();
    let adc_lsb = io.adc_full_scale_v / (io.adc_bits as f64 - 1.0).exp2() / io.sensor_v_per_mm;
    let mut out = Vec::new();

    // I/O scaling the wrapper uses.
    out.push(float("adc_lsb_mm", adc_lsb, io.adc_lsb_mm()));
    out.push(float("dac_lsb_v", dac_lsb, io.dac_lsb_v()));
    audit_observer(&mut out, spec, design, plan, (dac_lsb, adc_lsb))?;
    audit_law(&mut out, spec, design, plan, dac_lsb)?;
    audit_phi(&mut out, spec, plan);
    audit_codes(&mut out, spec, plan, dac_lsb);
    Ok(AuditReport {
        name: spec.name.clone(),
        entries: out,
    })
}

/// Four ulps of `v`: what recomputing a constant in floating point may move it by.
fn rel(v: f64) -> f64 {
    4.0 * EPS * v.abs()
}

/// The plan's sizes and the lengths of its per-channel lists against the design's.
fn check_shapes(
    spec: &Spec,
    plan: &Plan,
    (n, m, r): (usize, usize, usize),
) -> Result<(), AuditError> {
    let nx = n + r;
    for (what, got, want) in [("n", plan.n, n), ("m", plan.m, m), ("r", plan.r, r)] {
        if got != want {
            return Err(AuditError::Shape {
                what: what.into(),
                got: got.to_string(),
                want: want.to_string(),
            });
        }
    }
    shape("ao", &plan.ao, nx, nx)?;
    shape("bo_u", &plan.bo_u, nx, m)?;
    shape("bo_y", &plan.bo_y, nx, m)?;
    shape("lambda", &plan.lambda, m, r)?;
    shape("psi", &plan.psi, n, r)?;
    shape("f", &plan.f, m, n)?;
    shape("x_i", &plan.x_i, n, n)?;
    let sig_lens = [
        ("f_limit", plan.f_limit.len(), m),
        ("h_limit_raw", plan.h_limit_raw.len(), m),
        ("lx", plan.lx.len(), m),
        ("u", plan.u.len(), m),
        ("law.f_limit", spec.law.f_limit.len(), m),
        ("law.h_limit", spec.law.h_limit.len(), m),
    ];
    for (what, got, want) in sig_lens {
        if got != want {
            return Err(AuditError::Shape {
                what: format!("{what} length"),
                got: got.to_string(),
                want: want.to_string(),
            });
        }
    }
    Ok(())
}

/// The observer's coefficients: ao, bo_u and bo_y (or the realized ones and their map).
fn audit_observer(
    out: &mut Vec<AuditEntry>,
    spec: &Spec,
    design: &Design,
    plan: &Plan,
    (dac_lsb, adc_lsb): (f64, f64),
) -> Result<(), AuditError> {
    let (ao, bo_u, bo_y, zoh_float) = observer(spec, design)?;
    let bo_u = &bo_u * dac_lsb;
    let bo_y = &bo_y * adc_lsb;
    if plan.map.is_empty() {
        matrix_entries(out, "ao", &plan.ao, &|i, j| ao[(i, j)], &|i, _, v| {
            zoh_float.ao[i] + rel(v)
        })?;
        matrix_entries(out, "bo_u", &plan.bo_u, &|i, c| bo_u[(i, c)], &|i, _, v| {
            zoh_float.bo_u[i] * dac_lsb + rel(v)
        })?;
        matrix_entries(out, "bo_y", &plan.bo_y, &|i, c| bo_y[(i, c)], &|i, _, v| {
            zoh_float.bo_y[i] * adc_lsb + rel(v)
        })?;
    } else {
        realized_observer(
            out,
            spec,
            plan,
            (&ao, &bo_u, &bo_y),
            &zoh_float,
            (dac_lsb, adc_lsb),
        )?;
    }

    Ok(())
}

/// The law's coefficients: lambda, psi, f, x_i, rho and the limits.
fn audit_law(
    out: &mut Vec<AuditEntry>,
    spec: &Spec,
    design: &Design,
    plan: &Plan,
    dac_lsb: f64,
) -> Result<(), AuditError> {
    let m = plan.m;
    let rel2 = |_: usize, _: usize, v: f64| rel(v);
    matrix_entries(
        out,
        "lambda",
        &plan.lambda,
        &|c, k| design.Lambda[(c, k)] / dac_lsb,
        &rel2,
    )?;
    matrix_entries(out, "psi", &plan.psi, &|i, k| design.Psi[(i, k)], &rel2)?;
    matrix_entries(out, "f", &plan.f, &|c, i| design.F[(c, i)] / dac_lsb, &rel2)?;
    matrix_entries(out, "x_i", &plan.x_i, &|i, j| design.X_I[(i, j)], &rel2)?;

    let law = &spec.law;
    let ts = law.sample_period;
    let rho = (-law.gamma * ts).exp();
    let rho_e = coef("rho".into(), rho, &plan.rho, rel(rho));
    let rho_below_one = rho_e.used < 1.0 && rho_e.used > 0.0;
    out.push(with_condition(
        rho_e,
        "0 < quantised rho < 1 (phi decays)".into(),
        rho_below_one,
    ));
    for c in 0..m {
        let v = law.f_limit[c] / dac_lsb;
        out.push(coef(format!("f_limit[{c}]"), v, &plan.f_limit[c], rel(v)));
    }
    for c in 0..m {
        let v = law.h_limit[c] / dac_lsb;
        let fmt = match law.form {
            LawForm::Inner => plan.lx[c].format,
            LawForm::Outer => plan.u[c].format,
        };
        out.push(word(
            format!("h_limit_raw[{c}]"),
            v,
            plan.h_limit_raw[c] as i128,
            fmt,
            rel(v),
        ));
    }

    Ok(())
}

/// phi's constants: one, alpha, and one in quad's format.
fn audit_phi(out: &mut Vec<AuditEntry>, spec: &Spec, plan: &Plan) {
    let law = &spec.law;
    let phi_fmt = plan.phi.format;
    let one = plan.phi_one() as i128;
    let one_e = word("phi_one".into(), 1.0, one, phi_fmt, 0.0);
    let same = plan.one_minus_phi1.format == phi_fmt;
    out.push(with_condition(
        one_e,
        "one_minus_phi1 has phi's format".into(),
        same,
    ));
    let alpha_e = word(
        "alpha_raw".into(),
        law.alpha,
        plan.alpha_raw as i128,
        phi_fmt,
        rel(law.alpha),
    );
    let alpha_in = plan.alpha_raw >= 0 && (plan.alpha_raw as i128) <= one;
    out.push(with_condition(
        alpha_e,
        "0 <= alpha_raw <= phi_one".into(),
        alpha_in,
    ));
    // phi2^2 <= 1 is compared in quad's format.
    let quad_fmt = plan.quad.format;
    let quad_frac = frac_of(quad_fmt);
    let one_in_quad = if (0..120).contains(&quad_frac) {
        1i128 << quad_frac
    } else {
        i128::MAX
    };
    out.push(word("quad_one".into(), 1.0, one_in_quad, quad_fmt, 0.0));
}

/// Timing and converter codes: t0, the DAC offset and limits, the ADC limits, the formats
/// that hold the codes.
fn audit_codes(out: &mut Vec<AuditEntry>, spec: &Spec, plan: &Plan, dac_lsb: f64) {
    let (io, law, m) = (&spec.io, &spec.law, plan.m);
    let ts = law.sample_period;
    let t0 = law.t0 / ts;
    out.push(integer(
        "t0_samples",
        t0,
        plan.t0_samples as i128,
        rel(t0),
        (0, i128::MAX),
    ));
    let dac_lo = -(1i128 << (io.dac_bits - 1));
    let dac_hi = (1i128 << (io.dac_bits - 1)) - 1;
    let adc_lo = -(1i128 << (io.adc_bits - 1));
    let adc_hi = (1i128 << (io.adc_bits - 1)) - 1;
    let off = io.dac_offset_v / dac_lsb;
    out.push(integer(
        "dac_offset_code",
        off,
        plan.dac_offset_code as i128,
        rel(off),
        (dac_lo, dac_hi),
    ));
    let exact = |name: &str, v: i128, raw: i64| {
        integer(name, v as f64, raw as i128, 0.0, (i128::MIN, i128::MAX))
    };
    out.push(exact("dac_min", dac_lo, plan.dac_min));
    out.push(exact("dac_max", dac_hi, plan.dac_max));
    out.push(exact("adc_min", adc_lo, plan.adc_min));
    out.push(exact("adc_max", adc_hi, plan.adc_max));
    out.push(holds_codes("y_format", plan.y, adc_lo, adc_hi));
    let u_codes = (0..m)
        .map(|c| ((law.h_limit[c] + law.f_limit[c]) / dac_lsb).ceil() as i128 + 1)
        .max()
        .unwrap_or(0);
    out.push(holds_codes(
        "u_applied_format",
        plan.u_applied,
        -u_codes,
        u_codes,
    ));
}

/// The fixed-point and float controllers on the same closed-loop scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct EndToEnd {
    pub samples: usize,
    /// Largest |u_fixed - u_float| over the run and the inputs, in DAC LSB.
    pub max_u_diff_lsb: f64,
    /// Per output: attenuation (1 - A_on / A_off over the last 2 s) of the float and fixed loops.
    pub attenuation_float: Vec<f64>,
    pub attenuation_fixed: Vec<f64>,
}

impl EndToEnd {
    /// Largest |attenuation_fixed - attenuation_float| over the outputs.
    pub fn attenuation_diff(&self) -> f64 {
        self.attenuation_fixed
            .iter()
            .zip(&self.attenuation_float)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

/// Runs the workpiece `seconds` long at the spec's disturbance amplitude with the float controller
/// and with the fixed-point model of `plan`, and compares their outputs and attenuations.
pub fn end_to_end(
    spec: &Spec,
    design: &Design,
    plan: &Plan,
    seconds: f64,
) -> Result<EndToEnd, AuditError> {
    let sim = |e: avc_design::DesignError| AuditError::Simulation(e.to_string());
    let rate = 1.0 / (spec.law.sample_period * spec.plant.time_unit_s);
    let samples = (seconds * rate).round() as usize;
    let window = ((2.0 * rate).round() as usize).min(samples);
    let amplitude = spec.workpiece.amplitude;
    let off = workpiece::run(spec, amplitude, samples, None).map_err(sim)?;
    let mut float = FloatController::new(design);
    let fl = workpiece::run(spec, amplitude, samples, Some(&mut float)).map_err(sim)?;
    let mut fixed = FixedController::new(plan, &spec.io, "fixed");
    let fx = workpiece::run(spec, amplitude, samples, Some(&mut fixed)).map_err(sim)?;
    let io = &spec.io;
    let dac_lsb = io.dac_full_scale_v / (io.dac_bits as f64 - 1.0).exp2();
    let max_u_diff_lsb =
        fx.u.iter()
            .zip(&fl.u)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / dac_lsb))
            .fold(0.0, f64::max);
    let outputs = design.plant.C.nrows();
    Ok(EndToEnd {
        samples,
        max_u_diff_lsb,
        attenuation_float: (0..outputs)
            .map(|c| workpiece::attenuation(&off, &fl, c, window))
            .collect(),
        attenuation_fixed: (0..outputs)
            .map(|c| workpiece::attenuation(&off, &fx, c, window))
            .collect(),
    })
}
