//! A plan's coefficients and signals as named lists, in the bank's order.

use crate::{Coef, Plan, SignalPlan};

impl Plan {
    /// Every coefficient with its name, in the bank's order: ao, bo_u, bo_y, map (only outside
    /// the design's coordinates), lambda, psi, f, x_i (each row-major), rho, f_limit.
    pub fn coefficients(&self) -> Vec<(String, &Coef)> {
        let mats: [(&str, &[Vec<Coef>]); 8] = [
            ("ao", &self.ao),
            ("bo_u", &self.bo_u),
            ("bo_y", &self.bo_y),
            ("map", &self.map),
            ("lambda", &self.lambda),
            ("psi", &self.psi),
            ("f", &self.f),
            ("x_i", &self.x_i),
        ];
        let mut out: Vec<(String, &Coef)> = mats
            .iter()
            .flat_map(|(name, m)| {
                m.iter().enumerate().flat_map(move |(i, row)| {
                    row.iter()
                        .enumerate()
                        .map(move |(j, c)| (format!("{name}[{i}][{j}]"), c))
                })
            })
            .collect();
        out.push(("rho".into(), &self.rho));
        out.extend(
            self.f_limit
                .iter()
                .enumerate()
                .map(|(c, v)| (format!("f_limit[{c}]"), v)),
        );
        out
    }

    /// Every coefficient, mutable, in [`Plan::coefficients`] order.
    pub fn coefficients_mut(&mut self) -> Vec<&mut Coef> {
        let mut out: Vec<&mut Coef> = Vec::new();
        for m in [
            &mut self.ao,
            &mut self.bo_u,
            &mut self.bo_y,
            &mut self.map,
            &mut self.lambda,
            &mut self.psi,
            &mut self.f,
            &mut self.x_i,
        ] {
            out.extend(m.iter_mut().flatten());
        }
        out.push(&mut self.rho);
        out.extend(self.f_limit.iter_mut());
        out
    }

    /// Every signal, mutable, in [`Plan::signals`] order.
    pub fn signals_mut(&mut self) -> Vec<&mut SignalPlan> {
        let mut out: Vec<&mut SignalPlan> = Vec::new();
        for v in [
            &mut self.xhat,
            &mut self.xphys,
            &mut self.lx,
            &mut self.psi_xi,
            &mut self.phi_psi_xi,
            &mut self.w,
            &mut self.fw,
            &mut self.h_term,
            &mut self.u,
            &mut self.xw,
        ] {
            out.extend(v.iter_mut());
        }
        out.push(&mut self.phi);
        out.push(&mut self.one_minus_phi1);
        out.push(&mut self.quad);
        out
    }

    /// Every signal with its name, in a fixed order (for reports and checks).
    pub fn signals(&self) -> Vec<(String, &SignalPlan)> {
        let groups: [(&str, &[SignalPlan]); 10] = [
            ("xhat", &self.xhat),
            ("xphys", &self.xphys),
            ("lx", &self.lx),
            ("psi_xi", &self.psi_xi),
            ("phi_psi_xi", &self.phi_psi_xi),
            ("w", &self.w),
            ("fw", &self.fw),
            ("h_term", &self.h_term),
            ("u", &self.u),
            ("xw", &self.xw),
        ];
        let mut out: Vec<(String, &SignalPlan)> = groups
            .iter()
            .flat_map(|(prefix, v)| {
                v.iter()
                    .enumerate()
                    .map(move |(i, s)| (format!("{prefix}[{i}]"), s))
            })
            .collect();
        out.push(("phi".into(), &self.phi));
        out.push(("one_minus_phi1".into(), &self.one_minus_phi1));
        out.push(("quad".into(), &self.quad));
        out
    }
}
