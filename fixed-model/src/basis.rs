//! The audit's own recomputation of a realization's ideal basis (real modal, scaled modal), by other algorithms than the plan's and to the conventions its crate docs state.
//!
//! The plan finds eigenvectors by inverse iteration and peak bounds with its tail-bounded peak
//! gain; here an eigenvector is the right singular vector of `Ao - lambda I` for its smallest
//! singular value, and a peak bound is the impulse response's l1 norm summed until it stops
//! changing. The conventions are the plan's: modes ordered by |arg lambda| then |lambda|; a real
//! mode a unit vector; a complex pair (Im lambda > 0) as the real and imaginary parts of a
//! unit-norm eigenvector rotated so that they are orthogonal and the real part is the longer;
//! a mode's sign makes its largest entry (a pair: of its real part) positive; scaled modal
//! multiplies each column by its state's peak bound.

use avc_design::linalg::Mat;
use avc_plan::Coordinates;
use nalgebra::{Complex, DMatrix, DVector};

/// Steps after which a peak-gain sum is given up on (the plan's own limit).
const MAX_STEPS: usize = 200_000;

/// The ideal basis `T = modal * diag(scale)`, kept as its two factors so that the diagonal
/// scaling, exact in floating point, is not charged the float error of the unscaled basis's
/// inverse.
pub struct Basis {
    /// Unit-norm modal columns.
    pub modal: Mat,
    /// Each column's scale: its state's peak bound (scaled modal), 1 (modal).
    pub scale: Vec<f64>,
    /// The eigenvectors' float error, absolute, per entry of `modal`.
    pub float: Mat,
    /// The relative error of each column's scale (scaled modal: the plan's peak gains carry a
    /// 1e-9 float margin and a tail bound; 1e-8 allows both), 0 for plain modal. A column scale
    /// error moves `map[i][j]` by it, `ao[i][j]` by twice it and `bo[i][c]` by it, relatively.
    pub scale_relative: f64,
    /// `(first column, size)` of every mode: the diagonal blocks of the modal form.
    pub blocks: Vec<(usize, usize)>,
}

/// Every mode of `ao` (eigenvalue, Im >= 0), in the plan's order.
fn modes(ao: &Mat) -> Vec<Complex<f64>> {
    let scale = ao.norm().max(f64::MIN_POSITIVE);
    let mut eigs: Vec<Complex<f64>> = ao
        .clone()
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|e| e.im >= -1e-12 * scale)
        .collect();
    eigs.sort_by(|a, b| {
        a.arg()
            .abs()
            .total_cmp(&b.arg().abs())
            .then(a.norm().total_cmp(&b.norm()))
    });
    eigs
}

/// The right singular vector of `ao - lambda I` for its smallest singular value.
fn null_vector(ao: &Mat, lambda: Complex<f64>) -> Option<DVector<Complex<f64>>> {
    let n = ao.nrows();
    let m = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(ao[(i, j)], 0.0)
            - if i == j {
                lambda
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let svd = m.svd(false, true);
    let v_t = svd.v_t?;
    let k = (0..n).min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))?;
    // Row k of V^H is the conjugate of the k-th right singular vector.
    Some(DVector::from_fn(n, |i, _| v_t[(k, i)].conj()))
}

/// The l1 norm of each state's impulse response of `x+ = a x + b v`, `|v_c| <= bounds[c]`.
fn peak_bounds(a: &Mat, b: &Mat, bounds: &[f64]) -> Option<Vec<f64>> {
    let n = a.nrows();
    let mut response = Mat::from_fn(n, b.ncols(), |i, c| b[(i, c)] * bounds[c]);
    let mut sum = vec![0.0; n];
    for _ in 0..MAX_STEPS {
        let mut largest_share: f64 = 0.0;
        for (i, s) in sum.iter_mut().enumerate() {
            let step: f64 = response.row(i).iter().map(|x| x.abs()).sum();
            *s += step;
            if *s > 0.0 {
                largest_share = largest_share.max(step / *s);
            }
        }
        // Stop once a step adds less than a part in 10^17 to every state's sum.
        if largest_share < 1e-17 {
            return Some(sum);
        }
        response = a * response;
    }
    None
}

