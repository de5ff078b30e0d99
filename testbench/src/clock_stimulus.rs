//! The clock-level stimulus: a deterministic per-clock input sequence that reaches every timing, reset and coefficient-bank corner the port protocol has.
//!
//! It opens with fixed segments (minimum spacing, then a strobe in every busy clock twice over,
//! then a held strobe, then chaos), so a run of [`default_clocks`] covers every busy offset at
//! least twice whatever the seed; random segments follow. With a bank it also loads whole
//! coefficient sets (family members and other images the built formats accept) and aims
//! commits at the strobe clock, into busy, before resets and after them.

use crate::protocol::{ClockInputs, CoefPort, ProtocolRef, Timing};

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

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::MinSpacing => "minimum spacing",
            Mode::BusyOffsets => "strobes at every busy offset",
            Mode::Held => "sample held high",
            Mode::Chaos => "chaos (ce bursts, enable toggles, resets)",
        })
    }
}

/// A scripted segment of the coefficient table's opening.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Script {
    /// No script: the table's inputs are random.
    Off,
    /// One `member_load` per sample at busy offset k (k sweeps 0..=clocks_per_sample, the last
    /// being the strobe clock), every member in turn; restarts of the load 13 clocks later
    /// (every other one beyond the table), `ce` low during loads, `auto_tune` toggles
    /// (selector-started loads) and a reset mid-load.
    Selects,
    /// After a reset, a 100 Hz sinusoid on the ADC input with `auto_tune` high (toggled off
    /// once early): the estimate becomes valid and the selector settles on the top member
    /// and loads it, the settling time counted to the sample.
    Tune,
}

/// Samples of the [`Script::Tune`] segment: the estimate is valid about 50 samples after the
/// reset and the selector switches 40 (the settling time) later.
const TUNE_SAMPLES: u64 = 140;
/// The sinusoid of the [`Script::Tune`] segment (per sample at minimum spacing) and its amplitude
/// in ADC codes: large enough that the Schmitt comparator's threshold shapes the estimate.
const TUNE_HZ: f64 = 100.0;
const TUNE_AMPLITUDE: f64 = 3000.0;

/// The opening segments: (mode, perturbed, length in samples of `clocks_per_sample + 1`, script).
/// With a coefficient table the scripted table segments come first (from power-up, before any
/// host load, which must never overlap a table load).
fn opening(cps: u64, table: bool) -> Vec<(Mode, bool, u64, Script)> {
    let mut v = vec![
        (Mode::MinSpacing, false, 20, Script::Off),
        // one offset per sample, every offset twice, plus room for the ce-free sweep to finish
        (Mode::BusyOffsets, false, 2 * cps + 4, Script::Off),
        (Mode::Held, true, 10, Script::Off),
        (Mode::Chaos, true, 40, Script::Off),
    ];
    if table {
        v.insert(0, (Mode::MinSpacing, false, cps + 14, Script::Selects));
        v.insert(1, (Mode::MinSpacing, false, TUNE_SAMPLES, Script::Tune));
    }
    v
}

/// Clocks of the opening segments (without a table's scripted segments).
pub fn opening_clocks(timing: &Timing) -> u64 {
    let cps = timing.clocks_per_sample.max(1);
    opening(cps, false).iter().map(|s| s.2 * (cps + 1)).sum()
}

/// Clocks of a table's scripted segments (they open the run of a design with a table).
pub fn table_opening_clocks(timing: &Timing) -> u64 {
    let cps = timing.clocks_per_sample.max(1);
    opening(cps, true)
        .iter()
        .filter(|s| s.3 != Script::Off)
        .map(|s| s.2 * (cps + 1))
        .sum()
}

