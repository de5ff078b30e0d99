//! The per-sample controller interface, the phi switching rule, and the float reference controller.

use crate::design::Design;
use crate::linalg::Mat;
use crate::spec::LawForm;
use nalgebra::DVector;

/// What a controller shows besides its output, for the sample whose output it just presented.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub phi1: f64,
    pub phi2: f64,
    /// w / phi2 in SI (w^T X_I w <= phi2^2).
    pub in_si: bool,
    /// Per input: the h clamp was active.
    pub h_saturated: Vec<bool>,
    /// Per input: the f clamp was active.
    pub f_saturated: Vec<bool>,
}

/// One sample in, one output out: the float controller, the fixed-point model and the RTL all implement it.
///
/// `step(y)` presents u[k] (computed from xhat[k], phi[k] before y[k] arrived), then takes y[k] to
/// update the observer and phi. Units: y in mm per output, u in V per input (offset excluded).
pub trait Controller {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64>;
    /// Status belonging to the output of the last `step`.
    fn status(&self) -> Status;
    /// Controller on or off (off: u = 0, the observer keeps tracking, phi restarts at 1 when it turns on).
    fn set_enabled(&mut self, on: bool);
    fn label(&self) -> String;
    /// A fault the implementation detected (an overflow in a fixed-point model); the runner stops on it.
    fn fault(&self) -> Option<String> {
        None
    }
}

/// The phi state machine shared in meaning by every implementation (documented once here).
///
/// After `t0_samples` samples with phi1 = phi2 = 1, on each update where w/phi2 was in SI,
/// phi1 <- rho phi1 and, if phi2 > alpha, phi2 <- rho phi2.
#[derive(Debug, Clone)]
pub struct PhiSchedule {
    pub phi1: f64,
    pub phi2: f64,
    pub samples_on: u64,
}

impl PhiSchedule {
    pub fn restart() -> Self {
        PhiSchedule {
            phi1: 1.0,
            phi2: 1.0,
            samples_on: 0,
        }
    }

    pub fn update(&mut self, in_si: bool, rho: f64, alpha: f64, t0_samples: u64) {
        if self.samples_on >= t0_samples && in_si {
            self.phi1 *= rho;
            if self.phi2 > alpha {
                self.phi2 *= rho;
            }
        }
        self.samples_on = self.samples_on.saturating_add(1);
    }
}

/// The law's output and what it decided, from (xhat, phi).
#[derive(Debug, Clone)]
pub struct LawOutput {
    pub u: Vec<f64>,
    pub in_si: bool,
    pub h_saturated: Vec<bool>,
    pub f_saturated: Vec<bool>,
}

fn clamp_flag(v: f64, lim: f64) -> (f64, bool) {
    if v > lim {
        (lim, true)
    } else if v < -lim {
        (-lim, true)
    } else {
        (v, false)
    }
}

/// The control law (13) or (14) in its division-free hardware form.
pub fn control_law(d: &Design, xhat: &DVector<f64>, phi1: f64, phi2: f64) -> LawOutput {
    let (n, m, r) = (d.n(), d.m(), d.r());
    let zhat = xhat.rows(0, n);
    let xihat = xhat.rows(n, r);
    let w: DVector<f64> = zhat - (&d.Psi * xihat) * phi1;
    let lx = &d.Lambda * xihat;
    let fw = &d.F * &w;
    let q = (w.transpose() * &d.X_I * &w)[(0, 0)];
    let in_si = q <= phi2 * phi2;
    let mut u = Vec::with_capacity(m);
    let mut hs = Vec::with_capacity(m);
    let mut fs = Vec::with_capacity(m);
    for j in 0..m {
        let (fv, f_sat) = clamp_flag(fw[j], d.law.f_limit[j] * phi2);
        let h = d.law.h_limit[j];
        let (uj, h_sat) = match d.law.form {
            LawForm::Inner => {
                let (hv, s) = clamp_flag(lx[j], h);
                ((1.0 - phi1) * hv + fv, s)
            }
            LawForm::Outer => clamp_flag((1.0 - phi1) * lx[j] + fv, h),
        };
        u.push(uj);
        hs.push(h_sat);
        fs.push(f_sat);
    }
    LawOutput {
        u,
        in_si,
        h_saturated: hs,
        f_saturated: fs,
    }
}

/// The float reference controller: the design in f64, stepping once per sample.
pub struct FloatController {
    design: Design,
    xhat: DVector<f64>,
    phi: PhiSchedule,
    enabled: bool,
    /// Law output for the next strobe, computed from the current xhat and phi.
    pending: LawOutput,
    shown: Status,
}

impl FloatController {
    pub fn new(design: &Design) -> Self {
        let xhat = DVector::zeros(design.n() + design.r());
        let phi = PhiSchedule::restart();
        let pending = control_law(design, &xhat, phi.phi1, phi.phi2);
        let m = design.m();
        FloatController {
            design: design.clone(),
            xhat,
            phi,
            enabled: true,
            pending,
            shown: Status {
                phi1: 1.0,
                phi2: 1.0,
                in_si: false,
                h_saturated: vec![false; m],
                f_saturated: vec![false; m],
            },
        }
    }

    pub fn xhat(&self) -> &DVector<f64> {
        &self.xhat
    }

    /// Switches to another member of the same family (at a sample boundary): the observer, the
    /// law and the phi rule of `design` from the next update on; xhat and the phi schedule are
    /// kept (their coordinates, plant state and disturbance state, are the same for every
    /// member). The output already computed for the next strobe stays, as in the hardware,
    /// which commits a new coefficient bank at a strobe.
    ///
    /// Panics if `design` has other dimensions (n, m, r): no member of a family does.
    pub fn retune(&mut self, design: &Design) {
        let (mine, theirs) = (
            (self.design.n(), self.design.m(), self.design.r()),
            (design.n(), design.m(), design.r()),
        );
        assert_eq!(
            mine, theirs,
            "FloatController::retune: {} has (n, m, r) = {theirs:?}, the controller {mine:?}",
            design.name
        );
        self.design = design.clone();
    }
}

/// xhat[k+1] = Ao xhat[k] + Bo_u u[k] + Bo_y y[k].
pub fn observer_update(
    ao: &Mat,
    bo_u: &Mat,
    bo_y: &Mat,
    xhat: &DVector<f64>,
    u: &[f64],
    y: &[f64],
) -> DVector<f64> {
    ao * xhat + bo_u * DVector::from_column_slice(u) + bo_y * DVector::from_column_slice(y)
}

impl Controller for FloatController {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64> {
        let d = &self.design;
        let out = if self.enabled {
            self.pending.u.clone()
        } else {
            vec![0.0; d.m()]
        };
        self.shown = Status {
            phi1: self.phi.phi1,
            phi2: self.phi.phi2,
            in_si: self.pending.in_si,
            h_saturated: self.pending.h_saturated.clone(),
            f_saturated: self.pending.f_saturated.clone(),
        };
        self.xhat = observer_update(&d.Ao, &d.Bo_u, &d.Bo_y, &self.xhat, &out, y_mm);
        if self.enabled {
            self.phi
                .update(self.pending.in_si, d.rho, d.law.alpha, d.t0_samples);
        } else {
            self.phi = PhiSchedule::restart();
        }
        self.pending = control_law(d, &self.xhat, self.phi.phi1, self.phi.phi2);
        out
    }

    fn status(&self) -> Status {
        self.shown.clone()
    }

    fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
    }

    fn label(&self) -> String {
        "float".into()
    }
}
