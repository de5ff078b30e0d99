//! The controller spec (TOML): plant, disturbance, design weights, law, I/O scaling and hardware budget.

use crate::error::{DesignError, Result};
use crate::linalg::{eigenvalues, Mat};
use serde::{Deserialize, Serialize};

/// The paper's 10 Hz design: what `avc-hdl` runs when no spec is given.
pub const DEFAULT_SPEC: &str = include_str!("../../examples/paper-10hz.toml");

pub type Rows = Vec<Vec<f64>>;

/// Size limits: the solvers are dense (Kronecker forms), sized for controllers.
pub const MAX_STATES: usize = 16;
pub const MAX_CHANNELS: usize = 4;
pub const MAX_EXO_STATES: usize = 13;

/// Magnitude limits: checked before any maths so that nothing downstream overflows to NaN or
/// infinity. Each is orders of magnitude beyond a realistic controller (see examples/*.toml).
///
/// Largest |entry| of any matrix (plant, given, mismatch; per time unit): realistic ones are < 1e3.
pub const MAX_MATRIX_ENTRY: f64 = 1e6;
/// plant.time_unit_s lies in [1 ns, 1000 s] (the examples use 1 ms).
pub const TIME_UNIT_S_RANGE: (f64, f64) = (1e-9, 1e3);
/// Converter full scales lie in [1 mV, 1 kV] (the examples use 10 V).
pub const FULL_SCALE_V_RANGE: (f64, f64) = (1e-3, 1e3);
/// io.sensor_v_per_mm lies in [1e-6, 1e6] V/mm (the examples use 5 V/mm).
pub const SENSOR_V_PER_MM_RANGE: (f64, f64) = (1e-6, 1e6);
/// Voltages of the law and the workpiece (h_limit, f_limit, amplitude) are at most 1 kV.
pub const MAX_VOLTS: f64 = 1e3;
/// Displacements of the workpiece scenario (offsets, in mm) are at most 1 m.
pub const MAX_MM: f64 = 1e3;
/// Times of the workpiece scenario (clicks, offsets) lie in [0, 3600] s: the longest simulation.
pub const MAX_SCENARIO_S: f64 = 3600.0;
/// The sample period in seconds (law.sample_period * plant.time_unit_s) lies in [10 us, 10 s]:
/// 100 kHz is already far beyond a sampled controller of this kind (the paper's runs at 1 kHz),
/// and 1 us is what the seconds-for-time-units slip (0.001 with 1 ms time units) gives.
pub const SAMPLE_PERIOD_S_RANGE: (f64, f64) = (1e-5, 10.0);
/// At most this many samples per radian of the fastest plant mode or disturbance: a faster
/// sample rate puts every plant and disturbance pole within 1e-4 of 1 (no peak gain can be
/// bounded in the plan's horizon) and is almost always seconds written where time units are meant.
pub const MAX_SAMPLES_PER_RADIAN: f64 = 1e4;
/// A plant mode may grow by at most e^20 over one sample (exp of more overflows the analysis).
pub const MAX_GROWTH_PER_SAMPLE: f64 = 20.0;
/// Disturbance frequencies are at least 1 mHz.
pub const MIN_FREQUENCY_HZ: f64 = 1e-3;
/// At most this many entries in `workpiece.frequency_schedule`.
pub const MAX_SCHEDULE_ENTRIES: usize = 1000;
/// Design weights (epsilon, sigma, noise intensities) lie in [1e-12, 1e12].
pub const WEIGHT_RANGE: (f64, f64) = (1e-12, 1e12);
/// hardware.clock_hz lies in [1 kHz, 10 GHz].
pub const CLOCK_HZ_RANGE: (f64, f64) = (1e3, 1e10);
/// Counters (t0 in samples, clocks per sample) fit in 32 bits.
pub const MAX_COUNT: f64 = 4_294_967_295.0;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub name: String,
    pub plant: PlantSpec,
    pub disturbance: DisturbanceSpec,
    #[serde(default)]
    pub design: DesignSpec,
    #[serde(default)]
    pub law: LawSpec,
    #[serde(default)]
    pub io: IoSpec,
    #[serde(default)]
    pub hardware: HardwareSpec,
    #[serde(default)]
    pub workpiece: WorkpieceSpec,
    /// The designs one hardware must cover (its coefficients then live in a run-time bank).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<crate::family::FamilySpec>,
}

/// x' = A x + B u + P xi,  y = C x + Q xi, in units of `time_unit_s`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct PlantSpec {
    #[serde(default = "default_time_unit")]
    pub time_unit_s: f64,
    pub A: Rows,
    pub B: Rows,
    pub C: Rows,
    pub P: Rows,
    pub Q: Rows,
}

fn default_time_unit() -> f64 {
    1e-3
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    pub frequencies_hz: Vec<f64>,
    #[serde(default)]
    pub bias: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    #[serde(default = "default_sigma")]
    pub sigma: f64,
    /// diag W, length n + r; default 1e-4 for plant states, 1e-2 for exosystem states.
    #[serde(default)]
    pub observer_process_noise: Option<Vec<f64>>,
    /// diag V, length q; default 1e-4.
    #[serde(default)]
    pub observer_measurement_noise: Option<Vec<f64>>,
    /// How the Kalman observer is designed: "continuous" (the paper's: continuous Riccati, then
    /// discretised) or "discrete" (the discrete Riccati equation of the sampled plant, stable at
    /// any sample period where the sampled pair is detectable).
    #[serde(default)]
    pub observer: ObserverKind,
    #[serde(default)]
    pub given: GivenSpec,
    /// `[design.lqr]`: the weights of the plant-only LQR baseline (`lqr_design`); None: its defaults.
    #[serde(default)]
    pub lqr: Option<crate::lqr_design::LqrWeights>,
}

