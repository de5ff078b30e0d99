//! Synthesis keeps the behaviour: Yosys' generic gate netlist of the generated Verilog through the checks `verify --netlist generic` runs (clock-level, then sample-level lock-step under Verilator).

use avc_design::spec::Multipliers;
use avc_design::{design, Spec};
use avc_plan::{plan, PlanKind};
use testbench::check::{self, Constants, VerifyConfig};
use testbench::protocol::Timing;

#[test]
fn yosys_gate_netlist_matches_the_references() {
    let mut spec = Spec::default_spec();
    spec.hardware.multipliers = Multipliers::Count(1);
    let d = design(&spec).expect("design");
    let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
    let g = hdl_gen::generate(&p, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    let work = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gate-level");
    let top = &g.summary.module;
    // Yosys is required: a missing tool fails here with the install hint.
    let t = std::time::Instant::now();
    let gates = avc_synth::sim_netlist(
        g.verilog(),
        top,
        avc_synth::NetlistTarget::Generic,
        &work.join("yosys"),
    )
    .unwrap_or_else(|e| panic!("Yosys synthesis: {e}"));
    let yosys_s = t.elapsed().as_secs_f64();
    let netlist = std::fs::read_to_string(&gates).unwrap();
    assert!(netlist.contains("module"), "a netlist");
    assert_ne!(netlist, g.verilog(), "the netlist is Yosys' own");
    let mut opts = testbench::BuildOptions::tool_netlist();
    opts.extra_flags.push("-Wno-UNOPTFLAT".into());
    let prepared = check::prepare(&netlist, &g, &p, &spec.io, &opts, &work.join("inspect"))
        .expect("Verilator builds the netlist");
    let mut c = avc_design::FloatController::new(&d);
    let run = avc_design::workpiece::run(&spec, 0.2, 10_000, Some(&mut c)).expect("closed loop");
    let timing = Timing::of_generated(&g, &p);
    let cfg = VerifyConfig {
        timing,
        seed: 5,
        clocks: check::default_clocks(&timing),
        samples: 30_000,
        closed_loop: run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect(),
        images: Vec::new(),
        reloads: None,
        vcd_dir: None,
        progress: None,
    };
    let report = check::verify_design(&prepared, &cfg).expect("checks run");
    assert!(
        matches!(report.constants, Constants::Skipped(_)),
        "a netlist keeps no ROM arrays under the generated names"
    );
    let (c, s) = (report.clock.as_ref(), report.sample.as_ref());
    eprintln!(
        "gate-level netlist: Yosys {yosys_s:.1} s, build {:.1} s, {} clocks, {} samples",
        prepared.build_seconds,
        c.map_or(0, |c| c.clocks),
        s.map_or(0, |s| s.samples)
    );
    if let Some(m) = report.failure_message() {
        panic!("{m}");
    }
    assert_eq!(s.map(|s| s.samples), Some(30_000));
}
