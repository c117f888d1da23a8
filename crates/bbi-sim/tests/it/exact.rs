//! The exact engine against closed-form limits and against the Monte-Carlo it predicts
//! (docs/physics.md, §Exact expectations).
//!
//! The exact bins are band powers E|V|²/∫|β̃|²; the MC normalizes by W_β = E|V|²/C_in, so
//! the exact expectation of an MC bin is C_in · rec/true, and its noise bias
//! noise · C_in/true. Same configuration and seed ⇒ same phase sequence: the exact engine
//! describes the very instrument the MC samples.
//!
//! The default tests use 12 frequency nodes (exact and MC share the nodes, so the
//! comparison holds for any node count) and 400 maps; the full-size runs (32 nodes, more
//! seeds) are `#[ignore]`d and print the numbers quoted in docs/physics.md:
//! `cargo test --release -p bbi-sim --test it exact -- --ignored --nocapture`.

use std::ops::Range;
use std::sync::OnceLock;

use bbi_physics::{Bandpass, Beam, PhaseLaw};
use bbi_results::EXACT_SCALARS;
use bbi_sim::{
    ExactBin, ExactResult, ExactSummary, HornArray, McConfig, McResult, Pipeline, Reconstruction,
    Sensitivity, SpectrumRow, exact, run,
};
use nalgebra::DMatrix;
use num_complex::Complex64;

const SPECTRA: [&str; 3] = ["TT", "EE", "BB"];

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

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn std_dev(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

fn covariance(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - mx) * (b - my))
        .sum::<f64>()
        / (x.len() - 1) as f64
}

/// (true, reconstructed, noise bias) of spectrum `s` (0 TT, 1 EE, 2 BB) of an exact bin.
fn parts(bin: &ExactBin, s: usize) -> (f64, f64, f64) {
    match s {
        0 => (bin.cl_true_tt, bin.cl_rec_tt, bin.noise_tt),
        1 => (bin.cl_true_ee, bin.cl_rec_ee, bin.noise_ee),
        _ => (bin.cl_true_bb, bin.cl_rec_bb, bin.noise_bb),
    }
}

fn classes_of(config: &McConfig) -> Vec<bbi_sim::BaselineClass> {
    HornArray {
        side: config.side(),
        spacing_lambda: config.horn_spacing_lambda,
    }
    .classes()
}

/// Classes of each ℓ bin: runs of equal |step| (the classes are sorted by it).
fn bin_classes(config: &McConfig) -> Vec<Range<usize>> {
    let classes = classes_of(config);
    let norm2 = |c: usize| classes[c].step[0].pow(2) + classes[c].step[1].pow(2);
    let mut bins: Vec<Range<usize>> = Vec::new();
    for c in 0..classes.len() {
        match bins.last_mut() {
            Some(bin) if norm2(bin.start) == norm2(c) => bin.end = c + 1,
            _ => bins.push(c..c + 1),
        }
    }
    bins
}

/// The MC's maps rebuilt from the pipeline's public stages (sky, visibilities, samples,
/// noise, one batched solve), to measure the scatter that `run` does not report.
struct Stages {
    /// Reconstructed broadband (I, E, B) [map][class] of the CMB sky plus noise, E/B on
    /// each class's angle as the estimator rotates them.
    ieb: Vec<Vec<[Complex64; 3]>>,
    /// Per map, Σ_classes |V̂_Q|² + |V̂_U|² from the unpolarized part of the samples alone.
    leak_pol: Vec<f64>,
    /// Per map, Σ_classes |V_I|² of the true broadband visibilities.
    leak_i: Vec<f64>,
}

fn stages(pipeline: &Pipeline, config: &McConfig) -> Stages {
    let (n_d, n_maps) = (pipeline.n_samples(), config.n_maps);
    let noisy = pipeline.noise_sigma() > 0.0;
    let mut all = DMatrix::zeros(n_d, n_maps);
    let mut intensity = DMatrix::zeros(n_d, n_maps);
    let mut leak_i = Vec::with_capacity(n_maps);
    for m in 0..n_maps {
        let vis = pipeline.visibilities(&pipeline.sky(m));
        leak_i.push(
            pipeline
                .true_broadband(&vis)
                .iter()
                .map(|v| v[0].norm_sqr())
                .sum(),
        );
        let s = pipeline.samples(&vis);
        let noise = if noisy {
            pipeline.noise(m)
        } else {
            vec![0.0; n_d]
        };
        for k in 0..n_d {
            intensity[(k, m)] = s.intensity[k];
            all[(k, m)] = s.intensity[k] + s.polarization[k] + noise[k];
        }
    }
    let solve = |s: &DMatrix<f64>| pipeline.solve(s).unwrap().0;
    let (all, intensity) = (solve(&all), solve(&intensity));
    let ieb = broadband_ieb(pipeline, config, &all);
    let leak_pol = (0..n_maps)
        .map(|m| {
            let v = pipeline.broadband(&intensity, m);
            v.iter().map(|x| x[1].norm_sqr() + x[2].norm_sqr()).sum()
        })
        .collect();
    Stages {
        ieb,
        leak_pol,
        leak_i,
    }
}

/// The broadband (I, E, B) [column][class] of every column of a solution, E and B on each
/// class's angle as the estimator rotates them.
fn broadband_ieb(
    pipeline: &Pipeline,
    config: &McConfig,
    solution: &DMatrix<f64>,
) -> Vec<Vec<[Complex64; 3]>> {
    let angles: Vec<(f64, f64)> = classes_of(config)
        .iter()
        .map(|c| (2.0 * c.angle()).sin_cos())
        .collect();
    (0..solution.ncols())
        .map(|m| {
            let v = pipeline.broadband(solution, m);
            v.iter()
                .zip(&angles)
                .map(|([i, q, u], (s2, c2))| [*i, c2 * q + s2 * u, -s2 * q + c2 * u])
                .collect()
        })
        .collect()
}

/// One MC bin value against its exact expectation.
#[derive(Debug, Clone)]
struct Compared {
    /// Spectrum index (0 TT, 1 EE, 2 BB).
    s: usize,
    /// Exact expectation of the MC value: C_in · rec/true.
    expected: f64,
    /// The MC value (`Pipeline::run`, as `run` returns it).
    mc: f64,
    /// Standard error of the MC value: the scatter of its per-map values over √N_maps.
    sigma: f64,
    /// The scatter of independent classes of circular Gaussian visibilities, (expected +
    /// noise)/√(N_maps · classes).
    sigma_pred: f64,
    /// The per-map estimates of this bin (their mean is `mc`).
    per_map: Vec<f64>,
    /// Exact noise bias in the MC's normalization.
    noise: f64,
    /// ∫|β̃|² of the bin (the exact normalization).
    kernel: f64,
    /// The exact bin.
    bin: ExactBin,
    /// The MC row.
    row: SpectrumRow,
}

