//! Hostile inputs, round 2 (issue 20): nothing a user gives is misread or destroyed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn avc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

/// A fresh scratch folder for one test.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("avc-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The example `from` with `old` replaced by `new` (which must be there), written to `dir/name`.
fn spec_edit(dir: &Path, from: &str, name: &str, old: &str, new: &str) -> PathBuf {
    let text = std::fs::read_to_string(example(from)).unwrap();
    assert!(text.contains(old), "{old:?} not in {from}");
    let path = dir.join(name);
    std::fs::write(&path, text.replacen(old, new, 1)).unwrap();
    path
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A family's manifest, generated into `dir/gen` (returns its path).
fn family_manifest(dir: &Path) -> PathBuf {
    let spec = family_spec(dir);
    let out = avc()
        .arg("generate")
        .arg(&spec)
        .arg("--out")
        .arg(dir.join("gen"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    dir.join("gen/paper_frequency_steps_k1.json")
}

/// The frequency-steps example without its schedule (a family of 8-20 Hz).
fn family_spec(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(example("paper-frequency-steps.toml")).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("frequency_schedule"))
        .map(|l| format!("{l}\n"))
        .collect();
    let path = dir.join("family.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn no_command_writes_over_a_file_it_reads() {
    let dir = scratch("inputs");
    let spec = dir.join("spec.toml");
    std::fs::copy(example("paper-10hz.toml"), &spec).unwrap();
    let before = std::fs::read(&spec).unwrap();
    for flag in ["--csv", "--plot"] {
        let out = avc()
            .arg("simulate")
            .arg(&spec)
            .args(["--seconds", "3", flag])
            .arg(&spec)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{flag}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("an input of this run"),
            "{}",
            stderr(&out)
        );
        // --force does not let an output replace an input either.
        let out = avc()
            .arg("simulate")
            .arg(&spec)
            .args(["--seconds", "3", "--force", flag])
            .arg(&spec)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{flag}: {}", stderr(&out));
        assert_eq!(
            std::fs::read(&spec).unwrap(),
            before,
            "{flag} destroyed the spec"
        );
    }
    // Another spec is not a CSV: kept unless --force.
    let other = dir.join("other.toml");
    std::fs::write(&other, "keep").unwrap();
    let out = avc()
        .arg("simulate")
        .arg(&spec)
        .args(["--seconds", "3", "--csv"])
        .arg(&other)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("is not a .csv file"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read(&other).unwrap(), b"keep");
    let manifest = family_manifest(&dir);
    let kept = std::fs::read(&manifest).unwrap();
    let out = avc()
        .arg("coefficients")
        .arg(family_spec(&dir))
        .arg("--for")
        .arg(&manifest)
        .arg("--out")
        .arg(&manifest)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("an input of this run"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        std::fs::read(&manifest).unwrap(),
        kept,
        "the manifest was overwritten"
    );
}

#[test]
fn an_absurd_multiplier_count_is_all_of_them_and_a_word_is_refused_plainly() {
    let dir = scratch("mult");
    let huge = spec_edit(
        &dir,
        "paper-10hz.toml",
        "huge.toml",
        "multipliers = 1\n",
        "multipliers = 1000000000\n",
    );
    let gen = |spec: &Path, out: &str, extra: &[&str]| {
        let o = avc()
            .arg("generate")
            .arg(spec)
            .arg("--out")
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        std::fs::read_to_string(dir.join(out).join("paper_10hz_kall.v")).unwrap()
    };
    let all = gen(
        &example("paper-10hz.toml"),
        "all",
        &["--multipliers", "all"],
    );
    assert_eq!(gen(&huge, "huge", &[]), all);
    assert_eq!(
        gen(
            &example("paper-10hz.toml"),
            "flag",
            &["--multipliers", "4294967295"]
        ),
        all
    );
    for (value, shown) in [
        (
            "\"two\"",
            "invalid value: string \"two\", expected an integer >= 1 or \"all\"",
        ),
        (
            "1e9",
            "invalid type: floating point `1000000000.0`, expected an integer >= 1 or \"all\"",
        ),
        (
            "0",
            "invalid value: integer `0`, expected an integer >= 1 or \"all\"",
        ),
    ] {
        let spec = spec_edit(
            &dir,
            "paper-10hz.toml",
            "bad.toml",
            "multipliers = 1\n",
            &format!("multipliers = {value}\n"),
        );
        let o = avc().arg("plan").arg(&spec).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(shown), "{}", stderr(&o));
        assert!(!stderr(&o).contains("untagged"), "{}", stderr(&o));
    }
}

#[test]
fn an_edited_manifest_is_refused_naming_the_field() {
    let dir = scratch("manifest");
    let manifest = family_manifest(&dir);
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    let edits: [(&str, serde_json::Value, &str); 3] = [
        (
            "/bank/hardware_plan/ao/0/0/raw",
            serde_json::json!(base["bank"]["hardware_plan"]["ao"][0][0]["raw"].as_i64().unwrap() + 1),
            "manifest field `bank.design_id` is",
        ),
        (
            "/bank/hardware_plan/xhat/0/format/word_length",
            serde_json::json!(200),
            "manifest field `bank.hardware_plan.xhat[0].format.word_length`: must be between 2 and 64 bits, got 200",
        ),
        (
            "/bank/words/3/reset_raw",
            serde_json::json!(7),
            "manifest field `bank.words[3]`",
        ),
    ];
    for (path, value, shown) in edits {
        let mut m = base.clone();
        *m.pointer_mut(path).unwrap() = value;
        let edited = dir.join("edited.json");
        std::fs::write(&edited, serde_json::to_string(&m).unwrap()).unwrap();
        let o = avc()
            .arg("coefficients")
            .arg(family_spec(&dir))
            .arg("--for")
            .arg(&edited)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{path}: {}", stderr(&o));
        assert!(stderr(&o).contains(shown), "{path}: {}", stderr(&o));
    }
}

/// A plant with an undamped mode at (or next to) the disturbance frequency: refused naming
/// plant.A, the mode and the frequency; a little further off, `design` warns.
#[test]
fn an_undamped_mode_at_the_disturbance_frequency_is_named() {
    let dir = scratch("resonance");
    let w = 2.0 * std::f64::consts::PI * 10.0 * 1e-3;
    for (offset, code) in [(0.0, 1), (1e-9, 1), (1e-3, 0)] {
        let wp = w * (1.0 + offset);
        let spec = spec_edit(
            &dir,
            "paper-10hz.toml",
            "resonant.toml",
            "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
            &format!("A = [[0.0, {wp:?}], [{:?}, 0.0]]", -wp),
        );
        let o = avc().arg("design").arg(&spec).output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{offset}: {}", stderr(&o));
        let text = if code == 1 {
            stderr(&o)
        } else {
            String::from_utf8_lossy(&o.stdout).into_owned()
        };
        assert!(
            text.contains("the plant mode 0 + 0.0628")
                && text.contains("sits at the disturbance's 10 Hz"),
            "{offset}: {text}"
        );
        if code == 1 {
            assert!(text.contains("spec field `plant.A`"), "{text}");
        } else {
            assert!(text.contains("WARNINGS") && !text.contains("-0 "), "{text}");
        }
    }
}

/// `plan` refusing a sampled loop says which spec fields to change and which way.
#[test]
fn a_refused_sampled_loop_names_the_fields_and_the_direction() {
    let dir = scratch("sampled");
    let spec = spec_edit(
        &dir,
        "paper-10hz.toml",
        "slow.toml",
        "sample_period = 1.0",
        "sample_period = 10.0",
    );
    let o = avc().arg("plan").arg(&spec).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("raise design.observer_measurement_noise")
            && e.contains("a smaller law.sample_period, now 10 time units"),
        "{e}"
    );
}

