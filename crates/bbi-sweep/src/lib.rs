//! Sweeps of bbi: TOML specifications → a grid of points → the analytic and
//! Monte-Carlo stages run in parallel on rayon → tidy Parquet tables (`points`, `ell`,
//! `kernels`, `mc_spectra`; layout in `docs/schema.md` and [`schema`]) with provenance
//! in their key–value metadata.
//!
//! The library never prints: progress goes through [`Observer`], interruption through
//! a cancel flag in [`RunOptions`]; the binary (`bbi sweep`, `bbi merge`) owns the
//! terminal and the exit codes.

mod error;
mod grid;
mod merge;
mod params;
mod point;
mod runner;
pub mod schema;
mod spec;
mod store;

pub use error::{SpecError, SpecErrors, SweepError};
pub use grid::{Grid, Point, Shard, point_seed};
pub use merge::{MergeSummary, merge};
pub use params::{
    Allowed, DefaultValue, Kind, P, PARAMS, ParamDef, Stage, Value, param_index, param_names,
};
pub use point::{instrument, mc_config};
pub use runner::{
    Estimate, Invocation, MANIFEST, Manifest, Observer, RunOptions, RunRecord, RunSummary,
    describe, estimate, failure_report, rfc3339_utc, run_sweep, shell_join, shell_quote,
    validate_points,
};
pub use spec::{Filter, KernelSpec, Location, Spec};
pub use store::{PointOutcome, Provenance, table_fingerprint};
