//! Range proofs (peak gain, interval arithmetic) and the fraction-bit error budget that produce a [`Plan`].

use crate::format::{quantise, Format};
use crate::realization::{self, Coordinates};
use crate::{Coef, CoefficientReport, Plan, PlanError, PlanKind, SignalPlan};
use avc_design::linalg::{eigenvalues, spectral_radius, Mat};
use avc_design::spec::{HardwareSpec, LawForm};
use avc_design::{Design, Spec};

use crate::coef_set::*;
use crate::fracs::*;

/// The folded coefficients and the ideal observer radius, once the ideal design is known to be
/// plannable (finite, observer and sampled loop stable).
fn preflight(spec: &Spec, design: &Design) -> Result<(Coefficients, f64), PlanError> {
    let folded = fold(spec, design);
    folded.check_finite()?;
    let ideal_radius = spectral_radius(&design.Ao);
    if ideal_radius >= 1.0 {
        return Err(PlanError::Unplannable(format!(
            "the observer Ao is unstable (spectral radius {ideal_radius:.6}): no range can be proven; change the observer (design.observer_process_noise, design.observer_measurement_noise, or design.given.L)"
        )));
    }
    let ideal_loop = design.sampled_closed_loop_radii();
    let worst = ideal_loop[0].max(ideal_loop[1]);
    if worst >= 1.0 {
        return Err(PlanError::Unplannable(
            crate::loop_advice::unstable_sampled_loop(spec, design, worst),
        ));
    }
    Ok((folded, ideal_radius))
}

/// The fraction bits of every signal of a plan.
pub(crate) fn fracs_of(p: &Plan) -> Fracs {
    let f = |v: &[SignalPlan]| v.iter().map(|s| s.format.frac()).collect();
    Fracs {
        x: f(&p.xhat),
        p: f(&p.xphys),
        lx: f(&p.lx),
        psi_xi: f(&p.psi_xi),
        phi_psi_xi: f(&p.phi_psi_xi),
        w: f(&p.w),
        fw: f(&p.fw),
        h_term: f(&p.h_term),
        u: f(&p.u),
        phi: p.phi.format.frac(),
    }
}

/// The analysed plan of `design` with every coefficient in the format `hw` has at its position
/// and the fraction bits `fracs`: the same proof as [`plan`], the formats given instead of chosen.
/// Signal word lengths are this design's own (the caller compares them with the hardware's).
pub(crate) fn plan_with(
    spec: &Spec,
    design: &Design,
    hw: &Plan,
    fracs: Fracs,
) -> Result<Plan, PlanError> {
    let (folded, ideal_radius) = preflight(spec, design)?;
    let set = CoefSet::in_formats_of(&folded, hw)?;
    let bits = hw.coefficient_report.coefficient_bits;
    let report = coefficient_report(spec, design, &set, bits);
    let stable = report.observer_radius_quantised < 1.0
        && report.closed_loop_radius_quantised.iter().all(|r| *r < 1.0);
    if !stable {
        return Err(PlanError::QuantisedUnstable {
            bits,
            detail: format!(
                "in the hardware's coefficient formats: observer spectral radius {:.6}, closed loop {:.6} / {:.6} (phi1 = 1 / 0)",
                report.observer_radius_quantised,
                report.closed_loop_radius_quantised[0],
                report.closed_loop_radius_quantised[1]
            ),
        });
    }
    let eig_limit = spec.hardware.coefficient_eig_tolerance * (1.0 - ideal_radius);
    if report.observer_eig_shift > eig_limit {
        return Err(PlanError::DoesNotFit {
            what: "the observer's coefficients".into(),
            detail: format!(
                "in the hardware's formats move an observer eigenvalue by {:.3e}, more than the tolerance {:.3e} ({} of the stability margin)",
                report.observer_eig_shift, eig_limit, spec.hardware.coefficient_eig_tolerance
            ),
        });
    }
    build(
        spec,
        design,
        PlanKind::Analysed,
        &folded,
        set,
        report,
        Vec::new(),
        Some(fracs),
        Coordinates::Design,
    )
}

