//! The run-time coefficient bank under Verilator: whole family members loaded and committed at random times, every port compared on every clock (Verilog and VHDL).

use avc_design::spec::CoefficientBank;
use avc_design::Spec;
use avc_plan::FamilyPlan;
use fixed_model::bank;
use testbench::lockstep_clock;
use testbench::protocol::Timing;
use testbench::rtl::RtlDesign;

fn steps_spec() -> Spec {
    let path = format!(
        "{}/../examples/paper-frequency-steps.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Spec::from_toml(&std::fs::read_to_string(path).expect("example")).expect("valid")
}

fn family_of(spec: &Spec) -> FamilyPlan {
    avc_plan::family::plan_spec(spec).expect("family plan")
}

/// The generated design with its bank, the family's host images, and the reference timing.
fn bank_design(vhdl: bool) -> (RtlDesign, Vec<Vec<u32>>, Timing) {
    let spec = steps_spec();
    assert_eq!(spec.coefficient_bank(), CoefficientBank::WritePort);
    let fp = family_of(&spec);
    let hw = fp.hardware();
    let mut hws = spec.hardware.clone();
    hws.coefficient_bank = Some(spec.coefficient_bank());
    let g = hdl_gen::generate(hw, &hws, spec.sample_period_clocks()).expect("generates");
    let layout = bank::layout(hw);
    let images: Vec<Vec<u32>> = fp
        .members
        .iter()
        .map(|m| bank::image(&layout, &bank::raw_words(&m.plan)))
        .collect();
    // The generator's own address map and CRC agree with the model's (independent) ones.
    let gl = g.ir().bank.as_ref().expect("a bank");
    assert_eq!(gl.addresses as usize, images[0].len());
    assert_eq!(gl.reset_id, bank::coef_id(&layout, &bank::raw_words(hw)));
    let rtl = if vhdl {
        let work = std::env::temp_dir().join("avc-ghdl-bank");
        RtlDesign::from_generated_vhdl(&g, hw, &spec.io, &work).expect("VHDL builds")
    } else {
        RtlDesign::from_generated(&g, hw, &spec.io).expect("Verilog builds")
    };
    (rtl, images, Timing::of_generated(&g, hw))
}

fn clock_lockstep(vhdl: bool, clocks: u64) {
    let (rtl, images, timing) = bank_design(vhdl);
    let r = lockstep_clock::run_with_bank(&rtl, timing, 5, clocks, images).expect("runs");
    if let Some(m) = &r.mismatch {
        panic!("{m}");
    }
    let c = &r.coverage;
    println!("{c:?}");
    // about one applied set per 100,000 clocks (whole loads, spaced by a dwell time)
    assert!(c.sets_applied >= clocks / 150_000, "{c:?}");
    assert!(c.commits_while_busy >= 5, "{c:?}");
    assert!(c.coef_writes >= 1000, "{c:?}");
    assert!(c.resets >= 1 && c.ce_low_while_busy > 0, "{c:?}");
}

#[test]
fn the_verilog_bank_follows_the_reference_on_every_clock() {
    clock_lockstep(false, 3_000_000);
}

#[test]
fn the_vhdl_bank_follows_the_reference_on_every_clock() {
    clock_lockstep(true, 2_000_000);
}
