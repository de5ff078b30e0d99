//! Range proofs (peak gain, interval arithmetic) and the fraction-bit error budget that produce a [`Plan`].

use crate::format::{quantise, Format};
use crate::peak_gain::PeakGain;
use crate::{Coef, CoefficientReport, Plan, PlanError, PlanKind, SignalPlan};
use avc_design::linalg::{eigenvalues, spectral_radius, Mat};
use avc_design::spec::LawForm;
use avc_design::{Design, Spec};

const MAX_STEPS: usize = 200_000;

/// Coefficients with the I/O scaling folded in (y in ADC codes, u in DAC codes, states physical):
/// the ideal ones, and the quantised ones the analysis reasons about.
struct Coefficients {
    ao: Mat,
    bo_u: Mat,
    bo_y: Mat,
    lambda: Mat,
    psi: Mat,
    f: Mat,
    x_i: Mat,
    rho: f64,
    f_limit: Vec<f64>,
    h_limit: Vec<f64>,
}

fn fold(spec: &Spec, d: &Design) -> Coefficients {
    let io = &spec.io;
    let dac = io.dac_lsb_v();
    Coefficients {
        ao: d.Ao.clone(),
        bo_u: &d.Bo_u * dac,
        bo_y: &d.Bo_y * io.adc_lsb_mm(),
        lambda: &d.Lambda / dac,
        psi: d.Psi.clone(),
        f: &d.F / dac,
        x_i: d.X_I.clone(),
        rho: d.rho,
        f_limit: spec.law.f_limit.iter().map(|v| v / dac).collect(),
        h_limit: spec.law.h_limit.iter().map(|v| v / dac).collect(),
    }
}

impl Coefficients {
    /// Every folded coefficient must be finite before it is quantised.
    fn check_finite(&self) -> Result<(), PlanError> {
        let mats: [(&str, &Mat); 7] = [
            ("ao", &self.ao),
            ("bo_u", &self.bo_u),
            ("bo_y", &self.bo_y),
            ("lambda", &self.lambda),
            ("psi", &self.psi),
            ("f", &self.f),
            ("x_i", &self.x_i),
        ];
        for (name, m) in mats {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    if !m[(i, j)].is_finite() {
                        return Err(PlanError::NonFiniteCoefficient {
                            name: format!("{name}[{i}][{j}]"),
                            value: m[(i, j)],
                        });
                    }
                }
            }
        }
        let scalars = std::iter::once(("rho".to_string(), self.rho))
            .chain(
                self.f_limit
                    .iter()
                    .enumerate()
                    .map(|(c, v)| (format!("f_limit[{c}]"), *v)),
            )
            .chain(
                self.h_limit
                    .iter()
                    .enumerate()
                    .map(|(c, v)| (format!("h_limit[{c}]"), *v)),
            );
        for (name, value) in scalars {
            if !value.is_finite() {
                return Err(PlanError::NonFiniteCoefficient { name, value });
            }
        }
        Ok(())
    }
}

/// Quantises one coefficient to `bits` signed bits with as many fraction bits as its magnitude allows.
pub(crate) fn coef(value: f64, bits: u32) -> Coef {
    let max = ((1i128 << (bits - 1)) - 1) as f64;
    let mut frac: i32 = if value == 0.0 {
        bits as i32 - 1
    } else {
        bits as i32 - 1 - value.abs().log2().ceil() as i32
    };
    // Step down until the rounded word fits (log2 rounding at exact powers of two).
    while (value * (frac as f64).exp2()).round().abs() > max {
        frac -= 1;
    }
    let format = Format::signed(bits, bits as i32 - frac);
    Coef {
        value,
        format,
        raw: quantise(value, format) as i64,
    }
}

fn coef_in(value: f64, format: Format) -> Coef {
    Coef {
        value,
        format,
        raw: quantise(value, format) as i64,
    }
}

fn coef_matrix(m: &Mat, make: &dyn Fn(f64) -> Coef) -> Vec<Vec<Coef>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| make(m[(i, j)])).collect())
        .collect()
}

fn quantised(c: &[Vec<Coef>]) -> Mat {
    Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j].quantised())
}

/// One design's quantised coefficients, in the order of [`Plan::coefficients`].
pub(crate) struct CoefSet {
    ao: Vec<Vec<Coef>>,
    bo_u: Vec<Vec<Coef>>,
    bo_y: Vec<Vec<Coef>>,
    lambda: Vec<Vec<Coef>>,
    psi: Vec<Vec<Coef>>,
    f: Vec<Vec<Coef>>,
    x_i: Vec<Vec<Coef>>,
    rho: Coef,
    f_limit: Vec<Coef>,
}

