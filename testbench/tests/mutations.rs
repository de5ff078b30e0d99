//! Mutation suite: single-point faults in the generated Verilog of the default design, the bank design and the table design, each run through `check::prepare` and `check::verify_design` (the code `avc-hdl verify --rtl` runs, at its default lengths) and each caught, or argued equivalent here.

use avc_design::Spec;
use avc_plan::{plan, PlanKind};
use fixed_model::bank;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use testbench::check::{self, Constants, Failure, VerifyConfig, VerifyReport};
use testbench::family_design::FamilyDesign;
use testbench::lockstep::Reloads;
use testbench::protocol::Timing;
use testbench::BuildOptions;

/// Samples of the sample-level check per mutant.
const SAMPLES: u64 = 50_000;
/// The clock-level check runs this many times the command's default length.
const CLOCK_RUNS: u64 = 1;

/// What a mutant must do.
#[derive(Clone, Copy)]
enum Expect {
    Caught,
    /// Changes no output on any clock, for this reason (it must then pass every check).
    Equivalent(&'static str),
}

struct Mutant {
    name: &'static str,
    class: &'static str,
    text: String,
    expect: Expect,
}

/// `from` replaced by `to`, where `from` occurs exactly once.
fn once(v: &str, from: &str, to: &str) -> String {
    assert_eq!(v.matches(from).count(), 1, "`{from}` once in the Verilog");
    v.replacen(from, to, 1)
}

/// `from` replaced by `to` at its first occurrence (it may recur later).
fn first(v: &str, from: &str, to: &str) -> String {
    assert!(v.contains(from), "`{from}` in the Verilog");
    v.replacen(from, to, 1)
}

/// In the process that writes `marker`, its guard `from` becomes `to`.
fn guard_of(v: &str, marker: &str, from: &str, to: &str) -> String {
    let at = v
        .find(marker)
        .unwrap_or_else(|| panic!("`{marker}` in the Verilog"));
    let g = v[..at]
        .rfind(from)
        .unwrap_or_else(|| panic!("`{from}` before `{marker}`"));
    format!("{}{to}{}", &v[..g], &v[g + from.len()..])
}

type Edit = (
    &'static str,
    &'static str,
    Expect,
    Box<dyn Fn(&str) -> String>,
);

fn m(name: &'static str, class: &'static str, f: impl Fn(&str) -> String + 'static) -> Edit {
    (name, class, Expect::Caught, Box::new(f))
}

/// A mutation that swaps one text for another where it occurs exactly once, to be caught:
/// (name, class, the text, its replacement). Most mutants are one; the tables below list them.
type Swap = (&'static str, &'static str, &'static str, &'static str);

fn swaps(rows: &'static [Swap]) -> impl Iterator<Item = Edit> {
    rows.iter()
        .map(|&(name, class, from, to)| m(name, class, move |v| once(v, from, to)))
}

#[rustfmt::skip] // a table: one mutant a line
const DEFAULT_SWAPS: &[Swap] = &[
    ("busy one clock longer (last step 101 -> 102)", "protocol", "if (step == 7'd101) begin", "if (step == 7'd102) begin"),
    ("busy not reset", "reset value", "        if (rst) begin\n            busy <= 1'b0;\n", "        if (rst) begin\n"),
    ("dac_valid not reset", "reset value", "            dac_valid <= 1'b0;\n            overrun <= 1'b0;\n", "            overrun <= 1'b0;\n"),
    ("overrun not reset", "reset value", "            overrun <= 1'b0;\n            dac_code", "            dac_code"),
    ("overrun cleared by an accepted strobe (not sticky)", "protocol", "                busy <= 1'b1;\n", "                busy <= 1'b1; overrun <= 1'b0;\n"),
    ("overrun never set", "protocol", "overrun <= 1'b1; // strobe", "overrun <= 1'b0; // strobe"),
    ("dac_valid never set", "protocol", "dac_valid <= 1'b1;", "dac_valid <= 1'b0;"),
    ("dac_valid never cleared", "protocol", "        end else if (ce) begin\n            dac_valid <= 1'b0;\n", "        end else if (ce) begin\n"),
    ("a strobe accepted in the last busy clock", "comparison", "if (sample && !busy) begin", "if (sample && (!busy || step == 7'd101)) begin"),
    ("a strobe accepted while busy", "comparison", "if (sample && !busy) begin", "if (sample) begin"),
    ("control not ce-gated", "ce gating", "        end else if (ce) begin\n            dac_valid <= 1'b0;\n", "        end else begin\n            dac_valid <= 1'b0;\n"),
    ("microcode prefetch: rst no longer loads it (ce || rst -> ce)", "ce gating", "if (ce || rst) begin", "if (ce) begin"),
    ("microcode prefetch not ce-gated", "ce gating", "if (ce || rst) begin", "if (1'b1) begin"),
    ("microcode word latch not ce-gated", "ce gating", "        if (ce) begin\n            uc_word0 <= uc_next0;", "        if (1'b1) begin\n            uc_word0 <= uc_next0;"),
    ("multiplier pipeline not ce-gated", "ce gating", "        if (ce) begin\n            mul0_stage1 <=", "        if (1'b1) begin\n            mul0_stage1 <="),
    ("coefficient ROM read not ce-gated", "ce gating", "        if (ce) begin\n            {uc_direct2, mul0_coef}", "        if (1'b1) begin\n            {uc_direct2, mul0_coef}"),
    ("enable mux inverted (DAC code)", "protocol", "dac_code <= enable ? st_dac0", "dac_code <= !enable ? st_dac0"),
    ("offset shown when disabled off by one", "limits", "dac_code <= enable ? st_dac0 : 16'ha3d;", "dac_code <= enable ? st_dac0 : 16'ha3c;"),
    ("dac_code reset value off by one", "reset value", "            dac_code <= 16'ha3d;", "            dac_code <= 16'ha3e;"),
    ("phi1 port reset value ONE - 1", "reset value", "            phi1 <= 27'h4000000;", "            phi1 <= 27'h3ffffff;"),
    ("st_phi1 reset value ONE - 1", "reset value", "            st_phi1 <= 27'h4000000;", "            st_phi1 <= 27'h3ffffff;"),
    ("in_si port reset value 0", "reset value", "            in_si <= 1'b1;", "            in_si <= 1'b0;"),
    ("st_in_si reset value 0", "reset value", "            st_in_si <= 1'b1;", "            st_in_si <= 1'b0;"),
    ("T0 counter reset value 1", "counter", "            st_counter <= 8'd0;\n            in_t0_reached", "            st_counter <= 8'd1;\n            in_t0_reached"),
    ("t0 reached one sample early", "counter", "in_t0_reached <= st_counter == 8'd200;", "in_t0_reached <= st_counter == 8'd199;"),
    ("counter saturates at 201", "counter", "end else if (st_counter != 8'd200) begin", "end else if (st_counter != 8'd201) begin"),
    ("counter not cleared while disabled", "counter", "if (!enable) begin\n                    st_counter <= 8'd0;", "if (!enable) begin\n                    st_counter <= st_counter;"),
    ("counter counts by two", "counter", "st_counter <= st_counter + 8'd1;", "st_counter <= st_counter + 8'd2;"),
    ("u_applied when disabled 1, not 0", "protocol", "? u_applied_next0[11:0] : 12'h0;", "? u_applied_next0[11:0] : 12'h1;"),
    ("u_applied offset constant off by one", "limits", "{st_dac0[15], st_dac0} - 17'ha3d;", "{st_dac0[15], st_dac0} - 17'ha3c;"),
    ("enable latched as 1", "protocol", "in_enable <= enable;", "in_enable <= 1'b1;"),
    ("ADC code latched with its LSB flipped", "protocol", "in_adc0 <= adc_code;", "in_adc0 <= adc_code ^ 16'h1;"),
    ("xhat1 in-place write one step late", "microcode timing", "if (step == 7'd43) begin", "if (step == 7'd44) begin"),
    ("phi1 in-place write one step early", "microcode timing", "if (step == 7'd47) begin", "if (step == 7'd46) begin"),
    ("phi2 in-place write one step late", "microcode timing", "if (step == 7'd77) begin", "if (step == 7'd78) begin"),
    ("in_si committed inverted", "protocol", "st_in_si <= dp_r1[0];", "st_in_si <= ~dp_r1[0];"),
    ("h clamp flag never committed", "limits", "st_h_saturated <= dp_r7;", "st_h_saturated <= 1'b0;"),
    ("f clamp flag never committed", "limits", "st_f_saturated <= dp_r10;", "st_f_saturated <= 1'b0;"),
    ("xhat0 committed plus one LSB", "rounding", "st_xhat0 <= dp_r4;", "st_xhat0 <= dp_r4 + 35'h1;"),
    ("phi2 > alpha inverted", "comparison", "st_phi2 > 27'h666666;", "st_phi2 < 27'h666666;"),
    ("phi decay condition and -> or", "comparison", "in_t0_reached & st_in_si;", "in_t0_reached | st_in_si;"),
    ("phi1 when disabled ONE - 1", "reset value", "phi1_new = in_enable ? dp_r5[26:0] : 27'h4000000;", "phi1_new = in_enable ? dp_r5[26:0] : 27'h3ffffff;"),
    ("h upper limit wrong", "limits", "hsat0_upper = dp_r6[0] ? 24'h28f6", "hsat0_upper = dp_r6[0] ? 24'h18f6"),
    ("h above-limit compare inverted", "comparison", "hsat0_above = $signed(dp_r5[23:0]) > $signed(24'h28f6);", "hsat0_above = $signed(dp_r5[23:0]) < $signed(24'h28f6);"),
    ("f below-limit compare inverted", "comparison", "fsat0_below = $signed(dp_r8[20:0]) < $signed(dp_r12);", "fsat0_below = $signed(dp_r8[20:0]) > $signed(dp_r12);"),
    ("f clamp flag or -> and", "limits", "fsat0_active = dp_r8[0] | dp_r10;", "fsat0_active = dp_r8[0] & dp_r10;"),
    ("h clamp flag or -> and", "limits", "hsat0_active = dp_r0[0] | dp_r6[0];", "hsat0_active = dp_r0[0] & dp_r6[0];"),
    ("DAC offset in the sum off by one", "limits", "dp_r0[12:0]} + 14'ha3d;", "dp_r0[12:0]} + 14'ha3e;"),
    ("DAC sum zero-extended", "sign extension", "{dp_r0[12], dp_r0[12:0]} + 14'ha3d;", "{1'b0, dp_r0[12:0]} + 14'ha3d;"),
    ("in_si compare inverted", "comparison", "in_si_new = $signed(dp_r5) <= $signed(dp_r11);", "in_si_new = $signed(dp_r5) >= $signed(dp_r11);"),
    ("microcode ROM bit flipped (word 10)", "microcode ROM", "uc_rom[10] = {30'h2831, 8'h0};", "uc_rom[10] = {30'h2830, 8'h0};"),
    ("microcode ROM bit flipped (word 57)", "microcode ROM", "uc_rom[57] = {30'h12806d31, 8'h0};", "uc_rom[57] = {30'h12806d21, 8'h0};"),
    ("microcode ROM second column bit flipped (word 86)", "microcode ROM", "uc_rom[86] = {30'h2c00, 8'h40};", "uc_rom[86] = {30'h2c00, 8'h41};"),
    ("unused microcode ROM word written", "microcode ROM", "uc_rom[120] = {30'h0, 8'h0};", "uc_rom[120] = {30'h1, 8'h0};"),
    ("direct microcode bit flipped (word 12)", "microcode ROM", "uc_rom_direct[12] = {7'h1,", "uc_rom_direct[12] = {7'h0,"),
    ("coefficient x_i[0][0] one LSB off", "coefficient constant", "uc_rom_direct[75] = {7'h0, 25'h8f7790};", "uc_rom_direct[75] = {7'h0, 25'h8f7791};"),
    ("coefficient rho one LSB off (one of its two words)", "coefficient constant", "uc_rom_direct[39] = {7'h0, 25'hfee6cd};", "uc_rom_direct[39] = {7'h0, 25'hfee6cc};"),
    ("coefficient ao[2][0] sign bit flipped", "coefficient constant", "uc_rom_direct[0] = {7'h0, 25'h10ba60c};", "uc_rom_direct[0] = {7'h0, 25'h00ba60c};"),
    ("first-piece rounding half code 7 -> 6", "rounding", "6'd1: begin mul0_sel <= 5'd1; mul0_first <= 1'b1; mul0_half <= 4'd7; end", "6'd1: begin mul0_sel <= 5'd1; mul0_first <= 1'b1; mul0_half <= 4'd6; end"),
    ("piece shift 18 -> 17", "rounding", "6'd2: begin mul0_sel <= 5'd18;", "6'd2: begin mul0_sel <= 5'd17;"),
    ("accumulator never restarts", "rounding", "(mul0_acc & {58{mul0_more}})", "(mul0_acc & {58{1'b1}})"),
    ("ADC operand zero-extended", "sign extension", "6'd10: mul0_pb <= {{2{in_adc0[15]}}, in_adc0};", "6'd10: mul0_pb <= {{2{1'b0}}, in_adc0};"),
    ("shifter stage 2 reads select bit 3", "rounding", "mul0_shift2 = mul0_sel[2] ?", "mul0_shift2 = mul0_sel[3] ?"),
    ("xhat2 result slice one bit off", "rounding", "1'b1: dp_r2 <= mul0_acc[53:26];", "1'b1: dp_r2 <= mul0_acc[54:27];"),
    ("step starts at 1 on a strobe", "counter", "                step <= 7'd0;\n            end else if (sample)", "                step <= 7'd1;\n            end else if (sample)"),
    ("microcode prefetch on a strobe reads the idle word", "microcode timing", "(sample & ~busy) ? 7'd100", "(sample & ~busy) ? 7'd101"),
    ("coefficient ROM idle address 101 -> 100", "microcode timing", "uc_rom_direct[busy ? step : 7'd101]", "uc_rom_direct[busy ? step : 7'd100]"),
    ("phi2 port shows phi1", "protocol", "                phi2 <= st_phi2;", "                phi2 <= st_phi1;"),
    ("h_saturated port shows the f flag", "protocol", "h_saturated <= st_h_saturated;", "h_saturated <= st_f_saturated;"),
];

fn default_edits() -> Vec<Edit> {
    let mut edits: Vec<Edit> = swaps(DEFAULT_SWAPS).collect();
    // The mutants that are more than one swap, or argued equivalent.
    let more: [Edit; 3] = [
        m("dac_valid cleared while ce is low", "ce gating", |v| {
            let v = once(v, "        end else if (ce) begin\n            dac_valid <= 1'b0;\n", "        end else if (ce) begin\n");
            once(&v, "    always @(posedge clk) begin\n        if (rst) begin\n            busy", "    always @(posedge clk) begin\n        dac_valid <= 1'b0;\n        if (rst) begin\n            busy")
        }),
        ("datapath register dp_r2 not ce-gated", "ce gating", Expect::Equivalent("dp_r2's write enable (uc_direct2[0]) and its data (mul0_acc) are registers ce freezes, so a write on a ce-low clock repeats the value of the enabled one"), Box::new(|v: &str| guard_of(v, "1'b1: dp_r2 <=", "if (ce && busy)", "if (busy)"))),
        ("u_applied sign bit zero-extended", "sign extension", Expect::Equivalent("bit 16 of u_applied_next0 is read by no path: in_u_applied0 takes bits [11:0], and unused_bits lists [16:12]"), Box::new(|v: &str| once(v, "{st_dac0[15], st_dac0} - 17'ha3d;", "{1'b0, st_dac0} - 17'ha3d;"))),
    ];
    edits.extend(more);
    edits
}

#[rustfmt::skip] // a table: one mutant a line
const BANK_SWAPS: &[Swap] = &[
    ("a commit in the strobe clock ignored", "bank commit", "(sample && !busy) && (coef_pending || coef_commit)", "(sample && !busy) && coef_pending"),
    ("pending never cleared", "bank pending", "                coef_pending <= 1'b0;\n                coef_walk_addr <= 6'd0;\n                coef_walk_run <= 1'b1;", "                coef_walk_addr <= 6'd0;\n                coef_walk_run <= 1'b1;"),
    ("a commit taken while busy", "bank commit", "if ((sample && !busy) && (coef_pending || coef_commit)) begin", "if (((sample && !busy) && (coef_pending || coef_commit)) || (coef_commit && busy)) begin"),
    ("a commit taken without a strobe", "bank commit", "if ((sample && !busy) && (coef_pending || coef_commit)) begin", "if ((!busy) && (coef_pending || coef_commit)) begin"),
    ("shadow reset value one LSB off (ao[1][1])", "reset value", "coef_shadow5 <= 25'h16a7e23;", "coef_shadow5 <= 25'h16a7e22;"),
    ("active reset value one LSB off (ao[1][1])", "reset value", "coef_active5 <= 25'h16a7e23;", "coef_active5 <= 25'h16a7e22;"),
    ("bank not ce-gated", "ce gating", "        end else if (ce) begin\n            if (coef_we && (coef_addr < 6'd38)) begin", "        end else begin\n            if (coef_we && (coef_addr < 6'd38)) begin"),
    ("rst does not clear pending", "reset value", "            coef_pending <= 1'b0;\n            coef_walk_addr <= 6'd0;\n            coef_walk_run <= 1'b0;", "            coef_walk_addr <= 6'd0;\n            coef_walk_run <= 1'b0;"),
    ("coef_id reset value one LSB off", "reset value", "coef_id <= 32'h433f3bbc;", "coef_id <= 32'h433f3bbd;"),
    ("design_id one LSB off", "reset value", "design_id <= 32'h910f4813;", "design_id <= 32'h910f4814;"),
    ("writes to the last two addresses ignored", "bank commit", "(coef_addr < 6'd38)", "(coef_addr < 6'd36)"),
    ("rho not committed", "bank commit", "                coef_active36 <= coef_shadow36;\n", ""),
    ("write of ao[1][1] takes the wrong bits", "bank commit", "6'd5: coef_shadow5 <= coef_data[24:0];", "6'd5: coef_shadow5 <= coef_data[25:1];"),
    ("address 7 writes ao[1][2]", "bank commit", "6'd7: coef_shadow7 <= coef_data[24:0];", "6'd7: coef_shadow6 <= coef_data[24:0];"),
    ("a commit does not set pending", "bank pending", "if (coef_commit) begin\n                    coef_pending <= 1'b1;", "if (coef_commit) begin\n                    coef_pending <= 1'b0;"),
];

fn bank_edits() -> Vec<Edit> {
    swaps(BANK_SWAPS).collect()
}

#[rustfmt::skip] // a table: one mutant a line
const BANK_CRC_SWAPS: &[Swap] = &[
    ("CRC walk ends one word early", "CRC", "coef_walk_run & (coef_walk_addr == 6'd37);", "coef_walk_run & (coef_walk_addr == 6'd36);"),
    ("CRC final xor wrong", "CRC", "coef_id <= coef_crc_next ^ 32'hffffffff;", "coef_id <= coef_crc_next ^ 32'hfffffffe;"),
    ("CRC restart value wrong", "CRC", "                coef_walk_last <= 1'b0;\n                coef_crc <= 32'hffffffff;", "                coef_walk_last <= 1'b0;\n                coef_crc <= 32'hfffffffe;"),
    ("CRC word of ao[0][2] (negative) zero-extended", "sign extension", "6'd2: coef_walk_word <= {{7{coef_active2[24]}}, coef_active2};", "6'd2: coef_walk_word <= {{7{1'b0}}, coef_active2};"),
    ("CRC walk skips addresses", "CRC", "coef_walk_addr <= coef_walk_addr + 6'd1;", "coef_walk_addr <= coef_walk_addr + 6'd2;"),
    ("CRC walks the shadow word", "CRC", "6'd10: coef_walk_word <= {{7{coef_active10[24]}}, coef_active10};", "6'd10: coef_walk_word <= {{7{coef_shadow10[24]}}, coef_shadow10};"),
    ("multiplier reads the shadow, not the active word", "bank commit", "6'd1: mul0_pa <= coef_active8;", "6'd1: mul0_pa <= coef_shadow8;"),
    ("busy one clock longer (bank design)", "protocol", "if (step == 7'd114) begin", "if (step == 7'd115) begin"),
];

fn bank_crc_edits() -> Vec<Edit> {
    let mut edits: Vec<Edit> = swaps(BANK_CRC_SWAPS).collect();
    edits.extend([m("CRC network tap wrong", "CRC", |v| {
        first(
            v,
            "{((((((((((((((((((((((((coef_crc[0] ^ coef_crc[1])",
            "{((((((((((((((((((((((((coef_crc[0] ^ coef_crc[2])",
        )
    })] as [Edit; 1]);
    edits
}

/// One design and what verify needs for it.
struct Subject {
    name: &'static str,
    g: hdl_gen::Generated,
    plan: avc_plan::Plan,
    io: avc_design::spec::IoSpec,
    cfg: VerifyConfig,
}

fn default_subject() -> Subject {
    let spec = Spec::default_spec();
    let d = avc_design::design(&spec).expect("design");
    let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
    // as `generate` does it
    let mut hw = spec.hardware.clone();
    hw.coefficient_bank = Some(spec.coefficient_bank());
    let g = hdl_gen::generate(&p, &hw, spec.sample_period_clocks()).expect("generates");
    assert_eq!(
        g.verilog(),
        include_str!("../../generated/paper-10hz/multipliers-1/paper_10hz_k1.v")
    );
    let timing = Timing::of_generated(&g, &p);
    Subject {
        name: "paper_10hz",
        cfg: config(timing, closed_loop(&spec), Vec::new(), None),
        g,
        plan: p,
        io: spec.io,
    }
}

/// The workpiece's closed-loop ADC codes, as `verify` replays them (so phi runs through t0,
/// decays and reaches alpha).
fn closed_loop(spec: &Spec) -> Vec<Vec<i64>> {
    let d = avc_design::design(spec).expect("design");
    let mut c = avc_design::FloatController::new(&d);
    let run = avc_design::workpiece::run(spec, spec.workpiece.amplitude, 10_000, Some(&mut c))
        .expect("closed loop");
    run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect()
}

fn config(
    timing: Timing,
    closed_loop: Vec<Vec<i64>>,
    images: Vec<Vec<u32>>,
    reloads: Option<Reloads>,
) -> VerifyConfig {
    VerifyConfig {
        timing,
        seed: 1,
        clocks: CLOCK_RUNS * check::default_clocks(&timing),
        samples: SAMPLES,
        closed_loop,
        images,
        reloads,
        vcd_dir: None,
        progress: None,
    }
}

fn example_design(name: &str) -> FamilyDesign {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    FamilyDesign::of_file(path.as_ref()).expect("the family design")
}

fn bank_subject() -> Subject {
    let d = example_design("paper-frequency-steps");
    let hw = d.hardware().clone();
    let layout = bank::layout(&hw);
    let raws = d.raws();
    let members = d.images();
    let random = testbench::images::random_accepted(&d.spec, &hw, 1, 4);
    assert!(!random.is_empty(), "random images the formats accept");
    let reloads = Reloads {
        images: members.clone(),
        ids: raws.iter().map(|r| bank::coef_id(&layout, r)).collect(),
        raws,
        every: 997,
    };
    Subject {
        name: "paper_frequency_steps",
        cfg: config(
            d.timing(),
            closed_loop(&d.spec),
            testbench::images::interleave(members, &random),
            Some(reloads),
        ),
        g: d.generated,
        plan: hw,
        io: d.spec.io,
    }
}

/// The table design of `examples/paper-self-tuning.toml`, with the bank design's host images.
fn table_subject() -> Subject {
    let d = example_design("paper-self-tuning");
    assert!(d.table.is_some(), "a table");
    // verify's default length: the stimulus's table opening places every table event
    Subject {
        name: "paper_self_tuning",
        cfg: config(d.timing(), closed_loop(&d.spec), d.images(), None),
        plan: d.hardware().clone(),
        g: d.generated,
        io: d.spec.io,
    }
}

/// Faults in the table's load walk, its member bookkeeping and the estimator and selector.
fn table_edits() -> Vec<Edit> {
    vec![
        m("a load's last word does not commit", "table load", |v| {
            once(v, "                    if (tab_feed_last) begin\n                        coef_pending <= 1'b1;\n", "                    if (tab_feed_last) begin\n")
        }),
        m("a set applied while a load runs", "table load", |v| {
            once(
                v,
                "((sample && !busy) && (coef_pending || coef_commit)) && !tab_loading",
                "(sample && !busy) && (coef_pending || coef_commit)",
            )
        }),
        m("host writes taken during a load", "table load", |v| {
            once(
                v,
                "((coef_we && (coef_addr < 6'd38)) && !tab_loading)",
                "(coef_we && (coef_addr < 6'd38))",
            )
        }),
        m(
            "member_select 25 loaded (beyond the table)",
            "table select",
            |v| once(v, "member_select < 5'd25", "member_select < 5'd26"),
        ),
        m("member 13's base one word late", "table load", |v| {
            first(
                v,
                "5'd13: tab_rom_addr <= 10'd494;",
                "5'd13: tab_rom_addr <= 10'd495;",
            )
        }),
        m(
            "member_active not updated at the apply",
            "table member",
            |v| once(v, "member_active <= tab_shadow_member;", ""),
        ),
        m("auto_tune ignored", "self-tuning", |v| {
            once(
                v,
                "(auto_tune && !tab_loading) && (sel_active != tab_member)",
                "(1'b0 && !tab_loading) && (sel_active != tab_member)",
            )
        }),
        m("Schmitt threshold doubled", "self-tuning", |v| {
            once(
                v,
                // the upper threshold (the printer may break the line after `>`)
                "$signed(18'h100))",
                "$signed(18'h200))",
            )
        }),
        m("estimate valid one half period early", "self-tuning", |v| {
            // The ring holds the spec's 6 half periods.
            once(v, "zc_seen_next > 4'd6", "zc_seen_next > 4'd5")
        }),
        m(
            "selector's stage one clock early (before sel_nearest is written)",
            "self-tuning",
            |v| once(v, "tun_stage4 <= tun_stage3;", "tun_stage4 <= tun_stage2;"),
        ),
        m(
            "selector settles one sample late (61, not 60)",
            "self-tuning",
            |v| {
                once(
                    v,
                    "if (sel_held1 >= 6'd60) begin",
                    "if (sel_held1 >= 6'd61) begin",
                )
            },
        ),
        m(
            "member_invalid not sticky (a valid load clears it)",
            "table select",
            |v| {
                once(
                v,
                "                if (member_select < 5'd25) begin\n                    tab_run <= 1'b1;",
                "                if (member_select < 5'd25) begin\n                    member_invalid <= 1'b0;\n                    tab_run <= 1'b1;",
            )
            },
        ),
    ]
}

fn verify(s: &Subject, text: &str, k: usize) -> VerifyReport {
    let scratch =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("mutants-{}-{k}", s.name));
    let p = check::prepare(
        text,
        &s.g,
        &s.plan,
        &s.io,
        &BuildOptions::tool_netlist(),
        &scratch,
    )
    .unwrap_or_else(|e| panic!("{} mutant {k}: {e}", s.name));
    check::verify_design(&p, &s.cfg).unwrap_or_else(|e| panic!("{} mutant {k}: {e}", s.name))
}

