//! Measuring the report: the chain run once, the tools on its Verilog, the closed loop, the baseline and the experiments, each a step.

use crate::data::{
    Accuracy, Curves, Generator, ObserverSummary, PlotRef, Realization, Report, ReportData,
    Resources, SignalRow, SimulatorAgreement, Timing,
};
use crate::document::MAIN_PLOTS;
use crate::error::Result;
use crate::tools::{Ecp5Figures, StaFigures, Tools, LX50, PNR_SEEDS, QUICK_PNR_SEEDS};
use avc_design::spec::LawForm;
use avc_design::workpiece;
use avc_experiments::workpiece_rows::{self as sim, Trace};
use avc_flow::{Flow, FlowError, Hdl};
use avc_synth::XilinxFamily;
use avc_synth::XilinxStats;
use sha2::{Digest, Sha256};

/// What the report measures (the command's flags).
pub struct ReportOptions {
    pub spec: Option<std::path::PathBuf>,
    pub out: std::path::PathBuf,
    pub multipliers: Option<String>,
    /// xc5v synthesis and one ECP5 place and route, shortened experiments (no xc7, no sta, no RTL run).
    pub quick: bool,
    /// Skip the ECP5 place and route (the timing section then has no Fmax).
    pub no_pnr: bool,
    /// No progress bars.
    pub quiet: bool,
    /// Print only the report's JSON.
    pub json: bool,
}

/// Where the measurement is: a step begun (counted), or a note inside the current one.
pub trait Progress {
    fn step(&self, what: &str);
    fn note(&self, what: &str);
}

/// The steps [`measure`] counts with [`Progress::step`] (for a progress bar's length).
pub fn steps(o: &ReportOptions) -> u64 {
    let full = !o.quick;
    8 + u64::from(!o.no_pnr) + 2 * u64::from(full) + u64::from(full && !o.no_pnr)
}

/// One measurement and which tool results came from the cache.
pub struct Measured {
    pub data: ReportData,
    pub from_cache: Vec<&'static str>,
}

/// Measures `spec` (loaded from `o.spec`, with `o.multipliers` applied).
pub fn measure(o: &ReportOptions, spec: avc_design::Spec, p: &dyn Progress) -> Result<Measured> {
    let full = !o.quick;
    p.note("design, plan, generate");
    let flow = Flow::new(spec)?;
    let g = &flow.generated;
    let verilog = g.verilog().to_string();
    let mut tl = Tools::new(&verilog, &g.summary.module)?;
    let tools = tool_figures(o, &flow, &mut tl, p)?;
    let closed = closed_loop(&flow, full, p)?;
    p.step("the one-word baseline: plan, generate, Yosys xc5v (pieces and wide multiplier)");
    let baseline_pnr = full && !o.no_pnr;
    if baseline_pnr {
        p.step("the one-word baseline: nextpnr-ecp5 place and route");
    }
    let baseline = crate::baseline::measure(&flow, &tools.xc5v, tools.ecp5.as_ref(), baseline_pnr)?;
    p.step("the paper's experiments");
    let mut experiments = sim::experiments(o.quick, &mut |m| {
        p.note(&format!("the paper's experiments: {m}"))
    })?;
    let (robustness, spectra) = crate::robustness::measure(o.quick, full, &mut |m| {
        p.note(&format!("the paper's experiments: {m}"))
    })?;
    experiments.extend(crate::robustness::rows(&robustness)?);
    p.step("plots");
    let generator = generator(&flow);
    let timing = timing(&flow, &generator, &tools);
    let accuracy = accuracy(&flow, &closed)?;
    let resources = resources(&generator, tl.yosys.clone(), tools.figures);
    let plots = MAIN_PLOTS
        .iter()
        .map(|(f, t)| PlotRef {
            file: (*f).into(),
            title: (*t).into(),
        })
        .chain(
            crate::robustness::plot_list(&robustness)
                .into_iter()
                .map(|(file, title)| PlotRef { file, title }),
        )
        .collect();
    let spec = &flow.spec;
    let report = Report {
        spec: spec.name.clone(),
        module: g.summary.module.clone(),
        mode: if full { "full" } else { "quick" }.into(),
        verilog_sha256: sha256_hex(&verilog),
        command: command_line(o),
        generator,
        resources,
        timing,
        accuracy,
        experiments,
        robustness,
        baseline,
        observer: observer(&flow),
        realization: Realization {
            coordinates: flow.plan.coordinates,
            choice: flow.plan.realization.clone(),
        },
        plots,
    };
    let curves = Curves {
        sample_rate_hz: closed.rate,
        h_limit: spec.law.h_limit[0],
        f_limit: spec.law.f_limit[0],
        inner: spec.law.form == LawForm::Inner,
        spectra,
        off: closed.off,
        fixed: closed.fx,
    };
    p.step("writing");
    Ok(Measured {
        data: ReportData {
            samples: closed.n,
            report,
            curves,
        },
        from_cache: tools.cached,
    })
}