/// See [`DesignSpec::observer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObserverKind {
    #[default]
    Continuous,
    Discrete,
}

impl<'de> Deserialize<'de> for ObserverKind {
    // By hand, so that a misspelling names the field and both choices.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        match text.as_str() {
            "continuous" => Ok(ObserverKind::Continuous),
            "discrete" => Ok(ObserverKind::Discrete),
            _ => Err(serde::de::Error::custom(format!(
                "spec field `design.observer`: must be \"continuous\" (the paper's continuous Kalman observer, discretised) or \"discrete\" (the discrete Riccati equation of the sampled plant), got {text:?}"
            ))),
        }
    }
}

impl ObserverKind {
    /// The spec's spelling.
    pub fn name(self) -> &'static str {
        match self {
            ObserverKind::Continuous => "continuous",
            ObserverKind::Discrete => "discrete",
        }
    }
}

fn default_epsilon() -> f64 {
    0.002
}
fn default_sigma() -> f64 {
    0.15
}

impl Default for DesignSpec {
    fn default() -> Self {
        DesignSpec {
            epsilon: default_epsilon(),
            sigma: default_sigma(),
            observer_process_noise: None,
            observer_measurement_noise: None,
            observer: ObserverKind::default(),
            given: GivenSpec::default(),
            lqr: None,
        }
    }
}

/// Already-designed matrices, used instead of the computed ones.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct GivenSpec {
    pub Phi: Option<Rows>,
    pub Lambda: Option<Rows>,
    pub Psi: Option<Rows>,
    pub F: Option<Rows>,
    pub L: Option<Rows>,
    pub X_I: Option<Rows>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawForm {
    /// (13): u = (1 - phi1) h(Lambda xihat) + phi2 f(w / phi2)
    Inner,
    /// (14): u = h((1 - phi1) Lambda xihat + phi2 f(w / phi2))
    Outer,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSpec {
    #[serde(default = "default_form")]
    pub form: LawForm,
    #[serde(default = "default_limit")]
    pub h_limit: Vec<f64>,
    #[serde(default = "default_limit")]
    pub f_limit: Vec<f64>,
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    #[serde(default = "default_t0")]
    pub t0: f64,
    #[serde(default = "default_sample_period")]
    pub sample_period: f64,
}

fn default_form() -> LawForm {
    LawForm::Inner
}
fn default_limit() -> Vec<f64> {
    vec![0.2]
}
fn default_alpha() -> f64 {
    0.1
}
fn default_gamma() -> f64 {
    0.0043
}
fn default_t0() -> f64 {
    200.0
}
fn default_sample_period() -> f64 {
    1.0
}

impl Default for LawSpec {
    fn default() -> Self {
        LawSpec {
            form: default_form(),
            h_limit: default_limit(),
            f_limit: default_limit(),
            alpha: default_alpha(),
            gamma: default_gamma(),
            t0: default_t0(),
            sample_period: default_sample_period(),
        }
    }
}

/// Converter scaling; the controller's input is the ADC code and its output the DAC code.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoSpec {
    #[serde(default = "default_bits")]
    pub adc_bits: u32,
    #[serde(default = "default_full_scale")]
    pub adc_full_scale_v: f64,
    #[serde(default = "default_sensor_gain")]
    pub sensor_v_per_mm: f64,
    #[serde(default = "default_bits")]
    pub dac_bits: u32,
    #[serde(default = "default_full_scale")]
    pub dac_full_scale_v: f64,
    #[serde(default = "default_dac_offset")]
    pub dac_offset_v: f64,
}

fn default_bits() -> u32 {
    16
}
fn default_full_scale() -> f64 {
    10.0
}
fn default_sensor_gain() -> f64 {
    5.0
}
fn default_dac_offset() -> f64 {
    0.8
}

impl Default for IoSpec {
    fn default() -> Self {
        IoSpec {
            adc_bits: default_bits(),
            adc_full_scale_v: default_full_scale(),
            sensor_v_per_mm: default_sensor_gain(),
            dac_bits: default_bits(),
            dac_full_scale_v: default_full_scale(),
            dac_offset_v: default_dac_offset(),
        }
    }
}

impl IoSpec {
    /// Volts per ADC code.
    pub fn adc_lsb_v(&self) -> f64 {
        self.adc_full_scale_v / (1u64 << (self.adc_bits - 1)) as f64
    }
    /// Millimetres of displacement per ADC code.
    pub fn adc_lsb_mm(&self) -> f64 {
        self.adc_lsb_v() / self.sensor_v_per_mm
    }
    /// Volts per DAC code.
    pub fn dac_lsb_v(&self) -> f64 {
        self.dac_full_scale_v / (1u64 << (self.dac_bits - 1)) as f64
    }
    pub fn adc_min(&self) -> i64 {
        -(1i64 << (self.adc_bits - 1))
    }
    pub fn adc_max(&self) -> i64 {
        (1i64 << (self.adc_bits - 1)) - 1
    }
    pub fn dac_min(&self) -> i64 {
        -(1i64 << (self.dac_bits - 1))
    }
    pub fn dac_max(&self) -> i64 {
        (1i64 << (self.dac_bits - 1)) - 1
    }
    /// The DAC offset as a whole code (the hardware adds an integer).
    pub fn dac_offset_code(&self) -> i64 {
        (self.dac_offset_v / self.dac_lsb_v()).round() as i64
    }
    /// ADC code for a displacement in mm: rounded and saturated as the converter does.
    pub fn adc_code_of_mm(&self, y_mm: f64) -> i64 {
        let code = (y_mm / self.adc_lsb_mm()).round();
        if code.is_nan() {
            0
        } else {
            (code as i64).clamp(self.adc_min(), self.adc_max())
        }
    }
    /// ADC codes of one sample's outputs.
    pub fn adc_codes_of_mm(&self, y_mm: &[f64]) -> Vec<i64> {
        y_mm.iter().map(|y| self.adc_code_of_mm(*y)).collect()
    }
    /// Control voltage u (offset removed) that a DAC code applies.
    pub fn u_of_dac_code(&self, code: i64) -> f64 {
        (code - self.dac_offset_code()) as f64 * self.dac_lsb_v()
    }
}

