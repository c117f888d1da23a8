//! End-to-end tests of `bbi sweep` and `bbi merge` on `sweeps/smoke.toml`: exit codes,
//! error messages, determinism across thread counts, shards + merge, and reading the
//! tables from outside with Python (pyarrow, polars or DuckDB).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bbi_sweep::schema::{Table, col};
use bbi_sweep::table_fingerprint;

const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml");

fn bbi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bbi"))
        .args(args)
        .env("BBI_GIT_SHA", "e2e-test-sha")
        .output()
        .expect("bbi runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bbi-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn run_ok(args: &[&str]) -> Output {
    let out = bbi(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: {}",
        text(&out.stderr)
    );
    out
}

/// Same dataset: ell, kernels and mc_spectra byte for byte, points up to `elapsed_s`.
fn assert_same(a: &Path, b: &Path) {
    for t in [Table::Ell, Table::Kernels, Table::McSpectra] {
        let fa = std::fs::read(a.join(t.file_name())).unwrap();
        let fb = std::fs::read(b.join(t.file_name())).unwrap();
        assert!(
            fa == fb,
            "{} differs between {a:?} and {b:?}",
            t.file_name()
        );
    }
    let fp = |d: &Path| table_fingerprint(&d.join("points.parquet"), &[col::ELAPSED_S]).unwrap();
    assert_eq!(fp(a), fp(b));
}

#[test]
fn dry_run_prints_count_cost_and_first_rows() {
    let out = run_ok(&["sweep", SMOKE, "--dry-run"]);
    let s = text(&out.stdout);
    assert!(s.contains("sweep smoke: 32 points"), "{s}");
    assert!(s.contains("estimated cost:"), "{s}");
    assert!(
        s.contains("point 0: bandwidth=0.1 bandpass=gaussian n_subbands=1 fwhm_deg=10"),
        "{s}"
    );
    let shard = run_ok(&["sweep", SMOKE, "--dry-run", "--shard", "1/4"]);
    assert!(text(&shard.stdout).contains("8 points in shard 1/4 of 32"));
}

