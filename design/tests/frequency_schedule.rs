//! `workpiece.frequency_schedule`: its validation, the scheduled workpiece, and retuning the float controller.

use avc_design::controller::Controller;
use avc_design::workpiece::{self, Workpiece};
use avc_design::{design, FloatController, Spec};

const STEPS: &str = include_str!("../../examples/paper-frequency-steps.toml");
const SCHEDULE: &str =
    "frequency_schedule = [[0.0, 18.0], [10.0, 17.0], [20.0, 16.0], [30.0, 15.0], [40.0, 14.0]]";

fn with_schedule(schedule: &str) -> String {
    assert!(
        STEPS.contains(SCHEDULE),
        "test setup: the example's schedule changed"
    );
    STEPS.replacen(SCHEDULE, &format!("frequency_schedule = {schedule}"), 1)
}

fn error_of(text: &str) -> String {
    match Spec::from_toml(text) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_schedules_are_refused_naming_the_field_and_the_entry() {
    let cases = [
        (
            "[[0.0, 18.0], [10.0, 17.0], [5.0, 16.0]]",
            "entry 2: the times must increase strictly, but 5 s follows 10 s",
        ),
        (
            "[[0.0, 18.0], [0.0, 17.0]]",
            "entry 1: the times must increase strictly",
        ),
        ("[[1.0, 18.0]]", "entry 0: the first time must be 0 s"),
        (
            "[[0.0, 18.0], [3601.0, 17.0]]",
            "entry 1: the time must be in [0, 3600] s",
        ),
        (
            "[[0.0, 18.0], [nan, 17.0]]",
            "entry 1: the time must be in [0, 3600] s",
        ),
        (
            "[[0.0, 18.0], [1.0, inf]]",
            "entry 1: the frequency must be at least 0.001 Hz, got inf",
        ),
        (
            "[[0.0, 0.0]]",
            "entry 0: the frequency must be at least 0.001 Hz, got 0",
        ),
        (
            "[[0.0, 18.0], [1.0, 500.0]]",
            "entry 1: 500 Hz is not below the Nyquist frequency 500 Hz",
        ),
        (
            "[[0.0, 18.0], [1.0, 17.0], [1.0001, 16.0]]",
            "entry 2: 1.0001 s falls on the same sample as 1 s",
        ),
    ];
    for (schedule, want) in cases {
        let e = error_of(&with_schedule(schedule));
        assert!(
            e.starts_with("spec field `workpiece.frequency_schedule`: ") && e.contains(want),
            "{schedule}: {e}"
        );
    }
    let many: Vec<String> = (0..1001).map(|k| format!("[{k}.0, 15.0]")).collect();
    let e = error_of(&with_schedule(&format!("[{}]", many.join(", "))));
    assert!(e.contains("1001 entries: at most 1000"), "{e}");
    // Only a disturbance of exactly one frequency can be stepped.
    let two = with_schedule("[[0.0, 18.0]]")
        .replacen(
            "frequencies_hz = [15.0]",
            "frequencies_hz = [15.0, 30.0]",
            1,
        )
        .replacen(
            "[family]\nfrequencies_hz = { from = 8.0, to = 20.0, step = 0.5 }",
            "",
            1,
        )
        .replacen(
            "[[0.8374, -3.6405], [-0.2496, 1.1226]]",
            "[[0.8374, -3.6405, 0.0, 0.0], [-0.2496, 1.1226, 0.0, 0.0]]",
            1,
        )
        .replacen("[[0.5684, 0.1934]]", "[[0.5684, 0.1934, 0.0, 0.0]]", 1)
        .replacen(
            "[1e-4, 1e-4, 1e-2, 1e-2]",
            "[1e-4, 1e-4, 1e-2, 1e-2, 1e-2, 1e-2]",
            1,
        );
    let e = error_of(&two);
    assert!(
        e.contains("`workpiece.frequency_schedule`") && e.contains("has 2: give exactly one"),
        "{e}"
    );
}

#[test]
fn the_schedule_round_trips_and_an_empty_one_is_not_written() {
    let spec = Spec::from_toml(STEPS).unwrap();
    assert_eq!(spec.workpiece.frequency_schedule.len(), 5);
    let text = toml::to_string(&spec).unwrap();
    assert_eq!(
        Spec::from_toml(&text).unwrap().workpiece.frequency_schedule,
        spec.workpiece.frequency_schedule
    );
    let plain = Spec::default_spec();
    assert!(!toml::to_string(&plain)
        .unwrap()
        .contains("frequency_schedule"));
}

fn open_loop(spec: &Spec, samples: usize) -> Vec<f64> {
    workpiece::run(spec, 0.2, samples, None)
        .unwrap()
        .y
        .iter()
        .map(|v| v[0])
        .collect()
}

#[test]
fn the_workpiece_steps_its_frequency_and_stays_continuous() {
    let base = Spec::from_toml(&with_schedule("[[0.0, 15.0]]")).unwrap();
    let mut plain = base.clone();
    plain.workpiece.frequency_schedule.clear();
    // A schedule of the spec's own frequency is the spec's workpiece, exactly.
    assert_eq!(open_loop(&base, 3000), open_loop(&plain, 3000));

    let stepped = Spec::from_toml(&with_schedule("[[0.0, 15.0], [2.0, 18.0]]")).unwrap();
    let (a, b) = (open_loop(&stepped, 6000), open_loop(&plain, 6000));
    assert_eq!(a[..2000], b[..2000], "before the step");
    assert_ne!(a[2001..], b[2001..], "after the step");
    // No jump at the step: the largest change per sample near it is that of an 18 Hz sine.
    let step = |y: &[f64], from: usize, to: usize| {
        (from..to)
            .map(|k| (y[k + 1] - y[k]).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        step(&a, 1990, 2010) <= 1.05 * step(&a, 4000, 5000),
        "{} vs {}",
        step(&a, 1990, 2010),
        step(&a, 4000, 5000)
    );
    // After the step the vibration is at 18 Hz: a period of about 55.6 samples (zero crossings).
    let tail = &a[3000..6000];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let crossings = tail
        .windows(2)
        .filter(|w| (w[0] - mean) < 0.0 && (w[1] - mean) >= 0.0)
        .count();
    assert!(
        (53..=55).contains(&crossings),
        "{crossings} upward crossings in 3 s"
    );

    let wp = Workpiece::new(&stepped, 0.2).unwrap();
    assert_eq!(wp.segment_starts(), vec![(0, 15.0), (2000, 18.0)]);
    assert_eq!(wp.segment_at(0), Some((0, 15.0)));
    assert_eq!(wp.segment_at(1999), Some((0, 15.0)));
    assert_eq!(wp.segment_at(2000), Some((1, 18.0)));
    assert_eq!(wp.segment_at(u64::MAX), Some((1, 18.0)));
    assert_eq!(Workpiece::new(&plain, 0.2).unwrap().segment_at(0), None);
}

#[test]
fn retuning_the_float_controller_keeps_its_state() {
    let spec = Spec::from_toml(STEPS).unwrap();
    let d15 = design(&spec).unwrap();
    let d18 = design(&spec.with_frequencies(&[18.0])).unwrap();
    let mut a = FloatController::new(&d15);
    let mut b = FloatController::new(&d15);
    let mut wp = Workpiece::new(&spec, 0.2).unwrap();
    for _ in 0..500 {
        let y = wp.output();
        let u = a.step(&y);
        assert_eq!(b.step(&y), u);
        wp.advance(&u);
    }
    let (xhat, status) = (b.xhat().clone(), b.status());
    b.retune(&d18);
    assert_eq!(b.xhat(), &xhat);
    assert_eq!(b.status(), status);
    // The output already computed for the next strobe stays; the update after it is the new design's.
    let y = wp.output();
    assert_eq!(a.step(&y), b.step(&y));
    assert_eq!(a.status().phi1, b.status().phi1);
    assert_ne!(a.xhat(), b.xhat());
}
