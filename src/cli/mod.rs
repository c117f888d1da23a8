//! Command-line interface: one module per subcommand.

mod args;
mod eval;
mod mc;
mod merge;
mod report;
mod slurm;
mod sweep;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Bad user input (an argument value the physics or the spec rejects): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Wraps any displayable error as a [`UsageError`] naming the argument.
pub fn usage(argument: &str, err: impl std::fmt::Display) -> anyhow::Error {
    UsageError(format!("{argument}: {err}")).into()
}

/// A CSV field: quoted (with `"` doubled) when it holds a comma, a quote or a newline.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// Design studies of broadband bolometric interferometers (QUBIC concept).
///
/// bbi evaluates the bandwidth-smearing physics of Charlassier et al. (A&A 2010):
/// the smearing penalty K_sp, virtual sub-band inefficiency and I→polarization leakage,
/// one configuration at a time (`eval`, `mc`) or over design grids (`sweep`).
#[derive(Debug, Parser)]
#[command(name = "bbi", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Analytic quantities (κ1, Ω_s, K_sp, K_sp^SB, ...) of one configuration at many ℓ.
    Eval(eval::Args),
    /// Monte-Carlo simulation of one configuration: skies → samples → reconstruction → C_ℓ.
    Mc(mc::Args),
    /// Run a sweep specification (`sweeps/*.toml`) and write Parquet tables.
    Sweep(sweep::Args),
    /// Merge shard outputs of one sweep into one dataset.
    Merge(merge::Args),
    /// Render the HTML and markdown design-review report of a results folder.
    Report(report::Args),
    /// Write (and optionally submit) a Slurm job array that runs a sweep in shards.
    Slurm(slurm::Args),
}

impl Cli {
    /// Runs the chosen subcommand.
    pub fn run(self) -> anyhow::Result<ExitCode> {
        match self.command {
            Command::Eval(args) => eval::run(&args),
            Command::Mc(args) => mc::run(&args),
            Command::Sweep(args) => sweep::run(&args),
            Command::Merge(args) => merge::run(&args),
            Command::Report(args) => report::run(&args),
            Command::Slurm(args) => slurm::run(&args),
        }
    }
}
