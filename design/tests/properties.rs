//! Algebraic identities of the design over random plants, and the paper's own Riccati numbers.

use avc_design::linalg::{care_terms, lyapunov, relative_residual, term, Mat};
use avc_design::spec::{DisturbanceSpec, PlantSpec, Spec};
use avc_design::{design, Design};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

const TOL: f64 = 1e-9;

fn rows(m: &Mat) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// A random spec: A = -damping I + coupling, so (A, B) is stabilisable; two frequencies.
fn random_spec(n: usize, m: usize, vals: &[f64]) -> Spec {
    let mut k = 0;
    let mut next = |s: f64| {
        k += 1;
        vals[k % vals.len()] * s
    };
    let a = Mat::from_fn(n, n, |i, j| next(0.05) - if i == j { 0.08 } else { 0.0 });
    let b = Mat::from_fn(n, m, |_, _| next(1.0));
    let c = Mat::from_fn(m, n, |_, _| next(0.5));
    let p = Mat::from_fn(n, 4, |_, _| next(1.0));
    let q = Mat::from_fn(m, 4, |_, _| next(0.5));
    let mut spec = Spec::default_spec();
    spec.name = "random".into();
    spec.plant = PlantSpec {
        time_unit_s: 1e-3,
        A: rows(&a),
        B: rows(&b),
        C: rows(&c),
        P: rows(&p),
        Q: rows(&q),
    };
    spec.disturbance = DisturbanceSpec {
        frequencies_hz: vec![9.0, 23.0],
        bias: false,
    };
    spec.design.observer_process_noise = None;
    spec.design.observer_measurement_noise = None;
    spec.design.epsilon = 0.01;
    spec.law.h_limit = vec![0.3; m];
    spec.law.f_limit = vec![0.3; m];
    spec
}

fn check_identities(d: &Design, eps: f64) {
    let pl = &d.plant;
    let (n, r) = (d.n(), d.r());
    let reg = relative_residual(&[
        term(1.0, &[&d.Phi, &d.Omega]),
        term(-1.0, &[&pl.A, &d.Phi]),
        term(-1.0, &[&pl.B, &d.Lambda]),
        term(-1.0, &[&pl.P]),
    ]);
    assert!(reg < TOL, "(3) residual {reg}");
    let out = relative_residual(&[term(1.0, &[&pl.C, &d.Phi]), term(1.0, &[&pl.Q])]);
    assert!(out < TOL, "(3) output residual {out}");
    let psi = relative_residual(&[
        term(-1.0, &[&pl.A, &d.Psi]),
        term(1.0, &[&d.Psi, &d.Omega]),
        term(1.0, &[&pl.B, &d.Lambda]),
    ]);
    assert!(psi < TOL, "(4) residual {psi}");
    let g = &pl.B * pl.B.transpose();
    let ric = relative_residual(&care_terms(&pl.A, &g, &(Mat::identity(n, n) * eps), &d.Pi));
    assert!(ric < TOL, "Riccati residual {ric}");
    // X_I: multiply back through the Lyapunov equation and the level-set scaling.
    let acl = &pl.A + &pl.B * &d.F;
    let x = lyapunov(&acl, &Mat::identity(n, n), "check").unwrap();
    let ratio = x.norm() / d.X_I.norm();
    let lyap = relative_residual(&[
        term(1.0, &[&acl.transpose(), &d.X_I]),
        term(1.0, &[&d.X_I, &acl]),
        term(1.0 / ratio, &[&Mat::identity(n, n)]),
    ]);
    assert!(lyap < TOL, "SI Lyapunov residual {lyap}");
    // ZOH: Ao is exp of the error dynamics; log-free check: Ao commutes with the generator.
    let avc_design::design::Observer::Continuous { error_dynamics, .. } = &d.observer else {
        panic!("the default observer is continuous");
    };
    let comm = relative_residual(&[
        term(1.0, &[&d.Ao, error_dynamics]),
        term(-1.0, &[error_dynamics, &d.Ao]),
    ]);
    assert!(comm < TOL, "Ao commutation residual {comm}");
    assert!(avc_design::linalg::spectral_radius(&d.Ao) < 1.0);
    for r in &d.residuals {
        assert!(r.relative < TOL, "{}: {}", r.equation, r.relative);
    }
    assert_eq!(d.Ao.nrows(), n + r);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: RngSeed::Fixed(48), .. ProptestConfig::default() })]
    #[test]
    fn random_plants_satisfy_every_equation(n in 2usize..=6, m in 1usize..=2, vals in prop::collection::vec(-1.0f64..1.0, 97)) {
        let spec = random_spec(n, m, &vals);
        match design(&spec) {
            Ok(d) => check_identities(&d, spec.design.epsilon),
            // Random plants can be unobservable or have a zero at a disturbance frequency:
            // those are refused with a reason, which is the correct answer, not this test's subject.
            Err(e) => {
                let msg = e.to_string();
                // The expected refusals are rejected (not counted); any other refusal fails.
                prop_assert!(msg.contains("not observable") || msg.contains("transmission zero"), "unexpected: {}", msg);
                prop_assume!(false, "refused: {}", msg);
            }
        }
    }
}

