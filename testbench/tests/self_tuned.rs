//! The closed-loop self-tuned run of the example table design: the RTL equals the clock-level reference on every clock, and the on-chip selector reaches the member of the disturbance's frequency.

use avc_design::Spec;
use testbench::family_design::FamilyDesign;
use testbench::self_tuned::{self, Control, Engine, SelfTunedRun};

fn example() -> Spec {
    let path = format!(
        "{}/../examples/paper-self-tuning.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Spec::from_toml(&std::fs::read_to_string(path).expect("example")).expect("valid")
}

#[test]
fn the_self_tuned_rtl_follows_the_model_and_finds_18_hz() {
    let mut spec = example();
    spec.workpiece.frequency_schedule = vec![[0.0, 18.0], [2.0, 12.0]];
    let d = FamilyDesign::of_spec(spec).expect("the table design");
    let table = d.table.as_ref().expect("a table");
    let rtl = d.verilog().expect("builds");
    let timing = d.timing();
    let member_of = |hz: f64| {
        table
            .members
            .iter()
            .position(|m| (m.frequencies_hz[0] - hz).abs() < 1e-9)
            .expect("a member") as u32
    };
    let mut quiet = || 0.0;
    let both = self_tuned::run(
        &rtl,
        Engine::Both(&rtl),
        SelfTunedRun {
            spec: &d.spec,
            timing,
            amplitude: 0.05,
            samples: 4000,
            control: Control::SelfTuned,
            noise_mm: &mut quiet,
        },
    )
    .expect("RTL = model on every clock");
    assert_eq!(both[0].member_active, table.reset as u32);
    let at = |k: usize| both[k].member_active;
    assert_eq!(at(1999), member_of(18.0), "{:?}", &both[1999]);
    assert_eq!(at(3999), member_of(12.0), "{:?}", &both[3999]);
    let first = both
        .iter()
        .position(|s| s.member_active == member_of(18.0))
        .unwrap();
    assert!(first < 500, "18 Hz member after {first} samples");
    let est = both[1999].estimate_hz.expect("an estimate");
    assert!((est - 18.0).abs() < 0.3, "{est}");
    // The model alone gives the same record.
    let mut quiet = || 0.0;
    let model = self_tuned::run(
        &rtl,
        Engine::Model,
        SelfTunedRun {
            spec: &d.spec,
            timing,
            amplitude: 0.05,
            samples: 4000,
            control: Control::SelfTuned,
            noise_mm: &mut quiet,
        },
    )
    .expect("model runs");
    assert_eq!(model, both);
}
