//! Three simulators, one reference: the paper design and the bank design under Verilator, GHDL (the VHDL, natively) and Icarus (4-state), from power-up without a reset, every output on every clock.

use avc_design::Spec;
use std::time::Instant;
use testbench::family_design::FamilyDesign;
use testbench::simulators::{run, SimReport, SimRun, Simulator};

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

/// A family design of an example (a bank or a table) with its members' host images.
fn family(name: &str) -> Case {
    let d = FamilyDesign::of_spec(example(name)).expect("the family design");
    let (plan, images) = (d.hardware().clone(), d.images());
    (d.generated, plan, d.spec.io, images)
}

fn bank_design() -> Case {
    family("paper-frequency-steps")
}

/// The table design of `examples/paper-self-tuning.toml` with its members' host images.
fn table_design() -> Case {
    family("paper-self-tuning")
}

fn work(name: &str, sim: Simulator) -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("sim-{name}-{}", sim.name()))
}

fn run_case(sim: Simulator, d: &Case, clocks: u64, hdl: Option<String>, name: &str) -> SimReport {
    let (g, plan, io, images) = d;
    let r = SimRun {
        generated: g,
        plan,
        io,
        seed: 11,
        clocks,
        images: images.clone(),
        hdl,
    };
    run(sim, &r, &work(name, sim)).unwrap_or_else(|e| panic!("{name} under {}: {e}", sim.name()))
}

fn all_three(name: &str, d: Case, clocks: u64) {
    for sim in [Simulator::Verilator, Simulator::Ghdl, Simulator::Icarus] {
        let t = Instant::now();
        let r = run_case(sim, &d, clocks, None, name);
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
        assert_eq!(r.clocks, clocks);
    }
}

#[test]
fn the_paper_design_agrees_on_three_simulators() {
    all_three("paper_10hz_k1", paper(), CLOCKS);
}

#[test]
fn the_bank_design_agrees_on_three_simulators() {
    all_three("paper_frequency_steps_k1", bank_design(), CLOCKS);
}

/// Every table input (member_select, member_load, auto_tune, the host port) driven and every
/// output compared, the frequency estimate and member_active included, on all three.
#[test]
fn the_table_design_agrees_on_three_simulators() {
    let d = table_design();
    let (g, _, _, _) = &d;
    let inputs: Vec<String> = g
        .ir()
        .interface
        .ports()
        .into_iter()
        .filter(|p| p.dir == hdl_gen::interface::Dir::Input)
        .map(|p| p.name)
        .collect();
    for p in [
        "member_select",
        "member_load",
        "auto_tune",
        "coef_we",
        "coef_commit",
    ] {
        assert!(inputs.iter().any(|n| n == p), "{p} in {inputs:?}");
    }
    // the scripted table opening (member loads at every busy offset, selects beyond the table,
    // auto_tune toggles, the estimator settling on a sinusoid) and a little more
    let timing = testbench::protocol::Timing::of_generated(g, &d.1);
    let clocks = testbench::lockstep_clock::table_opening_clocks(&timing) + 1_000;
    all_three("paper_self_tuning_k1", d, clocks);
}

/// A table fault (member_invalid cleared by a valid load, not sticky) fails under GHDL and
/// Icarus (the mutation suite has it under Verilator).
#[test]
fn each_runner_catches_a_table_fault() {
    let d = table_design();
    let (g, _, _, _) = &d;
    let v = g.verilog().replacen(
        "                if (member_select < 5'd25) begin\n                    tab_run <= 1'b1;",
        "                if (member_select < 5'd25) begin\n                    member_invalid <= 1'b0;\n                    tab_run <= 1'b1;",
        1,
    );
    let vhdl = g.vhdl().replacen(
        "          if vh_is1(vh_b2u(unsigned(member_select) < unsigned'(\"11001\"))) then\n",
        "          if vh_is1(vh_b2u(unsigned(member_select) < unsigned'(\"11001\"))) then\n            member_invalid_q <= unsigned'(\"0\");\n",
        1,
    );
    assert_ne!(v, g.verilog(), "the Verilog mutation site is gone");
    assert_ne!(vhdl, g.vhdl(), "the VHDL mutation site is gone");
    for (sim, text) in [(Simulator::Icarus, v), (Simulator::Ghdl, vhdl)] {
        let t = Instant::now();
        let r = run_case(sim, &d, 2_000, Some(text), "table_mutant");
        let m = r
            .mismatch
            .unwrap_or_else(|| panic!("{} missed member_invalid not sticky", sim.name()));
        assert!(m.contains("member_invalid"), "{}: {m}", sim.name());
        println!("{m} ({:.1} s)", t.elapsed().as_secs_f64());
    }
}

/// The runners catch what they are for: a wrong power-up value (caught before any edge, where
/// a reset on clock 0 would hide it), a register without an initial value (x in Icarus, a
/// metavalue in GHDL), and a timing fault that leaves the arithmetic intact.
#[test]
fn each_runner_catches_power_up_and_timing_faults() {
    let d = paper();
    let (g, _, _, _) = &d;
    let (v, vhdl) = (g.verilog().to_string(), g.vhdl().to_string());
    let once = |text: &str, from: &str, to: &str| {
        assert!(text.contains(from), "mutation site `{from}` is gone");
        text.replacen(from, to, 1)
    };
    // overrun powers up set
    let v_overrun = once(
        &v,
        "output reg  overrun = 1'b0",
        "output reg  overrun = 1'b1",
    );
    let vhdl_overrun = once(
        &vhdl,
        "signal overrun_q : unsigned(0 downto 0) := \"0\"",
        "signal overrun_q : unsigned(0 downto 0) := \"1\"",
    );
    // busy without an initial value
    let v_busy = once(&v, "output reg  busy = 1'b0", "output reg  busy");
    let vhdl_busy = once(
        &vhdl,
        "signal busy_q : unsigned(0 downto 0) := \"0\"",
        "signal busy_q : unsigned(0 downto 0)",
    );
    // dac_valid never cleared once set: the pulse becomes a level
    let v_valid = once(
        &v,
        "end else if (ce) begin\n            dac_valid <= 1'b0;",
        "end else if (ce) begin\n            dac_valid <= dac_valid;",
    );
    let vhdl_valid = once(
        &vhdl,
        "elsif vh_is1(vh_u1(ce)) then\n        dac_valid_q <= unsigned'(\"0\");",
        "elsif vh_is1(vh_u1(ce)) then\n        dac_valid_q <= dac_valid_q;",
    );
    for (sim, text, what) in [
        (Simulator::Verilator, v_overrun.clone(), "power-up"),
        (Simulator::Icarus, v_overrun, "power-up"),
        (Simulator::Ghdl, vhdl_overrun, "power-up"),
        (Simulator::Icarus, v_busy, " rtl x"),
        (Simulator::Ghdl, vhdl_busy, ""),
        (Simulator::Verilator, v_valid.clone(), "dac_valid"),
        (Simulator::Icarus, v_valid, "dac_valid"),
        (Simulator::Ghdl, vhdl_valid, "dac_valid"),
    ] {
        let r = run_case(sim, &d, 2_000, Some(text), "paper_mutant");
        let m = r
            .mismatch
            .unwrap_or_else(|| panic!("{} missed a {what} fault", sim.name()));
        assert!(m.contains(what), "{}: {m}", sim.name());
        println!("{m}");
    }
}
