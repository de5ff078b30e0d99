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
    #[error("cannot plan fixed point: the {what} of {signal} came out as {value}, not a finite number; it is refused rather than reported as proven")]
    NonFiniteSignal {
        signal: String,
        what: &'static str,
        value: f64,
    },
    #[error("cannot plan fixed point: coefficient {name} is {value}, not a finite number")]
    NonFiniteCoefficient { name: String, value: f64 },
    #[error("{what} {detail}")]
    DoesNotFit { what: String, detail: String },
    #[error("family member {member}: {source}")]
    Member {
        member: String,
        #[source]
        source: Box<PlanError>,
    },
}