/// The exit-code rule set (README, "Errors"), command by command: 2 for every clap error and
/// every bad flag value, 1 for a refused spec or manifest, 0 for success. (3, a mismatch, is
/// `tests/cli.rs` `exit_codes_tell_usage_and_mismatch_apart`: it needs a Verilator build.)
#[test]
fn every_command_follows_the_exit_code_table() {
    let dir = scratch("exit");
    let bad = spec_edit(
        &dir,
        "paper-10hz.toml",
        "bad.toml",
        "sigma = 0.15",
        "sigma = -1.0",
    );
    let bad = bad.to_str().unwrap().to_string();
    let spec = example("paper-10hz.toml").to_str().unwrap().to_string();
    let out = dir.join("out").to_str().unwrap().to_string();
    let missing = dir.join("missing.json").to_str().unwrap().to_string();
    let table: Vec<(Vec<&str>, i32)> = vec![
        (vec![], 2),
        (vec!["--version"], 0),
        (vec!["no-such-command"], 2),
        (vec!["design", "--bogus"], 2),
        (vec!["design", &bad], 1),
        (vec!["design", &spec, "--json"], 0),
        (vec!["plan", "--formats", "nope"], 2),
        (vec!["plan", &bad], 1),
        (vec!["generate", "--multipliers", "x", "--out", &out], 2),
        (vec!["generate", "--multipliers", "0", "--out", &out], 2),
        (vec!["generate", &bad, "--out", &out], 1),
        (vec!["simulate", "--seconds", "1"], 2),
        (vec!["simulate", "--seconds", "nan"], 2),
        (vec!["simulate", "--amplitude", "0"], 2),
        (vec!["simulate", "--amplitude", "-1"], 2),
        (vec!["simulate", "--controller", "nope"], 2),
        (
            vec!["simulate", "--controller", "rtl", "--formats", "uniform"],
            2,
        ),
        (vec!["simulate", &bad], 1),
        (vec!["simulate", "--seconds", "3"], 0),
        (vec!["verify", "--samples", "0"], 2),
        (vec!["verify", "--samples", "-5"], 2),
        (vec!["verify", "--multipliers", "two"], 2),
        (vec!["verify", "--hdl", "spice"], 2),
        (vec!["verify", &bad], 1),
        (vec!["run", "--samples", "0", "--out", &out], 2),
        (vec!["run", &bad, "--out", &out], 1),
        (vec!["report", "--multipliers", "x", "--out", &out], 2),
        (vec!["report", &bad, "--out", &out], 1),
        (vec!["coefficients", &spec], 2),
        (
            vec!["coefficients", &spec, "--for", &missing, "--out", "x.txt"],
            2,
        ),
        (vec!["coefficients", &spec, "--for", &missing], 1),
        (vec!["coefficients", &bad, "--for", &missing], 1),
        (vec!["regenerate", "--bogus"], 2),
        (vec!["regenerate", "--examples", &missing, "--dir", &out], 1),
    ];
    let mut wrong = Vec::new();
    for (args, want) in &table {
        let o = avc().args(args).current_dir(&dir).output().unwrap();
        let first = stderr(&o).lines().next().unwrap_or("").to_string();
        eprintln!("{:?} {args:?}: {first}", o.status.code());
        if o.status.code() != Some(*want) {
            wrong.push(format!(
                "{args:?}: exit {:?}, want {want}: {first}",
                o.status.code()
            ));
        }
        assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert!(
        !dir.join("out").exists(),
        "a refused command wrote its output"
    );
}

/// Every limit is checked against the I/O it drives, and says the value and the range.
#[test]
fn limits_are_checked_against_the_converters() {
    let dir = scratch("limits");
    let cases = [
        ("dac_offset_v = 0.8", "dac_offset_v = 12.0", "spec field `io.dac_offset_v`: must be a finite voltage inside the DAC range (-10, 10) V (io.dac_full_scale_v), got 12"),
        ("h_limit = [0.2]", "h_limit = [900.0]", "spec field `law.h_limit`: entry 0 = 900 V is beyond what the DAC puts out around its offset: io.dac_full_scale_v 10 V less |io.dac_offset_v| 0.8 V leaves +/-9.2 V for u"),
        ("f_limit = [0.2]", "f_limit = [9.5]", "spec field `law.f_limit`: entry 0 = 9.5 V is beyond"),
    ];
    for (old, new, shown) in cases {
        let spec = spec_edit(&dir, "paper-10hz.toml", "spec.toml", old, new);
        let o = avc().arg("design").arg(&spec).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{new}: {}", stderr(&o));
        assert!(stderr(&o).contains(shown), "{new}: {}", stderr(&o));
    }
    let spec = spec_edit(
        &dir,
        "paper-10hz-offset.toml",
        "spec.toml",
        "mm = [0.02] }]",
        "mm = [5.0] }]",
    );
    let o = avc().arg("design").arg(&spec).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("spec field `workpiece.offsets[1].mm`: entry 0 = 5 mm is beyond what the ADC reads: io.adc_full_scale_v 10 V / io.sensor_v_per_mm 5 V/mm = +/-2 mm"),
        "{}",
        stderr(&o)
    );
}

