//! The generated RTL against the clock-level protocol reference: every output on every clock.

use avc_design::spec::{AllKeyword, Multipliers};
use avc_design::{design, Spec};
use avc_plan::{plan, PlanKind};
use testbench::lockstep_clock::{self, ClockReport};
use testbench::protocol::{ClockInputs, Edge, ProtocolRef, Timing};
use testbench::rtl::RtlDesign;

struct Built {
    g: hdl_gen::Generated,
    rtl: RtlDesign,
    timing: Timing,
}

fn build(spec: &Spec) -> Built {
    let d = design(spec).expect("design");
    let p = plan(spec, &d, PlanKind::Analysed).expect("plan");
    let g = hdl_gen::generate(&p, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    let rtl = RtlDesign::from_generated(&g, &p, &spec.io).expect("build");
    let timing = Timing::of_generated(&g, &p);
    Built { g, rtl, timing }
}

fn example(name: &str) -> Spec {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spec::from_toml(&std::fs::read_to_string(path).expect("example spec")).expect("valid spec")
}

fn with_multipliers(mut spec: Spec, m: Multipliers) -> Spec {
    spec.hardware.multipliers = m;
    spec
}

/// Runs the seeded clock-level lock-step and asserts no difference and full coverage.
fn check(b: &Built, seed: u64, clocks: u64) -> ClockReport {
    let r = lockstep_clock::run(&b.rtl, b.timing, seed, clocks).expect("clock lock-step");
    let c = &r.coverage;
    eprintln!(
        "{} ({} multipliers, busy {} clocks): {} clocks in {:.2} s ({:.2} Mclk/s); {} accepted \
         ({} at min spacing, {} disabled), {} ignored, {} back-to-back, {} ce-low clocks \
         ({} strobes, {} on idle strobes, {} while busy), {} resets ({} mid-computation), {} enable toggles while \
         busy, {} phi decays",
        b.g.summary.module,
        b.g.summary.multipliers,
        b.timing.clocks_per_sample,
        r.clocks,
        r.seconds,
        r.clocks as f64 / r.seconds / 1e6,
        c.accepted,
        c.at_min_spacing,
        c.disabled_strobes,
        c.ignored,
        c.back_to_back,
        c.ce_low_clocks,
        c.strobes_while_ce_low,
        c.ce_low_on_strobe,
        c.ce_low_while_busy,
        c.resets,
        c.resets_while_busy,
        c.enable_toggles_while_busy,
        c.phi_decays
    );
    if let Some(m) = &r.mismatch {
        panic!("{m}");
    }
    assert_eq!(r.clocks, clocks);
    assert_eq!(
        c.missing_offsets(),
        Vec::<usize>::new(),
        "busy offsets never strobed"
    );
    for (what, n) in [
        ("strobes at the minimum spacing", c.at_min_spacing),
        ("back-to-back strobes", c.back_to_back),
        ("strobes with ce low", c.strobes_while_ce_low),
        ("ce low while busy", c.ce_low_while_busy),
        ("ce low over an idle strobe", c.ce_low_on_strobe),
        ("resets mid-computation", c.resets_while_busy),
        (
            "enable toggles mid-computation",
            c.enable_toggles_while_busy,
        ),
        ("disabled strobes", c.disabled_strobes),
        ("phi decays", c.phi_decays),
    ] {
        assert!(n > 0, "the stimulus never produced {what}");
    }
    r
}

const CLOCKS: u64 = 2_000_000;

#[test]
fn default_spec_one_multiplier() {
    let spec = with_multipliers(Spec::default_spec(), Multipliers::Count(1));
    check(&build(&spec), 1, CLOCKS);
}

#[test]
fn default_spec_all_multipliers() {
    let spec = with_multipliers(Spec::default_spec(), Multipliers::All(AllKeyword::All));
    check(&build(&spec), 2, CLOCKS);
}

#[test]
fn two_channel() {
    // Busy 478 clocks with its one multiplier in pieces: more clocks, so enough samples pass
    // T0 for phi to decay.
    check(&build(&example("two-channel")), 3, 4 * CLOCKS);
}

fn clock(
    rtl: &mut testbench::rtl::RtlPorts,
    r: &mut ProtocolRef,
    inp: &ClockInputs,
) -> (Edge, testbench::protocol::ClockOutputs) {
    rtl.clock(inp).expect("drive");
    let e = r.clock(inp).expect("reference");
    let o = rtl.clock_outputs().expect("read");
    assert_eq!(&o, r.outputs(), "after {inp:?}");
    (e, o)
}

/// The documented timing checked by hand, without the stimulus: one strobe, busy for exactly
/// clocks_per_sample enabled clocks, dac_valid for one enabled clock (held through ce low), a
/// strobe on the busy-fall clock ignored, the next one accepted.
#[test]
fn documented_timing_by_hand() {
    let spec = with_multipliers(Spec::default_spec(), Multipliers::Count(1));
    let b = build(&spec);
    let cps = b.timing.clocks_per_sample;
    assert_eq!(cps, b.g.summary.schedule_length as u64 + 1);
    let mut rtl = b.rtl.instantiate().expect("instance");
    let mut r = ProtocolRef::from_model(b.rtl.model_for_replay(), b.timing);
    let inp = |rst, ce, sample| ClockInputs {
        rst,
        ce,
        sample,
        enable: true,
        adc: vec![1234],
        coef: Default::default(),
    };
    let (_, o) = clock(&mut rtl, &mut r, &inp(true, true, false));
    assert!(!o.busy && !o.dac_valid && !o.overrun);
    assert_eq!(o.dac, vec![b.timing.dac_offset_code]);
    assert_eq!(o.phi1, b.rtl.plan().phi_one());
    let (e, o) = clock(&mut rtl, &mut r, &inp(false, true, true));
    assert!(matches!(e, Edge::Accepted(_)) && o.busy && o.dac_valid);
    // ce low: dac_valid and busy hold
    for _ in 0..5 {
        let (e, o) = clock(&mut rtl, &mut r, &inp(false, false, false));
        assert!(e == Edge::Frozen && o.busy && o.dac_valid);
    }
    let mut busy_clocks = 1;
    loop {
        let (_, o) = clock(&mut rtl, &mut r, &inp(false, true, false));
        assert!(!o.dac_valid);
        if !o.busy {
            break;
        }
        busy_clocks += 1;
    }
    assert_eq!(
        busy_clocks, cps,
        "busy for clocks_per_sample enabled clocks"
    );
    // accepted again, then a strobe exactly on the busy-fall edge is ignored
    clock(&mut rtl, &mut r, &inp(false, true, true));
    for _ in 1..cps {
        clock(&mut rtl, &mut r, &inp(false, true, false));
    }
    let (e, o) = clock(&mut rtl, &mut r, &inp(false, true, true));
    assert!(e == Edge::StrobeIgnored && !o.busy && o.overrun);
    let (e, o) = clock(&mut rtl, &mut r, &inp(false, true, true));
    assert!(
        matches!(e, Edge::Accepted(_)) && o.busy && o.overrun,
        "sticky"
    );
}

/// rst with ce low: the docs say both "synchronous reset" and "ce low freezes all"; the RTL
/// resets (reset wins, as in a Xilinx FDRE), which is the reading `Timing` uses by default.
#[test]
fn reset_while_ce_low_resets() {
    let spec = with_multipliers(Spec::default_spec(), Multipliers::Count(1));
    let b = build(&spec);
    let mut rtl = b.rtl.instantiate().expect("instance");
    let literal = Timing {
        reset_overrides_ce: false,
        ..b.timing
    };
    let mut r = ProtocolRef::from_model(b.rtl.model_for_replay(), literal);
    let mut inp = ClockInputs {
        rst: true,
        ce: true,
        sample: false,
        enable: true,
        adc: vec![-500],
        coef: Default::default(),
    };
    clock(&mut rtl, &mut r, &inp);
    inp.rst = false;
    inp.sample = true;
    clock(&mut rtl, &mut r, &inp);
    inp.sample = false;
    inp.rst = true;
    inp.ce = false;
    rtl.clock(&inp).expect("drive");
    r.clock(&inp).expect("reference");
    let o = rtl.clock_outputs().expect("read");
    assert!(!o.busy && !o.dac_valid, "the RTL resets with ce low");
    assert!(r.outputs().busy, "the literal reading would have frozen");
}