impl Compared {
    fn name(&self) -> String {
        format!("{} ℓ={:.0}", SPECTRA[self.s], self.row.ell)
    }

    fn pull(&self) -> f64 {
        (self.mc - self.expected) / self.sigma
    }
}

/// The exact bin and MC class range of an MC row.
fn locate<'a>(
    ex: &'a ExactResult,
    mc: &McResult,
    bins: &[Range<usize>],
    row: &SpectrumRow,
) -> (&'a ExactBin, Range<usize>) {
    let same = |ell: f64| (ell - row.ell).abs() < 1e-9;
    let bin = ex.bins.iter().find(|b| same(b.ell)).expect("same bins");
    let classes = bins
        .iter()
        .find(|r| same(mc.classes[r.start].ell))
        .expect("bin classes");
    (bin, classes.clone())
}

/// The per-map estimates of one MC row. The MC's estimate of map m is
/// Ĉ_m = C_in (P_m/K − noise)/true, P_m the class mean of |V̂|², noise the exact bias and
/// K = ∫|β̃|² of the bin taken from the MC's own TT weight, K = W_TT C_in,TT/true_TT.
/// Their mean must be the MC's value (to 1e-9 of the raw power).
fn per_map_row(
    ex: &ExactResult,
    mc: &McResult,
    bins: &[Range<usize>],
    maps: &Stages,
    row: &SpectrumRow,
) -> Compared {
    let (bin, classes) = locate(ex, mc, bins, row);
    let s = SPECTRA.iter().position(|x| *x == row.spectrum).unwrap();
    let tt_row = mc
        .spectra
        .iter()
        .find(|r| r.spectrum == "TT" && (r.ell - row.ell).abs() < 1e-9)
        .expect("TT row");
    let weights: Vec<f64> = mc.classes[classes.clone()]
        .iter()
        .map(|c| c.weight_tt_sr2)
        .collect();
    let kernel = mean(&weights) * tt_row.cl_in / bin.cl_true_tt;
    let (truth, rec, noise) = parts(bin, s);
    let scale = row.cl_in / truth;
    let raw: Vec<f64> = maps
        .ieb
        .iter()
        .map(|v| {
            let p: Vec<f64> = v[classes.clone()].iter().map(|c| c[s].norm_sqr()).collect();
            mean(&p)
        })
        .collect();
    let per_map: Vec<f64> = raw.iter().map(|p| scale * (p / kernel - noise)).collect();
    let rebuilt = mean(&per_map);
    assert!(
        (rebuilt - row.cl_rec).abs() <= 1e-9 * scale * mean(&raw) / kernel,
        "{} ℓ={}: per-map mean {rebuilt:e} vs MC {:e}",
        row.spectrum,
        row.ell,
        row.cl_rec
    );
    let expected = scale * rec;
    Compared {
        s,
        expected,
        mc: row.cl_rec,
        sigma: std_dev(&per_map) / (per_map.len() as f64).sqrt(),
        sigma_pred: (expected + scale * noise) / ((per_map.len() * row.n_classes) as f64).sqrt(),
        per_map,
        noise: scale * noise,
        kernel,
        bin: *bin,
        row: row.clone(),
    }
}

/// One configuration evaluated both ways.
struct Case {
    config: McConfig,
    ex: ExactResult,
    mc: McResult,
    maps: Stages,
    compared: Vec<Compared>,
}

impl Case {
    /// The MC is `Pipeline::run` (what `run` returns, without its finiteness check) on the
    /// pipeline that the stages then replay.
    fn new(config: McConfig) -> Self {
        let ex = exact_of(&config);
        let pipeline = Pipeline::new(&config).unwrap();
        let mc = pipeline.run().unwrap();
        if config.net_uk_sqrt_s.is_some() {
            // `noisy` spread the observing time over the N_d it predicted.
            let t = config.sample_time_s * pipeline.n_samples() as f64;
            assert!((t / Sensitivity::default().observing_time_s - 1.0).abs() < 1e-12);
        }
        let maps = stages(&pipeline, &config);
        let bins = bin_classes(&config);
        let compared = mc
            .spectra
            .iter()
            .map(|row| per_map_row(&ex, &mc, &bins, &maps, row))
            .collect();
        Self {
            config,
            ex,
            mc,
            maps,
            compared,
        }
    }

    /// Bins whose MC value lies more than 3σ from the exact expectation.
    fn outside_3_sigma(&self) -> Vec<String> {
        self.compared
            .iter()
            .filter(|c| c.pull().abs() > 3.0)
            .map(|c| format!("{}: pull {:.2}", c.name(), c.pull()))
            .collect()
    }

    /// The MC leakage rebuilt from the stages, and its standard error (delta method for
    /// the ratio of the two per-map sums, √ taken).
    fn mc_leakage(&self) -> (f64, f64) {
        let (a, b) = (&self.maps.leak_pol, &self.maps.leak_i);
        let (ma, mb) = (mean(a), mean(b));
        let n = a.len() as f64;
        let rel_var = (covariance(a, a) / (ma * ma) + covariance(b, b) / (mb * mb)
            - 2.0 * covariance(a, b) / (ma * mb))
            / n;
        let leakage = (ma / mb).sqrt();
        (leakage, 0.5 * rel_var.sqrt() * leakage)
    }
}

/// Mean over the bins of |MC − exact| with `n` maps, in units of each bin's per-map
/// scatter (a fixed scale per bin, so that noise-dominated bins weigh as much as the
/// others): the MC values of the disjoint blocks of `n` consecutive maps, their gaps
/// averaged over the blocks.
fn mean_gap(case: &Case, n: usize) -> f64 {
    let blocks = case.config.n_maps / n;
    let gaps: Vec<f64> = case
        .compared
        .iter()
        .flat_map(|c| {
            let scale = std_dev(&c.per_map);
            (0..blocks)
                .map(move |k| (mean(&c.per_map[k * n..(k + 1) * n]) - c.expected).abs() / scale)
        })
        .collect();
    mean(&gaps)
}

// --- The cases of the default tests (each computed once, shared by the tests) ----------

const N_MAPS: usize = 400;
const N_FREQ: usize = 12;

