//! One pass through the chain: a spec read, designed, planned and generated once, and the files it writes.

use crate::error::{Context, FlowError, Result};
use avc_design::spec::Multipliers;
use avc_design::workpiece;
use avc_design::{design as run_design, Design, FloatController, Spec};
use avc_plan::{Plan, PlanKind};
use std::path::{Path, PathBuf};

/// Reads the spec at `path`, or the embedded default spec; a field error points at the spec's
/// line.
pub fn load_spec(path: &Option<PathBuf>) -> Result<Spec> {
    match path {
        None => Ok(Spec::default_spec()),
        Some(p) => {
            let text = avc_safe_io::read_spec_file(p)?;
            Spec::from_toml(&text).map_err(|e| {
                let located = match &e {
                    avc_design::DesignError::Field { field, .. } => {
                        crate::spec_location::describe(p, &text, field)
                    }
                    _ => None,
                };
                match located {
                    Some(at) => crate::err!("spec {}: {e}\n{at}", p.display()),
                    None => FlowError::Context {
                        message: format!("spec {}", p.display()),
                        source: Box::new(e),
                    },
                }
            })
        }
    }
}

/// The spec at `path` (or the default) and its design.
pub fn load_design(path: &Option<PathBuf>) -> Result<(Spec, Design)> {
    let spec = load_spec(path)?;
    let d = design_of(&spec)?;
    Ok((spec, d))
}

/// The controller designed from `spec`.
pub fn design_of(spec: &Spec) -> Result<Design> {
    run_design(spec).with_context(|| format!("cannot design {}", spec.name))
}

/// The family's plan when the spec has a `[family]` (every member designed and proven).
pub fn family_plan(spec: &Spec) -> Result<Option<avc_plan::FamilyPlan>> {
    if spec.family.is_none() {
        return Ok(None);
    }
    let fp = avc_plan::family::plan_spec(spec)
        .with_context(|| format!("cannot plan the family of {}", spec.name))?;
    Ok(Some(fp))
}

/// The fixed-point plan of `kind` for the designed controller.
pub fn plan_of(spec: &Spec, d: &Design, kind: PlanKind) -> Result<Plan> {
    avc_plan::plan(spec, d, kind).with_context(|| format!("cannot plan {}", spec.name))
}

/// The spec's LQR: an error when `[design.lqr]` was given and cannot be designed (exit 1, the
/// field named); with the defaults, a failure is shown as a note instead.
pub fn lqr_of(
    spec: &Spec,
) -> Result<std::result::Result<avc_design::lqr_design::LqrDesign, String>> {
    match avc_design::lqr_design::design_lqr(spec) {
        Ok(d) => Ok(Ok(d)),
        Err(e) if spec.design.lqr.is_some() => Err(FlowError::Context {
            message: format!("cannot design the LQR of {}", spec.name),
            source: Box::new(e),
        }),
        Err(e) => Ok(Err(e.to_string())),
    }
}

/// One family member's coefficients: raw words (bank order), host image and its coef_id.
pub struct MemberSet {
    pub raws: Vec<i64>,
    pub image: Vec<u32>,
    pub coef_id: u32,
}

/// Which printed HDL a check runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hdl {
    Verilog,
    Vhdl,
}

/// The spec designed, planned and generated once, passed down to every later step.
pub struct Flow {
    pub spec: Spec,
    pub design: Design,
    pub plan: Plan,
    /// The family's plan when the spec has a `[family]` (`plan` is its hardware's).
    pub family: Option<avc_plan::FamilyPlan>,
    pub generated: hdl_gen::Generated,
}

impl Flow {
    pub fn new(spec: Spec) -> Result<Flow> {
        let design = design_of(&spec)?;
        let family = family_plan(&spec)?;
        let plan = match &family {
            Some(fp) => fp.hardware().clone(),
            None => plan_of(&spec, &design, PlanKind::Analysed)?,
        };
        let mut hw = spec.hardware.clone();
        hw.coefficient_bank = Some(spec.coefficient_bank());
        let table = match &family {
            Some(fp) => avc_plan::table::table_plan(&spec, fp)?,
            None => None,
        };
        let generated =
            hdl_gen::generate_with(&plan, &hw, spec.sample_period_clocks(), table.as_ref())
                .with_context(|| format!("cannot generate {}", spec.name))?;
        Ok(Flow {
            spec,
            design,
            plan,
            family,
            generated,
        })
    }

