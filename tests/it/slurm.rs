//! `bbi slurm`: the dry run (no Slurm needed), and end to end on a real Slurm cluster
//! (`tests/slurm/start.sh` starts a single-node one): a 4-shard submission merges into
//! exactly the dataset of a single-machine `bbi sweep`, and a cancelled array task is
//! rerun, alone, by a re-submission.
//!
//! The Slurm tests are skipped with a visible message when `sbatch` is absent or no
//! controller answers, unless `BBI_REQUIRE_SLURM=1` (CI), which turns that into a failure.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::thread::sleep;
use std::time::{Duration, Instant};

use parquet::file::reader::{FileReader, SerializedFileReader};

use crate::support::{BBI, SMOKE, bbi, command, path_str, run_ok, scratch, text};

/// Bound on the wait for one submission (4 debug-build shards on 2 CPUs, then merge and
/// report; Slurm checks dependencies every few seconds).
const JOB_TIMEOUT: Duration = Duration::from_secs(5 * 60);
const TABLES: [&str; 4] = ["points", "ell", "kernels", "mc_spectra"];

#[test]
fn dry_run_writes_and_prints_self_contained_scripts() {
    let dir = scratch("dry-run");
    let out = dir.join("results");
    let o = bbi(&[
        "slurm",
        SMOKE,
        "--shards",
        "4",
        "--out",
        path_str(&out),
        "--array-parallelism",
        "2",
        "--time",
        "00:20:00",
        "--cpus-per-task",
        "2",
        "--mem",
        "2G",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    let array = fs::read_to_string(out.join("slurm/sweep.sbatch")).unwrap();
    let merge = fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    // Printed as written.
    assert!(
        stdout.contains(&array) && stdout.contains(&merge),
        "{stdout}"
    );
    assert!(stdout.contains("Dry run: nothing submitted"));
    assert!(!out.join("slurm/submissions.json").exists());

    assert!(array.contains("#SBATCH --array=0-3%2\n"));
    assert!(array.contains("#SBATCH --time=00:20:00\n#SBATCH --mem=2G\n"));
    assert!(array.contains(&format!(
        "#SBATCH --output={}/slurm/sweep-%A_%a.out\n",
        out.display()
    )));
    // Absolute paths: the jobs run from any working directory.
    let spec = fs::canonicalize(SMOKE).unwrap();
    assert!(array.contains(&format!(
        "{BBI} sweep {} --shard \"$i/4\" --out {}/shards/\"$i\" --resume --quiet --threads 2 || status=$?\n",
        spec.display(),
        out.display()
    )));
    assert!(merge.contains(&format!("{BBI} merge ")));
    // Failed points (exit code 3) do not stop the report.
    assert!(merge.contains(&format!(" --out {} || status=$?\n", out.display())));
    assert!(merge.contains("if [ \"$status\" -eq 3 ]; then\n"));
    assert!(merge.contains(&format!(
        "{BBI} report {} --out {}/report\n",
        out.display(),
        out.display()
    )));
    for script in ["sweep.sbatch", "merge.sbatch"] {
        let check = Command::new("bash")
            .arg("-n")
            .arg(out.join("slurm").join(script))
            .output()
            .unwrap();
        assert!(check.status.success(), "{script}: {}", text(&check.stderr));
    }
}

#[test]
fn dry_run_from_another_directory_uses_the_default_results_folder() {
    let cwd = scratch("default-out");
    let o = command()
        .current_dir(&cwd)
        .args(["slurm", SMOKE, "--shards", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    // results/<name of the spec>, relative to where bbi runs.
    let results = fs::read_dir(cwd.join("results"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let array = fs::read_to_string(results.join("slurm/sweep.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0\n"), "{array}");
    assert!(array.contains("--shard \"$i/1\""));
}

#[test]
fn bad_arguments_are_usage_errors() {
    let spec = SMOKE;
    let dir = scratch("usage");
    let out = path_str(&dir);
    let cases: &[(&[&str], &str)] = &[
        (&["--shards", "0"], "--shards"),
        (&["--shards", "2", "--time", "1:00"], "--time"),
        (&["--shards", "2", "--time", "00:61:00"], "--time"),
        (&["--shards", "2", "--mem", "1.5G"], "--mem"),
        (
            &["--shards", "2", "--cpus-per-task", "0"],
            "--cpus-per-task",
        ),
        (
            &["--shards", "2", "--array-parallelism", "0"],
            "--array-parallelism",
        ),
        (&["--shards", "2", "--partition", "a b"], "--partition"),
        (&["--shards", "2", "--out", "/tmp/with space"], "--out"),
    ];
    for (extra, argument) in cases {
        let mut args = vec!["slurm", spec];
        if !extra.contains(&"--out") {
            args.extend(["--out", out]);
        }
        args.extend_from_slice(extra);
        let o = bbi(&args);
        let stderr = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(o.stdout.is_empty(), "{extra:?} printed to stdout");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(argument), "{extra:?}: {stderr}");
    }
    let o = bbi(&["slurm", "/nonexistent/spec.toml", "--shards", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("/nonexistent/spec.toml"));
}

/// Runs `bbi sweep` of the smoke spec for shard `i/n` into `out/shards/<i>`.
fn run_shard(out: &Path, i: u32, n: u32) {
    run_ok(&[
        "sweep",
        SMOKE,
        "--shard",
        &format!("{i}/{n}"),
        "--out",
        path_str(&out.join("shards").join(i.to_string())),
        "--quiet",
    ]);
}

#[test]
fn a_shard_folder_of_another_split_is_refused() {
    let out = scratch("reshard");
    run_shard(&out, 0, 4);
    let o = bbi(&["slurm", SMOKE, "--shards", "3", "--out", path_str(&out)]);
    let stderr = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("shard 0/4 of another split"), "{stderr}");
    assert!(o.stdout.is_empty());
}

#[test]
fn complete_shards_are_left_out_of_the_array() {
    let out = scratch("partial");
    run_shard(&out, 0, 4);
    run_shard(&out, 2, 4);
    let o = bbi(&["slurm", SMOKE, "--shards", "4", "--out", path_str(&out)]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("2 of 4 shards complete"),
        "{}",
        text(&o.stdout)
    );
    let array = fs::read_to_string(out.join("slurm/sweep.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=1,3\n"), "{array}");
    // The merge still takes all four.
    let merge = fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    assert!(merge.contains("\"$shards\"/0 \"$shards\"/1 \"$shards\"/2 \"$shards\"/3 "));
}

// --- On a real Slurm ------------------------------------------------------------------

/// Whether the Slurm tests can run: `sbatch` is installed and a controller answers.
/// Panics instead when CI requires them (`BBI_REQUIRE_SLURM=1`).
fn slurm_available(test: &str) -> bool {
    let succeeds = |program: &str, arg: &str| {
        Command::new(program)
            .arg(arg)
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let missing = if !succeeds("sbatch", "--version") {
        "sbatch not found"
    } else if !succeeds("scontrol", "ping") {
        "sbatch found but no Slurm controller answers `scontrol ping`"
    } else {
        return true;
    };
    assert!(
        std::env::var("BBI_REQUIRE_SLURM").as_deref() != Ok("1"),
        "BBI_REQUIRE_SLURM=1 but {missing}: start the cluster with \
         `bash tests/slurm/start.sh` (as root)"
    );
    // Straight to the stderr handle: libtest captures `eprintln!` of passing tests,
    // and a skip must be visible in a plain `cargo test`.
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED: {test}: {missing} (start a local cluster with \
         `sudo bash tests/slurm/start.sh`, or set BBI_REQUIRE_SLURM=1 to make this fail)"
    );
    false
}

/// Ids printed by `bbi slurm --submit`: "array job <id>: ..." and "merge job <id>...".
fn job_ids(stdout: &str) -> (Option<String>, String) {
    let id_after = |prefix: &str| {
        stdout.lines().find_map(|l| {
            let rest = l.strip_prefix(prefix)?;
            Some(rest.split(|c: char| !c.is_ascii_digit()).next()?.to_owned())
        })
    };
    let merge = id_after("merge job ").unwrap_or_else(|| panic!("no merge job in {stdout}"));
    (id_after("array job "), merge)
}

fn submit(spec: &Path, out: &Path, extra: &[&str]) -> (Option<String>, String, String) {
    let mut args = vec![
        "slurm",
        path_str(spec),
        "--shards",
        "4",
        "--out",
        path_str(out),
        "--submit",
    ];
    args.extend_from_slice(extra);
    let o = bbi(&args);
    let stdout = text(&o.stdout);
    assert!(
        o.status.success(),
        "bbi slurm --submit: {}{stdout}",
        text(&o.stderr)
    );
    let (array, merge) = job_ids(&stdout);
    (array, merge, stdout)
}

/// `scontrol show job` fields of every task of `job` (one map per line of `-o` output).
fn job_fields(job: &str) -> Vec<Vec<(String, String)>> {
    let o = Command::new("scontrol")
        .args(["show", "job", "-o", job])
        .output()
        .unwrap();
    text(&o.stdout)
        .lines()
        .map(|l| {
            l.split_whitespace()
                .filter_map(|kv| kv.split_once('='))
                .map(|(k, v)| (k.to_owned(), v.to_owned()))
                .collect()
        })
        .collect()
}

fn field<'a>(fields: &'a [(String, String)], key: &str) -> &'a str {
    fields
        .iter()
        .find(|(k, _)| k == key)
        .map_or("", |(_, v)| v.as_str())
}

fn logs(out: &Path) -> String {
    let mut all = String::new();
    if let Ok(entries) = fs::read_dir(out.join("slurm")) {
        for e in entries.flatten() {
            if e.path().extension().is_some_and(|x| x == "out") {
                let _ = write!(
                    all,
                    "--- {}\n{}",
                    e.path().display(),
                    fs::read_to_string(e.path()).unwrap_or_default()
                );
            }
        }
    }
    all
}

/// Waits (bounded) until every task of `job` has ended; returns their final states.
fn wait_for(job: &str, out: &Path) -> Vec<String> {
    let start = Instant::now();
    loop {
        let tasks = job_fields(job);
        let states: Vec<String> = tasks
            .iter()
            .map(|t| field(t, "JobState").to_owned())
            .collect();
        let stuck = tasks
            .iter()
            .any(|t| field(t, "Reason") == "DependencyNeverSatisfied");
        let ended = !states.is_empty()
            && states.iter().all(|s| {
                !matches!(
                    s.as_str(),
                    "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" | "SUSPENDED" | "REQUEUED"
                )
            });
        if ended || stuck {
            return states;
        }
        assert!(
            start.elapsed() < JOB_TIMEOUT,
            "job {job} not finished after {JOB_TIMEOUT:?} (states {states:?})\n{}",
            logs(out)
        );
        sleep(Duration::from_millis(500));
    }
}

/// One table as text rows, in file order, without the wall-time column (`elapsed_s`),
/// plus the file's `bbi.spec_hash`. Floats print in shortest round-trip form, so equal
/// text means equal bits.
fn table(path: &Path) -> (Vec<String>, Option<String>) {
    let reader =
        SerializedFileReader::try_from(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let hash = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == "bbi.spec_hash"))
        .and_then(|k| k.value.clone());
    let rows = reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| {
            row.unwrap()
                .get_column_iter()
                .filter(|(name, _)| name.as_str() != "elapsed_s")
                .map(|(name, value)| format!("{name}={value}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    (rows, hash)
}

/// Runs the single-machine sweep of the smoke spec into `dir/single-machine`.
fn single_machine(dir: &Path) -> PathBuf {
    let out = dir.join("single-machine");
    run_ok(&["sweep", SMOKE, "--out", path_str(&out), "--quiet"]);
    out
}

/// The merged dataset in `merged` equals the single-machine run in `single`, table by
/// table, row for row.
fn assert_same_dataset(merged: &Path, single: &Path) {
    let mut compared = 0;
    for t in TABLES {
        let file = format!("{t}.parquet");
        let expected = single.join(&file);
        if !expected.exists() {
            assert!(
                !merged.join(&file).exists(),
                "{file} only in the merged dataset"
            );
            continue;
        }
        let (want, want_hash) = table(&expected);
        let (got, got_hash) = table(&merged.join(&file));
        assert!(!want.is_empty(), "{file} of the smoke sweep is empty");
        assert_eq!(got.len(), want.len(), "{file}: row count");
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(g, w, "{file}: row {i} differs");
        }
        assert_eq!(got_hash, want_hash, "{file}: bbi.spec_hash");
        compared += 1;
    }
    assert!(compared >= 3, "points, ell and kernels tables expected");
}

#[test]
fn sharded_sweep_on_slurm_equals_the_single_machine_run() {
    if !slurm_available("sharded_sweep_on_slurm_equals_the_single_machine_run") {
        return;
    }
    let dir = scratch("e2e");
    let out = dir.join("results");
    let (array, merge, stdout) = submit(Path::new(SMOKE), &out, &[]);
    let array = array.expect("array job submitted");
    assert!(
        stdout.contains(&format!("squeue -j {array},{merge}")),
        "{stdout}"
    );
    let states = wait_for(&merge, &out);
    assert_eq!(states, ["COMPLETED"], "merge job\n{}", logs(&out));
    let tasks = wait_for(&array, &out);
    assert_eq!(tasks, ["COMPLETED"; 4], "array tasks");
    assert_same_dataset(&out, &single_machine(&dir));
    assert!(
        out.join("report").is_dir(),
        "the merge job renders the report"
    );
}

#[test]
fn a_cancelled_task_is_rerun_alone_by_a_resubmission() {
    if !slurm_available("a_cancelled_task_is_rerun_alone_by_a_resubmission") {
        return;
    }
    let spec = Path::new(SMOKE);
    let dir = scratch("cancel");
    let out = dir.join("results");
    // At most two tasks at a time, so task 3 is still pending when it is cancelled.
    let (array, merge, _) = submit(spec, &out, &["--array-parallelism", "2"]);
    let array = array.expect("array job submitted");
    let cancel = Command::new("scancel")
        .arg(format!("{array}_3"))
        .status()
        .unwrap();
    assert!(cancel.success());
    wait_for(&array, &out);
    // Slurm may drop the record of a task cancelled before it started; the others ran.
    let mut ran: Vec<(String, String)> = job_fields(&array)
        .iter()
        .map(|t| {
            (
                field(t, "ArrayTaskId").to_owned(),
                field(t, "JobState").to_owned(),
            )
        })
        .filter(|(_, state)| state != "CANCELLED")
        .collect();
    ran.sort();
    let completed: Vec<(String, String)> = ["0", "1", "2"]
        .iter()
        .map(|i| ((*i).to_owned(), "COMPLETED".to_owned()))
        .collect();
    assert_eq!(ran, completed);
    assert!(!out.join("shards/3/points.parquet").exists());
    // afterok can never be satisfied now; the merge has not run.
    assert_eq!(wait_for(&merge, &out), ["PENDING"]);
    assert_eq!(
        field(&job_fields(&merge)[0], "Reason"),
        "DependencyNeverSatisfied"
    );
    assert!(!out.join("points.parquet").exists());

    let (again, merge_again, stdout) = submit(spec, &out, &["--array-parallelism", "1"]);
    assert!(stdout.contains("3 of 4 shards complete"), "{stdout}");
    assert!(
        stdout.contains(&format!("cancelled merge job {merge}")),
        "{stdout}"
    );
    assert!(
        fs::read_to_string(out.join("slurm/sweep.sbatch"))
            .unwrap()
            .contains("#SBATCH --array=3%1\n")
    );
    let again = again.expect("the missing shard is submitted");
    assert_eq!(
        wait_for(&merge_again, &out),
        ["COMPLETED"],
        "{}",
        logs(&out)
    );
    assert_eq!(wait_for(&again, &out), ["COMPLETED"]);
    let single = single_machine(&dir);
    assert_same_dataset(&out, &single);

    // Everything complete now: a further submission only merges again.
    let (none, merge_only, stdout) = submit(spec, &out, &[]);
    assert!(none.is_none(), "{stdout}");
    assert!(stdout.contains("All 4 shards"), "{stdout}");
    assert!(
        !out.join("slurm/sweep.sbatch").exists(),
        "stale array script kept"
    );
    assert_eq!(wait_for(&merge_only, &out), ["COMPLETED"], "{}", logs(&out));
    assert_same_dataset(&out, &single);
}

#[test]
fn more_shards_than_the_cluster_allows_are_refused_before_submitting() {
    if !slurm_available("more_shards_than_the_cluster_allows_are_refused_before_submitting") {
        return;
    }
    let config = Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .unwrap();
    let max: u32 = text(&config.stdout)
        .lines()
        .find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == "MaxArraySize").then(|| v.trim().parse().ok())?
        })
        .expect("MaxArraySize in scontrol show config");
    let dir = scratch("max-array");
    let spec = dir.join("wide.toml");
    fs::write(
        &spec,
        format!(
            "name = \"wide\"\nseed = 1\nstages = [\"analytic\"]\nell = [100]\n\n[fixed]\n\
             nu0_ghz = 90\n\n[axes]\nbandwidth = {{ linspace = [0.05, 0.4, {}] }}\n",
            max + 1
        ),
    )
    .unwrap();
    let shards = (max + 1).to_string();
    let out = dir.join("results");
    let o = bbi(&[
        "slurm",
        path_str(&spec),
        "--shards",
        &shards,
        "--out",
        path_str(&out),
        "--submit",
    ]);
    let stderr = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("MaxArraySize is {max}")),
        "{stderr}"
    );
    assert!(
        !out.join("slurm/submissions.json").exists(),
        "nothing submitted"
    );
}