/// The paper's configuration: linear law, extended matrix with 5 sub-bands.
fn paper_case() -> &'static Case {
    static CASE: OnceLock<Case> = OnceLock::new();
    CASE.get_or_init(|| {
        Case::new(McConfig {
            n_maps: N_MAPS,
            n_freq: N_FREQ,
            seed: 1,
            ..paper(PhaseLaw::Linear, 5, Some(Reconstruction::Extended))
        })
    })
}

/// Linear law, monochromatic matrix: polarization biased up by tens.
fn mono_case() -> &'static Case {
    static CASE: OnceLock<Case> = OnceLock::new();
    CASE.get_or_init(|| {
        Case::new(McConfig {
            n_maps: N_MAPS,
            n_freq: N_FREQ,
            seed: 2,
            ..paper(PhaseLaw::Linear, 1, Some(Reconstruction::Monochromatic))
        })
    })
}

/// A 30% top-hat band, delay lines over two turns, 3 sub-bands: a residual bias of
/// 0.29 (EE) and 12.6 (BB) that the MC must see.
fn top_hat_case() -> &'static Case {
    static CASE: OnceLock<Case> = OnceLock::new();
    CASE.get_or_init(|| {
        Case::new(McConfig {
            n_maps: N_MAPS,
            n_freq: N_FREQ,
            seed: 3,
            bandpass: Bandpass::TopHat { bandwidth: 0.3 },
            phase_range_turns: 2.0,
            ..paper(PhaseLaw::Linear, 3, Some(Reconstruction::Extended))
        })
    })
}

/// `config` with the noise of the exact engine's sensitivity model: NET 300 μK√s and the
/// one-year observing time spread over its N_d = 4 × unknowns samples (the cases check
/// that N_d). The noise is then comparable to the EE signal at low ℓ and dominates BB and
/// the high-ℓ bins.
fn noisy(config: McConfig) -> McConfig {
    let n_classes = classes_of(&config).len();
    let n_unknowns = match config.reconstruction_kind() {
        Reconstruction::Monochromatic => 8 * n_classes,
        Reconstruction::Extended => (2 * config.n_subbands + 6) * n_classes,
        Reconstruction::Full => 8 * config.n_subbands * n_classes,
    };
    let n_d = config.resolve_samples(n_unknowns).unwrap();
    let sensitivity = Sensitivity::default();
    McConfig {
        net_uk_sqrt_s: Some(sensitivity.net_bi_20_uk_sqrt_s),
        sample_time_s: sensitivity.observing_time_s / n_d as f64,
        ..config
    }
}

/// The paper's configuration with noise.
fn noisy_paper_case() -> &'static Case {
    static CASE: OnceLock<Case> = OnceLock::new();
    CASE.get_or_init(|| {
        Case::new(noisy(McConfig {
            n_maps: N_MAPS,
            n_freq: N_FREQ,
            seed: 4,
            ..paper(PhaseLaw::Linear, 5, Some(Reconstruction::Extended))
        }))
    })
}

/// Achromatic shifters and the monochromatic matrix with noise: the paper's noise model's
/// own assumptions (coherent scheme, no sub-bands).
fn noisy_constant_case() -> &'static Case {
    static CASE: OnceLock<Case> = OnceLock::new();
    CASE.get_or_init(|| {
        Case::new(noisy(McConfig {
            n_maps: N_MAPS,
            n_freq: N_FREQ,
            seed: 5,
            ..McConfig::default()
        }))
    })
}

// --- Constant law: the reconstruction is the identity ----------------------------------

/// Constant-law configurations (the default: Gaussian 20% band; a 30% top-hat band with
/// the auto terms) and their exact evaluations, shared by two tests.
fn constant_law_cases() -> &'static [(McConfig, ExactResult); 2] {
    static CASES: OnceLock<[(McConfig, ExactResult); 2]> = OnceLock::new();
    CASES.get_or_init(|| {
        [
            McConfig::default(),
            McConfig {
                bandpass: Bandpass::TopHat { bandwidth: 0.3 },
                auto_terms: true,
                ..McConfig::default()
            },
        ]
        .map(|config| {
            let ex = exact_of(&config);
            (config, ex)
        })
    })
}

/// Every bias of an exact evaluation that must vanish when L = L_true.
fn assert_unbiased(config: &McConfig, ex: &ExactResult) {
    for bin in &ex.bins {
        for (s, name) in SPECTRA.iter().enumerate() {
            let (truth, rec, noise) = parts(bin, s);
            assert!(
                (rec / truth - 1.0).abs() <= 1e-10,
                "{name} ℓ={}: rec/true − 1 = {:e} ({config:?})",
                bin.ell,
                rec / truth - 1.0
            );
            assert_eq!(noise, 0.0, "noise-free");
        }
        let scale = (bin.cl_true_tt * bin.cl_true_ee).sqrt();
        assert!((bin.cl_rec_te - bin.cl_true_te).abs() <= 1e-10 * scale);
    }
    let s = &ex.summary;
    let zeros = [
        ("leakage", s.leakage),
        ("vis_rel_err_i", s.vis_rel_err_i),
        ("vis_rel_err_pol", s.vis_rel_err_pol),
        ("bias_tt", s.bias_tt),
        ("bias_ee", s.bias_ee),
        ("bias_bb", s.bias_bb),
        ("pol_power_bias − 1", s.pol_power_bias - 1.0),
        ("r_spurious", s.r_spurious),
        // A power ratio: 1e-20 is an amplitude of 1e-10.
        (
            "eb_leakage_reconstruction / 1e-10",
            s.eb_leakage_reconstruction / 1e-10,
        ),
    ];
    for (name, value) in zeros {
        assert!(value.abs() <= 1e-10, "{name} = {value:e} ({config:?})");
    }
    // The same matrix: Cholesky of its AᵀA against the QR of A.
    for p in [
        s.noise_penalty_i,
        s.noise_penalty_pol,
        s.noise_penalty_i_broadband,
    ] {
        assert!((p - 1.0).abs() <= 1e-12, "penalty {p} ({config:?})");
    }
}

#[test]
fn constant_law_monochromatic_is_unbiased_to_rounding() {
    for (config, ex) in constant_law_cases() {
        assert_unbiased(config, ex);
    }
}

