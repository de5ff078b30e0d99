//! The estimators and the selector: named cases, identities, the widths at the extremes, refused settings, and a noisy closed-loop run without chatter.

use avc_estimator::experiment::{self, Kind, Scenario, Tracker, Tuning};
use avc_estimator::grid::{leak, GRID_POINTS};
use avc_estimator::metrics::figures;
use avc_estimator::phase::{PhaseEstimator, PhaseKind, LEAK_SHIFT};
use avc_estimator::prefilter::Prefilter;
use avc_estimator::zero_crossing::{ZeroCrossing, HALF_PERIODS, MAX_SUM};
use avc_estimator::{Family, Selector, SelectorTable, INPUT_BITS};

const FS: f64 = 1000.0;
const MAX_IN: i64 = (1 << (INPUT_BITS - 1)) - 1;

fn family() -> Family {
    Family::new((0..25).map(|k| 8.0 + 0.5 * k as f64).collect(), FS).unwrap()
}

/// A quadrature pair of amplitude `a` at `hz`, sample k (the test input; rounded to integers).
fn pair(a: f64, hz: f64, k: usize, phase: f64) -> (i64, i64) {
    let t = 2.0 * std::f64::consts::PI * hz * k as f64 / FS + phase;
    ((a * t.cos()).round() as i64, (a * t.sin()).round() as i64)
}

/// Runs `kind` on a pure pair for `samples` and returns the active member after each sample.
fn run_pure(kind: Kind, segments: &[(f64, usize)], a: f64, reset: usize) -> Vec<usize> {
    let fam = family();
    let tuning = Tuning::default();
    let (mut tr, table) = Tracker::new(kind, &fam, &tuning).unwrap();
    let mut sel = Selector::new(table, reset);
    let mut out = Vec::new();
    let mut phase = 0.0;
    let mut k0 = 0;
    for &(hz, n) in segments {
        for k in 0..n {
            let xi = pair(a, hz, k, phase);
            let est = tr.step(xi, xi.0 >> 3, FS);
            out.push(sel.step(est.map(|e| e.0)));
        }
        phase += 2.0 * std::f64::consts::PI * hz * n as f64 / FS;
        k0 += n;
    }
    assert_eq!(out.len(), k0);
    out
}

#[test]
fn a_pure_sinusoid_at_each_member_gives_that_member() {
    let fam = family();
    for kind in [
        Kind::ZeroCrossingXi,
        Kind::CrossDotXi,
        Kind::SecondDifferenceXi,
    ] {
        for (m, &hz) in fam.frequencies_hz.iter().enumerate() {
            let active = run_pure(kind, &[(hz, 2000)], 20_000.0, 14);
            assert_eq!(
                active[1000..].iter().filter(|&&a| a != m).count(),
                0,
                "{kind:?} at {hz} Hz"
            );
        }
    }
}

#[test]
fn a_step_changes_member_within_the_window_and_the_settling_time() {
    let fam = family();
    let t = Tuning::default();
    for (from, to) in [(18.0, 14.0), (8.0, 20.0), (20.0, 8.0), (15.0, 15.5)] {
        let active = run_pure(
            Kind::ZeroCrossingXi,
            &[(from, 3000), (to, 3000)],
            20_000.0,
            14,
        );
        let right = fam.nearest(to);
        let first = (3000..6000).find(|&k| active[k] == right).unwrap() - 3000;
        // The ring refills with `halves` half periods of the new frequency, then the selector
        // settles; one extra half period for the crossing in flight.
        let bound =
            ((t.halves + 1) as f64 * FS / (2.0 * to)).ceil() as usize + t.settle_samples as usize;
        assert!(
            first <= bound,
            "{from} -> {to} Hz: {first} samples, bound {bound}"
        );
        assert!(active[3000 + first..].iter().all(|&a| a == right));
    }
}

#[test]
fn every_member_frequency_keys_to_itself() {
    let fam = family();
    let t = Tuning::default();
    let zc = ZeroCrossing::new(0, t.halves).unwrap();
    let zc_table = SelectorTable::new(&fam, t.hysteresis_hz, 40, |g| zc.key_at(FS, g)).unwrap();
    let p = PhaseEstimator::new(PhaseKind::CrossDot, &fam, 1).unwrap();
    let grid = p.grid();
    assert_eq!((grid.frac_bits, grid.origin), (4, 104));
    let p_table = SelectorTable::new(&fam, t.hysteresis_hz, 40, |g| grid.key_at(g)).unwrap();
    for (m, &hz) in fam.frequencies_hz.iter().enumerate() {
        assert_eq!(
            zc_table.nearest(zc.key_at(FS, hz)),
            m,
            "zero crossings at {hz} Hz"
        );
        assert_eq!(p_table.nearest(grid.key_at(hz)), m, "grid at {hz} Hz");
        assert_eq!(fam.nearest(hz), m);
    }
}

