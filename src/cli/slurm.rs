//! `bbi slurm`: run a sweep as a Slurm job array, then merge the shards and report.
//!
//! bbi does no scheduling of its own: it writes two sbatch scripts (planned by
//! `bbi_sweep::slurm`), and with `--submit` hands them to `sbatch`. Re-running the command after
//! some array tasks failed submits only the shards whose folders are not complete.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Output};

use anyhow::{Context, Result, bail};

use std::collections::BTreeSet;

use bbi_results::{ResultsDir, Spec};
use bbi_sweep::slurm::{
    Plan, Previous, QueuedJob, Resources, Submission, SubmissionLog, array_script, array_spec,
    checked_directive_path, checked_mem, checked_partition, checked_time, classify,
    complete_shards, merge_script, parse_squeue, submit_commands,
};
use bbi_sweep::{SweepError, check_memory};

use super::usage;

/// `bbi slurm --help` after the options (the one-line summary is the doc of the
/// subcommand in `cli/mod.rs`, which replaces a long_about set here).
const LONG_HELP: &str = "\
Task i of the array runs `bbi sweep SPEC --shard i/N --out <results>/shards/i --resume`;
a second job, which starts only when every task succeeded (afterok), merges the shards
into <results> and renders the report into <results>/report. Scripts and job logs go to
<results>/slurm/. Paths to bbi and SPEC are absolute, so jobs run from any directory.

Without --submit this is a dry run: the scripts are written and printed. With it, they
are passed to `sbatch --parsable` and the job ids are printed. Running the same command
again after some tasks failed (time limit, node failure, scancel) submits only the
shards whose folders do not hold complete tables; each resumes where it stopped.
Random seeds come from the spec and each point's parameters, never from Slurm job ids,
so the merged dataset equals a single-machine `bbi sweep` of the same spec.

Examples:
  bbi slurm sweeps/default.toml --shards 64 --time 02:00:00 --cpus-per-task 8
  bbi slurm sweeps/default.toml --shards 64 --time 02:00:00 --cpus-per-task 8 --submit
  squeue -j <array job>,<merge job>     # follow progress
  bbi slurm sweeps/default.toml --shards 64 --time 02:00:00 --cpus-per-task 8 --submit
                                        # again, after failures: reruns missing shards only";

/// Arguments of `bbi slurm`.
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    /// Sweep specification (TOML), e.g. sweeps/default.toml.
    spec: PathBuf,

    /// Number of shards N: array tasks 0..N-1, task i runs `--shard i/N`.
    #[arg(long, value_name = "N")]
    shards: u64,

    /// Slurm partition (queue) of both jobs [default: the cluster's default].
    #[arg(long, value_name = "P")]
    partition: Option<String>,

    /// Wall-time limit of each job, HH:MM:SS or D-HH:MM:SS [default: the partition's].
    #[arg(long, value_name = "HH:MM:SS")]
    time: Option<String>,

    /// CPUs of each job; also the sweep's --threads.
    #[arg(long, value_name = "C", default_value_t = 1)]
    cpus_per_task: u64,

    /// Memory of each job, a number with an optional K, M, G or T suffix (Slurm's --mem;
    /// no suffix means megabytes) [default: the partition's].
    #[arg(long, value_name = "M")]
    mem: Option<String>,

    /// At most K array tasks run at once (`--array=...%K`) [default: no limit].
    #[arg(long, value_name = "K")]
    array_parallelism: Option<u64>,

    /// Results folder [default: results/<spec name>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,

    /// Submit the scripts with sbatch instead of only writing and printing them.
    #[arg(long)]
    submit: bool,
}

/// The Slurm resources of the arguments, each checked.
fn resources(args: &Args) -> Result<Resources> {
    Ok(Resources {
        partition: args
            .partition
            .as_deref()
            .map(|p| checked_partition(p).map_err(|e| usage("--partition", e)))
            .transpose()?,
        time: args
            .time
            .as_deref()
            .map(|t| checked_time(t).map_err(|e| usage("--time", e)))
            .transpose()?,
        cpus_per_task: positive("--cpus-per-task", args.cpus_per_task)?,
        mem: args
            .mem
            .as_deref()
            .map(|m| checked_mem(m).map_err(|e| usage("--mem", e)))
            .transpose()?,
    })
}

