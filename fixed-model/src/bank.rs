//! The run-time coefficient bank as the plan crate defines it: 32-bit host words, a shadow set, a commit applied at the next accepted strobe, and coef_id.
//!
//! Written from the semantics in `avc_plan`'s crate docs ("Coefficient bank"), not from the
//! generator: the address map is computed here from the coefficient formats, and coef_id is
//! CRC-32 (IEEE, as `crc32fast` computes it) over the active image, so a generator bug in the
//! address decode, the part slicing or its own CRC network shows up as a mismatch.

use crate::table::{Table, TableInputs};
use avc_plan::Plan;

/// Where one coefficient word lives in the host's address space.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BankWord {
    pub name: String,
    pub width: u32,
    /// First host address; the word takes `parts` consecutive ones, low 32 bits first.
    pub address: u32,
    pub parts: u32,
}

/// The bank layout of a plan: every coefficient in [`Plan::coefficients`] order.
pub fn layout(plan: &Plan) -> Vec<BankWord> {
    let mut address = 0;
    plan.coefficients()
        .into_iter()
        .map(|(name, c)| {
            let width = c.format.word_length;
            let parts = width.div_ceil(32);
            let w = BankWord {
                name,
                width,
                address,
                parts,
            };
            address += parts;
            w
        })
        .collect()
}

/// The raw coefficient words of a plan, in bank order.
pub fn raw_words(plan: &Plan) -> Vec<i64> {
    plan.coefficients().iter().map(|(_, c)| c.raw).collect()
}

/// The 32-bit host words of a set of raw words: each word sign-extended to its parts.
pub fn image(layout: &[BankWord], raws: &[i64]) -> Vec<u32> {
    layout
        .iter()
        .zip(raws)
        .flat_map(|(w, &raw)| (0..w.parts).map(move |p| ((raw as i128) >> (32 * p)) as u32))
        .collect()
}

/// CRC-32 (IEEE 802.3, reflected, init and final xor all ones) of the image, each word as four
/// bytes, least significant first: the `coef_id` the hardware shows.
pub fn coef_id(layout: &[BankWord], raws: &[i64]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for w in image(layout, raws) {
        h.update(&w.to_le_bytes());
    }
    h.finalize()
}

/// The host-visible bank state, clock by clock.
#[derive(Debug, Clone)]
pub struct Bank {
    layout: Vec<BankWord>,
    reset_words: Vec<i64>,
    shadow: Vec<i64>,
    active: Vec<i64>,
    pending: bool,
    /// coef_id shown now, and the walk that will replace it: (clocks left, new id).
    shown_id: u32,
    walk: Option<(u32, u32)>,
    /// The on-chip table of a `coefficient_bank = "table"` design.
    table: Option<Table>,
}

impl Bank {
    /// Writes host data into one 32-bit part of the shadow; false for an address outside the map.
    fn write_part(&mut self, addr: u32, data: u32) -> bool {
        let Some(w) = self
            .layout
            .iter()
            .position(|w| addr >= w.address && addr < w.address + w.parts)
        else {
            return false;
        };
        let word = &self.layout[w];
        let part = addr - word.address;
        let lo = 32 * part;
        let bits = (word.width - lo).min(32);
        let mask: i128 = ((1i128 << bits) - 1) << lo;
        let old = self.shadow[w] as i128 & ((1i128 << word.width) - 1);
        let new = (old & !mask) | ((((data as u64) as i128) << lo) & mask);
        // The word is two's complement in its width.
        let sign = 1i128 << (word.width - 1);
        self.shadow[w] = ((new ^ sign) - sign) as i64;
        true
    }

    /// One enabled edge of a table load: the word read on the edge before goes into the shadow,
    /// and the last one sets `pending`.
    fn table_step(&mut self) {
        let Some((member, k)) = self.table.as_ref().and_then(|t| t.load) else {
            return;
        };
        let k = k + 1;
        let addresses = self.addresses();
        if let Some(t) = &mut self.table {
            t.load = Some((member, k));
        }
        if k < 2 {
            return;
        }
        let part = k - 2;
        let raws = self.table.as_ref().map(|t| t.members[member].clone());
        if let Some(raws) = raws {
            let data = image(&self.layout, &raws)[part as usize];
            self.write_part(part, data);
        }
        if part + 1 == addresses {
            self.pending = true;
            if let Some(t) = &mut self.table {
                t.shadow_member = member as u32;
                t.load = None;
            }
        }
    }

