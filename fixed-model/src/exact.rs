//! The "exact" reference of the error bound: the same quantised coefficients in f64, no rounding of signals.
//!
//! It is driven by the same ADC codes and applied DAC codes as the fixed model and by the fixed
//! model's phi decisions, so that |u_fixed - u_exact| measures only the rounding of the stored
//! words: the quantity the plan bounds.

use crate::FixedModel;
use avc_design::spec::LawForm;
use avc_plan::{Coef, Plan};

fn q(c: &Coef) -> f64 {
    c.quantised()
}

fn clamp(v: f64, lim: f64) -> f64 {
    v.clamp(-lim, lim)
}

pub struct ExactReference {
    plan: Plan,
    xhat: Vec<f64>,
    phi1: f64,
    phi2: f64,
    /// u (DAC codes, before rounding) for the next strobe.
    pending_u: Vec<f64>,
}

impl ExactReference {
    pub fn new(plan: &Plan) -> Self {
        let mut e = ExactReference {
            plan: plan.clone(),
            xhat: vec![0.0; plan.n + plan.r],
            phi1: 1.0,
            phi2: 1.0,
            pending_u: vec![0.0; plan.m],
        };
        e.pending_u = e.law();
        e
    }

    /// u the exact reference would present at this strobe.
    pub fn pending_u(&self) -> &[f64] {
        &self.pending_u
    }

    /// Advances with the inputs and decisions the fixed model just used.
    pub fn step(&mut self, adc: &[i64], u_applied: &[i64], enabled: bool, decay: (bool, bool)) {
        let p = &self.plan;
        let nx = p.n + p.r;
        let next: Vec<f64> = (0..nx)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..nx {
                    s += q(&p.ao[i][j]) * self.xhat[j];
                }
                for c in 0..p.m {
                    s += q(&p.bo_u[i][c]) * u_applied[c] as f64 + q(&p.bo_y[i][c]) * adc[c] as f64;
                }
                s
            })
            .collect();
        self.xhat = next;
        if !enabled {
            self.phi1 = 1.0;
            self.phi2 = 1.0;
        } else {
            let rho = q(&p.rho);
            if decay.0 {
                self.phi1 *= rho;
            }
            if decay.1 {
                self.phi2 *= rho;
            }
        }
        self.pending_u = self.law();
    }

    fn law(&self) -> Vec<f64> {
        let p = &self.plan;
        let (n, r) = (p.n, p.r);
        // The physical estimates: the state itself, or T xhat in another realization.
        let phys: Vec<f64> = if p.map.is_empty() {
            self.xhat.clone()
        } else {
            p.map
                .iter()
                .map(|row| row.iter().zip(&self.xhat).map(|(t, x)| q(t) * x).sum())
                .collect()
        };
        let zhat = &phys[..n];
        let xihat = &phys[n..n + r];
        let w: Vec<f64> = (0..n)
            .map(|i| zhat[i] - self.phi1 * (0..r).map(|j| q(&p.psi[i][j]) * xihat[j]).sum::<f64>())
            .collect();
        (0..p.m)
            .map(|c| {
                let lx: f64 = (0..r).map(|j| q(&p.lambda[c][j]) * xihat[j]).sum();
                let fw: f64 = (0..n).map(|i| q(&p.f[c][i]) * w[i]).sum();
                let fsat = clamp(fw, q(&p.f_limit[c]) * self.phi2);
                match p.form {
                    LawForm::Inner => {
                        let h = p.h_limit_raw[c] as f64 * p.lx[c].format.lsb();
                        (1.0 - self.phi1) * clamp(lx, h) + fsat
                    }
                    LawForm::Outer => {
                        let h = p.h_limit_raw[c] as f64 * p.u[c].format.lsb();
                        clamp((1.0 - self.phi1) * lx + fsat, h)
                    }
                }
            })
            .collect()
    }
}

/// Runs the fixed model and the exact reference side by side on `adc` (one Vec per sample) and
/// returns the largest |u_fixed - u_exact| in DAC LSB over the samples.
pub fn largest_error(
    model: &mut FixedModel,
    adc: &[Vec<i64>],
    enabled: bool,
) -> Result<f64, crate::ModelError> {
    let mut exact = ExactReference::new(model.plan());
    let offset = model.plan().dac_offset_code;
    let mut worst: f64 = 0.0;
    for codes in adc {
        let out = model.step_codes(codes, enabled)?;
        for (uf, ue) in model.presented_u().iter().zip(exact.pending_u()) {
            if enabled {
                worst = worst.max((uf.to_f64() - ue).abs());
            }
        }
        let applied: Vec<i64> = out.dac.iter().map(|d| d - offset).collect();
        exact.step(codes, &applied, enabled, model.last_decay());
    }
    Ok(worst)
}
