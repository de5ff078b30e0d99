//! The error budget: each signal's bound and rounding error for given fraction bits, and the search for the fraction bits that meet the output error.

use crate::format::Format;
use crate::peak_gain::PeakGain;
use crate::{PlanError, SignalPlan};
use avc_design::linalg::Mat;
use avc_design::spec::LawForm;
use nalgebra::DVector;

use crate::coef_set::*;

pub(crate) const MAX_STEPS: usize = 200_000;

/// Fraction bits of every signal the error budget trades between. xw_i keeps w_i's fraction
/// bits and quad phi's (they only decide the SI test, which the bound assumes is the same);
/// f_lim_c is narrowed to fw_c's format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Fracs {
    /// observer states
    pub(crate) x: Vec<i32>,
    /// the physical estimates T xhat (empty in the design's coordinates)
    pub(crate) p: Vec<i32>,
    pub(crate) lx: Vec<i32>,
    pub(crate) psi_xi: Vec<i32>,
    pub(crate) phi_psi_xi: Vec<i32>,
    pub(crate) w: Vec<i32>,
    pub(crate) fw: Vec<i32>,
    pub(crate) h_term: Vec<i32>,
    pub(crate) u: Vec<i32>,
    /// phi1, phi2, 1 - phi1 and quad
    pub(crate) phi: i32,
}

impl Fracs {
    /// Every signal at `f` fraction bits, phi at `phi`.
    pub(crate) fn uniform(nx: usize, mapped: bool, n: usize, m: usize, f: i32, phi: i32) -> Fracs {
        Fracs {
            x: vec![f; nx],
            p: vec![f; if mapped { nx } else { 0 }],
            lx: vec![f; m],
            psi_xi: vec![f; n],
            phi_psi_xi: vec![f; n],
            w: vec![f; n],
            fw: vec![f; m],
            h_term: vec![f; m],
            u: vec![f; m],
            phi,
        }
    }

    /// Every trade-able count with the stored words one more bit of it costs.
    pub(crate) fn slots_mut(&mut self) -> Vec<(&mut i32, f64)> {
        let mut out: Vec<(&mut i32, f64)> = Vec::new();
        for v in [
            &mut self.x,
            &mut self.p,
            &mut self.lx,
            &mut self.psi_xi,
            &mut self.phi_psi_xi,
        ] {
            out.extend(v.iter_mut().map(|f| (f, 1.0)));
        }
        out.extend(self.w.iter_mut().map(|f| (f, 2.0)));
        for v in [&mut self.fw, &mut self.h_term, &mut self.u] {
            out.extend(v.iter_mut().map(|f| (f, 1.0)));
        }
        out.push((&mut self.phi, 3.0));
        out
    }

    /// The counts with the slots `ks` of [`Fracs::slots_mut`] changed by `by`, and their cost.
    pub(crate) fn nudged(&self, ks: &[usize], by: i32) -> (Fracs, f64) {
        let mut next = self.clone();
        let mut cost = 0.0;
        {
            let mut slots = next.slots_mut();
            for &k in ks {
                *slots[k].0 += by;
                cost += slots[k].1;
            }
        }
        (next, cost)
    }

    /// The greedy's moves: every slot alone, and every group of signals that one rounding
    /// chain passes through together (the states, the estimates, the law in state units, the
    /// law in DAC codes), since a narrowing only pays once its source has the bits too.
    pub(crate) fn moves(&self) -> Vec<Vec<usize>> {
        let lens = [
            self.x.len(),
            self.p.len(),
            self.lx.len() + self.psi_xi.len() + self.phi_psi_xi.len() + self.w.len(),
            self.fw.len() + self.h_term.len() + self.u.len(),
            1,
        ];
        let total: usize = lens.iter().sum();
        let mut out: Vec<Vec<usize>> = (0..total).map(|k| vec![k]).collect();
        let mut start = 0;
        for len in lens {
            if len > 1 {
                out.push((start..start + len).collect());
            }
            start += len;
        }
        out
    }

    /// The counts in [`Fracs::slots_mut`] order.
    pub(crate) fn values(&self) -> Vec<i32> {
        self.clone()
            .slots_mut()
            .into_iter()
            .map(|(f, _)| *f)
            .collect()
    }

    /// Every count the larger of `self`'s and `other`'s.
    pub(crate) fn max(&self, other: &Fracs) -> Fracs {
        let mut out = self.clone();
        for ((f, _), t) in out.slots_mut().into_iter().zip(other.values()) {
            *f = (*f).max(t);
        }
        out
    }

    /// Every count one more.
    pub(crate) fn widened(&self) -> Fracs {
        let mut out = self.clone();
        for (f, _) in out.slots_mut() {
            *f += 1;
        }
        out
    }
}