/// +1 or -1: the sign that makes the largest-magnitude entry of `v` positive.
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

/// The basis of `coordinates` for the observer `ao` with inputs `inputs` (bounded by
/// `bounds`). None in the design's coordinates or when the recomputation fails (a repeated
/// eigenvalue, a sum that does not settle).
pub fn ideal_basis(
    coordinates: Coordinates,
    ao: &Mat,
    inputs: &Mat,
    bounds: &[f64],
) -> Option<Basis> {
    if coordinates == Coordinates::Design {
        return None;
    }
    let n = ao.nrows();
    let scale = ao.norm().max(f64::MIN_POSITIVE);
    let eigs = modes(ao);
    let mut cols: Vec<DVector<f64>> = Vec::with_capacity(n);
    let mut blocks = Vec::new();
    let mut sensitivity = Vec::with_capacity(n);
    for (k, &lambda) in eigs.iter().enumerate() {
        let v = null_vector(ao, lambda)?;
        // An eigenvector's error is at most its residual over the distance to the next mode
        // (twice, for the non-normal part), the residual counted with the float error of
        // computing it.
        let residual = {
            let cv = DVector::from_fn(n, |i, _| {
                (0..n)
                    .map(|j| Complex::new(ao[(i, j)], 0.0) * v[j])
                    .fold(Complex::new(0.0, 0.0), |a, b| a + b)
                    - lambda * v[i]
            });
            cv.norm() / v.norm() + n as f64 * f64::EPSILON * scale
        };
        let gap = eigs
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, e)| (e - lambda).norm().min((e.conj() - lambda).norm()))
            .chain((lambda.im > 1e-12 * scale).then_some(2.0 * lambda.im))
            .fold(f64::INFINITY, f64::min);
        let err = 2.0 * residual / gap.max(f64::MIN_POSITIVE);
        let start = cols.len();
        if lambda.im.abs() <= 1e-12 * scale {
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
            blocks.push((start, 1));
            sensitivity.push(err);
        } else {
            let vr = DVector::from_fn(n, |i, _| v[i].re);
            let vi = DVector::from_fn(n, |i, _| v[i].im);
            let theta = 0.5 * (-2.0 * vr.dot(&vi)).atan2(vr.norm_squared() - vi.norm_squared());
            let (s, c) = theta.sin_cos();
            let r = &vr * c - &vi * s;
            let i = &vr * s + &vi * c;
            let norm = (r.norm_squared() + i.norm_squared()).sqrt();
            let (r, i) = (r / norm, i / norm);
            let sign = orientation(&r);
            cols.push(r * sign);
            cols.push(i * sign);
            blocks.push((start, 2));
            sensitivity.extend([err, err]);
        }
    }
    if cols.len() != n {
        return None;
    }
    let t = Mat::from_fn(n, n, |i, j| cols[j][i]);
    let mut scale = vec![1.0; n];
    let mut scale_relative = 0.0;
    if coordinates == Coordinates::ScaledModal {
        let t_inv = t.clone().try_inverse()?;
        let a = &t_inv * ao * &t;
        let a = Mat::from_fn(n, n, |i, j| {
            let same = blocks
                .iter()
                .any(|&(s, k)| (s..s + k).contains(&i) && (s..s + k).contains(&j));
            if same {
                a[(i, j)]
            } else {
                0.0
            }
        });
        let peaks = peak_bounds(&a, &(&t_inv * inputs), bounds)?;
        if peaks.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
            return None;
        }
        scale = peaks;
        scale_relative = 1e-8;
    }
    let float = Mat::from_fn(n, n, |_, j| sensitivity[j] * t.column(j).amax());
    Some(Basis {
        modal: t,
        scale,
        float,
        scale_relative,
        blocks,
    })
}
