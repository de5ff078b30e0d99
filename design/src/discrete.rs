//! The discrete-time Kalman observer (`design.observer = "discrete"`): the sampled augmented plant, its detectability and the DARE by structured doubling.
//!
//! Convention (issue 22, as SciPy's reference vectors): Abar = [[A, -B Lambda], [0, Omega]],
//! Bbar = [B; 0], Cbar = [C, 0]; Ad, Bd the zero-order hold of (Abar, Bbar) over Ts; Wd = W Ts,
//! Vd = V / Ts; S = DARE(Ad^T, Cbar^T, Wd, Vd), K = Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1; the
//! predictor xhat[k+1] = (Ad - K Cbar) xhat[k] + Bd u[k] + K y[k], which is what the continuous
//! design's zero-order hold gives too (y[k] and u[k] in, xhat[k+1] out), so plan, model and RTL
//! take either unchanged.

use crate::error::{DesignError, Result};
use crate::linalg::{
    complex_rank_margin, eigenvalues, relative_residual, term, to_complex, zoh, Mat, Term,
    ACCEPT_RESIDUAL,
};
use nalgebra::{Complex, DMatrix};

/// The discrete observer and what it was computed from.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct DiscreteObserver {
    /// Zero-order hold of the augmented plant.
    pub Ad: Mat,
    pub Bd: Mat,
    /// Stabilising solution of the filter DARE (the a priori error covariance).
    pub S: Mat,
    /// Predictor gain Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1.
    pub K: Mat,
    /// Normwise backward error of S in the DARE.
    pub residual: f64,
}

impl DiscreteObserver {
    /// Ao = Ad - K Cbar.
    pub fn ao(&self, cbar: &Mat) -> Mat {
        &self.Ad - &self.K * cbar
    }
}

/// Residual terms of the DARE  a^T X a - X - a^T X b (r + b^T X b)^-1 b^T X a + q = 0.
pub fn dare_terms(a: &Mat, b: &Mat, q: &Mat, r: &Mat, x: &Mat) -> Option<[Term; 4]> {
    let at = a.transpose();
    let gain_inv = (r + b.transpose() * x * b).try_inverse()?;
    let xb = at.clone() * x * b;
    let correction = &xb * &gain_inv * xb.transpose();
    // The correction's rounding scales with ||a||^2 ||x||^2 ||b||^2 ||(r + b^T x b)^-1||.
    let scale = (a.norm() * x.norm() * b.norm()).powi(2) * gain_inv.norm();
    Some([
        term(1.0, &[&at, x, a]),
        term(-1.0, &[x]),
        (-correction, scale),
        term(1.0, &[q]),
    ])
}

/// The DARE's relative residual at `x`, infinite if r + b^T x b is singular.
pub fn dare_residual(a: &Mat, b: &Mat, q: &Mat, r: &Mat, x: &Mat) -> f64 {
    dare_terms(a, b, q, r, x).map_or(f64::INFINITY, |t| relative_residual(&t))
}

/// Stabilising solution of the DARE a^T X a - X - a^T X b (r + b^T X b)^-1 b^T X a + q = 0
/// (q symmetric positive semidefinite, r positive definite) by the structured doubling
/// algorithm: A0 = a, G0 = b r^-1 b^T, H0 = q;  A+ = A (I + G H)^-1 A,
/// G+ = G + A (I + G H)^-1 G A^T,  H+ = H + A^T H (I + G H)^-1 A;  H -> X quadratically, at the
/// rate of the closed loop's spectral radius squared per doubling.
pub fn dare(a: &Mat, b: &Mat, q: &Mat, r: &Mat, what: &str) -> Result<Mat> {
    let n = a.nrows();
    let no_solution = |detail: String| DesignError::NoStabilisingSolution {
        what: what.to_string(),
        detail,
    };
    let r_inv = r
        .clone()
        .try_inverse()
        .ok_or_else(|| no_solution("the measurement noise Vd is singular".into()))?;
    let (mut ak, mut gk, mut hk) = (a.clone(), b * r_inv * b.transpose(), q.clone());
    let mut converged = false;
    let mut last_change = f64::INFINITY;
    for _ in 0..64 {
        let w = Mat::identity(n, n) + &gk * &hk;
        let lu = w.lu();
        let w_inv_a = lu
            .solve(&ak)
            .ok_or_else(|| no_solution("I + G H became singular in the doubling".into()))?;
        let w_inv_g = lu
            .solve(&gk)
            .ok_or_else(|| no_solution("I + G H became singular in the doubling".into()))?;
        let a_next = &ak * &w_inv_a;
        let g_next = &gk + &ak * w_inv_g * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w_inv_a;
        let change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        ak = a_next;
        gk = (&g_next + g_next.transpose()) * 0.5;
        hk = (&h_next + h_next.transpose()) * 0.5;
        if !change.is_finite() {
            return Err(no_solution("the doubling diverged".into()));
        }
        // Quadratic convergence ends in rounding noise: stop once the change no longer shrinks.
        if change <= 4.0 * f64::EPSILON || (change < 1e-12 && change >= last_change) {
            converged = true;
            break;
        }
        last_change = change;
    }
    if !converged {
        return Err(no_solution(
            "the structured doubling did not converge in 64 doublings (a mode on the unit circle the output does not see)"
                .into(),
        ));
    }
    let gain_inv = (r + b.transpose() * &hk * b)
        .try_inverse()
        .ok_or_else(|| no_solution("r + b^T X b is singular".into()))?;
    let closed = a - b * gain_inv * b.transpose() * &hk * a;
    let radius = crate::linalg::spectral_radius(&closed);
    if radius >= 1.0 {
        return Err(no_solution(format!(
            "the closed loop has spectral radius {radius:.6} >= 1"
        )));
    }
    let res = dare_residual(a, b, q, r, &hk);
    if !(res.is_finite() && res <= ACCEPT_RESIDUAL) {
        return Err(DesignError::Residual {
            what: what.to_string(),
            residual: res,
        });
    }
    Ok(hk)
}