/// Bounds and errors of every signal for given fraction bits.
pub(crate) struct Analysis {
    pub(crate) xhat: Vec<(f64, f64)>,
    /// The physical estimates T xhat (the states themselves in the design's coordinates).
    pub(crate) phys: Vec<(f64, f64)>,
    pub(crate) phi_err: f64,
    pub(crate) lx: Vec<(f64, f64)>,
    pub(crate) psi_xi: Vec<(f64, f64)>,
    pub(crate) phi_psi_xi: Vec<(f64, f64)>,
    pub(crate) w: Vec<(f64, f64)>,
    pub(crate) fw: Vec<(f64, f64)>,
    pub(crate) h_term: Vec<(f64, f64)>,
    pub(crate) u: Vec<(f64, f64)>,
    pub(crate) xw: Vec<f64>,
    pub(crate) quad: f64,
    pub(crate) u_error: f64,
}

pub(crate) fn lsb(frac: i32) -> f64 {
    (-(frac as f64)).exp2()
}

/// Half an LSB of the target when a narrowing from `from` to `to` fraction bits rounds, else 0.
pub(crate) fn rounding(from: i32, to: i32) -> f64 {
    if from > to {
        0.5 * lsb(to)
    } else {
        0.0
    }
}

pub(crate) struct Ranges {
    /// Exact bounds (no rounding) of every state and of the linear outputs the law uses.
    pub(crate) state: Vec<f64>,
    /// The physical estimates (zhat, xihat): the states themselves in the design's coordinates.
    pub(crate) phys: Vec<f64>,
    pub(crate) lx: Vec<f64>,
    pub(crate) psi_xi: Vec<f64>,
    pub(crate) w: Vec<f64>,
    pub(crate) fw: Vec<f64>,
    /// Error-filter gain: e_i <= sum_j gain[i][j] * 0.5 lsb_j (the rounding of state j).
    pub(crate) error_gain: Mat,
}

pub(crate) fn ranges(
    q: &Coefficients,
    n: usize,
    r: usize,
    m: usize,
    u_bound: f64,
    y_bound: f64,
) -> Result<Ranges, PlanError> {
    let nx = n + r;
    let inputs = avc_design::linalg::block(&[&[&q.bo_u, &q.bo_y]]);
    let bounds: Vec<f64> = [vec![u_bound; m], vec![y_bound; m]].concat();
    let pg = PeakGain::new(&q.ao, &inputs, &bounds, MAX_STEPS).map_err(|e| {
        PlanError::Unplannable(format!(
            "the quantised observer Ao is not stable enough to bound its peak gain: {e}"
        ))
    })?;
    // Every output row the law needs, in physical coordinates (zhat, xihat), bounded in one
    // replay of the horizon: the physical estimates, lx, psi_xi, w at phi1 = 1, F zhat,
    // F (zhat - Psi xihat).
    let mut rows = Mat::zeros(nx + 2 * n + 3 * m, nx);
    rows.view_mut((0, 0), (nx, nx))
        .copy_from(&Mat::identity(nx, nx));
    let (lx0, psi0, w0, fz0, fp0) = (nx, nx + m, nx + m + n, nx + m + 2 * n, nx + 2 * m + 2 * n);
    for c in 0..m {
        for k in 0..r {
            rows[(lx0 + c, n + k)] = q.lambda[(c, k)];
        }
        let fpsi = q.f.row(c) * &q.psi;
        for k in 0..n {
            rows[(fz0 + c, k)] = q.f[(c, k)];
            rows[(fp0 + c, k)] = q.f[(c, k)];
        }
        for k in 0..r {
            rows[(fp0 + c, n + k)] = -fpsi[k];
        }
    }
    for i in 0..n {
        rows[(w0 + i, i)] = 1.0;
        for k in 0..r {
            rows[(psi0 + i, n + k)] = q.psi[(i, k)];
            rows[(w0 + i, n + k)] = -q.psi[(i, k)];
        }
    }
    // The state is T^-1 xhat_phys: a physical row c reads the state through c T, and the
    // state's own bounds are one more block of unit rows.
    let physical = match &q.map {
        Some(t) => &rows * t,
        None => rows,
    };
    let mut rows = Mat::zeros(nx + physical.nrows(), nx);
    rows.view_mut((0, 0), (nx, nx))
        .copy_from(&Mat::identity(nx, nx));
    rows.view_mut((nx, 0), (physical.nrows(), nx))
        .copy_from(&physical);
    let all = pg.bounds(&rows);
    let state = all[..nx].to_vec();
    let all = &all[nx..];
    let phys = all[..nx].to_vec();
    let lx = all[lx0..lx0 + m].to_vec();
    let psi_xi = all[psi0..psi0 + n].to_vec();
    // w_i = zhat_i - phi1 psi_xi_i is convex in phi1 in [0, 1]: the worst case is at an end.
    let w = (0..n).map(|i| phys[i].max(all[w0 + i])).collect();
    let fw = (0..m).map(|c| all[fz0 + c].max(all[fp0 + c])).collect();
    // One source at a time: state j's rounding reaches state i with gain[i][j].
    let mut error_gain = Mat::zeros(nx, nx);
    for j in 0..nx {
        let unit = Mat::from_fn(nx, 1, |i, _| if i == j { 1.0 } else { 0.0 });
        let eg = PeakGain::new(&q.ao, &unit, &[1.0], MAX_STEPS).map_err(|e| {
            PlanError::Unplannable(format!("the error filter of Ao cannot be bounded: {e}"))
        })?;
        error_gain.set_column(j, &DVector::from_vec(eg.state_bounds()));
    }
    Ok(Ranges {
        state,
        phys,
        lx,
        psi_xi,
        w,
        fw,
        error_gain,
    })
}