/// Where the report caught it.
fn caught_by(r: &VerifyReport) -> String {
    match r.failure() {
        None => "-".into(),
        Some(Failure::Constants) => match &r.constants {
            Constants::Differs(m) => format!("constants: {}", m.what),
            _ => "constants".into(),
        },
        Some(Failure::Clock { clock, port }) => {
            let mode = r
                .clock
                .as_ref()
                .and_then(|c| c.mismatch.as_ref())
                .map(|m| m.mode);
            format!(
                "clock {clock}, `{port}` ({})",
                mode.map(|m| m.to_string()).unwrap_or_default()
            )
        }
        Some(Failure::Sample { sample, field }) => format!("sample {sample}, `{field}`"),
    }
}

fn run_suite(s: &Subject, edits: Vec<Edit>, at_least: usize) {
    let original = s.g.verilog();
    let base = verify(s, original, 0);
    assert!(
        base.failure().is_none(),
        "{}: the unmutated design: {:?}",
        s.name,
        base.failure_message()
    );
    assert!(
        matches!(base.constants, Constants::Equal { .. }),
        "constants compared"
    );
    let mutants: Vec<Mutant> = edits
        .into_iter()
        .map(|(name, class, expect, f)| {
            let text = f(original);
            assert_ne!(text, original, "{name}: the mutation changed nothing");
            Mutant {
                name,
                class,
                text,
                expect,
            }
        })
        .collect();
    assert!(
        mutants.len() >= at_least,
        "{}: {} mutants",
        s.name,
        mutants.len()
    );
    // AVC_MUTANTS=text runs only the mutants whose name contains it (for debugging one)
    let only = std::env::var("AVC_MUTANTS").ok();
    let mutants: Vec<Mutant> = mutants
        .into_iter()
        .filter(|m| {
            only.as_deref()
                .is_none_or(|o| o.split('|').any(|o| m.name.contains(o)))
        })
        .collect();
    let t = Instant::now();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<(String, bool, f64)>>> = Mutex::new(vec![None; mutants.len()]);
    // two workers: each mutant is one Verilator build (cached by content) plus the checks
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= mutants.len() {
                    break;
                }
                let t = Instant::now();
                let r = verify(s, &mutants[k].text, k + 1);
                let out = (
                    caught_by(&r),
                    r.failure().is_some(),
                    t.elapsed().as_secs_f64(),
                );
                results.lock().unwrap()[k] = Some(out);
            });
        }
    });
    let results: Vec<(String, bool, f64)> = results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.expect("ran"))
        .collect();
    eprintln!(
        "\n{}: {:<58} | {:<20} | {:<60} | s",
        s.name, "mutation", "class", "caught by"
    );
    let mut wrong = Vec::new();
    for (mu, (by, caught, secs)) in mutants.iter().zip(&results) {
        let verdict = match mu.expect {
            Expect::Caught if *caught => by.clone(),
            Expect::Caught => {
                wrong.push(format!("{}: not caught", mu.name));
                "NOT CAUGHT".into()
            }
            Expect::Equivalent(why) if !*caught => format!("equivalent: {why}"),
            Expect::Equivalent(_) => {
                wrong.push(format!("{}: argued equivalent but caught by {by}", mu.name));
                by.clone()
            }
        };
        eprintln!(
            "  {:<58} | {:<20} | {:<60} | {secs:.1}",
            mu.name, mu.class, verdict
        );
    }
    eprintln!(
        "{}: {} mutants built and checked in {:.0} s (2 workers)",
        s.name,
        mutants.len(),
        t.elapsed().as_secs_f64()
    );
    assert!(wrong.is_empty(), "{wrong:#?}");
}

