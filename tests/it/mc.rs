//! End-to-end tests of `bbi mc` (small configurations: a few maps).

use std::fmt::Write as _;
use std::process::Output;

use bbi_sim::McConfig;
use serde_json::Value;

use crate::support::{path_str, run_ok, scratch};

/// Runs `bbi mc` with `args`.
fn bbi(args: &[&str]) -> Output {
    crate::support::bbi(&[&["mc"], args].concat())
}

/// The JSON summary of `bbi mc args --format json`, checked to be one line.
fn json(args: &[&str]) -> Value {
    let out = run_ok(&[&["mc"], args, &["--format", "json"]].concat());
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    assert_eq!(text.lines().count(), 1, "one JSON object on one line");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn documented_example_prints_the_summary_keys() {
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
    // A `#` header echoing the configuration, then the summary fields.
    assert!(text.starts_with("# seed                1\n"), "{text}");
    for line in [
        "# n_horns             16\n",
        "# fwhm_deg            15\n",
        "# nu0_ghz             90\n",
        "# bandwidth           0.2\n",
        "# bandpass            gaussian\n",
        "# phase_law           constant\n",
        "# n_subbands          1\n",
        "# reconstruction      monochromatic\n",
        "# n_phases            15\n",
        "# n_maps              1\n",
        "# n_freq              32\n",
        "# net_uk_sqrt_s       none\n",
        "\nn_unknowns         192\n",
    ] {
        assert!(text.contains(line), "{line:?} in {text}");
    }
    assert!(text.contains("leakage") && text.contains("cl_rec"));
}

#[test]
fn help_shows_every_default_from_the_library_and_explains_the_fields() {
    let out = run_ok(&["mc", "--help"]);
    let text = String::from_utf8(out.stdout).unwrap();
    // One block per option, up to the next option line.
    let block = |flag: &str| -> String {
        let start = text
            .find(&format!("      {flag} <"))
            .unwrap_or_else(|| panic!("{flag} in {text}"));
        let rest = &text[start + flag.len() + 6..];
        rest[..rest.find("\n      --").unwrap_or(rest.len())].to_owned()
    };
    let d = McConfig::default();
    for (flag, default) in [
        ("--n-horns", d.n_horns.to_string()),
        ("--horn-spacing-lambda", d.horn_spacing_lambda.to_string()),
        ("--fwhm-deg", d.fwhm_deg.to_string()),
        ("--nu0-ghz", d.nu0_ghz.to_string()),
        ("--bandwidth", d.bandpass.bandwidth().to_string()),
        ("--n-subbands", d.n_subbands.to_string()),
        ("--n-phases", d.n_phases.to_string()),
        ("--phase-range-turns", d.phase_range_turns.to_string()),
        ("--n-maps", d.n_maps.to_string()),
        ("--seed", d.seed.to_string()),
        ("--n-freq", d.n_freq.to_string()),
        ("--sample-time-s", d.sample_time_s.to_string()),
        ("--uv-step", d.uv_step.to_string()),
    ] {
        let help = block(flag);
        assert!(
            help.contains(&format!("[default: {default}]")),
            "{flag}: {help}"
        );
    }
    for flag in [
        "--reconstruction",
        "--net-uk-sqrt-s",
        "--cl-file",
        "--n-samples-factor",
    ] {
        assert!(block(flag).contains("[default: "), "{flag}");
    }
    for needle in [
        "leakage",
        "rel_err_tt        mean |Ĉ_ℓ/C_ℓ − 1| of TT over the ℓ bins",
        "rel_err_expected  1/√N_maps",
        "pol_power_bias",
        "vis_rel_err_i",
        "vis_rel_err_pol",
        "condition_number",
        "sigma_vis_uk_sr",
        "FWHM of the power pattern",
        "wavelengths λ0",
        "phases     in turns",
        "bbi mc --n-horns 16 --fwhm-deg 15 --nu0-ghz 90 --bandwidth 0.2 --phase-law linear",
    ] {
        assert!(text.contains(needle), "{needle:?} in --help");
    }
}

#[test]
fn json_echoes_the_configuration_it_ran() {
    let v = json(&[
        "--n-maps",
        "1",
        "--n-horns",
        "4",
        "--phase-law",
        "linear",
        "--n-subbands",
        "2",
        "--n-freq",
        "8",
        "--phase-range-turns",
        "2",
        "--seed",
        "7",
        "--net-uk-sqrt-s",
        "300",
        "--sample-time-s",
        "0.5",
        "--bandpass",
        "tophat",
        "--bandwidth",
        "0.25",
    ]);
    let c = &v["config"];
    for (key, expected) in [
        ("seed", Value::from(7)),
        ("n_horns", 4.into()),
        ("fwhm_deg", 15.0.into()),
        ("nu0_ghz", 90.0.into()),
        ("bandwidth", 0.25.into()),
        ("bandpass", "tophat".into()),
        ("phase_law", "linear".into()),
        ("n_subbands", 2.into()),
        ("reconstruction", "extended".into()),
        ("n_phases", 15.into()),
        ("n_maps", 1.into()),
        ("phase_range_turns", 2.0.into()),
        ("n_freq", 8.into()),
        ("net_uk_sqrt_s", 300.0.into()),
        ("sample_time_s", 0.5.into()),
    ] {
        assert_eq!(c[key], expected, "{key} in {c}");
    }
    // The summary keys stay at the top level.
    assert_eq!(v["reconstruction"], "extended");
    assert_eq!(v["n_unknowns"], (2 * 2 + 6) * 4);
    assert!(v["sigma_vis_uk_sr"].as_f64().unwrap() > 0.0);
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
        usage_error(args, flag);
    }
}

