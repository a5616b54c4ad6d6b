//! Errors of the policy core.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("invalid input: {0}")]
    Invalid(String),
    #[error("kernel matrix is not positive definite even with jitter {jitter:e}")]
    NotPositiveDefinite { jitter: f64 },
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    /// (The io error is in the message and not a `source`: shown both ways, error chains
    /// printed it twice.)
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

pub type Result<T, E = PolicyError> = std::result::Result<T, E>;

pub(crate) fn invalid(msg: impl Into<String>) -> PolicyError {
    PolicyError::Invalid(msg.into())
}
