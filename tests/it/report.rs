//! End-to-end tests of `bbi report` on the smoke sweep: the report of a merged and of a
//! sharded run, its self-containedness, and the exit codes of bad input.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::support::{SMOKE, bbi, column, path_str, run_ok, scratch, text};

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
    let base = scratch("smoke");
    let results = base.join("results");
    run_ok(&["sweep", SMOKE, "--out", path_str(&results), "--quiet"]);
    let report = base.join("report");
    let out = run_ok(&[
        "report",
        path_str(&results),
        "--out",
        path_str(&report),
        "--dump-context",
    ]);
    assert_eq!(
        text(&out.stdout).trim(),
        path_str(&report.join("index.html"))
    );
    assert_complete_self_contained(&report);

    let sharded = sharded_report(&base);
    let (a, b) = (
        context_without_provenance(&sharded),
        context_without_provenance(&report),
    );
    assert!(a == b, "the sharded report differs from the merged one");

    assert_another_sweep_refused(&base, &results);
}

/// Every section and figure is in the page, with nothing fetched from outside; the
/// Markdown report links its figures, written beside it.
fn assert_complete_self_contained(report: &Path) {
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    for id in [
        "summary",
        "smearing",
        "kernels",
        "subbands",
        "leakage",
        "r",
        "mc",
        "focal",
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
}

/// The smoke sweep run as two shards into `<base>/sharded/shards/<i>` (the `bbi slurm`
/// layout), reported as Markdown from the sweep folder; returns the report folder.
fn sharded_report(base: &Path) -> PathBuf {
    let sweep_dir = base.join("sharded");
    let shards = sweep_dir.join("shards");
    for (i, shard) in ["0/2", "1/2"].into_iter().enumerate() {
        run_ok(&[
            "sweep",
            SMOKE,
            "--shard",
            shard,
            "--out",
            path_str(&shards.join(i.to_string())),
            "--quiet",
        ]);
    }
    let sharded = base.join("report-sharded");
    run_ok(&[
        "report",
        path_str(&sweep_dir),
        "--out",
        path_str(&sharded),
        "--dump-context",
        "--format",
        "md",
    ]);
    assert!(
        !sharded.join("index.html").exists(),
        "--format md writes no HTML"
    );
    sharded
}

/// Another sweep (same grid, another seed: another spec hash) is refused beside
/// `results`.
fn assert_another_sweep_refused(base: &Path, results: &Path) {
    let other_spec = base.join("other.toml");
    let spec_text = std::fs::read_to_string(SMOKE).unwrap();
    std::fs::write(&other_spec, spec_text.replacen("seed = 7", "seed = 8", 1)).unwrap();
    let other = base.join("other");
    run_ok(&[
        "sweep",
        path_str(&other_spec),
        "--out",
        path_str(&other),
        "--quiet",
    ]);
    let out = bbi(&["report", path_str(results), path_str(&other)]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty());
    let err = text(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("different sweeps") && err.contains(path_str(&other)),
        "{err}"
    );
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let base = scratch("bad");
    let missing = base.join("missing");
    for args in [
        vec!["report", path_str(&missing)],
        vec!["report", path_str(&base)],
        vec!["report", path_str(&base), "--leakage-threshold", "-1"],
        vec!["report", path_str(&base), "--r-threshold", "0"],
        vec!["report", path_str(&base), "--format", "pdf"],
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
    let out = bbi(&["report", path_str(&base)]);
    assert!(text(&out.stderr).contains("no results found"));
    let out = bbi(&["report", path_str(&base), "--r-threshold", "NaN"]);
    assert!(
        text(&out.stderr).contains("--r-threshold = NaN: must be a positive number"),
        "{}",
        text(&out.stderr)
    );
}

/// A study of bolometers across the focal plane (16 horns, constant shifters, 20 maps).
const FOCAL_SPEC: &str = r#"
name = "focal"
seed = 7
stages = ["analytic", "mc"]
ell = { linspace = [20, 300, 15] }

[fixed]
n_maps = 20
focal_length_mm = 250

[[zip]]
bolometer_x_mm = [0, 10, 20, 0]
bolometer_y_mm = [0, 10, 20, 30]
"#;

/// Mean over the bins of `bbi mc` at (x, y) of its Ĉ_ℓ over the on-axis run's, per
/// TT, EE, BB: the focal-plane section's numbers, computed without the sweep or the report.
fn mc_ratios(seed: &str, on_axis: &[Value], x: &str, y: &str) -> Vec<f64> {
    let spectra = mc_spectra(seed, x, y);
    ["TT", "EE", "BB"]
        .iter()
        .map(|name| {
            let ratios: Vec<f64> = spectra
                .iter()
                .zip(on_axis)
                .filter(|(row, _)| row["spectrum"] == *name)
                .map(|(row, axis)| {
                    row["cl_rec"].as_f64().unwrap() / axis["cl_rec"].as_f64().unwrap()
                })
                .collect();
            ratios.iter().sum::<f64>() / ratios.len() as f64
        })
        .collect()
}

/// The spectra rows of `bbi mc` for the focal study's instrument at (x, y) mm.
fn mc_spectra(seed: &str, x: &str, y: &str) -> Vec<Value> {
    let out = run_ok(&[
        "mc",
        "--n-maps",
        "20",
        "--focal-length-mm",
        "250",
        "--bolometer-x-mm",
        x,
        "--bolometer-y-mm",
        y,
        "--seed",
        seed,
        "--format",
        "json",
        "--spectra",
    ]);
    let json: Value = serde_json::from_str(&text(&out.stdout)).unwrap();
    json["spectra"].as_array().unwrap().clone()
}

#[test]
fn focal_plane_section_holds_each_bolometer_against_the_on_axis_one() {
    let base = scratch("focal");
    let spec = base.join("focal.toml");
    std::fs::write(&spec, FOCAL_SPEC).unwrap();
    let results = base.join("results");
    run_ok(&[
        "sweep",
        path_str(&spec),
        "--out",
        path_str(&results),
        "--quiet",
    ]);
    let report = base.join("report");
    run_ok(&[
        "report",
        path_str(&results),
        "--out",
        path_str(&report),
        "--dump-context",
    ]);
    let ctx: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("context.json")).unwrap())
            .unwrap();
    let section = ctx["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "focal")
        .expect("focal section");
    assert!(section["absent"].is_null(), "{section}");
    let rows = section["tables"][0]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4, "{rows:?}");
    // Every bolometer observes the same skies: the sweep gives them one seed.
    let seed = column::<arrow_array::UInt64Array>(&results, "seed")
        .value(0)
        .to_string();
    let on_axis = mc_spectra(&seed, "0", "0");
    let cell = |row: &Value, i: usize| row[i].as_str().unwrap().to_string();
    let (mut theta, mut k_sp) = (Vec::new(), Vec::new());
    for row in rows {
        let (x, y) = (cell(row, 0), cell(row, 1));
        theta.push(cell(row, 2).parse::<f64>().unwrap());
        let shown: Vec<f64> = (3..6).map(|i| cell(row, i).parse().unwrap()).collect();
        let expected = mc_ratios(&seed, &on_axis, &x, &y);
        for (s, e) in shown.iter().zip(&expected) {
            // Four significant digits in the table.
            assert!(
                (s / e - 1.0).abs() < 1e-3,
                "({x}, {y}): {shown:?} vs {expected:?}"
            );
        }
        // The analytic power kept (Gaussian beams, a flat spectrum, orientations
        // averaged) follows the Monte-Carlo.
        let analytic: f64 = cell(row, 6).parse().unwrap();
        for e in &expected {
            assert!(
                (analytic - e).abs() < 0.02,
                "({x}, {y}): {analytic} vs {expected:?}"
            );
        }
        k_sp.push(cell(row, 7).parse::<f64>().unwrap());
        if (x.as_str(), y.as_str()) == ("0", "0") {
            assert_eq!(shown, [1.0; 3]);
            assert_eq!(analytic, 1.0);
        } else {
            assert!(
                expected.iter().all(|r| *r < 1.0),
                "({x}, {y}): {expected:?}"
            );
        }
    }
    // Correcting for the lost power raises the noise term: K_sp/⟨L⟩ grows with |θ|.
    assert!(k_sp.windows(2).all(|w| w[1] > w[0]), "{k_sp:?}");
    // Sorted by |θ| = |r|/F, shown to three significant digits.
    let expected_theta = [
        0.0,
        200f64.sqrt() / 250.0,
        800f64.sqrt() / 250.0,
        30.0 / 250.0,
    ];
    for (t, e) in theta.iter().zip(expected_theta) {
        assert!((t - e).abs() <= 5e-3 * e, "{theta:?} vs {expected_theta:?}");
    }
}
