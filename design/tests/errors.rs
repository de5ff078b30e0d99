//! Every way a spec can fail to be designed gives a message naming the field or the reason.

use avc_design::{design, Spec};

const BASE: &str = include_str!("../../examples/paper-10hz.toml");

/// The default spec with one line replaced.
fn with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test setup: {from:?} not in the spec");
    BASE.replacen(from, to, 1)
}

fn error_of(text: &str) -> String {
    match Spec::from_toml(text).and_then(|s| design(&s)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn wrong_dimensions() {
    insta::assert_snapshot!(error_of(&with("B = [[5.9012], [-1.7342]]", "B = [[5.9012], [-1.7342], [1.0]]")), @"spec field `plant.B`: expected 2 rows, got 3");
    insta::assert_snapshot!(error_of(&with("P = [[0.8374, -3.6405], [-0.2496, 1.1226]]", "P = [[0.8374], [-0.2496]]")), @"spec field `plant.P`: expected 2 columns, got 1 (the disturbance section gives r = 2 exosystem states)");
    insta::assert_snapshot!(error_of(&with("observer_process_noise = [1e-4, 1e-4, 1e-2, 1e-2]", "observer_process_noise = [1e-4, 1e-4]")), @"spec field `design.observer_process_noise`: expected 4 entries, got 2");
}

#[test]
fn non_finite_numbers() {
    insta::assert_snapshot!(error_of(&with("A = [[-0.0224, 0.0479]", "A = [[nan, 0.0479]")), @"spec field `plant.A`: entry [0][0] is not a finite number");
    insta::assert_snapshot!(error_of(&with("sigma = 0.15", "sigma = inf")), @"spec field `design.sigma`: must be a finite number in [1e-12, 1e12], got inf");
}

#[test]
fn unknown_field_and_bad_value() {
    let e = error_of(&with("alpha = 0.1", "alhpa = 0.1"));
    assert!(e.contains("unknown field `alhpa`"), "{e}");
    insta::assert_snapshot!(error_of(&with("alpha = 0.1", "alpha = 1.5")), @"spec field `law.alpha`: must lie in (0, 1), got 1.5");
}

#[test]
fn not_stabilisable() {
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[0.01, 0.0], [0.0, -0.0937]]",
    );
    let text = text.replacen("B = [[5.9012], [-1.7342]]", "B = [[0.0], [-1.7342]]", 1);
    insta::assert_snapshot!(error_of(&text), @"(A, B) is not stabilisable: the mode at 0.010000 cannot be moved by the input (PBH rank margin 0.00e0)");
}

#[test]
fn not_observable() {
    // x1 is decoupled from y: the regulator equations are solvable, the observer is not.
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[-0.1, 0.0], [0.0, -0.2]]",
    );
    let text = text.replacen("C = [[0.1241, 0.4240]]", "C = [[0.0, 0.4240]]", 1);
    let e = error_of(&text);
    assert!(
        e.starts_with("(Abar, Cbar) is not observable: the mode at -0.100000 is invisible in y"),
        "{e}"
    );
}

#[test]
fn transmission_zero_at_the_disturbance() {
    // G(s) = (s^2 + w^2) / (s^3 + ...): a zero exactly at the 10 Hz disturbance.
    let w2 = (2.0 * std::f64::consts::PI * 10.0 * 1e-3f64).powi(2);
    let text = format!(
        "name = \"zero\"\n[plant]\nA = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-0.001, -0.03, -0.3]]\nB = [[0.0], [0.0], [1.0]]\nC = [[{w2}, 0.0, 1.0]]\nP = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]\nQ = [[0.0, 0.0]]\n[disturbance]\nfrequencies_hz = [10.0]\n"
    );
    let e = error_of(&text);
    assert!(e.starts_with("the regulator equations (3) have no solution: the plant has a transmission zero at the disturbance eigenvalue 0.000000+0.062832i"), "{e}");
}