#[test]
fn bad_spec_exits_2_with_file_line_key_value_and_range() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("bad.toml");
    let good = std::fs::read_to_string(SMOKE).unwrap();
    std::fs::write(
        &spec,
        good.replace("n_subbands = [1, 3]", "n_subbands = [1, 300]"),
    )
    .unwrap();
    let out = bbi(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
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
    let (a, b) = (tmp("threads1"), tmp("threads2"));
    let out = run_ok(&[
        "sweep",
        SMOKE,
        "--threads",
        "1",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(text(&out.stdout).contains("32 points (32 run, 0 resumed)"));
    run_ok(&[
        "sweep",
        SMOKE,
        "--threads",
        "2",
        "--quiet",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_same(&a, &b);
    // A completed folder: plain rerun refused (exit 2), --resume has nothing to do.
    let again = bbi(&["sweep", SMOKE, "--out", a.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again.stderr).contains("--resume"));
    let resumed = run_ok(&["sweep", SMOKE, "--resume", "--out", a.to_str().unwrap()]);
    assert!(text(&resumed.stdout).contains("(0 run, 32 resumed)"));
    // A changed spec is not resumed.
    let changed = a.join("changed.toml");
    let spec = std::fs::read_to_string(SMOKE)
        .unwrap()
        .replace("seed = 7", "seed = 8");
    std::fs::write(&changed, spec).unwrap();
    let refused = bbi(&[
        "sweep",
        changed.to_str().unwrap(),
        "--resume",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        text(&refused.stderr).contains("spec changed"),
        "{}",
        text(&refused.stderr)
    );
    python_reads(&a);
}

/// Reads the smoke tables with whichever of pyarrow, polars, DuckDB is installed and
/// checks column types, the provenance metadata and κ1 against its closed form
/// (Gaussian band: κ1² = 1 + Ω (b/√2π)² ℓ²/2π).
fn python_reads(dir: &Path) {
    const SCRIPT: &str = r#"
import math, sys, json
d = sys.argv[1]
def kappa1(fwhm_deg, b, ell):
    sigma = math.radians(fwhm_deg) / math.sqrt(8 * math.log(2))
    omega = 2 * math.pi * sigma ** 2
    return math.sqrt(1 + omega * (b / math.sqrt(2 * math.pi)) ** 2 * ell ** 2 / (2 * math.pi))
want = kappa1(10.0, 0.1, 20.0)
try:
    import pyarrow.parquet as pq
    t = pq.read_table(d + "/points.parquet")
    types = {f.name: str(f.type) for f in t.schema}
    assert types["point_id"] == "uint64" and types["bandwidth"] == "double", types
    assert types["bandpass"] == "string" and types["n_subbands"] == "int64", types
    assert types["mc_run"] == "bool" and types["leakage"] == "double", types
    assert t.num_rows == 32
    meta = pq.read_metadata(d + "/ell.parquet").metadata
    assert meta[b"bbi.schema_version"] == b"1", meta
    assert meta[b"bbi.git_sha"] == b"e2e-test-sha", meta
    spec = json.loads(meta[b"bbi.spec"])
    assert spec["name"] == "smoke"
    ell = pq.read_table(d + "/ell.parquet").to_pylist()
    row = [r for r in ell if r["point_id"] == 0 and r["ell"] == 20.0][0]
    assert abs(row["kappa1"] / want - 1) < 1e-9, (row, want)
    assert sum(1 for r in ell) == 256
    mc = pq.read_table(d + "/mc_spectra.parquet")
    assert set(mc.column("spectrum").to_pylist()) == {"TT", "EE", "BB"}
    print("pyarrow ok")
    sys.exit(0)
except ImportError:
    pass
try:
    import duckdb
    rel = duckdb.sql(f"select kappa1 from '{d}/ell.parquet' where point_id = 0 and ell = 20")
    (got,) = rel.fetchone()
    assert abs(got / want - 1) < 1e-9
    types = dict(duckdb.sql(f"describe select * from '{d}/points.parquet'").fetchall()[i][:2] for i in range(3))
    assert types["point_id"] == "UBIGINT" and types["bandwidth"] == "DOUBLE", types
    meta = dict(duckdb.sql(f"select key::varchar, value::varchar from parquet_kv_metadata('{d}/ell.parquet')").fetchall())
    assert meta["bbi.schema_version"] == "1", meta
    print("duckdb ok")
    sys.exit(0)
except ImportError:
    pass
try:
    import polars as pl
    df = pl.read_parquet(d + "/ell.parquet")
    got = df.filter((pl.col("point_id") == 0) & (pl.col("ell") == 20.0))["kappa1"][0]
    assert abs(got / want - 1) < 1e-9
    assert pl.read_parquet(d + "/points.parquet").schema["point_id"] == pl.UInt64
    print("polars ok")
    sys.exit(0)
except ImportError:
    sys.exit(77)
"#;
    let out = match Command::new("python3")
        .arg("-c")
        .arg(SCRIPT)
        .arg(dir)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("SKIPPED python readers: python3 not available ({e})");
            return;
        }
    };
    if out.status.code() == Some(77) {
        eprintln!(
            "SKIPPED python readers: none of pyarrow, polars, duckdb is installed \
             (`pip install pyarrow polars duckdb`; .ci/run installs them)"
        );
        return;
    }
    assert!(
        out.status.success(),
        "python reader failed:\n{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(text(&out.stdout).contains(" ok"));
}

#[test]
fn shards_merge_into_the_single_run() {
    let base = tmp("shards");
    let single = base.join("single");
    run_ok(&["sweep", SMOKE, "--quiet", "--out", single.to_str().unwrap()]);
    let shard_dirs: Vec<String> = (0..3)
        .map(|i| {
            base.join(format!("shards/{i}"))
                .to_str()
                .unwrap()
                .to_owned()
        })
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
    args.extend(["--out", merged.to_str().unwrap()]);
    let out = run_ok(&args);
    assert!(text(&out.stdout).contains("merged 3 folders: 32 points"));
    assert_same(&single, &merged);
    let missing = bbi(&[
        "merge",
        &shard_dirs[0],
        &shard_dirs[2],
        "--out",
        base.join("m2").to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(2));
    let err = text(&missing.stderr);
    assert!(
        err.contains("11 of 32 points are missing (from shard 1 of 3): ids 1, 4, 7"),
        "{err}"
    );
}

#[test]
fn failed_points_exit_3_with_a_summary() {
    let dir = tmp("failing");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("fail.toml");
    std::fs::write(
        &spec,
        "name = \"fail\"\nstages = [\"analytic\", \"mc\"]\nell = [100]\n[fixed]\nn_horns = 4\n\
         n_maps = 2\nn_freq = 8\n[axes]\nn_phases = [2, 6]\n",
    )
    .unwrap();
    let out = bbi(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("1 point(s) failed:"), "{err}");
    assert!(err.contains("1 x mc: singular design matrix"), "{err}");
    assert!(dir.join("o/points.parquet").exists());
}
