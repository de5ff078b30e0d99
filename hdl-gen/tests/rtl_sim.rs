//! The emitted Verilog, simulated by Verilator, matches the documented controller sample by sample.
//!
//! A small C++ harness (not Verilog) drives the ports: strobes, clock-enable gaps, a strobe while
//! busy (overrun), enable toggling; the Rust side compares every presented output with
//! `common::Reference`.
mod common;

use avc_plan::Plan;
use common::{Lcg, Reference};
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn harness(module: &str, m: usize) -> String {
    let port = |base: &str, c: usize| {
        if m == 1 {
            base.to_string()
        } else {
            format!("{base}_{c}")
        }
    };
    let mut set_adc = String::new();
    let mut print_dac = String::new();
    for c in 0..m {
        set_adc.push_str(&format!(
            "        long long a{c}; std::cin >> a{c}; top->{} = (uint32_t)(a{c} & 0xffff);\n",
            port("adc_code", c)
        ));
        print_dac.push_str(&format!(
            "        std::cout << (unsigned long long)top->{} << ' ';\n",
            port("dac_code", c)
        ));
    }
    format!(
        r#"#include "V{module}.h"
#include "verilated.h"
#include <iostream>
static V{module}* top;
static void tick() {{ top->clk = 0; top->eval(); top->clk = 1; top->eval(); }}
int main(int argc, char** argv) {{
    Verilated::commandArgs(argc, argv);
    top = new V{module};
    top->ce = 1; top->sample = 0; top->enable = 0; top->rst = 1;
    tick(); tick();
    top->rst = 0;
    int count; std::cin >> count;
    for (int k = 0; k < count; ++k) {{
        int enable, mode; std::cin >> enable >> mode;
{set_adc}        top->enable = enable; top->sample = 1; top->ce = 1;
        tick();
        top->sample = 0;
{print_dac}        std::cout << (unsigned long long)top->phi1 << ' ' << (unsigned long long)top->phi2 << ' '
                  << (int)top->in_si << ' ' << (int)top->h_saturated << ' ' << (int)top->f_saturated << ' '
                  << (int)top->dac_valid << ' ' << (int)top->busy << ' ';
        tick();
        int valid_after = top->dac_valid;
        long clocks = 1, ticks = 1;
        while (top->busy && ticks < 100000) {{
            if (mode == 1 && (ticks % 3) == 0) {{ top->ce = 0; top->sample = 1; tick(); top->sample = 0; top->ce = 1; ++ticks; continue; }}
            if (mode == 2 && ticks == 5) {{ top->sample = 1; tick(); top->sample = 0; ++ticks; ++clocks; continue; }}
            tick(); ++ticks; ++clocks;
        }}
        std::cout << valid_after << ' ' << (int)top->overrun << ' ' << clocks << std::endl;
        tick();
    }}
    delete top;
    return 0;
}}
"#
    )
}

fn simulate(tag: &str, plan: &Plan, k: Option<u32>, latency: u32, samples: usize, seed: u64) {
    let g = hdl_gen::generate(plan, &common::hw(k, latency), 40_000).expect("generates");
    let module = g.summary.module.clone();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("hdl-gen-sim")
        .join(tag);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{module}.v")), g.verilog()).unwrap();
    std::fs::write(dir.join("harness.cpp"), harness(&module, plan.m)).unwrap();
    let build = Command::new("verilator")
        .current_dir(&dir)
        .args([
            "--cc", "--exe", "--build", "-j", "2", "-O1", "--Mdir", "obj", "-o", "sim",
        ])
        .arg(format!("{module}.v"))
        .arg("harness.cpp")
        .output()
        .unwrap_or_else(|e| panic!("verilator is required for this test: {e}"));
    assert!(
        build.status.success(),
        "verilator build failed:\n{}",
        String::from_utf8_lossy(&build.stderr)
    );

    let mut rng = Lcg(seed);
    let mut input = format!("{samples}\n");
    let mut stimulus = Vec::new();
    for s in 0..samples {
        let enable = !(20..26).contains(&s);
        let mode = if s == 40 {
            2
        } else if s % 7 == 3 {
            1
        } else {
            0
        };
        let adc: Vec<i128> = (0..plan.m).map(|_| rng.int(-3000, 3000)).collect();
        input.push_str(&format!("{} {mode}", u8::from(enable)));
        for a in &adc {
            input.push_str(&format!(" {a}"));
        }
        input.push('\n');
        stimulus.push((enable, mode, adc));
    }
    let mut child = Command::new(dir.join("obj").join("sim"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("runs the simulation");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), samples);

    let sext = |v: i128, w: u32| if v >= 1 << (w - 1) { v - (1 << w) } else { v };
    let mut reference = Reference::reset(plan);
    let mut overrun_seen = false;
    let mut phi_decayed = false;
    let mut dac_values = std::collections::BTreeSet::new();
    for (s, ((enable, mode, adc), line)) in stimulus.iter().zip(&lines).enumerate() {
        let f: Vec<i128> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let m = plan.m;
        let want = reference.step(plan, *enable, adc);
        let dac: Vec<i128> = (0..m).map(|c| sext(f[c], 16)).collect();
        let bits = |x: i128| (0..m).map(|c| (x >> c) & 1 == 1).collect::<Vec<_>>();
        let got = common::Shown {
            dac,
            phi1: f[m],
            phi2: f[m + 1],
            in_si: f[m + 2] == 1,
            h_sat: bits(f[m + 3]),
            f_sat: bits(f[m + 4]),
        };
        assert_eq!(got, want, "sample {s}: RTL vs reference");
        phi_decayed |= got.phi1 < plan.phi_one() as i128;
        dac_values.extend(got.dac.iter().copied());
        assert_eq!(
            (f[m + 5], f[m + 6], f[m + 7]),
            (1, 1, 0),
            "sample {s}: dac_valid, busy after the strobe, dac_valid a clock later"
        );
        let busy_clocks = f[m + 9] as u64;
        assert_eq!(
            busy_clocks,
            g.design.ir.schedule.clocks_per_sample(),
            "sample {s}: busy clocks (mode {mode})"
        );
        if *mode == 2 {
            overrun_seen = true;
        }
        assert_eq!(
            f[m + 8] == 1,
            overrun_seen,
            "sample {s}: overrun is sticky and set only by a strobe while busy"
        );
    }
    assert!(
        phi_decayed && dac_values.len() > 20,
        "the stimulus exercises the law ({} DAC codes)",
        dac_values.len()
    );
}

#[test]
fn inner_law_one_multiplier_latency_one() {
    simulate("m1_k1_l1", &common::plan_m1(), Some(1), 1, 80, 21);
}

#[test]
fn outer_law_two_inputs_two_multipliers() {
    simulate("m2_k2_l3", &common::plan_m2(), Some(2), 3, 80, 22);
}

#[test]
fn a_mapped_realization_one_and_three_multipliers() {
    let p = common::with_map(common::plan_m1(), 33);
    simulate("map_k1_l3", &p, Some(1), 3, 80, 23);
    simulate("map_k3_l2", &p, Some(3), 2, 80, 24);
}
