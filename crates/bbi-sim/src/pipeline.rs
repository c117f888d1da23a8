//! The Monte-Carlo pipeline of paper §5: setup once per configuration, then per map
//! sky → visibilities → samples, then one batched least-squares solve and the estimators.

use std::f64::consts::PI;
use std::time::Instant;

use bbi_physics::Beam;
use nalgebra::DMatrix;
use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use crate::array::{BaselineClass, HornArray};
use crate::design::{Layout, SubBands};
use crate::estimate::{Estimates, Reconstructed};
use crate::focal;
use crate::phases::PhaseSequence;
use crate::samples::{MapSamples, Sampler};
use crate::sky::{FreqNode, Sky, UvEngine, Visibilities};
use crate::solver::{Convergence, Solver};
use crate::spectrum::Spectrum;
use crate::threads;
use crate::{McConfig, McResult, Reconstruction, SimError};

/// Independent random streams of one configuration (so that e.g. changing N_maps does
/// not change the phase sequence, and map m is the same sky whatever N_maps is).
#[derive(Debug, Clone, Copy)]
enum Stream {
    Phases = 1,
    Sky = 2,
    Noise = 3,
}

/// SplitMix64 finalizer: decorrelates nearby seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn stream_rng(seed: u64, stream: Stream, index: u64) -> StdRng {
    StdRng::seed_from_u64(mix(mix(seed ^ mix(stream as u64)) ^ index))
}

/// Everything that depends on the configuration but not on the sky: horn array, band
/// nodes, phase sequence, factored design matrix, uv grid and kernels. Built once, then
/// each stage method is pure given the map index (what the benchmark times).
#[derive(Debug, Clone)]
pub struct Pipeline {
    pub(crate) config: McConfig,
    pub(crate) kind: Reconstruction,
    pub(crate) classes: Vec<BaselineClass>,
    pub(crate) nodes: Vec<FreqNode>,
    pub(crate) layout: Layout,
    pub(crate) seq: PhaseSequence,
    pub(crate) phi0: f64,
    pub(crate) band_factor: Vec<f64>,
    pub(crate) solver: Solver,
    pub(crate) engine: UvEngine,
    pub(crate) sampler: Sampler,
    pub(crate) spectrum: Spectrum,
    pub(crate) noise_sigma: f64,
    pub(crate) beam: Beam,
    /// Spacing of the uv grid of the sky modes (uv units).
    pub(crate) uv_step: f64,
}

impl Pipeline {
    /// Validates `config` and builds the instrument; errors (never NaN later) on any bad
    /// parameter, too few samples or a singular design matrix.
    pub fn new(config: &McConfig) -> Result<Self, SimError> {
        config.validate()?;
        let beam = Beam::from_fwhm_deg(config.fwhm_deg, config.beam_frequency_scaling)?;
        let array = HornArray {
            side: config.side(),
            spacing_lambda: config.horn_spacing_lambda,
        };
        let classes = array.classes();
        let nodes: Vec<FreqNode> = config
            .bandpass
            .quadrature(config.n_freq)
            .into_iter()
            .map(|(x, w)| FreqNode { x, w })
            .collect();
        let kind = config.reconstruction_kind();
        let (n_sub, band_factor) = sub_band_factors(config, kind, &nodes)?;
        let layout = Layout {
            kind,
            n_classes: classes.len(),
            n_sub,
            auto_terms: config.auto_terms,
        };
        let n_samples = config.resolve_samples(layout.n_unknowns())?;
        let phi0 = 2.0 * PI * config.phase_range_turns / config.n_phases as f64;
        let seq = PhaseSequence::draw(
            config.phase_scheme,
            &array,
            &classes,
            config.n_phases,
            n_samples,
            &mut stream_rng(config.seed, Stream::Phases, 0),
        );
        let spectrum = input_spectrum(config, ell_reach(&classes, &nodes, &beam))?;
        let solver = Solver::new(
            config.solver,
            layout,
            &seq,
            phi0,
            &band_factor,
            config.n_phases,
        )?;
        let mut points: Vec<[f64; 2]> = classes.iter().map(|c| c.u).collect();
        let auto = config.auto_terms.then(|| {
            points.push([0.0, 0.0]);
            (points.len() - 1, array.n_horns() as f64)
        });
        let step = config.uv_step / beam.omega_sr.sqrt();
        let engine = UvEngine::new(&points, &nodes, &beam, &spectrum, step);
        let sampler = Sampler::new(
            &nodes,
            &config.phase_law,
            phi0,
            config.n_phases,
            classes.len(),
            auto,
        );
        let noise_sigma = sample_noise(config, &array, &beam);
        Ok(Self {
            config: config.clone(),
            kind,
            classes,
            nodes,
            layout,
            seq,
            phi0,
            band_factor,
            solver,
            engine,
            sampler,
            spectrum,
            noise_sigma,
            beam,
            uv_step: step,
        })
    }

