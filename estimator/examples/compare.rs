//! Measures every estimator closed loop on the frequency steps and the chirp, with and without the spec's noise, and prints the comparison table.

use avc_design::Spec;
use avc_estimator::experiment::{self, Kind, Tuning};
use avc_estimator::metrics::figures;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "examples/paper-frequency-steps.toml".into());
    let spec = Spec::from_toml(&std::fs::read_to_string(&path)?)?;
    let members = experiment::Members::of_spec(&spec)?;
    let family = &members.family;
    let noise = experiment::spec_noise_mm(&spec);
    let mut tuning = Tuning::default();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("HALVES") {
        tuning.halves = v as usize;
    }
    if let Some(v) = env("SCHMITT") {
        tuning.schmitt_xi = v as i64;
        tuning.schmitt_y = v as i64;
    }
    if let Some(v) = env("SETTLE") {
        tuning.settle_samples = v as u32;
    }
    if let Some(v) = env("HYST") {
        tuning.hysteresis_hz = v;
    }
    // The noise's seed (1 unless SEED): other seeds check that a choice holds beyond one draw.
    let seed = env("SEED").map_or(1, |v| v as u64);
    let kinds: Vec<Kind> = match env("KIND") {
        Some(k) => vec![Kind::ALL[k as usize]],
        None => Kind::ALL.to_vec(),
    };
    let only: Option<String> = std::env::args().nth(2);
    let scenarios = [
        experiment::frequency_steps(0.05, 0.0),
        experiment::frequency_steps(0.2, 0.0),
        experiment::frequency_steps(0.05, noise),
        experiment::frequency_steps(0.2, noise),
        experiment::chirp(8.0, 20.0, 60.0, 0.05, 0.0),
        experiment::chirp(8.0, 20.0, 60.0, 0.05, noise),
        experiment::chirp(8.0, 20.0, 60.0, 0.2, noise),
    ];
    println!(
        "noise: {noise} mm rms ({:.0} ADC codes)",
        noise / spec.io.adc_lsb_mm()
    );
    println!("| run | estimator | error mean / max (Hz) | to the right member per step (ms) | changes per step | steady changes | tracking | max input |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for sc in &scenarios {
        if only.as_deref().is_some_and(|o| !sc.name.contains(o)) {
            continue;
        }
        for &kind in &kinds {
            let trace = experiment::run(&spec, &members, sc, kind, &tuning, seed)?;
            let f = figures(&trace, sc, family);
            let ms: Vec<String> = f
                .to_right_ms
                .iter()
                .map(|m| m.map_or("never".into(), |v| format!("{v:.0}")))
                .collect();
            let ch: Vec<String> = f.changes_per_step.iter().map(|c| c.to_string()).collect();
            println!(
                "| {} | {} | {:.3} / {:.3} | {} | {} | {} | {:.1} % | {} |",
                sc.name,
                kind.label(),
                f.error_mean_hz,
                f.error_max_hz,
                ms.join(", "),
                if sc.steps_s.is_empty() {
                    format!("{} in all", f.changes)
                } else {
                    ch.join(", ")
                },
                f.steady_changes,
                100.0 * f.tracking,
                trace.max_input,
            );
        }
    }
    // The chosen estimator's self-tuned attenuation per segment (the figure issue 23 is for).
    println!();
    println!("| run | self-tuned attenuation per segment, (a) on xihat (%) |");
    println!("| --- | --- |");
    for sc in scenarios.iter().filter(|s| !s.steps_s.is_empty()) {
        if only.as_deref().is_some_and(|o| !sc.name.contains(o)) {
            continue;
        }
        let trace = experiment::run(&spec, &members, sc, Kind::ZeroCrossingXi, &tuning, seed)?;
        let att = experiment::attenuation_per_segment(&spec, sc, &trace)?;
        let att: Vec<String> = att.iter().map(|a| format!("{a:.1}")).collect();
        println!("| {} | {} |", sc.name, att.join(", "));
    }
    Ok(())
}
