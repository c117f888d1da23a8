use std::fmt;
use std::path::PathBuf;

use bbi_results::{ResultsError, SpecErrors};
use thiserror::Error;

/// Errors of the sweep driver and the results store.
#[derive(Debug, Error)]
pub enum SweepError {
    /// The specification is invalid (bad user input).
    #[error("{0}")]
    Spec(#[from] SpecErrors),
    /// A record of the results folder could not be read or written.
    #[error(transparent)]
    Results(#[from] ResultsError),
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
    /// The run would need more memory than a sweep may use (bad input: fewer threads).
    #[error("{0}")]
    TooLarge(String),
}

impl SweepError {
    /// Whether the error comes from the user's input (spec, folders, shard arguments)
    /// rather than from the machine: the binary maps these to exit code 2.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::Spec(_) | Self::Conflict(_) | Self::Merge(_) | Self::TooLarge(_)
        )
    }

    /// A held folder lock is a conflict (bad input: another run owns the folder); other
    /// lock errors are I/O errors.
    pub(crate) fn locked(err: ResultsError) -> Self {
        match err {
            ResultsError::Locked { .. } => Self::Conflict(err.to_string()),
            other => Self::Results(other),
        }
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
