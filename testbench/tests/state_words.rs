//! Internal state words of the RTL (read through Verilator public signals, Verilog untouched) against the fixed-point model's, after every sample (issue 9).

use avc_design::spec::{AllKeyword, Multipliers};
use avc_design::Spec;
use avc_plan::{plan, Plan, PlanKind};
use fixed_model::FixedModel;
use testbench::lockstep::{self, LockstepOptions, LockstepReport, StateCheck, Stimulus};
use testbench::rtl::{interface_of, RtlDesign};
use testbench::state::{StateMap, StateWord};
use testbench::{BuildOptions, InternalAccess, TbError};

/// Samples per design.
const SAMPLES: u64 = 100_000;

fn example(name: &str) -> Spec {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spec::from_toml(&std::fs::read_to_string(path).expect("example spec")).expect("valid spec")
}

fn default_with(m: Multipliers) -> Spec {
    let mut spec = Spec::default_spec();
    spec.hardware.multipliers = m;
    spec
}

fn generate(spec: &Spec) -> (Plan, hdl_gen::Generated) {
    let d = avc_design::design(spec).expect("design");
    let p = plan(spec, &d, PlanKind::Analysed).expect("plan");
    let g = hdl_gen::generate(&p, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    (p, g)
}

fn stimulus(p: &Plan, seed: u64) -> Stimulus {
    Stimulus {
        seed,
        m: p.m,
        adc_min: p.adc_min,
        adc_max: p.adc_max,
        closed_loop: Vec::new(),
    }
}

fn run(rtl: &RtlDesign, p: &Plan, spec: &Spec, samples: u64, state: StateCheck) -> LockstepReport {
    let mut model = FixedModel::new(p, &spec.io);
    let opts = LockstepOptions {
        state,
        vcd_dir: None,
        progress: None,
        reloads: None,
    };
    lockstep::run_with(rtl, &mut model, &stimulus(p, 23), samples, &opts).expect("lock-step")
}

/// Every state register of the netlist is mapped, with the plan's widths.
fn check_map(g: &hdl_gen::Generated, p: &Plan) -> StateMap {
    let map = StateMap::of_generated(g, p).expect("every state register is in the table");
    let names: Vec<&str> = map
        .registers()
        .iter()
        .map(|r| r.signal.name.as_str())
        .collect();
    let st_regs = g
        .design
        .module()
        .regs()
        .filter(|(_, s)| s.name.starts_with("st_"))
        .count();
    assert_eq!(
        st_regs + p.m,
        map.len(),
        "st_* plus in_u_applied*: {names:?}"
    );
    for i in 0..p.n + p.r {
        let r = map
            .registers()
            .iter()
            .find(|r| r.word == StateWord::Xhat(i))
            .expect("xhat register");
        assert_eq!(r.signal.name, format!("st_xhat{i}"));
        assert_eq!(r.signal.width, p.xhat[i].format.word_length);
    }
    map
}

fn state_words_equal(spec: &Spec) {
    let (p, g) = generate(spec);
    let map = check_map(&g, &p);
    let rtl = RtlDesign::from_generated_with_state(&g, &p, &spec.io).expect("build");
    let report = run(&rtl, &p, spec, SAMPLES, StateCheck::Auto);
    eprintln!(
        "{} ({} multipliers): {} samples, {} state words compared each ({:?}), {:.0} samples/s",
        spec.name,
        g.summary.multipliers,
        report.samples,
        report.state_words,
        map.registers()
            .iter()
            .map(|r| r.signal.name.as_str())
            .collect::<Vec<_>>(),
        report.samples_per_second
    );
    if let Some(m) = &report.first_mismatch {
        panic!("{m}");
    }
    assert_eq!(report.state_words, map.len());
    assert_eq!(report.mismatches, 0);
    assert_eq!(report.samples, SAMPLES);
}

#[test]
fn default_design_one_multiplier_state_words_equal_every_sample() {
    state_words_equal(&default_with(Multipliers::Count(1)));
}

#[test]
fn default_design_all_multipliers_state_words_equal_every_sample() {
    state_words_equal(&default_with(Multipliers::All(AllKeyword::All)));
}

#[test]
fn two_channel_state_words_equal_every_sample() {
    state_words_equal(&example("two-channel"));
}

/// The shim's internal readers: by index and all at once agree, and equal the model's words
/// after a few samples (xhat negative too, so sign extension of 33..35-bit QData is exercised).
#[test]
fn internal_reads_by_index_and_all_at_once_agree() {
    let spec = default_with(Multipliers::Count(1));
    let (p, g) = generate(&spec);
    let map = StateMap::of_generated(&g, &p).expect("map");
    let rtl = RtlDesign::from_generated_with_state(&g, &p, &spec.io).expect("build");
    let mut ports = rtl.instantiate().expect("instance");
    ports.reset();
    let mut model = FixedModel::new(&p, &spec.io);
    let mut all = vec![0; map.len()];
    let mut words = vec![0i128; map.len()];
    let mut negative = false;
    for k in 0..64i64 {
        let adc = vec![if k % 2 == 0 { p.adc_max } else { p.adc_min }; p.m];
        ports.sample(&adc, true).expect("sample");
        model.step_codes(&adc, true).expect("model");
        ports.internals_into(&mut all).expect("internals");
        map.model_words_into(&model, &mut words);
        for (i, r) in map.registers().iter().enumerate() {
            let one = ports.sim().get_internal(i).expect("by index");
            assert_eq!(one, all[i], "{} by index vs all at once", r.signal.name);
            let by_name = ports.sim().internal_index(&r.signal.name).expect("name");
            assert_eq!(by_name, i);
            assert_eq!(
                i128::from(all[i]),
                words[i],
                "{} at sample {k}",
                r.signal.name
            );
            negative |= matches!(r.word, StateWord::Xhat(_)) && all[i] < 0;
        }
    }
    assert!(negative, "some xhat word went negative");
    assert!(matches!(
        ports.sim().internal_index("st_nonexistent"),
        Err(TbError::UnknownInternal { .. })
    ));
    // a default build has no internal readers
    let plain = RtlDesign::from_generated(&g, &p, &spec.io).expect("build");
    let sim = plain.instantiate().expect("instance");
    assert!(matches!(
        sim.sim().get_internal(0),
        Err(TbError::NoInternals { .. })
    ));
    let mut model = FixedModel::new(&p, &spec.io);
    let on = LockstepOptions {
        state: StateCheck::On,
        vcd_dir: None,
        progress: None,
        reloads: None,
    };
    assert!(matches!(
        lockstep::run_with(&plain, &mut model, &stimulus(&p, 1), 10, &on),
        Err(TbError::NoInternals { .. })
    ));
}

/// A state register the table does not know, or a model word no register holds, is an error.
#[test]
fn unmapped_or_missing_state_registers_are_errors() {
    let spec = default_with(Multipliers::Count(1));
    let (p, g) = generate(&spec);
    let regs: Vec<(String, u32)> = g
        .design
        .module()
        .regs()
        .map(|(_, s)| (s.name.clone(), s.width))
        .collect();
    let top = &g.ir().interface.module;
    let mut extra = regs.clone();
    extra.push(("st_mystery".into(), 3));
    let e = StateMap::from_registers(top, extra, &p).expect_err("unknown st_ register");
    assert!(e.to_string().contains("st_mystery"), "{e}");
    let without_phi2: Vec<_> = regs.iter().filter(|r| r.0 != "st_phi2").cloned().collect();
    let e = StateMap::from_registers(top, without_phi2, &p).expect_err("phi2 unheld");
    assert!(e.to_string().contains("Phi2"), "{e}");
    let narrowed: Vec<_> = regs
        .iter()
        .map(|(n, w)| (n.clone(), if n == "st_xhat1" { w - 1 } else { *w }))
        .collect();
    let e = StateMap::from_registers(top, narrowed, &p).expect_err("width");
    assert!(e.to_string().contains("st_xhat1"), "{e}");
}

/// Flips the LSB of coefficient `name` in the emitted Verilog: the sized hex constant (at
/// the multiplier operand's width, e.g. `35'h8f7790`) of the `mul<k>_a <=`/`mul<k>_b <=`
/// operand in the microcode arm commented `// step <s>: <product>`, found from the coefficient's
/// raw word.
fn flip_coefficient_lsb(g: &hdl_gen::Generated, name: &str, product: &str) -> (String, String) {
    let coef = g
        .ir()
        .coefficients
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("coefficient {name}"));
    // A microcode arm's comment: `// step <s>: <product>`, after the arm or, where the printer
    // wrapped a long arm, on the line above it.
    let comment = format!(": {product}");
    let names = |l: &str| l.trim_end().ends_with(&comment) && l.contains("// step");
    let mut hits = Vec::new();
    let mut lines: Vec<String> = g.verilog().lines().map(str::to_string).collect();
    for (k, line) in lines.iter().enumerate() {
        let above = k > 0 && lines[k - 1].trim_start().starts_with("//") && names(&lines[k - 1]);
        if !names(line) && !above {
            continue;
        }
        for operand in ["_a <= ", "_b <= "] {
            let Some(at) = line.find(operand) else {
                continue;
            };
            let start = at + operand.len();
            let Some(tick) = line[start..].find("'h").map(|t| start + t) else {
                continue;
            };
            let Ok(width) = line[start..tick].parse::<u32>() else {
                continue;
            };
            let end = tick + 2 + line[tick + 2..].find(';').expect("`;`");
            let value = u128::from_str_radix(&line[tick + 2..end], 16).expect("hex");
            let mask = (1u128 << width) - 1;
            if value == (coef.raw as i128 as u128) & mask {
                hits.push((k, tick + 2, end, value ^ 1));
            }
        }
    }
    assert_eq!(hits.len(), 1, "one operand constant {name} = {}", coef.raw);
    let (k, from, to, flipped) = hits[0];
    let old = lines[k].clone();
    lines[k] = format!("{}{flipped:x}{}", &old[..from], &old[to..]);
    let what = format!(
        "{name} = {}: `{}` -> `{}`",
        coef.raw,
        old.trim(),
        lines[k].trim()
    );
    (lines.join("\n") + "\n", what)
}

