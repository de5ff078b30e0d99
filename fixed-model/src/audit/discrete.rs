//! The audit's own discrete observer (`design.observer = "discrete"`): the DARE by the Riccati difference iteration and Newton–Kleinman, not the design's doubling.
//!
//! The design solves S = DARE(Ad^T, Cbar^T, Wd, Vd) by structured doubling; this module takes
//! the augmented plant's zero-order hold from the audit's double-double exponential, the noise
//! weights from the spec (with the spec's documented defaults), iterates the filter Riccati
//! difference equation S+ = Ad S Ad^T - Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1 Cbar S Ad^T + Wd
//! from Wd until its gain is stabilising and the change is small, then takes Newton–Kleinman
//! steps, each a Stein equation dS - Ac dS Ac^T = R(S) solved by Smith's doubling.
//!
//! S is then refined in double-double (Hewer's iteration, the residual evaluated in
//! double-double), so the audit's own Ao, K carry no float error worth counting; the design's
//! words come from an f64 solve, and each is allowed four times the distance of the audit's own
//! f64 solve from the refined one (what double precision reaches on this equation: the DARE's
//! conditioning grows as the observer's radius nears 1), plus the zero-order hold's row error.

use super::{AuditError, ObserverFloat};
use crate::dd::{Dd, DdMat};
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

/// S refined in double-double by Hewer's iteration in correction form: with K = K(S) in f64,
/// the residual R = Ac S Ac^T + K Vd K^T + Wd - S (Ac = Ad - K Cbar) is evaluated in
/// double-double (it is stationary in K, so K's own rounding enters at second order only), and
/// the Stein correction dS - Ac dS Ac^T = R is solved in f64.
fn refine(
    ad: &DdMat,
    cbar: &Mat,
    (wd, vd): (&DdMat, &DdMat),
    start: &Mat,
) -> Result<DdMat, AuditError> {
    let fail = |why: &str| AuditError::Discrete(why.to_string());
    let c = DdMat::of(cbar);
    let mut s = DdMat::of(start);
    for _ in 0..6 {
        let k =
            gain(ad, &c, vd, &s).ok_or_else(|| fail("the innovation covariance is singular"))?;
        let kd = DdMat::of(&k);
        let ac = ad.add(&kd.mul(&c), -1.0);
        let r = ac
            .mul(&s)
            .mul(&ac.transpose())
            .add(&kd.mul(vd).mul(&kd.transpose()), 1.0)
            .add(wd, 1.0)
            .add(&s, -1.0);
        let r = r.to_mat();
        let ds = stein(&ac.to_mat(), &((&r + r.transpose()) * 0.5))
            .ok_or_else(|| fail("the refined S is not stabilising"))?;
        s = s.add(&DdMat::of(&ds), 1.0);
        if ds.norm() <= 1e-30 * s.to_mat().norm() {
            break;
        }
    }
    Ok(s)
}

/// K = Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1 from double-double factors (the m x m solve in f64).
fn gain(ad: &DdMat, c: &DdMat, vd: &DdMat, s: &DdMat) -> Option<Mat> {
    let sc = s.mul(&c.transpose());
    let m = ad.mul(&sc).to_mat();
    let g = c.mul(&sc).add(vd, 1.0).to_mat();
    Some(m * g.try_inverse()?)
}

/// The discrete observer (Ao, Bo_u, Bo_y, their float allowances per row) from the audit's own
/// double-double exponential `e` of the augmented plant (Ad, Bd in its top rows; `zoh_float` its
/// row allowance).
pub(crate) fn observer(
    spec: &Spec,
    e: &DdMat,
    zoh_float: &[f64],
    (cbar, n): (&Mat, usize),
) -> Result<(Mat, Mat, Mat, ObserverFloat), AuditError> {
    let fail = |why: &str| AuditError::Discrete(why.to_string());
    let m = cbar.nrows();
    let nx = cbar.ncols();
    let ts = spec.law.sample_period;
    let (w, v) = weights(spec, n, nx - n, m);
    let ad_dd = e.block(0, 0, nx, nx);
    let ad = ad_dd.to_mat();
    let bd = e.block(0, nx, nx, m).to_mat();
    // The f64 solve: what a careful double-precision design reaches on this equation.
    let s_f64 = solve(&ad, cbar, &(&w * ts), &(&v / ts))?;
    let k_f64 = riccati_at(&ad, cbar, &(&w * ts), &(&v / ts), &s_f64)
        .ok_or_else(|| fail("the innovation covariance is singular"))?
        .1;
    // Wd = W Ts, Vd = V / Ts exactly (double-double), then S to double-double accuracy.
    let diag = |v: &Mat, f: &dyn Fn(f64) -> Dd| {
        let mut out = DdMat::zeros(v.nrows(), v.ncols());
        for i in 0..v.nrows() {
            out.set(i, i, f(v[(i, i)]));
        }
        out
    };
    let wd = diag(&w, &|x| Dd::two_prod(x, ts));
    let vd = diag(&v, &|x| Dd::of(x).div_f64(ts));
    let s = refine(&ad_dd, cbar, (&wd, &vd), &s_f64)?;
    let c = DdMat::of(cbar);
    let k =
        gain(&ad_dd, &c, &vd, &s).ok_or_else(|| fail("the innovation covariance is singular"))?;
    let ao = ad_dd.add(&DdMat::of(&k).mul(&c), -1.0).to_mat();
    // The design's words come from an f64 solve: allowed four times the distance of the audit's
    // own f64 solve from the refined one, plus the last K's rounding and the hold's row error.
    let rounding = 8.0 * nx as f64 * EPS;
    let e_k = (&k_f64 - &k).abs() * 4.0 + abs(&k) * rounding;
    let e_ao = Mat::from_fn(nx, nx, |i, _| zoh_float[i])
        + &e_k * abs(cbar)
        + (abs(&ad) + abs(&k) * abs(cbar)) * rounding;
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
    Ok((ao, bd, k, float))
}
