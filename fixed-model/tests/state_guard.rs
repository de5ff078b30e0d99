//! The model's state guard: a guarded plan saturates its state writes and counts them (the count stops at its largest value); the same plan unguarded reports the overflow.

use avc_design::Spec;
use fixed_model::{FixedModel, ModelError};

/// The bank design's plan with its first exosystem pair made to grow (|lambda| > 1) and every
/// other row and the law's columns of the pair zero, as `testbench::guard_run` writes it.
fn growing_plan() -> avc_plan::Plan {
    let text = include_str!("../../examples/paper-frequency-steps.toml");
    let spec = Spec::from_toml(text).unwrap();
    let fp = avc_plan::family::plan_spec(&spec).unwrap();
    let mut p = fp.hardware().clone();
    assert!(p.state_guard);
    let (n, nx) = (p.n, p.n + p.r);
    let (a, b) = (n, n + 1);
    for i in 0..nx {
        for j in 0..nx {
            p.ao[i][j].raw = 0;
        }
        if i != a && i != b {
            p.bo_u[i].iter_mut().for_each(|c| c.raw = 0);
            p.bo_y[i].iter_mut().for_each(|c| c.raw = 0);
        }
    }
    for row in p.lambda.iter_mut().chain(p.psi.iter_mut()) {
        row[0].raw = 0;
        row[1].raw = 0;
    }
    for (i, j, sign) in [(a, a, 1), (b, b, 1), (a, b, -1), (b, a, 1)] {
        p.ao[i][j].raw = sign * p.ao[i][j].format.max_raw() as i64;
    }
    p
}

fn sine(k: u64, amplitude: f64) -> i64 {
    (amplitude * (2.0 * std::f64::consts::PI * 15.0 * k as f64 / 1000.0).sin()).round() as i64
}

#[test]
fn a_guarded_state_saturates_and_the_count_stops_at_its_largest_value() {
    let p = growing_plan();
    let io = Spec::from_toml(include_str!("../../examples/paper-frequency-steps.toml"))
        .unwrap()
        .io;
    let amplitude = p.adc_max as f64 * 0.6;
    let mut m = FixedModel::new(&p, &io);
    let mut clamped = 0u64;
    // The pair clamps in about one sample of ten: 700,000 samples pass the counter's 65,535.
    for k in 0..700_000 {
        m.step_codes(&[sine(k, amplitude)], true).unwrap();
        clamped += u64::from(m.last_clamped());
        if k % 1000 == 0 {
            for (i, s) in p.xhat.iter().enumerate() {
                assert!(
                    s.format.contains(m.xhat_raw()[i]),
                    "xhat[{i}] in its format"
                );
            }
        }
    }
    assert!(clamped > 65_535, "{clamped}");
    assert!(m.state_clamped());
    assert_eq!(m.state_clamps(), avc_plan::guard::MAX_STATE_CLAMPS);
    m.reset();
    assert!(!m.state_clamped() && m.state_clamps() == 0);
    // The same set without the guard: the model reports the overflow, it never wraps.
    let mut unguarded = p.clone();
    unguarded.state_guard = false;
    let mut u = FixedModel::new(&unguarded, &io);
    let e = (0..80_000)
        .find_map(|k| u.step_codes(&[sine(k, amplitude)], true).err())
        .expect("an overflow");
    assert!(matches!(e, ModelError::Overflow { .. }), "{e}");
}
