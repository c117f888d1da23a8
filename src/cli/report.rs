//! `bbi report`: render the design-review report of a results folder.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use bbi_report::{
    Dataset, Formats, Invocation, ReportError, ReportOptions, Templates, build, utc_now,
    write_report,
};

use bbi_results::{ResultsDir, shell_join};

use super::UsageError;

/// Render the HTML and markdown design-review report of a results folder.
///
/// Reads the Parquet tables of a sweep (its results folder, a folder of shard folders, or
/// several shard folders) and writes into OUT: index.html (self-contained: figures and
/// styles inlined, opens offline, e.g. from an e-mail attachment), report.md (figures as
/// the SVG files beside it), the SVGs and, with --dump-context, context.json. Every
/// number comes from the tables; nothing is recomputed. Prints the path of the report.
///
/// Example: bbi report results/default --reference-ell 150 --leakage-threshold 1e-4
/// --r-threshold 1e-2
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Results folder(s): a sweep's folder, a folder of shard folders, or shard folders.
    #[arg(required = true, value_name = "RESULTS_DIR")]
    results: Vec<PathBuf>,
    /// Output folder [default: reports/<sweep name>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also write the template context as OUT/context.json.
    #[arg(long)]
    dump_context: bool,
    /// Multipole of the bandwidth trade-off and sub-band figures (the nearest ℓ of the
    /// sweep's grid is used).
    #[arg(
        long,
        value_name = "L",
        default_value_t = 100.0,
        allow_hyphen_values = true
    )]
    reference_ell: f64,
    /// Leakage below which a number of sub-bands counts as sufficient.
    #[arg(
        long,
        value_name = "X",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    leakage_threshold: f64,
    /// |r_spurious| below which a design's spurious B modes count as affordable (the
    /// designs under it are ranked by σ(r)).
    #[arg(
        long,
        value_name = "R",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    r_threshold: f64,
    /// Draw the figures of every Monte-Carlo run [default: beyond 8 runs, an overview
    /// figure and the 8 most biased runs; the table always lists every run].
    #[arg(long)]
    all_mc_figures: bool,
    /// Documents to write, comma-separated: html, md.
    #[arg(long, value_name = "LIST", default_value = "html,md")]
    format: String,
    /// Folder of templates overriding the built-in ones (same file names as templates/).
    #[arg(long, value_name = "DIR")]
    templates: Option<PathBuf>,
}

/// Bad folders and options are the user's input: exit code 2.
fn classify(err: ReportError) -> anyhow::Error {
    if err.is_bad_input() {
        UsageError(err.to_string()).into()
    } else {
        anyhow::Error::new(err)
    }
}

/// [`classify`], naming the step that failed.
fn in_step(err: ReportError, step: &str) -> anyhow::Error {
    if err.is_bad_input() {
        UsageError(format!("{step}: {err}")).into()
    } else {
        anyhow::Error::new(err).context(step.to_owned())
    }
}

/// The command line as typed, quoted so that a POSIX shell runs it again.
fn command_line() -> String {
    shell_join(std::env::args())
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let formats = Formats::parse(&args.format).map_err(classify)?;
    let mut opts = ReportOptions::new(Invocation {
        command_line: command_line(),
        threads: std::thread::available_parallelism().map_or(1, usize::from),
        generated_at: utc_now(),
    });
    opts.reference_ell = args.reference_ell;
    opts.leakage_threshold = args.leakage_threshold;
    opts.r_threshold = args.r_threshold;
    opts.all_mc_figures = args.all_mc_figures;
    opts.validate().map_err(classify)?;
    let templates = match &args.templates {
        Some(dir) => Templates::from_dir(dir),
        None => Templates::embedded(),
    }
    .map_err(classify)?;
    let dataset = Dataset::open(&args.results).map_err(classify)?;
    let (ctx, svgs) = build(&dataset, &opts).map_err(|e| in_step(e, "building the report"))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| ResultsDir::default_report_dir(&ctx.sweep_name));
    write_report(&ctx, &svgs, &templates, &out, formats, args.dump_context)
        .map_err(|e| in_step(e, "writing the report"))?;
    let main = if formats.html {
        "index.html"
    } else {
        "report.md"
    };
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{}", out.join(main).display()).context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}
