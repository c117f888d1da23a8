//! End-to-end tests of `bbi sweep` and `bbi merge` on `sweeps/smoke.toml`: exit codes,
//! error messages, determinism across thread counts, shards + merge, and reading the
//! tables from outside with Python (pyarrow, polars or DuckDB).

// Skips must be visible in a plain `cargo test`.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use bbi_results::schema::{Table, col};
use bbi_results::{Manifest, RunRecord, shell_join};
use bbi_sweep::{Grid, ShardPlan, load_spec, table_fingerprint};

use crate::support::{SMOKE, bbi, command, path_str, run_ok, scratch, text};

/// Writes `file` with `contents` into `dir`; returns the file's path.
fn spec_file(dir: &Path, file: &str, contents: &str) -> PathBuf {
    let path = dir.join(file);
    std::fs::write(&path, contents).unwrap();
    path
}

/// Same dataset: ell, kernels and mc_spectra byte for byte, points up to `elapsed_s`.
fn assert_same(a: &Path, b: &Path) {
    for t in [Table::Ell, Table::Kernels, Table::McSpectra] {
        let fa = std::fs::read(a.join(t.file_name())).unwrap();
        let fb = std::fs::read(b.join(t.file_name())).unwrap();
        assert!(
            fa == fb,
            "{} differs between {} and {}",
            t.file_name(),
            a.display(),
            b.display()
        );
    }
    let fp = |d: &Path| table_fingerprint(&d.join("points.parquet"), &[col::ELAPSED_S]).unwrap();
    assert_eq!(fp(a), fp(b));
}

/// The runs recorded in `dir/sweep.json`.
fn runs(dir: &Path) -> Vec<RunRecord> {
    Manifest::read(dir).unwrap().unwrap().runs
}

/// The element of the JSON array `list` whose `key` is `value`.
fn find<'a>(list: &'a serde_json::Value, key: &str, value: &str) -> &'a serde_json::Value {
    let items = list.as_array().unwrap();
    items
        .iter()
        .find(|x| x[key] == value)
        .unwrap_or_else(|| panic!("no {key} = {value} in {list}"))
}

#[test]
fn dry_run_prints_count_cost_and_first_rows() {
    let out = run_ok(&["sweep", SMOKE, "--dry-run"]);
    let s = text(&out.stdout);
    assert!(s.contains("sweep smoke: 32 points"), "{s}");
    assert!(s.contains("estimated cost:"), "{s}");
    assert_scaled_by_a_timed_factor(&s);
    assert!(
        s.contains("point 0: bandwidth=0.1 bandpass=gaussian n_subbands=1 fwhm_deg=10"),
        "{s}"
    );
    let shard = run_ok(&["sweep", SMOKE, "--dry-run", "--shard", "1/4"]);
    let n = shard_sizes(4)[1];
    let want = format!("{n} points in shard 1/4 of 32");
    assert!(
        text(&shard.stdout).contains(&want),
        "{}",
        text(&shard.stdout)
    );
}

