//! The exact engine: for one configuration, the expectation of every Monte-Carlo
//! estimator over the discretized Gaussian sky, with no map drawn (docs/physics.md,
//! §Exact expectations).
//!
//! Sky modes → visibilities at the band nodes → samples → least squares → broadband
//! visibilities is linear, so each reconstructed (and true) broadband visibility is a
//! fixed linear functional of the sky modes ([`operator`]); its second moments are sums
//! over modes of that functional against the mode covariance ([`moments`]). The noise
//! enters through (AᵀA)⁻¹ ([`noise`]); the bins and what they cost in r follow
//! ([`bins`]).

mod bins;
mod chi;
mod moments;
mod noise;
mod operator;
mod selection;

pub(crate) use operator::SAMPLE_CHUNK;
pub(crate) use selection::Selection;

use std::time::Instant;

use serde::Serialize;

use crate::pipeline::Pipeline;
use crate::spectrum::Spectrum;
use crate::{McConfig, SimError};

/// The sensitivity model of σ(r) and ΔC_ℓ^BI (paper eq. sensfinal and §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensitivity {
    /// NET of a 20%-bandwidth bolometer, μK√s (NET² ∝ 0.20/b).
    pub net_bi_20_uk_sqrt_s: f64,
    /// Total integration time t, s.
    pub observing_time_s: f64,
    /// NET of the heterodyne interferometer compared with, μK√s.
    pub net_hi_uk_sqrt_s: f64,
    /// Beam FWHM of the imager compared with, degrees.
    pub imager_fwhm_deg: f64,
}

/// Scalars of one exact evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExactSummary {
    /// I → P leakage: √(Σ E|V̂_Q|² + E|V̂_U|² / Σ E|V_I|²) on the unpolarized sky.
    pub leakage: f64,
    /// E → B leakage: Σ E|V̂_B|² / Σ E|V_E|² on the E-only sky (a power ratio; the
    /// band-averaged kernel mixes E into B by itself, see `eb_leakage_reconstruction`).
    pub eb_leakage: f64,
    /// The reconstruction's share: Σ E|V̂_B − V_B|² / Σ E|V_E|² on the E-only sky.
    pub eb_leakage_reconstruction: f64,
    /// Condition number of the design matrix (of its class blocks with the structured
    /// solver).
    pub condition_number: f64,
    /// Solver of the pseudo-inverse rows: `dense-qr` or `block-cgls`.
    pub solver: &'static str,
    /// Unknowns of the design matrix.
    pub n_unknowns: usize,
    /// Bolometer samples N_d.
    pub n_samples: usize,
    /// Mean diag (AᵀA)⁻¹ over the I unknowns / the same for the monochromatic matrix.
    pub noise_penalty_i: f64,
    /// Mean diag (AᵀA)⁻¹ over the Q, U unknowns / the same for the monochromatic matrix.
    pub noise_penalty_pol: f64,
    /// Noise variance of the recombined broadband V̂_I / the monochromatic one.
    pub noise_penalty_i_broadband: f64,
    /// The same for the recombined broadband V̂_Q, V̂_U.
    pub noise_penalty_pol_broadband: f64,
    /// Mean |C_rec/C_true − 1| of TT over the bins.
    pub bias_tt: f64,
    /// The same for EE.
    pub bias_ee: f64,
    /// The same for BB (0 without input BB).
    pub bias_bb: f64,
    /// √(Σ E|V̂_I − V_I|² / Σ E|V_I|²).
    pub vis_rel_err_i: f64,
    /// The same for (V_Q, V_U).
    pub vis_rel_err_pol: f64,
    /// Σ E|V̂_Q|² + E|V̂_U|² / Σ E|V_Q|² + E|V_U|².
    pub pol_power_bias: f64,
    /// The r that the noise-free spurious BB would fake (inverse-variance fit).
    pub r_spurious: f64,
    /// Fisher error on r from ΔC_ℓ^BI (lensing BB as signal variance, r = 0).
    pub sigma_r: f64,
    /// The same with the noise of ΔC_ℓ^BI scaled by `noise_penalty_pol_broadband`.
    pub sigma_r_reconstructed: f64,
    /// Wall time of the evaluation, s.
    pub elapsed_s: f64,
}

/// One ℓ bin: the exact band powers (μK², smeared by the band-averaged kernel: E|V|²
/// over ∫|β̃|²d²w), the noise bias and what the bin contributes to r.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExactBin {
    /// Bin centre ℓ = 2π|u|.
    pub ell: f64,
    /// Width Δℓ of the bin (bins tile ℓ without overlap).
    pub delta_ell: f64,
    /// Baseline classes in the bin.
    pub n_classes: usize,
    /// Mean number of equivalent baselines N_eq of its classes.
    pub n_eq: f64,
    /// κ1 of the band at the bin's ℓ.
    pub kappa1: f64,
    /// True TT band power.
    pub cl_true_tt: f64,
    /// True EE band power.
    pub cl_true_ee: f64,
    /// True BB band power.
    pub cl_true_bb: f64,
    /// True TE band power.
    pub cl_true_te: f64,
    /// Expected reconstructed TT band power.
    pub cl_rec_tt: f64,
    /// Expected reconstructed EE band power.
    pub cl_rec_ee: f64,
    /// Expected reconstructed BB band power.
    pub cl_rec_bb: f64,
    /// Expected reconstructed TE band power.
    pub cl_rec_te: f64,
    /// Noise bias of the TT band power (0 when noise-free).
    pub noise_tt: f64,
    /// Noise bias of EE.
    pub noise_ee: f64,
    /// Noise bias of BB.
    pub noise_bb: f64,
    /// The r = 1 tensor BB in this bin.
    pub tensor_bb_r1: f64,
    /// The lensing BB in this bin.
    pub lensing_bb: f64,
    /// ΔC_ℓ^BI of BB (lensing BB as signal), μK².
    pub delta_cl_bi_bb: f64,
    /// Its noise part alone (C_ℓ = 0), μK².
    pub delta_cl_bi_noise_bb: f64,
    /// ΔC^HI/ΔC^BI (noise dominated).
    pub heterodyne_ratio: f64,
    /// ΔC^Im/ΔC^BI (noise dominated).
    pub imager_ratio: f64,
}

