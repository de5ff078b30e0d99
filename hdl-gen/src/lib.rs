//! Turns a fixed-point plan into a scheduled datapath IR and emits it as Verilog, a JSON manifest and a resource report.
//!
//! Pipeline: [`ir::build`] makes the dataflow graph of one sample from the [`Plan`] (in the exact
//! order and arithmetic of the plan crate's documentation), [`schedule::schedule`] maps it onto
//! the shared multipliers and allocates registers, and the back ends ([`Backend`]) print the one
//! [`Ir`]: [`verilog::VerilogBackend`], [`manifest::ManifestBackend`],
//! [`resources::ResourceReportBackend`].

pub mod error;
pub mod ir;
pub mod labview;
pub mod manifest;
pub mod resources;
pub mod schedule;
pub mod verilog;

pub use error::{HdlError, Result};
pub use ir::Ir;

use avc_design::spec::{HardwareSpec, Multipliers, Spec};
use avc_plan::Plan;
use serde::Serialize;

/// A back end: checks what it relies on, then prints the IR.
pub trait Backend {
    fn validate(&self, ir: &Ir) -> Result<()>;
    fn emit(&self, ir: &Ir) -> Result<String>;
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
    pub ir: Ir,
    pub verilog: String,
    pub manifest: serde_json::Value,
    pub report: String,
    /// LabVIEW FPGA: the VHDL top-level wrapper and its CLIP declaration.
    pub vhdl_wrapper: String,
    pub clip_declaration: String,
    pub summary: Summary,
}

impl Generated {
    /// File names of the generated sources: Verilog, manifest, VHDL wrapper, CLIP declaration.
    pub fn file_names(&self) -> [String; 4] {
        let entity = labview::entity_name(&self.ir.interface.module);
        [
            format!("{}.v", self.ir.plan_name),
            format!("{}.json", self.ir.plan_name),
            format!("{entity}.vhd"),
            format!("{entity}.xml"),
        ]
    }
}

/// Clocks in one sample period of `spec` (clock_hz * sample_period * time_unit_s, rounded down).
pub fn sample_period_clocks(spec: &Spec) -> u64 {
    (spec.hardware.clock_hz * spec.law.sample_period * spec.plant.time_unit_s + 1e-9).floor() as u64
}

/// The multiplier count of `hw` (None: one multiplier per product).
pub fn multiplier_count(hw: &HardwareSpec) -> Option<usize> {
    match hw.multipliers {
        Multipliers::Count(n) => Some(n as usize),
        Multipliers::All(_) => None,
    }
}

/// Builds and schedules the IR for `plan` on the multipliers of `hw`.
pub fn build_ir(plan: &Plan, hw: &HardwareSpec) -> Result<Ir> {
    let (interface, graph, coefficients) = ir::build(plan)?;
    let schedule = schedule::schedule(&graph, multiplier_count(hw), hw.multiplier_latency)?;
    Ok(Ir {
        plan_name: plan.name.clone(),
        interface,
        graph,
        schedule,
        coefficients,
        dsp_operand_bits: (hw.multiplier_a_bits, hw.multiplier_b_bits),
    })
}

/// Generates the design, failing if one sample does not fit in `sample_period_clocks`.
pub fn generate(plan: &Plan, hw: &HardwareSpec, sample_period_clocks: u64) -> Result<Generated> {
    let ir = build_ir(plan, hw)?;
    let needed = ir.schedule.min_sample_period();
    if needed > sample_period_clocks {
        let products = ir.graph.products();
        let fits = (1..=products.max(1)).find(|&k| {
            schedule::schedule(&ir.graph, Some(k), hw.multiplier_latency)
                .is_ok_and(|s| s.min_sample_period() <= sample_period_clocks)
        });
        let advice = match fits {
            Some(k) => format!("{k} multiplier(s) would fit"),
            None => format!(
                "even one multiplier per product ({products}) needs {} clocks: raise the clock or lengthen the sample period",
                schedule::critical_path(&ir.graph, hw.multiplier_latency) + 2
            ),
        };
        return Err(HdlError::ScheduleTooLong {
            multipliers: hw.multipliers.to_string(),
            needed,
            period: sample_period_clocks,
            advice,
        });
    }
    let verilog = verilog::VerilogBackend.emit(&ir)?;
    let manifest = manifest::manifest(&ir);
    let report = resources::ResourceReportBackend.emit(&ir)?;
    let res = resources::Resources::of(&ir);
    let s = &ir.schedule;
    let summary = Summary {
        module: ir.interface.module.clone(),
        multipliers: s.multipliers.len(),
        products: ir.graph.products(),
        schedule_length: s.length,
        critical_path: s.critical_path,
        multiplier_bound: s.multiplier_bound,
        clocks_per_sample: s.clocks_per_sample(),
        output_latency_clocks: 1,
        register_bits: res.total_register_bits(),
        dsp_slices_estimate: res.dsp_slices,
        verilog_lines: verilog.lines().count(),
    };
    let vhdl_wrapper = labview::VhdlWrapperBackend.emit(&ir)?;
    let entity = labview::entity_name(&ir.interface.module);
    let clip_declaration = labview::ClipDeclarationBackend {
        vhdl_file: format!("{entity}.vhd"),
        verilog_file: format!("{}.v", ir.plan_name),
        clock_hz: hw.clock_hz,
    }
    .emit(&ir)?;
    Ok(Generated {
        ir,
        verilog,
        manifest,
        report,
        vhdl_wrapper,
        clip_declaration,
        summary,
    })
}
