//! The subcommands: read the spec, run a layer, print text or JSON, write files atomically.

use crate::numbers::{fixed, num};
use crate::{report, ControllerKind, Formats};
use anyhow::{bail, Context, Result};
use avc_design::controller::Controller;
use avc_design::spec::Multipliers;
use avc_design::workpiece::{self, Run};
use avc_design::{design as run_design, Design, FloatController, Spec};
use avc_plan::{Plan, PlanKind};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Reads the spec at `path`, or the embedded default spec.
pub fn load_spec(path: &Option<PathBuf>) -> Result<Spec> {
    match path {
        None => Ok(Spec::default_spec()),
        Some(p) => {
            let text = crate::safe_io::read_spec_file(p)?;
            Spec::from_toml(&text).map_err(|e| {
                let located = match &e {
                    avc_design::DesignError::Field { field, .. } => {
                        crate::spec_location::describe(p, &text, field)
                    }
                    _ => None,
                };
                match located {
                    Some(at) => anyhow::anyhow!("spec {}: {e}\n{at}", p.display()),
                    None => anyhow::Error::new(e).context(format!("spec {}", p.display())),
                }
            })
        }
    }
}

fn load_design(path: &Option<PathBuf>) -> Result<(Spec, Design)> {
    let spec = load_spec(path)?;
    let d = run_design(&spec).with_context(|| format!("cannot design {}", spec.name))?;
    Ok((spec, d))
}

/// Writes a new file of kind `kind` (its extension) and renames it over `path` (nothing, or a
/// regular file of that kind that is not an input; never a link or device).
pub fn write_atomic(path: &Path, kind: &str, bytes: &[u8]) -> Result<()> {
    crate::safe_io::write_file_atomic(path, kind, bytes)
}

pub fn design(path: Option<PathBuf>, json: bool) -> Result<()> {
    let t = Instant::now();
    let (spec, d) = load_design(&path)?;
    let lqr = crate::sweep_command::lqr_of(&spec)?;
    if json {
        let mut v = d.to_json();
        if let Some(obj) = v.as_object_mut() {
            obj.insert("lqr".into(), crate::sweep_command::lqr_json(&lqr));
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let mut out = format!(
        "design {} (n = {}, m = {}, r = {}), in {} ms\n\n",
        d.name,
        d.n(),
        d.m(),
        d.r(),
        fixed(t.elapsed().as_secs_f64() * 1e3, 1)
    );
    out.push_str(&format!("{}\n\n", d.observer_summary()));
    for (name, m) in d.matrices() {
        out.push_str(&report::matrix(name, m));
    }
    out.push_str("\nclosed-loop eigenvalues:\n");
    for (name, e) in d.closed_loop_eigenvalues() {
        out.push_str(&report::eigenvalues(name, &e));
    }
    out.push_str(&crate::sweep_command::lqr_text(&lqr));
    out.push_str("\nresiduals (normwise backward error):\n");
    for r in &d.residuals {
        out.push_str(&format!(
            "  {:>10}  {}\n",
            crate::numbers::sci(r.relative, 3),
            r.equation
        ));
    }
    if d.warnings.is_empty() {
        out.push_str("\nno warnings\n");
    } else {
        out.push_str("\nWARNINGS:\n");
        for w in &d.warnings {
            out.push_str(&format!("  - {w}\n"));
        }
    }
    out!("{out}");
    Ok(())
}

pub fn plan_kind(f: Formats) -> PlanKind {
    match f {
        Formats::Analysed => PlanKind::Analysed,
        Formats::Uniform => PlanKind::Uniform,
        Formats::OneWord => PlanKind::OneWord,
    }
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

fn make_plan(spec: &Spec, d: &Design, formats: Formats) -> Result<Plan> {
    avc_plan::plan(spec, d, plan_kind(formats))
        .with_context(|| format!("cannot plan {}", spec.name))
}

pub fn plan(path: Option<PathBuf>, json: bool, formats: Formats) -> Result<()> {
    let (spec, d) = load_design(&path)?;
    if formats == Formats::Analysed {
        if let Some(fp) = family_plan(&spec)? {
            if json {
                outln!("{}", serde_json::to_string_pretty(&fp)?);
            } else {
                out!("{}", avc_plan::report::family_text(&fp));
                outln!();
                out!("{}", avc_plan::report::text(fp.hardware()));
            }
            return Ok(());
        }
    }
    let p = make_plan(&spec, &d, formats)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&p)?);
    } else {
        out!("{}", avc_plan::report::text(&p));
        if formats == Formats::Analysed {
            let u = make_plan(&spec, &d, Formats::Uniform)?;
            out!("{}", avc_plan::report::comparison(&p, &u));
        }
    }
    Ok(())
}

