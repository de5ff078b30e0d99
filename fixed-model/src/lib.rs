//! Bit-exact integer model of the per-sample controller, written from the equations and the plan.
//!
//! It follows the arithmetic semantics and the order of operations documented once in the
//! `avc_plan` crate docs, independently of the RTL generator: it exists to catch the generator's
//! mistakes, so it shares none of its datapath description. Every narrowing is range-checked
//! against the planned format; an overflow is an error (a range proof was wrong), never a wrap.
//! The one exception is the state guard of hardware with a run-time bank (`plan.state_guard`):
//! there the observer state writes saturate, as the hardware does, and count when they do.

// Index loops mirror the equations' subscripts (xhat_i = sum_j ao_ij xhat_j), which is the point of this crate.
#![allow(clippy::needless_range_loop)]

pub mod audit;
pub mod bank;
pub mod basis;
mod dd;
pub mod exact;
pub mod table;
pub mod tuning;

use avc_design::controller::{Controller, Status};
use avc_design::spec::{IoSpec, LawForm};
use avc_plan::format::round_half_up;
use avc_plan::{Coef, Format, Plan};
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("overflow: {signal} = {value:.6e} does not fit its format {format}")]
    Overflow {
        signal: String,
        value: f64,
        format: Format,
    },
    #[error("arithmetic overflow of the 128-bit model accumulator in {signal}")]
    Accumulator { signal: String },
    #[error("expected {expected} ADC codes per sample, got {got}")]
    Channels { expected: usize, got: usize },
    #[error("ADC code {code} of channel {channel} is outside [{min}, {max}]")]
    AdcRange {
        channel: usize,
        code: i64,
        min: i64,
        max: i64,
    },
    #[error("coefficient bank: {0}")]
    Bank(String),
    #[error("self-tuning: `{field}`: {reason}")]
    Tuning { field: String, reason: String },
}

/// A word in flight: exact integer and its fraction-bit count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Word {
    pub raw: i128,
    pub frac: i32,
}

impl Word {
    pub fn new(raw: i128, frac: i32) -> Word {
        Word { raw, frac }
    }
    pub fn of_coef(c: &Coef) -> Word {
        Word::new(c.raw as i128, c.format.frac())
    }
    pub fn to_f64(self) -> f64 {
        self.raw as f64 * (-(self.frac as f64)).exp2()
    }
}

/// A signal's name, formatted only when an error names it (the step is a hot path).
#[derive(Debug, Clone, Copy)]
pub struct Sig(pub &'static str, pub Option<usize>);

impl Sig {
    pub fn of(name: &'static str) -> Sig {
        Sig(name, None)
    }
    pub fn at(name: &'static str, index: usize) -> Sig {
        Sig(name, Some(index))
    }
}

impl std::fmt::Display for Sig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.1 {
            Some(i) => write!(f, "{}[{i}]", self.0),
            None => write!(f, "{}", self.0),
        }
    }
}

fn acc_err(signal: Sig) -> ModelError {
    ModelError::Accumulator {
        signal: signal.to_string(),
    }
}

/// Exact product.
pub fn mul(a: Word, b: Word, signal: Sig) -> Result<Word, ModelError> {
    Ok(Word::new(
        a.raw.checked_mul(b.raw).ok_or_else(|| acc_err(signal))?,
        a.frac + b.frac,
    ))
}

/// An exact accumulator: every term is aligned to the largest fraction count seen so far
/// (re-aligning the running sum when a finer term arrives), so the result equals the sum of all
/// terms shifted to their largest fraction count, without collecting them first.
#[derive(Debug, Clone, Copy)]
pub struct Acc {
    raw: i128,
    frac: Option<i32>,
    signal: Sig,
}

impl Acc {
    pub fn new(signal: Sig) -> Acc {
        Acc {
            raw: 0,
            frac: None,
            signal,
        }
    }

    fn shifted(raw: i128, by: i32, signal: Sig) -> Result<i128, ModelError> {
        let factor = 1i128
            .checked_shl(by as u32)
            .ok_or_else(|| acc_err(signal))?;
        raw.checked_mul(factor).ok_or_else(|| acc_err(signal))
    }

