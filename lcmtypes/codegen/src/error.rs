//! Errors with a source position: every problem in a `.lcm` file is reported as
//! `file:line:column: message`.

use std::fmt;
use std::path::PathBuf;

/// What kind of problem was found; the message says the details.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read.
    Io,
    /// Tokens in an order the grammar does not allow.
    Syntax,
    /// A member type that is neither primitive nor a struct in the parsed set.
    UnknownType,
    /// An array dimension names no earlier member or const.
    UndefinedLength,
    /// An array dimension names a member or const that is not a scalar integer.
    NonIntegerLength,
    /// Two members or consts of one struct share a name.
    DuplicateMember,
    /// Two structs with the same full name.
    DuplicateType,
    /// A const with a bad type or a value that does not fit.
    BadConst,
    /// A fixed array size that is not a positive integer.
    BadArraySize,
    /// A struct that contains itself without a variable-length array in between (infinite size).
    InfiniteSize,
    /// A name that cannot be expressed in Rust, or two names that map to the same Rust name.
    BadName,
    /// A construct lcm-gen accepts but this generator deliberately does not (deprecated enums).
    Unsupported,
}

/// A problem in a `.lcm` file, with its position (line and column are 1-based).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub file: PathBuf,
    pub line: u32,
    pub column: u32,
    pub message: String,
}

impl Error {
    pub fn new(
        kind: ErrorKind,
        file: impl Into<PathBuf>,
        pos: crate::ast::Pos,
        message: impl Into<String>,
    ) -> Self {
        Self {
            kind,
            file: file.into(),
            line: pos.line,
            column: pos.column,
            message: message.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file.display(),
            self.line,
            self.column,
            self.message
        )
    }
}

impl std::error::Error for Error {}
