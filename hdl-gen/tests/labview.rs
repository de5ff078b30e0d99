//! The LabVIEW FPGA wrapper: legal, short entity name, std_logic ports only, analysed by GHDL; the CLIP XML well formed.

mod common;

use std::process::Command;

fn generated(plan: &avc_plan::Plan) -> hdl_gen::Generated {
    hdl_gen::generate(plan, &common::hw(Some(1), 3), 40_000).expect("generates")
}

#[test]
fn wrapper_follows_labview_conventions() {
    let (_, plan) = common::default_plan();
    for p in [plan, common::plan_m2()] {
        let g = generated(&p);
        let entity = hdl_gen::labview::entity_name(&g.ir.interface.module);
        assert!(entity.len() <= hdl_gen::labview::MAX_ENTITY_NAME);
        let v = &g.vhdl_wrapper;
        assert!(v.contains(&format!("entity {entity} is")));
        let code: String = v
            .lines()
            .map(|l| l.split("--").next().unwrap())
            .collect::<Vec<_>>()
            .join("\n");
        assert!(
            !code.to_lowercase().contains("generic"),
            "no generics on the top level"
        );
        // every port declaration of the entity is std_logic or std_logic_vector
        let entity_ports = v.split("architecture").next().unwrap();
        for line in entity_ports
            .lines()
            .filter(|l| l.contains(" : in ") || l.contains(" : out"))
        {
            assert!(line.contains("std_logic"), "{line}");
        }
        for port in g.ir.interface.ports() {
            assert!(
                v.contains(&format!("{0} => {0}", port.name)),
                "port {} mapped",
                port.name
            );
        }
    }
}

#[test]
fn ghdl_analyses_the_wrapper() {
    let (_, plan) = common::default_plan();
    let g = generated(&plan);
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("hdl-gen-ghdl");
    std::fs::create_dir_all(&dir).unwrap();
    let names = g.file_names();
    let path = dir.join(&names[2]);
    std::fs::write(&path, &g.vhdl_wrapper).unwrap();
    let out = common::run_tool(
        Command::new("ghdl")
            .args(["-a", "--std=93"])
            .arg(format!("--workdir={}", dir.display()))
            .arg(&path),
        "ghdl",
    );
    assert!(
        out.status.success(),
        "ghdl -a failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn clip_declaration_is_well_formed_and_typed() {
    let (_, plan) = common::default_plan();
    let g = generated(&plan);
    let doc = roxmltree::Document::parse(&g.clip_declaration).expect("well-formed XML");
    let signals: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Signal"))
        .collect();
    assert_eq!(signals.len(), g.ir.interface.ports().len());
    let phi1 = signals
        .iter()
        .find(|s| s.attribute("Name") == Some("phi1"))
        .unwrap();
    let text = |node: &roxmltree::Node, tag: &str| {
        node.descendants()
            .find(|n| n.has_tag_name(tag))
            .and_then(|n| n.text())
            .unwrap_or("")
            .to_string()
    };
    assert_eq!(
        text(phi1, "WordLength"),
        plan.phi.format.word_length.to_string()
    );
    assert_eq!(
        text(phi1, "IntegerWordLength"),
        plan.phi.format.integer_length.to_string()
    );
    assert_eq!(text(phi1, "Signed"), "false");
    let clk = signals
        .iter()
        .find(|s| s.attribute("Name") == Some("clk"))
        .unwrap();
    assert_eq!(text(clk, "SignalType"), "clock");
}
