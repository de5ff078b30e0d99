//! The command line as a user meets it: outputs, JSON keys, errors with non-zero exit and no files.

use std::process::Command;

fn avc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
}

fn examples(name: &str) -> String {
    format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn design_json_has_exactly_the_agreed_keys() {
    let out = avc().args(["design", "--json"]).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    keys.sort();
    let mut want = vec![
        "Omega",
        "Phi",
        "Lambda",
        "Psi",
        "Pi",
        "F",
        "L",
        "X_I",
        "Ao",
        "Bo_u",
        "Bo_y",
        "Ad",
        "Bd",
        "Pd",
        "S",
        "residuals",
        "warnings",
        "lqr",
        "observer",
    ];
    want.sort();
    assert_eq!(keys, want);
    assert_eq!(v["observer"]["kind"], "continuous");
    // The discrete observer has no continuous gain L: its K and the DARE's solution instead.
    let out = avc()
        .args(["design", "--json", &examples("fast-observer-4state.toml")])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    keys.sort();
    for k in want.iter_mut() {
        if *k == "L" {
            *k = "K";
        }
    }
    want.push("S_dare");
    want.sort();
    assert_eq!(keys, want);
    let obs = &v["observer"];
    assert_eq!(obs["kind"], "discrete");
    let radius = obs["spectral_radius"].as_f64().unwrap();
    assert!((radius - 0.992733807137358).abs() < 1e-8, "{radius}");
    assert!(obs["riccati_residual"].as_f64().unwrap() < 1e-12);
    let text = avc()
        .args(["design", &examples("fast-observer-4state.toml")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("observer: discrete (DARE of the sampled plant, predictor form); spectral radius of Ao 0.992734; sampled loop radius 0.992734; Riccati residual"),
        "{text}"
    );
}

#[test]
fn printed_design_is_flagged_in_plain_words() {
    let out = avc()
        .args(["design", &examples("paper-as-printed.toml")])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("do not satisfy (3)") && text.contains("do not satisfy (4)"),
        "{text}"
    );
    assert!(text.contains("observer gain L is unstable"), "{text}");
    // An unstable observer cannot be planned: refused with the reason.
    let out = avc()
        .args(["plan", &examples("paper-as-printed.toml")])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the observer Ao is unstable"), "{err}");
}

#[test]
fn bad_spec_fails_without_writing_output() {
    let dir = std::env::temp_dir().join(format!("avc-cli-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("bad.toml");
    let text = std::fs::read_to_string(examples("paper-10hz.toml"))
        .unwrap()
        .replace("sigma = 0.15", "sigma = -1.0");
    std::fs::write(&spec, text).unwrap();
    let csv = dir.join("trace.csv");
    let out = avc()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("design.sigma") && err.contains("must be a finite number in [1e-12, 1e12]"),
        "{err}"
    );
    assert!(!csv.exists());
    let out = generate_into(&spec, &dir.join("gen"));
    assert!(!out.status.success());
    assert!(!dir.join("gen").exists());
}

#[test]
fn missing_spec_file_is_named() {
    let out = avc()
        .args(["design", "/nonexistent/spec.toml"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read /nonexistent/spec.toml"));
}

#[test]
fn simulate_fixed_reports_both_and_the_bound() {
    let out = avc()
        .args(["simulate", "--controller", "fixed", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let att = v["attenuation"][0].as_f64().unwrap();
    let float_att = v["comparison"]["float_attenuation"][0].as_f64().unwrap();
    assert!(att > 0.6 && float_att > 0.6, "{att} {float_att}");
    let err = v["comparison"]["max_u_error_vs_exact_lsb"]
        .as_f64()
        .unwrap();
    let bound = v["comparison"]["proven_bound_lsb"].as_f64().unwrap();
    assert!(err <= bound && bound <= 0.5, "{err} {bound}");
}

fn spec_with(dir: &std::path::Path, from: &str, to: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let text = std::fs::read_to_string(examples("paper-10hz.toml")).unwrap();
    assert!(text.contains(from));
    let path = dir.join("spec.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

#[test]
fn generate_refuses_a_schedule_longer_than_the_sample_period() {
    let dir = std::env::temp_dir().join(format!("avc-cli-slow-{}", std::process::id()));
    let spec = spec_with(&dir, "clock_hz = 40e6", "clock_hz = 80e3");
    let out = generate_into(&spec, &dir.join("gen"));
    assert_eq!(out.status.code(), Some(1));
    insta::assert_snapshot!(String::from_utf8_lossy(&out.stderr), @"error: cannot generate paper-10hz: the schedule with 1 multiplier(s) needs 103 clocks per sample but the sample period is 80 clocks; 2 multiplier(s) would fit");
    assert!(!dir.join("gen").exists());
}

#[test]
fn plan_report_of_the_default_spec() {
    let out = avc().args(["plan"]).output().unwrap();
    assert!(out.status.success());
    insta::assert_snapshot!("plan_report_default", String::from_utf8_lossy(&out.stdout));
}

/// `avc-hdl generate SPEC --out DIR`.
fn generate_into(spec: &std::path::Path, out: &std::path::Path) -> std::process::Output {
    avc()
        .args([
            "generate",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap()
}

/// A spec error names the field, the reason, and where it is in the file.
#[test]
fn spec_error_points_at_the_spec() {
    let dir = std::env::temp_dir().join(format!("avc-cli-span-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = spec_with(&dir, "adc_full_scale_v = 10.0", "adc_full_scale_v = 1e308");
    let out = avc().arg("plan").arg(&spec).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr).replace(&dir.display().to_string(), "DIR");
    insta::assert_snapshot!(err, @r"
    error: spec DIR/spec.toml: spec field `io.adc_full_scale_v`: must be a finite number in [0.001, 1000] V, got 1e308
      --> DIR/spec.toml:33:1
       |
     33| adc_full_scale_v = 1e308
       |
    ");
}

/// Exit codes: 2 for a usage error, 3 for an RTL that departs from the model (`verify --rtl`).
#[test]
fn exit_codes_tell_usage_and_mismatch_apart() {
    let out = avc().args(["verify", "--no-such-flag"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let dir = std::env::temp_dir().join(format!("avc-cli-exit-{}", std::process::id()));
    let out = avc()
        .args(["generate", "--out"])
        .arg(dir.join("gen"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let good = dir.join("gen/paper_10hz_k1.v");
    let text = std::fs::read_to_string(&good).unwrap();
    // One coefficient bit flipped in the first product's constant operand: the first row of
    // the microcode ROM's coefficient column (its last literal), `{..., 25'h...}; // ...`.
    let row = text.find("; mul0_coef = ").unwrap();
    let row = text[..row].rfind('\n').unwrap();
    let end = row + text[row..].find("};").unwrap();
    let at = text[..end].rfind("'h").unwrap() + 2;
    let digit = &text[at..at + 1];
    let flipped = if digit == "0" { "1" } else { "0" };
    let bad = dir.join("bad.v");
    std::fs::write(&bad, format!("{}{flipped}{}", &text[..at], &text[at + 1..])).unwrap();
    let verify = |rtl: &std::path::Path| {
        avc()
            .args(["verify", "--samples", "3000", "--out"])
            .arg(dir.join("vcd"))
            .arg("--rtl")
            .arg(rtl)
            .output()
            .unwrap()
    };
    let ok = verify(&good);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let mismatch = verify(&bad);
    assert_eq!(
        mismatch.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&mismatch.stderr)
    );
    assert!(String::from_utf8_lossy(&mismatch.stderr).contains("verification failed"));
}

/// A write error on stdout (here /dev/full) is an error with exit 1, not a panic.
#[test]
fn full_stdout_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = avc()
        .args(["design", "--json"])
        .stdout(std::process::Stdio::from(full))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `verify --simulator ghdl` without GHDL on the PATH: exit 1 naming the tool and the installer.
#[test]
fn a_missing_simulator_is_named_with_its_installer() {
    let empty = std::env::temp_dir().join(format!("avc-cli-nopath-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    for (sim, tool) in [("ghdl", "`ghdl`"), ("icarus", "`iverilog`")] {
        let out = avc()
            .args(["verify", "--simulator", sim])
            .env("PATH", &empty)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{sim}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(tool) && err.contains(".ci/install-tools"),
            "{err}"
        );
    }
}

/// Two specs whose names legalise to one module (`Beam`, `beam`) cannot overwrite each other's
/// output: the second `generate` into the same folder is refused and leaves the first intact.
#[test]
fn generate_refuses_to_overwrite_another_specs_output() {
    let dir = std::env::temp_dir().join(format!("avc-cli-collide-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(examples("paper-10hz.toml")).unwrap();
    for name in ["Beam", "beam"] {
        let spec = text.replace("name = \"paper-10hz\"", &format!("name = \"{name}\""));
        std::fs::write(dir.join(format!("{name}.toml")), spec).unwrap();
    }
    let gen = |name: &str| {
        avc()
            .args(["generate"])
            .arg(dir.join(format!("{name}.toml")))
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap()
    };
    assert!(gen("Beam").status.success());
    let first = std::fs::read_to_string(dir.join("out/beam_k1.json")).unwrap();
    assert!(
        gen("Beam").status.success(),
        "the same spec again overwrites its own output"
    );
    let out = gen("beam");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("spec `Beam`") && err.contains("`beam_k1`"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("out/beam_k1.json")).unwrap(),
        first
    );
}
