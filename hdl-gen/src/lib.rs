//! Turns a fixed-point plan into a scheduled datapath IR, lowers it to an RTL netlist, and prints it as Verilog, VHDL, a manifest and reports.
//!
//! Pipeline (each step a module; dependencies point down the list):
//! 1. [`lower_plan::build`]: the interface and the dataflow graph of one sample from the
//!    [`Plan`], in the exact order and arithmetic of the plan crate's documentation;
//!    [`passes`] prune it;
//! 2. [`schedule::schedule`]: binds products to the shared multipliers, allocates registers;
//! 3. [`lower_rtl::lower`]: the RTL netlist ([`rtl::Module`]); every hardware decision is here;
//! 4. the back ends ([`Backend`]), listed by [`backends`], print the [`Design`]: the Verilog and
//!    VHDL printers spell the netlist, the manifest and the resource report describe it.
//!
//! A new printer implements [`Backend`] (`name`, `file_name`, `emit`) over [`Design`] and is
//! added to [`backends`]; it reads `design.module()` and decides nothing about the hardware.

pub mod bank;
pub mod design;
pub mod error;
pub mod interface;
pub mod ir;
pub mod labview;
pub mod lower_plan;
pub mod lower_rtl;
pub mod manifest;
pub mod names;
pub mod passes;
pub mod report;
pub mod resources;
pub mod rtl;
pub mod schedule;
pub mod scheduled;
pub mod table;
pub mod verilog;
pub mod vhdl;
pub mod wrap;

pub use error::{HdlError, Result};

pub use design::{Artifact, Backend, Design, Target};
pub use scheduled::Ir;

use avc_design::spec::{HardwareSpec, Multipliers};
use avc_plan::Plan;
use serde::Serialize;

/// Every back end, in the order their files are listed.
pub fn backends() -> Vec<Box<dyn Backend>> {
    vec![
        Box::new(verilog::VerilogBackend),
        Box::new(vhdl::VhdlBackend),
        Box::new(manifest::ManifestBackend),
        Box::new(report::ResourceReportBackend),
        Box::new(labview::ClipDeclarationBackend),
        Box::new(labview::IpinNotesBackend),
    ]
}

/// The figures worth printing about a generated design.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Summary {
    pub module: String,
    pub multipliers: usize,
    pub products: usize,
    /// Step in which every result is ready (the schedule's length).
    pub schedule_length: u32,
    pub critical_path: u32,
    pub multiplier_bound: u32,
    /// Clocks `busy` is high per sample.
    pub clocks_per_sample: u64,
    /// Clocks from the strobe to the new dac_code being visible.
    pub output_latency_clocks: u32,
    pub register_bits: u64,
    /// Hardware multiplier slices (25 x 18 DSP48 by default) the multipliers need, estimated.
    pub dsp_slices_estimate: u64,
    pub verilog_lines: usize,
}

/// Everything `generate` makes.
#[derive(Debug, Clone)]
pub struct Generated {
    pub design: Design,
    pub artifacts: Vec<Artifact>,
    pub summary: Summary,
}

impl Generated {
    pub fn ir(&self) -> &Ir {
        &self.design.ir
    }

    /// The text a back end printed (None for an unknown back end name).
    pub fn artifact(&self, backend: &str) -> Option<&Artifact> {
        self.artifacts.iter().find(|a| a.backend == backend)
    }

    fn text(&self, backend: &str) -> &str {
        self.artifact(backend)
            .map(|a| a.text.as_str())
            .unwrap_or("")
    }

    pub fn verilog(&self) -> &str {
        self.text("verilog")
    }

    pub fn vhdl(&self) -> &str {
        self.text("vhdl")
    }

    pub fn report(&self) -> &str {
        self.text("resources")
    }
}

/// The multiplier count of `hw` (None: one multiplier per product).
pub fn multiplier_count(hw: &HardwareSpec) -> Option<usize> {
    match hw.multipliers {
        Multipliers::Count(n) => Some(n as usize),
        Multipliers::All(_) => None,
    }
}

/// How the multipliers of `hw` make a product.
pub fn mul_timing(hw: &HardwareSpec) -> schedule::MulTiming {
    match hw.multiplier_split {
        avc_design::spec::MultiplierSplit::Space => schedule::MulTiming::Pipelined {
            latency: hw.multiplier_latency,
        },
        avc_design::spec::MultiplierSplit::Time => schedule::MulTiming::Pieces {
            a_bits: hw.multiplier_a_bits,
            b_bits: hw.multiplier_b_bits,
        },
    }
}

/// Builds and schedules the IR for `plan` on the multipliers of `hw`.
pub fn build_ir(plan: &Plan, hw: &HardwareSpec) -> Result<Ir> {
    build_ir_with(plan, hw, None)
}

