//! `bbi`: design studies of broadband bolometric interferometers.
//!
//! The subcommands are library code (`bbi::Cli`); this file only parses, dispatches and
//! maps errors to exit codes (2: bad input, 1: failure, 3: a sweep with failed points,
//! 130: a sweep interrupted by Ctrl-C or SIGTERM, its completed points kept).

use std::io::Write as _;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = match bbi::Cli::try_parse() {
        Ok(cli) => cli,
        Err(err)
            if err.use_stderr()
                && err.kind()
                    != clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            // One line naming the argument, so scripts can grep it: clap's message up to
            // its usage hint, folded (a missing argument is listed on its own line).
            let rendered = err.render().to_string();
            let message: Vec<&str> = rendered
                .lines()
                .take_while(|line| !line.trim().is_empty())
                .map(str::trim)
                .collect();
            let _ = writeln!(std::io::stderr(), "{}", message.join(" "));
            return ExitCode::from(2);
        }
        Err(err) => err.exit(), // --help, --version, a bare `bbi`
    };
    match cli.run() {
        Ok(code) => code,
        // `bbi eval ... | head`: the reader has all it wanted; not an error.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            let code = if is_bad_input(&err) { 2 } else { 1 };
            // One line: the chain of contexts joined, so scripts can grep it.
            let _ = writeln!(std::io::stderr(), "error: {}", one_line(&err));
            ExitCode::from(code)
        }
    }
}

/// Whether an error comes from writing into a closed pipe.
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Bad input (exit 2): a usage error, or an I/O error that a wrong path explains.
fn is_bad_input(err: &anyhow::Error) -> bool {
    err.downcast_ref::<bbi::UsageError>().is_some()
        || err.chain().any(|cause| {
            cause
                .downcast_ref::<std::io::Error>()
                .is_some_and(bbi_results::is_user_path_error)
        })
}

/// The error chain on one line, each cause once (library errors already show their
/// source in their own message).
fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}
