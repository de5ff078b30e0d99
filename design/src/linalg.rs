//! Dense solvers the design needs: Riccati, Lyapunov, Sylvester, ZOH, each checked by its residual.

use crate::error::DesignError;
use nalgebra::{Complex, DMatrix, DVector};

pub type Mat = DMatrix<f64>;

/// Relative residual below which a computed solution is accepted.
pub const ACCEPT_RESIDUAL: f64 = 1e-9;

/// Frobenius norm.
pub fn fro(m: &Mat) -> f64 {
    m.norm()
}

/// One term of an equation: its value and the product of its factors' norms.
pub type Term = (Mat, f64);

/// The term `sign * f1 * f2 * ...`, with the norm product that bounds its rounding error.
pub fn term(sign: f64, factors: &[&Mat]) -> Term {
    let mut value = factors[0].clone() * sign;
    let mut scale = fro(factors[0]);
    for f in &factors[1..] {
        value *= *f;
        scale *= fro(f);
    }
    (value, scale)
}

/// Normwise backward error of an equation sum(terms) = 0: ||sum|| / sum of the factor-norm products
/// (the standard measure, e.g. ||R|| / (||Q|| + 2 ||A|| ||X|| + ||G|| ||X||^2) for a Riccati equation).
pub fn relative_residual(terms: &[Term]) -> f64 {
    let (rows, cols) = terms[0].0.shape();
    let mut total = Mat::zeros(rows, cols);
    let mut scale = 0.0;
    for (t, s) in terms {
        total += t;
        scale += s;
    }
    if scale == 0.0 {
        0.0
    } else {
        fro(&total) / scale
    }
}

/// Eigenvalues of a real square matrix.
pub fn eigenvalues(m: &Mat) -> Vec<Complex<f64>> {
    let mut e: Vec<Complex<f64>> = m.clone().complex_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    e
}

