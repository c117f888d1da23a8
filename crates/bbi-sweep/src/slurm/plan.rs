//! Generation of the two sbatch scripts of `bbi slurm`: pure functions of a [`Plan`].
//!
//! The scripts are self-contained (absolute paths to the binary, the spec and the results
//! folder) so that they run from any working directory, and a user can submit them by hand
//! with the commands [`submit_commands`] prints.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use bbi_results::{LOCK_FILE, ResultsDir, shell_quote};

/// Everything the scripts depend on; all paths absolute.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    /// The `bbi` executable the jobs run.
    pub bbi: PathBuf,
    /// The sweep specification.
    pub spec: PathBuf,
    /// The sweep's name (the spec's `name` key), used in job names.
    pub name: String,
    /// Results folder: shards go to `shards/<i>`, the merged tables to the folder itself.
    pub results: PathBuf,
    /// Number of shards N of the sweep (`--shard i/N`).
    pub shards: u32,
    /// The shard indices this submission runs (all of `0..N`, or the missing ones).
    pub indices: Vec<u32>,
    /// Slurm resources shared by both jobs.
    pub resources: Resources,
    /// At most this many array tasks run at once (`%K`).
    pub array_parallelism: Option<u32>,
}

/// Slurm resource requests, already validated (see the `checked_*` functions).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resources {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time`, `[D-]HH:MM:SS`.
    pub time: Option<String>,
    /// `--cpus-per-task`; also the sweep's `--threads`.
    pub cpus_per_task: u32,
    /// `--mem`, e.g. `4G`.
    pub mem: Option<String>,
}

impl Plan {
    /// Folder of the per-shard outputs.
    pub fn shards_dir(&self) -> PathBuf {
        ResultsDir::new(&self.results).shards()
    }

    /// Output folder of shard `i`.
    pub fn shard_dir(&self, i: u32) -> PathBuf {
        ResultsDir::new(&self.results).shard(u64::from(i))
    }

    /// Folder of the scripts and the job logs.
    pub fn slurm_dir(&self) -> PathBuf {
        ResultsDir::new(&self.results).slurm()
    }

    /// Path of the job-array script.
    pub fn array_script_path(&self) -> PathBuf {
        self.slurm_dir().join("sweep.sbatch")
    }

    /// Path of the merge-and-report script.
    pub fn merge_script_path(&self) -> PathBuf {
        self.slurm_dir().join("merge.sbatch")
    }

    /// Folder of the rendered report.
    pub fn report_dir(&self) -> PathBuf {
        ResultsDir::new(&self.results).slurm_report()
    }
}

/// Compact Slurm `--array` value: consecutive runs become ranges, `%K` limits parallelism.
///
/// `[0, 1, 2, 3]` → `0-3`, `[1, 3]` → `1,3`, `[0, 1, 2, 5, 6]` with K = 2 → `0-2,5-6%2`.
/// `indices` must be sorted, without duplicates, and not empty.
pub fn array_spec(indices: &[u32], parallelism: Option<u32>) -> String {
    assert!(!indices.is_empty(), "a job array needs at least one index");
    let mut parts = Vec::new();
    let mut start = indices[0];
    let mut end = start;
    for &i in &indices[1..] {
        assert!(i > end, "array indices must be sorted and distinct");
        if i == end + 1 {
            end = i;
        } else {
            parts.push(range_text(start, end));
            start = i;
            end = i;
        }
    }
    parts.push(range_text(start, end));
    let mut spec = parts.join(",");
    if let Some(k) = parallelism {
        let _ = write!(spec, "%{k}");
    }
    spec
}

fn range_text(start: u32, end: u32) -> String {
    if start == end {
        start.to_string()
    } else {
        format!("{start}-{end}")
    }
}

fn quoted(path: &Path) -> String {
    shell_quote(&path.to_string_lossy())
}

/// `#SBATCH` lines shared by both scripts.
fn resource_lines(out: &mut String, resources: &Resources) {
    let _ = writeln!(out, "#SBATCH --cpus-per-task={}", resources.cpus_per_task);
    if let Some(p) = &resources.partition {
        let _ = writeln!(out, "#SBATCH --partition={p}");
    }
    if let Some(t) = &resources.time {
        let _ = writeln!(out, "#SBATCH --time={t}");
    }
    if let Some(m) = &resources.mem {
        let _ = writeln!(out, "#SBATCH --mem={m}");
    }
}

