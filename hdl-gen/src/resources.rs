//! What the datapath costs: flip-flops counted from the RTL netlist, multipliers and operations from the scheduled IR.

use crate::lower_rtl::{Lowered, RegGroup};
use crate::rtl::{Dir, Role};
use crate::scheduled::Ir;
use std::collections::BTreeMap;

/// What the datapath costs, counted from the IR (not from synthesis).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resources {
    pub multipliers: usize,
    /// (A width, B width) per multiplier.
    pub multiplier_widths: Vec<(u32, u32)>,
    /// Hardware multiplier slices (DSP48) the multipliers need, estimated from the operand widths.
    pub dsp_slices: u64,
    pub datapath_register_bits: u64,
    pub state_register_bits: u64,
    pub input_latch_bits: u64,
    pub multiplier_pipeline_bits: u64,
    /// Step counter and the registered outputs.
    pub control_bits: u64,
    /// The run-time coefficient bank: shadow and active words, the coef_id walk (0 without one).
    pub coefficient_bank_bits: u64,
    /// The microcode ROM's output words (a block RAM's output register after synthesis).
    pub microcode_bits: u64,
    /// The self-tuning estimator and selector (0 without one).
    pub tuning_bits: u64,
    /// Fabric operations by kind.
    pub fabric_ops: BTreeMap<String, usize>,
}

impl Resources {
    /// Counts the lowered netlist's flip-flops by group and the IR's operations.
    pub fn of(ir: &Ir, lowered: &Lowered) -> Resources {
        let s = &ir.schedule;
        let m = &lowered.module;
        let comb = m.combinational_regs();
        let mut by_group: BTreeMap<RegGroup, u64> = BTreeMap::new();
        for &(sig, group) in &lowered.groups {
            if !comb.contains(&sig) {
                *by_group.entry(group).or_insert(0) += m.signals[sig].width as u64;
            }
        }
        let outputs: u64 = m
            .ports()
            .filter(|(_, p)| {
                matches!(
                    p.role,
                    Role::Port {
                        dir: Dir::Output,
                        ..
                    }
                )
            })
            .map(|(_, p)| p.width as u64)
            .sum();
        let group = |g| by_group.get(&g).copied().unwrap_or(0);
        let mut fabric_ops = BTreeMap::new();
        for (v, n) in ir.graph.nodes.iter().enumerate() {
            if s.start[v].is_some() && !n.op.is_mul() {
                *fabric_ops.entry(n.op.kind().to_string()).or_insert(0) += 1;
            }
        }
        Resources {
            multipliers: s.multipliers.len(),
            multiplier_widths: s
                .multipliers
                .iter()
                .map(|u| (u.a_width, u.b_width))
                .collect(),
            dsp_slices: (0..s.multipliers.len())
                .map(|u| unit_dsp_slices(ir, u))
                .sum(),
            datapath_register_bits: group(RegGroup::Datapath),
            state_register_bits: group(RegGroup::State),
            input_latch_bits: group(RegGroup::InputLatch),
            multiplier_pipeline_bits: group(RegGroup::Multiplier),
            control_bits: group(RegGroup::Sequencing) + outputs,
            coefficient_bank_bits: group(RegGroup::Coefficients),
            microcode_bits: group(RegGroup::Microcode),
            tuning_bits: group(RegGroup::Tuning),
            fabric_ops,
        }
    }

    pub fn total_register_bits(&self) -> u64 {
        self.datapath_register_bits
            + self.state_register_bits
            + self.input_latch_bits
            + self.multiplier_pipeline_bits
            + self.control_bits
            + self.coefficient_bank_bits
            + self.microcode_bits
            + self.tuning_bits
    }
}

/// Slices multiplier `u` of the schedule takes: one when it makes products in pieces, else as
/// synthesis splits its widest product in space.
pub fn unit_dsp_slices(ir: &Ir, u: usize) -> u64 {
    let m = &ir.schedule.multipliers[u];
    match ir.schedule.timing {
        crate::schedule::MulTiming::Pieces { .. } => 1,
        crate::schedule::MulTiming::Pipelined { .. } => {
            dsp_slices(m.a_width, m.b_width, ir.dsp_operand_bits)
        }
    }
}

/// Slices of an `a x b` signed hardware multiplier that one `wa x wb` signed product needs when
/// split into pieces (every piece but the top one is unsigned, so it carries one bit less).
pub fn dsp_slices(wa: u32, wb: u32, (a, b): (u32, u32)) -> u64 {
    let pieces = |w: u32, bits: u32| {
        if w <= bits {
            1
        } else {
            (w - 1).div_ceil(bits - 1) as u64
        }
    };
    // As Yosys synth_xilinx maps a signed product (measured: 25x18 -> 1, 26x18 -> 2, 25x19 -> 2,
    // 25x28 -> 4, 28x25 -> 4, 35x28 -> 4): the wider operand on the wider port, no better split.
    let (wide, narrow) = (wa.max(wb), wa.min(wb));
    pieces(wide, a.max(b)) * pieces(narrow, a.min(b))
}

#[cfg(test)]
mod tests {
    use super::dsp_slices;

    /// The slice counts Yosys `synth_xilinx -family xc7` gave for single signed products.
    #[test]
    fn estimate_matches_yosys_measurements() {
        for (wa, wb, yosys) in [
            (25, 18, 1),
            (26, 18, 2),
            (25, 19, 2),
            (25, 28, 4),
            (28, 25, 4),
            (35, 28, 4),
            (25, 12, 1),
            (24, 17, 1),
        ] {
            assert_eq!(dsp_slices(wa, wb, (25, 18)), yosys, "{wa} x {wb}");
        }
    }
}
