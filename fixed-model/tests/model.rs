//! The fixed-point model: primitives against the `fixed` crate, proven ranges never exceeded, the error bound held.

mod common;

use avc_plan::format::{round_half_up, Format};
use common::{example, planned, random_spec};
use fixed::types::extra::{U12, U20, U4, U8};
use fixed::{FixedI64, FixedU32};
use fixed_model::exact::largest_error;
use fixed_model::FixedModel;
use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestCaseError};
use rand::{Rng, SeedableRng};

proptest! {
    /// round_half_up equals fixed's floor(x + half an LSB of the target), across static formats.
    #[test]
    fn narrowing_matches_fixed_crate(bits in any::<i64>().prop_map(|b| b >> 3)) {
        let x = FixedI64::<U20>::from_bits(bits);
        let half8 = FixedI64::<U20>::from_bits(1 << (20 - 8 - 1));
        let want8: FixedI64<U8> = (x + half8).to_num();
        prop_assert_eq!(round_half_up(bits as i128, 20, 8), want8.to_bits() as i128);
        let half4 = FixedI64::<U20>::from_bits(1 << (20 - 4 - 1));
        let want4: FixedI64<U4> = (x + half4).to_num();
        prop_assert_eq!(round_half_up(bits as i128, 20, 4), want4.to_bits() as i128);
        let half12 = FixedI64::<U20>::from_bits(1 << (20 - 12 - 1));
        let want12: FixedI64<U12> = (x + half12).to_num();
        prop_assert_eq!(round_half_up(bits as i128, 20, 12), want12.to_bits() as i128);
        // widening is exact
        let wide: FixedI64<U20> = FixedI64::<U8>::from_bits(bits >> 20).to_num();
        prop_assert_eq!(round_half_up((bits >> 20) as i128, 8, 20), wide.to_bits() as i128);
    }

    /// Format ranges and saturation agree with fixed's saturating conversion.
    #[test]
    fn saturation_matches_fixed_crate(bits in any::<i64>().prop_map(|b| b >> 16)) {
        let x = FixedI64::<U8>::from_bits(bits);
        let sat = FixedU32::<U8>::saturating_from_num(x);
        let f = Format::unsigned(32, 24);
        prop_assert_eq!(avc_plan::format::saturate(bits as i128, f.min_raw(), f.max_raw()), sat.to_bits() as i128);
        let g = Format::signed(16, 8);
        let sat16 = fixed::FixedI16::<U8>::saturating_from_num(x);
        prop_assert_eq!(avc_plan::format::saturate(bits as i128, g.min_raw(), g.max_raw()), sat16.to_bits() as i128);
    }
}

/// Every narrowing of the model is range-checked; a run without error means no signal left its format.
fn run_random(model: &mut FixedModel, seed: u64, samples: usize) {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let (lo, hi) = (model.plan().adc_min, model.plan().adc_max);
    let m = model.plan().m;
    for k in 0..samples {
        // mix of uniform codes, extremes and a slow ramp
        let codes: Vec<i64> = (0..m)
            .map(|_| match (k / 500) % 3 {
                0 => rng.gen_range(lo..=hi),
                1 => {
                    if rng.gen_bool(0.5) {
                        lo
                    } else {
                        hi
                    }
                }
                _ => lo + ((k as i64 * 37) % (hi - lo)),
            })
            .collect();
        let enable = (k / 3000) % 4 != 3;
        model
            .step_codes(&codes, enable)
            .unwrap_or_else(|e| panic!("sample {k}: {e}"));
    }
}

#[test]
fn default_plan_never_overflows_on_extreme_inputs() {
    let spec = example("paper-10hz");
    let (_, p) = planned(&spec);
    let mut model = FixedModel::new(&p, &spec.io);
    run_random(&mut model, 7, 30_000);
}

/// One random plan under random inputs: no overflow; an undesignable plant or an unstable sampled
/// loop is rejected (not this test's subject), any other refusal fails.
fn random_plan_never_overflows(
    seed: u64,
    n: usize,
    m: usize,
    k: usize,
) -> Result<(), TestCaseError> {
    let spec = random_spec(seed, n, m, k);
    let d = match avc_design::design(&spec) {
        // a random plant may have a transmission zero or be unobservable
        Err(e) => return Err(TestCaseError::reject(format!("not designable: {e}"))),
        Ok(d) => d,
    };
    let p = match avc_plan::plan(&spec, &d, avc_plan::PlanKind::Analysed) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains("sampled closed loop"), "unexpected: {}", msg);
            return Err(TestCaseError::reject(format!(
                "sampled loop unstable: {msg}"
            )));
        }
        Ok(p) => p,
    };
    let mut model = FixedModel::new(&p, &spec.io);
    run_random(&mut model, seed, 4_000);
    Ok(())
}