fn header(out: &mut String, plan: &Plan, what: &str) {
    let _ = writeln!(out, "#!/bin/bash");
    let _ = writeln!(
        out,
        "# {what} of sweep \"{}\" in {} shards; written by bbi slurm {}.",
        plan.name,
        plan.shards,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(out, "# Spec: {}", plan.spec.display());
}

/// Runs `command` so that its exit code 3 (finished, some points failed) counts as
/// success: the failed points are written with `status = "failed"` and rerunning would
/// fail them again, so the job goes on and the merge and the report show them. Any other
/// non-zero code ends the script with that code. Works with and without `set -e`.
fn failed_points_are_kept(out: &mut String, command: &str, what: &str) {
    let _ = writeln!(out, "status=0");
    let _ = writeln!(out, "{command} || status=$?");
    let _ = writeln!(out, "if [ \"$status\" -eq 3 ]; then");
    let _ = writeln!(
        out,
        "    echo \"bbi slurm: {what} has failed points (kept with status=failed)\" >&2"
    );
    let _ = writeln!(out, "elif [ \"$status\" -ne 0 ]; then");
    let _ = writeln!(out, "    exit \"$status\"");
    let _ = writeln!(out, "fi");
}

/// The job-array script: task i runs `bbi sweep SPEC --shard i/N --out <results>/shards/i
/// --resume`. Seeds come from the spec and each point's parameters, never from Slurm ids.
///
/// A sweep that finished with failed points (exit code 3) succeeds (see
/// `failed_points_are_kept`).
pub fn array_script(plan: &Plan) -> String {
    let mut s = String::new();
    header(&mut s, plan, "Slurm job array");
    let _ = writeln!(s, "#SBATCH --job-name=bbi-{}", plan.name);
    let _ = writeln!(
        s,
        "#SBATCH --array={}",
        array_spec(&plan.indices, plan.array_parallelism)
    );
    let _ = writeln!(
        s,
        "#SBATCH --output={}/sweep-%A_%a.out",
        plan.slurm_dir().display()
    );
    resource_lines(&mut s, &plan.resources);
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(
        s,
        "i=${{SLURM_ARRAY_TASK_ID:?run this script with sbatch as a job array}}"
    );
    // This task is the shard folder's only writer: `bbi slurm` submits again only after
    // every job of the previous submission has left the queue, so a lock found here was
    // left by a task killed on another node (time limit, node failure), whose process
    // cannot be checked from this one.
    let _ = writeln!(s, "rm -f {}/\"$i\"/{LOCK_FILE}", quoted(&plan.shards_dir()));
    let sweep = format!(
        "{} sweep {} --shard \"$i/{}\" --out {}/\"$i\" --resume --quiet --threads {}",
        quoted(&plan.bbi),
        quoted(&plan.spec),
        plan.shards,
        quoted(&plan.shards_dir()),
        plan.resources.cpus_per_task
    );
    failed_points_are_kept(&mut s, &sweep, "shard $i");
    s
}

/// The merge-and-report script, submitted with `--dependency=afterok:<array job>`:
/// `bbi merge` of all N shard folders into the results folder, then `bbi report`. Failed
/// points (merge exit code 3) do not stop the report.
pub fn merge_script(plan: &Plan) -> String {
    let mut s = String::new();
    header(&mut s, plan, "Merge and report");
    let _ = writeln!(
        s,
        "# Submit after the array: sbatch --dependency=afterok:<array job id> {}",
        plan.merge_script_path().display()
    );
    let _ = writeln!(s, "#SBATCH --job-name=bbi-{}-merge", plan.name);
    let _ = writeln!(
        s,
        "#SBATCH --output={}/merge-%j.out",
        plan.slurm_dir().display()
    );
    resource_lines(&mut s, &plan.resources);
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "shards={}", quoted(&plan.shards_dir()));
    let shard_args: Vec<String> = (0..plan.shards)
        .map(|i| format!("\"$shards\"/{i}"))
        .collect();
    let merge = format!(
        "{} merge {} --out {}",
        quoted(&plan.bbi),
        shard_args.join(" "),
        quoted(&plan.results)
    );
    // Exit code 3: the merged dataset holds failed points; the report shows them.
    failed_points_are_kept(&mut s, &merge, "the merged sweep");
    let _ = writeln!(
        s,
        "{} report {} --out {}",
        quoted(&plan.bbi),
        quoted(&plan.results),
        quoted(&plan.report_dir())
    );
    s
}