pub(crate) fn abs_row_sum(m: &Mat, i: usize, weights: &[f64]) -> f64 {
    (0..m.ncols()).map(|j| m[(i, j)].abs() * weights[j]).sum()
}

/// Propagates bounds (of the stored words) and errors (against exact arithmetic) through the law.
#[allow(clippy::too_many_arguments)]
pub(crate) fn analyse(
    q: &Coefficients,
    rg: &Ranges,
    fr: &Fracs,
    coef_frac: i32,
    form: LawForm,
    n: usize,
    r: usize,
    m: usize,
) -> Analysis {
    // Every product of a coefficient with a signal has at least coef_frac extra fraction bits,
    // so every sum rounds when narrowed.
    let sum_round = |to: i32| 0.5 * lsb(to);
    let nx = n + r;
    let x_half: Vec<f64> = fr.x.iter().map(|f| 0.5 * lsb(*f)).collect();
    let xhat: Vec<(f64, f64)> = (0..nx)
        .map(|i| {
            let e = abs_row_sum(&rg.error_gain, i, &x_half);
            (rg.state[i] + e, e)
        })
        .collect();
    // The law reads the physical estimates: the states, or narrow(T xhat).
    let (phys, z_frac): (Vec<(f64, f64)>, Vec<i32>) = match &q.map {
        None => (xhat.clone(), fr.x.clone()),
        Some(t) => {
            let x_err: Vec<f64> = xhat.iter().map(|x| x.1).collect();
            let phys = (0..nx)
                .map(|i| {
                    let e = abs_row_sum(t, i, &x_err) + sum_round(fr.p[i]);
                    (rg.phys[i] + e, e)
                })
                .collect();
            (phys, fr.p.clone())
        }
    };
    let xi_err: Vec<f64> = (n..nx).map(|i| phys[i].1).collect();
    let z_err: Vec<f64> = (0..n).map(|i| phys[i].1).collect();
    let phi_err = 0.5 * lsb(fr.phi) / (1.0 - q.rho);
    let lx: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.lambda, c, &xi_err) + sum_round(fr.lx[c]);
            (rg.lx[c] + e, e)
        })
        .collect();
    let psi_xi: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let e = abs_row_sum(&q.psi, i, &xi_err) + sum_round(fr.psi_xi[i]);
            (rg.psi_xi[i] + e, e)
        })
        .collect();
    let phi_psi_xi: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (b, e) = psi_xi[i];
            let e2 = e + b * phi_err + rounding(fr.phi + fr.psi_xi[i], fr.phi_psi_xi[i]);
            (b + phi_err * b + e2, e2)
        })
        .collect();
    let w: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let from = z_frac[i].max(fr.phi_psi_xi[i]);
            let e = z_err[i] + phi_psi_xi[i].1 + rounding(from, fr.w[i]);
            (rg.w[i] + e, e)
        })
        .collect();
    let w_err: Vec<f64> = w.iter().map(|x| x.1).collect();
    let fw: Vec<(f64, f64)> = (0..m)
        .map(|c| {
            let e = abs_row_sum(&q.f, c, &w_err) + sum_round(fr.fw[c]);
            (rg.fw[c] + e, e)
        })
        .collect();
    let mut h_term = Vec::new();
    let mut u = Vec::new();
    let mut u_error: f64 = 0.0;
    for c in 0..m {
        let flim_err = q.f_limit[c] * phi_err + rounding(coef_frac + fr.phi, fr.fw[c]);
        let fsat = (fw[c].0.min(q.f_limit[c] + flim_err), fw[c].1.max(flim_err));
        let h = q.h_limit[c];
        // h_term + fsat, aligned, narrowed to u (inner) or to the outer clamp's input (outer).
        let sum_rounding = rounding(fr.h_term[c].max(fr.fw[c]), fr.u[c]);
        let (ht, ue, ub) = match form {
            LawForm::Inner => {
                let e = lx[c].1 + h * phi_err + rounding(fr.phi + fr.lx[c], fr.h_term[c]);
                let ue = e + fsat.1 + sum_rounding;
                ((h + e, e), ue, h + e + fsat.0)
            }
            LawForm::Outer => {
                let e = lx[c].1 + lx[c].0 * phi_err + rounding(fr.phi + fr.lx[c], fr.h_term[c]);
                let ue = e + fsat.1 + sum_rounding;
                // u's format holds the sum before the outer clamp narrows it to h.
                ((lx[c].0 + e, e), ue, lx[c].0 + e + fsat.0)
            }
        };
        u_error = u_error.max(ue);
        h_term.push(ht);
        u.push((ub, ue));
    }
    let w_bound: Vec<f64> = w.iter().map(|x| x.0).collect();
    let xw: Vec<f64> = (0..n)
        .map(|i| abs_row_sum(&q.x_i, i, &w_bound) + lsb(fr.w[i]))
        .collect();
    let quad = (0..n).map(|i| w[i].0 * xw[i]).sum::<f64>() + lsb(fr.phi);
    Analysis {
        xhat,
        phys,
        phi_err,
        lx,
        psi_xi,
        phi_psi_xi,
        w,
        fw,
        h_term,
        u,
        xw,
        quad,
        u_error,
    }
}

