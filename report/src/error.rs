//! The crate's one error type: a measurement, an experiment or a write of the report that failed.

/// Why the report could not be measured or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A step of the flow (with its context: what was being done, why it failed); the design,
    /// the model, the testbench and the writer fail through it.
    #[error(transparent)]
    Flow(#[from] avc_flow::FlowError),
    /// An experiment that could not run.
    #[error(transparent)]
    Experiment(#[from] avc_experiments::ExperimentError),
    /// Yosys or nextpnr failed, or is not installed.
    #[error(transparent)]
    Tool(#[from] avc_synth::SynthError),
    /// The tool cache could not be read or written.
    #[error(transparent)]
    Cache(#[from] std::io::Error),
    /// A figure could not be serialised (report.json, the tool cache).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl ReportError {
    /// Whether the RTL departed from a reference (the command line's exit code 3).
    pub fn is_mismatch(&self) -> bool {
        match self {
            ReportError::Flow(e) => e.is_mismatch(),
            ReportError::Experiment(e) => e.is_mismatch(),
            _ => false,
        }
    }
}

/// The crate's result.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;