/// The `--multipliers` flag's value (None without the flag); a bad value is a usage error.
pub fn multipliers_flag(s: &Option<String>) -> Result<Option<Multipliers>> {
    let Some(s) = s else { return Ok(None) };
    if s == "all" {
        return Ok(Some(Multipliers::All(avc_design::spec::AllKeyword::All)));
    }
    match s.parse::<u32>() {
        Ok(k) if k >= 1 => Ok(Some(Multipliers::Count(k))),
        _ => crate::usage!("--multipliers: expected a count >= 1 or \"all\", got {s:?}"),
    }
}

/// Applies the `--multipliers` flag to the spec.
pub fn parse_multipliers(s: &Option<String>, spec: &mut Spec) -> Result<()> {
    if let Some(k) = multipliers_flag(s)? {
        spec.hardware.multipliers = k;
    }
    Ok(())
}

/// One pass through the chain: the spec designed, planned and generated once, passed down.
/// One family member's coefficients: raw words (bank order), host image and its coef_id.
pub struct MemberSet {
    pub raws: Vec<i64>,
    pub image: Vec<u32>,
    pub coef_id: u32,
}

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
        let design = run_design(&spec).with_context(|| format!("cannot design {}", spec.name))?;
        let family = family_plan(&spec)?;
        let plan = match &family {
            Some(fp) => fp.hardware().clone(),
            None => make_plan(&spec, &design, Formats::Analysed)?,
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
                let verilog = crate::safe_io::read_spec_file(f)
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

/// Which printed HDL a check runs.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Hdl {
    Verilog,
    Vhdl,
}

/// Writes all files or none: every file goes to a temporary first, then all are renamed.
fn write_all(dir: &Path, files: &[(String, String)]) -> Result<()> {
    let bytes: Vec<(String, Vec<u8>)> = files
        .iter()
        .map(|(n, t)| (n.clone(), t.clone().into_bytes()))
        .collect();
    crate::safe_io::write_files_atomic(dir, &bytes)
}

fn print_summary(s: &hdl_gen::Summary, dir: &Path, spec: &Spec) -> Result<()> {
    outln!(
        "generated {} in {}: {} multiplier(s) for {} products, {} clocks per sample (critical path {}, multiplier bound {}), strobe-to-output latency {} clock, {} register bits, {} lines of Verilog",
        s.module,
        dir.display(),
        s.multipliers,
        s.products,
        s.clocks_per_sample,
        s.critical_path,
        s.multiplier_bound,
        s.output_latency_clocks,
        s.register_bits,
        s.verilog_lines
    );
    let budget = spec.hardware.dsp_slices as u64;
    if s.dsp_slices_estimate > budget {
        outln!(
            "  WARNING: the multipliers need about {} DSP slices (25 x 18), more than the target's {budget} (hardware.dsp_slices); use fewer multipliers",
            s.dsp_slices_estimate
        );
    } else {
        outln!(
            "  about {} of the target's {budget} DSP slices (25 x 18)",
            s.dsp_slices_estimate
        );
    }
    Ok(())
}

