//! Lowers a fixed-point plan to the datapath IR: the interface and the dataflow graph of one sample.

use crate::error::{HdlError, Result};
use crate::interface::Interface;
use crate::ir::{
    common_ty, mul_ty, sum_ty, Cmp, CoefEntry, Graph, Node, Op, Sink, Source, Ty, ValueId,
};
use crate::names;
use crate::passes::prune;

#[path = "lower_observer.rs"]
mod observer;
use avc_design::spec::LawForm;
use avc_plan::{Coef, Plan};
use observer::observer_update;

fn plan_err(plan: &Plan, reason: impl Into<String>) -> HdlError {
    HdlError::Plan {
        plan: plan.name.clone(),
        reason: reason.into(),
    }
}

/// Signed width holding every integer in [lo, hi].
pub fn signed_width_holding(lo: i128, hi: i128) -> u32 {
    let mut w = 1;
    while !(Ty::signed(w, 0).contains(lo) && Ty::signed(w, 0).contains(hi)) {
        w += 1;
    }
    w.max(2)
}

/// Builds the graph node by node, folding nothing but zero coefficients (and not even those
/// when the coefficients live in a run-time bank: another set may need the product).
struct Builder {
    nodes: Vec<Node>,
    coefficients: Vec<CoefEntry>,
    /// Bank index of every coefficient by its graph name, when the coefficients live in a bank.
    bank: Option<std::collections::HashMap<String, usize>>,
}

impl Builder {
    fn push(&mut self, name: impl Into<String>, op: Op, ty: Ty) -> ValueId {
        self.nodes.push(Node {
            name: name.into(),
            op,
            ty,
        });
        self.nodes.len() - 1
    }

    fn ty(&self, v: ValueId) -> Ty {
        self.nodes[v].ty
    }

    fn input(&mut self, name: &str, s: Source, ty: Ty) -> ValueId {
        self.push(name, Op::Input(s), ty)
    }

    fn constant(&mut self, name: impl Into<String>, raw: i128, ty: Ty) -> ValueId {
        self.push(name, Op::Const(raw), ty)
    }

    /// A coefficient node, or None when its word is zero (its products vanish exactly).
    fn coef(&mut self, name: String, c: &Coef) -> Option<ValueId> {
        let bank = self.bank.as_ref().and_then(|b| b.get(&name).copied());
        self.coefficients.push(CoefEntry {
            name: name.clone(),
            value: c.value,
            quantised: c.quantised(),
            raw: c.raw,
            format: c.format,
            used: c.raw != 0 || bank.is_some(),
        });
        if let Some(k) = bank {
            Some(self.input(&format!("c_{name}"), Source::Coef(k), Ty::of(c.format)))
        } else if c.raw == 0 {
            None
        } else {
            Some(self.constant(format!("c_{name}"), c.raw as i128, Ty::of(c.format)))
        }
    }

    fn mul(&mut self, name: impl Into<String>, a: ValueId, b: ValueId) -> ValueId {
        let ty = mul_ty(self.ty(a), self.ty(b));
        self.push(name, Op::Mul(a, b), ty)
    }

    fn add(&mut self, name: impl Into<String>, a: ValueId, b: ValueId) -> ValueId {
        let ty = sum_ty(self.ty(a), self.ty(b));
        self.push(name, Op::Add(a, b), ty)
    }

    fn sub(&mut self, name: impl Into<String>, a: ValueId, b: ValueId) -> ValueId {
        let ty = sum_ty(self.ty(a), self.ty(b));
        self.push(name, Op::Sub(a, b), ty)
    }

    fn narrow(&mut self, name: impl Into<String>, a: ValueId, to: Ty) -> ValueId {
        self.push(name, Op::Narrow(a), to)
    }

    /// Exact sum of the terms (balanced adder tree), then one narrowing to `to`.
    fn sum_narrow(&mut self, name: &str, terms: Vec<ValueId>, to: Ty) -> ValueId {
        if terms.is_empty() {
            return self.constant(format!("{name}_zero"), 0, to);
        }
        let sum = self.sum_tree(name, terms);
        self.narrow(name, sum, to)
    }

