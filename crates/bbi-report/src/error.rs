//! Errors of report generation.

use std::path::PathBuf;

/// Why a report could not be built or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The folder holds no results table, neither directly nor in shard sub-folders.
    #[error(
        "{path}: no results found (expected points.parquet in it or in its shards/* sub-folders)"
    )]
    NoResults {
        /// The folder given by the user.
        path: PathBuf,
    },
    /// The folders do not hold the complete results of their sweep.
    #[error("{what}")]
    Incomplete {
        /// What is missing, and how to complete it.
        what: String,
    },
    /// The output folder holds files the report did not write.
    #[error(
        "{path} holds files that bbi report did not write ({found}); choose an empty or new \
         --out folder"
    )]
    ForeignOutput {
        /// The output folder.
        path: PathBuf,
        /// Some of the files found.
        found: String,
    },
    /// The folders hold results of different sweeps (different `bbi.spec_hash`).
    #[error(
        "the folders hold different sweeps (bbi.spec_hash in brackets), report each separately: {parts}"
    )]
    MixedSweeps {
        /// The folders grouped by spec hash.
        parts: String,
    },
    /// The folders hold the same points more than once (e.g. a merged folder and its shards).
    #[error(
        "{repeated} point(s) appear in more than one of {parts}: give the merged folder or its shards, not both"
    )]
    OverlappingParts {
        /// Rows beyond the first of each point_id.
        repeated: u64,
        /// The folders.
        parts: String,
    },
    /// The path given as a results folder is not a folder.
    #[error("{path}: not a folder (give a results folder, e.g. results/<sweep name>)")]
    NotAFolder {
        /// The path given by the user.
        path: PathBuf,
    },
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Polars failed to scan or aggregate a table (a missing column, a wrong type, a bad file).
    #[error("{table}: {source}")]
    Table {
        /// The table file(s) concerned.
        table: String,
        /// The underlying error.
        source: polars::error::PolarsError,
    },
    /// A template failed to parse or render.
    #[error("template {name}: {source:#}")]
    Template {
        /// Template name (its path under `templates/`).
        name: String,
        /// The underlying error, with the template line.
        source: minijinja::Error,
    },
    /// Plotters failed to draw a figure.
    #[error("figure {figure}: {message}")]
    Plot {
        /// Figure id.
        figure: String,
        /// What went wrong.
        message: String,
    },
    /// An option value is out of its allowed range.
    #[error("{option} = {value}: {reason}")]
    InvalidOption {
        /// Option name as the user spells it.
        option: &'static str,
        /// The rejected value.
        value: String,
        /// The allowed range.
        reason: &'static str,
    },
    /// The normalized spec recorded in a table's metadata does not read back.
    #[error("{path}: its bbi.spec metadata is not a normalized bbi spec: {source}")]
    Spec {
        /// The table.
        path: PathBuf,
        /// The decoding error.
        source: serde_json::Error,
    },
    /// The context could not be serialized to JSON.
    #[error("{path}: {source}")]
    Json {
        /// The JSON file being written.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
}

impl ReportError {
    /// Whether the error is the user's input (a wrong folder or option), not a failure.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::NoResults { .. }
                | Self::Incomplete { .. }
                | Self::ForeignOutput { .. }
                | Self::NotAFolder { .. }
                | Self::MixedSweeps { .. }
                | Self::OverlappingParts { .. }
                | Self::InvalidOption { .. }
                | Self::Table { .. }
                | Self::Spec { .. }
        ) || matches!(self, Self::Io { source, .. } if bbi_results::is_user_path_error(source))
    }
}

/// Short alias used throughout the crate.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;