/// sha256 of `text` in hex (the report names the Verilog it measured by it).
pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The tools' figures of one Verilog text.
struct ToolFigures {
    xc5v: XilinxStats,
    ecp5: Option<Ecp5Figures>,
    sta: Option<StaFigures>,
    /// Everything the resources section takes (the Xilinx figures moved in).
    figures: ResourceFigures,
    cached: Vec<&'static str>,
}

/// The resource figures as measured, before the shares and disagreements are worked out.
struct ResourceFigures {
    nextpnr: Option<String>,
    xc5v: XilinxStats,
    xc7: Option<XilinxStats>,
    ecp5: Option<Ecp5Figures>,
}

/// Yosys xc5v (and xc7 and sta in the full report), nextpnr-ecp5 unless `--no-pnr`.
fn tool_figures(
    o: &ReportOptions,
    flow: &Flow,
    tl: &mut Tools,
    p: &dyn Progress,
) -> Result<ToolFigures> {
    let full = !o.quick;
    p.step("Yosys synth_xilinx -family xc5v");
    let (xc5v, hit) = tl.xilinx(XilinxFamily::Xc5v)?;
    let mut cached = vec![("xc5v", hit)];
    let xc7 = if full {
        p.step("Yosys synth_xilinx -family xc7");
        let (f, hit) = tl.xilinx(XilinxFamily::Xc7)?;
        cached.push(("xc7", hit));
        Some(f)
    } else {
        None
    };
    let sta = if full {
        p.step("Yosys sta (xc7)");
        let f = tl.sta()?;
        cached.push(("sta", f.cached));
        Some(f)
    } else {
        None
    };
    let ecp5 = if o.no_pnr {
        None
    } else {
        let seeds: &[u64] = if full { &PNR_SEEDS } else { &QUICK_PNR_SEEDS };
        p.step(&format!(
            "nextpnr-ecp5 place and route at the spec's {} MHz, {} seed(s) (about 2 minutes each on 2 cores)",
            avc_flow::numbers::num(flow.spec.hardware.clock_hz / 1e6),
            seeds.len()
        ));
        let f = tl.ecp5(flow.spec.hardware.clock_hz / 1e6, seeds)?;
        cached.push(("ecp5", f.cached));
        Some(f)
    };
    let nextpnr = if o.no_pnr { None } else { Some(tl.nextpnr()?) };
    Ok(ToolFigures {
        xc5v: xc5v.clone(),
        ecp5: ecp5.clone(),
        sta,
        figures: ResourceFigures {
            nextpnr,
            xc5v,
            xc7,
            ecp5,
        },
        cached: cached.into_iter().filter(|c| c.1).map(|c| c.0).collect(),
    })
}

/// The design's closed loop (10 s): controller off, float, fixed point, and the RTL under
/// Verilator in the full report.
struct ClosedLoop {
    rate: f64,
    n: usize,
    window: usize,
    seconds: f64,
    amplitude: f64,
    off: Trace,
    fl: Trace,
    fx: Trace,
    observed_lsb: f64,
    u_diff_lsb: f64,
    rtl_att: Option<f64>,
    rtl_eq: Option<bool>,
}

fn closed_loop(flow: &Flow, full: bool, p: &dyn Progress) -> Result<ClosedLoop> {
    p.step("closed loop of the design (float, fixed point)");
    let spec = &flow.spec;
    let rate = workpiece::sample_rate_hz(spec);
    let seconds = 10.0;
    let n = (seconds * rate).round() as usize;
    let window = (2.0 * rate).round() as usize;
    let amp = spec.workpiece.amplitude;
    let off = sim::trace(spec, amp, n, None)?;
    let mut fl_c = avc_design::FloatController::new(&flow.design);
    let fl = sim::trace(spec, amp, n, Some(&mut fl_c))?;
    let mut fx_c = fixed_model::FixedController::new(&flow.plan, &spec.io, "fixed");
    let fx = sim::trace(spec, amp, n, Some(&mut fx_c))?;
    let adc: Vec<Vec<i64>> = fx.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect();
    let mut model = fixed_model::FixedModel::new(&flow.plan, &spec.io);
    let observed =
        fixed_model::exact::largest_error(&mut model, &adc, true).map_err(FlowError::from)?;
    let lsb = spec.io.dac_lsb_v();
    let u_diff =
        fx.u.iter()
            .zip(&fl.u)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / lsb))
            .fold(0.0, f64::max);
    let (rtl_att, rtl_eq) = if full {
        p.step("RTL closed loop under Verilator");
        let scratch = std::env::temp_dir().join(format!("avc-hdl-report-{}", std::process::id()));
        let design = flow.rtl(Hdl::Verilog, None, &scratch)?;
        let mut rc = testbench::rtl::RtlController::new(&design).map_err(FlowError::from)?;
        let rt = sim::trace(spec, amp, n, Some(&mut rc))?;
        let _ = std::fs::remove_dir_all(&scratch);
        (
            Some(sim::attenuation_pct(&off, &rt, window)),
            Some(rt.u == fx.u && rt.y == fx.y),
        )
    } else {
        (None, None)
    };
    Ok(ClosedLoop {
        rate,
        n,
        window,
        seconds,
        amplitude: amp,
        off,
        fl,
        fx,
        observed_lsb: observed,
        u_diff_lsb: u_diff,
        rtl_att,
        rtl_eq,
    })
}

