//! The state guard under Verilator: a host-written set that makes the observer grow clamps the state, and the RTL equals the reference on every clock, `state_clamped` and `state_clamps` included.

use avc_design::Spec;
use testbench::family_design::FamilyDesign;
use testbench::guard_run;
use testbench::rtl::RtlDesign;

fn steps_spec() -> Spec {
    let path = format!(
        "{}/../examples/paper-frequency-steps.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Spec::from_toml(&std::fs::read_to_string(path).expect("example")).expect("valid")
}

#[test]
fn a_growing_set_clamps_the_state_and_the_rtl_shows_it_on_every_clock() {
    let t = std::time::Instant::now();
    let spec = steps_spec();
    let d = FamilyDesign::of_spec(spec).expect("the bank design");
    let hw = d.hardware();
    assert!(hw.state_guard, "a bank design is guarded");
    let rtl =
        RtlDesign::from_generated_with_state(&d.generated, hw, &d.spec.io).expect("Verilog builds");
    let timing = d.timing();
    let r = guard_run::run(&rtl, &timing, 800, 100).expect("runs");
    println!("{r:?} in {:.1} s", t.elapsed().as_secs_f64());
    if let Some(m) = &r.mismatch {
        panic!("{m}");
    }
    assert!(r.clamps_growing > 50, "the clamp acted: {r:?}");
    // The calm set stops it; the flag stays set, the count stops.
    assert!(r.clamped_calm, "{r:?}");
    assert!(
        r.clamps_calm >= r.clamps_growing && r.clamps_calm < r.clamps_growing + 20,
        "{r:?}"
    );
    assert!(!r.clamped_after_reset && r.clamps_after_reset == 0, "{r:?}");
}
