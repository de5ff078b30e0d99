//! Golden snapshots of the emitted files for a small plan, determinism, and the default spec's figures.
mod common;

#[test]
fn small_plan_verilog_snapshot() {
    let g = hdl_gen::generate(&common::plan_m1(), &common::hw(Some(1), 3), 40_000).unwrap();
    insta::assert_snapshot!("small_m1_k1_verilog", g.verilog);
    insta::assert_snapshot!("small_m1_k1_report", g.report);
}

#[test]
fn two_channel_all_multipliers_verilog_snapshot() {
    let g = hdl_gen::generate(&common::plan_m2(), &common::hw(None, 2), 40_000).unwrap();
    insta::assert_snapshot!("small_m2_all_l2_verilog", g.verilog);
}

#[test]
fn output_is_deterministic() {
    for k in [Some(1), Some(3), None] {
        let a = hdl_gen::generate(&common::plan_m2(), &common::hw(k, 3), 40_000).unwrap();
        let b = hdl_gen::generate(&common::plan_m2(), &common::hw(k, 3), 40_000).unwrap();
        assert_eq!(a.verilog, b.verilog);
        assert_eq!(a.manifest.to_string(), b.manifest.to_string());
        assert_eq!(a.report, b.report);
    }
}

#[test]
fn manifest_describes_ports_schedule_and_coefficients() {
    let g = hdl_gen::generate(&common::plan_m2(), &common::hw(Some(2), 3), 40_000).unwrap();
    let m = &g.manifest;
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
            g.verilog.contains(&format!(" {want}")),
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
    assert_eq!(g.summary.verilog_lines, g.verilog.lines().count());
}

#[test]
fn default_spec_figures() {
    let (spec, plan) = common::default_plan();
    let period = hdl_gen::sample_period_clocks(&spec);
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
            g.ir.schedule.multipliers.iter().map(|u| (u.a_width, u.b_width)).collect::<std::collections::BTreeSet<_>>()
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
        std::fs::write(&path, &g.verilog).unwrap();
        std::fs::write(
            dir.join("manifest.json"),
            serde_json::to_string_pretty(&g.manifest).unwrap(),
        )
        .unwrap();
        common::assert_lint_silent(tag, &path);
    }
}
