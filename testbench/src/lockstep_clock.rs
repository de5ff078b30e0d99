//! Clock-level lock-step: the RTL and the protocol reference get the same inputs on every clock, and every output is compared after every edge.
//!
//! The sample-level check ([`crate::lockstep`]) only looks at the ports once busy has fallen, so
//! timing faults that leave the arithmetic intact (busy one clock long, dac_valid cleared while
//! `ce` is low, a wrong reset value overwritten by the first strobe) pass it. Here nothing does.

use crate::error::Result;
use crate::protocol::{pack_flags, ClockInputs, ClockOutputs, CoefPort, Edge, ProtocolRef, Timing};
use crate::rtl::RtlDesign;
use std::collections::VecDeque;
use std::time::Instant;

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// How a segment of the stimulus places its strobes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// A strobe on the first clock busy is low: exactly the minimum spacing.
    MinSpacing,
    /// One extra strobe per sample at busy offset k (k sweeps 0..clocks_per_sample).
    BusyOffsets,
    /// `sample` held high: back-to-back strobes on every clock.
    Held,
    /// Random strobes, frequent `ce` bursts, enable toggles and resets.
    Chaos,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AdcKind {
    Uniform,
    Extremes,
    Small,
}

/// A deterministic per-clock stimulus (same seed, same inputs), steered by the reference's
/// view of `busy` so it can aim strobes at given offsets.
#[derive(Debug, Clone)]
pub struct ClockStimulus {
    seed: u64,
    rng: u64,
    m: usize,
    adc_min: i64,
    adc_max: i64,
    cps: u64,
    clock: u64,
    segment_left: u64,
    mode: Mode,
    perturb: bool,
    adc_kind: AdcKind,
    ce_burst: u64,
    rst_left: u64,
    enable: bool,
    sweep: u64,
    /// Host images of proven coefficient sets (family members) the bank may be loaded with.
    images: Vec<Vec<u32>>,
    /// The load in progress: (member, address order, next position).
    load: Option<(usize, Vec<u32>, usize)>,
    /// Clocks until the commit of a finished load (None: no commit planned).
    commit_in: Option<u64>,
    address_limit: u32,
    /// Clocks before the next load may start: switches are spaced by a dwell time, as a host
    /// retuning to a new frequency does (the plan's switch headroom assumes it).
    dwell_left: u64,
    /// Clock 0 is a reset (false: the run starts from the power-up state, which is the reset
    /// state, without any reset).
    first_reset: bool,
}

impl ClockStimulus {
    pub fn new(seed: u64, m: usize, adc_min: i64, adc_max: i64, timing: &Timing) -> Self {
        ClockStimulus {
            seed,
            rng: splitmix(seed ^ 0xC10C),
            m,
            adc_min,
            adc_max,
            cps: timing.clocks_per_sample,
            clock: 0,
            segment_left: 0,
            mode: Mode::MinSpacing,
            perturb: false,
            adc_kind: AdcKind::Uniform,
            ce_burst: 0,
            rst_left: 0,
            enable: true,
            sweep: 0,
            images: Vec::new(),
            load: None,
            commit_in: None,
            address_limit: 0,
            dwell_left: 0,
            first_reset: true,
        }
    }

    /// No reset on clock 0: the RTL must start in its reset state from its initial values.
    pub fn without_first_reset(mut self) -> Self {
        self.first_reset = false;
        self
    }

    /// Also drives the coefficient bank: loads of whole proven sets (every address once, in a
    /// random order, spread over random clocks through busy, stalls and strobes), commits at
    /// random times (while busy, during stalls, back to back, repeated), stray writes to unused
    /// addresses, and resets in the middle of a load. A half-written set is never committed: it
    /// has no proof, so the model would rightly refuse it.
    pub fn with_bank(mut self, images: Vec<Vec<u32>>, address_width: u32) -> Self {
        self.images = images;
        self.address_limit = 1u32 << address_width.min(31);
        self
    }

