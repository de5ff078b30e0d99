//! The self-tuning state machines, bit-exact and integer only: the tap of the exosystem estimate, the prefilter, the zero-crossing estimator and the member selector, and [`Tuner`], which is all of them as the table hardware steps them.
//!
//! These are the machines the `avc-estimator` crate measured and chose (it uses them from here,
//! so the measured estimator and the modelled hardware are one code). Per sample each is
//! registers, adds, compares and shifts; no division, no float (floats appear only in the
//! design-time helpers [`ZeroCrossing::key_at`] and [`ZeroCrossing::hz`]).
//!
//! - Tap: `xhat[n]` shifted right (arithmetic) by the plan's shift, saturated to 18 bits.
//! - [`Prefilter`]: two sections `s <- s + x - (s >> 3)`, output `s >> 3` saturated to 18 bits
//!   (|s| <= (2^17 + 1) 2^3: 22 bits signed).
//! - [`ZeroCrossing`]: a Schmitt comparator, a saturating half-period count (8 bits), a ring of
//!   `halves` counts and their `sum` (<= 8 x 255, 11 bits): the estimate.
//! - [`Selector`]: nearest member by compares against constants, hysteresis between neighbours
//!   and a settling time (`active`, `pending`, `held` 16 bits here; the RTL gives `held` just the bits `settle_samples` needs, as it never exceeds it).

use crate::ModelError;
use avc_plan::table::TuningPlan;

/// The tap and the estimators read signed 18-bit words.
pub const INPUT_BITS: u32 = avc_plan::table::TAP_BITS;
/// The most half periods summed per estimate (the ring's length).
pub const HALF_PERIODS: usize = 8;
/// A half-period count saturates here (8 bits).
pub const MAX_HALF_PERIOD: u16 = 255;
/// The largest `sum`: 11 bits.
pub const MAX_SUM: u16 = HALF_PERIODS as u16 * MAX_HALF_PERIOD;
/// The longest settling time the selector counts (16-bit counter).
pub const MAX_SETTLE_SAMPLES: u32 = 65_535;
/// The prefilter sections' shift (a time constant of 2^3 samples) and count.
pub const PREFILTER_SHIFT: u32 = 3;
pub const SECTIONS: usize = 2;

fn tuning_err(field: &str, reason: String) -> ModelError {
    ModelError::Tuning {
        field: field.to_string(),
        reason,
    }
}

/// Saturates a word to [`INPUT_BITS`] signed, symmetric: +-(2^17 - 1).
pub fn saturate_input(x: i128) -> i64 {
    let lim = (1i128 << (INPUT_BITS - 1)) - 1;
    x.clamp(-lim, lim) as i64
}

/// One step of a leaky integrator: `a + x - (a >> shift)`.
pub fn leak(a: i64, x: i64, shift: u32) -> i64 {
    a + x - (a >> shift)
}

/// The registers of one word's prefilter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Prefilter {
    s: [i64; SECTIONS],
}

impl Prefilter {
    pub fn step(&mut self, x: i64) -> i64 {
        let mut v = x;
        for s in &mut self.s {
            *s = leak(*s, v, PREFILTER_SHIFT);
            debug_assert!(s.abs() <= ((1 << (INPUT_BITS - 1)) + 1) << PREFILTER_SHIFT);
            v = saturate_input((*s >> PREFILTER_SHIFT) as i128);
        }
        v
    }
}

/// The zero-crossing estimator's registers: samples between sign changes of a Schmitt
/// comparator, summed over the last `halves` half periods (f = halves fs / (2 sum)).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZeroCrossing {
    schmitt: i64,
    high: bool,
    since: u16,
    ring: [u16; HALF_PERIODS],
    halves: u8,
    at: u8,
    /// Half periods since reset, saturating at halves + 1 (the first crossing ends a partial
    /// half period, which is not counted as valid).
    seen: u8,
    sum: u16,
}

