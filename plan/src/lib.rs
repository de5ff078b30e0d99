//! Fixed-point plan of the per-sample controller: every word's format, proven ranges, and the output error bound.
//!
//! # Arithmetic semantics (followed by the fixed-point model and by the RTL)
//!
//! * A word is a two's complement integer `raw` in a [`Format`]; its value is `raw * 2^-frac`.
//! * Products are exact (`raw_a * raw_b`, fraction bits add).
//! * Sums are exact: every term is shifted left to the largest fraction count among the terms and
//!   added in an accumulator wide enough for the proven bound. Nothing wraps.
//! * A result is narrowed to its planned format once, by [`format::round_half_up`]: add half a
//!   target LSB, arithmetic shift right. The range proof guarantees the narrowed word fits; the
//!   model checks every narrowing anyway and reports an overflow as a failure.
//! * Saturation happens only where the law clamps: h, f (with limit `f_limit * phi2`) and the DAC
//!   range. Clamps and comparisons are exact on words with equal fraction counts.
//!
//! # One sample (strobe k), in this order
//!
//! 1. Present `dac = enable ? dac_pending : dac_offset_code` and the pending status.
//!    `u_applied = dac - dac_offset_code` (an integer code).
//! 2. Observer: `xhat_i <- narrow_{xhat_i}( sum_j ao[i][j] xhat_j + sum_c bo_u[i][c] u_applied_c + sum_c bo_y[i][c] y_c )`,
//!    `y_c` the ADC code. With the state guard (`state_guard`, hardware with a run-time bank,
//!    see [`guard`]) the rounded word is then clamped to xhat_i's format range instead, and a
//!    sample in which any clamp acted sets the sticky `state_clamped` and counts in
//!    `state_clamps` (saturating, [`guard::STATE_CLAMPS_BITS`] bits) as the new state commits.
//!    `xhat` is the state in the plan's [`Coordinates`]: the design's own,
//!    or a realization `xhat = T^-1 x` (real modal: `ao` block diagonal, its zero entries exact).
//! 3. phi: if `!enable`: `phi1 = phi2 = ONE`, `counter = 0`. Else, if `counter >= t0_samples` and
//!    `in_si_pending`: `phi1 <- narrow_phi(phi1 * rho)`, and if `phi2 > alpha_raw`:
//!    `phi2 <- narrow_phi(phi2 * rho)`; then `counter = min(counter + 1, t0_samples)`.
//! 4. Law on the new xhat and phi, through the physical estimates: in the design's coordinates
//!    `xphys = xhat`; otherwise `xphys_i = narrow( sum_j map[i][j] xhat_j )` (map = T).
//!    zhat = xphys[0..n], xihat = xphys[n..n+r]:
//!    * `lx_c = narrow( sum_i lambda[c][i] xihat_i )`
//!    * `psi_xi_i = narrow( sum_j psi[i][j] xihat_j )`, `phi_psi_xi_i = narrow( phi1 * psi_xi_i )`
//!    * `w_i = narrow( zhat_i - phi_psi_xi_i )`
//!    * `fw_c = narrow( sum_i f[c][i] w_i )`, `f_lim_c = narrow_{fw_c}( f_limit[c] * phi2 )`,
//!      `fsat_c = clamp(fw_c, -f_lim_c, f_lim_c)`, f_saturated when the clamp is active
//!    * `one_minus_phi1 = ONE - phi1` (exact)
//!    * inner (13): `hsat_c = clamp(lx_c, -h_limit_raw_c, h_limit_raw_c)`,
//!      `h_term_c = narrow( one_minus_phi1 * hsat_c )`, `u_c = narrow( h_term_c + fsat_c )`
//!    * outer (14): `h_term_c = narrow( one_minus_phi1 * lx_c )`, `s_c = narrow_{u_c}( h_term_c + fsat_c )`,
//!      `u_c = clamp(s_c, -h_limit_raw_c, h_limit_raw_c)` (limit in u's format)
//!    * `dac_pending_c = clamp( narrow_{frac 0}(u_c) + dac_offset_code, dac_min, dac_max )`
//!    * `xw_i = narrow( sum_j x_i[i][j] w_j )`, `quad = narrow( sum_i w_i xw_i )`,
//!      `phi2_sq = narrow_{quad}( phi2 * phi2 )`, `in_si_pending = quad <= phi2_sq`
//!    * the status shown at the next strobe: phi1, phi2 (the new ones), in_si_pending, flags.
//!
//! Reset: xhat = 0, phi1 = phi2 = ONE, counter = 0, dac_pending = dac_offset_code,
//! in_si_pending = true (w = 0 is in SI), flags false.

