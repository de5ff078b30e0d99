//! The generated RTL against the fixed-point model, bit for bit, under Verilator.

use avc_design::spec::{AllKeyword, Multipliers};
use avc_design::{design, Spec};
use avc_plan::{plan, PlanKind};
use fixed_model::FixedModel;
use testbench::lockstep::{self, Stimulus};
use testbench::rtl::RtlDesign;

/// Which printed HDL runs under Verilator.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Hdl {
    Verilog,
    /// The VHDL core through GHDL's Verilog netlist.
    Vhdl,
}

/// Generates once and builds the chosen HDL of the design.
fn build_design(spec: &Spec, p: &avc_plan::Plan, hdl: Hdl) -> (hdl_gen::Generated, RtlDesign) {
    let g = hdl_gen::generate(p, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    let rtl = match hdl {
        Hdl::Verilog => RtlDesign::from_generated(&g, p, &spec.io).expect("build"),
        Hdl::Vhdl => {
            let work = std::env::temp_dir().join(format!(
                "avc-ghdl-{}-{}",
                g.summary.module, g.summary.multipliers
            ));
            RtlDesign::from_generated_vhdl(&g, p, &spec.io, &work)
                .expect("GHDL analyses and synthesises the VHDL; Verilator builds it")
        }
    };
    (g, rtl)
}

fn example(name: &str) -> Spec {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spec::from_toml(&std::fs::read_to_string(path).expect("example spec")).expect("valid spec")
}

fn closed_loop_codes(spec: &Spec, d: &avc_design::Design) -> Vec<Vec<i64>> {
    let mut c = avc_design::FloatController::new(d);
    let run = avc_design::workpiece::run(spec, 0.2, 10_000, Some(&mut c)).expect("closed loop");
    run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect()
}

fn lockstep_spec(spec: &Spec, samples: u64) {
    lockstep_hdl(spec, samples, Hdl::Verilog)
}

fn lockstep_hdl(spec: &Spec, samples: u64, hdl: Hdl) {
    lockstep_kind(spec, samples, hdl, PlanKind::Analysed)
}

fn lockstep_kind(spec: &Spec, samples: u64, hdl: Hdl, kind: PlanKind) {
    let d = design(spec).expect("design");
    let p = plan(spec, &d, kind).expect("plan");
    let (g, rtl) = build_design(spec, &p, hdl);
    let mut model = FixedModel::new(&p, &spec.io);
    let stim = Stimulus {
        seed: 11,
        m: p.m,
        adc_min: p.adc_min,
        adc_max: p.adc_max,
        closed_loop: closed_loop_codes(spec, &d),
    };
    let vcd = std::env::temp_dir().join("avc-lockstep-vcd");
    let report = lockstep::run(&rtl, &mut model, &stim, samples, Some(&vcd)).expect("lock-step");
    eprintln!(
        "{} ({} multipliers): {} samples, {} mismatches, {:.0} samples/s, {} clocks/sample",
        spec.name,
        g.summary.multipliers,
        report.samples,
        report.mismatches,
        report.samples_per_second,
        report.clocks_per_sample
    );
    if let Some(m) = &report.first_mismatch {
        panic!("{m}");
    }
    assert_eq!(report.mismatches, 0);
    assert_eq!(report.samples, samples);
}

/// CI's lock-step length per design.
const SAMPLES: u64 = 1_000_000;

fn with_multipliers(mut spec: Spec, m: Multipliers) -> Spec {
    spec.hardware.multipliers = m;
    spec
}

#[test]
fn default_spec_one_multiplier() {
    lockstep_spec(
        &with_multipliers(example("paper-10hz"), Multipliers::Count(1)),
        SAMPLES,
    );
}

/// The report's hand-written baseline (one word for everything) is generated and synthesised
/// like the analysed plan, so it must be as correct.
#[test]
fn one_word_baseline_of_the_default_spec() {
    lockstep_kind(
        &with_multipliers(example("paper-10hz"), Multipliers::Count(1)),
        100_000,
        Hdl::Verilog,
        PlanKind::OneWord,
    );
}

#[test]
fn default_spec_all_multipliers() {
    lockstep_spec(
        &with_multipliers(example("paper-10hz"), Multipliers::All(AllKeyword::All)),
        SAMPLES,
    );
}

#[test]
fn random_three_state_plant_two_frequencies() {
    lockstep_spec(
        &with_multipliers(example("random-3state-2freq"), Multipliers::Count(2)),
        SAMPLES,
    );
}

#[test]
fn two_inputs_two_outputs() {
    lockstep_spec(
        &with_multipliers(example("two-channel"), Multipliers::Count(4)),
        SAMPLES,
    );
}

#[test]
fn outer_law_form() {
    let mut spec = example("paper-14hz");
    spec.law.form = avc_design::spec::LawForm::Outer;
    lockstep_spec(&spec, 200_000);
}

/// The RTL in closed loop with the workpiece: y and u traces equal the fixed-point model's exactly.
#[test]
fn closed_loop_traces_equal_the_model() {
    let spec = example("paper-10hz");
    let d = design(&spec).expect("design");
    let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
    let (_, rtl) = build_design(&spec, &p, Hdl::Verilog);
    let mut rtl_ctrl = testbench::rtl::RtlController::new(&rtl).expect("instance");
    let mut fixed_ctrl = fixed_model::FixedController::new(&p, &spec.io, "fixed");
    let t = std::time::Instant::now();
    let a = avc_design::workpiece::run(&spec, 0.2, 10_000, Some(&mut rtl_ctrl)).expect("rtl loop");
    let rtl_s = t.elapsed().as_secs_f64();
    let b =
        avc_design::workpiece::run(&spec, 0.2, 10_000, Some(&mut fixed_ctrl)).expect("model loop");
    eprintln!(
        "closed loop with the RTL: {:.0} samples/s = {:.0} x real time at 1 kHz",
        10_000.0 / rtl_s,
        10.0 / rtl_s
    );
    assert_eq!(a.u, b.u, "u traces");
    assert_eq!(a.y, b.y, "y traces");
    let off = avc_design::workpiece::run(&spec, 0.2, 10_000, None).unwrap();
    assert!(avc_design::workpiece::attenuation(&off, &a, 0, 2000) > 0.6);
}

/// Adds one LSB to the first observer coefficient fed to multiplier 0, in the microcode ROM's
/// coefficient column: every row of its first product's pieces, `name[k] = {..., 25'h...}; //
/// step s; mul0_coef = c_x (p piece j)`, whose last literal is the column.
fn corrupt_one_coefficient(verilog: &str) -> (String, String) {
    let key = verilog
        .lines()
        .find_map(|l| {
            // a ROM row's comment (`// step s; mul0_coef = ...`), not the register's declaration
            let at = l.find("; mul0_coef = ")? + 2;
            Some(l[at..at + l[at..].find(" piece")?].to_string())
        })
        .expect("a coefficient column in the microcode ROM");
    let mut out = Vec::new();
    let mut changed = Vec::new();
    for line in verilog.lines() {
        let row_end = line.find("};").filter(|_| line.contains(key.as_str()));
        let Some(end) = row_end else {
            out.push(line.to_string());
            continue;
        };
        let tick = line[..end].rfind("'h").unwrap();
        let width: u32 = line[..tick]
            .rsplit(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let value = u128::from_str_radix(&line[tick + 2..end], 16).unwrap();
        let bumped = (value + 1) & ((1u128 << width) - 1);
        let new_line = format!("{}{:x}{}", &line[..tick + 2], bumped, &line[end..]);
        changed.push(format!("{} -> {}", line.trim(), new_line.trim()));
        out.push(new_line);
    }
    assert!(!changed.is_empty(), "a coefficient literal to corrupt");
    (out.join("\n") + "\n", changed.join("; "))
}

#[test]
fn corrupted_coefficient_is_caught() {
    let spec = example("paper-10hz");
    let d = design(&spec).expect("design");
    let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
    let g = hdl_gen::generate(&p, &spec.hardware, spec.sample_period_clocks()).expect("generate");
    let (bad, what) = corrupt_one_coefficient(g.verilog());
    let rtl = testbench::rtl::RtlDesign::new(&bad, testbench::rtl::interface_of(&g), &p, &spec.io)
        .expect("build");
    let mut model = FixedModel::new(&p, &spec.io);
    let stim = Stimulus {
        seed: 5,
        m: p.m,
        adc_min: p.adc_min,
        adc_max: p.adc_max,
        closed_loop: Vec::new(),
    };
    let vcd = std::env::temp_dir().join(format!("avc-corrupt-{}", std::process::id()));
    let report = lockstep::run(&rtl, &mut model, &stim, 100_000, Some(&vcd)).expect("lock-step");
    let m = report
        .first_mismatch
        .expect("the corrupted coefficient must be caught");
    eprintln!("corrupted: {what}\n{m}");
    assert_eq!(report.mismatches, 1);
    let vcd_path = m.vcd.as_ref().expect("a VCD of the window");
    let text = std::fs::read_to_string(vcd_path).expect("VCD written");
    assert!(text.contains("$enddefinitions"), "a VCD header");
}

/// The VHDL core, bit for bit against the model: 10^6 samples with 1 and with all multipliers.
#[test]
fn vhdl_lockstep_default_design_one_and_all_multipliers() {
    for mult in [Multipliers::Count(1), Multipliers::All(AllKeyword::All)] {
        let mut spec = example("paper-10hz");
        spec.hardware.multipliers = mult;
        lockstep_hdl(&spec, 1_000_000, Hdl::Vhdl);
    }
}

/// The VHDL of a two-input, two-output design (vector flag ports) and the outer law form.
#[test]
fn vhdl_lockstep_two_channels_and_outer_form() {
    lockstep_hdl(
        &with_multipliers(example("two-channel"), Multipliers::Count(2)),
        100_000,
        Hdl::Vhdl,
    );
    let mut spec = example("paper-10hz");
    spec.law.form = avc_design::spec::LawForm::Outer;
    lockstep_hdl(&spec, 100_000, Hdl::Vhdl);
}

/// Every realization the plan can choose, on the default design, in both HDLs: the modal
/// observer (block-diagonal update, the map back to zhat and xihat) bit for bit.
#[test]
fn default_design_in_every_realization() {
    use avc_design::spec::Realization;
    for realization in [
        Realization::Design,
        Realization::Modal,
        Realization::ScaledModal,
    ] {
        let mut spec = example("paper-10hz");
        spec.hardware.realization = realization;
        let d = design(&spec).expect("design");
        let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
        assert_eq!(
            p.map.is_empty(),
            realization == Realization::Design,
            "{realization:?}: a map exactly outside the design's coordinates"
        );
        for hdl in [Hdl::Verilog, Hdl::Vhdl] {
            lockstep_hdl(&spec, 200_000, hdl);
        }
    }
}
