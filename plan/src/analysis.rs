//! Range proofs (peak gain, interval arithmetic) and the fraction-bit error budget that produce a [`Plan`].

use crate::format::{quantise, Format};
use crate::peak_gain::PeakGain;
use crate::realization::{self, Coordinates, Transform};
use crate::{Coef, CoefficientReport, Plan, PlanError, PlanKind, SignalPlan};
use avc_design::linalg::{eigenvalues, spectral_radius, Mat};
use avc_design::spec::LawForm;
use avc_design::{Design, Spec};
use nalgebra::DVector;

const MAX_STEPS: usize = 200_000;

/// Coefficients with the I/O scaling folded in (y in ADC codes, u in DAC codes, states physical):
/// the ideal ones, and the quantised ones the analysis reasons about.
#[derive(Clone)]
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
    /// T of `xhat_phys = T xhat` when the state is not in the design's coordinates.
    map: Option<Mat>,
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
        map: None,
    }
}

/// The folded coefficients in the coordinates of `tr`: the observer on `s = T^-1 xhat` (block
/// diagonal, its zeros exact), the law on the physical estimates `T s`. Everything comes from
/// the ideal basis: quantising the map then only perturbs the estimates the law reads (by half
/// a map LSB), never the observer's dynamics, which masking `Tq^-1 Ao Tq` would.
fn realize(folded: Coefficients, tr: &Transform) -> Coefficients {
    Coefficients {
        ao: tr.state_matrix(&folded.ao),
        bo_u: &tr.t_inv * &folded.bo_u,
        bo_y: &tr.t_inv * &folded.bo_y,
        map: Some(tr.t.clone()),
        ..folded
    }
}