    /// The exact sum of the terms as a balanced adder tree (the lone term when there is one).
    fn sum_tree(&mut self, name: &str, terms: Vec<ValueId>) -> ValueId {
        let mut level = terms;
        let mut depth = 0;
        while level.len() > 1 {
            depth += 1;
            let mut next = Vec::with_capacity(level.len().div_ceil(2));
            for (k, pair) in level.chunks(2).enumerate() {
                next.push(match *pair {
                    [a, b] => self.add(format!("{name}_sum{depth}_{k}"), a, b),
                    [a] => a,
                    _ => unreachable!(),
                });
            }
            level = next;
        }
        level[0]
    }

    /// clamp(x, lo, hi) as registered stages: the two compares (their carry chains end in
    /// one-bit registers, never in a mux select or a register enable: that path limited Fmax),
    /// then two selects, then the word in `to` when the selects' common type differs. Also
    /// returns the clamp's "active" flag (x < lo or x > hi) from the same compares.
    fn clamp(
        &mut self,
        name: impl Into<String>,
        x: ValueId,
        lo: ValueId,
        hi: ValueId,
        to: Ty,
    ) -> (ValueId, ValueId) {
        let name = name.into();
        let below = self.push(
            format!("{name}_below"),
            Op::Compare(Cmp::Lt, x, lo),
            Ty::bit(),
        );
        let above = self.push(
            format!("{name}_above"),
            Op::Compare(Cmp::Gt, x, hi),
            Ty::bit(),
        );
        let upper = self.select(format!("{name}_upper"), above, hi, x);
        let joined = common_ty(&[self.ty(lo), self.ty(upper)]);
        let clamped = if joined == to {
            self.select(name.clone(), below, lo, upper)
        } else {
            let s = self.select(format!("{name}_sel"), below, lo, upper);
            self.narrow(name.clone(), s, to)
        };
        let active = self.push(format!("{name}_active"), Op::Or(below, above), Ty::bit());
        (clamped, active)
    }

    fn select(
        &mut self,
        name: impl Into<String>,
        cond: ValueId,
        then: ValueId,
        otherwise: ValueId,
    ) -> ValueId {
        let ty = common_ty(&[self.ty(then), self.ty(otherwise)]);
        self.push(
            name,
            Op::Select {
                cond,
                then,
                otherwise,
            },
            ty,
        )
    }
}

fn check_shape(plan: &Plan, name: &str, rows: &[Vec<Coef>], nr: usize, nc: usize) -> Result<()> {
    if rows.len() != nr || rows.iter().any(|r| r.len() != nc) {
        return Err(plan_err(plan, format!("{name} must be {nr}x{nc}")));
    }
    Ok(())
}

fn check_len<T>(plan: &Plan, name: &str, v: &[T], len: usize) -> Result<()> {
    if v.len() != len {
        return Err(plan_err(
            plan,
            format!("{name} must have {len} entries, has {}", v.len()),
        ));
    }
    Ok(())
}

