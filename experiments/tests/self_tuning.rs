//! The self-tuning experiment's typed result on a short run: two 1.5 s segments (18 -> 17 Hz) on the clock-level reference, every controller, and a short chirp.

use avc_design::Spec;
use avc_estimator::experiment::Scenario;
use avc_experiments::self_tuning::{
    run, Controller, EngineKind, Inputs, ScenarioResult, TableDesign,
};
use avc_experiments::self_tuning_paper::{self as paper, SelfTuning};

fn two_steps() -> Scenario {
    Scenario {
        name: "18 -> 17 Hz, 1.5 s each".into(),
        schedule: vec![[0.0, 18.0], [1.5, 17.0]],
        seconds: 3.0,
        amplitude: 0.05,
        noise_mm: 0.0,
        steps_s: vec![0.0, 1.5],
    }
}

#[test]
fn two_short_segments_give_every_figure_of_the_three_controllers() {
    let spec = Spec::from_toml(paper::SPEC).unwrap();
    let design = TableDesign::new(&spec, false).unwrap();
    let sc = two_steps();
    let r = run(
        &design,
        &Inputs {
            spec: &spec,
            scenario: &sc,
            controllers: &Controller::ALL,
            delay_ms: 200.0,
            engine: EngineKind::Model,
            seed: 1,
        },
    )
    .unwrap();
    assert_eq!(r.samples, 3000);
    assert_eq!(r.clocks_compared, 0);
    assert_eq!(r.segments.len(), 2);
    for (s, hz) in r.segments.iter().zip([18.0, 17.0]) {
        assert_eq!(s.hz, hz);
        assert_eq!(s.window_s, 0.75, "the second half of a 1.5 s segment");
        let (n, h, a) = (
            s.never_pct.unwrap(),
            s.host_pct.unwrap(),
            s.self_tuned_pct.unwrap(),
        );
        // Below saturation the member of the right frequency attenuates better than the 15 Hz
        // design, and the self-tuned run has found it.
        assert!(h > n + 2.0, "{hz} Hz: host {h} vs never {n}");
        assert!(a > n, "{hz} Hz: self {a} vs never {n}");
        assert_eq!(s.self_tuned_member_hz, Some(hz));
    }
    let sw = r.switching.as_ref().unwrap();
    assert_eq!(sw.to_right_ms.len(), 2);
    for ms in &sw.to_right_ms {
        let ms = ms.expect("the right member within the segment");
        assert!(ms > 0.0 && ms < 1000.0, "{ms} ms");
    }
    assert_eq!(sw.changes_per_step.len(), 2);
    assert!(sw.changes >= 2);
    assert!(sw.error_max_hz < 0.5, "{}", sw.error_max_hz);
    assert!(sw.tracking_pct > 50.0);
    let t = r.trace.as_ref().unwrap();
    assert_eq!(t.disturbance_hz.len(), 300, "one point per 10 ms");
    assert_eq!(t.member_hz[0], 15.0, "the reset member");
    assert_eq!(*t.member_hz.last().unwrap(), 17.0);
    // The guard on the switching transient never acted, across every switch of the three runs.
    assert_eq!(r.state_clamped, Some(0));
    // The typed result round-trips through JSON (the report stores it).
    let back: ScenarioResult = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(back, r);
}

#[test]
fn the_targets_are_judged_on_the_figures() {
    let spec = Spec::from_toml(paper::SPEC).unwrap();
    let design = TableDesign::new(&spec, false).unwrap();
    let go = |sc: &Scenario, c: &[Controller]| {
        run(
            &design,
            &Inputs {
                spec: &spec,
                scenario: sc,
                controllers: c,
                delay_ms: 200.0,
                engine: EngineKind::Model,
                seed: 1,
            },
        )
        .unwrap()
    };
    let steps = go(&two_steps(), &Controller::ALL);
    let chirp = go(
        &avc_experiments::self_tuning::chirp_scenario(&spec, [14.0, 16.0, 2.0], 0.05, false),
        &[Controller::SelfTuned],
    );
    assert!(chirp.segments.is_empty());
    assert!(chirp.switching.as_ref().unwrap().to_right_ms.is_empty());
    let mut st = SelfTuning {
        spec: spec.name.clone(),
        quick: true,
        steps: vec![steps.clone()],
        noisy: vec![steps],
        chirp: vec![chirp],
        rtl: None,
        targets: Vec::new(),
    };
    st.targets = paper::targets(&st);
    assert_eq!(st.targets.len(), 8);
    let rtl = st
        .targets
        .iter()
        .find(|t| t.target.starts_with("RTL"))
        .unwrap();
    assert!(!rtl.met, "no RTL run, not met");
    let guard = st
        .targets
        .iter()
        .find(|t| t.target == "state_clamped never set")
        .unwrap();
    assert!(guard.met, "{}", guard.measured);
    assert_eq!(guard.measured, "0 in all runs");
    // Made worse than host-retuned by 3 points: the first target fails and says where.
    st.steps[0].segments[0].self_tuned_pct = st.steps[0].segments[0].host_pct.map(|h| h - 3.0);
    let t = &paper::targets(&st)[0];
    assert!(!t.met);
    assert!(
        t.measured.contains("-3.00 points (18 Hz at 0.05 V)"),
        "{}",
        t.measured
    );
}
