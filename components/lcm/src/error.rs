//! Errors of the bus providers.

use thiserror::Error;

/// Why a bus could not be created or used.
#[derive(Debug, Error)]
pub enum LcmError {
    #[error("invalid LCM URL `{url}`: {why}")]
    InvalidUrl { url: String, why: String },
    #[error("invalid channel regex `{pattern}`: {source}")]
    InvalidRegex {
        pattern: String,
        #[source]
        source: Box<regex_lite::Error>,
    },
    #[error("invalid channel name `{channel}`: {why}")]
    InvalidChannel { channel: String, why: &'static str },
    #[error("message of {size} bytes is too large for LCM (at most {max})")]
    MessageTooLarge { size: usize, max: usize },
    #[error("could not encode message: {0}")]
    Encode(#[from] crate::codec::EncodeError),
    #[error("{op}: {source}")]
    Io {
        op: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Unsupported(String),
}

impl LcmError {
    pub(crate) fn io(op: impl Into<String>, source: std::io::Error) -> Self {
        LcmError::Io {
            op: op.into(),
            source,
        }
    }
}
