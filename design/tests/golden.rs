//! Every SciPy reference case in tests/golden/design (and tests/golden/discrete with the discrete observer) matches the design to 1e-8 relative error, via TOML as the CLI reads it.

use avc_design::{design, Spec};
use serde_json::Value;
use std::path::PathBuf;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/design")
}

fn toml_rows(v: &Value) -> String {
    serde_json::to_string(v).expect("json")
}

/// Writes the golden case's input as a spec in TOML, the way a user would.
fn spec_text(input: &Value) -> String {
    let m = input["B"][0].as_array().expect("B").len();
    let limits = toml_rows(&input["u_f"]);
    format!(
        r#"name = "{name}"
[plant]
time_unit_s = {tu}
A = {a}
B = {b}
C = {c}
P = {p}
Q = {q}
[disturbance]
frequencies_hz = {f}
bias = {bias}
[design]
epsilon = {eps}
sigma = {sigma}
observer_process_noise = {w}
observer_measurement_noise = {v}
[law]
f_limit = {limits}
h_limit = {limits}
sample_period = {ts}
"#,
        name = input["name"].as_str().expect("name"),
        tu = input["time_unit_s"],
        a = toml_rows(&input["A"]),
        b = toml_rows(&input["B"]),
        c = toml_rows(&input["C"]),
        p = toml_rows(&input["P"]),
        q = toml_rows(&input["Q"]),
        f = toml_rows(&input["freqs_hz"]),
        bias = input.get("bias").and_then(Value::as_bool).unwrap_or(false),
        eps = input["eps"],
        sigma = input["sigma"],
        w = toml_rows(&input["W_diag"]),
        v = toml_rows(&input["V_diag"]),
        ts = input["Ts"],
    )
    .replace("limits", &format!("{m}"))
}

#[test]
fn golden_cases_match_scipy() {
    let mut cases = 0;
    let mut entries: Vec<_> = std::fs::read_dir(golden_dir())
        .expect("golden dir")
        .flatten()
        .collect();
    entries.sort_by_key(|e| e.path());
    for entry in entries {
        let text = std::fs::read_to_string(entry.path()).expect("read");
        let case: Value = serde_json::from_str(&text).expect("json");
        let spec = Spec::from_toml(&spec_text(&case["input"])).expect("spec");
        let d = design(&spec).unwrap_or_else(|e| panic!("{}: {e}", entry.path().display()));
        let expected = &case["expected"];
        for (key, m) in d.matrices() {
            let rows = expected[key]
                .as_array()
                .unwrap_or_else(|| panic!("{key} missing"));
            assert_eq!(rows.len(), m.nrows(), "{key} rows");
            let mut diff = 0.0f64;
            let mut scale = 0.0f64;
            for (i, row) in rows.iter().enumerate() {
                let row = row.as_array().expect("row");
                assert_eq!(row.len(), m.ncols(), "{key} cols");
                for (j, v) in row.iter().enumerate() {
                    let v = v.as_f64().expect("number");
                    diff = diff.max((m[(i, j)] - v).abs());
                    scale = scale.max(v.abs());
                }
            }
            let rel = diff / scale.max(f64::MIN_POSITIVE);
            assert!(
                rel <= 1e-8,
                "{}: {key} relative error {rel:.3e}",
                entry.path().display()
            );
        }
        let avc_design::design::Observer::Continuous { error_dynamics, .. } = &d.observer else {
            panic!("the default observer is continuous");
        };
        let eig = avc_design::linalg::spectral_abscissa(error_dynamics);
        let want = expected["observer_eigs_real"].as_f64().expect("eigs");
        assert!(
            (eig - want).abs() <= 1e-8 * want.abs(),
            "observer abscissa {eig} vs {want}"
        );
        cases += 1;
    }
    assert_eq!(cases, 8, "all eight golden cases ran");
}

fn relative_difference(m: &avc_design::linalg::Mat, want: &Value) -> f64 {
    let rows = want.as_array().expect("rows");
    assert_eq!(rows.len(), m.nrows(), "rows");
    let (mut diff, mut scale) = (0.0f64, 0.0f64);
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().expect("row");
        assert_eq!(row.len(), m.ncols(), "cols");
        for (j, v) in row.iter().enumerate() {
            let v = v.as_f64().expect("number");
            diff = diff.max((m[(i, j)] - v).abs());
            scale = scale.max(v.abs());
        }
    }
    diff / scale.max(f64::MIN_POSITIVE)
}

/// Every SciPy reference case of the discrete observer (tests/golden/discrete) matches S, K,
/// Ao, Bo_u, Bo_y to 1e-8 relative, and the observer's and both sampled loops' radii.
#[test]
fn golden_discrete_observer_matches_scipy() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/discrete");
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("golden dir")
        .flatten()
        .collect();
    entries.sort_by_key(|e| e.path());
    let mut cases = 0;
    for entry in entries {
        let text = std::fs::read_to_string(entry.path()).expect("read");
        let case: Value = serde_json::from_str(&text).expect("json");
        let name = entry.path().display().to_string();
        let continuous = spec_text(&case["input"]);
        let discrete = continuous.replace("[law]", "observer = \"discrete\"\n[law]");
        let d = design(&Spec::from_toml(&discrete).expect("spec"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let avc_design::design::Observer::Discrete(obs) = &d.observer else {
            panic!("{name}: not the discrete observer");
        };
        let expected = &case["expected"];
        let mut worst = Vec::new();
        for (key, m) in [
            ("S", &obs.S),
            ("K", &obs.K),
            ("Ao", &d.Ao),
            ("Bo_u", &d.Bo_u),
            ("Bo_y", &d.Bo_y),
        ] {
            let rel = relative_difference(m, &expected[key]);
            assert!(rel <= 1e-8, "{name}: {key} relative error {rel:.3e}");
            worst.push(format!("{key} {rel:.1e}"));
        }
        println!("{name}: {}", worst.join(", "));
        assert!(
            obs.residual <= 1e-12,
            "{name}: DARE residual {}",
            obs.residual
        );
        let close = |got: f64, key: &str| {
            let want = expected[key].as_f64().expect(key);
            assert!(
                (got - want).abs() <= 1e-8 * want.abs(),
                "{name}: {key} {got} vs {want}"
            );
        };
        close(d.observer_radius(), "spectral_radius");
        let radius = |d: &avc_design::Design| {
            let [a, b] = d.sampled_closed_loop_radii();
            a.max(b)
        };
        close(radius(&d), "sampled_loop_radius_discrete");
        let c = design(&Spec::from_toml(&continuous).expect("spec")).expect("continuous");
        close(radius(&c), "sampled_loop_radius_continuous");
        close(c.observer_radius(), "continuous_design_observer_radius");
        cases += 1;
    }
    assert_eq!(cases, 6, "all six discrete golden cases ran");
}
