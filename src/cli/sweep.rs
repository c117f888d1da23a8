//! `bbi sweep`: run a sweep specification into a results folder of Parquet tables.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use bbi_results::{Provenance, ResultsDir, Shard, Spec};
use bbi_sweep::{
    Grid, Invocation, Observer, RunOptions, SweepError, describe, estimate, failure_report,
    load_spec, run_sweep, validate_points,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::UsageError;

/// Run a sweep specification (`sweeps/*.toml`) and write Parquet tables.
///
/// Exit codes: 0 every point succeeded, 3 some points failed (summary on stderr),
/// 2 bad input (spec errors with file:line:column, key, value and allowed range),
/// 130 interrupted (completed points are kept: rerun with --resume), 1 other errors.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sweep specification (TOML), e.g. sweeps/default.toml.
    spec: PathBuf,
    /// Results folder [default: results/<spec name>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Validate, print the number of points, the estimated cost and the first rows; run nothing.
    #[arg(long)]
    dry_run: bool,
    /// Keep the completed points of an interrupted run of the same spec and finish the rest.
    #[arg(long)]
    resume: bool,
    /// Run only slice I of N (points with point_id % N == I), e.g. 0/4.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Worker threads [default: RAYON_NUM_THREADS, else the number of cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// No progress bar and no summary on stdout.
    #[arg(long, short)]
    quiet: bool,
}

/// Spec and folder problems are the user's input: exit code 2.
pub(super) fn classify(err: SweepError) -> anyhow::Error {
    if err.is_bad_input() {
        UsageError(err.to_string()).into()
    } else {
        anyhow::Error::new(err)
    }
}

/// Version and git commit recorded in the tables: `BBI_GIT_SHA` if set (the tests fix
/// it), else the commit this binary was built from, embedded by `build.rs` (`-dirty` when
/// the tree had changes; absent when it was built without git).
fn provenance() -> Provenance {
    let git_sha = std::env::var("BBI_GIT_SHA")
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| Some(env!("BBI_BUILD_GIT_SHA").to_owned()).filter(|s| !s.is_empty()));
    Provenance {
        version: env!("CARGO_PKG_VERSION").to_owned(),
        git_sha,
    }
}

struct Progress {
    bar: OnceLock<ProgressBar>,
    visible: bool,
}

impl Observer for Progress {
    fn started(&self, to_run: u64, already_done: u64) {
        let bar = if self.visible {
            ProgressBar::with_draw_target(Some(to_run), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} points  {rate}  ETA {eta}  {msg}",
            )
            .expect("valid template")
            .with_key(
                "rate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.1} points/s", s.per_sec());
                },
            ),
        );
        if already_done > 0 {
            bar.set_message(format!("({already_done} resumed)"));
        }
        let _ = self.bar.set(bar);
    }

    fn point_done(&self, _point_id: u64, _ok: bool) {
        if let Some(b) = self.bar.get() {
            b.inc(1);
        }
    }

    fn writing(&self) {
        if let Some(b) = self.bar.get() {
            b.set_message("writing tables");
        }
    }
}

static CANCEL: AtomicBool = AtomicBool::new(false);

/// Writes to stdout; a closed pipe (`| head`) is not an error of a sweep.
pub(super) fn say(text: &str) {
    let _ = std::io::stdout().write_all(text.as_bytes());
}

/// Writes a line to stderr.
pub(super) fn warn(text: &str) {
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// The `--dry-run` report (written at once, so that `| head` does not break it).
fn dry_run(spec: &Spec, shard: Option<Shard>, threads: usize) -> String {
    let e = estimate(spec, shard);
    let grid = Grid::new(spec);
    let ids = grid.ids(shard);
    let mut lines = vec![
        format!(
            "sweep {}: {} points{} ({} dimensions), stages {}",
            spec.name,
            e.n_points,
            shard
                .map(|s| format!(" in shard {s} of {}", grid.len()))
                .unwrap_or_default(),
            spec.dims.len(),
            spec.stages.join("+")
        ),
        format!(
            "rows: ell {} ({} ℓ values), kernels {}, MC points {}",
            e.n_ell_rows,
            spec.ell.len(),
            e.n_kernel_rows,
            e.n_mc_points
        ),
        format!(
            "estimated cost: {:.1} core-s (~{:.1} s on {threads} threads)",
            e.core_seconds,
            e.core_seconds / threads as f64
        ),
        format!("spec hash: {}", spec.hash()),
        "first rows:".to_owned(),
    ];
    for &id in ids.iter().take(5) {
        let p = grid.point(id);
        lines.push(format!(
            "  point {id}: {} seed={}",
            describe(spec, &p),
            p.seed
        ));
    }
    if ids.len() > 5 {
        lines.push(format!("  ... {} more", ids.len() - 5));
    }
    lines.join("\n") + "\n"
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let spec = load_spec(&args.spec).map_err(|e| UsageError(e.to_string()))?;
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            b = b.num_threads(n.into());
        }
        b.build().context("starting the thread pool")?
    };
    if args.dry_run {
        validate_points(&spec, args.shard).map_err(|e| UsageError(e.to_string()))?;
        say(&dry_run(&spec, args.shard, pool.current_num_threads()));
        return Ok(ExitCode::SUCCESS);
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| ResultsDir::for_sweep(&spec.name).root().to_path_buf());
    // First signal: finish the running points, keep them, stop. Second: leave now
    // (completed batches are already safe on disk).
    ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            #[allow(clippy::exit, reason = "a second interrupt aborts at once, by design")]
            std::process::exit(130);
        }
        warn("\ninterrupted: finishing the running points (again to abort)");
    })
    .context("installing the interrupt handler")?;
    let progress = Progress {
        bar: OnceLock::new(),
        visible: !args.quiet && std::io::stdout().is_terminal(),
    };
    let opts = RunOptions {
        out_dir: out.clone(),
        resume: args.resume,
        shard: args.shard,
        provenance: provenance(),
        invocation: Invocation::current(),
        cancel: Some(&CANCEL),
        observer: Some(&progress),
    };
    let summary = pool.install(|| run_sweep(&spec, &opts)).map_err(classify)?;
    if let Some(b) = progress.bar.get() {
        b.finish_and_clear();
    }
    if summary.interrupted {
        warn(&format!(
            "interrupted: {} of {} points done, kept in {}; finish with `bbi sweep {} --resume{}`",
            summary.n_resumed + summary.n_run,
            summary.n_points,
            out.display(),
            args.spec.display(),
            args.out
                .as_ref()
                .map(|o| format!(" --out {}", o.display()))
                .unwrap_or_default()
        ));
        return Ok(ExitCode::from(130));
    }
    if !args.quiet {
        say(&format!(
            "sweep {}: {} points ({} run, {} resumed) in {:.1} s -> {}\n",
            spec.name,
            summary.n_points,
            summary.n_run,
            summary.n_resumed,
            summary.elapsed_s,
            out.display()
        ));
    }
    if summary.failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        warn(&failure_report(&summary.failures, 10));
        Ok(ExitCode::from(3))
    }
}
