//! The subcommands: read the spec, run a layer, print text or JSON, write files atomically.

use crate::flags::{multipliers_flag, parse_multipliers, plan_kind, MAX_VERIFY_SAMPLES};
use crate::{Formats, HdlArg, NetlistArg, SimulatorChoice};
use anyhow::Result;
use avc_design::workpiece;
use avc_design::{Design, Spec};
use avc_experiments::closed_loop;
use avc_flow::numbers::{fixed, num};
use avc_flow::{generated_variants, load_design, load_spec, write_all, Flow, Hdl};
use avc_plan::{Plan, PlanKind};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Writes a new file of kind `kind` (its extension) and renames it over `path` (nothing, or a
/// regular file of that kind that is not an input; never a link or device).
pub fn write_atomic(path: &Path, kind: &str, bytes: &[u8]) -> Result<()> {
    Ok(avc_safe_io::write_file_atomic(path, kind, bytes)?)
}

pub fn design(path: Option<PathBuf>, json: bool) -> Result<()> {
    let t = Instant::now();
    let (spec, d) = load_design(&path)?;
    let lqr = avc_flow::lqr_of(&spec)?;
    if json {
        let mut v = d.to_json();
        if let Some(obj) = v.as_object_mut() {
            obj.insert("lqr".into(), crate::sweep_command::lqr_json(&lqr));
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let text = avc_report::text::design(&d, &lqr, t.elapsed().as_secs_f64() * 1e3);
    out!("{text}");
    Ok(())
}

fn make_plan(spec: &Spec, d: &Design, formats: Formats) -> Result<Plan> {
    Ok(avc_flow::plan_of(spec, d, plan_kind(formats))?)
}

pub fn plan(path: Option<PathBuf>, json: bool, formats: Formats) -> Result<()> {
    let (spec, d) = load_design(&path)?;
    if formats == Formats::Analysed {
        if let Some(fp) = avc_flow::family_plan(&spec)? {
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
    avc_flow::output_names::refuse_overwriting_another_spec(&out, &flow)?;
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

pub fn regenerate(dir: PathBuf, examples: PathBuf) -> Result<()> {
    let mut staged = Vec::new();
    let mut modules = Vec::new();
    for (folder, mut spec, mult) in generated_variants(&examples)? {
        spec.hardware.multipliers = mult;
        let flow = match Flow::new(spec) {
            Ok(f) => f,
            Err(e) => {
                // printed with its causes, as every error is (anyhow's "{:#}")
                let e = anyhow::Error::from(e);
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
    avc_flow::output_names::refuse_duplicate_modules(&modules)?;
    Ok(write_all(&dir, &staged)?)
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
    pub hdl: HdlArg,
    pub rtl: Option<PathBuf>,
    pub simulator: SimulatorChoice,
    /// Run this Yosys netlist of the generated Verilog instead.
    pub netlist: Option<NetlistArg>,
}

pub fn verify(path: Option<PathBuf>, o: VerifyOptions) -> Result<()> {
    if o.samples == 0 || o.samples > MAX_VERIFY_SAMPLES {
        crate::usage!(
            "--samples: must be between 1 and {MAX_VERIFY_SAMPLES}, got {}",
            o.samples
        );
    }
    multipliers_flag(&o.multipliers)?;
    avc_flow::verify::check_clocks(o.clocks)?;
    let mut spec = load_spec(&path)?;
    parse_multipliers(&o.multipliers, &mut spec)?;
    let flow = Flow::new(spec)?;
    let simulator = match o.simulator {
        SimulatorChoice::Verilator => None,
        SimulatorChoice::Ghdl => Some(testbench::simulators::Simulator::Ghdl),
        SimulatorChoice::Icarus => Some(testbench::simulators::Simulator::Icarus),
    };
    if let Some(sim) = simulator {
        if o.rtl.is_some() || o.hdl == HdlArg::Vhdl || o.netlist.is_some() {
            crate::usage!("--simulator {}: runs the generated design itself (GHDL the VHDL, Icarus the Verilog); drop --rtl, --hdl and --netlist", sim.name());
        }
        return crate::verify::verify_on(&flow, sim, o.seed, o.clocks);
    }
    if o.netlist.is_some() && (o.rtl.is_some() || o.hdl != HdlArg::Verilog) {
        crate::usage!("--netlist: runs Yosys' netlist of the generated Verilog; it does not take --rtl or --hdl vhdl");
    }
    let dut = match o.netlist {
        Some(n) => crate::verify::prepare_netlist(&flow, n.netlist())?,
        None => avc_flow::verify::prepare(&flow, o.hdl.hdl(), o.rtl.as_deref())?,
    };
    let what = match (&o.rtl, o.hdl) {
        _ if o.netlist.is_some() => "Yosys netlist of the generated Verilog".into(),
        (Some(f), _) => format!("{}", f.display()),
        (None, HdlArg::Verilog) => "generated Verilog".into(),
        (None, HdlArg::Vhdl) => "generated VHDL via GHDL".into(),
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
        &avc_flow::verify::Run {
            seed: o.seed,
            clocks: o.clocks,
            samples: o.samples,
            vcd: o.vcd.as_deref(),
        },
    )?;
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
        avc_flow::numbers::sci(worst, 2),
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
        out!("{}", avc_report::text::eigenvalues(name, &e));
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
            avc_flow::numbers::sci(x.bound, 4)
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
    let dut = avc_flow::verify::prepare(&flow, Hdl::Verilog, None)?;
    crate::verify::run_checks(
        &flow,
        &dut,
        &avc_flow::verify::Run {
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
    let mut printed = Ok(());
    let (off, rtl) = closed_loop::three_forms(&flow, &mut |label, on, att| {
        let att: Vec<String> = att
            .iter()
            .map(|a| format!("{} %", fixed(100.0 * a, 1)))
            .collect();
        if printed.is_ok() {
            printed = writeln!(
                std::io::stdout().lock(),
                "  {:<6} attenuation {}, max |u| {} V",
                label,
                att.join(", "),
                fixed(on.max_abs_u, 4)
            );
        }
    })?;
    printed.map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))?;
    outln!("  rtl traces equal the fixed-point model's at all {samples_sim} samples");
    let svg = avc_report::svg_plot::runs_svg(
        &format!("{}: RTL in closed loop", spec.name),
        &off,
        &rtl,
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
    crate::report::print_run_headline(&dir, g)?;
    Ok(())
}