#[test]
fn every_mutant_of_the_default_design_is_caught_or_equivalent() {
    run_suite(&default_subject(), default_edits(), 50);
}

#[test]
fn every_mutant_of_the_table_design_is_caught_or_equivalent() {
    run_suite(&table_subject(), table_edits(), 12);
}

#[test]
fn every_mutant_of_the_bank_design_is_caught_or_equivalent() {
    let mut edits = bank_edits();
    edits.extend(bank_crc_edits());
    run_suite(&bank_subject(), edits, 20);
}

/// The state guard never acts in the runs above (no proven set reaches it), so its mutants are
/// run where it does: the growing host set of [`testbench::guard_run`], every port compared on
/// every clock.
#[test]
fn the_state_guard_mutants_are_caught_where_the_clamp_acts() {
    let t = Instant::now();
    let s = bank_subject();
    let v = s.g.verilog();
    let mutants = [
        (
            "state_clamped not sticky (toggles)",
            once(
                v,
                "state_clamped <= 1'b1;",
                "state_clamped <= ~state_clamped;",
            ),
        ),
        (
            "xhat2's upper clamp one LSB low",
            once(
                v,
                // the printer may break the line after `?`
                "39'h1fffffff : dp_r2)",
                "39'h1ffffffe : dp_r2)",
            ),
        ),
    ];
    let iface = testbench::rtl::interface_of(&s.g);
    let state = testbench::state::StateMap::of_generated(&s.g, &s.plan).expect("state map");
    for (name, text) in mutants {
        let rtl = testbench::rtl::RtlDesign::with_state(
            &text,
            iface.clone(),
            &s.plan,
            &s.io,
            &BuildOptions::default(),
            state.clone(),
        )
        .unwrap_or_else(|e| panic!("{name}: builds: {e}"));
        let r = testbench::guard_run::run(&rtl, &s.cfg.timing, 800, 100).expect("runs");
        assert!(r.mismatch.is_some(), "{name}: not caught: {r:?}");
        println!("{name}: caught: {}", r.mismatch.unwrap_or_default());
    }
    println!("guard mutants in {:.1} s", t.elapsed().as_secs_f64());
}