/// Largest real part of the eigenvalues (continuous-time stability margin).
pub fn spectral_abscissa(m: &Mat) -> f64 {
    eigenvalues(m)
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Largest eigenvalue modulus (discrete-time stability margin).
pub fn spectral_radius(m: &Mat) -> f64 {
    eigenvalues(m).iter().map(|e| e.norm()).fold(0.0, f64::max)
}

/// Kronecker product.
pub fn kron(a: &Mat, b: &Mat) -> Mat {
    let (ar, ac) = a.shape();
    let (br, bc) = b.shape();
    let mut k = Mat::zeros(ar * br, ac * bc);
    for i in 0..ar {
        for j in 0..ac {
            k.view_mut((i * br, j * bc), (br, bc))
                .copy_from(&(b * a[(i, j)]));
        }
    }
    k
}

fn vec_of(m: &Mat) -> DVector<f64> {
    DVector::from_column_slice(m.as_slice())
}

fn unvec(v: &DVector<f64>, rows: usize, cols: usize) -> Mat {
    Mat::from_column_slice(rows, cols, v.as_slice())
}

/// Solves a square linear system with full pivoting, refusing a numerically singular one.
pub fn solve_square(k: &Mat, rhs: &DVector<f64>, what: &str) -> Result<DVector<f64>, DesignError> {
    let svd = k.clone().svd(false, false);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    // NaN singular values must fail too, hence the negated form.
    if smin.is_nan() || smin <= 1e-13 * smax {
        return Err(DesignError::Singular {
            what: what.to_string(),
            detail: format!("smallest singular value {smin:.3e} of {smax:.3e}"),
        });
    }
    let lu = k.clone().full_piv_lu();
    let mut x = lu.solve(rhs).ok_or_else(|| DesignError::Singular {
        what: what.to_string(),
        detail: "LU found a zero pivot".into(),
    })?;
    // One step of iterative refinement: cheap, and it buys the last digits on ill-scaled systems.
    let r = rhs - k * &x;
    if let Some(dx) = lu.solve(&r) {
        x += dx;
    }
    Ok(x)
}

/// Solves the Sylvester equation A X + X B = C by the Kronecker form (sizes here are at most a few dozen unknowns).
pub fn sylvester(a: &Mat, b: &Mat, c: &Mat, what: &str) -> Result<Mat, DesignError> {
    let (n, r) = c.shape();
    let k = kron(&Mat::identity(r, r), a) + kron(&b.transpose(), &Mat::identity(n, n));
    let x = solve_square(&k, &vec_of(c), what)?;
    Ok(unvec(&x, n, r))
}

/// Solves the Lyapunov equation A^T X + X A + Q = 0 and symmetrises the result.
pub fn lyapunov(a: &Mat, q: &Mat, what: &str) -> Result<Mat, DesignError> {
    let x = lyapunov_unchecked(a, q, what)?;
    let at = a.transpose();
    let res = relative_residual(&[term(1.0, &[&at, &x]), term(1.0, &[&x, a]), term(1.0, &[q])]);
    check_residual(what, res)?;
    Ok(x)
}

fn lyapunov_unchecked(a: &Mat, q: &Mat, what: &str) -> Result<Mat, DesignError> {
    let x = sylvester(&a.transpose(), a, &(-q), what)?;
    Ok((&x + x.transpose()) * 0.5)
}

pub fn check_residual(what: &str, residual: f64) -> Result<(), DesignError> {
    if residual.is_finite() && residual <= ACCEPT_RESIDUAL {
        Ok(())
    } else {
        Err(DesignError::Residual {
            what: what.to_string(),
            residual,
        })
    }
}

/// Residual terms of the CARE  A^T X + X A - X G X + Q = 0.
pub fn care_terms(a: &Mat, g: &Mat, q: &Mat, x: &Mat) -> [Term; 4] {
    let at = a.transpose();
    [
        term(1.0, &[&at, x]),
        term(1.0, &[x, a]),
        term(-1.0, &[x, g, x]),
        term(1.0, &[q]),
    ]
}

/// Stabilising solution of the continuous algebraic Riccati equation A^T X + X A - X G X + Q = 0
/// (G, Q symmetric positive semidefinite).
///
/// The matrix sign function of the Hamiltonian (Newton iteration with determinant scaling) gives the
/// stable invariant subspace; Newton-Kleinman steps from that stabilising start polish it. The result
/// is accepted only if A - G X is stable and the relative residual is below [`ACCEPT_RESIDUAL`].
pub fn care(a: &Mat, g: &Mat, q: &Mat, what: &str) -> Result<Mat, DesignError> {
    let n = a.nrows();
    let mut h = Mat::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let no_solution = |detail: String| DesignError::NoStabilisingSolution {
        what: what.to_string(),
        detail,
    };
    let mut z = h.clone();
    let mut converged = false;
    let mut last_change = f64::INFINITY;
    for _ in 0..100 {
        let zinv = z.clone().try_inverse().ok_or_else(|| {
            no_solution("the Hamiltonian has an eigenvalue on the imaginary axis".into())
        })?;
        let det = z.clone().lu().determinant().abs();
        let c = if det.is_finite() && det > 0.0 {
            det.powf(1.0 / (2.0 * n as f64))
        } else {
            1.0
        };
        let next = (&z / c + &zinv * c) * 0.5;
        let change = fro(&(&next - &z)) / fro(&next).max(1.0);
        z = next;
        if !change.is_finite() {
            return Err(no_solution("the sign iteration diverged".into()));
        }
        // Quadratic convergence ends in rounding noise; stop once the change no longer shrinks.
        // Newton-Kleinman below polishes whatever accuracy the sign iteration left.
        if change < 1e-13 || (change < 1e-8 && change >= last_change) {
            converged = true;
            break;
        }
        last_change = change;
    }
    if !converged {
        return Err(no_solution(
            "the matrix sign iteration did not converge (eigenvalues near the imaginary axis)"
                .into(),
        ));
    }
    // (sign(H) + I) [I; X] = 0  =>  [W12; W22 + I] X = -[W11 + I; W21]
    let w11 = z.view((0, 0), (n, n)).into_owned();
    let w12 = z.view((0, n), (n, n)).into_owned();
    let w21 = z.view((n, 0), (n, n)).into_owned();
    let w22 = z.view((n, n), (n, n)).into_owned();
    let mut lhs = Mat::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w22 + Mat::identity(n, n)));
    let mut rhs = Mat::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w11 + Mat::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    let svd = lhs.svd(true, true);
    if svd.singular_values.min() < 1e-12 * svd.singular_values.max() {
        return Err(no_solution(
            "the stable invariant subspace is not a graph (the pair is not stabilisable/detectable)".into(),
        ));
    }
    let mut x = svd
        .solve(&rhs, 0.0)
        .map_err(|e| no_solution(format!("least squares failed: {e}")))?;
    x = (&x + x.transpose()) * 0.5;
    // Newton refinement in correction form: (A - G X)^T dX + dX (A - G X) + R(X) = 0, X += dX.
    // Solving for the correction (not for X itself) keeps the accuracy limited by the residual
    // evaluation rather than by the conditioning of the Lyapunov solve.
    let residual_of = |x: &Mat| -> Mat {
        care_terms(a, g, q, x)
            .iter()
            .fold(Mat::zeros(n, n), |acc, t| acc + &t.0)
    };
    let mut best = relative_residual(&care_terms(a, g, q, &x));
    for _ in 0..8 {
        let ak = a - g * &x;
        if spectral_abscissa(&ak) >= 0.0 {
            return Err(no_solution(
                "the computed solution is not stabilising".into(),
            ));
        }
        let dx = lyapunov_unchecked(&ak, &residual_of(&x), what)?;
        let next = &x + dx;
        let res = relative_residual(&care_terms(a, g, q, &next));
        if res.is_nan() || res >= best {
            break;
        }
        best = res;
        x = next;
    }
    let closed = a - g * &x;
    if spectral_abscissa(&closed) >= 0.0 {
        return Err(no_solution(format!(
            "A - G X has an eigenvalue with real part {:.3e} >= 0",
            spectral_abscissa(&closed)
        )));
    }
    check_residual(what, relative_residual(&care_terms(a, g, q, &x)))?;
    Ok(x)
}

