//! Mutation suite: single-statement faults in the emitted Verilog, each of which the clock-level or the sample-level lock-step must catch.

use avc_design::spec::Multipliers;
use avc_design::Spec;
use avc_plan::{plan, Plan, PlanKind};
use fixed_model::FixedModel;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use testbench::lockstep::{self, Stimulus};
use testbench::lockstep_clock;
use testbench::protocol::Timing;
use testbench::rtl::{interface_of, RtlDesign};

/// Clocks of the clock-level check per mutant (it usually stops within the first thousands).
const CLOCKS: u64 = 1_000_000;
/// Samples of the sample-level check per mutant.
const SAMPLES: u64 = 100_000;

/// The one code line (comment lines skipped) of `text` satisfying `pred`; panics unless there
/// is exactly one.
fn unique_line(text: &str, what: &str, pred: impl Fn(&str) -> bool) -> usize {
    let hits: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//") && pred(l))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(
        hits.len(),
        1,
        "{what}: expected one matching line, found {hits:?}"
    );
    hits[0]
}

/// Replaces line `i` with `f(line)`, asserting that it changed.
fn edit_line(text: &str, i: usize, f: impl Fn(&str) -> String) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let new = f(&lines[i]);
    assert_ne!(new, lines[i], "the mutation must change line {i}");
    lines[i] = new;
    lines.join("\n") + "\n"
}

/// `from` replaced by `to` once in `line`, asserting `from` is there exactly once.
fn swap(line: &str, from: &str, to: &str) -> String {
    assert_eq!(line.matches(from).count(), 1, "`{from}` once in `{line}`");
    line.replacen(from, to, 1)
}

/// The last `<w>'h<hex>` literal of `line` passed through `f` (same width and digit count).
fn map_last_hex(line: &str, f: impl Fn(u128) -> u128) -> String {
    let at = line.rfind("'h").expect("a hex literal") + 2;
    let end = at
        + line[at..]
            .find(|c: char| !c.is_ascii_hexdigit())
            .unwrap_or(line.len() - at);
    let v = u128::from_str_radix(&line[at..end], 16).expect("hex");
    let digits = end - at;
    format!("{}{:0digits$x}{}", &line[..at], f(v), &line[end..])
}

type Mutate = fn(&str, &hdl_gen::Summary) -> String;

fn mutations() -> Vec<(&'static str, Mutate)> {
    vec![
        (
            "busy held one clock longer (last-step compare +1)",
            |v, s| {
                let last = format!("'d{}) begin", s.schedule_length);
                let i = unique_line(v, "last step", |l| {
                    l.contains("if (step ==") && l.contains(&last)
                });
                let longer = format!("'d{}) begin", s.schedule_length + 1);
                edit_line(v, i, |l| swap(l, &last, &longer))
            },
        ),
        (
            "dac_valid cleared while ce is low (moved out of the ce branch)",
            |v, _| {
                let inside = "        end else if (ce) begin\n            dac_valid <= 1'b0;\n";
                assert_eq!(v.matches(inside).count(), 1);
                let v = v.replacen(inside, "        end else if (ce) begin\n", 1);
                let top = "    always @(posedge clk) begin\n        if (rst) begin\n";
                assert_eq!(v.matches(top).count(), 1);
                v.replacen(
                top,
                "    always @(posedge clk) begin\n        dac_valid <= 1'b0;\n        if (rst) begin\n",
                1,
            )
            },
        ),
        (
            "overrun not sticky (cleared on every enabled clock)",
            |v, _| {
                let i = unique_line(v, "ce branch", |l| l.trim() == "end else if (ce) begin") + 1;
                edit_line(v, i, |l| {
                    swap(
                        l,
                        "dac_valid <= 1'b0;",
                        "dac_valid <= 1'b0; overrun <= 1'b0;",
                    )
                })
            },
        ),
        (
            "one coefficient bit flipped (bit 9 of the first multiplier constant)",
            |v, _| {
                let i = v
                    .lines()
                    .position(|l| l.contains("mul0_b <= ") && l.contains("'h"))
                    .expect("a constant operand");
                edit_line(v, i, |l| {
                    // (the pipelined multiplier's constants stay on B, the wider port first)
                    let at = l.find("mul0_b <= ").unwrap();
                    format!("{}{}", &l[..at], map_last_hex(&l[at..], |c| c ^ (1 << 9)))
                })
            },
        ),
        (
            "rounding half-constant off by one (DAC code narrow)",
            |v, _| {
                let i = unique_line(v, "u0_code rounding", |l| l.contains("u0_code_rounded ="));
                edit_line(v, i, |l| map_last_hex(l, |h| h - 1))
            },
        ),
        (
            "sign extension replaced by zero extension (ADC operand)",
            |v, _| {
                let i = unique_line(v, "boy product", |l| {
                    l.contains(": xhat2_boy0_prod") && l.contains("mul0_b")
                });
                edit_line(v, i, |l| swap(l, "{in_adc0[15]}", "{1'b0}"))
            },
        ),
        (
            "ce ignored in a datapath register process (dp_r2)",
            |v, _| {
                let lines: Vec<&str> = v.lines().collect();
                let first = lines
                    .iter()
                    .position(|l| {
                        // a microcode arm: `<code>: dp_r2 <= ...`
                        l.trim_start().starts_with(|c: char| c.is_ascii_digit())
                            && l.contains(": dp_r2 <=")
                    })
                    .expect("a dp_r2 write");
                let i = (0..first)
                    .rev()
                    .find(|&k| lines[k].contains("if (ce && busy) begin"))
                    .expect("its process guard");
                edit_line(v, i, |l| swap(l, "ce && busy", "busy"))
            },
        ),
        ("reset value of phi1 wrong (ONE - 1)", |v, _| {
            let i = unique_line(v, "phi1 reset", |l| {
                l.trim_start().starts_with("phi1 <= ") && l.contains("'h")
            });
            edit_line(v, i, |l| map_last_hex(l, |h| h - 1))
        }),
        ("enable mux inverted (DAC code)", |v, _| {
            let i = unique_line(v, "dac mux", |l| l.contains("dac_code <= enable ?"));
            edit_line(v, i, |l| swap(l, "enable ?", "!enable ?"))
        }),
    ]
}