/// Checks the plan's shapes and the formats the hardware relies on.
fn check_plan(plan: &Plan) -> Result<()> {
    let (n, m, r) = (plan.n, plan.m, plan.r);
    if n == 0 || m == 0 {
        return Err(plan_err(plan, "n and m must be at least 1"));
    }
    let nx = n + r;
    check_shape(plan, "ao", &plan.ao, nx, nx)?;
    check_shape(plan, "bo_u", &plan.bo_u, nx, m)?;
    check_shape(plan, "bo_y", &plan.bo_y, nx, m)?;
    check_shape(plan, "lambda", &plan.lambda, m, r)?;
    check_shape(plan, "psi", &plan.psi, n, r)?;
    check_shape(plan, "f", &plan.f, m, n)?;
    check_shape(plan, "x_i", &plan.x_i, n, n)?;
    check_len(plan, "f_limit", &plan.f_limit, m)?;
    check_len(plan, "h_limit_raw", &plan.h_limit_raw, m)?;
    check_len(plan, "xhat", &plan.xhat, nx)?;
    if !plan.map.is_empty() {
        check_shape(plan, "map", &plan.map, nx, nx)?;
        check_len(plan, "xphys", &plan.xphys, nx)?;
    }
    check_len(plan, "lx", &plan.lx, m)?;
    check_len(plan, "psi_xi", &plan.psi_xi, n)?;
    check_len(plan, "phi_psi_xi", &plan.phi_psi_xi, n)?;
    check_len(plan, "w", &plan.w, n)?;
    check_len(plan, "fw", &plan.fw, m)?;
    check_len(plan, "h_term", &plan.h_term, m)?;
    check_len(plan, "u", &plan.u, m)?;
    check_len(plan, "xw", &plan.xw, n)?;
    if plan.y.frac() != 0 || plan.u_applied.frac() != 0 {
        return Err(plan_err(
            plan,
            "y and u_applied must be integer codes (frac 0)",
        ));
    }
    if plan.dac_min > plan.dac_offset_code || plan.dac_offset_code > plan.dac_max {
        return Err(plan_err(
            plan,
            "the DAC offset code lies outside [dac_min, dac_max]",
        ));
    }
    let phi = Ty::of(plan.phi.format);
    if !phi.contains(plan.phi_one() as i128) || !phi.contains(plan.alpha_raw as i128) {
        return Err(plan_err(
            plan,
            format!("phi's format {} does not hold 1 and alpha", plan.phi.format),
        ));
    }
    let all_formats = plan
        .xhat
        .iter()
        .chain(&plan.xphys)
        .chain(&plan.lx)
        .chain(&plan.psi_xi)
        .chain(&plan.phi_psi_xi)
        .chain(&plan.w)
        .chain(&plan.fw)
        .chain(&plan.h_term)
        .chain(&plan.u)
        .chain(&plan.xw)
        .chain([&plan.phi, &plan.one_minus_phi1, &plan.quad])
        .map(|s| s.format);
    for f in all_formats.chain([plan.y, plan.u_applied]) {
        if f.word_length == 0 || f.word_length > 64 {
            return Err(plan_err(
                plan,
                format!("format {f} has an unsupported word length"),
            ));
        }
    }
    Ok(())
}

/// The graph name of a plan coefficient (`ao[0][1]` -> `ao_0_1`).
pub fn graph_coef_name(plan_name: &str) -> String {
    plan_name
        .replace("][", "_")
        .replace('[', "_")
        .replace(']', "")
}

/// The inputs of one sample: the state, the latched inputs and flags.
struct Sources {
    xhat: Vec<ValueId>,
    phi1: ValueId,
    phi2: ValueId,
    in_si_pending: ValueId,
    t0_reached: ValueId,
    enable: ValueId,
    u_applied: Vec<ValueId>,
    y: Vec<ValueId>,
}

/// The law's shared terms, read by every channel's output.
struct LawTerms {
    lx: Vec<ValueId>,
    w: Vec<ValueId>,
    one_minus_phi1: ValueId,
    phi2_new: ValueId,
}

/// The DAC's constants: (offset, min, max, the clamp's type).
struct DacLimits {
    offset: ValueId,
    min: ValueId,
    max: ValueId,
    ty: Ty,
}

