//! Clock-level lock-step: the RTL and the protocol reference get the same inputs on every clock, and every output is compared after every edge.
//!
//! The sample-level check ([`crate::lockstep`]) only looks at the ports once busy has fallen, so
//! timing faults that leave the arithmetic intact (busy one clock long, dac_valid cleared while
//! `ce` is low, a wrong reset value overwritten by the first strobe) pass it. Here nothing does.

use crate::error::Result;
use crate::protocol::{pack_flags, ClockInputs, ClockOutputs, Edge, ProtocolRef, Timing};
use crate::rtl::RtlDesign;
use std::collections::VecDeque;
use std::time::Instant;

pub use crate::clock_stimulus::{
    default_clocks, opening_clocks, table_opening_clocks, ClockStimulus, Mode,
};

/// The bank's shadow and active registers, read every clock through the simulator and compared
/// with the reference's words (so a write or a commit that goes wrong shows on the clock it does,
/// before it reaches an output).
#[derive(Debug, Clone)]
pub struct BankWatch {
    /// Index of each word's shadow and active register in the build's internal signals, and the
    /// word's width and name, in bank order.
    pub words: Vec<WatchedWord>,
}

#[derive(Debug, Clone)]
pub struct WatchedWord {
    pub name: String,
    pub width: u32,
    pub shadow: (usize, String),
    pub active: (usize, String),
}

/// What a clock-level run does.
#[derive(Debug, Clone, Default)]
pub struct ClockOptions {
    pub seed: u64,
    pub clocks: u64,
    /// Host images of coefficient sets to load through the bank's port (empty: no bank port).
    pub images: Vec<Vec<u32>>,
    /// The bank registers to compare every clock (None: outputs only).
    pub bank_watch: Option<BankWatch>,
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
    /// Commits on the clock of an accepted strobe, resets while a commit was pending, and host
    /// writes on `ce`-low clocks (which must change nothing).
    pub commits_on_strobe: u64,
    pub resets_while_pending: u64,
    pub frozen_writes: u64,
    /// The table: `member_load` on enabled clocks (while busy, while a load runs, beyond the
    /// table), clocks with `auto_tune` high, loads the selector started, and member changes
    /// of the active set.
    pub member_loads: u64,
    pub member_loads_while_busy: u64,
    pub member_load_restarts: u64,
    pub invalid_selects: u64,
    pub auto_tune_clocks: u64,
    pub auto_loads: u64,
    pub member_changes: u64,
    /// Valid `member_load`s per enabled edge since the last accepted strobe (0..=clocks_per_sample,
    /// the last being the strobe clock or later), `ce`-low clocks and resets while a load runs,
    /// and loads the selector started while the estimate was valid (it had settled).
    pub member_load_offsets: Vec<u64>,
    pub ce_low_while_loading: u64,
    pub resets_while_loading: u64,
    pub settled_auto_loads: u64,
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
    /// The stimulus segment the clock belongs to.
    pub mode: Mode,
}