#[test]
fn constant_law_is_unbiased_for_other_phase_schemes() {
    let small = McConfig {
        n_horns: 9,
        ..McConfig::default()
    };
    for config in [
        McConfig {
            phase_scheme: bbi_sim::PhaseScheme::Affine,
            n_phases: 7,
            ..small.clone()
        },
        McConfig {
            phase_scheme: bbi_sim::PhaseScheme::Random,
            beam_frequency_scaling: true,
            ..small
        },
    ] {
        assert_unbiased(&config, &exact_of(&config));
    }
}

/// ∫|β̃|² d²w of the approximate kernel, closed forms: Ω/(2κ1) = Ω_s/2 for a Gaussian
/// band (the paper's appendix); for a top-hat of width b, (Ω/2) E[e^{−k(x−x')²}] with
/// x − x' triangular on [−b, b] and k = πΩu²/2 = Ωℓ²/8π, which is not Ω_s/2 (19% above
/// it at ℓ = 213 for b = 0.3).
fn kernel_power(omega: f64, bandpass: &Bandpass, ell: f64) -> f64 {
    use std::f64::consts::PI;
    match *bandpass {
        Bandpass::Gaussian { bandwidth } => {
            omega / (2.0 * bbi_physics::kappa1_gaussian(omega, bandwidth, ell))
        }
        Bandpass::TopHat { bandwidth: b } => {
            let k = omega * ell * ell / (8.0 * PI);
            let mean = 2.0 / (b * b)
                * (b * PI.sqrt() / (2.0 * k.sqrt()) * libm::erf(b * k.sqrt())
                    - (1.0 - (-k * b * b).exp()) / (2.0 * k));
            0.5 * omega * mean
        }
        Bandpass::Tabulated { .. } => unreachable!("no closed form"),
    }
}

/// The exact band powers are E|V|²/∫|β̃|²: the bin's ∫|β̃|², read from the MC's TT weight
/// (K = W_TT C_in/true_TT, two independent sums over the uv grid), is the kernel's closed
/// form.
#[test]
fn band_power_normalization_matches_the_kernel_closed_forms() {
    for (config, ex) in constant_law_cases() {
        let mc = run(&McConfig {
            n_maps: 1,
            ..config.clone()
        })
        .unwrap();
        let bandpass = &config.bandpass;
        let omega = Beam::from_fwhm_deg(config.fwhm_deg, false)
            .unwrap()
            .omega_sr;
        let bins = bin_classes(config);
        for row in mc.spectra.iter().filter(|r| r.spectrum == "TT") {
            let (bin, classes) = locate(ex, &mc, &bins, row);
            let weights: Vec<f64> = mc.classes[classes]
                .iter()
                .map(|c| c.weight_tt_sr2)
                .collect();
            let kernel = mean(&weights) * row.cl_in / bin.cl_true_tt;
            let closed = kernel_power(omega, bandpass, row.ell);
            assert!(
                (kernel / closed - 1.0).abs() <= 1e-6,
                "{bandpass:?} ℓ={}: ∫|β̃|² {kernel:e} vs closed form {closed:e}",
                row.ell
            );
        }
    }
}

// --- Exact expectations against the MC means -------------------------------------------

/// The largest |C_in − expected| over σ_MC: by how many σ the comparison resolves the
/// reconstruction bias (an engine blind to it would miss the MC by that much).
fn resolved_bias(case: &Case) -> f64 {
    case.compared
        .iter()
        .map(|c| (c.expected - c.row.cl_in).abs() / c.sigma)
        .fold(0.0, f64::max)
}

/// ≥ 95% of the bins within 3σ_MC of the exact expectation (with 27 bins: at most one
/// outside), and a σ_MC that is the expected scatter: the measured per-map scatter within
/// [0.8, 1.5] of (expected + noise)/√(N_maps · classes), the scatter of independent
/// classes (above 1 where the leakage or the noise correlates the classes of a bin).
fn assert_matches_mc(case: &Case) {
    let outside = case.outside_3_sigma();
    let n = case.compared.len();
    assert!(
        (n - outside.len()) as f64 >= 0.95 * n as f64,
        "{} of {n} bins outside 3σ: {outside:?}",
        outside.len()
    );
    for c in &case.compared {
        let ratio = c.sigma / c.sigma_pred;
        assert!(
            (0.8..1.5).contains(&ratio),
            "{}: σ_MC {:e} vs independent classes {:e}",
            c.name(),
            c.sigma,
            c.sigma_pred
        );
    }
}

#[test]
fn paper_configuration_mc_means_are_the_exact_expectations() {
    let case = paper_case();
    assert_eq!(case.compared.len(), 27);
    assert_matches_mc(case);
    // BB at ℓ = 213 is reconstructed ~3× too high.
    assert!(resolved_bias(case) > 10.0, "{}", resolved_bias(case));
}

#[test]
fn linear_law_monochromatic_mc_means_are_the_exact_expectations() {
    let case = mono_case();
    assert_matches_mc(case);
    assert!(case.ex.summary.bias_ee > 10.0, "EE biased by tens");
    assert!(resolved_bias(case) > 10.0, "{}", resolved_bias(case));
}

#[test]
fn top_hat_band_mc_means_are_the_exact_expectations() {
    let case = top_hat_case();
    assert_matches_mc(case);
    assert!(resolved_bias(case) > 10.0, "{}", resolved_bias(case));
}

/// The gap between the MC mean and the exact value is the MC's sample variance: it falls
/// as 1/√N_maps. Statistic: the mean gap of [`mean_gap`] over the bins of the five cases
/// of these tests (independent seeds 1–5, noise-free and noisy) with 100 maps (averaged
/// over the four disjoint 100-map blocks of each run) over the same with all 400.
/// Expected 2. Its seed-to-seed scatter is 0.44 for one case (12 seeds, measured by the
/// ignored `full_size_gap_falls_as_one_over_root_n`), 0.2 for five: the tolerance ±0.6 is
/// 3σ (this statistic is 1.86). A floor in the gap (an exact engine off by ≳ 1σ of the 400-map MC in every bin)
/// would bring the ratio below 1.4.
#[test]
fn mc_gap_to_exact_falls_as_one_over_root_n_maps() {
    let cases = [
        paper_case(),
        mono_case(),
        top_hat_case(),
        noisy_paper_case(),
        noisy_constant_case(),
    ];
    let gap = |n: usize| cases.iter().map(|c| mean_gap(c, n)).sum::<f64>();
    let ratio = gap(100) / gap(400);
    assert!(
        (1.4..=2.6).contains(&ratio),
        "gap ratio 100/400 maps = {ratio}"
    );
    // The first block is what the MC reports for 100 maps (map m is the same sky
    // whatever N_maps is).
    let case = mono_case();
    let hundred = run(&McConfig {
        n_maps: 100,
        ..case.config.clone()
    })
    .unwrap();
    for (row, c) in hundred.spectra.iter().zip(&case.compared) {
        let block = mean(&c.per_map[..100]);
        assert!((row.cl_rec - block).abs() <= 1e-9 * c.expected.abs().max(c.sigma));
    }
}

