//! The realization choice: every candidate coordinate system planned, costed in multiplier slices and stored bits, the cheapest kept with the reason.

use crate::analysis::plan_in;
use crate::format::Format;
use crate::realization::Coordinates;
use crate::{Coef, Plan, PlanError, PlanKind};
use avc_design::spec::Realization;
use avc_design::{Design, Spec};
use serde::{Deserialize, Serialize};

/// What one candidate realization costs, from its plan's formats.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizationCost {
    /// Coefficient word length the observer's tolerance needed.
    pub coefficient_bits: u32,
    /// Products one sample computes (a zero coefficient's product vanishes and is not counted).
    pub products: usize,
    /// `multiplier_a_bits x multiplier_b_bits` slices those products take, each on the ports that
    /// take it in the fewest: the clocks a single time-shared multiplier spends on them.
    pub slices: u32,
    /// Bits of the observer state words.
    pub state_bits: u32,
    /// Bits of every planned signal word and of every nonzero coefficient.
    pub stored_bits: u32,
    /// The proven output error bound (DAC LSB).
    pub output_error_bound: f64,
}

/// A candidate's outcome: planned with its cost, or refused with the reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Planned(RealizationCost),
    Refused(String),
}

/// One candidate realization and what it came to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub coordinates: Coordinates,
    pub outcome: Outcome,
}

/// The realizations considered and why the plan's [`Plan::coordinates`] won.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizationChoice {
    pub candidates: Vec<Candidate>,
    pub reason: String,
}

/// Pieces of a `w`-bit signed operand on a `bits`-bit signed port: unsigned low pieces of
/// `bits - 1` bits and a signed top piece.
pub fn operand_pieces(w: u32, bits: u32) -> u32 {
    if w <= bits {
        1
    } else {
        (w - 1).div_ceil(bits - 1)
    }
}

/// Slices of a product of two signed widths on `a_bits x b_bits` ports, oriented the cheaper way.
pub fn product_slices(wa: u32, wb: u32, a_bits: u32, b_bits: u32) -> u32 {
    let one_way = operand_pieces(wa, a_bits) * operand_pieces(wb, b_bits);
    let other_way = operand_pieces(wb, a_bits) * operand_pieces(wa, b_bits);
    one_way.min(other_way)
}

/// A format's width as a signed operand (an unsigned word needs a zero sign bit).
fn signed_width(f: Format) -> u32 {
    f.word_length + u32::from(!f.signed)
}

