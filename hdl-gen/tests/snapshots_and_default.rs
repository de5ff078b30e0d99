//! Golden snapshots of the emitted files for a small plan, determinism, and the default spec's figures.
mod common;

#[test]
fn small_plan_verilog_snapshot() {
    let g = hdl_gen::generate(&common::plan_m1(), &common::hw(Some(1), 3), 40_000).unwrap();
    insta::assert_snapshot!("small_m1_k1_verilog", g.verilog());
    insta::assert_snapshot!("small_m1_k1_report", g.report());
}

#[test]
fn two_channel_all_multipliers_verilog_snapshot() {
    let g = hdl_gen::generate(&common::plan_m2(), &common::hw(None, 2), 40_000).unwrap();
    insta::assert_snapshot!("small_m2_all_l2_verilog", g.verilog());
}

#[test]
fn output_is_deterministic() {
    for k in [Some(1), Some(3), None] {
        let a = hdl_gen::generate(&common::plan_m2(), &common::hw(k, 3), 40_000).unwrap();
        let b = hdl_gen::generate(&common::plan_m2(), &common::hw(k, 3), 40_000).unwrap();
        assert_eq!(a.verilog(), b.verilog());
        assert_eq!(a.artifacts, b.artifacts, "every printed file");
    }
}

#[test]
fn manifest_describes_ports_schedule_and_coefficients() {
    let g = hdl_gen::generate(&common::plan_m2(), &common::hw(Some(2), 3), 40_000).unwrap();
    let m: serde_json::Value = serde_json::from_str(&g.artifact("manifest").unwrap().text).unwrap();
    let m = &m;
    let names: Vec<&str> = m["ports"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    for want in [
        "clk",
        "rst",
        "ce",
        "sample",
        "enable",
        "adc_code_0",
        "adc_code_1",
        "dac_code_0",
        "dac_code_1",
        "dac_valid",
        "busy",
        "phi1",
        "phi2",
        "in_si",
        "h_saturated",
        "f_saturated",
        "overrun",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
        assert!(
            g.verilog().contains(&format!(" {want}")),
            "{want} not in the Verilog"
        );
    }
    assert_eq!(m["timing"]["schedule_length"], g.summary.schedule_length);
    assert_eq!(m["timing"]["critical_path"], g.summary.critical_path);
    assert_eq!(m["timing"]["multiplier_bound"], g.summary.multiplier_bound);
    assert_eq!(m["multipliers"].as_array().unwrap().len(), 2);
    assert_eq!(m["registers"]["total_bits"], g.summary.register_bits);
    let coefs = m["coefficients"].as_array().unwrap();
    let plan = common::plan_m2();
    let ao01 = coefs.iter().find(|c| c["name"] == "ao_0_1").unwrap();
    assert_eq!(ao01["raw"], plan.ao[0][1].raw);
    assert_eq!(g.summary.verilog_lines, g.verilog().lines().count());
}

#[test]
fn default_spec_figures() {
    let (spec, plan) = common::default_plan();
    let period = spec.sample_period_clocks();
    assert_eq!(period, 40_000);
    for k in [Some(1), Some(2), Some(4), None] {
        let g = hdl_gen::generate(
            &plan,
            &common::hw(k, spec.hardware.multiplier_latency),
            period,
        )
        .unwrap();
        let s = &g.summary;
        println!(
            "default spec, {:>3} multipliers: {} products, length {} (critical path {}, multiplier bound {}), busy {} clocks, {} register bits, {} Verilog lines, widths {:?}",
            k.map_or("all".to_string(), |k| k.to_string()),
            s.products,
            s.schedule_length,
            s.critical_path,
            s.multiplier_bound,
            s.clocks_per_sample,
            s.register_bits,
            s.verilog_lines,
            g.design.ir.schedule.multipliers.iter().map(|u| (u.a_width, u.b_width)).collect::<std::collections::BTreeSet<_>>()
        );
        assert!(s.schedule_length >= s.critical_path.max(s.multiplier_bound));
    }
}

#[test]
fn default_spec_designs_lint_clean() {
    let (spec, plan) = common::default_plan();
    for (tag, k) in [("1", Some(1)), ("all", None)] {
        let g = hdl_gen::generate(
            &plan,
            &common::hw(k, spec.hardware.multiplier_latency),
            40_000,
        )
        .unwrap();
        let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join("hdl-gen-default")
            .join(tag);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{}.v", g.summary.module));
        std::fs::write(&path, g.verilog()).unwrap();
        std::fs::write(
            dir.join("manifest.json"),
            &g.artifact("manifest").unwrap().text,
        )
        .unwrap();
        common::assert_lint_silent(tag, &path);
    }
}

/// Width of a Verilog declaration's range (`[hi:0] ` or none).
fn declared_width(decl: &str) -> u32 {
    match decl.split_once('[') {
        Some((_, rest)) => rest.split(':').next().unwrap().parse::<u32>().unwrap() + 1,
        None => 1,
    }
}

/// The report's flip-flop count is what the printed Verilog declares (registers and output
/// registers), counted here from the text, not from the netlist the report reads.
#[test]
fn register_bits_equal_what_the_verilog_declares() {
    for (plan, k, latency) in [
        (common::plan_m1(), Some(1), 3),
        (common::plan_m2(), None, 2),
        (common::plan_m2(), Some(2), 4),
        (common::plan_m1(), Some(1), 1),
    ] {
        let g = hdl_gen::generate(&plan, &common::hw(k, latency), 40_000).unwrap();
        let v = g.verilog();
        // Registers assigned in `always @*` (latency-1 operand muxes) are not flip-flops.
        let comb: Vec<String> = v
            .split("always @* begin")
            .skip(1)
            .flat_map(|block| {
                block
                    .lines()
                    .take_while(|l| l.trim() != "end")
                    .filter_map(|l| l.trim().split_once(" = ").map(|(t, _)| t.to_string()))
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut bits = 0u64;
        for line in v.lines() {
            // The declaration without its comment (which may hold brackets of its own).
            let t = line.split("//").next().unwrap_or("").trim();
            let decl = if let Some(rest) = t.strip_prefix("reg  ") {
                rest
            } else if let Some(rest) = t.strip_prefix("output reg  ") {
                rest.trim_start_matches("signed ")
            } else {
                continue;
            };
            let name = decl
                .rsplit(']')
                .next()
                .unwrap()
                .split([';', ',', ' '])
                .find(|s| !s.is_empty())
                .unwrap();
            if !comb.iter().any(|c| c == name) {
                bits += declared_width(decl) as u64;
            }
        }
        assert_eq!(
            bits, g.summary.register_bits,
            "k = {k:?}, latency {latency}"
        );
    }
}
