//! The crate's single error type, with enough context to act on each failure.

use std::path::PathBuf;

/// Everything that can go wrong while building or driving a Verilated design.
#[derive(Debug, thiserror::Error)]
pub enum TbError {
    /// `verilator` could not be run at all.
    #[error(
        "Verilator is not installed or not runnable (`{program} --version` failed: {source}); \
         install it (e.g. `apt-get install verilator`) and make sure it is on PATH"
    )]
    VerilatorMissing {
        program: String,
        #[source]
        source: std::io::Error,
    },

    /// The port description cannot be turned into a shim.
    #[error("invalid interface for top module `{top}`: {reason}")]
    Interface { top: String, reason: String },

    /// A filesystem or process operation failed.
    #[error("{context}: {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },

    /// Verilator (or the C++ compiler/linker it drives) reported a failure.
    #[error("{0}")]
    BuildFailed(Box<BuildFailure>),

    /// The shared library could not be loaded or lacks a shim symbol.
    #[error("loading Verilated library {path}: {source}")]
    Load {
        path: PathBuf,
        #[source]
        source: libloading::Error,
    },

    /// The library does not match the interface it was built from.
    #[error("library {path} does not match its interface: {reason}")]
    Mismatch { path: PathBuf, reason: String },

    /// No port of that name.
    #[error("top module `{top}` has no port `{name}`")]
    UnknownPort { top: String, name: String },

    /// Tried to drive an output port.
    #[error("port `{name}` of `{top}` is an output and cannot be set")]
    NotAnInput { top: String, name: String },

    /// `run_sample` needs an input `sample` and an output `busy`.
    #[error(
        "top module `{top}` cannot use run_sample: it needs an input `sample` and an output `busy`"
    )]
    NoRunSample { top: String },

    /// Wrong number of ADC values or output slots for `run_sample`.
    #[error("run_sample on `{top}`: expected {expected} {what}, got {got}")]
    SampleShape {
        top: String,
        what: &'static str,
        expected: usize,
        got: usize,
    },

    /// `busy` stayed high for the whole clock budget.
    #[error("run_sample on `{top}`: `busy` still high after {clocks} clocks (limit)")]
    Timeout { top: String, clocks: u64 },

    /// A tool the harness runs is not installed.
    #[error("`{tool}` is not installed or not runnable ({source}); {hint}")]
    ToolMissing {
        tool: String,
        hint: String,
        #[source]
        source: std::io::Error,
    },

    /// The generator refused or failed.
    #[error("generating the design: {0}")]
    Generate(#[from] hdl_gen::HdlError),

    /// The fixed-point model refused a sample (an overflow: a range proof was wrong).
    #[error("fixed-point model: {0}")]
    Model(String),

    /// The design under test did not behave as the harness needs (e.g. finished too soon).
    #[error("design under test: {0}")]
    Behaviour(String),

    /// Internal signals were asked for on a library built without them.
    #[error(
        "library for `{top}` was built without internal signals; build with \
         BuildOptions {{ internal_signals: .., .. }} (e.g. RtlDesign::from_generated_with_state)"
    )]
    NoInternals { top: String },

    /// No internal signal of that name in the build.
    #[error("the build of `{top}` reads no internal signal `{name}`")]
    UnknownInternal { top: String, name: String },

    /// The generated design's state registers do not match the model's state words.
    #[error("state words of `{top}`: {reason}")]
    StateMap { top: String, reason: String },

    /// A Verilog file the design cannot be checked against (no such module, other ports, or
    /// it does not parse): one sentence.
    #[error("{0}")]
    NotTheDesign(String),

    /// Tracing was asked for on a library built without `--trace`.
    #[error("library for `{top}` was built without tracing; build with BuildOptions {{ trace: true, .. }}")]
    NoTrace { top: String },
}

/// Details of a failed Verilator build, including its full output.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "Verilator build of `{top}` failed ({status}) in {dir}\n--- command ---\n{command}\n\
     --- stdout ---\n{stdout}\n--- stderr ---\n{stderr}"
)]
pub struct BuildFailure {
    pub top: String,
    pub status: String,
    /// The build directory, kept for inspection until the next build of the same key.
    pub dir: PathBuf,
    pub command: String,
    pub stdout: String,
    pub stderr: String,
}

/// Result alias for this crate.
pub type Result<T, E = TbError> = std::result::Result<T, E>;

pub(crate) fn io_err(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> TbError {
    let context = context.into();
    move |source| TbError::Io { context, source }
}