/// Builds the interface description and the dataflow graph of one sample from the plan; with
/// `bank`, every coefficient is a word of the run-time bank instead of a constant. The steps
/// follow the sample: sources, observer update, phi update, the law's terms, each channel's
/// output, the sector test, the sinks.
pub fn build_unpruned(plan: &Plan, bank: bool) -> Result<(Interface, Graph, Vec<CoefEntry>)> {
    check_plan(plan)?;
    let (n, m) = (plan.n, plan.m);
    let mut b = Builder {
        nodes: Vec::new(),
        coefficients: Vec::new(),
        bank: bank.then(|| {
            plan.coefficients()
                .iter()
                .enumerate()
                .map(|(k, (name, _))| (graph_coef_name(name), k))
                .collect()
        }),
    };
    if plan.state_guard != bank {
        return Err(plan_err(
            plan,
            format!(
                "the plan's state_guard is {} but the hardware {} a run-time coefficient bank: plan the spec with the hardware's coefficient_bank",
                plan.state_guard,
                if bank { "has" } else { "has no" }
            ),
        ));
    }
    let src = sources(&mut b, plan);
    let (xhat_new, state_clamp) = observer_update(&mut b, plan, &src, bank);
    let (phi1_new, phi2_new, one) = phi_update(&mut b, plan, &src);
    let law = law_terms(&mut b, plan, &xhat_new, phi1_new, phi2_new, one);
    let dac = dac_limits(&mut b, plan);
    let mut sinks = Vec::new();
    for c in 0..m {
        channel_output(&mut b, plan, c, &law, &dac, &mut sinks);
    }
    let in_si = sector_test(&mut b, plan, n, &law);
    for (i, &x) in xhat_new.iter().enumerate() {
        sinks.push((Sink::Xhat(i), x));
    }
    sinks.push((Sink::Phi1, phi1_new));
    sinks.push((Sink::Phi2, phi2_new));
    sinks.push((Sink::InSiPending, in_si));
    if let Some(c) = state_clamp {
        sinks.push((Sink::StateClamp, c));
    }
    sinks.sort();
    let interface = interface(plan, dac.ty)?;
    let graph = Graph {
        nodes: b.nodes,
        sinks,
    };
    graph.check()?;
    Ok((interface, graph, b.coefficients))
}

/// 1. The sources: the state, the flags and the latched inputs.
fn sources(b: &mut Builder, plan: &Plan) -> Sources {
    let (m, nx) = (plan.m, plan.n + plan.r);
    let phi_ty = Ty::of(plan.phi.format);
    let bit = Ty::bit();
    let xhat: Vec<ValueId> = (0..nx)
        .map(|i| {
            b.input(
                &format!("xhat{i}"),
                Source::Xhat(i),
                Ty::of(plan.xhat[i].format),
            )
        })
        .collect();
    let phi1 = b.input("phi1", Source::Phi1, phi_ty);
    let phi2 = b.input("phi2", Source::Phi2, phi_ty);
    let in_si_pending = b.input("in_si_pending", Source::InSiPending, bit);
    let t0_reached = b.input("t0_reached", Source::T0Reached, bit);
    let enable = b.input("enable", Source::Enable, bit);
    let u_applied: Vec<ValueId> = (0..m)
        .map(|c| {
            b.input(
                &format!("u_applied{c}"),
                Source::UApplied(c),
                Ty::of(plan.u_applied),
            )
        })
        .collect();
    let y: Vec<ValueId> = (0..m)
        .map(|c| b.input(&format!("adc_code{c}"), Source::AdcCode(c), Ty::of(plan.y)))
        .collect();

    Sources {
        xhat,
        phi1,
        phi2,
        in_si_pending,
        t0_reached,
        enable,
        u_applied,
        y,
    }
}

/// 3. The phi update: decay after t0 inside the sector, reset to one when disabled; returns
///    `(phi1_new, phi2_new, the constant one)`.
fn phi_update(b: &mut Builder, plan: &Plan, src: &Sources) -> (ValueId, ValueId, ValueId) {
    let phi_ty = Ty::of(plan.phi.format);
    let bit = Ty::bit();
    let (phi1, phi2) = (src.phi1, src.phi2);
    let (t0_reached, in_si_pending, enable) = (src.t0_reached, src.in_si_pending, src.enable);
    let rho = b.coef("rho".into(), &plan.rho);
    let one = b.constant("c_phi_one", plan.phi_one() as i128, phi_ty);
    let alpha = b.constant("c_alpha", plan.alpha_raw as i128, phi_ty);
    let (phi1_decayed, phi2_decayed) = match rho {
        Some(rho) => {
            let p1 = b.mul("phi1_rho_prod", phi1, rho);
            let p2 = b.mul("phi2_rho_prod", phi2, rho);
            (
                b.narrow("phi1_decayed", p1, phi_ty),
                b.narrow("phi2_decayed", p2, phi_ty),
            )
        }
        None => {
            let z = b.constant("phi_zero", 0, phi_ty);
            (z, z)
        }
    };
    let decay = b.push("phi_decays", Op::And(t0_reached, in_si_pending), bit);
    let phi2_above_alpha = b.push("phi2_above_alpha", Op::Compare(Cmp::Gt, phi2, alpha), bit);
    let decay2 = b.push("phi2_decays", Op::And(decay, phi2_above_alpha), bit);
    let phi1_on = b.select("phi1_on", decay, phi1_decayed, phi1);
    let phi2_on = b.select("phi2_on", decay2, phi2_decayed, phi2);
    let phi1_new = b.select("phi1_new", enable, phi1_on, one);
    let phi2_new = b.select("phi2_new", enable, phi2_on, one);

    (phi1_new, phi2_new, one)
}