#[test]
fn paper_riccati_reproduces_printed_pi_and_f() {
    let d = design(&Spec::default_spec()).unwrap();
    let round4 = |v: f64| (v * 1e4).round() / 1e4;
    let pi: Vec<f64> = d.Pi.iter().map(|v| round4(*v)).collect();
    // column-major: [Pi11, Pi21, Pi12, Pi22]; the printed lower-left -0.0028 is a sign typo.
    assert_eq!(pi, vec![0.0075, 0.0028, 0.0028, 0.0120]);
    let f: Vec<f64> = d.F.iter().map(|v| round4(*v)).collect();
    assert_eq!(f, vec![-0.0059, 0.0007]);
}

#[test]
fn regulator_solution_of_the_paper_plant() {
    let d = design(&Spec::default_spec()).unwrap();
    let round4 = |v: f64| (v * 1e4).round() / 1e4;
    assert_eq!(
        (round4(d.Lambda[(0, 0)]), round4(d.Lambda[(0, 1)])),
        (1.3506, -1.2444)
    );
}

#[test]
fn default_float_loop_attenuates_10hz() {
    let spec = Spec::default_spec();
    let d = design(&spec).unwrap();
    let off = avc_design::workpiece::run(&spec, 0.2, 10_000, None).unwrap();
    let mut c = avc_design::FloatController::new(&d);
    let on = avc_design::workpiece::run(&spec, 0.2, 10_000, Some(&mut c)).unwrap();
    let att = avc_design::workpiece::attenuation(&off, &on, 0, 2000);
    assert!(att > 0.6, "attenuation {att}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, rng_seed: RngSeed::Fixed(32), .. ProptestConfig::default() })]
    /// The discrete observer on random plants: its DARE holds (residual recomputed here from S),
    /// K is the gain of S, Ao = Ad - K Cbar with Ad, Bd the hold of the augmented plant, and the
    /// observer is stable; or the sampled pair is refused as not detectable.
    #[test]
    fn random_plants_discrete_observer(n in 2usize..=6, m in 1usize..=2, vals in prop::collection::vec(-1.0f64..1.0, 97)) {
        let mut spec = random_spec(n, m, &vals);
        spec.design.observer = avc_design::spec::ObserverKind::Discrete;
        match design(&spec) {
            Ok(d) => {
                let avc_design::design::Observer::Discrete(o) = &d.observer else {
                    panic!("not discrete");
                };
                let r = d.r();
                let ts = spec.law.sample_period;
                let cbar = avc_design::linalg::block(&[&[&d.plant.C, &Mat::zeros(m, r)]]);
                let w = Mat::from_diagonal(&nalgebra::DVector::from_vec([vec![1e-4 * ts; n], vec![1e-2 * ts; r]].concat()));
                let v = Mat::identity(m, m) * (1e-4 / ts);
                let g = (&cbar * &o.S * cbar.transpose() + &v).try_inverse().unwrap();
                let res = relative_residual(&[
                    term(1.0, &[&o.Ad, &o.S, &o.Ad.transpose()]),
                    term(-1.0, &[&o.S]),
                    term(-1.0, &[&o.Ad, &o.S, &cbar.transpose(), &g, &cbar, &o.S, &o.Ad.transpose()]),
                    term(1.0, &[&w]),
                ]);
                prop_assert!(res < TOL, "DARE residual {}", res);
                let k = &o.Ad * &o.S * cbar.transpose() * &g;
                prop_assert!((&k - &o.K).norm() <= 1e-12 * k.norm());
                prop_assert!((&o.Ad - &o.K * &cbar - &d.Ao).norm() <= 1e-14 * o.Ad.norm());
                prop_assert_eq!(&d.Bo_u, &o.Bd);
                prop_assert_eq!(&d.Bo_y, &o.K);
                prop_assert!(avc_design::linalg::spectral_radius(&d.Ao) < 1.0);
            }
            Err(e) => {
                let msg = e.to_string();
                // The expected refusals are rejected (not counted); any other refusal fails.
                prop_assert!(msg.contains("not detectable") || msg.contains("transmission zero"), "unexpected: {}", msg);
                prop_assume!(false, "refused: {}", msg);
            }
        }
    }
}
