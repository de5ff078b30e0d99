//! The plan's cost of a realization (products, multiplier slices) against what the generator builds from the same plan.

mod common;

use avc_design::spec::Realization;
use avc_plan::{plan, PlanKind};

/// The realization choice compares plans by `Plan::cost`; the generator counts its own products
/// and, with one time-shared multiplier, its multiplier bound is the slices it issues. They must
/// agree, or the choice would rank candidates by a cost the hardware does not have.
#[test]
fn the_plans_cost_is_the_generators() {
    for name in ["paper-10hz", "random-3state-2freq", "two-channel"] {
        let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(path).expect("example spec");
        for realization in [
            Realization::Design,
            Realization::Modal,
            Realization::ScaledModal,
        ] {
            let mut spec = avc_design::Spec::from_toml(&text).expect("valid spec");
            spec.hardware.realization = realization;
            spec.hardware.multipliers = avc_design::spec::Multipliers::Count(1);
            let d = avc_design::design(&spec).expect("design");
            let p = plan(&spec, &d, PlanKind::Analysed).expect("plan");
            let hw = &spec.hardware;
            let cost = p.cost(hw.multiplier_a_bits, hw.multiplier_b_bits);
            let g = hdl_gen::generate(&p, hw, spec.sample_period_clocks()).expect("generates");
            let what = format!("{name} in {realization:?} coordinates");
            assert_eq!(g.summary.products, cost.products, "{what}: products");
            assert_eq!(g.summary.multiplier_bound, cost.slices, "{what}: slices");
            let choice = p
                .realization
                .as_ref()
                .expect("an analysed plan records its choice");
            assert_eq!(choice.candidates.len(), 1, "{what}: a forced realization");
        }
    }
}