impl std::fmt::Display for ClockMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "clock {}: port `{}` is {} in the RTL, {} in the reference (mode {})",
            self.clock, self.port, self.rtl, self.reference, self.mode
        )?;
        writeln!(f, "  rtl:       {:?}", self.rtl_outputs)?;
        writeln!(f, "  reference: {:?}", self.reference_outputs)?;
        writeln!(
            f,
            "  inputs of the last clocks (clock: rst ce sample enable adc [coef we addr data commit] {{load select auto}} -> edge):"
        )?;
        for (k, i, e) in &self.history {
            let c = i.coef;
            let mut coef = if c.we || c.commit {
                format!(
                    " [{} {} {:#x} {}]",
                    u8::from(c.we),
                    c.addr,
                    c.data,
                    u8::from(c.commit)
                )
            } else {
                String::new()
            };
            if c.member_load || c.auto_tune {
                coef.push_str(&format!(
                    " {{load {} select {} auto {}}}",
                    u8::from(c.member_load),
                    c.member_select,
                    u8::from(c.auto_tune)
                ));
            }
            writeln!(
                f,
                "    {k}: {} {} {} {} {:?}{coef} -> {e}",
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
    run_with(
        design,
        timing,
        &ClockOptions {
            seed,
            clocks,
            images,
            bank_watch: None,
        },
    )
}

/// The first bank register that differs from the reference: (register, rtl, reference).
fn bank_difference(
    watch: &BankWatch,
    values: &[i64],
    reference: &ProtocolRef,
) -> Option<(String, i64, i64)> {
    let bank = reference.bank()?;
    for (k, w) in watch.words.iter().enumerate() {
        let mask = if w.width >= 64 {
            -1i64
        } else {
            (1i64 << w.width) - 1
        };
        for ((at, name), want) in [(&w.shadow, bank.shadow()[k]), (&w.active, bank.active()[k])] {
            let got = values[*at] & mask;
            if got != want & mask {
                return Some((
                    format!("{name} (internal: {} word)", w.name),
                    got,
                    want & mask,
                ));
            }
        }
    }
    None
}

/// Counts the table's events of one clock (`before`: loading and member before the edge).
fn table_coverage(
    cov: &mut Coverage,
    before: Option<(bool, u32)>,
    reference: &ProtocolRef,
    inp: &ClockInputs,
    busy: bool,
    since: u64,
) {
    let after = reference
        .bank()
        .and_then(|b| b.table())
        .map(|t| (t.loading(), t.active_member(), t.len()));
    let (Some((was_loading, was_member)), Some((loading, member, n))) = (before, after) else {
        return;
    };
    if inp.rst || !inp.ce {
        cov.resets_while_loading += u64::from(inp.rst && was_loading);
        cov.ce_low_while_loading += u64::from(!inp.rst && was_loading);
        return;
    }
    let c = inp.coef;
    if c.member_load && (c.member_select as usize) < n {
        let slots = cov.member_load_offsets.len();
        if let Some(slot) = cov
            .member_load_offsets
            .get_mut((since as usize).min(slots - 1))
        {
            *slot += 1;
        }
    }
    if c.member_load {
        cov.member_loads += 1;
        cov.member_loads_while_busy += u64::from(busy);
        cov.member_load_restarts += u64::from(was_loading);
        cov.invalid_selects += u64::from(c.member_select as usize >= n);
    }
    cov.auto_tune_clocks += u64::from(c.auto_tune);
    let auto_load = !c.member_load && !was_loading && loading;
    cov.auto_loads += u64::from(auto_load);
    let estimate = reference
        .bank()
        .and_then(|b| b.table())
        .map_or(0, |t| t.estimate());
    cov.settled_auto_loads += u64::from(auto_load && estimate != 0);
    cov.member_changes += u64::from(member != was_member);
}

/// The table's members and `member_select` width (0, 0 without a table).
fn table_shape(design: &RtlDesign) -> (u32, u32) {
    design.table().map_or((0, 0), |t| {
        let n = t.members.len();
        (
            n as u32,
            (usize::BITS - n.saturating_sub(1).leading_zeros()).max(1),
        )
    })
}

/// Runs the clock-level lock-step as `opts` says; stops at the first difference.
pub fn run_with(design: &RtlDesign, timing: Timing, opts: &ClockOptions) -> Result<ClockReport> {
    let (seed, clocks, images) = (opts.seed, opts.clocks, opts.images.clone());
    let plan = design.plan();
    let mut reference = ProtocolRef::with_table(design.model_for_replay(), timing, design.table())?;
    let address_width = (32
        - images
            .first()
            .map_or(1, |i| i.len() as u32)
            .saturating_sub(1)
            .leading_zeros())
    .max(1);
    let (members, select_width) = table_shape(design);
    let mut stim = ClockStimulus::new(seed, plan.m, plan.adc_min, plan.adc_max, &timing)
        .with_bank(images, address_width)
        .with_table(members, select_width);
    let mut rtl = design.instantiate()?;
    let mut seen = rtl.clock_outputs()?;
    let mut internals = vec![0i64; rtl.sim().internal_signals().len()];
    let mut cov = Coverage {
        busy_offsets: vec![0; timing.clocks_per_sample as usize],
        member_load_offsets: vec![0; timing.clocks_per_sample as usize + 1],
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
        let pending_before = reference.bank().is_some_and(|b| b.pending());
        let table_before = reference
            .bank()
            .and_then(|b| b.table())
            .map(|t| (t.loading(), t.active_member()));
        rtl.clock(&inp)?;
        let applied_before = reference.bank().map(|b| b.active().to_vec());
        let edge = reference.clock(&inp)?;
        if inp.ce && !inp.rst {
            cov.coef_writes += u64::from(inp.coef.we);
            cov.commits += u64::from(inp.coef.commit);
            cov.commits_while_busy += u64::from(inp.coef.commit && busy);
            cov.commits_on_strobe += u64::from(inp.coef.commit && inp.sample && !busy);
        }
        if !inp.ce && !inp.rst {
            cov.frozen_writes += u64::from(inp.coef.we);
        }
        table_coverage(&mut cov, table_before, &reference, &inp, busy, since);
        if inp.rst && pending_before {
            cov.resets_while_pending += 1;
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
        let mut difference = first_difference(&seen, reference.outputs());
        if let (None, Some(watch)) = (&difference, &opts.bank_watch) {
            rtl.internals_into(&mut internals)?;
            difference = bank_difference(watch, &internals, &reference);
        }
        if let Some((port, a, b)) = difference {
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
                    mode: stim.mode(),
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

/// Replays the run of `opts` on a traced build up to clock `upto` (inclusive) and writes the
/// last [`HISTORY`] clocks to `dir/<top>-clock-<upto>.vcd`.
pub fn write_vcd(
    design: &RtlDesign,
    timing: Timing,
    opts: &ClockOptions,
    upto: u64,
    dir: &std::path::Path,
) -> Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)
        .map_err(crate::error::io_err(format!("creating {}", dir.display())))?;
    let traced = design.traced()?;
    let plan = design.plan();
    let mut reference = ProtocolRef::with_table(design.model_for_replay(), timing, design.table())?;
    let address_width = (32
        - opts
            .images
            .first()
            .map_or(1, |i| i.len() as u32)
            .saturating_sub(1)
            .leading_zeros())
    .max(1);
    let (members, select_width) = table_shape(design);
    let mut stim = ClockStimulus::new(opts.seed, plan.m, plan.adc_min, plan.adc_max, &timing)
        .with_bank(opts.images.clone(), address_width)
        .with_table(members, select_width);
    let mut rtl = traced.instantiate()?;
    let path = dir.join(format!("{}-clock-{upto}.vcd", design.top()));
    let first = upto.saturating_sub(HISTORY as u64);
    for k in 0..=upto {
        if k == first {
            rtl.trace_open(&path)?;
        }
        let inp = stim.next(&reference);
        rtl.clock(&inp)?;
        reference.clock(&inp)?;
    }
    rtl.trace_close();
    Ok(path)
}