pub fn generate(path: Option<PathBuf>, out: PathBuf, multipliers: Option<String>) -> Result<()> {
    multipliers_flag(&multipliers)?;
    let mut spec = load_spec(&path)?;
    parse_multipliers(&multipliers, &mut spec)?;
    let flow = Flow::new(spec)?;
    crate::output_names::refuse_overwriting_another_spec(&out, &flow)?;
    write_all(&out, &flow.files())?;
    print_summary(&flow.generated.summary, &out, &flow.spec)?;
    if let (Some(fp), Some(bank)) = (&flow.family, &flow.generated.ir().bank) {
        outln!(
            "  coefficient bank: {} words at {} host addresses (coef_addr), reset set coef_id {:#010x}, design_id {:#010x}; one plan proven for the family's {} members",
            bank.words.len(),
            bank.addresses,
            bank.reset_id,
            bank.design_id,
            fp.members.len()
        );
    }
    Ok(())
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

pub fn regenerate(dir: PathBuf, examples: PathBuf) -> Result<()> {
    let mut staged = Vec::new();
    let mut modules = Vec::new();
    for (folder, mut spec, mult) in generated_variants(&examples)? {
        spec.hardware.multipliers = mult;
        let flow = match Flow::new(spec) {
            Ok(f) => f,
            Err(e) => {
                // An example the tool must refuse (e.g. the paper's printed matrices): the
                // refusal is the checked-in output, so a change to it shows in review.
                outln!("generated/{folder}: refused: {e:#}");
                staged.push((format!("{folder}/REFUSED.txt"), format!("{e:#}\n")));
                continue;
            }
        };
        for (name, text) in flow.files() {
            staged.push((format!("{folder}/{name}"), text));
        }
        modules.push((folder.clone(), flow.generated.summary.module.clone()));
        print_summary(&flow.generated.summary, &dir.join(&folder), &flow.spec)?;
    }
    crate::output_names::refuse_duplicate_modules(&modules)?;
    write_all(&dir, &staged)
}

pub(crate) fn closed_loop_codes(spec: &Spec, d: &Design) -> Result<Vec<Vec<i64>>> {
    let mut c = FloatController::new(d);
    let run = workpiece::run(spec, spec.workpiece.amplitude, 10_000, Some(&mut c))?;
    Ok(run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect())
}

/// What `verify` checks and how.
pub struct VerifyOptions {
    pub samples: u64,
    /// Clocks of the clock-level lock-step (None: enough for every busy offset twice).
    pub clocks: Option<u64>,
    pub seed: u64,
    pub multipliers: Option<String>,
    /// Where a mismatch's VCD goes (None: a new temporary directory, named in the message).
    pub vcd: Option<PathBuf>,
    pub hdl: Hdl,
    pub rtl: Option<PathBuf>,
    pub simulator: crate::verify_sim::SimulatorChoice,
    /// Run this Yosys netlist of the generated Verilog instead.
    pub netlist: Option<crate::verify::Netlist>,
}

pub fn verify(path: Option<PathBuf>, o: VerifyOptions) -> Result<()> {
    if o.samples == 0 || o.samples > MAX_VERIFY_SAMPLES {
        crate::usage!(
            "--samples: must be between 1 and {MAX_VERIFY_SAMPLES}, got {}",
            o.samples
        );
    }
    multipliers_flag(&o.multipliers)?;
    crate::verify::check_clocks(o.clocks)?;
    let mut spec = load_spec(&path)?;
    parse_multipliers(&o.multipliers, &mut spec)?;
    let flow = Flow::new(spec)?;
    let simulator = match o.simulator {
        crate::verify_sim::SimulatorChoice::Verilator => None,
        crate::verify_sim::SimulatorChoice::Ghdl => Some(testbench::simulators::Simulator::Ghdl),
        crate::verify_sim::SimulatorChoice::Icarus => {
            Some(testbench::simulators::Simulator::Icarus)
        }
    };
    if let Some(sim) = simulator {
        if o.rtl.is_some() || o.hdl == Hdl::Vhdl || o.netlist.is_some() {
            crate::usage!("--simulator {}: runs the generated design itself (GHDL the VHDL, Icarus the Verilog); drop --rtl, --hdl and --netlist", sim.name());
        }
        return crate::verify_sim::verify_on(&flow, sim, o.seed, o.clocks);
    }
    if o.netlist.is_some() && (o.rtl.is_some() || o.hdl != Hdl::Verilog) {
        crate::usage!("--netlist: runs Yosys' netlist of the generated Verilog; it does not take --rtl or --hdl vhdl");
    }
    let dut = match o.netlist {
        Some(n) => crate::verify::prepare_netlist(&flow, n)?,
        None => crate::verify::prepare(&flow, o.hdl, o.rtl.as_deref())?,
    };
    let what = match (&o.rtl, o.hdl) {
        _ if o.netlist.is_some() => "Yosys netlist of the generated Verilog".into(),
        (Some(f), _) => format!("{}", f.display()),
        (None, Hdl::Verilog) => "generated Verilog".into(),
        (None, Hdl::Vhdl) => "generated VHDL via GHDL".into(),
    };
    outln!(
        "verify {} [{what}] ({} multiplier(s), {} clocks per sample): Verilator build {:.1} s{}",
        flow.spec.name,
        flow.generated.summary.multipliers,
        flow.generated.summary.clocks_per_sample,
        dut.build_seconds,
        if dut.rtl.library().cache_hit {
            " (cached)"
        } else {
            ""
        }
    );
    crate::verify::run_checks(
        &flow,
        &dut,
        &crate::verify::Run {
            seed: o.seed,
            clocks: o.clocks,
            samples: o.samples,
            vcd: o.vcd.as_deref(),
        },
    )?;
    Ok(())
}

/// Samples between two coefficient loads in `verify` of a design with a bank: far apart, as a
/// host retunes (the family's switch headroom assumes switches are not back to back).
pub const RELOAD_EVERY: u64 = 997;

/// The longest lock-step `verify` runs (about an hour at the harness's speed).
pub const MAX_VERIFY_SAMPLES: u64 = 1_000_000_000;

/// The controller of `kind`; the RTL is the flow's generated design, built once.
fn make_controller(
    spec: &Spec,
    d: &Design,
    kind: ControllerKind,
    formats: Formats,
    flow: Option<&Flow>,
) -> Result<Box<dyn Controller>> {
    match kind {
        ControllerKind::Float => Ok(Box::new(FloatController::new(d))),
        ControllerKind::Lqr => {
            let lqr = avc_design::lqr_design::design_lqr(spec)
                .with_context(|| format!("cannot design the LQR of {}", spec.name))?;
            Ok(Box::new(avc_design::lqr_design::DesignedLqr::new(&lqr)))
        }
        ControllerKind::Fixed => {
            let label = match formats {
                Formats::Analysed => "fixed",
                Formats::Uniform => "fixed (uniform baseline)",
                Formats::OneWord => "fixed (one-word baseline)",
            };
            let p = match (formats, flow) {
                (Formats::Analysed, Some(f)) => f.plan.clone(),
                _ => make_plan(spec, d, formats)?,
            };
            Ok(Box::new(fixed_model::FixedController::new(
                &p, &spec.io, label,
            )))
        }
        ControllerKind::Rtl => {
            if formats != Formats::Analysed {
                crate::usage!("--controller rtl: the RTL is generated from the analysed plan only (drop --formats)");
            }
            let Some(flow) = flow else {
                bail!("--controller rtl needs the generated design");
            };
            let design = flow.rtl(Hdl::Verilog, None, Path::new("out"))?;
            Ok(Box::new(testbench::rtl::RtlController::new(&design)?))
        }
    }
}

fn write_csv(path: &Path, run: &Run) -> Result<()> {
    let m = run.u[0].len();
    let q = run.y[0].len();
    let mut s = String::from("k");
    for c in 0..q {
        s.push_str(&format!(",y{c}_mm"));
    }
    for c in 0..m {
        s.push_str(&format!(",u{c}_v"));
    }
    s.push('\n');
    for (k, (y, u)) in run.y.iter().zip(&run.u).enumerate() {
        s.push_str(&k.to_string());
        for v in y.iter().chain(u) {
            s.push_str(&format!(",{v:.9e}"));
        }
        s.push('\n');
    }
    write_atomic(path, "csv", s.as_bytes())
}

/// The float controller on the same scenario, and the fixed model's rounding error along the run.
#[allow(clippy::too_many_arguments)]
fn compare_with_float(
    spec: &Spec,
    d: &Design,
    formats: Formats,
    amplitude: f64,
    samples: usize,
    window: usize,
    off: &Run,
    on: &Run,
) -> Result<serde_json::Value> {
    let mut float = FloatController::new(d);
    let fl = workpiece::run(spec, amplitude, samples, Some(&mut float))?;
    let lsb = spec.io.dac_lsb_v();
    let diff =
        on.u.iter()
            .zip(&fl.u)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / lsb))
            .fold(0.0, f64::max);
    let p = make_plan(spec, d, formats)?;
    let adc: Vec<Vec<i64>> = on.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect();
    let mut model = fixed_model::FixedModel::new(&p, &spec.io);
    let err = fixed_model::exact::largest_error(&mut model, &adc, true)?;
    let float_att: Vec<f64> = (0..d.m())
        .map(|c| workpiece::attenuation(off, &fl, c, window))
        .collect();
    Ok(serde_json::json!({
        "float_attenuation": float_att,
        "max_u_diff_vs_float_lsb": diff,
        "max_u_error_vs_exact_lsb": err,
        "proven_bound_lsb": p.output_error_bound,
    }))
}