/// 4. The law's terms on the new xhat and phi: lambda xi and w = z - phi1 psi xi.
fn law_terms(
    b: &mut Builder,
    plan: &Plan,
    xhat_new: &[ValueId],
    phi1_new: ValueId,
    phi2_new: ValueId,
    one: ValueId,
) -> LawTerms {
    let (n, m, nx) = (plan.n, plan.m, plan.n + plan.r);
    // 4. The law on the new xhat and phi, through the physical estimates: the state itself, or
    // narrow(T xhat) in another realization.
    let phys: Vec<ValueId> = if plan.map.is_empty() {
        xhat_new.to_vec()
    } else {
        (0..nx)
            .map(|i| {
                let mut terms = Vec::new();
                for (j, &x) in xhat_new.iter().enumerate() {
                    if let Some(k) = b.coef(format!("map_{i}_{j}"), &plan.map[i][j]) {
                        terms.push(b.mul(format!("xphys{i}_map{j}_prod"), k, x));
                    }
                }
                b.sum_narrow(&format!("xphys{i}"), terms, Ty::of(plan.xphys[i].format))
            })
            .collect()
    };
    let zhat = &phys[..n];
    let xihat = &phys[n..];
    let mut lx = Vec::with_capacity(m);
    for c in 0..m {
        let mut terms = Vec::new();
        for (i, &x) in xihat.iter().enumerate() {
            if let Some(k) = b.coef(format!("lambda_{c}_{i}"), &plan.lambda[c][i]) {
                terms.push(b.mul(format!("lx{c}_lambda{i}_prod"), k, x));
            }
        }
        lx.push(b.sum_narrow(&format!("lx{c}"), terms, Ty::of(plan.lx[c].format)));
    }
    let mut w = Vec::with_capacity(n);
    for (i, &z) in zhat.iter().enumerate() {
        let mut terms = Vec::new();
        for (j, &x) in xihat.iter().enumerate() {
            if let Some(k) = b.coef(format!("psi_{i}_{j}"), &plan.psi[i][j]) {
                terms.push(b.mul(format!("psi_xi{i}_psi{j}_prod"), k, x));
            }
        }
        let psi_xi = b.sum_narrow(&format!("psi_xi{i}"), terms, Ty::of(plan.psi_xi[i].format));
        let p = b.mul(format!("phi_psi_xi{i}_prod"), phi1_new, psi_xi);
        let phi_psi_xi = b.narrow(
            format!("phi_psi_xi{i}"),
            p,
            Ty::of(plan.phi_psi_xi[i].format),
        );
        let d = b.sub(format!("w{i}_diff"), z, phi_psi_xi);
        w.push(b.narrow(format!("w{i}"), d, Ty::of(plan.w[i].format)));
    }
    let omp_diff = b.sub("one_minus_phi1_diff", one, phi1_new);
    let one_minus_phi1 = b.narrow(
        "one_minus_phi1",
        omp_diff,
        Ty::of(plan.one_minus_phi1.format),
    );
    LawTerms {
        lx,
        w,
        one_minus_phi1,
        phi2_new,
    }
}