/// Where each check caught a design ("-" when it ran clean).
struct Outcome {
    clock: String,
    sample: String,
    clock_caught: bool,
    sample_caught: bool,
    seconds: f64,
}

fn check(rtl: &RtlDesign, timing: Timing, p: &Plan, spec: &Spec) -> Outcome {
    let t = std::time::Instant::now();
    let c = lockstep_clock::run(rtl, timing, 7, CLOCKS).expect("clock lock-step");
    let clock = match &c.mismatch {
        Some(m) => format!(
            "clock {} `{}` (rtl {}, ref {})",
            m.clock, m.port, m.rtl, m.reference
        ),
        None => format!("- ({} clocks)", c.clocks),
    };
    let stim = Stimulus {
        seed: 11,
        m: p.m,
        adc_min: p.adc_min,
        adc_max: p.adc_max,
        closed_loop: Vec::new(),
    };
    let mut model = FixedModel::new(p, &spec.io);
    let s = lockstep::run(rtl, &mut model, &stim, SAMPLES, None).expect("sample lock-step");
    let sample = match &s.first_mismatch {
        Some(m) => format!("sample {} `{}`", m.sample, m.field),
        None => format!("- ({} samples)", s.samples),
    };
    Outcome {
        clock,
        sample,
        clock_caught: c.mismatch.is_some(),
        sample_caught: s.first_mismatch.is_some(),
        seconds: t.elapsed().as_secs_f64(),
    }
}

#[test]
fn every_mutation_is_caught() {
    let mut spec = Spec::default_spec();
    spec.hardware.multipliers = Multipliers::Count(1);
    // The search strings are lines of the pipelined ("space") multiplier's Verilog (its
    // 53-clock schedule, its product arms); the protocol and arithmetic under test are the same.
    spec.hardware.multiplier_split = avc_design::spec::MultiplierSplit::Space;
    let d = avc_design::design(&spec).expect("design");
    let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
    let g = hdl_gen::generate(&p, &spec.hardware, spec.sample_period_clocks()).expect("generates");
    let timing = Timing::of_generated(&g, &p);
    let original = g.verilog();

    let base = RtlDesign::from_generated(&g, &p, &spec.io).expect("build");
    let o = check(&base, timing, &p, &spec);
    assert!(
        !o.clock_caught && !o.sample_caught,
        "the unmutated design must pass both: {} / {}",
        o.clock,
        o.sample
    );

    let table = mutations();
    let mutants: Vec<String> = table
        .iter()
        .map(|(name, f)| {
            let m = f(original, &g.summary);
            assert_ne!(m, original, "{name}: the mutation changed nothing");
            let changed = original
                .lines()
                .zip(m.lines())
                .filter(|(a, b)| a != b)
                .count();
            assert!(changed >= 1, "{name}");
            m
        })
        .collect();

    // two workers: each mutant is one Verilator build (cached by content) plus both checks
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..table.len()).map(|_| None).collect());
    let t = std::time::Instant::now();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= mutants.len() {
                    break;
                }
                let rtl = RtlDesign::new(&mutants[k], interface_of(&g), &p, &spec.io)
                    .unwrap_or_else(|e| panic!("{}: build: {e}", table[k].0));
                let o = check(&rtl, timing, &p, &spec);
                results.lock().unwrap()[k] = Some(o);
            });
        }
    });
    let results: Vec<Outcome> = results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|o| o.expect("every mutant ran"))
        .collect();

    eprintln!(
        "\n{:<70} | {:<44} | {:<30} | s",
        "mutation", "clock-level check", "sample-level check"
    );
    eprintln!("{}", "-".repeat(156));
    eprintln!(
        "{:<70} | {:<44} | {:<30} | {:.1}",
        "(none: the design as generated)", o.clock, o.sample, o.seconds
    );
    for ((name, _), r) in table.iter().zip(&results) {
        eprintln!(
            "{:<70} | {:<44} | {:<30} | {:.1}",
            name, r.clock, r.sample, r.seconds
        );
    }
    eprintln!(
        "({} mutants built and checked in {:.0} s)",
        table.len(),
        t.elapsed().as_secs_f64()
    );
    let survivors: Vec<&str> = table
        .iter()
        .zip(&results)
        .filter(|(_, r)| !r.clock_caught && !r.sample_caught)
        .map(|((n, _), _)| *n)
        .collect();
    assert!(survivors.is_empty(), "mutations not caught: {survivors:?}");
}
