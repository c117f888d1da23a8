//! The exact engine against closed-form limits and against the Monte-Carlo it predicts.

use bbi_physics::PhaseLaw;
use bbi_sim::{ExactResult, McConfig, McResult, Reconstruction, Sensitivity, exact, run};

fn paper(law: PhaseLaw, n_subbands: usize, reconstruction: Option<Reconstruction>) -> McConfig {
    McConfig {
        phase_law: law,
        n_subbands,
        reconstruction,
        ..McConfig::default()
    }
}

fn exact_of(config: &McConfig) -> ExactResult {
    exact(config, &Sensitivity::default()).unwrap()
}

/// (exact expectation of the MC bin, its MC estimate, σ of that estimate) per bin and
/// spectrum: the MC normalizes by the input spectrum, C_in·rec/true is its expectation.
fn pairs(ex: &ExactResult, mc: &McResult) -> Vec<(String, f64, f64, f64)> {
    mc.spectra
        .iter()
        .map(|row| {
            let bin = ex
                .bins
                .iter()
                .find(|b| (b.ell - row.ell).abs() < 1e-9)
                .expect("same bins");
            let (rec, truth) = match row.spectrum.as_str() {
                "TT" => (bin.cl_rec_tt, bin.cl_true_tt),
                "EE" => (bin.cl_rec_ee, bin.cl_true_ee),
                _ => (bin.cl_rec_bb, bin.cl_true_bb),
            };
            let expected = row.cl_in * rec / truth;
            (
                format!("{} ℓ={:.0}", row.spectrum, row.ell),
                expected,
                row.cl_rec,
                expected * row.rel_err_expected,
            )
        })
        .collect()
}

#[test]
fn constant_law_monochromatic_is_unbiased_and_the_mc_agrees() {
    let config = McConfig {
        n_maps: 100,
        ..paper(PhaseLaw::Constant, 1, None)
    };
    let ex = exact_of(&config);
    let s = &ex.summary;
    for (name, v) in [
        ("leakage", s.leakage),
        ("bias_tt", s.bias_tt),
        ("bias_ee", s.bias_ee),
        ("bias_bb", s.bias_bb),
        ("vis_rel_err_i", s.vis_rel_err_i),
        ("eb_leakage_reconstruction", s.eb_leakage_reconstruction),
    ] {
        assert!(v <= 1e-10, "{name} = {v}");
    }
    let mc = run(&config).unwrap();
    let pulls: Vec<f64> = pairs(&ex, &mc)
        .iter()
        .map(|(_, e, m, sigma)| (m - e) / sigma)
        .collect();
    let within = pulls.iter().filter(|p| p.abs() <= 3.0).count();
    assert!(within * 100 >= 95 * pulls.len(), "{pulls:?}");
}