#[test]
fn failed_points_still_merge_and_report() {
    if !slurm_available("failed_points_still_merge_and_report") {
        return;
    }
    let dir = scratch("e2e-failed");
    // Four points, one per shard; the two with N_φ = 2 fail: it leaves only 0 and π phase
    // differences, and the design matrix is singular.
    let spec = dir.join("fail.toml");
    fs::write(
        &spec,
        "name = \"fail\"\nstages = [\"analytic\", \"mc\"]\nell = [100, 200]\n[fixed]\n\
         n_horns = 4\nn_maps = 2\nn_freq = 8\n[axes]\nn_phases = [2, 6]\nbandwidth = [0.1, 0.25]\n",
    )
    .unwrap();
    let out = dir.join("results");
    let (array, merge, _) = submit(&spec, &out, &[]);
    let array = array.expect("array job submitted");
    let states = wait_for(&merge, &out);
    assert_eq!(states, ["COMPLETED"], "merge job\n{}", logs(&out));
    assert_eq!(wait_for(&array, &out), ["COMPLETED"; 4], "array tasks");
    let logged = logs(&out);
    assert!(
        logged.contains("bbi slurm: the merged sweep has failed points"),
        "{logged}"
    );
    assert!(
        out.join("report").is_dir(),
        "the report is rendered\n{logged}"
    );
    let (rows, _) = table(&out.join("points.parquet"));
    let count = |status: &str| {
        rows.iter()
            .filter(|r| r.contains(&format!("status=\"{status}\"")))
            .count()
    };
    assert_eq!(
        (rows.len(), count("failed"), count("ok")),
        (4, 2, 2),
        "{rows:?}"
    );
}
