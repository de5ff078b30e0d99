//! A run in which the state guard really acts: the host writes a coefficient set that makes the observer grow, the RTL and the clock-level reference compared on every clock, `state_clamped` and `state_clamps` included.
//!
//! The hostile set ([`growing_sets`]) keeps every word inside its format: the first exosystem
//! pair's block of `ao` becomes `[[d, -b], [c, d]]` with d the largest word below or at 1 and
//! b, c the largest magnitudes their formats hold, so its eigenvalues lie outside the unit
//! circle (|lambda|^2 = d^2 + b c > 1) and the pair grows from the ADC input until its writes
//! clamp. Every other state row and the law's columns of the pair are zero, so no other word
//! reads the clamped state (the law's own words stay in range and the model has no overflow to
//! report). The calm set then zeroes the pair's block: the pair is the one-sample response to
//! the input, inside its proof, the clamp stops, and `state_clamped` must stay set.
//!
//! The clamped pair reaches no port, so a design built with its state registers
//! ([`RtlDesign::from_generated_with_state`]) has them compared with the model's after every
//! sample too: a clamp to a wrong bound shows there.

use crate::error::{Result, TbError};
use crate::lockstep_clock::first_difference;
use crate::protocol::{ClockInputs, CoefPort, ProtocolRef, Timing};
use crate::rtl::RtlDesign;
use avc_plan::Plan;
use fixed_model::bank;

/// The two host images of [`growing_sets`] and what the run saw.
#[derive(Debug, Clone, Default)]
pub struct GuardRun {
    /// Clocks compared.
    pub clocks: u64,
    /// The first clock whose ports differ: "clock k: port p: rtl a, reference b".
    pub mismatch: Option<String>,
    /// state_clamps after the growing set's samples, after the calm set's, and after the reset.
    pub clamps_growing: u32,
    pub clamps_calm: u32,
    pub clamped_calm: bool,
    pub clamps_after_reset: u32,
    pub clamped_after_reset: bool,
}

fn refuse(why: String) -> TbError {
    TbError::Behaviour(format!("state guard run: {why}"))
}

/// The growing and the calm coefficient sets of `plan` (raw words in bank order), or why the
/// plan has none (no exosystem pair, or the law reads other coordinates).
pub fn growing_sets(plan: &Plan) -> Result<(Vec<i64>, Vec<i64>)> {
    let (n, r) = (plan.n, plan.r);
    if r < 2 || !plan.map.is_empty() {
        return Err(refuse(format!(
            "needs an exosystem pair in the design's coordinates (r = {r}, map {})",
            if plan.map.is_empty() {
                "empty"
            } else {
                "present"
            }
        )));
    }
    let nx = n + r;
    let (a, b) = (n, n + 1);
    let mut p = plan.clone();
    for i in 0..nx {
        for j in 0..nx {
            p.ao[i][j].raw = 0;
        }
        if i != a && i != b {
            p.bo_u[i].iter_mut().for_each(|c| c.raw = 0);
            p.bo_y[i].iter_mut().for_each(|c| c.raw = 0);
        }
    }
    for row in p.lambda.iter_mut().chain(p.psi.iter_mut()) {
        row[0].raw = 0;
        row[1].raw = 0;
    }
    let calm = bank::raw_words(&p);
    let one_or_max = |f: avc_plan::Format| -> i64 {
        let one = 1i128
            .checked_shl(f.frac().max(0) as u32)
            .unwrap_or(i128::MAX);
        one.min(f.max_raw()) as i64
    };
    p.ao[a][a].raw = one_or_max(p.ao[a][a].format);
    p.ao[b][b].raw = one_or_max(p.ao[b][b].format);
    p.ao[a][b].raw = -(p.ao[a][b].format.max_raw() as i64);
    p.ao[b][a].raw = p.ao[b][a].format.max_raw() as i64;
    let growing = bank::raw_words(&p);
    Ok((growing, calm))
}

/// The inputs of one clock: no reset, ce high, enabled, the host port as given.
fn idle(adc: i64, m: usize) -> ClockInputs {
    ClockInputs {
        rst: false,
        ce: true,
        sample: false,
        enable: true,
        adc: vec![adc; m],
        coef: CoefPort::default(),
    }
}

/// Drives the RTL and the reference with the same inputs on every clock and compares every
/// port after every edge.
struct Pair<'a> {
    rtl: crate::rtl::RtlPorts,
    reference: ProtocolRef,
    timing: &'a Timing,
    clocks: u64,
    m: usize,
    /// The state registers (None: a build without them) and buffers for their words.
    state: Option<&'a crate::state::StateMap>,
    words: (Vec<i64>, Vec<i128>),
}

