//! `simulate` with a frequency schedule (the paper's Fig. 9): fixed, retuned and LQR per segment, float and fixed point.

use std::path::PathBuf;
use std::process::{Command, Output};

const EXAMPLE: &str = concat!(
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

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("avc-frequency-steps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The example with `from` replaced by `to`, written to a scratch file.
fn example_with(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(EXAMPLE).unwrap();
    assert!(
        text.contains(from),
        "test setup: {from:?} not in the example"
    );
    let p = scratch(name);
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = avc(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{args:?}: not JSON only ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// (frequency, fixed %, retuned %, LQR %) per segment, every figure checked finite.
fn segments(v: &serde_json::Value) -> Vec<(f64, f64, f64, f64)> {
    v["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let a = &s["attenuation_pct"];
            let get = |k: &str| {
                let x = a[k]
                    .as_f64()
                    .unwrap_or_else(|| panic!("{k} is not a number: {s}"));
                assert!(x.is_finite() && x <= 100.0, "{k}: {x}");
                x
            };
            (
                s["frequency_hz"].as_f64().unwrap(),
                get("fixed"),
                get("retuned"),
                get("lqr"),
            )
        })
        .collect()
}

fn check_paper_schedule(v: &serde_json::Value) {
    let segs = segments(v);
    let freqs: Vec<f64> = segs.iter().map(|s| s.0).collect();
    assert_eq!(freqs, vec![18.0, 17.0, 16.0, 15.0, 14.0]);
    let (_, fixed18, retuned18, _) = segs[0];
    assert!(
        retuned18 > fixed18,
        "18 Hz: retuned {retuned18} % should beat the 15 Hz design's {fixed18} %"
    );
    let (_, fixed15, retuned15, _) = segs[3];
    assert!(
        (retuned15 - fixed15).abs() < 1.0,
        "15 Hz: retuned {retuned15} % vs fixed {fixed15} %"
    );
    assert_eq!(v["retune_delay_ms"].as_f64(), Some(200.0));
    assert_eq!(v["seconds"].as_f64(), Some(50.0));
    let retunes = v["retunes"].as_array().unwrap();
    let at: Vec<f64> = retunes
        .iter()
        .map(|r| r["at_s"].as_f64().unwrap())
        .collect();
    assert_eq!(at, vec![0.2, 10.2, 20.2, 30.2, 40.2], "{retunes:?}");
    for s in v["segments"].as_array().unwrap() {
        assert_eq!(s["retuned_member_hz"], s["frequency_hz"], "{s}");
        assert!(s["amplitude_off_mm"].as_f64().unwrap() > 0.0);
        assert_eq!(s["window_s"].as_f64(), Some(2.0));
    }
    assert!(v["paper"]["avc_pct"].is_array());
}

#[test]
fn float_controllers_on_the_paper_schedule() {
    let v = json_of(&["simulate", EXAMPLE, "--controller", "float", "--json"]);
    assert_eq!(v["controller"], "float");
    check_paper_schedule(&v);
    assert!(
        v.get("state_clamps").is_none(),
        "the float controller has no guard"
    );
}

#[test]
fn fixed_point_model_on_the_paper_schedule() {
    let v = json_of(&["simulate", EXAMPLE, "--controller", "fixed", "--json"]);
    assert_eq!(v["controller"], "fixed");
    check_paper_schedule(&v);
    // The hardware's state guard never acted across the retunes (the float run has none).
    assert_eq!(v["state_clamps"], 0);
    // Within a few points of the float controllers (the same designs, quantised).
    let float = json_of(&["simulate", EXAMPLE, "--controller", "float", "--json"]);
    for (a, b) in segments(&v).iter().zip(segments(&float)) {
        assert!(
            (a.1 - b.1).abs() < 2.0 && (a.2 - b.2).abs() < 2.0,
            "{a:?} vs {b:?}"
        );
        assert_eq!(a.3, b.3, "the LQR runs in float in both");
    }
}

#[test]
fn below_saturation_retuning_wins_clearly_far_from_the_design() {
    // At 0.2 V the actuator limits both controllers; at 0.05 V the internal model decides.
    let v = json_of(&[
        "simulate",
        EXAMPLE,
        "--amplitude",
        "0.05",
        "--retune-delay-ms",
        "50",
        "--json",
    ]);
    let segs = segments(&v);
    assert!(segs[0].2 > segs[0].1 + 5.0, "{:?}", segs[0]);
    assert!((segs[3].2 - segs[3].1).abs() < 1.0, "{:?}", segs[3]);
    assert_eq!(v["retunes"][0]["at_s"].as_f64(), Some(0.05));
}

#[test]
fn text_table_and_plot() {
    let svg = scratch("steps.svg");
    let out = avc(&["simulate", EXAMPLE, "--plot", svg.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "segment",
        "fixed %",
        "retuned %",
        "LQR %",
        "200 ms (--retune-delay-ms)",
        "last 2 s of each segment",
        "AVC 65-83 %, LQR 36-66 %",
        "K = [0.7012, -0.0846]",
    ] {
        assert!(text.contains(want), "{want:?} missing:\n{text}");
    }
    assert!(!text.contains("-0.0 "), "{text}");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("retuned") && plot.contains("18 Hz"));
}

#[test]
fn bad_schedules_and_unsupported_runs_are_refused() {
    let bad = example_with(
        "decreasing.toml",
        SCHEDULE,
        "frequency_schedule = [[0.0, 18.0], [20.0, 17.0], [10.0, 16.0]]",
    );
    let svg = scratch("refused.svg");
    let out = avc(&[
        "simulate",
        bad.to_str().unwrap(),
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`workpiece.frequency_schedule`") && err.contains("entry 2"),
        "{err}"
    );
    assert!(
        err.contains("frequency_schedule = [[0.0, 18.0]"),
        "located: {err}"
    );
    assert!(out.stdout.is_empty() && !svg.exists());

    let alone = example_with(
        "no-family.toml",
        "[family]\nfrequencies_hz = { from = 8.0, to = 20.0, step = 0.5 }",
        "",
    );
    let out = avc(&["simulate", alone.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("needs a [family]"), "{err}");

    for bad_delay in ["--retune-delay-ms=-1", "--retune-delay-ms=nan"] {
        let out = avc(&["simulate", EXAMPLE, bad_delay]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{bad_delay}: a bad flag value is a usage error"
        );
        assert!(String::from_utf8_lossy(&out.stderr).contains("--retune-delay-ms"));
    }
}

#[test]
fn a_retune_does_not_kick_the_output() {
    // The fixed-point model, as the hardware retunes: the change of u at each switch stays
    // within the sample-to-sample changes of the second before it.
    for amplitude in ["0.2", "0.05"] {
        let v = json_of(&[
            "simulate",
            EXAMPLE,
            "--controller",
            "fixed",
            "--amplitude",
            amplitude,
            "--json",
        ]);
        let retunes = v["retunes"].as_array().expect("retunes");
        assert_eq!(retunes.len(), 5, "{amplitude} V");
        for r in retunes {
            let jump = r["u_jump_v"].as_f64().unwrap();
            let before = r["u_step_max_in_second_before_v"].as_f64().unwrap();
            assert!(jump.is_finite() && jump <= before, "{amplitude} V: {r}");
        }
    }
}

#[test]
fn the_rtl_retuned_through_its_host_port_equals_the_fixed_point_model() {
    // The generated Verilog under Verilator, loaded by the write-and-commit protocol at each
    // retune, its coef_id checked: bit-exact with the model, so every figure is identical.
    let args = |c: &'static str| {
        vec![
            "simulate",
            EXAMPLE,
            "--controller",
            c,
            "--amplitude",
            "0.05",
            "--json",
        ]
    };
    let rtl = json_of(&args("rtl"));
    let fixed = json_of(&args("fixed"));
    assert_eq!(rtl["controller"], "rtl");
    assert_eq!(segments(&rtl), segments(&fixed));
    assert_eq!(rtl["retunes"], fixed["retunes"]);
    // The state guard never acted across the four retunes, in the RTL nor the model.
    assert_eq!(rtl["state_clamps"], 0);
    assert_eq!(fixed["state_clamps"], 0);
}