/// Where a coefficient-LSB mutant of the default design (1 multiplier) is first caught, over
/// [`SAMPLES`] samples: with the state words, and with the outputs only over the same number
/// of samples and over all of them.
struct Caught {
    what: String,
    with_state: Option<lockstep::Mismatch>,
    outputs_same: Option<u64>,
    outputs_all: Option<lockstep::Mismatch>,
}

fn mutant(name: &str, product: &str) -> Caught {
    // The mutation finds each coefficient in the case arm of its own product, as the pipelined
    // ("space") multiplier prints it; in pieces the products of a sum share one arm.
    let mut spec = default_with(Multipliers::Count(1));
    spec.hardware.multiplier_split = avc_design::spec::MultiplierSplit::Space;
    let (p, g) = generate(&spec);
    let map = StateMap::of_generated(&g, &p).expect("map");
    let (bad, what) = flip_coefficient_lsb(&g, name, product);
    let opts = BuildOptions::default();
    let rtl = RtlDesign::with_state(&bad, interface_of(&g), &p, &spec.io, &opts, map)
        .expect("build the mutant");
    let with_state = run(&rtl, &p, &spec, SAMPLES, StateCheck::On).first_mismatch;
    let same = with_state.as_ref().map_or(SAMPLES, |m| m.sample + 1);
    let outputs_same = run(&rtl, &p, &spec, same, StateCheck::Off)
        .first_mismatch
        .map(|m| m.sample);
    let outputs_all = run(&rtl, &p, &spec, SAMPLES, StateCheck::Off).first_mismatch;
    let at = |m: &Option<lockstep::Mismatch>| match m {
        Some(m) => format!("caught at sample {} in `{}`", m.sample, m.field),
        None => format!("not caught in {SAMPLES} samples"),
    };
    eprintln!(
        "mutant {what}\n  with state words: {}\n  outputs only, same {same} samples: {}\n  \
         outputs only, {SAMPLES} samples: {}",
        at(&with_state),
        outputs_same.map_or("not caught".into(), |k| format!("caught at sample {k}")),
        at(&outputs_all)
    );
    if let Some(m) = &with_state {
        eprintln!("{m}");
    }
    Caught {
        what,
        with_state,
        outputs_same,
        outputs_all,
    }
}