/// Bounds of the observer's inputs: the law emits |u| <= h + f (codes, plus one for the DAC's
/// rounding); the ADC gives any code in its range.
fn input_bounds(spec: &Spec, h_limit: &[f64], f_limit: &[f64]) -> (f64, f64) {
    let u_max: f64 = h_limit
        .iter()
        .zip(f_limit)
        .map(|(h, f)| h + f)
        .fold(0.0, f64::max);
    (u_max.ceil() + 1.0, (1u64 << (spec.io.adc_bits - 1)) as f64)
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
        let map = self.map.as_ref().map(|t| ("map", t));
        for (name, m) in mats.into_iter().chain(map) {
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
    /// Empty in the design's coordinates.
    map: Vec<Vec<Coef>>,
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
            map: folded
                .map
                .as_ref()
                .map_or_else(Vec::new, |t| coef_matrix(t, make)),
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
        if !hw.map.is_empty() || folded.map.is_some() {
            return Err(PlanError::DoesNotFit {
                what: "the observer's coordinates".into(),
                detail: format!(
                    "the hardware keeps its observer state in {} coordinates, fixed in its logic: a new design has its own basis and needs a new bitstream",
                    hw.coordinates.name()
                ),
            });
        }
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
            map: Vec::new(),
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

/// Fraction bits of every signal the error budget trades between. xw_i keeps w_i's fraction
/// bits and quad phi's (they only decide the SI test, which the bound assumes is the same);
/// f_lim_c is narrowed to fw_c's format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Fracs {
    /// observer states
    pub(crate) x: Vec<i32>,
    /// the physical estimates T xhat (empty in the design's coordinates)
    pub(crate) p: Vec<i32>,
    pub(crate) lx: Vec<i32>,
    pub(crate) psi_xi: Vec<i32>,
    pub(crate) phi_psi_xi: Vec<i32>,
    pub(crate) w: Vec<i32>,
    pub(crate) fw: Vec<i32>,
    pub(crate) h_term: Vec<i32>,
    pub(crate) u: Vec<i32>,
    /// phi1, phi2, 1 - phi1 and quad
    pub(crate) phi: i32,
}

impl Fracs {
    /// Every signal at `f` fraction bits, phi at `phi`.
    pub(crate) fn uniform(nx: usize, mapped: bool, n: usize, m: usize, f: i32, phi: i32) -> Fracs {
        Fracs {
            x: vec![f; nx],
            p: vec![f; if mapped { nx } else { 0 }],
            lx: vec![f; m],
            psi_xi: vec![f; n],
            phi_psi_xi: vec![f; n],
            w: vec![f; n],
            fw: vec![f; m],
            h_term: vec![f; m],
            u: vec![f; m],
            phi,
        }
    }

    /// Every trade-able count with the stored words one more bit of it costs.
    fn slots_mut(&mut self) -> Vec<(&mut i32, f64)> {
        let mut out: Vec<(&mut i32, f64)> = Vec::new();
        for v in [
            &mut self.x,
            &mut self.p,
            &mut self.lx,
            &mut self.psi_xi,
            &mut self.phi_psi_xi,
        ] {
            out.extend(v.iter_mut().map(|f| (f, 1.0)));
        }
        out.extend(self.w.iter_mut().map(|f| (f, 2.0)));
        for v in [&mut self.fw, &mut self.h_term, &mut self.u] {
            out.extend(v.iter_mut().map(|f| (f, 1.0)));
        }
        out.push((&mut self.phi, 3.0));
        out
    }

    /// The counts with the slots `ks` of [`Fracs::slots_mut`] changed by `by`, and their cost.
    fn nudged(&self, ks: &[usize], by: i32) -> (Fracs, f64) {
        let mut next = self.clone();
        let mut cost = 0.0;
        {
            let mut slots = next.slots_mut();
            for &k in ks {
                *slots[k].0 += by;
                cost += slots[k].1;
            }
        }
        (next, cost)
    }

    /// The greedy's moves: every slot alone, and every group of signals that one rounding
    /// chain passes through together (the states, the estimates, the law in state units, the
    /// law in DAC codes), since a narrowing only pays once its source has the bits too.
    fn moves(&self) -> Vec<Vec<usize>> {
        let lens = [
            self.x.len(),
            self.p.len(),
            self.lx.len() + self.psi_xi.len() + self.phi_psi_xi.len() + self.w.len(),
            self.fw.len() + self.h_term.len() + self.u.len(),
            1,
        ];
        let total: usize = lens.iter().sum();
        let mut out: Vec<Vec<usize>> = (0..total).map(|k| vec![k]).collect();
        let mut start = 0;
        for len in lens {
            if len > 1 {
                out.push((start..start + len).collect());
            }
            start += len;
        }
        out
    }

    /// The counts in [`Fracs::slots_mut`] order.
    fn values(&self) -> Vec<i32> {
        self.clone()
            .slots_mut()
            .into_iter()
            .map(|(f, _)| *f)
            .collect()
    }

    /// Every count the larger of `self`'s and `other`'s.
    pub(crate) fn max(&self, other: &Fracs) -> Fracs {
        let mut out = self.clone();
        for ((f, _), t) in out.slots_mut().into_iter().zip(other.values()) {
            *f = (*f).max(t);
        }
        out
    }

    /// Every count one more.
    pub(crate) fn widened(&self) -> Fracs {
        let mut out = self.clone();
        for (f, _) in out.slots_mut() {
            *f += 1;
        }
        out
    }
}

/// Bounds and errors of every signal for given fraction bits.
struct Analysis {
    xhat: Vec<(f64, f64)>,
    /// The physical estimates T xhat (the states themselves in the design's coordinates).
    phys: Vec<(f64, f64)>,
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
    /// The physical estimates (zhat, xihat): the states themselves in the design's coordinates.
    phys: Vec<f64>,
    lx: Vec<f64>,
    psi_xi: Vec<f64>,
    w: Vec<f64>,
    fw: Vec<f64>,
    /// Error-filter gain: e_i <= sum_j gain[i][j] * 0.5 lsb_j (the rounding of state j).
    error_gain: Mat,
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
    // Every output row the law needs, in physical coordinates (zhat, xihat), bounded in one
    // replay of the horizon: the physical estimates, lx, psi_xi, w at phi1 = 1, F zhat,
    // F (zhat - Psi xihat).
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
    // The state is T^-1 xhat_phys: a physical row c reads the state through c T, and the
    // state's own bounds are one more block of unit rows.
    let physical = match &q.map {
        Some(t) => &rows * t,
        None => rows,
    };
    let mut rows = Mat::zeros(nx + physical.nrows(), nx);
    rows.view_mut((0, 0), (nx, nx))
        .copy_from(&Mat::identity(nx, nx));
    rows.view_mut((nx, 0), (physical.nrows(), nx))
        .copy_from(&physical);
    let all = pg.bounds(&rows);
    let state = all[..nx].to_vec();
    let all = &all[nx..];
    let phys = all[..nx].to_vec();
    let lx = all[lx0..lx0 + m].to_vec();
    let psi_xi = all[psi0..psi0 + n].to_vec();
    // w_i = zhat_i - phi1 psi_xi_i is convex in phi1 in [0, 1]: the worst case is at an end.
    let w = (0..n).map(|i| phys[i].max(all[w0 + i])).collect();
    let fw = (0..m).map(|c| all[fz0 + c].max(all[fp0 + c])).collect();
    // One source at a time: state j's rounding reaches state i with gain[i][j].
    let mut error_gain = Mat::zeros(nx, nx);
    for j in 0..nx {
        let unit = Mat::from_fn(nx, 1, |i, _| if i == j { 1.0 } else { 0.0 });
        let eg = PeakGain::new(&q.ao, &unit, &[1.0], MAX_STEPS).map_err(|e| {
            PlanError::Unplannable(format!("the error filter of Ao cannot be bounded: {e}"))
        })?;
        error_gain.set_column(j, &DVector::from_vec(eg.state_bounds()));
    }
    Ok(Ranges {
        state,
        phys,
        lx,
        psi_xi,
        w,
        fw,
        error_gain,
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
    fr: &Fracs,
    coef_frac: i32,
    form: LawForm,
    n: usize,
    r: usize,
    m: usize,
) -> Analysis {
    // Every product of a coefficient with a signal has at least coef_frac extra fraction bits,
    // so every sum rounds when narrowed.
    let sum_round = |to: i32| 0.5 * lsb(to);
    let nx = n + r;
    let x_half: Vec<f64> = fr.x.iter().map(|f| 0.5 * lsb(*f)).collect();
    let xhat: Vec<(f64, f64)> = (0..nx)
        .map(|i| {
            let e = abs_row_sum(&rg.error_gain, i, &x_half);
            (rg.state[i] + e, e)
        })
        .collect();
    // The law reads the physical estimates: the states, or narrow(T xhat).
    let (phys, z_frac): (Vec<(f64, f64)>, Vec<i32>) = match &q.map {
        None => (xhat.clone(), fr.x.clone()),
        Some(t) => {
            let x_err: Vec<f64> = xhat.iter().map(|x| x.1).collect();
            let phys = (0..nx)
                .map(|i| {
                    let e = abs_row_sum(t, i, &x_err) + sum_round(fr.p[i]);
                    (rg.phys[i] + e, e)
                })
                .collect();
            (phys, fr.p.clone())
        }
    };
    let xi_err: Vec<f64> = (n..nx).map(|i| phys[i].1).collect();
    let z_err: Vec<f64> = (0..n).map(|i| phys[i].1).collect();
    let phi_err = 0.5 * lsb(fr.phi) / (1.0 - q.rho);
    let lx: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.lambda, c, &xi_err) + sum_round(fr.lx[c]);
            (rg.lx[c] + e, e)
        })
        .collect();
    let psi_xi: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let e = abs_row_sum(&q.psi, i, &xi_err) + sum_round(fr.psi_xi[i]);
            (rg.psi_xi[i] + e, e)
        })
        .collect();
    let phi_psi_xi: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (b, e) = psi_xi[i];
            let e2 = e + b * phi_err + rounding(fr.phi + fr.psi_xi[i], fr.phi_psi_xi[i]);
            (b + phi_err * b + e2, e2)
        })
        .collect();
    let w: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let from = z_frac[i].max(fr.phi_psi_xi[i]);
            let e = z_err[i] + phi_psi_xi[i].1 + rounding(from, fr.w[i]);
            (rg.w[i] + e, e)
        })
        .collect();
    let w_err: Vec<f64> = w.iter().map(|x| x.1).collect();
    let fw: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.f, c, &w_err) + sum_round(fr.fw[c]);
            (rg.fw[c] + e, e)
        })
        .collect();
    let mut h_term = Vec::new();
    let mut u = Vec::new();
    let mut u_error: f64 = 0.0;
    for c in 0..m {
        let flim_err = q.f_limit[c] * phi_err + rounding(coef_frac + fr.phi, fr.fw[c]);
        let fsat = (fw[c].0.min(q.f_limit[c] + flim_err), fw[c].1.max(flim_err));
        let h = q.h_limit[c];
        // h_term + fsat, aligned, narrowed to u (inner) or to the outer clamp's input (outer).
        let sum_rounding = rounding(fr.h_term[c].max(fr.fw[c]), fr.u[c]);
        let (ht, ue, ub) = match form {
            LawForm::Inner => {
                let e = lx[c].1 + h * phi_err + rounding(fr.phi + fr.lx[c], fr.h_term[c]);
                let ue = e + fsat.1 + sum_rounding;
                ((h + e, e), ue, h + e + fsat.0)
            }
            LawForm::Outer => {
                let e = lx[c].1 + lx[c].0 * phi_err + rounding(fr.phi + fr.lx[c], fr.h_term[c]);
                let ue = e + fsat.1 + sum_rounding;
                // u's format holds the sum before the outer clamp narrows it to h.
                ((lx[c].0 + e, e), ue, lx[c].0 + e + fsat.0)
            }
        };
        u_error = u_error.max(ue);
        h_term.push(ht);
        u.push((ub, ue));
    }
    let w_bound: Vec<f64> = w.iter().map(|x| x.0).collect();
    let xw: Vec<f64> = (0..n)
        .map(|i| abs_row_sum(&q.x_i, i, &w_bound) + lsb(fr.w[i]))
        .collect();
    let quad = (0..n).map(|i| w[i].0 * xw[i]).sum::<f64>() + lsb(fr.phi);
    Analysis {
        xhat,
        phys,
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
    let mut fr = Fracs::uniform(n + r, q.map.is_some(), n, m, 0, 8);
    // Every channel's excess over the budget counts: with two channels at the same error, a
    // bit that helps one of them still pays.
    let objective = |fr: &Fracs| -> f64 {
        analyse(q, rg, fr, coef_frac, form, n, r, m)
            .u
            .iter()
            .map(|(_, e)| e.max(budget))
            .sum()
    };
    let slots = fr.slots_mut().len();
    let moves = fr.moves();
    let done = budget * m as f64;
    for _ in 0..MAX_FRAC_STEPS {
        let now = objective(&fr);
        if now <= done {
            return Ok(trimmed(fr, slots, &objective, done));
        }
        // The move that buys the most error reduction per stored bit.
        let mut best: Option<(Fracs, f64)> = None;
        for ks in &moves {
            let (cand, cost) = fr.nudged(ks, 1);
            let gain = (now - objective(&cand)) / cost;
            if best.as_ref().is_none_or(|(_, g)| gain > *g) {
                best = Some((cand, gain));
            }
        }
        match best {
            Some((cand, gain)) if gain > 0.0 => fr = cand,
            _ => break,
        }
    }
    Err(PlanError::Unplannable(format!(
        "no fraction bits within {MAX_FRAC_STEPS} steps meet the output error budget of {budget} LSB"
    )))
}

