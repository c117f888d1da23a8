//! End-to-end tests of `bbi exact` and of the sweep's exact stage.

use arrow_array::{Array, BooleanArray, Float64Array, UInt64Array};
use serde_json::Value;

use crate::support::{SMOKE, bbi, column, path_str, run_ok, scratch, text};

/// The JSON object of `bbi exact args --format json`, checked to be one line.
fn json(args: &[&str]) -> Value {
    let out = run_ok(&[&["exact"], args, &["--format", "json"]].concat());
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    assert_eq!(text.lines().count(), 1, "one JSON object on one line");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn json_has_the_scalars_and_the_bins() {
    let v = json(&["--phase-law", "linear", "--n-subbands", "5"]);
    for key in [
        "leakage",
        "eb_leakage",
        "noise_penalty_i",
        "noise_penalty_pol",
        "condition_number",
        "r_spurious",
        "sigma_r",
        "elapsed_s",
    ] {
        assert!(v[key].as_f64().is_some_and(f64::is_finite), "{key} in {v}");
    }
    assert_eq!(v["n_unknowns"], 384);
    assert_eq!(v["reconstruction"], "extended");
    assert_eq!(v["solver"], "dense-qr", "auto at 384 unknowns");
    assert!(v["config"].get("n_maps").is_none(), "no maps are drawn");
    let bins = v["bins"].as_array().expect("bins");
    // 4×4 horns at 8 λ: the 24 classes fall into 9 distinct |u|.
    assert_eq!(bins.len(), 9);
    for bin in bins {
        for key in [
            "ell",
            "cl_true_tt",
            "cl_true_ee",
            "cl_true_bb",
            "cl_rec_tt",
            "cl_rec_ee",
            "cl_rec_bb",
        ] {
            assert!(bin[key].as_f64().is_some_and(|x| x > 0.0), "{key} in {bin}");
        }
    }
    // Delay lines with the extended matrix: I → P leakage at the 1e-7 level.
    let leakage = v["leakage"].as_f64().unwrap();
    assert!((1e-8..1e-6).contains(&leakage), "{leakage}");
}

/// `--exact-bins` with the structured solver: the bins asked for (of the 9 of 4×4 horns,
/// the 1st, 3rd, 5th, 7th and 9th: 2, 2, 2, 4 and 2 classes), and the config echoes them.
#[test]
fn a_bin_subset_runs_with_the_structured_solver() {
    let v = json(&[
        "--phase-law",
        "linear",
        "--n-subbands",
        "5",
        "--solver",
        "iterative",
        "--exact-bins",
        "5",
        "--n-freq",
        "8",
    ]);
    let bins = v["bins"].as_array().expect("bins");
    assert_eq!(bins.len(), 5, "{v}");
    let classes: u64 = bins.iter().map(|b| b["n_classes"].as_u64().unwrap()).sum();
    assert_eq!(classes, 12, "{v}");
    assert_eq!(v["config"]["exact_bins"], 5);
    assert_eq!(v["solver"], "block-cgls");
    // Delay lines with the extended matrix: I → P leakage at the 1e-7 to 1e-6 level.
    let leakage = v["leakage"].as_f64().unwrap();
    assert!((1e-8..1e-5).contains(&leakage), "{leakage}");
}

#[test]
fn achromatic_shifters_reconstruct_exactly() {
    let v = json(&[]);
    for key in [
        "leakage",
        "bias_tt",
        "bias_ee",
        "bias_bb",
        "vis_rel_err_pol",
    ] {
        let x = v[key].as_f64().unwrap();
        assert!(x <= 1e-10, "{key} = {x}");
    }
    let r = v["r_spurious"].as_f64().unwrap();
    assert!(r.abs() <= 1e-10, "r_spurious = {r}");
    // Same reconstruction ⇒ no noise penalty.
    for key in [
        "noise_penalty_i",
        "noise_penalty_pol",
        "noise_penalty_i_broadband",
    ] {
        let x = v[key].as_f64().unwrap();
        assert!((x - 1.0).abs() <= 1e-9, "{key} = {x}");
    }
}

#[test]
fn bad_input_is_refused_before_any_work() {
    for (args, flag) in [
        (&["--n-horns", "10000"][..], "--n-horns"),
        // 14 GiB of weights on 8191 phase differences: blamed on what drives it.
        (&["--n-horns", "64", "--n-phases", "4096"][..], "--n-phases"),
        (
            &["--net-bi-20-uk-sqrt-s", "-1"][..],
            "--net-bi-20-uk-sqrt-s",
        ),
        (&["--observing-time-s", "0"][..], "--observing-time-s"),
        // QUBIC's full instrument, every class, with the structured solver (auto): the
        // exact operator's need (18 GiB), though the structured Monte-Carlo fits.
        (
            &[
                "--n-horns",
                "400",
                "--horn-spacing-lambda",
                "6",
                "--phase-law",
                "linear",
                "--n-subbands",
                "5",
            ][..],
            "--n-freq",
        ),
        (&["--imager-fwhm-deg", "nan"][..], "--imager-fwhm-deg"),
    ] {
        let out = bbi(&[&["exact"], args].concat());
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        let err = text(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        if args.contains(&"400") {
            let gib: f64 = err
                .split("about ")
                .nth(1)
                .and_then(|t| t.split(" GiB").next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("{err}"));
            assert!(gib > 10.0, "{err}");
            assert!(
                err.contains("760 classes; exact_bins evaluates fewer ℓ bins"),
                "{err}"
            );
        }
    }
}

/// A sweep point's exact columns are what `bbi exact` prints for its parameters and seed.
#[test]
fn sweep_stage_agrees_with_the_command() {
    let dir = scratch("stage");
    let out = dir.join("o");
    run_ok(&["sweep", SMOKE, "--out", path_str(&out), "--quiet"]);
    let ran: BooleanArray = column(&out, "exact_run");
    let seeds: UInt64Array = column(&out, "seed");
    let bandwidth: Float64Array = column(&out, "bandwidth");
    let r: Float64Array = column(&out, "r_spurious");
    let sigma: Float64Array = column(&out, "sigma_r");
    let linear: Vec<bool> = {
        let law: arrow_array::StringArray = column(&out, "phase_law");
        (0..law.len()).map(|i| law.value(i) == "linear").collect()
    };
    let i = (0..ran.len())
        .find(|&i| ran.value(i) && linear[i])
        .expect("a delay-line point of the exact stage");
    let seed = seeds.value(i).to_string();
    let b = bandwidth.value(i).to_string();
    let v = json(&[
        "--n-horns",
        "4",
        "--n-freq",
        "8",
        "--n-phases",
        "6",
        "--phase-law",
        "linear",
        "--bandwidth",
        &b,
        "--seed",
        &seed,
    ]);
    assert_eq!(v["r_spurious"].as_f64(), Some(r.value(i)));
    assert_eq!(v["sigma_r"].as_f64(), Some(sigma.value(i)));
    assert!(
        r.value(i).abs() > 1e-3,
        "delay lines fake some r on 4 horns"
    );
}
