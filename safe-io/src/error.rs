//! The crate's one error type: a refused read or write, or a failed I/O call with what it was doing.

/// Why a read or write did not happen (nothing was written).
#[derive(Debug, thiserror::Error)]
pub enum SafeIoError {
    /// Refused before any byte moved: a link, a device, an input of this run, a size, a name.
    #[error("{0}")]
    Refused(String),
    /// An I/O call failed; `what` says what was being done to which path.
    #[error("{what}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
}

impl SafeIoError {
    /// An I/O failure while doing `what`.
    pub fn io(what: String, source: std::io::Error) -> SafeIoError {
        SafeIoError::Io { what, source }
    }
}

/// The crate's result.
pub type Result<T, E = SafeIoError> = std::result::Result<T, E>;

/// Returns early with a [`SafeIoError::Refused`] built like `format!`.
#[macro_export]
macro_rules! refuse {
    ($($arg:tt)*) => {
        return Err($crate::SafeIoError::Refused(format!($($arg)*)))
    };
}