/// Greedy steps before the fraction bits are given up on.
const MAX_FRAC_STEPS: usize = 4000;

/// `fr` with bits taken back while the budget still holds, the most stored bits first: the
/// greedy's early bits may be worth less once later ones are in.
fn trimmed(mut fr: Fracs, slots: usize, objective: &dyn Fn(&Fracs) -> f64, done: f64) -> Fracs {
    for _ in 0..MAX_FRAC_STEPS {
        let mut best: Option<(Fracs, f64, f64)> = None;
        let counts = fr.values();
        for (k, &count) in counts.iter().enumerate() {
            // Counts stay where the greedy started them: 0, and 8 for phi (the last slot).
            let floor = if k + 1 == slots { 8 } else { 0 };
            if count <= floor {
                continue;
            }
            let (cand, cost) = fr.nudged(&[k], -1);
            let error = objective(&cand);
            let better = best
                .as_ref()
                .is_none_or(|(_, c, e)| cost > *c || (cost == *c && error < *e));
            if error <= done && better {
                best = Some((cand, cost, error));
            }
        }
        match best {
            Some((cand, _, _)) => fr = cand,
            None => break,
        }
    }
    fr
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
            "the observer Ao is unstable (spectral radius {ideal_radius:.6}): no range can be proven; change the observer (design.observer_process_noise, design.observer_measurement_noise, or design.given.L)"
        )));
    }
    let ideal_loop = design.sampled_closed_loop_radii();
    let worst = ideal_loop[0].max(ideal_loop[1]);
    if worst >= 1.0 {
        return Err(PlanError::Unplannable(
            crate::loop_advice::unstable_sampled_loop(spec, design, worst),
        ));
    }
    Ok((folded, ideal_radius))
}

