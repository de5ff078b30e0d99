//! The coordinates the observer state can be kept in: the design's, real modal (block-diagonal) and modal with every state scaled to a unit peak bound.
//!
//! A realization is a similarity `xhat = T s`: the hardware updates `s` with `T^-1 Ao T`,
//! `T^-1 Bo`, and maps it back to the physical estimates (zhat, xihat) with `T` for the law. The
//! design's coordinates are `T = I` and need no map. In modal coordinates `T^-1 Ao T` is block
//! diagonal (a 1 x 1 block per real eigenvalue, a 2 x 2 `[[a, b], [-b, a]]` per complex pair), so
//! the update has 2 products per state instead of `n + r` and each coefficient is a pole's own
//! real or imaginary part, which moves that pole by at most its own quantisation step.

use crate::peak_gain::PeakGain;
use avc_design::linalg::{eigenvalues, Mat};
use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Which coordinates the observer state is kept in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordinates {
    /// The design's state coordinates (`T = I`): no map back.
    Design,
    /// Real modal: unit-norm eigenvectors, each complex pair rotated so its real and imaginary
    /// parts are orthogonal.
    Modal,
    /// Modal, each state scaled so that its proven peak bound is 1.
    ScaledModal,
}

impl Coordinates {
    pub fn name(self) -> &'static str {
        match self {
            Coordinates::Design => "design",
            Coordinates::Modal => "modal",
            Coordinates::ScaledModal => "scaled_modal",
        }
    }
}

/// Largest condition number of `T` accepted: beyond it the map back amplifies the state
/// rounding more than any modal saving can pay for (a near-defective observer).
const MAX_CONDITION: f64 = 1e6;

/// A similarity transform `xhat = t s` with the block-diagonal pattern it produces.
pub struct Transform {
    pub t: Mat,
    pub t_inv: Mat,
    /// `mask[(i, j)]` is false where `t_inv * ao * t` is structurally zero.
    pub mask: DMatrix<bool>,
}

impl Transform {
    /// The observer matrix in the new coordinates: `t_inv * ao * t`, its entries outside the
    /// blocks exactly zero.
    pub fn state_matrix(&self, ao: &Mat) -> Mat {
        let full = &self.t_inv * ao * &self.t;
        Mat::from_fn(full.nrows(), full.ncols(), |i, j| {
            if self.mask[(i, j)] {
                full[(i, j)]
            } else {
                0.0
            }
        })
    }
}

/// A (near-)null vector of `ao - lambda I` by inverse iteration in complex arithmetic.
fn eigenvector(ao: &Mat, lambda: Complex<f64>) -> Result<DVector<Complex<f64>>, String> {
    let n = ao.nrows();
    let scale = 1.0 + lambda.norm();
    // A shift just off the eigenvalue keeps the LU regular; two steps converge to rounding.
    let shift = lambda + Complex::new(1e-10 * scale, 1e-10 * scale);
    let m = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j {
            shift
        } else {
            Complex::new(0.0, 0.0)
        };
        Complex::new(ao[(i, j)], 0.0) - d
    });
    let lu = m.lu();
    let mut v = DVector::from_fn(n, |i, _| {
        Complex::new(1.0 + i as f64 * 0.37, 0.11 * i as f64)
    });
    for _ in 0..3 {
        v = lu
            .solve(&v)
            .ok_or_else(|| format!("ao - ({lambda:.6}) I is singular to working precision"))?;
        let norm = v.norm();
        if !norm.is_finite() || norm == 0.0 {
            return Err(format!(
                "the eigenvector of {lambda:.6} did not converge (norm {norm:e})"
            ));
        }
        v /= Complex::new(norm, 0.0);
    }
    Ok(v)
}

