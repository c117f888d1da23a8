//! Errors of reading and writing a results folder's records.

use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// A record of a results folder could not be read or written.
#[derive(Debug, Error)]
pub enum ResultsError {
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file's content could not be decoded.
    #[error("{path}: {message}")]
    Format {
        /// The file involved.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl ResultsError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A decoding error of the file at `path`.
    pub fn format(path: impl Into<PathBuf>, err: impl fmt::Display) -> Self {
        Self::Format {
            path: path.into(),
            message: err.to_string(),
        }
    }
}
