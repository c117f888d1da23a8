//! `bbi sweep`: run a sweep specification into a results folder of Parquet tables.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

use anyhow::Context;
use bbi_results::{Provenance, ResultsDir, Shard, Spec};
use bbi_sim::{human_bytes, human_seconds};
use bbi_sweep::{
    Grid, Invocation, Members, Observer, RunOptions, SweepError, check_memory, describe, estimate,
    failure_report, load_spec, run_sweep, validate_points,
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
    /// Run only shard I of N, e.g. 0/4: MC and exact points dealt by estimated cost,
    /// the others by point_id % N == I.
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

/// How progress is shown: a bar on a terminal, a plain line at a steady interval in
/// logs (nohup, Slurm job output), nothing with `--quiet`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Display {
    Bar,
    Lines,
    Silent,
}

/// Seconds between two plain progress lines.
const LINE_INTERVAL_S: u64 = 30;

struct Progress {
    bar: OnceLock<ProgressBar>,
    display: Display,
    /// (start, last line, points done, points to run) of the plain lines.
    lines: Mutex<(Instant, Instant, u64, u64)>,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let display = if quiet {
            Display::Silent
        } else if std::io::stderr().is_terminal() {
            Display::Bar
        } else {
            Display::Lines
        };
        let now = Instant::now();
        Self {
            bar: OnceLock::new(),
            display,
            lines: Mutex::new((now, now, 0, 0)),
        }
    }

    /// One plain progress line: done/total, rate and the time left.
    fn line(start: Instant, done: u64, total: u64) -> String {
        let elapsed = start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / elapsed;
        let left = (total - done) as f64 / rate.max(1e-12);
        format!(
            "progress: {done}/{total} points ({:.1}%), {rate:.1} points/s, {} elapsed, about {} left",
            100.0 * done as f64 / total.max(1) as f64,
            human_seconds(elapsed),
            human_seconds(left)
        )
    }
}

impl Observer for Progress {
    fn started(&self, to_run: u64, already_done: u64) {
        if self.display == Display::Lines {
            let mut state = self.lines.lock().expect("progress lock");
            *state = (Instant::now(), Instant::now(), 0, to_run);
            warn(&format!(
                "progress: {to_run} points to run ({already_done} already done)"
            ));
        }
        let bar = if self.display == Display::Bar {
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
        if self.display == Display::Lines {
            let mut state = self.lines.lock().expect("progress lock");
            state.2 += 1;
            let (start, last, done, total) = *state;
            if last.elapsed().as_secs() >= LINE_INTERVAL_S || done == total {
                state.1 = Instant::now();
                warn(&Self::line(start, done, total));
            }
        }
    }

    fn writing(&self) {
        if let Some(b) = self.bar.get() {
            b.set_message("writing tables");
        }
        if self.display == Display::Lines {
            warn("progress: writing tables");
        }
    }
}

static CANCEL: AtomicBool = AtomicBool::new(false);

/// Writes to stdout. A closed pipe (`| head`) ends the output quietly (the binary exits
/// 0 on it); any other failure, such as a full disk, is an error: nothing is lost silently.
pub(super) fn say(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .context("writing to stdout")
}

/// Writes a line to stderr.
pub(super) fn warn(text: &str) {
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// The parameter values of the first `limit` failed points, one line each.
fn failed_values(spec: &Spec, failures: &[(u64, String)], limit: usize) -> String {
    let grid = Grid::new(spec);
    let mut lines: Vec<String> = failures
        .iter()
        .take(limit)
        .map(|(id, _)| match describe(spec, &grid.params(*id)) {
            swept if swept.is_empty() => format!("  point {id}: the spec's fixed values"),
            swept => format!("  point {id}: {swept}"),
        })
        .collect();
    if failures.len() > limit {
        lines.push(format!(
            "  ... and {} more (see points.parquet)",
            failures.len() - limit
        ));
    }
    format!("failed points' values:\n{}", lines.join("\n"))
}

/// The `--dry-run` report (written at once, so that `| head` does not break it).
fn dry_run(spec: &Spec, shard: Option<Shard>, threads: usize) -> anyhow::Result<String> {
    let e = estimate(spec, shard);
    let factor = e.host_factor().context("timing the calibration run")?;
    let scale = factor.unwrap_or(1.0);
    let grid = Grid::new(spec);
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
            "rows: ell {} ({} ℓ values), kernels {}, exact points {}, MC points {}",
            e.n_ell_rows,
            spec.ell.len(),
            e.n_kernel_rows,
            e.n_exact_points,
            e.n_mc_points
        ),
        format!(
            "estimated cost: {} of CPU (~{} on {threads} threads{}); memory up to {} per MC \
             or exact point, {} with {threads} points at once",
            human_seconds(e.core_seconds * scale),
            human_seconds(e.core_seconds * scale / threads as f64),
            calibration_note(factor, e.core_seconds),
            human_bytes(e.max_point_bytes),
            human_bytes(e.max_point_bytes * threads as f64)
        ),
        format!("spec hash: {}", spec.hash()),
        "first rows:".to_owned(),
    ];
    for id in grid
        .id_iter(shard.map(|s| Members::of(spec, &grid, s)))
        .take(5)
    {
        let p = grid.point(id);
        lines.push(format!(
            "  point {id}: {} seed={}",
            describe(spec, &p),
            p.seed
        ));
    }
    if e.n_points > 5 {
        lines.push(format!("  ... {} more", e.n_points - 5));
    }
    Ok(lines.join("\n") + "\n")
}

/// How the CPU time was scaled from the cost model, when it was.
fn calibration_note(factor: Option<f64>, model_seconds: f64) -> String {
    factor.map_or_else(String::new, |f| {
        format!(
            "; the cost model's {} × {f:.2}, this host's speed timed now",
            human_seconds(model_seconds)
        )
    })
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
        // On the pool of --threads, refusing what the real run would refuse.
        let report = pool.install(|| -> anyhow::Result<String> {
            validate_points(&spec, args.shard).map_err(|e| UsageError(e.to_string()))?;
            check_memory(&spec, args.shard, 1, "--threads")
                .map_err(|e| UsageError(e.to_string()))?;
            dry_run(&spec, args.shard, pool.current_num_threads())
        })?;
        say(&report)?;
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
    let progress = Progress::new(args.quiet);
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
        ))?;
    }
    if summary.failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        warn(&failure_report(&summary.failures, 10));
        warn(&failed_values(&spec, &summary.failures, 5));
        Ok(ExitCode::from(3))
    }
}