/// How many multipliers the datapath shares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum Multipliers {
    Count(u32),
    All(AllKeyword),
}

/// Read by hand: serde's untagged enum would answer "two" with "data did not match any variant".
impl<'de> Deserialize<'de> for Multipliers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl serde::de::Visitor<'_> for Visit {
            type Value = Multipliers;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an integer >= 1 or \"all\"")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Multipliers, E> {
                match u32::try_from(v) {
                    Ok(n) if n >= 1 => Ok(Multipliers::Count(n)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Signed(v), &self)),
                }
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Multipliers, E> {
                match u32::try_from(v) {
                    Ok(n) if n >= 1 => Ok(Multipliers::Count(n)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Unsigned(v), &self)),
                }
            }
            fn visit_str<E: serde::de::Error>(
                self,
                v: &str,
            ) -> std::result::Result<Multipliers, E> {
                if v == "all" {
                    Ok(Multipliers::All(AllKeyword::All))
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(Visit)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AllKeyword {
    All,
}

impl std::fmt::Display for Multipliers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Multipliers::Count(n) => write!(f, "{n}"),
            Multipliers::All(_) => write!(f, "all"),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareSpec {
    #[serde(default = "default_clock")]
    pub clock_hz: f64,
    #[serde(default = "default_multipliers")]
    pub multipliers: Multipliers,
    #[serde(default = "default_a_bits")]
    pub multiplier_a_bits: u32,
    #[serde(default = "default_b_bits")]
    pub multiplier_b_bits: u32,
    /// Pipeline stages of a multiplier (DSP48 with input, M and P registers).
    #[serde(default = "default_mult_latency")]
    pub multiplier_latency: u32,
    #[serde(default = "default_output_error")]
    pub output_error_lsb: f64,
    /// Coefficient words widen until every quantised observer eigenvalue lies within this fraction
    /// of the ideal observer's stability margin (1 - spectral radius) of its ideal position.
    #[serde(default = "default_eig_tolerance")]
    pub coefficient_eig_tolerance: f64,
    /// Hardware multiplier slices of the target (the PXI-7852R's Virtex-5 LX50 has 48 DSP48E).
    #[serde(default = "default_dsp_slices")]
    pub dsp_slices: u32,
    /// How a product wider than the multiplier's ports is made: "space" (one wide pipelined
    /// multiplier that synthesis splits over several DSP slices) or "time" (pieces that fit one
    /// `multiplier_a_bits x multiplier_b_bits` slice, one per clock, accumulated exactly: one
    /// slice per multiplier; `multiplier_latency` then does not apply).
    #[serde(default)]
    pub multiplier_split: MultiplierSplit,
    /// Where the coefficients live: "constants" (in the logic) or "write_port" (a bank the host
    /// loads at run time, committed at a sample boundary). Default: "write_port" with a
    /// `[family]`, else "constants".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coefficient_bank: Option<CoefficientBank>,
    /// The coordinates the observer state is kept in: "auto" (the plan evaluates every candidate
    /// and picks the cheapest that meets the budget), "design" (the design's own state
    /// coordinates), "modal" (real block-diagonal) or "scaled_modal" (modal, each mode scaled to
    /// a unit peak bound).
    #[serde(default)]
    pub realization: Realization,
}

/// See [`HardwareSpec::realization`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Realization {
    #[default]
    Auto,
    Design,
    Modal,
    ScaledModal,
}

/// See [`HardwareSpec::coefficient_bank`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoefficientBank {
    Constants,
    WritePort,
}

/// See [`HardwareSpec::multiplier_split`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MultiplierSplit {
    Space,
    /// The default: one DSP slice per multiplier, sums of products accumulated in it.
    #[default]
    Time,
}

fn default_dsp_slices() -> u32 {
    48
}

fn default_eig_tolerance() -> f64 {
    0.1
}

fn default_clock() -> f64 {
    40e6
}
fn default_multipliers() -> Multipliers {
    Multipliers::Count(1)
}
fn default_a_bits() -> u32 {
    25
}
fn default_b_bits() -> u32 {
    18
}
fn default_mult_latency() -> u32 {
    3
}
fn default_output_error() -> f64 {
    0.5
}

impl Default for HardwareSpec {
    fn default() -> Self {
        HardwareSpec {
            clock_hz: default_clock(),
            multipliers: default_multipliers(),
            multiplier_a_bits: default_a_bits(),
            multiplier_b_bits: default_b_bits(),
            multiplier_latency: default_mult_latency(),
            output_error_lsb: default_output_error(),
            coefficient_eig_tolerance: default_eig_tolerance(),
            dsp_slices: default_dsp_slices(),
            multiplier_split: MultiplierSplit::default(),
            coefficient_bank: None,
            realization: Realization::default(),
        }
    }
}

