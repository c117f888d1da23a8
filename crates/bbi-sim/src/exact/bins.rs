//! From per-class exact moments to ℓ bins, the summary scalars, and what the spurious
//! B modes and the noise cost in r.

use bbi_physics::{Beam, SensitivityInputs};

use crate::SimError;
use crate::estimate::bin_ranges;
use crate::exact::moments::{ClassMoments, Parts};
use crate::exact::noise::Penalties;
use crate::exact::operator::Operator;
use crate::exact::selection::Selection;
use crate::exact::{ExactBin, ExactResult, ExactSummary, Sensitivity};
use crate::pipeline::Pipeline;

/// 0/0 = 0 (e.g. the polarization of an unpolarized reconstruction).
fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 { num / den } else { 0.0 }
}

pub(crate) fn evaluate(
    pipeline: &Pipeline,
    operator: &Operator,
    moments: &[ClassMoments],
    penalties: Penalties,
    sensitivity: &Sensitivity,
    selection: &Selection,
) -> Result<ExactResult, SimError> {
    let bins = ell_bins(pipeline, operator, moments, sensitivity, selection)?;
    // Sums over classes and means over bins weigh each by the bins it stands for.
    let sum = |f: &dyn Fn(&ClassMoments) -> f64| {
        (selection.weighted())
            .map(|(i, w)| w * f(&moments[i]))
            .sum::<f64>()
    };
    let bin_weights = selection.bin_weights();
    let bias = |f: &dyn Fn(&ExactBin) -> (f64, f64)| {
        let errs: Vec<(f64, f64)> = (bins.iter().map(f).zip(bin_weights))
            .filter(|((_, t), _)| *t > 0.0)
            .map(|((r, t), &w)| (w * (r / t - 1.0).abs(), w))
            .collect();
        ratio(
            errs.iter().map(|e| e.0).sum(),
            errs.iter().map(|e| e.1).sum(),
        )
    };
    let pol = |p: &[Parts; 3]| p[1].total() + p[2].total();
    let template: Vec<f64> = bins.iter().map(|b| b.tensor_bb_r1).collect();
    let spurious: Vec<f64> = bins.iter().map(|b| b.cl_rec_bb - b.cl_true_bb).collect();
    // A bin standing for w bins enters the fits as w of them: its variance over w.
    let fit_scale: Vec<f64> = bin_weights.iter().map(|w| w.sqrt()).collect();
    let delta_cl: Vec<f64> = (bins.iter().zip(&fit_scale))
        .map(|(b, s)| b.delta_cl_bi_bb / s)
        .collect();
    // ΔC_ℓ^BI is sample variance + noise: scale the noise by what the reconstruction does.
    let delta_cl_rec: Vec<f64> = (bins.iter().zip(&fit_scale))
        .map(|(b, s)| {
            (b.delta_cl_bi_bb + b.delta_cl_bi_noise_bb * (penalties.pol_broadband - 1.0)) / s
        })
        .collect();
    let summary = ExactSummary {
        leakage: ratio(
            sum(&|m| m.rec[1].tt() + m.rec[2].tt()),
            sum(&|m| m.truth[0].tt()),
        )
        .sqrt(),
        eb_leakage: ratio(sum(&|m| m.rec[2].ee()), sum(&|m| m.truth[1].ee())),
        eb_leakage_reconstruction: ratio(sum(&|m| m.err[2].ee()), sum(&|m| m.truth[1].ee())),
        condition_number: pipeline.condition_number(),
        solver: pipeline.solver_name(),
        n_unknowns: pipeline.n_unknowns(),
        n_samples: pipeline.n_samples(),
        noise_penalty_i: penalties.i,
        noise_penalty_pol: penalties.pol,
        noise_penalty_i_broadband: penalties.i_broadband,
        noise_penalty_pol_broadband: penalties.pol_broadband,
        bias_tt: bias(&|b| (b.cl_rec_tt, b.cl_true_tt)),
        bias_ee: bias(&|b| (b.cl_rec_ee, b.cl_true_ee)),
        bias_bb: bias(&|b| (b.cl_rec_bb, b.cl_true_bb)),
        vis_rel_err_i: ratio(sum(&|m| m.err[0].total()), sum(&|m| m.truth[0].total())).sqrt(),
        vis_rel_err_pol: ratio(sum(&|m| pol(&m.err)), sum(&|m| pol(&m.truth))).sqrt(),
        pol_power_bias: ratio(sum(&|m| pol(&m.rec)), sum(&|m| pol(&m.truth))),
        r_spurious: bbi_physics::r_spurious(&template, &spurious, &delta_cl)?,
        sigma_r: bbi_physics::sigma_r(&template, &delta_cl)?,
        sigma_r_reconstructed: bbi_physics::sigma_r(&template, &delta_cl_rec)?,
        elapsed_s: 0.0,
    };
    Ok(ExactResult { summary, bins })
}

