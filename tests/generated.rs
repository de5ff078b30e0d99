//! generated/ is exactly what `avc-hdl regenerate` writes today (run it to update the checked-in files).

use std::path::Path;
use std::process::Command;

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for entry in walk(dir) {
        let rel = entry
            .strip_prefix(dir)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        out.push((rel, std::fs::read(&entry).unwrap()));
    }
    out.sort();
    out
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn checked_in_generated_sources_are_current() {
    let fresh = std::env::temp_dir().join(format!("avc-regenerate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&fresh);
    let out = Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args([
            "regenerate",
            "--dir",
            fresh.to_str().unwrap(),
            "--examples",
            concat!(env!("CARGO_MANIFEST_DIR"), "/examples"),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let checked_in = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated");
    let (a, b) = (files(&checked_in), files(&fresh));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&a),
        names(&b),
        "generated/ holds other files than regenerate writes"
    );
    for ((name, old), (_, new)) in a.iter().zip(&b) {
        assert!(
            old == new,
            "generated/{name} differs from a fresh `avc-hdl regenerate`: run it and commit"
        );
    }
    // Same spec, same bytes: a second run is identical.
    let again = std::env::temp_dir().join(format!("avc-regenerate-again-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args([
            "regenerate",
            "--dir",
            again.to_str().unwrap(),
            "--examples",
            concat!(env!("CARGO_MANIFEST_DIR"), "/examples"),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(files(&again), b);
}

/// No line of the checked-in HDL is longer than the printers' limit (a long CRC or a comment
/// used to run to 17,635 characters in the bank's Verilog): readers and XST both like it short.
#[test]
fn checked_in_hdl_lines_are_at_most_the_wrap_limit() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated");
    let mut long = Vec::new();
    let mut seen = 0;
    for p in walk(&dir) {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext != "v" && ext != "vhd" {
            continue;
        }
        seen += 1;
        let text = std::fs::read_to_string(&p).unwrap();
        for (i, line) in text.lines().enumerate() {
            // a single word longer than the limit cannot be broken
            if line.len() > hdl_gen::wrap::WRAP_AT && line.trim().contains(' ') {
                long.push(format!(
                    "{}:{} ({} characters)",
                    p.display(),
                    i + 1,
                    line.len()
                ));
            }
        }
    }
    assert!(seen >= 20, "only {seen} HDL files under generated/");
    assert!(long.is_empty(), "lines over the limit: {long:?}");
}