#[test]
fn riccati_without_stabilising_solution() {
    // Reached through the solver directly: with (A, B) stabilisable and eps > 0 the design's own
    // Riccati equation always has one, so the spec-level check above fires first.
    use avc_design::linalg::{care, Mat};
    let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let g = Mat::zeros(2, 2);
    let e = care(&a, &g, &Mat::identity(2, 2), "the test Riccati equation")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("the test Riccati equation has no stabilising solution"),
        "{e}"
    );
}

#[test]
fn printed_matrices_are_reported_not_silently_used() {
    let text = include_str!("../../examples/paper-as-printed.toml");
    let d = design(&Spec::from_toml(text).unwrap()).unwrap();
    let w = d.warnings.join("\n");
    assert!(w.contains("do not satisfy (3)"), "{w}");
    assert!(w.contains("do not satisfy (4)"), "{w}");
    assert!(w.contains("the given observer gain L is unstable"), "{w}");
    assert!(w.contains("+0.39"), "{w}");
}

#[test]
fn disturbance_above_nyquist() {
    insta::assert_snapshot!(error_of(&with("frequencies_hz = [10.0]", "frequencies_hz = [600.0]")), @"spec field `disturbance.frequencies_hz`: entry 0 (600 Hz) is not below the Nyquist frequency 500 Hz of the sample period");
}

#[test]
fn magnitudes_that_would_overflow_are_refused_before_the_maths() {
    insta::assert_snapshot!(error_of(&with("adc_full_scale_v = 10.0", "adc_full_scale_v = 1e308")), @"spec field `io.adc_full_scale_v`: must be a finite number in [0.001, 1000] V, got 1e308");
    insta::assert_snapshot!(error_of(&with("dac_full_scale_v = 10.0", "dac_full_scale_v = 1e-300")), @"spec field `io.dac_full_scale_v`: must be a finite number in [0.001, 1000] V, got 1e-300");
    // Once misdiagnosed as a transmission zero at the disturbance.
    insta::assert_snapshot!(error_of(&with("A = [[-0.0224, 0.0479]", "A = [[1e308, 0.0479]")), @"spec field `plant.A`: entry [0][0] = 1e308 is beyond the supported magnitude 1e6 (entries are per plant.time_unit_s; choose a time unit or state scaling that keeps them moderate)");
    insta::assert_snapshot!(error_of(&with("B = [[5.9012], [-1.7342]]", "B = [[5.9012], [-1e308]]")), @"spec field `plant.B`: entry [1][0] = -1e308 is beyond the supported magnitude 1e6 (entries are per plant.time_unit_s; choose a time unit or state scaling that keeps them moderate)");
    // Once NaN attenuation.
    insta::assert_snapshot!(error_of(&with("amplitude = 0.2", "amplitude = 1e308")), @"spec field `workpiece.amplitude`: must be a finite number in [0, 1000] V, got 1e308");
    insta::assert_snapshot!(error_of(&with("h_limit = [0.2]", "h_limit = [1e300]")), @"spec field `law.h_limit`: entry 0 = 1e300 V is beyond the supported magnitude 1e3 V");
    insta::assert_snapshot!(error_of(&with("epsilon = 0.002", "epsilon = 1e300")), @"spec field `design.epsilon`: must be a finite number in [1e-12, 1e12], got 1e300");
    insta::assert_snapshot!(error_of(&with("sensor_v_per_mm = 5.0", "sensor_v_per_mm = 1e-300")), @"spec field `io.sensor_v_per_mm`: must be a finite number in [1e-6, 1000000] V/mm, got 1e-300");
    insta::assert_snapshot!(error_of(&with("time_unit_s = 1e-3", "time_unit_s = 1e300")), @"spec field `plant.time_unit_s`: must be a finite number in [1e-9, 1000] s, got 1e300");
    insta::assert_snapshot!(error_of(&with("gamma = 0.0043", "gamma = 1e-300")), @"spec field `law.gamma`: gamma * law.sample_period = 1e-300: phi decays by exp(-1e-300) per sample; the product must lie in [1e-9, 1e3]");
    insta::assert_snapshot!(error_of(&with("t0 = 200.0", "t0 = 1e300")), @"spec field `law.t0`: 1e300 time units are 1e300 samples; the hardware's counter holds at most 4294967295 (32 bits)");
    insta::assert_snapshot!(error_of(&with("clock_hz = 40e6", "clock_hz = 1e300")), @"spec field `hardware.clock_hz`: must be a finite number in [1000, 1e10] Hz, got 1e300");
    insta::assert_snapshot!(error_of(&with("output_error_lsb = 0.5", "output_error_lsb = 1e-300")), @"spec field `hardware.output_error_lsb`: must be a finite number in [1e-6, 1000000] LSB, got 1e-300");
}

