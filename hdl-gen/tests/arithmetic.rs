//! The IR, evaluated on raw integers, computes exactly the plan's documented sample.
mod common;

use avc_plan::Plan;
use common::{Lcg, Reference};
use hdl_gen::ir::{Sink, Source};

/// Returns how often (h clamp, f clamp, in_si, phi1 decayed) happened.
fn compare_on_random_states(plan: &Plan, seed: u64, cases: usize) -> [usize; 4] {
    let mut seen = [0usize; 4];
    let (_, graph, _) = hdl_gen::lower_plan::build(plan, false).expect("builds");
    let pieces_graph = hdl_gen::passes::for_pieces(graph.clone());
    pieces_graph
        .check()
        .expect("the passes keep the IR's invariants");
    assert!(
        pieces_graph
            .nodes
            .iter()
            .any(|n| n.name.starts_with('w') && matches!(n.op, hdl_gen::ir::Op::MulSum(_))),
        "w is a sum on the multiplier"
    );
    let mut rng = Lcg(seed);
    let (n, m, r) = (plan.n, plan.m, plan.r);
    let one = plan.phi_one() as i128;
    for case in 0..cases {
        let mut st = Reference::reset(plan);
        st.xhat = (0..n + r).map(|_| rng.int(-(1 << 14), 1 << 14)).collect();
        st.phi1 = rng.int(one / 20, one);
        st.phi2 = if case % 5 == 0 {
            plan.alpha_raw as i128
        } else {
            rng.int(one / 20, one)
        };
        st.counter = rng.int(0, plan.t0_samples as i128) as u64;
        st.in_si = rng.next_f64() > -0.5;
        let enable = rng.next_f64() > -0.6;
        let adc: Vec<i128> = (0..m).map(|_| rng.int(-2000, 2000)).collect();
        let u_applied: Vec<i128> = (0..m).map(|_| rng.int(-800, 800)).collect();
        let before = st.clone();
        let read = |s: Source| match s {
            Source::Xhat(i) => before.xhat[i],
            Source::Phi1 => before.phi1,
            Source::Phi2 => before.phi2,
            Source::InSiPending => i128::from(before.in_si),
            Source::T0Reached => i128::from(before.counter >= plan.t0_samples),
            Source::Enable => i128::from(enable),
            Source::AdcCode(c) => adc[c],
            Source::UApplied(c) => u_applied[c],
            // the graph is built without a bank: coefficients are constants
            Source::Coef(k) => panic!("no bank word {k} in a constant-coefficient graph"),
        };
        let values = graph.evaluate(&read).expect("no overflow");
        // The graph the multipliers in pieces are built from (sums of products, differences on
        // the multiplier, narrowings folded) gives every sink the same value.
        let passed = pieces_graph
            .evaluate(&read)
            .expect("no overflow after the passes");
        for &(sink, _) in &graph.sinks {
            assert_eq!(
                passed[pieces_graph.sink(sink).expect("sink kept")],
                values[graph.sink(sink).expect("sink")],
                "case {case}: {sink:?} after the passes"
            );
        }
        st.update(plan, enable, &adc, &u_applied);
        let got = |s: Sink| values[graph.sink(s).expect("sink")];
        for i in 0..n + r {
            assert_eq!(got(Sink::Xhat(i)), st.xhat[i], "case {case}: xhat{i}");
        }
        assert_eq!(got(Sink::Phi1), st.phi1, "case {case}: phi1");
        seen[2] += usize::from(st.in_si);
        seen[3] += usize::from(st.phi1 != before.phi1 && enable);
        assert_eq!(got(Sink::Phi2), st.phi2, "case {case}: phi2");
        assert_eq!(got(Sink::InSiPending) != 0, st.in_si, "case {case}: in_si");
        for c in 0..m {
            assert_eq!(got(Sink::DacPending(c)), st.dac[c], "case {case}: dac{c}");
            assert_eq!(
                got(Sink::HSaturated(c)) != 0,
                st.h_sat[c],
                "case {case}: h_sat{c}"
            );
            assert_eq!(
                got(Sink::FSaturated(c)) != 0,
                st.f_sat[c],
                "case {case}: f_sat{c}"
            );
            seen[0] += usize::from(st.h_sat[c]);
            seen[1] += usize::from(st.f_sat[c]);
        }
    }
    seen
}

#[test]
fn inner_law_single_input() {
    let seen = compare_on_random_states(&common::plan_m1(), 1, 3000);
    assert!(seen[2] > 0 && seen[3] > 0, "{seen:?}");
}

#[test]
fn outer_law_two_inputs() {
    compare_on_random_states(&common::plan_m2(), 2, 3000);
}

#[test]
fn outer_law_single_input_and_inner_two_inputs() {
    let p = common::small_plan("outer-m1", 2, 1, 2, avc_design::spec::LawForm::Outer, 5);
    compare_on_random_states(&p, 3, 2000);
    let p = common::small_plan("inner-m2", 3, 2, 5, avc_design::spec::LawForm::Inner, 9);
    compare_on_random_states(&p, 4, 2000);
}

#[test]
fn saturation_flags_are_exercised() {
    // Large states drive both clamps; the comparison above must also hold there.
    let mut p = common::plan_m1();
    p.h_limit_raw = vec![20 << 8];
    p.f_limit = vec![common::coef(30.0)];
    let seen = compare_on_random_states(&p, 6, 2000);
    assert!(
        seen.iter().all(|&k| k > 50 && k < 1950),
        "every branch is taken: {seen:?}"
    );
}

/// A plan kept in another basis: the IR's map back to zhat and xihat against the reference.
#[test]
fn a_mapped_realization() {
    compare_on_random_states(&common::with_map(common::plan_m1(), 31), 5, 2000);
    compare_on_random_states(&common::with_map(common::plan_m2(), 32), 6, 2000);
}