impl CoefSet {
    /// Every coefficient quantised by `make` (its format chosen from its value).
    fn make(folded: &Coefficients, make: &dyn Fn(f64) -> Coef) -> CoefSet {
        CoefSet {
            ao: coef_matrix(&folded.ao, make),
            bo_u: coef_matrix(&folded.bo_u, make),
            bo_y: coef_matrix(&folded.bo_y, make),
            lambda: coef_matrix(&folded.lambda, make),
            psi: coef_matrix(&folded.psi, make),
            f: coef_matrix(&folded.f, make),
            x_i: coef_matrix(&folded.x_i, make),
            rho: make(folded.rho),
            f_limit: folded.f_limit.iter().map(|v| make(*v)).collect(),
        }
    }

    /// Every coefficient quantised in the format the hardware `hw` has at its position; refuses
    /// a value the word cannot hold.
    fn in_formats_of(folded: &Coefficients, hw: &Plan) -> Result<CoefSet, PlanError> {
        let one = |name: String, value: f64, c: &Coef| -> Result<Coef, PlanError> {
            let scaled = (value * (c.format.frac() as f64).exp2()).round();
            let raw = quantise(value, c.format);
            // quantise saturates: a value beyond the word is refused, never clipped.
            if !(scaled >= c.format.min_raw() as f64 && scaled <= c.format.max_raw() as f64) {
                return Err(PlanError::DoesNotFit {
                    what: format!("coefficient {name}"),
                    detail: format!(
                        "{value:.6e} needs more than the hardware's {} (at most {:.6e})",
                        c.format,
                        c.format.max_value()
                    ),
                });
            }
            Ok(Coef {
                value,
                format: c.format,
                raw: raw as i64,
            })
        };
        let mat = |name: &str, m: &Mat, hw: &[Vec<Coef>]| -> Result<Vec<Vec<Coef>>, PlanError> {
            if hw.len() != m.nrows() || hw.iter().any(|r| r.len() != m.ncols()) {
                return Err(PlanError::DoesNotFit {
                    what: format!("coefficient matrix {name}"),
                    detail: format!(
                        "is {}x{}, the hardware's is {}x{}",
                        m.nrows(),
                        m.ncols(),
                        hw.len(),
                        hw.first().map_or(0, Vec::len)
                    ),
                });
            }
            (0..m.nrows())
                .map(|i| {
                    (0..m.ncols())
                        .map(|j| one(format!("{name}[{i}][{j}]"), m[(i, j)], &hw[i][j]))
                        .collect()
                })
                .collect()
        };
        if hw.f_limit.len() != folded.f_limit.len() {
            return Err(PlanError::DoesNotFit {
                what: "f_limit".into(),
                detail: "the number of channels differs from the hardware's".into(),
            });
        }
        Ok(CoefSet {
            ao: mat("ao", &folded.ao, &hw.ao)?,
            bo_u: mat("bo_u", &folded.bo_u, &hw.bo_u)?,
            bo_y: mat("bo_y", &folded.bo_y, &hw.bo_y)?,
            lambda: mat("lambda", &folded.lambda, &hw.lambda)?,
            psi: mat("psi", &folded.psi, &hw.psi)?,
            f: mat("f", &folded.f, &hw.f)?,
            x_i: mat("x_i", &folded.x_i, &hw.x_i)?,
            rho: one("rho".into(), folded.rho, &hw.rho)?,
            f_limit: folded
                .f_limit
                .iter()
                .zip(&hw.f_limit)
                .enumerate()
                .map(|(c, (v, h))| one(format!("f_limit[{c}]"), *v, h))
                .collect::<Result<_, _>>()?,
        })
    }
}

/// Fraction bits of the four signal groups the budget trades between.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Fracs {
    /// observer states
    pub(crate) x: i32,
    /// lx, psi_xi, phi_psi_xi, w, xw (state units)
    pub(crate) l: i32,
    /// fw, f_lim, h_term, u (DAC codes)
    pub(crate) u: i32,
    /// phi1, phi2
    pub(crate) phi: i32,
}

/// Bounds and errors of every signal for given fraction bits.
struct Analysis {
    xhat: Vec<(f64, f64)>,
    phi_err: f64,
    lx: Vec<(f64, f64)>,
    psi_xi: Vec<(f64, f64)>,
    phi_psi_xi: Vec<(f64, f64)>,
    w: Vec<(f64, f64)>,
    fw: Vec<(f64, f64)>,
    h_term: Vec<(f64, f64)>,
    u: Vec<(f64, f64)>,
    xw: Vec<f64>,
    quad: f64,
    u_error: f64,
}

fn lsb(frac: i32) -> f64 {
    (-(frac as f64)).exp2()
}

/// Half an LSB of the target when a narrowing from `from` to `to` fraction bits rounds, else 0.
fn rounding(from: i32, to: i32) -> f64 {
    if from > to {
        0.5 * lsb(to)
    } else {
        0.0
    }
}

struct Ranges {
    /// Exact bounds (no rounding) of every state and of the linear outputs the law uses.
    state: Vec<f64>,
    lx: Vec<f64>,
    psi_xi: Vec<f64>,
    w: Vec<f64>,
    fw: Vec<f64>,
    /// Error-filter gain: e_i <= sum_j gain[i][j] * 0.5 lsb_j; with a common lsb, gain_i * 0.5 lsb.
    error_gain: Vec<f64>,
}