/// The plan of the arguments (no shard indices yet) and the spec it runs.
fn plan(args: &Args) -> Result<(Plan, Spec)> {
    let shards = positive("--shards", args.shards)?;
    let resources = resources(args)?;
    let array_parallelism = args
        .array_parallelism
        .map(|k| positive("--array-parallelism", k))
        .transpose()?;
    let spec_path = fs::canonicalize(&args.spec)
        .map_err(|e| usage("SPEC", format!("{}: {e}", args.spec.display())))?;
    let spec = bbi_sweep::load_spec(&spec_path).map_err(|e| usage("SPEC", e))?;
    let n_points = spec.n_points();
    if u64::from(shards) > n_points {
        return Err(usage(
            "--shards",
            format!(
                "{shards} shards for the {n_points} points of {}: some shards would be empty",
                spec_path.display()
            ),
        ));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| ResultsDir::for_sweep(&spec.name).root().to_path_buf());
    let results = std::path::absolute(&out)
        .with_context(|| format!("resolving results folder {}", out.display()))?;
    checked_directive_path(&results).map_err(|e| usage("--out", e))?;
    let bbi = std::env::current_exe().context("locating the bbi executable")?;
    let plan = Plan {
        bbi,
        spec: spec_path,
        name: spec.name.clone(),
        results,
        shards,
        indices: Vec::new(),
        resources,
        array_parallelism,
    };
    Ok((plan, spec))
}

/// Writes the scripts of `plan` into its slurm folder; returns (path, text) of each.
fn write_scripts(plan: &Plan) -> Result<Vec<(PathBuf, String)>> {
    fs::create_dir_all(plan.slurm_dir())
        .with_context(|| format!("creating {}", plan.slurm_dir().display()))?;
    let mut written = Vec::new();
    if plan.indices.is_empty() {
        // An array script of an earlier submission would now mislead.
        remove_if_present(&plan.array_script_path())?;
    } else {
        written.push((plan.array_script_path(), array_script(plan)));
    }
    written.push((plan.merge_script_path(), merge_script(plan)));
    for (path, text) in &written {
        fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(written)
}

/// What a dry run prints: the scripts and how to submit them by hand.
fn dry_run_text(plan: &Plan, written: &[(PathBuf, String)], report: &mut String) {
    for (path, text) in written {
        let _ = writeln!(report, "\n==> {} <==\n{text}", path.display());
    }
    let _ = write!(
        report,
        "Dry run: nothing submitted. Submit with --submit, or by hand:\n{}",
        if plan.indices.is_empty() {
            format!(
                "sbatch {}\n",
                bbi_results::shell_quote(&plan.merge_script_path().to_string_lossy())
            )
        } else {
            submit_commands(plan)
        }
    );
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let (mut plan, spec) = plan(args)?;
    // Each task runs its shard on --cpus-per-task threads: refuse now what every task
    // would refuse on the cluster.
    rayon::ThreadPoolBuilder::new()
        .num_threads(plan.resources.cpus_per_task as usize)
        .build()
        .context("starting the thread pool")?
        .install(|| check_memory(&spec, None, u64::from(plan.shards), "--cpus-per-task"))
        .map_err(|e| super::UsageError(e.to_string()))?;
    let mut report = String::new();
    // Before looking at the shards: tasks of an earlier submission may still write them.
    let log = if args.submit {
        let log = SubmissionLog::load(&plan.slurm_dir())?;
        settle_previous(&log, &mut report)?;
        Some(log)
    } else {
        None
    };
    let complete = complete_shards(&plan, &spec).map_err(|e| match e {
        SweepError::Conflict(message) => usage("--out", message),
        other => other.into(),
    })?;
    plan.indices = (0..plan.shards).filter(|i| !complete.contains(i)).collect();
    report += &shard_summary(&plan, complete.len());
    let written = write_scripts(&plan)?;
    match log {
        Some(log) => submit(&plan, log, &mut report)?,
        None => dry_run_text(&plan, &written, &mut report),
    }
    std::io::stdout()
        .write_all(report.as_bytes())
        .context("writing to stdout")?;
    Ok(ExitCode::SUCCESS)
}

fn remove_if_present(path: &Path) -> Result<()> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(anyhow::Error::new(e).context(format!("removing {}", path.display())))
        }
        _ => Ok(()),
    }
}