    /// Number of unknowns of the design matrix.
    pub fn n_unknowns(&self) -> usize {
        self.layout.n_unknowns()
    }

    /// Number of samples N_d.
    pub fn n_samples(&self) -> usize {
        self.seq.n_samples()
    }

    /// Condition number of the design matrix.
    pub fn condition_number(&self) -> f64 {
        self.solver.condition_number()
    }

    /// Number of uv modes drawn per Stokes parameter and map.
    pub fn n_sky_modes(&self) -> usize {
        self.engine.n_modes()
    }

    /// Photon noise σ_s of one sample in μK·sr (0 when noise-free).
    pub fn noise_sigma(&self) -> f64 {
        self.noise_sigma
    }

    /// The design matrix A (N_d × unknowns), rebuilt from the phase sequence.
    pub fn design_matrix(&self) -> DMatrix<f64> {
        self.layout
            .design_matrix(&self.seq, self.phi0, &self.band_factor)
    }

    /// Stage 1: the CMB sky of map `map`.
    pub fn sky(&self, map: usize) -> Sky {
        self.engine.draw_sky(
            &mut stream_rng(self.config.seed, Stream::Sky, map as u64),
            true,
        )
    }

    /// Stage 2: its visibilities at every class and frequency node.
    pub fn visibilities(&self, sky: &Sky) -> Visibilities {
        self.engine.visibilities(sky)
    }

    /// Stage 2 as the bolometer at direction `theta` (rad, r/F in the focal plane) sees
    /// it: every class's node visibilities rotated by its geometrical phase
    /// e^{iΨ_b(x_f)} (the zero baseline of the auto terms is not rotated).
    pub fn visibilities_at(&self, sky: &Sky, theta: [f64; 2]) -> Visibilities {
        let mut vis = self.visibilities(sky);
        if theta != [0.0; 2] {
            for (class, values) in self.classes.iter().zip(vis.values.chunks_mut(vis.n_freq)) {
                for (node, v) in self.nodes.iter().zip(values) {
                    let turn = focal::rotation(class.u, theta, node.x);
                    *v = v.map(|s| s * turn);
                }
            }
        }
        vis
    }

    /// Stage 3: its noise-free bolometer samples.
    pub fn samples(&self, vis: &Visibilities) -> MapSamples {
        self.sampler.samples(&self.seq, vis)
    }

    /// Photon noise of map `map`'s samples (zeros when noise-free).
    pub fn noise(&self, map: usize) -> Vec<f64> {
        self.noise_at(map, [0.0; 2])
    }

    /// Photon noise of map `map` on the bolometer at direction `theta`: every bolometer
    /// has its own noise (the on-axis one that of [`Self::noise`]), on the same skies.
    pub fn noise_at(&self, map: usize, theta: [f64; 2]) -> Vec<f64> {
        let bolometer = if theta == [0.0; 2] {
            0
        } else {
            mix(theta[0].to_bits() ^ mix(theta[1].to_bits()))
        };
        let mut rng = stream_rng(self.config.seed, Stream::Noise, map as u64 ^ bolometer);
        (0..self.n_samples())
            .map(|_| self.noise_sigma * rng.sample::<f64, _>(StandardNormal))
            .collect()
    }