    fn coefficient_port(&mut self, reference: &ProtocolRef, rst: bool) -> CoefPort {
        let mut port = CoefPort::default();
        if self.images.is_empty() {
            return port;
        }
        if rst {
            // the shadow returns to the reset set: a load in progress starts over
            self.load = None;
            self.commit_in = None;
            return port;
        }
        let pending = reference.bank().is_some_and(|b| b.pending());
        let addresses = self.images[0].len() as u32;
        self.dwell_left = self.dwell_left.saturating_sub(1);
        if self.load.is_none()
            && self.commit_in.is_none()
            && !pending
            && self.dwell_left == 0
            && self.one_in(300)
        {
            self.dwell_left = self.cps * (200 + self.below(600));
            let member = self.below(self.images.len() as u64) as usize;
            let mut order: Vec<u32> = (0..addresses).collect();
            for i in (1..order.len()).rev() {
                let j = self.below(i as u64 + 1) as usize;
                order.swap(i, j);
            }
            self.load = Some((member, order, 0));
        }
        let write_now = self.load.is_some() && self.below(3) != 0;
        if let Some((member, order, pos)) = &mut self.load {
            if write_now {
                let a = order[*pos];
                port = CoefPort {
                    we: true,
                    addr: a,
                    data: self.images[*member][a as usize],
                    commit: false,
                };
                *pos += 1;
                if *pos == order.len() {
                    self.load = None;
                    let wait = if self.one_in(4) {
                        0
                    } else {
                        self.below(2 * self.cps)
                    };
                    self.commit_in = Some(wait);
                }
            }
        } else if self.address_limit > addresses && self.one_in(200) {
            // a stray write above the map changes nothing
            port.we = true;
            port.addr = addresses + self.below((self.address_limit - addresses) as u64) as u32;
            port.data = self.rand() as u32;
        }
        match self.commit_in {
            Some(0) => {
                port.commit = true;
                // sometimes commit again on the next clocks (back to back, or repeated)
                self.commit_in = if self.one_in(4) {
                    Some(self.below(3))
                } else {
                    None
                };
            }
            Some(k) => self.commit_in = Some(k - 1),
            None => {
                // a commit of the shadow as it is (a whole set): harmless, and it restarts the walk
                if self.load.is_none() && self.one_in(5000) {
                    port.commit = true;
                }
            }
        }
        port
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    fn rand(&mut self) -> u64 {
        self.rng = splitmix(self.rng);
        self.rng
    }

    /// True with probability 1/n.
    fn one_in(&mut self, n: u64) -> bool {
        self.rand().is_multiple_of(n)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.rand() % n.max(1)
    }

    fn new_segment(&mut self) {
        self.segment_left = 2000 + self.below(40_000);
        self.mode = match self.below(20) {
            0..=4 => Mode::MinSpacing,
            5..=9 => Mode::BusyOffsets,
            10..=15 => Mode::Held,
            _ => Mode::Chaos,
        };
        self.perturb = self.mode == Mode::Chaos || self.one_in(2);
        self.adc_kind = match self.below(3) {
            0 => AdcKind::Uniform,
            1 => AdcKind::Extremes,
            _ => AdcKind::Small,
        };
        // mostly enabled, so phi runs through t0 and decays
        if self.below(10) < 8 {
            self.enable = true;
        }
    }

    fn adc_code(&mut self) -> i64 {
        let (lo, hi) = (self.adc_min, self.adc_max);
        match self.adc_kind {
            AdcKind::Uniform => lo + self.below((hi - lo + 1) as u64) as i64,
            AdcKind::Extremes => match self.below(4) {
                0 => lo,
                1 => hi,
                2 => lo + 1,
                _ => hi - 1,
            },
            AdcKind::Small => (self.below(4001) as i64 - 2000).clamp(lo, hi),
        }
    }

    /// The inputs of the next clock. Clock 0 is a reset unless [`Self::without_first_reset`].
    pub fn next(&mut self, reference: &ProtocolRef) -> ClockInputs {
        if self.segment_left == 0 {
            self.new_segment();
        }
        self.segment_left -= 1;
        let clock = self.clock;
        self.clock += 1;
        let busy = reference.outputs().busy;
        let since = reference.since_accept();
        let chaos = self.mode == Mode::Chaos;
        // a new ADC value every clock: only the one at the accepted strobe may matter
        let adc = (0..self.m).map(|_| self.adc_code()).collect();
        let mut sample = match self.mode {
            Mode::MinSpacing => !busy,
            Mode::BusyOffsets => !busy || since == self.sweep % self.cps,
            Mode::Held => true,
            Mode::Chaos => self.one_in(10) || (!busy && self.one_in(3)),
        };
        if self.mode == Mode::BusyOffsets && !busy && since != u64::MAX {
            // the previous sample has had its offset strobe; aim the next one elsewhere
            if since >= self.cps {
                self.sweep += 1;
            }
        }
        let mut ce = true;
        if self.perturb {
            if self.ce_burst == 0 {
                let start = if sample && !busy {
                    // a burst starting on the strobe clock: the strobe must wait for ce
                    self.one_in(12)
                } else {
                    self.one_in(if chaos { 40 } else { 300 })
                };
                if start {
                    self.ce_burst = if self.one_in(3) {
                        1 + self.below(3)
                    } else {
                        1 + self.below(self.cps)
                    };
                }
            }
            if self.ce_burst > 0 {
                self.ce_burst -= 1;
                ce = false;
                if chaos {
                    sample = self.one_in(3);
                }
            }
            if self.one_in(if chaos { 300 } else { 20_000 }) {
                self.enable = !self.enable;
            }
            if self.rst_left == 0 && self.one_in(if chaos { 3000 } else { 100_000 }) {
                self.rst_left = 1 + self.below(3);
            }
        }
        let rst = (clock == 0 && self.first_reset) || self.rst_left > 0;
        self.rst_left = self.rst_left.saturating_sub(1);
        let coef = if ce || rst {
            self.coefficient_port(reference, rst)
        } else {
            // a host port action on a ce-low clock is lost (said in the docs); keep it rare
            CoefPort {
                commit: !self.images.is_empty() && self.one_in(50) && self.load.is_none(),
                ..CoefPort::default()
            }
        };
        ClockInputs {
            rst,
            ce: ce || clock == 0,
            sample,
            enable: self.enable,
            adc,
            coef,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }
}

/// What the stimulus reached (so a test can assert the corner cases were exercised).
#[derive(Debug, Clone, Default)]
pub struct Coverage {
    pub accepted: u64,
    /// Accepted strobes exactly `min_sample_period` enabled clocks after the previous one.
    pub at_min_spacing: u64,
    pub ignored: u64,
    /// Ignored strobes per busy offset (enabled edges since the accepted one, 0..clocks_per_sample).
    pub busy_offsets: Vec<u64>,
    /// Enabled edges with `sample` high on the edge before too.
    pub back_to_back: u64,
    pub ce_low_clocks: u64,
    /// `sample` high on a clock with `ce` low.
    pub strobes_while_ce_low: u64,
    /// `ce` low while busy.
    pub ce_low_while_busy: u64,
    /// `sample` high with `ce` low while idle: a strobe the low `ce` holds off.
    pub ce_low_on_strobe: u64,
    pub resets: u64,
    pub resets_while_busy: u64,
    pub enable_toggles_while_busy: u64,
    pub disabled_strobes: u64,
    pub phi_decays: u64,
    /// Host writes to the coefficient bank, commits on enabled clocks, commits while busy, and
    /// sets that became active.
    pub coef_writes: u64,
    pub commits: u64,
    pub commits_while_busy: u64,
    pub sets_applied: u64,
}

impl Coverage {
    /// Offsets inside busy that never saw a strobe.
    pub fn missing_offsets(&self) -> Vec<usize> {
        (0..self.busy_offsets.len())
            .filter(|&k| self.busy_offsets[k] == 0)
            .collect()
    }
}

/// The first clock where a port differs.
#[derive(Debug, Clone)]
pub struct ClockMismatch {
    /// Edge index (0 = the first clock, which is a reset).
    pub clock: u64,
    pub port: String,
    pub rtl: i64,
    pub reference: i64,
    pub rtl_outputs: ClockOutputs,
    pub reference_outputs: ClockOutputs,
    /// The last clocks' inputs and what the reference did with them, oldest first.
    pub history: Vec<(u64, ClockInputs, String)>,
}

impl std::fmt::Display for ClockMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "clock {}: port `{}` is {} in the RTL, {} in the reference",
            self.clock, self.port, self.rtl, self.reference
        )?;
        writeln!(f, "  rtl:       {:?}", self.rtl_outputs)?;
        writeln!(f, "  reference: {:?}", self.reference_outputs)?;
        writeln!(
            f,
            "  inputs of the last clocks (clock: rst ce sample enable adc -> edge):"
        )?;
        for (k, i, e) in &self.history {
            writeln!(
                f,
                "    {k}: {} {} {} {} {:?} -> {e}",
                u8::from(i.rst),
                u8::from(i.ce),
                u8::from(i.sample),
                u8::from(i.enable),
                i.adc
            )?;
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
pub struct ClockReport {
    pub clocks: u64,
    pub mismatch: Option<ClockMismatch>,
    pub seconds: f64,
    pub coverage: Coverage,
}

/// The first differing port of two output sets: (name, rtl value, reference value).
pub fn first_difference(
    rtl: &ClockOutputs,
    reference: &ClockOutputs,
) -> Option<(String, i64, i64)> {
    // cheap field compare first; names are only built for a difference
    let same = rtl.busy == reference.busy
        && rtl.dac_valid == reference.dac_valid
        && rtl.dac == reference.dac
        && rtl.phi1 == reference.phi1
        && rtl.phi2 == reference.phi2
        && rtl.in_si == reference.in_si
        && pack_flags(&rtl.h_saturated) == pack_flags(&reference.h_saturated)
        && pack_flags(&rtl.f_saturated) == pack_flags(&reference.f_saturated)
        && rtl.overrun == reference.overrun
        && rtl.bank == reference.bank;
    if same {
        return None;
    }
    rtl.ports()
        .into_iter()
        .zip(reference.ports())
        .find(|((_, a), (_, b))| a != b)
        .map(|((name, a), (_, b))| (name, a, b))
}

fn edge_name(e: &Edge) -> String {
    match e {
        Edge::Reset => "reset".into(),
        Edge::Frozen => "frozen (ce low)".into(),
        Edge::Idle => "idle".into(),
        Edge::StrobeIgnored => "strobe ignored (busy)".into(),
        Edge::Accepted(o) => format!("accepted, shows dac {:?}", o.dac),
    }
}

const HISTORY: usize = 24;

/// Runs `clocks` clocks of the seeded stimulus through the RTL and the reference, comparing all
/// outputs after every edge; stops at the first difference.
pub fn run(design: &RtlDesign, timing: Timing, seed: u64, clocks: u64) -> Result<ClockReport> {
    run_with_bank(design, timing, seed, clocks, Vec::new())
}

/// As [`run`], with the coefficient bank loaded with `images` (host images of family members)
/// at random times; `images` empty drives no bank port.
pub fn run_with_bank(
    design: &RtlDesign,
    timing: Timing,
    seed: u64,
    clocks: u64,
    images: Vec<Vec<u32>>,
) -> Result<ClockReport> {
    let plan = design.plan();
    let mut reference = ProtocolRef::from_model(design.model_for_replay(), timing);
    let address_width = (32
        - images
            .first()
            .map_or(1, |i| i.len() as u32)
            .saturating_sub(1)
            .leading_zeros())
    .max(1);
    let mut stim = ClockStimulus::new(seed, plan.m, plan.adc_min, plan.adc_max, &timing)
        .with_bank(images, address_width);
    let mut rtl = design.instantiate()?;
    let mut seen = rtl.clock_outputs()?;
    let mut cov = Coverage {
        busy_offsets: vec![0; timing.clocks_per_sample as usize],
        ..Coverage::default()
    };
    let mut history: VecDeque<(u64, ClockInputs, String)> = VecDeque::with_capacity(HISTORY + 1);
    let (mut last_sample, mut last_enable) = (false, true);
    let mut last_accept_edge: Option<u64> = None;
    let mut enabled_edges = 0u64;
    let t = Instant::now();
    for k in 0..clocks {
        let inp = stim.next(&reference);
        let busy = reference.outputs().busy;
        let since = reference.since_accept();
        rtl.clock(&inp)?;
        let applied_before = reference.bank().map(|b| b.active().to_vec());
        let edge = reference.clock(&inp)?;
        if inp.ce && !inp.rst {
            cov.coef_writes += u64::from(inp.coef.we);
            cov.commits += u64::from(inp.coef.commit);
            cov.commits_while_busy += u64::from(inp.coef.commit && busy);
        }
        if matches!(edge, Edge::Accepted(_))
            && applied_before.as_deref() != reference.bank().map(|b| b.active())
        {
            cov.sets_applied += 1;
        }
        // coverage, from the reference's view
        if !inp.ce {
            cov.ce_low_clocks += 1;
            cov.strobes_while_ce_low += u64::from(inp.sample);
            cov.ce_low_while_busy += u64::from(busy);
            cov.ce_low_on_strobe += u64::from(inp.sample && !busy);
        } else {
            enabled_edges += 1;
        }
        if busy && inp.enable != last_enable {
            cov.enable_toggles_while_busy += 1;
        }
        match &edge {
            Edge::Reset => {
                cov.resets += 1;
                cov.resets_while_busy += u64::from(busy);
                last_accept_edge = None;
            }
            Edge::StrobeIgnored => {
                cov.ignored += 1;
                if let Some(slot) = cov.busy_offsets.get_mut(since as usize) {
                    *slot += 1;
                }
            }
            Edge::Accepted(_) => {
                cov.accepted += 1;
                if let Some(prev) = last_accept_edge {
                    if enabled_edges - prev == timing.min_sample_period() {
                        cov.at_min_spacing += 1;
                    }
                }
                last_accept_edge = Some(enabled_edges);
                cov.disabled_strobes += u64::from(!inp.enable);
                let (d1, d2) = reference.model().last_decay();
                cov.phi_decays += u64::from(d1 || d2);
            }
            _ => {}
        }
        if inp.ce && inp.sample && last_sample {
            cov.back_to_back += 1;
        }
        if inp.ce {
            last_sample = inp.sample;
        }
        last_enable = inp.enable;
        if history.len() == HISTORY {
            history.pop_front();
        }
        history.push_back((k, inp, edge_name(&edge)));
        rtl.clock_outputs_into(&mut seen)?;
        // clock 0 is the reset that makes the RTL's unknown power-up state match the reference
        if let Some((port, a, b)) = first_difference(&seen, reference.outputs()) {
            return Ok(ClockReport {
                clocks: k + 1,
                mismatch: Some(ClockMismatch {
                    clock: k,
                    port,
                    rtl: a,
                    reference: b,
                    rtl_outputs: seen.clone(),
                    reference_outputs: reference.outputs().clone(),
                    history: history.into_iter().collect(),
                }),
                seconds: t.elapsed().as_secs_f64(),
                coverage: cov,
            });
        }
    }
    Ok(ClockReport {
        clocks,
        mismatch: None,
        seconds: t.elapsed().as_secs_f64(),
        coverage: cov,
    })
}
