//! The run-time coefficient bank under Verilator: whole family members loaded and committed at random times, every port compared on every clock (Verilog and VHDL).

use avc_design::spec::CoefficientBank;
use fixed_model::bank;
use testbench::family_design::FamilyDesign;
use testbench::lockstep_clock;
use testbench::protocol::Timing;
use testbench::rtl::RtlDesign;

/// The generated design with its bank, the family's host images, and the reference timing.
fn bank_design(vhdl: bool) -> (RtlDesign, Vec<Vec<u32>>, Timing) {
    let path = format!(
        "{}/../examples/paper-frequency-steps.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let d = FamilyDesign::of_file(path.as_ref()).expect("the bank design");
    assert_eq!(d.spec.coefficient_bank(), CoefficientBank::WritePort);
    let (hw, images) = (d.hardware(), d.images());
    // The generator's own address map and CRC agree with the model's (independent) ones.
    let gl = d.generated.ir().bank.as_ref().expect("a bank");
    assert_eq!(gl.addresses as usize, images[0].len());
    assert_eq!(
        gl.reset_id,
        bank::coef_id(&bank::layout(hw), &bank::raw_words(hw))
    );
    let rtl = if vhdl {
        d.vhdl(&std::env::temp_dir().join("avc-ghdl-bank"))
            .expect("VHDL builds")
    } else {
        d.verilog().expect("Verilog builds")
    };
    (rtl, images, d.timing())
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