fn ranges(
    q: &Coefficients,
    n: usize,
    r: usize,
    m: usize,
    u_bound: f64,
    y_bound: f64,
) -> Result<Ranges, PlanError> {
    let nx = n + r;
    let inputs = avc_design::linalg::block(&[&[&q.bo_u, &q.bo_y]]);
    let bounds: Vec<f64> = [vec![u_bound; m], vec![y_bound; m]].concat();
    let pg = PeakGain::new(&q.ao, &inputs, &bounds, MAX_STEPS).map_err(|e| {
        PlanError::Unplannable(format!(
            "the quantised observer Ao is not stable enough to bound its peak gain: {e}"
        ))
    })?;
    // Every output row the law needs, bounded in one replay of the horizon:
    // the states, lx, psi_xi, w at phi1 = 1, F zhat, F (zhat - Psi xihat).
    let mut rows = Mat::zeros(nx + 2 * n + 3 * m, nx);
    rows.view_mut((0, 0), (nx, nx))
        .copy_from(&Mat::identity(nx, nx));
    let (lx0, psi0, w0, fz0, fp0) = (nx, nx + m, nx + m + n, nx + m + 2 * n, nx + 2 * m + 2 * n);
    for c in 0..m {
        for k in 0..r {
            rows[(lx0 + c, n + k)] = q.lambda[(c, k)];
        }
        let fpsi = q.f.row(c) * &q.psi;
        for k in 0..n {
            rows[(fz0 + c, k)] = q.f[(c, k)];
            rows[(fp0 + c, k)] = q.f[(c, k)];
        }
        for k in 0..r {
            rows[(fp0 + c, n + k)] = -fpsi[k];
        }
    }
    for i in 0..n {
        rows[(w0 + i, i)] = 1.0;
        for k in 0..r {
            rows[(psi0 + i, n + k)] = q.psi[(i, k)];
            rows[(w0 + i, n + k)] = -q.psi[(i, k)];
        }
    }
    let all = pg.bounds(&rows);
    let state = all[..nx].to_vec();
    let lx = all[lx0..lx0 + m].to_vec();
    let psi_xi = all[psi0..psi0 + n].to_vec();
    // w_i = zhat_i - phi1 psi_xi_i is convex in phi1 in [0, 1]: the worst case is at an end.
    let w = (0..n).map(|i| state[i].max(all[w0 + i])).collect();
    let fw = (0..m).map(|c| all[fz0 + c].max(all[fp0 + c])).collect();
    let unit = Mat::identity(nx, nx);
    let eg = PeakGain::new(&q.ao, &unit, &vec![1.0; nx], MAX_STEPS).map_err(|e| {
        PlanError::Unplannable(format!("the error filter of Ao cannot be bounded: {e}"))
    })?;
    Ok(Ranges {
        state,
        lx,
        psi_xi,
        w,
        fw,
        error_gain: eg.state_bounds(),
    })
}

fn abs_row_sum(m: &Mat, i: usize, weights: &[f64]) -> f64 {
    (0..m.ncols()).map(|j| m[(i, j)].abs() * weights[j]).sum()
}