/// A dry run with MC or exact points (`out`) scales the cost model by a timed calibration
/// run and says by how much.
fn assert_scaled_by_a_timed_factor(out: &str) {
    let note = out
        .split("the cost model's ")
        .nth(1)
        .unwrap_or_else(|| panic!("no calibration note in {out}"));
    let factor: f64 = note
        .split(" × ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .unwrap_or_else(|| panic!("no scale factor in {out}"))
        .parse()
        .unwrap();
    assert!(factor.is_finite() && factor > 0.0, "{out}");
}

/// A dry run of analytic points only prints the model's estimate unscaled: it times nothing.
#[test]
fn dry_run_of_analytic_points_only_prints_the_model_unscaled() {
    let dir = scratch("dry-run-analytic");
    let analytic = "name = \"analytic\"\nseed = 1\nstages = [\"analytic\"]\n\
                    ell = { linspace = [20, 300, 4] }\n[fixed]\nn_horns = 64\n";
    let spec = spec_file(&dir, "analytic.toml", analytic);
    let out = text(&run_ok(&["sweep", path_str(&spec), "--dry-run"]).stdout);
    assert!(out.contains("estimated cost:"), "{out}");
    assert!(!out.contains("cost model's"), "{out}");
}

/// Points per shard of the smoke sweep split `count` ways, from the library's plan.
fn shard_sizes(count: u64) -> Vec<u64> {
    let spec = load_spec(Path::new(SMOKE)).unwrap();
    let grid = Grid::new(&spec);
    let plan = ShardPlan::new(&spec, &grid, count);
    (0..count)
        .map(|i| (0..32).filter(|&id| plan.shard_of(id) == i).count() as u64)
        .collect()
}

#[test]
fn bad_spec_exits_2_with_file_line_key_value_and_range() {
    let dir = scratch("bad");
    let good = std::fs::read_to_string(SMOKE).unwrap();
    let bad = good.replace("n_subbands = [1, 3]", "n_subbands = [1, 300]");
    let spec = spec_file(&dir, "bad.toml", &bad);
    let out = bbi(&["sweep", path_str(&spec), "--out", path_str(&dir.join("o"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = text(&out.stderr);
    let line = good
        .lines()
        .position(|l| l.starts_with("n_subbands = [1, 3]"))
        .unwrap()
        + 1;
    let want = format!(
        "{}:{line}:18: axes.n_subbands = 300: out of range; allowed: integers in [1, 64]",
        spec.display()
    );
    assert!(err.contains(&want), "{err}\nwanted {want}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!dir.join("o").exists());
    let missing = bbi(&["sweep", "/nonexistent/spec.toml", "--dry-run"]);
    assert_eq!(missing.status.code(), Some(2));
    let shard = bbi(&["sweep", SMOKE, "--shard", "4/4", "--dry-run"]);
    assert_eq!(shard.status.code(), Some(2));
}

#[test]
fn threads_do_not_change_the_results_and_python_reads_them() {
    let (a, b) = (scratch("threads1"), scratch("threads2"));
    let out = run_ok(&["sweep", SMOKE, "--threads", "1", "--out", path_str(&a)]);
    assert!(text(&out.stdout).contains("32 points (32 run, 0 resumed)"));
    run_ok(&[
        "sweep",
        SMOKE,
        "--threads",
        "2",
        "--quiet",
        "--out",
        path_str(&b),
    ]);
    assert_same(&a, &b);
    // A completed folder: plain rerun refused (exit 2), --resume has nothing to do.
    let again = bbi(&["sweep", SMOKE, "--out", path_str(&a)]);
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again.stderr).contains("--resume"));
    let resumed = run_ok(&["sweep", SMOKE, "--resume", "--out", path_str(&a)]);
    assert!(text(&resumed.stdout).contains("(0 run, 32 resumed)"));
    // The first run and the resume are recorded, with the binary's own command line.
    let r = runs(&a);
    assert_eq!(r.len(), 2, "{r:?}");
    let first_args = shell_join(["sweep", SMOKE, "--threads", "1", "--out", path_str(&a)]);
    assert!(r[0].command_line.ends_with(&first_args), "{r:?}");
    assert!(
        r[1].command_line
            .ends_with(&format!("--resume --out {}", path_str(&a)))
    );
    assert_eq!((r[0].threads, r[0].points_run, r[1].points_run), (1, 32, 0));
    assert!(r[1].threads >= 1 && r.iter().all(|x| x.shard.is_none() && !x.interrupted));
    assert!(r[0].started_at <= r[1].started_at && r[0].started_at.ends_with('Z'));
    // A changed spec is not resumed.
    let changed = a.join("changed.toml");
    let spec = std::fs::read_to_string(SMOKE)
        .unwrap()
        .replace("seed = 7", "seed = 8");
    std::fs::write(&changed, spec).unwrap();
    let refused = bbi(&[
        "sweep",
        path_str(&changed),
        "--resume",
        "--out",
        path_str(&a),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        text(&refused.stderr).contains("spec changed"),
        "{}",
        text(&refused.stderr)
    );
    python_reads(&a);
}

/// A visible skip; CI sets `BBI_REQUIRE_PYTHON=1` so that it fails instead.
fn skip_python(why: &str) {
    assert!(
        std::env::var("BBI_REQUIRE_PYTHON").as_deref() != Ok("1"),
        "BBI_REQUIRE_PYTHON=1 but the Python readers cannot run: {why}"
    );
    // Written to the real stderr: libtest captures eprintln! of passing tests.
    let _ = writeln!(std::io::stderr(), "SKIPPED python readers: {why}");
}

/// Reads the smoke tables in the folder `sys.argv[1]` with whichever of pyarrow, polars,
/// DuckDB is installed and checks column types, the provenance metadata and κ1 against
/// its closed form (Gaussian band: κ1² = 1 + Ω (b/√2π)² ℓ²/2π); exits 77 when none is.
const PYTHON_READERS: &str = r#"
import math, sys, json
d = sys.argv[1]
def kappa1(fwhm_deg, b, ell):
    sigma = math.radians(fwhm_deg) / math.sqrt(8 * math.log(2))
    omega = 2 * math.pi * sigma ** 2
    return math.sqrt(1 + omega * (b / math.sqrt(2 * math.pi)) ** 2 * ell ** 2 / (2 * math.pi))
want = kappa1(10.0, 0.1, 20.0)
ran = []
try:
    import pyarrow.parquet as pq
    t = pq.read_table(d + "/points.parquet")
    types = {f.name: str(f.type) for f in t.schema}
    assert types["point_id"] == "uint64" and types["bandwidth"] == "double", types
    assert types["bandpass"] == "string" and types["n_subbands"] == "int64", types
    assert types["mc_run"] == "bool" and types["leakage"] == "double", types
    assert t.num_rows == 32
    assert t.schema.metadata[b"bbi.table"] == b"points", t.schema.metadata
    meta = pq.read_metadata(d + "/ell.parquet").metadata
    assert meta[b"bbi.schema_version"] == b"2", meta
    assert meta[b"bbi.git_sha"] == b"e2e-test-sha", meta
    assert json.loads(meta[b"bbi.spec"])["name"] == "smoke"
    ell = pq.read_table(d + "/ell.parquet").to_pylist()
    row = [r for r in ell if r["point_id"] == 0 and r["ell"] == 20.0][0]
    assert abs(row["kappa1"] / want - 1) < 1e-9, (row, want)
    assert len(ell) == 256
    mc = pq.read_table(d + "/mc_spectra.parquet")
    assert set(mc.column("spectrum").to_pylist()) == {"TT", "EE", "BB"}
    ex = pq.read_table(d + "/exact_spectra.parquet")
    ex_types = {f.name: str(f.type) for f in ex.schema}
    assert ex_types["n_classes"] == "int64" and ex_types["cl_rec_bb"] == "double", ex_types
    exact_points = set(ex.column("point_id").to_pylist())
    flagged = {r["point_id"] for r in t.to_pylist() if r["exact_run"]}
    assert exact_points == flagged and len(flagged) == 4, (exact_points, flagged)
    ran.append("pyarrow")
except ImportError:
    pass
try:
    import duckdb
    [(got,)] = duckdb.sql(f"select kappa1 from '{d}/ell.parquet' where point_id = 0 and ell = 20").fetchall()
    assert abs(got / want - 1) < 1e-9
    types = {r[0]: r[1] for r in duckdb.sql(f"describe select * from '{d}/points.parquet'").fetchall()}
    assert types["point_id"] == "UBIGINT" and types["bandwidth"] == "DOUBLE", types
    assert types["bandpass"] == "VARCHAR" and types["mc_run"] == "BOOLEAN", types
    meta = dict(duckdb.sql(f"select key::varchar, value::varchar from parquet_kv_metadata('{d}/ell.parquet')").fetchall())
    assert meta["bbi.schema_version"] == "2", meta
    [(n,)] = duckdb.sql(f"select count(*) from '{d}/points.parquet' join '{d}/ell.parquet' using (point_id)").fetchall()
    assert n == 256
    ran.append("duckdb")
except ImportError:
    pass
try:
    import polars as pl
    df = pl.read_parquet(d + "/ell.parquet")
    got = df.filter((pl.col("point_id") == 0) & (pl.col("ell") == 20.0))["kappa1"][0]
    assert abs(got / want - 1) < 1e-9
    schema = pl.read_parquet_schema(d + "/points.parquet")
    assert schema["point_id"] == pl.UInt64 and schema["n_subbands"] == pl.Int64, schema
    assert schema["bandpass"] == pl.String and schema["mc_run"] == pl.Boolean, schema
    ran.append("polars")
except ImportError:
    pass
print("readers ok:", " ".join(ran))
sys.exit(0 if ran else 77)
"#;

/// Runs [`PYTHON_READERS`] on the smoke tables in `dir`; skips (visibly) without Python or
/// without any of its readers.
fn python_reads(dir: &Path) {
    let out = match Command::new("python3")
        .arg("-c")
        .arg(PYTHON_READERS)
        .arg(dir)
        .output()
    {
        Ok(o) => o,
        Err(e) => return skip_python(&format!("python3 not available ({e})")),
    };
    if out.status.code() == Some(77) {
        return skip_python(
            "none of pyarrow, polars, duckdb is installed (`pip install pyarrow polars duckdb`)",
        );
    }
    assert!(
        out.status.success(),
        "python reader failed:\n{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    let said = text(&out.stdout);
    assert!(said.contains("readers ok: "), "{said}");
    eprintln!("python {}", said.trim());
}

#[test]
fn shards_merge_into_the_single_run() {
    let base = scratch("shards");
    let single = base.join("single");
    run_ok(&["sweep", SMOKE, "--quiet", "--out", path_str(&single)]);
    let shard_dirs: Vec<String> = (0..3)
        .map(|i| path_str(&base.join(format!("shards/{i}"))).to_owned())
        .collect();
    for (i, d) in shard_dirs.iter().enumerate() {
        let shard = format!("{i}/3");
        run_ok(&[
            "sweep", SMOKE, "--quiet", "--shard", &shard, "--out", d, "--resume",
        ]);
    }
    let merged = base.join("merged");
    let mut args = vec!["merge"];
    args.extend(shard_dirs.iter().map(String::as_str));
    args.extend(["--out", path_str(&merged)]);
    let out = run_ok(&args);
    assert!(text(&out.stdout).contains("merged 3 folders: 32 points"));
    assert_same(&single, &merged);
    // The merged folder lists the shards' runs, and its report shows them.
    let shards: Vec<String> = runs(&merged)
        .into_iter()
        .map(|r| format!("{} {}", r.shard.unwrap_or_default(), r.points_run))
        .collect();
    let sizes = shard_sizes(3);
    assert_eq!(sizes.iter().sum::<u64>(), 32);
    let expected: Vec<String> = sizes
        .iter()
        .enumerate()
        .map(|(i, n)| format!("{i}/3 {n}"))
        .collect();
    assert_eq!(shards, expected);
    let report = base.join("report");
    run_ok(&[
        "report",
        path_str(&merged),
        "--out",
        path_str(&report),
        "--dump-context",
    ]);
    let ctx: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("context.json")).unwrap())
            .unwrap();
    let prov = find(&ctx["sections"], "id", "provenance");
    let table = find(&prov["tables"], "caption", "Sweep runs (from sweep.json)");
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3, "{table}");
    let mut shown: Vec<String> = rows
        .iter()
        .map(|row| format!("{} {}", row[0].as_str().unwrap(), row[6].as_str().unwrap()))
        .collect();
    shown.sort();
    assert_eq!(shown, expected);
    assert!(
        rows.iter()
            .all(|row| row[3].as_str().unwrap().contains(" --shard "))
    );
    let missing = bbi(&[
        "merge",
        &shard_dirs[0],
        &shard_dirs[2],
        "--out",
        path_str(&base.join("m2")),
    ]);
    assert_eq!(missing.status.code(), Some(2));
    let err = text(&missing.stderr);
    let want = format!(
        "{} of 32 points are missing (from shard 1 of 3): ids ",
        sizes[1]
    );
    assert!(err.contains(&want), "{err}");
}

#[test]
fn failed_points_exit_3_with_a_summary() {
    let dir = scratch("failing");
    let spec = spec_file(
        &dir,
        "fail.toml",
        "name = \"fail\"\nstages = [\"analytic\", \"mc\"]\nell = [100]\n[fixed]\nn_horns = 4\n\
         n_maps = 2\nn_freq = 8\n[axes]\nn_phases = [2, 6]\n",
    );
    let out = bbi(&["sweep", path_str(&spec), "--out", path_str(&dir.join("o"))]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("1 point(s) failed:"), "{err}");
    assert!(err.contains("1 x mc: singular design matrix"), "{err}");
    assert!(dir.join("o/points.parquet").exists());
}

#[test]
fn sigterm_keeps_completed_points_and_resume_finishes() {
    let dir = scratch("sigterm");
    // 40 small MC points (~0.05-0.1 s each in a debug build) on one thread.
    let spec = spec_file(
        &dir,
        "slow.toml",
        "name = \"slow\"\nstages = [\"mc\"]\nrow_group_points = 4\n[fixed]\nn_horns = 9\n\
         n_maps = 4\nn_freq = 8\n[axes]\nbandwidth = { linspace = [0.05, 0.4, 20] }\n\
         phase_law = [\"constant\", \"linear\"]\n",
    );
    let out = dir.join("o");
    let (spec_s, out_s) = (path_str(&spec), path_str(&out));
    let child = command()
        .args(["sweep", spec_s, "--threads", "1", "--quiet", "--out", out_s])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first completed batch, then ask the run to stop.
    let parts = out.join(".parts");
    let t0 = std::time::Instant::now();
    while !std::fs::read_dir(&parts).is_ok_and(|mut d| {
        d.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().starts_with("part-")))
    }) {
        assert!(t0.elapsed().as_secs() < 60, "no batch completed");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let stopped = child.wait_with_output().unwrap();
    let err = text(&stopped.stderr);
    if stopped.status.code() == Some(0) {
        eprintln!("the run finished before the signal arrived; nothing to resume");
        return;
    }
    assert_eq!(stopped.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(
        !out.join("points.parquet").exists(),
        "no final table after an interrupt"
    );
    let resumed = run_ok(&["sweep", spec_s, "--resume", "--out", out_s]);
    let s = text(&resumed.stdout);
    assert!(s.contains("sweep slow: 40 points"), "{s}");
    assert!(!s.contains(" 0 resumed"), "{s}");
    assert!(!parts.exists());
    // The interrupted run is recorded with the points it kept; the resume ran the rest.
    let r = runs(&out);
    let did: Vec<(bool, u64)> = r.iter().map(|x| (x.interrupted, x.points_run)).collect();
    assert_eq!(did.len(), 2, "{r:?}");
    assert_eq!(
        (did[0].0, did[1].0, did[0].1 + did[1].1),
        (true, false, 40),
        "{r:?}"
    );
    assert!(did[0].1 > 0, "{r:?}");
    let reference = dir.join("ref");
    run_ok(&["sweep", spec_s, "--quiet", "--out", path_str(&reference)]);
    assert_same(&reference, &out);
}

/// `bbi.git_sha` of the tables in `dir`.
fn recorded_git_sha(dir: &Path) -> Option<String> {
    let file = std::fs::File::open(dir.join("points.parquet")).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let kv = reader.metadata().file_metadata().key_value_metadata()?;
    kv.iter()
        .find(|x| x.key == "bbi.git_sha")
        .and_then(|x| x.value.clone())
}

#[test]
fn git_sha_is_the_commit_the_binary_was_built_from() {
    // An empty shard: the tables are written without computing a point.
    let dir = scratch("git-sha");
    let built = dir.join("built");
    // No git at run time (empty PATH, outside the checkout): the commit is still known.
    let o = Command::new(crate::support::BBI)
        .args(["sweep", SMOKE, "--shard", "40/64", "--quiet", "--out"])
        .arg(&built)
        .env_remove("BBI_GIT_SHA")
        .env("PATH", "")
        .current_dir(&*dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let head = Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| text(&o.stdout).trim().to_owned());
    let sha = recorded_git_sha(&built);
    let manifest = Manifest::read(&built).unwrap().unwrap();
    assert_eq!(manifest.git_sha, sha);
    match head {
        Some(head) => {
            let sha = sha.expect("bbi.git_sha is recorded");
            assert!(
                sha == head || sha == format!("{head}-dirty"),
                "{sha} is not HEAD ({head})"
            );
        }
        None => eprintln!("SKIPPED: git_sha value check (no git repository at test time)"),
    }
    // BBI_GIT_SHA overrides the embedded commit.
    let fixed = dir.join("fixed");
    run_ok(&[
        "sweep",
        SMOKE,
        "--shard",
        "40/64",
        "--quiet",
        "--out",
        path_str(&fixed),
    ]);
    assert_eq!(recorded_git_sha(&fixed).as_deref(), Some("e2e-test-sha"));
}