/// Asserts that `bbi mc args` is a usage error: exit 2, nothing on stdout, one line on
/// stderr naming `flag`; returns that line.
fn usage_error(args: &[&str], flag: &str) -> String {
    let out = bbi(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty(), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("error: {flag}")),
        "{args:?}: {err}"
    );
    err
}

#[test]
fn non_finite_values_are_rejected_as_such() {
    // The registry's limits, the same as a sweep spec's, name the allowed range.
    for (args, flag, allowed) in [
        (&["--nu0-ghz", "inf"][..], "--nu0-ghz", "(0, 10000]"),
        (&["--fwhm-deg", "inf"][..], "--fwhm-deg", "(0, 180)"),
        (&["--bandwidth", "NaN"][..], "--bandwidth", "(0, 2)"),
        (
            &["--n-samples-factor", "inf"][..],
            "--n-samples-factor",
            "[1, 1000]",
        ),
        (
            &["--horn-spacing-lambda", "inf"][..],
            "--horn-spacing-lambda",
            "(0, 1000]",
        ),
    ] {
        let err = usage_error(args, flag);
        assert!(err.contains(&format!("allowed {allowed}")), "{err}");
    }
}

#[test]
fn one_row_bandpass_table_says_how_many_rows_it_needs() {
    let dir = scratch("one-row");
    let path = dir.join("band.txt");
    std::fs::write(&path, "# GHz weight\n90 1\n").unwrap();
    let err = usage_error(&["--bandpass", path_str(&path)], "--bandpass");
    assert!(
        err.trim_end()
            .ends_with("invalid bandpass table: needs at least 2 rows, found 1"),
        "{err}"
    );
}

#[test]
fn sample_time_needs_photon_noise() {
    let err = usage_error(
        &["--n-maps", "1", "--sample-time-s", "2"],
        "--sample-time-s",
    );
    assert!(err.contains("only applies with --net-uk-sqrt-s"), "{err}");
    let v = json(&[
        "--n-maps",
        "1",
        "--sample-time-s",
        "2",
        "--net-uk-sqrt-s",
        "300",
    ]);
    assert_eq!(v["config"]["sample_time_s"], 2.0);
}

#[test]
fn too_few_frequency_nodes_are_rejected_with_the_reason() {
    for n in ["1", "3"] {
        let err = usage_error(&["--n-maps", "1", "--n-freq", n], "--n-freq");
        assert!(err.contains("allowed integers in [4, 4096]"), "{err}");
        assert!(
            err.contains("frequency nodes of the MC band integral"),
            "{err}"
        );
    }
    assert_eq!(
        json(&["--n-maps", "1", "--n-freq", "4"])["config"]["n_freq"],
        4
    );
}

#[test]
fn singular_sub_band_matrix_blames_sub_bands_versus_bandwidth() {
    let args = [
        "--n-maps",
        "1",
        "--phase-law",
        "linear",
        "--n-subbands",
        "8",
        "--bandwidth",
        "0.1",
    ];
    let err = usage_error(&args, "--n-subbands/--bandwidth");
    assert!(err.contains("singular design matrix"), "{err}");
    assert!(err.contains("8 sub-bands of the b = 0.1 band"), "{err}");
    // Without sub-bands the hint stays on the phase sequence.
    usage_error(
        &["--n-phases", "2"],
        "--n-phases/--n-samples/--phase-range-turns",
    );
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
