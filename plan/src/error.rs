//! The one error type of the plan crate.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum PlanError {
    #[error(transparent)]
    Design(#[from] avc_design::DesignError),
    #[error("cannot plan fixed point: {0}")]
    Unplannable(String),
    #[error("quantising the coefficients to {bits} bits loses stability: {detail}")]
    QuantisedUnstable { bits: u32, detail: String },
}
