//! The report: runs the chain once, measures with the real tools, runs the experiments, and writes the report's files.

use crate::render::{self, Block};
use avc_experiments::workpiece_rows::{self as sim, Row, Trace};
use crate::tools::{
    Ecp5Figures, StaFigures, Tools, XilinxFigures, LX50, PNR_SEEDS, QUICK_PNR_SEEDS,
};
use avc_flow::{Flow, Hdl};
use crate::error::Result;
use avc_flow::Context;
use avc_design::spec::LawForm;
use avc_design::workpiece;
use avc_synth::XilinxFamily;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What the report measures and where it goes (the command's flags).
pub struct ReportOptions {
    pub spec: Option<PathBuf>,
    pub out: PathBuf,
    /// Override hardware.multipliers ("all" or a count).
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

#[derive(Debug, Serialize)]
pub struct Generator {
    pub multipliers: usize,
    pub products: usize,
    pub clocks_per_sample: u64,
    pub min_strobe_period_clocks: u64,
    pub output_latency_clocks: u32,
    pub register_bits: u64,
    pub dsp_slices_estimate: u64,
    pub verilog_lines: usize,
}

#[derive(Debug, Serialize)]
pub struct Resources {
    pub yosys: String,
    pub nextpnr: Option<String>,
    pub xc5v: XilinxFigures,
    /// Share of the LX50 in %: LUT, FF, DSP48E.
    pub xc5v_share_pct: [f64; 3],
    pub xc7: Option<XilinxFigures>,
    pub ecp5: Option<Ecp5Figures>,
    pub disagreements: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct Timing {
    pub clock_mhz: f64,
    pub ecp5_fmax_mhz: Option<f64>,
    pub ecp5_margin_pct: Option<f64>,
    pub sta_xc7: Option<StaFigures>,
    pub clocks_per_sample: u64,
    pub min_strobe_period_clocks: u64,
    pub latency_clocks: u32,
    pub latency_us: f64,
    pub sample_period_clocks: u64,
    pub sample_period_us: f64,
    pub headroom_clocks: i64,
    pub headroom_pct: f64,
}

#[derive(Debug, Serialize)]
pub struct SignalRow {
    pub name: String,
    pub format: String,
    pub bound: f64,
    pub error: f64,
}

#[derive(Debug, Serialize)]
pub struct Accuracy {
    pub y_format: String,
    pub u_applied_format: String,
    pub signals: Vec<SignalRow>,
    pub output_error_bound_lsb: f64,
    pub output_error_budget_lsb: f64,
    pub observed_error_lsb: f64,
    pub seconds: f64,
    pub amplitude_v: f64,
    pub attenuation_float_pct: f64,
    pub attenuation_fixed_pct: f64,
    pub attenuation_rtl_pct: Option<f64>,
    pub rtl_equals_fixed: Option<bool>,
    pub max_u_diff_vs_float_lsb: f64,
    /// The clock-level reference replayed on each simulator from power-up without a reset.
    pub simulators: Vec<SimulatorAgreement>,
}

/// One simulator's clock-level run against the reference (every output on every clock).
#[derive(Debug, Serialize)]
pub struct SimulatorAgreement {
    pub simulator: String,
    /// What it ran: the generated Verilog (2- or 4-state) or the generated VHDL.
    pub hdl: String,
    /// Clocks whose outputs all matched.
    pub clocks: u64,
    pub agreed: bool,
}

#[derive(Debug, Serialize)]
pub struct PlotRef {
    pub file: String,
    pub title: String,
}

/// Every figure of the report (report.json); no run times, so a re-run gives the same file.
#[derive(Debug, Serialize)]
pub struct Report {
    pub spec: String,
    pub module: String,
    pub mode: String,
    pub verilog_sha256: String,
    pub command: String,
    pub generator: Generator,
    pub resources: Resources,
    pub timing: Timing,
    pub accuracy: Accuracy,
    pub experiments: Vec<Row>,
    /// The frequency-deviation sweep, the designed LQR's weight study and the spectra of Fig. 10.
    pub robustness: crate::robustness::Robustness,
    pub baseline: crate::baseline::Baseline,
    /// Which observer the design used (`design.observer`) and its radii.
    pub observer: ObserverSummary,
    /// The observer's coordinates the plan chose and every candidate's cost.
    pub realization: Realization,
    pub plots: Vec<PlotRef>,
}

#[derive(Debug, Serialize)]
pub struct ObserverSummary {
    /// "continuous" or "discrete".
    pub kind: String,
    /// Spectral radius of Ao.
    pub spectral_radius: f64,
    /// The sampled closed loop's (plant, observer, linear law), the worse of phi1 = 1 and 0.
    pub sampled_loop_radius: f64,
    /// The observer Riccati equation's relative residual (None for a given L).
    pub riccati_residual: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct Realization {
    pub coordinates: avc_plan::Coordinates,
    /// None for a plan not chosen among candidates (a family's: the design's coordinates).
    pub choice: Option<avc_plan::RealizationChoice>,
}

fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

struct Progress {
    bar: ProgressBar,
}

impl Progress {
    fn new(steps: u64, hidden: bool) -> Progress {
        let bar = ProgressBar::with_draw_target(
            Some(steps),
            if hidden {
                ProgressDrawTarget::hidden()
            } else {
                ProgressDrawTarget::stderr()
            },
        );
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress { bar }
    }

    fn step(&self, msg: &str) {
        self.bar.inc(1);
        self.bar.set_message(msg.to_string());
    }
}

/// The headline of a report: one line each for resources, timing and accuracy.
pub fn headline(r: &Report) -> Vec<String> {
    let x = &r.resources.xc5v;
    let mut v = vec![format!(
        "xc5v (Yosys): {} LUT ({} LUT6), {} FF, {} DSP48E, {} carry, {} block RAM (the LX50 has 48 RAMB36) = {:.2} % / {:.2} % / {:.1} % of the LX50's LUT / FF / DSP48E; generator: {} register bits, about {} DSP slices",
        x.lut, x.lut6, x.ff, x.dsp, x.carry, x.bram, r.resources.xc5v_share_pct[0], r.resources.xc5v_share_pct[1],
        r.resources.xc5v_share_pct[2], r.generator.register_bits, r.generator.dsp_slices_estimate
    )];
    if let Some(e) = &r.resources.ecp5 {
        v.push(format!(
            "ECP5 {} (nextpnr): Fmax {} vs {} MHz ({}), {} LUT4, {} FF, {} MULT18X18D",
            e.device,
            e.fmax_mhz
                .map(|f| format!("{f:.1} MHz ({})", seeds_text(e)))
                .unwrap_or("n/a".into()),
            avc_flow::numbers::num(e.target_mhz),
            if e.timing_met { "met" } else { "NOT met" },
            e.lut4,
            e.ff,
            e.mult18
        ));
    }
    let t = &r.timing;
    v.push(format!(
        "timing: {} clocks per sample, strobes >= {} clocks apart, latency {} clock = {:.3} us, headroom {} of {} clocks",
        t.clocks_per_sample, t.min_strobe_period_clocks, t.latency_clocks, t.latency_us, t.headroom_clocks, t.sample_period_clocks
    ));
    let a = &r.accuracy;
    v.push(format!(
        "accuracy: |u_fixed - u_exact| observed {:.4} LSB <= proven {:.4} LSB; attenuation float {:.1} %, fixed {:.1} %{}",
        a.observed_error_lsb,
        a.output_error_bound_lsb,
        a.attenuation_float_pct,
        a.attenuation_fixed_pct,
        a.attenuation_rtl_pct.map(|x| format!(", RTL {x:.1} %")).unwrap_or_default()
    ));
    v
}

/// Which seeds an Fmax is over: "min of seeds 1, 2, 3; median 101.2 MHz" or "seed 1, one run".
fn seeds_text(e: &Ecp5Figures) -> String {
    let list = e
        .seeds
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    match (e.seeds.len(), e.fmax_median_mhz) {
        (n, Some(m)) if n > 1 => format!("min of seeds {list}; median {m:.1} MHz"),
        _ => format!("seed {list}, one run"),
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

/// What [`report`] wrote: the report, its folder, and which tool results came from the cache.
pub struct Written {
    pub report: Report,
    pub dir: PathBuf,
    pub from_cache: Vec<&'static str>,
}

/// Measures `spec` (loaded from `o.spec`, with `o.multipliers` applied) and writes
/// `o.out/<name>/report/`: report.md, report.html, report.json and the plots.
pub fn report(o: &ReportOptions, spec: avc_design::Spec) -> Result<Written> {
    let hidden = o.quiet || o.json || !std::io::stdout().is_terminal();
    let full = !o.quick;
    let steps = 8 + u64::from(!o.no_pnr) + 2 * u64::from(full) + u64::from(full && !o.no_pnr);
    let p = Progress::new(steps, hidden);
    p.bar.set_message("design, plan, generate");
    let flow = Flow::new(spec)?;
    let g = &flow.generated;
    let verilog = g.verilog().to_string();
    let module = g.summary.module.clone();
    let dir = o.out.join(&flow.spec.name).join("report");

    p.step("Yosys synth_xilinx -family xc5v");
    let mut tl = Tools::new(&verilog, &module)?;
    let xc5v = tl.xilinx(XilinxFamily::Xc5v)?;
    let mut cached = vec![("xc5v", xc5v.cached)];
    let xc7 = if full {
        p.step("Yosys synth_xilinx -family xc7");
        let f = tl.xilinx(XilinxFamily::Xc7)?;
        cached.push(("xc7", f.cached));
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
    let observed = fixed_model::exact::largest_error(&mut model, &adc, true)?;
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
        let mut rc = testbench::rtl::RtlController::new(&design)?;
        let rt = sim::trace(spec, amp, n, Some(&mut rc))?;
        let _ = std::fs::remove_dir_all(&scratch);
        (
            Some(sim::attenuation_pct(&off, &rt, window)),
            Some(rt.u == fx.u && rt.y == fx.y),
        )
    } else {
        (None, None)
    };

    p.step("the one-word baseline: plan, generate, Yosys xc5v (pieces and wide multiplier)");
    let baseline_pnr = full && !o.no_pnr;
    if baseline_pnr {
        p.step("the one-word baseline: nextpnr-ecp5 place and route");
    }
    let baseline = crate::baseline::measure(&flow, &xc5v, ecp5.as_ref(), baseline_pnr)?;

    p.step("the paper's experiments");
    let bar = p.bar.clone();
    let mut experiments = sim::experiments(o.quick, &mut |m| {
        bar.set_message(format!("the paper's experiments: {m}"))
    })?;
    let robustness = crate::robustness::measure(o.quick, full, &mut |m| {
        bar.set_message(format!("the paper's experiments: {m}"))
    })?;
    experiments.extend(crate::robustness::rows(&robustness)?);

    p.step("plots");
    let s = &g.summary;
    let sched = &g.ir().schedule;
    let clock = spec.hardware.clock_hz;
    let period = spec.sample_period_clocks();
    let latency = s.output_latency_clocks;
    let generator = Generator {
        multipliers: s.multipliers,
        products: s.products,
        clocks_per_sample: s.clocks_per_sample,
        min_strobe_period_clocks: sched.min_sample_period(),
        output_latency_clocks: latency,
        register_bits: s.register_bits,
        dsp_slices_estimate: s.dsp_slices_estimate,
        verilog_lines: s.verilog_lines,
    };
    let pct = |a: u64, b: u64| 100.0 * a as f64 / b as f64;
    let disagreements = disagreements(&generator, &xc5v, xc7.as_ref(), ecp5.as_ref());
    let resources = Resources {
        yosys: tl.yosys.clone(),
        nextpnr,
        xc5v_share_pct: [
            pct(xc5v.lut, LX50.0),
            pct(xc5v.ff, LX50.1),
            pct(xc5v.dsp, LX50.2),
        ],
        xc5v,
        xc7,
        ecp5,
        disagreements,
    };
    let fmax = resources.ecp5.as_ref().and_then(|e| e.fmax_mhz);
    let min_strobe = generator.min_strobe_period_clocks;
    let timing = Timing {
        clock_mhz: clock / 1e6,
        ecp5_fmax_mhz: fmax,
        ecp5_margin_pct: fmax.map(|f| 100.0 * (f / (clock / 1e6) - 1.0)),
        sta_xc7: sta,
        clocks_per_sample: s.clocks_per_sample,
        min_strobe_period_clocks: min_strobe,
        latency_clocks: latency,
        latency_us: latency as f64 / clock * 1e6,
        sample_period_clocks: period,
        sample_period_us: period as f64 / clock * 1e6,
        headroom_clocks: period as i64 - min_strobe as i64,
        headroom_pct: 100.0 * (1.0 - min_strobe as f64 / period as f64),
    };
    let accuracy = Accuracy {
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
        observed_error_lsb: observed,
        seconds,
        amplitude_v: amp,
        attenuation_float_pct: sim::attenuation_pct(&off, &fl, window),
        attenuation_fixed_pct: sim::attenuation_pct(&off, &fx, window),
        attenuation_rtl_pct: rtl_att,
        rtl_equals_fixed: rtl_eq,
        max_u_diff_vs_float_lsb: u_diff,
        simulators: simulator_agreement(&flow)?,
    };
    let dt = 1.0 / rate;
    let inner = spec.law.form == LawForm::Inner;
    let err = |e: String| avc_flow::err!("cannot draw a plot: {e}");
    let y_off: Vec<f64> = off.y.iter().map(|v| v[0]).collect();
    let y_on: Vec<f64> = fx.y.iter().map(|v| v[0]).collect();
    let n_fft = ((4.0 * rate) as usize).min(n);
    let sp_off = crate::plots::spectrum(&y_off, rate, n_fft, 60.0_f64.min(rate / 2.0), 0.25);
    let sp_on = crate::plots::spectrum(&y_on, rate, n_fft, 60.0_f64.min(rate / 2.0), 0.25);
    let bars: Vec<&Row> = experiments
        .iter()
        .filter(|r| r.metric == "attenuation %" && r.paper_value.is_some())
        .collect();
    let plots: Vec<(&str, &str, String)> = vec![
        (
            "y.svg",
            "displacement with the controller off and on",
            crate::plots::y_plot(&off, &fx, dt).map_err(err)?,
        ),
        (
            "u.svg",
            "control voltage and the law's limits",
            crate::plots::u_plot(&fx, dt, spec.law.h_limit[0], spec.law.f_limit[0], inner)
                .map_err(err)?,
        ),
        (
            "phi.svg",
            "phi1 and phi2",
            crate::plots::phi_plot(&fx, dt).map_err(err)?,
        ),
        (
            "flags.svg",
            "saturation and invariant-set flags",
            crate::plots::flags_plot(&fx, dt).map_err(err)?,
        ),
        (
            "spectrum.svg",
            "amplitude spectrum of y",
            crate::plots::spectrum_plot(&sp_off, &sp_on).map_err(err)?,
        ),
        (
            "experiments.svg",
            "the paper's experiments, attenuation",
            crate::plots::experiments_plot(&bars).map_err(err)?,
        ),
    ];
    let robustness_plots = crate::robustness::plots(&robustness).map_err(err)?;
    let report = Report {
        spec: spec.name.clone(),
        module: module.clone(),
        mode: if full { "full" } else { "quick" }.into(),
        verilog_sha256: sha256_hex(&verilog),
        command: command_line(&o, &flow),
        generator,
        resources,
        timing,
        accuracy,
        experiments,
        robustness,
        baseline,
        observer: {
            let d = &flow.design;
            let [a, b] = d.sampled_closed_loop_radii();
            ObserverSummary {
                kind: d.observer_kind().name().into(),
                spectral_radius: d.observer_radius(),
                sampled_loop_radius: a.max(b),
                riccati_residual: d.observer_riccati_residual(),
            }
        },
        realization: Realization {
            coordinates: flow.plan.coordinates,
            choice: flow.plan.realization.clone(),
        },
        plots: plots
            .iter()
            .map(|(f, t, _)| PlotRef {
                file: (*f).into(),
                title: (*t).into(),
            })
            .chain(robustness_plots.iter().map(|(f, t, _)| PlotRef {
                file: f.clone(),
                title: t.clone(),
            }))
            .collect(),
    };

    p.step("writing");
    let blocks = document(&report, &plots, &robustness_plots, &fx, period);
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("report.md".into(), render::markdown(&blocks).into_bytes()),
        (
            "report.html".into(),
            render::html(&format!("avc-hdl report: {}", report.spec), &blocks).into_bytes(),
        ),
        (
            "report.json".into(),
            (serde_json::to_string_pretty(&report)? + "\n").into_bytes(),
        ),
    ];
    for (f, _, svg) in &plots {
        files.push(((*f).into(), svg.clone().into_bytes()));
    }
    for (f, _, svg) in &robustness_plots {
        files.push((f.clone(), svg.clone().into_bytes()));
    }
    avc_safe_io::write_files_atomic(&dir, &files)
        .with_context(|| format!("cannot write the report to {}", dir.display()))?;
    p.bar.finish_and_clear();
    let from_cache = cached.iter().filter(|c| c.1).map(|c| c.0).collect();
    Ok(Written {
        report,
        dir,
        from_cache,
    })
}

fn command_line(o: &ReportOptions, flow: &Flow) -> String {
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
    let _ = flow;
    c
}

fn disagreements(
    g: &Generator,
    x5: &XilinxFigures,
    x7: Option<&XilinxFigures>,
    e: Option<&Ecp5Figures>,
) -> Vec<String> {
    let mut v = Vec::new();
    if x5.dsp == g.dsp_slices_estimate {
        v.push(format!(
            "DSP48E: Yosys maps {} slices, as the generator estimates",
            x5.dsp
        ));
    } else {
        v.push(format!(
            "DSP48E: Yosys maps {} slices, the generator estimates {} ({:+}): Yosys splits or merges multipliers by its own widths (25 x 18 on xc5v), and may build small or constant products from LUTs",
            x5.dsp,
            g.dsp_slices_estimate,
            x5.dsp as i64 - g.dsp_slices_estimate as i64
        ));
    }
    if x5.ff == g.register_bits {
        v.push(format!(
            "flip-flops: Yosys keeps {} FF, the generator's register bit count",
            x5.ff
        ));
    } else {
        v.push(format!(
            "flip-flops: Yosys keeps {} FF, the generator counts {} register bits ({:+}): Yosys removes constant and unused register bits, moves pipeline registers into DSP48E slices and a ROM's output register into its block RAM; the generator counts every declared bit",
            x5.ff,
            g.register_bits,
            x5.ff as i64 - g.register_bits as i64
        ));
    }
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

fn f(v: f64, d: usize) -> String {
    format!("{v:.d$}")
}

fn opt(v: Option<f64>, d: usize) -> String {
    v.map(|x| f(x, d)).unwrap_or_else(|| "n/a".into())
}

/// The report's text: the same blocks become Markdown and HTML.
fn document(
    r: &Report,
    plots: &[(&str, &str, String)],
    robustness_plots: &[(String, String, String)],
    fx: &Trace,
    period: u64,
) -> Vec<Block> {
    let mut b = Vec::new();
    let res = &r.resources;
    let g = &r.generator;
    b.push(Block::Heading(1, format!("avc-hdl report: {}", r.spec)));
    b.push(Block::Para(format!(
        "Module `{}`, {} multiplier(s) for {} products, {} mode. Made by `{}`; Verilog sha256 `{}`.",
        r.module, g.multipliers, g.products, r.mode, r.command, r.verilog_sha256
    )));
    b.push(Block::Heading(2, "1. Resources".into()));
    b.push(Block::Para(format!(
        "Measured when this report was made by running the tools on the generated Verilog: {}{}. No flow here uses `-abc9` (Yosys 0.23's abc9 flow drops DSP48E1 cascade links). There is no open place and route for the Virtex-5, so the ECP5 place and route (nextpnr, at the spec's {} MHz clock, {}) stands in as the open proxy for timing. Results are cached by sha256 of the exact Verilog and the tool versions.",
        res.yosys,
        res.nextpnr.as_ref().map(|v| format!("; {v}")).unwrap_or_default(),
        avc_flow::numbers::num(r.timing.clock_mhz),
        res.ecp5
            .as_ref()
            .map_or("not run".to_string(), seeds_text)
    )));
    let x5 = &res.xc5v;
    let mut rows = vec![vec![
        "Virtex-5 xc5v (Yosys synth_xilinx)".into(),
        format!("{} ({} LUT6)", x5.lut, x5.lut6),
        x5.ff.to_string(),
        format!("{} DSP48E", x5.dsp),
        x5.carry.to_string(),
        format!(
            "{:.2} % LUT, {:.2} % FF, {:.1} % DSP48E of the LX50 (28,800 / 28,800 / 48)",
            res.xc5v_share_pct[0], res.xc5v_share_pct[1], res.xc5v_share_pct[2]
        ),
    ]];
    if let Some(x7) = &res.xc7 {
        rows.push(vec![
            "7-series xc7 (Yosys synth_xilinx)".into(),
            format!("{} ({} LUT6)", x7.lut, x7.lut6),
            x7.ff.to_string(),
            format!("{} DSP48E1", x7.dsp),
            x7.carry.to_string(),
            String::new(),
        ]);
    }
    if let Some(e) = &res.ecp5 {
        let comb = e
            .utilisation
            .get("TRELLIS_COMB")
            .map(|(u, a)| format!("TRELLIS_COMB {u} / {a}"))
            .unwrap_or_default();
        rows.push(vec![
            format!("ECP5 {} (nextpnr, placed)", e.device),
            format!("{} LUT4", e.lut4),
            e.ff.to_string(),
            format!("{} MULT18X18D", e.mult18),
            format!("{} CCU2C", e.ccu2c),
            comb,
        ]);
    }
    rows.push(vec![
        "generator's estimate".into(),
        "-".into(),
        format!("{} register bits", g.register_bits),
        format!("about {} DSP slices (25 x 18)", g.dsp_slices_estimate),
        "-".into(),
        format!("{} lines of Verilog", g.verilog_lines),
    ]);
    b.push(Block::Table(
        vec![
            "target".into(),
            "LUT".into(),
            "FF".into(),
            "multipliers".into(),
            "carry".into(),
            "share / note".into(),
        ],
        rows,
    ));
    b.push(Block::Para(
        "Where the tools and the generator's estimate disagree:".into(),
    ));
    b.push(Block::List(res.disagreements.clone()));

    let t = &r.timing;
    b.push(Block::Heading(2, "2. Timing".into()));
    let mut rows = vec![
        vec!["clock".into(), format!("{} MHz", f(t.clock_mhz, 1))],
        vec![
            "ECP5 Fmax (nextpnr, placed and routed)".into(),
            match (t.ecp5_fmax_mhz, t.ecp5_margin_pct) {
                (Some(fm), Some(m)) => format!(
                    "{} MHz against {} MHz ({:+.0} %; {})",
                    f(fm, 1),
                    avc_flow::numbers::num(t.clock_mhz),
                    m,
                    res.ecp5.as_ref().map_or(String::new(), seeds_text)
                ),
                _ => "not run (--no-pnr)".into(),
            },
        ],
    ];
    if let Some(e) = &res.ecp5 {
        rows.push(vec![
            "ECP5 critical path".into(),
            format!(
                "{} ns ({} ns logic, {} ns routing): `{}` -> `{}`, {} steps",
                opt(e.critical_path_ns, 2),
                opt(e.critical_logic_ns, 2),
                opt(e.critical_routing_ns, 2),
                e.critical_source.clone().unwrap_or_default(),
                e.critical_sink.clone().unwrap_or_default(),
                e.critical_steps.len()
            ),
        ]);
    }
    rows.push(vec![
        "Yosys sta on xc7 (logic only, second opinion)".into(),
        match &t.sta_xc7 {
            Some(s) => format!(
                "{} ns longest logic path, {} MHz bound without routing; {} cells",
                f(s.arrival_ns, 2),
                f(s.logic_fmax_mhz, 0),
                s.path.len()
            ),
            None => "not run (--quick)".into(),
        },
    ]);
    rows.extend([
        vec![
            "clocks per sample (busy)".into(),
            t.clocks_per_sample.to_string(),
        ],
        vec![
            "minimum strobe spacing".into(),
            format!("{} clocks", t.min_strobe_period_clocks),
        ],
        vec![
            "strobe-to-DAC latency".into(),
            format!("{} clock = {} us", t.latency_clocks, f(t.latency_us, 3)),
        ],
        vec![
            "sample period".into(),
            format!(
                "{} clocks = {} us",
                t.sample_period_clocks,
                f(t.sample_period_us, 1)
            ),
        ],
        vec![
            "headroom".into(),
            format!(
                "{} clocks ({} % of the sample period is free)",
                t.headroom_clocks,
                f(t.headroom_pct, 1)
            ),
        ],
    ]);
    b.push(Block::Table(vec!["figure".into(), "value".into()], rows));

    let a = &r.accuracy;
    b.push(Block::Heading(2, "3. Accuracy".into()));
    b.push(Block::Para(observer_text(&r.observer)));
    b.extend(realization_blocks(&r.realization));
    b.push(Block::Para(format!(
        "Formats in LabVIEW notation <+/-WL,IWL>. y (ADC code) {}, u_applied (DAC code - offset) {}. Bound = proven |value|, error = proven |fixed - exact|.",
        a.y_format, a.u_applied_format
    )));
    b.push(Block::Table(
        vec![
            "signal".into(),
            "format".into(),
            "proven bound".into(),
            "proven error".into(),
        ],
        a.signals
            .iter()
            .map(|s| {
                vec![
                    s.name.clone(),
                    s.format.clone(),
                    format!("{:.4e}", s.bound),
                    format!("{:.3e}", s.error),
                ]
            })
            .collect(),
    ));
    b.push(Block::Table(
        vec!["figure".into(), "value".into()],
        vec![
            vec![
                "output error |u_fixed - u_exact|".into(),
                format!(
                    "observed {} DAC LSB over a {} s closed-loop run, proven bound {} LSB (budget {})",
                    f(a.observed_error_lsb, 4),
                    a.seconds,
                    f(a.output_error_bound_lsb, 4),
                    a.output_error_budget_lsb
                ),
            ],
            vec![
                "attenuation, float controller".into(),
                format!("{} %", f(a.attenuation_float_pct, 1)),
            ],
            vec![
                "attenuation, fixed-point model".into(),
                format!("{} %", f(a.attenuation_fixed_pct, 1)),
            ],
            vec![
                "attenuation, RTL under Verilator".into(),
                match (a.attenuation_rtl_pct, a.rtl_equals_fixed) {
                    (Some(x), Some(eq)) => format!(
                        "{} % ({})",
                        f(x, 1),
                        if eq { "traces equal the fixed-point model's at every sample" } else { "TRACES DIFFER from the fixed-point model's" }
                    ),
                    _ => "not run (--quick); the RTL equals the fixed-point model bit for bit (lock-step tests)".into(),
                },
            ],
            vec![
                "simulators agreeing with the clock-level reference (every output, every clock, from power-up without a reset)".into(),
                a.simulators
                    .iter()
                    .map(|r| format!("{} ({}): {} clocks{}", r.simulator, r.hdl, r.clocks, if r.agreed { "" } else { ", DIFFERS" }))
                    .collect::<Vec<_>>()
                    .join("; "),
            ],
            vec![
                "largest |u_fixed - u_float|".into(),
                format!("{} DAC LSB (the float controller sees unquantised y)", f(a.max_u_diff_vs_float_lsb, 1)),
            ],
        ],
    ));
    b.push(Block::Heading(
        2,
        "4. The paper's experiments, re-run in simulation".into(),
    ));
    b.push(Block::Para(format!(
        "Every row of BRIEF section 6 on the paper's plant (17) (examples/paper-*.toml), whatever the spec of this report; attenuation over the last 2 s of {} s runs (float controller and fixed-point model; the fixed-point columns use each spec's own analysed plan).",
        sim::Lengths::new(r.mode == "quick").attenuation_s
    )));
    b.push(Block::Table(
        vec![
            "experiment".into(),
            "case".into(),
            "metric".into(),
            "paper".into(),
            "ours, float".into(),
            "ours, fixed".into(),
            "why they differ".into(),
        ],
        r.experiments
            .iter()
            .map(|x| {
                vec![
                    x.experiment.clone(),
                    x.case.clone(),
                    x.metric.clone(),
                    x.paper.clone(),
                    opt(x.float, 1),
                    opt(x.fixed, 1),
                    x.note.clone(),
                ]
            })
            .collect(),
    ));
    b.extend(crate::robustness::blocks(
        &r.robustness,
        r.mode == "quick",
        robustness_plots,
    ));
    b.extend(crate::baseline::blocks(&r.baseline));
    b.push(Block::Heading(2, "6. Plots".into()));
    b.push(Block::Para(format!(
        "The design of this report in closed loop with its workpiece: fixed-point model, {} s, disturbance {} V, {} samples (one every {} clocks).",
        a.seconds,
        a.amplitude_v,
        fx.y.len(),
        period
    )));
    for (file, title, svg) in plots {
        b.push(Block::Plot((*file).into(), (*title).into(), svg.clone()));
    }
    b
}

/// Reads a report written earlier for the same Verilog, if any (for `run`'s closing lines).
/// The observer's realization: the candidates the plan costed, in a table, and its reason.
/// The design's observer in one sentence (`design.observer`).
fn observer_text(o: &ObserverSummary) -> String {
    let how = if o.kind == "discrete" {
        "the discrete Kalman observer, designed on the sampled plant (DARE, predictor form)"
    } else {
        "the paper's continuous Kalman observer, discretised by a zero-order hold"
    };
    format!(
        "Observer (`design.observer = \"{}\"`): {how}; spectral radius of Ao {:.6}, sampled closed loop {:.6}{}.",
        o.kind,
        o.spectral_radius,
        o.sampled_loop_radius,
        o.riccati_residual
            .map(|r| format!(", Riccati residual {r:.1e}"))
            .unwrap_or_default()
    )
}

fn realization_blocks(r: &Realization) -> Vec<Block> {
    let mut b = vec![Block::Para(format!(
        "Observer realization: {} coordinates. The plan keeps the observer state in coordinates of its choosing (the law always acts on the physical estimates zhat, xihat) and costs each candidate by its own proven plan: the 25 x 18 multiplier slices one sample's products take (each on its cheaper ports), then the bits of every stored word.",
        r.coordinates.name()
    ))];
    let Some(choice) = &r.choice else {
        b.push(Block::Para(
            "The only candidate: a run-time bank keeps the state across a commit, so the family is realized in the design's coordinates.".into(),
        ));
        return b;
    };
    let rows = choice
        .candidates
        .iter()
        .map(|c| match &c.outcome {
            avc_plan::Outcome::Planned(k) => vec![
                c.coordinates.name().into(),
                k.coefficient_bits.to_string(),
                k.products.to_string(),
                k.slices.to_string(),
                k.state_bits.to_string(),
                k.stored_bits.to_string(),
                f(k.output_error_bound, 4),
            ],
            avc_plan::Outcome::Refused(why) => {
                let mut row = vec![c.coordinates.name().into(), format!("refused: {why}")];
                row.extend(std::iter::repeat_n(String::new(), 5));
                row
            }
        })
        .collect();
    b.push(Block::Table(
        [
            "candidate",
            "coefficient bits",
            "products",
            "slices per sample",
            "state bits",
            "stored bits",
            "proven error (LSB)",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows,
    ));
    b.push(Block::Para(format!("Chosen: {}.", choice.reason)));
    b
}

pub fn existing_headline(dir: &Path, verilog: &str) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("report").join("report.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    if v["verilog_sha256"].as_str()? != sha256_hex(verilog) {
        return None;
    }
    let x = &v["resources"]["xc5v"];
    let mut out = vec![format!(
        "xc5v: {} LUT, {} FF, {} DSP48E",
        x["lut"], x["ff"], x["dsp"]
    )];
    if let Some(fm) = v["timing"]["ecp5_fmax_mhz"].as_f64() {
        let target = v["timing"]["clock_mhz"].as_f64().unwrap_or(f64::NAN);
        out.push(format!(
            "ECP5 Fmax {fm:.1} MHz ({} MHz target)",
            avc_flow::numbers::num(target)
        ));
    }
    Some(out)
}
