//! Bad self-tuning inputs (issue 23): a table beyond the block RAM budget, auto_tune with one member, hysteresis or settling time out of range, a table without a family: each refused with the field and the limit, exit 1, nothing written.

use std::path::{Path, PathBuf};
use std::process::Command;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

/// Runs `generate` on `example` with `old` replaced by `new`; returns stderr after checking
/// the exit code is 1 and no output folder was made.
fn refused(tag: &str, from: &str, old: &str, new: &str) -> String {
    let dir = std::env::temp_dir().join(format!("avc-st-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(example(from)).unwrap();
    assert!(text.contains(old), "{old:?} not in {from}");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text.replacen(old, new, 1)).unwrap();
    let out_dir = dir.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .arg("generate")
        .arg(&spec)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{tag}: {err}");
    assert!(!out_dir.exists(), "{tag}: output written");
    let _ = std::fs::remove_dir_all(&dir);
    err
}

const ST: &str = "paper-self-tuning.toml";

#[test]
fn a_table_beyond_the_block_ram_budget_is_refused_with_the_limit() {
    let e = refused(
        "bram",
        ST,
        "coefficient_bank = \"table\"",
        "coefficient_bank = \"table\"\nblock_rams = 2",
    );
    assert!(
        e.contains("hardware.coefficient_bank")
            && e.contains("25 members of 38 32-bit words need 1 block RAMs")
            && e.contains("hardware.block_rams = 2")
            && e.contains("room for at most 0 members"),
        "{e}"
    );
}

#[test]
fn auto_tune_with_a_one_member_family_is_refused() {
    let e = refused(
        "one",
        ST,
        "frequencies_hz = { from = 8.0, to = 20.0, step = 0.5 }",
        "frequencies_hz = [15.0]",
    );
    assert!(
        e.contains("hardware.self_tuning")
            && e.contains("at least 2 members")
            && e.contains("has 1"),
        "{e}"
    );
}

#[test]
fn hysteresis_and_settling_out_of_range_are_refused_with_the_limit() {
    for (tag, old, new, want) in [
        (
            "h0",
            "hysteresis_hz = 0.15",
            "hysteresis_hz = 0.0",
            "hardware.self_tuning.hysteresis_hz",
        ),
        (
            "hbig",
            "hysteresis_hz = 0.15",
            "hysteresis_hz = 0.3",
            "(0, 0.25 Hz)",
        ),
        (
            "s0",
            "settle_samples = 60",
            "settle_samples = 0",
            "hardware.self_tuning.settle_samples",
        ),
        (
            "sbig",
            "settle_samples = 60",
            "settle_samples = 70000",
            "[1, 65535]",
        ),
        (
            "halves",
            "half_periods = 6",
            "half_periods = 5",
            "hardware.self_tuning.half_periods",
        ),
    ] {
        let e = refused(tag, ST, old, new);
        assert!(e.contains(want), "{tag}: {e}");
    }
}

#[test]
fn a_table_without_a_family_is_refused() {
    let e = refused(
        "nofamily",
        "paper-10hz.toml",
        "[hardware]\n",
        "[hardware]\ncoefficient_bank = \"table\"\n",
    );
    assert!(
        e.contains("hardware.coefficient_bank") && e.contains("no [family]"),
        "{e}"
    );
}
