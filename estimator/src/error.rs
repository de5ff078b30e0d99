//! The one error type of the estimator crate.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum EstimatorError {
    #[error("estimator: `{field}`: {reason}")]
    Field { field: &'static str, reason: String },
    #[error(transparent)]
    Design(#[from] avc_design::DesignError),
    #[error(transparent)]
    Plan(#[from] avc_plan::PlanError),
    #[error("fixed-point model: {0}")]
    Model(#[from] fixed_model::ModelError),
}

pub type Result<T> = std::result::Result<T, EstimatorError>;

pub(crate) fn field(field: &'static str, reason: impl Into<String>) -> EstimatorError {
    EstimatorError::Field {
        field,
        reason: reason.into(),
    }
}
