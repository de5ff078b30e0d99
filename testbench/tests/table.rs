//! The on-chip coefficient table under Verilator: host member loads at any clock (busy, mid-load, beyond the table), auto_tune segments with the hardware estimator and selector, every port compared on every clock with the clock-level reference (Verilog and VHDL).

use avc_design::spec::CoefficientBank;
use avc_design::Spec;
use fixed_model::bank;
use testbench::family_design::FamilyDesign;
use testbench::lockstep_clock;
use testbench::protocol::Timing;
use testbench::rtl::RtlDesign;

fn table_spec() -> Spec {
    let path = format!(
        "{}/../examples/paper-frequency-steps.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).expect("example");
    let text = text.replace("[hardware]\n", "[hardware]\ncoefficient_bank = \"table\"\n");
    Spec::from_toml(&text).expect("valid")
}

/// The generated table design, the family's host images, and the reference timing.
fn table_design(vhdl: bool) -> (RtlDesign, Vec<Vec<u32>>, Timing) {
    let d = FamilyDesign::of_spec(table_spec()).expect("the table design");
    assert_eq!(d.spec.coefficient_bank(), CoefficientBank::Table);
    let table = d.table.as_ref().expect("a table");
    assert_eq!(table.members.len(), 25);
    assert!(table.tuning.is_some());
    let layout = bank::layout(d.hardware());
    // The generator's table words are the model's own images of the members, in order.
    let gt = d.generated.ir().table.as_ref().expect("a table");
    for (k, m) in table.members.iter().enumerate() {
        let base = gt.members[k].base as usize;
        let own = bank::image(&layout, &m.raws);
        assert_eq!(
            &gt.words[base..base + own.len()],
            own.as_slice(),
            "member {k}"
        );
        assert_eq!(gt.members[k].coef_id, bank::coef_id(&layout, &m.raws));
    }
    // The timing the manifest tells the host is the reference's (which the lock-step holds).
    let manifest: serde_json::Value =
        serde_json::from_str(&d.generated.artifact("manifest").expect("a manifest").text)
            .expect("JSON");
    let tuning = &manifest["table"]["tuning"];
    assert_eq!(
        tuning["estimate_clocks_after_strobe"],
        u64::from(fixed_model::table::ESTIMATE_EDGES)
    );
    assert_eq!(
        tuning["selector_load_clocks_after_strobe"],
        u64::from(fixed_model::table::SELECT_EDGES) + 1
    );
    let rtl = if vhdl {
        d.vhdl(&std::env::temp_dir().join("avc-ghdl-table"))
            .expect("VHDL builds")
    } else {
        d.verilog().expect("Verilog builds")
    };
    (rtl, d.images(), d.timing())
}

fn clock_lockstep(vhdl: bool, clocks: u64) {
    let (rtl, images, timing) = table_design(vhdl);
    let r = lockstep_clock::run_with_bank(&rtl, timing, 7, clocks, images).expect("runs");
    if let Some(m) = &r.mismatch {
        panic!("{m}");
    }
    let c = &r.coverage;
    println!("{c:?}");
    assert!(c.member_loads >= 20, "{c:?}");
    assert!(c.member_loads_while_busy >= 5, "{c:?}");
    assert!(c.member_load_restarts >= 1, "{c:?}");
    assert!(c.invalid_selects >= 1, "{c:?}");
    assert!(c.auto_tune_clocks >= clocks / 10, "{c:?}");
    assert!(c.auto_loads >= 5 && c.member_changes >= 10, "{c:?}");
    assert!(c.sets_applied >= 10 && c.commits_while_busy >= 5, "{c:?}");
}

/// verify's default length reaches every table event class in its scripted opening: a valid
/// member_load at every busy offset and on the strobe clock, restarts, selects beyond the table,
/// ce low and a reset while a load runs, auto_tune toggles, loads the selector started, one of
/// them after the estimate settled.
#[test]
fn the_default_length_reaches_every_table_event() {
    let (rtl, images, timing) = table_design(false);
    let clocks = testbench::check::default_clocks(&timing);
    let t = std::time::Instant::now();
    let r = lockstep_clock::run_with_bank(&rtl, timing, 1, clocks, images).expect("runs");
    if let Some(m) = &r.mismatch {
        panic!("{m}");
    }
    let c = &r.coverage;
    println!(
        "{clocks} clocks in {:.1} s: {c:?}",
        t.elapsed().as_secs_f64()
    );
    let missing: Vec<usize> = (0..c.member_load_offsets.len())
        .filter(|&k| c.member_load_offsets[k] == 0)
        .collect();
    assert!(missing.is_empty(), "no member_load at offsets {missing:?}");
    assert!(
        c.member_load_restarts >= 10 && c.invalid_selects >= 2,
        "{c:?}"
    );
    assert!(
        c.ce_low_while_loading >= 10 && c.resets_while_loading >= 1,
        "{c:?}"
    );
    assert!(c.auto_loads >= 5 && c.settled_auto_loads >= 1, "{c:?}");
    assert!(c.auto_tune_clocks > 0 && c.member_changes >= 20, "{c:?}");
}

#[test]
fn the_verilog_table_follows_the_reference_on_every_clock() {
    clock_lockstep(false, 2_000_000);
}

#[test]
fn the_vhdl_table_follows_the_reference_on_every_clock() {
    clock_lockstep(true, 1_000_000);
}