// --- Leakage ---------------------------------------------------------------------------

/// Exact I → P leakage against the MC's, where the MC resolves it: its standard error
/// (from the per-map sums) is ≤ 1/30 of it, so that 10% is ≥ 3σ.
#[test]
fn exact_leakage_equals_mc_leakage() {
    for case in [mono_case(), paper_case()] {
        let (leakage, sigma) = case.mc_leakage();
        assert!((leakage / case.mc.summary.leakage - 1.0).abs() <= 1e-9);
        assert!(
            sigma <= leakage / 30.0,
            "MC leakage {leakage:e} ± {sigma:e}"
        );
        let exact = case.ex.summary.leakage;
        assert!(
            (exact / leakage - 1.0).abs() <= 0.10,
            "exact {exact:e} vs MC {leakage:e} ± {sigma:e}"
        );
    }
}

/// The extended matrix with n_vsb = 1, 2, 3 sub-bands (seed 1, as the paper case, whose
/// 5 sub-bands complete the series): configuration (100 maps), exact evaluation and MC
/// leakage.
fn sub_band_series() -> &'static [(McConfig, ExactResult, f64); 3] {
    static SERIES: OnceLock<[(McConfig, ExactResult, f64); 3]> = OnceLock::new();
    SERIES.get_or_init(|| {
        [1, 2, 3].map(|n| {
            let config = McConfig {
                n_maps: 100,
                n_freq: N_FREQ,
                seed: 1,
                ..paper(PhaseLaw::Linear, n, Some(Reconstruction::Extended))
            };
            let ex = exact_of(&config);
            let leakage = run(&config).unwrap().summary.leakage;
            (config, ex, leakage)
        })
    })
}

/// The leakage falls with n_vsb = 1, 2, 3, 5 (extended matrix) in the exact engine as in
/// the MC (100 maps; 400 for n_vsb = 5), and the two agree within 10% at every n_vsb: the
/// MC's standard error at 100 maps is ≈ 2.7% (1.3% at 400 maps for n_vsb = 1, 2, measured
/// as in [`exact_leakage_equals_mc_leakage`]), so 10% is ≳ 3.5σ.
#[test]
fn exact_leakage_falls_with_sub_bands_like_the_mc() {
    let paper = paper_case();
    let series: Vec<(usize, f64, f64)> = sub_band_series()
        .iter()
        .map(|(config, ex, mc)| (config.n_subbands, ex.summary.leakage, *mc))
        .chain([(5, paper.ex.summary.leakage, paper.mc.summary.leakage)])
        .collect();
    for pair in series.windows(2) {
        let ((_, e0, m0), (n, e1, m1)) = (pair[0], pair[1]);
        assert!(e1 < e0 && m1 < m0, "n_vsb {n}: {series:?}");
    }
    for (n, exact, mc) in &series {
        assert!(
            (exact / mc - 1.0).abs() <= 0.10,
            "n_vsb {n}: {exact:e} vs {mc:e}"
        );
    }
}

// --- Noise -----------------------------------------------------------------------------

/// With noise, the MC subtracts the noise bias: its de-biased mean is the exact noise-free
/// expectation (≥ 95% of the bins within 3σ, σ from the per-map scatter, which includes
/// the noise). Bias subtraction matters: the largest noise bias is many σ.
#[test]
fn noisy_mc_is_debiased_to_the_exact_expectation() {
    for case in [noisy_paper_case(), noisy_constant_case()] {
        assert_matches_mc(case);
        let resolved = case
            .compared
            .iter()
            .map(|c| c.noise / c.sigma)
            .fold(0.0, f64::max);
        assert!(resolved > 30.0, "noise bias resolved by {resolved}σ");
        let dominated = case
            .compared
            .iter()
            .filter(|c| c.noise > c.expected)
            .count();
        assert!(dominated >= 5, "noise dominated in {dominated} bins only");
    }
}

/// The exact noise bias is the noise power of the reconstruction: 1000 noise-only draws of
/// the noisy paper configuration, solved and rotated as the estimator does; per bin and
/// spectrum, the draws' mean of (class mean of |n̂_X|²)/∫|β̃|² is the exact `noise_X`
/// within 4 standard errors (the draws' scatter over √1000), in every bin.
#[test]
fn exact_noise_bias_is_the_reconstructed_noise_power() {
    let case = noisy_paper_case();
    let pipeline = Pipeline::new(&case.config).unwrap();
    let draws = 1000;
    let mut noise = DMatrix::zeros(pipeline.n_samples(), draws);
    for m in 0..draws {
        noise.column_mut(m).copy_from_slice(&pipeline.noise(m));
    }
    let ieb = broadband_ieb(&pipeline, &case.config, &pipeline.solve(&noise).unwrap().0);
    let bins = bin_classes(&case.config);
    for c in &case.compared {
        let (_, classes) = locate(&case.ex, &case.mc, &bins, &c.row);
        let power: Vec<f64> = ieb
            .iter()
            .map(|v| {
                let p: Vec<f64> = v[classes.clone()]
                    .iter()
                    .map(|x| x[c.s].norm_sqr())
                    .collect();
                mean(&p) / c.kernel
            })
            .collect();
        let (measured, sigma) = (mean(&power), std_dev(&power) / (draws as f64).sqrt());
        let exact = parts(&c.bin, c.s).2;
        assert!(
            (measured - exact).abs() <= 4.0 * sigma,
            "{}: noise power {measured:e} ± {sigma:e} vs exact {exact:e}",
            c.name()
        );
    }
}

