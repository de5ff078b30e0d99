//! The flags' values checked after parsing (ranges, combinations: a usage error, exit 2) and the option groups several commands share.

use crate::{ControllerKind, Formats};
use anyhow::{bail, Result};
use avc_design::spec::Multipliers;
use avc_design::Spec;
use avc_plan::PlanKind;
use std::path::PathBuf;

/// The fixed-point plan `--formats` names.
pub fn plan_kind(f: Formats) -> PlanKind {
    match f {
        Formats::Analysed => PlanKind::Analysed,
        Formats::Uniform => PlanKind::Uniform,
        Formats::OneWord => PlanKind::OneWord,
    }
}

/// The `--multipliers` flag's value (None without the flag); a bad value is a usage error.
pub fn multipliers_flag(s: &Option<String>) -> Result<Option<Multipliers>> {
    let Some(s) = s else { return Ok(None) };
    if s == "all" {
        return Ok(Some(Multipliers::All(avc_design::spec::AllKeyword::All)));
    }
    match s.parse::<u32>() {
        Ok(k) if k >= 1 => Ok(Some(Multipliers::Count(k))),
        _ => crate::usage!("--multipliers: expected a count >= 1 or \"all\", got {s:?}"),
    }
}

/// Applies the `--multipliers` flag to the spec.
pub fn parse_multipliers(s: &Option<String>, spec: &mut Spec) -> Result<()> {
    if let Some(k) = multipliers_flag(s)? {
        spec.hardware.multipliers = k;
    }
    Ok(())
}

/// The longest lock-step `verify` runs (about an hour at the harness's speed).
pub const MAX_VERIFY_SAMPLES: u64 = 1_000_000_000;

#[derive(clap::Args)]
pub struct SimulateOptions {
    #[arg(long = "controller", value_enum, default_value = "float")]
    pub kind: ControllerKind,
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Disturbance amplitude in V (default: the spec's workpiece.amplitude).
    #[arg(long)]
    pub amplitude: Option<f64>,
    #[arg(long, value_enum, default_value = "analysed")]
    pub formats: Formats,
    #[arg(long)]
    pub json: bool,
    /// Write the y and u traces (controller on) as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot y (off and on) and u as SVG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// With workpiece.frequency_schedule: how long after each frequency step the host loads the nearest family member (ms).
    #[arg(long, default_value_t = 200.0)]
    pub retune_delay_ms: f64,
    /// FROM:TO:STEP in Hz: run the design against a disturbance at each frequency (--seconds per point) beside the designed LQR.
    #[arg(long)]
    pub sweep: Option<String>,
    /// With --sweep: the attenuation (%) the deviation band must keep.
    #[arg(long, default_value_t = 50.0)]
    pub keep: f64,
}

/// The disturbance amplitude of a simulation: `--amplitude` (a usage error unless > 0) or the
/// spec's `workpiece.amplitude` (refused when 0): the attenuation of no disturbance is undefined.
pub fn checked_amplitude(flag: Option<f64>, spec: &Spec) -> Result<f64> {
    match flag {
        Some(a) if !(a.is_finite() && a > 0.0 && a <= avc_design::spec::MAX_VOLTS) => {
            crate::usage!(
                "--amplitude: must be a voltage in (0, {}] V (the attenuation of no disturbance is undefined), got {a}",
                avc_design::spec::MAX_VOLTS
            )
        }
        Some(a) => Ok(a),
        None if spec.workpiece.amplitude > 0.0 => Ok(spec.workpiece.amplitude),
        None => bail!(
            "spec {}: workpiece.amplitude is 0 V: the attenuation of no disturbance is undefined; give a disturbance (workpiece.amplitude or --amplitude)",
            spec.name
        ),
    }
}
