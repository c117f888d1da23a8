//! End-to-end tests of `bbi mc` (small configurations: a few maps).

use std::fmt::Write as _;
use std::process::Output;

use serde_json::Value;

mod common;
use common::{path_str, run_ok, scratch};

/// Runs `bbi mc` with `args`.
fn bbi(args: &[&str]) -> Output {
    common::bbi(&[&["mc"], args].concat())
}

/// The JSON summary of `bbi mc args --format json`, checked to be one line.
fn json(args: &[&str]) -> Value {
    let out = run_ok(&[&["mc"], args, &["--format", "json"]].concat());
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    assert_eq!(text.lines().count(), 1, "one JSON object on one line");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn issue_example_prints_the_summary_keys() {
    let v = json(&[
        "--n-horns",
        "16",
        "--fwhm-deg",
        "15",
        "--nu0-ghz",
        "90",
        "--bandwidth",
        "0.2",
        "--phase-law",
        "linear",
        "--n-subbands",
        "5",
        "--n-phases",
        "15",
        "--n-maps",
        "4",
        "--seed",
        "1",
    ]);
    for key in [
        "leakage",
        "condition_number",
        "n_unknowns",
        "n_samples",
        "rel_err_tt",
        "rel_err_ee",
        "rel_err_bb",
        "rel_err_expected",
        "elapsed_s",
    ] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    // Extended matrix by default with 5 sub-bands: (2·5 + 6)·24 unknowns, N_d = 4×.
    assert_eq!(v["n_unknowns"], 384);
    assert_eq!(v["n_samples"], 1536);
    assert_eq!(v["reconstruction"], "extended");
    assert!((v["rel_err_expected"].as_f64().unwrap() - 0.5).abs() < 1e-15);
    assert!(v["leakage"].as_f64().unwrap() < 1e-3);
    assert!(v.get("spectra").is_none());
}

#[test]
fn spectra_rows_and_sample_options() {
    let v = json(&[
        "--n-maps",
        "2",
        "--n-samples",
        "300",
        "--spectra",
        "--beam-scaling",
        "diffraction",
    ]);
    assert_eq!(v["n_samples"], 300);
    assert_eq!(v["reconstruction"], "monochromatic");
    let rows = v["spectra"].as_array().expect("spectra array");
    // 9 distinct |u| for 4×4 horns, TT, EE and BB each.
    assert_eq!(rows.len(), 27);
    for row in rows {
        for key in ["ell", "cl_in", "cl_rec", "rel_err", "rel_err_expected"] {
            assert!(row[key].is_number(), "{key} in {row}");
        }
    }
    let v = json(&[
        "--n-maps",
        "1",
        "--n-samples-factor",
        "2.5",
        "--reconstruction",
        "full",
        "--phase-law",
        "linear",
        "--n-subbands",
        "2",
        "--n-horns",
        "4",
    ]);
    assert_eq!(v["n_unknowns"], 8 * 2 * 4);
    assert_eq!(v["n_samples"], 160);
}

#[test]
fn table_is_the_default_format() {
    let out = bbi(&["--n-maps", "1", "--spectra"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("reconstruction     monochromatic"),
        "{text}"
    );
    assert!(text.contains("leakage") && text.contains("cl_rec_uk2"));
}

#[test]
fn bad_arguments_exit_2_with_one_line_naming_the_argument() {
    for (args, flag) in [
        (&["--n-phases", "1"][..], "--n-phases"),
        (&["--n-samples", "50"][..], "--n-samples"),
        (&["--n-samples-factor", "0.5"][..], "--n-samples-factor"),
        (&["--n-horns", "15"][..], "--n-horns"),
        (&["--bandwidth", "-0.1"][..], "--bandwidth"),
        (&["--fwhm-deg", "0"][..], "--fwhm-deg"),
        (&["--phase-law", "/nonexistent/law.txt"][..], "--phase-law"),
        (&["--bandpass", "/nonexistent/band.txt"][..], "--bandpass"),
        (&["--n-phases", "2"][..], "--n-phases"),
        (
            &["--phase-scheme", "affine", "--n-phases", "4"][..],
            "--n-phases",
        ),
    ] {
        let out = bbi(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

#[test]
fn tabulated_phase_law_is_read_in_ghz() {
    let dir = scratch("phase-law");
    let path = dir.join("delay.txt");
    // A delay line written as a table: f = ν/ν0 at 60, 90, 120 GHz.
    std::fs::write(
        &path,
        "# GHz factor\n60 0.6666666666666666\n90 1\n120 1.3333333333333333\n",
    )
    .unwrap();
    let table = json(&["--n-maps", "2", "--phase-law", path_str(&path)]);
    let linear = json(&["--n-maps", "2", "--phase-law", "linear"]);
    let (a, b) = (
        table["leakage"].as_f64().unwrap(),
        linear["leakage"].as_f64().unwrap(),
    );
    // The 20% band's nodes lie inside [0.67, 1.33] up to 4σ: the same law there.
    assert!((a / b - 1.0).abs() < 1e-3, "{a} vs {b}");
}

#[test]
fn scalar_cls_file_has_no_bb_rows() {
    let dir = scratch("cls");
    let path = dir.join("test_scalCls.dat");
    // CAMB scalCls layout: L, TT, EE, TE, φφ, φT (D_ℓ in μK²); no BB column.
    let mut text = String::new();
    for ell in 2..=800 {
        writeln!(text, "{ell} 2000 20 50 0 0").unwrap();
    }
    std::fs::write(&path, text).unwrap();
    let v = json(&["--n-maps", "3", "--spectra", "--cl-file", path_str(&path)]);
    let rows = v["spectra"].as_array().unwrap();
    assert_eq!(rows.len(), 18, "TT and EE for 9 bins");
    assert!(rows.iter().all(|r| r["spectrum"] != "BB"));
    assert_eq!(v["rel_err_bb"], 0.0);
    // D_ℓ = 2000 μK² ⇒ C_ℓ = 2π·2000/(ℓ(ℓ+1)) at the first bin, ℓ = 2π·8.
    let ell = rows[0]["ell"].as_f64().unwrap();
    let cl = rows[0]["cl_in"].as_f64().unwrap();
    assert!((cl / (2.0 * std::f64::consts::PI * 2000.0 / (ell * (ell + 1.0))) - 1.0).abs() < 1e-3);
}