/// The simulated workpiece's scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkpieceSpec {
    /// xi(0) = [amplitude, 0, ...] in V.
    #[serde(default = "default_amplitude")]
    pub amplitude: f64,
    /// State kicks x += state at time at_s.
    #[serde(default)]
    pub clicks: Vec<Click>,
    /// Constant output offsets added to y from time at_s on.
    #[serde(default)]
    pub offsets: Vec<OutputOffset>,
    /// The truth model's own A and B (plant mismatch).
    #[serde(default)]
    pub mismatch: Option<Mismatch>,
    /// `[[time_s, hz], ...]`: the disturbance frequency steps to `hz` at `time_s` (first time 0),
    /// its state kept (continuous in amplitude and phase). Empty: the `[disturbance]` frequency.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frequency_schedule: Vec<[f64; 2]>,
}

fn default_amplitude() -> f64 {
    0.2
}

impl Default for WorkpieceSpec {
    fn default() -> Self {
        WorkpieceSpec {
            amplitude: default_amplitude(),
            clicks: Vec::new(),
            offsets: Vec::new(),
            mismatch: None,
            frequency_schedule: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Click {
    pub at_s: f64,
    pub state: Vec<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputOffset {
    pub at_s: f64,
    pub mm: Vec<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Mismatch {
    pub A: Rows,
    pub B: Rows,
}

fn field(name: &str, reason: impl Into<String>) -> DesignError {
    DesignError::Field {
        field: name.to_string(),
        reason: reason.into(),
    }
}

/// A matrix from rows, checked for shape and finiteness.
pub fn matrix(
    name: &str,
    rows: &Rows,
    want_rows: Option<usize>,
    want_cols: Option<usize>,
) -> Result<Mat> {
    if rows.is_empty() {
        return Err(field(name, "the matrix is empty"));
    }
    let cols = rows[0].len();
    if cols == 0 {
        return Err(field(name, "the matrix has an empty row"));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != cols {
            return Err(field(
                name,
                format!("row {i} has {} entries but row 0 has {cols}", row.len()),
            ));
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(field(
                name,
                format!("entry [{i}][{j}] is not a finite number"),
            ));
        }
        if let Some(j) = row.iter().position(|v| v.abs() > MAX_MATRIX_ENTRY) {
            return Err(field(
                name,
                format!(
                    "entry [{i}][{j}] = {:e} is beyond the supported magnitude {MAX_MATRIX_ENTRY:e} (entries are per plant.time_unit_s; choose a time unit or state scaling that keeps them moderate)",
                    row[j]
                ),
            ));
        }
    }
    if let Some(r) = want_rows {
        if rows.len() != r {
            return Err(field(
                name,
                format!("expected {r} rows, got {}", rows.len()),
            ));
        }
    }
    if let Some(c) = want_cols {
        if cols != c {
            return Err(field(name, format!("expected {c} columns, got {cols}")));
        }
    }
    Ok(Mat::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(field(name, format!("must be a finite number > 0, got {v}")))
    }
}

/// A finite number in [lo, hi] (`unit` follows the numbers in the message).
fn in_range(name: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<()> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(field(
            name,
            format!(
                "must be a finite number in [{}, {}]{unit}, got {}",
                num_text(lo),
                num_text(hi),
                num_text(v)
            ),
        ))
    }
}

/// Every entry a finite number in [lo, hi].
fn entries_in_range(name: &str, v: &[f64], range: (f64, f64), unit: &str) -> Result<()> {
    let (lo, hi) = range;
    for (i, x) in v.iter().enumerate() {
        if !(x.is_finite() && (lo..=hi).contains(x)) {
            return Err(field(
                name,
                format!(
                    "entry {i} must be a finite number in [{}, {}]{unit}, got {}",
                    num_text(lo),
                    num_text(hi),
                    num_text(*x)
                ),
            ));
        }
    }
    Ok(())
}

/// Seconds for messages: "1 µs", "1 ms", "2.5 s".
pub fn seconds_text(s: f64) -> String {
    let s = six_digits(s);
    let (v, unit) = if s >= 1.0 {
        (s, "s")
    } else if s >= 1e-3 {
        (s * 1e3, "ms")
    } else if s >= 1e-6 {
        (s * 1e6, "µs")
    } else {
        (s * 1e9, "ns")
    };
    format!("{} {unit}", num_text(v))
}

/// Hertz for messages: "1 kHz", "1 MHz".
pub fn hertz_text(hz: f64) -> String {
    let hz = six_digits(hz);
    let (v, unit) = if hz >= 1e9 {
        (hz / 1e9, "GHz")
    } else if hz >= 1e6 {
        (hz / 1e6, "MHz")
    } else if hz >= 1e3 {
        (hz / 1e3, "kHz")
    } else {
        (hz, "Hz")
    };
    format!("{} {unit}", num_text(v))
}

/// Rounded to six significant digits (so that 9.999999999999999e8 is 1e9).
fn six_digits(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// A number for messages: six decimals with trailing zeros dropped, or exponent notation
/// when it is very small or very large (so that 1e308 does not print as 309 digits).
pub fn num_text(v: f64) -> String {
    if v == 0.0 {
        return "0".into(); // never "-0"
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-3 || v.abs() >= 1e7 {
        return format!("{:e}", six_digits(v));
    }
    let t = format!("{v:.6}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn vector_of_len(name: &str, v: &[f64], len: usize, strictly_positive: bool) -> Result<()> {
    if v.len() != len {
        return Err(field(
            name,
            format!("expected {len} entries, got {}", v.len()),
        ));
    }
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() || (strictly_positive && *x <= 0.0) {
            return Err(field(
                name,
                format!(
                    "entry {i} must be a finite number{}, got {x}",
                    if strictly_positive { " > 0" } else { "" }
                ),
            ));
        }
    }
    Ok(())
}

/// The plant matrices, checked against each other.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct Plant {
    pub A: Mat,
    pub B: Mat,
    pub C: Mat,
    pub P: Mat,
    pub Q: Mat,
}

impl Plant {
    pub fn n(&self) -> usize {
        self.A.nrows()
    }
    pub fn m(&self) -> usize {
        self.B.ncols()
    }
    pub fn r(&self) -> usize {
        self.P.ncols()
    }
}

impl Spec {
    /// Parses and validates a spec; the error names the field.
    pub fn from_toml(text: &str) -> Result<Spec> {
        let spec: Spec = toml::from_str(text).map_err(|e| DesignError::Parse(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    pub fn default_spec() -> Spec {
        Spec::from_toml(DEFAULT_SPEC).expect("the embedded default spec is valid")
    }

    /// Clocks of `hardware.clock_hz` in one sample period, rounded down.
    pub fn sample_period_clocks(&self) -> u64 {
        let seconds = self.law.sample_period * self.plant.time_unit_s;
        (self.hardware.clock_hz * seconds + 1e-9).floor() as u64
    }

    /// Where the coefficients live (see [`HardwareSpec::coefficient_bank`]).
    pub fn coefficient_bank(&self) -> CoefficientBank {
        self.hardware
            .coefficient_bank
            .unwrap_or(if self.family.is_some() {
                CoefficientBank::WritePort
            } else {
                CoefficientBank::Constants
            })
    }

    /// Number of exosystem states implied by the disturbance section.
    pub fn r(&self) -> usize {
        2 * self.disturbance.frequencies_hz.len() + usize::from(self.disturbance.bias)
    }

    pub fn plant(&self) -> Result<Plant> {
        let p = &self.plant;
        let a = matrix("plant.A", &p.A, None, None)?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(field(
                "plant.A",
                format!("must be square, got {n}x{}", a.ncols()),
            ));
        }
        let b = matrix("plant.B", &p.B, Some(n), None)?;
        let m = b.ncols();
        let c = matrix("plant.C", &p.C, None, Some(n))?;
        if c.nrows() != m {
            return Err(field(
                "plant.C",
                format!(
                    "has {} outputs but plant.B has {m} inputs; the regulator needs as many outputs as inputs",
                    c.nrows()
                ),
            ));
        }
        let r = self.r();
        let pm = matrix("plant.P", &p.P, Some(n), Some(r)).map_err(|e| annotate_r(e, r))?;
        let q = matrix("plant.Q", &p.Q, Some(m), Some(r)).map_err(|e| annotate_r(e, r))?;
        Ok(Plant {
            A: a,
            B: b,
            C: c,
            P: pm,
            Q: q,
        })
    }

    pub fn validate(&self) -> Result<()> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic())
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(field(
                "name",
                format!("must start with a letter and hold only letters, digits, '-' and '_' (it names the Verilog module), got {:?}", self.name),
            ));
        }
        in_range(
            "plant.time_unit_s",
            self.plant.time_unit_s,
            TIME_UNIT_S_RANGE,
            " s",
        )?;
        let plant = self.plant()?;
        let (n, m, r) = (plant.n(), plant.m(), plant.r());
        // The dense solvers are sized for controllers, not for finite-element models.
        if n > MAX_STATES {
            return Err(field(
                "plant.A",
                format!("{n} states: at most {MAX_STATES} are supported"),
            ));
        }
        if m > MAX_CHANNELS {
            return Err(field(
                "plant.B",
                format!("{m} inputs: at most {MAX_CHANNELS} are supported"),
            ));
        }
        if r > MAX_EXO_STATES {
            return Err(field(
                "disturbance.frequencies_hz",
                format!("{r} exosystem states: at most {MAX_EXO_STATES} are supported"),
            ));
        }
        if self.disturbance.frequencies_hz.is_empty() && !self.disturbance.bias {
            return Err(field(
                "disturbance.frequencies_hz",
                "no disturbance: give at least one frequency or bias = true",
            ));
        }
        for (i, f) in self.disturbance.frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && *f >= MIN_FREQUENCY_HZ) {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!(
                        "entry {i} must be a frequency of at least {MIN_FREQUENCY_HZ} Hz, got {f}"
                    ),
                ));
            }
        }
        let d = &self.design;
        in_range("design.epsilon", d.epsilon, WEIGHT_RANGE, "")?;
        in_range("design.sigma", d.sigma, WEIGHT_RANGE, "")?;
        if let Some(w) = &d.observer_process_noise {
            vector_of_len("design.observer_process_noise", w, n + r, true)?;
            entries_in_range("design.observer_process_noise", w, WEIGHT_RANGE, "")?;
        }
        if let Some(v) = &d.observer_measurement_noise {
            vector_of_len("design.observer_measurement_noise", v, m, true)?;
            entries_in_range("design.observer_measurement_noise", v, WEIGHT_RANGE, "")?;
        }
        if let Some(w) = &d.lqr {
            w.validate()?;
        }
        let g = &d.given;
        if d.observer == ObserverKind::Discrete && g.L.is_some() {
            return Err(field(
                "design.observer",
                "\"discrete\" designs its own sampled gain; design.given.L is a continuous-time gain (drop one of the two)",
            ));
        }
        let given: [(&str, &Option<Rows>, usize, usize); 6] = [
            ("design.given.Phi", &g.Phi, n, r),
            ("design.given.Lambda", &g.Lambda, m, r),
            ("design.given.Psi", &g.Psi, n, r),
            ("design.given.F", &g.F, m, n),
            ("design.given.L", &g.L, n + r, m),
            ("design.given.X_I", &g.X_I, n, n),
        ];
        for (name, rows, nr, nc) in given {
            if let Some(rows) = rows {
                matrix(name, rows, Some(nr), Some(nc))?;
            }
        }
        let l = &self.law;
        for (name, limit) in [("law.h_limit", &l.h_limit), ("law.f_limit", &l.f_limit)] {
            vector_of_len(name, limit, m, true)?;
            at_most(name, limit, MAX_VOLTS, "V")?;
        }
        if !(l.alpha > 0.0 && l.alpha < 1.0) {
            return Err(field(
                "law.alpha",
                format!("must lie in (0, 1), got {}", l.alpha),
            ));
        }
        positive("law.gamma", l.gamma)?;
        self.check_sample_period(&plant)?;
        let decay = l.gamma * l.sample_period;
        if !(1e-9..=1e3).contains(&decay) {
            return Err(field(
                "law.gamma",
                format!("gamma * law.sample_period = {decay:e}: phi decays by exp(-{decay:e}) per sample; the product must lie in [1e-9, 1e3]"),
            ));
        }
        if !(l.t0.is_finite() && l.t0 >= 0.0) {
            return Err(field(
                "law.t0",
                format!("must be a time >= 0, got {}", l.t0),
            ));
        }
        let t0_samples = (l.t0 / l.sample_period).round();
        if t0_samples > MAX_COUNT {
            return Err(field(
                "law.t0",
                format!("{} time units are {} samples; the hardware's counter holds at most {MAX_COUNT} (32 bits)", num_text(l.t0), num_text(t0_samples)),
            ));
        }
        let io = &self.io;
        for (name, bits) in [("io.adc_bits", io.adc_bits), ("io.dac_bits", io.dac_bits)] {
            if !(2..=24).contains(&bits) {
                return Err(field(name, format!("must be between 2 and 24, got {bits}")));
            }
        }
        in_range(
            "io.adc_full_scale_v",
            io.adc_full_scale_v,
            FULL_SCALE_V_RANGE,
            " V",
        )?;
        in_range(
            "io.dac_full_scale_v",
            io.dac_full_scale_v,
            FULL_SCALE_V_RANGE,
            " V",
        )?;
        in_range(
            "io.sensor_v_per_mm",
            io.sensor_v_per_mm,
            SENSOR_V_PER_MM_RANGE,
            " V/mm",
        )?;
        if !(io.dac_offset_v.is_finite() && io.dac_offset_v.abs() < io.dac_full_scale_v) {
            return Err(field(
                "io.dac_offset_v",
                format!(
                    "must be a finite voltage inside the DAC range (-{fs}, {fs}) V (io.dac_full_scale_v), got {}",
                    num_text(io.dac_offset_v),
                    fs = num_text(io.dac_full_scale_v)
                ),
            ));
        }
        let hw = &self.hardware;
        in_range("hardware.clock_hz", hw.clock_hz, CLOCK_HZ_RANGE, " Hz")?;
        let clocks = hw.clock_hz * l.sample_period * self.plant.time_unit_s;
        if clocks > MAX_COUNT {
            return Err(field(
                "hardware.clock_hz",
                format!("{clocks:e} clocks per sample ({} Hz for a {} sample period); the hardware's sample counter holds at most {MAX_COUNT} (32 bits)", hw.clock_hz, seconds_text(l.sample_period * self.plant.time_unit_s)),
            ));
        }
        if hw.multipliers == Multipliers::Count(0) {
            return Err(field(
                "hardware.multipliers",
                "must be at least 1 (or \"all\")",
            ));
        }
        for (name, bits) in [
            ("hardware.multiplier_a_bits", hw.multiplier_a_bits),
            ("hardware.multiplier_b_bits", hw.multiplier_b_bits),
        ] {
            if !(8..=64).contains(&bits) {
                return Err(field(name, format!("must be between 8 and 64, got {bits}")));
            }
        }
        if !(1..=8).contains(&hw.multiplier_latency) {
            return Err(field(
                "hardware.multiplier_latency",
                format!("must be between 1 and 8, got {}", hw.multiplier_latency),
            ));
        }
        in_range(
            "hardware.output_error_lsb",
            hw.output_error_lsb,
            (1e-6, 1e6),
            " LSB",
        )?;
        in_range(
            "hardware.coefficient_eig_tolerance",
            hw.coefficient_eig_tolerance,
            (1e-6, 1e3),
            "",
        )?;
        if let Some(family) = &self.family {
            family.frequency_sets(self.disturbance.frequencies_hz.len())?;
        }
        if matches!(
            hw.realization,
            Realization::Modal | Realization::ScaledModal
        ) && self.coefficient_bank() == CoefficientBank::WritePort
        {
            return Err(field(
                "hardware.realization",
                "modal coordinates need hardware.coefficient_bank = \"constants\": a run-time bank keeps the observer state across a commit, and every design has its own modal basis (use \"design\" or \"auto\")",
            ));
        }
        let wp = &self.workpiece;
        in_range("workpiece.amplitude", wp.amplitude, (0.0, MAX_VOLTS), " V")?;
        for (i, c) in wp.clicks.iter().enumerate() {
            let name = format!("workpiece.clicks[{i}].state");
            vector_of_len(&name, &c.state, n, false)?;
            at_most(&name, &c.state, MAX_MATRIX_ENTRY, "")?;
            scenario_time(&format!("workpiece.clicks[{i}].at_s"), c.at_s)?;
        }
        for (i, o) in wp.offsets.iter().enumerate() {
            let name = format!("workpiece.offsets[{i}].mm");
            vector_of_len(&name, &o.mm, m, false)?;
            at_most(&name, &o.mm, MAX_MM, "mm")?;
            scenario_time(&format!("workpiece.offsets[{i}].at_s"), o.at_s)?;
        }
        if let Some(mm) = &wp.mismatch {
            let a = matrix("workpiece.mismatch.A", &mm.A, Some(n), Some(n))?;
            matrix("workpiece.mismatch.B", &mm.B, Some(n), Some(m))?;
            check_growth("workpiece.mismatch.A", &a, l.sample_period)?;
        }
        self.check_limits_against_io()?;
        self.check_frequency_schedule()?;
        Ok(())
    }

