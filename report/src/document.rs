//! The report's text, section by section: one list of blocks that becomes Markdown and HTML.

use crate::data::{ObserverSummary, Realization, Report};
use crate::render::Block;
use crate::tools::Ecp5Figures;
use avc_experiments::workpiece_rows as sim;
use std::collections::BTreeMap;

/// The main plots of section 6: (file, title), in order.
pub const MAIN_PLOTS: [(&str, &str); 6] = [
    ("y.svg", "displacement with the controller off and on"),
    ("u.svg", "control voltage and the law's limits"),
    ("phi.svg", "phi1 and phi2"),
    ("flags.svg", "saturation and invariant-set flags"),
    ("spectrum.svg", "amplitude spectrum of y"),
    ("experiments.svg", "the paper's experiments, attenuation"),
];

/// The report's text: the same blocks become Markdown and HTML. `samples` is the length of the
/// closed loop the plots show; `svgs` holds each plot's SVG by file name (HTML inlines them;
/// Markdown links the files, so it needs none).
pub fn document(r: &Report, samples: usize, svgs: &BTreeMap<String, String>) -> Vec<Block> {
    let mut b = header(r);
    b.extend(resources(r));
    b.extend(timing(r));
    b.extend(accuracy(r));
    b.extend(experiments(r));
    let robustness_plots: Vec<(String, String, String)> = r
        .plots
        .iter()
        .filter(|p| !MAIN_PLOTS.iter().any(|m| m.0 == p.file))
        .map(|p| (p.file.clone(), p.title.clone(), svg_of(svgs, &p.file)))
        .collect();
    b.extend(crate::robustness::blocks(
        &r.robustness,
        r.mode == "quick",
        &robustness_plots,
    ));
    b.extend(crate::baseline::blocks(&r.baseline));
    b.extend(plots(r, samples, svgs));
    b
}

fn svg_of(svgs: &BTreeMap<String, String>, file: &str) -> String {
    svgs.get(file).cloned().unwrap_or_default()
}

/// The title and what made the report.
fn header(r: &Report) -> Vec<Block> {
    let mut b = Vec::new();
    let g = &r.generator;
    b.push(Block::Heading(1, format!("avc-hdl report: {}", r.spec)));
    b.push(Block::Para(format!(
        "Module `{}`, {} multiplier(s) for {} products, {} mode. Made by `{}`; Verilog sha256 `{}`.",
        r.module, g.multipliers, g.products, r.mode, r.command, r.verilog_sha256
    )));
    b
}

/// 1. Resources: the tools' figures beside the generator's estimate.
fn resources(r: &Report) -> Vec<Block> {
    let mut b = Vec::new();
    let res = &r.resources;
    let g = &r.generator;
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
    b
}

/// 2. Timing: the clock, Fmax, the schedule and the sample period.
fn timing(r: &Report) -> Vec<Block> {
    let mut b = Vec::new();
    let res = &r.resources;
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
    b
}

/// 3. Accuracy: the observer, the formats, the proven and observed errors, the simulators.
fn accuracy(r: &Report) -> Vec<Block> {
    let mut b = Vec::new();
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
    b
}

/// 4. The paper's experiments, re-run in simulation (the table).
fn experiments(r: &Report) -> Vec<Block> {
    let mut b = Vec::new();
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
    b
}

/// 6. Plots: the design of this report in closed loop.
fn plots(r: &Report, samples: usize, svgs: &BTreeMap<String, String>) -> Vec<Block> {
    let a = &r.accuracy;
    let mut b = vec![Block::Heading(2, "6. Plots".into())];
    b.push(Block::Para(format!(
        "The design of this report in closed loop with its workpiece: fixed-point model, {} s, disturbance {} V, {} samples (one every {} clocks).",
        a.seconds,
        a.amplitude_v,
        samples,
        r.timing.sample_period_clocks
    )));
    for (file, title) in MAIN_PLOTS {
        b.push(Block::Plot(file.into(), title.into(), svg_of(svgs, file)));
    }
    b
}

fn f(v: f64, d: usize) -> String {
    format!("{v:.d$}")
}

fn opt(v: Option<f64>, d: usize) -> String {
    v.map(|x| f(x, d)).unwrap_or_else(|| "n/a".into())
}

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

/// Which seeds an Fmax is over: "min of seeds 1, 2, 3; median 101.2 MHz" or "seed 1, one run".
pub fn seeds_text(e: &Ecp5Figures) -> String {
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
