//! The LabVIEW FPGA package checked the way LabVIEW would: the VHDL core's conventions, GHDL analysis in CLIP order, the CLIP XML against NI's rules.

mod common;

use std::process::Command;

/// A plan and whether its coefficients live in a run-time bank (more ports, a host protocol).
struct Case {
    plan: avc_plan::Plan,
    bank: bool,
}

fn generated(case: &Case, k: Option<u32>) -> hdl_gen::Generated {
    let mut hw = common::hw(k, 3);
    let mut plan = case.plan.clone();
    if case.bank {
        hw.coefficient_bank = Some(avc_design::spec::CoefficientBank::WritePort);
        // A plan made for a run-time bank carries the state guard (avc_plan::guard).
        plan.state_guard = true;
    }
    hdl_gen::generate(&plan, &hw, 40_000).expect("generates")
}

fn plans() -> Vec<Case> {
    let (_, plan) = common::default_plan();
    vec![
        Case {
            plan: plan.clone(),
            bank: false,
        },
        Case {
            plan: common::plan_m2(),
            bank: false,
        },
        Case { plan, bank: true },
    ]
}

fn text_of(g: &hdl_gen::Generated, backend: &str) -> String {
    g.artifact(backend).expect("artifact").text.clone()
}

/// (port name, direction, width) of the VHDL entity, parsed from its port clause.
fn vhdl_entity_ports(vhdl: &str) -> Vec<(String, String, u32)> {
    let entity = vhdl.split("end entity").next().unwrap();
    let mut ports = Vec::new();
    for line in entity.lines() {
        let code = line.split("--").next().unwrap().trim();
        let Some((name, rest)) = code.split_once(" : ") else {
            continue;
        };
        let rest = rest.trim_end_matches(';').trim();
        let (dir, ty) = rest.split_once(" ").unwrap();
        let ty = ty.trim();
        let width = if ty == "std_logic" {
            1
        } else {
            let hi: u32 = ty
                .trim_start_matches("std_logic_vector(")
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap_or_else(|_| panic!("std_logic_vector only: {line}"));
            hi + 1
        };
        ports.push((name.trim().to_string(), dir.to_string(), width));
    }
    ports
}

#[test]
fn vhdl_core_follows_labview_conventions() {
    for p in plans() {
        let g = generated(&p, Some(1));
        let entity = &g.design.module().name;
        assert!(entity.len() <= hdl_gen::names::MAX_ENTITY_NAME);
        let v = g.vhdl();
        assert!(v.contains(&format!("entity {entity} is")));
        let code: String = v
            .lines()
            .map(|l| l.split("--").next().unwrap())
            .collect::<Vec<_>>()
            .join("\n")
            .to_lowercase();
        assert!(!code.contains("generic"), "no generics on the top level");
        for beyond_93 in ["process (all)", "process(all)", "std_ulogic_vector", "?"] {
            assert!(
                !code.contains(beyond_93),
                "VHDL-2008 construct {beyond_93:?}"
            );
        }
        let ports = vhdl_entity_ports(v);
        assert_eq!(ports.len(), g.ir().interface.ports().len());
        for (port, (name, dir, width)) in g.ir().interface.ports().iter().zip(&ports) {
            assert_eq!(&port.name, name);
            assert_eq!(port.width, *width, "{name}");
            let want = match port.dir {
                hdl_gen::interface::Dir::Input => "in",
                hdl_gen::interface::Dir::Output => "out",
            };
            assert_eq!(want, dir, "{name}");
        }
    }
}

