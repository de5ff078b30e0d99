//! The LQR baseline designed the paper's way: on the plant (A, B, C) alone, without the exosystem, a discrete Riccati state feedback and a Kalman predictor on the ZOH-sampled plant.
//!
//! The paper's LQR "is based on the linear model (1) with Q = 0": it knows nothing of the
//! disturbance's frequency. It is designed here in discrete time on the zero-order-hold sampling
//! (Ad, Bd, C) of the plant over the spec's sample period, because that is the loop the controller
//! runs in (u held over a sample, y sampled): the discrete Riccati gain is the optimum of that
//! sampled loop, with no discretisation of a continuous gain to argue about. Weights (scalars,
//! one per role, for any n, m, q):
//!
//! - state feedback: minimise sum y^T (q I) y + u^T (r I) u, i.e. Q = q C^T C, R = r I_m;
//! - Kalman predictor: process noise W = w I_n on the plant state, measurement noise V = v I_q,
//!   sampled as Wd = W Ts, Vd = V / Ts (the convention of the project's discrete observer).
//!
//! Law, in the same timing as the saturated controller: u[k] = sat(-K xhat[k]) presented at the
//! strobe, then xhat[k+1] = Ad xhat + Bd u[k] + Lp (y[k] - C xhat). The output is limited to the
//! actuator limit the saturated controller can reach, h_limit + f_limit per input.

use crate::controller::{Controller, Status};
use crate::error::{DesignError, Result};
use crate::linalg::{eigenvalues, fro, relative_residual, spectral_radius, term, zoh, Mat};
use crate::spec::Spec;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

// `[design.lqr]` is part of the spec's schema; its type lives there.
pub use crate::spec::lqr_weights::LqrWeights;

/// Stabilising solution X of the DARE  A^T X A - X - A^T X B (R + B^T X B)^-1 B^T X A + Q = 0,
/// by the structure-preserving doubling algorithm (quadratic convergence when a stabilising
/// solution exists). Err(reason) when there is none (or it cannot be told apart from none).
pub fn dare(a: &Mat, b: &Mat, q: &Mat, r: &Mat) -> std::result::Result<Mat, String> {
    let n = a.nrows();
    let rinv = r
        .clone()
        .try_inverse()
        .ok_or("the input weight R is singular")?;
    let (mut ak, mut gk, mut hk) = (a.clone(), b * rinv * b.transpose(), q.clone());
    let eye = Mat::identity(n, n);
    let mut converged = false;
    for _ in 0..100 {
        let w = (&eye + &gk * &hk).lu();
        let wa = w
            .solve(&ak)
            .ok_or("I + G H is singular in the doubling iteration")?;
        let wg = w
            .solve(&gk)
            .ok_or("I + G H is singular in the doubling iteration")?;
        let a1 = &ak * &wa;
        let g1 = &gk + &ak * &wg * ak.transpose();
        let h1 = &hk + ak.transpose() * &hk * &wa;
        let change = fro(&(&h1 - &hk));
        let size = fro(&h1);
        if !(change.is_finite() && size.is_finite()) {
            return Err("the doubling iteration diverged".into());
        }
        ak = a1;
        gk = (&g1 + g1.transpose()) * 0.5;
        hk = (&h1 + h1.transpose()) * 0.5;
        if change <= 1e-14 * size.max(f64::MIN_POSITIVE) || fro(&ak) < 1e-300 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err("the doubling iteration did not converge (a mode on the unit circle that the weights do not see)".into());
    }
    let x = hk;
    let k = gain(a, b, r, &x).ok_or("R + B^T X B is singular")?;
    let radius = spectral_radius(&(a - b * &k));
    if radius.is_nan() || radius >= 1.0 - 1e-12 {
        return Err(format!(
            "the solution is not stabilising: A - B K has spectral radius {radius:.9} (a mode on or outside the unit circle that the weights do not see or the input cannot move)"
        ));
    }
    let res = dare_residual(a, b, q, r, &x);
    if res.is_nan() || res >= crate::linalg::ACCEPT_RESIDUAL {
        return Err(format!(
            "relative residual {res:.3e} is above the acceptance limit 1e-9"
        ));
    }
    Ok(x)
}