impl ZeroCrossing {
    /// `schmitt`: the comparator's hysteresis in input LSB; `halves`: even, at most
    /// [`HALF_PERIODS`].
    pub fn new(schmitt: i64, halves: usize) -> Result<ZeroCrossing, ModelError> {
        if !(0..1 << (INPUT_BITS - 1)).contains(&schmitt) {
            return Err(tuning_err(
                "schmitt",
                format!("must be in [0, 2^17) input LSB, got {schmitt}"),
            ));
        }
        if !(2..=HALF_PERIODS).contains(&halves) || !halves.is_multiple_of(2) {
            return Err(tuning_err(
                "halves",
                format!("must be even and in [2, {HALF_PERIODS}], got {halves}"),
            ));
        }
        Ok(ZeroCrossing {
            halves: halves as u8,
            schmitt,
            high: false,
            since: 0,
            ring: [0; HALF_PERIODS],
            at: 0,
            seen: 0,
            sum: 0,
        })
    }

    /// The sum of the last half periods in samples (valid or not).
    pub fn sum(&self) -> u16 {
        self.sum
    }

    /// One sample of the input; the estimate (`sum`) once the ring holds `halves` whole
    /// unsaturated half periods.
    pub fn step(&mut self, x: i64) -> Option<u16> {
        debug_assert!(x.unsigned_abs() < 1 << (INPUT_BITS - 1));
        self.since = (self.since + 1).min(MAX_HALF_PERIOD);
        let crossed = if self.high {
            x < -self.schmitt
        } else {
            x > self.schmitt
        };
        if crossed {
            self.high = !self.high;
            if self.seen > 0 {
                let i = self.at as usize;
                self.sum = self.sum - self.ring[i] + self.since;
                self.ring[i] = self.since;
                self.at = if i + 1 == self.halves as usize {
                    0
                } else {
                    i as u8 + 1
                };
            }
            self.seen = (self.seen + 1).min(self.halves + 1);
            self.since = 0;
        } else if self.since == MAX_HALF_PERIOD {
            // No crossing for 255 samples: the next crossing starts afresh.
            self.seen = 0;
        }
        debug_assert!(self.sum <= MAX_SUM);
        let valid = self.seen > self.halves;
        valid.then_some(self.sum)
    }

    /// The selector key of an estimate: grows with frequency.
    pub fn key(sum: u16) -> i64 {
        -(sum as i64)
    }

    /// The least key an input of at least `hz` gives (design time).
    pub fn key_at(&self, sample_rate_hz: f64, hz: f64) -> i64 {
        avc_plan::table::zero_crossing_key_at(self.halves as u32, sample_rate_hz, hz)
    }

    /// The frequency an estimate stands for (for reports, not the datapath).
    pub fn hz(&self, sample_rate_hz: f64, sum: u16) -> f64 {
        self.halves as f64 * sample_rate_hz / (2.0 * sum.max(1) as f64)
    }
}

/// The selector's constants: the compare table and the settling time.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SelectorTable {
    /// Key at each neighbour pair's mean frequency: `key >= boundary[k]` means nearer k + 1.
    pub boundary: Vec<i64>,
    /// Key to reach before leaving member k for k + 1.
    pub up: Vec<i64>,
    /// Key to fall below before leaving member k + 1 for k.
    pub down: Vec<i64>,
    pub settle_samples: u32,
}

impl SelectorTable {
    /// Builds the table from the ascending member frequencies, `key_at(hz)` (the least key an
    /// estimate of at least `hz` gives), the hysteresis in Hz (in (0, half the least spacing))
    /// and the settling time.
    pub fn new<F: AsRef<[f64]> + ?Sized>(
        frequencies_hz: &F,
        hysteresis_hz: f64,
        settle_samples: u32,
        key_at: impl Fn(f64) -> i64,
    ) -> Result<SelectorTable, ModelError> {
        let f = frequencies_hz.as_ref();
        let half = f
            .windows(2)
            .map(|w| 0.5 * (w[1] - w[0]))
            .fold(f64::INFINITY, f64::min);
        if !(hysteresis_hz.is_finite() && hysteresis_hz > 0.0 && hysteresis_hz < half) {
            return Err(tuning_err(
                "hysteresis_hz",
                format!("must be in (0, {half} Hz) (half the least spacing of the family's members), got {hysteresis_hz}"),
            ));
        }
        if settle_samples == 0 || settle_samples > MAX_SETTLE_SAMPLES {
            return Err(tuning_err(
                "settle_samples",
                format!("must be in [1, {MAX_SETTLE_SAMPLES}] samples, got {settle_samples}"),
            ));
        }
        let (boundary, up, down) = avc_plan::table::selector_keys(f, hysteresis_hz, key_at)
            .map_err(|e| tuning_err("hysteresis_hz", e))?;
        Ok(SelectorTable {
            boundary,
            up,
            down,
            settle_samples,
        })
    }