/// The plan of `design` with its observer state in `coordinates`.
pub(crate) fn plan_in(
    spec: &Spec,
    design: &Design,
    kind: PlanKind,
    coordinates: Coordinates,
) -> Result<Plan, PlanError> {
    let hw = &spec.hardware;
    let (folded, ideal_radius) = preflight(spec, design)?;
    // In another realization every coefficient is derived from the ideal basis (so the modal
    // form is exact and only the map's own words carry its rounding, as a small output error).
    let folded = match coordinates {
        Coordinates::Design => folded,
        Coordinates::Modal | Coordinates::ScaledModal => {
            let refuse = |e: String| {
                PlanError::Unplannable(format!("{} coordinates: {e}", coordinates.name()))
            };
            let mut tr = realization::modal(&folded.ao).map_err(refuse)?;
            if coordinates == Coordinates::ScaledModal {
                let inputs = avc_design::linalg::block(&[&[&folded.bo_u, &folded.bo_y]]);
                let (u, y) = input_bounds(spec, &folded.h_limit, &folded.f_limit);
                let m = design.m();
                let bounds = [vec![u; m], vec![y; m]].concat();
                tr = realization::scaled(tr, &folded.ao, &inputs, &bounds, MAX_STEPS)
                    .map_err(refuse)?;
            }
            realize(folded, &tr)
        }
    };
    let mut notes = Vec::new();
    // Coefficient words: the multiplier's B port if the quantised design keeps its stability, else wider.
    let widths: Vec<u32> = match kind {
        PlanKind::Analysed | PlanKind::OneWord => {
            vec![hw.multiplier_b_bits, hw.multiplier_a_bits, 35, 43, 52]
        }
        PlanKind::Uniform => vec![32],
    };
    let mut last_err = None;
    for bits in widths {
        let make: Box<dyn Fn(f64) -> Coef> = match kind {
            PlanKind::Analysed | PlanKind::OneWord => Box::new(move |v| coef(v, bits)),
            PlanKind::Uniform => Box::new(|v| coef_in(v, Format::signed(32, 8))),
        };
        let set = CoefSet::make(&folded, &*make);
        let report = coefficient_report(spec, design, &set, bits);
        let stable = report.observer_radius_quantised < 1.0
            && report.closed_loop_radius_quantised.iter().all(|r| *r < 1.0);
        let eig_limit = hw.coefficient_eig_tolerance * (1.0 - ideal_radius);
        if stable && kind == PlanKind::Analysed && report.observer_eig_shift > eig_limit {
            notes.push(format!(
                "{bits}-bit coefficients move an observer eigenvalue by {:.3e} (> {:.3e}, {} of the stability margin); widening",
                report.observer_eig_shift, eig_limit, hw.coefficient_eig_tolerance
            ));
            continue;
        }
        if !stable {
            let detail = format!(
                "observer spectral radius {:.6}, closed loop {:.6} / {:.6} (phi1 = 1 / 0)",
                report.observer_radius_quantised,
                report.closed_loop_radius_quantised[0],
                report.closed_loop_radius_quantised[1]
            );
            if kind == PlanKind::Uniform {
                notes.push(format!("the uniform coefficients lose stability: {detail}"));
            } else {
                notes.push(format!(
                    "{bits}-bit coefficients lose stability ({detail}); widening"
                ));
                last_err = Some(PlanError::QuantisedUnstable { bits, detail });
                continue;
            }
        }
        if kind == PlanKind::Analysed && bits > hw.multiplier_b_bits {
            notes.push(format!(
                "coefficients need {bits} bits, wider than the multiplier's {}-bit B port: products use a split (wider) multiply",
                hw.multiplier_b_bits
            ));
        }
        return build(
            spec,
            design,
            kind,
            &folded,
            set,
            report,
            notes,
            None,
            coordinates,
        );
    }
    Err(last_err.unwrap_or_else(|| PlanError::Unplannable("no coefficient width works".into())))
}