#[derive(clap::Args)]
pub struct SimulateOptions {
    #[arg(long = "controller", value_enum, default_value = "float")]
    pub kind: ControllerKind,
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Disturbance amplitude in V (default: the spec's workpiece.amplitude).
    #[arg(long)]
    pub amplitude: Option<f64>,
    #[arg(long, value_enum, default_value = "analysed")]
    pub formats: Formats,
    #[arg(long)]
    pub json: bool,
    /// Write the y and u traces (controller on) as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot y (off and on) and u as SVG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// With workpiece.frequency_schedule: how long after each frequency step the host loads the nearest family member (ms).
    #[arg(long, default_value_t = 200.0)]
    pub retune_delay_ms: f64,
    /// FROM:TO:STEP in Hz: run the design against a disturbance at each frequency (--seconds per point) beside the designed LQR.
    #[arg(long)]
    pub sweep: Option<String>,
    /// With --sweep: the attenuation (%) the deviation band must keep.
    #[arg(long, default_value_t = 50.0)]
    pub keep: f64,
}

/// Mean of output `channel` over the last `window` samples (where a sensor offset shows).
fn mean_of(y: &[Vec<f64>], channel: usize, window: usize) -> f64 {
    let tail = &y[y.len().saturating_sub(window)..];
    tail.iter().map(|v| v[channel]).sum::<f64>() / tail.len().max(1) as f64
}

/// The disturbance amplitude of a simulation: `--amplitude` (a usage error unless > 0) or the
/// spec's `workpiece.amplitude` (refused when 0): the attenuation of no disturbance is undefined.
pub fn checked_amplitude(flag: Option<f64>, spec: &Spec) -> Result<f64> {
    match flag {
        Some(a) if !(a.is_finite() && a > 0.0 && a <= avc_design::spec::MAX_VOLTS) => {
            crate::usage!(
                "--amplitude: must be a voltage in (0, {}] V (the attenuation of no disturbance is undefined), got {a}",
                avc_design::spec::MAX_VOLTS
            )
        }
        Some(a) => Ok(a),
        None if spec.workpiece.amplitude > 0.0 => Ok(spec.workpiece.amplitude),
        None => bail!(
            "spec {}: workpiece.amplitude is 0 V: the attenuation of no disturbance is undefined; give a disturbance (workpiece.amplitude or --amplitude)",
            spec.name
        ),
    }
}

pub fn simulate(path: Option<PathBuf>, o: SimulateOptions) -> Result<()> {
    let scheduled = load_spec(&path)?;
    if o.sweep.is_some() {
        return crate::sweep_command::simulate(scheduled, o);
    }
    if !scheduled.workpiece.frequency_schedule.is_empty() {
        return crate::frequency_steps::simulate(scheduled, o);
    }
    let SimulateOptions {
        kind,
        seconds,
        amplitude,
        formats,
        json,
        csv,
        plot,
        retune_delay_ms: _,
        sweep: _,
        keep: _,
    } = o;
    let t = Instant::now();
    let flow = match kind {
        ControllerKind::Rtl => Some(Flow::new(load_spec(&path)?)?),
        _ => None,
    };
    let (spec, d) = match &flow {
        Some(f) => (f.spec.clone(), f.design.clone()),
        None => load_design(&path)?,
    };
    if !(seconds.is_finite() && (2.5..=3600.0).contains(&seconds)) {
        crate::usage!("--seconds: must be between 2.5 (the attenuation is measured over the last 2 s) and 3600, got {seconds}");
    }
    let amplitude = checked_amplitude(amplitude, &spec)?;
    let rate = workpiece::sample_rate_hz(&spec);
    let samples = (seconds * rate).round() as usize;
    let window = (2.0 * rate).round() as usize;
    let off = workpiece::run(&spec, amplitude, samples, None)?;
    let mut ctrl = make_controller(&spec, &d, kind, formats, flow.as_ref())?;
    let on = workpiece::run(&spec, amplitude, samples, Some(ctrl.as_mut()))?;
    let m = d.m();
    let att: Vec<f64> = (0..m)
        .map(|c| workpiece::attenuation(&off, &on, c, window))
        .collect();
    let elapsed = t.elapsed().as_secs_f64();
    let comparison = if matches!(kind, ControllerKind::Float | ControllerKind::Lqr) {
        None
    } else {
        Some(compare_with_float(
            &spec, &d, formats, amplitude, samples, window, &off, &on,
        )?)
    };
    if kind == ControllerKind::Rtl {
        // The RTL is bit-exact with the model: its traces must be the model's, exactly.
        let p = make_plan(&spec, &d, formats)?;
        let mut model = fixed_model::FixedController::new(&p, &spec.io, "fixed");
        let fixed = workpiece::run(&spec, amplitude, samples, Some(&mut model))?;
        if let Some(k) = (0..samples).find(|&k| fixed.u[k] != on.u[k] || fixed.y[k] != on.y[k]) {
            bail!("the RTL's closed loop departs from the fixed-point model's at sample {k}: u {:?} vs {:?}", on.u[k], fixed.u[k]);
        }
        if !json {
            outln!("  RTL closed loop equals the fixed-point model's y and u traces at all {samples} samples");
        }
    }
    if let Some(p) = &csv {
        write_csv(p, &on)?;
    }
    if let Some(p) = &plot {
        let title = format!(
            "{}: {} controller, attenuation {} %",
            spec.name,
            ctrl.label(),
            fixed(att[0] * 100.0, 1)
        );
        let svg = crate::plot::runs_svg(&title, &off, &on, 1.0 / rate);
        write_atomic(p, "svg", svg.as_bytes())?;
    }
    if json {
        let mut v = serde_json::json!({
            "spec": spec.name,
            "controller": ctrl.label(),
            "seconds": seconds,
            "amplitude_v": amplitude,
            "attenuation": att,
            "amplitude_off_mm": (0..m).map(|c| workpiece::amplitude(&off.y, c, window)).collect::<Vec<_>>(),
            "amplitude_on_mm": (0..m).map(|c| workpiece::amplitude(&on.y, c, window)).collect::<Vec<_>>(),
            "mean_off_mm": (0..m).map(|c| mean_of(&off.y, c, window)).collect::<Vec<_>>(),
            "mean_on_mm": (0..m).map(|c| mean_of(&on.y, c, window)).collect::<Vec<_>>(),
            "max_abs_u_v": on.max_abs_u,
            "phi1": on.phi1,
            "phi2": on.phi2,
            "elapsed_s": elapsed,
        });
        // Present only with a fixed or rtl controller (never null).
        if let Some(c) = comparison {
            v["comparison"] = c;
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!(
            "simulate {} with the {} controller, {} s at {}, disturbance {} V",
            spec.name,
            ctrl.label(),
            num(seconds),
            avc_design::spec::hertz_text(rate),
            num(amplitude)
        );
        for (c, a) in att.iter().enumerate() {
            outln!(
                "  output {c}: amplitude off {} mm, on {} mm, attenuation {} %",
                fixed(workpiece::amplitude(&off.y, c, window), 5),
                fixed(workpiece::amplitude(&on.y, c, window), 5),
                fixed(a * 100.0, 1)
            );
            if !spec.workpiece.offsets.is_empty() {
                // The attenuation ignores the mean; a sensor offset (the bias mode) shows here.
                let added: f64 = spec.workpiece.offsets.iter().map(|o| o.mm[c]).sum();
                outln!(
                    "  output {c}: mean off {} mm, on {} mm (workpiece.offsets add {} mm in all)",
                    fixed(mean_of(&off.y, c, window), 5),
                    fixed(mean_of(&on.y, c, window), 5),
                    num(added)
                );
            }
        }
        outln!(
            "  max |u| = {} V, final phi1 = {}, phi2 = {}",
            fixed(on.max_abs_u, 4),
            fixed(on.phi1, 5),
            fixed(on.phi2, 5)
        );
        if let Some(c) = &comparison {
            let f = |k: &str| c[k].as_f64().unwrap_or(f64::NAN);
            outln!(
                "  float controller on the same scenario: attenuation {} %; largest |u - u_float| = {} DAC LSB",
                fixed(c["float_attenuation"][0].as_f64().unwrap_or(f64::NAN) * 100.0, 1),
                fixed(f("max_u_diff_vs_float_lsb"), 1)
            );
            outln!(
                "  rounding error along this run: largest |u_fixed - u_exact| = {} DAC LSB, proven bound {} LSB",
                fixed(f("max_u_error_vs_exact_lsb"), 4),
                fixed(f("proven_bound_lsb"), 4)
            );
        }
        outln!("  ({} ms)", fixed(elapsed * 1e3, 1));
    }
    Ok(())
}

/// The main job: design, plan, generate, verify and simulate the spec, with a short report of each.
pub fn run(path: Option<PathBuf>, out: PathBuf, samples: u64) -> Result<()> {
    let t = Instant::now();
    if samples == 0 || samples > MAX_VERIFY_SAMPLES {
        crate::usage!("--samples: must be between 1 and {MAX_VERIFY_SAMPLES}, got {samples}");
    }
    let flow = Flow::new(load_spec(&path)?)?;
    let (spec, d) = (&flow.spec, &flow.design);
    outln!(
        "== design {} (n = {}, m = {}, r = {})",
        spec.name,
        d.n(),
        d.m(),
        d.r()
    );
    let worst = d.residuals.iter().map(|r| r.relative).fold(0.0, f64::max);
    outln!(
        "  largest residual {}; Lambda = [{}]; F = [{}]",
        crate::numbers::sci(worst, 2),
        d.Lambda
            .iter()
            .map(|v| fixed(*v, 4))
            .collect::<Vec<_>>()
            .join(", "),
        d.F.iter()
            .map(|v| fixed(*v, 4))
            .collect::<Vec<_>>()
            .join(", ")
    );
    outln!("  {}", d.observer_summary());
    for (name, e) in d.closed_loop_eigenvalues() {
        out!("{}", report::eigenvalues(name, &e));
    }
    for w in &d.warnings {
        outln!("  WARNING: {w}");
    }
    outln!("== plan");
    let p = &flow.plan;
    let (state_bits, coef_bits) = avc_plan::report::storage_bits(p);
    for (i, x) in p.xhat.iter().enumerate() {
        outln!(
            "  xhat[{i}] {} (proven |x| <= {})",
            x.format,
            crate::numbers::sci(x.bound, 4)
        );
    }
    outln!(
        "  phi {}, u {}; storage {state_bits} state bits, {coef_bits} coefficient bits",
        p.phi.format,
        p.u[0].format
    );
    outln!(
        "  proven |u_fixed - u_exact| <= {} DAC LSB (budget {})",
        fixed(p.output_error_bound, 4),
        num(p.output_error_budget)
    );
    if let Ok(u) = avc_plan::plan(spec, d, PlanKind::Uniform) {
        let (us, uc) = avc_plan::report::storage_bits(&u);
        outln!(
            "  uniform baseline <+/-32,16>/<+/-32,8>: {us} state bits, {uc} coefficient bits; quantised observer radius {} ({})",
            fixed(u.coefficient_report.observer_radius_quantised, 4),
            if u.coefficient_report.observer_radius_quantised < 1.0 { "stable" } else { "UNSTABLE: unusable" }
        );
    }
    outln!("== generate");
    let dir = out.join(&spec.name);
    let g = &flow.generated;
    print_summary(&g.summary, &dir, spec)?;
    out!("{}", g.report());
    outln!("== verify (constant storage, then clock-level and sample-level lock-step against the reference under Verilator)");
    let dut = crate::verify::prepare(&flow, Hdl::Verilog, None)?;
    crate::verify::run_checks(
        &flow,
        &dut,
        &crate::verify::Run {
            seed: 1,
            clocks: None,
            samples,
            vcd: None,
        },
    )?;
    outln!(
        "== simulate (disturbance {} V, 10 s; attenuation over the last 2 s)",
        num(spec.workpiece.amplitude)
    );
    let rate = workpiece::sample_rate_hz(spec);
    let samples_sim = (10.0 * rate) as usize;
    let window = (2.0 * rate) as usize;
    let off = workpiece::run(spec, spec.workpiece.amplitude, samples_sim, None)?;
    let mut runs = Vec::new();
    for kind in [
        ControllerKind::Float,
        ControllerKind::Fixed,
        ControllerKind::Rtl,
    ] {
        let mut c = make_controller(spec, d, kind, Formats::Analysed, Some(&flow))?;
        let on = workpiece::run(
            spec,
            spec.workpiece.amplitude,
            samples_sim,
            Some(c.as_mut()),
        )?;
        let att: Vec<String> = (0..d.m())
            .map(|ch| {
                format!(
                    "{} %",
                    fixed(100.0 * workpiece::attenuation(&off, &on, ch, window), 1)
                )
            })
            .collect();
        outln!(
            "  {:<6} attenuation {}, max |u| {} V",
            c.label(),
            att.join(", "),
            fixed(on.max_abs_u, 4)
        );
        runs.push(on);
    }
    if runs[1].u != runs[2].u || runs[1].y != runs[2].y {
        return Err(crate::Mismatch(
            "the RTL's closed loop departs from the fixed-point model's".into(),
        )
        .into());
    }
    outln!("  rtl traces equal the fixed-point model's at all {samples_sim} samples");
    let svg = crate::plot::runs_svg(
        &format!("{}: RTL in closed loop", spec.name),
        &off,
        &runs[2],
        1.0 / rate,
    );
    // Everything checked: only now do the files appear.
    let mut files = flow.files();
    files.push(("closed-loop.svg".into(), svg));
    write_all(&dir, &files)?;
    outln!(
        "== done in {} s; files in {}",
        fixed(t.elapsed().as_secs_f64(), 1),
        dir.display()
    );
    report::make::print_run_headline(&dir, g)?;
    Ok(())
}
