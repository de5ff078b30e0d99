//! What the report measured, as data: report.json's figures and the curves its plots are drawn from.

use crate::tools::{Ecp5Figures, StaFigures};
use avc_experiments::spectra::SpectrumCurves;
use avc_experiments::workpiece_rows::{Row, Trace};
use avc_synth::XilinxStats;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Generator {
    pub multipliers: usize,
    pub products: usize,
    pub clocks_per_sample: u64,
    pub min_strobe_period_clocks: u64,
    pub output_latency_clocks: u32,
    pub register_bits: u64,
    pub dsp_slices_estimate: u64,
    pub verilog_lines: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Resources {
    pub yosys: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nextpnr: Option<String>,
    pub xc5v: XilinxStats,
    /// Share of the LX50 in %: LUT, FF, DSP48E.
    pub xc5v_share_pct: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xc7: Option<XilinxStats>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecp5: Option<Ecp5Figures>,
    pub disagreements: Vec<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Timing {
    pub clock_mhz: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecp5_fmax_mhz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecp5_margin_pct: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sta_xc7: Option<StaFigures>,
    pub clocks_per_sample: u64,
    pub min_strobe_period_clocks: u64,
    pub latency_clocks: u32,
    pub latency_us: f64,
    pub sample_period_clocks: u64,
    pub sample_period_us: f64,
    pub headroom_clocks: i64,
    pub headroom_pct: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SignalRow {
    pub name: String,
    pub format: String,
    pub bound: f64,
    pub error: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Accuracy {
    pub y_format: String,
    pub u_applied_format: String,
    pub signals: Vec<SignalRow>,
    pub output_error_bound_lsb: f64,
    pub output_error_budget_lsb: f64,
    pub observed_error_lsb: f64,
    pub seconds: f64,
    pub amplitude_v: f64,
    pub attenuation_float_pct: f64,
    pub attenuation_fixed_pct: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attenuation_rtl_pct: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtl_equals_fixed: Option<bool>,
    pub max_u_diff_vs_float_lsb: f64,
    /// The clock-level reference replayed on each simulator from power-up without a reset.
    pub simulators: Vec<SimulatorAgreement>,
}

/// One simulator's clock-level run against the reference (every output on every clock).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulatorAgreement {
    pub simulator: String,
    /// What it ran: the generated Verilog (2- or 4-state) or the generated VHDL.
    pub hdl: String,
    /// Clocks whose outputs all matched.
    pub clocks: u64,
    pub agreed: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlotRef {
    pub file: String,
    pub title: String,
}

/// Every figure of the report (report.json); no run times, so a re-run gives the same file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    pub spec: String,
    pub module: String,
    pub mode: String,
    pub verilog_sha256: String,
    pub command: String,
    pub generator: Generator,
    pub resources: Resources,
    pub timing: Timing,
    pub accuracy: Accuracy,
    pub experiments: Vec<Row>,
    /// The frequency-deviation sweep, the designed LQR's weight study and the spectra of Fig. 10.
    pub robustness: crate::robustness::Robustness,
    pub baseline: crate::baseline::Baseline,
    /// Which observer the design used (`design.observer`) and its radii.
    pub observer: ObserverSummary,
    /// The observer's coordinates the plan chose and every candidate's cost.
    pub realization: Realization,
    pub plots: Vec<PlotRef>,
    /// Section 4.4: the self-tuning experiments and the table design's resources (absent from
    /// a report made without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_tuning: Option<crate::self_tuning::SelfTuningSection>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ObserverSummary {
    /// "continuous" or "discrete".
    pub kind: String,
    /// Spectral radius of Ao.
    pub spectral_radius: f64,
    /// The sampled closed loop's (plant, observer, linear law), the worse of phi1 = 1 and 0.
    pub sampled_loop_radius: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The observer Riccati equation's relative residual (None for a given L).
    pub riccati_residual: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Realization {
    pub coordinates: avc_plan::Coordinates,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// None for a plan not chosen among candidates (a family's: the design's coordinates).
    pub choice: Option<avc_plan::RealizationChoice>,
}

/// The curves the plots are drawn from (not in report.json): the design's closed loop with the
/// controller off and with the fixed-point model, and the spectra of Fig. 10.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Curves {
    pub sample_rate_hz: f64,
    pub off: Trace,
    pub fixed: Trace,
    /// The law's limits on input 0 (V) and whether it is the inner form (the u plot's lines).
    pub h_limit: f64,
    pub f_limit: f64,
    pub inner: bool,
    pub spectra: Vec<SpectrumCurves>,
    /// The self-tuned runs' traces section 4.4 plots, by plot file.
    #[serde(default)]
    pub self_tuning: Vec<(String, avc_experiments::self_tuning::TunedTrace)>,
}

/// Everything one measurement gives: [`render`](crate::files::render) turns it into the
/// report's files without measuring again.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReportData {
    pub report: Report,
    /// Samples of the closed loop the plots show.
    pub samples: usize,
    pub curves: Curves,
}