/// K = (R + B^T X B)^-1 B^T X A.
fn gain(a: &Mat, b: &Mat, r: &Mat, x: &Mat) -> Option<Mat> {
    (r + b.transpose() * x * b)
        .lu()
        .solve(&(b.transpose() * x * a))
}

/// Normwise backward error of the DARE at X.
pub fn dare_residual(a: &Mat, b: &Mat, q: &Mat, r: &Mat, x: &Mat) -> f64 {
    let Some(k) = gain(a, b, r, x) else {
        return f64::INFINITY;
    };
    // A^T X B K = A^T X B (R + B^T X B)^-1 B^T X A
    let at = a.transpose();
    let xb = x * b;
    relative_residual(&[
        term(1.0, &[&at, x, a]),
        term(-1.0, &[x]),
        term(-1.0, &[&at, &xb, &k]),
        term(1.0, &[q]),
    ])
}

/// Gain and phase margin of the linear loop (no saturation), single input and output only.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Margins {
    /// Smallest gain margin in dB and its phase-crossover frequency; None: the phase never reaches 180 deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_margin_db: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_margin_hz: Option<f64>,
    /// Smallest phase margin in degrees and its gain-crossover frequency; None: |L| never crosses 1.
    /// (JSON holds no null: an absent margin is one that does not exist.)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_margin_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_margin_hz: Option<f64>,
}

/// The designed LQR: gains, Riccati solutions and what its loop does.
#[derive(Debug, Clone)]
pub struct LqrDesign {
    pub weights: LqrWeights,
    /// True when the spec gave `[design.lqr]` (false: the defaults above).
    pub from_spec: bool,
    pub ad: Mat,
    pub bd: Mat,
    pub c: Mat,
    /// u = -K xhat (m x n).
    pub k: Mat,
    /// Predictor gain (n x q).
    pub lp: Mat,
    /// Solutions of the control and the filter DARE.
    pub x: Mat,
    pub s: Mat,
    /// Per input: h_limit + f_limit (V).
    pub limit: Vec<f64>,
    pub sample_period_s: f64,
    pub margins: Option<Margins>,
}

/// Designs the LQR of `spec` (weights from `[design.lqr]`, else the defaults). A Riccati
/// equation without a stabilising solution is a spec error naming the weight it depends on.
pub fn design_lqr(spec: &Spec) -> Result<LqrDesign> {
    let plant = spec.plant()?;
    let weights = spec.design.lqr.unwrap_or_default();
    weights.validate()?;
    let (n, m, q_out) = (plant.n(), plant.m(), plant.C.nrows());
    let ts = spec.law.sample_period;
    let (ad, bd) = zoh(&plant.A, &plant.B, ts);
    let c = plant.C.clone();
    let qx = c.transpose() * &c * weights.q;
    let r = Mat::identity(m, m) * weights.r;
    let x = dare(&ad, &bd, &qx, &r).map_err(|e| DesignError::Field {
        field: "design.lqr.q".into(),
        reason: format!("the LQR's state-feedback Riccati equation (discrete, on the ZOH-sampled plant, Q = q C^T C, R = r I) has no stabilising solution: {e}"),
    })?;
    let k = gain(&ad, &bd, &r, &x).ok_or_else(|| DesignError::Singular {
        what: "R + Bd^T X Bd".into(),
        detail: "the LQR gain".into(),
    })?;
    let wd = Mat::identity(n, n) * (weights.w * ts);
    let vd = Mat::identity(q_out, q_out) * (weights.v / ts);
    let s = dare(&ad.transpose(), &c.transpose(), &wd, &vd).map_err(|e| DesignError::Field {
        field: "design.lqr.w".into(),
        reason: format!("the LQR's Kalman filter Riccati equation (discrete predictor, Wd = w I Ts, Vd = v I / Ts) has no stabilising solution: {e}"),
    })?;
    let lp = (&vd + &c * &s * c.transpose())
        .lu()
        .solve(&(&c * &s * ad.transpose()))
        .map(|t| t.transpose())
        .ok_or_else(|| DesignError::Singular {
            what: "Vd + C S C^T".into(),
            detail: "the LQR's Kalman gain".into(),
        })?;
    let limit = (0..m)
        .map(|j| spec.law.h_limit[j] + spec.law.f_limit[j])
        .collect();
    let mut d = LqrDesign {
        weights,
        from_spec: spec.design.lqr.is_some(),
        ad,
        bd,
        c,
        k,
        lp,
        x,
        s,
        limit,
        sample_period_s: ts * spec.plant.time_unit_s,
        margins: None,
    };
    for (what, mat) in [("K", &d.k), ("Lp", &d.lp)] {
        if mat.iter().any(|v| !v.is_finite()) {
            return Err(DesignError::NonFinite {
                what: format!("LQR gain {what}"),
                detail: "an entry is not finite".into(),
            });
        }
    }
    if m == 1 && q_out == 1 {
        d.margins = Some(d.loop_margins());
    }
    Ok(d)
}