/// The default length of a clock-level run: the opening (which strobes every busy clock
/// twice) and seven times as many clocks of random segments, enough for the rare bank and reset
/// corners (a reset while a commit is pending, a reset with `ce` low mid-computation) to occur.
/// A table's scripted segments (about 2.5 openings) fit in it too.
pub fn default_clocks(timing: &Timing) -> u64 {
    8 * opening_clocks(timing)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AdcKind {
    Uniform,
    Extremes,
    Small,
    /// A sinusoid of `sine_period` clocks (with a table: the estimator's input).
    Sine,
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
    segment: usize,
    segment_left: u64,
    mode: Mode,
    perturb: bool,
    adc_kind: AdcKind,
    ce_burst: u64,
    rst_left: u64,
    enable: bool,
    sweep: u64,
    /// Host images of coefficient sets the built formats accept, which the bank may be loaded with.
    images: Vec<Vec<u32>>,
    /// The next image to load (they are taken in turn).
    next_image: usize,
    /// The load in progress: (image, address order, next position).
    load: Option<(usize, Vec<u32>, usize)>,
    /// Clocks until the commit of a finished load (None: no commit planned).
    commit_in: Option<u64>,
    /// Hold a due commit until the clock of an accepted strobe (commit and strobe together).
    commit_on_strobe: bool,
    address_limit: u32,
    /// A reset was given with `ce` low: strobe on the first enabled clock after it (the
    /// microcode prefetch must have been reloaded by the reset itself).
    strobe_after_reset: bool,
    /// A set was pending or committed on the last enabled clock (so an accepted strobe now has
    /// made it active and its coef_id walk has begun).
    armed: bool,
    /// Clocks before the next load may start: switches are spaced by a dwell time, as a host
    /// retuning to a new frequency does (the plan's switch headroom assumes it).
    dwell_left: u64,
    /// Clock 0 is a reset (false: the run starts from the power-up state, which is the reset
    /// state, without any reset).
    first_reset: bool,
    /// The coefficient table: its members and `member_select`'s width (0 members: no table).
    table_members: u32,
    select_width: u32,
    /// `auto_tune` is high.
    auto: bool,
    /// Table loads (true) or host loads (false) start in this phase: they never overlap.
    table_phase: bool,
    /// Period (clocks) and amplitude (codes) of a sine segment.
    sine_period: f64,
    sine_amplitude: f64,
    /// The table script of this segment, its samples so far, the `since_accept` of the last
    /// clock (a sample is counted once), and its countdowns (clocks) to a restart of the load,
    /// a `ce`-low pair and a reset.
    script: Script,
    script_samples: u64,
    script_since: u64,
    script_restart_in: Option<u64>,
    script_ce_in: Option<u64>,
    script_rst_in: Option<u64>,
    script_ce_low: u64,
    /// The scripted `member_load` of this clock (its member).
    script_load: Option<u32>,
}

impl ClockStimulus {
    pub fn new(seed: u64, m: usize, adc_min: i64, adc_max: i64, timing: &Timing) -> Self {
        ClockStimulus {
            seed,
            rng: splitmix(seed ^ 0xC10C),
            m,
            adc_min,
            adc_max,
            cps: timing.clocks_per_sample.max(1),
            clock: 0,
            segment: 0,
            segment_left: 0,
            mode: Mode::MinSpacing,
            perturb: false,
            adc_kind: AdcKind::Uniform,
            ce_burst: 0,
            rst_left: 0,
            enable: true,
            sweep: 0,
            images: Vec::new(),
            next_image: 0,
            load: None,
            commit_in: None,
            commit_on_strobe: false,
            address_limit: 0,
            dwell_left: 0,
            armed: false,
            strobe_after_reset: false,
            first_reset: true,
            table_members: 0,
            select_width: 0,
            auto: false,
            table_phase: false,
            sine_period: 1.0,
            sine_amplitude: 0.0,
            script: Script::Off,
            script_samples: 0,
            script_since: u64::MAX,
            script_restart_in: None,
            script_ce_in: None,
            script_rst_in: None,
            script_ce_low: 0,
            script_load: None,
        }
    }

    /// Also drives the coefficient table: `member_load` of a random member (sometimes one
    /// beyond the table) at any clock, busy or not, restarts of a load in progress, and
    /// segments with `auto_tune` high. A host load never overlaps a table load (its writes
    /// would be ignored and the half-written set it then commits has no proof).
    pub fn with_table(mut self, members: u32, select_width: u32) -> Self {
        self.table_members = members;
        self.select_width = select_width;
        self
    }

    /// The table's inputs on an enabled clock, added to the host port's.
    fn table_port(&mut self, reference: &ProtocolRef, port: &mut CoefPort) {
        if self.table_members == 0 {
            return;
        }
        if self.script != Script::Off {
            self.scripted_table_port(reference, port);
            return;
        }
        let loading = reference
            .bank()
            .and_then(|b| b.table())
            .is_some_and(|t| t.loading());
        let host_busy = self.load.is_some() || self.commit_in.is_some() || port.we;
        if !loading && self.one_in(40_000) {
            self.table_phase = !self.table_phase;
        }
        let range = 1u64 << self.select_width.min(16);
        port.member_select = self.below(range) as u32;
        // auto_tune mostly while a sinusoid plays (the selector then has a frequency to find)
        let odds = if self.adc_kind == AdcKind::Sine {
            2_000
        } else {
            30_000
        };
        if self.auto {
            if self.one_in(60_000) {
                self.auto = false;
            }
        } else if !host_busy && self.one_in(odds) {
            self.auto = true;
        }
        port.auto_tune = self.auto;
        let start = self.table_phase && !host_busy && !self.auto && self.one_in(1500);
        let restart = loading && self.one_in(30);
        if loading && !host_busy && self.one_in(4) {
            // a host write while a load runs: ignored (the load owns the shadow)
            port.we = true;
            port.addr = self.below(self.images[0].len() as u64) as u32;
            port.data = self.rand() as u32;
        }
        if start || restart {
            port.member_load = true;
            // mostly members of the table, sometimes beyond it (ignored, flagged)
            port.member_select = if self.one_in(6) {
                self.below(range) as u32
            } else {
                self.below(self.table_members as u64) as u32
            };
        }
    }

    /// The table's inputs in a scripted segment (the script's load and `auto_tune`; a host
    /// write while a load runs, which is ignored, half the time).
    fn scripted_table_port(&mut self, reference: &ProtocolRef, port: &mut CoefPort) {
        let loading = reference
            .bank()
            .and_then(|b| b.table())
            .is_some_and(|t| t.loading());
        port.member_select = self.below(self.table_members as u64) as u32;
        port.auto_tune = self.auto;
        if let Some(member) = self.script_load {
            port.member_load = true;
            port.member_select = member;
        }
        if loading && !port.we && self.one_in(2) {
            port.we = true;
            port.addr = self.below(self.images[0].len() as u64) as u32;
            port.data = self.rand() as u32;
        }
    }

    /// Advances the table script by one clock (`since`: the reference's `since_accept`):
    /// sets `auto`, the clock's load, and the script's `ce`-low clocks and reset.
    fn script_clock(&mut self, since: u64) {
        self.script_load = None;
        if self.script == Script::Off {
            return;
        }
        if since == 0 && self.script_since != 0 {
            self.script_samples += 1;
        }
        self.script_since = since;
        let s = self.script_samples;
        if self.script == Script::Tune {
            // auto_tune off for a few samples before the estimate is valid: a toggle
            self.auto = !(10..14).contains(&s);
            return;
        }
        let n = self.table_members as u64;
        let range = 1u64 << self.select_width.min(16);
        if s > 0 && since == s % (self.cps + 1) {
            // every member in turn (7 is prime to the member count unless it divides it)
            let step = if n.is_multiple_of(7) { 1 } else { 7 };
            self.script_load = Some(((s * step) % n) as u32);
            if s % 4 == 1 {
                self.script_restart_in = Some(13);
            }
            if s % 5 == 2 {
                self.script_ce_in = Some(6);
            }
            if s == self.cps + 8 {
                self.script_rst_in = Some(20);
            }
        }
        match self.script_restart_in {
            Some(0) => {
                // every other restart selects beyond the table (ignored, flagged)
                let member = if s % 8 == 5 {
                    (n + (s / 8) % 2).min(range - 1)
                } else {
                    (s * 11 + 3) % n
                };
                self.script_load = Some(member as u32);
                self.script_restart_in = None;
            }
            Some(k) => self.script_restart_in = Some(k - 1),
            None => {}
        }
        // auto_tune high two samples in nine: the selector's member differs from the last
        // loaded one, so it starts a load of its own
        self.auto = s % 9 == 3 || s % 9 == 4;
    }

    /// The script's `ce` low (two clocks) and reset (one clock) when their countdowns end.
    fn script_ce_rst(&mut self) -> (bool, bool) {
        let tick = |c: &mut Option<u64>| match *c {
            Some(0) => {
                *c = None;
                true
            }
            Some(k) => {
                *c = Some(k - 1);
                false
            }
            None => false,
        };
        let rst = tick(&mut self.script_rst_in);
        if tick(&mut self.script_ce_in) {
            self.script_ce_low = 2;
        }
        let ce_low = self.script_ce_low > 0;
        self.script_ce_low = self.script_ce_low.saturating_sub(1);
        (ce_low, rst)
    }

    /// No reset on clock 0: the RTL must start in its reset state from its initial values.
    pub fn without_first_reset(mut self) -> Self {
        self.first_reset = false;
        self
    }

    /// Also drives the coefficient bank: loads of whole sets (every address once, in a random
    /// order, spread over random clocks through busy, stalls and strobes), commits at random
    /// times (in the strobe clock, while busy, during stalls, back to back, repeated, before a
    /// reset), commits of the shadow as it is, stray writes to unused addresses and writes on
    /// `ce`-low clocks (both change nothing), and resets in the middle of a load and while a
    /// commit is pending. A half-written set is never committed: it has no proof, so the model
    /// would rightly refuse it.
    pub fn with_bank(mut self, images: Vec<Vec<u32>>, address_width: u32) -> Self {
        self.images = images;
        self.address_limit = 1u32 << address_width.min(31);
        self
    }

    fn coefficient_port(&mut self, reference: &ProtocolRef, rst: bool, strobe: bool) -> CoefPort {
        let mut port = CoefPort::default();
        if self.images.is_empty() {
            return port;
        }
        if rst {
            // the shadow returns to the reset set: a load in progress starts over; sometimes
            // the reset set is committed soon after (it is the shadow's reset value that shows)
            self.load = None;
            self.commit_on_strobe = false;
            self.commit_in = self.one_in(2).then(|| self.below(2 * self.cps));
            return port;
        }
        let pending = reference.bank().is_some_and(|b| b.pending());
        let addresses = self.images[0].len() as u32;
        self.dwell_left = self.dwell_left.saturating_sub(1);
        // Loads start any time (writes then land during the coef_id walk of the last switch);
        // their commits wait out the dwell after the previous switch.
        let just_applied = self.armed && reference.since_accept() == 0;
        let start = self.one_in(300) || (just_applied && self.one_in(2));
        let table_busy = self.auto
            || self.table_phase
            || reference
                .bank()
                .and_then(|b| b.table())
                .is_some_and(|t| t.loading());
        if self.load.is_none() && self.commit_in.is_none() && !pending && start && !table_busy {
            let image = self.next_image % self.images.len();
            self.next_image += 1;
            let mut order: Vec<u32> = (0..addresses).collect();
            for i in (1..order.len()).rev() {
                let j = self.below(i as u64 + 1) as usize;
                order.swap(i, j);
            }
            self.load = Some((image, order, 0));
        }
        let write_now = self.load.is_some() && self.below(3) != 0;
        if let Some((image, order, pos)) = &mut self.load {
            if write_now {
                let a = order[*pos];
                port = CoefPort {
                    we: true,
                    addr: a,
                    data: self.images[*image][a as usize],
                    ..CoefPort::default()
                };
                *pos += 1;
                if *pos == order.len() {
                    self.load = None;
                    let wait = if self.one_in(4) {
                        0
                    } else {
                        self.below(2 * self.cps)
                    };
                    self.commit_in = Some(wait.max(self.dwell_left));
                    self.commit_on_strobe = self.one_in(2);
                }
            }
        } else if self.address_limit > addresses && self.one_in(200) {
            // a stray write above the map changes nothing
            port.we = true;
            port.addr = addresses + self.below((self.address_limit - addresses) as u64) as u32;
            port.data = self.rand() as u32;
        }
        match self.commit_in {
            Some(0) if self.commit_on_strobe && !strobe => {}
            Some(0) => {
                port.commit = true;
                self.commit_on_strobe = false;
                self.dwell_left = self.cps * (60 + self.below(240));
                // sometimes commit again on the next clocks (back to back, or repeated)
                self.commit_in = if self.one_in(4) {
                    Some(self.below(3))
                } else {
                    None
                };
            }
            Some(k) => self.commit_in = Some(k - 1),
            None => {
                // a commit of the shadow as it is (a whole set): harmless to the arithmetic, it
                // sets pending, restarts the coef_id walk and lands anywhere in busy
                if self.load.is_none() && self.one_in(4 * self.cps) {
                    port.commit = true;
                }
            }
        }
        self.armed = pending || port.commit;
        self.table_port(reference, &mut port);
        port
    }

    /// The host port on a `ce`-low clock: writes and commits that must change nothing.
    fn frozen_coefficient_port(&mut self) -> CoefPort {
        if self.images.is_empty() || !self.one_in(4) {
            return CoefPort::default();
        }
        let addresses = self.images[0].len() as u64;
        CoefPort {
            we: self.one_in(2),
            addr: self.below(addresses) as u32,
            data: self.rand() as u32,
            commit: self.one_in(8) && self.load.is_none(),
            member_select: self.rand() as u32 & ((1u32 << self.select_width.min(16)) - 1),
            member_load: self.table_members > 0 && self.one_in(4),
            auto_tune: self.auto,
        }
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
        self.rand().is_multiple_of(n.max(1))
    }

    fn below(&mut self, n: u64) -> u64 {
        self.rand() % n.max(1)
    }

    fn new_segment(&mut self) {
        let fixed = opening(self.cps, self.table_members > 0);
        self.script = Script::Off;
        if let Some(&(mode, perturb, samples, script)) = fixed.get(self.segment) {
            self.mode = mode;
            self.perturb = perturb;
            self.segment_left = samples * (self.cps + 1);
            self.adc_kind = [AdcKind::Uniform, AdcKind::Extremes, AdcKind::Small][self.segment % 3];
            self.sweep = 0;
            self.segment += 1;
            self.script = script;
            self.script_samples = 0;
            self.script_since = u64::MAX;
            self.table_phase = script != Script::Off || self.table_phase;
            if script == Script::Tune {
                self.adc_kind = AdcKind::Sine;
                self.sine_period = (self.cps + 1) as f64 * 1000.0 / TUNE_HZ;
                self.sine_amplitude = TUNE_AMPLITUDE;
                // from the reset state, so the estimate settles in the segment
                self.rst_left = 1;
            }
            if script == Script::Off && self.auto {
                self.auto = false;
            }
            return;
        }
        self.segment += 1;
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
        if self.table_members > 0 && self.one_in(2) {
            // a disturbance of 7-21 Hz at 1 kHz strobes, long enough for the estimator to
            // settle, with regular strobes (and ce bursts half the time)
            self.adc_kind = AdcKind::Sine;
            let hz = 7.0 + 14.0 * self.below(1000) as f64 / 1000.0;
            self.sine_period = (self.cps + 1) as f64 * 1000.0 / hz;
            self.sine_amplitude = (500 + self.below(20_000)) as f64;
            self.segment_left = 60_000 + self.below(200_000);
            self.mode = if self.one_in(2) {
                Mode::MinSpacing
            } else {
                Mode::BusyOffsets
            };
            self.perturb = self.one_in(2);
        }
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
            AdcKind::Sine => {
                let phase = std::f64::consts::TAU * self.clock as f64 / self.sine_period;
                ((self.sine_amplitude * phase.sin()).round() as i64).clamp(lo, hi)
            }
        }
    }

    /// The inputs of the next clock. Clock 0 is always a reset.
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
        self.script_clock(since);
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
        let (script_ce_low, script_rst) = self.script_ce_rst();
        if script_ce_low {
            ce = false;
        }
        if script_rst {
            self.rst_left = 1;
        }
        // in the opening often, later rarely (so phi can run through t0 and decay); none in a
        // table script (its events are placed)
        let odds = if self.segment <= opening(self.cps, self.table_members > 0).len() {
            40
        } else {
            400
        };
        let scripted = self.script != Script::Off;
        if !scripted && self.rst_left == 0 && clock > 0 && since == 0 && self.one_in(odds) {
            // a reset on the clock after an accepted strobe: dac_valid and busy are high
            self.rst_left = 1;
        }
        if !scripted && !self.images.is_empty() && self.rst_left == 0 && clock > 0 {
            // resets aimed at the bank: while a commit is pending, and in the middle of a load
            let pending = reference.bank().is_some_and(|b| b.pending());
            let table_loading = reference
                .bank()
                .and_then(|b| b.table())
                .is_some_and(|t| t.loading());
            if (pending && self.one_in(8 * self.cps))
                || (self.load.is_some() && self.one_in(2000))
                || (table_loading && self.one_in(200))
            {
                self.rst_left = 1;
            }
        }
        let rst = (clock == 0 && self.first_reset) || self.rst_left > 0;
        self.rst_left = self.rst_left.saturating_sub(1);
        if rst && clock > 0 && (self.one_in(3) || (busy && self.one_in(2))) {
            // reset acts with ce low too (FDRE); then a strobe on the first enabled clock
            ce = false;
            self.strobe_after_reset = true;
        } else if !rst && ce && self.strobe_after_reset {
            sample = true;
            self.strobe_after_reset = false;
        }
        let coef = if ce || rst {
            self.coefficient_port(reference, rst, ce && sample && !busy)
        } else {
            self.frozen_coefficient_port()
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