/// Printed numbers go through one formatter: no `-0`, no float noise digits.
#[test]
fn printed_numbers_have_no_negative_zero_and_no_noise_digits() {
    let dir = scratch("numbers");
    let odd = spec_edit(
        &dir,
        "paper-10hz.toml",
        "odd.toml",
        "sample_period = 1.0",
        "sample_period = 0.33333",
    );
    let w = 2.0 * std::f64::consts::PI * 10.0 * 1e-3 * 1.001;
    let near = spec_edit(
        &dir,
        "paper-10hz.toml",
        "near.toml",
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        &format!("A = [[0.0, {w:?}], [{:?}, 0.0]]", -w),
    );
    let sim = avc()
        .arg("simulate")
        .arg(&odd)
        .args(["--seconds", "3"])
        .output()
        .unwrap();
    assert_eq!(sim.status.code(), Some(0), "{}", stderr(&sim));
    let text = String::from_utf8_lossy(&sim.stdout).into_owned();
    assert!(
        text.contains("3 s at 3.00003 kHz, disturbance 0.2 V"),
        "{text}"
    );
    let mut all = text;
    for args in [vec!["design"], vec!["design", "--json"]] {
        for spec in [&odd, &near] {
            let o = avc().args(&args).arg(spec).output().unwrap();
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            if args.len() == 1 {
                all.push_str(&String::from_utf8_lossy(&o.stdout));
            }
        }
    }
    for token in all.split(|c: char| c.is_whitespace() || ",;()[]=:".contains(c)) {
        let t = token.trim_end_matches(['%', 'i']);
        if let Ok(v) = t.parse::<f64>() {
            assert!(
                !(v == 0.0 && t.starts_with('-')),
                "negative zero {token:?} in\n{all}"
            );
            let decimals = t
                .split('.')
                .nth(1)
                .map_or(0, |d| d.split('e').next().unwrap().len());
            assert!(decimals <= 6, "noise digits {token:?} in\n{all}");
        }
    }
}