    /// Stage 4: least-squares unknowns for every column of `samples` (N_d × k), and how
    /// the solver converged; error when the iterative solver does not.
    pub fn solve(&self, samples: &DMatrix<f64>) -> Result<(DMatrix<f64>, Convergence), SimError> {
        self.solver.solve(samples)
    }

    /// The solver's name (`dense-qr` or `block-cgls`).
    pub fn solver_name(&self) -> &'static str {
        self.solver.name()
    }

    /// Band-integrated (I, Q, U) visibilities of every class from an unknown vector
    /// (column `col` of `solution`), summing sub-band partial sums.
    pub fn broadband(&self, solution: &DMatrix<f64>, col: usize) -> Vec<[Complex64; 3]> {
        (0..self.classes.len())
            .map(|c| {
                let comp = |e: usize| -> f64 {
                    self.layout
                        .broadband_columns(c, e)
                        .iter()
                        .map(|&row| solution[(row, col)])
                        .sum()
                };
                [0, 1, 2].map(|s| Complex64::new(comp(2 * s), comp(2 * s + 1)))
            })
            .collect()
    }

    /// True band-integrated visibilities Σ_f w_f V(x_f u_β) of every class.
    pub fn true_broadband(&self, vis: &Visibilities) -> Vec<[Complex64; 3]> {
        (0..self.classes.len())
            .map(|c| vis.broadband(c, &self.nodes))
            .collect()
    }

    /// All maps: skies, samples, one batched solve per sky component, estimators, for the
    /// configuration's bolometer; error when the iterative solver does not converge.
    pub fn run(&self) -> Result<McResult, SimError> {
        self.run_at(self.config.bolometer_theta_rad)
    }

    /// [`Self::run`] for the bolometer at direction `theta` (rad): its samples come from
    /// [`Self::visibilities_at`], and its truth is the rotated broadband visibility.
    pub fn run_at(&self, theta: [f64; 2]) -> Result<McResult, SimError> {
        let start = Instant::now();
        let (n_d, n_maps) = (self.n_samples(), self.config.n_maps);
        let noisy = self.noise_sigma > 0.0;
        let mut s_i = DMatrix::zeros(n_d, n_maps);
        let mut s_p = DMatrix::zeros(n_d, n_maps);
        let mut s_n = DMatrix::zeros(n_d, if noisy { n_maps } else { 0 });
        // Each map writes its own columns in place (column-major: one slice per map).
        let columns: Vec<_> = (s_i.as_mut_slice().chunks_mut(n_d))
            .zip(s_p.as_mut_slice().chunks_mut(n_d))
            .enumerate()
            .collect();
        let truth = threads::map_all(columns, |(m, (intensity, polarization))| {
            let vis = self.visibilities_at(&self.sky(m), theta);
            let samples = self.samples(&vis);
            intensity.copy_from_slice(&samples.intensity);
            polarization.copy_from_slice(&samples.polarization);
            self.true_broadband(&vis)
        });
        let noise_columns = s_n.as_mut_slice().chunks_mut(n_d).enumerate().collect();
        threads::map_all(noise_columns, |(m, noise)| {
            noise.copy_from_slice(&self.noise_at(m, theta));
        });
        let mut convergence = Convergence::default();
        let mut per_map = |s: &DMatrix<f64>| -> Result<Vec<Vec<[Complex64; 3]>>, SimError> {
            let (x, how) = self.solve(s)?;
            convergence = convergence.worst(how);
            Ok((0..x.ncols()).map(|m| self.broadband(&x, m)).collect())
        };
        let rec = Reconstructed {
            intensity: per_map(&s_i)?,
            polarization: per_map(&s_p)?,
            noise: per_map(&s_n)?,
        };
        let estimates = Estimates {
            classes: &self.classes,
            engine: &self.engine,
            spectrum: &self.spectrum,
            layout: &self.layout,
            solver: &self.solver,
            noise_sigma: self.noise_sigma,
            kind: self.kind,
        };
        let mut result = estimates.evaluate(&truth, &rec);
        result.summary.n_unknowns = self.n_unknowns();
        result.summary.n_samples = n_d;
        result.summary.condition_number = self.condition_number();
        self.solver_name().clone_into(&mut result.summary.solver);
        result.summary.solver_iterations = convergence.iterations;
        result.summary.solver_residual = convergence.residual;
        result.summary.elapsed_s = start.elapsed().as_secs_f64();
        Ok(result)
    }
}

