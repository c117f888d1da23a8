//! Estimators (paper §5.2; docs/physics.md, §Estimator): per-class MC spectra with the
//! corrected weight W_β, ℓ-binned TT/EE/BB spectra and their relative errors,
//! reconstruction errors, leakage on an unpolarized sky and the polarization power bias.

use num_complex::Complex64;

use crate::array::BaselineClass;
use crate::design::Layout;
use crate::sky::UvEngine;
use crate::solver::Solver;
use crate::spectrum::Spectrum;
use crate::{ClassRow, McResult, McSummary, Reconstruction, SpectrumRow};

/// Reconstructed band-integrated (I, Q, U) visibilities [map][class], solved separately
/// for the I part of the samples, their Q, U part and the noise (the solve is linear):
/// the unpolarized sky is `intensity`, the noise-free CMB sky `intensity + polarization`.
#[derive(Debug, Clone)]
pub struct Reconstructed {
    /// From the intensity samples.
    pub intensity: Vec<Vec<[Complex64; 3]>>,
    /// From the polarization samples.
    pub polarization: Vec<Vec<[Complex64; 3]>>,
    /// From the noise alone (empty when noise-free).
    pub noise: Vec<Vec<[Complex64; 3]>>,
}

/// What the estimators need from the pipeline.
#[derive(Debug)]
pub struct Estimates<'a> {
    /// Baseline classes, sorted by |u|.
    pub classes: &'a [BaselineClass],
    /// Expected |V|² of each class for the input spectrum (the W_β).
    pub engine: &'a UvEngine,
    /// Input spectrum.
    pub spectrum: &'a Spectrum,
    /// Column layout (for the noise covariance of broadband combinations).
    pub layout: &'a Layout,
    /// Factored design matrix.
    pub solver: &'a Solver,
    /// σ_s of one sample in μK·sr.
    pub noise_sigma: f64,
    /// Reconstruction name of the spectrum rows.
    pub kind: Reconstruction,
}

/// Per-class spectrum estimate of one spectrum: Ĉ (μK²) and the noise-to-signal ratio of
/// its visibility power N/E|V|².
#[derive(Debug, Clone, Copy)]
struct ClassEstimate {
    cl_in: f64,
    cl_rec: f64,
    noise_ratio: f64,
}

/// Σ over (map, class) of f(truth, reconstruction).
fn total(
    truth: &[Vec<[Complex64; 3]>],
    rec: &[Vec<[Complex64; 3]>],
    f: impl Fn(&[Complex64; 3], &[Complex64; 3]) -> f64,
) -> f64 {
    truth
        .iter()
        .zip(rec)
        .flat_map(|(t, r)| t.iter().zip(r))
        .map(|(t, r)| f(t, r))
        .sum()
}

/// 0/0 = 0 (e.g. polarization errors of a reconstruction with no polarized input).
fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 { num / den } else { 0.0 }
}