    /// Every limit against the I/O it drives: the law's limits on u must be voltages the DAC can
    /// put out on both sides of its offset, and the workpiece's output offsets displacements the
    /// ADC can read.
    fn check_limits_against_io(&self) -> Result<()> {
        let io = &self.io;
        let headroom = io.dac_full_scale_v - io.dac_offset_v.abs();
        for (name, limit) in [
            ("law.h_limit", &self.law.h_limit),
            ("law.f_limit", &self.law.f_limit),
        ] {
            if let Some(i) = limit.iter().position(|v| *v > headroom) {
                return Err(field(
                    name,
                    format!(
                        "entry {i} = {} V is beyond what the DAC puts out around its offset: io.dac_full_scale_v {} V less |io.dac_offset_v| {} V leaves +/-{} V for u",
                        num_text(limit[i]),
                        num_text(io.dac_full_scale_v),
                        num_text(io.dac_offset_v.abs()),
                        num_text(headroom)
                    ),
                ));
            }
        }
        let readable_mm = io.adc_full_scale_v / io.sensor_v_per_mm;
        for (k, o) in self.workpiece.offsets.iter().enumerate() {
            if let Some(i) = o.mm.iter().position(|v| v.abs() > readable_mm) {
                return Err(field(
                    &format!("workpiece.offsets[{k}].mm"),
                    format!(
                        "entry {i} = {} mm is beyond what the ADC reads: io.adc_full_scale_v {} V / io.sensor_v_per_mm {} V/mm = +/-{} mm",
                        num_text(o.mm[i]),
                        num_text(io.adc_full_scale_v),
                        num_text(io.sensor_v_per_mm),
                        num_text(readable_mm)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `workpiece.frequency_schedule`: times in [0, MAX_SCENARIO_S] s, the first 0, each at least
    /// one sample after the one before; frequencies as `disturbance.frequencies_hz` must be (at
    /// least MIN_FREQUENCY_HZ, below Nyquist); only for a disturbance of exactly one frequency.
    fn check_frequency_schedule(&self) -> Result<()> {
        const NAME: &str = "workpiece.frequency_schedule";
        let schedule = &self.workpiece.frequency_schedule;
        if schedule.is_empty() {
            return Ok(());
        }
        let count = self.disturbance.frequencies_hz.len();
        if count != 1 {
            return Err(field(
                NAME,
                format!("a schedule steps one frequency, but disturbance.frequencies_hz has {count}: give exactly one"),
            ));
        }
        if schedule.len() > MAX_SCHEDULE_ENTRIES {
            return Err(field(
                NAME,
                format!("{} entries: at most {MAX_SCHEDULE_ENTRIES}", schedule.len()),
            ));
        }
        let ts_s = self.law.sample_period * self.plant.time_unit_s;
        let nyquist = 0.5 / ts_s;
        let mut previous: Option<f64> = None;
        for (i, &[t, hz]) in schedule.iter().enumerate() {
            if !(t.is_finite() && (0.0..=MAX_SCENARIO_S).contains(&t)) {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: the time must be in [0, {MAX_SCENARIO_S}] s (the longest simulation), got {}",
                        num_text(t)
                    ),
                ));
            }
            match previous {
                None if t != 0.0 => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry 0: the first time must be 0 s (the frequency from the start), got {}",
                            num_text(t)
                        ),
                    ));
                }
                Some(p) if t <= p => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry {i}: the times must increase strictly, but {} s follows {} s",
                            num_text(t),
                            num_text(p)
                        ),
                    ));
                }
                Some(p) if (t / ts_s).round() <= (p / ts_s).round() => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry {i}: {} s falls on the same sample as {} s (sample period {}): entries must be at least one sample apart",
                            num_text(t),
                            num_text(p),
                            seconds_text(ts_s)
                        ),
                    ));
                }
                _ => {}
            }
            if !(hz.is_finite() && hz >= MIN_FREQUENCY_HZ) {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: the frequency must be at least {MIN_FREQUENCY_HZ} Hz, got {}",
                        num_text(hz)
                    ),
                ));
            }
            if hz >= nyquist {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: {} Hz is not below the Nyquist frequency {} of the sample period",
                        num_text(hz),
                        hertz_text(nyquist)
                    ),
                ));
            }
            previous = Some(t);
        }
        Ok(())
    }

    /// The sample period: within the supported range in seconds, below Nyquist, not absurdly
    /// fast against the plant and the disturbance (the unit trap), not so slow that a mode overflows.
    fn check_sample_period(&self, plant: &Plant) -> Result<()> {
        let sp = self.law.sample_period;
        positive("law.sample_period", sp)?;
        let tu = self.plant.time_unit_s;
        let ts_s = sp * tu;
        let f_max = self
            .disturbance
            .frequencies_hz
            .iter()
            .copied()
            .fold(0.0, f64::max);
        // Radians per time unit of the fastest plant mode or disturbance.
        let fastest = eigenvalues(&plant.A)
            .iter()
            .map(|e| e.norm())
            .fold(2.0 * std::f64::consts::PI * f_max * tu, f64::max);
        let acceptable = |sp: f64| {
            let ts_s = sp * tu;
            sample_period_in_range(ts_s)
                && f_max < 0.5 / ts_s
                && !(fastest > 0.0 && 1.0 / (fastest * sp) > MAX_SAMPLES_PER_RADIAN)
                && check_growth("plant.A", &plant.A, sp).is_ok()
        };
        // Seconds written where time units are meant: the number itself, read as seconds.
        let mut suggestion = String::new();
        let hint = if tu != 1.0 {
            let guess = sp / tu;
            let unit = format!(
                "; law.sample_period is in units of plant.time_unit_s ({}): {} time units = {}",
                seconds_text(tu),
                num_text(sp),
                seconds_text(ts_s)
            );
            if acceptable(guess) {
                suggestion = format!(
                    "; did you mean {} (= {}) time units?",
                    num_text(guess),
                    seconds_text(sp)
                );
                format!(
                    "{unit}; did you mean {} (= {})?",
                    num_text(guess),
                    seconds_text(sp)
                )
            } else {
                unit
            }
        } else {
            String::new()
        };
        let (lo, hi) = SAMPLE_PERIOD_S_RANGE;
        if !sample_period_in_range(ts_s) {
            return Err(field(
                "law.sample_period",
                format!(
                    "the sample period {} ({} sampling) is outside the supported [{}, {}]{hint}",
                    seconds_text(ts_s),
                    hertz_text(1.0 / ts_s),
                    seconds_text(lo),
                    seconds_text(hi)
                ),
            ));
        }
        let nyquist = 0.5 / ts_s;
        for (i, f) in self.disturbance.frequencies_hz.iter().enumerate() {
            if *f >= nyquist {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!("entry {i} ({f} Hz) is not below the Nyquist frequency {nyquist} Hz of the sample period"),
                ));
            }
        }
        if fastest > 0.0 {
            let per_radian = 1.0 / (fastest * sp);
            if per_radian > MAX_SAMPLES_PER_RADIAN {
                return Err(field(
                    "law.sample_period",
                    format!(
                        "the sample period {} ({} sampling) takes {per_radian:.0} samples per radian of the fastest plant mode or disturbance ({} rad per time unit), more than {MAX_SAMPLES_PER_RADIAN}: every discrete pole sits next to 1 and no range can be proven{hint}",
                        seconds_text(ts_s),
                        hertz_text(1.0 / ts_s),
                        num_text(fastest),
                    ),
                ));
            }
        }
        check_growth("plant.A", &plant.A, sp).map_err(|e| match e {
            DesignError::Field { field, reason } => DesignError::Field {
                field,
                reason: format!("{reason}{suggestion}"),
            },
            other => other,
        })
    }
}

