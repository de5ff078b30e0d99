//! One fixed-point plan for a family of designs: formats proven for every member, and the check of a new design against built hardware.

use crate::analysis::{fracs_of, plan_with};
use crate::coef_set::coef;
use crate::format::Format;
use crate::{plan, Plan, PlanError, PlanKind};
use avc_design::{Design, Spec};
use serde::Serialize;

/// The widest coefficient word a family may need (raw words are i64).
const MAX_COEFFICIENT_BITS: u32 = 62;
/// Integer bits added to every family signal for the transient after a switch.
pub const SWITCH_HEADROOM_BITS: u32 = 1;
/// Rounds of widening (a coefficient bit or a fraction bit per group) before giving up.
const MAX_WIDENING: usize = 24;

/// One member to plan: its label, frequencies, spec and design.
pub struct MemberInput<'a> {
    pub label: String,
    pub frequencies_hz: Vec<f64>,
    pub spec: &'a Spec,
    pub design: &'a Design,
}

/// A member's plan in the family's formats: the same words as the hardware's, its own raw
/// coefficients and its own proven bounds.
#[derive(Debug, Clone, Serialize)]
pub struct MemberPlan {
    pub label: String,
    pub frequencies_hz: Vec<f64>,
    pub plan: Plan,
}

/// The family's plan: `members[0]` is the reset member and its plan is the hardware's.
#[derive(Debug, Clone, Serialize)]
pub struct FamilyPlan {
    pub members: Vec<MemberPlan>,
    /// The reset member planned on its own, for the cost of the family.
    pub single: Plan,
    /// Per signal (in [`Plan::signals`] order): the label of the member with the largest bound.
    pub bound_by: Vec<(String, String)>,
    pub notes: Vec<String>,
}

impl FamilyPlan {
    /// The formats the hardware is built with (the reset member's plan).
    pub fn hardware(&self) -> &Plan {
        &self.members[0].plan
    }
}

fn member_err(label: &str, e: PlanError) -> PlanError {
    PlanError::Member {
        member: label.to_string(),
        source: Box::new(e),
    }
}

fn refuse(what: impl Into<String>, detail: impl Into<String>) -> PlanError {
    PlanError::DoesNotFit {
        what: what.into(),
        detail: detail.into(),
    }
}

/// Checks `design` against hardware built with the plan `hw`: the same proof as the plan (every
/// coefficient quantised in the hardware's word, the quantised observer's eigenvalue shift, the
/// ranges, the error budget), with the hardware's fraction bits. Returns the design's plan in the
/// hardware's formats (its raw coefficients are the bank image), or refuses naming the
/// coefficient, signal or constant and the numbers.
pub fn plan_in_formats(spec: &Spec, design: &Design, hw: &Plan) -> Result<Plan, PlanError> {
    if (design.n(), design.m(), design.r()) != (hw.n, hw.m, hw.r) {
        return Err(refuse(
            "the design's dimensions",
            format!(
                "(n, m, r) = ({}, {}, {}), the hardware's are ({}, {}, {})",
                design.n(),
                design.m(),
                design.r(),
                hw.n,
                hw.m,
                hw.r
            ),
        ));
    }
    if spec.law.form != hw.form {
        return Err(refuse(
            "law.form",
            format!(
                "is {:?}, the hardware is built for {:?}",
                spec.law.form, hw.form
            ),
        ));
    }
    let mut p = plan_with(spec, design, hw, fracs_of(hw))?;
    // Constants built into the logic, not in the bank.
    let constants: [(&str, String, String); 8] = [
        (
            "law.h_limit (raw clamp words)",
            format!("{:?}", p.h_limit_raw),
            format!("{:?}", hw.h_limit_raw),
        ),
        (
            "law.alpha (raw word)",
            p.alpha_raw.to_string(),
            hw.alpha_raw.to_string(),
        ),
        (
            "law.t0 (samples)",
            p.t0_samples.to_string(),
            hw.t0_samples.to_string(),
        ),
        (
            "io.dac_offset_v (code)",
            p.dac_offset_code.to_string(),
            hw.dac_offset_code.to_string(),
        ),
        (
            "io.dac_bits (min code)",
            p.dac_min.to_string(),
            hw.dac_min.to_string(),
        ),
        (
            "io.dac_bits (max code)",
            p.dac_max.to_string(),
            hw.dac_max.to_string(),
        ),
        (
            "io.adc_bits (min code)",
            p.adc_min.to_string(),
            hw.adc_min.to_string(),
        ),
        (
            "io.adc_bits (max code)",
            p.adc_max.to_string(),
            hw.adc_max.to_string(),
        ),
    ];
    for (what, mine, theirs) in constants {
        if mine != theirs {
            return Err(refuse(
                what,
                format!("is {mine}, but the hardware has {theirs} built in (a constant, not a bank word)"),
            ));
        }
    }
    if p.u_applied.word_length > hw.u_applied.word_length {
        return Err(refuse(
            "signal u_applied",
            format!(
                "needs {} for |u| <= h_limit + f_limit, the hardware has {}",
                p.u_applied, hw.u_applied
            ),
        ));
    }
    for (mine, (_, theirs)) in p.signals().into_iter().zip(hw.signals()) {
        if mine.1.format.word_length > theirs.format.word_length
            || mine.1.format.frac() != theirs.format.frac()
        {
            return Err(refuse(
                format!("signal {}", mine.0),
                format!(
                    "has the proven bound {:.6e}, which needs {}; the hardware has {} (at most {:.6e})",
                    mine.1.bound,
                    mine.1.format,
                    theirs.format,
                    theirs.format.max_value()
                ),
            ));
        }
    }
    if p.output_error_bound > spec.hardware.output_error_lsb {
        return Err(refuse(
            "the output error bound",
            format!(
                "is {:.4} DAC LSB in the hardware's fraction bits, over the budget hardware.output_error_lsb = {}",
                p.output_error_bound, spec.hardware.output_error_lsb
            ),
        ));
    }
    for (mine, theirs) in p.signals_mut().into_iter().zip(hw.signals()) {
        mine.format = theirs.1.format;
    }
    p.u_applied = hw.u_applied;
    if hw.state_guard {
        crate::guard::guard_states(&mut p)?;
    }
    Ok(p)
}