impl Pair<'_> {
    fn clock(&mut self, inp: &ClockInputs) -> Result<Option<String>> {
        self.rtl.clock(inp)?;
        self.reference.clock(inp)?;
        self.clocks += 1;
        let seen = self.rtl.clock_outputs()?;
        Ok(
            first_difference(&seen, self.reference.outputs()).map(|(port, a, b)| {
                format!(
                    "clock {}: port {port}: rtl {a}, reference {b}",
                    self.clocks - 1
                )
            }),
        )
    }

    /// Writes `image` through the host port and commits it (one word per clock).
    fn load(&mut self, image: &[u32]) -> Result<Option<String>> {
        for (addr, &data) in image.iter().enumerate() {
            let mut inp = idle(0, self.m);
            inp.coef = CoefPort {
                we: true,
                addr: addr as u32,
                data,
                ..CoefPort::default()
            };
            if let Some(d) = self.clock(&inp)? {
                return Ok(Some(d));
            }
        }
        let mut inp = idle(0, self.m);
        inp.coef.commit = true;
        self.clock(&inp)
    }

    /// `samples` strobes of a 15 Hz sine at 1 kHz, `amplitude` codes, each followed by the
    /// busy clocks and one idle clock.
    fn samples(&mut self, samples: u64, amplitude: f64) -> Result<Option<String>> {
        for k in 0..samples {
            let phase = 2.0 * std::f64::consts::PI * 15.0 * k as f64 / 1000.0;
            let code = (amplitude * phase.sin()).round() as i64;
            let mut inp = idle(code, self.m);
            inp.sample = true;
            if let Some(d) = self.clock(&inp)? {
                return Ok(Some(d));
            }
            for _ in 0..self.timing.min_sample_period() {
                if let Some(d) = self.clock(&idle(code, self.m))? {
                    return Ok(Some(d));
                }
            }
            if let Some(d) = self.state_difference()? {
                return Ok(Some(d));
            }
        }
        Ok(None)
    }

    /// The first state register that differs from the model's word (busy is low).
    fn state_difference(&mut self) -> Result<Option<String>> {
        let Some(map) = self.state else {
            return Ok(None);
        };
        let (rtl, model) = &mut self.words;
        self.rtl.internals_into(rtl)?;
        map.model_words_into(self.reference.model(), model);
        Ok(map.first_difference(model, rtl).map(|d| {
            format!(
                "clock {}: state register {} ({}): rtl {}, model {}",
                self.clocks - 1,
                d.register,
                d.model_field,
                d.rtl,
                d.model
            )
        }))
    }

    fn guard(&self) -> (bool, u32) {
        self.reference
            .outputs()
            .bank
            .map_or((false, 0), |b| (b.state_clamped, b.state_clamps))
    }
}

/// The hostile run on `design` (which must have a bank): reset, the growing set for
/// `growing_samples` samples, the calm set for `calm_samples`, then a reset; stops at the first
/// clock whose ports differ.
pub fn run(
    design: &RtlDesign,
    timing: &Timing,
    growing_samples: u64,
    calm_samples: u64,
) -> Result<GuardRun> {
    let plan = design.plan();
    let (growing, calm) = growing_sets(plan)?;
    let layout = bank::layout(plan);
    let amplitude = (plan.adc_max as f64) * 0.6;
    let rtl = design.instantiate()?;
    let internals = rtl.sim().internal_signals().len();
    let state = design.state_map();
    let mut pair = Pair {
        rtl,
        reference: ProtocolRef::from_model(design.model_for_replay(), *timing),
        timing,
        clocks: 0,
        m: plan.m,
        state,
        words: (vec![0; internals], vec![0; state.map_or(0, |s| s.len())]),
    };
    let mut out = GuardRun::default();
    let mut reset = idle(0, plan.m);
    reset.rst = true;
    let stop = |pair: &mut Pair, d: Option<String>, out: &mut GuardRun| {
        out.clocks = pair.clocks;
        out.mismatch = d;
        out.mismatch.is_some()
    };
    let d = pair.clock(&reset)?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    let d = pair.load(&bank::image(&layout, &growing))?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    let d = pair.samples(growing_samples, amplitude)?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    out.clamps_growing = pair.guard().1;
    let d = pair.load(&bank::image(&layout, &calm))?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    let d = pair.samples(calm_samples, amplitude)?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    (out.clamped_calm, out.clamps_calm) = pair.guard();
    let d = pair.clock(&reset)?;
    if stop(&mut pair, d, &mut out) {
        return Ok(out);
    }
    (out.clamped_after_reset, out.clamps_after_reset) = pair.guard();
    Ok(out)
}
