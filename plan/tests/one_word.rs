//! The one-word baseline: one format for every signal and coefficient, proven like the analysed plan.

use avc_design::{design, Spec};
use avc_plan::{plan, PlanKind};

#[test]
fn one_word_plan_uses_one_format_and_meets_the_budget() {
    let spec = Spec::default_spec();
    let d = design(&spec).unwrap();
    let p = plan(&spec, &d, PlanKind::OneWord).unwrap();
    assert_eq!(p.kind, PlanKind::OneWord);
    let word = p.xhat[0].format;
    for (name, s) in p.signals() {
        if s.format.signed {
            assert_eq!(s.format, word, "{name}");
            assert!(s.bound <= word.max_value(), "{name}");
        } else {
            // phi and 1 - phi1 in [0, 1]: the same fraction bits, unsigned, no wider
            assert_eq!(s.format.frac(), word.frac(), "{name}");
            assert!(s.format.word_length <= word.word_length, "{name}");
        }
    }
    for (name, c) in p.coefficients() {
        assert_eq!(c.format, word, "{name}");
    }
    assert!(p.output_error_bound <= p.output_error_budget);
    // The analysed plan is no wider anywhere: one word must hold its widest integer part and
    // its finest fraction at once.
    let a = plan(&spec, &d, PlanKind::Analysed).unwrap();
    for (name, s) in a.signals() {
        assert!(s.bound <= word.max_value(), "{name}");
    }
    assert!(word.word_length < 62);
}