pub mod analysis;
mod choice;
mod coef_set;
pub mod error;
pub mod family;
pub mod format;
mod fracs;
pub mod guard;
mod loop_advice;
pub mod one_word;
pub mod peak_gain;
mod plan_lists;
pub mod realization;
pub mod report;
pub mod table;

pub use choice::{
    operand_pieces, product_slices, Candidate, Outcome, RealizationChoice, RealizationCost,
};
pub use error::PlanError;
pub use family::{plan_family, plan_in_formats, FamilyPlan, MemberInput, MemberPlan};
pub use format::Format;
pub use realization::Coordinates;

use avc_design::spec::LawForm;
use serde::{Deserialize, Serialize};

/// A quantised constant: the ideal value, its format and raw word.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Coef {
    pub value: f64,
    pub format: Format,
    pub raw: i64,
}

impl Coef {
    pub fn quantised(&self) -> f64 {
        self.format.to_f64(self.raw as i128)
    }
}

/// A signal's planned format and what the analysis proved about it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SignalPlan {
    pub format: Format,
    /// Proven bound on |value| (the stored, rounded word); infinite, and absent from JSON, when
    /// nothing is proven (a uniform format that can overflow).
    #[serde(default = "unproven", skip_serializing_if = "is_unproven")]
    pub bound: f64,
    /// Proven bound on |fixed - exact| of this signal; infinite (absent from JSON) when unproven.
    #[serde(default = "unproven", skip_serializing_if = "is_unproven")]
    pub error: f64,
}

/// What an absent bound in the JSON means: nothing proven.
fn unproven() -> f64 {
    f64::INFINITY
}

/// JSON has no infinity: an unproven bound is left out rather than written as null.
fn is_unproven(v: &f64) -> bool {
    !v.is_finite()
}

/// How the word lengths were chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlanKind {
    /// Ranges and error budget analysed.
    Analysed,
    /// NI's default: every signal <+/-32,16>, every coefficient <+/-32,8>.
    Uniform,
    /// One word length for everything, the smallest that passes the proof ([`one_word::one_word`]).
    OneWord,
}

