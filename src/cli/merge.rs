//! `bbi merge`: shard folders of one sweep → one dataset.

use std::path::PathBuf;
use std::process::ExitCode;

use bbi_sweep::{failure_report, merge};

use super::sweep::{say, warn};

/// Merge the shard folders of one sweep into one dataset.
///
/// Refuses folders of different specs (spec hash), unfinished shards, duplicated and
/// missing points (listing them). Exit codes: 0 ok, 3 the merged dataset has failed
/// points, 2 the folders cannot be merged, 1 other errors.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shard folders written by `bbi sweep --shard I/N --out DIR`.
    #[arg(required = true, value_name = "DIR")]
    inputs: Vec<PathBuf>,
    /// Folder of the merged dataset.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// No summary on stdout.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let summary = merge(&args.inputs, &args.out).map_err(super::sweep::classify)?;
    if !args.quiet {
        let folders = if summary.n_inputs == 1 {
            "folder"
        } else {
            "folders"
        };
        say(&format!(
            "merged {} {folders}: {} points -> {}\n",
            summary.n_inputs,
            summary.n_points,
            args.out.display()
        ))?;
    }
    if summary.failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        warn(&failure_report(&summary.failures, 10));
        Ok(ExitCode::from(3))
    }
}