/// Issue 9's motivating fault, one LSB of x_i[0][0]: it can only reach the state through xw0
/// -> quad -> the pending SI flag (`st_in_si`), and over this stimulus it never does, so no
/// check catches it: the fixed-point model with the same flipped coefficient has every state
/// word equal to the true model's after every one of the samples (the mutant is equivalent
/// here, not missed). The state words are compared all the same, and agree.
#[test]
fn flipped_x_i_lsb_never_reaches_a_state_word() {
    let c = mutant("x_i_0_0", "xw0_x0_prod");
    assert!(c.what.contains("x_i_0_0"));
    assert!(c.with_state.is_none(), "{:?}", c.with_state);
    assert!(c.outputs_all.is_none());
    let mut spec = default_with(Multipliers::Count(1));
    spec.hardware.multiplier_split = avc_design::spec::MultiplierSplit::Space;
    let (p, _) = generate(&spec);
    let mut flipped = p.clone();
    flipped.x_i[0][0].raw ^= 1;
    let (mut a, mut b) = (
        FixedModel::new(&p, &spec.io),
        FixedModel::new(&flipped, &spec.io),
    );
    let stim = stimulus(&p, 23);
    for k in 0..SAMPLES {
        let st = stim.step(k);
        if st.action == lockstep::Action::ResetThenStrobe {
            a.reset();
            b.reset();
        }
        a.step_codes(&st.adc, st.enable).expect("model");
        b.step_codes(&st.adc, st.enable).expect("flipped model");
        assert_eq!(a.pending_in_si(), b.pending_in_si(), "in_si at sample {k}");
        assert_eq!(a.xhat_raw(), b.xhat_raw(), "xhat at sample {k}");
        assert_eq!(a.phi2_raw(), b.phi2_raw(), "phi2 at sample {k}");
    }
    eprintln!("the flipped model's state words equal the true model's for all {SAMPLES} samples");
}