    pub fn add(&mut self, t: Word) -> Result<(), ModelError> {
        let frac = self.frac.map_or(t.frac, |f| f.max(t.frac));
        let acc = Self::shifted(self.raw, frac - self.frac.unwrap_or(frac), self.signal)?;
        let term = Self::shifted(t.raw, frac - t.frac, self.signal)?;
        self.raw = acc.checked_add(term).ok_or_else(|| acc_err(self.signal))?;
        self.frac = Some(frac);
        Ok(())
    }

    pub fn add_product(&mut self, a: Word, b: Word) -> Result<(), ModelError> {
        self.add(mul(a, b, self.signal)?)
    }

    pub fn word(&self) -> Word {
        Word::new(self.raw, self.frac.unwrap_or(0))
    }
}

/// Exact sum: every term shifted to the largest fraction count.
pub fn sum(terms: &[Word], signal: Sig) -> Result<Word, ModelError> {
    let mut acc = Acc::new(signal);
    for t in terms {
        acc.add(*t)?;
    }
    Ok(acc.word())
}

/// Rounds half up into `format` and checks the range.
pub fn narrow(w: Word, format: Format, signal: Sig) -> Result<Word, ModelError> {
    let raw = round_half_up(w.raw, w.frac, format.frac());
    if !format.contains(raw) {
        return Err(ModelError::Overflow {
            signal: signal.to_string(),
            value: w.to_f64(),
            format,
        });
    }
    Ok(Word::new(raw, format.frac()))
}

/// Rounds half up into `format`, then saturates to its range (the guarded state write); true
/// when the clamp acted.
pub fn narrow_saturating(w: Word, format: Format) -> (Word, bool) {
    let raw = round_half_up(w.raw, w.frac, format.frac());
    let clamped = raw.clamp(format.min_raw(), format.max_raw());
    (Word::new(clamped, format.frac()), clamped != raw)
}

/// Aligns `w` to `frac` fraction bits exactly (only ever widens here).
fn align(w: Word, frac: i32) -> i128 {
    round_half_up(w.raw, w.frac, frac)
}

/// What the hardware shows for one sample, as raw words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CodeOutput {
    pub dac: Vec<i64>,
    pub phi1: i64,
    pub phi2: i64,
    pub in_si: bool,
    pub h_saturated: Vec<bool>,
    pub f_saturated: Vec<bool>,
}

/// The law's results waiting for the next strobe.
#[derive(Debug, Clone)]
struct Pending {
    dac: Vec<i64>,
    in_si: bool,
    h_saturated: Vec<bool>,
    f_saturated: Vec<bool>,
    /// u before the DAC rounding, as a word (for the error-bound checks).
    u: Vec<Word>,
}

/// The fixed-point controller model.
#[derive(Debug, Clone)]
pub struct FixedModel {
    plan: Plan,
    io: IoSpec,
    xhat: Vec<i128>,
    phi1: i128,
    phi2: i128,
    counter: u64,
    pending: Pending,
    shown: CodeOutput,
    shown_u: Vec<Word>,
    enabled: bool,
    /// Whether phi1, phi2 took a decay step on the last strobe (the decisions, not the result).
    decay: (bool, bool),
    fault: Option<ModelError>,
    /// The coefficients reset loads (those of the plan the model was built from).
    reset_coefficients: Vec<i64>,
    /// The state guard (`plan.state_guard`): whether the last sample's state write clamped,
    /// the sticky `state_clamped` and the saturating `state_clamps` count.
    last_clamped: bool,
    state_clamped: bool,
    state_clamps: u32,
}

impl FixedModel {
    pub fn new(plan: &Plan, io: &IoSpec) -> FixedModel {
        let mut m = FixedModel {
            plan: plan.clone(),
            io: io.clone(),
            xhat: Vec::new(),
            phi1: 0,
            phi2: 0,
            counter: 0,
            pending: Pending {
                dac: Vec::new(),
                in_si: true,
                h_saturated: Vec::new(),
                f_saturated: Vec::new(),
                u: Vec::new(),
            },
            shown: CodeOutput {
                dac: Vec::new(),
                phi1: 0,
                phi2: 0,
                in_si: true,
                h_saturated: Vec::new(),
                f_saturated: Vec::new(),
            },
            shown_u: Vec::new(),
            enabled: true,
            decay: (false, false),
            fault: None,
            reset_coefficients: bank::raw_words(plan),
            last_clamped: false,
            state_clamped: false,
            state_clamps: 0,
        };
        m.reset();
        m
    }

