//! The crate's one error type, and the context and macros the crates above it share to build theirs.

use std::fmt::Display;

/// Why a step of the flow failed. Printed with its sources joined by ": " (the command line's
/// `{:#}`), a [`FlowError::Context`] reads "what was being done: why".
#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    /// A refusal or a failure said in words (the field, the reason).
    #[error("{0}")]
    Message(String),
    /// What was being done when `source` failed.
    #[error("{message}")]
    Context {
        message: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The RTL departed from a reference (the command line's exit code 3).
    #[error("verification failed: {0}")]
    Mismatch(String),
    #[error(transparent)]
    Design(#[from] avc_design::DesignError),
    #[error(transparent)]
    Plan(#[from] avc_plan::PlanError),
    #[error(transparent)]
    Hdl(#[from] hdl_gen::HdlError),
    #[error(transparent)]
    Testbench(#[from] testbench::TbError),
    #[error(transparent)]
    Model(#[from] fixed_model::ModelError),
    #[error(transparent)]
    Synth(#[from] avc_synth::SynthError),
    #[error(transparent)]
    SafeIo(#[from] avc_safe_io::SafeIoError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl FlowError {
    /// Whether this error, or one it was caused by, is a [`FlowError::Mismatch`].
    pub fn is_mismatch(&self) -> bool {
        match self {
            FlowError::Mismatch(_) => true,
            FlowError::Context { source, .. } => source
                .downcast_ref::<FlowError>()
                .is_some_and(FlowError::is_mismatch),
            _ => false,
        }
    }
}

/// The crate's result.
pub type Result<T, E = FlowError> = std::result::Result<T, E>;

/// Says what was being done when a step failed (or what is missing, for an `Option`).
pub trait Context<T> {
    fn context<C: Display>(self, what: C) -> Result<T>;
    fn with_context<C: Display, F: FnOnce() -> C>(self, what: F) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context<C: Display>(self, what: C) -> Result<T> {
        self.map_err(|e| FlowError::Context {
            message: what.to_string(),
            source: Box::new(e),
        })
    }

    fn with_context<C: Display, F: FnOnce() -> C>(self, what: F) -> Result<T> {
        self.map_err(|e| FlowError::Context {
            message: what().to_string(),
            source: Box::new(e),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context<C: Display>(self, what: C) -> Result<T> {
        self.ok_or_else(|| FlowError::Message(what.to_string()))
    }

    fn with_context<C: Display, F: FnOnce() -> C>(self, what: F) -> Result<T> {
        self.ok_or_else(|| FlowError::Message(what().to_string()))
    }
}

/// A [`FlowError::Message`] built like `format!`.
#[macro_export]
macro_rules! err {
    ($($arg:tt)*) => {
        $crate::FlowError::Message(format!($($arg)*))
    };
}

/// Returns early with a [`FlowError::Message`] built like `format!` (converted into the
/// caller's error type).
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::FlowError::Message(format!($($arg)*)).into())
    };
}