/// A latent state bug the outputs hide for hundreds of samples: one LSB of the observer
/// coefficient ao[3][2]. The state words show it in `st_xhat3` within the first hundred or so
/// samples; the outputs agree over the same samples and differ only hundreds of samples later.
#[test]
fn flipped_observer_lsb_is_caught_by_the_state_words_first() {
    let c = mutant("ao_3_2", "xhat3_ao2_prod");
    let m = c.with_state.expect("the state words catch it");
    assert!(m.sample < 200, "early: sample {}", m.sample);
    assert_eq!(m.field, "st_xhat3");
    let d = m.state.as_ref().expect("a state difference");
    assert_eq!(d.register, m.field);
    assert_ne!(d.model, i128::from(d.rtl));
    assert_eq!(
        c.outputs_same, None,
        "outputs agree up to sample {}",
        m.sample
    );
    let later = c.outputs_all.expect("the outputs show it eventually");
    eprintln!(
        "state words at sample {}, outputs at sample {}",
        m.sample, later.sample
    );
    // Measured: 96 and 440 on today's plan.
    assert!(later.sample >= m.sample + 200, "{}", later.sample);
}

/// Samples/s of the output-only fast path (default build) and of the builds that can read
/// the state registers (a `.vlt` marking them `public_flat_rd`, and `--public-flat-rw`),
/// each with the state comparison off and on (same design, same stimulus, best of 3).
#[test]
fn state_comparison_cost() {
    let spec = default_with(Multipliers::Count(1));
    let (p, g) = generate(&spec);
    let plain = RtlDesign::from_generated(&g, &p, &spec.io).expect("build");
    let with = |access: InternalAccess| {
        let opts = BuildOptions {
            internal_access: access,
            ..Default::default()
        };
        let map = StateMap::of_generated(&g, &p).expect("map");
        RtlDesign::with_state(g.verilog(), interface_of(&g), &p, &spec.io, &opts, map)
            .expect("build")
    };
    let best = |rtl: &RtlDesign, check: StateCheck| {
        (0..3)
            .map(|_| {
                let r = run(rtl, &p, &spec, SAMPLES, check);
                assert_eq!(r.mismatches, 0);
                r.samples_per_second
            })
            .fold(0.0f64, f64::max)
    };
    let fast = best(&plain, StateCheck::Auto);
    eprintln!("samples/s over {SAMPLES} samples, best of 3: default build, outputs only {fast:.0}");
    for access in [InternalAccess::ConfigFile, InternalAccess::PublicFlatRw] {
        let rtl = with(access);
        let off = best(&rtl, StateCheck::Off);
        let on = best(&rtl, StateCheck::Auto);
        eprintln!(
            "  {access:?} build: outputs only {off:.0}, with {} state words {on:.0} \
             ({:.0}% of the fast path)",
            rtl.state_map().map_or(0, |s| s.len()),
            100.0 * on / fast
        );
    }
}
