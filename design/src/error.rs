//! The one error type of the design crate: what went wrong, naming the spec field or the equation.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum DesignError {
    #[error("spec could not be read: {0}")]
    Parse(String),
    #[error("spec field `{field}`: {reason}")]
    Field { field: String, reason: String },
    #[error("{what} is singular: {detail}")]
    Singular { what: String, detail: String },
    #[error("{what} has no stabilising solution: {detail}")]
    NoStabilisingSolution { what: String, detail: String },
    #[error("{what}: relative residual {residual:.3e} is above the acceptance limit 1e-9")]
    Residual { what: String, residual: f64 },
    #[error("(A, B) is not stabilisable: the mode at {eigenvalue} cannot be moved by the input (PBH rank margin {margin:.2e})")]
    NotStabilisable { eigenvalue: String, margin: f64 },
    #[error("(Abar, Cbar) is not observable: the mode at {eigenvalue} is invisible in y (PBH rank margin {margin:.2e})")]
    NotObservable { eigenvalue: String, margin: f64 },
    #[error("the sampled pair (Ad, Cbar) is not detectable, so design.observer = \"discrete\" has no stabilising gain: the sampled mode z = {mode} ({hertz} at {sample} sampling, on or outside the unit circle) is invisible in y (PBH rank margin {margin:.2e}); the continuous modes that sample to it: {aliases} (frequencies a multiple of the sample rate apart alias to one mode)")]
    NotDetectable {
        mode: String,
        hertz: String,
        sample: String,
        aliases: String,
        margin: f64,
    },
    #[error("the regulator equations (3) have no solution: the plant has a transmission zero at the disturbance eigenvalue {eigenvalue} ([[A - sI, B], [C, 0]] is singular, rank margin {margin:.2e})")]
    TransmissionZero { eigenvalue: String, margin: f64 },
    #[error(
        "the discretised observer is unstable: spectral radius of Ao is {radius:.6} (must be < 1)"
    )]
    UnstableObserver { radius: f64 },
    #[error("simulation stopped: {0}")]
    Simulation(String),
    #[error("the state feedback A + B F is not stable: largest real part {abscissa:.3e}")]
    UnstableFeedback { abscissa: f64 },
    #[error(
        "the design's {what} is not finite ({detail}): the spec's magnitudes overflow the analysis"
    )]
    NonFinite { what: String, detail: String },
    #[error("{what} would need {need}, more than the limit of {limit}; {hint}")]
    TooMuchWork {
        what: String,
        need: String,
        limit: String,
        hint: String,
    },
}

pub type Result<T> = std::result::Result<T, DesignError>;