/// The shell commands that submit the two scripts by hand (what `--submit` does).
pub fn submit_commands(plan: &Plan) -> String {
    format!(
        "array=$(sbatch --parsable {})\nsbatch --dependency=afterok:\"${{array%%;*}}\" {}\n",
        quoted(&plan.array_script_path()),
        quoted(&plan.merge_script_path())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan {
            bbi: PathBuf::from("/opt/bbi/bin/bbi"),
            spec: PathBuf::from("/home/u/my sweeps/smoke.toml"),
            name: "smoke".into(),
            results: PathBuf::from("/scratch/results/smoke"),
            shards: 4,
            indices: vec![0, 1, 2, 3],
            resources: Resources {
                partition: Some("cpu".into()),
                time: Some("01:30:00".into()),
                cpus_per_task: 8,
                mem: Some("4G".into()),
            },
            array_parallelism: Some(2),
        }
    }

    fn lines_starting<'a>(script: &'a str, prefix: &str) -> Vec<&'a str> {
        script.lines().filter(|l| l.starts_with(prefix)).collect()
    }

    #[test]
    fn array_spec_compacts_runs() {
        assert_eq!(array_spec(&[0, 1, 2, 3], None), "0-3");
        assert_eq!(array_spec(&[0], None), "0");
        assert_eq!(array_spec(&[1, 3], Some(2)), "1,3%2");
        assert_eq!(array_spec(&[0, 1, 2, 5, 6, 9], Some(4)), "0-2,5-6,9%4");
    }

    #[test]
    #[should_panic(expected = "sorted")]
    fn array_spec_rejects_unsorted() {
        let _ = array_spec(&[2, 1], None);
    }

    #[test]
    fn quoting_is_minimal_and_safe() {
        assert_eq!(shell_quote("/usr/bin/bbi"), "/usr/bin/bbi");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
        assert_eq!(shell_quote(""), "''");
    }

    #[test]
    fn array_script_runs_one_resumable_shard_per_task() {
        let s = array_script(&plan());
        assert!(s.starts_with("#!/bin/bash\n"));
        assert_eq!(
            lines_starting(&s, "#SBATCH"),
            [
                "#SBATCH --job-name=bbi-smoke",
                "#SBATCH --array=0-3%2",
                "#SBATCH --output=/scratch/results/smoke/slurm/sweep-%A_%a.out",
                "#SBATCH --cpus-per-task=8",
                "#SBATCH --partition=cpu",
                "#SBATCH --time=01:30:00",
                "#SBATCH --mem=4G",
            ]
        );
        assert!(s.contains("rm -f /scratch/results/smoke/shards/\"$i\"/.lock\n"));
        assert!(s.contains(
            "/opt/bbi/bin/bbi sweep '/home/u/my sweeps/smoke.toml' --shard \"$i/4\" \
             --out /scratch/results/smoke/shards/\"$i\" --resume --quiet --threads 8 \
             || status=$?\n"
        ));
        // No #SBATCH directive may follow a command: sbatch stops reading them there.
        let first_command = s
            .lines()
            .position(|l| !l.starts_with('#'))
            .expect("script has commands");
        assert!(
            s.lines()
                .skip(first_command)
                .all(|l| !l.starts_with("#SBATCH"))
        );
        // The seed never comes from Slurm: the only Slurm variable used is the task id.
        assert_eq!(s.matches("SLURM_").count(), 1);
    }

    #[test]
    fn resubmission_lists_only_the_given_indices() {
        let mut p = plan();
        p.indices = vec![1, 3];
        p.array_parallelism = None;
        let s = array_script(&p);
        assert_eq!(
            lines_starting(&s, "#SBATCH --array"),
            ["#SBATCH --array=1,3"]
        );
        // Shards keep their place in the N-way split.
        assert!(s.contains("--shard \"$i/4\""));
    }

    #[test]
    fn optional_resources_are_omitted() {
        let mut p = plan();
        p.resources = Resources {
            partition: None,
            time: None,
            cpus_per_task: 1,
            mem: None,
        };
        let s = merge_script(&p);
        assert_eq!(
            lines_starting(&s, "#SBATCH"),
            [
                "#SBATCH --job-name=bbi-smoke-merge",
                "#SBATCH --output=/scratch/results/smoke/slurm/merge-%j.out",
                "#SBATCH --cpus-per-task=1",
            ]
        );
    }

    #[test]
    fn merge_script_merges_every_shard_then_reports() {
        let s = merge_script(&plan());
        assert!(s.contains("shards=/scratch/results/smoke/shards\n"));
        assert!(s.contains(
            "/opt/bbi/bin/bbi merge \"$shards\"/0 \"$shards\"/1 \"$shards\"/2 \"$shards\"/3 \
             --out /scratch/results/smoke || status=$?\n"
        ));
        assert!(s.contains(
            "/opt/bbi/bin/bbi report /scratch/results/smoke --out /scratch/results/smoke/report\n"
        ));
        let merge_at = s.find("/bbi merge ").unwrap();
        let report_at = s.find("/bbi report ").unwrap();
        assert!(merge_at < report_at);
        assert!(s.contains("set -euo pipefail\n"));
    }

    /// Runs `script` with bash, `bbi` replaced by a stub that logs its subcommand and
    /// exits with `code` for `failing` (0 otherwise). Returns the exit code and the log.
    fn run_with_stub(
        name: &str,
        failing: &str,
        code: i32,
        script: fn(&Plan) -> String,
    ) -> (i32, String) {
        let dir = std::env::temp_dir().join(format!("bbi-slurm-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let stub = dir.join("bbi");
        let log = dir.join("log");
        std::fs::write(
            &stub,
            format!(
                "#!/bin/sh\necho \"$1\" >> {}\n[ \"$1\" = {failing} ] && exit {code}\nexit 0\n",
                log.display()
            ),
        )
        .unwrap();
        std::fs::set_permissions(&stub, std::os::unix::fs::PermissionsExt::from_mode(0o755))
            .unwrap();
        let mut p = plan();
        p.bbi.clone_from(&stub);
        p.results = dir.join("results");
        let path = dir.join("job.sbatch");
        std::fs::write(&path, script(&p)).unwrap();
        let status = std::process::Command::new("bash")
            .arg(&path)
            .env("SLURM_ARRAY_TASK_ID", "1")
            .status()
            .unwrap();
        let logged = std::fs::read_to_string(&log).unwrap_or_default();
        let _ = std::fs::remove_dir_all(&dir);
        (status.code().unwrap(), logged)
    }

    #[test]
    fn failed_points_do_not_fail_the_jobs_but_errors_do() {
        // Exit 3 of the merge (failed points): the report still runs, the job succeeds.
        assert_eq!(
            run_with_stub("m3", "merge", 3, merge_script),
            (0, "merge\nreport\n".into())
        );
        // Any other error stops the job with its code, before the report.
        assert_eq!(
            run_with_stub("m1", "merge", 1, merge_script),
            (1, "merge\n".into())
        );
        assert_eq!(
            run_with_stub("a3", "sweep", 3, array_script),
            (0, "sweep\n".into())
        );
        assert_eq!(
            run_with_stub("a2", "sweep", 2, array_script),
            (2, "sweep\n".into())
        );
    }

    #[test]
    fn submit_commands_chain_the_dependency() {
        assert_eq!(
            submit_commands(&plan()),
            "array=$(sbatch --parsable /scratch/results/smoke/slurm/sweep.sbatch)\n\
             sbatch --dependency=afterok:\"${array%%;*}\" /scratch/results/smoke/slurm/merge.sbatch\n"
        );
    }
}
