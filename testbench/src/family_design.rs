//! A family design built from its spec as the bank and table runs need it: the family plan, the table plan (`coefficient_bank = "table"`), the generated HDL, and every member's host image as the model computes it.

use crate::error::{Result, TbError};
use crate::protocol::Timing;
use crate::rtl::RtlDesign;
use avc_design::spec::CoefficientBank;
use avc_design::Spec;
use avc_plan::table::TablePlan;
use avc_plan::{FamilyPlan, Plan};
use fixed_model::bank;
use std::path::Path;

/// The hardware of a spec with a coefficient bank or table, and its members' images.
pub struct FamilyDesign {
    pub spec: Spec,
    pub family: FamilyPlan,
    /// The on-chip table (None: a host-written bank only).
    pub table: Option<TablePlan>,
    pub generated: hdl_gen::Generated,
}

fn model(e: impl std::fmt::Display) -> TbError {
    TbError::Model(e.to_string())
}

impl FamilyDesign {
    /// Plans the family (and its table) and generates the hardware; refuses a spec without a
    /// bank.
    pub fn of_spec(spec: Spec) -> Result<FamilyDesign> {
        if spec.coefficient_bank() == CoefficientBank::Constants {
            return Err(TbError::Model(
                "the spec has no coefficient bank (hardware.coefficient_bank)".into(),
            ));
        }
        let family = avc_plan::family::plan_spec(&spec).map_err(model)?;
        let table = avc_plan::table::table_plan(&spec, &family).map_err(model)?;
        let mut hws = spec.hardware.clone();
        hws.coefficient_bank = Some(spec.coefficient_bank());
        let generated = hdl_gen::generate_with(
            family.hardware(),
            &hws,
            spec.sample_period_clocks(),
            table.as_ref(),
        )
        .map_err(model)?;
        Ok(FamilyDesign {
            spec,
            family,
            table,
            generated,
        })
    }

    /// As [`FamilyDesign::of_spec`] on a spec file.
    pub fn of_file(path: &Path) -> Result<FamilyDesign> {
        let text = std::fs::read_to_string(path).map_err(|source| TbError::Io {
            context: format!("reading {}", path.display()),
            source,
        })?;
        FamilyDesign::of_spec(Spec::from_toml(&text).map_err(model)?)
    }

    /// The plan the hardware is built from.
    pub fn hardware(&self) -> &Plan {
        self.family.hardware()
    }

    /// Each member's raw words, in bank order.
    pub fn raws(&self) -> Vec<Vec<i64>> {
        self.family
            .members
            .iter()
            .map(|m| bank::raw_words(&m.plan))
            .collect()
    }

    /// Each member's host image, in the hardware's layout.
    pub fn images(&self) -> Vec<Vec<u32>> {
        let layout = bank::layout(self.hardware());
        self.raws()
            .iter()
            .map(|r| bank::image(&layout, r))
            .collect()
    }

    /// The clock-level reference's timing of the generated hardware.
    pub fn timing(&self) -> Timing {
        Timing::of_generated(&self.generated, self.hardware())
    }

    /// The generated Verilog under Verilator.
    pub fn verilog(&self) -> Result<RtlDesign> {
        RtlDesign::from_generated(&self.generated, self.hardware(), &self.spec.io)
    }

    /// The generated VHDL under Verilator, through GHDL's netlist of it (GHDL works in `work`).
    pub fn vhdl(&self, work: &Path) -> Result<RtlDesign> {
        RtlDesign::from_generated_vhdl(&self.generated, self.hardware(), &self.spec.io, work)
    }
}