impl Estimates<'_> {
    /// Per class: Ĉ = (⟨|V̂|²⟩_maps − N)/W_β, W_β = E|V|²/C(ℓ_β), for TT, EE, BB.
    fn class_estimates(
        &self,
        rec: &[Vec<Complex64>; 3],
        noise: &[NoiseCovariance],
    ) -> Vec<[Option<ClassEstimate>; 3]> {
        let n_maps = rec[0].len() / self.classes.len();
        self.classes
            .iter()
            .enumerate()
            .map(|(c, class)| {
                let cl = self.spectrum.cl(class.ell());
                let expected = self.engine.expected_power(c);
                let (s2, c2) = (2.0 * class.angle()).sin_cos();
                let specs = [
                    (cl.tt, expected.tt, [1.0, 0.0, 0.0]),
                    (cl.ee, expected.ee, [0.0, c2, s2]),
                    (cl.bb, expected.bb, [0.0, -s2, c2]),
                ];
                specs.map(|(cl_in, power, coeff)| {
                    if cl_in <= 0.0 || power <= 0.0 {
                        return None;
                    }
                    let mean: f64 = (0..n_maps)
                        .map(|m| {
                            let i = m * self.classes.len() + c;
                            (coeff[0] * rec[0][i] + coeff[1] * rec[1][i] + coeff[2] * rec[2][i])
                                .norm_sqr()
                        })
                        .sum::<f64>()
                        / n_maps as f64;
                    let noise = noise
                        .get(c)
                        .map_or(0.0, |cov| noise_power(cov, self.noise_sigma, coeff));
                    let weight = power / cl_in;
                    Some(ClassEstimate {
                        cl_in,
                        cl_rec: (mean - noise) / weight,
                        noise_ratio: noise / power,
                    })
                })
            })
            .collect()
    }

    /// Every estimator from the true and reconstructed visibilities [map][class].
    pub fn evaluate(&self, truth: &[Vec<[Complex64; 3]>], rec: &Reconstructed) -> McResult {
        let n_maps = truth.len();
        let clean = noise_free(rec);
        let pol_power = |v: &[Complex64; 3]| v[1].norm_sqr() + v[2].norm_sqr();
        let power_i = total(truth, truth, |t, _| t[0].norm_sqr());
        let power_pol = total(truth, truth, |t, _| pol_power(t));
        let err_i = total(truth, &clean, |t, r| (r[0] - t[0]).norm_sqr());
        let err_pol = total(truth, &clean, |t, r| {
            (r[1] - t[1]).norm_sqr() + (r[2] - t[2]).norm_sqr()
        });
        let leak = total(truth, &rec.intensity, |_, r| pol_power(r));
        let rec_pol = total(truth, &clean, |_, r| pol_power(r));

        let noise = noise_covariances(
            self.layout,
            self.solver,
            self.classes.len(),
            self.noise_sigma,
        );
        let per_class = self.class_estimates(&noisy_stokes(&clean, &rec.noise), &noise);
        let spectra = self.binned_spectra(&per_class, n_maps);
        McResult {
            summary: McSummary {
                leakage: ratio(leak, power_i).sqrt(),
                condition_number: 0.0,
                n_unknowns: 0,
                n_samples: 0,
                rel_err_tt: mean_abs_rel_err(&spectra, "TT"),
                rel_err_ee: mean_abs_rel_err(&spectra, "EE"),
                rel_err_bb: mean_abs_rel_err(&spectra, "BB"),
                rel_err_expected: 1.0 / (n_maps as f64).sqrt(),
                elapsed_s: 0.0,
                vis_rel_err_i: ratio(err_i, power_i).sqrt(),
                vis_rel_err_pol: ratio(err_pol, power_pol).sqrt(),
                pol_power_bias: ratio(rec_pol, power_pol),
                sigma_vis_uk_sr: self.mean_sigma_vis(&noise),
                solver: String::new(),
                solver_iterations: 0,
                solver_residual: 0.0,
            },
            spectra,
            classes: self.class_rows(&per_class),
        }
    }

    /// ℓ-binned TT/EE/BB rows: one bin per run of classes of equal |u| (they are sorted).
    fn binned_spectra(
        &self,
        per_class: &[[Option<ClassEstimate>; 3]],
        n_maps: usize,
    ) -> Vec<SpectrumRow> {
        let name = match self.kind {
            Reconstruction::Monochromatic => "monochromatic",
            Reconstruction::Extended => "extended",
            Reconstruction::Full => "full",
        };
        let mut spectra = Vec::new();
        for bin in bin_ranges(self.classes) {
            let (start, len) = (bin.start, bin.len());
            for (s, spectrum) in ["TT", "EE", "BB"].into_iter().enumerate() {
                let bin: Vec<ClassEstimate> = per_class[start..start + len]
                    .iter()
                    .filter_map(|e| e[s])
                    .collect();
                if bin.len() < len {
                    continue; // no input power in this spectrum (e.g. BB of a scalCls file)
                }
                let nb = len as f64;
                let cl_in = bin[0].cl_in;
                let cl_rec = bin.iter().map(|e| e.cl_rec).sum::<f64>() / nb;
                let noise = bin.iter().map(|e| e.noise_ratio).sum::<f64>() / nb;
                spectra.push(SpectrumRow {
                    reconstruction: name.to_owned(),
                    spectrum: spectrum.to_owned(),
                    ell: self.classes[start].ell(),
                    cl_in,
                    cl_rec,
                    rel_err: cl_rec / cl_in - 1.0,
                    rel_err_expected: (1.0 + noise) / (n_maps as f64 * nb).sqrt(),
                    n_classes: len,
                });
            }
        }
        spectra
    }

    fn class_rows(&self, per_class: &[[Option<ClassEstimate>; 3]]) -> Vec<ClassRow> {
        self.classes
            .iter()
            .zip(per_class)
            .enumerate()
            .map(|(c, (class, est))| ClassRow {
                step: class.step,
                ell: class.ell(),
                n_eq: class.n_eq(),
                weight_tt_sr2: ratio(
                    self.engine.expected_power(c).tt,
                    self.spectrum.cl(class.ell()).tt,
                ),
                cl_in: est.map(|e| e.map_or(0.0, |e| e.cl_in)),
                cl_rec: est.map(|e| e.map_or(0.0, |e| e.cl_rec)),
            })
            .collect()
    }

    /// Noise rms of the broadband ReV_I unknown, averaged over classes (0 when noise-free).
    fn mean_sigma_vis(&self, noise: &[NoiseCovariance]) -> f64 {
        if noise.is_empty() {
            return 0.0;
        }
        let sum: f64 = noise
            .iter()
            .map(|cov| self.noise_sigma * cov[0][0].sqrt())
            .sum();
        sum / noise.len() as f64
    }
}

