//! The resource-report back end: the schedule, the multipliers and the flip-flops of a design as plain text.

use crate::design::{Backend, Design};
use crate::error::Result;
use std::fmt::Write;

/// Emits a plain-text resource and schedule report.
pub struct ResourceReportBackend;

impl Backend for ResourceReportBackend {
    fn name(&self) -> &'static str {
        "resources"
    }

    fn file_name(&self, d: &Design) -> String {
        format!("{}_resources.txt", d.module().name)
    }

    fn emit(&self, d: &Design) -> Result<String> {
        let ir = &d.ir;
        let r = &d.resources;
        let s = &ir.schedule;
        let mut t = String::new();
        let _ = writeln!(t, "module {} (plan {})", ir.interface.module, ir.plan_name);
        let _ = writeln!(
            t,
            "schedule: {} products on {} multiplier(s), latency {}; results ready in step {} (critical path {}, multiplier bound {})",
            ir.graph.products(),
            r.multipliers,
            s.latency,
            s.length,
            s.critical_path,
            s.multiplier_bound
        );
        let _ = writeln!(
            t,
            "timing: busy {} clocks per sample, minimum strobe period {} clocks, output latency 1 clock",
            s.clocks_per_sample(),
            s.min_sample_period()
        );
        for (u, unit) in s.multipliers.iter().enumerate() {
            let _ = writeln!(
                t,
                "multiplier {u}: {} x {} signed -> {} bits, {} product(s), about {} {} x {} slice(s)",
                unit.a_width,
                unit.b_width,
                unit.product_width(),
                unit.products.len(),
                crate::resources::unit_dsp_slices(ir, u),
                ir.dsp_operand_bits.0,
                ir.dsp_operand_bits.1
            );
            if let crate::schedule::MulTiming::Pieces { .. } = s.timing {
                // Slices (one per clock) each term of a product takes: a split only where a
                // proven operand is wider than the slice's port.
                let mut by_count: std::collections::BTreeMap<u32, Vec<String>> =
                    std::collections::BTreeMap::new();
                for &(v, a, b) in &unit.products {
                    let g = &ir.graph.nodes;
                    let (wa, wb) = (g[a].ty.signed_width(), g[b].ty.signed_width());
                    let n = s.timing.occupancy(wa, wb);
                    by_count
                        .entry(n)
                        .or_default()
                        .push(format!("{} ({wa} x {wb})", g[v].name));
                }
                for (n, terms) in by_count {
                    let _ = writeln!(
                        t,
                        "  {n} slice product(s) per term: {} term(s): {}",
                        terms.len(),
                        terms.join(", ")
                    );
                }
            }
        }
        let _ = writeln!(
            t,
            "register bits: {} total = datapath {} ({} registers) + state {} + input latches {} + multiplier pipeline {} + control/outputs {}{}{}",
            r.total_register_bits(),
            r.datapath_register_bits,
            s.registers.len(),
            r.state_register_bits,
            r.input_latch_bits,
            r.multiplier_pipeline_bits,
            r.control_bits,
            if r.coefficient_bank_bits > 0 {
                format!(" + coefficient bank {}", r.coefficient_bank_bits)
            } else {
                String::new()
            },
            if r.microcode_bits > 0 {
                format!(
                    " + microcode word {} (the ROM's output register: inside its block RAM after synthesis)",
                    r.microcode_bits
                )
            } else {
                String::new()
            }
        );
        let ops: Vec<String> = r
            .fabric_ops
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect();
        let _ = writeln!(t, "fabric operations: {}", ops.join(", "));
        Ok(t)
    }
}
