//! The coefficients as the hardware sees them: folded with the I/O scaling, realized, quantised into their words.

use crate::format::{quantise, Format};
use crate::realization::Transform;
use crate::{Coef, Plan, PlanError};
use avc_design::linalg::Mat;
use avc_design::{Design, Spec};

/// Coefficients with the I/O scaling folded in (y in ADC codes, u in DAC codes, states physical):
/// the ideal ones, and the quantised ones the analysis reasons about.
#[derive(Clone)]
pub(crate) struct Coefficients {
    pub(crate) ao: Mat,
    pub(crate) bo_u: Mat,
    pub(crate) bo_y: Mat,
    pub(crate) lambda: Mat,
    pub(crate) psi: Mat,
    pub(crate) f: Mat,
    pub(crate) x_i: Mat,
    pub(crate) rho: f64,
    pub(crate) f_limit: Vec<f64>,
    pub(crate) h_limit: Vec<f64>,
    /// T of `xhat_phys = T xhat` when the state is not in the design's coordinates.
    pub(crate) map: Option<Mat>,
}

pub(crate) fn fold(spec: &Spec, d: &Design) -> Coefficients {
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
pub(crate) fn realize(folded: Coefficients, tr: &Transform) -> Coefficients {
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
pub(crate) fn input_bounds(spec: &Spec, h_limit: &[f64], f_limit: &[f64]) -> (f64, f64) {
    let u_max: f64 = h_limit
        .iter()
        .zip(f_limit)
        .map(|(h, f)| h + f)
        .fold(0.0, f64::max);
    (u_max.ceil() + 1.0, (1u64 << (spec.io.adc_bits - 1)) as f64)
}

impl Coefficients {
    /// Every folded coefficient must be finite before it is quantised.
    pub(crate) fn check_finite(&self) -> Result<(), PlanError> {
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

pub(crate) fn coef_in(value: f64, format: Format) -> Coef {
    Coef {
        value,
        format,
        raw: quantise(value, format) as i64,
    }
}

pub(crate) fn coef_matrix(m: &Mat, make: &dyn Fn(f64) -> Coef) -> Vec<Vec<Coef>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| make(m[(i, j)])).collect())
        .collect()
}

pub(crate) fn quantised(c: &[Vec<Coef>]) -> Mat {
    Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j].quantised())
}

/// One design's quantised coefficients, in the order of [`Plan::coefficients`].
pub(crate) struct CoefSet {
    pub(crate) ao: Vec<Vec<Coef>>,
    pub(crate) bo_u: Vec<Vec<Coef>>,
    pub(crate) bo_y: Vec<Vec<Coef>>,
    /// Empty in the design's coordinates.
    pub(crate) map: Vec<Vec<Coef>>,
    pub(crate) lambda: Vec<Vec<Coef>>,
    pub(crate) psi: Vec<Vec<Coef>>,
    pub(crate) f: Vec<Vec<Coef>>,
    pub(crate) x_i: Vec<Vec<Coef>>,
    pub(crate) rho: Coef,
    pub(crate) f_limit: Vec<Coef>,
}

impl CoefSet {
    /// Every coefficient quantised by `make` (its format chosen from its value).
    pub(crate) fn make(folded: &Coefficients, make: &dyn Fn(f64) -> Coef) -> CoefSet {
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
    pub(crate) fn in_formats_of(folded: &Coefficients, hw: &Plan) -> Result<CoefSet, PlanError> {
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
