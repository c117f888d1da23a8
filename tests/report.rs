//! End-to-end tests of `bbi report` on the smoke sweep: the report of a merged and of a
//! sharded run, its self-containedness, and the exit codes of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml");

fn bbi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bbi"))
        .args(args)
        .env("BBI_GIT_SHA", "e2e-test-sha")
        .output()
        .expect("bbi runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bbi-report-e2e-{name}"));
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

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The report's context without what differs between runs: the generation time and the
/// provenance section (folder names, wall times).
fn context_without_provenance(dir: &Path) -> serde_json::Value {
    let mut ctx: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("context.json")).unwrap()).unwrap();
    ctx["generated_at"] = serde_json::Value::Null;
    let sections = ctx["sections"].as_array_mut().unwrap();
    sections.retain(|s| s["id"] != "provenance");
    ctx
}

#[test]
fn smoke_report_of_merged_and_sharded_runs() {
    let base = tmp("smoke");
    let results = base.join("results");
    run_ok(&["sweep", SMOKE, "--out", s(&results), "--quiet"]);
    let report = base.join("report");
    let out = run_ok(&["report", s(&results), "--out", s(&report), "--dump-context"]);
    assert_eq!(text(&out.stdout).trim(), s(&report.join("index.html")));

    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    for id in [
        "summary",
        "smearing",
        "kernels",
        "subbands",
        "leakage",
        "mc",
        "provenance",
    ] {
        assert!(
            html.contains(&format!("<section id=\"{id}\"")),
            "section {id}"
        );
    }
    let figures = html.matches("<figure").count();
    assert!(figures >= 8, "{figures} figures");
    assert_eq!(html.matches("<svg").count(), figures);
    for attr in ["src=\"http", "href=\"http", "url(http", "<link", "<script"] {
        assert!(!html.contains(attr), "{attr} in the page");
    }
    assert!(
        html.contains("e2e-test-sha"),
        "git sha from the tables' metadata"
    );
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("](fig5-leakage.svg)"));
    assert!(report.join("fig5-leakage.svg").is_file());

    // The same sweep run as two shards, reported from the folder holding them.
    let shards = base.join("shards");
    run_ok(&[
        "sweep",
        SMOKE,
        "--shard",
        "0/2",
        "--out",
        s(&shards.join("a")),
        "--quiet",
    ]);
    run_ok(&[
        "sweep",
        SMOKE,
        "--shard",
        "1/2",
        "--out",
        s(&shards.join("b")),
        "--quiet",
    ]);
    let sharded = base.join("report-sharded");
    run_ok(&[
        "report",
        s(&shards),
        "--out",
        s(&sharded),
        "--dump-context",
        "--format",
        "md",
    ]);
    assert!(
        !sharded.join("index.html").exists(),
        "--format md writes no HTML"
    );
    let (a, b) = (
        context_without_provenance(&sharded),
        context_without_provenance(&report),
    );
    assert!(a == b, "the sharded report differs from the merged one");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let base = tmp("bad");
    std::fs::create_dir_all(&base).unwrap();
    let missing = base.join("missing");
    for args in [
        vec!["report", s(&missing)],
        vec!["report", s(&base)],
        vec!["report", s(&base), "--leakage-threshold", "-1"],
        vec!["report", s(&base), "--format", "pdf"],
    ] {
        let out = bbi(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(out.stdout.is_empty(), "{args:?}");
        assert_eq!(text(&out.stderr).trim().lines().count(), 1, "{args:?}");
    }
    let out = bbi(&["report", s(&base)]);
    assert!(text(&out.stderr).contains("no results found"));
}