/// The DAC code's limits and offset, as constants.
fn dac_limits(b: &mut Builder, plan: &Plan) -> DacLimits {
    let dac_ty = Ty::signed(
        signed_width_holding(plan.dac_min as i128, plan.dac_max as i128),
        0,
    );
    let offset_ty = Ty::signed(
        signed_width_holding(plan.dac_offset_code as i128, plan.dac_offset_code as i128),
        0,
    );
    let dac_offset = b.constant("c_dac_offset", plan.dac_offset_code as i128, offset_ty);
    let dac_min = b.constant("c_dac_min", plan.dac_min as i128, dac_ty);
    let dac_max = b.constant("c_dac_max", plan.dac_max as i128, dac_ty);
    DacLimits {
        offset: dac_offset,
        min: dac_min,
        max: dac_max,
        ty: dac_ty,
    }
}

/// 5. Channel c's output: the saturated law, its DAC code and the saturation flags.
fn channel_output(
    b: &mut Builder,
    plan: &Plan,
    c: usize,
    law: &LawTerms,
    dac: &DacLimits,
    sinks: &mut Vec<(Sink, ValueId)>,
) {
    let (lx, w, one_minus_phi1, phi2_new) = (&law.lx, &law.w, law.one_minus_phi1, law.phi2_new);
    let (dac_offset, dac_min, dac_max, dac_ty) = (dac.offset, dac.min, dac.max, dac.ty);
    let fw_ty = Ty::of(plan.fw[c].format);
    let mut terms = Vec::new();
    for (i, &wi) in w.iter().enumerate() {
        if let Some(k) = b.coef(format!("f_{c}_{i}"), &plan.f[c][i]) {
            terms.push(b.mul(format!("fw{c}_f{i}_prod"), k, wi));
        }
    }
    let fw = b.sum_narrow(&format!("fw{c}"), terms, fw_ty);
    let f_lim = match b.coef(format!("f_limit_{c}"), &plan.f_limit[c]) {
        Some(k) => {
            let p = b.mul(format!("f_lim{c}_prod"), k, phi2_new);
            b.narrow(format!("f_lim{c}"), p, fw_ty)
        }
        None => b.constant(format!("f_lim{c}_zero"), 0, fw_ty),
    };
    let zero = b.constant(format!("c_f_lim{c}_zero"), 0, fw_ty);
    let neg_diff = b.sub(format!("f_lim{c}_neg_diff"), zero, f_lim);
    let neg_f_lim = b.narrow(format!("f_lim{c}_neg"), neg_diff, fw_ty);
    let (fsat, f_saturated) = b.clamp(format!("fsat{c}"), fw, neg_f_lim, f_lim, fw_ty);
    let u_ty = Ty::of(plan.u[c].format);
    let h_term_ty = Ty::of(plan.h_term[c].format);
    let (u, h_saturated) = match plan.form {
        LawForm::Inner => {
            let lx_ty = Ty::of(plan.lx[c].format);
            let h = plan.h_limit_raw[c] as i128;
            let hi = b.constant(format!("c_h_limit{c}"), h, lx_ty);
            let lo = b.constant(format!("c_h_limit{c}_neg"), -h, lx_ty);
            let (hsat, flag) = b.clamp(format!("hsat{c}"), lx[c], lo, hi, lx_ty);
            let p = b.mul(format!("h_term{c}_prod"), one_minus_phi1, hsat);
            let h_term = b.narrow(format!("h_term{c}"), p, h_term_ty);
            let s = b.add(format!("u{c}_sum"), h_term, fsat);
            (b.narrow(format!("u{c}"), s, u_ty), flag)
        }
        LawForm::Outer => {
            let h = plan.h_limit_raw[c] as i128;
            let hi = b.constant(format!("c_h_limit{c}"), h, u_ty);
            let lo = b.constant(format!("c_h_limit{c}_neg"), -h, u_ty);
            let p = b.mul(format!("h_term{c}_prod"), one_minus_phi1, lx[c]);
            let h_term = b.narrow(format!("h_term{c}"), p, h_term_ty);
            let s_sum = b.add(format!("s{c}_sum"), h_term, fsat);
            let s = b.narrow(format!("s{c}"), s_sum, u_ty);
            b.clamp(format!("u{c}"), s, lo, hi, u_ty)
        }
    };
    let int_width = if u_ty.frac > 0 {
        (u_ty.width as i32 - u_ty.frac).max(1) as u32 + 1
    } else {
        (u_ty.width as i32 - u_ty.frac) as u32
    };
    let u_code = b.narrow(format!("u{c}_code"), u, Ty::signed(int_width.max(2), 0));
    let dac_sum = b.add(format!("dac{c}_sum"), u_code, dac_offset);
    let (dac, _) = b.clamp(format!("dac{c}_pending"), dac_sum, dac_min, dac_max, dac_ty);
    sinks.push((Sink::DacPending(c), dac));
    sinks.push((Sink::HSaturated(c), h_saturated));
    sinks.push((Sink::FSaturated(c), f_saturated));
}

