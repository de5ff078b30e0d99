//! `verify` on a coefficient bank with the discrete observer: a three-member family of the frequency-step plant, every member planned with `design.observer = "discrete"`, checked clock by clock and sample by sample.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The frequency-step example with the discrete observer and a family of 14, 15 and 16 Hz.
fn spec_text(discrete: bool) -> String {
    let path = format!(
        "{}/examples/paper-frequency-steps.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).expect("example");
    let edit = |t: String, from: &str, to: &str| {
        assert_eq!(t.matches(from).count(), 1, "`{from}` once in the example");
        t.replacen(from, to, 1)
    };
    let mut t = edit(
        text,
        "name = \"paper-frequency-steps\"",
        "name = \"bank-discrete\"",
    );
    t = edit(
        t,
        "frequencies_hz = { from = 8.0, to = 20.0, step = 0.5 }",
        "frequencies_hz = { from = 14.0, to = 16.0, step = 1.0 }",
    );
    if discrete {
        t = edit(
            t,
            "observer_measurement_noise = [1e-4]\n",
            "observer_measurement_noise = [1e-4]\nobserver = \"discrete\"\n",
        );
    }
    t
}

#[test]
fn verify_passes_on_a_bank_with_the_discrete_observer() {
    let text = spec_text(true);
    let spec = avc_design::Spec::from_toml(&text).expect("valid");
    let d = avc_design::design(&spec).expect("designs");
    assert_eq!(d.observer_kind(), avc_design::spec::ObserverKind::Discrete);
    // every member is planned with the discrete observer: its words differ from the
    // continuous observer's
    let continuous = avc_design::Spec::from_toml(&spec_text(false)).expect("valid");
    let words = |s: &avc_design::Spec| -> Vec<Vec<i64>> {
        avc_plan::family::plan_spec(s)
            .expect("family plan")
            .members
            .iter()
            .map(|m| fixed_model::bank::raw_words(&m.plan))
            .collect()
    };
    let (dw, cw) = (words(&spec), words(&continuous));
    assert_eq!(dw.len(), 3);
    for (k, (a, b)) in dw.iter().zip(&cw).enumerate() {
        assert_ne!(a, b, "member {k}: the same words with either observer");
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("verify-bank-discrete");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bank-discrete.toml");
    std::fs::write(&file, &text).unwrap();
    let mut c = Command::new(env!("CARGO_BIN_EXE_avc-hdl"));
    if std::env::var_os("AVC_VERILATOR_CACHE").is_none() {
        c.env(
            "AVC_VERILATOR_CACHE",
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("../verilator-cache"),
        );
    }
    let t = Instant::now();
    let out = c
        .arg("verify")
        .arg(&file)
        .args(["--samples", "30000"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}({:.1} s)", t.elapsed().as_secs_f64());
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "equal the manifest's",
        "clock-level bank:",
        "30000 samples compared, 0 mismatches",
        "sample-level bank:",
    ] {
        assert!(stdout.contains(line), "`{line}` in:\n{stdout}");
    }
}
