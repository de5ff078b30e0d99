//! The scheduled IR bundle every lowering reads: the graph, its schedule, the interface and the coefficient table.

use crate::interface::Interface;
use crate::ir::{CoefEntry, Graph};
use crate::schedule::Schedule;
use serde::Serialize;

/// The whole IR a lowering sees: the graph, its schedule, the interface and the coefficient table.
#[derive(Debug, Clone, Serialize)]
pub struct Ir {
    pub plan_name: String,
    pub interface: Interface,
    pub graph: Graph,
    pub schedule: Schedule,
    pub coefficients: Vec<CoefEntry>,
    /// The hardware multiplier's signed operand widths (DSP48: 25 x 18).
    pub dsp_operand_bits: (u32, u32),
    /// The run-time coefficient bank (None: the coefficients are constants in the logic).
    pub bank: Option<crate::bank::BankLayout>,
    /// The on-chip table of every family member (None: no table).
    pub table: Option<crate::table::TableLayout>,
}
