//! Lock-step verification: the same stimulus into the fixed-point model and the RTL, every output compared.

use crate::error::{Result, TbError};
use crate::rtl::{RtlDesign, RtlPorts, RtlSample};
use crate::state::StateDifference;
use fixed_model::{CodeOutput, FixedModel};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What one sample of the stimulus does.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// A plain strobe as soon as the previous sample finished (the fastest rate the schedule allows).
    Strobe,
    /// A strobe, with `ce` pulled low for random clocks while the sample computes.
    StrobeWithStalls,
    /// A strobe, then a second strobe while still busy (ignored, sets the sticky overrun flag).
    StrobeDuringBusy,
    /// `sample` high while `ce` is low (must be ignored), then a plain strobe.
    StrobeWhileDisabledClock,
    /// Synchronous reset, then a plain strobe.
    ResetThenStrobe,
}

#[derive(Debug, Clone)]
pub struct Step {
    pub adc: Vec<i64>,
    pub enable: bool,
    pub action: Action,
}

/// A deterministic random-access stimulus: sample k depends only on (seed, k).
pub struct Stimulus {
    pub seed: u64,
    pub m: usize,
    pub adc_min: i64,
    pub adc_max: i64,
    /// Closed-loop y of the workpiece as ADC codes (one Vec per sample), replayed in its segments.
    pub closed_loop: Vec<Vec<i64>>,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Segment length of each stimulus kind.
const SEGMENT: u64 = 4096;

impl Stimulus {
    fn rand(&self, k: u64, salt: u64) -> u64 {
        splitmix(self.seed ^ splitmix(k.wrapping_mul(0x1000_0001).wrapping_add(salt)))
    }

    fn uniform(&self, k: u64, salt: u64) -> i64 {
        let span = (self.adc_max - self.adc_min + 1) as u64;
        self.adc_min + (self.rand(k, salt) % span) as i64
    }