/// As [`build_ir`], with the on-chip coefficient table of a `coefficient_bank = "table"` design.
pub fn build_ir_with(
    plan: &Plan,
    hw: &HardwareSpec,
    table: Option<&avc_plan::table::TablePlan>,
) -> Result<Ir> {
    let banked = hw.coefficient_bank.is_some_and(|b| b.is_run_time());
    let (mut interface, graph, coefficients) = lower_plan::build(plan, banked)?;
    let bank = banked.then(|| bank::BankLayout::of(plan));
    interface.bank_address_width = bank.as_ref().map(|b| b.address_width());
    let table = match (table, &bank) {
        (Some(t), Some(b)) => Some(table::TableLayout::of(
            t,
            b,
            hw.block_rams.unwrap_or(DEFAULT_BLOCK_RAMS),
        )?),
        _ => None,
    };
    interface.table = table.as_ref().map(|t| interface::TablePorts {
        select_width: t.select_width(),
        active_width: t.active_width(),
        tuning: t.tuning.is_some(),
    });
    let timing = mul_timing(hw);
    // A multiplier that makes products in pieces accumulates whole sums of products too, and
    // the law's differences with their rounding.
    let graph = match timing {
        schedule::MulTiming::Pieces { .. } => {
            let fused = passes::for_pieces(graph);
            fused.check()?;
            fused
        }
        schedule::MulTiming::Pipelined { .. } => graph,
    };
    // A count of at least the products is "all" (the scheduler bounds it so), and so is its name.
    let named_count = multiplier_count(hw).filter(|&n| n < graph.products());
    interface.module =
        names::variant_module_name(&plan.name, named_count, interface::PORT_BASE_NAMES)?;
    let schedule = schedule::schedule_with(&graph, multiplier_count(hw), timing)?;
    Ok(Ir {
        plan_name: plan.name.clone(),
        interface,
        graph,
        schedule,
        coefficients,
        dsp_operand_bits: (hw.multiplier_a_bits, hw.multiplier_b_bits),
        bank,
        table,
    })
}

/// Lowers an IR to its netlist and counts it.
pub fn lower(ir: Ir, target: Target) -> Result<Design> {
    let rtl = lower_rtl::lower(&ir)?;
    let resources = resources::Resources::of(&ir, &rtl);
    Ok(Design {
        ir,
        rtl,
        resources,
        target,
    })
}

/// Block RAMs of the default target (the PXI-7852R's Virtex-5 LX50: 48 RAMB36).
pub const DEFAULT_BLOCK_RAMS: u32 = 48;

/// Generates the design, failing if one sample does not fit in `sample_period_clocks`.
pub fn generate(plan: &Plan, hw: &HardwareSpec, sample_period_clocks: u64) -> Result<Generated> {
    generate_with(plan, hw, sample_period_clocks, None)
}

/// As [`generate`], with the coefficient table of a `coefficient_bank = "table"` design.
pub fn generate_with(
    plan: &Plan,
    hw: &HardwareSpec,
    sample_period_clocks: u64,
    table: Option<&avc_plan::table::TablePlan>,
) -> Result<Generated> {
    let ir = build_ir_with(plan, hw, table)?;
    let needed = ir.schedule.min_sample_period();
    if needed > sample_period_clocks {
        let products = ir.graph.products();
        let fits = (1..=products.max(1)).find(|&k| {
            schedule::schedule_with(&ir.graph, Some(k), mul_timing(hw))
                .is_ok_and(|s| s.min_sample_period() <= sample_period_clocks)
        });
        let advice = match fits {
            Some(k) => format!("{k} multiplier(s) would fit"),
            None => format!(
                "even one multiplier per product ({products}) needs {} clocks: raise the clock or lengthen the sample period",
                schedule::critical_path_with(&ir.graph, &mul_timing(hw)) + 2
            ),
        };
        return Err(HdlError::ScheduleTooLong {
            multipliers: hw.multipliers.to_string(),
            needed,
            period: sample_period_clocks,
            advice,
        });
    }
    let design = lower(
        ir,
        Target {
            clock_hz: hw.clock_hz,
            sample_period_clocks,
        },
    )?;
    let mut artifacts = Vec::new();
    for b in backends() {
        artifacts.push(Artifact {
            backend: b.name(),
            file: b.file_name(&design),
            text: b.emit(&design)?,
        });
    }
    let s = &design.ir.schedule;
    let verilog_lines = artifacts
        .iter()
        .find(|a| a.backend == "verilog")
        .map_or(0, |a| a.text.lines().count());
    let summary = Summary {
        module: design.ir.interface.module.clone(),
        multipliers: s.multipliers.len(),
        products: design.ir.graph.products(),
        schedule_length: s.length,
        critical_path: s.critical_path,
        multiplier_bound: s.multiplier_bound,
        clocks_per_sample: s.clocks_per_sample(),
        output_latency_clocks: 1,
        register_bits: design.resources.total_register_bits(),
        dsp_slices_estimate: design.resources.dsp_slices,
        verilog_lines,
    };
    Ok(Generated {
        design,
        artifacts,
        summary,
    })
}
