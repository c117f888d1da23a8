//! `bbi`: design studies of broadband bolometric interferometers.
//!
//! Each subcommand lives in its own module under `cli/`; this file only dispatches and
//! maps errors to exit codes (2: bad input, 1: failure, 3: a sweep with failed points).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match cli.run() {
        Ok(code) => code,
        Err(err) => {
            let code = if err.downcast_ref::<cli::UsageError>().is_some() {
                2
            } else {
                1
            };
            // One line: the chain of contexts joined, so scripts can grep it.
            eprintln!("error: {err:#}");
            ExitCode::from(code)
        }
    }
}