/// The coefficient formats of a family at `bits`: at each position the fraction bits of the
/// member with the largest magnitude there, so every member's value fits.
fn merged_coefficients(template: &mut Plan, singles: &[Plan], bits: u32) {
    let values: Vec<Vec<f64>> = singles
        .iter()
        .map(|s| s.coefficients().iter().map(|(_, c)| c.value).collect())
        .collect();
    for (k, c) in template.coefficients_mut().into_iter().enumerate() {
        let frac = values
            .iter()
            .map(|v| coef(v[k], bits).format.frac())
            .min()
            .unwrap_or(bits as i32 - 1);
        c.format = Format::signed(bits, bits as i32 - frac);
    }
    template.coefficient_report.coefficient_bits = bits;
}

/// Designs every member of `spec`'s family (a spec without `[family]` is a family of one) and
/// plans them together ([`plan_family`]).
pub fn plan_spec(spec: &Spec) -> Result<FamilyPlan, PlanError> {
    let members = spec.family_members()?;
    let labels: Vec<String> = members
        .iter()
        .map(|m| avc_design::family::member_label(&m.frequencies_hz))
        .collect();
    let designs: Vec<Design> = members
        .iter()
        .zip(&labels)
        .map(|(m, l)| avc_design::design(&m.spec).map_err(|e| member_err(l, e.into())))
        .collect::<Result<_, _>>()?;
    let inputs: Vec<MemberInput> = members
        .iter()
        .zip(&designs)
        .zip(labels)
        .map(|((m, d), label)| MemberInput {
            label,
            frequencies_hz: m.frequencies_hz.clone(),
            spec: &m.spec,
            design: d,
        })
        .collect();
    plan_family(&inputs)
}

