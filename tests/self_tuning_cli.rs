//! `simulate` with a table spec: the three controllers per segment and the self-tuned figures (text and JSON), `--chirp` and `--noise`, and their refusals (exit 2 with the reason).

use std::path::PathBuf;
use std::process::{Command, Output};

const EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/paper-self-tuning.toml"
);
const STEPS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/paper-frequency-steps.toml"
);
const SCHEDULE: &str =
    "frequency_schedule = [[0.0, 18.0], [10.0, 17.0], [20.0, 16.0], [30.0, 15.0], [40.0, 14.0]]";

fn avc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args(args)
        .output()
        .unwrap()
}

/// The example with its schedule replaced by `schedule`, written to a scratch file.
fn example_with(name: &str, schedule: &str) -> PathBuf {
    let text = std::fs::read_to_string(EXAMPLE).unwrap();
    assert!(
        text.contains(SCHEDULE),
        "test setup: the example's schedule"
    );
    let dir = std::env::temp_dir().join(format!("avc-self-tuning-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(SCHEDULE, schedule, 1)).unwrap();
    p
}

fn refused(args: &[&str], why: &str) {
    let out = avc(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(why), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: printed before refusing");
}

#[test]
fn bad_self_tuning_flags_are_refused_with_the_reason() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["simulate", EXAMPLE, "--chirp", "8:20"],
            "expected FROM:TO:SECONDS",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "8:x:10"],
            "expected FROM:TO:SECONDS",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "12:12:10"],
            "FROM and TO are both 12 Hz",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "0:20:10"],
            "FROM must be a frequency in (0, 500 Hz)",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "8:600:10"],
            "TO must be a frequency",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "8:20:0.5"],
            "SECONDS (each way) must be in [1, 600]",
        ),
        (
            &["simulate", EXAMPLE, "--chirp", "8:20:1e9"],
            "SECONDS (each way)",
        ),
        (
            &["simulate", STEPS, "--chirp", "8:20:10"],
            "--chirp: the self-tuning run needs a spec with hardware.coefficient_bank = \"table\"",
        ),
        (
            &["simulate", STEPS, "--noise"],
            "--noise: the self-tuning run needs",
        ),
        (
            &["simulate", EXAMPLE, "--noise", "--sweep", "8:20:1"],
            "--noise and --sweep",
        ),
        (
            &["simulate", EXAMPLE, "--controller", "float"],
            "--controller: the self-tuning run of a table design runs its hardware",
        ),
        (
            &["simulate", EXAMPLE, "--controller", "lqr"],
            "fixed (the clock-level reference, the default) or rtl",
        ),
        (
            &["simulate", EXAMPLE, "--formats", "uniform"],
            "--formats: the table design",
        ),
        (
            &["simulate", EXAMPLE, "--retune-delay-ms=-1"],
            "--retune-delay-ms",
        ),
        (
            &["simulate", EXAMPLE, "--seconds", "0"],
            "--seconds: with a frequency schedule",
        ),
        (&["simulate", EXAMPLE, "--amplitude", "0"], "--amplitude"),
    ];
    for (args, why) in cases {
        refused(args, why);
    }
    let unscheduled = example_with("unscheduled.toml", "");
    refused(
        &["simulate", unscheduled.to_str().unwrap(), "--noise"],
        "--noise: needs a disturbance that changes",
    );
}

#[test]
fn two_short_segments_print_the_three_controllers_and_the_self_tuned_figures() {
    let spec = example_with(
        "two.toml",
        "frequency_schedule = [[0.0, 18.0], [1.5, 17.0]]",
    );
    let s = spec.to_str().unwrap();
    let out = avc(&[
        "simulate",
        s,
        "--seconds",
        "1.5",
        "--amplitude",
        "0.05",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(!text.contains("null"), "JSON holds no null: {text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["engine"], "Model");
    assert_eq!(v["samples"], 3000);
    let segs = v["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 2);
    for s in segs {
        for k in ["never_pct", "host_pct", "self_tuned_pct"] {
            assert!(s[k].as_f64().unwrap().is_finite(), "{k}: {s}");
        }
    }
    let sw = &v["switching"];
    assert_eq!(sw["to_right_ms"].as_array().unwrap().len(), 2);
    assert!(sw["tracking_pct"].as_f64().unwrap() > 0.0);
    assert!(
        v.get("trace").is_none(),
        "the trace goes to --csv and --plot"
    );

    let dir = std::env::temp_dir().join(format!("avc-self-tuning-cli-{}", std::process::id()));
    let (csv, svg) = (dir.join("two.csv"), dir.join("two.svg"));
    let out = avc(&[
        "simulate",
        s,
        "--seconds",
        "1.5",
        "--amplitude",
        "0.05",
        "--noise",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for want in [
        "never retuned %",
        "host-retuned %",
        "self-tuned %",
        "| 18 Hz |",
        "to the right member per step (ms)",
        "state_clamped",
        ", noise",
    ] {
        assert!(text.contains(want), "lacks {want:?}: {text}");
    }
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(rows.starts_with("k,t_s,disturbance_hz,member_hz,estimate_hz\n"));
    assert_eq!(rows.lines().count(), 301);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

#[test]
fn a_short_chirp_runs_self_tuned_only() {
    let out = avc(&[
        "simulate",
        EXAMPLE,
        "--chirp",
        "14:16:1",
        "--amplitude",
        "0.05",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["controllers"], serde_json::json!(["SelfTuned"]));
    assert!(v
        .get("segments")
        .is_none_or(|s| s.as_array().unwrap().is_empty()));
    assert!(v["switching"]["tracking_pct"].as_f64().is_some());
}