/// The sample period in seconds within SAMPLE_PERIOD_S_RANGE (tolerant of the rounding in
/// sample_period * time_unit_s, so that 0.01 * 1e-3 counts as 10 us).
fn sample_period_in_range(ts_s: f64) -> bool {
    let (lo, hi) = SAMPLE_PERIOD_S_RANGE;
    ts_s >= lo * (1.0 - 1e-9) && ts_s <= hi * (1.0 + 1e-9)
}

/// Every entry at most `max` in magnitude (the entries are known to be finite).
fn at_most(name: &str, v: &[f64], max: f64, unit: &str) -> Result<()> {
    match v.iter().position(|x| x.abs() > max) {
        Some(i) => Err(field(
            name,
            format!(
                "entry {i} = {:e}{} is beyond the supported magnitude {max:e}{}",
                v[i],
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
            ),
        )),
        None => Ok(()),
    }
}

/// A time of the workpiece scenario: finite, in [0, MAX_SCENARIO_S] s.
fn scenario_time(name: &str, t: f64) -> Result<()> {
    if t.is_finite() && (0.0..=MAX_SCENARIO_S).contains(&t) {
        Ok(())
    } else {
        Err(field(
            name,
            format!(
                "must be a time in [0, {MAX_SCENARIO_S}] s (the longest simulation), got {}",
                num_text(t)
            ),
        ))
    }
}

/// No mode of `a` may grow by more than e^MAX_GROWTH_PER_SAMPLE over one sample.
fn check_growth(name: &str, a: &Mat, sample_period: f64) -> Result<()> {
    let growth = eigenvalues(a)
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max)
        * sample_period;
    if growth > MAX_GROWTH_PER_SAMPLE {
        return Err(field(
            name,
            format!("a mode grows by e^{growth:.1} over one sample (law.sample_period = {sample_period} time units); at most e^{MAX_GROWTH_PER_SAMPLE} can be discretised: sample faster"),
        ));
    }
    Ok(())
}

fn annotate_r(e: DesignError, r: usize) -> DesignError {
    match e {
        DesignError::Field { field, reason } => DesignError::Field {
            field,
            reason: format!("{reason} (the disturbance section gives r = {r} exosystem states)"),
        },
        other => other,
    }
}
