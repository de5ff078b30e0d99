//! The crate's one error type: an experiment's step that failed, with the flow's context.

/// Why an experiment could not run (the spec, the design, a controller's fault).
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A step of the flow (with its context: what was being done, why it failed).
    #[error(transparent)]
    Flow(#[from] avc_flow::FlowError),
    #[error(transparent)]
    Design(#[from] avc_design::DesignError),
    #[error(transparent)]
    Plan(#[from] avc_plan::PlanError),
    #[error(transparent)]
    Testbench(#[from] testbench::TbError),
    #[error(transparent)]
    Model(#[from] fixed_model::ModelError),
}

impl ExperimentError {
    /// Whether the RTL departed from a reference (the command line's exit code 3).
    pub fn is_mismatch(&self) -> bool {
        matches!(self, ExperimentError::Flow(e) if e.is_mismatch())
    }
}

/// The crate's result.
pub type Result<T, E = ExperimentError> = std::result::Result<T, E>;