impl Plan {
    /// Every product of one sample as (what, operand, operand), in the order of the crate docs;
    /// a zero coefficient's product vanishes exactly and is left out.
    pub fn products(&self) -> Vec<(String, Format, Format)> {
        let (n, r) = (self.n, self.r);
        let mut out = Vec::new();
        let by_coef = |out: &mut Vec<_>, what: String, c: &Coef, x: Format| {
            if c.raw != 0 {
                out.push((what, c.format, x));
            }
        };
        for i in 0..n + r {
            for j in 0..n + r {
                by_coef(
                    &mut out,
                    format!("ao[{i}][{j}]"),
                    &self.ao[i][j],
                    self.xhat[j].format,
                );
            }
            for c in 0..self.m {
                by_coef(
                    &mut out,
                    format!("bo_u[{i}][{c}]"),
                    &self.bo_u[i][c],
                    self.u_applied,
                );
                by_coef(
                    &mut out,
                    format!("bo_y[{i}][{c}]"),
                    &self.bo_y[i][c],
                    self.y,
                );
            }
        }
        for (i, row) in self.map.iter().enumerate() {
            for (j, c) in row.iter().enumerate() {
                by_coef(&mut out, format!("map[{i}][{j}]"), c, self.xhat[j].format);
            }
        }
        let xi = |k: usize| match self.xphys.get(n + k) {
            Some(s) => s.format,
            None => self.xhat[n + k].format,
        };
        for c in 0..self.m {
            for k in 0..r {
                by_coef(
                    &mut out,
                    format!("lambda[{c}][{k}]"),
                    &self.lambda[c][k],
                    xi(k),
                );
            }
        }
        for i in 0..n {
            for k in 0..r {
                by_coef(&mut out, format!("psi[{i}][{k}]"), &self.psi[i][k], xi(k));
            }
        }
        for c in 0..self.m {
            for i in 0..n {
                by_coef(
                    &mut out,
                    format!("f[{c}][{i}]"),
                    &self.f[c][i],
                    self.w[i].format,
                );
            }
            by_coef(
                &mut out,
                format!("f_limit[{c}]"),
                &self.f_limit[c],
                self.phi.format,
            );
        }
        for i in 0..n {
            for j in 0..n {
                by_coef(
                    &mut out,
                    format!("x_i[{i}][{j}]"),
                    &self.x_i[i][j],
                    self.w[j].format,
                );
            }
        }
        by_coef(&mut out, "phi1 rho".into(), &self.rho, self.phi.format);
        by_coef(&mut out, "phi2 rho".into(), &self.rho, self.phi.format);
        let phi = self.phi.format;
        // The generator makes the law's narrowed sums and differences on the multiplier, each
        // operand times a two-bit 1 or -1 (hdl-gen's `sums_on_multiplier`): w[i] =
        // narrow(zhat[i] - phi psi_xi[i]), one_minus_phi1 = ONE - phi1, -f_lim[c] (when the
        // limit is not zero) and u[c] (or s[c]) = narrow(h_term[c] + fsat[c]).
        let unit = Format::signed(2, 2);
        for i in 0..n {
            let z = self.xphys.get(i).map_or(self.xhat[i].format, |s| s.format);
            out.push((format!("w[{i}] zhat"), z, unit));
            out.push((
                format!("w[{i}] phi_psi_xi"),
                self.phi_psi_xi[i].format,
                unit,
            ));
        }
        out.push(("one_minus_phi1 ONE".into(), phi, unit));
        out.push(("one_minus_phi1 phi1".into(), phi, unit));
        for c in 0..self.m {
            if self.f_limit[c].raw != 0 {
                out.push((format!("-f_lim[{c}]"), self.fw[c].format, unit));
            }
            out.push((format!("u[{c}] h_term"), self.h_term[c].format, unit));
            out.push((format!("u[{c}] fsat"), self.fw[c].format, unit));
        }
        for i in 0..n {
            out.push((format!("phi1 psi_xi[{i}]"), phi, self.psi_xi[i].format));
            out.push((
                format!("w[{i}] xw[{i}]"),
                self.w[i].format,
                self.xw[i].format,
            ));
        }
        for c in 0..self.m {
            out.push((
                format!("one_minus_phi1 h[{c}]"),
                self.one_minus_phi1.format,
                self.lx[c].format,
            ));
        }
        out.push(("phi2 phi2".into(), phi, phi));
        out
    }

    /// What this plan costs on `a_bits x b_bits` multiplier ports.
    pub fn cost(&self, a_bits: u32, b_bits: u32) -> RealizationCost {
        let products = self.products();
        let slices = products
            .iter()
            .map(|(_, a, b)| product_slices(signed_width(*a), signed_width(*b), a_bits, b_bits))
            .sum();
        let signal_bits: u32 = self
            .signals()
            .iter()
            .map(|(_, s)| s.format.word_length)
            .sum();
        let coefficient_bits: u32 = self
            .coefficients()
            .iter()
            .filter(|(_, c)| c.raw != 0)
            .map(|(_, c)| c.format.word_length)
            .sum();
        RealizationCost {
            coefficient_bits: self.coefficient_report.coefficient_bits,
            products: products.len(),
            slices,
            state_bits: self.xhat.iter().map(|s| s.format.word_length).sum(),
            stored_bits: signal_bits + coefficient_bits,
            output_error_bound: self.output_error_bound,
        }
    }
}