/// The generator's own figures (its summary and schedule).
fn generator(flow: &Flow) -> Generator {
    let g = &flow.generated;
    let s = &g.summary;
    Generator {
        multipliers: s.multipliers,
        products: s.products,
        clocks_per_sample: s.clocks_per_sample,
        min_strobe_period_clocks: g.ir().schedule.min_sample_period(),
        output_latency_clocks: s.output_latency_clocks,
        register_bits: s.register_bits,
        dsp_slices_estimate: s.dsp_slices_estimate,
        verilog_lines: s.verilog_lines,
    }
}

/// The resources section's figures: the tools', the LX50 shares, where they and the generator
/// disagree.
fn resources(generator: &Generator, yosys: String, t: ResourceFigures) -> Resources {
    let pct = |a: u64, b: u64| 100.0 * a as f64 / b as f64;
    let disagreements = disagreements(generator, &t.xc5v, t.xc7.as_ref(), t.ecp5.as_ref());
    Resources {
        yosys,
        nextpnr: t.nextpnr,
        xc5v_share_pct: [
            pct(t.xc5v.lut, LX50.0),
            pct(t.xc5v.ff, LX50.1),
            pct(t.xc5v.dsp, LX50.2),
        ],
        xc5v: t.xc5v,
        xc7: t.xc7,
        ecp5: t.ecp5,
        disagreements,
    }
}

/// The timing section's figures: the clock, Fmax and its margin, the schedule against the
/// sample period.
fn timing(flow: &Flow, generator: &Generator, tools: &ToolFigures) -> Timing {
    let s = &flow.generated.summary;
    let clock = flow.spec.hardware.clock_hz;
    let period = flow.spec.sample_period_clocks();
    let latency = s.output_latency_clocks;
    let fmax = tools.ecp5.as_ref().and_then(|e| e.fmax_mhz);
    let min_strobe = generator.min_strobe_period_clocks;
    Timing {
        clock_mhz: clock / 1e6,
        ecp5_fmax_mhz: fmax,
        ecp5_margin_pct: fmax.map(|f| 100.0 * (f / (clock / 1e6) - 1.0)),
        sta_xc7: tools.sta.clone(),
        clocks_per_sample: s.clocks_per_sample,
        min_strobe_period_clocks: min_strobe,
        latency_clocks: latency,
        latency_us: latency as f64 / clock * 1e6,
        sample_period_clocks: period,
        sample_period_us: period as f64 / clock * 1e6,
        headroom_clocks: period as i64 - min_strobe as i64,
        headroom_pct: 100.0 * (1.0 - min_strobe as f64 / period as f64),
    }
}

/// The accuracy section's figures: every signal's format, the proven and observed errors, the
/// closed loop's attenuation and the simulators' agreement.
fn accuracy(flow: &Flow, c: &ClosedLoop) -> Result<Accuracy> {
    Ok(Accuracy {
        y_format: flow.plan.y.to_string(),
        u_applied_format: flow.plan.u_applied.to_string(),
        signals: flow
            .plan
            .signals()
            .into_iter()
            .map(|(name, sp)| SignalRow {
                name,
                format: sp.format.to_string(),
                bound: sp.bound,
                error: sp.error,
            })
            .collect(),
        output_error_bound_lsb: flow.plan.output_error_bound,
        output_error_budget_lsb: flow.plan.output_error_budget,
        observed_error_lsb: c.observed_lsb,
        seconds: c.seconds,
        amplitude_v: c.amplitude,
        attenuation_float_pct: sim::attenuation_pct(&c.off, &c.fl, c.window),
        attenuation_fixed_pct: sim::attenuation_pct(&c.off, &c.fx, c.window),
        attenuation_rtl_pct: c.rtl_att,
        rtl_equals_fixed: c.rtl_eq,
        max_u_diff_vs_float_lsb: c.u_diff_lsb,
        simulators: simulator_agreement(flow)?,
    })
}

