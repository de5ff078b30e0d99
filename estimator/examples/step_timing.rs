//! Splits each step's time to the right member into its parts (the observer's and prefilter's lag, the window's fill, the settling), on the estimator crate's closed loop.
//!
//! `cargo run --release -p avc-estimator --example step_timing [SPEC]`, with HALVES, SETTLE,
//! HYST and SEED as in `compare`. Per step: the first estimate that moved (from the step),
//! the first estimate past the right member's threshold (nearest by the midpoint, then past
//! the hysteresis), the right member active.

use avc_design::Spec;
use avc_estimator::experiment::{self, Kind, Tuning};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "examples/paper-self-tuning.toml".into());
    let spec = Spec::from_toml(&std::fs::read_to_string(&path)?)?;
    let members = experiment::Members::of_spec(&spec)?;
    let family = &members.family;
    let fs = family.sample_rate_hz;
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let mut t = Tuning::default();
    t.halves = env("HALVES").map_or(t.halves, |v| v as usize);
    t.settle_samples = env("SETTLE").map_or(t.settle_samples, |v| v as u32);
    t.hysteresis_hz = env("HYST").unwrap_or(t.hysteresis_hz);
    let seed = env("SEED").map_or(1, |v| v as u64);
    let noise = experiment::spec_noise_mm(&spec);
    println!(
        "halves {}, settle {}, hysteresis {} Hz, seed {seed}",
        t.halves, t.settle_samples, t.hysteresis_hz
    );
    println!("| run | step | first moved (ms) | past the threshold (ms) | right member (ms) |");
    println!("| --- | --- | --- | --- | --- |");
    for (a, n) in [(0.05, 0.0), (0.2, 0.0), (0.05, noise), (0.2, noise)] {
        let sc = experiment::frequency_steps(a, n);
        let tr = experiment::run(&spec, &members, &sc, Kind::ZeroCrossingXi, &t, seed)?;
        for (i, &s) in sc.steps_s.iter().enumerate() {
            let s = (s * fs).round() as usize;
            let end = (s + (10.0 * fs) as usize).min(tr.active.len());
            let (from, to) = (
                if i == 0 { 15.0 } else { sc.schedule[i - 1][1] },
                sc.schedule[i][1],
            );
            let before = if s > 0 { tr.estimate_hz[s - 1] } else { None };
            let ms = |k: Option<usize>| {
                k.map_or("never".into(), |k| {
                    format!("{:.0}", (k - s) as f64 * 1e3 / fs)
                })
            };
            let moved =
                (s..end).find(|&k| tr.estimate_hz[k].is_some() && tr.estimate_hz[k] != before);
            // The threshold into the right member from the side the step comes from.
            let edge = to + (family.half_spacing_hz() - t.hysteresis_hz) * (from - to).signum();
            let past = (s..end).find(|&k| {
                tr.estimate_hz[k].is_some_and(|e| if from > to { e < edge } else { e > edge })
            });
            let right = family.nearest(to);
            let active = (s..end).find(|&k| tr.active[k] == right);
            println!(
                "| {} | {from} -> {to} Hz | {} | {} | {} |",
                sc.name,
                ms(moved),
                ms(past),
                ms(active)
            );
        }
    }
    Ok(())
}