/// n_vsb of the design matrix (1 for monochromatic) and the shifter law's factor f(x_m)
/// at each sub-band barycentre.
fn sub_band_factors(
    config: &McConfig,
    kind: Reconstruction,
    nodes: &[FreqNode],
) -> Result<(usize, Vec<f64>), SimError> {
    let n_sub = if kind == Reconstruction::Monochromatic {
        1
    } else {
        config.n_subbands
    };
    let sub_bands = SubBands::new(&config.bandpass, nodes, n_sub)?;
    let band_factor = sub_bands
        .barycentre
        .iter()
        .map(|&x| config.phase_law.factor(x))
        .collect();
    Ok((n_sub, band_factor))
}

/// One sample's photon noise in visibility units (μK·sr; 0 when noise-free): σ_V =
/// √N_h NET Ω/(N_eq √t) for t = N_d t_s (paper eq. sigmavbi) with AᵀA ≈ N_d N_eq² I.
fn sample_noise(config: &McConfig, array: &HornArray, beam: &Beam) -> f64 {
    config.net_uk_sqrt_s.map_or(0.0, |net| {
        (array.n_horns() as f64).sqrt() * net * beam.omega_sr / config.sample_time_s.sqrt()
    })
}

/// The input spectrum (a CAMB file or the built-in one), refused when it stops before
/// `ell_reach`.
pub(crate) fn input_spectrum(config: &McConfig, ell_reach: f64) -> Result<Spectrum, SimError> {
    let (spectrum, source) = match &config.cl_file {
        Some(path) => (Spectrum::from_camb_file(path)?, path.display().to_string()),
        None => (
            Spectrum::wmap5_default(),
            "the built-in spectrum".to_owned(),
        ),
    };
    spectrum.check_covers(ell_reach, &source)?;
    Ok(spectrum)
}

/// The largest ℓ where the kernels carry power: the longest baseline at the highest
/// frequency node, plus 3 beam σ of the uv-plane kernel there.
fn ell_reach(classes: &[crate::BaselineClass], nodes: &[FreqNode], beam: &Beam) -> f64 {
    let u_max = classes
        .iter()
        .map(|c| c.u[0].hypot(c.u[1]))
        .fold(0.0, f64::max);
    nodes
        .iter()
        .map(|n| 2.0 * PI * (n.x * u_max + 3.0 / (2.0 * PI * beam.omega_at(n.x)).sqrt()))
        .fold(0.0, f64::max)
}

/// Runs one configuration: deterministic given `config.seed` and the number of threads.
/// Alone, its maps and its dense factorization run on every core; as a sweep's point
/// (inside a rayon pool), on one thread, which agrees with the run alone to rounding
/// (about 1e-11 relative).
/// `elapsed_s` is wall time and includes the setup (validation, design-matrix
/// factorization, kernels).
pub fn run(config: &McConfig) -> Result<McResult, SimError> {
    let start = Instant::now();
    let pipeline = Pipeline::new(config)?;
    let mut result = pipeline.run()?;
    result.summary.elapsed_s = start.elapsed().as_secs_f64();
    result.check_finite()?;
    Ok(result)
}