/// The paper's ΔC_ℓ^BI (eq. sensfirst) for the MC's own instrument and noise, for the mean
/// of its n_maps maps, in the MC's normalization, and its noise term:
/// √(2/N_≠)(C + 2σ_V²κ1/Ω) with σ_V = σ_s/(N_eq √N_d) (eq. sigmavbi for t = N_d t_s),
/// C the expected MC value and N_≠ = 2 n_classes n_maps (the paper counts the uv cells of
/// the whole annulus, u and −u; a class measures both, V(−u) = V(u)*).
fn paper_delta_cl(case: &Case, c: &Compared) -> (f64, f64) {
    let config = &case.config;
    let omega = Beam::from_fwhm_deg(config.fwhm_deg, config.beam_frequency_scaling)
        .unwrap()
        .omega_sr;
    let net = config.net_uk_sqrt_s.unwrap_or(0.0);
    let sigma_s = (config.n_horns as f64).sqrt() * net * omega / config.sample_time_s.sqrt();
    let sigma_v = sigma_s / (c.bin.n_eq * (case.mc.summary.n_samples as f64).sqrt());
    let (truth, _, _) = parts(&c.bin, c.s);
    let noise = c.row.cl_in / truth * 2.0 * sigma_v * sigma_v * c.bin.kappa1 / omega;
    let modes = 2.0 * (c.row.n_classes * config.n_maps) as f64;
    ((2.0 / modes).sqrt() * (c.expected + noise), noise)
}

/// The paper's noise term against the MC's noise power N (its exact noise bias): their
/// ratio is 2 N_d/(N_d − 8N_≠ − 1) × penalty. 2: |V̂|² holds the noise of Re V̂ and Im V̂,
/// while σ_V of eq. sigmavbi is that of one component (the diagonal of (AᵀA)⁻¹). The
/// Wishart factor: a random design has E[(AᵀA)⁻¹] = N_d/(N_d − n − 1) × (N_d N_eq²)⁻¹ where
/// the paper takes AᵀA = N_d N_eq² I (n = 8N_≠ unknowns of the monochromatic matrix). The
/// penalty of the reconstruction against the monochromatic matrix of the same samples:
/// `noise_penalty_i_broadband` for TT, `noise_penalty_pol` for EE and BB (means over the
/// classes; 15% per bin).
fn assert_noise_ratio(case: &Case, c: &Compared, noise_paper: f64) {
    let s = &case.ex.summary;
    let n_d = s.n_samples as f64;
    let n_mono = 8.0 * case.mc.classes.len() as f64;
    let penalty = if c.s == 0 {
        s.noise_penalty_i_broadband
    } else {
        s.noise_penalty_pol
    };
    let predicted = 2.0 * n_d / (n_d - n_mono - 1.0) * penalty;
    let ratio = c.noise / noise_paper;
    assert!(
        (ratio / predicted - 1.0).abs() <= 0.15,
        "{}: N_MC/N_paper = {ratio} vs {predicted}",
        c.name()
    );
}

/// The scatter of the noisy MC's bins against the paper's ΔC_ℓ^BI for the MC's own noise
/// ([`paper_delta_cl`]). Where the noise is < 5% of the signal both are the sample
/// variance: within 20% (every TT bin of the constant law, the two lowest of the paper's
/// configuration). Elsewhere the measured scatter is (C + N)/√(classes · maps), which
/// [`assert_matches_mc`] checks, and N is larger than the paper's noise term by the
/// factors of [`assert_noise_ratio`].
#[test]
fn noisy_scatter_against_the_paper_delta_cl() {
    for case in [noisy_constant_case(), noisy_paper_case()] {
        let mut signal_dominated = 0;
        for c in &case.compared {
            let (delta_cl, noise_paper) = paper_delta_cl(case, c);
            if c.noise < 0.05 * c.expected {
                signal_dominated += 1;
                assert!(
                    (c.sigma / delta_cl - 1.0).abs() <= 0.2,
                    "{}: σ_MC {:e} vs ΔC^BI {delta_cl:e}",
                    c.name(),
                    c.sigma
                );
            }
            assert_noise_ratio(case, c, noise_paper);
        }
        assert!(signal_dominated >= 2, "{signal_dominated}");
    }
}

// --- Noise penalties -------------------------------------------------------------------

/// The Q, U unknowns keep monochromatic columns in the extended matrix, so with uniform
/// phases their penalty is the Wishart ratio of the two matrices' sizes (E[(AᵀA)⁻¹] ∝
/// 1/(N_d − n − 1)): (N_d − 8N_≠ − 1)/(N_d − n − 1), within 2%. One sub-band is the
/// monochromatic matrix: every penalty is 1.
#[test]
fn polarization_noise_penalty_is_the_wishart_ratio() {
    for (config, ex, _) in sub_band_series() {
        let s = &ex.summary;
        let (n_d, n) = (s.n_samples as f64, s.n_unknowns as f64);
        let predicted = (n_d - 8.0 * 24.0 - 1.0) / (n_d - n - 1.0);
        assert!(
            (s.noise_penalty_pol / predicted - 1.0).abs() <= 0.02,
            "n_vsb {}: {} vs {predicted}",
            config.n_subbands,
            s.noise_penalty_pol
        );
        if config.n_subbands == 1 {
            for p in [s.noise_penalty_i, s.noise_penalty_i_broadband] {
                assert!((p - 1.0).abs() <= 1e-12, "{p}");
            }
        }
    }
}

// --- Full-size measurements (ignored; quoted in docs/physics.md) -----------------------

/// The default tests' case configurations at full size: 32 frequency nodes.
fn full_size(config: &McConfig) -> McConfig {
    McConfig {
        n_freq: 32,
        ..config.clone()
    }
}

#[allow(clippy::print_stdout, reason = "prints the numbers quoted in the docs")]
fn print_case(title: &str, case: &Case) {
    let (leakage, sigma) = case.mc_leakage();
    println!(
        "{title}: {} unknowns, N_d {}, cond {:.3e}; leakage exact {:.4e}, MC {leakage:.4e} ± \
         {sigma:.1e}; outside 3σ: {:?}; largest resolved bias {:.0}σ",
        case.ex.summary.n_unknowns,
        case.ex.summary.n_samples,
        case.ex.summary.condition_number,
        case.ex.summary.leakage,
        case.outside_3_sigma(),
        resolved_bias(case)
    );
    println!("  bin        C_in        exact       MC          σ_MC       pull   σ/σ_pred");
    for c in &case.compared {
        println!(
            "  {:10} {:.4e}  {:.4e}  {:.4e}  {:.2e}  {:5.2}  {:.3}",
            c.name(),
            c.row.cl_in,
            c.expected,
            c.mc,
            c.sigma,
            c.pull(),
            c.sigma / c.sigma_pred
        );
    }
}

/// `cargo test --release -p bbi-sim --test it full_size_exact_against_mc -- --ignored
/// --nocapture`
#[test]
#[ignore = "full size (32 nodes, 400 maps); run in release"]
fn full_size_exact_against_mc() {
    let cases = [
        ("paper configuration", paper_case()),
        ("linear law, monochromatic", mono_case()),
        ("30% top-hat, 3 sub-bands, 2 turns", top_hat_case()),
    ];
    for (title, small) in cases {
        let case = Case::new(full_size(&small.config));
        print_case(title, &case);
        assert_matches_mc(&case);
    }
}