/// Propagates bounds (of the stored words) and errors (against exact arithmetic) through the law.
#[allow(clippy::too_many_arguments)]
fn analyse(
    q: &Coefficients,
    rg: &Ranges,
    fr: Fracs,
    coef_frac: i32,
    form: LawForm,
    n: usize,
    r: usize,
    m: usize,
) -> Analysis {
    // Every product of a coefficient with a signal has at least coef_frac extra fraction bits,
    // so every sum rounds when narrowed.
    let sum_round = |to: i32| 0.5 * lsb(to);
    let xhat: Vec<(f64, f64)> = (0..n + r)
        .map(|i| {
            let e = rg.error_gain[i] * 0.5 * lsb(fr.x);
            (rg.state[i] + e, e)
        })
        .collect();
    let xi_err: Vec<f64> = (n..n + r).map(|i| xhat[i].1).collect();
    let z_err: Vec<f64> = (0..n).map(|i| xhat[i].1).collect();
    let phi_err = 0.5 * lsb(fr.phi) / (1.0 - q.rho);
    let lx: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.lambda, c, &xi_err) + sum_round(fr.l);
            (rg.lx[c] + e, e)
        })
        .collect();
    let psi_xi: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let e = abs_row_sum(&q.psi, i, &xi_err) + sum_round(fr.l);
            (rg.psi_xi[i] + e, e)
        })
        .collect();
    let phi_psi_xi: Vec<(f64, f64)> = psi_xi
        .iter()
        .map(|(b, e)| {
            let e2 = e + b * phi_err + rounding(fr.phi + fr.l, fr.l);
            (b + phi_err * b + e2, e2)
        })
        .collect();
    let w: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let e = z_err[i] + phi_psi_xi[i].1 + rounding(fr.x.max(fr.l), fr.l);
            (rg.w[i] + e, e)
        })
        .collect();
    let w_err: Vec<f64> = w.iter().map(|x| x.1).collect();
    let fw: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.f, c, &w_err) + sum_round(fr.u);
            (rg.fw[c] + e, e)
        })
        .collect();
    let mut h_term = Vec::new();
    let mut u = Vec::new();
    let mut u_error: f64 = 0.0;
    for c in 0..m {
        let flim_err = q.f_limit[c] * phi_err + rounding(coef_frac + fr.phi, fr.u);
        let fsat = (fw[c].0.min(q.f_limit[c] + flim_err), fw[c].1.max(flim_err));
        let h = q.h_limit[c];
        let (ht, ue, ub) = match form {
            LawForm::Inner => {
                let e = lx[c].1 + h * phi_err + rounding(fr.phi + fr.l, fr.u);
                let ue = e + fsat.1 + rounding(fr.u, fr.u);
                ((h + e, e), ue, h + e + fsat.0)
            }
            LawForm::Outer => {
                let e = lx[c].1 + lx[c].0 * phi_err + rounding(fr.phi + fr.l, fr.u);
                let ue = e + fsat.1;
                // u's format holds the sum before the outer clamp narrows it to h.
                ((lx[c].0 + e, e), ue, lx[c].0 + e + fsat.0)
            }
        };
        u_error = u_error.max(ue);
        h_term.push(ht);
        u.push((ub, ue));
    }
    let xw: Vec<f64> = (0..n)
        .map(|i| abs_row_sum(&q.x_i, i, &w.iter().map(|x| x.0).collect::<Vec<_>>()) + lsb(fr.l))
        .collect();
    let quad = (0..n).map(|i| w[i].0 * xw[i]).sum::<f64>() + lsb(fr.phi);
    Analysis {
        xhat,
        phi_err,
        lx,
        psi_xi,
        phi_psi_xi,
        w,
        fw,
        h_term,
        u,
        xw,
        quad,
        u_error,
    }
}

#[allow(clippy::too_many_arguments)]
/// Picks fraction bits greedily: each step adds the bit that buys the most error reduction per stored bit.
fn choose_fracs(
    q: &Coefficients,
    rg: &Ranges,
    coef_frac: i32,
    form: LawForm,
    n: usize,
    r: usize,
    m: usize,
    budget: f64,
) -> Result<Fracs, PlanError> {
    let mut fr = Fracs {
        x: 0,
        l: 0,
        u: 0,
        phi: 8,
    };
    let cost = [(n + r) as f64, (4 * n + m) as f64, (3 * m) as f64, 2.0];
    for _ in 0..400 {
        let now = analyse(q, rg, fr, coef_frac, form, n, r, m).u_error;
        if now <= budget {
            return Ok(fr);
        }
        let candidates = [
            Fracs { x: fr.x + 1, ..fr },
            Fracs { l: fr.l + 1, ..fr },
            Fracs { u: fr.u + 1, ..fr },
            Fracs {
                phi: fr.phi + 1,
                ..fr
            },
        ];
        let (best, _) = candidates
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    k,
                    (now - analyse(q, rg, *c, coef_frac, form, n, r, m).u_error) / cost[k],
                )
            })
            .fold(
                (0, f64::NEG_INFINITY),
                |acc, x| if x.1 > acc.1 { x } else { acc },
            );
        fr = candidates[best];
    }
    Err(PlanError::Unplannable(format!(
        "no fraction bits within 400 steps meet the output error budget of {budget} LSB"
    )))
}

fn signal(bound: f64, error: f64, frac: i32) -> SignalPlan {
    let max_raw = (bound * (frac as f64).exp2()).ceil() as i128 + 1;
    SignalPlan {
        format: Format::signed_holding(max_raw, frac),
        bound,
        error,
    }
}

fn uniform_signal(bound: f64, error: f64) -> SignalPlan {
    SignalPlan {
        format: Format::signed(32, 16),
        bound,
        error,
    }
}

/// The folded coefficients and the ideal observer radius, once the ideal design is known to be
/// plannable (finite, observer and sampled loop stable).
fn preflight(spec: &Spec, design: &Design) -> Result<(Coefficients, f64), PlanError> {
    let folded = fold(spec, design);
    folded.check_finite()?;
    let ideal_radius = spectral_radius(&design.Ao);
    if ideal_radius >= 1.0 {
        return Err(PlanError::Unplannable(format!(
            "the observer Ao is unstable (spectral radius {ideal_radius:.6}): no range can be proven"
        )));
    }
    let ideal_loop = design.sampled_closed_loop_radii();
    if let Some(r) = ideal_loop.iter().find(|r| **r >= 1.0) {
        return Err(PlanError::Unplannable(format!(
            "the sampled closed loop (plant, discretised observer with y and u held over a sample, linear law) is unstable even before quantisation: spectral radius {r:.6} >= 1. The observer is too fast for the sample period; slow it down (larger design.observer_measurement_noise) or sample faster"
        )));
    }
    Ok((folded, ideal_radius))
}