#[test]
fn workpiece_times_must_be_finite_and_within_the_horizon() {
    let click = |at: &str| {
        with(
            "amplitude = 0.2",
            &format!("amplitude = 0.2\nclicks = [{{ at_s = 1.0, state = [0.1, 0.0] }}, {{ at_s = {at}, state = [0.1, 0.0] }}]"),
        )
    };
    insta::assert_snapshot!(error_of(&click("nan")), @"spec field `workpiece.clicks[1].at_s`: must be a time in [0, 3600] s (the longest simulation), got NaN");
    insta::assert_snapshot!(error_of(&click("-1.0")), @"spec field `workpiece.clicks[1].at_s`: must be a time in [0, 3600] s (the longest simulation), got -1");
    let offset = |at: &str| {
        with(
            "amplitude = 0.2",
            &format!("amplitude = 0.2\noffsets = [{{ at_s = {at}, mm = [0.02] }}]"),
        )
    };
    insta::assert_snapshot!(error_of(&offset("inf")), @"spec field `workpiece.offsets[0].at_s`: must be a time in [0, 3600] s (the longest simulation), got inf");
    insta::assert_snapshot!(error_of(&offset("1e9")), @"spec field `workpiece.offsets[0].at_s`: must be a time in [0, 3600] s (the longest simulation), got 1e9");
    let kick = with(
        "amplitude = 0.2",
        "amplitude = 0.2\nclicks = [{ at_s = 1.0, state = [1e300, 0.0] }]",
    );
    insta::assert_snapshot!(error_of(&kick), @"spec field `workpiece.clicks[0].state`: entry 0 = 1e300 is beyond the supported magnitude 1e6");
}

#[test]
fn seconds_written_where_time_units_are_meant() {
    // 0.001 (seconds) with 1 ms time units is 1 us: once "Ao is not stable enough to bound its peak gain".
    insta::assert_snapshot!(error_of(&with("sample_period = 1.0", "sample_period = 0.001")), @"spec field `law.sample_period`: the sample period 1 µs (1 MHz sampling) is outside the supported [10 µs, 10 s]; law.sample_period is in units of plant.time_unit_s (1 ms): 0.001 time units = 1 µs; did you mean 1 (= 1 ms)?");
    // Once 12 GB and a hang.
    insta::assert_snapshot!(error_of(&with("sample_period = 1.0", "sample_period = 1e-4")), @"spec field `law.sample_period`: the sample period 100 ns (10 MHz sampling) is outside the supported [10 µs, 10 s]; law.sample_period is in units of plant.time_unit_s (1 ms): 1e-4 time units = 100 ns; did you mean 0.1 (= 100 µs)?");
    // Once a 240 GB allocation; read as seconds it is no better, so there is no suggestion.
    insta::assert_snapshot!(error_of(&with("sample_period = 1.0", "sample_period = 1e-6")), @"spec field `law.sample_period`: the sample period 1 ns (1 GHz sampling) is outside the supported [10 µs, 10 s]; law.sample_period is in units of plant.time_unit_s (1 ms): 1e-6 time units = 1 ns");
    insta::assert_snapshot!(error_of(&with("sample_period = 1.0", "sample_period = 1e6")), @"spec field `law.sample_period`: the sample period 1000 s (0.001 Hz sampling) is outside the supported [10 µs, 10 s]; law.sample_period is in units of plant.time_unit_s (1 ms): 1000000 time units = 1000 s");
    // 100 kHz is the fastest accepted.
    assert!(Spec::from_toml(&with("sample_period = 1.0", "sample_period = 0.01")).is_ok());
}

