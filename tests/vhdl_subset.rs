//! The emitted VHDL of every example keeps to the subset docs/vhdl-subset.md writes down for ISE 14.7's XST, and GHDL analyses it as VHDL-93 (`--std=93`, not the relaxed `93c`).
//!
//! The files are `generated/` (one per example and variant), which `tests/generated.rs` holds
//! equal to a fresh `regenerate`, so this scans exactly what the generator emits today.

use std::path::{Path, PathBuf};
use std::process::Command;

fn vhdl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("generated/ lists").flatten() {
        let p = e.path();
        if p.is_dir() {
            vhdl_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "vhd") {
            out.push(p);
        }
    }
}

fn generated() -> Vec<PathBuf> {
    let mut files = Vec::new();
    vhdl_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("generated"),
        &mut files,
    );
    files.sort();
    assert!(files.len() >= 9, "every example's VHDL: {files:?}");
    files
}

/// The code of a line: without its `--` comment (string literals hold no `--` here).
fn code(line: &str) -> &str {
    line.split("--").next().unwrap_or("")
}

/// Constructs outside the subset, each with the reason (docs/vhdl-subset.md).
const EXCLUDED: &[(&str, &str)] = &[
    (
        "downto 0 =>",
        "a qualified aggregate with a range (`unsigned'(N downto 0 => x)`)",
    ),
    ("'(others", "a qualified `others` aggregate"),
    ("process (all)", "VHDL-2008 `process (all)`"),
    ("?=", "VHDL-2008 matching operators"),
    ("??", "VHDL-2008 condition operator"),
    (
        "std_ulogic_vector",
        "std_ulogic_vector ports (LabVIEW takes std_logic_vector)",
    ),
    ("to_string", "VHDL-2008 to_string"),
    ("std_logic_arith", "Synopsys' non-standard packages"),
    ("std_logic_unsigned", "Synopsys' non-standard packages"),
    ("fixed_pkg", "VHDL-2008 fixed point"),
    (" generic", "generics on the top level"),
    (" sll ", "VHDL-93 shift operators on arrays"),
    (" srl ", "VHDL-93 shift operators on arrays"),
    (" after ", "delays"),
    ("wait ", "wait statements"),
    ("shared variable", "shared variables"),
    ("unaffected", "`unaffected`"),
    ("'image", "attributes only simulation uses"),
];

#[test]
fn emitted_vhdl_keeps_to_the_xst_subset() {
    for f in generated() {
        let text = std::fs::read_to_string(&f).unwrap();
        let vlog = std::fs::read_to_string(
            f.parent()
                .and_then(Path::parent)
                .unwrap()
                .join(f.file_stem().unwrap())
                .with_extension("v"),
        )
        .expect("the Verilog beside the labview/ folder");
        for (n, line) in text.lines().enumerate() {
            assert!(
                line.len() <= 1000,
                "{}:{}: a line of {} characters",
                f.display(),
                n + 1,
                line.len()
            );
            let c = code(line).to_lowercase();
            for (bad, why) in EXCLUDED {
                assert!(!c.contains(bad), "{}:{}: {why}: {line}", f.display(), n + 1);
            }
        }
        // every ROM array carries the memory style the Verilog's `(* rom_style *)` asks for
        let roms: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("type "))
            .filter(|l| l.contains(" is array "))
            .filter_map(|l| l.split("_t is array").next())
            .collect();
        let vlog_roms = vlog.matches("(* rom_style = \"block\" *)").count();
        assert_eq!(
            roms.is_empty(),
            vlog_roms == 0,
            "{}: ROMs in one language only",
            f.display()
        );
        for rom in &roms {
            let attr = format!("attribute rom_style of {rom} : signal is \"block\";");
            assert!(
                text.contains(&attr),
                "{}: {rom} lacks `{attr}`",
                f.display()
            );
        }
        assert!(
            !vlog.contains("ram_style"),
            "a ram_style in the Verilog needs its VHDL twin here"
        );
        // power-up = reset: every output shadow has an initial value
        for l in text
            .lines()
            .filter(|l| l.trim_start().starts_with("signal ") && l.contains("_q :"))
        {
            assert!(
                l.contains(":= \""),
                "{}: no power-up value: {l}",
                f.display()
            );
        }
    }
}

#[test]
fn ghdl_analyses_every_emitted_core_as_vhdl_93() {
    for f in generated() {
        let work = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!(
            "vhdl-subset-{}",
            f.file_stem().unwrap().to_string_lossy()
        ));
        std::fs::create_dir_all(&work).unwrap();
        let out = Command::new("ghdl")
            .args(["-a", "--std=93", &format!("--workdir={}", work.display())])
            .arg(&f)
            .output()
            .expect("ghdl is not installed: run .ci/install-tools (Debian package ghdl)");
        assert!(
            out.status.success(),
            "ghdl -a --std=93 {} failed:\n{}{}",
            f.display(),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