/// The fraction bits of a plan's four signal groups.
pub(crate) fn fracs_of(p: &Plan) -> Fracs {
    Fracs {
        x: p.xhat.first().map_or(0, |s| s.format.frac()),
        l: p.lx.first().map_or(0, |s| s.format.frac()),
        u: p.u.first().map_or(0, |s| s.format.frac()),
        phi: p.phi.format.frac(),
    }
}

/// The analysed plan of `design` with every coefficient in the format `hw` has at its position
/// and the fraction bits `fracs`: the same proof as [`plan`], the formats given instead of chosen.
/// Signal word lengths are this design's own (the caller compares them with the hardware's).
pub(crate) fn plan_with(
    spec: &Spec,
    design: &Design,
    hw: &Plan,
    fracs: Fracs,
) -> Result<Plan, PlanError> {
    let (folded, ideal_radius) = preflight(spec, design)?;
    let set = CoefSet::in_formats_of(&folded, hw)?;
    let bits = hw.coefficient_report.coefficient_bits;
    let report = coefficient_report(spec, design, &set, bits);
    let stable = report.observer_radius_quantised < 1.0
        && report.closed_loop_radius_quantised.iter().all(|r| *r < 1.0);
    if !stable {
        return Err(PlanError::QuantisedUnstable {
            bits,
            detail: format!(
                "in the hardware's coefficient formats: observer spectral radius {:.6}, closed loop {:.6} / {:.6} (phi1 = 1 / 0)",
                report.observer_radius_quantised,
                report.closed_loop_radius_quantised[0],
                report.closed_loop_radius_quantised[1]
            ),
        });
    }
    let eig_limit = spec.hardware.coefficient_eig_tolerance * (1.0 - ideal_radius);
    if report.observer_eig_shift > eig_limit {
        return Err(PlanError::DoesNotFit {
            what: "the observer's coefficients".into(),
            detail: format!(
                "in the hardware's formats move an observer eigenvalue by {:.3e}, more than the tolerance {:.3e} ({} of the stability margin)",
                report.observer_eig_shift, eig_limit, spec.hardware.coefficient_eig_tolerance
            ),
        });
    }
    build(
        spec,
        design,
        PlanKind::Analysed,
        &folded,
        set,
        report,
        Vec::new(),
        Some(fracs),
    )
}

/// Plans the fixed-point implementation of `design` for the I/O and hardware of `spec`.
pub fn plan(spec: &Spec, design: &Design, kind: PlanKind) -> Result<Plan, PlanError> {
    if kind == PlanKind::OneWord {
        return crate::one_word::one_word(spec, design);
    }
    let hw = &spec.hardware;
    let (folded, ideal_radius) = preflight(spec, design)?;
    let mut notes = Vec::new();
    // Coefficient words: the multiplier's B port if the quantised design keeps its stability, else wider.
    let widths: Vec<u32> = match kind {
        PlanKind::Analysed | PlanKind::OneWord => {
            vec![hw.multiplier_b_bits, hw.multiplier_a_bits, 35, 43, 52]
        }
        PlanKind::Uniform => vec![32],
    };
    let mut last_err = None;
    for bits in widths {
        let make: Box<dyn Fn(f64) -> Coef> = match kind {
            PlanKind::Analysed | PlanKind::OneWord => Box::new(move |v| coef(v, bits)),
            PlanKind::Uniform => Box::new(|v| coef_in(v, Format::signed(32, 8))),
        };
        let set = CoefSet::make(&folded, &*make);
        let report = coefficient_report(spec, design, &set, bits);
        let stable = report.observer_radius_quantised < 1.0
            && report.closed_loop_radius_quantised.iter().all(|r| *r < 1.0);
        let eig_limit = hw.coefficient_eig_tolerance * (1.0 - ideal_radius);
        if stable && kind == PlanKind::Analysed && report.observer_eig_shift > eig_limit {
            notes.push(format!(
                "{bits}-bit coefficients move an observer eigenvalue by {:.3e} (> {:.3e}, {} of the stability margin); widening",
                report.observer_eig_shift, eig_limit, hw.coefficient_eig_tolerance
            ));
            continue;
        }
        if !stable {
            let detail = format!(
                "observer spectral radius {:.6}, closed loop {:.6} / {:.6} (phi1 = 1 / 0)",
                report.observer_radius_quantised,
                report.closed_loop_radius_quantised[0],
                report.closed_loop_radius_quantised[1]
            );
            if kind == PlanKind::Uniform {
                notes.push(format!("the uniform coefficients lose stability: {detail}"));
            } else {
                notes.push(format!(
                    "{bits}-bit coefficients lose stability ({detail}); widening"
                ));
                last_err = Some(PlanError::QuantisedUnstable { bits, detail });
                continue;
            }
        }
        if kind == PlanKind::Analysed && bits > hw.multiplier_b_bits {
            notes.push(format!(
                "coefficients need {bits} bits, wider than the multiplier's {}-bit B port: products use a split (wider) multiply",
                hw.multiplier_b_bits
            ));
        }
        return build(spec, design, kind, &folded, set, report, notes, None);
    }
    Err(last_err.unwrap_or_else(|| PlanError::Unplannable("no coefficient width works".into())))
}