/// The ℓ bins: one per run of classes of equal |u| (the classes are sorted by |u|).
pub(crate) fn bin_ranges(classes: &[BaselineClass]) -> Vec<std::ops::Range<usize>> {
    let norm2 = |c: &BaselineClass| c.step[0] * c.step[0] + c.step[1] * c.step[1];
    let mut bins = Vec::new();
    let mut start = 0;
    while start < classes.len() {
        let len = classes[start..]
            .iter()
            .take_while(|c| norm2(c) == norm2(&classes[start]))
            .count();
        bins.push(start..start + len);
        start += len;
    }
    bins
}

/// Noise covariance per σ_s² of a class's broadband components, Re and Im of V_I, V_Q,
/// V_U in the layout's component order (2 s + part).
type NoiseCovariance = [[f64; 6]; 6];

/// Per class, the [`NoiseCovariance`] of its broadband components; empty when noise-free
/// (`noise_sigma` = 0).
fn noise_covariances(
    layout: &Layout,
    solver: &Solver,
    n_classes: usize,
    noise_sigma: f64,
) -> Vec<NoiseCovariance> {
    if noise_sigma == 0.0 {
        return Vec::new();
    }
    (0..n_classes)
        .map(|c| class_noise_covariance(layout, solver, c))
        .collect()
}

/// The [`NoiseCovariance`] of class `c`'s six broadband components, from one solve of the
/// six together.
fn class_noise_covariance(layout: &Layout, solver: &Solver, c: usize) -> NoiseCovariance {
    let combinations: Vec<Vec<(usize, f64)>> = (0..6)
        .map(|e| {
            let cols = layout.broadband_columns(c, e).into_iter();
            cols.map(|col| (col, 1.0)).collect()
        })
        .collect();
    let cov = solver.covariance_of(&combinations);
    std::array::from_fn(|k| std::array::from_fn(|l| cov[k][l]))
}

/// σ_s² × the noise variance of Re + Im of a broadband visibility combination Σ_s a_s V_s
/// (a over Stokes I, Q, U) of a class with noise covariance `cov`.
fn noise_power(cov: &NoiseCovariance, noise_sigma: f64, coeff: [f64; 3]) -> f64 {
    let part = |re_im: usize| -> f64 {
        let terms = (0..3).flat_map(|s| (0..3).map(move |t| (s, t)));
        terms
            .map(|(s, t)| coeff[s] * coeff[t] * cov[2 * s + re_im][2 * t + re_im])
            .sum()
    };
    noise_sigma * noise_sigma * (part(0) + part(1))
}

/// The noise-free CMB-sky reconstruction [map][class]: intensity + polarization parts.
fn noise_free(rec: &Reconstructed) -> Vec<Vec<[Complex64; 3]>> {
    rec.intensity
        .iter()
        .zip(&rec.polarization)
        .map(|(i, p)| {
            i.iter()
                .zip(p)
                .map(|(a, b)| [0, 1, 2].map(|s| a[s] + b[s]))
                .collect()
        })
        .collect()
}

/// Noisy reconstruction, flattened [map * n_classes + class] per Stokes; `noise` may be
/// empty (noise-free).
fn noisy_stokes(
    clean: &[Vec<[Complex64; 3]>],
    noise: &[Vec<[Complex64; 3]>],
) -> [Vec<Complex64>; 3] {
    [0, 1, 2].map(|s| {
        clean
            .iter()
            .enumerate()
            .flat_map(|(m, row)| {
                row.iter().enumerate().map(move |(c, v)| {
                    v[s] + noise.get(m).map_or(Complex64::default(), |n| n[c][s])
                })
            })
            .collect::<Vec<_>>()
    })
}

/// Mean |relative error| over the ℓ bins of `spectrum` (0 with no bin).
fn mean_abs_rel_err(spectra: &[SpectrumRow], spectrum: &str) -> f64 {
    let errs: Vec<f64> = spectra
        .iter()
        .filter(|r| r.spectrum == spectrum)
        .map(|r| r.rel_err.abs())
        .collect();
    ratio(errs.iter().sum(), errs.len() as f64)
}
