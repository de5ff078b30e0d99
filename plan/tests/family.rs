//! The family plan: one set of formats proven for every member, and new designs checked against it.

use avc_design::{design, Spec};
use avc_plan::{plan_in_formats, FamilyPlan, PlanError};

const STEPS: &str = include_str!("../../examples/paper-frequency-steps.toml");

fn family(text: &str) -> (Vec<avc_design::family::Member>, FamilyPlan) {
    let spec = Spec::from_toml(text).unwrap();
    let members = spec.family_members().unwrap();
    (members, avc_plan::family::plan_spec(&spec).unwrap())
}

#[test]
fn every_member_shares_the_hardware_formats_and_meets_the_budget() {
    let (members, fp) = family(STEPS);
    assert_eq!(
        members.len(),
        25,
        "8..20 Hz in 0.5 Hz steps, 15 Hz among them"
    );
    assert_eq!(fp.members.len(), 25);
    assert_eq!(
        fp.members[0].frequencies_hz,
        vec![15.0],
        "reset member first"
    );
    let hw = fp.hardware();
    for m in &fp.members {
        let p = &m.plan;
        for ((name, a), (_, b)) in p.signals().iter().zip(hw.signals()) {
            assert_eq!(a.format, b.format, "{}: {name}", m.label);
            assert!(a.bound <= a.format.max_value(), "{}: {name}", m.label);
        }
        for ((name, a), (_, b)) in p.coefficients().iter().zip(hw.coefficients()) {
            assert_eq!(a.format, b.format, "{}: {name}", m.label);
            assert!(a.format.contains(a.raw as i128), "{}: {name}", m.label);
        }
        assert!(
            p.output_error_bound <= p.output_error_budget,
            "{}: {} > {}",
            m.label,
            p.output_error_bound,
            p.output_error_budget
        );
    }
    // The family never costs fewer bits than the reset member alone.
    let (s1, c1) = avc_plan::report::storage_bits(&fp.single);
    let (s2, c2) = avc_plan::report::storage_bits(hw);
    assert!(s2 >= s1 && c2 >= c1, "{s1}/{c1} vs {s2}/{c2}");
}

#[test]
fn a_design_between_the_grid_points_is_proven_in_the_hardware_formats() {
    let (_, fp) = family(STEPS);
    let spec = Spec::from_toml(STEPS).unwrap().with_frequencies(&[12.3]);
    let d = design(&spec).unwrap();
    let p = plan_in_formats(&spec, &d, fp.hardware()).unwrap();
    assert!(p.output_error_bound <= p.output_error_budget);
    let reset = &fp.members[0].plan;
    assert_ne!(
        p.coefficients().iter().map(|c| c.1.raw).collect::<Vec<_>>(),
        reset
            .coefficients()
            .iter()
            .map(|c| c.1.raw)
            .collect::<Vec<_>>()
    );
}

#[test]
fn a_design_outside_the_proof_is_refused_with_the_reason() {
    let (_, fp) = family(STEPS);
    let base = Spec::from_toml(STEPS).unwrap();
    let mut wider = base.clone();
    wider.law.h_limit = vec![0.4];
    let d = design(&wider).unwrap();
    let e = plan_in_formats(&wider, &d, fp.hardware()).unwrap_err();
    assert!(matches!(e, PlanError::DoesNotFit { .. }), "{e}");
    assert!(e.to_string().contains("h_limit"), "{e}");
    let far = base.with_frequencies(&[60.0]);
    let d = design(&far).unwrap();
    let e = plan_in_formats(&far, &d, fp.hardware()).unwrap_err();
    assert!(matches!(e, PlanError::DoesNotFit { .. }), "{e}");
}

#[test]
fn a_bank_family_is_guarded_and_the_guard_is_proven_idle_for_every_member() {
    let (_, fp) = family(STEPS);
    for m in &fp.members {
        assert!(m.plan.state_guard, "{}", m.label);
        for (i, s) in m.plan.xhat.iter().enumerate() {
            assert!(s.bound <= s.format.max_value(), "{}: xhat[{i}]", m.label);
        }
    }
    let hw = fp.hardware();
    assert_eq!(
        hw.notes
            .iter()
            .filter(|n| n.starts_with("state guard:"))
            .count(),
        1,
        "{:?}",
        hw.notes
    );
    assert!(fp
        .notes
        .iter()
        .any(|n| n.contains("each of the 25 members")));
    // A state whose bound reaches past its format is refused, naming it.
    let mut p = hw.clone();
    p.xhat[1].bound = p.xhat[1].format.max_value() * 1.01;
    let e = avc_plan::guard::guard_states(&mut p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("xhat[1] (state guard)"), "{e}");
    // Constant coefficients: no guard (the plain hardware is unchanged).
    let plain = STEPS.replacen(
        "[hardware]\n",
        "[hardware]\ncoefficient_bank = \"constants\"\nrealization = \"design\"\n",
        1,
    );
    let (_, fp) = family(&plain);
    assert!(fp.members.iter().all(|m| !m.plan.state_guard));
}