/// Everything the exact engine computes for one configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExactResult {
    /// Scalars.
    pub summary: ExactSummary,
    /// ℓ bins, increasing ℓ.
    pub bins: Vec<ExactBin>,
}

/// Evaluates `config` exactly (its `n_maps` is not used) on the classes of the ℓ bins
/// its `exact_bins` selects: deterministic given its seed (which fixes the phase sequence)
/// and the number of threads. Alone it runs on every core (the sums over sky modes, the
/// weights G, the design matrix, the dense QR and its pseudo-inverse rows; the structured
/// solver's iterations stay on one), as a sweep's point on one thread, which agrees with
/// the run alone to rounding.
/// The pseudo-inverse rows come from the solver `config.solver` picks: the dense QR
/// (exact to rounding) or the structured solver's conjugate gradients (to its tolerance:
/// 1e-9 of the rows).
pub fn exact(config: &McConfig, sensitivity: &Sensitivity) -> Result<ExactResult, SimError> {
    let start = Instant::now();
    let config = McConfig {
        n_maps: 1,
        ..config.clone()
    };
    config.validate_exact()?;
    let pipeline = Pipeline::new(&config)?;
    let selection = Selection::new(&pipeline.classes, config.exact_bins);
    let operator = operator::Operator::new(&pipeline, &selection)?;
    let templates = moments::Templates {
        tensor: Spectrum::tensor_template_r1(),
        lensing: Spectrum::lensing_template(),
    };
    let moments = moments::class_moments(&pipeline, &operator, &templates, &selection);
    let penalties = noise::penalties(&pipeline, &operator, &selection)?;
    let mut result = bins::evaluate(
        &pipeline,
        &operator,
        &moments,
        penalties,
        sensitivity,
        &selection,
    )?;
    result.summary.elapsed_s = start.elapsed().as_secs_f64();
    result.check_finite()?;
    Ok(result)
}

#[cfg(test)]
mod tests {
    use bbi_physics::PhaseLaw;

    use super::*;
    use crate::SolverChoice;
    use crate::exact::moments::{ClassMoments, Parts};

    /// Every moment of a class, flattened.
    fn flat(m: &ClassMoments) -> Vec<f64> {
        let parts = |p: &[Parts]| p.iter().flat_map(|x| x.0).collect::<Vec<_>>();
        [
            parts(&m.rec),
            parts(&m.truth),
            parts(&m.err),
            parts(&[m.rec_te, m.truth_te]),
            vec![m.tensor_bb, m.lensing_bb],
        ]
        .concat()
    }

    fn moments_of(config: &McConfig, bins: usize) -> (Selection, Vec<ClassMoments>) {
        let pipeline = Pipeline::new(config).unwrap();
        let selection = Selection::new(&pipeline.classes, bins);
        let operator = operator::Operator::new(&pipeline, &selection).unwrap();
        let templates = moments::Templates {
            tensor: Spectrum::tensor_template_r1(),
            lensing: Spectrum::lensing_template(),
        };
        let moments = moments::class_moments(&pipeline, &operator, &templates, &selection);
        (selection, moments)
    }

    /// The largest difference between two classes' moments, relative to the largest moment.
    fn difference(a: &ClassMoments, b: &ClassMoments) -> f64 {
        let (a, b) = (flat(a), flat(b));
        let scale = a.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale
    }

    /// A class's moments are its own rows of the pseudo-inverse against the sky: evaluating
    /// the 6 classes of 3 of the 9 bins gives each of them what evaluating all gives it,
    /// with the dense QR (to rounding) and with the structured solver's conjugate
    /// gradients (to their tolerance).
    #[test]
    fn a_class_has_the_same_moments_whichever_classes_are_evaluated() {
        let config = McConfig {
            phase_law: PhaseLaw::Linear,
            n_subbands: 5,
            n_freq: 12,
            solver: SolverChoice::Dense,
            ..McConfig::default()
        };
        let (_, full) = moments_of(&config, 0);
        assert_eq!(full.len(), 24);
        let structured = McConfig {
            solver: SolverChoice::Iterative,
            ..config.clone()
        };
        for (solver, tolerance) in [(&config, 1e-13), (&structured, 1e-8)] {
            let (some, subset) = moments_of(solver, 3);
            assert_eq!(subset.len(), 6);
            for (i, &c) in some.classes().iter().enumerate() {
                let d = difference(&full[c], &subset[i]);
                assert!(d < tolerance, "{:?} class {c}: {d:e}", solver.solver);
            }
        }
    }
}