#[test]
fn a_square_wave_of_known_period_counts_exactly() {
    for halves in [2, 4, 6, 8] {
        let mut zc = ZeroCrossing::new(10, halves).unwrap();
        let mut last = None;
        for k in 0..2000 {
            let x = if (k / 37) % 2 == 0 { 1000 } else { -1000 };
            last = zc.step(x).or(last);
        }
        assert_eq!(last, Some(37 * halves as u16), "{halves} half periods");
    }
}

#[test]
fn the_selector_settles_exactly_and_holds_inside_the_hysteresis() {
    let fam = family();
    // A key in Hz x 16: the grid's own key.
    let key = |hz: f64| (hz * 16.0).ceil() as i64;
    let table = SelectorTable::new(&fam, 0.125, 5, key).unwrap();
    let mut sel = Selector::new(table.clone(), 14); // 15 Hz
                                                    // 15.3 Hz is nearer 15.5, but inside the hysteresis above the 15.25 boundary.
    for _ in 0..100 {
        assert_eq!(sel.step(Some(key(15.3))), 14);
    }
    // 15.5 Hz: switches on exactly the fifth sample.
    for i in 1..=5 {
        let a = sel.step(Some(key(15.5)));
        assert_eq!(a, if i < 5 { 14 } else { 15 }, "sample {i}");
    }
    // Alternating targets never settle; an invalid estimate clears the count.
    for i in 0..100 {
        let k = if i % 4 < 2 { key(17.0) } else { key(18.0) };
        assert_eq!(sel.step(Some(k)), 15);
    }
    for _ in 0..4 {
        sel.step(Some(key(12.0)));
    }
    assert_eq!(sel.step(None), 15);
    for _ in 0..4 {
        assert_eq!(sel.step(Some(key(12.0))), 15);
    }
    assert_eq!(sel.step(Some(key(12.0))), 8);
}

#[test]
fn widths_hold_at_the_extremes_of_amplitude_and_frequency() {
    let fam = family();
    // The largest input at the grid's ends and beyond, and a full-scale square wave.
    for kind in [PhaseKind::CrossDot, PhaseKind::SecondDifference] {
        let mut p = PhaseEstimator::new(kind, &fam, 1).unwrap();
        let top = p.grid().hz(GRID_POINTS - 1);
        for hz in [0.5, 6.5, 8.0, 20.0, top, 60.0, 250.0] {
            for k in 0..3000 {
                let x = pair(MAX_IN as f64, hz, k, 0.3);
                let x = (x.0.clamp(-MAX_IN, MAX_IN), x.1.clamp(-MAX_IN, MAX_IN));
                p.step(x);
                let (n, d) = p.registers();
                // (b): < 2^41; (c): N < 2^43, R < 2^41 (the module's width proofs).
                assert!(
                    n.abs() < 1 << 43 && d.abs() < 1 << 41,
                    "{kind:?} {hz} Hz: {n} {d}"
                );
            }
        }
        for k in 0..3000 {
            let s = if k % 2 == 0 { MAX_IN } else { -MAX_IN };
            p.step((s, -s));
            let (n, d) = p.registers();
            assert!(n.abs() < 1 << 43 && d.abs() < 1 << 41);
        }
        for (c, s) in p.rom() {
            match kind {
                PhaseKind::CrossDot => {
                    assert!((0..=1 << 17).contains(c) && (0..=1 << 17).contains(s))
                }
                PhaseKind::SecondDifference => assert!((0..1 << 19).contains(c) && *s == 0),
            }
        }
    }
    // Zero crossings: the slowest input saturates the half-period count, never the sum.
    let mut zc = ZeroCrossing::new(0, HALF_PERIODS).unwrap();
    for k in 0..100_000 {
        let x = if (k / 254) % 2 == 0 { MAX_IN } else { -MAX_IN };
        let e = zc.step(x);
        assert!(zc.sum() <= MAX_SUM && e.is_none_or(|s| s == 8 * 254));
    }
    // A stopped input: the last estimate holds until a half period saturates, then none.
    for k in 0..1000 {
        let e = zc.step(MAX_IN);
        assert!(zc.sum() <= MAX_SUM);
        if k >= 255 {
            assert_eq!(e, None, "sample {k}");
        }
    }
    // The prefilter keeps 18 bits at full-scale alternation.
    let mut f = Prefilter::default();
    for k in 0..1000 {
        let y = f.step(if k % 2 == 0 { MAX_IN } else { -MAX_IN });
        assert!(y.abs() <= MAX_IN);
    }
    // The leaky integrator's bound (M + 1) 2^s.
    let m = 1i64 << 35;
    let mut a = 0;
    for k in 0..10_000 {
        a = leak(a, if k % 3 == 0 { -m } else { m }, LEAK_SHIFT);
        assert!(a.abs() <= (m + 1) << LEAK_SHIFT);
    }
}