    /// The generated files: (path relative to the design folder, contents), in back-end order.
    pub fn files(&self) -> Vec<(String, String)> {
        self.generated
            .artifacts
            .iter()
            .map(|a| (a.file.clone(), a.text.clone()))
            .collect()
    }

    /// The family's coefficient sets for a lock-step through the bank's host port (None without
    /// a family or a bank): every member, in an order that jumps across the range.
    pub fn reloads(&self, every: u64) -> Option<testbench::lockstep::Reloads> {
        let sets = self.member_sets()?;
        let n = sets.len();
        let order = (0..n).map(|k| (k * 7 + 1) % n);
        let (mut raws, mut images, mut ids) = (Vec::new(), Vec::new(), Vec::new());
        for k in order {
            let s = &sets[k];
            raws.push(s.raws.clone());
            images.push(s.image.clone());
            ids.push(s.coef_id);
        }
        Some(testbench::lockstep::Reloads {
            images,
            raws,
            ids,
            every,
        })
    }

    /// Each family member's coefficient set as the bank takes it, in member order (None without
    /// a family or a bank).
    pub fn member_sets(&self) -> Option<Vec<MemberSet>> {
        let fp = self.family.as_ref()?;
        self.generated.ir().bank.as_ref()?;
        let layout = fixed_model::bank::layout(&self.plan);
        Some(
            fp.members
                .iter()
                .map(|m| {
                    let raws = fixed_model::bank::raw_words(&m.plan);
                    MemberSet {
                        image: fixed_model::bank::image(&layout, &raws),
                        coef_id: fixed_model::bank::coef_id(&layout, &raws),
                        raws,
                    }
                })
                .collect(),
        )
    }

    /// The Verilator build of the design under test: the generated Verilog, the generated
    /// VHDL through GHDL, or a given Verilog file.
    pub fn rtl(
        &self,
        hdl: Hdl,
        rtl_file: Option<&Path>,
        work: &Path,
    ) -> Result<testbench::rtl::RtlDesign> {
        let (g, plan, io) = (&self.generated, &self.plan, &self.spec.io);
        let built = match (rtl_file, hdl) {
            (Some(f), _) => {
                let verilog = avc_safe_io::read_spec_file(f)
                    .with_context(|| format!("--rtl {}", f.display()))?;
                let iface = testbench::rtl::interface_of(g);
                let options = testbench::BuildOptions::tool_netlist();
                testbench::rtl::RtlDesign::with_options(&verilog, iface, plan, io, &options)
            }
            (None, Hdl::Verilog) => testbench::rtl::RtlDesign::from_generated(g, plan, io),
            (None, Hdl::Vhdl) => {
                return testbench::rtl::RtlDesign::from_generated_vhdl(
                    g,
                    plan,
                    io,
                    &work.join("ghdl"),
                )
                .context("cannot build the VHDL (GHDL's netlist of it, under Verilator)");
            }
        };
        built.context("cannot build the RTL under Verilator")
    }
}

/// Writes all files or none: every file goes to a temporary first, then all are renamed.
pub fn write_all(dir: &Path, files: &[(String, String)]) -> Result<()> {
    let bytes: Vec<(String, Vec<u8>)> = files
        .iter()
        .map(|(n, t)| (n.clone(), t.clone().into_bytes()))
        .collect();
    Ok(avc_safe_io::write_files_atomic(dir, &bytes)?)
}

/// The checked-in variants of generated/: every example with 1 multiplier, the default spec
/// also with one multiplier per product. (folder, spec text, multipliers).
pub fn generated_variants(examples: &Path) -> Result<Vec<(String, Spec, Multipliers)>> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(examples)
        .with_context(|| format!("cannot list {}", examples.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    let mut out = Vec::new();
    for p in names {
        let stem = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let spec = load_spec(&Some(p.clone()))?;
        out.push((format!("{stem}/multipliers-1"), spec, Multipliers::Count(1)));
    }
    out.push((
        "paper-10hz/multipliers-all".into(),
        Spec::default_spec(),
        Multipliers::All(avc_design::spec::AllKeyword::All),
    ));
    Ok(out)
}

/// The ADC codes of the float controller's closed loop (10,000 samples): the sample-level
/// lock-step's closed-loop stimulus.
pub fn closed_loop_codes(spec: &Spec, d: &Design) -> Result<Vec<Vec<i64>>> {
    let mut c = FloatController::new(d);
    let run = workpiece::run(spec, spec.workpiece.amplitude, 10_000, Some(&mut c))?;
    Ok(run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect())
}