    /// The reset state: xhat = 0, phi = 1, DAC = offset, w = 0 in SI, flags clear.
    pub fn reset(&mut self) {
        let p = &self.plan;
        let one = p.phi_one() as i128;
        let m = p.m;
        self.xhat = vec![0; p.n + p.r];
        self.phi1 = one;
        self.phi2 = one;
        self.counter = 0;
        let zero_u = vec![Word::new(0, p.u[0].format.frac()); m];
        self.pending = Pending {
            dac: vec![p.dac_offset_code; m],
            in_si: true,
            h_saturated: vec![false; m],
            f_saturated: vec![false; m],
            u: zero_u.clone(),
        };
        self.shown = CodeOutput {
            dac: vec![p.dac_offset_code; m],
            phi1: one as i64,
            phi2: one as i64,
            in_si: true,
            h_saturated: vec![false; m],
            f_saturated: vec![false; m],
        };
        self.shown_u = zero_u;
        self.fault = None;
        self.last_clamped = false;
        self.state_clamped = false;
        self.state_clamps = 0;
        let reset = self.reset_coefficients.clone();
        self.set_coefficients(&reset);
    }

    /// The active coefficients' raw words, in bank order.
    pub fn coefficients(&self) -> Vec<i64> {
        bank::raw_words(&self.plan)
    }

    /// Replaces the active coefficients (at a sample boundary; the state is kept). The words
    /// are in bank order and must fit their formats.
    pub fn load_coefficients(&mut self, raws: &[i64]) -> Result<(), ModelError> {
        let coefs = self.plan.coefficients();
        if raws.len() != coefs.len() {
            return Err(ModelError::Bank(format!(
                "{} coefficient words given, the plan has {}",
                raws.len(),
                coefs.len()
            )));
        }
        for ((name, c), &raw) in coefs.iter().zip(raws) {
            if !c.format.contains(raw as i128) {
                return Err(ModelError::Bank(format!(
                    "{name}: raw word {raw} does not fit {}",
                    c.format
                )));
            }
        }
        self.set_coefficients(raws);
        Ok(())
    }

    /// Loads the coefficients of `member`, a plan in the same formats (a family member).
    pub fn retune(&mut self, member: &Plan) -> Result<(), ModelError> {
        let mine = self.plan.coefficients();
        let theirs = member.coefficients();
        let same = mine.len() == theirs.len()
            && mine
                .iter()
                .zip(&theirs)
                .all(|(a, b)| a.1.format == b.1.format)
            && self
                .plan
                .signals()
                .iter()
                .zip(member.signals())
                .all(|(a, b)| a.1.format == b.1.format);
        if !same {
            return Err(ModelError::Bank(format!(
                "{} is not in the formats of {}",
                member.name, self.plan.name
            )));
        }
        self.load_coefficients(&bank::raw_words(member))?;
        let values: Vec<f64> = theirs.iter().map(|(_, c)| c.value).collect();
        self.set_values(&values);
        Ok(())
    }

    fn set_values(&mut self, values: &[f64]) {
        for (c, v) in self.plan.coefficients_mut().into_iter().zip(values) {
            c.value = *v;
        }
    }

