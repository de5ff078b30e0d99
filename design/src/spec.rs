//! The controller spec (TOML): plant, disturbance, design weights, law, I/O scaling and hardware budget.

use crate::error::{DesignError, Result};
use crate::linalg::Mat;
use serde::{Deserialize, Serialize};

/// The paper's 10 Hz design: what `avc-hdl` runs when no spec is given.
pub const DEFAULT_SPEC: &str = include_str!("../../examples/paper-10hz.toml");

pub type Rows = Vec<Vec<f64>>;

/// Size limits: the solvers are dense (Kronecker forms), sized for controllers.
pub const MAX_STATES: usize = 16;
pub const MAX_CHANNELS: usize = 4;
pub const MAX_EXO_STATES: usize = 13;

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
    #[serde(default)]
    pub given: GivenSpec,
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
            given: GivenSpec::default(),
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Multipliers {
    Count(u32),
    All(AllKeyword),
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
        positive("plant.time_unit_s", self.plant.time_unit_s)?;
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
            if !(f.is_finite() && *f > 0.0) {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!("entry {i} must be a frequency > 0 Hz, got {f}"),
                ));
            }
        }
        let d = &self.design;
        positive("design.epsilon", d.epsilon)?;
        positive("design.sigma", d.sigma)?;
        if let Some(w) = &d.observer_process_noise {
            vector_of_len("design.observer_process_noise", w, n + r, true)?;
        }
        if let Some(v) = &d.observer_measurement_noise {
            vector_of_len("design.observer_measurement_noise", v, m, true)?;
        }
        let g = &d.given;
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
        vector_of_len("law.h_limit", &l.h_limit, m, true)?;
        vector_of_len("law.f_limit", &l.f_limit, m, true)?;
        if !(l.alpha > 0.0 && l.alpha < 1.0) {
            return Err(field(
                "law.alpha",
                format!("must lie in (0, 1), got {}", l.alpha),
            ));
        }
        positive("law.gamma", l.gamma)?;
        positive("law.sample_period", l.sample_period)?;
        let nyquist = 0.5 / (l.sample_period * self.plant.time_unit_s);
        for (i, f) in self.disturbance.frequencies_hz.iter().enumerate() {
            if *f >= nyquist {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!("entry {i} ({f} Hz) is not below the Nyquist frequency {nyquist} Hz of the sample period"),
                ));
            }
        }
        if !(l.t0.is_finite() && l.t0 >= 0.0) {
            return Err(field(
                "law.t0",
                format!("must be a time >= 0, got {}", l.t0),
            ));
        }
        let io = &self.io;
        for (name, bits) in [("io.adc_bits", io.adc_bits), ("io.dac_bits", io.dac_bits)] {
            if !(2..=24).contains(&bits) {
                return Err(field(name, format!("must be between 2 and 24, got {bits}")));
            }
        }
        positive("io.adc_full_scale_v", io.adc_full_scale_v)?;
        positive("io.dac_full_scale_v", io.dac_full_scale_v)?;
        positive("io.sensor_v_per_mm", io.sensor_v_per_mm)?;
        if !(io.dac_offset_v.is_finite() && io.dac_offset_v.abs() < io.dac_full_scale_v) {
            return Err(field(
                "io.dac_offset_v",
                "must be finite and inside the DAC range",
            ));
        }
        let hw = &self.hardware;
        positive("hardware.clock_hz", hw.clock_hz)?;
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
        positive("hardware.output_error_lsb", hw.output_error_lsb)?;
        positive(
            "hardware.coefficient_eig_tolerance",
            hw.coefficient_eig_tolerance,
        )?;
        let wp = &self.workpiece;
        if !(wp.amplitude.is_finite() && wp.amplitude >= 0.0) {
            return Err(field(
                "workpiece.amplitude",
                format!("must be >= 0, got {}", wp.amplitude),
            ));
        }
        for (i, c) in wp.clicks.iter().enumerate() {
            vector_of_len(&format!("workpiece.clicks[{i}].state"), &c.state, n, false)?;
        }
        for (i, o) in wp.offsets.iter().enumerate() {
            vector_of_len(&format!("workpiece.offsets[{i}].mm"), &o.mm, m, false)?;
        }
        if let Some(mm) = &wp.mismatch {
            matrix("workpiece.mismatch.A", &mm.A, Some(n), Some(n))?;
            matrix("workpiece.mismatch.B", &mm.B, Some(n), Some(m))?;
        }
        Ok(())
    }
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