#[test]
fn sampling_far_faster_than_the_dynamics_is_refused() {
    // A very slow plant and disturbance at 1 kHz: every pole of the sampled system sits next to 1.
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[-0.0000224, 0.0000479], [-0.0000174, -0.0000937]]",
    )
    .replacen("frequencies_hz = [10.0]", "frequencies_hz = [0.001]", 1);
    insta::assert_snapshot!(error_of(&text), @"spec field `law.sample_period`: the sample period 1 ms (1 kHz sampling) takes 12664 samples per radian of the fastest plant mode or disturbance (7.89656e-5 rad per time unit), more than 10000: every discrete pole sits next to 1 and no range can be proven; law.sample_period is in units of plant.time_unit_s (1 ms): 1 time units = 1 ms; did you mean 1000 (= 1 s)?");
}

#[test]
fn a_mode_that_overflows_one_sample_is_refused() {
    let text = with(
        "A = [[-0.0224, 0.0479], [-0.0174, -0.0937]]",
        "A = [[30.0, 0.0479], [-0.0174, -0.0937]]",
    );
    insta::assert_snapshot!(error_of(&text), @"spec field `plant.A`: a mode grows by e^30.0 over one sample (law.sample_period = 1 time units); at most e^20 can be discretised: sample faster");
}

#[test]
fn simulation_size_is_checked_before_allocating() {
    use avc_design::workpiece;
    let spec = Spec::default_spec();
    // 10 s at 1 GHz would have been 1e10 samples (240 GB of traces).
    let e = workpiece::run(&spec, 0.2, 10_000_000_000, None)
        .unwrap_err()
        .to_string();
    insta::assert_snapshot!(e, @"the simulation would need 10000000000 samples (1e7 s at 1 kHz), more than the limit of 4000000 samples; simulate fewer seconds or sample slower (law.sample_period is in units of plant.time_unit_s)");
    let e = workpiece::run(&spec, f64::NAN, 10, None)
        .unwrap_err()
        .to_string();
    insta::assert_snapshot!(e, @"spec field `workpiece.amplitude`: the disturbance amplitude must be a finite number in [0, 1e3] V, got NaN");
}

#[test]
fn a_design_with_a_non_finite_entry_is_refused() {
    let mut d = design(&Spec::default_spec()).unwrap();
    assert!(d.check_finite().is_ok());
    d.Ao[(1, 2)] = f64::NAN;
    insta::assert_snapshot!(d.check_finite().unwrap_err().to_string(), @"the design's matrix Ao is not finite (entry [1][2] = NaN): the spec's magnitudes overflow the analysis");
}

#[test]
fn every_example_stays_valid() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let spec = Spec::from_toml(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
            design(&spec).unwrap_or_else(|e| panic!("{path:?}: {e}"));
            count += 1;
        }
    }
    assert!(count >= 9, "{count} examples");
}

/// A diverging simulated plant is named as such, not reported as a controller mismatch.
#[test]
fn diverging_workpiece_is_named() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/paper-10hz-mismatch.toml"
    );
    let text = std::fs::read_to_string(path).unwrap().replacen(
        "A = [[-0.015, 0.0479], [-0.0174, -0.0937]]",
        "A = [[0.05, 0.0479], [-0.0174, -0.0937]]",
        1,
    );
    let spec = Spec::from_toml(&text).expect("valid spec");
    let Err(e) = avc_design::workpiece::run(&spec, 0.2, 3000, None) else {
        panic!("the unstable plant must be refused");
    };
    let err = e.to_string();
    assert!(err.contains("diverges with the controller off"), "{err}");
    assert!(!err.contains("NaN"), "{err}");
}