    pub fn step(&self, k: u64) -> Step {
        let segment = k / SEGMENT;
        let within = k % SEGMENT;
        let kind = splitmix(self.seed.wrapping_add(segment)) % 6;
        let adc: Vec<i64> = (0..self.m)
            .map(|c| {
                let salt = c as u64;
                match kind {
                    // uniform random codes over the whole ADC range
                    0 => self.uniform(k, salt),
                    // the extreme codes and their neighbours
                    1 => match self.rand(k, salt) % 4 {
                        0 => self.adc_min,
                        1 => self.adc_max,
                        2 => self.adc_min + 1,
                        _ => self.adc_max - 1,
                    },
                    // slow ramps across the range
                    2 => {
                        let span = self.adc_max - self.adc_min;
                        let pos = (within as i64 * 16 + c as i64 * 1000) % (2 * span);
                        self.adc_min + if pos <= span { pos } else { 2 * span - pos }
                    }
                    // the workpiece's closed-loop y
                    3 if !self.closed_loop.is_empty() => {
                        let n = self.closed_loop.len() as u64;
                        self.closed_loop[((segment * SEGMENT + within) % n) as usize][c]
                    }
                    // small signals around zero (where the law is unsaturated)
                    _ => ((self.rand(k, salt) % 4001) as i64 - 2000)
                        .clamp(self.adc_min, self.adc_max),
                }
            })
            .collect();
        // enable toggles in long stretches, so phi gets through T0 and decays
        let enable = !splitmix(self.seed ^ (k / 1500).wrapping_mul(77)).is_multiple_of(5);
        let r = self.rand(k, 99) % 1000;
        let action = match r {
            0..=19 => Action::StrobeWithStalls,
            20..=22 => Action::StrobeDuringBusy,
            23..=25 => Action::StrobeWhileDisabledClock,
            26 => Action::ResetThenStrobe,
            _ => Action::Strobe,
        };
        Step {
            adc,
            enable,
            action,
        }
    }
}

/// The first difference found.
#[derive(Debug, Clone)]
pub struct Mismatch {
    pub sample: u64,
    pub step: Step,
    /// The output field, or for a state word the RTL register's name (e.g. `st_in_si`).
    pub field: String,
    /// For a state-word mismatch (every output agreed): the register and both values.
    pub state: Option<StateDifference>,
    pub model: CodeOutput,
    pub model_overrun: bool,
    pub rtl: RtlSample,
    pub vcd: Option<PathBuf>,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "mismatch at sample {} in field `{}`",
            self.sample, self.field
        )?;
        writeln!(
            f,
            "  inputs: adc {:?}, enable {}, action {:?}",
            self.step.adc, self.step.enable, self.step.action
        )?;
        if let Some(d) = &self.state {
            writeln!(
                f,
                "  state register `{}`: model {} = {}, rtl = {}",
                d.register, d.model_field, d.model, d.rtl
            )?;
        }
        writeln!(
            f,
            "  model: {} overrun {}",
            describe(&self.model),
            self.model_overrun
        )?;
        write!(
            f,
            "  rtl:   {} overrun {}",
            describe(&self.rtl.shown),
            self.rtl.overrun
        )?;
        if let Some(v) = &self.vcd {
            write!(f, "\n  VCD of the window around it: {}", v.display())?;
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
pub struct LockstepReport {
    pub samples: u64,
    pub mismatches: u64,
    pub first_mismatch: Option<Mismatch>,
    pub seconds: f64,
    pub samples_per_second: f64,
    pub clocks_per_sample: u64,
    pub overrun_strobes: u64,
    pub resets: u64,
    pub stalled_samples: u64,
    /// State registers compared after every sample (0: outputs only).
    pub state_words: usize,
}

/// Whether [`run_with`] compares the state registers after every sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StateCheck {
    /// When the design was built with its state registers ([`RtlDesign::state_map`]).
    #[default]
    Auto,
    /// Always; an error for a design built without them.
    On,
    /// Outputs only (the fast path).
    Off,
}

/// Options of [`run_with`].
#[derive(Debug, Clone, Default)]
pub struct LockstepOptions {
    pub state: StateCheck,
    /// Where to write a VCD of the window around the first mismatch (None: no VCD).
    pub vcd_dir: Option<PathBuf>,
    /// Samples done so far, stored every 4096 samples (for a progress display on another thread).
    pub progress: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
    /// Coefficient sets loaded through the bank's host port during the run (None: never).
    pub reloads: Option<Reloads>,
}

/// Coefficient sets the run loads into a design with a bank: before every `every`-th sample
/// the next set is written word by word and committed, so it becomes active at that sample's
/// strobe (the model loads the same raw words there), and after the sample the RTL's coef_id
/// must be the set's CRC. A reset right after the commit discards it on both sides.
#[derive(Debug, Clone)]
pub struct Reloads {
    /// Host images, in the order they are loaded (cycled).
    pub images: Vec<Vec<u32>>,
    /// The raw words of each set, in bank order (what the model loads).
    pub raws: Vec<Vec<i64>>,
    /// The coef_id of each set.
    pub ids: Vec<u32>,
    pub every: u64,
}

fn describe(o: &CodeOutput) -> String {
    format!(
        "dac {:?} phi1 {} phi2 {} in_si {} h_sat {:?} f_sat {:?}",
        o.dac, o.phi1, o.phi2, o.in_si, o.h_saturated, o.f_saturated
    )
}

/// Compares one sample's outputs field by field; returns the first differing field's name.
pub fn first_difference(
    model: &CodeOutput,
    model_overrun: bool,
    rtl: &RtlSample,
) -> Option<String> {
    let r = &rtl.shown;
    if let Some(c) = (0..model.dac.len()).find(|&c| model.dac[c] != r.dac[c]) {
        return Some(format!("dac_code[{c}]"));
    }
    let fields = [
        ("phi1", model.phi1 != r.phi1),
        ("phi2", model.phi2 != r.phi2),
        ("in_si", model.in_si != r.in_si),
        ("h_saturated", model.h_saturated != r.h_saturated),
        ("f_saturated", model.f_saturated != r.f_saturated),
        ("overrun", model_overrun != rtl.overrun),
    ];
    fields
        .iter()
        .find(|(_, differs)| *differs)
        .map(|(name, _)| name.to_string())
}

/// Drives one step into the RTL per its action; the model is stepped once per accepted strobe.
fn drive(
    rtl: &mut RtlPorts,
    model: &mut FixedModel,
    st: &Step,
    k: u64,
    seed: u64,
    overrun: &mut bool,
) -> Result<(CodeOutput, RtlSample)> {
    match st.action {
        Action::ResetThenStrobe => {
            rtl.reset();
            model.reset();
            *overrun = false;
        }
        Action::StrobeWhileDisabledClock => rtl.strobe_with_ce_low(),
        _ => {}
    }
    let mout = model
        .step_codes(&st.adc, st.enable)
        .map_err(|e| TbError::Model(e.to_string()))?;
    let sample = match st.action {
        Action::StrobeWithStalls => {
            rtl.sample_with_stalls(&st.adc, st.enable, splitmix(seed ^ k))?
        }
        Action::StrobeDuringBusy => {
            *overrun = true;
            rtl.sample_with_busy_strobe(&st.adc, st.enable, splitmix(seed ^ k))?
        }
        _ => rtl.sample(&st.adc, st.enable)?,
    };
    Ok((mout, sample))
}

/// Runs `samples` samples in lock-step. On the first mismatch it stops, and when `vcd_dir` is
/// given it replays the run with tracing on and writes a VCD of the window around it.
/// A design built with its state registers also has them compared after every sample
/// ([`StateCheck::Auto`]); see [`run_with`].
pub fn run(
    design: &RtlDesign,
    model: &mut FixedModel,
    stimulus: &Stimulus,
    samples: u64,
    vcd_dir: Option<&Path>,
) -> Result<LockstepReport> {
    let opts = LockstepOptions {
        state: StateCheck::Auto,
        vcd_dir: vcd_dir.map(Path::to_path_buf),
        progress: None,
        reloads: None,
    };
    run_with(design, model, stimulus, samples, &opts)
}

/// As [`run`], with the state comparison chosen by `opts.state`. With it, after the outputs
/// of a sample agree, every state register ([`crate::state::StateMap`]) is read in one FFI
/// call and compared with the model's word; the first differing register (in netlist
/// order) is reported as a [`Mismatch`] whose `field` is the register's name.
pub fn run_with(
    design: &RtlDesign,
    model: &mut FixedModel,
    stimulus: &Stimulus,
    samples: u64,
    opts: &LockstepOptions,
) -> Result<LockstepReport> {
    let state = match opts.state {
        StateCheck::Off => None,
        StateCheck::Auto => design.state_map(),
        StateCheck::On => Some(design.state_map().ok_or_else(|| TbError::NoInternals {
            top: design.top().to_string(),
        })?),
    };
    let vcd_dir = opts.vcd_dir.as_deref();
    let n_state = state.map_or(0, |s| s.len());
    let mut model_words = vec![0i128; n_state];
    let mut rtl_words = vec![0i64; n_state];
    let mut rtl = design.instantiate()?;
    rtl.reset();
    model.reset();
    let mut overrun = false;
    let t = Instant::now();
    let (mut overruns, mut resets, mut stalls) = (0, 0, 0);
    for k in 0..samples {
        if k % 4096 == 0 {
            if let Some(p) = &opts.progress {
                p.store(k, std::sync::atomic::Ordering::Relaxed);
            }
        }
        let st = stimulus.step(k);
        match st.action {
            Action::StrobeDuringBusy => overruns += 1,
            Action::ResetThenStrobe => resets += 1,
            Action::StrobeWithStalls => stalls += 1,
            _ => {}
        }
        let mut expect_id = None;
        if let Some(r) = &opts.reloads {
            if r.every > 0 && k % r.every == r.every - 1 && !r.images.is_empty() {
                let j = ((k / r.every) as usize) % r.images.len();
                rtl.load_coefficients(&r.images[j])?;
                if st.action != Action::ResetThenStrobe {
                    model
                        .load_coefficients(&r.raws[j])
                        .map_err(|e| TbError::Model(e.to_string()))?;
                    expect_id = Some(r.ids[j]);
                }
            }
        }
        let (mout, rout) = drive(&mut rtl, model, &st, k, stimulus.seed, &mut overrun)?;
        let mut diff = first_difference(&mout, overrun, &rout).map(|f| (f, None));
        if let (None, Some(id)) = (&diff, expect_id) {
            let shown = rtl.bank_outputs().map(|b| b.coef_id);
            if shown != Some(id) {
                diff = Some((
                    format!("coef_id (rtl {shown:?}, expected {id:#010x})"),
                    None,
                ));
            }
        }
        if let (None, Some(map)) = (&diff, state) {
            rtl.internals_into(&mut rtl_words)?;
            map.model_words_into(model, &mut model_words);
            if let Some(d) = map.first_difference(&model_words, &rtl_words) {
                diff = Some((d.register.clone(), Some(d)));
            }
        }
        if let Some((field, state_diff)) = diff {
            let vcd = match vcd_dir {
                Some(dir) => Some(write_vcd(design, stimulus, k, dir)?),
                None => None,
            };
            let mm = Mismatch {
                sample: k,
                step: st,
                field,
                state: state_diff,
                model: mout,
                model_overrun: overrun,
                rtl: rout,
                vcd,
            };
            let seconds = t.elapsed().as_secs_f64();
            return Ok(LockstepReport {
                samples: k + 1,
                mismatches: 1,
                first_mismatch: Some(mm),
                seconds,
                samples_per_second: (k + 1) as f64 / seconds,
                clocks_per_sample: rtl.clocks_per_sample(),
                overrun_strobes: overruns,
                resets,
                stalled_samples: stalls,
                state_words: n_state,
            });
        }
    }
    let seconds = t.elapsed().as_secs_f64();
    Ok(LockstepReport {
        samples,
        mismatches: 0,
        first_mismatch: None,
        seconds,
        samples_per_second: samples as f64 / seconds,
        clocks_per_sample: rtl.clocks_per_sample(),
        overrun_strobes: overruns,
        resets,
        stalled_samples: stalls,
        state_words: n_state,
    })
}

/// Replays the stimulus on a traced build and dumps samples [k - 16, k] to a VCD.
fn write_vcd(design: &RtlDesign, stimulus: &Stimulus, k: u64, dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| TbError::Io {
        context: format!("creating {}", dir.display()),
        source: e,
    })?;
    let traced = design.traced()?;
    let mut rtl = traced.instantiate()?;
    let mut model = design.model_for_replay();
    rtl.reset();
    let path = dir.join(format!("{}-mismatch-{k}.vcd", design.top()));
    let mut overrun = false;
    for j in 0..=k {
        if j + 16 == k || (k < 16 && j == 0) {
            rtl.trace_open(&path)?;
        }
        let st = stimulus.step(j);
        drive(&mut rtl, &mut model, &st, j, stimulus.seed, &mut overrun)?;
    }
    rtl.trace_close();
    Ok(path)
}