    fn set_coefficients(&mut self, raws: &[i64]) {
        // The ideal value is kept where the word did not change (the exact reference uses it).
        for (c, &raw) in self.plan.coefficients_mut().into_iter().zip(raws) {
            if c.raw != raw {
                c.raw = raw;
                c.value = c.quantised();
            }
        }
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Raw observer state words.
    pub fn xhat_raw(&self) -> &[i128] {
        &self.xhat
    }

    /// Raw phi1 word (format `plan.phi.format`): the value the next strobe presents.
    pub fn phi1_raw(&self) -> i128 {
        self.phi1
    }

    /// Raw phi2 word (format `plan.phi.format`): the value the next strobe presents.
    pub fn phi2_raw(&self) -> i128 {
        self.phi2
    }

    /// Enabled strobes since reset or the last disabled one, saturating at `plan.t0_samples`.
    pub fn counter(&self) -> u64 {
        self.counter
    }

    /// DAC codes the law left for the next strobe (presented if it is enabled).
    pub fn pending_dac(&self) -> &[i64] {
        &self.pending.dac
    }

    /// The SI flag the law left for the next strobe.
    pub fn pending_in_si(&self) -> bool {
        self.pending.in_si
    }

    /// The h clamp flags (per channel) the law left for the next strobe.
    pub fn pending_h_saturated(&self) -> &[bool] {
        &self.pending.h_saturated
    }

    /// The f clamp flags (per channel) the law left for the next strobe.
    pub fn pending_f_saturated(&self) -> &[bool] {
        &self.pending.f_saturated
    }

    /// u_applied of channel `c` the last strobe fed the observer: the DAC code it presented
    /// minus the offset (0 when that strobe was disabled, and after reset).
    pub fn last_u_applied(&self, c: usize) -> i64 {
        self.shown.dac[c] - self.plan.dac_offset_code
    }

    /// u before the DAC rounding for the sample last presented, as words of u's format.
    pub fn presented_u(&self) -> &[Word] {
        &self.shown_u
    }

    /// One strobe: present the pending output, then update observer and phi and evaluate the law.
    pub fn step_codes(&mut self, adc: &[i64], enable: bool) -> Result<CodeOutput, ModelError> {
        let p = &self.plan;
        if adc.len() != p.m {
            return Err(ModelError::Channels {
                expected: p.m,
                got: adc.len(),
            });
        }
        for (c, &code) in adc.iter().enumerate() {
            if code < p.adc_min || code > p.adc_max {
                return Err(ModelError::AdcRange {
                    channel: c,
                    code,
                    min: p.adc_min,
                    max: p.adc_max,
                });
            }
        }
        let one = p.phi_one() as i128;
        let dac: Vec<i64> = if enable {
            self.pending.dac.clone()
        } else {
            vec![p.dac_offset_code; p.m]
        };
        let shown = CodeOutput {
            dac: dac.clone(),
            phi1: self.phi1 as i64,
            phi2: self.phi2 as i64,
            in_si: self.pending.in_si,
            h_saturated: self.pending.h_saturated.clone(),
            f_saturated: self.pending.f_saturated.clone(),
        };
        self.shown_u = if enable {
            self.pending.u.clone()
        } else {
            vec![Word::new(0, p.u[0].format.frac()); p.m]
        };
        let u_applied: Vec<i128> = dac
            .iter()
            .map(|d| (*d - p.dac_offset_code) as i128)
            .collect();
        let (xhat, clamped) = observer_update(p, &self.xhat, &u_applied, adc)?;
        self.xhat = xhat;
        self.last_clamped = clamped;
        if clamped {
            self.state_clamped = true;
            self.state_clamps = (self.state_clamps + 1).min(avc_plan::guard::MAX_STATE_CLAMPS);
        }
        self.decay = (false, false);
        if !enable {
            self.phi1 = one;
            self.phi2 = one;
            self.counter = 0;
        } else {
            if self.counter >= p.t0_samples && self.pending.in_si {
                self.decay.0 = true;
                let rho = Word::of_coef(&p.rho);
                let fphi = p.phi.format.frac();
                self.phi1 = narrow(
                    mul(Word::new(self.phi1, fphi), rho, Sig::of("phi1"))?,
                    p.phi.format,
                    Sig::of("phi1"),
                )?
                .raw;
                if self.phi2 > p.alpha_raw as i128 {
                    self.decay.1 = true;
                    self.phi2 = narrow(
                        mul(Word::new(self.phi2, fphi), rho, Sig::of("phi2"))?,
                        p.phi.format,
                        Sig::of("phi2"),
                    )?
                    .raw;
                }
            }
            self.counter = (self.counter + 1).min(p.t0_samples);
        }
        self.pending = control_law(p, &self.xhat, self.phi1, self.phi2)?;
        self.shown = shown.clone();
        self.enabled = enable;
        Ok(shown)
    }

    /// Whether the last sample's state write clamped (always false without the state guard).
    pub fn last_clamped(&self) -> bool {
        self.last_clamped
    }

    /// The sticky `state_clamped` port: a state write clamped since reset.
    pub fn state_clamped(&self) -> bool {
        self.state_clamped
    }

    /// The `state_clamps` port: samples since reset in which a state write clamped, saturating
    /// at [`avc_plan::guard::MAX_STATE_CLAMPS`].
    pub fn state_clamps(&self) -> u32 {
        self.state_clamps
    }

    pub fn last_decay(&self) -> (bool, bool) {
        self.decay
    }

    pub fn last_output(&self) -> &CodeOutput {
        &self.shown
    }

    pub fn io(&self) -> &IoSpec {
        &self.io
    }
}

/// xhat_i <- narrow( sum_j ao[i][j] xhat_j + sum_c bo_u[i][c] u_c + sum_c bo_y[i][c] y_c ),
/// saturating with the state guard (then also: whether a clamp acted).
fn observer_update(
    p: &Plan,
    xhat: &[i128],
    u_applied: &[i128],
    adc: &[i64],
) -> Result<(Vec<i128>, bool), ModelError> {
    let nx = p.n + p.r;
    let mut next = Vec::with_capacity(nx);
    let mut clamped = false;
    for i in 0..nx {
        let name = Sig::at("xhat", i);
        let mut acc = Acc::new(name);
        for j in 0..nx {
            acc.add_product(
                Word::of_coef(&p.ao[i][j]),
                Word::new(xhat[j], p.xhat[j].format.frac()),
            )?;
        }
        for c in 0..p.m {
            acc.add_product(Word::of_coef(&p.bo_u[i][c]), Word::new(u_applied[c], 0))?;
        }
        for c in 0..p.m {
            acc.add_product(Word::of_coef(&p.bo_y[i][c]), Word::new(adc[c] as i128, 0))?;
        }
        if p.state_guard {
            let (w, c) = narrow_saturating(acc.word(), p.xhat[i].format);
            clamped |= c;
            next.push(w.raw);
        } else {
            next.push(narrow(acc.word(), p.xhat[i].format, name)?.raw);
        }
    }
    Ok((next, clamped))
}

/// zhat and xihat: the state itself in the design's coordinates, else
/// `xphys_i = narrow( sum_j map[i][j] xhat_j )`.
fn physical_estimates(p: &Plan, state: Vec<Word>) -> Result<Vec<Word>, ModelError> {
    if p.map.is_empty() {
        return Ok(state);
    }
    p.map
        .iter()
        .zip(&p.xphys)
        .enumerate()
        .map(|(i, (row, s))| {
            let name = Sig::at("xphys", i);
            narrow(dot(row, &state, name)?, s.format, name)
        })
        .collect()
}

fn dot(coefs: &[Coef], words: &[Word], name: Sig) -> Result<Word, ModelError> {
    let mut acc = Acc::new(name);
    for (c, w) in coefs.iter().zip(words) {
        acc.add_product(Word::of_coef(c), *w)?;
    }
    Ok(acc.word())
}

fn clamp_word(x: Word, limit: i128) -> (Word, bool) {
    if x.raw > limit {
        (Word::new(limit, x.frac), true)
    } else if x.raw < -limit {
        (Word::new(-limit, x.frac), true)
    } else {
        (x, false)
    }
}

/// The law (13)/(14) and the SI test on the new state, exactly as the plan's semantics say.
fn control_law(p: &Plan, xhat: &[i128], phi1: i128, phi2: i128) -> Result<Pending, ModelError> {
    let (n, m, r) = (p.n, p.m, p.r);
    let fphi = p.phi.format.frac();
    let state: Vec<Word> = (0..n + r)
        .map(|i| Word::new(xhat[i], p.xhat[i].format.frac()))
        .collect();
    let words = physical_estimates(p, state)?;
    let zhat = &words[..n];
    let xihat = &words[n..];
    let phi1w = Word::new(phi1, fphi);
    let phi2w = Word::new(phi2, fphi);
    let mut w = Vec::with_capacity(n);
    for i in 0..n {
        let psi_xi = narrow(
            dot(&p.psi[i], xihat, Sig::of("psi_xi"))?,
            p.psi_xi[i].format,
            Sig::at("psi_xi", i),
        )?;
        let name = Sig::at("phi_psi_xi", i);
        let ppx = narrow(mul(phi1w, psi_xi, name)?, p.phi_psi_xi[i].format, name)?;
        let name = Sig::at("w", i);
        let diff = sum(&[zhat[i], Word::new(-ppx.raw, ppx.frac)], name)?;
        w.push(narrow(diff, p.w[i].format, name)?);
    }
    let one_minus_phi1 = Word::new(((p.phi_one() as i128) - phi1).max(0), fphi);
    let mut dac = Vec::with_capacity(m);
    let mut hs = Vec::with_capacity(m);
    let mut fs = Vec::with_capacity(m);
    let mut us = Vec::with_capacity(m);
    for c in 0..m {
        let lx = narrow(
            dot(&p.lambda[c], xihat, Sig::of("lx"))?,
            p.lx[c].format,
            Sig::at("lx", c),
        )?;
        let fw = narrow(
            dot(&p.f[c], &w, Sig::of("fw"))?,
            p.fw[c].format,
            Sig::at("fw", c),
        )?;
        let name = Sig::at("f_lim", c);
        let flim = narrow(
            mul(Word::of_coef(&p.f_limit[c]), phi2w, name)?,
            p.fw[c].format,
            name,
        )?;
        let (fsat, f_sat) = clamp_word(fw, flim.raw);
        let name = Sig::at("h_term", c);
        let (u, h_sat) = match p.form {
            LawForm::Inner => {
                let (hsat, h_sat) = clamp_word(lx, p.h_limit_raw[c] as i128);
                let ht = narrow(mul(one_minus_phi1, hsat, name)?, p.h_term[c].format, name)?;
                let name = Sig::at("u", c);
                (narrow(sum(&[ht, fsat], name)?, p.u[c].format, name)?, h_sat)
            }
            LawForm::Outer => {
                let ht = narrow(mul(one_minus_phi1, lx, name)?, p.h_term[c].format, name)?;
                let name = Sig::at("u", c);
                let s = narrow(sum(&[ht, fsat], name)?, p.u[c].format, name)?;
                clamp_word(s, p.h_limit_raw[c] as i128)
            }
        };
        let code = round_half_up(u.raw, u.frac, 0) as i64 + p.dac_offset_code;
        dac.push(code.clamp(p.dac_min, p.dac_max));
        hs.push(h_sat);
        fs.push(f_sat);
        us.push(u);
    }
    let mut quad_terms = Vec::with_capacity(n);
    for i in 0..n {
        let name = Sig::at("xw", i);
        let xw = narrow(dot(&p.x_i[i], &w, name)?, p.xw[i].format, name)?;
        quad_terms.push(mul(w[i], xw, Sig::of("quad"))?);
    }
    let quad = narrow(
        sum(&quad_terms, Sig::of("quad"))?,
        p.quad.format,
        Sig::of("quad"),
    )?;
    let phi2_sq = narrow(
        mul(phi2w, phi2w, Sig::of("phi2_sq"))?,
        p.quad.format,
        Sig::of("phi2_sq"),
    )?;
    let in_si = align(quad, p.quad.format.frac()) <= align(phi2_sq, p.quad.format.frac());
    Ok(Pending {
        dac,
        in_si,
        h_saturated: hs,
        f_saturated: fs,
        u: us,
    })
}

/// The model behind the float controller's interface (y in mm in, u in V out).
pub struct FixedController {
    pub model: FixedModel,
    enabled: bool,
    label: String,
}

impl FixedController {
    pub fn new(plan: &Plan, io: &IoSpec, label: &str) -> Self {
        FixedController {
            model: FixedModel::new(plan, io),
            enabled: true,
            label: label.to_string(),
        }
    }

    /// [`FixedModel::retune`]: loads a family member's coefficients, the state kept.
    pub fn retune(&mut self, member: &Plan) -> Result<(), ModelError> {
        self.model.retune(member)
    }
}

impl Controller for FixedController {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64> {
        let adc = self.model.io.adc_codes_of_mm(y_mm);
        match self.model.step_codes(&adc, self.enabled) {
            Ok(out) => out
                .dac
                .iter()
                .map(|d| self.model.io.u_of_dac_code(*d))
                .collect(),
            Err(e) => {
                if self.model.fault.is_none() {
                    self.model.fault = Some(e);
                }
                vec![0.0; y_mm.len()]
            }
        }
    }

    fn status(&self) -> Status {
        let s = self.model.last_output();
        let one = self.model.plan.phi_one() as f64;
        Status {
            phi1: s.phi1 as f64 / one,
            phi2: s.phi2 as f64 / one,
            in_si: s.in_si,
            h_saturated: s.h_saturated.clone(),
            f_saturated: s.f_saturated.clone(),
        }
    }

    fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
    }

    fn label(&self) -> String {
        self.label.clone()
    }

    fn fault(&self) -> Option<String> {
        self.model.fault.as_ref().map(|e| e.to_string())
    }
}