/// exp(M) by scaling and squaring with a Pade approximant (nalgebra's port of Higham's algorithm).
pub fn expm(m: &Mat) -> Mat {
    m.exp()
}

/// Zero-order-hold discretisation over `ts`: returns (exp(A ts), integral_0^ts exp(A s) ds B).
pub fn zoh(a: &Mat, b: &Mat, ts: f64) -> (Mat, Mat) {
    let n = a.nrows();
    let k = b.ncols();
    let mut m = Mat::zeros(n + k, n + k);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * ts));
    m.view_mut((0, n), (n, k)).copy_from(&(b * ts));
    let e = expm(&m);
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, k)).into_owned(),
    )
}

/// Exact discretisation of x' = A x + P xi, xi' = Omega xi over `ts`:
/// returns (exp(A ts), integral_0^ts exp(A (ts - s)) P exp(Omega s) ds, exp(Omega ts)).
pub fn exosystem_discretise(a: &Mat, p: &Mat, omega: &Mat, ts: f64) -> (Mat, Mat, Mat) {
    let n = a.nrows();
    let r = omega.nrows();
    let mut m = Mat::zeros(n + r, n + r);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * ts));
    m.view_mut((0, n), (n, r)).copy_from(&(p * ts));
    m.view_mut((n, n), (r, r)).copy_from(&(omega * ts));
    let e = expm(&m);
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, r)).into_owned(),
        e.view((n, n), (r, r)).into_owned(),
    )
}

/// Smallest singular value over largest of a complex matrix (a rank test that is scale-free).
pub fn complex_rank_margin(m: &DMatrix<Complex<f64>>) -> f64 {
    let sv = m.clone().svd(false, false).singular_values;
    let max = sv.max();
    if max == 0.0 {
        0.0
    } else {
        sv.min() / max
    }
}

pub fn to_complex(m: &Mat) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}

/// Stacks blocks in a grid (rows of blocks, each row's blocks of equal height).
pub fn block(rows: &[&[&Mat]]) -> Mat {
    let heights: Vec<usize> = rows.iter().map(|r| r[0].nrows()).collect();
    let widths: Vec<usize> = rows[0].iter().map(|b| b.ncols()).collect();
    let mut out = Mat::zeros(heights.iter().sum(), widths.iter().sum());
    let mut r0 = 0;
    for (row, h) in rows.iter().zip(&heights) {
        let mut c0 = 0;
        for (b, w) in row.iter().zip(&widths) {
            out.view_mut((r0, c0), (*h, *w)).copy_from(*b);
            c0 += w;
        }
        r0 += h;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn care_scalar_matches_closed_form() {
        // a x + x a - x^2 g + q = 0  =>  x = (a + sqrt(a^2 + g q)) / g
        let a = Mat::from_element(1, 1, 0.3);
        let g = Mat::from_element(1, 1, 2.0);
        let q = Mat::from_element(1, 1, 0.5);
        let x = care(&a, &g, &q, "test").unwrap();
        let exact = (0.3 + (0.09f64 + 1.0).sqrt()) / 2.0;
        assert!((x[(0, 0)] - exact).abs() < 1e-14);
    }

    #[test]
    fn care_refuses_unstabilisable() {
        // unstable mode not reached by the input
        let a = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = Mat::from_row_slice(2, 1, &[0.0, 1.0]);
        let err = care(&a, &(&b * b.transpose()), &Mat::identity(2, 2), "Riccati").unwrap_err();
        assert!(
            matches!(err, DesignError::NoStabilisingSolution { .. }),
            "{err}"
        );
    }

    #[test]
    fn zoh_of_integrator() {
        let a = Mat::zeros(1, 1);
        let b = Mat::from_element(1, 1, 3.0);
        let (ad, bd) = zoh(&a, &b, 0.5);
        assert_eq!(ad[(0, 0)], 1.0);
        assert!((bd[(0, 0)] - 1.5).abs() < 1e-15);
    }
}