    /// The member nearest the key: how many boundaries it reaches.
    pub fn nearest(&self, key: i64) -> usize {
        self.boundary.iter().filter(|&&b| key >= b).count()
    }
}

/// The selector's registers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Selector {
    table: SelectorTable,
    active: u8,
    pending: u8,
    held: u16,
}

impl Selector {
    /// Starts at member `reset`.
    pub fn new(table: SelectorTable, reset: usize) -> Selector {
        debug_assert!(reset <= table.boundary.len());
        Selector {
            table,
            active: reset as u8,
            pending: reset as u8,
            held: 0,
        }
    }

    pub fn table(&self) -> &SelectorTable {
        &self.table
    }

    pub fn active(&self) -> usize {
        self.active as usize
    }

    /// One sample: `key` is the estimate (None holds the active member and clears the count).
    /// Returns the active member after this sample.
    pub fn step(&mut self, key: Option<i64>) -> usize {
        let active = self.active as usize;
        let target = match key {
            None => active,
            Some(key) => {
                let nearest = self.table.nearest(key);
                // A neighbour only past the hysteresis; further members are past it already.
                let past = if nearest > active {
                    key >= self.table.up[active]
                } else if nearest < active {
                    key < self.table.down[active - 1]
                } else {
                    false
                };
                if past {
                    nearest
                } else {
                    active
                }
            }
        };
        if target == active {
            self.pending = self.active;
            self.held = 0;
        } else if target == self.pending as usize {
            self.held = self.held.saturating_add(1);
        } else {
            self.pending = target as u8;
            self.held = 1;
        }
        if self.held as u32 >= self.table.settle_samples {
            self.active = self.pending;
            self.held = 0;
        }
        self.active as usize
    }
}

/// The table hardware's estimator and selector: one [`Tuner::step`] per accepted strobe, on
/// the exosystem estimate `xhat[n]` before the strobe's sample.
#[derive(Debug, Clone)]
pub struct Tuner {
    shift: u32,
    filter: Prefilter,
    zc: ZeroCrossing,
    selector: Selector,
    reset_member: usize,
    estimate: u16,
}

impl Tuner {
    /// The tuner of a plan's table (its estimator settings and selector constants).
    pub fn new(plan: &TuningPlan, reset_member: usize) -> Result<Tuner, ModelError> {
        let zc = ZeroCrossing::new(plan.schmitt, plan.half_periods as usize)?;
        let table = SelectorTable {
            boundary: plan.boundary.clone(),
            up: plan.up.clone(),
            down: plan.down.clone(),
            settle_samples: plan.settle_samples,
        };
        Ok(Tuner {
            shift: plan.shift,
            filter: Prefilter::default(),
            zc,
            selector: Selector::new(table, reset_member),
            reset_member,
            estimate: 0,
        })
    }

    pub fn reset(&mut self) {
        let table = self.selector.table().clone();
        self.filter = Prefilter::default();
        self.zc = ZeroCrossing::new(self.zc.schmitt, self.zc.halves as usize)
            .expect("settings checked at construction");
        self.selector = Selector::new(table, self.reset_member);
        self.estimate = 0;
    }

    /// The tap of `xhat[n]`: shifted and saturated to 18 bits.
    pub fn tap(&self, xhat_n: i128) -> i64 {
        saturate_input(xhat_n >> self.shift)
    }

    /// One sample of `xhat[n]`; returns the selector's member after it.
    pub fn step(&mut self, xhat_n: i128) -> usize {
        let x = self.filter.step(self.tap(xhat_n));
        let est = self.zc.step(x);
        self.estimate = est.unwrap_or(0);
        self.selector.step(est.map(ZeroCrossing::key))
    }

    /// The `frequency_estimate` port: the sum of the last half periods (0: no estimate yet).
    pub fn estimate(&self) -> u16 {
        self.estimate
    }

    /// The member the selector picks.
    pub fn active(&self) -> usize {
        self.selector.active()
    }
}
