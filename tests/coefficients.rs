//! `avc-hdl coefficients`: images of new designs for the checked-in bank hardware, and the refusals.

use std::process::Command;

fn avc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
}

fn root(rel: &str) -> String {
    format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"))
}

const MANIFEST: &str =
    "generated/paper-frequency-steps/multipliers-1/paper_frequency_steps_k1.json";

/// The frequency-steps example with its disturbance frequency (the reset member's) replaced.
fn spec_at(hz: &str, dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root("examples/paper-frequency-steps.toml")).unwrap();
    let changed = text.replace(
        "frequencies_hz = [15.0]",
        &format!("frequencies_hz = [{hz}]"),
    );
    assert!(
        text.contains("frequencies_hz = [15.0]"),
        "the example names its frequency as expected"
    );
    let p = dir.join(format!("at-{hz}.toml"));
    std::fs::write(&p, changed).unwrap();
    p
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("avc-coefs-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_frequency_between_the_grid_points_gets_an_image_and_its_coef_id() {
    let d = tmp("between");
    let spec = spec_at("12.3", &d);
    let csv = d.join("image.csv");
    let out = avc()
        .args([
            "coefficients",
            spec.to_str().unwrap(),
            "--for",
            &root(MANIFEST),
            "--json",
        ])
        .args(["--out", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let words = v["words"].as_array().unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root(MANIFEST)).unwrap()).unwrap();
    assert_eq!(
        words.len() as u64,
        manifest["bank"]["addresses"].as_u64().unwrap()
    );
    assert_eq!(v["design_id"], manifest["bank"]["design_id"]);
    // Another frequency, another set: its coef_id differs from the reset set's.
    assert_ne!(v["coef_id"], manifest["bank"]["reset_coef_id"]);
    assert!(v["output_error_bound_lsb"].as_f64().unwrap() <= 0.5);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "address,data,name,part,raw");
    assert_eq!(lines.len(), words.len() + 1);
    for (line, w) in lines[1..].iter().zip(words) {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols[0], w["address"].to_string());
        assert_eq!(cols[1], w["data"].to_string());
    }
}

#[test]
fn the_reset_member_image_shows_the_reset_coef_id() {
    let d = tmp("reset");
    let spec = spec_at("15.0", &d);
    let out = avc()
        .args([
            "coefficients",
            spec.to_str().unwrap(),
            "--for",
            &root(MANIFEST),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root(MANIFEST)).unwrap()).unwrap();
    assert_eq!(v["coef_id"], manifest["bank"]["reset_coef_id"]);
}

#[test]
fn designs_outside_the_proof_are_refused_with_the_reason_and_no_file() {
    let d = tmp("refused");
    let csv = d.join("image.csv");
    let far = spec_at("40.0", &d);
    let out = avc()
        .args([
            "coefficients",
            far.to_str().unwrap(),
            "--for",
            &root(MANIFEST),
        ])
        .args(["--out", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("does not fit the hardware") && err.contains("coefficient "),
        "{err}"
    );
    assert!(!csv.exists(), "nothing written on a refusal");
    let no_bank = avc()
        .args(["coefficients", far.to_str().unwrap(), "--for"])
        .arg(root(
            "generated/paper-10hz/multipliers-1/paper_10hz_k1.json",
        ))
        .output()
        .unwrap();
    assert_eq!(no_bank.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&no_bank.stderr).contains("no coefficient bank"));
}

/// `verify` of the family hardware loads and commits a member every 997 samples through the
/// host port and checks coef_id after each: 10^6 samples on the Verilog, 2 x 10^5 on the VHDL.
#[test]
fn verify_loads_the_family_through_the_bank_with_no_mismatch() {
    let spec = root("examples/paper-frequency-steps.toml");
    for (hdl, samples, sets) in [
        ("verilog", "1000000", "1003 sets"),
        ("vhdl", "200000", "200 sets"),
    ] {
        let out_dir = tmp(&format!("verify-{hdl}"));
        let out = avc()
            .args(["verify", &spec, "--samples", samples, "--hdl", hdl, "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{hdl}: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains(" 0 mismatches"), "{hdl}: {text}");
        assert!(text.contains(sets), "{hdl}: {text}");
    }
}