/// One bin per run of evaluated classes of equal |u|: band powers E|V|²/∫|β̃|² averaged
/// over them, and its r-relevant quantities (`moments` and the bins' classes are those of
/// `selection`, in its order). A bin's noise bias of component x is σ_s² times the noise
/// variance of the class's output rows of x (Re + Im), over the kernel.
fn ell_bins(
    pipeline: &Pipeline,
    operator: &Operator,
    moments: &[ClassMoments],
    sensitivity: &Sensitivity,
    selection: &Selection,
) -> Result<Vec<ExactBin>, SimError> {
    let beam = &pipeline.beam;
    // The i-th evaluated class.
    let class = |i: usize| &pipeline.classes[selection.classes()[i]];
    let ranges = selection.ranges();
    let ells: Vec<f64> = ranges.iter().map(|r| class(r.start).ell()).collect();
    // A bin's width is its own in the instrument's tiling of ℓ, whichever bins are evaluated.
    let all = &pipeline.classes;
    let all_ells: Vec<f64> = bin_ranges(all).iter().map(|r| all[r.start].ell()).collect();
    let all_widths = bbi_physics::bin_widths(&all_ells)?;
    let widths: Vec<f64> = selection.bins().iter().map(|&b| all_widths[b]).collect();
    let bandpass = &pipeline.config.bandpass;
    let n_horns = pipeline.config.n_horns as f64;
    ranges
        .iter()
        .zip(ells.iter().zip(&widths))
        .map(|(range, (&ell, &delta_ell))| {
            let n = range.len() as f64;
            let mean = |f: &dyn Fn(usize) -> f64| range.clone().map(f).sum::<f64>() / n;
            let kernel = |c: usize| {
                let global = selection.classes()[c];
                pipeline.engine.expected_power(global).kernel
            };
            let power = |c: usize, f: &dyn Fn(&ClassMoments) -> f64| f(&moments[c]) / kernel(c);
            let sigma2 = pipeline.noise_sigma * pipeline.noise_sigma;
            let noise = |x: usize| mean(&|c| sigma2 * operator.noise_variance(x, c) / kernel(c));
            let kappa1 = bbi_physics::kappa1(beam, bandpass, ell)?;
            let n_eq = mean(&|c| class(c).n_eq() as f64);
            let lensing_bb = mean(&|c| power(c, &|m| m.lensing_bb));
            let mut bin = ExactBin {
                ell,
                delta_ell,
                n_classes: range.len(),
                n_eq,
                kappa1,
                cl_true_tt: mean(&|c| power(c, &|m| m.truth[0].total())),
                cl_true_ee: mean(&|c| power(c, &|m| m.truth[1].total())),
                cl_true_bb: mean(&|c| power(c, &|m| m.truth[2].total())),
                cl_true_te: mean(&|c| power(c, &|m| m.truth_te.total())),
                cl_rec_tt: mean(&|c| power(c, &|m| m.rec[0].total())),
                cl_rec_ee: mean(&|c| power(c, &|m| m.rec[1].total())),
                cl_rec_bb: mean(&|c| power(c, &|m| m.rec[2].total())),
                cl_rec_te: mean(&|c| power(c, &|m| m.rec_te.total())),
                noise_tt: noise(0),
                noise_ee: noise(1),
                noise_bb: noise(2),
                tensor_bb_r1: mean(&|c| power(c, &|m| m.tensor_bb)),
                lensing_bb,
                delta_cl_bi_bb: 0.0,
                delta_cl_bi_noise_bb: 0.0,
                heterodyne_ratio: 0.0,
                imager_ratio: 0.0,
            };
            sensitivity.apply(&mut bin, beam, bandpass.bandwidth(), n_horns);
            Ok(bin)
        })
        .collect()
}

impl Sensitivity {
    /// ΔC_ℓ^BI of BB with the lensing BB as signal variance (eq. sensfinal, NET² of the
    /// band = NET²_20% · 0.20/b), and the heterodyne and imager ratios (§4.3).
    fn apply(&self, bin: &mut ExactBin, beam: &Beam, bandwidth: f64, n_horns: f64) {
        let inputs = SensitivityInputs {
            ell: bin.ell,
            delta_ell: bin.delta_ell,
            c_ell_k2: bin.lensing_bb,
            net_20_k_sqrt_s: self.net_bi_20_uk_sqrt_s,
            time_s: self.observing_time_s,
            n_horns,
            n_eq: bin.n_eq,
        };
        let k_sp = bbi_physics::smearing_penalty(bin.kappa1);
        let net_bi = self.net_bi_20_uk_sqrt_s * (0.20 / bandwidth).sqrt();
        let sigma = self.imager_fwhm_deg.to_radians() / (8.0 * 2f64.ln()).sqrt();
        let b_ell = (-0.5 * bin.ell * (bin.ell + 1.0) * sigma * sigma).exp();
        // Same homogeneous formula in μK² and μK√s as in K² and K√s.
        bin.delta_cl_bi_bb = bbi_physics::delta_cl_bi(&inputs, beam, bandwidth, bin.kappa1);
        let noise_only = SensitivityInputs {
            c_ell_k2: 0.0,
            ..inputs
        };
        bin.delta_cl_bi_noise_bb =
            bbi_physics::delta_cl_bi(&noise_only, beam, bandwidth, bin.kappa1);
        bin.heterodyne_ratio =
            bbi_physics::heterodyne_ratio(bin.n_eq, n_horns, self.net_hi_uk_sqrt_s, net_bi, k_sp);
        bin.imager_ratio = bbi_physics::imager_ratio(bin.n_eq, n_horns, b_ell, k_sp);
    }
}