/// 6. The sector test for the next sample: w' X w <= phi2^2.
fn sector_test(b: &mut Builder, plan: &Plan, n: usize, law: &LawTerms) -> ValueId {
    let (w, phi2_new) = (&law.w, law.phi2_new);
    let bit = Ty::bit();
    let mut quad_terms = Vec::new();
    for i in 0..n {
        let mut terms = Vec::new();
        for (j, &wj) in w.iter().enumerate() {
            if let Some(k) = b.coef(format!("x_i_{i}_{j}"), &plan.x_i[i][j]) {
                terms.push(b.mul(format!("xw{i}_x{j}_prod"), k, wj));
            }
        }
        let xw = b.sum_narrow(&format!("xw{i}"), terms, Ty::of(plan.xw[i].format));
        quad_terms.push(b.mul(format!("quad_w{i}_prod"), w[i], xw));
    }
    let quad_ty = Ty::of(plan.quad.format);
    let quad = b.sum_narrow("quad", quad_terms, quad_ty);
    let phi2_sq_prod = b.mul("phi2_sq_prod", phi2_new, phi2_new);
    let phi2_sq = b.narrow("phi2_sq", phi2_sq_prod, quad_ty);
    b.push("in_si_new", Op::Compare(Cmp::Le, quad, phi2_sq), bit)
}

/// The module's interface, after checking the plan's input formats hold the converters.
fn interface(plan: &Plan, dac_ty: Ty) -> Result<Interface> {
    let (m, nx) = (plan.m, plan.n + plan.r);
    let phi_ty = Ty::of(plan.phi.format);
    let adc_width = signed_width_holding(plan.adc_min as i128, plan.adc_max as i128);
    let y_ty = Ty::of(plan.y);
    if !y_ty.signed || y_ty.width < adc_width {
        return Err(plan_err(
            plan,
            format!(
                "y's format {} does not hold the {adc_width}-bit ADC code",
                plan.y
            ),
        ));
    }
    let u_applied_ty = Ty::of(plan.u_applied);
    if !u_applied_ty.signed {
        return Err(plan_err(plan, "u_applied must be signed"));
    }
    Ok(Interface {
        module: names::module_name(&plan.name, crate::interface::PORT_BASE_NAMES)?,
        m,
        adc_width,
        dac_width: dac_ty.width,
        y: y_ty,
        u_applied: u_applied_ty,
        xhat: (0..nx).map(|i| Ty::of(plan.xhat[i].format)).collect(),
        phi: phi_ty,
        phi_one: plan.phi_one() as i128,
        dac_offset_code: plan.dac_offset_code,
        t0_samples: plan.t0_samples,
        bank_address_width: None,
        table: None,
        state_guard: plan.state_guard,
    })
}

/// [`build_unpruned`], then [`prune`]: the graph every later pass sees.
pub fn build(plan: &Plan, bank: bool) -> Result<(Interface, Graph, Vec<CoefEntry>)> {
    let (interface, graph, coefficients) = build_unpruned(plan, bank)?;
    let graph = prune(graph);
    graph.check()?;
    Ok((interface, graph, coefficients))
}
