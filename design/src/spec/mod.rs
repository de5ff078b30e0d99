//! The controller spec (TOML): plant, disturbance, design weights, law, I/O scaling and hardware budget.

use crate::error::{DesignError, Result};
use crate::linalg::{eigenvalues, Mat};
use serde::{Deserialize, Serialize};

pub mod family_spec;
mod hardware;
pub mod lqr_weights;
pub mod self_tuning;
mod text;
mod validate;
use validate::annotate_r;

pub use hardware::{
    AllKeyword, CoefficientBank, HardwareSpec, MultiplierSplit, Multipliers, Realization,
};
pub use text::{hertz_text, num_text, seconds_text};

/// The paper's 10 Hz design: what `avc-hdl` runs when no spec is given.
pub const DEFAULT_SPEC: &str = include_str!("../../../examples/paper-10hz.toml");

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
    pub family: Option<family_spec::FamilySpec>,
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
    pub lqr: Option<lqr_weights::LqrWeights>,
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
}