#[allow(clippy::too_many_arguments)]
/// Picks fraction bits greedily: each step adds the bit that buys the most error reduction per stored bit.
pub(crate) fn choose_fracs(
    q: &Coefficients,
    rg: &Ranges,
    coef_frac: i32,
    form: LawForm,
    n: usize,
    r: usize,
    m: usize,
    budget: f64,
) -> Result<Fracs, PlanError> {
    let mut fr = Fracs::uniform(n + r, q.map.is_some(), n, m, 0, 8);
    // Every channel's excess over the budget counts: with two channels at the same error, a
    // bit that helps one of them still pays.
    let objective = |fr: &Fracs| -> f64 {
        analyse(q, rg, fr, coef_frac, form, n, r, m)
            .u
            .iter()
            .map(|(_, e)| e.max(budget))
            .sum()
    };
    let slots = fr.slots_mut().len();
    let moves = fr.moves();
    let done = budget * m as f64;
    for _ in 0..MAX_FRAC_STEPS {
        let now = objective(&fr);
        if now <= done {
            return Ok(trimmed(fr, slots, &objective, done));
        }
        // The move that buys the most error reduction per stored bit.
        let mut best: Option<(Fracs, f64)> = None;
        for ks in &moves {
            let (cand, cost) = fr.nudged(ks, 1);
            let gain = (now - objective(&cand)) / cost;
            if best.as_ref().is_none_or(|(_, g)| gain > *g) {
                best = Some((cand, gain));
            }
        }
        match best {
            Some((cand, gain)) if gain > 0.0 => fr = cand,
            _ => break,
        }
    }
    Err(PlanError::Unplannable(format!(
        "no fraction bits within {MAX_FRAC_STEPS} steps meet the output error budget of {budget} LSB"
    )))
}

/// Greedy steps before the fraction bits are given up on.
pub(crate) const MAX_FRAC_STEPS: usize = 4000;

/// `fr` with bits taken back while the budget still holds, the most stored bits first: the
/// greedy's early bits may be worth less once later ones are in.
pub(crate) fn trimmed(
    mut fr: Fracs,
    slots: usize,
    objective: &dyn Fn(&Fracs) -> f64,
    done: f64,
) -> Fracs {
    for _ in 0..MAX_FRAC_STEPS {
        let mut best: Option<(Fracs, f64, f64)> = None;
        let counts = fr.values();
        for (k, &count) in counts.iter().enumerate() {
            // Counts stay where the greedy started them: 0, and 8 for phi (the last slot).
            let floor = if k + 1 == slots { 8 } else { 0 };
            if count <= floor {
                continue;
            }
            let (cand, cost) = fr.nudged(&[k], -1);
            let error = objective(&cand);
            let better = best
                .as_ref()
                .is_none_or(|(_, c, e)| cost > *c || (cost == *c && error < *e));
            if error <= done && better {
                best = Some((cand, cost, error));
            }
        }
        match best {
            Some((cand, _, _)) => fr = cand,
            None => break,
        }
    }
    fr
}

pub(crate) fn signal(bound: f64, error: f64, frac: i32) -> SignalPlan {
    let max_raw = (bound * (frac as f64).exp2()).ceil() as i128 + 1;
    SignalPlan {
        format: Format::signed_holding(max_raw, frac),
        bound,
        error,
    }
}

pub(crate) fn uniform_signal(bound: f64, error: f64) -> SignalPlan {
    SignalPlan {
        format: Format::signed(32, 16),
        bound,
        error,
    }
}