proptest! {
    // A fixed seed: CI runs the same cases every time (a failure is reproducible, never a coin toss).
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: RngSeed::Fixed(23), .. ProptestConfig::default() })]
    /// Random plans (random plants up to n = 4, m = 2, two frequencies) and random inputs: no overflow.
    #[test]
    fn random_plans_never_overflow(seed in 0u64..10_000, n in 2usize..=4, m in 1usize..=2, k in 1usize..=2) {
        random_plan_never_overflows(seed, n, m, k)?;
    }
}

/// Named regression: the case a random CI run found, whose sampled loop is unstable; the old
/// test's inverted assumption panicked on exactly this expected refusal.
#[test]
fn random_plan_8831_with_an_unstable_sampled_loop_is_rejected_not_failed() {
    match random_plan_never_overflows(8831, 2, 2, 1) {
        Ok(()) | Err(TestCaseError::Reject(_)) => {}
        Err(e) => panic!("{e}"),
    }
}

/// The proven output error bound holds in closed loop at the paper's four frequencies.
#[test]
fn proven_bound_holds_in_closed_loop() {
    for name in ["paper-10hz", "paper-14hz", "paper-15hz", "paper-17hz"] {
        let spec = example(name);
        let (_, p) = planned(&spec);
        let mut ctrl = fixed_model::FixedController::new(&p, &spec.io, "fixed");
        let run =
            avc_design::workpiece::run(&spec, 0.2, 10_000, Some(&mut ctrl)).expect("closed loop");
        let adc: Vec<Vec<i64>> = run.y.iter().map(|y| spec.io.adc_codes_of_mm(y)).collect();
        let mut model = FixedModel::new(&p, &spec.io);
        let observed = largest_error(&mut model, &adc, true).expect("model");
        eprintln!(
            "{name}: observed {observed:.4} LSB, proven {:.4} LSB",
            p.output_error_bound
        );
        assert!(
            observed <= p.output_error_bound,
            "{name}: observed {observed} > proven {}",
            p.output_error_bound
        );
        assert!(p.output_error_bound <= spec.hardware.output_error_lsb);
    }
}

/// The bound also holds on open-loop random inputs, where the states roam their whole proven range.
#[test]
fn proven_bound_holds_on_random_inputs() {
    let spec = example("paper-10hz");
    let (_, p) = planned(&spec);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let adc: Vec<Vec<i64>> = (0..20_000)
        .map(|_| vec![rng.gen_range(-3000..3000)])
        .collect();
    let mut model = FixedModel::new(&p, &spec.io);
    let observed = largest_error(&mut model, &adc, true).expect("model");
    assert!(
        observed <= p.output_error_bound,
        "observed {observed} > proven {}",
        p.output_error_bound
    );
}

/// The uniform <+/-32,16> / <+/-32,8> baseline cannot hold Ao (entries near 196): the model says so loudly.
#[test]
fn uniform_baseline_overflows_on_the_paper_design() {
    let spec = example("paper-10hz");
    let d = avc_design::design(&spec).expect("design");
    let p = avc_plan::plan(&spec, &d, avc_plan::PlanKind::Uniform).expect("uniform plan");
    assert!(p.coefficient_report.observer_radius_quantised > 1.0);
    let mut ctrl = fixed_model::FixedController::new(&p, &spec.io, "uniform");
    let err = avc_design::workpiece::run(&spec, 0.2, 2_000, Some(&mut ctrl))
        .unwrap_err()
        .to_string();
    assert!(err.contains("overflow: xhat"), "{err}");
}

/// Reset state and the enable semantics: off shows the offset, phi restarts at 1.
#[test]
fn enable_off_shows_offset_and_restarts_phi() {
    let spec = example("paper-10hz");
    let (_, p) = planned(&spec);
    let mut model = FixedModel::new(&p, &spec.io);
    let out = model.step_codes(&[1000], false).unwrap();
    assert_eq!(out.dac, vec![p.dac_offset_code]);
    assert_eq!(out.phi1, p.phi_one());
    for _ in 0..1000 {
        model.step_codes(&[500], true).unwrap();
    }
    let out = model.step_codes(&[0], false).unwrap();
    assert_eq!(out.dac, vec![p.dac_offset_code]);
    let out = model.step_codes(&[0], true).unwrap();
    assert_eq!((out.phi1, out.phi2), (p.phi_one(), p.phi_one()));
}
