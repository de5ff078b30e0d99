//! The audit's own discrete observer (`design.observer = "discrete"`): the DARE by the Riccati difference iteration and Newton–Kleinman, not the design's doubling.
//!
//! The design solves S = DARE(Ad^T, Cbar^T, Wd, Vd) by structured doubling; this module takes
//! the augmented plant's zero-order hold from the audit's double-double exponential, the noise
//! weights from the spec (with the spec's documented defaults), iterates the filter Riccati
//! difference equation S+ = Ad S Ad^T - Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1 Cbar S Ad^T + Wd
//! from Wd until its gain is stabilising and the change is small, then takes Newton–Kleinman
//! steps, each a Stein equation dS - Ac dS Ac^T = R(S) solved by Smith's doubling.
//!
//! The float allowance of every entry is first order: the audit's own forward error (one more
//! Newton correction from its S) plus what a backward-stable f64 solve may leave in S (a residual
//! of `8 N eps` times the equation's terms, carried into S by the Stein operator's inverse,
//! estimated by `||stein(Ac, I)||`), carried through K = Ad S Cbar^T G^-1 (G = Cbar S Cbar^T +
//! Vd) and Ao = Ad - K Cbar with the zero-order hold's own row allowance. The design's S is not
//! read: measuring it against the audit's equation would let the allowance absorb the error.

use crate::audit::{AuditError, ObserverFloat};
use avc_design::linalg::Mat;
use avc_design::Spec;

const EPS: f64 = f64::EPSILON;

/// Riccati difference steps before Newton takes over (each one is a few N^3 products).
const MAX_DIFFERENCE_STEPS: usize = 20_000;

fn abs(m: &Mat) -> Mat {
    m.map(f64::abs)
}

