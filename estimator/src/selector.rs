//! The member selector: nearest member by threshold compares, hysteresis between neighbours, a settling time before a switch.
//!
//! It reads an integer key that grows with frequency (each estimator states how its estimate
//! maps to a key) and compares it against a constant table built at design time from the
//! family: for each neighbour pair (k, k + 1) the key at their mean frequency (`boundary`), at
//! the mean plus the hysteresis (`up`, to leave k for k + 1) and at the mean minus it (`down`,
//! to leave k + 1 for k). Per sample: at most `2 (members - 1) + 2` compares, one counter
//! increment; no arithmetic on the key at all.
//!
//! Registers: `active`, `pending` (member indices, 6 bits for [`MAX_MEMBERS`]), `held`
//! (samples the pending member has been the target, saturating at `settle`, at most
//! [`MAX_SETTLE_SAMPLES`]: 16 bits).

use crate::error::{field, Result};
use crate::family::{Family, MAX_MEMBERS};

/// The longest settling time the selector counts (16-bit counter).
pub const MAX_SETTLE_SAMPLES: u32 = 65_535;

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
    /// Builds the table from the family, `key_at(hz)` (the least key an estimate of at least
    /// `hz` gives), the hysteresis in Hz (in (0, half the least spacing)) and the settling time.
    pub fn new(
        family: &Family,
        hysteresis_hz: f64,
        settle_samples: u32,
        key_at: impl Fn(f64) -> i64,
    ) -> Result<SelectorTable> {
        let half = family.half_spacing_hz();
        if !(hysteresis_hz.is_finite() && hysteresis_hz > 0.0 && hysteresis_hz < half) {
            return Err(field(
                "hysteresis_hz",
                format!("must be in (0, {half} Hz) (half the least spacing of the family's members), got {hysteresis_hz}"),
            ));
        }
        if settle_samples == 0 || settle_samples > MAX_SETTLE_SAMPLES {
            return Err(field(
                "settle_samples",
                format!("must be in [1, {MAX_SETTLE_SAMPLES}] samples, got {settle_samples}"),
            ));
        }
        debug_assert!(family.len() <= MAX_MEMBERS);
        let pairs = 0..family.len() - 1;
        let boundary: Vec<i64> = pairs
            .clone()
            .map(|k| key_at(family.boundary_hz(k)))
            .collect();
        let up: Vec<i64> = pairs
            .clone()
            .map(|k| key_at(family.boundary_hz(k) + hysteresis_hz))
            .collect();
        let down: Vec<i64> = pairs
            .map(|k| key_at(family.boundary_hz(k) - hysteresis_hz))
            .collect();
        for k in 0..boundary.len() {
            // Every member reachable (strictly increasing boundaries), the hysteresis realised
            // (down < up) and the neighbours' bands not overlapping.
            let ordered = down[k] <= boundary[k]
                && boundary[k] <= up[k]
                && down[k] < up[k]
                && (k == 0 || (up[k - 1] <= down[k] && boundary[k - 1] < boundary[k]));
            if !ordered {
                return Err(field(
                    "hysteresis_hz",
                    format!("{hysteresis_hz} Hz: the estimate's resolution cannot order the thresholds around {} Hz (down {}, boundary {}, up {}); use a finer estimate or a smaller hysteresis", family.boundary_hz(k), down[k], boundary[k], up[k]),
                ));
            }
        }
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
    /// Starts at member `reset` (the member the hardware loads at reset).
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

    /// One sample: `key` is the estimate (None while the estimator has none, which holds the
    /// active member and clears the count). Returns the active member after this sample.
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