/// Plans a family: each member alone first, then common formats (the widest coefficient word,
/// the most fraction bits per signal group), widened until every member passes the proof in them.
pub fn plan_family(members: &[MemberInput]) -> Result<FamilyPlan, PlanError> {
    let first = members
        .first()
        .ok_or_else(|| PlanError::Unplannable("a family needs at least one member".into()))?;
    let singles: Vec<Plan> = members
        .iter()
        .map(|m| plan(m.spec, m.design, PlanKind::Analysed).map_err(|e| member_err(&m.label, e)))
        .collect::<Result<_, _>>()?;
    let mut notes = Vec::new();
    let mut bits = singles
        .iter()
        .map(|p| p.coefficient_report.coefficient_bits)
        .max()
        .unwrap_or(18);
    let each = singles.iter().map(fracs_of);
    let mut fracs = each.fold(fracs_of(&singles[0]), |a, b| a.max(&b));
    let budget = first.spec.hardware.output_error_lsb;
    for _ in 0..MAX_WIDENING {
        let mut template = singles[0].clone();
        merged_coefficients(&mut template, &singles, bits);
        let mut evaluated = Vec::new();
        let mut widen_coefficients = None;
        let mut widen_fracs = None;
        for m in members {
            match plan_with(m.spec, m.design, &template, fracs.clone()) {
                Ok(p) if p.output_error_bound > budget => {
                    widen_fracs = Some(format!(
                        "{}: output error {:.4} LSB > {budget} in the common fraction bits",
                        m.label, p.output_error_bound
                    ));
                    evaluated.push(p);
                }
                Ok(p) => evaluated.push(p),
                Err(e @ (PlanError::DoesNotFit { .. } | PlanError::QuantisedUnstable { .. })) => {
                    widen_coefficients = Some(format!("{}: {e}", m.label));
                    break;
                }
                Err(e) => return Err(member_err(&m.label, e)),
            }
        }
        if let Some(why) = widen_coefficients {
            bits += 1;
            notes.push(format!("{why}; coefficients widen to {bits} bits"));
            if bits > MAX_COEFFICIENT_BITS {
                return Err(PlanError::Unplannable(format!(
                    "no coefficient word up to {MAX_COEFFICIENT_BITS} bits holds every member: {why}"
                )));
            }
            continue;
        }
        if let Some(why) = widen_fracs {
            fracs = fracs.widened();
            notes.push(format!("{why}; one more fraction bit in every group"));
            continue;
        }
        // The hardware's signal words: the widest any member needs.
        let mut hw = evaluated[0].clone();
        for other in &evaluated[1..] {
            let widths: Vec<Format> = other.signals().iter().map(|(_, s)| s.format).collect();
            for (mine, theirs) in hw.signals_mut().into_iter().zip(widths) {
                if theirs.word_length > mine.format.word_length {
                    mine.format = theirs;
                }
            }
            if other.u_applied.word_length > hw.u_applied.word_length {
                hw.u_applied = other.u_applied;
            }
        }
        // A switch starts the new member's observer from the old member's state: that
        // transient is outside each member's range proof (which assumes the member ran from
        // reset). One integer bit of headroom on every signal covers the transients measured
        // in lock-step; it is a measured margin, not a proof.
        for s in hw.signals_mut() {
            s.format.word_length += SWITCH_HEADROOM_BITS;
            s.format.integer_length += SWITCH_HEADROOM_BITS as i32;
        }
        notes.push(format!(
            "every signal word carries {SWITCH_HEADROOM_BITS} integer bit(s) of headroom for the transient after a switch between members (measured in lock-step, not proven)"
        ));
        // The single plan's guard note speaks of its own formats; the member's own replaces it.
        hw.notes = singles[0]
            .notes
            .iter()
            .filter(|n| !n.starts_with("state guard:"))
            .cloned()
            .collect();
        hw.state_guard = first.spec.coefficient_bank().is_run_time();
        let planned: Vec<MemberPlan> = members
            .iter()
            .map(|m| {
                plan_in_formats(m.spec, m.design, &hw)
                    .map(|plan| MemberPlan {
                        label: m.label.clone(),
                        frequencies_hz: m.frequencies_hz.clone(),
                        plan,
                    })
                    .map_err(|e| member_err(&m.label, e))
            })
            .collect::<Result<_, _>>()?;
        if hw.state_guard {
            notes.push(format!(
                "state guard: each of the {} members' proven state bounds lies inside the hardware's state formats, so the saturation of the state writes cannot act for a member running from reset; only a switch's transient could reach it (state_clamped shows it)",
                planned.len()
            ));
        }
        let mut planned = planned;
        planned[0].plan.notes = hw.notes.clone();
        if hw.state_guard {
            let note = crate::guard::guard_note(&planned[0].plan);
            planned[0].plan.notes.push(note);
        }
        let bound_by = hw
            .signals()
            .iter()
            .enumerate()
            .map(|(k, (name, _))| {
                let best = planned
                    .iter()
                    .max_by(|a, b| {
                        a.plan.signals()[k]
                            .1
                            .bound
                            .total_cmp(&b.plan.signals()[k].1.bound)
                    })
                    .map(|m| m.label.clone())
                    .unwrap_or_default();
                (name.clone(), best)
            })
            .collect();
        return Ok(FamilyPlan {
            members: planned,
            single: singles[0].clone(),
            bound_by,
            notes,
        });
    }
    Err(PlanError::Unplannable(format!(
        "the family's formats did not settle within {MAX_WIDENING} widenings"
    )))
}