/// The seed-to-seed scatter of the gap statistic of
/// [`mc_gap_to_exact_falls_as_one_over_root_n_maps`]: 12 seeds over the three noise-free
/// case configurations (12 nodes, as the default test), the ratio per seed, per
/// group of four consecutive seeds and pooled.
#[test]
#[ignore = "measurement (12 × 400 maps); run in release"]
#[allow(clippy::print_stdout, reason = "prints the numbers quoted in the docs")]
fn full_size_gap_falls_as_one_over_root_n() {
    let configs = [paper_case(), mono_case(), top_hat_case()].map(|c| c.config.clone());
    let mut gaps = Vec::new();
    for seed in 1..=12_u64 {
        let config = McConfig {
            seed,
            ..configs[(seed as usize - 1) % 3].clone()
        };
        let case = Case::new(config);
        let (g100, g400) = (mean_gap(&case, 100), mean_gap(&case, 400));
        println!(
            "seed {seed:2}: gap 100 maps {g100:.4e}, 400 maps {g400:.4e}, ratio {:.3}",
            g100 / g400
        );
        gaps.push((g100, g400));
    }
    let groups: Vec<f64> = gaps
        .chunks(4)
        .map(|g| g.iter().map(|x| x.0).sum::<f64>() / g.iter().map(|x| x.1).sum::<f64>())
        .collect();
    let pooled = gaps.iter().map(|x| x.0).sum::<f64>() / gaps.iter().map(|x| x.1).sum::<f64>();
    let singles: Vec<f64> = gaps.iter().map(|x| x.0 / x.1).collect();
    println!(
        "per seed: mean {:.3} sd {:.3}; groups of 4: {groups:.3?}, sd {:.3}; pooled {pooled:.3}",
        mean(&singles),
        std_dev(&singles),
        std_dev(&groups)
    );
    // 12 seeds: σ ≈ 0.44/√12 = 0.13.
    assert!((1.6..=2.4).contains(&pooled), "pooled ratio {pooled}");
}

/// `cargo test --release -p bbi-sim --test it full_size_leakage -- --ignored --nocapture`
#[test]
#[ignore = "full size (32 nodes, 400 maps); run in release"]
#[allow(clippy::print_stdout, reason = "prints the numbers quoted in the docs")]
fn full_size_leakage_falls_with_sub_bands() {
    let mut last = f64::INFINITY;
    for n in [1, 2, 3, 5] {
        let case = Case::new(McConfig {
            n_maps: N_MAPS,
            ..paper(PhaseLaw::Linear, n, Some(Reconstruction::Extended))
        });
        let (mc, sigma) = case.mc_leakage();
        let exact = case.ex.summary.leakage;
        println!(
            "n_vsb {n}: exact {exact:.4e}, MC {mc:.4e} ± {sigma:.2e} ({:+.2}σ, exact/MC − 1 = \
             {:+.4}), cond {:.3e}",
            (mc - exact) / sigma,
            exact / mc - 1.0,
            case.ex.summary.condition_number
        );
        assert!(exact < last && (exact / mc - 1.0).abs() <= 0.10);
        last = exact;
    }
}

/// `cargo test --release -p bbi-sim --test it full_size_noisy -- --ignored --nocapture`
#[test]
#[ignore = "full size (32 nodes, 400 maps); run in release"]
#[allow(clippy::print_stdout, reason = "prints the numbers quoted in the docs")]
fn full_size_noisy_scatter() {
    for (title, small) in [
        ("noisy constant law", noisy_constant_case()),
        ("noisy paper configuration", noisy_paper_case()),
    ] {
        let case = Case::new(full_size(&small.config));
        let s = &case.ex.summary;
        println!(
            "{title}: N_d {}, penalties I broadband {:.2}, pol {:.4}; outside 3σ: {:?}",
            s.n_samples,
            s.noise_penalty_i_broadband,
            s.noise_penalty_pol,
            case.outside_3_sigma()
        );
        println!("  bin        N/S       pull   σ_MC      ΔC_paper  σ/ΔC   σ/σ_pred  N/N_paper");
        for c in &case.compared {
            let (delta_cl, noise_paper) = paper_delta_cl(&case, c);
            println!(
                "  {:10} {:.2e}  {:5.2}  {:.2e}  {:.2e}  {:.3}  {:.3}     {:.3}",
                c.name(),
                c.noise / c.expected,
                c.pull(),
                c.sigma,
                delta_cl,
                c.sigma / delta_cl,
                c.sigma / c.sigma_pred,
                c.noise / noise_paper
            );
            assert_noise_ratio(&case, c, noise_paper);
        }
        assert_matches_mc(&case);
    }
}

/// Paper §3.2 ("Sensitivity issue"): a sub-band's visibility has σ_V × n_vsb and the
/// recombined broadband one σ_V × √n_vsb, for nearly orthogonal sub-band columns. Measured:
/// √ of `noise_penalty_i` (one sub-band's partial-sum unknown) and of
/// `noise_penalty_i_broadband`, linear law, extended matrix, against the monochromatic
/// matrix of the same samples. `cargo test --release -p bbi-sim --test it
/// subband_noise_penalty_table -- --ignored --nocapture`
#[test]
#[ignore = "measurement; run in release"]
#[allow(clippy::print_stdout, reason = "prints the table quoted in the docs")]
fn subband_noise_penalty_table() {
    println!("| turns | n_vsb | √pen_i | √pen_i_broadband | √n_vsb | pen_pol (Wishart) | cond |");
    println!("|---|---|---|---|---|---|---|");
    for turns in [1.0, 4.0, 8.0, 9.7] {
        for n in 1..=6 {
            print_penalties(turns, n);
        }
    }
    // n_vsb = 5 over the phase range: for 7–9 turns (N_φ = 15) the phase step reaches π at
    // a sub-band barycentre.
    for turns in [2.0, 4.3, 6.1, 7.0, 7.7, 8.3, 9.0, 10.3, 11.0, 12.2] {
        print_penalties(turns, 5);
    }
}