    /// The bank of hardware built from `plan`, holding its coefficients (the reset member).
    pub fn new(plan: &Plan) -> Bank {
        let layout = layout(plan);
        let reset_words = raw_words(plan);
        let shown_id = coef_id(&layout, &reset_words);
        Bank {
            shadow: reset_words.clone(),
            active: reset_words.clone(),
            layout,
            reset_words,
            pending: false,
            shown_id,
            walk: None,
            table: None,
        }
    }

    /// The bank with the on-chip table `table` beside its host port.
    pub fn with_table(plan: &Plan, table: Table) -> Bank {
        Bank {
            table: Some(table),
            ..Bank::new(plan)
        }
    }

    pub fn table(&self) -> Option<&Table> {
        self.table.as_ref()
    }

    /// One step of the table's estimator and selector on `xhat[n]` (at an accepted strobe,
    /// before its sample, after [`Bank::clock_with`] of the strobe's edge; nothing without
    /// self-tuning). Its results show on the edges after (see the `table` module).
    pub fn tune_step(&mut self, xhat_n: i128) {
        if let Some(t) = &mut self.table {
            t.tune_strobe(xhat_n);
        }
    }

    pub fn layout(&self) -> &[BankWord] {
        &self.layout
    }

    /// Number of host addresses.
    pub fn addresses(&self) -> u32 {
        self.layout.last().map_or(0, |w| w.address + w.parts)
    }

    pub fn reset(&mut self) {
        self.shadow = self.reset_words.clone();
        self.active = self.reset_words.clone();
        self.pending = false;
        self.shown_id = coef_id(&self.layout, &self.reset_words);
        self.walk = None;
        if let Some(t) = &mut self.table {
            t.reset();
        }
    }

    pub fn active(&self) -> &[i64] {
        &self.active
    }

    pub fn shadow(&self) -> &[i64] {
        &self.shadow
    }

    pub fn pending(&self) -> bool {
        self.pending
    }

    pub fn coef_id(&self) -> u32 {
        self.shown_id
    }

    /// One rising edge with ce high and rst low. `write` is (address, data) when coef_we is
    /// high; `accepted` is whether this edge accepts a sample strobe. Returns the set that
    /// becomes active at this edge, if any (the shadow as it was before the edge).
    pub fn clock(
        &mut self,
        write: Option<(u32, u32)>,
        commit: bool,
        accepted: bool,
    ) -> Option<Vec<i64>> {
        self.clock_with(write, commit, accepted, &TableInputs::default())
    }

    /// As [`Bank::clock`], with the table's inputs (ignored without a table).
    pub fn clock_with(
        &mut self,
        write: Option<(u32, u32)>,
        commit: bool,
        accepted: bool,
        table_in: &TableInputs,
    ) -> Option<Vec<i64>> {
        let before = self.shadow.clone();
        let loading = self.table.as_ref().is_some_and(Table::loading);
        let member_before = self.table.as_ref().map(|t| t.shadow_member);
        let choice = self.table.as_ref().and_then(Table::choice);
        let apply = accepted && (self.pending || commit) && !loading;
        // The walk advances on every ce clock that does not restart it.
        if let Some((left, id)) = self.walk {
            if !apply {
                if left <= 1 {
                    self.shown_id = id;
                    self.walk = None;
                } else {
                    self.walk = Some((left - 1, id));
                }
            }
        }
        if let Some((addr, data)) = write {
            if !loading && self.write_part(addr, data) {
                if let Some(t) = &mut self.table {
                    t.shadow_member = t.host_code();
                }
            }
        }
        self.table_step();
        if let Some(t) = &mut self.table {
            t.requests(table_in, loading, choice);
            t.tune_edge();
        }
        if apply {
            if let (Some(t), Some(m)) = (&mut self.table, member_before) {
                t.active_member = m;
            }
        }
        if apply {
            self.pending = false;
            self.active = before.clone();
            self.walk = Some((self.addresses() + 1, coef_id(&self.layout, &before)));
            Some(before)
        } else {
            if commit {
                self.pending = true;
            }
            None
        }
    }
}
