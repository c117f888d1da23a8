//! The `bbi` command line as library code: one module per subcommand under `cli/`,
//! each parsing its arguments into the library crates' types and writing the results.
//! `main.rs` only parses the command line, dispatches and maps errors to exit codes.

mod cli;

pub use cli::{Cli, UsageError};
