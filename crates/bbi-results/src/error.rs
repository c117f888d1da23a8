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
    /// Another process writes into the folder.
    #[error(
        "{path} is held by another bbi process (pid and host: {holder}); wait for it to \
         finish, or remove the file if that process is gone"
    )]
    Locked {
        /// The lock file.
        path: PathBuf,
        /// Its content: pid and host of the holder.
        holder: String,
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

/// An I/O error that a wrong path explains (missing, not a folder, not allowed, taken):
/// the user's input, not the machine's failure (exit code 2 rather than 1).
pub fn is_user_path_error(err: &std::io::Error) -> bool {
    use std::io::ErrorKind as K;
    matches!(
        err.kind(),
        K::NotFound
            | K::PermissionDenied
            | K::AlreadyExists
            | K::NotADirectory
            | K::IsADirectory
            | K::ReadOnlyFilesystem
    )
}