#[allow(clippy::print_stdout, reason = "prints the table quoted in the docs")]
fn print_penalties(turns: f64, n: usize) {
    let config = McConfig {
        phase_range_turns: turns,
        ..paper(PhaseLaw::Linear, n, Some(Reconstruction::Extended))
    };
    let s = exact_of(&config).summary;
    let (n_d, unknowns) = (s.n_samples as f64, s.n_unknowns as f64);
    let wishart = (n_d - 193.0) / (n_d - unknowns - 1.0);
    println!(
        "| {turns} | {n} | {:.3} | {:.3} | {:.3} | {:.4} ({wishart:.4}) | {:.2e} |",
        s.noise_penalty_i.sqrt(),
        s.noise_penalty_i_broadband.sqrt(),
        (n as f64).sqrt(),
        s.noise_penalty_pol,
        s.condition_number
    );
}

/// The structured solver's pseudo-inverse rows (conjugate gradients to a relative residual
/// of 1e-10, mapped through the well-conditioned preconditioned matrix) give the dense
/// QR's expectations, with and without photon noise and for the three design matrices:
/// every scalar but the condition number (the structured one is its blocks', by
/// definition) to 1e-5 relative, every band power and noise bias to 1e-7 of its bin's TT.
/// Below 1e-5 relative a scalar may differ by the rows' own error on it: 1e-13 with delay
/// lines (leakage 3e-7, measured 1e-12 apart), 3e-8 for the achromatic case, whose errors
/// are rounding with the QR and the rows' error with the conjugate gradients (measured:
/// leakage 1.6e-10, vis_rel_err_pol 1.1e-8, an amplitude ratio to the weaker polarization).
#[test]
fn structured_solver_gives_the_dense_expectations() {
    let cases = [
        (noisy(paper(PhaseLaw::Linear, 5, None)), 1e-13),
        (
            noisy(paper(PhaseLaw::Linear, 3, Some(Reconstruction::Full))),
            1e-13,
        ),
        (paper(PhaseLaw::Constant, 1, None), 3e-8),
    ];
    for (config, floor) in cases {
        let with = |solver| {
            exact_of(&McConfig {
                solver,
                n_freq: 12,
                ..config.clone()
            })
        };
        let (dense, structured) = (
            with(bbi_sim::SolverChoice::Dense),
            with(bbi_sim::SolverChoice::Iterative),
        );
        let values = dense.summary.values().into_iter();
        let scalars = values.zip(structured.summary.values()).zip(&EXACT_SCALARS);
        for ((a, b), q) in scalars.filter(|(_, q)| q.name != "condition_number") {
            assert!(
                (a - b).abs() <= (1e-5 * a.abs().max(b.abs())).max(floor),
                "{:?} {}: {a:e} vs {b:e}",
                config.phase_law,
                q.name
            );
        }
        assert_eq!(dense.bins.len(), structured.bins.len());
        for (a, b) in dense.bins.iter().zip(&structured.bins) {
            let scale = a.cl_true_tt;
            for (x, y) in [
                (a.cl_rec_tt, b.cl_rec_tt),
                (a.cl_rec_ee, b.cl_rec_ee),
                (a.cl_rec_bb, b.cl_rec_bb),
                (a.cl_rec_te, b.cl_rec_te),
                (a.cl_true_ee, b.cl_true_ee),
                (a.noise_tt, b.noise_tt),
                (a.noise_ee, b.noise_ee),
                (a.noise_bb, b.noise_bb),
            ] {
                assert!(
                    (x - y).abs() < 1e-7 * scale,
                    "ℓ = {}: {x:e} vs {y:e}",
                    a.ell
                );
            }
        }
    }
}

/// `exact_bins` evaluates whole ℓ bins spread over the instrument's, the first and the
/// last included: each bin it reports is the full evaluation's bin, its width and ΔC_ℓ^BI
/// included, to rounding; the array's scalars weigh each bin by the bins it stands for;
/// asking for every bin is the full evaluation.
#[test]
fn a_bin_subset_reports_bins_of_the_full_evaluation() {
    let config = McConfig {
        n_freq: 12,
        ..paper(PhaseLaw::Linear, 5, None)
    };
    let full = exact_of(&config);
    let with = |exact_bins| {
        exact_of(&McConfig {
            exact_bins,
            ..config.clone()
        })
    };
    let some = with(3);
    // 9 bins: the 1st, 5th and 9th.
    let ells: Vec<f64> = some.bins.iter().map(|b| b.ell).collect();
    let want: Vec<f64> = [0, 4, 8].iter().map(|&b| full.bins[b].ell).collect();
    assert_eq!(ells, want);
    for (bin, twin) in some.bins.iter().zip([0, 4, 8].map(|b| &full.bins[b])) {
        assert_eq!(bin.n_classes, twin.n_classes);
        let values = bin.values();
        for (x, y) in values.iter().zip(twin.values()) {
            assert!(
                (x - y).abs() <= 1e-12 * y.abs(),
                "ℓ = {}: {x:e} vs {y:e}",
                bin.ell
            );
        }
    }
    // The array's scalars from the 3 bins, each standing for 2.5, 4 and 2.5 bins: the
    // weighted mean of the bins' TT bias and the fits with ΔC²/w.
    let weights = [2.5, 4.0, 2.5];
    let bias: f64 = (some.bins.iter().zip(weights))
        .map(|(b, w)| w * (b.cl_rec_tt / b.cl_true_tt - 1.0).abs())
        .sum::<f64>()
        / 9.0;
    let template: Vec<f64> = some.bins.iter().map(|b| b.tensor_bb_r1).collect();
    let spurious: Vec<f64> = some
        .bins
        .iter()
        .map(|b| b.cl_rec_bb - b.cl_true_bb)
        .collect();
    let delta_cl: Vec<f64> = (some.bins.iter().zip(weights))
        .map(|(b, w)| b.delta_cl_bi_bb / f64::sqrt(w))
        .collect();
    let r = bbi_physics::r_spurious(&template, &spurious, &delta_cl).unwrap();
    let sigma = bbi_physics::sigma_r(&template, &delta_cl).unwrap();
    for (name, got, want) in [
        ("bias_tt", some.summary.bias_tt, bias),
        ("r_spurious", some.summary.r_spurious, r),
        ("sigma_r", some.summary.sigma_r, sigma),
    ] {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{name}: {got:e} vs {want:e}"
        );
    }
    let all = with(9);
    assert_eq!(all.bins, full.bins);
    assert_eq!(
        ExactResult {
            summary: ExactSummary {
                elapsed_s: 0.0,
                ..all.summary
            },
            bins: Vec::new()
        },
        ExactResult {
            summary: ExactSummary {
                elapsed_s: 0.0,
                ..full.summary
            },
            bins: Vec::new()
        }
    );
}