/// +1 or -1: the sign that makes the largest-magnitude entry of `v` positive (the convention
/// that fixes a mode's sign, so that an independent recomputation finds the same basis).
fn orientation(v: &DVector<f64>) -> f64 {
    let largest = v
        .iter()
        .copied()
        .fold(0.0, |a: f64, x| if x.abs() > a.abs() { x } else { a });
    if largest < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// The real modal transform of `ao`: unit-norm eigenvector columns, a complex pair as its
/// real and imaginary parts rotated orthogonal (the real part the longer), each mode's sign
/// making its largest entry (a pair: of its real part) positive, modes ordered by |arg| then
/// magnitude.
pub fn modal(ao: &Mat) -> Result<Transform, String> {
    let n = ao.nrows();
    let scale = ao.norm().max(f64::MIN_POSITIVE);
    let mut eigs: Vec<Complex<f64>> = eigenvalues(ao)
        .into_iter()
        .filter(|e| e.im >= -1e-12 * scale)
        .collect();
    eigs.sort_by(|a, b| {
        a.arg()
            .abs()
            .total_cmp(&b.arg().abs())
            .then(a.norm().total_cmp(&b.norm()))
    });
    let mut cols: Vec<DVector<f64>> = Vec::with_capacity(n);
    let mut blocks: Vec<usize> = Vec::with_capacity(n);
    for (k, &lambda) in eigs.iter().enumerate() {
        let v = eigenvector(ao, lambda)?;
        if lambda.im.abs() <= 1e-12 * scale {
            // A real eigenvalue's vector is real up to a phase: rotate it onto the real axis.
            let pivot = v.iter().copied().fold(Complex::new(0.0, 0.0), |a, c| {
                if c.norm() > a.norm() {
                    c
                } else {
                    a
                }
            });
            let phase = pivot.conj() / pivot.norm();
            let real = DVector::from_fn(n, |i, _| (v[i] * phase).re);
            let real = &real / real.norm();
            let sign = orientation(&real);
            cols.push(real * sign);
            blocks.push(k);
        } else {
            let vr = DVector::from_fn(n, |i, _| v[i].re);
            let vi = DVector::from_fn(n, |i, _| v[i].im);
            // Rotate by e^{i theta} so that the real and imaginary parts are orthogonal.
            let theta = 0.5 * (-2.0 * vr.dot(&vi)).atan2(vr.norm_squared() - vi.norm_squared());
            let (s, c) = theta.sin_cos();
            let r = &vr * c - &vi * s;
            let i = &vr * s + &vi * c;
            let norm = (r.norm_squared() + i.norm_squared()).sqrt();
            let sign = orientation(&r) / norm;
            cols.push(r * sign);
            cols.push(i * sign);
            blocks.push(k);
            blocks.push(k);
        }
    }
    if cols.len() != n {
        return Err(format!(
            "found {} modal directions for {n} states (repeated eigenvalues)",
            cols.len()
        ));
    }
    let t = Mat::from_fn(n, n, |i, j| cols[j][i]);
    let t_inv = t
        .clone()
        .try_inverse()
        .ok_or("the eigenvector matrix is singular (a defective observer)")?;
    let condition = t.norm() * t_inv.norm();
    if !condition.is_finite() || condition > MAX_CONDITION {
        return Err(format!(
            "the eigenvector matrix has condition number {condition:.3e} (> {MAX_CONDITION:e}): the observer is near-defective"
        ));
    }
    let mask = DMatrix::from_fn(n, n, |i, j| blocks[i] == blocks[j]);
    let tr = Transform { t, t_inv, mask };
    // The similarity must really be block diagonal: what the mask drops must be rounding.
    let full = &tr.t_inv * ao * &tr.t;
    let dropped = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !tr.mask[(i, j)])
        .map(|(i, j)| full[(i, j)].abs())
        .fold(0.0, f64::max);
    if dropped > 1e-8 * scale * condition {
        return Err(format!(
            "the modal form is not block diagonal (an off-block entry of {dropped:.3e})"
        ));
    }
    Ok(tr)
}

/// `tr` with every state scaled so that its peak bound, driven by the inputs within `bounds`,
/// is 1 (the block pattern is kept: a scaled 2 x 2 block is still a 2 x 2 block).
pub fn scaled(
    tr: Transform,
    ao: &Mat,
    inputs: &Mat,
    bounds: &[f64],
    max_steps: usize,
) -> Result<Transform, String> {
    let a = tr.state_matrix(ao);
    let b = &tr.t_inv * inputs;
    let pg = PeakGain::new(&a, &b, bounds, max_steps)
        .map_err(|e| format!("the modal observer's peak gain cannot be bounded: {e}"))?;
    let peaks = pg.state_bounds();
    if let Some(p) = peaks.iter().find(|p| !(p.is_finite() && **p > 0.0)) {
        return Err(format!(
            "a modal state has peak bound {p:e}: it cannot be scaled"
        ));
    }
    let n = ao.nrows();
    // s = D s' with D = diag(peaks): s' has unit bound; T' = T D, T'^-1 = D^-1 T^-1.
    let t = Mat::from_fn(n, n, |i, j| tr.t[(i, j)] * peaks[j]);
    let t_inv = Mat::from_fn(n, n, |i, j| tr.t_inv[(i, j)] / peaks[i]);
    Ok(Transform {
        t,
        t_inv,
        mask: tr.mask,
    })
}