#[test]
fn the_estimators_are_deterministic_integer_machines() {
    // Same input twice, same outputs bit for bit (no hidden float state).
    let fam = family();
    let t = Tuning::default();
    for kind in Kind::ALL {
        let run = || {
            let (mut tr, _) = Tracker::new(kind, &fam, &t).unwrap();
            (0..3000)
                .map(|k| {
                    let x = pair(5000.0, 13.0, k, 0.0);
                    tr.step(x, x.1 >> 2, FS).map(|e| e.0)
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run(), "{kind:?}");
    }
}

#[test]
fn bad_settings_are_refused_with_the_field() {
    let fam = family();
    let key = |hz: f64| (hz * 16.0).ceil() as i64;
    let msg = |r: Result<SelectorTable, fixed_model::ModelError>| r.unwrap_err().to_string();
    assert!(msg(SelectorTable::new(&fam, 0.0, 40, key)).contains("`hysteresis_hz`"));
    assert!(msg(SelectorTable::new(&fam, 0.25, 40, key)).contains("`hysteresis_hz`"));
    assert!(msg(SelectorTable::new(&fam, 0.1, 0, key)).contains("`settle_samples`"));
    assert!(msg(SelectorTable::new(&fam, 0.1, 70_000, key)).contains("`settle_samples`"));
    // Too coarse a key for the hysteresis: thresholds cannot be ordered.
    assert!(msg(SelectorTable::new(&fam, 0.2, 40, |hz| hz.ceil() as i64)).contains("resolution"));
    let one = Family::new(vec![15.0], FS).unwrap_err().to_string();
    assert!(
        one.contains("`family.frequencies_hz`") && one.contains("1 members"),
        "{one}"
    );
    assert!(Family::new(vec![15.0, 14.0], FS).is_err());
    assert!(Family::new(vec![15.0, 200.0], FS).is_err());
    let fast = Family::new(vec![8.0, 8.5], 10_000.0).unwrap();
    let e = avc_estimator::zero_crossing::check_family(&fast)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`family.frequencies_hz`") && e.contains("625.0 samples"),
        "{e}"
    );
    assert!(avc_estimator::zero_crossing::check_family(&fam).is_ok());
    assert!(ZeroCrossing::new(0, 3)
        .unwrap_err()
        .to_string()
        .contains("`halves`"));
    assert!(ZeroCrossing::new(-1, 4)
        .unwrap_err()
        .to_string()
        .contains("`schmitt`"));
}

#[test]
fn the_spec_noise_causes_no_chatter_closed_loop() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/paper-frequency-steps.toml"
    ))
    .unwrap();
    let spec = avc_design::Spec::from_toml(&text).unwrap();
    let members = experiment::Members::of_spec(&spec).unwrap();
    let fam = &members.family;
    assert_eq!(*fam, family());
    assert_eq!(fam.frequencies_hz[members.reset], 15.0);
    // The reset member's proven bound of xhat[3], 62.8 in 22 fraction bits, takes 28 bits: an
    // 18-bit tap with 5 bits of gain shifts by 6; the widest member's by 7, the hardware's.
    assert_eq!(
        avc_estimator::exosystem_shift(&members.plans[members.reset]),
        6
    );
    assert_eq!(avc_estimator::family_exosystem_shift(&members.plans), 7);
    let noise = experiment::spec_noise_mm(&spec);
    assert!((noise - 0.01).abs() < 1e-12);
    let sc = Scenario {
        name: "18 -> 17 Hz, 0.05 V, noise".into(),
        schedule: vec![[0.0, 18.0], [4.0, 17.0]],
        seconds: 8.0,
        amplitude: 0.05,
        noise_mm: noise,
        steps_s: vec![0.0, 4.0],
    };
    let trace = experiment::run(
        &spec,
        &members,
        &sc,
        Kind::ZeroCrossingXi,
        &Tuning::default(),
        7,
    )
    .unwrap();
    let f = figures(&trace, &sc, fam);
    assert_eq!(f.steady_changes, 0, "{f:?}");
    assert!(
        f.to_right_ms.iter().all(|m| m.is_some_and(|ms| ms < 500.0)),
        "{f:?}"
    );
    assert!(f.changes_per_step.iter().all(|&c| c <= 2), "{f:?}");
    assert!(f.error_max_hz < 0.75, "{f:?}");
}