/// The coordinates `hardware.realization` lets the plan consider, and why when it is one.
fn candidates(spec: &Spec) -> (Vec<Coordinates>, Option<&'static str>) {
    let bank = spec.coefficient_bank().is_run_time();
    match spec.hardware.realization {
        Realization::Auto if bank => (
            vec![Coordinates::Design],
            Some("the coefficients live in a run-time bank, which keeps the observer state across a commit: only the design's coordinates mean the same for every coefficient set"),
        ),
        Realization::Auto => (
            vec![
                Coordinates::Design,
                Coordinates::Modal,
                Coordinates::ScaledModal,
            ],
            None,
        ),
        Realization::Design => (vec![Coordinates::Design], Some("hardware.realization = \"design\"")),
        Realization::Modal => (vec![Coordinates::Modal], Some("hardware.realization = \"modal\"")),
        Realization::ScaledModal => (
            vec![Coordinates::ScaledModal],
            Some("hardware.realization = \"scaled_modal\""),
        ),
    }
}

/// Plans every candidate realization and keeps the cheapest: the fewest multiplier slices per
/// sample (the clocks of one shared multiplier, the slices of a parallel one), then the fewest
/// stored bits. Every candidate meets the same budget (its plan is the full proof), so cost
/// alone decides.
pub(crate) fn choose(spec: &Spec, design: &Design) -> Result<Plan, PlanError> {
    let hw = &spec.hardware;
    let (coords, forced) = candidates(spec);
    let mut planned: Vec<(Coordinates, Result<Plan, PlanError>)> = coords
        .iter()
        .map(|&c| (c, plan_in(spec, design, PlanKind::Analysed, c)))
        .collect();
    let costs: Vec<Candidate> = planned
        .iter()
        .map(|(c, p)| Candidate {
            coordinates: *c,
            outcome: match p {
                Ok(p) => Outcome::Planned(p.cost(hw.multiplier_a_bits, hw.multiplier_b_bits)),
                Err(e) => Outcome::Refused(e.to_string()),
            },
        })
        .collect();
    let best = costs
        .iter()
        .enumerate()
        .filter_map(|(k, c)| match &c.outcome {
            Outcome::Planned(cost) => Some((k, cost)),
            Outcome::Refused(_) => None,
        })
        .min_by_key(|(_, cost)| (cost.slices, cost.stored_bits))
        .map(|(k, _)| k);
    let Some(best) = best else {
        // Nothing plans: the first candidate's error (the design's coordinates under "auto").
        return Err(planned.swap_remove(0).1.unwrap_err());
    };
    let reason = match forced {
        Some(why) => format!("the only candidate: {why}"),
        None => reason(&costs, best),
    };
    let mut plan = planned
        .swap_remove(best)
        .1
        .expect("the chosen candidate planned");
    plan.realization = Some(RealizationChoice {
        candidates: costs,
        reason,
    });
    Ok(plan)
}

/// "modal: 38 multiplier slices per sample against design 92 and scaled_modal 40; ...".
fn reason(costs: &[Candidate], best: usize) -> String {
    let Outcome::Planned(win) = &costs[best].outcome else {
        return String::new();
    };
    let others: Vec<String> = costs
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != best)
        .map(|(_, c)| match &c.outcome {
            Outcome::Planned(cost) => format!(
                "{} {} slices / {} bits",
                c.coordinates.name(),
                cost.slices,
                cost.stored_bits
            ),
            Outcome::Refused(_) => format!("{} refused", c.coordinates.name()),
        })
        .collect();
    format!(
        "{}: the fewest multiplier slices per sample, then the fewest stored bits ({} slices / {} bits, {}-bit coefficients; against {})",
        costs[best].coordinates.name(),
        win.slices,
        win.stored_bits,
        win.coefficient_bits,
        others.join(", ")
    )
}