impl LqrDesign {
    /// Eigenvalues (z plane) of the regulator Ad - Bd K and of the predictor Ad - Lp C: by
    /// separation, those of the closed loop.
    pub fn closed_loop_eigenvalues(&self) -> Vec<(&'static str, Vec<Complex<f64>>)> {
        vec![
            (
                "LQR Ad - Bd K (state feedback, z plane)",
                eigenvalues(&(&self.ad - &self.bd * &self.k)),
            ),
            (
                "LQR Ad - Lp C (Kalman predictor, z plane)",
                eigenvalues(&(&self.ad - &self.lp * &self.c)),
            ),
        ]
    }

    /// L(z) = K (zI - Ac)^-1 Lp C (zI - Ad)^-1 Bd at `hz` (the loop broken at u; SISO).
    fn loop_gain(&self, hz: f64) -> Complex<f64> {
        let n = self.ad.nrows();
        let th = 2.0 * std::f64::consts::PI * hz * self.sample_period_s;
        let z = Complex::new(th.cos(), th.sin());
        let cx = |m: &Mat| m.map(|v| Complex::new(v, 0.0));
        let zi = DMatrix::<Complex<f64>>::identity(n, n) * z;
        let ac = &self.ad - &self.bd * &self.k - &self.lp * &self.c;
        let plant = (&zi - cx(&self.ad))
            .lu()
            .solve(&cx(&self.bd))
            .map(|v| (cx(&self.c) * v)[(0, 0)]);
        let ctrl = (&zi - cx(&ac))
            .lu()
            .solve(&cx(&self.lp))
            .map(|v| (cx(&self.k) * v)[(0, 0)]);
        match (plant, ctrl) {
            (Some(p), Some(c)) => p * c,
            _ => Complex::new(f64::NAN, f64::NAN),
        }
    }

