use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// One problem in a sweep specification, located in its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecError {
    /// The spec file as given.
    pub file: String,
    /// 1-based line (0 when the problem has no location, e.g. an empty grid).
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Dotted key path, e.g. `axes.bandwidth`.
    pub key: String,
    /// The offending value as written in the file.
    pub value: String,
    /// What is wrong, including the allowed range.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: ", self.file, self.line, self.column)?;
        if !self.key.is_empty() {
            write!(f, "{}", self.key)?;
            if !self.value.is_empty() {
                write!(f, " = {}", self.value)?;
            }
            write!(f, ": ")?;
        }
        write!(f, "{}", self.message)
    }
}

/// All problems found in a spec (validation does not stop at the first one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecErrors(pub Vec<SpecError>);

impl fmt::Display for SpecErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SpecErrors {}

/// Errors of the sweep driver and the results store.
#[derive(Debug, Error)]
pub enum SweepError {
    /// The specification is invalid (bad user input).
    #[error("{0}")]
    Spec(#[from] SpecErrors),
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A Parquet or Arrow file could not be encoded or decoded.
    #[error("{path}: {message}")]
    Format {
        /// The file involved.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The output folder holds another sweep, or resuming is not possible (bad input).
    #[error("{0}")]
    Conflict(String),
    /// Shard folders that cannot be merged into one complete dataset (bad input).
    #[error("{0}")]
    Merge(String),
}

impl SweepError {
    /// Whether the error comes from the user's input (spec, folders, shard arguments)
    /// rather than from the machine: the binary maps these to exit code 2.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, Self::Spec(_) | Self::Conflict(_) | Self::Merge(_))
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn format(path: impl Into<PathBuf>, err: impl fmt::Display) -> Self {
        Self::Format {
            path: path.into(),
            message: err.to_string(),
        }
    }
}
