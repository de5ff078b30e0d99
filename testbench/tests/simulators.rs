//! Three simulators, one reference: the paper design and the bank design under Verilator, GHDL (the VHDL, natively) and Icarus (4-state), from power-up without a reset, every output on every clock.

use avc_design::Spec;
use fixed_model::bank;
use std::time::Instant;
use testbench::simulators::{run, SimReport, Simulator};

/// Enough clocks for several samples in every stimulus mode the first segments reach, a bank
/// load included; small enough that the three runs of both designs take seconds.
const CLOCKS: u64 = 20_000;

fn example(name: &str) -> Spec {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spec::from_toml(&std::fs::read_to_string(path).expect("example")).expect("valid")
}

/// A generated design, its plan, its io and the host images of its family's members (a bank).
type Case = (
    hdl_gen::Generated,
    avc_plan::Plan,
    avc_design::spec::IoSpec,
    Vec<Vec<u32>>,
);

fn paper() -> Case {
    let spec = example("paper-10hz");
    let design = avc_design::design(&spec).expect("designs");
    let plan = avc_plan::plan(&spec, &design, avc_plan::PlanKind::Analysed).expect("plans");
    let g =
        hdl_gen::generate(&plan, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    (g, plan, spec.io.clone(), Vec::new())
}

fn bank_design() -> Case {
    let spec = example("paper-frequency-steps");
    let fp = avc_plan::family::plan_spec(&spec).expect("family plan");
    let hw = fp.hardware().clone();
    let mut hws = spec.hardware.clone();
    hws.coefficient_bank = Some(spec.coefficient_bank());
    let g = hdl_gen::generate(&hw, &hws, spec.sample_period_clocks()).expect("generates");
    let layout = bank::layout(&hw);
    let images = fp
        .members
        .iter()
        .map(|m| bank::image(&layout, &bank::raw_words(&m.plan)))
        .collect();
    (g, hw, spec.io.clone(), images)
}

fn all_three(name: &str, d: Case) {
    let (g, plan, io, images) = d;
    for sim in [Simulator::Verilator, Simulator::Ghdl, Simulator::Icarus] {
        let work = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("sim-{name}-{}", sim.name()));
        let t = Instant::now();
        let r: SimReport = run(sim, &g, &plan, &io, 11, CLOCKS, images.clone(), &work)
            .unwrap_or_else(|e| panic!("{name} under {}: {e}", sim.name()));
        println!(
            "{name}: {} compared {} clocks from power-up without reset in {:.2} s ({:.2} s with the build)",
            sim.name(),
            r.clocks,
            r.seconds,
            t.elapsed().as_secs_f64()
        );
        if let Some(m) = &r.mismatch {
            panic!("{name}: {m}");
        }
        assert_eq!(r.clocks, CLOCKS);
    }
}

#[test]
fn the_paper_design_agrees_on_three_simulators() {
    all_three("paper_10hz_k1", paper());
}

#[test]
fn the_bank_design_agrees_on_three_simulators() {
    all_three("paper_frequency_steps_k1", bank_design());
}