#[allow(clippy::too_many_arguments)]
fn build(
    spec: &Spec,
    design: &Design,
    kind: PlanKind,
    folded: &Coefficients,
    set: CoefSet,
    report: CoefficientReport,
    mut notes: Vec<String>,
    fixed_fracs: Option<Fracs>,
) -> Result<Plan, PlanError> {
    let (n, m, r) = (design.n(), design.m(), design.r());
    let io = &spec.io;
    let hw = &spec.hardware;
    let CoefSet {
        ao,
        bo_u,
        bo_y,
        lambda,
        psi,
        f,
        x_i,
        rho,
        f_limit,
    } = set;
    let coef_frac = [&bo_u, &bo_y, &lambda, &psi, &f, &ao]
        .iter()
        .flat_map(|c| c.iter().flatten())
        .map(|c| c.format.frac())
        .min()
        .unwrap_or(0);
    let q = Coefficients {
        ao: quantised(&ao),
        bo_u: quantised(&bo_u),
        bo_y: quantised(&bo_y),
        lambda: quantised(&lambda),
        psi: quantised(&psi),
        f: quantised(&f),
        x_i: quantised(&x_i),
        rho: rho.quantised(),
        f_limit: f_limit.iter().map(Coef::quantised).collect(),
        h_limit: folded.h_limit.clone(),
    };
    // Inputs: the law emits |u| <= h + f (codes); the ADC gives any code in its range.
    let u_max: f64 = (0..m)
        .map(|c| q.h_limit[c] + q.f_limit[c])
        .fold(0.0, f64::max);
    let u_applied_max = u_max.ceil() + 1.0;
    let y_max = (1u64 << (io.adc_bits - 1)) as f64;
    let mut no_range = false;
    let rg = match ranges(&q, n, r, m, u_applied_max, y_max) {
        Ok(rg) => rg,
        Err(e) if kind == PlanKind::Uniform => {
            no_range = true;
            notes.push(format!(
                "no range can be proven for the uniform baseline ({e}): every bound is infinite"
            ));
            let inf = |k: usize| vec![f64::INFINITY; k];
            Ranges {
                state: inf(n + r),
                lx: inf(m),
                psi_xi: inf(n),
                w: inf(n),
                fw: inf(m),
                error_gain: inf(n + r),
            }
        }
        Err(e) => return Err(e),
    };
    if !no_range {
        check_ranges_finite(&rg)?;
    }
    let budget = hw.output_error_lsb;
    let fr = match (kind, fixed_fracs) {
        (PlanKind::Analysed | PlanKind::OneWord, Some(fr)) => fr,
        (PlanKind::Analysed | PlanKind::OneWord, None) => {
            choose_fracs(&q, &rg, coef_frac, spec.law.form, n, r, m, budget)?
        }
        (PlanKind::Uniform, _) => Fracs {
            x: 16,
            l: 16,
            u: 16,
            phi: 16,
        },
    };
    let a = analyse(&q, &rg, fr, coef_frac, spec.law.form, n, r, m);
    // The uniform baseline without a provable range reports "no bound" as infinity; 0 * inf
    // there is no bound either, never NaN.
    let unbounded = |v: f64| {
        if no_range && v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let sig = |b: f64, e: f64, frac: i32| match kind {
        PlanKind::Analysed | PlanKind::OneWord => signal(b, e, frac),
        PlanKind::Uniform => uniform_signal(unbounded(b), unbounded(e)),
    };
    let phi = match kind {
        PlanKind::Analysed | PlanKind::OneWord => SignalPlan {
            format: Format::unsigned(fr.phi as u32 + 1, 1),
            bound: 1.0,
            error: a.phi_err,
        },
        PlanKind::Uniform => uniform_signal(1.0, a.phi_err),
    };
    let lx_frac = fr.l;
    let u_plans: Vec<SignalPlan> = a.u.iter().map(|(b, e)| sig(*b, *e, fr.u)).collect();
    let lx: Vec<SignalPlan> = a.lx.iter().map(|(b, e)| sig(*b, *e, lx_frac)).collect();
    let h_limit_raw = (0..m)
        .map(|c| {
            let fmt = match spec.law.form {
                LawForm::Inner => lx[c].format,
                LawForm::Outer => u_plans[c].format,
            };
            quantise(q.h_limit[c], fmt) as i64
        })
        .collect();
    let plan = Plan {
        name: spec.name.clone(),
        kind,
        n,
        m,
        r,
        form: spec.law.form,
        ao,
        bo_u,
        bo_y,
        lambda,
        psi,
        f,
        x_i,
        alpha_raw: quantise(spec.law.alpha, phi.format) as i64,
        rho,
        f_limit,
        h_limit_raw,
        t0_samples: design.t0_samples,
        dac_offset_code: io.dac_offset_code(),
        dac_min: io.dac_min(),
        dac_max: io.dac_max(),
        adc_min: io.adc_min(),
        adc_max: io.adc_max(),
        y: Format::signed(io.adc_bits, io.adc_bits as i32),
        u_applied: Format::signed_holding(u_applied_max as i128, 0),
        xhat: a.xhat.iter().map(|(b, e)| sig(*b, *e, fr.x)).collect(),
        one_minus_phi1: phi.clone(),
        phi,
        lx,
        psi_xi: a.psi_xi.iter().map(|(b, e)| sig(*b, *e, fr.l)).collect(),
        phi_psi_xi: a
            .phi_psi_xi
            .iter()
            .map(|(b, e)| sig(*b, *e, fr.l))
            .collect(),
        w: a.w.iter().map(|(b, e)| sig(*b, *e, fr.l)).collect(),
        // fw's format also holds f_lim = f_limit * phi2, the clamp's limit.
        fw: a
            .fw
            .iter()
            .zip(&q.f_limit)
            .map(|((b, e), fl)| sig(b.max(fl + a.phi_err * fl + lsb(fr.u)), *e, fr.u))
            .collect(),
        h_term: a.h_term.iter().map(|(b, e)| sig(*b, *e, fr.u)).collect(),
        u: u_plans,
        xw: a.xw.iter().map(|b| sig(*b, 0.0, fr.l)).collect(),
        // quad's format also holds phi2^2 <= 1, the other side of the SI comparison.
        quad: sig(a.quad.max(1.0 + lsb(fr.phi)), 0.0, fr.phi),
        output_error_bound: unbounded(a.u_error),
        output_error_budget: budget,
        coefficient_report: report,
        notes: Vec::new(),
    };
    check_signals_finite(&plan, no_range)?;
    if kind == PlanKind::Uniform {
        for (name, s) in plan.signals() {
            if s.bound.is_finite() && s.bound > s.format.max_value() {
                notes.push(format!(
                    "{name}: proven bound {:.4e} exceeds <+/-32,16> (max {:.4e}): can overflow",
                    s.bound,
                    s.format.max_value()
                ));
            }
        }
    }
    for (name, s) in plan.signals() {
        if kind == PlanKind::Analysed
            && s.format.word_length > hw.multiplier_a_bits
            && name_is_multiplied(&name)
        {
            notes.push(format!(
                "{name} is {} bits, wider than the multiplier's {}-bit A port: its products use a split multiply",
                s.format.word_length, hw.multiplier_a_bits
            ));
        }
    }
    Ok(Plan { notes, ..plan })
}

/// Refuses peak-gain ranges that overflowed, before any format is sized from them.
fn check_ranges_finite(rg: &Ranges) -> Result<(), PlanError> {
    let groups: [(&str, &'static str, &[f64]); 6] = [
        ("xhat", "proven bound", &rg.state),
        ("lx", "proven bound", &rg.lx),
        ("psi_xi", "proven bound", &rg.psi_xi),
        ("w", "proven bound", &rg.w),
        ("fw", "proven bound", &rg.fw),
        ("xhat", "error gain", &rg.error_gain),
    ];
    for (prefix, what, values) in groups {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(PlanError::NonFiniteSignal {
                signal: format!("{prefix}[{i}]"),
                what,
                value: values[i],
            });
        }
    }
    Ok(())
}

/// Refuses a plan with a NaN bound or error anywhere, or an infinite one (allowed only as the
/// uniform baseline's documented "no range can be proven").
fn check_signals_finite(plan: &Plan, no_range: bool) -> Result<(), PlanError> {
    let ok = |v: f64| v.is_finite() || (no_range && v == f64::INFINITY);
    for (name, s) in plan.signals() {
        for (what, value) in [("proven bound", s.bound), ("proven error", s.error)] {
            if !ok(value) {
                return Err(PlanError::NonFiniteSignal {
                    signal: name,
                    what,
                    value,
                });
            }
        }
    }
    if !ok(plan.output_error_bound) {
        return Err(PlanError::NonFiniteSignal {
            signal: "u".into(),
            what: "output error bound",
            value: plan.output_error_bound,
        });
    }
    Ok(())
}

fn name_is_multiplied(name: &str) -> bool {
    ["xhat", "psi_xi", "w", "lx", "phi"]
        .iter()
        .any(|p| name.starts_with(p))
}

fn coefficient_report(spec: &Spec, design: &Design, set: &CoefSet, bits: u32) -> CoefficientReport {
    let io = &spec.io;
    let aoq = quantised(&set.ao);
    let ideal_eigs = eigenvalues(&design.Ao);
    let q_eigs = eigenvalues(&aoq);
    let shift = ideal_eigs
        .iter()
        .map(|e| {
            q_eigs
                .iter()
                .map(|f| (e - f).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let dac = io.dac_lsb_v();
    let adc = io.adc_lsb_mm();
    let unfold = |c: &Mat, s: f64| c * s;
    let bo_u = unfold(&quantised(&set.bo_u), 1.0 / dac);
    let bo_y = unfold(&quantised(&set.bo_y), 1.0 / adc);
    let lambda = unfold(&quantised(&set.lambda), dac);
    let f = unfold(&quantised(&set.f), dac);
    let psi = quantised(&set.psi);
    let ideal = design.sampled_closed_loop_radii();
    let quant = avc_design::design::SampledLoop {
        ad: &design.Ad,
        bd: &design.Bd,
        c: &design.plant.C,
        ao: &aoq,
        bo_u: &bo_u,
        bo_y: &bo_y,
        f: &f,
        lambda: &lambda,
        psi: &psi,
    }
    .radii();
    CoefficientReport {
        observer_radius_ideal: spectral_radius(&design.Ao),
        observer_radius_quantised: spectral_radius(&aoq),
        observer_eig_shift: shift,
        closed_loop_radius_quantised: quant,
        closed_loop_radius_ideal: ideal,
        coefficient_bits: bits,
        coefficient_words: 0,
    }
}

impl Plan {
    /// Every coefficient with its name, in the bank's order: ao, bo_u, bo_y, lambda, psi, f, x_i
    /// (each row-major), rho, f_limit.
    pub fn coefficients(&self) -> Vec<(String, &Coef)> {
        let mats: [(&str, &[Vec<Coef>]); 7] = [
            ("ao", &self.ao),
            ("bo_u", &self.bo_u),
            ("bo_y", &self.bo_y),
            ("lambda", &self.lambda),
            ("psi", &self.psi),
            ("f", &self.f),
            ("x_i", &self.x_i),
        ];
        let mut out: Vec<(String, &Coef)> = mats
            .iter()
            .flat_map(|(name, m)| {
                m.iter().enumerate().flat_map(move |(i, row)| {
                    row.iter()
                        .enumerate()
                        .map(move |(j, c)| (format!("{name}[{i}][{j}]"), c))
                })
            })
            .collect();
        out.push(("rho".into(), &self.rho));
        out.extend(
            self.f_limit
                .iter()
                .enumerate()
                .map(|(c, v)| (format!("f_limit[{c}]"), v)),
        );
        out
    }

    /// Every coefficient, mutable, in [`Plan::coefficients`] order.
    pub fn coefficients_mut(&mut self) -> Vec<&mut Coef> {
        let mut out: Vec<&mut Coef> = Vec::new();
        for m in [
            &mut self.ao,
            &mut self.bo_u,
            &mut self.bo_y,
            &mut self.lambda,
            &mut self.psi,
            &mut self.f,
            &mut self.x_i,
        ] {
            out.extend(m.iter_mut().flatten());
        }
        out.push(&mut self.rho);
        out.extend(self.f_limit.iter_mut());
        out
    }

    /// Every signal, mutable, in [`Plan::signals`] order.
    pub fn signals_mut(&mut self) -> Vec<&mut SignalPlan> {
        let mut out: Vec<&mut SignalPlan> = Vec::new();
        for v in [
            &mut self.xhat,
            &mut self.lx,
            &mut self.psi_xi,
            &mut self.phi_psi_xi,
            &mut self.w,
            &mut self.fw,
            &mut self.h_term,
            &mut self.u,
            &mut self.xw,
        ] {
            out.extend(v.iter_mut());
        }
        out.push(&mut self.phi);
        out.push(&mut self.one_minus_phi1);
        out.push(&mut self.quad);
        out
    }

    /// Every signal with its name, in a fixed order (for reports and checks).
    pub fn signals(&self) -> Vec<(String, &SignalPlan)> {
        let groups: [(&str, &[SignalPlan]); 9] = [
            ("xhat", &self.xhat),
            ("lx", &self.lx),
            ("psi_xi", &self.psi_xi),
            ("phi_psi_xi", &self.phi_psi_xi),
            ("w", &self.w),
            ("fw", &self.fw),
            ("h_term", &self.h_term),
            ("u", &self.u),
            ("xw", &self.xw),
        ];
        let mut out: Vec<(String, &SignalPlan)> = groups
            .iter()
            .flat_map(|(prefix, v)| {
                v.iter()
                    .enumerate()
                    .map(move |(i, s)| (format!("{prefix}[{i}]"), s))
            })
            .collect();
        out.push(("phi".into(), &self.phi));
        out.push(("one_minus_phi1".into(), &self.one_minus_phi1));
        out.push(("quad".into(), &self.quad));
        out
    }
}