/// The whole plan. Matrices are row-major `Vec<Vec<_>>`; signals are per index.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    pub name: String,
    pub kind: PlanKind,
    pub n: usize,
    pub m: usize,
    pub r: usize,
    pub form: LawForm,
    // Coefficients, I/O scaling folded in: y in ADC codes, u in DAC codes.
    pub ao: Vec<Vec<Coef>>,
    pub bo_u: Vec<Vec<Coef>>,
    pub bo_y: Vec<Vec<Coef>>,
    /// The coordinates `xhat` (the observer state words) is kept in; ao, bo_u and bo_y are in them.
    #[serde(default = "design_coordinates")]
    pub coordinates: Coordinates,
    /// T of the physical estimates `xphys = narrow(T xhat)` the law reads (zhat = xphys[0..n],
    /// xihat = xphys[n..n+r]); empty in the design's coordinates, where the law reads xhat.
    #[serde(default)]
    pub map: Vec<Vec<Coef>>,
    /// Why these coordinates: every candidate's cost (None for a plan not chosen among candidates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realization: Option<RealizationChoice>,
    pub lambda: Vec<Vec<Coef>>,
    pub psi: Vec<Vec<Coef>>,
    pub f: Vec<Vec<Coef>>,
    pub x_i: Vec<Vec<Coef>>,
    pub rho: Coef,
    /// f_limit in DAC codes, multiplied by phi2 each sample.
    pub f_limit: Vec<Coef>,
    /// h_limit as a raw word in lx's format (inner) or u's format (outer).
    pub h_limit_raw: Vec<i64>,
    /// alpha as a raw word in phi's format.
    pub alpha_raw: i64,
    pub t0_samples: u64,
    pub dac_offset_code: i64,
    pub dac_min: i64,
    pub dac_max: i64,
    pub adc_min: i64,
    pub adc_max: i64,
    // Signals.
    pub y: Format,
    pub u_applied: Format,
    pub xhat: Vec<SignalPlan>,
    /// The physical estimates T xhat (empty in the design's coordinates).
    #[serde(default)]
    pub xphys: Vec<SignalPlan>,
    pub phi: SignalPlan,
    pub lx: Vec<SignalPlan>,
    pub psi_xi: Vec<SignalPlan>,
    pub phi_psi_xi: Vec<SignalPlan>,
    pub w: Vec<SignalPlan>,
    pub fw: Vec<SignalPlan>,
    pub one_minus_phi1: SignalPlan,
    pub h_term: Vec<SignalPlan>,
    pub u: Vec<SignalPlan>,
    pub xw: Vec<SignalPlan>,
    pub quad: SignalPlan,
    /// Proven |u_fixed - u_exact| in DAC LSB (before the DAC's own rounding), given the same phi
    /// decisions; infinite (absent from JSON) when no range is proven.
    #[serde(default = "unproven", skip_serializing_if = "is_unproven")]
    pub output_error_bound: f64,
    pub output_error_budget: f64,
    pub coefficient_report: CoefficientReport,
    pub notes: Vec<String>,
    /// The observer state writes saturate to their formats (hardware that can switch
    /// coefficient sets: [`guard`]); false, and absent from JSON, for constant coefficients.
    #[serde(default, skip_serializing_if = "is_false")]
    pub state_guard: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn design_coordinates() -> Coordinates {
    Coordinates::Design
}

impl Plan {
    /// The raw word of phi = 1.
    pub fn phi_one(&self) -> i64 {
        1i64 << self.phi.format.frac()
    }
}

/// The effect of quantising the coefficients, reported separately from the rounding error.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CoefficientReport {
    pub observer_radius_ideal: f64,
    pub observer_radius_quantised: f64,
    /// Largest distance of a quantised observer eigenvalue from its ideal one.
    pub observer_eig_shift: f64,
    /// Spectral radius of plant + quantised observer + linear law, for phi1 = 1 and phi1 = 0.
    pub closed_loop_radius_quantised: [f64; 2],
    pub closed_loop_radius_ideal: [f64; 2],
    pub coefficient_bits: u32,
    pub coefficient_words: usize,
}

/// Plans the fixed-point implementation of `design` for the I/O and hardware of `spec`; an
/// analysed plan evaluates every realization `hardware.realization` allows and keeps the
/// cheapest (see [`RealizationChoice`]).
pub fn plan(
    spec: &avc_design::Spec,
    design: &avc_design::Design,
    kind: PlanKind,
) -> Result<Plan, PlanError> {
    let mut p = match kind {
        PlanKind::OneWord => one_word::one_word(spec, design),
        PlanKind::Uniform => analysis::plan_in(spec, design, kind, Coordinates::Design),
        PlanKind::Analysed => choice::choose(spec, design),
    }?;
    // Hardware with a run-time bank can switch sets: its state writes saturate (proven idle here).
    if kind == PlanKind::Analysed && spec.coefficient_bank().is_run_time() {
        guard::guard_states(&mut p)?;
    }
    Ok(p)
}
