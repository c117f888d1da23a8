//! End-to-end tests of the `bbi` binary, one module per subcommand; one test binary, so
//! the tree is linked once.
#![allow(
    clippy::print_stderr,
    reason = "skipped external tools are reported on the real stderr"
)]

mod eval;
mod exact;
mod example_spec;
mod hardening;
mod mc;
mod report;
mod slurm;
mod support;
mod sweep;