/// Which observer the design used and its radii.
fn observer(flow: &Flow) -> ObserverSummary {
    let d = &flow.design;
    let [a, b] = d.sampled_closed_loop_radii();
    ObserverSummary {
        kind: d.observer_kind().name().into(),
        spectral_radius: d.observer_radius(),
        sampled_loop_radius: a.max(b),
        riccati_residual: d.observer_riccati_residual(),
    }
}

/// Clocks each simulator replays in the report (as `verify --simulator`'s default).
const REPORT_SIMULATOR_CLOCKS: u64 = avc_flow::verify_sim::SIMULATOR_CLOCKS;

/// Verilator, GHDL and Icarus each run the clock-level reference's vectors on the generated
/// design; a difference is reported (and makes the report fail: the figures would be of a design
/// that departs from its model).
fn simulator_agreement(flow: &avc_flow::Flow) -> Result<Vec<SimulatorAgreement>> {
    use testbench::simulators::Simulator;
    let mut rows = Vec::new();
    for (sim, hdl) in [
        (Simulator::Verilator, "Verilog, 2-state"),
        (Simulator::Ghdl, "VHDL-93, natively"),
        (Simulator::Icarus, "Verilog, 4-state"),
    ] {
        let r = avc_flow::verify_sim::run_on(flow, sim, 1, REPORT_SIMULATOR_CLOCKS)?;
        if let Some(m) = &r.mismatch {
            return Err(avc_flow::FlowError::Mismatch(format!("{}: {m}", sim.name())).into());
        }
        rows.push(SimulatorAgreement {
            simulator: sim.name().to_string(),
            hdl: hdl.to_string(),
            clocks: r.clocks,
            agreed: r.mismatch.is_none(),
        });
    }
    Ok(rows)
}

/// The command line that makes this report.
fn command_line(o: &ReportOptions) -> String {
    let mut c = String::from("avc-hdl report");
    if let Some(s) = &o.spec {
        c.push_str(&format!(" {}", s.display()));
    }
    if let Some(m) = &o.multipliers {
        c.push_str(&format!(" --multipliers {m}"));
    }
    if o.quick {
        c.push_str(" --quick");
    }
    if o.no_pnr {
        c.push_str(" --no-pnr");
    }
    c
}

/// Where the tools and the generator's estimate disagree, in words.
fn disagreements(
    g: &Generator,
    x5: &XilinxStats,
    x7: Option<&XilinxStats>,
    e: Option<&Ecp5Figures>,
) -> Vec<String> {
    let mut v = vec![
        versus(
            x5.dsp,
            g.dsp_slices_estimate,
            format!(
                "DSP48E: Yosys maps {} slices, as the generator estimates",
                x5.dsp
            ),
            |d| {
                format!(
                "DSP48E: Yosys maps {} slices, the generator estimates {} ({d:+}): Yosys splits or merges multipliers by its own widths (25 x 18 on xc5v), and may build small or constant products from LUTs",
                x5.dsp, g.dsp_slices_estimate
            )
            },
        ),
        versus(
            x5.ff,
            g.register_bits,
            format!(
                "flip-flops: Yosys keeps {} FF, the generator's register bit count",
                x5.ff
            ),
            |d| {
                format!(
                "flip-flops: Yosys keeps {} FF, the generator counts {} register bits ({d:+}): Yosys removes constant and unused register bits, moves pipeline registers into DSP48E slices and a ROM's output register into its block RAM; the generator counts every declared bit",
                x5.ff, g.register_bits
            )
            },
        ),
    ];
    if let Some(x7) = x7 {
        if x7.dsp != x5.dsp {
            v.push(format!(
                "xc7 maps {} DSP48E1 against xc5v's {} DSP48E (the same 25 x 18 multiplier; Yosys' packing differs by family)",
                x7.dsp, x5.dsp
            ));
        }
    }
    if let Some(e) = e {
        v.push(format!(
            "ECP5 uses {} MULT18X18D (18 x 18 each, against the 25 x 18 DSP48E): the ECP5 multiplier count is no estimate of Virtex-5 DSP use",
            e.mult18
        ));
    }
    v
}

/// A tool's count against the generator's: `same` when they agree, else `differs` with the
/// difference (tool - generator).
fn versus(tool: u64, generator: u64, same: String, differs: impl FnOnce(i64) -> String) -> String {
    if tool == generator {
        same
    } else {
        differs(tool as i64 - generator as i64)
    }
}