/// Frequency in Hz of a sampled eigenvalue z = exp(s Ts) (its angle over 2 pi Ts).
fn hertz_of(z: Complex<f64>, ts_s: f64) -> f64 {
    z.im.atan2(z.re).abs() / (2.0 * std::f64::consts::PI * ts_s)
}

/// Discrete PBH test of (Ad, Cbar): every sampled mode on or outside the unit circle must be
/// seen in y. A failure names the sampled mode and the continuous modes of Abar that alias to it.
fn check_detectable(abar: &Mat, ad: &Mat, cbar: &Mat, ts: f64, time_unit_s: f64) -> Result<()> {
    let n = ad.nrows();
    let ts_s = ts * time_unit_s;
    for z in eigenvalues(ad) {
        if z.norm() < 1.0 - 1e-9 {
            continue;
        }
        let mut m = DMatrix::<Complex<f64>>::zeros(n + cbar.nrows(), n);
        m.view_mut((0, 0), (n, n))
            .copy_from(&(to_complex(ad) - DMatrix::identity(n, n) * z));
        m.view_mut((n, 0), (cbar.nrows(), n))
            .copy_from(&to_complex(cbar));
        let margin = complex_rank_margin(&m);
        if margin < 1e-10 {
            let aliases: Vec<String> = eigenvalues(abar)
                .into_iter()
                .filter(|s| ((s * ts).exp() - z).norm() <= 1e-6 * z.norm().max(1.0))
                .map(|s| {
                    format!(
                        "{:.6}{:+.6}i per time unit ({})",
                        s.re,
                        s.im,
                        crate::spec::hertz_text(
                            s.im.abs() / (2.0 * std::f64::consts::PI * time_unit_s)
                        )
                    )
                })
                .collect();
            return Err(DesignError::NotDetectable {
                mode: format!("{:.6}{:+.6}i", z.re, z.im),
                hertz: crate::spec::hertz_text(hertz_of(z, ts_s)),
                sample: crate::spec::hertz_text(1.0 / ts_s),
                aliases: aliases.join(", "),
                margin,
            });
        }
    }
    Ok(())
}

/// Designs the discrete predictor-form Kalman observer of the augmented plant.
pub fn design_observer(
    abar: &Mat,
    bbar: &Mat,
    cbar: &Mat,
    (w, v): (&Mat, &Mat),
    ts: f64,
    time_unit_s: f64,
) -> Result<DiscreteObserver> {
    let (ad, bd) = zoh(abar, bbar, ts);
    check_detectable(abar, &ad, cbar, ts, time_unit_s)?;
    let wd = w * ts;
    let vd = v / ts;
    let what = "the discrete Kalman Riccati equation";
    let adt = ad.transpose();
    let ct = cbar.transpose();
    let s = dare(&adt, &ct, &wd, &vd, what)?;
    let residual = dare_residual(&adt, &ct, &wd, &vd, &s);
    let innovation =
        (cbar * &s * &ct + &vd)
            .try_inverse()
            .ok_or_else(|| DesignError::Singular {
                what: "the innovation covariance Cbar S Cbar^T + Vd".into(),
                detail: "not invertible".into(),
            })?;
    let k = &ad * &s * &ct * innovation;
    Ok(DiscreteObserver {
        Ad: ad,
        Bd: bd,
        S: s,
        K: k,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_dare_matches_closed_form() {
        // a^2 x - x - a^2 x^2 b^2 / (r + b^2 x) + q = 0 with a = 1.2, b = 1, q = 1, r = 1:
        // x^2 - a^2 x - q = 0 (after multiplying out), x = (a^2 + sqrt(a^4 + 4)) / 2.
        let one = |v: f64| Mat::from_element(1, 1, v);
        let x = dare(&one(1.2), &one(1.0), &one(1.0), &one(1.0), "test").unwrap();
        let a2 = 1.44f64;
        let exact = (a2 + (a2 * a2 + 4.0).sqrt()) / 2.0;
        assert!(
            (x[(0, 0)] - exact).abs() < 1e-13,
            "{} vs {exact}",
            x[(0, 0)]
        );
    }
}