/// Every JSON field has a value or is absent: an unproven bound is left out, never null.
#[test]
fn json_outputs_hold_no_null() {
    for args in [
        vec!["plan", "--formats", "uniform", "--json"],
        vec!["plan", "--formats", "one-word", "--json"],
        vec!["simulate", "--seconds", "3", "--json"],
    ] {
        let o = avc().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(!text.contains("null"), "{args:?}: {text}");
    }
    let o = avc()
        .args(["plan", "--formats", "uniform", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let unproven = v["xhat"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s.get("bound").is_none())
        .count();
    assert!(
        unproven > 0,
        "the uniform plan proves no bound for some xhat: {}",
        v["xhat"]
    );
    assert!(v.get("output_error_bound").is_none());
}

/// The bias mode (examples/paper-10hz-offset.toml: a 0.04 mm sensor offset by 7 s) in closed
/// loop: the fixed-point controller removes the offset when the DAC limit leaves it room, the
/// same plant without the bias mode leaves part of it, and with the paper's 0.2 V limit (the whole range
/// spent on the 10 Hz disturbance) it removes about half.
#[test]
fn the_bias_mode_removes_a_sensor_offset() {
    let dir = scratch("bias");
    let mean_on = |spec: &Path| {
        let o = avc()
            .arg("simulate")
            .arg(spec)
            .args(["--controller", "fixed", "--json"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let off = v["mean_off_mm"][0].as_f64().unwrap();
        assert!(
            (off - 0.04).abs() < 1e-6,
            "the offset is in the off run: {off}"
        );
        v["mean_on_mm"][0].as_f64().unwrap()
    };
    let paper = mean_on(&example("paper-10hz-offset.toml"));
    assert!(paper > 0.01 && paper < 0.03, "{paper}");
    let room = spec_edit(
        &dir,
        "paper-10hz-offset.toml",
        "room.toml",
        "h_limit = [0.2]",
        "h_limit = [1.0]",
    );
    let removed = mean_on(&room);
    assert!(removed.abs() < 1e-4, "{removed}");
    let text = std::fs::read_to_string(example("paper-10hz.toml"))
        .unwrap()
        .replace("h_limit = [0.2]", "h_limit = [1.0]")
        + "offsets = [{ at_s = 4.0, mm = [0.02] }, { at_s = 7.0, mm = [0.02] }]\n";
    let no_bias = dir.join("no-bias.toml");
    std::fs::write(&no_bias, text).unwrap();
    let kept = mean_on(&no_bias);
    // The feedback F alone shrinks it (to about 0.009 mm); only the bias mode removes it.
    assert!(
        kept > 0.005 && kept > 50.0 * removed.abs(),
        "without the bias mode part of the offset stays: {kept} vs {removed}"
    );
}
