//! `simulate` with a table spec (`hardware.coefficient_bank = "table"`) and a frequency schedule or `--chirp`: the flags checked, the self-tuning experiment (`avc_experiments::self_tuning`) run, its files written and its figures printed.

use crate::flags::SimulateOptions;
use crate::{ControllerKind, Formats};
use anyhow::Result;
use avc_design::spec::{num_text, CoefficientBank, MAX_SCENARIO_S};
use avc_design::workpiece;
use avc_design::Spec;
use avc_experiments::frequency_steps::MAX_DELAY_MS;
use avc_experiments::self_tuning::{self as st, Controller, EngineKind, Inputs, TableDesign};

/// Whether `simulate` runs the self-tuning experiment; `--chirp` and `--noise` where it does not
/// are usage errors.
pub fn applies(spec: &Spec, o: &SimulateOptions) -> Result<bool> {
    let table = spec.coefficient_bank() == CoefficientBank::Table && spec.family.is_some();
    let flag = match (&o.chirp, o.noise) {
        (Some(_), _) => Some("--chirp"),
        (None, true) => Some("--noise"),
        (None, false) => None,
    };
    if let Some(flag) = flag {
        if !table {
            crate::usage!(
                "{flag}: the self-tuning run needs a spec with hardware.coefficient_bank = \"table\" and a [family] (e.g. examples/paper-self-tuning.toml); spec {} has none",
                spec.name
            );
        }
        if o.sweep.is_some() {
            crate::usage!("{flag} and --sweep: the sweep runs fixed frequencies; choose one");
        }
        if o.chirp.is_none() && spec.workpiece.frequency_schedule.is_empty() {
            crate::usage!(
                "--noise: needs a disturbance that changes, workpiece.frequency_schedule or --chirp"
            );
        }
    }
    Ok(table
        && o.sweep.is_none()
        && (o.chirp.is_some() || !spec.workpiece.frequency_schedule.is_empty()))
}

/// `--chirp FROM:TO:SECONDS`, checked.
fn chirp_flag(s: &str, rate: f64) -> Result<[f64; 3]> {
    let parts: Vec<Option<f64>> = s.split(':').map(|p| p.trim().parse::<f64>().ok()).collect();
    let [Some(from), Some(to), Some(secs)] = parts[..] else {
        crate::usage!("--chirp: expected FROM:TO:SECONDS (Hz, Hz, s), e.g. 8:20:60, got {s:?}");
    };
    let nyquist = rate / 2.0;
    for (name, f) in [("FROM", from), ("TO", to)] {
        if !(f.is_finite() && f > 0.0 && f < nyquist) {
            crate::usage!(
                "--chirp: {name} must be a frequency in (0, {} Hz) (half the sample rate), got {f}",
                num_text(nyquist)
            );
        }
    }
    if from == to {
        crate::usage!("--chirp: FROM and TO are both {from} Hz: a chirp changes frequency (for a fixed one, drop --chirp)");
    }
    if !(secs.is_finite() && (1.0..=st::MAX_CHIRP_S).contains(&secs)) {
        crate::usage!(
            "--chirp: SECONDS (each way) must be in [1, {}] s, got {secs}",
            st::MAX_CHIRP_S
        );
    }
    Ok([from, to, secs])
}

/// `simulate` on a table spec with a schedule or `--chirp` (called by `simulate::simulate`).
pub fn simulate(spec: Spec, o: SimulateOptions) -> Result<()> {
    let engine = match o.controller {
        None | Some(ControllerKind::Fixed) => EngineKind::Model,
        Some(ControllerKind::Rtl) => EngineKind::RtlAndModel,
        Some(ControllerKind::Float) | Some(ControllerKind::Lqr) => crate::usage!(
            "--controller: the self-tuning run of a table design runs its hardware: fixed (the clock-level reference, the default) or rtl (the RTL under Verilator compared with it on every clock)"
        ),
    };
    if o.formats != Formats::Analysed {
        crate::usage!("--formats: the table design runs the family's plan (one set of analysed formats for every member); drop --formats");
    }
    let delay_ms = o.retune_delay_ms;
    if !(delay_ms.is_finite() && (0.0..=MAX_DELAY_MS).contains(&delay_ms)) {
        crate::usage!(
            "--retune-delay-ms: must be a delay in [0, {MAX_DELAY_MS}] ms, got {delay_ms}"
        );
    }
    let amplitude = crate::flags::checked_amplitude(o.amplitude, &spec)?;
    let rate = workpiece::sample_rate_hz(&spec);
    let scenario = match &o.chirp {
        Some(c) => st::chirp_scenario(&spec, chirp_flag(c, rate)?, amplitude, o.noise),
        None => {
            let last_t = spec
                .workpiece
                .frequency_schedule
                .last()
                .map_or(0.0, |s| s[0]);
            let seconds = o.seconds;
            if !(seconds.is_finite() && seconds * rate >= 2.0 && last_t + seconds <= MAX_SCENARIO_S)
            {
                crate::usage!(
                    "--seconds: with a frequency schedule it is the length of the last segment (from {} s on); it must hold at least 2 samples and end by {MAX_SCENARIO_S} s, got {seconds}",
                    num_text(last_t)
                );
            }
            st::schedule_scenario(&spec, amplitude, o.noise, seconds)
        }
    };
    let controllers: &[Controller] = if o.chirp.is_some() {
        &[Controller::SelfTuned]
    } else {
        &Controller::ALL
    };
    let design = TableDesign::new(&spec, engine == EngineKind::RtlAndModel)?;
    let r = st::run(
        &design,
        &Inputs {
            spec: &spec,
            scenario: &scenario,
            controllers,
            delay_ms,
            engine,
            seed: 1,
        },
    )?;
    if let (Some(p), Some(t)) = (&o.plot, &r.trace) {
        let title = format!("{}: {}", spec.name, r.scenario);
        let svg = avc_report::self_tuning::plot(&title, t)
            .map_err(|e| anyhow::anyhow!("cannot draw the plot: {e}"))?;
        avc_safe_io::write_file_atomic(p, "svg", svg.as_bytes())?;
    }
    if let (Some(p), Some(t)) = (&o.csv, &r.trace) {
        let csv = avc_report::self_tuning::csv(t);
        avc_safe_io::write_file_atomic(p, "csv", csv.as_bytes())?;
    }
    if o.json {
        // The per-sample trace goes to --csv and --plot, not to the figures.
        let figures = st::ScenarioResult { trace: None, ..r };
        outln!("{}", serde_json::to_string_pretty(&figures)?);
    } else {
        out!("{}", avc_report::self_tuning::text(&spec.name, &r));
    }
    Ok(())
}