#[test]
fn ghdl_analyses_the_package_in_clip_order() {
    for (i, p) in plans().into_iter().enumerate() {
        for k in [Some(1), None] {
            let g = generated(&p, k);
            let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
                .join(format!("hdl-gen-ghdl-{i}-{k:?}"));
            std::fs::create_dir_all(dir.join("labview")).unwrap();
            for a in &g.artifacts {
                std::fs::write(dir.join(&a.file), &a.text).unwrap();
            }
            for f in hdl_gen::labview::vhdl_files(&g.design) {
                let out = common::run_tool(
                    Command::new("ghdl")
                        .args(["-a", "--std=93"])
                        .current_dir(dir.join("labview"))
                        .arg(&f),
                    "ghdl",
                );
                assert!(
                    out.status.success(),
                    "ghdl -a --std=93 {f} failed:\n{}{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }
}

fn child<'a>(n: roxmltree::Node<'a, 'a>, tag: &str) -> Option<roxmltree::Node<'a, 'a>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn child_text(n: roxmltree::Node, tag: &str) -> String {
    child(n, tag)
        .and_then(|c| c.text())
        .unwrap_or("")
        .trim()
        .to_string()
}

/// NI's rules for a CLIP declaration ("Defining the IP Interface", format 4.3).
#[test]
fn clip_declaration_follows_ni_rules() {
    for p in plans() {
        let g = generated(&p, Some(1));
        let xml = text_of(&g, "clip");
        let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
        let root = doc.root_element();
        assert!(root.has_tag_name("CLIPDeclaration"));
        assert!(root.attribute("Name").is_some(), "CLIPDeclaration Name");
        assert_eq!(child_text(root, "FormatVersion"), "4.3");
        let entity = &g.design.module().name;
        let top = child(root, "TopLevelEntityAndArchitecture").expect("required");
        for model in ["SynthesisModel", "SimulationModel"] {
            let m = child(top, model).expect(model);
            assert_eq!(&child_text(m, "Entity"), entity);
            assert_eq!(child_text(m, "Architecture"), "rtl");
        }
        // ImplementationList: Name on every Path, exactly one TopLevel, only VHDL, files exist.
        let paths: Vec<_> = child(root, "ImplementationList")
            .expect("required")
            .children()
            .filter(|c| c.has_tag_name("Path"))
            .collect();
        assert!(!paths.is_empty());
        let tops = paths
            .iter()
            .filter(|p| child(**p, "TopLevel").is_some())
            .count();
        assert_eq!(tops, 1, "exactly one top-level file");
        for path in &paths {
            let name = path.attribute("Name").expect("Path Name is required");
            assert!(name.ends_with(".vhd"), "only VHDL files: {name}");
            assert!(
                g.artifacts
                    .iter()
                    .any(|a| a.file == format!("labview/{name}")),
                "{name} is in the package"
            );
            assert!(child(*path, "SimulationFileList").is_some());
        }
        // Every signal typed; ports match the VHDL entity by name, direction and width.
        let vhdl_ports = vhdl_entity_ports(g.vhdl());
        let signals: Vec<_> = root
            .descendants()
            .filter(|n| n.has_tag_name("Signal"))
            .collect();
        assert_eq!(signals.len(), vhdl_ports.len());
        let clocks: Vec<String> = signals
            .iter()
            .filter(|s| child_text(**s, "SignalType") == "clock")
            .map(|s| s.attribute("Name").unwrap().to_string())
            .collect();
        for s in &signals {
            let name = s.attribute("Name").expect("Signal Name is required");
            assert!(name.starts_with(|c: char| c.is_ascii_alphabetic()));
            let order: Vec<&str> = s
                .children()
                .filter(|c| c.is_element())
                .map(|c| c.tag_name().name())
                .take(6)
                .collect();
            assert_eq!(
                order,
                [
                    "HDLName",
                    "HDLType",
                    "Direction",
                    "SignalType",
                    "Description",
                    "DataType"
                ],
                "{name}: NI's element order"
            );
            let hdl = child_text(*s, "HDLName");
            let (_, dir, width) = vhdl_ports
                .iter()
                .find(|(n, _, _)| *n == hdl)
                .unwrap_or_else(|| panic!("{hdl} is a port of the entity"));
            let want_dir = if dir == "in" { "ToCLIP" } else { "FromCLIP" };
            assert_eq!(child_text(*s, "Direction"), want_dir, "{name}");
            let hdl_type = child_text(*s, "HDLType");
            if *width == 1 {
                assert_eq!(hdl_type, "std_logic");
            } else {
                assert_eq!(
                    hdl_type,
                    format!("std_logic_vector({} downto 0)", width - 1)
                );
            }
            let kind = child_text(*s, "SignalType");
            assert!(
                kind == "clock" || kind == "data",
                "{name}: {kind} (reset only in Fabric)"
            );
            let dt = child(*s, "DataType").expect("DataType");
            let ty: Vec<_> = dt.children().filter(|c| c.is_element()).collect();
            assert_eq!(ty.len(), 1, "{name}: one data type");
            let t = ty[0];
            match t.tag_name().name() {
                "Boolean" => assert_eq!(*width, 1, "{name}"),
                "FXP" => {
                    let wl: u32 = child_text(t, "WordLength").parse().unwrap();
                    assert!((1..=64).contains(&wl));
                    assert_eq!(wl, *width, "{name}");
                    let iwl: i32 = child_text(t, "IntegerWordLength").parse().unwrap();
                    assert!((-2048..=2047).contains(&iwl));
                    assert!(child(t, "Signed").is_none(), "there is no Signed element");
                }
                other => {
                    let bits: u32 = other[1..].parse().expect("I<n> or U<n>");
                    assert!(other.starts_with('I') || other.starts_with('U'));
                    assert_eq!(bits, *width, "{name}");
                }
            }
            if kind == "clock" {
                assert_eq!(t.tag_name().name(), "Boolean");
                let f = child(*s, "FreqInHertz").expect("clock frequency");
                for bound in ["Max", "Min"] {
                    assert_eq!(child_text(f, bound), "40.000000M", "SI notation");
                }
            } else {
                assert!(clocks.contains(&child_text(*s, "RequiredClockDomain")));
            }
        }
        // The LabVIEW-side types a user sees.
        let ty_of = |port: &str| {
            let s = signals
                .iter()
                .find(|s| s.attribute("Name") == Some(port))
                .unwrap();
            let dt = child(*s, "DataType").unwrap();
            dt.children().find(|c| c.is_element()).unwrap()
        };
        let phi1 = ty_of("phi1");
        assert_eq!(phi1.tag_name().name(), "FXP");
        assert!(
            child(phi1, "Unsigned").is_some(),
            "phi1 = 1.0 must not read as -1.0"
        );
        assert_eq!(
            child_text(phi1, "IntegerWordLength"),
            p.plan.phi.format.integer_length.to_string()
        );
        assert_eq!(ty_of("rst").tag_name().name(), "Boolean");
    }
}

#[test]
fn ipin_notes_name_what_the_wizard_asks() {
    let (_, plan) = common::default_plan();
    let g = generated(&Case { plan, bank: false }, Some(1));
    let notes = text_of(&g, "ipin");
    for needed in [
        "`clk`",
        "`ce`",
        "`rst`, synchronous, active high",
        "FXP <+27,1>",
        "I16",
        "Boolean",
        &format!(
            "at least {} clocks apart",
            g.design.ir.schedule.min_sample_period()
        ),
    ] {
        assert!(notes.contains(needed), "IPIN.md names {needed}:\n{notes}");
    }
}

/// IPIN.md and the CLIP XML say how the AI node's I16 becomes `adc_code`, with the design's
/// numbers: no shift for a 16-bit ADC, an arithmetic right shift by 16 - bits otherwise; and that
/// `rst` is a Boolean terminal that power-up does not need.
#[test]
fn wiring_notes_give_the_adc_shift_and_the_reset_terminal() {
    for (bits, want) in [
        (
            16,
            "wire the AI I/O node's I16 raw code directly".to_string(),
        ),
        (14, "shifted right arithmetically by 2".to_string()),
    ] {
        let mut spec = avc_design::Spec::default_spec();
        spec.io.adc_bits = bits;
        let d = avc_design::design(&spec).expect("designs");
        let plan = avc_plan::plan(&spec, &d, avc_plan::PlanKind::Analysed).expect("plans");
        let g = generated(&Case { plan, bank: false }, Some(1));
        assert_eq!(g.ir().interface.adc_width, bits);
        for backend in ["ipin", "clip"] {
            let text = text_of(&g, backend);
            assert!(
                text.contains(&want),
                "{backend} for a {bits}-bit ADC:\n{text}"
            );
            assert!(text.contains("power-up needs no reset"), "{backend}");
            assert!(text.contains("not the IP's reset signal"), "{backend}");
        }
    }
}