fn shard_summary(plan: &Plan, n_complete: usize) -> String {
    if plan.indices.is_empty() {
        format!(
            "All {} shards in {} are complete: only the merge and report job is needed.\n",
            plan.shards,
            plan.shards_dir().display()
        )
    } else if n_complete == 0 {
        format!(
            "Sweep \"{}\": {} shards, array {}.\n",
            plan.name,
            plan.shards,
            array_spec(&plan.indices, plan.array_parallelism)
        )
    } else {
        format!(
            "Sweep \"{}\": {n_complete} of {} shards complete; the array reruns shards {}.\n",
            plan.name,
            plan.shards,
            array_spec(&plan.indices, None)
        )
    }
}

/// Submits the array (if any shard is missing) and the dependent merge job, and records
/// both in the results folder so that a re-submission can check they are finished.
fn submit(plan: &Plan, mut log: SubmissionLog, report: &mut String) -> Result<()> {
    check_array_size(plan)?;
    let array_job = if plan.indices.is_empty() {
        None
    } else {
        Some(sbatch(&[], &plan.array_script_path())?)
    };
    let dependency = array_job
        .as_ref()
        .map(|id| format!("--dependency=afterok:{id}"));
    let merge_job = match sbatch(dependency.as_slice(), &plan.merge_script_path()) {
        Ok(id) => id,
        Err(err) => {
            // A lone array would run with nothing to merge it: take it back.
            if let Some(id) = &array_job {
                let _ = run_slurm("scancel", &[id]);
            }
            return Err(err.context("submitting the merge job (the array job was cancelled)"));
        }
    };
    log.submissions.push(Submission {
        array_job: array_job.clone(),
        indices: plan.indices.clone(),
        merge_job: merge_job.clone(),
    });
    log.save(&plan.slurm_dir())?;

    let jobs = if let Some(id) = &array_job {
        let _ = writeln!(
            report,
            "array job {id}: shards {} of {}",
            array_spec(&plan.indices, plan.array_parallelism),
            plan.shards
        );
        let _ = writeln!(
            report,
            "merge job {merge_job}: runs when array job {id} succeeded"
        );
        format!("{id},{merge_job}")
    } else {
        let _ = writeln!(report, "merge job {merge_job}");
        merge_job.clone()
    };
    let _ = writeln!(report, "follow progress: squeue -j {jobs}");
    let _ = writeln!(
        report,
        "afterwards: sacct -j {jobs} (needs Slurm accounting); logs in {}",
        plan.slurm_dir().display()
    );
    let _ = writeln!(
        report,
        "results: {}, report: {}",
        plan.results.display(),
        plan.report_dir().display()
    );
    Ok(())
}

/// Array task ids must be below the cluster's `MaxArraySize` (1001 by default); sbatch
/// would only say "Invalid job array specification".
fn check_array_size(plan: &Plan) -> Result<()> {
    let Some(&highest) = plan.indices.last() else {
        return Ok(());
    };
    let output = run_slurm("scontrol", &["show", "config"])?;
    let config = String::from_utf8_lossy(&output.stdout);
    match max_array_size(&config) {
        Some(max) if highest >= max => Err(usage(
            "--shards",
            format!(
                "{} shards need array task ids up to {highest}, but this cluster's \
                 MaxArraySize is {max}: use at most {max} shards (each can hold more points)",
                plan.shards
            ),
        )),
        _ => Ok(()),
    }
}

/// `MaxArraySize` from `scontrol show config` output.
fn max_array_size(config: &str) -> Option<u32> {
    config.lines().find_map(|line| {
        let (key, value) = line.split_once('=')?;
        (key.trim() == "MaxArraySize").then(|| value.trim().parse().ok())?
    })
}

