//! Tests of the designed LQR: the DARE against closed forms and value iteration, the spec's errors, the loop.

use super::*;
use crate::spec::Spec;

fn spec_with(extra: &str) -> String {
    crate::spec::DEFAULT_SPEC.replace("[law]", &format!("{extra}\n[law]"))
}

#[test]
fn scalar_dare_matches_its_closed_form() {
    // x = a^2 x - a^2 b^2 x^2 / (r + b^2 x) + q  <=>  b^2 x^2 + (r - a^2 r - q b^2) x - q r = 0
    for (a, b, q, r) in [
        (1.2, 0.5, 2.0, 0.3),
        (0.9, 1.0, 1.0, 1.0),
        (-1.5, 0.1, 1e-3, 10.0),
    ] {
        let x = dare(
            &Mat::from_element(1, 1, a),
            &Mat::from_element(1, 1, b),
            &Mat::from_element(1, 1, q),
            &Mat::from_element(1, 1, r),
        )
        .unwrap()[(0, 0)];
        let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
        let exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        assert!((x - exact).abs() <= 1e-10 * exact.abs(), "{x} vs {exact}");
    }
}

#[test]
fn dare_equals_the_limit_of_value_iteration() {
    let spec = Spec::default_spec();
    let p = spec.plant().unwrap();
    let (ad, bd) = zoh(&p.A, &p.B, 1.0);
    let q = p.C.transpose() * &p.C * 10.0;
    let r = Mat::identity(1, 1) * 0.5;
    let x = dare(&ad, &bd, &q, &r).unwrap();
    // The Riccati recursion from 0 converges to the stabilising solution (slowly: the plant's
    // poles are near 1), an algorithm independent of the doubling.
    let mut v = Mat::zeros(2, 2);
    for _ in 0..200_000 {
        let g = (&r + bd.transpose() * &v * &bd).try_inverse().unwrap();
        v = ad.transpose() * &v * &ad - ad.transpose() * &v * &bd * g * bd.transpose() * &v * &ad
            + &q;
    }
    assert!(fro(&(&x - &v)) <= 1e-8 * fro(&x), "{x} vs {v}");
    assert!(dare_residual(&ad, &bd, &q, &r, &x) < 1e-12);
}

#[test]
fn default_lqr_is_stable_and_saturates_at_the_actuator_limit() {
    let spec = Spec::default_spec();
    let d = design_lqr(&spec).unwrap();
    assert!(!d.from_spec);
    for (_, e) in d.closed_loop_eigenvalues() {
        assert!(e.iter().all(|z| z.norm() < 1.0), "{e:?}");
    }
    assert_eq!(d.limit, vec![0.4]);
    let m = d.margins.unwrap();
    if let Some(gm) = m.gain_margin_db {
        assert!(gm > 0.0);
    }
    let mut c = DesignedLqr::new(&d);
    let run = crate::workpiece::run(&spec, 0.2, 3000, Some(&mut c)).unwrap();
    assert!(run
        .u
        .iter()
        .flatten()
        .all(|u| u.is_finite() && u.abs() <= 0.4));
}

#[test]
fn weights_come_from_the_spec() {
    let spec = Spec::from_toml(&spec_with("[design.lqr]\nq = 1e4\nr = 2.0")).unwrap();
    let d = design_lqr(&spec).unwrap();
    assert!(d.from_spec);
    assert_eq!(
        d.weights,
        LqrWeights {
            q: 1e4,
            r: 2.0,
            w: 1e-4,
            v: 1e-4
        }
    );
    let weak = design_lqr(&Spec::default_spec()).unwrap();
    assert!(d.k.norm() > weak.k.norm());
}

#[test]
fn bad_weights_name_their_field() {
    for (text, field) in [
        ("[design.lqr]\nr = -1.0", "design.lqr.r"),
        ("[design.lqr]\nv = 0.0", "design.lqr.v"),
        ("[design.lqr]\nq = 1e300", "design.lqr.q"),
        ("[design.lqr]\nw = nan", "design.lqr.w"),
    ] {
        let e = Spec::from_toml(&spec_with(text)).unwrap_err().to_string();
        assert!(e.contains(field), "{text}: {e}");
    }
    let e = Spec::from_toml(&spec_with("[design.lqr]\nqq = 1.0"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("qq"), "{e}");
}

#[test]
fn no_stabilising_solution_names_the_weight() {
    // An undamped plant mode with q = 0: the control Riccati equation does not see the mode,
    // so it has no stabilising solution; with w = 0 the filter's has none either.
    let undamped = spec_with("[design.lqr]\nq = 0.0").replace(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[0.0, 0.05], [-0.05, 0.0]]",
    );
    let spec = Spec::from_toml(&undamped).unwrap();
    let e = design_lqr(&spec).unwrap_err().to_string();
    assert!(
        e.contains("design.lqr.q") && e.contains("no stabilising solution"),
        "{e}"
    );
    let spec = Spec::from_toml(&undamped.replace("q = 0.0", "w = 0.0")).unwrap();
    let e = design_lqr(&spec).unwrap_err().to_string();
    assert!(
        e.contains("design.lqr.w") && e.contains("no stabilising solution"),
        "{e}"
    );
}