fn spectral_radius(m: &Mat) -> f64 {
    m.clone()
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

/// The filter Riccati equation's pieces at S: (residual R(S), gain K, closed loop Ad - K Cbar).
fn riccati_at(ad: &Mat, cbar: &Mat, wd: &Mat, vd: &Mat, s: &Mat) -> Option<(Mat, Mat, Mat)> {
    let g_inv = (cbar * s * cbar.transpose() + vd).try_inverse()?;
    let k = ad * s * cbar.transpose() * g_inv;
    let next = ad * s * ad.transpose() - &k * cbar * s * ad.transpose() + wd;
    let ac = ad - &k * cbar;
    Some((next - s, k, ac))
}

/// X - Ac X Ac^T = R by Smith's doubling: X = sum_k Ac^k R (Ac^T)^k.
fn stein(ac: &Mat, r: &Mat) -> Option<Mat> {
    let (mut a, mut x) = (ac.clone(), r.clone());
    for _ in 0..64 {
        let add = &a * &x * a.transpose();
        x += &add;
        a = &a * &a;
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        if add.norm() <= EPS * x.norm() && a.norm() <= 1e-12 {
            return Some((&x + x.transpose()) * 0.5);
        }
    }
    None
}

/// One Newton correction of S (the Stein solve of its residual), or None if S is not stabilising.
fn correction(ad: &Mat, cbar: &Mat, wd: &Mat, vd: &Mat, s: &Mat) -> Option<Mat> {
    let (r, _, ac) = riccati_at(ad, cbar, wd, vd, s)?;
    if spectral_radius(&ac) >= 1.0 {
        return None;
    }
    stein(&ac, &((&r + r.transpose()) * 0.5))
}

/// The noise weights the spec asks for (diag W, diag V), with the design's documented defaults.
fn weights(spec: &Spec, n: usize, r: usize, m: usize) -> (Mat, Mat) {
    let d = &spec.design;
    let w = d
        .observer_process_noise
        .clone()
        .unwrap_or_else(|| [vec![1e-4; n], vec![1e-2; r]].concat());
    let v = d
        .observer_measurement_noise
        .clone()
        .unwrap_or_else(|| vec![1e-4; m]);
    (Mat::from_diagonal(&w.into()), Mat::from_diagonal(&v.into()))
}

/// The audit's DARE solution: Riccati difference iteration, then Newton–Kleinman.
fn solve(ad: &Mat, cbar: &Mat, wd: &Mat, vd: &Mat) -> Result<Mat, AuditError> {
    let fail = |why: &str| AuditError::Discrete(why.to_string());
    let mut s = wd.clone();
    for step in 0..MAX_DIFFERENCE_STEPS {
        let (r, _, ac) = riccati_at(ad, cbar, wd, vd, &s)
            .ok_or_else(|| fail("the innovation covariance is singular"))?;
        s += &r;
        s = (&s + s.transpose()) * 0.5;
        // Newton converges from any stabilising S; a small change only saves it steps.
        if step % 16 == 15 && r.norm() <= 1e-6 * s.norm() && spectral_radius(&ac) < 1.0 {
            break;
        }
    }
    let mut last = f64::INFINITY;
    for _ in 0..8 {
        let ds = correction(ad, cbar, wd, vd, &s)
            .ok_or_else(|| fail("the Riccati difference iteration found no stabilising gain"))?;
        let size = ds.norm();
        if size >= last {
            break;
        }
        s += ds;
        last = size;
        if size <= EPS * s.norm() {
            break;
        }
    }
    Ok(s)
}

/// The discrete observer (Ao, Bo_u, Bo_y, their float allowances per row) from the audit's own zero-order
/// hold (Ad, Bd, its row allowance).
pub(crate) fn observer(
    spec: &Spec,
    (ad, bd, zoh_float): (&Mat, &Mat, &[f64]),
    (cbar, n): (&Mat, usize),
) -> Result<(Mat, Mat, Mat, ObserverFloat), AuditError> {
    let nx = ad.nrows();
    let m = cbar.nrows();
    let ts = spec.law.sample_period;
    let (w, v) = weights(spec, n, nx - n, m);
    let (wd, vd) = (w * ts, v / ts);
    let s = solve(ad, cbar, &wd, &vd)?;
    let fail = |why: &str| AuditError::Discrete(why.to_string());
    let own_error = correction(ad, cbar, &wd, &vd, &s)
        .ok_or_else(|| fail("the audit's own S is not stabilising"))?;
    // Any backward-stable f64 solve (the design's included) leaves a residual of a few N eps of
    // the equation's terms; the Stein operator's inverse carries it into S.
    let (_, k, ac) = riccati_at(ad, cbar, &wd, &vd, &s)
        .ok_or_else(|| fail("the innovation covariance is singular"))?;
    let terms = ad.norm().powi(2) * s.norm()
        + s.norm()
        + wd.norm()
        + (&k * cbar * &s * ad.transpose()).norm();
    let backward = 8.0 * nx as f64 * EPS * terms;
    let stein_gain = stein(&ac, &Mat::identity(nx, nx))
        .ok_or_else(|| fail("the Stein operator of the audit's S is singular"))?
        .norm();
    let e_s = abs(&own_error) + Mat::from_element(nx, nx, backward * stein_gain);
    let g_inv = (cbar * &s * cbar.transpose() + &vd)
        .try_inverse()
        .ok_or_else(|| fail("the innovation covariance is singular"))?;
    let k = ad * &s * cbar.transpose() * &g_inv;
    let ao = ad - &k * cbar;
    let e_ad = Mat::from_fn(nx, nx, |i, _| zoh_float[i]);
    let ct_g = abs(&(cbar.transpose() * &g_inv));
    let rounding = 8.0 * nx as f64 * EPS;
    let e_k = &e_ad * abs(&s) * &ct_g
        + (abs(ad) + abs(&k) * abs(cbar)) * &e_s * &ct_g
        + abs(ad) * abs(&s) * &ct_g * rounding;
    let e_ao = &e_ad + &e_k * abs(cbar) + abs(&k) * abs(cbar) * rounding;
    let rows = |e: &Mat| -> Vec<f64> {
        (0..nx)
            .map(|i| e.row(i).iter().copied().fold(zoh_float[i], f64::max))
            .collect()
    };
    let float = ObserverFloat {
        ao: rows(&e_ao),
        bo_u: zoh_float.to_vec(),
        bo_y: rows(&e_k),
    };
    Ok((ao, bd.clone(), k, float))
}