/// Runs a Slurm client command; a missing command says where `--submit` works.
fn run_slurm<S: AsRef<std::ffi::OsStr>>(program: &str, args: &[S]) -> Result<Output> {
    Command::new(program).args(args).output().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow::anyhow!(
                "{program} not found on PATH: run `bbi slurm --submit` where Slurm is \
                 installed (a login node), or drop --submit to only write the scripts"
            )
        } else {
            anyhow::Error::new(e).context(format!("running {program}"))
        }
    })
}

/// Runs `sbatch --parsable [extra] script` and returns the job id.
fn sbatch(extra: &[String], script: &Path) -> Result<String> {
    let mut args: Vec<&std::ffi::OsStr> = vec!["--parsable".as_ref()];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    args.push(script.as_os_str());
    let output = run_slurm("sbatch", &args)?;
    if !output.status.success() {
        bail!(
            "sbatch {} failed ({}): {}",
            script.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    // --parsable prints "jobid" or "jobid;cluster".
    let stdout = String::from_utf8_lossy(&output.stdout);
    let id = stdout.trim().split(';').next().unwrap_or_default();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        bail!("sbatch {}: unexpected output {stdout:?}", script.display());
    }
    Ok(id.to_owned())
}

fn positive(argument: &str, value: u64) -> Result<u32> {
    match u32::try_from(value) {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(usage(
            argument,
            format!(
                "{value} is out of range: must be between 1 and {}",
                u32::MAX
            ),
        )),
    }
}

/// Makes sure no job of an earlier submission is still queued: merge jobs whose array
/// failed are cancelled (they would wait forever); anything else still running is an error.
pub fn settle_previous(log: &SubmissionLog, report: &mut String) -> Result<()> {
    let ids: Vec<&str> = log
        .submissions
        .iter()
        .flat_map(|s| {
            s.array_job
                .as_deref()
                .into_iter()
                .chain([s.merge_job.as_str()])
        })
        .collect();
    if ids.is_empty() {
        return Ok(());
    }
    let output = run_slurm(
        "squeue",
        &[
            "--noheader".to_owned(),
            "--format=%i|%T|%r".to_owned(),
            format!("--jobs={}", ids.join(",")),
        ],
    )?;
    let stderr = String::from_utf8_lossy(&output.stderr);
    let queued = if output.status.success() {
        parse_squeue(&String::from_utf8_lossy(&output.stdout))
    } else if stderr.contains("Invalid job id") {
        // Every job is finished and purged from the controller.
        Vec::new()
    } else {
        bail!("squeue failed ({}): {}", output.status, stderr.trim());
    };
    match classify(log, &queued) {
        Previous::Finished => Ok(()),
        Previous::CancelStaleMerges(stale) => {
            let output = run_slurm("scancel", &stale)?;
            if !output.status.success() {
                bail!(
                    "scancel {} failed ({}): {}",
                    stale.join(" "),
                    output.status,
                    String::from_utf8_lossy(&output.stderr).trim()
                );
            }
            let _ = writeln!(
                report,
                "cancelled merge job {} of the previous submission: its array did not succeed",
                stale.join(", ")
            );
            Ok(())
        }
        Previous::Active(jobs) => {
            let list: Vec<String> = jobs
                .iter()
                .map(|j| format!("{} {}", j.id, j.state))
                .collect();
            let bases: BTreeSet<&str> = jobs.iter().map(QueuedJob::base).collect();
            bail!(
                "the previous submission is still queued or running ({}); wait until it \
                 ends (squeue -j {}) or cancel it (scancel {}), then submit again",
                list.join(", "),
                bases.iter().copied().collect::<Vec<_>>().join(","),
                bases.iter().copied().collect::<Vec<_>>().join(" ")
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_array_size_from_the_config() {
        let config = "Configuration data as of 2026-12-13T14:50:00\n\
                      MailProg                = /bin/mail\n\
                      MaxArraySize            = 1001\n\
                      MaxJobCount             = 10000\n";
        assert_eq!(max_array_size(config), Some(1001));
        assert_eq!(max_array_size("MaxJobCount = 10000\n"), None);
    }

    #[test]
    fn counts_must_be_positive_u32() {
        assert_eq!(positive("--shards", 4).unwrap(), 4);
        assert!(positive("--shards", 0).is_err());
        assert!(positive("--shards", u64::from(u32::MAX) + 1).is_err());
    }
}
