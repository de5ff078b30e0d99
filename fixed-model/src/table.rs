//! The on-chip coefficient table as the plan crate's table defines it: every member's image, a load that copies one into the bank's shadow word by word and commits it, `member_select` beyond the table ignored with a sticky flag, and the self-tuning [`Tuner`] picking members with `auto_tune`.
//!
//! Timing (enabled clocks, `ce` high): a load started on edge t0 (by `member_load`, or by
//! `auto_tune` when the selector's member differs from the last loaded and no load runs)
//! writes image word j into the shadow on edge t0 + 2 + j (a synchronous block-RAM read, then
//! the write) and sets `coef_pending` with the last word. While it runs, host writes are
//! ignored and no set is applied; a new `member_load` restarts it. A set becomes active at an
//! accepted strobe as a commit does, and `member_active` shows the member it came from (the
//! member count when the host wrote the shadow).
//!
//! The estimator and selector step once per accepted strobe but are pipelined over the idle
//! clocks after it, one stage per enabled edge, so no clock carries the whole chain: the
//! strobe's edge runs the first prefilter section, the next the second, the next the
//! zero-crossing counter (its result shows on `frequency_estimate` after the edge
//! [`ESTIMATE_EDGES`] after the strobe), the next the nearest member and the hysteresis
//! compares, the next the settling count; the member it picks is what the load logic reads
//! from the edge after that ([`SELECT_EDGES`] after the strobe) on. A strobe is at least the
//! sample's busy clocks from the next, so the stages never overlap.

use crate::tuning::Tuner;
use crate::ModelError;
use avc_plan::table::TablePlan;

/// Enabled edges after an accepted strobe's edge on which the estimate reaches
/// `frequency_estimate` (the prefilter's second section, then the zero-crossing counter).
pub const ESTIMATE_EDGES: u8 = 2;
/// Enabled edges after an accepted strobe's edge on which the selector's member changes (the
/// nearest member and the hysteresis compares, then the settling count); the load logic reads
/// it on the edges after.
pub const SELECT_EDGES: u8 = 4;

/// The table's inputs on one clock.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TableInputs {
    pub select: u32,
    pub load: bool,
    pub auto_tune: bool,
}

/// The table's state.
#[derive(Debug, Clone)]
pub struct Table {
    /// Each member's raw words (bank order).
    pub(crate) members: Vec<Vec<i64>>,
    pub(crate) reset: usize,
    /// The load running: (member, enabled edges since it started).
    pub(crate) load: Option<(usize, u32)>,
    /// The member last loaded (or loading).
    pub(crate) requested: usize,
    /// What the shadow holds: a member, or the member count (host-written).
    pub(crate) shadow_member: u32,
    pub(crate) active_member: u32,
    pub(crate) invalid: bool,
    pub(crate) tuner: Option<Tuner>,
    /// Enabled edges since the last accepted strobe while its stages run (None: idle).
    pub(crate) tune_edges: Option<u8>,
    /// What `frequency_estimate` shows and the member the load logic reads.
    pub(crate) shown_estimate: u16,
    pub(crate) choice: usize,
}

impl Table {
    /// The table of `plan` (members by ascending frequency, its reset member and selector).
    pub fn new(plan: &TablePlan) -> Result<Table, ModelError> {
        let tuner = match &plan.tuning {
            Some(t) => Some(Tuner::new(t, plan.reset)?),
            None => None,
        };
        let mut t = Table {
            members: plan.members.iter().map(|m| m.raws.clone()).collect(),
            reset: plan.reset,
            load: None,
            requested: plan.reset,
            shadow_member: plan.reset as u32,
            active_member: plan.reset as u32,
            invalid: false,
            tuner,
            tune_edges: None,
            shown_estimate: 0,
            choice: plan.reset,
        };
        t.reset();
        Ok(t)
    }

    pub fn reset(&mut self) {
        self.load = None;
        self.requested = self.reset;
        self.shadow_member = self.reset as u32;
        self.active_member = self.reset as u32;
        self.invalid = false;
        if let Some(t) = &mut self.tuner {
            t.reset();
        }
        self.tune_edges = None;
        self.shown_estimate = 0;
        self.choice = self.reset;
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// The member count: what `member_active` shows for a host-written set.
    pub fn host_code(&self) -> u32 {
        self.members.len() as u32
    }

    pub fn loading(&self) -> bool {
        self.load.is_some()
    }

    /// The `member_active` port.
    pub fn active_member(&self) -> u32 {
        self.active_member
    }

    /// The sticky `member_invalid` port.
    pub fn invalid(&self) -> bool {
        self.invalid
    }

    /// The estimator and selector (None: a table without self-tuning).
    pub fn tuner(&self) -> Option<&Tuner> {
        self.tuner.as_ref()
    }

    /// The `frequency_estimate` port (0 without self-tuning): the tuner's estimate from
    /// [`ESTIMATE_EDGES`] after the strobe on.
    pub fn estimate(&self) -> u16 {
        self.shown_estimate
    }

    /// The selector's member as the load logic reads it before this edge (None without
    /// self-tuning): the tuner's from [`SELECT_EDGES`] + 1 after the strobe on.
    pub fn choice(&self) -> Option<usize> {
        self.tuner.as_ref().map(|_| self.choice)
    }

    /// The strobe's edge: the tuner steps on `xhat[n]` before the sample; its results show
    /// as the stages reach them ([`Table::tune_edge`]).
    pub(crate) fn tune_strobe(&mut self, xhat_n: i128) {
        if let Some(u) = &mut self.tuner {
            debug_assert!(self.tune_edges.is_none(), "strobes closer than the stages");
            u.step(xhat_n);
            self.tune_edges = Some(0);
        }
    }

    /// An enabled edge after the strobe's: the stage it runs shows its result.
    pub(crate) fn tune_edge(&mut self) {
        let (Some(k), Some(u)) = (self.tune_edges, &self.tuner) else {
            return;
        };
        let k = k + 1;
        if k == ESTIMATE_EDGES {
            self.shown_estimate = u.estimate();
        }
        if k == SELECT_EDGES {
            self.choice = u.active();
            self.tune_edges = None;
        } else {
            self.tune_edges = Some(k);
        }
    }

    /// Starts a load on this edge if the inputs ask for one (`loading` and `choice`: the load
    /// and the selector's member before the edge).
    pub(crate) fn requests(&mut self, inp: &TableInputs, loading: bool, choice: Option<usize>) {
        if inp.load {
            if (inp.select as usize) < self.members.len() {
                self.load = Some((inp.select as usize, 0));
                self.requested = inp.select as usize;
            } else {
                self.invalid = true;
            }
        } else if let Some(c) = choice {
            if inp.auto_tune && !loading && c != self.requested {
                self.load = Some((c, 0));
                self.requested = c;
            }
        }
    }
}
