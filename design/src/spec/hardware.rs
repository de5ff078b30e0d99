//! `[hardware]`: the budget and the choices of the generated hardware.

use super::*;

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
    /// Where the coefficients live: "constants" (in the logic), "write_port" (a bank the host
    /// loads at run time, committed at a sample boundary) or "table" (the bank, and every
    /// `[family]` member's image in block RAM, picked by the host or the self-tuning selector).
    /// Default: "write_port" with a `[family]`, else "constants".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coefficient_bank: Option<CoefficientBank>,
    /// The coordinates the observer state is kept in: "auto" (the plan evaluates every candidate
    /// and picks the cheapest that meets the budget), "design" (the design's own state
    /// coordinates), "modal" (real block-diagonal) or "scaled_modal" (modal, each mode scaled to
    /// a unit peak bound).
    #[serde(default)]
    pub realization: Realization,
    /// Block RAMs of the target (36 kbit each: the PXI-7852R's Virtex-5 LX50 has 48), the budget
    /// a `coefficient_bank = "table"` must fit. Default 48.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub block_rams: Option<u32>,
    /// The frequency estimator and member selector of a `coefficient_bank = "table"` design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_tuning: Option<super::self_tuning::SelfTuningSpec>,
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
    /// Every family member's image in block RAM beside the host write port: the host (or the
    /// self-tuning selector) picks a member, loaded and committed at a sample boundary.
    Table,
}

impl CoefficientBank {
    /// Whether the coefficients are registers loaded at run time (a bank), not constants.
    pub fn is_run_time(self) -> bool {
        self != CoefficientBank::Constants
    }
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
            block_rams: None,
            self_tuning: None,
        }
    }
}
