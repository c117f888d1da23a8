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
#[ignore = "scratch"]
fn scratch_print() {
    for (law, n, rec) in [
        (PhaseLaw::Constant, 1, None),
        (PhaseLaw::Linear, 1, Some(Reconstruction::Monochromatic)),
        (PhaseLaw::Linear, 5, Some(Reconstruction::Extended)),
    ] {
        let config = McConfig {
            n_maps: 400,
            ..paper(law, n, rec)
        };
        let ex = exact_of(&config);
        let mc = run(&config).unwrap();
        println!("{:?}", ex.summary);
        println!("mc {:?}", mc.summary);
        for (name, e, m, s) in pairs(&ex, &mc) {
            println!("{name:12} exact {e:.5e} mc {m:.5e} pull {:.2}", (m - e) / s);
        }
    }
}