/// The fraction bits of every signal of a plan.
pub(crate) fn fracs_of(p: &Plan) -> Fracs {
    let f = |v: &[SignalPlan]| v.iter().map(|s| s.format.frac()).collect();
    Fracs {
        x: f(&p.xhat),
        p: f(&p.xphys),
        lx: f(&p.lx),
        psi_xi: f(&p.psi_xi),
        phi_psi_xi: f(&p.phi_psi_xi),
        w: f(&p.w),
        fw: f(&p.fw),
        h_term: f(&p.h_term),
        u: f(&p.u),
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
        Coordinates::Design,
    )
}

/// Plans the fixed-point implementation of `design` for the I/O and hardware of `spec`; an
/// analysed plan evaluates every realization `hardware.realization` allows and keeps the
/// cheapest (see [`RealizationChoice`]).
pub fn plan(spec: &Spec, design: &Design, kind: PlanKind) -> Result<Plan, PlanError> {
    match kind {
        PlanKind::OneWord => crate::one_word::one_word(spec, design),
        PlanKind::Uniform => plan_in(spec, design, kind, Coordinates::Design),
        PlanKind::Analysed => crate::choice::choose(spec, design),
    }
}

/// The plan of `design` with its observer state in `coordinates`.
pub(crate) fn plan_in(
    spec: &Spec,
    design: &Design,
    kind: PlanKind,
    coordinates: Coordinates,
) -> Result<Plan, PlanError> {
    let hw = &spec.hardware;
    let (folded, ideal_radius) = preflight(spec, design)?;
    // In another realization every coefficient is derived from the ideal basis (so the modal
    // form is exact and only the map's own words carry its rounding, as a small output error).
    let folded = match coordinates {
        Coordinates::Design => folded,
        Coordinates::Modal | Coordinates::ScaledModal => {
            let refuse = |e: String| {
                PlanError::Unplannable(format!("{} coordinates: {e}", coordinates.name()))
            };
            let mut tr = realization::modal(&folded.ao).map_err(refuse)?;
            if coordinates == Coordinates::ScaledModal {
                let inputs = avc_design::linalg::block(&[&[&folded.bo_u, &folded.bo_y]]);
                let (u, y) = input_bounds(spec, &folded.h_limit, &folded.f_limit);
                let m = design.m();
                let bounds = [vec![u; m], vec![y; m]].concat();
                tr = realization::scaled(tr, &folded.ao, &inputs, &bounds, MAX_STEPS)
                    .map_err(refuse)?;
            }
            realize(folded, &tr)
        }
    };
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
        return build(
            spec,
            design,
            kind,
            &folded,
            set,
            report,
            notes,
            None,
            coordinates,
        );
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
    coordinates: Coordinates,
) -> Result<Plan, PlanError> {
    let (n, m, r) = (design.n(), design.m(), design.r());
    let io = &spec.io;
    let hw = &spec.hardware;
    let CoefSet {
        ao,
        bo_u,
        bo_y,
        map,
        lambda,
        psi,
        f,
        x_i,
        rho,
        f_limit,
    } = set;
    let coef_frac = [&bo_u, &bo_y, &map, &lambda, &psi, &f, &ao]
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
        map: (!map.is_empty()).then(|| quantised(&map)),
    };
    let (u_applied_max, y_max) = input_bounds(spec, &q.h_limit, &q.f_limit);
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
                phys: inf(n + r),
                lx: inf(m),
                psi_xi: inf(n),
                w: inf(n),
                fw: inf(m),
                error_gain: Mat::from_element(n + r, n + r, f64::INFINITY),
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
        (PlanKind::Uniform, _) => Fracs::uniform(n + r, false, n, m, 16, 16),
    };
    let a = analyse(&q, &rg, &fr, coef_frac, spec.law.form, n, r, m);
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
    let sigs = |v: &[(f64, f64)], fracs: &[i32]| -> Vec<SignalPlan> {
        v.iter()
            .zip(fracs)
            .map(|((b, e), f)| sig(*b, *e, *f))
            .collect()
    };
    let u_plans = sigs(&a.u, &fr.u);
    let lx = sigs(&a.lx, &fr.lx);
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
        coordinates,
        xphys: if map.is_empty() {
            Vec::new()
        } else {
            sigs(&a.phys, &fr.p)
        },
        map,
        realization: None,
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
        xhat: sigs(&a.xhat, &fr.x),
        one_minus_phi1: phi.clone(),
        phi,
        lx,
        psi_xi: sigs(&a.psi_xi, &fr.psi_xi),
        phi_psi_xi: sigs(&a.phi_psi_xi, &fr.phi_psi_xi),
        w: sigs(&a.w, &fr.w),
        // fw's format also holds f_lim = f_limit * phi2, the clamp's limit.
        fw: a
            .fw
            .iter()
            .zip(&q.f_limit)
            .zip(&fr.fw)
            .map(|(((b, e), fl), f)| sig(b.max(fl + a.phi_err * fl + lsb(*f)), *e, *f))
            .collect(),
        h_term: sigs(&a.h_term, &fr.h_term),
        u: u_plans,
        xw: a
            .xw
            .iter()
            .zip(&fr.w)
            .map(|(b, f)| sig(*b, 0.0, *f))
            .collect(),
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
    let gain_rows: Vec<f64> = rg.error_gain.row_iter().map(|r| r.sum()).collect();
    let groups: [(&str, &'static str, &[f64]); 7] = [
        ("xhat", "proven bound", &rg.state),
        ("xphys", "proven bound", &rg.phys),
        ("lx", "proven bound", &rg.lx),
        ("psi_xi", "proven bound", &rg.psi_xi),
        ("w", "proven bound", &rg.w),
        ("fw", "proven bound", &rg.fw),
        ("xhat", "error gain", &gain_rows),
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
    ["xhat", "xphys", "psi_xi", "w", "lx", "phi"]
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
    let mut bo_u = unfold(&quantised(&set.bo_u), 1.0 / dac);
    let mut bo_y = unfold(&quantised(&set.bo_y), 1.0 / adc);
    // The loop in the physical coordinates the law acts in: (T A T^-1, T B) with the quantised
    // T has the eigenvalues of the realized loop.
    let mut ao_loop = aoq.clone();
    let mut invertible = true;
    if !set.map.is_empty() {
        let tq = quantised(&set.map);
        match tq.clone().try_inverse() {
            Some(tq_inv) => {
                ao_loop = &tq * &aoq * tq_inv;
                bo_u = &tq * bo_u;
                bo_y = &tq * bo_y;
            }
            None => invertible = false,
        }
    }
    let lambda = unfold(&quantised(&set.lambda), dac);
    let f = unfold(&quantised(&set.f), dac);
    let psi = quantised(&set.psi);
    let ideal = design.sampled_closed_loop_radii();
    let quant = if !invertible {
        // A singular quantised map loses a direction of the estimate: no loop to speak of.
        [f64::INFINITY; 2]
    } else {
        avc_design::design::SampledLoop {
            ad: &design.Ad,
            bd: &design.Bd,
            c: &design.plant.C,
            ao: &ao_loop,
            bo_u: &bo_u,
            bo_y: &bo_y,
            f: &f,
            lambda: &lambda,
            psi: &psi,
        }
        .radii()
    };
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
    /// Every coefficient with its name, in the bank's order: ao, bo_u, bo_y, map (only outside
    /// the design's coordinates), lambda, psi, f, x_i (each row-major), rho, f_limit.
    pub fn coefficients(&self) -> Vec<(String, &Coef)> {
        let mats: [(&str, &[Vec<Coef>]); 8] = [
            ("ao", &self.ao),
            ("bo_u", &self.bo_u),
            ("bo_y", &self.bo_y),
            ("map", &self.map),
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
            &mut self.map,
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
            &mut self.xphys,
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
        let groups: [(&str, &[SignalPlan]); 10] = [
            ("xhat", &self.xhat),
            ("xphys", &self.xphys),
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