#[allow(clippy::too_many_arguments)]
fn build(
    spec: &Spec,
    design: &Design,
    kind: PlanKind,
    folded: &Coefficients,
    set: CoefSet,
    report: CoefficientReport,
    mut notes: Vec<String>,
    fixed_fracs: Option<Fracs>,
    coordinates: Coordinates,
) -> Result<Plan, PlanError> {
    let (n, m, r) = (design.n(), design.m(), design.r());
    let io = &spec.io;
    let hw = &spec.hardware;
    let CoefSet {
        ao,
        bo_u,
        bo_y,
        map,
        lambda,
        psi,
        f,
        x_i,
        rho,
        f_limit,
    } = set;
    let (q, coef_frac) = quantised_coefficients(
        [&ao, &bo_u, &bo_y, &map, &lambda, &psi, &f, &x_i],
        &rho,
        &f_limit,
        folded,
    );
    let (u_applied_max, y_max) = input_bounds(spec, &q.h_limit, &q.f_limit);
    let (rg, no_range) = proven_ranges(&q, kind, (n, m, r), (u_applied_max, y_max), &mut notes)?;
    let budget = hw.output_error_lsb;
    let fr = match (kind, fixed_fracs) {
        (PlanKind::Analysed | PlanKind::OneWord, Some(fr)) => fr,
        (PlanKind::Analysed | PlanKind::OneWord, None) => {
            choose_fracs(&q, &rg, coef_frac, spec.law.form, n, r, m, budget)?
        }
        (PlanKind::Uniform, _) => Fracs::uniform(n + r, false, n, m, 16, 16),
    };
    let a = analyse(&q, &rg, &fr, coef_frac, spec.law.form, n, r, m);
    // The uniform baseline without a provable range reports "no bound" as infinity; 0 * inf
    // there is no bound either, never NaN.
    let unbounded = |v: f64| {
        if no_range && v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let sig = |b: f64, e: f64, frac: i32| match kind {
        PlanKind::Analysed | PlanKind::OneWord => signal(b, e, frac),
        PlanKind::Uniform => uniform_signal(unbounded(b), unbounded(e)),
    };
    let phi = match kind {
        PlanKind::Analysed | PlanKind::OneWord => SignalPlan {
            format: Format::unsigned(fr.phi as u32 + 1, 1),
            bound: 1.0,
            error: a.phi_err,
        },
        PlanKind::Uniform => uniform_signal(1.0, a.phi_err),
    };
    let sigs = |v: &[(f64, f64)], fracs: &[i32]| -> Vec<SignalPlan> {
        v.iter()
            .zip(fracs)
            .map(|((b, e), f)| sig(*b, *e, *f))
            .collect()
    };
    let u_plans = sigs(&a.u, &fr.u);
    let lx = sigs(&a.lx, &fr.lx);
    let h_limit_raw = (0..m)
        .map(|c| {
            let fmt = match spec.law.form {
                LawForm::Inner => lx[c].format,
                LawForm::Outer => u_plans[c].format,
            };
            quantise(q.h_limit[c], fmt) as i64
        })
        .collect();
    let plan = Plan {
        name: spec.name.clone(),
        kind,
        n,
        m,
        r,
        form: spec.law.form,
        ao,
        bo_u,
        bo_y,
        coordinates,
        xphys: if map.is_empty() {
            Vec::new()
        } else {
            sigs(&a.phys, &fr.p)
        },
        map,
        realization: None,
        lambda,
        psi,
        f,
        x_i,
        alpha_raw: quantise(spec.law.alpha, phi.format) as i64,
        rho,
        f_limit,
        h_limit_raw,
        t0_samples: design.t0_samples,
        dac_offset_code: io.dac_offset_code(),
        dac_min: io.dac_min(),
        dac_max: io.dac_max(),
        adc_min: io.adc_min(),
        adc_max: io.adc_max(),
        y: Format::signed(io.adc_bits, io.adc_bits as i32),
        u_applied: Format::signed_holding(u_applied_max as i128, 0),
        xhat: sigs(&a.xhat, &fr.x),
        one_minus_phi1: phi.clone(),
        phi,
        lx,
        psi_xi: sigs(&a.psi_xi, &fr.psi_xi),
        phi_psi_xi: sigs(&a.phi_psi_xi, &fr.phi_psi_xi),
        w: sigs(&a.w, &fr.w),
        // fw's format also holds f_lim = f_limit * phi2, the clamp's limit.
        fw: a
            .fw
            .iter()
            .zip(&q.f_limit)
            .zip(&fr.fw)
            .map(|(((b, e), fl), f)| sig(b.max(fl + a.phi_err * fl + lsb(*f)), *e, *f))
            .collect(),
        h_term: sigs(&a.h_term, &fr.h_term),
        u: u_plans,
        xw: a
            .xw
            .iter()
            .zip(&fr.w)
            .map(|(b, f)| sig(*b, 0.0, *f))
            .collect(),
        // quad's format also holds phi2^2 <= 1, the other side of the SI comparison.
        quad: sig(a.quad.max(1.0 + lsb(fr.phi)), 0.0, fr.phi),
        output_error_bound: unbounded(a.u_error),
        output_error_budget: budget,
        coefficient_report: report,
        notes: Vec::new(),
        state_guard: false,
    };
    check_signals_finite(&plan, no_range)?;
    width_notes(&plan, kind, hw, &mut notes);
    Ok(Plan { notes, ..plan })
}

/// The quantised coefficients the analysis reasons about, and the fewest fraction bits of
/// the multiplied ones.
fn quantised_coefficients(
    [ao, bo_u, bo_y, map, lambda, psi, f, x_i]: [&Vec<Vec<Coef>>; 8],
    rho: &Coef,
    f_limit: &[Coef],
    folded: &Coefficients,
) -> (Coefficients, i32) {
    let coef_frac = [bo_u, bo_y, map, lambda, psi, f, ao]
        .iter()
        .flat_map(|c| c.iter().flatten())
        .map(|c| c.format.frac())
        .min()
        .unwrap_or(0);
    let q = Coefficients {
        ao: quantised(ao),
        bo_u: quantised(bo_u),
        bo_y: quantised(bo_y),
        lambda: quantised(lambda),
        psi: quantised(psi),
        f: quantised(f),
        x_i: quantised(x_i),
        rho: rho.quantised(),
        f_limit: f_limit.iter().map(Coef::quantised).collect(),
        h_limit: folded.h_limit.clone(),
        map: (!map.is_empty()).then(|| quantised(map)),
    };
    (q, coef_frac)
}

/// Every signal's proven range; the uniform baseline without one gets infinite bounds (and
/// a note). Returns the ranges and whether they are that "no range".
fn proven_ranges(
    q: &Coefficients,
    kind: PlanKind,
    (n, m, r): (usize, usize, usize),
    (u_applied_max, y_max): (f64, f64),
    notes: &mut Vec<String>,
) -> Result<(Ranges, bool), PlanError> {
    let mut no_range = false;
    let rg = match ranges(q, n, r, m, u_applied_max, y_max) {
        Ok(rg) => rg,
        Err(e) if kind == PlanKind::Uniform => {
            no_range = true;
            notes.push(format!(
                "no range can be proven for the uniform baseline ({e}): every bound is infinite"
            ));
            let inf = |k: usize| vec![f64::INFINITY; k];
            Ranges {
                state: inf(n + r),
                phys: inf(n + r),
                lx: inf(m),
                psi_xi: inf(n),
                w: inf(n),
                fw: inf(m),
                error_gain: Mat::from_element(n + r, n + r, f64::INFINITY),
            }
        }
        Err(e) => return Err(e),
    };
    if !no_range {
        check_ranges_finite(&rg)?;
    }
    Ok((rg, no_range))
}

/// The notes on signal widths: uniform formats that can overflow, analysed signals wider
/// than the multiplier's A port.
fn width_notes(plan: &Plan, kind: PlanKind, hw: &HardwareSpec, notes: &mut Vec<String>) {
    if kind == PlanKind::Uniform {
        for (name, s) in plan.signals() {
            if s.bound.is_finite() && s.bound > s.format.max_value() {
                notes.push(format!(
                    "{name}: proven bound {:.4e} exceeds <+/-32,16> (max {:.4e}): can overflow",
                    s.bound,
                    s.format.max_value()
                ));
            }
        }
    }
    for (name, s) in plan.signals() {
        if kind == PlanKind::Analysed
            && s.format.word_length > hw.multiplier_a_bits
            && name_is_multiplied(&name)
        {
            notes.push(format!(
                "{name} is {} bits, wider than the multiplier's {}-bit A port: its products use a split multiply",
                s.format.word_length, hw.multiplier_a_bits
            ));
        }
    }
}

/// Refuses peak-gain ranges that overflowed, before any format is sized from them.
fn check_ranges_finite(rg: &Ranges) -> Result<(), PlanError> {
    let gain_rows: Vec<f64> = rg.error_gain.row_iter().map(|r| r.sum()).collect();
    let groups: [(&str, &'static str, &[f64]); 7] = [
        ("xhat", "proven bound", &rg.state),
        ("xphys", "proven bound", &rg.phys),
        ("lx", "proven bound", &rg.lx),
        ("psi_xi", "proven bound", &rg.psi_xi),
        ("w", "proven bound", &rg.w),
        ("fw", "proven bound", &rg.fw),
        ("xhat", "error gain", &gain_rows),
    ];
    for (prefix, what, values) in groups {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(PlanError::NonFiniteSignal {
                signal: format!("{prefix}[{i}]"),
                what,
                value: values[i],
            });
        }
    }
    Ok(())
}

/// Refuses a plan with a NaN bound or error anywhere, or an infinite one (allowed only as the
/// uniform baseline's documented "no range can be proven").
fn check_signals_finite(plan: &Plan, no_range: bool) -> Result<(), PlanError> {
    let ok = |v: f64| v.is_finite() || (no_range && v == f64::INFINITY);
    for (name, s) in plan.signals() {
        for (what, value) in [("proven bound", s.bound), ("proven error", s.error)] {
            if !ok(value) {
                return Err(PlanError::NonFiniteSignal {
                    signal: name,
                    what,
                    value,
                });
            }
        }
    }
    if !ok(plan.output_error_bound) {
        return Err(PlanError::NonFiniteSignal {
            signal: "u".into(),
            what: "output error bound",
            value: plan.output_error_bound,
        });
    }
    Ok(())
}

fn name_is_multiplied(name: &str) -> bool {
    ["xhat", "xphys", "psi_xi", "w", "lx", "phi"]
        .iter()
        .any(|p| name.starts_with(p))
}

fn coefficient_report(spec: &Spec, design: &Design, set: &CoefSet, bits: u32) -> CoefficientReport {
    let io = &spec.io;
    let aoq = quantised(&set.ao);
    let ideal_eigs = eigenvalues(&design.Ao);
    let q_eigs = eigenvalues(&aoq);
    let shift = ideal_eigs
        .iter()
        .map(|e| {
            q_eigs
                .iter()
                .map(|f| (e - f).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let dac = io.dac_lsb_v();
    let adc = io.adc_lsb_mm();
    let unfold = |c: &Mat, s: f64| c * s;
    let mut bo_u = unfold(&quantised(&set.bo_u), 1.0 / dac);
    let mut bo_y = unfold(&quantised(&set.bo_y), 1.0 / adc);
    // The loop in the physical coordinates the law acts in: (T A T^-1, T B) with the quantised
    // T has the eigenvalues of the realized loop.
    let mut ao_loop = aoq.clone();
    let mut invertible = true;
    if !set.map.is_empty() {
        let tq = quantised(&set.map);
        match tq.clone().try_inverse() {
            Some(tq_inv) => {
                ao_loop = &tq * &aoq * tq_inv;
                bo_u = &tq * bo_u;
                bo_y = &tq * bo_y;
            }
            None => invertible = false,
        }
    }
    let lambda = unfold(&quantised(&set.lambda), dac);
    let f = unfold(&quantised(&set.f), dac);
    let psi = quantised(&set.psi);
    let ideal = design.sampled_closed_loop_radii();
    let quant = if !invertible {
        // A singular quantised map loses a direction of the estimate: no loop to speak of.
        [f64::INFINITY; 2]
    } else {
        avc_design::design::SampledLoop {
            ad: &design.Ad,
            bd: &design.Bd,
            c: &design.plant.C,
            ao: &ao_loop,
            bo_u: &bo_u,
            bo_y: &bo_y,
            f: &f,
            lambda: &lambda,
            psi: &psi,
        }
        .radii()
    };
    CoefficientReport {
        observer_radius_ideal: spectral_radius(&design.Ao),
        observer_radius_quantised: spectral_radius(&aoq),
        observer_eig_shift: shift,
        closed_loop_radius_quantised: quant,
        closed_loop_radius_ideal: ideal,
        coefficient_bits: bits,
        coefficient_words: 0,
    }
}
