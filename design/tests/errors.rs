//! Every way a spec can fail to be designed gives a message naming the field or the reason.

use avc_design::{design, Spec};

const BASE: &str = include_str!("../../examples/paper-10hz.toml");

/// The default spec with one line replaced.
fn with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test setup: {from:?} not in the spec");
    BASE.replacen(from, to, 1)
}

fn error_of(text: &str) -> String {
    match Spec::from_toml(text).and_then(|s| design(&s)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn wrong_dimensions() {
    insta::assert_snapshot!(error_of(&with("B = [[5.9012], [-1.7342]]", "B = [[5.9012], [-1.7342], [1.0]]")), @"spec field `plant.B`: expected 2 rows, got 3");
    insta::assert_snapshot!(error_of(&with("P = [[0.8374, -3.6405], [-0.2496, 1.1226]]", "P = [[0.8374], [-0.2496]]")), @"spec field `plant.P`: expected 2 columns, got 1 (the disturbance section gives r = 2 exosystem states)");
    insta::assert_snapshot!(error_of(&with("observer_process_noise = [1e-4, 1e-4, 1e-2, 1e-2]", "observer_process_noise = [1e-4, 1e-4]")), @"spec field `design.observer_process_noise`: expected 4 entries, got 2");
}

#[test]
fn non_finite_numbers() {
    insta::assert_snapshot!(error_of(&with("A = [[-0.0224, 0.0479]", "A = [[nan, 0.0479]")), @"spec field `plant.A`: entry [0][0] is not a finite number");
    insta::assert_snapshot!(error_of(&with("sigma = 0.15", "sigma = inf")), @"spec field `design.sigma`: must be a finite number > 0, got inf");
}

#[test]
fn unknown_field_and_bad_value() {
    let e = error_of(&with("alpha = 0.1", "alhpa = 0.1"));
    assert!(e.contains("unknown field `alhpa`"), "{e}");
    insta::assert_snapshot!(error_of(&with("alpha = 0.1", "alpha = 1.5")), @"spec field `law.alpha`: must lie in (0, 1), got 1.5");
}

#[test]
fn not_stabilisable() {
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[0.01, 0.0], [0.0, -0.0937]]",
    );
    let text = text.replacen("B = [[5.9012], [-1.7342]]", "B = [[0.0], [-1.7342]]", 1);
    insta::assert_snapshot!(error_of(&text), @"(A, B) is not stabilisable: the mode at 0.010000 cannot be moved by the input (PBH rank margin 0.00e0)");
}

#[test]
fn not_observable() {
    // x1 is decoupled from y: the regulator equations are solvable, the observer is not.
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[-0.1, 0.0], [0.0, -0.2]]",
    );
    let text = text.replacen("C = [[0.1241, 0.4240]]", "C = [[0.0, 0.4240]]", 1);
    let e = error_of(&text);
    assert!(
        e.starts_with("(Abar, Cbar) is not observable: the mode at -0.100000 is invisible in y"),
        "{e}"
    );
}

#[test]
fn transmission_zero_at_the_disturbance() {
    // G(s) = (s^2 + w^2) / (s^3 + ...): a zero exactly at the 10 Hz disturbance.
    let w2 = (2.0 * std::f64::consts::PI * 10.0 * 1e-3f64).powi(2);
    let text = format!(
        "name = \"zero\"\n[plant]\nA = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-0.001, -0.03, -0.3]]\nB = [[0.0], [0.0], [1.0]]\nC = [[{w2}, 0.0, 1.0]]\nP = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]\nQ = [[0.0, 0.0]]\n[disturbance]\nfrequencies_hz = [10.0]\n"
    );
    let e = error_of(&text);
    assert!(e.starts_with("the regulator equations (3) have no solution: the plant has a transmission zero at the disturbance eigenvalue 0.000000+0.062832i"), "{e}");
}

#[test]
fn riccati_without_stabilising_solution() {
    // Reached through the solver directly: with (A, B) stabilisable and eps > 0 the design's own
    // Riccati equation always has one, so the spec-level check above fires first.
    use avc_design::linalg::{care, Mat};
    let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let g = Mat::zeros(2, 2);
    let e = care(&a, &g, &Mat::identity(2, 2), "the test Riccati equation")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("the test Riccati equation has no stabilising solution"),
        "{e}"
    );
}

#[test]
fn printed_matrices_are_reported_not_silently_used() {
    let text = include_str!("../../examples/paper-as-printed.toml");
    let d = design(&Spec::from_toml(text).unwrap()).unwrap();
    let w = d.warnings.join("\n");
    assert!(w.contains("do not satisfy (3)"), "{w}");
    assert!(w.contains("do not satisfy (4)"), "{w}");
    assert!(w.contains("the given observer gain L is unstable"), "{w}");
    assert!(w.contains("+0.39"), "{w}");
}

#[test]
fn disturbance_above_nyquist() {
    insta::assert_snapshot!(error_of(&with("frequencies_hz = [10.0]", "frequencies_hz = [600.0]")), @"spec field `disturbance.frequencies_hz`: entry 0 (600 Hz) is not below the Nyquist frequency 500 Hz of the sample period");
}