    /// Margins on a log grid from 0.01 Hz to just below the Nyquist frequency (linear
    /// interpolation between grid points).
    fn loop_margins(&self) -> Margins {
        let nyquist = 0.5 / self.sample_period_s;
        let (lo, hi) = (0.01f64.min(nyquist * 1e-3), nyquist * 0.999);
        let pts = 4000;
        let grid: Vec<(f64, Complex<f64>)> = (0..pts)
            .map(|i| {
                let f = lo * (hi / lo).powf(i as f64 / (pts - 1) as f64);
                (f, self.loop_gain(f))
            })
            .filter(|(_, l)| l.re.is_finite() && l.im.is_finite())
            .collect();
        let mut m = Margins {
            gain_margin_db: None,
            gain_margin_hz: None,
            phase_margin_deg: None,
            phase_margin_hz: None,
        };
        for w in grid.windows(2) {
            let ((f0, l0), (f1, l1)) = (w[0], w[1]);
            // Phase crossover: the imaginary part changes sign on the negative real axis.
            if l0.im.signum() != l1.im.signum() && (l0.re < 0.0 || l1.re < 0.0) {
                let t = l0.im / (l0.im - l1.im);
                let re = l0.re + t * (l1.re - l0.re);
                if re < 0.0 {
                    let gm = -20.0 * (-re).log10();
                    if m.gain_margin_db.is_none_or(|g| gm < g) {
                        m.gain_margin_db = Some(gm);
                        m.gain_margin_hz = Some(f0 + t * (f1 - f0));
                    }
                }
            }
            let (a0, a1) = (l0.norm() - 1.0, l1.norm() - 1.0);
            if a0.signum() != a1.signum() {
                let t = a0 / (a0 - a1);
                let l = l0 + (l1 - l0) * t;
                let pm = 180.0 - l.arg().to_degrees().abs();
                if m.phase_margin_deg.is_none_or(|p| pm < p) {
                    m.phase_margin_deg = Some(pm);
                    m.phase_margin_hz = Some(f0 + t * (f1 - f0));
                }
            }
        }
        m
    }

    /// The `design --json` object of the LQR.
    pub fn to_json(&self) -> serde_json::Value {
        let eig: serde_json::Map<String, serde_json::Value> = self
            .closed_loop_eigenvalues()
            .into_iter()
            .map(|(name, e)| {
                let list: Vec<[f64; 2]> = e.iter().map(|z| [z.re, z.im]).collect();
                (name.to_string(), serde_json::json!(list))
            })
            .collect();
        serde_json::json!({
            "method": "discrete: DARE on the ZOH-sampled plant (Ad, Bd, C) without the exosystem; Kalman predictor",
            "weights": self.weights,
            "weights_from": if self.from_spec { "[design.lqr]" } else { "defaults (q = 1, r = 1, w = 1e-4, v = 1e-4)" },
            "K": crate::design::rows(&self.k),
            "Lp": crate::design::rows(&self.lp),
            "X": crate::design::rows(&self.x),
            "S": crate::design::rows(&self.s),
            "u_limit_v": self.limit,
            "closed_loop_eigenvalues": eig,
            "margins": self.margins,
        })
    }
}

/// The designed LQR as a per-sample controller.
pub struct DesignedLqr {
    d: LqrDesign,
    xhat: DVector<f64>,
    enabled: bool,
    saturated: Vec<bool>,
}

impl DesignedLqr {
    pub fn new(d: &LqrDesign) -> DesignedLqr {
        DesignedLqr {
            xhat: DVector::zeros(d.ad.nrows()),
            saturated: vec![false; d.bd.ncols()],
            d: d.clone(),
            enabled: true,
        }
    }
}

impl Controller for DesignedLqr {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64> {
        let m = self.d.bd.ncols();
        let raw = -(&self.d.k * &self.xhat);
        let mut u = vec![0.0; m];
        for j in 0..m {
            let lim = self.d.limit[j];
            self.saturated[j] = self.enabled && raw[j].abs() > lim;
            if self.enabled {
                u[j] = raw[j].clamp(-lim, lim);
            }
        }
        let y = DVector::from_column_slice(y_mm);
        let innovation = y - &self.d.c * &self.xhat;
        self.xhat = &self.d.ad * &self.xhat
            + &self.d.bd * DVector::from_column_slice(&u)
            + &self.d.lp * innovation;
        u
    }

    fn status(&self) -> Status {
        Status {
            phi1: 1.0,
            phi2: 1.0,
            in_si: true,
            h_saturated: vec![false; self.saturated.len()],
            f_saturated: self.saturated.clone(),
        }
    }

    fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
    }

    fn label(&self) -> String {
        "LQR (designed, plant only)".into()
    }
}

#[cfg(test)]
#[path = "lqr_design_tests.rs"]
mod tests;
