//! `simulate --sweep` and `--controller lqr` as a user meets them: the table, the band, the RTL beside the model, the designed LQR in `design`, bad input with its exit code.

use std::path::PathBuf;
use std::process::{Command, Output};

const SPEC_15: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper-15hz.toml");
const STEPS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/paper-frequency-steps.toml"
);

fn avc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args(args)
        .env(
            "AVC_VERILATOR_CACHE",
            PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verilator-cache"),
        )
        .output()
        .unwrap()
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = avc(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("--json prints only JSON")
}

fn scratch_spec(name: &str, text: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn sweep_gives_a_point_per_frequency_and_agrees_with_simulate() {
    let v = json_of(&[
        "simulate",
        SPEC_15,
        "--sweep",
        "8:22:1",
        "--controller",
        "fixed",
        "--seconds",
        "4",
        "--json",
    ]);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 15);
    for (i, p) in points.iter().enumerate() {
        assert_eq!(p["frequency_hz"].as_f64().unwrap(), 8.0 + i as f64);
        for k in ["float_pct", "fixed_pct", "lqr_pct", "amplitude_off_mm"] {
            assert!(p[k].as_f64().unwrap().is_finite(), "{k} at point {i}");
        }
    }
    // The point at the design's own frequency is what `simulate` measures on the spec itself.
    let at15 = &points[7];
    for (kind, key) in [
        ("float", "float_pct"),
        ("fixed", "fixed_pct"),
        ("lqr", "lqr_pct"),
    ] {
        let s = json_of(&[
            "simulate",
            SPEC_15,
            "--controller",
            kind,
            "--seconds",
            "4",
            "--json",
        ]);
        let pct = 100.0 * s["attenuation"][0].as_f64().unwrap();
        assert_eq!(pct, at15[key].as_f64().unwrap(), "{kind}");
    }
    let bands = v["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 3, "float, fixed point, LQR");
    // The band's runs of keeping points are those of the table.
    for (b, key) in bands.iter().zip(["float_pct", "fixed_pct", "lqr_pct"]) {
        let keeping: Vec<f64> = points
            .iter()
            .filter(|p| p[key].as_f64().unwrap() >= 50.0)
            .map(|p| p["frequency_hz"].as_f64().unwrap())
            .collect();
        let listed: Vec<f64> = b["keeping_hz"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| {
                let (lo, hi) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
                keeping
                    .iter()
                    .copied()
                    .filter(move |f| *f >= lo && *f <= hi)
            })
            .collect();
        assert_eq!(listed, keeping, "{}", b["controller"]);
    }
}

#[test]
fn sweep_text_names_the_band() {
    let out = avc(&[
        "simulate",
        SPEC_15,
        "--sweep",
        "14:16:1",
        "--keep",
        "30",
        "--seconds",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in ["14 Hz", "15 Hz", "16 Hz", "LQR %", "keeps 30 %"] {
        assert!(text.contains(want), "{want:?} missing:\n{text}");
    }
}

#[test]
fn sweep_with_the_rtl_equals_the_fixed_point_model() {
    let v = json_of(&[
        "simulate",
        SPEC_15,
        "--sweep",
        "10:20:5",
        "--controller",
        "rtl",
        "--seconds",
        "3",
        "--json",
    ]);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    for p in points {
        assert_eq!(p["rtl_equals_fixed"], true, "{p}");
        assert_eq!(p["rtl_pct"], p["fixed_pct"]);
    }
}

#[test]
fn bad_sweeps_are_usage_errors() {
    for (arg, why) in [
        ("22:8:1", "FROM (22) is above TO (8)"),
        ("8:22:0", "STEP must be above 0 Hz"),
        ("8:22:-0.5", "STEP must be above 0 Hz"),
        ("0.001:20:0.01", "more than the limit of 1000"),
        ("100:500:100", "500 Hz is at or above half the sample rate"),
        ("8-22", "expected FROM:TO:STEP"),
    ] {
        let out = avc(&["simulate", SPEC_15, "--sweep", arg]);
        assert_eq!(out.status.code(), Some(2), "{arg}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{arg}: {err}");
        assert!(out.stdout.is_empty());
    }
    let out = avc(&[
        "simulate",
        SPEC_15,
        "--sweep",
        "1:400:1",
        "--seconds",
        "3600",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("more than the limit of 100000 s"), "{err}");
    let out = avc(&["simulate", SPEC_15, "--sweep", "8:22:1", "--keep", "101"]);
    assert_eq!(out.status.code(), Some(2));
    let out = avc(&["simulate", STEPS, "--sweep", "8:22:1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("frequency_schedule"));
}

#[test]
fn design_shows_the_designed_lqr() {
    let out = avc(&["design", SPEC_15]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("LQR baseline (plant only"), "{text}");
    assert!(
        text.contains("LQR Ad - Bd K") && text.contains("gain margin"),
        "{text}"
    );
    let v = json_of(&["design", SPEC_15, "--json"]);
    let lqr = &v["lqr"];
    assert_eq!(lqr["weights"]["q"], 1.0);
    assert_eq!(lqr["K"].as_array().unwrap().len(), 1);
    for (_, e) in lqr["closed_loop_eigenvalues"].as_object().unwrap() {
        for z in e.as_array().unwrap() {
            let (re, im) = (z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
            assert!(re.hypot(im) < 1.0);
        }
    }
}

#[test]
fn an_lqr_without_a_stabilising_solution_names_its_weight() {
    let text = std::fs::read_to_string(SPEC_15)
        .unwrap()
        .replace(
            "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
            "A = [[0.0, 0.05], [-0.05, 0.0]]",
        )
        .replace("[law]", "[design.lqr]\nq = 0.0\n\n[law]");
    let p = scratch_spec("undamped.toml", &text);
    for args in [
        vec!["design", p.to_str().unwrap()],
        vec!["simulate", p.to_str().unwrap(), "--controller", "lqr"],
    ] {
        let out = avc(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("design.lqr.q") && err.contains("no stabilising solution"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn frequency_steps_run_the_designed_lqr_beside_the_printed_one() {
    let v = json_of(&["simulate", STEPS, "--seconds", "4", "--json"]);
    for s in v["segments"].as_array().unwrap() {
        let a = &s["attenuation_pct"];
        assert!(a["designed_lqr"].as_f64().unwrap().is_finite(), "{s}");
        assert!(a["lqr"].as_f64().unwrap().is_finite(), "{s}");
    }
    assert!(v["max_abs_u_v"]["designed_lqr"].as_f64().unwrap() <= 0.4);
    let out = avc(&["simulate", STEPS, "--controller", "lqr"]);
    assert_eq!(out.status.code(), Some(2));
}