#[test]
fn realization_field() {
    insta::assert_snapshot!(error_of(&with("multipliers = 1", "multipliers = 1\nrealization = \"modal\"\ncoefficient_bank = \"write_port\"")), @r#"spec field `hardware.realization`: modal coordinates need hardware.coefficient_bank = "constants": a run-time bank keeps the observer state across a commit, and every design has its own modal basis (use "design" or "auto")"#);
    let e = error_of(&with(
        "multipliers = 1",
        "multipliers = 1\nrealization = \"eigen\"",
    ));
    assert!(e.contains("unknown variant `eigen`"), "{e}");
    assert!(e.contains("scaled_modal"), "{e}");
}

/// The default spec with the discrete observer.
fn discrete(text: &str) -> String {
    text.replacen("[design]", "[design]\nobserver = \"discrete\"", 1)
}

#[test]
fn observer_field() {
    let e = error_of(&with("[design]", "[design]\nobserver = \"kalman\""));
    assert!(e.contains("line 17"), "{e}");
    assert!(e.contains("spec field `design.observer`: must be \"continuous\" (the paper's continuous Kalman observer, discretised) or \"discrete\" (the discrete Riccati equation of the sampled plant), got \"kalman\""), "{e}");
    let e = error_of(&discrete(&with(
        "[law]",
        "[design.given]\nL = [[0.1], [0.1], [0.1], [0.1]]\n[law]",
    )));
    insta::assert_snapshot!(e, @r#"spec field `design.observer`: "discrete" designs its own sampled gain; design.given.L is a continuous-time gain (drop one of the two)"#);
}

#[test]
fn discrete_observer_refuses_an_undetectable_sampled_pair() {
    // An undamped plant mode at 990 Hz samples at 1 kHz onto the 10 Hz disturbance's mode: two
    // modes at one z, one output, so the sampled pair is not detectable (continuous: observable).
    let w = 2.0 * std::f64::consts::PI * 990.0 * 1e-3;
    let text = format!(
        "name = \"alias\"\n[plant]\nA = [[0.0, {w}], [{}, 0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\nP = [[1.0, 0.0], [0.0, 1.0]]\nQ = [[0.0, 0.0]]\n[disturbance]\nfrequencies_hz = [10.0]\n[design]\nobserver = \"discrete\"\n",
        -w
    );
    insta::assert_snapshot!(error_of(&text), @r#"the sampled pair (Ad, Cbar) is not detectable, so design.observer = "discrete" has no stabilising gain: the sampled mode z = 0.998027+0.062791i (10 Hz at 1 kHz sampling, on or outside the unit circle) is invisible in y (PBH rank margin 0.00e0); the continuous modes that sample to it: 0.000000+0.062832i per time unit (10 Hz), 0.000000-6.220353i per time unit (990 Hz) (frequencies a multiple of the sample rate apart alias to one mode)"#);
}

#[test]
fn discrete_observer_refuses_a_frequency_at_nyquist() {
    // 500 Hz at 1 kHz: the disturbance's two modes sample to z = -1 together.
    let e = error_of(&discrete(&with(
        "frequencies_hz = [10.0]",
        "frequencies_hz = [500.0]",
    )));
    assert!(e.contains("disturbance.frequencies_hz"), "{e}");
    assert!(e.contains("not below the Nyquist frequency"), "{e}");
    let e = error_of(&discrete(&with(
        "frequencies_hz = [10.0]",
        "frequencies_hz = [1000.0]",
    )));
    assert!(e.contains("not below the Nyquist frequency"), "{e}");
}
